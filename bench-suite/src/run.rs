//! The runner: one case, one variant, one resolution, from the initial scene to `t_end`.
//!
//! It builds the scene (of any dimension), applies the case's default method options, steps the solver, lets the
//! case's observer record its curves (and stop the run at a steady state), keeps the last good state, and writes `summary.json`,
//! the curves, `final.vtp` and `final.csv` (or `last_good.vtp` and `last_good.ckpt` after a blow-up) into
//! the output folder. [`run`] is what `bench-suite run` calls and what a study calls per run.

use crate::cases::{self, json, AnyCase, Case, CaseInfo, Outcome};
use crate::history::History;
use crate::params::Params;
use crate::variants;
use anyhow::{ensure, Context, Result};
use sph_core::io::{write_columns, write_snapshot_csv, write_vtp};
use sph_core::{OptionMap, ParticleKind, Scene, Solver};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

pub use crate::cases::CURVE_SAMPLES;
pub use crate::records::{read_summary, write_summary, RunSummary};

/// The last good state is kept at least every this many steps ...
pub const CHECKPOINT_STEPS: u64 = 100;
/// ... and at least every this fraction of `t_end`.
pub const CHECKPOINT_FRACTION: f64 = 0.02;
/// A run has reached `t_end` when its time is within this of it.
pub const END_TOLERANCE: f64 = 1e-12;
/// Files a run writes whatever the case; removed first so that a rerun leaves no stale one.
pub const RUN_FILES: [&str; 6] = [
    "summary.json",
    crate::history::FILE,
    "final.vtp",
    "final.csv",
    "last_good.vtp",
    "last_good.ckpt",
];

/// What to run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunRequest {
    /// Case name.
    pub case: String,
    /// Variant name.
    pub variant: String,
    /// Resolution (the case's default when `None`).
    pub resolution: Option<usize>,
    /// Case parameters (`--set`).
    pub set: Vec<(String, String)>,
    /// Method options (`--opt`).
    pub options: Vec<(String, String)>,
    /// End time (the case's default when `None`).
    pub t_end: Option<f64>,
    /// Output folder (`runs/<case>-<variant>-<resolution>` when `None`).
    pub out: Option<PathBuf>,
    /// Whether to draw a progress bar on stderr (only drawn when stderr is a terminal).
    pub progress: bool,
}

/// A finished run: its summary and where its files are.
#[derive(Clone, Debug)]
pub struct RunOutput {
    /// The summary (also in `out_dir/summary.json`).
    pub summary: RunSummary,
    /// The output folder.
    pub out_dir: PathBuf,
}

/// The output folder a request writes into.
pub fn out_dir(req: &RunRequest, resolution: usize) -> PathBuf {
    req.out.clone().unwrap_or_else(|| {
        PathBuf::from("runs").join(format!("{}-{}-{resolution}", req.case, req.variant))
    })
}

/// Runs a request. A blow-up is not an error: it gives a summary with `stable = false`.
/// Errors are what prevents a run: an unknown case, variant, parameter or option, an invalid
/// scene, a method that cannot run the scene, a file that cannot be written.
pub fn run(req: &RunRequest) -> Result<RunOutput> {
    let case = cases::find(&req.case)?;
    variants::require_implemented(&req.variant)?;
    if let Some(why) = case.unsupported(&req.variant) {
        anyhow::bail!("{} cannot run '{}': {why}", req.variant, req.case);
    }
    match case {
        AnyCase::One(c) => run_with(c, req, &|scene, options| {
            variants::new_solver::<1>(&req.variant, scene, options)
        }),
        AnyCase::Two(c) => run_with(c, req, &|scene, options| {
            variants::new_solver::<2>(&req.variant, scene, options)
        }),
    }
}

/// Builds a solver for a scene with the options of a run.
pub type SolverFactory<'a, const D: usize> =
    &'a dyn Fn(&Scene<D>, &mut OptionMap) -> Result<Box<dyn Solver<D> + Send>>;

