//! The ISPH method on the sph-core frame: its state, its construction from a scene, one time
//! step (a projection, [`crate::projection`]) and its run statistics.
//!
//! Passes (each runs only when the scene or the options need it, and is timed by name):
//! `neighbours` (the frame's refresh), `walls` (no-slip ghost velocity, [`crate::walls`]),
//! `predict` ([`crate::predict`]: `u*`), `free_surface` (position divergence, Lee et al. 2008,
//! `sph_core::terms::free_surface`), `ppe_sources` ([`crate::sources`]), `ppe_assembly`
//! ([`crate::ppe`]), `ppe_factorisation` and `ppe_solve` (the linear solver), `correct`
//! (`u = u* - dt grad p / rho0`), `shifting` ([`crate::shifting`]), `integrate` (positions
//! with the mean of the old and new velocities), then the frame's `neighbours` (sort) and
//! `diagnostics` (blow-up checks).
//!
//! `run_stats` reports `ppe_solves`, `ppe_iterations` (Krylov iterations summed over the run)
//! and `ppe_residual_max` (the largest true relative residual of any solve).

use crate::linear::{LinearSolver, SolveReport};
use crate::options::IsphOptions;
use crate::ppe::Role;
use crate::sources::lattice_kernel_sum;
use sph_core::boundary::WallState;
use sph_core::frame::{Advance, AfterStep, Frame, FrameConfig, Framed, FromOptions, Method};
use sph_core::io::Checkpoint;
use sph_core::pairs::PairSums;
use sph_core::particles::PermuteScratch;
use sph_core::terms::free_surface::SurfaceIndicator;
use sph_core::terms::gradient::RawGradients;
use sph_core::terms::viscosity::eta2;
use sph_core::time::StepLimits;
use sph_core::{KernelShape, OptionMap, Scene, SolverError, Vector};

/// Smallest eigenvalue of the gradient moment matrix for which the renormalised gradient is
/// used (1 in a full support, 1/2 at a flat surface, 1/4 in a square corner).
pub(crate) const MIN_MOMENT_EIGENVALUE: f64 = 0.15;

/// The density bound of the blow-up check: ISPH holds every particle at rho0 (it is
/// incompressible by projection; compression shows in the kernel sum, not in the density), so
/// any deviation beyond round-off is a corrupted state.
pub(crate) const DENSITY_INVARIANT: f64 = 1e-12;

/// The free-surface indicator of each particle (position divergence and normal).
pub(crate) type Surface<const D: usize> = SurfaceIndicator<D>;

/// An ISPH solver: the method on its frame.
pub type IsphSolver<K, const D: usize> = Framed<K, Isph<K, D>, D>;

/// Running statistics of the pressure solves.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PpeStats {
    /// Solves done.
    pub solves: u64,
    /// Krylov iterations summed over the solves.
    pub iterations: u64,
    /// Solves whose preconditioner was carried over from the last system (`amg-cg`).
    pub reused_setups: u64,
    /// Largest true relative residual.
    pub max_residual: f64,
    /// Particles pinned to hold a floating block of the system (`crate::floating`).
    pub pinned: u64,
    /// Free-surface particles whose velocity into a wall was removed
    /// (`Isph::keep_off_the_walls`), summed over the steps.
    pub wall_stops: u64,
    /// The last solve.
    pub last: SolveReport,
    /// Rows of the last system.
    pub rows: usize,
}

/// The buffers of the fluid pair sweeps (`sph_core::pairs`): each pass evaluates a fluid
/// pair once for both particles, then adds its walls and finishes particle by particle.
#[derive(Default)]
pub(crate) struct SweepScratch<const D: usize> {
    /// A vector sum per particle (viscous term, shifting).
    pub vectors: PairSums<Vector<D>>,
    /// The renormalisation sums per particle (pressure gradient).
    pub gradients: PairSums<RawGradients<D>>,
    /// The PPE source sums per particle.
    pub sources: PairSums<SourceSums<D>>,
}

/// A fluid particle's PPE source sums (`crate::sources`): the first-order term of the
/// Laplacian, the negative velocity divergence and the kernel sum.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SourceSums<const D: usize> {
    pub first_order: Vector<D>,
    pub neg_div: f64,
    pub kernel: f64,
}

impl<const D: usize> Default for SourceSums<D> {
    fn default() -> Self {
        Self {
            first_order: Vector::zeros(),
            neg_div: 0.0,
            kernel: 0.0,
        }
    }
}

