//! Free-surface detection, two ways:
//!
//! - the smallest eigenvalue of the moment matrix `M_i = -sum_j V_j grad W_ij x_ij^T`
//!   (Marrone, Colagrossi, Le Touzé & Graziani 2010): 1 inside, about 1/2 at a flat surface;
//!   below [`LAMBDA_SURFACE`] a particle is on the surface, below [`LAMBDA_NEAR`] near it
//!   ([`min_eigenvalue`]);
//! - the position divergence `div r_i = -sum_j V_j F_ij r^2` (Lee, Moulinec, Xu, Violeau,
//!   Laurence & Stansby 2008): `D` inside, about `D/2` at the surface, with the outward normal
//!   from the kernel-gradient sum ([`position_divergence`]);
//! - a threshold on the position divergence, and where the support is cut but the threshold
//!   is not reached, Marrone et al. (2010)'s scan of an umbrella-shaped region outside the
//!   particle along its normal: empty, the particle is on the surface
//!   ([`scan_region_is_empty`], [`mark_free_surface`]).

use crate::kernel::{Kernel, KernelShape};
use crate::neighbours::{par_gather, CellList};
use crate::particles::Vector;
use crate::terms::gradient::Mat;

/// Below this smallest moment eigenvalue a particle is on the free surface (Marrone et al.
/// 2010).
pub const LAMBDA_SURFACE: f64 = 0.55;
/// Below this smallest moment eigenvalue a particle is near the free surface (its support is
/// cut): Marrone et al. (2010) take 0.9... 0.95; 0.9 here.
pub const LAMBDA_NEAR: f64 = 0.9;

/// Smallest eigenvalue of the symmetric part of a matrix: closed form in 1D and 2D, cyclic
/// Jacobi rotations above.
pub fn min_eigenvalue<const D: usize>(m: &Mat<D>) -> f64 {
    match D {
        1 => m[(0, 0)],
        2 => {
            let (a, b, d) = (m[(0, 0)], 0.5 * (m[(0, 1)] + m[(1, 0)]), m[(1, 1)]);
            let tr = 0.5 * (a + d);
            let det = a * d - b * b;
            tr - (tr * tr - det).max(0.0).sqrt()
        }
        _ => {
            // Cyclic Jacobi rotations on the symmetric part (converges in a few sweeps).
            let mut a = (m + m.transpose()) * 0.5;
            for _ in 0..8 {
                let mut off = 0.0;
                for p in 0..D {
                    for q in p + 1..D {
                        let apq = a[(p, q)];
                        off += apq * apq;
                        if apq.abs() < 1e-300 {
                            continue;
                        }
                        let theta = 0.5 * (a[(q, q)] - a[(p, p)]) / apq;
                        let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                        let t = if theta == 0.0 { 1.0 } else { t };
                        let c = 1.0 / (t * t + 1.0).sqrt();
                        let sn = t * c;
                        let mut rot = Mat::<D>::identity();
                        rot[(p, p)] = c;
                        rot[(q, q)] = c;
                        rot[(p, q)] = sn;
                        rot[(q, p)] = -sn;
                        a = rot.transpose() * a * rot;
                    }
                }
                if off < 1e-30 {
                    break;
                }
            }
            (0..D).map(|k| a[(k, k)]).fold(f64::INFINITY, f64::min)
        }
    }
}

/// The position divergence of a particle and its outward normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceIndicator<const D: usize> {
    /// Position divergence `div r` (`D` inside a full support).
    pub div_r: f64,
    /// Outward unit normal where the support is cut (`div_r` below [`NEAR_FRACTION`] of `D`),
    /// zero inside.
    pub normal: Vector<D>,
}

impl<const D: usize> Default for SurfaceIndicator<D> {
    fn default() -> Self {
        Self {
            div_r: D as f64,
            normal: Vector::zeros(),
        }
    }
}

/// Fraction of `D` below which the position divergence marks a cut support (near the surface).
pub const NEAR_FRACTION: f64 = 0.95;

