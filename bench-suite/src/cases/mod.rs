//! The test cases of CASES.md: the registry, what a case provides ([`Case`]) and what watches
//! a run of it ([`Observer`]), and the pieces several cases share (tank walls, free-surface
//! level). One file per case.
//!
//! Adding a case: write `src/cases/<name>.rs` with a unit struct implementing [`Case`] (its
//! [`CaseInfo`] with the CASES.md name, resolution meaning and `--set` parameters; `setup`
//! building the [`Scene`] and an [`Observer`] that records the CASES.md curves and computes
//! the CASES.md metrics), copy its reference table into `data/` and load it through
//! [`crate::reference`](mod@crate::reference), compute norms with [`crate::metrics`], then list the struct in
//! [`CASES`]. A case that a variant cannot run says why in [`Case::unsupported`].

pub mod channel;
pub mod couette;
pub mod dam_break;
pub mod dam_break_3d;
pub mod dam_break_impact;
pub mod duct;
pub mod elliptic_drop;
pub mod hydrostatic;
pub mod hydrostatic_3d;
pub mod lid_cavity;
pub mod poiseuille;
pub mod rotating_square;
pub mod shock_tube;
pub mod standing_wave;
pub mod taylor_green;
pub mod taylor_green_3d;
pub mod user_scene;

use crate::params::{ParamSpec, Params};
use crate::rng::SplitMix64;
use anyhow::{bail, Result};
use sph_core::geometry::{layers_for_support, WallSides};
use sph_core::solver::Probe;
use sph_core::{ParticleSet, Scene, Solver, Vector};
use std::collections::BTreeMap;

/// What `list` shows of a case and what the runner needs before it builds one.
#[derive(Clone, Copy, Debug)]
pub struct CaseInfo {
    /// The case name of the command line (CASES.md).
    pub name: &'static str,
    /// One line on what it is.
    pub summary: &'static str,
    /// What `--resolution N` counts.
    pub resolution: &'static str,
    /// The resolution when none is given.
    pub default_resolution: usize,
    /// The `--set` parameters with their defaults.
    pub params: &'static [ParamSpec],
    /// Its CASES.md metric names; the first is the one a recommendation ranks by.
    pub metrics: &'static [&'static str],
}

/// One curve a run writes: a CSV file of named columns.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// File name in the output folder (CASES.md names it).
    pub file: &'static str,
    /// Column names.
    pub header: &'static [&'static str],
    /// Rows, each as long as `header`.
    pub rows: Vec<Vec<f64>>,
}

/// What a case reports at the end of a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Outcome {
    /// Error metrics by their CASES.md names.
    pub metrics: BTreeMap<String, f64>,
    /// The curves to write.
    pub curves: Vec<Curve>,
}

/// Watches one run of a case: records curve points while it runs, then computes the metrics.
pub trait Observer<const D: usize> {
    /// Records the curve points of the solver's current state (called at t = 0, every few
    /// steps, and at the end).
    fn record(&mut self, solver: &dyn Solver<D>);
    /// The metrics at the end state and every curve. `None` when the run failed: then only
    /// the curves recorded so far are returned, and no metric.
    fn finish(&mut self, solver: Option<&dyn Solver<D>>) -> Outcome;
    /// Whether the run may stop before `t_end` (a steady state reached); asked after each
    /// [`record`](Self::record). The default never stops early.
    fn should_stop(&mut self, _solver: &dyn Solver<D>) -> bool {
        false
    }
    /// How many equal intervals of `t_end` the runner records at (a probe signal that is
    /// averaged afterwards wants more).
    fn samples(&self) -> usize {
        CURVE_SAMPLES
    }
    /// What the observer has recorded, for a checkpoint ([`pack_rows`]); an observer that
    /// keeps nothing between records keeps the default.
    fn save(&self) -> ObserverState {
        Vec::new()
    }
    /// Takes back what [`save`](Self::save) gave (a resumed run goes on recording after it).
    fn load(&mut self, _state: &ObserverState) -> Result<()> {
        Ok(())
    }
}

/// What an observer has recorded: named arrays of numbers (tables packed by [`pack_rows`]).
pub type ObserverState = Vec<(String, Vec<f64>)>;

/// A table of rows of equal width as one array: the width, then the rows.
pub fn pack_rows(name: &str, rows: &[Vec<f64>]) -> (String, Vec<f64>) {
    let width = rows.first().map_or(0, Vec::len);
    let mut a = Vec::with_capacity(1 + width * rows.len());
    a.push(width as f64);
    for r in rows {
        debug_assert_eq!(r.len(), width, "rows of a table have one width");
        a.extend_from_slice(r);
    }
    (name.to_string(), a)
}

