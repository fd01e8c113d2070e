//! The rates pass: one sweep over the fluid pairs, each pair evaluated once for both of its
//! particles (`sph_core::pairs`), then one over the wall neighbours of each particle,
//! fusing the continuity equation with its delta term ([`crate::continuity`]), the
//! momentum equation ([`crate::momentum`], the laminar term of `sph_core::terms::viscosity`),
//! divergence cleaning ([`crate::cleaning`]) and the concentration gradient of particle
//! shifting (`sph_core::terms::shifting`); then each particle's rates from its sums
//! ([`RatesPass::finish`]). The sums that a configuration does not need are not accumulated
//! (`SHIFT`, `DIVC`), so that the others stay in registers.

use crate::cleaning::{cleaning_coefficient, cleaning_damping};
use crate::continuity::delta_flux;
use crate::geometry::Geometry;
use crate::method::{Wcsph, PSI};
use crate::momentum::{monaghan_term, pressure_coefficient, MONAGHAN_ETA2_OVER_H2};
use crate::options::DeltaForm;
use crate::pair_state::PairState;
use sph_core::boundary::{WallSlip, WallState};
use sph_core::frame::Frame;
use sph_core::neighbours::par_gather;
use sph_core::pairs::PairShares;
use sph_core::terms::free_surface::{LAMBDA_NEAR, LAMBDA_SURFACE};
use sph_core::terms::gradient::{vector_term, Mat};
use sph_core::terms::shifting::{
    anti_clustering_weight, cap_length, free_surface_rule, shift_speed, LAMBDA_SPRAY,
};
use sph_core::terms::viscosity::{eta2, laplacian_factor, morris_coefficient, ViscousForm};
use sph_core::{Kernel, KernelShape, ParticleSet, Vector};

/// Per-particle rates.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Rates<const D: usize> {
    pub a: Vector<D>,
    pub drho: f64,
    pub dpsi: f64,
    /// Shifting velocity: the particle moves with `v + shift`.
    pub shift: Vector<D>,
}

impl<const D: usize> Default for Rates<D> {
    fn default() -> Self {
        Self {
            a: Vector::zeros(),
            drho: 0.0,
            dpsi: 0.0,
            shift: Vector::zeros(),
        }
    }
}

/// The sums of one particle over its fluid neighbours (and, in the pair sweep, one pair's
/// share of them for its second particle).
#[derive(Clone, Copy)]
pub(crate) struct FluidSums<const D: usize> {
    /// Acceleration.
    a: Vector<D>,
    /// Raw velocity gradient `sum V (v_j - v_i) grad W^T` (`DIVC`).
    grad_v: Mat<D>,
    /// `div v` in the plain form (without `DIVC`).
    div: f64,
    /// The delta-SPH sum.
    delta: f64,
    /// The psi rate (cleaning).
    dpsi: f64,
    /// The weighted concentration gradient (`SHIFT`).
    conc: Vector<D>,
}

impl<const D: usize> FluidSums<D> {
    #[inline(always)]
    fn zero() -> Self {
        Self {
            a: Vector::zeros(),
            grad_v: Mat::zeros(),
            div: 0.0,
            delta: 0.0,
            dpsi: 0.0,
            conc: Vector::zeros(),
        }
    }

    /// Adds a pair's share; the sums a configuration does not accumulate are left out.
    #[inline(always)]
    fn add<const SHIFT: bool, const DIVC: bool>(&mut self, share: Self) {
        self.a += share.a;
        if DIVC {
            self.grad_v += share.grad_v;
        } else {
            self.div += share.div;
        }
        self.delta += share.delta;
        self.dpsi += share.dpsi;
        if SHIFT {
            self.conc += share.conc;
        }
    }
}

/// The rates pass's buffers, kept between evaluations so that the time loop does not
/// allocate: the fluid sums of every particle and the pair shares across block cuts.
#[derive(Default)]
pub(crate) struct RatesScratch<const D: usize> {
    sums: Vec<FluidSums<D>>,
    shares: PairShares<FluidSums<D>>,
}

