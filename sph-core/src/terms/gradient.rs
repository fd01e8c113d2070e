//! Renormalised (corrected) gradients (Randles & Libersky 1996; Bonet & Lok 1999):
//!
//! `M_i = -sum_j V_j grad W_ij (x_i - x_j)^T` (the moment matrix, the identity in a full
//! support), `grad f_i = M_i^{-1} sum_j V_j (f_j - f_i) grad W_ij` for a scalar field and
//! `(grad v)_i = [sum_j V_j (v_j - v_i) grad W_ij^T] M_i^{-T}` for a vector field (entry
//! `(a, b)` is `d v_a / d x_b`). Both are exact for linear fields, also where the support is
//! cut (free surface, a wall left out). Walls take part with their own field values.
//!
//! The per-pair terms ([`moment_term`], [`scalar_term`], [`vector_term`]) are what a fused
//! sweep calls; [`RawGradients`] holds the sums of one particle and adds a neighbour's
//! terms, or a pair's for both of its particles (`sph_core::pairs`); [`scalar_gradient`] and
//! [`vector_gradient`] are the whole passes.

use crate::kernel::{Kernel, KernelShape};
use crate::neighbours::{par_gather, CellList};
use crate::particles::Vector;
use nalgebra::SMatrix;

/// A `D x D` matrix.
pub type Mat<const D: usize> = SMatrix<f64, D, D>;

/// The pair's part of the moment matrix, to subtract: `(grad W_ij V_j) (x_i - x_j)^T`.
#[inline(always)]
pub fn moment_term<const D: usize>(grad_w: &Vector<D>, vol: f64, d: &Vector<D>) -> Mat<D> {
    (grad_w * vol) * d.transpose()
}

/// The pair's part of the raw scalar gradient: `grad W_ij V_j (f_j - f_i)`.
#[inline(always)]
pub fn scalar_term<const D: usize>(grad_w: &Vector<D>, vol: f64, df: f64) -> Vector<D> {
    grad_w * (vol * df)
}

/// The pair's part of the raw vector gradient: `(v_j - v_i) V_j grad W_ij^T`.
#[inline(always)]
pub fn vector_term<const D: usize>(grad_w: &Vector<D>, vol: f64, dv: &Vector<D>) -> Mat<D> {
    (dv * vol) * grad_w.transpose()
}

/// Which of the sums of [`RawGradients`] beside the moment matrix a pass takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GradientSet {
    /// The raw gradient of a scalar field.
    pub scalar: bool,
    /// The raw gradient of a vector field.
    pub vector: bool,
    /// The kernel-gradient sum `sum_j V_j grad W_ij` (a free-surface normal, Marrone et al.
    /// 2010).
    pub kernel: bool,
}

/// The raw sums of one particle from which its renormalised gradients follow: the moment
/// matrix, the scalar and vector gradients and the kernel-gradient sum (those a
/// [`GradientSet`] leaves out stay zero).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RawGradients<const D: usize> {
    /// `M_i = -sum_j V_j grad W_ij (x_i - x_j)^T`.
    pub moment: Mat<D>,
    /// `sum_j V_j (f_j - f_i) grad W_ij`.
    pub scalar: Vector<D>,
    /// `sum_j V_j (v_j - v_i) grad W_ij^T`.
    pub vector: Mat<D>,
    /// `sum_j V_j grad W_ij`.
    pub kernel: Vector<D>,
}

impl<const D: usize> RawGradients<D> {
    /// All sums zero.
    #[inline(always)]
    pub fn zero() -> Self {
        Self {
            moment: Mat::zeros(),
            scalar: Vector::zeros(),
            vector: Mat::zeros(),
            kernel: Vector::zeros(),
        }
    }

    /// Adds another particle's sums, or a pair's share (the sums of `set`).
    #[inline(always)]
    pub fn add(&mut self, o: &Self, set: GradientSet) {
        self.moment += o.moment;
        if set.scalar {
            self.scalar += o.scalar;
        }
        if set.vector {
            self.vector += o.vector;
        }
        if set.kernel {
            self.kernel += o.kernel;
        }
    }