/// The table `name` of a saved state ([`pack_rows`]); the error says what is missing.
pub fn unpack_rows(state: &ObserverState, name: &str) -> Result<Vec<Vec<f64>>> {
    let (_, a) = state
        .iter()
        .find(|(n, _)| n == name)
        .ok_or_else(|| anyhow::anyhow!("the checkpoint has no observer table '{name}'"))?;
    let Some((&width, data)) = a.split_first() else {
        bail!("the observer table '{name}' is empty (no width)");
    };
    let width = width as usize;
    if width == 0 {
        return Ok(Vec::new());
    }
    if data.len() % width != 0 {
        bail!("the observer table '{name}' is cut short");
    }
    Ok(data.chunks(width).map(<[f64]>::to_vec).collect())
}

/// `save` and `load` of an [`Observer`] whose whole state is one table of rows, the field
/// `$field` (saved under its own name): `impl Observer<2> for X { table_state!(rows); ... }`.
macro_rules! table_state {
    ($field:ident) => {
        fn save(&self) -> $crate::cases::ObserverState {
            vec![$crate::cases::pack_rows(stringify!($field), &self.$field)]
        }

        fn load(&mut self, state: &$crate::cases::ObserverState) -> anyhow::Result<()> {
            self.$field = $crate::cases::unpack_rows(state, stringify!($field))?;
            Ok(())
        }
    };
}
pub(crate) use table_state;

/// An optional number as a one-row table (`[]` or `[[v]]`).
pub fn pack_option(name: &str, v: Option<f64>) -> (String, Vec<f64>) {
    pack_rows(name, &v.map(|v| vec![vec![v]]).unwrap_or_default())
}

/// The optional number `name` of a saved state ([`pack_option`]).
pub fn unpack_option(state: &ObserverState, name: &str) -> Result<Option<f64>> {
    Ok(unpack_rows(state, name)?.first().map(|r| r[0]))
}

/// About this many points per time curve by default (the runner calls the observer when the
/// time crosses each of [`Observer::samples`] equal intervals of `t_end`, at most once per
/// step).
pub const CURVE_SAMPLES: usize = 400;

/// A case built at one resolution: the scene, the values it derived, and its observer.
pub struct Setup<const D: usize> {
    /// The initial condition.
    pub scene: Scene<D>,
    /// Derived values to report with the parameters (c0, dx, depth, ...).
    pub derived: BTreeMap<String, serde_json::Value>,
    /// The observer of the run.
    pub observer: Box<dyn Observer<D>>,
}

/// A test case in `D` dimensions.
pub trait Case<const D: usize>: Sync {
    /// Its name, resolution meaning, parameters.
    fn info(&self) -> &'static CaseInfo;
    /// Method options this case needs by default for `variant` (applied where the user gave
    /// no value for the key).
    fn default_options(&self, _variant: &str) -> &'static [(&'static str, &'static str)] {
        &[]
    }
    /// Why `variant` cannot run this case, if it cannot (none by default).
    fn unsupported(&self, _variant: &str) -> Option<&'static str> {
        None
    }
    /// Builds the scene at `resolution` with the parameter values.
    fn setup(&self, params: &Params, resolution: usize) -> Result<Setup<D>>;
    /// The case as a scene file (`bench-suite scene --from-case`), where it is one: `None`
    /// for a case whose initial state a scene file cannot state (an analytic velocity field,
    /// a body force, a jittered lattice).
    fn scene_file(&self, _params: &Params, _resolution: usize) -> Option<Result<String>> {
        None
    }
}