/// Builds the scene of a request and its parameters without running it (for checks and
/// listings).
pub fn build<const D: usize>(
    case: &dyn Case<D>,
    req: &RunRequest,
) -> Result<(cases::Setup<D>, Params, usize)> {
    let info: &'static CaseInfo = case.info();
    let params = Params::new(info.name, info.params, &req.set)?;
    let resolution = req.resolution.unwrap_or(info.default_resolution);
    check_size(case, &params, resolution)?;
    let mut setup = case
        .setup(&params, resolution)
        .with_context(|| format!("building case '{}' at resolution {resolution}", info.name))?;
    if let Some(t) = req.t_end {
        ensure!(
            t > 0.0 && t.is_finite(),
            "--t-end must be positive, got {t}"
        );
        setup.scene.t_end = t;
    }
    setup.scene.validate()?;
    Ok((setup, params, resolution))
}

/// Memory a run takes per particle, at most: the peak resident size grows by 0.94 kB per
/// particle with wcsph and by 1.63 kB with isph (taylor-green in 2D, N = 200 to 400, measured
/// with `/usr/bin/time -v` on 2026-12-16); 2 KiB covers both.
pub const BYTES_PER_PARTICLE: f64 = 2048.0;

/// Above this resolution a run's size is estimated before its scene is built: from the
/// scene at half of it, scaled by `(resolution / probe)^D` (walls scale slower: an upper
/// estimate).
pub const SIZE_CHECK_RESOLUTION: usize = 64;

/// The memory this machine has available (`MemAvailable` of `/proc/meminfo`), in bytes;
/// `None` where it cannot be read.
pub fn available_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

/// Refuses a run too large for the machine before anything of its size is allocated, with
/// the particle count and memory it would need and the memory available.
fn check_size<const D: usize>(
    case: &dyn Case<D>,
    params: &Params,
    resolution: usize,
) -> Result<()> {
    if resolution <= SIZE_CHECK_RESOLUTION {
        return Ok(());
    }
    let Some(available) = available_memory() else {
        return Ok(());
    };
    let probe = SIZE_CHECK_RESOLUTION / 2;
    // A case that cannot be built at the probe resolution is left to its own checks.
    let Ok(small) = case.setup(params, probe) else {
        return Ok(());
    };
    let n_probe = small.scene.fluid.len() + small.scene.walls.len();
    let particles = n_probe as f64 * (resolution as f64 / probe as f64).powi(D as i32);
    let needed = particles * BYTES_PER_PARTICLE;
    ensure!(
        needed <= available,
        "'{}' at resolution {resolution} is too large for this machine: about {particles:.2e} \
         particles ({n_probe} at resolution {probe}, times ({resolution}/{probe})^{D}), needing \
         about {} at {:.0} bytes a particle, with {} available; use a resolution of at most {}",
        case.info().name,
        human_bytes(needed),
        BYTES_PER_PARTICLE,
        human_bytes(available),
        (probe as f64 * (available / (n_probe as f64 * BYTES_PER_PARTICLE)).powf(1.0 / D as f64))
            .floor()
    );
    Ok(())
}

/// Bytes in GB or TB with three digits.
fn human_bytes(b: f64) -> String {
    if b >= 1e12 {
        format!("{:.3} TB", b / 1e12)
    } else {
        format!("{:.3} GB", b / 1e9)
    }
}

/// Step statistics of a run.
#[derive(Clone, Copy, Debug)]
struct StepStats {
    dt_min: f64,
    dt_max: f64,
    iterations: u64,
}

impl Default for StepStats {
    fn default() -> Self {
        Self {
            dt_min: f64::INFINITY,
            dt_max: 0.0,
            iterations: 0,
        }
    }
}

/// The time-step bound of CASES.md: `min(0.25 h / (c0 + U), 0.125 h^2 / nu, 0.25 sqrt(h / |g|))`.
pub fn dt_bound<const D: usize>(scene: &Scene<D>, h: f64) -> f64 {
    let mut dt = 0.25 * h / (scene.c0 + scene.u_ref);
    if let Some(nu) = scene.physics.viscosity.filter(|&nu| nu > 0.0) {
        dt = dt.min(0.125 * h * h / nu);
    }
    if let Some(g) = scene
        .physics
        .acceleration()
        .map(|g| g.norm())
        .filter(|&g| g > 0.0)
    {
        dt = dt.min(0.25 * (h / g).sqrt());
    }
    dt
}