    /// Adds neighbour `j`'s terms (a wall particle, a one-sided sweep): `grad = grad W_ij`,
    /// `d = x_i - x_j`, its volume `vol`, `df = f_j - f_i`, `dv = v_j - v_i`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn add_neighbour(
        &mut self,
        set: GradientSet,
        grad: &Vector<D>,
        d: &Vector<D>,
        vol: f64,
        df: f64,
        dv: &Vector<D>,
    ) {
        self.moment -= moment_term(grad, vol, d);
        if set.scalar {
            self.scalar += scalar_term(grad, vol, df);
        }
        if set.vector {
            self.vector += vector_term(grad, vol, dv);
        }
        if set.kernel {
            self.kernel += grad * vol;
        }
    }

    /// Adds the terms of pair `i < j` to `i`'s sums (`self`) and returns `j`'s share, each
    /// factor evaluated once: seen from `j`, `x_ij`, `grad W_ij`, `f_j - f_i` and `v_j - v_i`
    /// all turn sign, so the two differ only by the neighbour's volume (`vol_j` for `i`,
    /// `vol_i` for `j`) and, in the kernel sum, the sign.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn add_pair(
        &mut self,
        set: GradientSet,
        grad: &Vector<D>,
        d: &Vector<D>,
        vol_i: f64,
        vol_j: f64,
        df: f64,
        dv: &Vector<D>,
    ) -> Self {
        let mut share = Self::zero();
        let moment = moment_term(grad, 1.0, d);
        self.moment -= moment * vol_j;
        share.moment = -(moment * vol_i);
        if set.scalar {
            let g = scalar_term(grad, 1.0, df);
            self.scalar += g * vol_j;
            share.scalar = g * vol_i;
        }
        if set.vector {
            let g = vector_term(grad, 1.0, dv);
            self.vector += g * vol_j;
            share.vector = g * vol_i;
        }
        if set.kernel {
            self.kernel += grad * vol_j;
            share.kernel = -(grad * vol_i);
        }
        share
    }
}

/// `M^{-1} g`, or `g` itself where `M` is singular.
#[inline]
pub fn renormalise<const D: usize>(moment: &Mat<D>, raw: Vector<D>) -> Vector<D> {
    renormalise_with(moment.try_inverse(), raw)
}

/// `G M^{-T}`, or `G` itself where `M` is singular.
#[inline]
pub fn renormalise_vector<const D: usize>(moment: &Mat<D>, raw: Mat<D>) -> Mat<D> {
    renormalise_vector_with(moment.try_inverse(), raw)
}

/// [`renormalise`] with the inverse moment matrix given (`None`: singular), for a pass that
/// applies one inverse to several fields.
#[inline]
pub fn renormalise_with<const D: usize>(inverse: Option<Mat<D>>, raw: Vector<D>) -> Vector<D> {
    inverse.map_or(raw, |l| l * raw)
}

/// [`renormalise_vector`] with the inverse moment matrix given (`None`: singular).
#[inline]
pub fn renormalise_vector_with<const D: usize>(inverse: Option<Mat<D>>, raw: Mat<D>) -> Mat<D> {
    inverse.map_or(raw, |l| raw * l.transpose())
}

/// `M^{-1} g` where `M` is well conditioned: its smallest eigenvalue is at least
/// `min_eigenvalue` (tested through the Frobenius norm of the inverse, which bounds
/// `1 / lambda_min` from above). Elsewhere (a particle with a few neighbours on one side, whose
/// inverse would turn round-off into a huge gradient) the plain gradient `g`.
#[inline]
pub fn renormalise_guarded<const D: usize>(
    moment: &Mat<D>,
    raw: Vector<D>,
    min_eigenvalue: f64,
) -> Vector<D> {
    renormalise_with(guarded_inverse(moment, min_eigenvalue), raw)
}

