//! The WCSPH solver: state, the passes of one rate evaluation, integration and restart.
//!
//! Passes (each runs only when the scene or the options need it, and is timed by name):
//! `neighbours` (wrap, cell sort), `eos`, `walls` (Adami et al. 2012 extrapolation),
//! `geometry` (renormalisation matrix and density gradient for delta-SPH, free-surface
//! detection, shifting), `rates` (continuity + delta term, pressure, viscosities, cleaning),
//! `integrate`, `diagnostics` (blow-up checks).

use crate::options::{DeltaForm, WcsphOptions};
use nalgebra::SMatrix;
use sph_core::boundary::{extrapolate_wall_state, WallSlip, WallState};
use sph_core::diagnostics::{check_state, BlowUpBounds};
use sph_core::eos::EquationOfState;
use sph_core::io::Checkpoint;
use sph_core::neighbours::{par_gather, SkinTracker};
use sph_core::particles::{permute_field, PermuteScratch};
use sph_core::solver::Probe;
use sph_core::time::{Integrable, RunClock, StepLimits};
use sph_core::{
    CellList, Fields, GridSpec, Kernel, KernelShape, OptionMap, ParticleSet, Scene, Solver,
    SolverError, StepInfo, Timings, Vector,
};

type Mat<const D: usize> = SMatrix<f64, D, D>;

/// Per-particle output of the geometry pass (renormalisation-based quantities).
#[derive(Clone, Copy, Debug)]
struct Geometry<const D: usize> {
    /// Renormalised density gradient (delta-SPH of Antuono et al.; shift correction).
    grad_rho: Vector<D>,
    /// Renormalised velocity gradient, `G_ab = d v_a / d x_b` (shift correction).
    grad_v: Mat<D>,
    /// Smallest eigenvalue of the moment matrix (1 inside, below 0.55 on a free surface).
    lambda: f64,
    /// Outward unit normal where the kernel support is cut (zero inside).
    normal: Vector<D>,
    /// Inverse moment matrix over fluid and wall neighbours (velocity-divergence correction).
    l_all: Mat<D>,
}

impl<const D: usize> Default for Geometry<D> {
    fn default() -> Self {
        Self {
            grad_rho: Vector::zeros(),
            grad_v: Mat::zeros(),
            lambda: 1.0,
            normal: Vector::zeros(),
            l_all: Mat::identity(),
        }
    }
}

/// Per-particle rates.
#[derive(Clone, Copy, Debug)]
struct Rates<const D: usize> {
    a: Vector<D>,
    drho: f64,
    dpsi: f64,
    /// Shifting velocity: the particle moves with `v + shift`.
    shift: Vector<D>,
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

/// The state of a fluid particle as its neighbours read it, in one cache line (2D).
#[derive(Clone, Copy, Debug)]
#[repr(align(64))]
struct PairState<const D: usize> {
    v: Vector<D>,
    rho: f64,
    vol: f64,
    /// p / rho^2.
    po: f64,
    inv_rho: f64,
    /// Renormalised density gradient (zero unless the geometry pass computes it).
    grad_rho: Vector<D>,
}

impl<const D: usize> Default for PairState<D> {
    fn default() -> Self {
        Self {
            v: Vector::zeros(),
            rho: 1.0,
            vol: 0.0,
            po: 0.0,
            inv_rho: 1.0,
            grad_rho: Vector::zeros(),
        }
    }
}

/// Name of the divergence-cleaning scalar field in the fluid set.
const PSI: &str = "psi";
/// Free-surface thresholds on the smallest moment eigenvalue (Marrone et al. 2010).
const LAMBDA_SURFACE: f64 = 0.55;
const LAMBDA_NEAR: f64 = 0.9;

/// Weakly compressible SPH with delta-SPH diffusion, for kernel shape `K` in `D` dimensions.
pub struct Wcsph<K: KernelShape, const D: usize> {
    opts: WcsphOptions,
    kernel: Kernel<K, D>,
    eos: EquationOfState,
    accel: Option<Vector<D>>,
    nu: f64,
    slip: WallSlip,
    free_surface: bool,
    has_walls: bool,
    u_ref: f64,
    c0: f64,
    limits: StepLimits,
    bounds: BlowUpBounds<D>,

    fluid: ParticleSet<D>,
    walls: ParticleSet<D>,
    stored: ParticleSet<D>,
    fluid_list: CellList<D>,
    wall_list: CellList<D>,
    skin: SkinTracker<D>,
    scratch: PermuteScratch<D>,

    /// What a pair loop reads of neighbour j, packed in one cache line and computed once per
    /// evaluation in the EOS pass (so the pair loops do not divide).
    pair: Vec<PairState<D>>,
    geometry: Vec<Geometry<D>>,
    rates: Vec<Rates<D>>,
    rates_tmp: Vec<Rates<D>>,
    /// Transport-velocity formulation: the summed densities, and `v~ - v` of the previous
    /// evaluation (for the A term).
    summed_rho: Vec<f64>,
    shift_prev: Vec<Vector<D>>,
    /// The step being taken (the transport velocity is `v + dt a_b`).
    dt_step: f64,
    wall_state: Vec<WallState<D>>,
    rates_valid: bool,

