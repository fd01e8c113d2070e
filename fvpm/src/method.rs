//! The FVPM on the sph-core frame: its state, its construction from a scene and one time step.
//!
//! The conserved variables of each particle are its mass `m` and momentum `m v`; its volume
//! `V` (the fluid set's `vol`) is the geometric volume `V_i = int psi_i` of its support's
//! share of the partition of unity (Hietel, Steiner & Struckmeier 2000), a function of the
//! positions; density and pressure follow (`rho = m / V`, the scene's EOS). Within a step the
//! Runge-Kutta stages integrate `dV_i/dt = sum_j (Gamma_ij . x'_j - Gamma_ji . x'_i) +
//! beta_i^f . x'_i` (the exact rate of `int psi_i`, Keck 2002; Nestor et al. 2009) on the
//! step's geometry, from `V_i = int psi_i` at the step's start.
//!
//! Why the volumes of a moving cloud are taken from the geometry at every step rather than
//! carried from step to step: the stages' volume change is the rate on a geometry frozen at a
//! predicted midpoint, which differs from the change of `int psi_i` along the actual motion
//! (the discrete geometric conservation law of moving-mesh finite volumes, Thomas & Lombard
//! 1979; Farhat, Geuzaine & Grandmont 2001, is not met exactly). Carried over steps, that
//! difference is a neutral mode that nothing restores: a particle's volume drifts away from
//! the space its support owns while its density stays right (its mass drains with it), and
//! the CFL length `2 V / sum |beta|` follows the drifting volume down to a collapsed time
//! step (docs/fvpm.md, "Volumes"). Taken from the geometry, a step's mismatch is a density
//! error of that step, which the pressure it makes redistributes. The midpoint is predicted
//! with the transport velocity `x'` at the step's start (on the geometry there), the
//! velocity the stages move the particles with: predicted with the flow velocity, it missed
//! the motion by `dt/2 (x' - v)` (the correction velocity reaches the largest flow speed)
//! and the per-step mismatch was several times larger.
//!
//! One step (timed passes): `neighbours` (the frame's sort), `geometry` (for a moving cloud
//! the volumes at the step's start, then the interface vectors at the step's midpoint
//! positions `x + dt/2 x'`; once for fixed particles), then the Runge-Kutta stages
//! ([`Integrator::step_fresh`]), each evaluating `nodes` ([`crate::fluxes::NodePass`]) and
//! `fluxes` ([`crate::fluxes::FluxPass`]) on that one geometry. Fixing the geometry at the
//! midpoint keeps the step second order in the particle motion at one flux geometry per step
//! instead of one per stage.

use crate::fluxes::{FluxPass, Node, NodePass, PairFlux};
use crate::interface::{InterfaceGeometry, InterfaceVectors, Supports};
use crate::options::{FvpmOptions, GeometryChoice, Motion};
use crate::walls::BoxWalls;
use crate::{FreeSurface, KernelSupport, Quadrature, TopHat};
use rayon::prelude::*;
use sph_core::boundary::WallSlip;
use sph_core::conservative::{ConservativeMethod, ConservativeStepping, ConservedRates};
use sph_core::diagnostics::BlowUp;
use sph_core::frame::{Advance, AfterStep, Frame, FrameConfig, Framed, FromOptions, Method};
use sph_core::io::Checkpoint;
use sph_core::particles::PermuteScratch;
use sph_core::time::{Integrator, StepLimits};
use sph_core::{KernelShape, OptionMap, ParticleSet, Scene, SolverError, Vector};

/// An FVPM solver: the method on its frame.
pub type FvpmSolver<K, const D: usize> = Framed<K, Fvpm<K, D>, D>;

/// Checkpoint value names of the step-size inputs that come from the previous step.
const CP_CELL_WIDTH: &str = "fvpm_cell_width";
const CP_MAX_ACCEL: &str = "fvpm_max_accel";

/// The finite volume particle method for kernel shape `K` (the quadrature support and the
/// correction velocity) in `D` dimensions: the method's own state.
pub struct Fvpm<K: KernelShape, const D: usize> {
    pub(crate) opts: FvpmOptions,
    pub(crate) limits: StepLimits,
    pub(crate) walls: BoxWalls<D>,
    pub(crate) gravity: Vector<D>,
    geometry_method: Box<dyn InterfaceGeometry<D> + Send>,
    /// The geometry of the current step.
    pub(crate) geometry: InterfaceVectors<D>,
    /// Whether `geometry` matches the particles' order (and, for fixed particles, positions).
    geometry_valid: bool,
    /// Support radius of every particle.
    radius: Vec<f64>,
    /// Positions the geometry is computed at.
    x_geometry: Vec<Vector<D>>,
    /// The state at the start of the step (the Runge-Kutta stages blend with it).
    pub(crate) stored: ParticleSet<D>,
    pub(crate) nodes: Vec<Node<D>>,
    pub(crate) rates: Vec<ConservedRates<D>>,
    pair_flux: Vec<PairFlux<D>>,
    /// Smallest `2 V / sum |beta|` of the last geometry (the CFL length).
    cell_width: f64,
    /// Largest acceleration of the last rates (the body-force limit).
    max_accel: f64,
    _kernel: std::marker::PhantomData<K>,
}