/// The inverse of `M` where `M` is well conditioned (its smallest eigenvalue at least
/// `min_eigenvalue`, tested as in [`renormalise_guarded`]), else `None`: for a pass that
/// applies one guarded inverse to several fields.
#[inline]
pub fn guarded_inverse<const D: usize>(moment: &Mat<D>, min_eigenvalue: f64) -> Option<Mat<D>> {
    moment
        .try_inverse()
        .filter(|l| l.norm() * min_eigenvalue < 1.0)
}

/// The particle sets a gradient is summed over: the fluid and (possibly empty) walls.
#[derive(Clone, Copy)]
pub struct Sets<'a, K: KernelShape, const D: usize> {
    /// The kernel.
    pub kernel: &'a Kernel<K, D>,
    /// Fluid positions (the points the gradient is evaluated at).
    pub fluid_x: &'a [Vector<D>],
    /// Fluid volumes.
    pub fluid_vol: &'a [f64],
    /// Cell list of the fluid.
    pub fluid_list: &'a CellList<D>,
    /// Wall positions (empty: no walls).
    pub wall_x: &'a [Vector<D>],
    /// Wall volumes.
    pub wall_vol: &'a [f64],
    /// Cell list of the walls.
    pub wall_list: &'a CellList<D>,
}

/// Renormalised gradient of a scalar field with values `f` on the fluid and `f_wall` on the
/// walls, at every fluid particle. With `min_eigenvalue`, badly conditioned particles keep
/// the plain gradient ([`renormalise_guarded`]); without, every particle is renormalised.
pub fn scalar_gradient<K: KernelShape, const D: usize>(
    sets: &Sets<'_, K, D>,
    f: &[f64],
    f_wall: &[f64],
    min_eigenvalue: Option<f64>,
    out: &mut [Vector<D>],
) {
    let k = sets.kernel;
    let support = k.support();
    par_gather(out, |i, o| {
        let xi = sets.fluid_x[i];
        let fi = f[i];
        let pair = |(m, g): (Mat<D>, Vector<D>), vol: f64, fj: f64, d: Vector<D>, r: f64| {
            let grad = d * k.f_ij(r);
            (
                m - moment_term(&grad, vol, &d),
                g + scalar_term(&grad, vol, fj - fi),
            )
        };
        let zero = (Mat::<D>::zeros(), Vector::<D>::zeros());
        let acc =
            sets.fluid_list
                .fold_neighbours(&xi, sets.fluid_x, support, zero, |a, j, d, r| {
                    pair(a, sets.fluid_vol[j], f[j], d, r)
                });
        let (m, g) = if sets.wall_x.is_empty() {
            acc
        } else {
            sets.wall_list
                .fold_neighbours(&xi, sets.wall_x, support, acc, |a, j, d, r| {
                    pair(a, sets.wall_vol[j], f_wall[j], d, r)
                })
        };
        *o = match min_eigenvalue {
            Some(lam) => renormalise_guarded(&m, g, lam),
            None => renormalise(&m, g),
        };
    });
}