    clock: RunClock,
    timings: Timings,
}

impl<K: KernelShape, const D: usize> Wcsph<K, D> {
    /// Builds the solver with parsed options.
    pub fn with_options(scene: &Scene<D>, opts: WcsphOptions) -> Result<Self, SolverError> {
        scene.validate()?;
        let h = opts.hdx * scene.dx;
        let kernel = Kernel::<K, D>::new(h);
        let eos = EquationOfState::for_scene(scene);
        let radius = kernel.support() * (1.0 + opts.skin);
        let spec = GridSpec::new(
            scene.domain_min,
            scene.domain_max,
            radius,
            scene.physics.periodic,
        )?;
        // The state follows from the scene's pressure through this solver's EOS; each particle
        // keeps the volume the scene gave it.
        let mut fluid = scene.fluid.clone();
        for i in 0..fluid.len() {
            let vol = fluid.m[i] / fluid.rho[i];
            fluid.rho[i] = eos.density(fluid.p[i]);
            fluid.m[i] = fluid.rho[i] * vol;
            fluid.vol[i] = vol;
        }
        if opts.cleaning {
            fluid.add_scalar(PSI, 0.0);
        }
        let mut walls = scene.walls.clone();
        for w in 0..walls.len() {
            walls.vol[w] = walls.m[w] / walls.rho[w];
        }
        let mut wall_list = CellList::new(spec.clone());
        let mut scratch = PermuteScratch::default();
        if !walls.is_empty() {
            wall_list.build_and_sort(&mut walls, &mut scratch);
        }
        let n = fluid.len();
        let skin = SkinTracker::new(opts.skin * kernel.support());
        let mut s = Self {
            limits: StepLimits {
                cfl: opts.cfl,
                // The viscous step keeps nu dt lambda_max inside the integrator's stability
                // interval (with a 10% margin): PEC's is half the two-stage methods', and
                // peaked kernels (Wendland C4: 8.6 / h^2 at h/dx = 1.5) need less than 0.125.
                viscous: StepLimits::default().viscous.min(
                    0.9 * opts.integrator.real_stability_limit()
                        / kernel.laplacian_eigen_bound(scene.dx),
                ),
                ..StepLimits::default()
            },
            kernel,
            eos,
            accel: scene.physics.acceleration(),
            nu: scene.physics.viscosity.unwrap_or(0.0),
            slip: scene.physics.wall_slip,
            free_surface: scene.physics.free_surface,
            has_walls: scene.physics.walls,
            u_ref: scene.u_ref.max(scene.max_initial_speed()),
            c0: scene.c0,
            bounds: BlowUpBounds {
                max_speed: opts.max_speed_ratio * scene.u_ref.max(scene.max_initial_speed()),
                ..BlowUpBounds::from_scene(scene, opts.max_density_deviation)
            },
            fluid,
            walls,
            stored: ParticleSet::new(),
            fluid_list: CellList::new(spec),
            wall_list,
            skin,
            scratch,
            pair: vec![PairState::default(); n],
            geometry: vec![Geometry::default(); n],
            rates: vec![Rates::default(); n],
            rates_tmp: Vec::with_capacity(n),
            summed_rho: vec![0.0; n],
            shift_prev: Vec::with_capacity(n),
            dt_step: 0.0,
            wall_state: Vec::new(),
            rates_valid: false,
            clock: RunClock::default(),
            timings: Timings::default(),
            opts,
        };
        s.wall_state = vec![
            WallState {
                p: 0.0,
                rho: s.eos.rho0(),
                v_visc: Vector::zeros(),
                wetted: false,
            };
            s.walls.len()
        ];
        // Index the fluid now, so that probes answer before the first step.
        s.refresh_neighbours();
        Ok(s)
    }

    /// Wraps positions that left the period on a periodic axis and re-indexes, so that the
    /// state seen between steps (fields, probes) lies in the domain.
    fn rewrap_if_outside(&mut self) {
        let spec = self.fluid_list.spec();
        let (lo, len, per) = (spec.origin(), spec.length(), spec.periodic());
        let outside = self
            .fluid
            .x
            .iter()
            .any(|x| (0..D).any(|a| per[a] && (x[a] < lo[a] || x[a] >= lo[a] + len[a])));
        if outside {
            // Wrap and re-index without reordering (the next evaluation sorts): probes and
            // fields between steps then see the wrapped positions.
            let spec = self.fluid_list.spec().clone();
            for x in &mut self.fluid.x {
                spec.wrap(x);
            }
            self.fluid_list.build(&self.fluid.x);
            self.skin = SkinTracker::new(self.skin.skin());
        }
    }

    /// The options in effect.
    pub fn options(&self) -> &WcsphOptions {
        &self.opts
    }

    /// Whether the geometry pass is needed.
    fn needs_geometry(&self) -> bool {
        !self.opts.tvf && self.needs_grad_rho()
            || self.opts.div_correction
            || (self.opts.shifting && self.free_surface)
    }

    /// Wraps periodic positions and rebuilds the fluid cell list when the skin requires it,
    /// reordering the fluid (and the stored state) into cell order.
    fn refresh_neighbours(&mut self) {
        let spec = self.fluid_list.spec().clone();
        if !self.skin.needs_rebuild(&self.fluid.x, &spec) {
            return;
        }
        for x in &mut self.fluid.x {
            spec.wrap(x);
        }
        // The stored state is not wrapped: blends use the minimum image.
        let stored_live = self.stored.len() == self.fluid.len();
        self.fluid_list.build(&self.fluid.x);
        let order = self.fluid_list.order();
        if !order.iter().enumerate().all(|(i, &k)| i as u32 == k) {
            self.fluid.permute(order, &mut self.scratch);
            if stored_live {
                self.stored.permute(order, &mut self.scratch);
            }
            // Rates and shifts travel with their particles (the PEC predictor reuses them);
            // the geometry is recomputed before it is read.
            permute_field(&mut self.rates, order, &mut self.rates_tmp);
        }
        self.fluid_list.mark_sorted();
        self.skin.record(&self.fluid.x);
    }

    /// Pressure from density, the volume `m / rho` and the packed pair state.
    fn eos_pass(&mut self) {
        use rayon::prelude::*;
        let eos = self.eos;
        let f = &mut self.fluid;
        f.p.par_iter_mut()
            .zip(f.vol.par_iter_mut())
            .zip(self.pair.par_iter_mut())
            .zip(f.rho.par_iter().zip(f.m.par_iter()).zip(f.v.par_iter()))
            .with_min_len(1024)
            .for_each(|(((p, vol), ps), ((rho, m), v))| {
                *p = eos.pressure(*rho);
                let ir = 1.0 / rho;
                *vol = m * ir;
                *ps = PairState {
                    v: *v,
                    rho: *rho,
                    vol: *vol,
                    po: *p * ir * ir,
                    inv_rho: ir,
                    grad_rho: Vector::zeros(),
                };
            });
    }

    fn walls_pass(&mut self) {
        extrapolate_wall_state(
            &self.walls,
            &self.fluid,
            &self.fluid_list,
            &self.kernel,
            &self.eos,
            self.accel,
            self.walls.vector("a"),
            self.slip,
            &mut self.wall_state,
        );
        for (w, s) in self.wall_state.iter().enumerate() {
            self.walls.p[w] = s.p;
            self.walls.rho[w] = s.rho;
        }
    }