impl<const D: usize> SourceSums<D> {
    #[inline(always)]
    pub fn add(&mut self, o: &Self) {
        self.first_order += o.first_order;
        self.neg_div += o.neg_div;
        self.kernel += o.kernel;
    }
}

/// Incompressible SPH by projection, for kernel shape `K` in `D` dimensions: the method's
/// own state (the frame holds the particles).
pub struct Isph<K: KernelShape, const D: usize> {
    pub(crate) opts: IsphOptions,
    /// Kernel sum `sum_j V_j W_ij` of a particle inside a full lattice (density source).
    pub(crate) sigma0: f64,
    /// The fluid weight sum of a full lattice (`crate::ppe::lattice_pair_weight_sum`), the
    /// scale of the wall-wetting thresholds.
    pub(crate) wet_scale: f64,
    pub(crate) eta2: f64,
    pub(crate) limits: StepLimits,
    pub(crate) linear: Box<dyn LinearSolver>,

    pub(crate) u_star: Vec<Vector<D>>,
    /// `u* - g dt`: the predicted velocity without the body force (wall flux condition).
    pub(crate) u_adv: Vec<Vector<D>>,
    /// Unit wall normals into the fluid: from the scene's geometry when it has them, else
    /// estimated each step (`sph_core::terms::wall_normals`).
    pub(crate) wall_normal: Vec<Vector<D>>,
    /// Whether `wall_normal` came from the scene.
    pub(crate) normals_given: bool,
    /// `rho0 (g - a_w)` of each wall particle (the Neumann gradient; walls do not move).
    pub(crate) wall_gradient: Vec<Vector<D>>,
    /// The velocities before the correction (positions move with the mean), reused.
    pub(crate) v_old: Vec<Vector<D>>,
    pub(crate) surface: Vec<Surface<D>>,
    /// Whether each particle is on the free surface (`surface_detection`).
    pub(crate) on_surface: Vec<bool>,
    pub(crate) shift: Vec<Vector<D>>,
    /// Velocity gradients for the shift's Taylor correction (`shift_correct`).
    pub(crate) grad_v: Vec<sph_core::terms::gradient::Mat<D>>,
    pub(crate) wall_state: Vec<WallState<D>>,
    pub(crate) role: Vec<Role>,
    pub(crate) source: Vec<f64>,
    pub(crate) grad_p: Vec<Vector<D>>,
    /// Walls above the free surface this step (see `dry_walls`).
    pub(crate) dry: Vec<bool>,
    /// Walls that passed the weight test of `dry_walls` this step.
    pub(crate) wet: Vec<bool>,
    /// Scratch of `dry_walls`: (dry, passed the weight test) of each wall.
    pub(crate) wall_flags: Vec<(bool, bool)>,
    /// Sums and cross-block shares of the symmetric fluid pair sweeps, kept between steps.
    pub(crate) sweeps: SweepScratch<D>,
    pub(crate) stats: PpeStats,
    /// The search for blocks of the pressure system that no Dirichlet value holds.
    pub(crate) floating: crate::floating::FloatingBlocks,
    /// The step of the projection under way (the clock holds the last one taken).
    pub(crate) dt: f64,
    _kernel: std::marker::PhantomData<K>,
}

impl<K: KernelShape, const D: usize> Isph<K, D> {
    /// Builds the solver with parsed options.
    pub fn build(scene: &Scene<D>, opts: IsphOptions) -> Result<IsphSolver<K, D>, SolverError> {
        let config = FrameConfig {
            hdx: opts.hdx,
            skin: 0.0,
            max_density_deviation: DENSITY_INVARIANT,
            max_speed_ratio: opts.max_speed_ratio,
        };
        let mut frame = Frame::<K, D>::new(scene, config)?;
        // Incompressible: every particle keeps rho0 and the volume the scene gave it.
        let fluid = &mut frame.fluid;
        for i in 0..fluid.len() {
            fluid.vol[i] = fluid.m[i] / fluid.rho[i];
            fluid.rho[i] = scene.rho0;
            fluid.m[i] = scene.rho0 * fluid.vol[i];
        }
        frame.walls.p.iter_mut().for_each(|p| *p = 0.0);
        let n = frame.fluid.len();
        let h = frame.kernel.h;
        let method = Self {
            limits: StepLimits {
                cfl: opts.cfl,
                ..StepLimits::default()
            },
            eta2: eta2(h),
            sigma0: lattice_kernel_sum(&frame.kernel, scene.dx),
            wet: Vec::new(),
            wall_flags: Vec::new(),
            wet_scale: crate::ppe::lattice_pair_weight_sum(&frame.kernel, scene.dx, eta2(h)),
            linear: opts.solver.build(opts.tol, opts.max_iter),
            u_star: vec![Vector::zeros(); n],
            u_adv: Vec::new(),
            wall_normal: Vec::new(),
            normals_given: false,
            wall_gradient: Vec::new(),
            v_old: Vec::with_capacity(n),
            surface: vec![Surface::default(); n],
            on_surface: vec![false; n],
            shift: vec![Vector::zeros(); n],
            grad_v: Vec::new(),
            wall_state: vec![
                WallState {
                    p: 0.0,
                    rho: scene.rho0,
                    v_visc: Vector::zeros(),
                    wetted: false,
                };
                frame.walls.len()
            ],
            role: vec![Role::Unknown; n],
            source: vec![0.0; n],
            grad_p: vec![Vector::zeros(); n],
            dry: Vec::new(),
            sweeps: SweepScratch::default(),
            stats: PpeStats::default(),
            floating: Default::default(),
            dt: 0.0,
            opts,
            _kernel: std::marker::PhantomData,
        };
        Framed::start(frame, method)
    }