/// The geometry method of the options, for dimension `D`; the quadrature computes the
/// free-surface vectors where the scene has a free surface.
fn geometry_method<K: KernelShape, const D: usize>(
    opts: &FvpmOptions,
    free_surface: bool,
) -> Box<dyn InterfaceGeometry<D> + Send> {
    match opts.geometry {
        GeometryChoice::TopHat => {
            let two: Box<dyn std::any::Any> =
                Box::new(Box::new(TopHat::new()) as Box<dyn InterfaceGeometry<2> + Send>);
            *two.downcast::<Box<dyn InterfaceGeometry<D> + Send>>()
                .expect("the options allow top-hat in 2D only")
        }
        _ => Box::new(
            Quadrature::<KernelSupport<K>, D>::new(
                KernelSupport(K::default()),
                opts.quadrature_points,
            )
            .with_free_surface(if free_surface {
                FreeSurface::Closed
            } else {
                FreeSurface::None
            }),
        ),
    }
}

impl<K: KernelShape, const D: usize> Fvpm<K, D> {
    /// Builds the solver with parsed options.
    pub fn build(scene: &Scene<D>, opts: FvpmOptions) -> Result<FvpmSolver<K, D>, SolverError> {
        let walls = BoxWalls::from_scene(scene)?;
        let radius = opts.radius * scene.dx;
        for o in walls.domain.obstacles() {
            if let Some(a) = (0..D).find(|&a| o.max[a] - o.min[a] < radius) {
                return Err(SolverError::Unsupported(format!(
                    "fvpm: scene '{}': the obstacle [{:?}, {:?}] is {:e} m thick on axis {a}, \
                     less than the support radius {radius:e} m (radius = {} dx): supports would \
                     meet through it; make it thicker or dx smaller",
                    scene.name,
                    o.min.as_slice(),
                    o.max.as_slice(),
                    o.max[a] - o.min[a],
                    opts.radius
                )));
            }
        }
        // The frame's kernel reaches as far as the pairs (R_i + R_j): the correction velocity.
        // Fixed particles never need the frame's cell list rebuilt: a skin keeps it (a moving
        // cloud is re-sorted every step, its geometry being recomputed anyway).
        let config = FrameConfig {
            hdx: 2.0 * opts.radius / K::SUPPORT,
            skin: if opts.motion == Motion::Eulerian {
                0.1
            } else {
                0.0
            },
            max_density_deviation: opts.max_density_deviation,
            max_speed_ratio: opts.max_speed_ratio,
        };
        let mut frame = Frame::<K, D>::new(scene, config)?;
        frame.density_from_pressure();
        let n = frame.fluid.len();
        let method = Self {
            limits: StepLimits {
                cfl: opts.cfl,
                // The two-point Laplacian of a cell of width L has eigenvalues up to about
                // 2 D / L^2 (the 5-point stencil in 2D: 8 / dx^2 with L = dx / 2).
                viscous: 0.9 * opts.integrator.real_stability_limit() / (2.0 * D as f64),
                ..StepLimits::default()
            },
            walls,
            gravity: scene.physics.gravity.unwrap_or_else(Vector::zeros),
            geometry_method: geometry_method::<K, D>(&opts, scene.physics.free_surface),
            geometry: InterfaceVectors::new(),
            geometry_valid: false,
            radius: vec![opts.radius * scene.dx; n],
            x_geometry: Vec::new(),
            stored: ParticleSet::new(),
            nodes: vec![Node::default(); n],
            rates: vec![ConservedRates::default(); n],
            pair_flux: Vec::new(),
            cell_width: 0.0,
            max_accel: 0.0,
            opts,
            _kernel: std::marker::PhantomData,
        };
        Framed::start(frame, method)
    }

    /// The options in effect.
    pub fn options(&self) -> &FvpmOptions {
        &self.opts
    }

    /// The geometry of the last step.
    pub fn geometry(&self) -> &InterfaceVectors<D> {
        &self.geometry
    }

