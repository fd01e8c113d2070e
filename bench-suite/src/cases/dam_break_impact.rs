//! dam-break-impact: a column H high and 2H long collapses in a tank 5.366 H long and hits
//! the right wall (Colagrossi & Landrini 2003); the wall pressure at y = 0.2 H, read by a wall
//! pressure sensor (`sph_core::sensors`: over the fluid and the wall particles, as a
//! transducer on the face), is compared with Buchner's (2002) measurements, time scaled as
//! `t sqrt(g / H)` (the data file's note).

use super::user_scene::{derived, export_case, ExportBlock, SceneLayout};
use super::{
    gravity_tank_scene, json_values, metric_map, open_tank, Case, CaseInfo, Curve, Observer,
    Outcome, Setup,
};
use crate::metrics::{first_rise, moving_average, rms_against, weighted_mean};
use crate::params::{ParamSpec, Params};
use crate::reference::{Table, BUCHNER};
use anyhow::Result;
use sph_core::boundary::WallSlip;
use sph_core::geometry::lattice_box;
use sph_core::scene::fluid_from_positions;
use sph_core::{Solver, Vector};

/// Density of water.
pub const RHO0: f64 = 1000.0;
/// Gravity.
pub const G: f64 = 9.81;
/// Column height H (m).
pub const H: f64 = 0.6;
/// Tank length over H.
pub const TANK_LENGTH: f64 = 5.366;
/// Tank height over H.
pub const TANK_HEIGHT: f64 = 3.0;
/// Height over H of the wall pressure sensor on the right wall's face.
pub const PROBE_Y: f64 = 0.2;
/// End time in `t sqrt(g / H)`.
pub const T_END: f64 = 7.5;
/// Reference arrival of the front at the probe, in `t sqrt(g / H)`.
pub const IMPACT_TIME: f64 = 2.45;
/// The front has arrived when `p / (rho0 g H)` first reaches this.
pub const IMPACT_LEVEL: f64 = 0.1;
/// Width of the moving average before `probe_rms`, in `t sqrt(g / H)`.
pub const AVERAGE_WIDTH: f64 = 0.02;
/// The walls rise this many tank heights: the run-up jet on the right wall rises past 3 H in
/// WCSPH (at N = 50 a particle crossed the top of a 3 H wall at t sqrt(g/H) = 4) and would
/// leave the domain; below 3 H the flow is the same.
pub const HEADROOM: f64 = 3.0;
/// The first impact's plateau, in `t sqrt(g / H)`, over which `first_plateau_error` compares
/// the mean pressures (the second peak near 6 is cushioned by air in the experiment, which a
/// single-phase model lacks).
pub const FIRST_PLATEAU: (f64, f64) = (2.6, 3.2);
/// Probe samples over the run (ten per averaging window).
pub const SAMPLES: usize = 4000;

const PARAMS: &[ParamSpec] = &[];

static INFO: CaseInfo = CaseInfo {
    name: "dam-break-impact",
    summary: "dam break on a wall, wall pressure sensor against Buchner (2002)",
    resolution: "particles across the column height H",
    default_resolution: 40,
    params: PARAMS,
    metrics: &["impact_time_error", "probe_rms", "first_plateau_error"],
};

/// The dam-break-impact case.
pub struct DamBreakImpact;

/// Buchner's points `(t sqrt(g/H), p / (rho0 g H))`, as digitised (not monotone in t).
pub fn buchner() -> Vec<(f64, f64)> {
    let t = Table::parse(BUCHNER).expect("data/buchner2002_*.csv parses");
    t.rows.iter().map(|r| (r[0], r[1])).collect()
}

/// The metrics of a sensor series `(t_star, p_star)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProbeMetrics {
    /// `impact_time_error`: when the front arrives (`None` if it never does).
    pub impact: Option<f64>,
    /// `probe_rms`: after the moving average, against Buchner.
    pub rms: f64,
    /// `first_plateau_error`: the mean over [`FIRST_PLATEAU`] against Buchner's (`None`
    /// when the series does not cover it).
    pub first_plateau: Option<f64>,
}

/// Plain mean of the values whose time lies in `[lo, hi]`; `None` if there is none.
fn mean_over(points: impl IntoIterator<Item = (f64, f64)>, (lo, hi): (f64, f64)) -> Option<f64> {
    let mean = weighted_mean(
        points
            .into_iter()
            .filter(|(t, _)| (lo..=hi).contains(t))
            .map(|(_, p)| (1.0, p)),
    );
    (!mean.is_nan()).then_some(mean)
}

