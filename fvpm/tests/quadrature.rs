//! Tests of the quadrature geometry: exact antisymmetry, volumes, convergence of the
//! conservation residual, convergence to the exact top-hat with a mollified top-hat.

mod common;

use common::*;
use fvpm::{
    Domain, FreeSurface, InterfaceGeometry, InterfaceVectors, KernelSupport, MollifiedTopHat,
    Quadrature, SupportShape, Supports,
};
use sph_core::kernel::WendlandC2;

fn quadrature<S: SupportShape<2>>(
    shape: S,
    resolution: usize,
    domain: &Domain<2>,
    x: &[V2],
    radius: &[f64],
) -> InterfaceVectors<2> {
    let mut g = InterfaceVectors::new();
    Quadrature::new(shape, resolution)
        .compute(domain, Supports { x, radius }, &mut g)
        .unwrap();
    g
}

#[test]
fn antisymmetric_and_volumes_partition_the_box() {
    let n = 12;
    for periodic in [true, false] {
        let domain = square(n, n, 1.0, periodic);
        let x = lattice(n, n, 1.0, 0.2, 21);
        let g = quadrature(
            KernelSupport(WendlandC2),
            4,
            &domain,
            &x,
            &vec![2.0; x.len()],
        );
        assert_antisymmetric(&g);
        let area: f64 = g.volume.iter().sum();
        println!(
            "periodic {periodic}: sum V - area {:.2e}",
            area - domain.measure()
        );
        assert!((area - domain.measure()).abs() < 1e-12 * domain.measure());
        assert!(g.beta_free.iter().all(|b| *b == V2::zeros()));
    }
}

/// The residual of `sum_j beta_ij + beta_i^b = 0` falls as the quadrature lattice is
/// refined (Wendland C2, R = 2 dx, 15% jitter), with equal and with different radii.
#[test]
fn conservation_residual_converges_with_the_resolution() {
    let n = 12;
    let x = lattice(n, n, 1.0, 0.15, 4);
    let mut rng = Lcg::new(8);
    let varied: Vec<f64> = x.iter().map(|_| 1.5 + 0.5 * rng.uniform()).collect();
    let equal = vec![2.0; x.len()];
    for (label, radius) in [("equal radii", &equal), ("radii 1.5-2.0", &varied)] {
        for periodic in [true, false] {
            let domain = square(n, n, 1.0, periodic);
            let mut previous = f64::INFINITY;
            println!("{label}, periodic {periodic}: resolution, max residual / max |beta|");
            for resolution in [2, 4, 8, 16] {
                let g = quadrature(KernelSupport(WendlandC2), resolution, &domain, &x, radius);
                let rel = max_residual(&g) / max_beta(&g);
                println!("  {resolution:3}  {rel:.3e}");
                // At least first order: the error halves with the lattice step.
                assert!(
                    rel < 0.5 * previous,
                    "resolution {resolution}: {rel} vs {previous}"
                );
                previous = rel;
            }
        }
    }
}

/// A mollified top-hat of edge width w (radius R, the step centred at R (1 - w / 2)),
/// integrated with 8 lattice cells across the edge, tends to the exact top-hat geometry as
/// w -> 0: compared with the exact top-hat of radius R (error O(w): the step's centre moves
/// with w) and of radius R (1 - w / 2). Walled box, R = 1.3 dx, on the regular lattice and
/// with a 5% jitter: no pair and no wall is near tangency there (the chord of two nearly
/// tangent circles changes like the square root of the gap, so near tangency the limit is
/// approached like sqrt(w) only).
#[test]
fn mollified_top_hat_converges_to_the_exact_top_hat() {
    // Halving w must at least nearly halve every error (first order; 0.5 plus a margin
    // for the pre-asymptotic range).
    for jitter in [0.0, 0.05] {
        converge_to_top_hat(jitter);
    }
}

/// Bound on error(w / 2) / error(w) for a first-order convergence.
const FIRST_ORDER_RATIO: f64 = 0.6;

