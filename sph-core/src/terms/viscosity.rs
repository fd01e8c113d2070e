//! Laminar viscosity between fluid particles, in two forms ([`ViscousForm`]).
//!
//! Morris, Fox & Zhu (1997, J. Comput. Phys. 136:214):
//!
//! `(nu lap v)_i = sum_j m_j (mu_i + mu_j) / (rho_i rho_j) F_ij r^2 / (r^2 + eta^2) v_ij`
//!
//! with `F_ij = (1/r) dW/dr`, `v_ij = v_i - v_j`, `r = |x_i - x_j|`; for a uniform kinematic
//! viscosity the coefficient is `m_j nu (1/rho_i + 1/rho_j)` ([`morris_coefficient`]), and
//! for an incompressible fluid (rho = rho0 everywhere) `2 nu V_j`. The factor
//! `r^2 / (r^2 + eta^2)` only guards `1/r^2` ([`eta2`]).
//!
//! Monaghan & Gingold (1983), Cleary (1998), Monaghan (2005): the same coefficient times
//! `(d + 2) F_ij (v_ij . r_ij) / (r^2 + eta^2) r_ij`, which estimates `nu (lap v + 2 grad div
//! v)`. Both are `nu lap v` for a solenoidal field; they differ in what they dissipate. The
//! pair sum of Morris's form dissipates `int mu |grad v|^2`, that of Monaghan & Cleary's
//! `int mu (2 D:D + (div v)^2)`. The two integrals differ by a boundary term,
//! `mu oint (v . grad v) . n`, which vanishes in a periodic box or at a no-slip wall but not
//! at a free surface: on the irrotational motion of a gravity wave Morris's form dissipates
//! half the energy that the Navier-Stokes equations do (Colagrossi, Antuono, Souto-Iglesias &
//! Le Touze 2011, Phys. Rev. E 84:026705, who find the Monaghan-Cleary form consistent there).
//! Its normalisation `d + 2` rests on the isotropy of the kernel's fourth moments, which a
//! square lattice at h/dx = 1.5 misses by about 11 % (the tests measure it): Morris's form,
//! which needs the second moments only, stays the default.

use crate::options::Choice;
use crate::particles::Vector;

/// The viscous term between two fluid particles.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ViscousForm {
    /// Morris et al. (1997): along `v_ij`; the better Laplacian on a disordered set.
    Morris,
    /// Monaghan & Gingold (1983) / Cleary (1998): along `r_ij`, conserving angular
    /// momentum; the right dissipation at a free surface.
    MonaghanCleary,
}

impl Choice for ViscousForm {
    const VALUES: &'static [(&'static str, Self, &'static str)] = &[
        (
            "morris",
            ViscousForm::Morris,
            "Morris et al. 1997, along v_ij (dissipates half of a free-surface wave's loss)",
        ),
        (
            "monaghan-cleary",
            ViscousForm::MonaghanCleary,
            "Monaghan & Gingold 1983 / Cleary 1998, along r_ij (consistent at a free surface)",
        ),
    ];
}
crate::choice_str!(ViscousForm);

impl ViscousForm {
    /// The viscous acceleration of particle `i` per unit `coef` (`morris_coefficient` or
    /// its incompressible `2 nu V_j`) from the pair `d = x_i - x_j`, `v_ij = v_i - v_j`:
    /// antisymmetric in the pair.
    #[inline(always)]
    pub fn pair<const D: usize>(
        self,
        coef: f64,
        f_ij: f64,
        r2: f64,
        eta2: f64,
        v_ij: &Vector<D>,
        d: &Vector<D>,
    ) -> Vector<D> {
        self.pair_over(coef, f_ij, r2, v_ij, d, |x| x / (r2 + eta2))
    }

    /// [`pair`](Self::pair) with the regularised inverse `inv_r2_eta2 = 1 / (r^2 + eta^2)`
    /// given, for a fused sweep that shares it with another term.
    #[inline(always)]
    pub fn pair_inv<const D: usize>(
        self,
        coef: f64,
        f_ij: f64,
        r2: f64,
        inv_r2_eta2: f64,
        v_ij: &Vector<D>,
        d: &Vector<D>,
    ) -> Vector<D> {
        self.pair_over(coef, f_ij, r2, v_ij, d, |x| x * inv_r2_eta2)
    }

