//! The walls of an FVPM scene: the faces of the fluid box, found from the scene's wall
//! particles.
//!
//! The FVPM needs no wall particles: a wall is a face of the domain, and a particle whose
//! support it cuts has a boundary vector `beta_i^b` ([`crate::interface`]). The bench scenes
//! carry wall particles (for the kernel methods) laid in layers outside the faces of a box,
//! with their unit normal into the fluid (`sph_core::geometry::WALL_NORMAL`). On each
//! non-periodic axis the face is half a spacing beyond the innermost layer whose normal is
//! that axis (the corner blocks, whose normals are diagonal, are not counted), and its
//! velocity is the mean velocity of those particles (the moving lid). A side without wall
//! particles is open where the scene lets the fluid out there (`Physics::outflow`: the top
//! of a tank), else closed at the scene's domain bound.

use crate::domain::{Domain, Obstacle};
use sph_core::geometry::WALL_NORMAL;
use sph_core::{Scene, SolverError, Vector};

/// The box the fluid moves in and the velocity of each of its faces.
#[derive(Clone, Debug, PartialEq)]
pub struct BoxWalls<const D: usize> {
    /// The box, periodic where the scene is.
    pub domain: Domain<D>,
    /// Tangential velocity of the face `[axis][0]` (lower) and `[axis][1]` (upper).
    pub velocity: [[Vector<D>; 2]; D],
}

impl<const D: usize> BoxWalls<D> {
    /// The faces of a scene's walls (see the module doc); the error names what does not fit
    /// a box: wall particles without normals, inside the box, or moving across their face.
    pub fn from_scene(scene: &Scene<D>) -> Result<Self, SolverError> {
        let unsupported = |what: String| {
            SolverError::Unsupported(format!(
                "fvpm: scene '{}': {what}; the fvpm walls are the faces of an axis-aligned box \
                 and of axis-aligned boxes standing in it",
                scene.name
            ))
        };
        let (mut min, mut max) = (scene.domain_min, scene.domain_max);
        let mut velocity = [[Vector::<D>::zeros(); 2]; D];
        let mut obstacles = Vec::new();
        let walls = &scene.walls;
        if !walls.is_empty() {
            let normals = walls
                .vector(WALL_NORMAL)
                .ok_or_else(|| unsupported("its wall particles carry no normals".into()))?;
            let mut slab = vec![None; walls.len()];
            for a in (0..D).filter(|&a| !scene.physics.periodic[a]) {
                for (side, sign) in [(0usize, 1.0f64), (1, -1.0)] {
                    let facing = |k: usize| (normals[k][a] * sign - 1.0).abs() <= 1e-9;
                    let Some((outer, inner)) =
                        wall_layers(walls.x.iter().enumerate(), a, sign, scene.dx, facing)
                    else {
                        continue;
                    };
                    let f = inner + sign * 0.5 * scene.dx;
                    let (mut v, mut count) = (Vector::<D>::zeros(), 0usize);
                    for k in (0..walls.len()).filter(|&k| facing(k)) {
                        let x = walls.x[k][a];
                        if (x - outer) * sign >= 0.0 && (inner - x) * sign >= 0.0 {
                            v += walls.v[k];
                            count += 1;
                            slab[k] = Some((a, side));
                        }
                    }
                    let v = v / count as f64;
                    if v[a].abs() > 0.0 {
                        return Err(unsupported(format!(
                            "the wall on axis {a} moves across its face ({:e} m/s)",
                            v[a]
                        )));
                    }
                    velocity[a][side] = v;
                    if side == 0 {
                        min[a] = f;
                    } else {
                        max[a] = f;
                    }
                }
            }
            let inside = Domain::new(min, max, scene.physics.periodic)
                .map_err(|e| unsupported(e.to_string()))?;
            check_wall_layers(&inside, walls, normals, &slab).map_err(unsupported)?;
            let solid: Vec<usize> = (0..walls.len())
                .filter(|&k| strictly_inside(&inside, &walls.x[k]))
                .collect();
            obstacles = box_obstacles(&inside, walls, &solid, scene.dx).map_err(unsupported)?;
        }
        let domain = Domain::new(min, max, scene.physics.periodic)
            .map_err(|e| unsupported(e.to_string()))?
            .with_open(scene.physics.outflow)
            .with_obstacles(obstacles)
            .map_err(unsupported)?;
        if let Some(i) = (0..scene.fluid.len()).find(|&i| !domain.contains(&scene.fluid.x[i])) {
            return Err(unsupported(format!(
                "fluid particle {i} at {:?} lies outside the box of the walls [{:?}, {:?}] \
                 or inside an obstacle",
                scene.fluid.x[i].as_slice(),
                min.as_slice(),
                max.as_slice()
            )));
        }
        Ok(Self { domain, velocity })
    }