/// The sums of one particle over its wall neighbours.
#[derive(Clone, Copy)]
struct WallSums<const D: usize> {
    a: Vector<D>,
    grad_v: Mat<D>,
    div: f64,
    conc: Vector<D>,
}

/// Everything the rates sweep reads, and its coefficients.
struct RatesPass<'a, K: KernelShape, const D: usize> {
    kernel: &'a Kernel<K, D>,
    fluid: &'a ParticleSet<D>,
    walls: &'a ParticleSet<D>,
    wall_state: &'a [WallState<D>],
    geometry: &'a [Geometry<D>],
    pair: &'a [PairState<D>],
    psi: Option<&'a [f64]>,
    h: f64,
    /// Regularisation of 1/r^2 in the pair terms (`sph_core::terms::viscosity::eta2`).
    eta2: f64,
    /// Monaghan's artificial viscosity keeps its customary 0.01 h^2.
    eta2_av: f64,
    delta_coef: f64,
    delta: bool,
    /// Gravity where the delta term takes out the hydrostatic density difference
    /// (Fourtakas et al. 2019).
    delta_hydro: Option<Vector<D>>,
    /// Whether the delta term subtracts the renormalised density gradients (Antuono's form).
    delta_gradients: bool,
    /// `rho / c^2` of every particle (with `delta_hydro`, else empty).
    hydro_k: &'a [f64],
    alpha: f64,
    nu: f64,
    viscous: bool,
    viscous_form: ViscousForm,
    free_slip: bool,
    c0: f64,
    accel: Option<Vector<D>>,
    sigma: f64,
    free_surface: bool,
    correct: bool,
    inv_w_dx: f64,
    shift_scale: f64,
    max_shift_speed: f64,
}

/// What a particle carries into its pair terms.
#[derive(Clone, Copy)]
struct Own<const D: usize> {
    v: Vector<D>,
    rho: f64,
    po: f64,
    inv_rho: f64,
    grad_rho: Vector<D>,
}