/// Position divergence and outward normal of every fluid particle, summed over the fluid and
/// (possibly empty) wall neighbours (Lee et al. 2008).
#[allow(clippy::too_many_arguments)]
pub fn position_divergence<K: KernelShape, const D: usize>(
    kernel: &Kernel<K, D>,
    fluid_x: &[Vector<D>],
    fluid_vol: &[f64],
    fluid_list: &CellList<D>,
    wall_x: &[Vector<D>],
    wall_vol: &[f64],
    wall_list: &CellList<D>,
    out: &mut [SurfaceIndicator<D>],
) {
    let k = kernel;
    let support = k.support();
    par_gather(out, |i, out| {
        let xi = fluid_x[i];
        let pair = |(dr, c): (f64, Vector<D>), vol: f64, d: Vector<D>, r: f64| {
            if r <= 0.0 {
                return (dr, c);
            }
            let fr = k.f_ij(r);
            (dr - vol * fr * r * r, c + d * (vol * fr))
        };
        let mut acc = fluid_list.fold_neighbours(
            &xi,
            fluid_x,
            support,
            (0.0, Vector::zeros()),
            |a, j, d, r| pair(a, fluid_vol[j], d, r),
        );
        if !wall_x.is_empty() {
            acc = wall_list.fold_neighbours(&xi, wall_x, support, acc, |a, j, d, r| {
                pair(a, wall_vol[j], d, r)
            });
        }
        let (div_r, c) = acc;
        let cn = c.norm();
        // Outward: the kernel-gradient sum points into the fluid.
        let normal = if div_r < NEAR_FRACTION * D as f64 && cn > 0.0 {
            -c / cn
        } else {
            Vector::zeros()
        };
        *out = SurfaceIndicator { div_r, normal };
    });
}

/// The walls as the scan test sees them: positions, their cell list and their unit normals
/// into the fluid (zero where unknown).
#[derive(Clone, Copy)]
pub struct ScanWalls<'a, const D: usize> {
    /// Wall positions.
    pub x: &'a [Vector<D>],
    /// Cell list of the walls.
    pub list: &'a CellList<D>,
    /// Unit normals into the fluid (zero where unknown: such a wall particle is not counted).
    pub normals: &'a [Vector<D>],
}

/// A wall particle fills the scan region of a particle whose outward normal `n` points into
/// it: `n . n_w` below this (the normal within 60 degrees of the wall's inward normal
/// reversed). A wall beside the particle (`n` along the wall, as at the corner where the
/// free surface meets a side wall rising above it) leaves its region open to the air.
pub const WALL_FACING: f64 = -0.5;

/// Whether `x_j` lies in the scan region of the particle at `xi` with outward unit `normal`
/// (`d = xi - x_j`, `r = |d|`).
#[inline]
fn in_scan_region<const D: usize>(normal: &Vector<D>, h: f64, d: &Vector<D>, r: f64) -> bool {
    // `x_j - T = -d - h n`.
    let to_t = -d - normal * h;
    if r >= std::f64::consts::SQRT_2 * h {
        to_t.norm() < h
    } else {
        let a = to_t.dot(normal);
        a.abs() + (to_t - normal * a).norm() < h
    }
}

/// Marrone et al. (2010)'s scan test: whether no fluid neighbour lies in the region outside
/// particle `xi` along its outward unit `normal`, that is (with `T = xi + h n`) no neighbour
/// `j` with `|x_j - xi| >= sqrt(2) h` and `|x_j - T| < h`, nor one closer than `sqrt(2) h` in
/// the cone about `T`: `|n . (x_j - T)| + |(x_j - T)_tangential| < h` (a square turned by 45
/// degrees in 2D). `h` is the kernel's smoothing length; the region lies within `2 h`.
/// With `walls`, a wall particle in the region that the normal points into
/// (`n . n_w <` [`WALL_FACING`]) fills it too: a particle beside a wall whose disordered
/// neighbourhood tilts its normal into the wall is not on a free surface (measured:
/// dam-break-impact at N = 40, dozens of particles of the first row under 0.2-0.4 m of water
/// marked as surface, their pressure set to zero, from the start of the run).
pub fn scan_region_is_empty<K: KernelShape, const D: usize>(
    kernel: &Kernel<K, D>,
    xi: &Vector<D>,
    normal: &Vector<D>,
    fluid_x: &[Vector<D>],
    fluid_list: &CellList<D>,
    walls: Option<ScanWalls<'_, D>>,
) -> bool {
    !fluid_in_scan_region(kernel, xi, normal, fluid_x, fluid_list)
        && !walls.is_some_and(|w| wall_fills_scan_region(kernel, xi, normal, w))
}