/// A registered case, by dimension (the runner is generic over it).
#[derive(Clone, Copy)]
pub enum AnyCase {
    /// A 1D case.
    One(&'static dyn Case<1>),
    /// A 2D case.
    Two(&'static dyn Case<2>),
    /// A 3D case.
    Three(&'static dyn Case<3>),
}

impl std::fmt::Debug for AnyCase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({}D)", self.info().name, self.dim())
    }
}

impl AnyCase {
    /// Its description.
    pub fn info(&self) -> &'static CaseInfo {
        match self {
            AnyCase::One(c) => c.info(),
            AnyCase::Two(c) => c.info(),
            AnyCase::Three(c) => c.info(),
        }
    }
    /// Its dimension.
    pub fn dim(&self) -> usize {
        match self {
            AnyCase::One(_) => 1,
            AnyCase::Two(_) => 2,
            AnyCase::Three(_) => 3,
        }
    }
    /// Options it sets by default for `variant`.
    pub fn default_options(&self, variant: &str) -> &'static [(&'static str, &'static str)] {
        match self {
            AnyCase::One(c) => c.default_options(variant),
            AnyCase::Two(c) => c.default_options(variant),
            AnyCase::Three(c) => c.default_options(variant),
        }
    }
    /// Why `variant` cannot run this case, if it cannot (shown by `list` and the report).
    pub fn unsupported(&self, variant: &str) -> Option<&'static str> {
        match self {
            AnyCase::One(c) => c.unsupported(variant),
            AnyCase::Two(c) => c.unsupported(variant),
            AnyCase::Three(c) => c.unsupported(variant),
        }
    }
}

/// Every implemented case, in `list` order.
pub static CASES: &[AnyCase] = &[
    AnyCase::Two(&taylor_green::TaylorGreen),
    AnyCase::Two(&lid_cavity::LidCavity),
    AnyCase::Two(&hydrostatic::Hydrostatic),
    AnyCase::Two(&dam_break::DamBreak),
    AnyCase::Two(&dam_break_impact::DamBreakImpact),
    AnyCase::Two(&elliptic_drop::EllipticDrop),
    AnyCase::Two(&standing_wave::StandingWave),
    AnyCase::Two(&poiseuille::Poiseuille),
    AnyCase::Two(&couette::Couette),
    AnyCase::Two(&rotating_square::RotatingSquare),
    AnyCase::One(&shock_tube::ShockTube),
    AnyCase::Three(&hydrostatic_3d::Hydrostatic3d),
    AnyCase::Three(&taylor_green_3d::TaylorGreen3d),
    AnyCase::Three(&duct::Duct),
    AnyCase::Three(&dam_break_3d::DamBreak3d),
];

/// The core cases of CASES.md (the default study runs these).
pub const CORE: &[&str] = &[
    "taylor-green",
    "lid-cavity",
    "hydrostatic",
    "dam-break",
    "dam-break-impact",
];

/// The case of that name; the error names the known cases.
pub fn find(name: &str) -> Result<AnyCase> {
    if let Some(c) = CASES.iter().find(|c| c.info().name == name) {
        return Ok(*c);
    }
    let known: Vec<_> = CASES.iter().map(|c| c.info().name).collect();
    bail!("unknown case '{name}' (known: {})", known.join(", "))
}

/// Seed of the lattice jitter (`--set perturb=F`), the same for every case.
pub const PERTURB_SEED: u64 = 20_120_612;

/// The `perturb` parameter of the cases that take a jittered lattice (CASES.md, taylor-green;
/// the stress tests' disorder test sets it on every core case).
pub const PERTURB_PARAM: ParamSpec = ParamSpec {
    name: "perturb",
    default: "0",
    help: "lattice jitter, a fraction of dx (fixed seed)",
};

/// Jitters lattice points by `perturb dx`: each component moves by a uniform amount in
/// `[-perturb dx / 2, perturb dx / 2)` ([`PERTURB_SEED`], points in order, axes in order).
/// With `wrap = Some((lo, hi))` the points are wrapped into `[lo, hi)` (periodic axes); a
/// block of fluid in a tank needs none: with `perturb <= 1` a point moves less than half a
/// spacing, so it stays on its side of a wall half a spacing away.
pub fn jitter<const D: usize>(
    pts: &mut [Vector<D>],
    perturb: f64,
    dx: f64,
    wrap: Option<(Vector<D>, Vector<D>)>,
) {
    if perturb <= 0.0 {
        return;
    }
    let mut rng = SplitMix64::new(PERTURB_SEED);
    for p in pts {
        for a in 0..D {
            let moved = p[a] + perturb * dx * (rng.next_f64() - 0.5);
            p[a] = match wrap {
                Some((lo, hi)) => lo[a] + (moved - lo[a]).rem_euclid(hi[a] - lo[a]),
                None => moved,
            };
        }
    }
}

/// The `perturb` value of a case's parameters, checked to lie in `[0, 1]`.
pub fn perturb(params: &Params) -> Result<f64> {
    params.f64_in(PERTURB_PARAM.name, 0.0, 1.0)
}

/// Largest kernel support the wall layers must fill, in units of dx: quintic spline (3h) at
/// h = 1.5 dx.
pub const MAX_SUPPORT_OVER_DX: f64 = 3.0 * 1.5;