impl<K: KernelShape, const D: usize> RatesPass<'_, K, D> {
    /// Shifting (Sun et al. 2017): the anti-pairing weight of a pair at kernel value `w`.
    #[inline(always)]
    fn shift_weight(&self, w: f64) -> f64 {
        anti_clustering_weight(w * self.inv_w_dx)
    }

    #[inline(always)]
    fn kernel_terms<const SHIFT: bool>(&self, r: f64) -> (f64, f64) {
        if SHIFT {
            self.kernel.w_and_f_ij(r)
        } else {
            (0.0, self.kernel.f_ij(r))
        }
    }

    /// One fluid pair `i < j` (`d = x_i - x_j`): particle `i`'s sums with the pair added,
    /// and `j`'s share. The pair factors are evaluated once: every term is antisymmetric or
    /// symmetric in the pair and differs between the two particles only by the neighbour's
    /// mass or volume.
    #[inline(always)]
    fn fluid_pair<const SHIFT: bool, const DIVC: bool>(
        &self,
        s: FluidSums<D>,
        i: usize,
        j: usize,
        d: Vector<D>,
        r: f64,
    ) -> (FluidSums<D>, FluidSums<D>) {
        let (wr, fr) = self.kernel_terms::<SHIFT>(r);
        let grad = d * fr;
        let (p, q) = (&self.pair[i], &self.pair[j]);
        let (vol_i, vol_j) = (p.vol, q.vol);
        let (m_i, m_j) = (vol_i * p.rho, vol_j * q.rho);
        let vij = p.v - q.v;
        let r2 = r * r;
        let inv_r2 = 1.0 / (r2 + self.eta2);
        // The force on i per unit mass of j (and on j, with the sign turned, per unit mass
        // of i): pressure, artificial viscosity, cleaning, laminar viscosity.
        let mut coef = pressure_coefficient(p.po, q.po);
        if self.alpha > 0.0 {
            let vr = vij.dot(&d);
            if vr < 0.0 {
                let c_bar = 0.5 * (p.c + q.c);
                coef += monaghan_term(self.alpha, c_bar, self.h, vr, r2, self.eta2_av) * 2.0
                    / (p.rho + q.rho);
            }
        }
        if let Some(psi) = self.psi {
            coef += cleaning_coefficient(psi[i], p.inv_rho, psi[j], q.inv_rho);
        }
        let mut force = grad * coef;
        if self.viscous {
            let visc = morris_coefficient(1.0, self.nu, p.inv_rho, q.inv_rho);
            force += self.viscous_form.pair_inv(visc, fr, r2, inv_r2, &vij, &d);
        }
        // v_ij . grad W_ij: the divergence's and the psi rate's factor, the same for both.
        let vg = vij.dot(&grad);
        let mut mine = s;
        let mut share = FluidSums::zero();
        mine.a += force * m_j;
        share.a = -(force * m_i);
        if self.delta {
            let drho = match self.delta_hydro {
                // The hydrostatic difference rho^H_j - rho^H_i = -(rho / c^2) g . d taken out
                // (`d = x_i - x_j`; at rest grad p = rho g, dp = c^2 drho), with the pair's
                // mean of rho / c^2.
                Some(g) => q.rho - p.rho + g.dot(&d) * (0.5 * (self.hydro_k[i] + self.hydro_k[j])),
                None => q.rho - p.rho,
            };
            // The density gradients belong to Antuono's form only (the shift correction
            // computes them too).
            let grad_rho = self.delta_gradients.then_some((&p.grad_rho, &q.grad_rho));
            let flux = delta_flux(&d, drho, inv_r2, grad_rho, &grad);
            mine.delta += vol_j * flux;
            share.delta = -(vol_i * flux);
        }
        if self.psi.is_some() {
            let c2 = self.c0 * self.c0;
            mine.dpsi += c2 * m_j * vg;
            share.dpsi = c2 * m_i * vg;
        }
        if SHIFT {
            let weighted = grad * self.shift_weight(wr);
            mine.conc += weighted * vol_j;
            share.conc = -(weighted * vol_i);
        }
        if DIVC {
            let outer = vector_term(&grad, 1.0, &vij);
            mine.grad_v -= outer * vol_j;
            share.grad_v = -(outer * vol_i);
        } else {
            mine.div -= vol_j * vg;
            share.div = -(vol_i * vg);
        }
        (mine, share)
    }

    /// One wall neighbour's contribution (Adami et al. 2012: the wall particle carries the
    /// extrapolated pressure and density, and the no-slip ghost velocity for viscosity).
    #[inline(always)]
    fn wall_pair<const SHIFT: bool, const DIVC: bool>(
        &self,
        me: &Own<D>,
        s: WallSums<D>,
        j: usize,
        d: Vector<D>,
        r: f64,
    ) -> WallSums<D> {
        let (wr, fr) = self.kernel_terms::<SHIFT>(r);
        let grad = d * fr;
        let st = &self.wall_state[j];
        let rho_w = st.rho;
        let vol_w = self.walls.vol[j];
        let m_w = rho_w * vol_w;
        let r2 = r * r;
        let mut coef = pressure_coefficient(me.po, st.p / (rho_w * rho_w));
        let v_rel = me.v - st.v_visc;
        let vr = v_rel.dot(&d);
        if self.alpha > 0.0 && vr < 0.0 {
            coef += monaghan_term(self.alpha, self.c0, self.h, vr, r2, self.eta2_av) * 2.0
                / (me.rho + rho_w);
        }
        let mut a = s.a + grad * (m_w * coef);
        if self.viscous && !self.free_slip {
            let visc = morris_coefficient(m_w, self.nu, me.inv_rho, 1.0 / rho_w);
            a += v_rel * laplacian_factor(visc, fr, r2, self.eta2);
        }
        let conc = if SHIFT {
            s.conc + grad * (vol_w * self.shift_weight(wr))
        } else {
            s.conc
        };
        let dv = me.v - self.walls.v[j];
        let (grad_v, div) = if DIVC {
            (s.grad_v - vector_term(&grad, vol_w, &dv), s.div)
        } else {
            (s.grad_v, s.div - vol_w * dv.dot(&grad))
        };
        WallSums {
            a,
            grad_v,
            div,
            conc,
        }
    }

    /// The rates of particle `i` from its sums: the body force, the density rate, the
    /// shifting velocity with its free-surface rule, the psi rate.
    #[inline(always)]
    fn finish<const SHIFT: bool, const DIVC: bool>(
        &self,
        i: usize,
        me: &Own<D>,
        fluid: FluidSums<D>,
        walls: Option<WallSums<D>>,
    ) -> Rates<D> {
        let (mut a, mut grad_v, mut div, mut conc) = (fluid.a, fluid.grad_v, fluid.div, fluid.conc);
        if let Some(w) = walls {
            a += w.a;
            grad_v += w.grad_v;
            div += w.div;
            conc += w.conc;
        }
        if let Some(g) = self.accel {
            a += g;
        }
        let gi = &self.geometry[i];
        // -div v: plain trace of the raw gradient, or with the renormalisation L (exact
        // for linear fields, also where the support is cut by a free surface).
        let neg_div = if DIVC {
            -gi.l_all.component_mul(&grad_v).sum()
        } else {
            -div
        };
        let mut drho = me.rho * neg_div + self.delta_coef * fluid.delta;
        let mut shift = Vector::<D>::zeros();
        if SHIFT && gi.lambda > LAMBDA_SPRAY {
            shift = -conc * self.shift_scale;
            if self.free_surface && gi.lambda < LAMBDA_NEAR {
                shift = free_surface_rule(shift, &gi.normal, gi.lambda < LAMBDA_SURFACE);
            }
            shift = cap_length(shift, self.max_shift_speed);
            if self.correct {
                // The particle moves with v + u_s: its values change at the convective
                // rate of the shift.
                a += gi.grad_v * shift;
                drho += shift.dot(&me.grad_rho);
            }
        }
        let psi_raw = self.psi.map_or(0.0, |s| s[i]);
        Rates {
            a,
            drho,
            dpsi: fluid.dpsi + cleaning_damping(self.sigma, self.c0, psi_raw, self.h),
            shift,
        }
    }

    fn run<const SHIFT: bool, const DIVC: bool>(
        &self,
        fluid_list: &sph_core::CellList<D>,
        wall_list: Option<&sph_core::CellList<D>>,
        scratch: &mut RatesScratch<D>,
        out: &mut [Rates<D>],
    ) {
        let support = self.kernel.support();
        let (f, w) = (self.fluid, self.walls);
        let sums = &mut scratch.sums;
        sums.clear();
        sums.resize(out.len(), FluidSums::zero());
        fluid_list.par_pair_sweep(
            &f.x,
            support,
            sums,
            &mut scratch.shares,
            FluidSums::zero(),
            |s, i, j, d, r| self.fluid_pair::<SHIFT, DIVC>(s, i, j, d, r),
            |o, share| o.add::<SHIFT, DIVC>(share),
        );
        let sums = &scratch.sums;
        par_gather(out, |i, out| {
            let xi = f.x[i];
            let p = &self.pair[i];
            let me = Own {
                v: p.v,
                rho: p.rho,
                po: p.po,
                inv_rho: p.inv_rho,
                grad_rho: p.grad_rho,
            };
            let walls = wall_list.map(|wl| {
                let zero = WallSums {
                    a: Vector::zeros(),
                    grad_v: Mat::zeros(),
                    div: 0.0,
                    conc: Vector::zeros(),
                };
                wl.fold_neighbours(&xi, &w.x, support, zero, |s, j, d, r| {
                    self.wall_pair::<SHIFT, DIVC>(&me, s, j, d, r)
                })
            });
            *out = self.finish::<SHIFT, DIVC>(i, &me, sums[i], walls);
        });
    }
}

