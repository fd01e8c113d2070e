//! The prediction of the projection: `u* = u + dt (nu lap u + g)`, with the laminar term of
//! Morris, Fox & Zhu (1997) in its incompressible form (`sph_core::terms::viscosity`) and the
//! walls' no-slip ghost velocities.
//!
//! The first-order correction of the viscous Laplacian (`viscous_correction`, on by default;
//! the first-order part of the consistent Laplacian of Fatehi & Manzari 2011). The SPH sum
//! `sum_j V_j pair(v_i - v_j, x_ij)` sees a linear velocity field as `sum_j V_j pair((grad
//! v)_i x_ij, x_ij)`, which vanishes on a lattice but not on a disordered set: there it is
//! of order `|grad v| delta / h` for a relative disorder `delta`, an error that grows as the
//! resolution is refined at a given disorder. Particles sheared off their lattice by the flow
//! and kept from clustering by the shifting hold a disorder that does not fall with `h` (on
//! taylor-green `|M - I|` is about 0.02 at N = 50 and at N = 100), so the plain sum turns
//! back: on the particles of a taylor-green run at t = 1 its error against the exact
//! Laplacian `-8 pi^2 u` is 7 % (RMS) at N = 50 and 10 % at N = 100, and the vortex's decay
//! rate with it (`docs/isph.md`). The correction subtracts the linear part with the
//! renormalised velocity gradient `G_i` (`sph_core::terms::gradient`):
//! `sum_j V_j pair(v_i - v_j - G_i x_ij, x_ij)`, exact for linear fields on any arrangement
//! (1.1 % and 1.5 % at those resolutions). It is applied where the support is full (smallest
//! moment eigenvalue at least `LAMBDA_NEAR`, walls with their ghost velocities counted):
//! near a free surface the viscous term keeps its plain form, whose dissipation there the
//! standing-wave case measures. The correction is not antisymmetric in the pair, so the
//! viscous term no longer conserves momentum to round-off; the pressure term never did
//! (renormalised gradient).
//!
//! With `viscous_moment` (off by default) the corrected sum is also divided by the kernel's
//! second moment `M_i = (1/D) sum_j V_j |F_ij| r^4 / (r^2 + eta^2)` where the support is
//! full: on a quadratic field the corrected sum returns the Laplacian times `M_i`, 0.9974 on
//! a lattice at h/dx 1.5 and about 0.994 on taylor-green's particles, a deficit that does
//! not fall with `h` (the scalar part of the second-order term of Fatehi & Manzari 2011;
//! exact where the second moments are isotropic). Why it is not the default: docs/isph.md.

use crate::method::Isph;
use sph_core::boundary::WallSlip;
use sph_core::frame::Frame;
use sph_core::neighbours::par_gather;
use sph_core::terms::free_surface::{min_eigenvalue, LAMBDA_NEAR};
use sph_core::terms::gradient::{moment_term, vector_term, Mat};
use sph_core::terms::viscosity::{laplacian_factor, LinearPairMoments, ViscousForm};
use sph_core::{KernelShape, Vector};

/// The sums of one particle from which the first-order part of its viscous sum follows: the
/// moment matrix and raw velocity gradient (`sph_core::terms::gradient`), and the moments
/// that the viscous pair terms give a linear field ([`LinearPairMoments`]).
#[derive(Clone, Copy)]
struct FirstOrderSums<const D: usize> {
    moment: Mat<D>,
    grad: Mat<D>,
    pairs: LinearPairMoments<D>,
    /// `sum_j V_j |F_ij| r^4 / (r^2 + eta^2)`: D times the kernel's second moment.
    second: f64,
}

impl<const D: usize> FirstOrderSums<D> {
    fn zero() -> Self {
        Self {
            moment: Mat::zeros(),
            grad: Mat::zeros(),
            pairs: LinearPairMoments::zero(),
            second: 0.0,
        }
    }