/// Wall layers that fill [`MAX_SUPPORT_OVER_DX`].
pub fn wall_layers(dx: f64) -> usize {
    layers_for_support(MAX_SUPPORT_OVER_DX * dx, dx)
}

pub use sph_core::geometry::OpenTank;

/// An open-top tank `width` wide on each horizontal axis and `height` high with walls of
/// [`wall_layers`] layers.
pub fn open_tank<const D: usize>(width: f64, height: f64, dx: f64, rho0: f64) -> OpenTank<D> {
    OpenTank::new(width, height, dx, rho0, wall_layers(dx))
}

/// The scene of water under gravity (along the last axis) with a free surface in an open
/// tank: the domain and walls of `tank`, c0 = 10 u_ref, no background pressure, inviscid
/// with the wall condition `wall_slip`.
#[allow(clippy::too_many_arguments)]
pub fn gravity_tank_scene<const D: usize>(
    name: &str,
    tank: OpenTank<D>,
    fluid: ParticleSet<D>,
    dx: f64,
    rho0: f64,
    g: f64,
    u_ref: f64,
    wall_slip: sph_core::boundary::WallSlip,
    t_end: f64,
) -> Scene<D> {
    let mut gravity = Vector::<D>::zeros();
    gravity[D - 1] = -g;
    Scene {
        name: name.into(),
        domain_min: tank.domain_min,
        domain_max: tank.domain_max,
        dx,
        rho0,
        c0: 10.0 * u_ref,
        background_pressure: 0.0,
        u_ref,
        physics: sph_core::Physics {
            gravity: Some(gravity),
            walls: true,
            wall_slip,
            free_surface: true,
            outflow: OpenTank::<D>::outflow(),
            ..Default::default()
        },
        fluid,
        walls: tank.walls,
        t_end,
    }
}

/// Wall particles around the box `[lo, hi]` ([`sph_core::geometry::box_walls`]) in
/// [`wall_layers`] layers.
pub fn box_walls<const D: usize>(
    lo: Vector<D>,
    hi: Vector<D>,
    dx: f64,
    rho0: f64,
    sides: WallSides<D>,
    velocity: impl Fn(&Vector<D>) -> Vector<D>,
) -> ParticleSet<D> {
    sph_core::geometry::box_walls(lo, hi, dx, rho0, wall_layers(dx), sides, velocity)
}

/// Level of the free surface along the line `base + s e_axis`, `s` in `(0, top]`: where the
/// Shepard sum of `probe` first falls below half of the largest value met below it, scanning
/// upward in steps of `step` and interpolating linearly. On a lattice this is unbiased: the
/// half level of a kernel sum lies half a spacing above the last particle row. Returns 0
/// when no fluid is met.
pub fn surface_level<const D: usize>(
    probe: impl Fn(&Vector<D>) -> Option<Probe<D>>,
    base: Vector<D>,
    axis: usize,
    top: f64,
    step: f64,
) -> f64 {
    let shepard = |s: f64| {
        let mut x = base;
        x[axis] += s;
        probe(&x).map_or(0.0, |p| p.shepard)
    };
    let (mut peak, mut prev_s, mut prev_w) = (0.0f64, 0.0, 0.0);
    let mut s = 0.5 * step;
    while s <= top {
        let w = shepard(s);
        if peak > 0.0 && w < 0.5 * peak {
            let half = 0.5 * peak;
            return prev_s + (s - prev_s) * (prev_w - half) / (prev_w - w);
        }
        peak = peak.max(w);
        (prev_s, prev_w) = (s, w);
        s += step;
    }
    if peak > 0.0 {
        top
    } else {
        0.0
    }
}

/// Probes `n + 1` equally spaced points from `a` to `b`: rows `(s, probe)` with `s` the
/// fraction of the way, `None` where no fluid is within reach.
pub fn sample_line<const D: usize>(
    solver: &dyn Solver<D>,
    a: Vector<D>,
    b: Vector<D>,
    n: usize,
) -> Vec<(f64, Option<Probe<D>>)> {
    (0..=n)
        .map(|k| {
            let s = k as f64 / n as f64;
            (s, solver.probe(&(a + (b - a) * s)))
        })
        .collect()
}

/// Relative change of `now` against `start` (`|now - start| / |start|`, NaN when `start` is 0).
pub fn drift(start: f64, now: f64) -> f64 {
    if start == 0.0 {
        f64::NAN
    } else {
        (now - start).abs() / start.abs()
    }
}