fn converge_to_top_hat(jitter: f64) {
    let n = 6;
    let domain = square(n, n, 1.0, false);
    let x = lattice(n, n, 1.0, jitter, 17);
    let r = 1.3;
    let exact = |radius: f64| top_hat(&domain, &x, &vec![radius; x.len()]);
    // Errors over the union of both pair lists (a pair missing from one has beta = 0).
    let errors = |g: &InterfaceVectors<2>, e: &InterfaceVectors<2>| {
        let scale = max_beta(e);
        let mut e_beta: f64 = 0.0;
        for (a, b) in [(g, e), (e, g)] {
            for i in 0..a.len() {
                for k in a.pairs.row(i) {
                    let j = a.pairs.neighbour[k];
                    let row = b.pairs.row(i);
                    let other = match b.pairs.neighbour[row.clone()].binary_search(&j) {
                        Ok(p) => b.beta[row.start + p],
                        Err(_) => V2::zeros(),
                    };
                    e_beta = e_beta.max((a.beta[k] - other).norm() / scale);
                }
            }
        }
        let e_wall = max_difference(&g.beta_wall, &e.beta_wall) / scale;
        let e_vol = g
            .volume
            .iter()
            .zip(&e.volume)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max);
        [e_beta, e_wall, e_vol]
    };
    let at_r = exact(r);
    let mut previous = [[f64::INFINITY; 3]; 2];
    println!("jitter {jitter}");
    println!(
        "width, resolution | against R: max |beta_ij - exact|, max |beta_wall - exact| \
         (both / max |beta|), max |V - exact| (dx^2) | the same against R (1 - w/2)"
    );
    for width in [0.2, 0.1, 0.05] {
        let resolution = (8.0 / width) as usize;
        let radius = vec![r; x.len()];
        let g = quadrature(MollifiedTopHat { width }, resolution, &domain, &x, &radius);
        assert_eq!(g.pairs.neighbour, at_r.pairs.neighbour);
        let at_centre = exact(r * (1.0 - 0.5 * width));
        let e0 = errors(&g, &at_r);
        let e1 = errors(&g, &at_centre);
        println!(
            "  {width:5} {resolution:4} | {:.3e} {:.3e} {:.3e} | {:.3e} {:.3e} {:.3e}",
            e0[0], e0[1], e0[2], e1[0], e1[1], e1[2]
        );
        for (set, errs) in [e0, e1].into_iter().enumerate() {
            for (k, e) in errs.into_iter().enumerate() {
                let before = previous[set][k];
                assert!(
                    e < FIRST_ORDER_RATIO * before,
                    "jitter {jitter}, width {width}, reference {set}, measure {k}: {e} after {before}"
                );
                previous[set][k] = e;
            }
        }
    }
}

/// The quadrature volume is a smooth function of the positions (the lattice is fixed and
/// Wendland C2 is C2), and `dV_i/dt = sum_j (Gamma_ij . v_j - Gamma_ji . v_i)` is its exact
/// derivative: compare with a central difference, with walls and different radii.
#[test]
fn volume_rate_matches_a_finite_difference() {
    let n = 8;
    let domain = square(n, n, 1.0, false);
    let x = lattice(n, n, 1.0, 0.15, 31);
    let mut rng = Lcg::new(6);
    let radius: Vec<f64> = x.iter().map(|_| 1.5 + 0.5 * rng.uniform()).collect();
    let v: Vec<V2> = x
        .iter()
        .map(|_| V2::new(rng.symmetric(), rng.symmetric()))
        .collect();
    let shape = KernelSupport(WendlandC2);
    let g = quadrature(shape, 6, &domain, &x, &radius);
    let mut rate = vec![0.0; x.len()];
    g.volume_rate(&v, &mut rate);
    let eps = 1e-6;
    let shifted = |sign: f64| -> Vec<f64> {
        let y: Vec<V2> = x
            .iter()
            .zip(&v)
            .map(|(p, u)| p + u * (sign * eps))
            .collect();
        quadrature(shape, 6, &domain, &y, &radius).volume
    };
    let (plus, minus) = (shifted(1.0), shifted(-1.0));
    let worst = (0..x.len())
        .map(|i| ((plus[i] - minus[i]) / (2.0 * eps) - rate[i]).abs())
        .fold(0.0, f64::max);
    let scale = rate.iter().fold(0.0f64, |m, r| m.max(r.abs()));
    println!("dV/dt: max |finite difference - formula| {worst:.2e}, max |dV/dt| {scale:.2e}");
    assert!(scale > 0.05);
    assert!(worst < 1e-6 * scale);
}

type V3 = sph_core::Vector<3>;