    /// Computes the geometry at the current positions `x` (`lead` = 0), or at `x + lead x'`
    /// with `x'` the transport velocity of the last node pass (`nodes`, for the particles'
    /// present order); fixed particles: at `x`. Timed as `geometry`.
    fn compute_geometry(&mut self, frame: &mut Frame<K, D>, lead: f64) -> Result<(), SolverError> {
        let t0 = std::time::Instant::now();
        let f = &frame.fluid;
        let lead = if self.opts.motion == Motion::Eulerian {
            0.0
        } else {
            lead
        };
        let (lo, hi) = (self.walls.domain.min(), self.walls.domain.max());
        let periodic = self.walls.domain.periodic();
        let domain = &self.walls.domain;
        let spec = frame.fluid_list.spec();
        let nodes = &self.nodes;
        self.x_geometry.clear();
        self.x_geometry.extend(f.x.iter().enumerate().map(|(i, x)| {
            let mut y = if lead == 0.0 {
                *x
            } else {
                x + nodes[i].v0 * lead
            };
            // In the period (the pair search needs it), and in the box on walled axes (a
            // predicted midpoint; the end position is checked).
            spec.wrap(&mut y);
            for a in (0..D).filter(|&a| !periodic[a]) {
                y[a] = y[a].clamp(lo[a], hi[a]);
            }
            domain.out_of_obstacles(&y)
        }));
        self.radius.resize(f.len(), self.opts.radius * frame.dx);
        let supports = Supports {
            x: &self.x_geometry,
            radius: &self.radius,
        };
        self.geometry_method
            .compute(&self.walls.domain, supports, &mut self.geometry)
            .map_err(|e| {
                SolverError::Unsupported(format!(
                    "fvpm geometry at t = {:.6e}: {e}",
                    frame.clock.time
                ))
            })?;
        self.update_cell_width(&frame.fluid.vol);
        self.geometry_valid = true;
        frame.timings.add("geometry", t0.elapsed().as_secs_f64());
        Ok(())
    }

    /// The smallest `2 V / sum |beta|` of the geometry with volumes `volume`.
    fn update_cell_width(&mut self, volume: &[f64]) {
        let g = &self.geometry;
        self.cell_width = (0..g.len())
            .map(|i| {
                let mut perimeter: f64 =
                    g.beta[g.pairs.row(i)].iter().map(|b| b.norm()).sum::<f64>()
                        + g.beta_wall[i].norm()
                        + g.beta_free[i].norm();
                if let Some(faces) = g.obstacle.get(i) {
                    perimeter += faces.iter().map(|(_, area)| area).sum::<f64>();
                }
                2.0 * volume[i] / perimeter
            })
            .fold(f64::INFINITY, f64::min);
    }

    /// Evaluates the rates at the current state on the step's geometry.
    pub(crate) fn eval_rates(&mut self, frame: &mut Frame<K, D>) {
        self.run_nodes(frame);
        self.rates
            .resize(frame.fluid.len(), ConservedRates::default());
        let t0 = std::time::Instant::now();
        FluxPass {
            geometry: &self.geometry,
            nodes: &self.nodes,
            volume: &frame.fluid.vol,
            x: &frame.fluid.x,
            eos: &frame.eos,
            riemann: self.opts.riemann,
            limiter: self.opts.limiter,
            gravity: self.gravity,
            accel: frame.accel.unwrap_or_else(Vector::zeros),
            nu: frame.nu,
            no_slip: frame.slip == WallSlip::NoSlip,
            walls: &self.walls,
            outside_pressure: frame.eos.background(),
            min_wall_distance: 0.1 * frame.dx,
            rho0: frame.rho0,
            surface_offset: 0.5 * frame.dx,
        }
        .run(&mut self.pair_flux, &mut self.rates);
        frame.timings.add("fluxes", t0.elapsed().as_secs_f64());
        let f = &frame.fluid;
        self.max_accel = self
            .rates
            .iter()
            .zip(&f.m)
            .map(|(r, m)| r.dq.norm() / m)
            .fold(0.0, f64::max);
    }

    /// The node pass (state, velocity gradient, transport velocity) at the current state on
    /// the current geometry, timed as `nodes`.
    fn run_nodes(&mut self, frame: &mut Frame<K, D>) {
        self.nodes.resize(frame.fluid.len(), Node::default());
        let motion = self.opts.motion;
        let u_max = if motion == Motion::Corrected {
            frame.fluid.max_speed()
        } else {
            0.0
        };
        let t0 = std::time::Instant::now();
        NodePass {
            geometry: &self.geometry,
            fluid: &frame.fluid,
            eos: &frame.eos,
            walls: &self.walls,
            gradients: self.opts.limiter.reconstructs() || frame.nu > 0.0,
            motion,
            kernel: &frame.kernel,
            w_dx: frame.kernel.w(frame.dx),
            correction_scale: self.opts.correction_coeff * frame.kernel.h * u_max,
            max_correction: u_max,
            free_surface: frame.free_surface,
            face_slowdown: self.opts.radius * frame.dx,
        }
        .run(&mut self.nodes);
        frame.timings.add("nodes", t0.elapsed().as_secs_f64());
    }