    /// Renormalised density and velocity gradients, free-surface indicator and normal, and
    /// the inverse moment matrix, from one sweep over the neighbours; each only when needed.
    fn geometry_pass(&mut self) {
        let k = &self.kernel;
        let support = k.support();
        let f = &self.fluid;
        let ps = &self.pair;
        let w = &self.walls;
        let (fl, wl) = (&self.fluid_list, &self.wall_list);
        let has_walls = self.has_walls;
        let need_grad_rho = self.needs_grad_rho();
        let need_grad_v = self.opts.shifting && self.opts.shift_correct;
        let div_correction = self.opts.div_correction;
        let free_surface = self.free_surface;
        par_gather(&mut self.geometry, |i, out| {
            let xi = f.x[i];
            let (rho_i, v_i) = (f.rho[i], f.v[i]);
            // (moment matrix, raw density gradient, kernel-gradient sum, raw velocity gradient)
            type Acc<const D: usize> = (Mat<D>, Vector<D>, Vector<D>, Mat<D>);
            let zero: Acc<D> = (Mat::zeros(), Vector::zeros(), Vector::zeros(), Mat::zeros());
            let pair = |(m, g, c, gv): Acc<D>,
                        vol: f64,
                        rho_j: f64,
                        v_j: &Vector<D>,
                        d: Vector<D>,
                        r: f64|
             -> Acc<D> {
                let grad = d * k.f_ij(r);
                let m = m - (grad * vol) * d.transpose();
                let g = if need_grad_rho {
                    g + grad * (vol * (rho_j - rho_i))
                } else {
                    g
                };
                let c = if free_surface { c + grad * vol } else { c };
                let gv = if need_grad_v {
                    gv + ((v_j - v_i) * vol) * grad.transpose()
                } else {
                    gv
                };
                (m, g, c, gv)
            };
            let (m_f, g, c, gv) = fl.fold_neighbours(&xi, &f.x, support, zero, |acc, j, d, r| {
                let q = &ps[j];
                pair(acc, q.vol, q.rho, &q.v, d, r)
            });
            let (m_all, c) = if has_walls {
                let (mw, _, cw, _) =
                    wl.fold_neighbours(&xi, &w.x, support, zero, |acc, j, d, r| {
                        pair(acc, w.vol[j], w.rho[j], &w.v[j], d, r)
                    });
                (m_f + mw, c + cw)
            } else {
                (m_f, c)
            };
            let l_f = m_f.try_inverse();
            let l_all = m_all.try_inverse();
            let mut geo = Geometry::default();
            if need_grad_rho {
                geo.grad_rho = l_f.map_or(g, |l| l * g);
            }
            if need_grad_v {
                geo.grad_v = l_f.map_or(gv, |l| gv * l.transpose());
            }
            if free_surface {
                geo.lambda = min_eigenvalue(&m_all);
                // Outward: the kernel sum decreases across the surface.
                let gc = l_all.map_or(c, |l| l * c);
                let nn = gc.norm();
                if geo.lambda < LAMBDA_NEAR && nn > 0.0 {
                    geo.normal = -gc / nn;
                }
            }
            if div_correction {
                geo.l_all = l_all.unwrap_or_else(Mat::identity);
            }
            *out = geo;
        });
        if need_grad_rho {
            for (p, g) in self.pair.iter_mut().zip(&self.geometry) {
                p.grad_rho = g.grad_rho;
            }
        }
    }

    /// Whether the renormalised density gradient is needed (Antuono's delta term, or the
    /// shift correction).
    fn needs_grad_rho(&self) -> bool {
        (self.opts.delta > 0.0 && self.opts.delta_form == DeltaForm::Antuono)
            || (self.opts.shifting && self.opts.shift_correct)
    }

    /// Continuity with the delta term, pressure gradient, artificial and laminar viscosity,
    /// body forces, wall interactions and divergence cleaning.
    fn rates_pass(&mut self) {
        if self.opts.tvf {
            return self.rates_tvf();
        }
        // The shifting sum and the full velocity-gradient matrix are accumulated only in the
        // variants that need them, so that the others keep their sums in registers.
        match (self.opts.shifting, self.opts.div_correction) {
            (false, false) => self.rates_impl::<false, false>(),
            (true, false) => self.rates_impl::<true, false>(),
            (false, true) => self.rates_impl::<false, true>(),
            (true, true) => self.rates_impl::<true, true>(),
        }
    }