impl<K: KernelShape, const D: usize> Wcsph<K, D> {
    /// Continuity with the delta term, pressure gradient, artificial and laminar viscosity,
    /// body forces, wall interactions and divergence cleaning.
    pub(crate) fn rates_pass(&mut self, frame: &Frame<K, D>) {
        if self.opts.tvf {
            return self.rates_tvf(frame);
        }
        let k = &frame.kernel;
        let h = k.h;
        let u_ref = frame.u_ref;
        // The shifting speed (`sph_core::terms::shifting::shift_speed`): a fluid at rest
        // under a free surface is not shifted.
        let u_shift = if self.opts.shifting {
            shift_speed(frame.free_surface, frame.fluid.max_speed(), u_ref)
        } else {
            u_ref
        };
        if self.delta_hydro.is_some() {
            hydrostatic_factors(&self.pair, &mut self.hydro_k);
        }
        let pass = RatesPass {
            kernel: k,
            fluid: &frame.fluid,
            walls: &frame.walls,
            wall_state: &self.wall_state,
            geometry: &self.geometry,
            pair: &self.pair,
            psi: if self.opts.cleaning {
                frame.fluid.scalar(PSI)
            } else {
                None
            },
            h,
            eta2: eta2(h),
            eta2_av: MONAGHAN_ETA2_OVER_H2 * h * h,
            delta_coef: self.opts.delta * h * frame.c0,
            delta: self.opts.delta > 0.0,
            delta_hydro: self.delta_hydro,
            delta_gradients: self.opts.delta_form == DeltaForm::Antuono,
            hydro_k: &self.hydro_k,
            alpha: self.opts.alpha,
            nu: frame.nu,
            viscous: frame.nu > 0.0,
            viscous_form: self.opts.viscous_form,
            free_slip: frame.slip == WallSlip::FreeSlip,
            c0: frame.c0,
            accel: frame.accel,
            sigma: self.opts.cleaning_sigma,
            free_surface: frame.free_surface,
            correct: self.opts.shifting && self.opts.shift_correct,
            // Shifting (Sun et al. 2017): u_s = -coeff h U grad C~, never faster than the
            // reference speed.
            inv_w_dx: 1.0 / k.w(h / self.opts.hdx),
            shift_scale: self.opts.shift_coeff * h * u_shift,
            max_shift_speed: u_ref.max(1e-12),
        };
        let fl = &frame.fluid_list;
        let wl = frame.has_walls.then_some(&frame.wall_list);
        let (scratch, out) = (&mut self.rates_scratch, &mut self.rates);
        match (self.opts.shifting, self.opts.div_correction) {
            (false, false) => pass.run::<false, false>(fl, wl, scratch, out),
            (true, false) => pass.run::<true, false>(fl, wl, scratch, out),
            (false, true) => pass.run::<false, true>(fl, wl, scratch, out),
            (true, true) => pass.run::<true, true>(fl, wl, scratch, out),
        }
    }
}

/// `rho / c^2` of every particle (Fourtakas's delta term: the density difference of the
/// hydrostatic profile per unit `g . dx`), from the sound speed of its pair state.
fn hydrostatic_factors<const D: usize>(pair: &[PairState<D>], out: &mut Vec<f64>) {
    use rayon::prelude::*;
    out.resize(pair.len(), 0.0);
    out.par_iter_mut()
        .zip(pair.par_iter())
        .with_min_len(4096)
        .for_each(|(k, p)| *k = p.rho / (p.c * p.c));
}