    /// The time step: acoustic CFL on `c + |v|` over the smallest cell width, the viscous
    /// and body-force limits; shortened to land on the end time.
    fn next_dt(&self, frame: &Frame<K, D>) -> Result<f64, SolverError> {
        let f = &frame.fluid;
        let signal = (0..f.len())
            .map(|i| frame.eos.sound_speed(f.rho[i]) + f.v[i].norm())
            .fold(frame.c0, f64::max);
        let (dt, limit) = self
            .limits
            .dt(self.cell_width, signal, frame.nu, self.max_accel);
        Ok(frame.clock.fit(dt, limit)?)
    }

    /// Every particle inside the box on its walled axes; else the run stops naming it.
    fn check_in_box(&self, frame: &Frame<K, D>) -> Result<(), SolverError> {
        let f = &frame.fluid;
        match (0..f.len()).find(|&i| !self.walls.domain.contains(&f.x[i])) {
            None => Ok(()),
            Some(i) => Err(BlowUp::LeftDomain {
                particle: i,
                id: f.id[i],
                pos: f.x[i].iter().copied().collect(),
                time: frame.clock.time,
            }
            .into()),
        }
    }

    /// The volumes from the geometry at the current positions, `V_i = int psi_i`, and the
    /// cell width of the step size; with `keep` what the new volume leaves as it is.
    fn volumes_from_geometry(
        &mut self,
        frame: &mut Frame<K, D>,
        keep: Keep,
    ) -> Result<(), SolverError> {
        self.geometry_method.set_volumes(true);
        let computed = self.compute_geometry(frame, 0.0);
        self.geometry_method.set_volumes(false);
        computed?;
        let eos = frame.eos;
        let f = &mut frame.fluid;
        (
            f.vol.par_iter_mut(),
            f.rho.par_iter_mut(),
            f.m.par_iter_mut(),
            f.p.par_iter_mut(),
        )
            .into_par_iter()
            .zip(self.geometry.volume.par_iter())
            .with_min_len(4096)
            .for_each(|((vol, rho, m, p), &v)| {
                *vol = v;
                match keep {
                    Keep::Mass => {
                        *rho = *m / v;
                        *p = eos.pressure(*rho);
                    }
                    Keep::Density => *m = *rho * v,
                }
            });
        self.update_cell_width(&frame.fluid.vol);
        Ok(())
    }
}

/// What a particle keeps when its volume is taken from the geometry
/// ([`Fvpm::volumes_from_geometry`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Keep {
    /// Its mass (and momentum): a moving cloud at each step's start, density and pressure
    /// follow (see the module doc).
    Mass,
    /// Its density: the start, where the masses are set, `m_i = rho_i V_i`.
    Density,
}

impl<K: KernelShape, const D: usize> Method<K, D> for Fvpm<K, D> {
    const NAME: &'static str = "fvpm";
    const AFTER_STEP: AfterStep = AfterStep::WrapOnly;

    fn advance(&mut self, frame: &mut Frame<K, D>) -> Result<Advance, SolverError> {
        self.check_in_box(frame)?;
        let mut permuted = false;
        frame.refresh_neighbours(|_, _| permuted = true);
        if permuted {
            self.geometry_valid = false;
        }
        if self.opts.motion != Motion::Eulerian {
            // V_i = int psi_i at the state's positions (and the cell width of the step size).
            self.volumes_from_geometry(frame, Keep::Mass)?;
        } else if !self.geometry_valid && self.cell_width == 0.0 {
            // The step size needs a cell width: the geometry at the current positions.
            self.compute_geometry(frame, 0.0)?;
        }
        let dt = self.next_dt(frame)?;
        if self.opts.motion != Motion::Eulerian {
            // The midpoint of the motion: the transport velocity at the step's start (on the
            // geometry there), which the stages move the particles with, not the flow velocity.
            self.run_nodes(frame);
            self.compute_geometry(frame, 0.5 * dt)?;
        } else if !self.geometry_valid {
            self.compute_geometry(frame, 0.0)?;
        }
        let (integrator, t): (Integrator, f64) = (self.opts.integrator, frame.clock.time);
        frame.timed_beyond_passes("integrate", |frame| {
            integrator.step_fresh(
                &mut ConservativeStepping {
                    frame,
                    method: self,
                },
                t,
                dt,
            )
        })?;
        Ok(Advance { dt, iterations: 0 })
    }