    fn rates_impl<const SHIFT: bool, const DIVC: bool>(&mut self) {
        let k = &self.kernel;
        let h = k.h;
        let support = k.support();
        // Regularisation of 1/r^2 in the pair terms. Morris et al. (1997) use 0.01 h^2, which
        // biases the viscous Laplacian low by 1.3% on a lattice at h/dx = 1.5 (measured by
        // lattice sums): distinct particles are never that close, so a much smaller guard is used.
        let eta2 = 1e-4 * h * h;
        // Monaghan's artificial viscosity keeps its customary 0.01 h^2.
        let eta2_av = 0.01 * h * h;
        let f = &self.fluid;
        let w = &self.walls;
        let ws = &self.wall_state;
        let geo = &self.geometry;
        let (fl, wl) = (&self.fluid_list, &self.wall_list);
        let has_walls = self.has_walls;
        let delta_coef = self.opts.delta * h * self.c0;
        let delta = self.opts.delta > 0.0;
        let alpha = self.opts.alpha;
        let nu = self.nu;
        let viscous = nu > 0.0;
        let free_slip = self.slip == WallSlip::FreeSlip;
        let c0 = self.c0;
        let accel = self.accel;
        let psi = if self.opts.cleaning {
            f.scalar(PSI)
        } else {
            None
        };
        let ch2 = c0 * c0;
        let sigma = self.opts.cleaning_sigma;
        let ps = &self.pair;
        let eos = self.eos;
        let free_surface = self.free_surface;
        let correct = SHIFT && self.opts.shift_correct;
        // Shifting (Sun et al. 2017): u_s = -coeff h U grad C~, with the anti-pairing weight
        // 1 + R (W / W(dx))^n, R = 0.2, n = 4; never faster than the reference speed.
        let inv_w_dx = 1.0 / k.w(h / self.opts.hdx);
        let shift_scale = self.opts.shift_coeff * h * self.u_ref;
        let max_shift_speed = self.u_ref.max(1e-12);
        let shift_weight = |w: f64| {
            let q = w * inv_w_dx;
            let q2 = q * q;
            1.0 + 0.2 * q2 * q2
        };
        par_gather(&mut self.rates, |i, out| {
            let xi = f.x[i];
            let PairState {
                v: vi,
                rho: rho_i,
                po: po_i,
                inv_rho: ir_i,
                grad_rho: gr_i,
                ..
            } = ps[i];
            let c_i = eos.sound_speed(rho_i);
            let psi_i = psi.map_or(0.0, |s| s[i] * ir_i * ir_i);
            // (acceleration, raw velocity gradient sum V (v_j - v_i) grad^T (DIVC) or its
            // trace, delta sum, psi rate, shifting sum (SHIFT))
            type Acc<const D: usize> = (Vector<D>, Mat<D>, f64, f64, f64, Vector<D>);
            let zero: Acc<D> = (
                Vector::zeros(),
                Mat::zeros(),
                0.0,
                0.0,
                0.0,
                Vector::zeros(),
            );
            let (mut a, mut gv, mut tr, dsum, dpsi, mut csum) = fl.fold_neighbours(
                &xi,
                &f.x,
                support,
                zero,
                |(a, gv, tr, dsum, dpsi, csum), j, d, r| {
                    let (wr, fr) = if SHIFT {
                        k.w_and_f_ij(r)
                    } else {
                        (0.0, k.f_ij(r))
                    };
                    let grad = d * fr;
                    let q = &ps[j];
                    let vol_j = q.vol;
                    let m_j = vol_j * q.rho;
                    let vij = vi - q.v;
                    let r2 = r * r;
                    let inv_r2 = 1.0 / (r2 + eta2);
                    let mut coef = -m_j * (po_i + q.po);
                    if alpha > 0.0 {
                        let vr = vij.dot(&d);
                        if vr < 0.0 {
                            let mu = h * vr / (r2 + eta2_av);
                            let c_bar = 0.5 * (c_i + eos.sound_speed(q.rho));
                            coef += m_j * alpha * c_bar * mu * 2.0 / (rho_i + q.rho);
                        }
                    }
                    let mut a = a + grad * coef;
                    if viscous {
                        a += vij * (m_j * nu * (ir_i + q.inv_rho) * fr * r2 * inv_r2);
                    }
                    let dsum = if delta {
                        let psi_ij = -d * (2.0 * (q.rho - rho_i) * inv_r2) - (gr_i + q.grad_rho);
                        dsum + vol_j * psi_ij.dot(&grad)
                    } else {
                        dsum
                    };
                    let dpsi = if let Some(ps) = psi {
                        let ir_j = q.inv_rho;
                        a -= grad * (m_j * (psi_i + ps[j] * ir_j * ir_j));
                        dpsi + ch2 * m_j * vij.dot(&grad)
                    } else {
                        dpsi
                    };
                    let csum = if SHIFT {
                        csum + grad * (vol_j * shift_weight(wr))
                    } else {
                        csum
                    };
                    let (gv, tr) = if DIVC {
                        (gv - (vij * vol_j) * grad.transpose(), tr)
                    } else {
                        (gv, tr - vol_j * vij.dot(&grad))
                    };
                    (a, gv, tr, dsum, dpsi, csum)
                },
            );
            if has_walls {
                let (aw, gvw, trw, cw) = wl.fold_neighbours(
                    &xi,
                    &w.x,
                    support,
                    (
                        Vector::<D>::zeros(),
                        Mat::<D>::zeros(),
                        0.0,
                        Vector::<D>::zeros(),
                    ),
                    |(a, gv, tr, csum), j, d, r| {
                        let (wr, fr) = if SHIFT {
                            k.w_and_f_ij(r)
                        } else {
                            (0.0, k.f_ij(r))
                        };
                        let grad = d * fr;
                        let st = &ws[j];
                        let rho_w = st.rho;
                        let vol_w = w.vol[j];
                        let m_w = rho_w * vol_w;
                        let r2 = r * r;
                        let mut coef = -m_w * (po_i + st.p / (rho_w * rho_w));
                        let v_rel = vi - st.v_visc;
                        let vr = v_rel.dot(&d);
                        if alpha > 0.0 && vr < 0.0 {
                            let mu = h * vr / (r2 + eta2_av);
                            coef += m_w * alpha * c0 * mu / (0.5 * (rho_i + rho_w));
                        }
                        let mut a = a + grad * coef;
                        if viscous && !free_slip {
                            a += v_rel * (m_w * nu * (ir_i + 1.0 / rho_w) * fr * r2 / (r2 + eta2));
                        }
                        let csum = if SHIFT {
                            csum + grad * (vol_w * shift_weight(wr))
                        } else {
                            csum
                        };
                        let vw = (vi - w.v[j]) * vol_w;
                        let (gv, tr) = if DIVC {
                            (gv - vw * grad.transpose(), tr)
                        } else {
                            (gv, tr - vw.dot(&grad))
                        };
                        (a, gv, tr, csum)
                    },
                );
                a += aw;
                gv += gvw;
                tr += trw;
                csum += cw;
            }
            if let Some(g) = accel {
                a += g;
            }
            let gi = &geo[i];
            // -div v: plain trace of the raw gradient, or with the renormalisation L (exact
            // for linear fields, also where the support is cut by a free surface).
            let neg_div = if DIVC {
                -gi.l_all.component_mul(&gv).sum()
            } else {
                -tr
            };
            let mut drho = rho_i * neg_div + delta_coef * dsum;
            let mut shift = Vector::<D>::zeros();
            if SHIFT && gi.lambda > 0.2 {
                shift = -csum * shift_scale;
                if free_surface && gi.lambda < LAMBDA_NEAR {
                    // Near a free surface only the tangential part is kept.
                    let n = gi.normal;
                    shift -= n * n.dot(&shift);
                    if gi.lambda < LAMBDA_SURFACE {
                        shift *= 0.5;
                    }
                }
                let s = shift.norm();
                if s > max_shift_speed {
                    shift *= max_shift_speed / s;
                }
                if correct {
                    // The particle moves with v + u_s: its values change at the convective
                    // rate of the shift.
                    a += gi.grad_v * shift;
                    drho += shift.dot(&gr_i);
                }
            }
            let psi_raw = psi.map_or(0.0, |s| s[i]);
            *out = Rates {
                a,
                drho,
                dpsi: dpsi - sigma * c0 * psi_raw / h,
                shift,
            };
        });
    }