/// The cell centres of the `n^3` lattice of unit spacing that `keep` accepts, each moved by
/// up to 15% per axis.
fn jittered_3d(n: usize, seed: u64, keep: impl Fn(&V3) -> bool) -> Vec<V3> {
    let mut rng = Lcg::new(seed);
    let mut x = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let p = V3::new(i as f64, j as f64, k as f64).add_scalar(0.5);
                let q = p + V3::from_fn(|_, _| 0.15 * rng.symmetric());
                if keep(&p) {
                    x.push(q);
                }
            }
        }
    }
    x
}

/// The Wendland C2 quadrature of supports of `radius` at `x` in `domain` at each of
/// `resolutions`: exact antisymmetry, the volumes summing to `fluid` to round-off, the
/// conservation residual (over the largest `|beta|`) at least halving with each refinement,
/// and `check` on each geometry; returns the last one.
fn converges<const D: usize>(
    domain: &Domain<D>,
    x: &[sph_core::Vector<D>],
    radius: f64,
    fluid: f64,
    resolutions: &[usize],
    mut check: impl FnMut(&InterfaceVectors<D>),
) -> InterfaceVectors<D> {
    let radius = vec![radius; x.len()];
    let mut previous = f64::INFINITY;
    let mut g = InterfaceVectors::<D>::new();
    println!("{D}D: resolution, max residual / max |beta|, sum V - volume");
    for &resolution in resolutions {
        Quadrature::new(KernelSupport(WendlandC2), resolution)
            .compute(domain, Supports { x, radius: &radius }, &mut g)
            .unwrap();
        assert_antisymmetric(&g);
        let rel = max_residual(&g) / max_beta(&g);
        let excess = g.volume.iter().sum::<f64>() - fluid;
        println!("  {resolution:3}  {rel:.3e}  {excess:.2e}");
        assert!(excess.abs() < 1e-12 * fluid, "sum V - volume {excess}");
        assert!(
            rel < 0.5 * previous,
            "resolution {resolution}: {rel} vs {previous}"
        );
        check(&g);
        previous = rel;
    }
    g
}

/// The quadrature in 3D (walled box, 5^3 particles jittered by 15%, R = 1.5 dx).
#[test]
fn three_dimensions() {
    let n = 5;
    let domain = Domain::<3>::new(V3::zeros(), V3::repeat(n as f64), [false; 3]).unwrap();
    let x = jittered_3d(n, 13, |_| true);
    converges(&domain, &x, 1.5, domain.measure(), &[2, 4, 8], |_| ());
}

/// A walled 6^3 box with a 2^3 block standing on its floor at x, y in [2, 4]: the volumes
/// sum to the fluid's, the residual converges as in the box, the floor under the block is no
/// face (the walls' vectors add up to the block's top, 4 along +z) and the block's faces add
/// up to its top, 4 along -z (the normal out of the fluid).
#[test]
fn three_dimensions_with_a_block() {
    let n = 6;
    let (lo, hi) = (V3::new(2.0, 2.0, 0.0), V3::new(4.0, 4.0, 2.0));
    let block = fvpm::Obstacle { min: lo, max: hi };
    let domain = Domain::<3>::new(V3::zeros(), V3::repeat(n as f64), [false; 3])
        .unwrap()
        .with_obstacles(vec![block])
        .unwrap();
    let x = jittered_3d(n, 13, |p| !block.holds(p, 0.0));
    let g = converges(&domain, &x, 1.5, domain.measure() - 8.0, &[2, 4, 8], |_| ());
    let walls = g.beta_wall.iter().fold(V3::zeros(), |s, b| s + b);
    let solid = g.beta_obstacle.iter().fold(V3::zeros(), |s, b| s + b);
    println!("walls {walls:?} block {solid:?}");
    assert!((walls - V3::new(0.0, 0.0, 4.0)).norm() < 1e-11, "{walls:?}");
    assert!(
        (solid - V3::new(0.0, 0.0, -4.0)).norm() < 1e-11,
        "{solid:?}"
    );
}

fn quadrature_with<const D: usize>(
    resolution: usize,
    mode: FreeSurface,
    domain: &Domain<D>,
    x: &[sph_core::Vector<D>],
    radius: &[f64],
) -> InterfaceVectors<D> {
    let mut g = InterfaceVectors::new();
    Quadrature::new(KernelSupport(WendlandC2), resolution)
        .with_free_surface(mode)
        .compute(domain, Supports { x, radius }, &mut g)
        .unwrap();
    g
}