    /// The pair term with `over(x)` = `x / (r^2 + eta^2)`, by division or by a given
    /// inverse (the two round differently; each method keeps the one it had).
    #[inline(always)]
    fn pair_over<const D: usize>(
        self,
        coef: f64,
        f_ij: f64,
        r2: f64,
        v_ij: &Vector<D>,
        d: &Vector<D>,
        over: impl Fn(f64) -> f64,
    ) -> Vector<D> {
        match self {
            // = laplacian_factor(coef, f_ij, r2, eta2) (or its `_inv` form), to the bit.
            ViscousForm::Morris => v_ij * over(coef * f_ij * r2),
            ViscousForm::MonaghanCleary => d * over(coef * (D as f64 + 2.0) * f_ij * v_ij.dot(d)),
        }
    }
}

/// What the incompressible viscous pair sum `sum_j pair(2 V_j; G x_ij, x_ij)` of
/// [`ViscousForm`] gives a linear velocity field `v(x) = G x`, gathered over the pairs
/// before `G` is known: `b = sum_j c_ij x_ij` for the pairs in Morris's form (`c_ij` their
/// factor, [`laplacian_factor`]), `t[c] = sum_j w_ij x_ij,c x_ij x_ij^T` for those in
/// Monaghan & Cleary's (`w_ij` the factor of `(v_ij . x_ij) x_ij`). Its
/// [`apply`](Self::apply) is that sum for a given `G`: the first-order error of the viscous
/// sum on a disordered set, which a consistent Laplacian subtracts (Fatehi & Manzari 2011).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearPairMoments<const D: usize> {
    b: Vector<D>,
    t: [crate::terms::gradient::Mat<D>; D],
}

impl<const D: usize> LinearPairMoments<D> {
    /// No pair yet.
    pub fn zero() -> Self {
        Self {
            b: Vector::zeros(),
            t: [crate::terms::gradient::Mat::zeros(); D],
        }
    }

    /// Adds the pair `d = x_i - x_j` of neighbour volume `vol` in the form `form`.
    #[inline(always)]
    pub fn add(
        &mut self,
        form: ViscousForm,
        vol: f64,
        f_ij: f64,
        r2: f64,
        eta2: f64,
        d: &Vector<D>,
    ) {
        match form {
            ViscousForm::Morris => self.b += d * (vol * laplacian_factor(2.0, f_ij, r2, eta2)),
            ViscousForm::MonaghanCleary => {
                let w = vol * 2.0 * (D as f64 + 2.0) * f_ij / (r2 + eta2);
                let ddt = d * d.transpose();
                for (c, t) in self.t.iter_mut().enumerate() {
                    *t += ddt * (w * d[c]);
                }
            }
        }
    }

    /// `sum_j pair(2 V_j; G x_ij, x_ij)` over the pairs added.
    pub fn apply(&self, g: &crate::terms::gradient::Mat<D>) -> Vector<D> {
        let mut c = g * self.b;
        for (k, t) in self.t.iter().enumerate() {
            c[k] += g.component_mul(t).sum();
        }
        c
    }
}