    /// Summation density `rho_i = sum_j m_j W_ij` over fluid and wall particles (the
    /// transport-velocity formulation's density).
    fn density_pass(&mut self) {
        let k = &self.kernel;
        let support = k.support();
        let f = &self.fluid;
        let w = &self.walls;
        let (fl, wl) = (&self.fluid_list, &self.wall_list);
        let has_walls = self.has_walls;
        par_gather(&mut self.summed_rho, |i, out| {
            let xi = f.x[i];
            let mut rho =
                fl.fold_neighbours(&xi, &f.x, support, 0.0, |s, j, _d, r| s + f.m[j] * k.w(r));
            if has_walls {
                rho +=
                    wl.fold_neighbours(&xi, &w.x, support, 0.0, |s, j, _d, r| s + w.m[j] * k.w(r));
            }
            *out = rho;
        });
        self.fluid.rho.copy_from_slice(&self.summed_rho);
    }

    /// Momentum of the transport-velocity formulation (Adami, Hu & Adams 2013):
    /// `dv_i/dt = 1/m_i sum_j (V_i^2 + V_j^2) [-p~_ij grad W + (A_i + A_j)/2 . grad W
    /// + eta~_ij F_ij v_ij] + g`, with `p~_ij = (rho_j p_i + rho_i p_j) / (rho_i + rho_j)`,
    /// `A = rho v (v~ - v)`, and the transport velocity `v~ = v + dt a_b`,
    /// `a_b = -p_b / m_i sum_j (V_i^2 + V_j^2) grad W`. The A term uses the previous
    /// evaluation's `v~ - v`.
    fn rates_tvf(&mut self) {
        let k = &self.kernel;
        let support = k.support();
        let h = k.h;
        let eta2 = 1e-4 * h * h;
        let f = &self.fluid;
        let w = &self.walls;
        let ws = &self.wall_state;
        let ps = &self.pair;
        let (fl, wl) = (&self.fluid_list, &self.wall_list);
        let has_walls = self.has_walls;
        let nu = self.nu;
        let free_slip = self.slip == WallSlip::FreeSlip;
        let accel = self.accel;
        let p_b = self.opts.tvf_pb;
        let dt = self.dt_step;
        let prev = &self.shift_prev;
        par_gather(&mut self.rates, |i, out| {
            let xi = f.x[i];
            let q_i = ps[i];
            let (rho_i, vol_i) = (q_i.rho, q_i.vol);
            let p_i = q_i.po * rho_i * rho_i;
            let m_i = vol_i * rho_i;
            let vi = q_i.v;
            let us_i = prev[i];
            let vi2 = vol_i * vol_i;
            // (momentum sum, background-pressure sum)
            let zero = (Vector::<D>::zeros(), Vector::<D>::zeros());
            let (mut a, mut ab) =
                fl.fold_neighbours(&xi, &f.x, support, zero, |(a, ab), j, d, r| {
                    let fr = k.f_ij(r);
                    let grad = d * fr;
                    let q = &ps[j];
                    let vv = vi2 + q.vol * q.vol;
                    let p_j = q.po * q.rho * q.rho;
                    let p_ij = (q.rho * p_i + rho_i * p_j) / (rho_i + q.rho);
                    let vij = vi - q.v;
                    // (A_i + A_j) . grad W / 2 with A = rho v (v~ - v)^T.
                    let a_term =
                        (vi * (rho_i * us_i.dot(&grad)) + q.v * (q.rho * prev[j].dot(&grad))) * 0.5;
                    let eta_i = rho_i * nu;
                    let eta_j = q.rho * nu;
                    let eta_ij = if nu > 0.0 {
                        2.0 * eta_i * eta_j / (eta_i + eta_j)
                    } else {
                        0.0
                    };
                    let visc = vij * (eta_ij * fr * r * r / (r * r + eta2));
                    (a + (grad * (-p_ij) + a_term + visc) * vv, ab + grad * vv)
                });
            if has_walls {
                let (aw, abw) = wl.fold_neighbours(&xi, &w.x, support, zero, |(a, ab), j, d, r| {
                    let fr = k.f_ij(r);
                    let grad = d * fr;
                    let st = &ws[j];
                    let vol_w = w.vol[j];
                    let vv = vi2 + vol_w * vol_w;
                    let p_ij = (st.rho * p_i + rho_i * st.p) / (rho_i + st.rho);
                    let a_term = vi * (0.5 * rho_i * us_i.dot(&grad));
                    let mut t = grad * (-p_ij) + a_term;
                    if nu > 0.0 && !free_slip {
                        let eta_i = rho_i * nu;
                        let eta_w = st.rho * nu;
                        let eta_ij = 2.0 * eta_i * eta_w / (eta_i + eta_w);
                        t += (vi - st.v_visc) * (eta_ij * fr * r * r / (r * r + eta2));
                    }
                    (a + t * vv, ab + grad * vv)
                });
                a += aw;
                ab += abw;
            }
            a /= m_i;
            ab *= -p_b / m_i;
            if let Some(g) = accel {
                a += g;
            }
            *out = Rates {
                a,
                drho: 0.0,
                dpsi: 0.0,
                shift: ab * dt,
            };
        });
    }

