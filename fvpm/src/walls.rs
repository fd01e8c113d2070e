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

use crate::domain::Domain;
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
                "fvpm: scene '{}': {what}; the fvpm walls are the faces of an axis-aligned box",
                scene.name
            ))
        };
        let (mut min, mut max) = (scene.domain_min, scene.domain_max);
        let mut velocity = [[Vector::<D>::zeros(); 2]; D];
        let walls = &scene.walls;
        if !walls.is_empty() {
            let normals = walls
                .vector(WALL_NORMAL)
                .ok_or_else(|| unsupported("its wall particles carry no normals".into()))?;
            for a in (0..D).filter(|&a| !scene.physics.periodic[a]) {
                for (side, sign) in [(0usize, 1.0f64), (1, -1.0)] {
                    let mut face: Option<f64> = None;
                    let (mut v, mut count) = (Vector::<D>::zeros(), 0usize);
                    for (k, n) in normals.iter().enumerate() {
                        if (n[a] * sign - 1.0).abs() > 1e-9 {
                            continue;
                        }
                        let x = walls.x[k][a] + sign * 0.5 * scene.dx;
                        face = Some(match face {
                            None => x,
                            Some(f) if side == 0 => f.max(x),
                            Some(f) => f.min(x),
                        });
                        v += walls.v[k];
                        count += 1;
                    }
                    if let Some(f) = face {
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
            }
            let inside = Domain::new(min, max, scene.physics.periodic)
                .map_err(|e| unsupported(e.to_string()))?;
            if let Some(k) = (0..walls.len()).find(|&k| strictly_inside(&inside, &walls.x[k])) {
                return Err(unsupported(format!(
                    "wall particle {k} at {:?} lies inside the box of the walls (an obstacle)",
                    walls.x[k].as_slice()
                )));
            }
        }
        let domain = Domain::new(min, max, scene.physics.periodic)
            .map_err(|e| unsupported(e.to_string()))?
            .with_open(scene.physics.outflow);
        if let Some(i) = (0..scene.fluid.len()).find(|&i| !domain.contains(&scene.fluid.x[i])) {
            return Err(unsupported(format!(
                "fluid particle {i} at {:?} lies outside the box of the walls [{:?}, {:?}]",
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

    /// The walled face nearest to `x`: its axis and outward direction (`+1` the upper face,
    /// `-1` the lower), `None` when no face is a wall.
    pub fn nearest_face(&self, x: &Vector<D>) -> Option<(usize, f64)> {
        let d = &self.domain;
        d.walls()
            .map(|w| (w.axis, w.sign(), (d.wall_position(w) - x[w.axis]).abs()))
            .min_by(|p, q| p.2.total_cmp(&q.2))
            .map(|(a, sign, _)| (a, sign))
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
        // A wall particle inside the box is an obstacle the faces cannot describe.
        let mut obstacle = tank.clone();
        obstacle.walls.push(
            Vector::<2>::new(0.25, 0.5),
            Vector::zeros(),
            1000.0,
            0.0,
            10.0,
        );
        let e = BoxWalls::from_scene(&obstacle).unwrap_err().to_string();
        assert!(
            e.contains("inside the box") && e.contains("obstacle"),
            "{e}"
        );
    }
}