/// The metrics of a sensor series `(t_star, p_star)` sampled at equal intervals.
pub fn probe_metrics(t: &[f64], p: &[f64]) -> ProbeMetrics {
    let impact = first_rise(t, p, IMPACT_LEVEL).map(|ti| (ti - IMPACT_TIME).abs() / IMPACT_TIME);
    let smooth = moving_average(t, p, AVERAGE_WIDTH);
    let covered = t.last().is_some_and(|&end| end >= FIRST_PLATEAU.1);
    let simulated = mean_over(t.iter().copied().zip(p.iter().copied()), FIRST_PLATEAU);
    let measured = mean_over(buchner(), FIRST_PLATEAU);
    ProbeMetrics {
        impact,
        rms: rms_against(t, &smooth, buchner()).0,
        first_plateau: match (covered, simulated, measured) {
            (true, Some(s), Some(m)) => Some((s - m).abs()),
            _ => None,
        },
    }
}

/// The wall pressure sensor on the face of the right wall of a tank `length` long.
fn sensor_point(length: f64) -> Vector<2> {
    Vector::<2>::new(length, PROBE_Y * H)
}

impl Case<2> for DamBreakImpact {
    fn scene_file(&self, params: &Params, resolution: usize) -> Option<Result<String>> {
        export_case(self, params, resolution, |setup| {
            let length = derived(setup, "tank_length")?;
            // The tank is open: the domain's top is the walls' top.
            let mut layout = SceneLayout::walled_box(
                Vector::zeros(),
                Vector::<2>::new(length, setup.scene.domain_max[1]),
                vec!["left", "right", "bottom"],
                ExportBlock::hydrostatic(Vector::zeros(), Vector::<2>::new(2.0 * H, H)),
            );
            layout.sensors = vec![("probe".into(), sensor_point(length))];
            layout.samples = Some(SAMPLES);
            Ok(layout)
        })
    }

    fn info(&self) -> &'static CaseInfo {
        &INFO
    }

    /// wcsph: `max_density_deviation=0.5`. Splash particles thrown off the run-up jet lose
    /// density: at N = 50 the 0.3 default stopped the run at t sqrt(g/H) = 6.5 (one particle at
    /// rho = 696); with 0.5 it reaches t_end with impact_time_error 0.015, probe_rms 0.40
    /// (wcsph before main's 348071d), 0.0023 and 0.24 with wcsph at fc65604 (106 s).
    ///
    /// isph: `max_tension=98986`. The experiment is water under the atmosphere, and water
    /// cavitates when its pressure falls to its vapour pressure: at 20 C, p_atm - p_v =
    /// 101325 - 2339 Pa below the ambient. The incompressible projection has no such limit:
    /// where the plunging breaker's spray falls back onto the bulk (t sqrt(g/H) = 6), a
    /// cluster of spray particles diverging from each other got -17 kPa at N = 60, then
    /// -5e5 Pa and 90 m/s, and the run stopped at t = 1.62 s (N = 50: 1.75 s, N = 80:
    /// 1.57 s). With the limit, N = 60 reaches t_end (impact_time_error 0.070, probe_rms
    /// 0.337).
    fn default_options(&self, variant: &str) -> &'static [(&'static str, &'static str)] {
        match variant {
            "wcsph" => &[("max_density_deviation", "0.5")],
            "isph" => &[("max_tension", "98986")],
            _ => &[],
        }
    }

    fn setup(&self, _params: &Params, resolution: usize) -> Result<Setup<2>> {
        anyhow::ensure!(
            resolution >= 4,
            "dam-break-impact needs a resolution of at least 4, got {resolution}"
        );
        let dx = H / resolution as f64;
        let length = (TANK_LENGTH * H / dx).round() * dx;
        let height = (TANK_HEIGHT * H / dx).round() * dx;
        let pts = lattice_box(Vector::<2>::zeros(), Vector::<2>::new(2.0 * H, H), dx);
        let fluid = fluid_from_positions(
            &pts,
            dx,
            RHO0,
            |_| Vector::zeros(),
            |x| RHO0 * G * (H - x[1]),
        );
        let tank = open_tank(length, HEADROOM * height, dx, RHO0);
        let u_ref = (2.0 * G * H).sqrt();
        let c0 = 10.0 * u_ref;
        let scene = gravity_tank_scene(
            INFO.name,
            tank,
            fluid,
            dx,
            RHO0,
            G,
            u_ref,
            WallSlip::FreeSlip,
            T_END * (H / G).sqrt(),
        );
        let derived = json_values([
            ("c0", c0),
            ("g", G),
            ("rho0", RHO0),
            ("dx", dx),
            ("tank_length", length),
            ("u_ref", u_ref),
        ]);
        Ok(Setup {
            scene,
            derived,
            observer: Box::new(SensorObserver {
                at: sensor_point(length),
                rows: Vec::new(),
            }),
        })
    }
}