    /// The time step from the current state and rates, shortened to land on the end time.
    fn next_dt(&self) -> Result<f64, SolverError> {
        let (vmax, amax, rhomax) = self
            .fluid
            .v
            .iter()
            .zip(&self.rates)
            .zip(&self.fluid.rho)
            .fold((0.0f64, 0.0f64, 0.0f64), |(v, a, r), ((vi, ri), rho)| {
                (
                    v.max(vi.norm_squared()),
                    a.max(ri.a.norm_squared()),
                    r.max(*rho),
                )
            });
        let c = self.eos.sound_speed(rhomax).max(self.c0);
        let (dt, limit) = self
            .limits
            .dt(self.kernel.h, c + vmax.sqrt(), self.nu, amax.sqrt());
        Ok(self.clock.fit(dt, limit)?)
    }
}

/// Smallest eigenvalue of a symmetric matrix (closed form in 1D and 2D).
fn min_eigenvalue<const D: usize>(m: &Mat<D>) -> f64 {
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

impl<K: KernelShape, const D: usize> Integrable for Wcsph<K, D> {
    type Error = SolverError;

    fn eval_rates(&mut self, _t: f64) -> Result<(), SolverError> {
        let mut timings = std::mem::take(&mut self.timings);
        timings.time("neighbours", || self.refresh_neighbours());
        if self.opts.tvf {
            timings.time("density", || self.density_pass());
            self.shift_prev.clear();
            self.shift_prev.extend(self.rates.iter().map(|r| r.shift));
        }
        timings.time("eos", || self.eos_pass());
        if self.has_walls {
            timings.time("walls", || self.walls_pass());
        }
        if self.needs_geometry() {
            timings.time("geometry", || self.geometry_pass());
        }
        timings.time("rates", || self.rates_pass());
        self.timings = timings;
        Ok(())
    }

    fn store(&mut self) {
        self.stored.clone_from(&self.fluid);
    }

    fn kick(&mut self, dt: f64, from_stored: bool) {
        use rayon::prelude::*;
        let rates = &self.rates;
        let stored = from_stored.then_some(&self.stored);
        let f = &mut self.fluid;
        f.v.par_iter_mut()
            .zip(f.rho.par_iter_mut())
            .enumerate()
            .with_min_len(4096)
            .for_each(|(i, (v, rho))| {
                let (v0, rho0) = stored.map_or((*v, *rho), |s| (s.v[i], s.rho[i]));
                *v = v0 + rates[i].a * dt;
                *rho = rho0 + rates[i].drho * dt;
            });
        if let Some(k) = f.scalar_index(PSI) {
            let psi = &mut f.scalars[k].1;
            for (i, p) in psi.iter_mut().enumerate() {
                let p0 = stored.map_or(*p, |s| s.scalars[k].1[i]);
                *p = p0 + rates[i].dpsi * dt;
            }
        }
    }

    fn drift(&mut self, dt: f64, from_stored: bool) {
        use rayon::prelude::*;
        let shifting = self.opts.shifting || self.opts.tvf;
        let rates = &self.rates;
        let stored = from_stored.then_some(&self.stored);
        let f = &mut self.fluid;
        f.x.par_iter_mut()
            .zip(f.v.par_iter())
            .enumerate()
            .with_min_len(4096)
            .for_each(|(i, (x, v))| {
                let base = stored.map_or(*x, |s| s.x[i]);
                let u = if shifting { v + rates[i].shift } else { *v };
                *x = base + u * dt;
            });
    }

    fn blend_with_stored(&mut self, a: f64) {
        let b = 1.0 - a;
        let psi_k = self.fluid.scalar_index(PSI);
        let spec = self.fluid_list.spec();
        for i in 0..self.fluid.len() {
            let x0 = self.stored.x[i];
            self.fluid.x[i] = x0 + spec.displacement(&self.fluid.x[i], &x0) * b;
            self.fluid.v[i] = self.stored.v[i] * a + self.fluid.v[i] * b;
            self.fluid.rho[i] = self.stored.rho[i] * a + self.fluid.rho[i] * b;
            if let Some(k) = psi_k {
                self.fluid.scalars[k].1[i] =
                    self.stored.scalars[k].1[i] * a + self.fluid.scalars[k].1[i] * b;
            }
        }
    }
}

impl<K: KernelShape, const D: usize> Solver<D> for Wcsph<K, D> {
    fn new(scene: &Scene<D>, options: &mut OptionMap) -> Result<Self, SolverError> {
        let opts = WcsphOptions::from_map(options, scene)?;
        Self::with_options(scene, opts)
    }

    fn step(&mut self) -> Result<StepInfo, SolverError> {
        if !self.rates_valid {
            self.eval_rates(self.clock.time)?;
            self.rates_valid = true;
        }
        let dt = self.next_dt()?;
        self.dt_step = dt;
        let t0 = std::time::Instant::now();
        let before = self.timings.total();
        self.opts.integrator.step(self, self.clock.time, dt)?;
        // Integration time is what the step took beyond the rate passes.
        let passes = self.timings.total() - before;
        self.timings
            .add("integrate", (t0.elapsed().as_secs_f64() - passes).max(0.0));
        self.clock.advance(dt);
        let t_wrap = std::time::Instant::now();
        self.rewrap_if_outside();
        self.timings
            .add("neighbours", t_wrap.elapsed().as_secs_f64());
        let (fluid, time, bounds) = (&self.fluid, self.clock.time, &self.bounds);
        self.timings
            .time("diagnostics", || check_state(fluid, time, bounds))?;
        Ok(StepInfo {
            step: self.clock.steps,
            time: self.clock.time,
            dt,
            iterations: 0,
        })
    }

    fn set_end_time(&mut self, t_end: f64) {
        self.clock.end_time = Some(t_end);
    }

    fn time(&self) -> f64 {
        self.clock.time
    }

    fn steps(&self) -> u64 {
        self.clock.steps
    }

    fn fields(&self) -> Fields<'_, D> {
        Fields {
            fluid: &self.fluid,
            walls: &self.walls,
        }
    }

    fn timings(&self) -> &Timings {
        &self.timings
    }

    fn name(&self) -> &'static str {
        "wcsph"
    }

    fn smoothing_length(&self) -> f64 {
        self.kernel.h
    }

    fn checkpoint(&self) -> Checkpoint<D> {
        let n = self.fluid.len();
        let mut a = Vec::with_capacity(n * D);
        let mut shift = Vec::with_capacity(n * D);
        for i in 0..n {
            a.extend(self.rates[i].a.iter());
            shift.extend(self.rates[i].shift.iter());
        }
        Checkpoint {
            time: self.clock.time,
            step: self.clock.steps,
            fluid: self.fluid.clone(),
            walls: self.walls.clone(),
            values: {
                let mut v = self.clock.checkpoint_values();
                v.push(("rates_valid".into(), self.rates_valid as u8 as f64));
                v
            },
            arrays: vec![
                ("a".into(), a),
                ("drho".into(), self.rates.iter().map(|r| r.drho).collect()),
                ("dpsi".into(), self.rates.iter().map(|r| r.dpsi).collect()),
                ("shift".into(), shift),
            ],
        }
    }