    /// The options in effect.
    pub fn options(&self) -> &IsphOptions {
        &self.opts
    }

    /// Statistics of the pressure solves so far.
    pub fn ppe_stats(&self) -> PpeStats {
        self.stats
    }

    /// The time step: advective CFL on the larger of the reference and current speeds,
    /// the viscous and body-force limits; shortened to land on the end time.
    fn next_dt(&self, frame: &Frame<K, D>) -> Result<f64, SolverError> {
        let vmax = frame.fluid.max_speed();
        let a = frame.accel.map_or(0.0, |g| g.norm());
        let (dt, limit) = self
            .limits
            .dt(frame.kernel.h, vmax.max(frame.u_ref), frame.nu, a);
        Ok(frame.clock.fit(dt, limit)?)
    }
}

impl<K: KernelShape, const D: usize> Method<K, D> for Isph<K, D> {
    const NAME: &'static str = "isph";
    // Re-index (and sort) after each step, so that probes between steps see the moved
    // particles; the next step starts from this list instead of building another.
    const AFTER_STEP: AfterStep = AfterStep::Sort;

    fn advance(&mut self, frame: &mut Frame<K, D>) -> Result<Advance, SolverError> {
        let dt = self.next_dt(frame)?;
        let rep = self.project(frame, dt)?;
        Ok(Advance {
            dt,
            iterations: rep.iterations,
        })
    }

    /// Nothing is carried between steps: every per-particle array is recomputed.
    fn permute(&mut self, _order: &[u32], _scratch: &mut PermuteScratch<D>) {}

    /// Every per-particle array is sized at each step.
    fn remove(&mut self, _kept: &[u32], _scratch: &mut PermuteScratch<D>) {}

    fn started(&mut self, frame: &mut Frame<K, D>) -> Result<(), SolverError> {
        self.wall_fields(frame);
        if frame.has_walls {
            // Initial wall pressures by extrapolation from the scene's pressure (the lagged
            // gradient of the first step reads them).
            self.walls_pass(frame);
            for (w, st) in self.wall_state.iter().enumerate() {
                frame.walls.p[w] = st.p;
            }
        }
        Ok(())
    }

    fn restored(&mut self, frame: &mut Frame<K, D>) {
        self.dt = frame.clock.dt;
        if frame.has_walls {
            self.wall_fields(frame);
        }
    }

    fn run_stats(&self) -> Vec<(&'static str, f64)> {
        vec![
            ("ppe_solves", self.stats.solves as f64),
            ("ppe_iterations", self.stats.iterations as f64),
            ("ppe_setups_reused", self.stats.reused_setups as f64),
            ("ppe_residual_max", self.stats.max_residual),
            ("ppe_floating_pinned", self.stats.pinned as f64),
            ("surface_wall_stops", self.stats.wall_stops as f64),
        ]
    }

    fn checkpoint(&self, _cp: &mut Checkpoint<D>) {}
}

impl<K: KernelShape, const D: usize> FromOptions<K, D> for Isph<K, D> {
    fn from_options(
        scene: &Scene<D>,
        options: &mut OptionMap,
    ) -> Result<IsphSolver<K, D>, SolverError> {
        let opts = IsphOptions::from_map(options, scene)?;
        Self::build(scene, opts)
    }
}
