//! Particle shifting (Lind, Xu, Stansby & Rogers 2012; Sun, Colagrossi, Marrone & Zhang 2017,
//! the delta-plus-SPH): particles move by `delta r = -A h U dt grad C`, with the concentration
//! gradient summed with the anti-clustering weight of Sun et al.,
//! `grad C_i = sum_j V_j (1 + R (W_ij / W(dx))^n) grad W_ij`, `R = 0.2`, `n = 4`
//! ([`anti_clustering_weight`]). Near a free surface only the tangential part is kept, and it
//! is halved on the surface itself ([`free_surface_rule`]); the shift is capped
//! ([`cap_length`]).

/// `R` of the anti-clustering weight (Sun et al. 2017).
pub const ANTI_CLUSTERING_R: f64 = 0.2;

/// `1 + R q^4` for `q = W_ij / W(dx)` (the exponent `n = 4` of Sun et al. 2017).
#[inline(always)]
pub fn anti_clustering_weight(q: f64) -> f64 {
    let q2 = q * q;
    1.0 + ANTI_CLUSTERING_R * q2 * q2
}

/// The free-surface treatment of a shift: near the surface (outward unit normal `normal`)
/// the normal part is removed, so that the surface is not moved; on the surface the rest is
/// halved.
#[inline]
pub fn free_surface_rule<const D: usize>(
    shift: crate::Vector<D>,
    normal: &crate::Vector<D>,
    on_surface: bool,
) -> crate::Vector<D> {
    let mut s = shift;
    s -= normal * normal.dot(&s);
    if on_surface {
        s *= 0.5;
    }
    s
}

/// Below this smallest moment eigenvalue (`terms::free_surface`) a particle is spray and is
/// not shifted.
pub const LAMBDA_SPRAY: f64 = 0.2;

/// The free-surface treatment of a shift by the smallest moment eigenvalue `lambda` of the
/// particle (`terms::free_surface`): none for spray (below [`LAMBDA_SPRAY`]); near the surface
/// (below `LAMBDA_NEAR`, or `on_surface` when the method knows it) [`free_surface_rule`] with
/// the outward normal `normal()` (evaluated only then; a zero normal leaves the shift), the
/// particle on the surface below `LAMBDA_SURFACE` or when `on_surface`.
#[inline]
pub fn near_surface<const D: usize>(
    shift: crate::Vector<D>,
    lambda: f64,
    on_surface: bool,
    normal: impl FnOnce() -> crate::Vector<D>,
) -> crate::Vector<D> {
    use crate::terms::free_surface::{LAMBDA_NEAR, LAMBDA_SURFACE};
    if lambda < LAMBDA_SPRAY {
        return crate::Vector::zeros();
    }
    if on_surface || lambda < LAMBDA_NEAR {
        let n = normal();
        let len = n.norm();
        if len > 0.0 {
            return free_surface_rule(shift, &(n / len), on_surface || lambda < LAMBDA_SURFACE);
        }
    }
    shift
}

/// The shift scaled down to length `max` if it is longer.
#[inline]
pub fn cap_length<const D: usize>(shift: crate::Vector<D>, max: f64) -> crate::Vector<D> {
    let mut s = shift;
    let len = s.norm();
    if len > max {
        s *= max / len;
    }
    s
}

/// The speed `U` of the shifting displacement `-A h U dt grad C`: with a free surface the
/// present largest speed `max_speed`, so that a fluid at rest is not shifted (it would move
/// its surface particles against a pressure or density field that does not follow: a wcsph
/// tank at rest shifted at `u_ref` blew up); otherwise at least the reference speed `u_ref`,
/// so that the particles stay regular while a flow decays.
pub fn shift_speed(free_surface: bool, max_speed: f64, u_ref: f64) -> f64 {
    if free_surface {
        max_speed
    } else {
        max_speed.max(u_ref)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn near_surface_keeps_the_interior_drops_spray_and_slides_along_the_surface() {
        use crate::Vector;
        let shift = Vector::<2>::new(1.0, 2.0);
        let up = || Vector::<2>::new(0.0, 3.0);
        // Interior: unchanged, and the normal is not asked for.
        assert_eq!(
            near_surface(shift, 0.95, false, || -> Vector<2> { panic!("not needed") }),
            shift
        );
        assert_eq!(near_surface(shift, 0.1, false, up), Vector::<2>::zeros());
        // Near (0.55 <= lambda < 0.9): the normal part removed; on the surface also halved.
        assert_eq!(
            near_surface(shift, 0.7, false, up),
            Vector::<2>::new(1.0, 0.0)
        );
        assert_eq!(
            near_surface(shift, 0.7, true, up),
            Vector::<2>::new(0.5, 0.0)
        );
        assert_eq!(
            near_surface(shift, 0.4, false, up),
            Vector::<2>::new(0.5, 0.0)
        );
    }
    use crate::kernel::{Kernel, WendlandC2};
    use crate::terms::testing::lattice;
    use crate::Vector;

    #[test]
    fn the_weight_the_surface_rule_and_the_cap() {
        assert_eq!(anti_clustering_weight(0.0), 1.0);
        assert_eq!(anti_clustering_weight(1.0), 1.2);
        assert!((anti_clustering_weight(0.5) - (1.0 + 0.2 / 16.0)).abs() < 1e-15);
        let n = Vector::<2>::new(0.0, 1.0);
        let s = Vector::<2>::new(0.3, -0.4);
        assert_eq!(free_surface_rule(s, &n, false), Vector::<2>::new(0.3, 0.0));
        assert_eq!(free_surface_rule(s, &n, true), Vector::<2>::new(0.15, 0.0));
        assert_eq!(cap_length(s, 1.0), s);
        assert!((cap_length(s, 0.1).norm() - 0.1).abs() < 1e-15);
    }

    #[test]
    fn the_weighted_concentration_gradient_vanishes_on_a_lattice_and_points_to_a_gap() {
        // On a regular lattice grad C = 0 (symmetric neighbours); next to a missing particle
        // it points away from the gap, towards the crowd, so -grad C moves the particle into
        // the gap.
        let dx = 0.05;
        let k = Kernel::<WendlandC2, 2>::new(1.5 * dx);
        let (lo, hi) = (Vector::<2>::zeros(), Vector::<2>::new(1.0, 1.0));
        let (xs, vol, list) = lattice(lo, hi, dx, &k, (lo, hi));
        let w_dx = k.w(dx);
        let grad_c = |i: usize, skip: Option<usize>| {
            list.fold_neighbours(
                &xs[i],
                &xs,
                k.support(),
                Vector::<2>::zeros(),
                |c, j, d, r| {
                    if Some(j) == skip {
                        return c;
                    }
                    c + d * (vol[j] * k.f_ij(r) * anti_clustering_weight(k.w(r) / w_dx))
                },
            )
        };
        let centre = Vector::<2>::new(0.525, 0.525);
        let i = xs.iter().position(|x| (x - centre).norm() < 1e-9).unwrap();
        assert!(grad_c(i, None).norm() < 1e-12);
        let gap = xs
            .iter()
            .position(|x| (x - centre - Vector::<2>::new(dx, 0.0)).norm() < 1e-9);
        let g = grad_c(i, gap);
        assert!(g[0] < 0.0 && g[1].abs() < 1e-12, "{g:?}");
    }
}