    fn restore(&mut self, cp: &Checkpoint<D>) -> Result<(), SolverError> {
        let n = cp.fluid.len();
        let bad = |m: &str| SolverError::Option(format!("checkpoint does not fit this run: {m}"));
        if cp.walls.len() != self.walls.len() {
            return Err(bad("wall count differs"));
        }
        let get = |name: &str, len: usize| -> Result<&[f64], SolverError> {
            cp.array(name)
                .filter(|a| a.len() == len)
                .ok_or_else(|| bad(name))
        };
        let (a, drho, dpsi, shift) = (
            get("a", n * D)?,
            get("drho", n)?,
            get("dpsi", n)?,
            get("shift", n * D)?,
        );
        self.fluid = cp.fluid.clone();
        self.walls = cp.walls.clone();
        self.clock.restore(cp);
        self.rates_valid = cp.value("rates_valid").unwrap_or(0.0) != 0.0;
        let vec_at = |s: &[f64], i: usize| Vector::<D>::from_fn(|c, _| s[i * D + c]);
        self.rates = (0..n)
            .map(|i| Rates {
                a: vec_at(a, i),
                drho: drho[i],
                dpsi: dpsi[i],
                shift: vec_at(shift, i),
            })
            .collect();
        // Geometry is recomputed by every evaluation before it is read.
        self.geometry = vec![Geometry::default(); n];
        self.pair = vec![PairState::default(); n];
        self.stored = ParticleSet::new();
        self.skin = SkinTracker::new(self.skin.skin());
        // The saved fluid is in the cell order of its last evaluation; re-index it (a
        // reordering, if any, carries the rates along).
        self.refresh_neighbours();
        if self.has_walls {
            self.wall_list
                .build_and_sort(&mut self.walls, &mut self.scratch);
        }
        Ok(())
    }