    /// The velocity of the face an outward boundary vector component points to.
    #[inline(always)]
    pub fn face_velocity(&self, axis: usize, outward: f64) -> Vector<D> {
        self.velocity[axis][usize::from(outward > 0.0)]
    }

    /// The wall face nearest to `x`, of the box or of an obstacle: its axis, the sign of
    /// its normal out of the fluid along the axis (`+1` or `-1`) and its coordinate; `None`
    /// when there is no wall. The distance to an obstacle's face is to its rectangle.
    pub fn nearest_face(&self, x: &Vector<D>) -> Option<(usize, f64, f64)> {
        let d = &self.domain;
        let boxed = d.walls().map(|w| {
            let at = d.wall_position(w);
            ((at - x[w.axis]).abs(), (w.axis, w.sign(), at))
        });
        let solid = d.obstacle_faces().iter().map(|f| {
            let mut gap2 = (f.position - x[f.axis]).powi(2);
            for b in (0..D).filter(|&b| b != f.axis) {
                let (lo, hi) = d.face_extent(f, b);
                gap2 += (x[b] - x[b].clamp(lo, hi)).powi(2);
            }
            (gap2.sqrt(), (f.axis, f.sign(), f.position))
        });
        boxed
            .chain(solid)
            .min_by(|p, q| p.0.total_cmp(&q.0))
            .map(|(_, face)| face)
    }

    /// The coordinate of the face an outward boundary vector component points to.
    #[inline(always)]
    pub fn face_position(&self, axis: usize, outward: f64) -> f64 {
        if outward > 0.0 {
            self.domain.max()[axis]
        } else {
            self.domain.min()[axis]
        }
    }
}

/// The layers of wall particles facing `sign e_a` (`facing`) that form the wall of one face:
/// from the outermost (the smallest `x_a` for `sign` +1) inwards while consecutive layers
/// lie at most 1.5 `dx` apart. Returns the outermost and the innermost layer's `x_a`; a
/// solid further in (an obstacle's face) is not part of the wall.
fn wall_layers<'a, const D: usize>(
    x: impl Iterator<Item = (usize, &'a Vector<D>)>,
    a: usize,
    sign: f64,
    dx: f64,
    facing: impl Fn(usize) -> bool,
) -> Option<(f64, f64)> {
    let mut layer: Vec<f64> = x.filter(|&(k, _)| facing(k)).map(|(_, p)| p[a]).collect();
    layer.sort_by(|p, q| (p * sign).total_cmp(&(q * sign)));
    let outer = *layer.first()?;
    let mut inner = outer;
    for &x in &layer[1..] {
        if (x - inner) * sign > 1.5 * dx {
            break;
        }
        inner = x;
    }
    Some((outer, inner))
}

/// Every wall particle beyond exactly one face of the box (in the slab of that face, inside
/// on the other axes) belongs to that face's wall layers (`slab`): else a solid thinner than
/// the wall touches the wall and was read as part of it.
fn check_wall_layers<const D: usize>(
    inside: &Domain<D>,
    walls: &sph_core::ParticleSet<D>,
    normals: &[Vector<D>],
    slab: &[Option<(usize, usize)>],
) -> Result<(), String> {
    let eps = inside.tie();
    let (lo, hi) = (inside.min(), inside.max());
    for k in 0..walls.len() {
        let x = &walls.x[k];
        let beyond: Vec<(usize, usize)> = (0..D)
            .filter(|&a| !inside.periodic()[a])
            .filter_map(|a| {
                if x[a] < lo[a] - eps {
                    Some((a, 0))
                } else if x[a] > hi[a] + eps {
                    Some((a, 1))
                } else {
                    None
                }
            })
            .collect();
        if let [face] = beyond[..] {
            if slab[k] != Some(face) {
                return Err(format!(
                    "wall particle {k} at {:?} (normal {:?}) lies in the wall of the face on \
                     axis {} but is not part of its layers: a solid thinner than the wall \
                     layers touches that wall",
                    x.as_slice(),
                    normals[k].as_slice(),
                    face.0
                ));
            }
        }
    }
    Ok(())
}

