//! The one interface every method implements, its errors, per-pass timings and the
//! re-export of the `--opt key=value` option map (declared in [`crate::options`]).

use crate::diagnostics::BlowUp;
use crate::io::{Checkpoint, IoError};
use crate::neighbours::GridError;
/// The option map lives in [`crate::options`]; this path is kept for its users.
pub use crate::options::OptionMap;
use crate::particles::ParticleSet;
use crate::scene::{Scene, SceneError};
use std::time::Instant;
use thiserror::Error;

/// Errors a solver returns.
#[derive(Debug, Error)]
pub enum SolverError {
    /// The scene cannot be run.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The neighbour grid cannot be built.
    #[error(transparent)]
    Grid(#[from] GridError),
    /// The run blew up; the last good state is kept by the caller.
    #[error("blow-up: {0}")]
    BlowUp(#[from] BlowUp),
    /// An option is unknown or its value invalid.
    #[error("option: {0}")]
    Option(String),
    /// The method cannot run this scene, with the reason.
    #[error("unsupported: {0}")]
    Unsupported(String),
    /// A linear solve failed (ISPH).
    #[error("linear solver: {0}")]
    LinearSolver(String),
    /// Output error.
    #[error(transparent)]
    Io(#[from] IoError),
}

/// What one step did.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct StepInfo {
    /// Steps taken so far.
    pub step: u64,
    /// Time after the step.
    pub time: f64,
    /// The step taken.
    pub dt: f64,
    /// Linear-solver iterations in this step (0 when none).
    pub iterations: u32,
}

/// Seconds spent per pass, by pass name, accumulated over a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Timings {
    entries: Vec<(&'static str, f64)>,
}

impl Timings {
    /// Runs `f`, adding its wall time to `pass`.
    #[inline]
    pub fn time<R>(&mut self, pass: &'static str, f: impl FnOnce() -> R) -> R {
        let t0 = Instant::now();
        let r = f();
        self.add(pass, t0.elapsed().as_secs_f64());
        r
    }
    /// Adds seconds to a pass.
    pub fn add(&mut self, pass: &'static str, secs: f64) {
        if let Some(e) = self.entries.iter_mut().find(|(n, _)| *n == pass) {
            e.1 += secs;
        } else {
            self.entries.push((pass, secs));
        }
    }
    /// Every pass with its seconds, in first-run order.
    pub fn entries(&self) -> &[(&'static str, f64)] {
        &self.entries
    }
    /// Seconds of one pass (0 if it never ran).
    pub fn get(&self, pass: &str) -> f64 {
        self.entries
            .iter()
            .find(|(n, _)| *n == pass)
            .map_or(0.0, |e| e.1)
    }
    /// Whether a pass ever ran.
    pub fn ran(&self, pass: &str) -> bool {
        self.entries.iter().any(|(n, _)| *n == pass)
    }
    /// Sum over passes.
    pub fn total(&self) -> f64 {
        self.entries.iter().map(|e| e.1).sum()
    }
}

/// The fluid that has left through the outflow sides of the domain
/// ([`crate::scene::Physics::outflow`]) since the start of the run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outflow {
    /// Particles removed.
    pub particles: u64,
    /// Their mass.
    pub mass: f64,
    /// When the first one left (NaN while none has).
    pub first_time: f64,
    /// When the last one left (NaN while none has).
    pub last_time: f64,
}

impl Default for Outflow {
    fn default() -> Self {
        Self {
            particles: 0,
            mass: 0.0,
            first_time: f64::NAN,
            last_time: f64::NAN,
        }
    }
}

impl Outflow {
    /// The names of its values in a checkpoint.
    const KEYS: [&'static str; 4] = [
        "outflow_particles",
        "outflow_mass",
        "outflow_first_time",
        "outflow_last_time",
    ];

    /// Its values for a checkpoint.
    pub fn checkpoint_values(&self) -> Vec<(String, f64)> {
        let v = [
            self.particles as f64,
            self.mass,
            self.first_time,
            self.last_time,
        ];
        Self::KEYS
            .iter()
            .zip(v)
            .map(|(k, v)| (k.to_string(), v))
            .collect()
    }

    /// Takes it back from a checkpoint (none left where the checkpoint has no record).
    pub fn restore<const D: usize>(cp: &crate::io::Checkpoint<D>) -> Self {
        let get = |k: &str, none: f64| cp.value(k).unwrap_or(none);
        Self {
            particles: get(Self::KEYS[0], 0.0) as u64,
            mass: get(Self::KEYS[1], 0.0),
            first_time: get(Self::KEYS[2], f64::NAN),
            last_time: get(Self::KEYS[3], f64::NAN),
        }
    }
}

/// Borrowed views of a solver's particles, for output and metrics.
#[derive(Clone, Copy, Debug)]
pub struct Fields<'a, const D: usize> {
    /// Fluid particles.
    pub fluid: &'a ParticleSet<D>,
    /// Wall particles (may be empty).
    pub walls: &'a ParticleSet<D>,
}

/// A particle method on a scene.
pub trait Solver<const D: usize> {
    /// Builds the solver from a scene and options.
    fn new(scene: &Scene<D>, options: &mut OptionMap) -> Result<Self, SolverError>
    where
        Self: Sized;
    /// Advances one time step (never past the end time, if one is set).
    fn step(&mut self) -> Result<StepInfo, SolverError>;
    /// Sets the time the run must land on exactly: the last step is shortened to reach it.
    fn set_end_time(&mut self, t_end: f64);
    /// Current time.
    fn time(&self) -> f64;
    /// Steps taken.
    fn steps(&self) -> u64;
    /// The particles.
    fn fields(&self) -> Fields<'_, D>;
    /// Seconds spent per pass.
    fn timings(&self) -> &Timings;
    /// The method's name (`wcsph`, ...).
    fn name(&self) -> &'static str;
    /// The smoothing length.
    fn smoothing_length(&self) -> f64;
    /// Method-specific run statistics that are not seconds (e.g. linear-solver iterations
    /// and the largest true residual), by name, for the run summary. Methods without any
    /// return none.
    fn run_stats(&self) -> Vec<(&'static str, f64)> {
        Vec::new()
    }
    /// The full state, for a bit-for-bit restart.
    fn checkpoint(&self) -> Checkpoint<D>;
    /// Restores a state written by [`checkpoint`](Self::checkpoint) of the same scene and options.
    fn restore(&mut self, cp: &Checkpoint<D>) -> Result<(), SolverError>;
    /// Interpolation of the fluid velocity and pressure at a point (Shepard-normalised kernel
    /// sum over fluid particles); `None` where no fluid particle is within the support.
    fn probe(&self, x: &crate::particles::Vector<D>) -> Option<Probe<D>>;
    /// The pressure a transducer at `x` on a wall face reads ([`crate::sensors`]); `None`
    /// while it is dry.
    fn wall_pressure(&self, x: &crate::particles::Vector<D>) -> Option<f64>;
    /// The fluid removed at the outflow sides so far (none for a scene without any).
    fn outflow(&self) -> Outflow {
        Outflow::default()
    }
}

/// Interpolated fluid values at a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Probe<const D: usize> {
    /// Velocity.
    pub v: crate::particles::Vector<D>,
    /// Pressure.
    pub p: f64,
    /// Density.
    pub rho: f64,
    /// Kernel sum `sum V W` (below about 0.5 near a free surface).
    pub shepard: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timings_accumulate() {
        let mut t = Timings::default();
        t.add("a", 1.0);
        t.add("b", 0.5);
        t.add("a", 2.0);
        assert_eq!(t.get("a"), 3.0);
        assert!(!t.ran("c"));
        assert_eq!(t.total(), 3.5);
        let x = t.time("c", || 7);
        assert_eq!(x, 7);
        assert!(t.ran("c"));
    }
}
