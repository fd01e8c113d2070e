//! The WCSPH method on the sph-core frame: its state, its construction from a scene, one
//! time step, and its part of the checkpoint.
//!
//! Passes of one rate evaluation (each runs only when the scene or the options need it, and
//! is timed by name): `neighbours` (the frame's refresh), `density` (summation density of the
//! transport-velocity formulation, [`crate::tvf`]), `eos` ([`crate::pair_state`]), `walls`
//! (Adami et al. 2012 extrapolation, `sph_core::boundary`), `geometry` ([`crate::geometry`]:
//! renormalisation, density gradient for delta-SPH, free-surface detection), `rates`
//! ([`crate::rates`]: continuity with the delta term, momentum, shifting, cleaning). Then the
//! frame's `integrate`, `neighbours` (wrap) and `diagnostics` (blow-up checks).

use crate::geometry::{Geometry, GeometryScratch};
use crate::options::{DeltaForm, WcsphOptions};
use crate::pair_state::PairState;
use crate::rates::{Rates, RatesScratch};
use sph_core::boundary::WallState;
use sph_core::frame::{Advance, AfterStep, Frame, FrameConfig, Framed, FromOptions, Method};
use sph_core::io::Checkpoint;
use sph_core::particles::{permute_field, PermuteScratch};
use sph_core::time::StepLimits;
use sph_core::{KernelShape, OptionMap, ParticleSet, Scene, SolverError, Vector};

/// Name of the divergence-cleaning scalar field in the fluid set.
pub(crate) const PSI: &str = "psi";

/// A WCSPH solver: the method on its frame.
pub type WcsphSolver<K, const D: usize> = Framed<K, Wcsph<K, D>, D>;

/// Weakly compressible SPH with delta-SPH diffusion, for kernel shape `K` in `D` dimensions:
/// the method's own state (the frame holds the particles).
pub struct Wcsph<K: KernelShape, const D: usize> {
    pub(crate) opts: WcsphOptions,
    pub(crate) limits: StepLimits,
    /// The fluid state at the start of the step (integrators blend with it).
    pub(crate) stored: ParticleSet<D>,
    /// What a pair loop reads of neighbour j, packed in one cache line and computed once per
    /// evaluation in the EOS pass (so the pair loops do not divide).
    pub(crate) pair: Vec<PairState<D>>,
    pub(crate) geometry: Vec<Geometry<D>>,
    pub(crate) geometry_scratch: GeometryScratch<D>,
    pub(crate) rates: Vec<Rates<D>>,
    pub(crate) rates_tmp: Vec<Rates<D>>,
    pub(crate) rates_scratch: RatesScratch<D>,
    /// Transport-velocity formulation: the summed densities, and `v~ - v` of the previous
    /// evaluation (for the A term).
    pub(crate) summed_rho: Vec<f64>,
    pub(crate) shift_prev: Vec<Vector<D>>,
    /// The step being taken (the transport velocity is `v + dt a_b`).
    pub(crate) dt_step: f64,
    pub(crate) wall_state: Vec<WallState<D>>,
    /// Gravity with Fourtakas's delta term (the hydrostatic density difference it takes out;
    /// gravity alone, a body force is not hydrostatic), else `None`.
    pub(crate) delta_hydro: Option<Vector<D>>,
    /// `rho / c^2` per particle, with `delta_hydro` (refilled every evaluation).
    pub(crate) hydro_k: Vec<f64>,
    pub(crate) rates_valid: bool,
    _kernel: std::marker::PhantomData<K>,
}

impl<K: KernelShape, const D: usize> Wcsph<K, D> {
    /// Builds the solver with parsed options.
    pub fn build(scene: &Scene<D>, opts: WcsphOptions) -> Result<WcsphSolver<K, D>, SolverError> {
        let config = FrameConfig {
            hdx: opts.hdx,
            skin: opts.skin,
            max_density_deviation: opts.max_density_deviation,
            max_speed_ratio: opts.max_speed_ratio,
        };
        let mut frame = Frame::<K, D>::new(scene, config)?;
        let eos = frame.eos;
        frame.density_from_pressure();
        let fluid = &mut frame.fluid;
        if opts.cleaning {
            fluid.add_scalar(PSI, 0.0);
        }
        let n = fluid.len();
        let method = Self {
            limits: StepLimits {
                cfl: opts.cfl,
                // The viscous step keeps nu dt lambda_max inside the integrator's stability
                // interval (with a 10% margin): PEC's is half the two-stage methods', and
                // peaked kernels (Wendland C4: 8.6 / h^2 at h/dx = 1.5) need less than 0.125.
                viscous: StepLimits::default().viscous.min(
                    0.9 * opts.integrator.real_stability_limit()
                        / frame.kernel.laplacian_eigen_bound(scene.dx),
                ),
                ..StepLimits::default()
            },
            stored: ParticleSet::new(),
            pair: vec![PairState::default(); n],
            geometry: vec![Geometry::default(); n],
            geometry_scratch: GeometryScratch::default(),
            rates: vec![Rates::default(); n],
            rates_tmp: Vec::with_capacity(n),
            rates_scratch: RatesScratch::default(),
            summed_rho: vec![0.0; n],
            shift_prev: Vec::with_capacity(n),
            dt_step: 0.0,
            wall_state: vec![
                WallState {
                    p: 0.0,
                    rho: eos.rho0(),
                    v_visc: Vector::zeros(),
                    wetted: false,
                };
                frame.walls.len()
            ],
            delta_hydro: (opts.delta_form == DeltaForm::Fourtakas)
                .then(|| scene.physics.gravity.unwrap_or_else(Vector::zeros)),
            hydro_k: Vec::new(),
            rates_valid: false,
            opts,
            _kernel: std::marker::PhantomData,
        };
        // The frame indexes the fluid now, so that probes answer before the first step.
        Framed::start(frame, method)
    }

