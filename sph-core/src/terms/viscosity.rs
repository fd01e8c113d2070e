//! Laminar viscosity of Morris, Fox & Zhu (1997, J. Comput. Phys. 136:214):
//!
//! `(nu lap v)_i = sum_j m_j (mu_i + mu_j) / (rho_i rho_j) F_ij r^2 / (r^2 + eta^2) v_ij`
//!
//! with `F_ij = (1/r) dW/dr`, `v_ij = v_i - v_j`, `r = |x_i - x_j|`; for a uniform kinematic
//! viscosity the coefficient is `m_j nu (1/rho_i + 1/rho_j)` ([`morris_coefficient`]), and
//! for an incompressible fluid (rho = rho0 everywhere) `2 nu V_j`. The factor
//! `r^2 / (r^2 + eta^2)` only guards `1/r^2` ([`eta2`]).

/// `eta^2 / h^2` of the regularisation. Morris et al. use 0.01, which biases the viscous
/// Laplacian low by 1.3% on a lattice at h/dx = 1.5 (measured by lattice sums); distinct
/// particles are never that close, so a much smaller guard is used.
pub const ETA2_OVER_H2: f64 = 1e-4;

/// The regularisation `eta^2` for smoothing length `h`.
#[inline(always)]
pub fn eta2(h: f64) -> f64 {
    ETA2_OVER_H2 * h * h
}

/// The pair coefficient `m_j nu (1/rho_i + 1/rho_j)` of a uniform kinematic viscosity.
#[inline(always)]
pub fn morris_coefficient(m_j: f64, nu: f64, inv_rho_i: f64, inv_rho_j: f64) -> f64 {
    m_j * nu * (inv_rho_i + inv_rho_j)
}

/// The pair factor of the SPH Laplacian of Morris et al. (1997), `coef F_ij r^2 / (r^2 + eta^2)`:
/// the scalar that multiplies `v_ij` in the viscous sum, and (with `coef = -2 V_j`) the
/// pressure Poisson operator of the incompressible methods.
#[inline(always)]
pub fn laplacian_factor(coef: f64, f_ij: f64, r2: f64, eta2: f64) -> f64 {
    coef * f_ij * r2 / (r2 + eta2)
}

/// [`laplacian_factor`] with the regularised inverse `1 / (r^2 + eta^2)` given, for a fused
/// sweep that shares it with another term.
#[inline(always)]
pub fn laplacian_factor_inv(coef: f64, f_ij: f64, r2: f64, inv_r2_eta2: f64) -> f64 {
    coef * f_ij * r2 * inv_r2_eta2
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::{Kernel, QuinticSpline, WendlandC2};
    use crate::particles::Vector;
    use crate::terms::testing::lattice;

    /// `sum_j 2 V_j F r^2/(r^2+eta^2) (f_i - f_j)` at the lattice centre, for a field `f`.
    fn laplacian_at_centre<K: crate::kernel::KernelShape>(
        n: usize,
        f: impl Fn(&Vector<2>) -> f64,
    ) -> f64 {
        let dx = 1.0 / n as f64;
        let k = Kernel::<K, 2>::new(1.5 * dx);
        let (lo, hi) = (Vector::<2>::zeros(), Vector::<2>::new(1.0, 1.0));
        let (xs, vol, list) = lattice(lo, hi, dx, &k, (lo, hi));
        let c = Vector::<2>::new(0.5 + 0.5 * dx, 0.5 + 0.5 * dx);
        let i = xs.iter().position(|x| (x - c).norm() < 1e-9).unwrap();
        let e2 = eta2(k.h);
        let fi = f(&xs[i]);
        list.fold_neighbours(&xs[i], &xs, k.support(), 0.0, |acc, j, _d, r| {
            acc + laplacian_factor(2.0 * vol[j], k.f_ij(r), r * r, e2) * (fi - f(&xs[j]))
        })
    }

    #[test]
    fn the_morris_sum_is_the_laplacian_of_known_fields() {
        // Constant and linear fields: zero Laplacian (exactly zero for the constant, to
        // round-off for the linear on the symmetric lattice).
        assert_eq!(laplacian_at_centre::<WendlandC2>(40, |_| 3.0), 0.0);
        let lin = laplacian_at_centre::<WendlandC2>(40, |x| 1.0 + 2.0 * x[0] - 0.5 * x[1]);
        assert!(lin.abs() < 1e-9, "linear field: {lin}");
        // Quadratic: lap (x^2 + 3 y^2) = 8, to the kernel's lattice error (measured at
        // h/dx = 1.5: 8.00058 with the quintic spline, 7.978 with Wendland C2, whose lattice
        // sums are off by about 1%: see `operators`).
        let q = |x: &Vector<2>| x[0] * x[0] + 3.0 * x[1] * x[1];
        let lq = laplacian_at_centre::<QuinticSpline>(40, q);
        assert!((lq - 8.0).abs() < 2e-4 * 8.0, "quintic: {lq}");
        let lw = laplacian_at_centre::<WendlandC2>(40, q);
        println!("lap of x^2 + 3 y^2: quintic {lq}, wendland {lw} (exact 8)");
        assert!((lw - 8.0).abs() < 5e-3 * 8.0, "wendland: {lw}");
        // The two forms of the factor agree, and the coefficient is m nu (1/rho_i + 1/rho_j).
        let (r2, e2) = (0.3f64, 1e-4);
        let a = laplacian_factor(2.0, -1.5, r2, e2);
        let b = laplacian_factor_inv(2.0, -1.5, r2, 1.0 / (r2 + e2));
        assert!((a - b).abs() < 1e-15 * a.abs());
        assert_eq!(morris_coefficient(2.0, 0.5, 0.25, 0.75), 1.0);
    }
}