/// Renormalised gradient `d v_a / d x_b` of a vector field with values `v` on the fluid and
/// `v_wall` on the walls, at every fluid particle.
pub fn vector_gradient<K: KernelShape, const D: usize>(
    sets: &Sets<'_, K, D>,
    v: &[Vector<D>],
    v_wall: &[Vector<D>],
    out: &mut [Mat<D>],
) {
    let k = sets.kernel;
    let support = k.support();
    par_gather(out, |i, o| {
        let xi = sets.fluid_x[i];
        let vi = v[i];
        let pair = |(m, g): (Mat<D>, Mat<D>), vol: f64, vj: &Vector<D>, d: Vector<D>, r: f64| {
            let grad = d * k.f_ij(r);
            (
                m - moment_term(&grad, vol, &d),
                g + vector_term(&grad, vol, &(vj - vi)),
            )
        };
        let zero = (Mat::<D>::zeros(), Mat::<D>::zeros());
        let acc =
            sets.fluid_list
                .fold_neighbours(&xi, sets.fluid_x, support, zero, |a, j, d, r| {
                    pair(a, sets.fluid_vol[j], &v[j], d, r)
                });
        let (m, g) = if sets.wall_x.is_empty() {
            acc
        } else {
            sets.wall_list
                .fold_neighbours(&xi, sets.wall_x, support, acc, |a, j, d, r| {
                    pair(a, sets.wall_vol[j], &v_wall[j], d, r)
                })
        };
        *o = renormalise_vector(&m, g);
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::lattice_box;
    use crate::kernel::{CubicSpline, QuinticSpline, WendlandC2, WendlandC4};
    use crate::neighbours::GridSpec;

    /// A pair's terms for both particles equal each particle's own neighbour terms: the
    /// moment, the kernel sum and the gradients of a linear scalar and vector field.
    #[test]
    fn a_pair_adds_for_both_particles_what_each_adds_alone() {
        let kernel = Kernel::<WendlandC2, 2>::new(0.13);
        let all = GradientSet {
            scalar: true,
            vector: true,
            kernel: true,
        };
        let f = |x: &Vector<2>| 0.3 + 2.0 * x[0] - 0.7 * x[1];
        let v = |x: &Vector<2>| Vector::<2>::new(x[1] - 0.2 * x[0], 1.5 * x[0]);
        let (xi, xj) = (Vector::<2>::new(0.31, 0.47), Vector::<2>::new(0.38, 0.41));
        let (vol_i, vol_j) = (0.011, 0.0093);
        let d = xi - xj;
        let grad = d * kernel.f_ij(d.norm());
        let mut i_pair = RawGradients::zero();
        let j_pair = i_pair.add_pair(
            all,
            &grad,
            &d,
            vol_i,
            vol_j,
            f(&xj) - f(&xi),
            &(v(&xj) - v(&xi)),
        );
        let mut i_alone = RawGradients::zero();
        i_alone.add_neighbour(all, &grad, &d, vol_j, f(&xj) - f(&xi), &(v(&xj) - v(&xi)));
        let mut j_alone = RawGradients::zero();
        j_alone.add_neighbour(
            all,
            &(-grad),
            &(-d),
            vol_i,
            f(&xi) - f(&xj),
            &(v(&xi) - v(&xj)),
        );
        for (a, b) in [(i_pair, i_alone), (j_pair, j_alone)] {
            let scale = a.moment.norm() + a.scalar.norm() + a.vector.norm() + a.kernel.norm();
            assert!(scale > 0.0);
            let err = (a.moment - b.moment).norm()
                + (a.scalar - b.scalar).norm()
                + (a.vector - b.vector).norm()
                + (a.kernel - b.kernel).norm();
            assert!(err <= 1e-15 * scale, "{err} against {scale}");
        }
        // A set leaves the other sums at zero, in the pair and in its share.
        let moment_only = GradientSet {
            scalar: false,
            vector: false,
            kernel: false,
        };
        let mut m = RawGradients::zero();
        let share = m.add_pair(moment_only, &grad, &d, vol_i, vol_j, 1.0, &d);
        for r in [m, share] {
            assert_eq!(r.scalar, Vector::<2>::zeros());
            assert_eq!(r.vector, Mat::<2>::zeros());
            assert_eq!(r.kernel, Vector::<2>::zeros());
        }
    }

    /// Fluid in `[0, 1]^D` above (axis D-1) a wall block three supports thick, on a lattice
    /// of `n` points a side; the fields are given on both.
    fn check_linear_fields<K: KernelShape, const D: usize>(n: usize) {
        let dx = 1.0 / n as f64;
        let kernel = Kernel::<K, D>::new(1.3 * dx);
        let depth = (kernel.support() / dx).ceil() * dx;
        let lo = Vector::<D>::zeros();
        let hi = Vector::<D>::from_element(1.0);
        let mut wlo = lo;
        wlo[D - 1] = -depth;
        let mut whi = hi;
        whi[D - 1] = 0.0;
        let fluid_x = lattice_box(lo, hi, dx);
        let wall_x = lattice_box(wlo, whi, dx);
        let spec = GridSpec::new(wlo, hi, kernel.support(), [false; D]).unwrap();
        let mut fluid_list = CellList::new(spec.clone());
        fluid_list.build(&fluid_x);
        let mut wall_list = CellList::new(spec);
        wall_list.build(&wall_x);
        let vol_f = vec![dx.powi(D as i32); fluid_x.len()];
        let vol_w = vec![dx.powi(D as i32); wall_x.len()];
        let a = Vector::<D>::from_fn(|k, _| 0.7 - 1.3 * k as f64);
        let lin = |x: &Vector<D>| 2.5 + a.dot(x);
        let b = Mat::<D>::from_fn(|r, c| 0.3 * r as f64 - 0.9 * c as f64 + 0.1);
        let vec_field = |x: &Vector<D>| b * x + Vector::<D>::from_element(1.0);
        let empty: [Vector<D>; 0] = [];
        for with_walls in [true, false] {
            let sets = Sets {
                kernel: &kernel,
                fluid_x: &fluid_x,
                fluid_vol: &vol_f,
                fluid_list: &fluid_list,
                wall_x: if with_walls { &wall_x } else { &empty },
                wall_vol: &vol_w,
                wall_list: &wall_list,
            };
            let f: Vec<f64> = fluid_x.iter().map(lin).collect();
            let fw: Vec<f64> = wall_x.iter().map(lin).collect();
            let mut g = vec![Vector::<D>::zeros(); fluid_x.len()];
            scalar_gradient(&sets, &f, &fw, None, &mut g);
            for gi in &g {
                assert!((gi - a).norm() < 1e-10, "{} {D}D: {gi:?} vs {a:?}", K::NAME);
            }
            // A constant field has zero gradient, guarded or not.
            let c = vec![4.0; fluid_x.len()];
            let cw = vec![4.0; wall_x.len()];
            scalar_gradient(&sets, &c, &cw, Some(0.15), &mut g);
            assert!(g.iter().all(|gi| gi.norm() == 0.0));
            let v: Vec<Vector<D>> = fluid_x.iter().map(vec_field).collect();
            let vw: Vec<Vector<D>> = wall_x.iter().map(vec_field).collect();
            let mut gv = vec![Mat::<D>::zeros(); fluid_x.len()];
            vector_gradient(&sets, &v, &vw, &mut gv);
            for gi in &gv {
                assert!((gi - b).norm() < 1e-10, "{} {D}D: {gi:?} vs {b:?}", K::NAME);
            }
        }
    }

    #[test]
    fn renormalised_gradients_of_linear_fields_are_exact_with_and_without_walls() {
        check_linear_fields::<CubicSpline, 2>(30);
        check_linear_fields::<QuinticSpline, 2>(30);
        check_linear_fields::<WendlandC2, 2>(30);
        check_linear_fields::<WendlandC4, 2>(30);
        check_linear_fields::<WendlandC2, 3>(10);
    }

    #[test]
    fn the_guard_keeps_the_plain_gradient_where_the_moment_matrix_is_nearly_singular() {
        let m = Mat::<2>::new(1.0, 0.0, 0.0, 0.05);
        let g = Vector::<2>::new(1.0, 1.0);
        assert_eq!(renormalise_guarded(&m, g, 0.15), g);
        assert_eq!(renormalise(&m, g), Vector::<2>::new(1.0, 20.0));
        let well = Mat::<2>::new(1.0, 0.0, 0.0, 0.5);
        assert_eq!(
            renormalise_guarded(&well, g, 0.15),
            Vector::<2>::new(1.0, 2.0)
        );
    }
}