    /// The options in effect.
    pub fn options(&self) -> &WcsphOptions {
        &self.opts
    }

    /// The time step from the current state and rates, shortened to land on the end time.
    fn next_dt(&self, frame: &Frame<K, D>) -> Result<f64, SolverError> {
        let (vmax, amax, rhomax) = frame
            .fluid
            .v
            .iter()
            .zip(&self.rates)
            .zip(&frame.fluid.rho)
            .fold((0.0f64, 0.0f64, 0.0f64), |(v, a, r), ((vi, ri), rho)| {
                (
                    v.max(vi.norm_squared()),
                    a.max(ri.a.norm_squared()),
                    r.max(*rho),
                )
            });
        let c = frame.eos.sound_speed(rhomax).max(frame.c0);
        let (dt, limit) = self
            .limits
            .dt(frame.kernel.h, c + vmax.sqrt(), frame.nu, amax.sqrt());
        Ok(frame.clock.fit(dt, limit)?)
    }
}

impl<K: KernelShape, const D: usize> Method<K, D> for Wcsph<K, D> {
    const NAME: &'static str = "wcsph";
    const AFTER_STEP: AfterStep = AfterStep::WrapOnly;

    fn advance(&mut self, frame: &mut Frame<K, D>) -> Result<Advance, SolverError> {
        use sph_core::time::Integrable;
        if !self.rates_valid {
            let t = frame.clock.time;
            crate::integrate::Stepping { frame, m: self }.eval_rates(t)?;
            self.rates_valid = true;
        }
        let dt = self.next_dt(frame)?;
        self.dt_step = dt;
        let (integrator, t) = (self.opts.integrator, frame.clock.time);
        // Integration time is what the step took beyond the rate passes.
        frame.timed_beyond_passes("integrate", |frame| {
            integrator.step(&mut crate::integrate::Stepping { frame, m: self }, t, dt)
        })?;
        Ok(Advance { dt, iterations: 0 })
    }

    fn permute(&mut self, order: &[u32], scratch: &mut PermuteScratch<D>) {
        // The stored state is not wrapped: blends use the minimum image.
        if self.stored.len() == order.len() {
            self.stored.permute(order, scratch);
        }
        // Rates and shifts travel with their particles (the PEC predictor reuses them);
        // the geometry is recomputed before it is read.
        permute_field(&mut self.rates, order, &mut self.rates_tmp);
    }

    fn remove(&mut self, kept: &[u32], _scratch: &mut PermuteScratch<D>) {
        // The rates are evaluated again without the particles that left (their shifts
        // travel along: the transport-velocity A term reads the previous ones); the geometry
        // and the pair state are recomputed before they are read.
        let n = kept.len();
        permute_field(&mut self.rates, kept, &mut self.rates_tmp);
        self.rates_valid = false;
        self.stored = ParticleSet::new();
        self.geometry.truncate(n);
        self.pair.truncate(n);
        self.summed_rho.truncate(n);
    }

    fn checkpoint(&self, cp: &mut Checkpoint<D>) {
        let n = self.rates.len();
        let mut a = Vec::with_capacity(n * D);
        let mut shift = Vec::with_capacity(n * D);
        for r in &self.rates {
            a.extend(r.a.iter());
            shift.extend(r.shift.iter());
        }
        cp.values
            .push(("rates_valid".into(), self.rates_valid as u8 as f64));
        cp.arrays = vec![
            ("a".into(), a),
            ("drho".into(), self.rates.iter().map(|r| r.drho).collect()),
            ("dpsi".into(), self.rates.iter().map(|r| r.dpsi).collect()),
            ("shift".into(), shift),
        ];
    }

    fn restore(&mut self, cp: &Checkpoint<D>) -> Result<(), SolverError> {
        let n = cp.fluid.len();
        let bad = |m: &str| SolverError::Option(format!("checkpoint does not fit this run: {m}"));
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
        Ok(())
    }
}

impl<K: KernelShape, const D: usize> FromOptions<K, D> for Wcsph<K, D> {
    fn from_options(
        scene: &Scene<D>,
        options: &mut OptionMap,
    ) -> Result<WcsphSolver<K, D>, SolverError> {
        let opts = WcsphOptions::from_map(options, scene)?;
        Self::build(scene, opts)
    }
}