    fn probe(&self, x: &Vector<D>) -> Option<Probe<D>> {
        sph_core::operators::shepard_probe(x, &self.fluid, &self.fluid_list, &self.kernel)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_core::kernel::{QuinticSpline, WendlandC2};
    use sph_core::Physics;
    use std::f64::consts::PI;

    /// The Taylor-Green field on a periodic lattice with viscosity `nu` (sph-core's sample).
    fn taylor_green(n: usize, nu: f64) -> Scene<2> {
        sph_core::samples::taylor_green(n, 1.0 / nu)
    }

    use sph_core::samples::taylor_green_velocity as tg_velocity;

    /// Lagrangian acceleration of the Taylor-Green field at t = 0: b u + (u . grad) u.
    fn tg_acceleration(x: &Vector<2>, nu: f64) -> Vector<2> {
        let b = -8.0 * PI * PI * nu;
        let (a1, a2) = (2.0 * PI * x[0], 2.0 * PI * x[1]);
        let u = tg_velocity(x);
        // (u.grad)u = -grad p / rho with p = -(cos 2a1 + cos 2a2) / 4.
        let conv = Vector::<2>::new(-PI * (2.0 * a1).sin(), -PI * (2.0 * a2).sin());
        u * b + conv
    }

    fn rates_error<K: KernelShape>(n: usize, opts: &[&str]) -> (f64, f64) {
        let nu = 0.01;
        let scene = taylor_green(n, nu);
        let mut om =
            OptionMap::parse(&opts.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap();
        let o = WcsphOptions::from_map(&mut om, &scene).unwrap();
        let mut s = Wcsph::<K, 2>::with_options(&scene, o).unwrap();
        s.eval_rates(0.0).unwrap();
        let (mut ea, mut na, mut ed) = (0.0f64, 0.0f64, 0.0f64);
        for i in 0..s.fluid.len() {
            let ex = tg_acceleration(&s.fluid.x[i], nu);
            ea = ea.max((s.rates[i].a - ex).norm());
            na = na.max(ex.norm());
            ed = ed.max(s.rates[i].drho.abs());
        }
        (ea / na, ed)
    }

    #[test]
    fn taylor_green_rates_match_the_exact_acceleration() {
        // Exact to the kernel's truncation error: the pressure gradient and viscous term of
        // the initial field against b u + (u . grad) u, and a zero density rate (div u = 0).
        // Measured: 2.29e-2 at N = 40 and 6.5e-3 at N = 80 (second order); the bound on e1 is
        // the measured value with a margin, the ratio between the two is the real check.
        let (e1, d1) =
            rates_error::<QuinticSpline>(40, &["kernel=quintic-spline", "hdx=1.0", "delta=0"]);
        let (e2, d2) =
            rates_error::<QuinticSpline>(80, &["kernel=quintic-spline", "hdx=1.0", "delta=0"]);
        println!("accel rel err {e1:.3e} -> {e2:.3e}, drho {d1:.3e} -> {d2:.3e}");
        assert!(
            e1 < 0.03 && e2 < e1 * 0.6,
            "acceleration error {e1} -> {e2}"
        );
        // On the symmetric lattice the discrete divergence of the field cancels pair by pair.
        assert!(d1 < 1e-12 && d2 < 1e-12, "density rate {d1} -> {d2}");
        let (e3, _) = rates_error::<WendlandC2>(40, &["delta=0.1"]);
        assert!(e3 < 0.05, "wendland acceleration error {e3}");
    }

    fn solver(scene: &Scene<2>, opts: &[&str]) -> Box<dyn Solver<2> + Send> {
        let mut om =
            OptionMap::parse(&opts.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap();
        crate::new_solver(scene, &mut om).unwrap()
    }

    #[test]
    fn checkpoint_restart_is_bit_for_bit() {
        let scene = taylor_green(16, 0.01);
        for opts in [
            vec!["shifting=on", "cleaning=on"],
            vec![
                "integrator=predictor-corrector",
                "shifting=on",
                "shift_correct=on",
            ],
            vec!["integrator=rk2"],
        ] {
            let mut a = solver(&scene, &opts);
            for _ in 0..15 {
                a.step().unwrap();
            }
            let cp = a.checkpoint();
            let dir = std::env::temp_dir().join(format!("wcsph-ckpt-{}", std::process::id()));
            let path = dir.join("state.ckpt");
            cp.write(&path).unwrap();
            for _ in 0..15 {
                a.step().unwrap();
            }
            let mut b = solver(&scene, &opts);
            b.restore(&Checkpoint::read(&path).unwrap()).unwrap();
            for _ in 0..15 {
                b.step().unwrap();
            }
            let _ = std::fs::remove_dir_all(dir);
            assert_eq!(a.time().to_bits(), b.time().to_bits(), "{opts:?}");
            assert_eq!(
                a.fields().fluid,
                b.fields().fluid,
                "{opts:?}: states differ"
            );
        }
    }

    #[test]
    fn a_nan_is_a_blow_up_error_naming_the_particle() {
        let scene = taylor_green(12, 0.01);
        let mut s = solver(&scene, &[]);
        s.step().unwrap();
        let mut cp = s.checkpoint();
        let id = cp.fluid.id[7];
        cp.fluid.v[7][1] = f64::NAN;
        s.restore(&cp).unwrap();
        let err = s.step().unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, SolverError::BlowUp(_)), "{msg}");
        assert!(msg.contains("non-finite"), "{msg}");
        assert!(
            msg.contains(&format!("id {id}")) || msg.contains("particle"),
            "{msg}"
        );
    }

    #[test]
    fn periodic_scene_runs_no_wall_pass_and_stays_in_the_period() {
        let scene = taylor_green(16, 0.01);
        let mut s = solver(&scene, &["shifting=on"]);
        for _ in 0..40 {
            s.step().unwrap();
        }
        let t = s.timings();
        assert!(!t.ran("walls"), "a scene without walls ran the wall pass");
        assert!(t.ran("rates") && t.ran("neighbours"));
        // Without gravity or free surface the diffusive term needs no gradient pass.
        assert!(
            !t.ran("geometry"),
            "periodic shifting flow ran the geometry pass"
        );
        let mut antuono = solver(&scene, &["delta_form=antuono"]);
        antuono.step().unwrap();
        assert!(
            antuono.timings().ran("geometry"),
            "Antuono's term needs the gradient pass"
        );
        for x in &s.fields().fluid.x {
            assert!(
                x.iter().all(|&c| (0.0..1.0).contains(&c)),
                "{x:?} outside the period"
            );
        }
        // Probes answer before the first step and at the lattice they reproduce the field.
        // (Shepard smoothing of the peak: error O((k h)^2), 2% here.)
        let fresh = solver(&taylor_green(40, 0.01), &[]);
        let pr = fresh.probe(&Vector::<2>::new(0.25, 0.5)).unwrap();
        let ex = tg_velocity(&Vector::<2>::new(0.25, 0.5));
        assert!((pr.v - ex).norm() < 0.03, "probe {:?} vs {ex:?}", pr.v);
    }

    #[test]
    fn options_reject_unknown_keys_and_bad_values() {
        let scene = taylor_green(8, 0.01);
        for bad in [
            "kernal=cubic-spline",
            "hdx=0.1",
            "cfl=2",
            "kernel=gauss",
            "alpha=-1",
        ] {
            let mut om = OptionMap::parse(&[bad.to_string()]).unwrap();
            let e = crate::new_solver(&scene, &mut om).err().expect(bad);
            assert!(matches!(e, SolverError::Option(_)), "{bad}: {e}");
        }
    }

    /// A 3D water column at hydrostatic rest in a box open at the top.
    fn column_3d(n: usize) -> Scene<3> {
        use sph_core::geometry::{lattice_box, wall_layers_box};
        let (rho0, g, depth) = (1000.0, 9.81, 0.5);
        let dx = depth / n as f64;
        let c0 = 10.0 * (g * depth).sqrt();
        let eos = EquationOfState::tait(rho0, c0, 0.0);
        let lo = Vector::<3>::zeros();
        let hi = Vector::<3>::new(0.5, 0.5, depth);
        let mut fluid = ParticleSet::new();
        for x in lattice_box(lo, hi, dx) {
            let p = rho0 * g * (depth - x[2]);
            fluid.push(
                x,
                Vector::zeros(),
                eos.density(p),
                p,
                eos.density(p) * dx.powi(3),
            );
        }
        let layers = 4;
        let mut walls = ParticleSet::new();
        for x in wall_layers_box(
            lo,
            hi,
            dx,
            layers,
            [[true, true], [true, true], [true, false]],
        ) {
            walls.push(x, Vector::zeros(), rho0, 0.0, rho0 * dx.powi(3));
        }
        let ext = layers as f64 * dx;
        Scene {
            name: "column-3d".into(),
            domain_min: Vector::<3>::from_element(-ext),
            domain_max: Vector::<3>::new(0.5 + ext, 0.5 + ext, 2.0 * depth),
            dx,
            rho0,
            c0,
            background_pressure: 0.0,
            u_ref: (g * depth).sqrt(),
            physics: Physics {
                gravity: Some(Vector::<3>::new(0.0, 0.0, -g)),
                walls: true,
                free_surface: true,
                ..Default::default()
            },
            fluid,
            walls,
            t_end: 1.0,
        }
    }

    #[test]
    fn three_dimensional_column_stays_at_rest() {
        let scene = column_3d(8);
        let mut om = OptionMap::default();
        let mut s = crate::new_solver(&scene, &mut om).unwrap();
        for _ in 0..150 {
            s.step().unwrap();
        }
        let vmax = s
            .fields()
            .fluid
            .v
            .iter()
            .map(|v| v.norm())
            .fold(0.0, f64::max);
        let u_ref = (9.81f64 * 0.5).sqrt();
        println!(
            "3D column after {} steps (t = {:.4}): max |v| / sqrt(gH) = {:.2e}",
            s.steps(),
            s.time(),
            vmax / u_ref
        );
        assert!(vmax < 0.02 * u_ref, "3D column moves: {vmax}");
        assert!(s.timings().ran("walls") && s.timings().ran("geometry"));
        // The pressure probe in the middle of the column reads the hydrostatic value.
        let pr = s.probe(&Vector::<3>::new(0.25, 0.25, 0.25)).unwrap();
        let exact = 1000.0 * 9.81 * 0.25;
        assert!(
            (pr.p - exact).abs() < 0.05 * exact,
            "probe p {} vs {exact}",
            pr.p
        );
    }

    #[test]
    fn transport_velocity_formulation_runs_and_decays() {
        let scene = taylor_green(20, 0.01);
        let mut s = solver(&scene, &["tvf=on", "hdx=1.7"]);
        let ke = |s: &dyn Solver<2>| {
            let f = s.fields().fluid;
            (0..f.len())
                .map(|i| 0.5 * f.m[i] * f.v[i].norm_squared())
                .sum::<f64>()
        };
        let e0 = ke(s.as_ref());
        while s.time() < 0.1 {
            s.step().unwrap();
        }
        // Kinetic energy decays as exp(2 b t), b = -8 pi^2 nu.
        let ratio = ke(s.as_ref()) / e0;
        let exact = (2.0 * -8.0 * PI * PI * 0.01 * s.time()).exp();
        assert!(
            (ratio - exact).abs() < 0.05 * exact,
            "energy ratio {ratio} vs {exact}"
        );
        assert!(s.timings().ran("density") && !s.timings().ran("geometry"));
        // The transport velocity is not for free surfaces, and replaces shifting.
        let mut om = OptionMap::parse(&["tvf=on".into(), "shifting=on".into()]).unwrap();
        assert!(crate::new_solver(&scene, &mut om).is_err());
    }
}