/// The free-surface vectors of the quadrature (a jittered blob in a large box, so that the
/// supports leave uncovered arcs). `Arcs` converge to the exact ones of the top-hat geometry:
/// both are the integral of the normal over the uncovered arcs, which depend on the union of
/// the supports only. `Closed` takes the vector that closes the conservation law wherever
/// a point of a support's sphere is uncovered (the particles whose arcs are not zero): the
/// law holds to round-off there, and the residual left at the
/// covered particles falls with the resolution. Without free-surface vectors the blob's
/// edge keeps a residual of order one.
#[test]
fn free_surface_vectors_converge_to_the_exact_arcs_and_close_the_law() {
    let domain = square(20, 20, 1.0, false);
    let x: Vec<V2> = lattice(6, 6, 1.0, 0.15, 5)
        .into_iter()
        .map(|p| p + V2::new(7.0, 7.0))
        .collect();
    let radius = vec![1.3; x.len()];
    let exact = top_hat(&domain, &x, &radius);
    let scale = max_beta(&exact);
    let plain = quadrature(KernelSupport(WendlandC2), 8, &domain, &x, &radius);
    let open_residual = max_residual(&plain) / scale;
    println!("without beta_f: residual / max |beta| {open_residual:.3e}");
    assert!(open_residual > 0.1);
    let (mut last_error, mut last_residual) = (f64::INFINITY, f64::INFINITY);
    println!(
        "resolution | arcs: max |beta_f - exact|, max residual | closed: residual at the \
         surface, elsewhere (all / max |beta|)"
    );
    for resolution in [4, 16, 64] {
        let arcs = quadrature_with(resolution, FreeSurface::Arcs, &domain, &x, &radius);
        let error = max_difference(&arcs.beta_free, &exact.beta_free) / scale;
        let closed = quadrature_with(resolution, FreeSurface::Closed, &domain, &x, &radius);
        let (mut at_surface, mut covered) = (0.0f64, 0.0f64);
        for i in 0..closed.len() {
            let r = closed.conservation_residual(i).norm() / scale;
            if arcs.beta_free[i] != V2::zeros() {
                assert!(closed.beta_free[i] != V2::zeros());
                at_surface = at_surface.max(r);
            } else {
                assert_eq!(closed.beta_free[i], V2::zeros());
                covered = covered.max(r);
            }
        }
        println!(
            "  {resolution:3} | {error:.3e} {:.3e} | {at_surface:.1e} {covered:.3e}",
            max_residual(&arcs) / scale
        );
        assert!(
            error < 0.5 * last_error,
            "{resolution}: {error} after {last_error}"
        );
        assert!(at_surface < 1e-13, "{resolution}: {at_surface}");
        assert!(
            covered < 0.5 * last_residual,
            "{resolution}: {covered} after {last_residual}"
        );
        (last_error, last_residual) = (error, covered);
    }
    assert!(last_error < 0.02, "{last_error}");
}

/// Two spheres of radius r at distance d in 3D: the part of one sphere inside the other is
/// the cap of half-angle a (cos a = d / 2r), whose normal integrates to pi r^2 sin^2 a along
/// the axis, so the free-surface vector (`Arcs`) is minus that; an isolated sphere has none
/// (the rule integrates the normal to zero). `Closed` closes the conservation law.
#[test]
fn free_surface_vector_of_two_spheres_is_minus_their_cap() {
    type V3 = sph_core::Vector<3>;
    let domain = Domain::<3>::new(V3::zeros(), V3::repeat(10.0), [false; 3]).unwrap();
    let (r, d) = (1.0, 1.2);
    let x = vec![
        V3::new(4.0, 5.0, 5.0),
        V3::new(4.0 + d, 5.0, 5.0),
        V3::repeat(8.0),
    ];
    let radius = vec![r; 3];
    let sin2 = 1.0 - (d / (2.0 * r)).powi(2);
    let cap = std::f64::consts::PI * r * r * sin2;
    let mut last = f64::INFINITY;
    println!("resolution | arcs: beta_f(1) x / cap, residual / cap | closed: residual / cap");
    for resolution in [4, 16, 64] {
        let arcs = quadrature_with(resolution, FreeSurface::Arcs, &domain, &x, &radius);
        assert!(arcs.beta_free[2].norm() < 1e-12, "{:?}", arcs.beta_free[2]);
        let bf = arcs.beta_free[0];
        let error = (bf - V3::new(-cap, 0.0, 0.0)).norm() / cap;
        let closed = quadrature_with(resolution, FreeSurface::Closed, &domain, &x, &radius);
        let closed_residual = (0..3)
            .map(|i| closed.conservation_residual(i).norm())
            .fold(0.0, f64::max)
            / cap;
        println!(
            "  {resolution:3} | {:.6} {:.3e} | {closed_residual:.1e}",
            bf[0] / cap,
            arcs.conservation_residual(0).norm() / cap
        );
        assert!(error < 0.5 * last, "{resolution}: {error} after {last}");
        assert!(closed_residual < 1e-13, "{resolution}: {closed_residual}");
        last = error;
    }
    assert!(last < 0.01, "{last}");
}

