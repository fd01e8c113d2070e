//! Lattice filling of shapes (box, sphere, polygon) and wall layers around a box.

use crate::particles::{ParticleSet, Vector};

/// Cell-centred lattice points of spacing `dx` filling the box `[min, max]`
/// (first point at `min + dx/2`); the count per axis is `round((max - min) / dx)`.
pub fn lattice_box<const D: usize>(min: Vector<D>, max: Vector<D>, dx: f64) -> Vec<Vector<D>> {
    let mut n = [0usize; D];
    for a in 0..D {
        n[a] = ((max[a] - min[a]) / dx).round().max(0.0) as usize;
    }
    let total: usize = n.iter().product();
    let mut out = Vec::with_capacity(total);
    for k in 0..total {
        let mut r = k;
        let mut p = Vector::<D>::zeros();
        for a in 0..D {
            let i = r % n[a];
            r /= n[a];
            p[a] = min[a] + (i as f64 + 0.5) * dx;
        }
        out.push(p);
    }
    out
}

/// Lattice points `centre + i dx` (integer i per axis) strictly inside the sphere (circle in
/// 2D, interval in 1D) of `radius` around `centre`. The set is symmetric about the centre.
pub fn lattice_sphere<const D: usize>(centre: Vector<D>, radius: f64, dx: f64) -> Vec<Vector<D>> {
    let m = (radius / dx).ceil() as i64;
    let side = (2 * m + 1) as usize;
    let total = side.pow(D as u32);
    let mut out = Vec::new();
    for k in 0..total {
        let mut r = k;
        let mut p = centre;
        for a in 0..D {
            let i = (r % side) as i64 - m;
            r /= side;
            p[a] += i as f64 * dx;
        }
        if (p - centre).norm() < radius - 1e-12 * dx {
            out.push(p);
        }
    }
    out
}