/// A number as a JSON value (`null` if not finite).
pub fn json(v: f64) -> serde_json::Value {
    serde_json::Number::from_f64(v).map_or(serde_json::Value::Null, serde_json::Value::Number)
}

/// Named numbers as JSON values, for [`Setup::derived`].
pub fn json_values<const N: usize>(pairs: [(&str, f64); N]) -> BTreeMap<String, serde_json::Value> {
    pairs
        .into_iter()
        .map(|(k, v)| (k.to_string(), json(v)))
        .collect()
}

/// Named metrics, for [`Outcome::metrics`].
pub fn metric_map<const N: usize>(pairs: [(&str, f64); N]) -> BTreeMap<String, f64> {
    pairs.into_iter().map(|(k, v)| (k.to_string(), v)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn observer_tables_pack_and_unpack_exactly() {
        let rows = vec![vec![0.1, 1.0 / 3.0], vec![f64::MIN_POSITIVE, -2.5]];
        let state = vec![
            pack_rows("rows", &rows),
            pack_rows("none", &[]),
            pack_option("void", Some(0.7)),
            pack_option("never", None),
        ];
        assert_eq!(unpack_rows(&state, "rows").unwrap(), rows);
        assert!(unpack_rows(&state, "none").unwrap().is_empty());
        assert_eq!(unpack_option(&state, "void").unwrap(), Some(0.7));
        assert_eq!(unpack_option(&state, "never").unwrap(), None);
        let e = unpack_rows(&state, "front").unwrap_err().to_string();
        assert!(e.contains("no observer table 'front'"), "{e}");
        let cut = vec![("rows".to_string(), vec![2.0, 1.0, 2.0, 3.0])];
        assert!(unpack_rows(&cut, "rows").is_err());
    }

    #[test]
    fn registry_finds_cases_and_names_the_known() {
        assert!(find("taylor-green").is_ok());
        let e = find("taylor").unwrap_err().to_string();
        assert!(
            e.contains("known: taylor-green, lid-cavity, hydrostatic, dam-break, dam-break-impact"),
            "{e}"
        );
        assert_eq!(CASES.len(), 15);
        assert_eq!(find("hydrostatic-3d").unwrap().dim(), 3);
        assert_eq!(find("shock-tube").unwrap().dim(), 1);
        for c in CORE {
            assert!(find(c).is_ok(), "{c}");
        }
    }

    #[test]
    fn tank_walls_fill_the_support() {
        let dx = 0.1;
        assert_eq!(wall_layers(dx), 5);
        let t = open_tank::<2>(2.0, 1.0, dx, 1000.0);
        let layers = 5.0;
        // Bottom: 5 x (20 + 10); sides: 2 x 5 x 10.
        assert_eq!(t.walls.len(), 5 * 30 + 2 * 5 * 10);
        assert!(t.walls.x.iter().all(|p| p[0] > -layers * dx && p[1] < 1.0));
        assert!(t
            .walls
            .m
            .iter()
            .all(|&m| (m - 1000.0 * dx * dx).abs() < 1e-9));
    }

    #[test]
    fn surface_level_of_a_lattice_is_its_top_plus_half_a_spacing() {
        // Kernel sum of particle rows at y = (j + 1/2) dx, j < 9, with a Wendland C2 profile.
        let dx = 0.1;
        let h = 1.3 * dx;
        let w = |r: f64| {
            let q = r / h;
            if q < 2.0 {
                (1.0 - q / 2.0).powi(4) * (2.0 * q + 1.0)
            } else {
                0.0
            }
        };
        let norm: f64 = (-20..20).map(|j| w(((j as f64 + 0.5) * dx).abs())).sum();
        let probe = |x: &Vector<2>| {
            let s: f64 = (0..9)
                .map(|j| w((x[1] - (j as f64 + 0.5) * dx).abs()))
                .sum::<f64>()
                / norm;
            (s > 0.0).then_some(Probe {
                v: Vector::zeros(),
                p: 0.0,
                rho: 1.0,
                shepard: s,
            })
        };
        let level = surface_level(probe, Vector::<2>::new(0.5, 0.0), 1, 2.0, dx / 4.0);
        assert!((level - 0.9).abs() < 0.02 * dx, "level {level}");
        assert_eq!(
            surface_level(|_| None, Vector::<2>::zeros(), 1, 1.0, 0.1),
            0.0
        );
    }
}