/// Whether a fluid particle lies in the scan region of the particle at `xi`.
fn fluid_in_scan_region<K: KernelShape, const D: usize>(
    kernel: &Kernel<K, D>,
    xi: &Vector<D>,
    normal: &Vector<D>,
    fluid_x: &[Vector<D>],
    fluid_list: &CellList<D>,
) -> bool {
    let h = kernel.h;
    let radius = (2.0 * h).min(kernel.support());
    fluid_list.fold_neighbours(xi, fluid_x, radius, false, |found, _, d, r| {
        found || (r > 0.0 && in_scan_region(normal, h, &d, r))
    })
}

/// Whether a wall particle that the normal points into lies in the scan region of the
/// particle at `xi` (`n . n_w <` [`WALL_FACING`]): the support is cut by a gap at a wall, not
/// by a free surface.
pub fn wall_fills_scan_region<K: KernelShape, const D: usize>(
    kernel: &Kernel<K, D>,
    xi: &Vector<D>,
    normal: &Vector<D>,
    walls: ScanWalls<'_, D>,
) -> bool {
    let h = kernel.h;
    let radius = (2.0 * h).min(kernel.support());
    walls
        .list
        .fold_neighbours(xi, walls.x, radius, false, |found, j, d, r| {
            found
                || (r > 0.0
                    && normal.dot(&walls.normals[j]) < WALL_FACING
                    && in_scan_region(normal, h, &d, r))
        })
}