/// Whether a 2D point is inside a simple polygon (even-odd rule).
pub fn point_in_polygon(p: &Vector<2>, vertices: &[Vector<2>]) -> bool {
    let mut inside = false;
    let n = vertices.len();
    let mut j = n.wrapping_sub(1);
    for i in 0..n {
        let (a, b) = (vertices[i], vertices[j]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            if p[0] < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

/// Cell-centred lattice points of spacing `dx` inside a simple polygon.
pub fn lattice_polygon(vertices: &[Vector<2>], dx: f64) -> Vec<Vector<2>> {
    if vertices.len() < 3 {
        return Vec::new();
    }
    let mut lo = vertices[0];
    let mut hi = vertices[0];
    for v in vertices {
        lo = lo.inf(v);
        hi = hi.sup(v);
    }
    lattice_box(lo, hi, dx)
        .into_iter()
        .filter(|p| point_in_polygon(p, vertices))
        .collect()
}

/// Which sides of a box carry a wall: `sides[a][0]` the lower side on axis a, `[a][1]` the upper.
pub type WallSides<const D: usize> = [[bool; 2]; D];

/// Wall particles on the same cell-centred lattice as [`lattice_box`] of `[min, max]`, in
/// `layers` layers outside each side that carries a wall (corners filled where both sides do).
/// Axes with no wall on either side (periodic or open) are not extended.
pub fn wall_layers_box<const D: usize>(
    min: Vector<D>,
    max: Vector<D>,
    dx: f64,
    layers: usize,
    sides: WallSides<D>,
) -> Vec<Vector<D>> {
    let mut lo = min;
    let mut hi = max;
    let ext = layers as f64 * dx;
    for a in 0..D {
        if sides[a][0] {
            lo[a] -= ext;
        }
        if sides[a][1] {
            hi[a] += ext;
        }
    }
    lattice_box(lo, hi, dx)
        .into_iter()
        .filter(|p| (0..D).any(|a| p[a] < min[a] || p[a] > max[a]))
        .collect()
}

/// Name of the optional wall-particle vector field that holds the unit wall normal, pointing
/// into the fluid. Scenes built from boxes carry it ([`add_box_normals`]); a solver that needs
/// normals and finds none estimates them from the fluid.
pub const WALL_NORMAL: &str = "normal";

/// Unit normal at a wall particle `p` outside the box `[min, max]`, pointing into the box:
/// the direction from `p` to the nearest point of the box (diagonal in the corner blocks).
/// Zero for a point inside the box.
pub fn box_wall_normal<const D: usize>(
    p: &Vector<D>,
    min: &Vector<D>,
    max: &Vector<D>,
) -> Vector<D> {
    let o = Vector::<D>::from_fn(|a, _| p[a].clamp(min[a], max[a]) - p[a]);
    let n = o.norm();
    if n > 0.0 {
        o / n
    } else {
        o
    }
}

/// Adds the [`WALL_NORMAL`] field to wall particles laid around the box `[min, max]`.
pub fn add_box_normals<const D: usize>(
    walls: &mut ParticleSet<D>,
    min: &Vector<D>,
    max: &Vector<D>,
) {
    let k = walls.add_vector(WALL_NORMAL);
    let normals: Vec<Vector<D>> = walls
        .x
        .iter()
        .map(|p| box_wall_normal(p, min, max))
        .collect();
    walls.vectors[k].1 = normals;
}

/// Wall particles around the box `[lo, hi]` on the sides that `sides` names, in `layers`
/// layers of the cell-centred lattice of spacing `dx`, at density `rho0` (mass `rho0 dx^D`),
/// with the prescribed wall velocity `velocity(x)` (a moving lid or plate) and the wall
/// normals ([`WALL_NORMAL`]).
pub fn box_walls<const D: usize>(
    lo: Vector<D>,
    hi: Vector<D>,
    dx: f64,
    rho0: f64,
    layers: usize,
    sides: WallSides<D>,
    velocity: impl Fn(&Vector<D>) -> Vector<D>,
) -> ParticleSet<D> {
    let pts = wall_layers_box(lo, hi, dx, layers, sides);
    let mut walls = crate::scene::fluid_from_positions(&pts, dx, rho0, velocity, |_| 0.0);
    add_box_normals(&mut walls, &lo, &hi);
    walls
}

/// An open-top tank: the box `[0, width]` on every horizontal axis and `[0, height]` on the
/// last (vertical) one, with walls on every side but the top.
#[derive(Clone, Debug, PartialEq)]
pub struct OpenTank<const D: usize> {
    /// Wall particles (at rest, density rho0, mass rho0 dx^D, with normals).
    pub walls: ParticleSet<D>,
    /// Lower corner of the domain (outside the wall layers).
    pub domain_min: Vector<D>,
    /// Upper corner of the domain (the tank top).
    pub domain_max: Vector<D>,
}

impl<const D: usize> OpenTank<D> {
    /// Wall particles on the fluid's cell-centred lattice of spacing `dx`, in `layers` layers.
    pub fn new(width: f64, height: f64, dx: f64, rho0: f64, layers: usize) -> Self {
        let mut size = Vector::<D>::from_element(width);
        size[D - 1] = height;
        Self::with_size(size, dx, rho0, layers)
    }

    /// The tank `[0, size]` (the last axis vertical, `size[D - 1]` the height of its walls).
    pub fn with_size(size: Vector<D>, dx: f64, rho0: f64, layers: usize) -> Self {
        let lo = Vector::<D>::zeros();
        let mut sides = [[true, true]; D];
        sides[D - 1][1] = false;
        let walls = box_walls(lo, size, dx, rho0, layers, sides, |_| Vector::zeros());
        let ext = layers as f64 * dx;
        let mut domain_max = size.add_scalar(ext);
        domain_max[D - 1] = size[D - 1];
        Self {
            walls,
            domain_min: Vector::<D>::from_element(-ext),
            domain_max,
        }
    }

    /// Its open top, as a scene's [`Physics::outflow`](crate::scene::Physics): a splash that
    /// rises over the walls leaves there.
    pub fn outflow() -> [[bool; 2]; D] {
        let mut open = [[false; 2]; D];
        open[D - 1][1] = true;
        open
    }
}

/// Adds to `walls` the wall particles of a solid box `[lo, hi]` standing in the fluid (an
/// obstacle): the points of the cell-centred lattice of spacing `dx` inside the box that lie
/// within `layers` spacings of a face the fluid can touch (`exposed[a][0]`: the lower face on
/// axis a, `[a][1]` the upper; a face on the floor is not exposed), at rest, density `rho0`,
/// mass `rho0 dx^D`, with the [`WALL_NORMAL`] of the nearest exposed face (out of the box;
/// the mean of the faces at equal distance, on an edge or a corner; midway between two
/// opposite faces, the upper one). `lo` and `hi` should lie
/// on the lattice's cell faces (multiples of `dx` from its origin) for the obstacle to
/// displace whole fluid cells. Returns how many particles it added.
pub fn add_box_obstacle<const D: usize>(
    walls: &mut ParticleSet<D>,
    lo: &Vector<D>,
    hi: &Vector<D>,
    dx: f64,
    rho0: f64,
    layers: usize,
    exposed: WallSides<D>,
) -> usize {
    let k = walls.add_vector(WALL_NORMAL);
    let thickness = layers as f64 * dx;
    let tie = 1e-9 * dx;
    let mut added = 0;
    for x in lattice_box(*lo, *hi, dx) {
        // The distance to each face, infinite where it is not exposed.
        let gap = |a: usize, s: usize| match (exposed[a][s], s) {
            (false, _) => f64::INFINITY,
            (true, 0) => x[a] - lo[a],
            (true, _) => hi[a] - x[a],
        };
        let nearest = (0..D)
            .flat_map(|a| [gap(a, 0), gap(a, 1)])
            .fold(f64::INFINITY, f64::min);
        if nearest > thickness {
            continue;
        }
        // Per axis the nearer face (the upper one where a box an odd number of cells
        // thick puts a point midway), then every axis whose face is the nearest.
        let mut n = Vector::<D>::zeros();
        for a in 0..D {
            let (d, sign) = if gap(a, 0) < gap(a, 1) {
                (gap(a, 0), -1.0)
            } else {
                (gap(a, 1), 1.0)
            };
            if d <= nearest + tie {
                n[a] = sign;
            }
        }
        walls.push(x, Vector::zeros(), rho0, 0.0, rho0 * dx.powi(D as i32));
        let last = walls.len() - 1;
        walls.vectors[k].1[last] = n / n.norm();
        added += 1;
    }
    added
}

/// Number of wall layers that fill a kernel support of `support` (absolute length) at spacing `dx`.
pub fn layers_for_support(support: f64, dx: f64) -> usize {
    (support / dx - 1e-9).ceil().max(1.0) as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_lattice_counts_and_spacing() {
        let p = lattice_box(Vector::<2>::zeros(), Vector::<2>::new(1.0, 0.5), 0.1);
        assert_eq!(p.len(), 50);
        assert!((p[0] - Vector::<2>::new(0.05, 0.05)).norm() < 1e-12);
        let p3 = lattice_box(Vector::<3>::zeros(), Vector::<3>::from_element(1.0), 0.25);
        assert_eq!(p3.len(), 64);
    }

    #[test]
    fn sphere_lattice_is_symmetric_and_inside() {
        let c = Vector::<2>::new(0.3, -0.2);
        let p = lattice_sphere(c, 1.0, 0.02);
        let area = p.len() as f64 * 0.02 * 0.02;
        // Lattice-point count of a disc: error of order perimeter x dx / 10.
        assert!(
            (area - std::f64::consts::PI).abs() < 0.01 * std::f64::consts::PI,
            "area {area}"
        );
        let sx: f64 = p.iter().map(|q| q[0] - c[0]).sum();
        assert!(sx.abs() < 1e-9);
        assert!(p.iter().all(|q| (q - c).norm() < 1.0));
    }

    #[test]
    fn polygon_fill_matches_area() {
        // Right triangle of area 0.5.
        let tri = [
            Vector::<2>::new(0.0, 0.0),
            Vector::<2>::new(1.0, 0.0),
            Vector::<2>::new(0.0, 1.0),
        ];
        let p = lattice_polygon(&tri, 0.01);
        let area = p.len() as f64 * 1e-4;
        assert!((area - 0.5).abs() < 0.01, "area {area}");
    }

    #[test]
    fn a_3d_open_tank_has_five_walled_sides_with_normals_into_the_box() {
        let (dx, layers) = (0.1, 3);
        let t = OpenTank::<3>::new(1.0, 0.5, dx, 1000.0, layers);
        // Floor: 3 layers x 16 x 16; four sides, 5 rows high: 2 x (16 + 10) x 3 x 5.
        assert_eq!(t.walls.len(), 3 * 16 * 16 + 2 * (16 + 10) * 3 * 5);
        assert!(t.walls.x.iter().all(|p| p[2] < 0.5));
        assert!((t.domain_min - Vector::<3>::from_element(-0.3)).norm() < 1e-12);
        assert!((t.domain_max - Vector::<3>::new(1.3, 1.3, 0.5)).norm() < 1e-12);
        let normals = t.walls.vector(WALL_NORMAL).unwrap();
        let (lo, hi) = (Vector::<3>::zeros(), Vector::<3>::new(1.0, 1.0, 0.5));
        for (x, n) in t.walls.x.iter().zip(normals) {
            assert!((n.norm() - 1.0).abs() < 1e-12);
            // One spacing along the normal is nearer the box (or in it).
            let gap = |y: &Vector<3>| (y - y.sup(&lo).inf(&hi)).norm();
            assert!(gap(&(x + n * dx)) < gap(x), "{x:?} {n:?}");
        }
        // A floor particle under the middle points straight up; a bottom corner diagonally.
        let k = t
            .walls
            .x
            .iter()
            .position(|p| (p - Vector::<3>::new(0.55, 0.55, -0.05)).norm() < 1e-9)
            .unwrap();
        assert!((normals[k] - Vector::<3>::new(0.0, 0.0, 1.0)).norm() < 1e-12);
        let c = t
            .walls
            .x
            .iter()
            .position(|p| (p - Vector::<3>::new(-0.05, -0.05, -0.05)).norm() < 1e-9)
            .unwrap();
        assert!((normals[c] - Vector::<3>::from_element(1.0 / 3f64.sqrt())).norm() < 1e-12);
    }

    #[test]
    fn a_box_obstacle_on_the_floor_is_walls_near_its_exposed_faces_with_outward_normals() {
        // A 1 x 0.6 x 0.4 block standing on the floor, dx = 0.1, 2 layers: its bottom face is
        // not exposed, so the points 2 spacings or less from a side or the top are walls.
        let (lo, hi, dx) = (
            Vector::<3>::new(1.0, 0.2, 0.0),
            Vector::<3>::new(2.0, 0.8, 0.4),
            0.1,
        );
        let mut exposed = [[true, true]; 3];
        exposed[2][0] = false;
        let mut walls = ParticleSet::<3>::new();
        let n = add_box_obstacle(&mut walls, &lo, &hi, dx, 1000.0, 2, exposed);
        // 10 x 6 x 4 cells; the interior core more than 2 spacings from the sides and the
        // top is 6 x 2 x 2 (its z runs from the floor to 0.2).
        assert_eq!(n, 10 * 6 * 4 - 6 * 2 * 2);
        assert_eq!(walls.len(), n);
        assert!((walls.m[0] - 1000.0 * 1e-3).abs() < 1e-12);
        let normals = walls.vector(WALL_NORMAL).unwrap();
        let at = |p: Vector<3>| {
            walls
                .x
                .iter()
                .position(|x| (x - p).norm() < 1e-9)
                .unwrap_or_else(|| panic!("no wall particle at {p:?}"))
        };
        // The middle of the front face (x = 2) points along +x; of the top, +z; the top
        // front edge diagonally; a point near the floor by a side points out of that side,
        // never down.
        assert!(
            (normals[at(Vector::<3>::new(1.95, 0.45, 0.15))] - Vector::<3>::x()).norm() < 1e-12
        );
        assert!(
            (normals[at(Vector::<3>::new(1.45, 0.45, 0.35))] - Vector::<3>::z()).norm() < 1e-12
        );
        let edge = Vector::<3>::new(1.0, 0.0, 1.0) / 2f64.sqrt();
        assert!((normals[at(Vector::<3>::new(1.95, 0.45, 0.35))] - edge).norm() < 1e-12);
        assert!(
            (normals[at(Vector::<3>::new(1.05, 0.45, 0.05))] + Vector::<3>::x()).norm() < 1e-12
        );
        for (x, n) in walls.x.iter().zip(normals) {
            assert!((n.norm() - 1.0).abs() < 1e-12);
            assert!(n[2] >= 0.0, "{x:?} points into the floor");
            // Stepping out along the normal leaves the box within the wall thickness.
            let out = x + n * (2.0 * dx * 3f64.sqrt());
            assert!(
                (0..3).any(|a| out[a] < lo[a] || out[a] > hi[a]),
                "{x:?} {n:?}"
            );
        }
        // Adding to a set that has normals keeps them.
        let before = walls.len();
        add_box_obstacle(&mut walls, &lo, &hi, dx, 1000.0, 1, exposed);
        assert_eq!(walls.vector(WALL_NORMAL).unwrap().len(), walls.len());
        assert!(walls.len() > before);
    }

    #[test]
    fn wall_layers_open_top() {
        let dx = 0.1;
        let w = wall_layers_box(
            Vector::<2>::zeros(),
            Vector::<2>::new(1.0, 1.0),
            dx,
            3,
            [[true, true], [true, false]],
        );
        // Bottom: 3 layers x (10 + 6) ; sides: 2 x 3 x 10.
        assert_eq!(w.len(), 3 * 16 + 2 * 3 * 10);
        assert!(w.iter().all(|p| p[1] < 1.0));
        assert!(w.iter().any(|p| p[0] < 0.0 && p[1] < 0.0));
        assert_eq!(layers_for_support(0.26, 0.1), 3);
        assert_eq!(layers_for_support(0.3, 0.1), 3);
    }
}