/// The obstacles made of the wall particles `solid` (those inside the box of the walls): each
/// group of lattice neighbours is one obstacle, its box half a spacing beyond its outermost
/// particles; the error names a group that is not a full axis-aligned box (every lattice
/// point present on each of its faces that is not on a wall of the box) or that moves.
fn box_obstacles<const D: usize>(
    inside: &Domain<D>,
    walls: &sph_core::ParticleSet<D>,
    solid: &[usize],
    dx: f64,
) -> Result<Vec<Obstacle<D>>, String> {
    if solid.is_empty() {
        return Ok(Vec::new());
    }
    let origin = walls.x[solid[0]];
    let cell = |x: &Vector<D>| -> [i64; D] {
        std::array::from_fn(|a| ((x[a] - origin[a]) / dx).round() as i64)
    };
    let at: std::collections::HashMap<[i64; D], usize> = solid
        .iter()
        .enumerate()
        .map(|(n, &k)| (cell(&walls.x[k]), n))
        .collect();
    // Groups of lattice neighbours (any of the 3^D - 1 around), by a flood fill.
    let mut group = vec![usize::MAX; solid.len()];
    let mut groups = 0;
    let mut stack = Vec::new();
    for start in 0..solid.len() {
        if group[start] != usize::MAX {
            continue;
        }
        group[start] = groups;
        stack.push(start);
        while let Some(n) = stack.pop() {
            let c = cell(&walls.x[solid[n]]);
            for_each_neighbour_cell(&c, |nb| {
                if let Some(&m) = at.get(nb) {
                    if group[m] == usize::MAX {
                        group[m] = groups;
                        stack.push(m);
                    }
                }
            });
        }
        groups += 1;
    }
    let eps = inside.tie();
    let mut obstacles = Vec::with_capacity(groups);
    for g in 0..groups {
        let members: Vec<usize> = (0..solid.len())
            .filter(|&n| group[n] == g)
            .map(|n| solid[n])
            .collect();
        let first = walls.x[members[0]];
        let (mut pmin, mut pmax) = (first, first);
        for &k in &members {
            pmin = pmin.inf(&walls.x[k]);
            pmax = pmax.sup(&walls.x[k]);
            if walls.v[k].norm() > 0.0 {
                return Err(format!(
                    "the solid at [{:?}, {:?}] moves (wall particle {k}): fvpm's obstacles are fixed",
                    pmin.as_slice(),
                    pmax.as_slice()
                ));
            }
        }
        let o = Obstacle {
            min: pmin.add_scalar(-0.5 * dx),
            max: pmax.add_scalar(0.5 * dx),
        };
        let points = |a: usize| ((pmax[a] - pmin[a]) / dx).round() as usize + 1;
        for a in 0..D {
            let layer: usize = (0..D).filter(|&b| b != a).map(points).product();
            for (face, particle) in [(o.min[a], pmin[a]), (o.max[a], pmax[a])] {
                let on_wall =
                    (face - inside.min()[a]).abs() <= eps || (face - inside.max()[a]).abs() <= eps;
                let held = members
                    .iter()
                    .filter(|&&k| (walls.x[k][a] - particle).abs() <= 1e-6 * dx)
                    .count();
                if !on_wall && held != layer {
                    return Err(format!(
                        "the solid of {} wall particles at [{:?}, {:?}] is not an axis-aligned \
                         box (its face x_{a} = {face} holds {held} of the {layer} lattice points \
                         of a box face); use box obstacles for fvpm",
                        members.len(),
                        o.min.as_slice(),
                        o.max.as_slice()
                    ));
                }
            }
        }
        obstacles.push(o);
    }
    Ok(obstacles)
}

/// Calls `f` with each of the `3^D - 1` lattice cells around `c`.
fn for_each_neighbour_cell<const D: usize>(c: &[i64; D], mut f: impl FnMut(&[i64; D])) {
    let total = 3usize.pow(D as u32);
    for code in 0..total {
        let mut n = *c;
        let mut rest = code;
        for v in n.iter_mut() {
            *v += (rest % 3) as i64 - 1;
            rest /= 3;
        }
        if n != *c {
            f(&n);
        }
    }
}

/// Whether the scene has obstacles that fvpm reads as boxes ([`BoxWalls::from_scene`];
/// false where it refuses the walls, whose error the solver gives).
pub fn has_obstacles<const D: usize>(scene: &Scene<D>) -> bool {
    BoxWalls::from_scene(scene).is_ok_and(|w| !w.domain.obstacles().is_empty())
}