/// Marks the free-surface particles: where `div r` is below `threshold` times `D` (Lee et al.
/// 2008), and also where it is below [`NEAR_FRACTION`] of `D` (a cut support) and the scan
/// region outside the particle is empty (Marrone et al. 2010; walls that the normal points
/// into fill it, [`scan_region_is_empty`]). The threshold alone misses a
/// jittered corner whose walls fill part of the missing support; the scan alone (as Marrone
/// et al. use it, to filter the threshold's set) leaves a particle whose support is cut but
/// whose scan region holds one protruding neighbour inside the fluid, and a projection method
/// needs the surface condition wherever the support is cut that much.
pub fn mark_free_surface<K: KernelShape, const D: usize>(
    kernel: &Kernel<K, D>,
    threshold: f64,
    indicator: &[SurfaceIndicator<D>],
    fluid_x: &[Vector<D>],
    fluid_list: &CellList<D>,
    walls: Option<ScanWalls<'_, D>>,
    out: &mut [bool],
) {
    let threshold = threshold * D as f64;
    par_gather(out, |i, out| {
        let s = &indicator[i];
        *out = s.div_r < threshold
            || (s.normal != Vector::<D>::zeros()
                && scan_region_is_empty(
                    kernel,
                    &fluid_x[i],
                    &s.normal,
                    fluid_x,
                    fluid_list,
                    walls,
                ));
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::lattice_box;
    use crate::kernel::WendlandC2;
    use crate::terms::testing::lattice;

    #[test]
    fn smallest_eigenvalues_of_known_matrices() {
        let m2 = Mat::<2>::new(2.0, 1.0, 1.0, 2.0);
        assert!((min_eigenvalue(&m2) - 1.0).abs() < 1e-14);
        let m3 = Mat::<3>::new(4.0, 1.0, 0.0, 1.0, 4.0, 0.0, 0.0, 0.0, 0.5);
        assert!((min_eigenvalue(&m3) - 0.5).abs() < 1e-12);
        let m3b = Mat::<3>::new(2.0, -1.0, 0.0, -1.0, 2.0, -1.0, 0.0, -1.0, 2.0);
        let exact = 2.0 - 2f64.sqrt();
        assert!((min_eigenvalue(&m3b) - exact).abs() < 1e-12);
        assert_eq!(
            min_eigenvalue(&nalgebra::SMatrix::<f64, 1, 1>::new(0.3)),
            0.3
        );
    }

    #[test]
    fn position_divergence_is_d_inside_and_about_half_at_the_surface_with_outward_normals() {
        // A block of fluid [0, 1] x [0, 0.5]: the top row is a free surface.
        let dx = 0.02;
        let k = Kernel::<WendlandC2, 2>::new(1.5 * dx);
        let (lo, hi) = (Vector::<2>::zeros(), Vector::<2>::new(1.0, 0.5));
        let (xs, vol, list) = lattice(lo, hi, dx, &k, (lo, Vector::<2>::new(1.0, 1.0)));
        let mut out = vec![SurfaceIndicator::default(); xs.len()];
        position_divergence(&k, &xs, &vol, &list, &[], &[], &list, &mut out);
        for (x, s) in xs.iter().zip(&out) {
            let inner = x[0] > 0.1 && x[0] < 0.9;
            if inner && x[1] > 0.1 && x[1] < 0.4 {
                assert!((s.div_r - 2.0).abs() < 0.03, "inside {x:?}: {}", s.div_r);
                assert_eq!(s.normal, Vector::<2>::zeros());
            }
            if inner && x[1] > 0.5 - dx {
                assert!(s.div_r > 0.8 && s.div_r < 1.4, "surface {x:?}: {}", s.div_r);
                assert!(
                    (s.normal - Vector::<2>::new(0.0, 1.0)).norm() < 1e-9,
                    "{:?}",
                    s.normal
                );
            }
        }
    }

    /// `lattice_x` jittered uniformly within +-`jitter` dx / 2 a coordinate (a fixed LCG).
    fn jittered<const D: usize>(
        lattice_x: &[Vector<D>],
        jitter: f64,
        dx: f64,
        seed: &mut u64,
    ) -> Vec<Vector<D>> {
        let mut uniform = || {
            *seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (*seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        lattice_x
            .iter()
            .map(|x| {
                let mut d = Vector::<D>::zeros();
                for a in 0..D {
                    d[a] = uniform();
                }
                x + d * (jitter * dx)
            })
            .collect()
    }

    /// The position divergence and the marked surface (threshold 0.75 D) of fluid `xs` with
    /// walls `walls`, all of volume `vol`.
    fn detect<const D: usize>(
        k: &Kernel<WendlandC2, D>,
        domain: (Vector<D>, Vector<D>),
        xs: &[Vector<D>],
        walls: &[Vector<D>],
        vol: f64,
    ) -> (Vec<SurfaceIndicator<D>>, Vec<bool>) {
        detect_with(k, domain, xs, walls, vol, true)
    }

    /// [`detect`], the walls left out of the scan when `scan_walls` is false.
    fn detect_with<const D: usize>(
        k: &Kernel<WendlandC2, D>,
        domain: (Vector<D>, Vector<D>),
        xs: &[Vector<D>],
        walls: &[Vector<D>],
        vol: f64,
        scan_walls: bool,
    ) -> (Vec<SurfaceIndicator<D>>, Vec<bool>) {
        let spec =
            crate::neighbours::GridSpec::new(domain.0, domain.1, k.support(), [false; D]).unwrap();
        let mut list = CellList::new(spec.clone());
        list.build(xs);
        let mut wall_list = CellList::new(spec);
        wall_list.build(walls);
        let (fluid_vol, wall_vol) = (vec![vol; xs.len()], vec![vol; walls.len()]);
        let mut ind = vec![SurfaceIndicator::default(); xs.len()];
        position_divergence(
            k, xs, &fluid_vol, &list, walls, &wall_vol, &wall_list, &mut ind,
        );
        // The tanks' walls stand outside [0, 0.6] on the horizontal axes and below 0 on the
        // vertical one; their normals as a scene built from boxes carries them.
        let box_lo = Vector::<D>::zeros();
        let mut box_hi = Vector::<D>::from_element(0.6);
        box_hi[D - 1] = 1e3;
        let normals: Vec<Vector<D>> = walls
            .iter()
            .map(|w| crate::geometry::box_wall_normal(w, &box_lo, &box_hi))
            .collect();
        let scan_walls_set = ScanWalls {
            x: walls,
            list: &wall_list,
            normals: &normals,
        };
        let mut marked = vec![false; xs.len()];
        let scan_walls = scan_walls.then_some(scan_walls_set);
        mark_free_surface(k, 0.75, &ind, xs, &list, scan_walls, &mut marked);
        (ind, marked)
    }

    #[test]
    fn the_scan_marks_the_outer_ring_of_a_block_and_nothing_inside_even_jittered() {
        // A free block [0, 0.6] x [0, 0.4]: its outer ring of particles is the surface.
        let dx = 0.02;
        let k = Kernel::<WendlandC2, 2>::new(1.5 * dx);
        let (lo, hi) = (Vector::<2>::zeros(), Vector::<2>::new(0.6, 0.4));
        let domain = (Vector::<2>::new(-0.2, -0.2), Vector::<2>::new(0.8, 0.6));
        let (lattice_x, _, _) = lattice(lo, hi, dx, &k, domain);
        let ring = |x: &Vector<2>| x[0] < dx || x[1] < dx || x[0] > hi[0] - dx || x[1] > hi[1] - dx;
        let mut seed = 12345_u64;
        for jitter in [0.0, 0.1, 0.3] {
            let xs = jittered(&lattice_x, jitter, dx, &mut seed);
            let (ind, marked) = detect(&k, domain, &xs, &[], dx * dx);
            for (i, x) in lattice_x.iter().enumerate() {
                assert_eq!(
                    marked[i],
                    ring(x),
                    "jitter {jitter}, lattice site {x:?}: div r {}",
                    ind[i].div_r
                );
            }
        }
    }

    /// Water [0, 0.6] x [0, 0.4] on a lattice of spacing 0.02 in a tank of three wall layers
    /// whose sides rise to 0.6.
    struct WalledTank {
        dx: f64,
        kernel: Kernel<WendlandC2, 2>,
        hi: Vector<2>,
        domain: (Vector<2>, Vector<2>),
        lattice_x: Vec<Vector<2>>,
        walls: Vec<Vector<2>>,
    }

    impl WalledTank {
        fn new() -> Self {
            let dx = 0.02;
            let kernel = Kernel::<WendlandC2, 2>::new(1.5 * dx);
            let (lo, hi) = (Vector::<2>::zeros(), Vector::<2>::new(0.6, 0.4));
            let domain = (Vector::<2>::new(-0.2, -0.2), Vector::<2>::new(0.8, 0.8));
            let (lattice_x, _, _) = lattice(lo, hi, dx, &kernel, domain);
            let t = 3.0 * dx;
            let walls = lattice_box(Vector::<2>::new(-t, -t), Vector::<2>::new(0.6 + t, 0.6), dx)
                .into_iter()
                .filter(|x| x[0] < 0.0 || x[0] > 0.6 || x[1] < 0.0)
                .collect();
            WalledTank {
                dx,
                kernel,
                hi,
                domain,
                lattice_x,
                walls,
            }
        }
    }

    #[test]
    fn in_a_walled_tank_the_scan_marks_the_top_row_and_its_jittered_corners() {
        let tank = WalledTank::new();
        let (dx, k, hi, domain) = (tank.dx, &tank.kernel, tank.hi, tank.domain);
        let (lattice_x, walls) = (&tank.lattice_x, &tank.walls);
        let top = |x: &Vector<2>| x[1] > hi[1] - dx;
        let mut seed = 777_u64;
        let mut threshold_wrong = 0;
        for jitter in [0.0, 0.1, 0.2, 0.3] {
            let xs = jittered(lattice_x, jitter, dx, &mut seed);
            let (ind, marked) = detect(k, domain, &xs, walls, dx * dx);
            for (i, x) in lattice_x.iter().enumerate() {
                assert_eq!(
                    marked[i],
                    top(x),
                    "jitter {jitter}, site {x:?}: div r {}",
                    ind[i].div_r
                );
            }
            threshold_wrong += (0..xs.len())
                .filter(|&i| (ind[i].div_r < 1.5) != top(&lattice_x[i]))
                .count();
        }
        // What the scan is for: a threshold on div r alone (0.75 D) misses jittered top corners,
        // whose walls above the water fill part of the missing support (div r 1.50-1.54 there).
        assert!(threshold_wrong > 0);
    }

    #[test]
    fn water_lifted_off_the_floor_is_not_taken_for_a_free_surface_at_the_floor() {
        // The tank of the test above, the water lifted by 0.6 spacings: the first row's
        // support is cut (div r 1.62-1.76, below 0.95 D) and its normal points down, into the
        // floor, where no fluid lies. The floor fills that scan region; a scan of the fluid
        // alone marks the whole row (30 particles).
        let tank = WalledTank::new();
        let (dx, k, hi, domain) = (tank.dx, &tank.kernel, tank.hi, tank.domain);
        let (lattice_x, walls) = (&tank.lattice_x, &tank.walls);
        let mut xs = lattice_x.clone();
        let lifted: Vec<usize> = (0..xs.len()).filter(|&i| xs[i][1] < dx).collect();
        for x in &mut xs {
            x[1] += 0.6 * dx;
        }
        let (ind, marked) = detect(k, domain, &xs, walls, dx * dx);
        let (_, fluid_only) = detect_with(k, domain, &xs, walls, dx * dx, false);
        let top = |x: &Vector<2>| x[1] > hi[1] - dx;
        for (i, x) in lattice_x.iter().enumerate() {
            assert_eq!(marked[i], top(x), "site {x:?}: div r {}", ind[i].div_r);
        }
        // Without the walls in the scan the lifted particles are taken for a free surface.
        let wrong = lifted.iter().filter(|&&i| fluid_only[i]).count();
        assert_eq!(wrong, lifted.len());
        for &i in &lifted {
            assert!(ind[i].normal[1] < -0.9, "{:?}", ind[i].normal);
        }
    }

    #[test]
    fn in_3d_the_scan_marks_the_faces_of_a_cube_and_the_top_of_a_tank() {
        let dx = 0.03;
        let k = Kernel::<WendlandC2, 3>::new(1.5 * dx);
        let mut seed = 4242_u64;
        // A free cube [0, 0.3]^3 (1,000 particles): the particles of its six faces.
        let hi = Vector::<3>::from_element(0.3);
        let domain = (
            Vector::<3>::from_element(-0.2),
            Vector::<3>::from_element(0.5),
        );
        let (cube, _, _) = lattice(Vector::<3>::zeros(), hi, dx, &k, domain);
        let face = |x: &Vector<3>| (0..3).any(|a| x[a] < dx || x[a] > hi[a] - dx);
        for jitter in [0.0, 0.1] {
            let xs = jittered(&cube, jitter, dx, &mut seed);
            let (ind, marked) = detect(&k, domain, &xs, &[], dx.powi(3));
            for (i, x) in cube.iter().enumerate() {
                assert_eq!(
                    marked[i],
                    face(x),
                    "cube, jitter {jitter}, {x:?}: div r {}",
                    ind[i].div_r
                );
            }
        }
        // Water [0, 0.6]^2 x [0, 0.24] in a tank of three wall layers whose sides rise to
        // 0.45: the top layer only, not the water along the walls and the floor.
        let (water_hi, t) = (Vector::<3>::new(0.6, 0.6, 0.24), 3.0 * dx);
        let domain = (
            Vector::<3>::from_element(-0.2),
            Vector::<3>::new(0.8, 0.8, 0.6),
        );
        let (water, _, _) = lattice(Vector::<3>::zeros(), water_hi, dx, &k, domain);
        let walls: Vec<Vector<3>> = lattice_box(
            Vector::<3>::from_element(-t),
            Vector::<3>::new(0.6 + t, 0.6 + t, 0.45),
            dx,
        )
        .into_iter()
        .filter(|x| x[0] < 0.0 || x[0] > 0.6 || x[1] < 0.0 || x[1] > 0.6 || x[2] < 0.0)
        .collect();
        for jitter in [0.0, 0.1] {
            let xs = jittered(&water, jitter, dx, &mut seed);
            let (ind, marked) = detect(&k, domain, &xs, &walls, dx.powi(3));
            for (i, x) in water.iter().enumerate() {
                let top = x[2] > water_hi[2] - dx;
                assert_eq!(
                    marked[i], top,
                    "tank, jitter {jitter}, {x:?}: div r {}",
                    ind[i].div_r
                );
            }
        }
    }
}