    fn permute(&mut self, _order: &[u32], _scratch: &mut PermuteScratch<D>) {
        // Everything per particle is rebuilt each step: the stored state at the first stage,
        // nodes and rates at each evaluation, the geometry after any reordering.
        self.geometry_valid = false;
    }

    fn remove(&mut self, kept: &[u32], _scratch: &mut PermuteScratch<D>) {
        // Every support radius is the same; nodes and rates are refilled at each
        // evaluation, the stored state at the first stage, the geometry after this.
        let n = kept.len();
        self.radius.truncate(n);
        self.nodes.truncate(n);
        self.rates.truncate(n);
        self.stored = ParticleSet::new();
        self.x_geometry.clear();
        self.geometry_valid = false;
    }

    fn started(&mut self, frame: &mut Frame<K, D>) -> Result<(), SolverError> {
        self.volumes_from_geometry(frame, Keep::Density)
    }

    fn checkpoint(&self, cp: &mut Checkpoint<D>) {
        cp.values.push((CP_CELL_WIDTH.into(), self.cell_width));
        cp.values.push((CP_MAX_ACCEL.into(), self.max_accel));
    }

    fn restore(&mut self, cp: &Checkpoint<D>) -> Result<(), SolverError> {
        let missing = |name: &str| {
            SolverError::Unsupported(format!(
                "the checkpoint has no '{name}': it was not written by fvpm"
            ))
        };
        let w = cp
            .value(CP_CELL_WIDTH)
            .ok_or_else(|| missing(CP_CELL_WIDTH))?;
        let a = cp
            .value(CP_MAX_ACCEL)
            .ok_or_else(|| missing(CP_MAX_ACCEL))?;
        self.cell_width = w;
        self.max_accel = a;
        Ok(())
    }

    fn restored(&mut self, _frame: &mut Frame<K, D>) {
        self.geometry_valid = false;
        self.stored = ParticleSet::new();
    }

    /// The pressure of the boundary flux at `x` on the nearest box face: the partition of
    /// unity of the supports at that point weighting each covering particle's wall pressure,
    /// `sum_i psi_i(x) p*_i` with `psi_i = W_i(x) / sum_j W_j(x)` and `p*_i` the star pressure
    /// of its partial Riemann problem against the face ([`Node::face_pressure`], the pressure
    /// of its wall flux). `None` while no support covers the point.
    fn wall_pressure(&self, frame: &Frame<K, D>, x: &Vector<D>) -> Option<f64> {
        let (axis, sign, face) = self.walls.nearest_face(x)?;
        let radius = self.opts.radius * frame.dx;
        let top_hat = self.opts.geometry == GeometryChoice::TopHat;
        let support = sph_core::Kernel::<K, D>::new(radius / K::SUPPORT);
        let f = &frame.fluid;
        let (sw, sp) =
            frame
                .fluid_list
                .fold_neighbours(x, &f.x, radius, (0.0, 0.0), |(sw, sp), i, _, r| {
                    let w = if top_hat { 1.0 } else { support.w(r) };
                    let node = Node::of_state(f.v[i], f.p[i], f.rho[i], &frame.eos);
                    let offset = face - f.x[i][axis];
                    let p = node.face_pressure(
                        self.opts.riemann,
                        &frame.eos,
                        self.gravity[axis],
                        axis,
                        offset,
                        sign,
                    );
                    (sw + w, sp + w * p)
                });
        (sw > 0.0).then(|| sp / sw)
    }
}

impl<K: KernelShape, const D: usize> FromOptions<K, D> for Fvpm<K, D> {
    fn from_options(
        scene: &Scene<D>,
        options: &mut OptionMap,
    ) -> Result<FvpmSolver<K, D>, SolverError> {
        let opts = FvpmOptions::from_map(options, scene)?;
        Self::build(scene, opts)
    }
}

impl<K: KernelShape, const D: usize> ConservativeMethod<K, D> for Fvpm<K, D> {
    fn eval_conserved_rates(&mut self, frame: &mut Frame<K, D>) {
        self.eval_rates(frame);
    }
    fn conserved_rates(&self) -> &[ConservedRates<D>] {
        &self.rates
    }
    fn stored(&self) -> &ParticleSet<D> {
        &self.stored
    }
    fn stored_mut(&mut self) -> &mut ParticleSet<D> {
        &mut self.stored
    }
}