/// Whether `x` lies inside the box on every walled axis by more than round-off.
fn strictly_inside<const D: usize>(d: &Domain<D>, x: &Vector<D>) -> bool {
    let eps = 1e-9 * d.length().max();
    (0..D).all(|a| d.periodic()[a] || (x[a] > d.min()[a] + eps && x[a] < d.max()[a] - eps))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tank_gives_its_faces_and_a_lid_its_speed() {
        let tank = sph_core::samples::hydrostatic_tank(10, 1.0, 0.5);
        let b = BoxWalls::from_scene(&tank).unwrap();
        let (lo, hi) = (b.domain.min(), b.domain.max());
        // The fluid fills [0, 0.5] x [0, 1] at spacing 0.1 in an open tank 1.2 high: the
        // walls are its faces, the open top the domain bound.
        assert!(lo.norm() < 1e-12, "{lo:?}");
        assert!((hi - Vector::<2>::new(0.5, 1.2)).norm() < 1e-12, "{hi:?}");
        assert_eq!(b.velocity, [[Vector::<2>::zeros(); 2]; 2]);
        let mut lid = tank.clone();
        let top = Vector::<2>::new(0.5, 1.0);
        lid.walls = sph_core::geometry::box_walls(lo, top, 0.1, 1000.0, 3, [[true; 2]; 2], |x| {
            Vector::<2>::new(if x[1] > 1.0 { 1.0 } else { 0.0 }, 0.0)
        });
        lid.domain_max = Vector::<2>::new(0.8, 1.3);
        let b = BoxWalls::from_scene(&lid).unwrap();
        assert!((b.domain.max() - top).norm() < 1e-12);
        assert_eq!(b.face_velocity(1, 1.0), Vector::<2>::new(1.0, 0.0));
        assert_eq!(b.face_velocity(1, -1.0), Vector::<2>::zeros());
        assert_eq!(b.face_velocity(0, 1.0), Vector::<2>::zeros());
        // A wall particle inside the box is an obstacle of one cell.
        let mut obstacle = tank.clone();
        obstacle.walls.push(
            Vector::<2>::new(0.25, 0.5),
            Vector::zeros(),
            1000.0,
            0.0,
            10.0,
        );
        let b = BoxWalls::from_scene(&obstacle).unwrap();
        let o = b.domain.obstacles();
        assert_eq!(o.len(), 1);
        assert!(
            (o[0].min - Vector::<2>::new(0.2, 0.45)).norm() < 1e-12,
            "{o:?}"
        );
        assert!(
            (o[0].max - Vector::<2>::new(0.3, 0.55)).norm() < 1e-12,
            "{o:?}"
        );
        assert_eq!(b.domain.obstacle_faces().len(), 4);
    }

    /// The tank of [`crate::tests::tank_with_block`]: a block standing on the floor, read as
    /// a box whose bottom is not a face; a wedge, a moving block and a block lower than the
    /// wall layers are refused, each naming what it is.
    #[test]
    fn a_block_on_the_floor_is_a_box_obstacle_and_other_solids_are_refused() {
        let (lo, hi) = (Vector::<2>::new(0.4, 0.0), Vector::<2>::new(0.7, 0.3));
        let scene = crate::tests::tank_with_block(10, lo, hi);
        let b = BoxWalls::from_scene(&scene).unwrap();
        assert!(b.domain.min().norm() < 1e-12, "the floor and the wall stay");
        let o = b.domain.obstacles();
        assert_eq!(o.len(), 1);
        assert!(
            (o[0].min - lo).norm() < 1e-12 && (o[0].max - hi).norm() < 1e-12,
            "{o:?}"
        );
        let faces: Vec<(usize, bool)> = b
            .domain
            .obstacle_faces()
            .iter()
            .map(|f| (f.axis, f.upper))
            .collect();
        assert_eq!(
            faces,
            vec![(0, false), (0, true), (1, true)],
            "no face on the floor"
        );
        let near = |x: f64, y: f64| {
            let (axis, sign, at) = b.nearest_face(&Vector::<2>::new(x, y)).unwrap();
            (axis, sign, (at * 1e9).round() / 1e9)
        };
        assert_eq!(near(0.55, 0.31), (1, -1.0, 0.3), "the block's top");
        assert_eq!(near(0.02, 0.5), (0, -1.0, 0.0), "the left wall");

        // A wedge: the lattice points under the line from (0.4, 0) to (0.7, 0.3).
        let mut wedge = crate::tests::tank_with_block(10, lo, lo);
        let k = wedge.walls.add_vector(WALL_NORMAL);
        for (x, y) in [
            (0.45, 0.05),
            (0.55, 0.05),
            (0.65, 0.05),
            (0.55, 0.15),
            (0.65, 0.15),
            (0.65, 0.25),
        ] {
            wedge
                .walls
                .push(Vector::<2>::new(x, y), Vector::zeros(), 1000.0, 0.0, 10.0);
            let last = wedge.walls.len() - 1;
            wedge.walls.vectors[k].1[last] = Vector::<2>::new(-1.0, 1.0).normalize();
        }
        let e = BoxWalls::from_scene(&wedge).unwrap_err().to_string();
        assert!(e.contains("not an axis-aligned box"), "{e}");

        let mut moving = scene.clone();
        let last = moving.walls.len() - 1;
        moving.walls.v[last] = Vector::<2>::new(0.1, 0.0);
        let e = BoxWalls::from_scene(&moving).unwrap_err().to_string();
        assert!(e.contains("moves") && e.contains("fixed"), "{e}");

        let low = crate::tests::tank_with_block(10, lo, Vector::<2>::new(0.7, 0.1));
        let e = BoxWalls::from_scene(&low).unwrap_err().to_string();
        assert!(e.contains("thinner than the wall layers"), "{e}");
    }
}