/// A walled 12 x 12 box with a 3 x 3 block standing on its floor at x = 4 to 7, the
/// particles on the lattice outside the block (15% jitter, R = 2 dx): the lattice cut at the
/// block's faces tiles the fluid exactly, so the volumes sum to the fluid's area and the
/// face integrals to the faces' lengths (sum_i psi_i = 1 at every point), the floor under the
/// block is no face, and the conservation residual falls with the resolution as in the box.
#[test]
fn a_block_in_the_box_cuts_the_volumes_and_adds_its_faces() {
    let n = 12;
    let (lo, hi) = (V2::new(4.0, 0.0), V2::new(7.0, 3.0));
    let block = fvpm::Obstacle { min: lo, max: hi };
    let domain = square(n, n, 1.0, false)
        .with_obstacles(vec![block])
        .unwrap();
    let x: Vec<V2> = lattice(n, n, 1.0, 0.15, 4)
        .into_iter()
        .filter(|p| !(p.x > lo.x && p.x < hi.x && p.y < hi.y))
        .collect();
    let fluid = (n * n) as f64 - 9.0;
    converges(&domain, &x, 2.0, fluid, &[2, 4, 8, 16], |g| {
        let walls = g.beta_wall.iter().fold(V2::zeros(), |s, b| s + b);
        let solid = g.beta_obstacle.iter().fold(V2::zeros(), |s, b| s + b);
        println!("  walls {walls:?}  block {solid:?}");
        // Left and right walls cancel; the lid (12) against the floor less the block's foot
        // (12 - 3); the block's sides cancel and its top is 3 long, normal -y out of the fluid.
        assert!((walls - V2::new(0.0, 3.0)).norm() < 1e-11, "{walls:?}");
        assert!((solid - V2::new(0.0, -3.0)).norm() < 1e-11, "{solid:?}");
    });
}

/// The volume of a particle on a free surface moves smoothly with it: a corner particle of a
/// 6 x 6 lattice blob (R = 1.2 dx, 6 points per radius), moved by 0.002 dx a step over 0.4 dx
/// along the diagonal. Where no other support holds a point, psi_i is 1 up to the sphere and
/// 0 beyond, so without the cells' shares (`FreeSurface::None`) the volume jumps by a cell
/// each time the sphere crosses a lattice point (the density of a moving free surface then
/// jumps with it: a dam break with the quadrature blew up at t = 0.044 s); with them
/// (`Closed`) it changes at a rate that bends only a little from step to step: its second
/// difference stays a small part of a cell.
#[test]
fn a_free_surface_volume_moves_smoothly_with_its_particle() {
    let n = 6;
    let domain = Domain::new(V2::new(-4.0, -4.0), V2::new(10.0, 10.0), [false; 2]).unwrap();
    let base = lattice(n, n, 1.0, 0.0, 1);
    let radius = vec![1.2; base.len()];
    let corner = base.len() - 1;
    let cell = (1.2f64 / 6.0).powi(2);
    let mut bend = Vec::new();
    for mode in [FreeSurface::None, FreeSurface::Closed] {
        let mut x = base.clone();
        let volume: Vec<f64> = (0..200)
            .map(|k| {
                x[corner] = base[corner] + V2::new(1.0, 1.0) * (0.002 * k as f64);
                quadrature_with(6, mode, &domain, &x, &radius).volume[corner]
            })
            .collect();
        let step = volume
            .windows(2)
            .map(|w| (w[1] - w[0]).abs())
            .fold(0.0, f64::max);
        let second = volume
            .windows(3)
            .map(|w| (w[2] - 2.0 * w[1] + w[0]).abs())
            .fold(0.0, f64::max);
        println!(
            "{mode:?}: largest step {:.3} cells, largest second difference {:.3} cells",
            step / cell,
            second / cell
        );
        bend.push(second / cell);
    }
    assert!(bend[1] < 0.05, "with the shares: {} cells", bend[1]);
}
