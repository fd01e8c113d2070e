//! A scripted test solver: particles follow a given motion (the exact solution, or none),
//! probes are brute-force Shepard sums, and it can blow up on purpose at a given step. It
//! drives the runner and the observers without a real method.

// Each test file uses a part of this module.
#![allow(dead_code)]

use sph_core::diagnostics::BlowUp;
use sph_core::io::Checkpoint;
use sph_core::kernel::{Kernel, WendlandC2};
use sph_core::solver::{Fields, Probe, StepInfo, Timings};
use sph_core::{OptionMap, OptionSpec, ParticleSet, Scene, Solver, SolverError, Vector};

/// Moves the fluid to time `t` from its initial state.
pub type Motion = fn(initial: &ParticleSet<2>, fluid: &mut ParticleSet<2>, t: f64);

/// Particles at rest.
pub fn at_rest(_: &ParticleSet<2>, _: &mut ParticleSet<2>, _: f64) {}

/// A solver whose particles follow `motion`, in `steps` steps (option `steps`, default 50)
/// and that fails at step `fail_at` (option, default -1: never).
pub struct Scripted {
    initial: ParticleSet<2>,
    fluid: ParticleSet<2>,
    walls: ParticleSet<2>,
    motion: Motion,
    t: f64,
    t_end: f64,
    steps: u64,
    dt: f64,
    fail_at: Option<u64>,
    kernel: Kernel<WendlandC2, 2>,
    timings: Timings,
}

/// `steps`: how many steps the scripted run takes to its end time.
const STEPS: OptionSpec = OptionSpec::int("steps", 1, 1 << 30, 50, "steps to the end time");
/// `fail_at`: the step that fails (-1: none).
const FAIL_AT: OptionSpec = OptionSpec::int("fail_at", -1, i64::MAX, -1, "step that fails");

impl Scripted {
    /// The solver for a scene, boxed as the runner wants it.
    pub fn boxed(
        scene: &Scene<2>,
        options: &mut OptionMap,
        motion: Motion,
    ) -> anyhow::Result<Box<dyn Solver<2> + Send>> {
        let steps = options.int(&STEPS)?;
        let fail = options.int(&FAIL_AT)?;
        Ok(Box::new(Self {
            initial: scene.fluid.clone(),
            fluid: scene.fluid.clone(),
            walls: scene.walls.clone(),
            motion,
            t: 0.0,
            t_end: scene.t_end,
            steps: 0,
            // Not a divisor of t_end: the solver shortens its last step.
            dt: scene.t_end / (steps as f64 - 0.5),
            fail_at: u64::try_from(fail).ok(),
            kernel: Kernel::new(1.3 * scene.dx),
            timings: Timings::default(),
        }))
    }
}

impl Solver<2> for Scripted {
    fn new(scene: &Scene<2>, options: &mut OptionMap) -> Result<Self, SolverError> {
        let _ = (scene, options);
        Err(SolverError::Unsupported(
            "built through Scripted::boxed".into(),
        ))
    }
    fn step(&mut self) -> Result<StepInfo, SolverError> {
        if Some(self.steps) == self.fail_at {
            return Err(SolverError::BlowUp(BlowUp::NonFinite {
                field: "velocity".into(),
                particle: 3,
                id: 3,
                value: f64::NAN,
                time: self.t,
            }));
        }
        let dt = self.dt.min(self.t_end - self.t);
        self.t += dt;
        self.steps += 1;
        let (initial, fluid, motion, t) = (&self.initial, &mut self.fluid, self.motion, self.t);
        self.timings.time("move", || motion(initial, fluid, t));
        Ok(StepInfo {
            step: self.steps,
            time: self.t,
            dt,
            iterations: 0,
        })
    }
    fn set_end_time(&mut self, t_end: f64) {
        self.t_end = t_end;
    }
    fn time(&self) -> f64 {
        self.t
    }
    fn steps(&self) -> u64 {
        self.steps
    }
    fn fields(&self) -> Fields<'_, 2> {
        Fields {
            fluid: &self.fluid,
            walls: &self.walls,
        }
    }
    fn timings(&self) -> &Timings {
        &self.timings
    }
    fn name(&self) -> &'static str {
        "scripted"
    }
    fn smoothing_length(&self) -> f64 {
        self.kernel.h
    }
    fn checkpoint(&self) -> Checkpoint<2> {
        Checkpoint {
            time: self.t,
            step: self.steps,
            fluid: self.fluid.clone(),
            walls: self.walls.clone(),
            values: vec![],
            arrays: vec![],
        }
    }
    fn restore(&mut self, cp: &Checkpoint<2>) -> Result<(), SolverError> {
        self.t = cp.time;
        self.steps = cp.step;
        self.fluid = cp.fluid.clone();
        Ok(())
    }
    fn probe(&self, x: &Vector<2>) -> Option<Probe<2>> {
        let f = &self.fluid;
        let (mut s, mut v, mut p, mut rho) = (0.0, Vector::<2>::zeros(), 0.0, 0.0);
        for j in 0..f.len() {
            let r = (x - f.x[j]).norm();
            if r < self.kernel.support() {
                let w = f.m[j] / f.rho[j] * self.kernel.w(r);
                s += w;
                v += f.v[j] * w;
                p += f.p[j] * w;
                rho += f.rho[j] * w;
            }
        }
        (s > 0.0).then(|| Probe {
            v: v / s,
            p: p / s,
            rho: rho / s,
            shepard: s,
        })
    }
    /// The scripted walls carry no pressure: the sensor reads the fluid's probe.
    fn wall_pressure(&self, x: &Vector<2>) -> Option<f64> {
        self.probe(x).map(|q| q.p)
    }
}

/// Runs `req` into a fresh folder of the temporary directory (named after `tag` and the
/// process), lets `inspect` read the run's files there, removes the folder and returns the
/// summary; a run that does not start fails the test with its error.
pub fn run_in_temp(
    tag: &str,
    mut req: bench_suite::run::RunRequest,
    inspect: impl FnOnce(&std::path::Path),
) -> bench_suite::run::RunSummary {
    let out = std::env::temp_dir().join(format!("bench-suite-{tag}-{}", std::process::id()));
    req.out = Some(out.clone());
    let s = bench_suite::run::run(&req)
        .unwrap_or_else(|e| panic!("{tag}: the run does not start: {e:#}"))
        .summary;
    inspect(&out);
    let _ = std::fs::remove_dir_all(&out);
    s
}