    /// Adds neighbour `j` (`d = x_i - x_j`, `dv = v_j - v_i`, volume `vol`, kernel factor
    /// `f_ij`) whose viscous pair term has the form `form`.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn add(
        &mut self,
        form: ViscousForm,
        f_ij: f64,
        r2: f64,
        eta2: f64,
        vol: f64,
        d: &Vector<D>,
        dv: &Vector<D>,
    ) {
        let grad_w = d * f_ij;
        self.moment -= moment_term(&grad_w, vol, d);
        self.grad += vector_term(&grad_w, vol, dv);
        self.pairs.add(form, vol, f_ij, r2, eta2, d);
        self.second -= 0.5 * vol * laplacian_factor(2.0, f_ij, r2, eta2) * r2;
    }

    /// Whether the support is full: the smallest moment eigenvalue at least `LAMBDA_NEAR`.
    fn full_support(&self) -> bool {
        min_eigenvalue(&self.moment) >= LAMBDA_NEAR
    }

    /// `sum_j V_j pair(G x_ij, x_ij)` with the renormalised gradient `G`, where the support
    /// is full; zero elsewhere.
    fn correction(&self) -> Vector<D> {
        if !self.full_support() {
            return Vector::zeros();
        }
        let Some(inv) = self.moment.try_inverse() else {
            return Vector::zeros();
        };
        self.pairs.apply(&(self.grad * inv.transpose()))
    }

    /// The kernel's second moment `(1/D) sum_j V_j |F_ij| r^4 / (r^2 + eta^2)` where the
    /// support is full, else 1.
    fn second_moment(&self) -> f64 {
        if self.full_support() {
            self.second / D as f64
        } else {
            1.0
        }
    }
}

impl<K: KernelShape, const D: usize> Isph<K, D> {
    /// `u* = u + dt (nu lap u + g)` with the laminar term of Morris et al. (1997): the fluid
    /// pairs in one symmetric sweep, the walls, the first-order correction and the update
    /// particle by particle.
    pub(crate) fn predict(&mut self, frame: &Frame<K, D>, dt: f64) {
        let k = &frame.kernel;
        let support = k.support();
        let eta2 = self.eta2;
        let (f, w, ws) = (&frame.fluid, &frame.walls, &self.wall_state);
        let (fl, wl) = (&frame.fluid_list, &frame.wall_list);
        let nu = frame.nu;
        let viscous = nu > 0.0;
        let wall_visc = viscous && frame.has_walls && frame.slip == WallSlip::NoSlip;
        let g = frame.accel.unwrap_or_else(Vector::zeros);
        // Morris et al. (1997) with rho = rho0: m_j nu (2 / rho0) = 2 nu V_j; the pair factor
        // without the neighbour's volume is shared by both particles.
        let factor = |r: f64| laplacian_factor(2.0, k.f_ij(r), r * r, eta2);
        let form = self.opts.viscous_form;
        let first_order = viscous && self.opts.viscous_correction;
        let sums = viscous.then(|| {
            self.sweeps.vectors.sweep(
                fl,
                &f.x,
                support,
                Vector::zeros(),
                |_| Vector::zeros(),
                |acc, i, j, d, r| {
                    let vij = f.v[i] - f.v[j];
                    let dv = form.pair(2.0, k.f_ij(r), r * r, eta2, &vij, &d);
                    (acc + dv * f.vol[j], -dv * f.vol[i])
                },
                |o, share| *o += share,
            )
        });
        par_gather(&mut self.u_star, |i, out| {
            let xi = f.x[i];
            let vi = f.v[i];
            let mut a = g;
            if let Some(sums) = sums {
                let mut lap = sums[i];
                if wall_visc {
                    lap = wl.fold_neighbours(&xi, &w.x, support, lap, |acc, j, _, r| {
                        acc + (vi - ws[j].v_visc) * (w.vol[j] * factor(r))
                    });
                }
                if first_order {
                    let mut fo = fl.fold_neighbours(
                        &xi,
                        &f.x,
                        support,
                        FirstOrderSums::zero(),
                        |mut s, j, d, r| {
                            if j != i && r > 0.0 {
                                s.add(form, k.f_ij(r), r * r, eta2, f.vol[j], &d, &(f.v[j] - vi));
                            }
                            s
                        },
                    );
                    if wall_visc {
                        fo = wl.fold_neighbours(&xi, &w.x, support, fo, |mut s, j, d, r| {
                            if r > 0.0 {
                                let dv = ws[j].v_visc - vi;
                                s.add(
                                    ViscousForm::Morris,
                                    k.f_ij(r),
                                    r * r,
                                    eta2,
                                    w.vol[j],
                                    &d,
                                    &dv,
                                );
                            }
                            s
                        });
                    }
                    lap -= fo.correction();
                    if self.opts.viscous_moment {
                        lap /= fo.second_moment();
                    }
                }
                a += lap * nu;
            }
            *out = vi + a * dt;
        });
    }
}