/// The `viscous_form` option, shared by the methods: Morris's by default (the accurate
/// Laplacian); a case whose flow is a free-surface wave asks for Monaghan & Cleary's.
pub const VISCOUS_FORM: crate::options::OptionSpec =
    crate::options::OptionSpec::choice::<ViscousForm>(
        "viscous_form",
        "morris",
        "form of the viscous term between fluid particles",
    );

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

    /// The moments give what the pair terms give a linear field, in both forms.
    #[test]
    fn linear_pair_moments_are_the_pair_sum_of_a_linear_field() {
        let g =
            crate::terms::gradient::Mat::<3>::from_fn(|a, b| 0.3 * a as f64 - 0.7 * b as f64 + 0.1);
        let eta2 = 1e-6;
        for form in [ViscousForm::Morris, ViscousForm::MonaghanCleary] {
            let mut m = LinearPairMoments::<3>::zero();
            let mut direct = Vector::<3>::zeros();
            for k in 0..7 {
                let t = k as f64;
                let d = Vector::<3>::new(0.1 * t.sin(), 0.07 * (2.0 * t).cos(), 0.05 - 0.013 * t);
                let (vol, f_ij, r2) = (1e-3 * (1.0 + 0.1 * t), -3.0 - t, d.norm_squared());
                m.add(form, vol, f_ij, r2, eta2, &d);
                direct += form.pair(2.0 * vol, f_ij, r2, eta2, &(g * d), &d);
            }
            let got = m.apply(&g);
            assert!(
                (got - direct).norm() <= 1e-12 * direct.norm(),
                "{form:?}: {got} {direct}"
            );
        }
    }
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

    /// A lattice on the unit square, `n` a side, Wendland C2 at `hdx`, with nothing around it.
    fn unit_lattice(n: usize, hdx: f64) -> UnitLattice {
        let dx = 1.0 / n as f64;
        let k = Kernel::<WendlandC2, 2>::new(hdx * dx);
        let (lo, hi) = (Vector::<2>::zeros(), Vector::<2>::new(1.0, 1.0));
        let (xs, vol, list) = lattice(lo, hi, dx, &k, (lo, hi));
        UnitLattice { xs, vol, list, k }
    }

    struct UnitLattice {
        xs: Vec<Vector<2>>,
        vol: Vec<f64>,
        list: crate::neighbours::CellList<2>,
        k: Kernel<WendlandC2, 2>,
    }

    impl UnitLattice {
        /// The viscous sum `sum_j pair(2 V_j, ...)` of `form` at particle `i` for the
        /// velocity field `v`: `(nu lap v)_i / nu` for an incompressible fluid.
        fn sum(
            &self,
            form: ViscousForm,
            i: usize,
            v: &dyn Fn(&Vector<2>) -> Vector<2>,
        ) -> Vector<2> {
            let (xs, k) = (&self.xs, &self.k);
            let e2 = eta2(k.h);
            let vi = v(&xs[i]);
            self.list
                .fold_neighbours(&xs[i], xs, k.support(), Vector::zeros(), |acc, j, d, r| {
                    if j == i {
                        return acc;
                    }
                    let r2 = r * r;
                    let vij = vi - v(&xs[j]);
                    acc + form.pair(2.0 * self.vol[j], k.f_ij(r), r2, e2, &vij, &d)
                })
        }

        /// The particle nearest the centre of the square.
        fn centre(&self) -> usize {
            let c = Vector::<2>::new(0.5, 0.5);
            (0..self.xs.len())
                .min_by(|&a, &b| (self.xs[a] - c).norm().total_cmp(&(self.xs[b] - c).norm()))
                .unwrap()
        }

        /// The dissipation `-sum_i V_i v_i . (lap v)_i` over the whole set.
        fn dissipation(&self, form: ViscousForm, v: &dyn Fn(&Vector<2>) -> Vector<2>) -> f64 {
            (0..self.xs.len())
                .map(|i| -self.vol[i] * v(&self.xs[i]).dot(&self.sum(form, i, v)))
                .sum()
        }
    }

    const FORMS: [ViscousForm; 2] = [ViscousForm::Morris, ViscousForm::MonaghanCleary];

    #[test]
    fn the_two_forms_estimate_their_operators_on_known_fields() {
        let lin =
            |x: &Vector<2>| Vector::<2>::new(1.0 + 2.0 * x[0] - x[1], 0.5 * x[0] + 3.0 * x[1]);
        // Solenoidal: lap v = (2, 2), div v = 0, and both forms estimate lap v.
        let sol = |x: &Vector<2>| Vector::<2>::new(x[1] * x[1], x[0] * x[0]);
        // Compressible: lap v = (2, 0) = grad div v. Morris estimates lap v, Monaghan &
        // Cleary lap v + 2 grad div v = (6, 0).
        let comp = |x: &Vector<2>| Vector::<2>::new(x[0] * x[0], 0.0);
        let (m, mc) = (ViscousForm::Morris, ViscousForm::MonaghanCleary);
        let mut mc_error = Vec::new();
        for hdx in [1.5, 2.0, 3.0] {
            let l = unit_lattice(40, hdx);
            let i = l.centre();
            for form in FORMS {
                let a = l.sum(form, i, &lin);
                assert!(
                    a.norm() < 1e-9,
                    "{form} at h/dx {hdx}: linear field gives {a:?}"
                );
            }
            let (s, c) = (l.sum(m, i, &sol), l.sum(m, i, &comp));
            assert!(
                (s - Vector::<2>::new(2.0, 2.0)).norm() < 0.01 * 2.0,
                "morris: {s:?}"
            );
            assert!(
                (c - Vector::<2>::new(2.0, 0.0)).norm() < 0.01 * 2.0,
                "morris: {c:?}"
            );
            let (s, c) = (l.sum(mc, i, &sol), l.sum(mc, i, &comp));
            println!("h/dx {hdx}: monaghan-cleary {s:?} (exact 2, 2), {c:?} (exact 6, 0)");
            mc_error.push((
                (s - Vector::<2>::new(2.0, 2.0)).norm(),
                (c - Vector::<2>::new(6.0, 0.0)).norm(),
            ));
        }
        // Monaghan & Cleary's normalisation rests on the isotropy of the kernel's fourth
        // moments, which a square lattice only approaches as h/dx grows (measured: lap of the
        // solenoidal field 1.77 at h/dx = 1.5, 1.92 at 2, 1.98 at 3); Morris's needs the
        // second moments only (1.995 at 1.5).
        assert!(
            mc_error
                .windows(2)
                .all(|w| w[1].0 < w[0].0 && w[1].1 < w[0].1),
            "{mc_error:?}"
        );
        let (s, c) = mc_error[2];
        assert!(
            s < 0.015 * 2.0 && c < 0.005 * 6.0,
            "monaghan-cleary at h/dx 3: {s} {c}"
        );
    }

    #[test]
    fn at_a_free_surface_morris_dissipates_half_of_an_irrotational_strain() {
        // The unit square of fluid with nothing around it, a free surface on every side: the
        // dissipation -sum_i V_i v_i . (nu lap v)_i against the Navier-Stokes one,
        // int 2 nu D:D. For the irrotational strain v = (x, -y) (2 D:D = 4, |grad v|^2 = 2)
        // Morris's pair sum dissipates int nu |grad v|^2, half of it, and Monaghan & Cleary's
        // all of it; for the simple shear v = (y, 0) the two integrals are equal (1) and so
        // are the forms. The pairs cut off by the surface take 4 to 6 per cent from both
        // (h/dx = 3, 80 a side, where the lattice is isotropic enough: see above).
        let strain = |x: &Vector<2>| Vector::<2>::new(x[0] - 0.5, 0.5 - x[1]);
        let shear = |x: &Vector<2>| Vector::<2>::new(x[1] - 0.5, 0.0);
        let l = unit_lattice(80, 3.0);
        let (m, mc) = (ViscousForm::Morris, ViscousForm::MonaghanCleary);
        let (sm, smc) = (l.dissipation(m, &strain), l.dissipation(mc, &strain));
        let (hm, hmc) = (l.dissipation(m, &shear), l.dissipation(mc, &shear));
        println!(
            "strain: morris {sm}, monaghan-cleary {smc} (exact 4); shear {hm}, {hmc} (exact 1)"
        );
        assert!(
            (smc - 4.0).abs() < 0.06 * 4.0,
            "monaghan-cleary, strain: {smc}"
        );
        assert!((sm - 2.0).abs() < 0.06 * 2.0, "morris, strain: {sm}");
        assert!(
            (sm / smc - 0.5).abs() < 0.02,
            "strain: morris / monaghan-cleary {}",
            sm / smc
        );
        assert!(
            (hm - 1.0).abs() < 0.06 && (hmc - 1.0).abs() < 0.07,
            "shear: {hm} {hmc}"
        );
        assert!(
            (hm / hmc - 1.0).abs() < 0.03,
            "shear: morris / monaghan-cleary {}",
            hm / hmc
        );
    }
}