/// Runs a request on a given case with solvers from `make` instead of the variant registry
/// (`req.variant` only names the run). This is [`run`] without the look-ups; tests drive the
/// runner with it through solvers that know the exact answer.
pub fn run_with<const D: usize>(
    case: &dyn Case<D>,
    req: &RunRequest,
    make: SolverFactory<'_, D>,
) -> Result<RunOutput> {
    let info = case.info();
    let (setup, params, resolution) = build(case, req)?;
    let cases::Setup {
        scene,
        derived,
        mut observer,
    } = setup;
    let t_end = scene.t_end;

    let mut options = OptionMap::new(req.options.clone());
    for (k, v) in case.default_options(&req.variant) {
        options.default_for(k, v);
    }
    let setup_clock = Instant::now();
    let mut solver = make(&scene, &mut options)?;
    solver.set_end_time(t_end);
    options
        .finish()
        .map_err(|e| anyhow::anyhow!("--opt for {}: {e}", req.variant))?;
    let setup_s = setup_clock.elapsed().as_secs_f64();

    let dir = out_dir(req, resolution);
    std::fs::create_dir_all(&dir)
        .with_context(|| format!("creating the output folder {}", dir.display()))?;
    // Found out now, not at the end of the run: the folder takes a file.
    let probe = dir.join(".write-test");
    std::fs::write(&probe, b"")
        .and_then(|()| std::fs::remove_file(&probe))
        .with_context(|| format!("the output folder {} is not writable", dir.display()))?;
    for f in RUN_FILES {
        let p = dir.join(f);
        if p.exists() {
            std::fs::remove_file(&p).with_context(|| format!("removing stale {}", p.display()))?;
        }
    }

    let bar = progress_bar(req.progress, t_end);
    let mut observe_s = 0.0;
    let mut history = History::new(scene.rho0, scene.physics.gravity, scene.u_ref);
    let mut observe = |solver: &dyn Solver<D>, observer: &mut Box<dyn cases::Observer<D>>| {
        let t0 = Instant::now();
        observer.record(solver);
        history.record(solver.fields().fluid, solver.time());
        observe_s += t0.elapsed().as_secs_f64();
    };
    observe(solver.as_ref(), &mut observer);
    let sample_dt = t_end / observer.samples().max(1) as f64;
    let mut next_sample = sample_dt;
    let mut last_recorded = solver.time();
    let mut last_good = solver.checkpoint();
    let mut wall_s = 0.0;
    let mut stats = StepStats::default();
    let mut failure = None;
    let mut stopped_early = false;

    while solver.time() < t_end - END_TOLERANCE {
        let t0 = Instant::now();
        let step = solver.step();
        wall_s += t0.elapsed().as_secs_f64();
        match step {
            Ok(info) if !(info.dt > 0.0 && info.dt.is_finite()) => {
                failure = Some(format!(
                    "time step {:e} at t = {:e}: the run cannot advance",
                    info.dt,
                    solver.time()
                ));
                break;
            }
            Ok(info) => {
                stats.dt_min = stats.dt_min.min(info.dt);
                stats.dt_max = stats.dt_max.max(info.dt);
                stats.iterations += u64::from(info.iterations);
            }
            Err(e) => {
                failure = Some(e.to_string());
                break;
            }
        }
        let t = solver.time();
        if t >= next_sample {
            observe(solver.as_ref(), &mut observer);
            last_recorded = t;
            while next_sample <= t {
                next_sample += sample_dt;
            }
            if observer.should_stop(solver.as_ref()) {
                stopped_early = true;
                break;
            }
        }
        if solver.steps() >= last_good.step + CHECKPOINT_STEPS
            || t >= last_good.time + CHECKPOINT_FRACTION * t_end
        {
            last_good = solver.checkpoint();
        }
        if let Some(b) = &bar {
            b.set_position((t / t_end * 1000.0).min(1000.0) as u64);
            b.set_message(format!("t = {t:.4e}, step {}", solver.steps()));
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }

    let outcome: Outcome = if failure.is_some() {
        let sets = [
            (ParticleKind::Fluid, &last_good.fluid),
            (ParticleKind::Wall, &last_good.walls),
        ];
        write_vtp(&dir.join("last_good.vtp"), &sets)?;
        last_good.write(&dir.join("last_good.ckpt"))?;
        observer.finish(None)
    } else {
        if solver.time() > last_recorded {
            observe(solver.as_ref(), &mut observer);
        }
        let f = solver.fields();
        let sets = [
            (ParticleKind::Fluid, f.fluid),
            (ParticleKind::Wall, f.walls),
        ];
        write_vtp(&dir.join("final.vtp"), &sets)?;
        write_snapshot_csv(&dir.join("final.csv"), &sets)?;
        observer.finish(Some(solver.as_ref()))
    };
    for c in &outcome.curves {
        write_columns(&dir.join(c.file), c.header, &c.rows)?;
    }
    write_columns(
        &dir.join(crate::history::FILE),
        &crate::history::HEADER,
        history.rows(),
    )?;

    let steps = solver.steps();
    let particles = scene.fluid.len();
    let h = solver.smoothing_length();
    let mut all_params = params.to_json();
    all_params.extend(derived);
    let run_values = [
        ("h", h),
        ("dt_bound", dt_bound(&scene, h)),
        ("dt_min", if steps > 0 { stats.dt_min } else { f64::NAN }),
        ("dt_max", stats.dt_max),
        ("dt_mean", solver.time() / steps.max(1) as f64),
        ("t_reached", solver.time()),
        ("setup_s", setup_s),
        ("observe_s", observe_s),
    ];
    all_params.extend(
        run_values
            .into_iter()
            .map(|(k, v)| (k.to_string(), json(v))),
    );
    all_params.insert("wall_particles".into(), scene.walls.len().into());
    all_params.insert("stopped_early".into(), stopped_early.into());
    if failure.is_some() {
        all_params.insert("last_good_t".into(), json(last_good.time));
        all_params.insert("last_good_step".into(), last_good.step.into());
    }
    if stats.iterations > 0 {
        all_params.insert("linear_iterations".into(), stats.iterations.into());
    }
    if let Some(drifts) = history.drifts() {
        for (k, v) in crate::history::DRIFT_KEYS.into_iter().zip(drifts) {
            all_params.insert(k.to_string(), json(v));
        }
    }
    for (k, v) in solver.run_stats() {
        all_params.insert(k.to_string(), json(v));
    }
    let summary = RunSummary {
        case: info.name.to_string(),
        variant: req.variant.clone(),
        options: options.used().clone(),
        resolution,
        dim: D,
        particles,
        steps,
        t_end,
        wall_s,
        updates_per_s: if wall_s > 0.0 {
            particles as f64 * steps as f64 / wall_s
        } else {
            0.0
        },
        stable: failure.is_none(),
        failure,
        errors: outcome.metrics,
        params: all_params,
        timings: solver
            .timings()
            .entries()
            .iter()
            .map(|&(k, v)| (k.to_string(), v))
            .collect(),
    };
    write_summary(&dir.join("summary.json"), &summary)?;
    Ok(RunOutput {
        summary,
        out_dir: dir,
    })
}

fn progress_bar(wanted: bool, t_end: f64) -> Option<indicatif::ProgressBar> {
    if !wanted || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(1000);
    let style = indicatif::ProgressStyle::with_template(
        "{elapsed_precise} [{bar:40}] {percent:>3}% {msg} (t_end {prefix})",
    )
    .expect("valid progress template")
    .progress_chars("=> ");
    bar.set_style(style);
    bar.set_prefix(format!("{t_end:.4e}"));
    Some(bar)
}