/// Records `probe_pressure.csv` from the wall pressure sensor (dry: the ambient 0).
struct SensorObserver {
    at: Vector<2>,
    rows: Vec<Vec<f64>>,
}

impl Observer<2> for SensorObserver {
    super::table_state!(rows);

    fn record(&mut self, solver: &dyn Solver<2>) {
        let p = solver.wall_pressure(&self.at).unwrap_or(0.0);
        self.rows
            .push(vec![solver.time() * (G / H).sqrt(), p / (RHO0 * G * H)]);
    }

    fn samples(&self) -> usize {
        SAMPLES
    }

    fn finish(&mut self, solver: Option<&dyn Solver<2>>) -> Outcome {
        let mut metrics = Default::default();
        if solver.is_some() {
            let t: Vec<f64> = self.rows.iter().map(|r| r[0]).collect();
            let p: Vec<f64> = self.rows.iter().map(|r| r[1]).collect();
            let m = probe_metrics(&t, &p);
            metrics = metric_map([("probe_rms", m.rms)]);
            if let Some(e) = m.impact {
                metrics.insert("impact_time_error".into(), e);
            }
            if let Some(e) = m.first_plateau {
                metrics.insert("first_plateau_error".into(), e);
            }
        }
        let curves = vec![Curve {
            file: "probe_pressure.csv",
            header: &["t_star", "p_star"],
            rows: std::mem::take(&mut self.rows),
        }];
        Outcome { metrics, curves }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buchner_loads_and_the_metrics_read_a_known_signal() {
        let b = buchner();
        assert!(b.len() > 80);
        // Dry until the impact near 2.5, then a plateau near 0.55.
        assert!(b.iter().filter(|r| r.0 < 2.4).all(|r| r.1.abs() < 0.2));
        let plateau: Vec<f64> = b
            .iter()
            .filter(|r| (3.5..5.0).contains(&r.0))
            .map(|r| r.1)
            .collect();
        let mean = plateau.iter().sum::<f64>() / plateau.len() as f64;
        assert!((mean - 0.55).abs() < 0.03, "{mean}");
        // A step to 0.55 at t* = 2.45: impact error 0, an RMS of the scatter around it.
        let t: Vec<f64> = (0..=7500).map(|k| k as f64 * 1e-3).collect();
        let p: Vec<f64> = t
            .iter()
            .map(|&x| if x >= IMPACT_TIME { 0.55 } else { 0.0 })
            .collect();
        let m = probe_metrics(&t, &p);
        assert!(m.impact.unwrap() < 1e-3);
        assert!(m.rms > 0.0 && m.rms < 0.2, "{}", m.rms);
        // Buchner's points over the first plateau average 0.60 (the impact's peak); the step
        // to 0.55 is off by the difference of the means.
        let first = mean_over(b.iter().copied(), FIRST_PLATEAU).unwrap();
        assert!((m.first_plateau.unwrap() - (0.55 - first).abs()).abs() < 1e-12);
        assert!((first - 0.6023).abs() < 1e-4, "{first}");
        // A signal that never rises: no impact, and the whole first plateau missed.
        let dry = probe_metrics(&t, &vec![0.0; t.len()]);
        assert!(dry.impact.is_none());
        assert!((dry.first_plateau.unwrap() - first).abs() < 1e-12);
        // A series that stops before the plateau's end has no plateau figure.
        let k = t.partition_point(|&x| x < 3.0);
        assert!(probe_metrics(&t[..k], &p[..k]).first_plateau.is_none());
    }

    #[test]
    fn scene_is_valid() {
        let p = Params::new("dam-break-impact", PARAMS, &[]).unwrap();
        let s = DamBreakImpact.setup(&p, 8).unwrap();
        s.scene.validate().unwrap();
        assert_eq!(s.scene.fluid.len(), 8 * 16);
        assert!((s.scene.t_end * (G / H).sqrt() - T_END).abs() < 1e-12);
    }
}
