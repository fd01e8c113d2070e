//! lid-cavity: the lid-driven cavity (SPHERIC Test 3; Ghia, Ghia & Shin 1982). The unit box
//! with no-slip walls; the lid (the wall particles above y = 1) moves at U = 1. The steady
//! centreline velocities are compared with Ghia's tables at re = 100 and 1000.
//!
//! wcsph default options: `hdx=1.5`, no shifting (measured figures in
//! [`LidCavity::default_options`]).

use super::user_scene::{export_case, ExportBlock, SceneLayout};
use super::{
    box_walls, jitter, json_values, perturb, sample_line, Case, CaseInfo, Curve, Observer, Outcome,
    Setup, PERTURB_PARAM,
};
use crate::metrics::{linear_fit, rms_against};
use crate::params::{ParamSpec, Params};
use crate::reference::{Table, GHIA_RE1000_U, GHIA_RE1000_V, GHIA_RE100_U, GHIA_RE100_V};
use anyhow::Result;
use sph_core::boundary::WallSlip;
use sph_core::diagnostics::integrals;
use sph_core::geometry::lattice_box;
use sph_core::scene::fluid_from_positions;
use sph_core::{Physics, Scene, Solver, Vector};
use std::collections::BTreeMap;

/// Density.
pub const RHO0: f64 = 1.0;
/// Lid speed.
pub const U: f64 = 1.0;
/// Sound speed, 10 U.
pub const C0: f64 = 10.0 * U;
/// Points on each centreline curve.
pub const CENTRELINE_POINTS: usize = 101;
/// Steady state: the kinetic energy changes by less than this per unit time.
pub const STEADY_RATE: f64 = 1e-4;
/// The change is measured over this time window.
pub const STEADY_WINDOW: f64 = 1.0;

const PARAMS: &[ParamSpec] = &[
    ParamSpec {
        name: "re",
        default: "100",
        help: "Reynolds number U L / nu (Ghia tables at 100 and 1000)",
    },
    ParamSpec {
        name: "pb",
        default: "0",
        help: "background pressure",
    },
    PERTURB_PARAM,
];

static INFO: CaseInfo = CaseInfo {
    name: "lid-cavity",
    summary: "lid-driven cavity to steady state, centrelines against Ghia et al. (1982)",
    resolution: "fluid particles per side",
    default_resolution: 50,
    params: PARAMS,
    metrics: &["u_centreline_rms", "v_centreline_rms"],
};

/// The lid-cavity case.
pub struct LidCavity;

/// A centreline table: `(coordinate, velocity)` rows.
pub type Centreline = Vec<(f64, f64)>;

/// Ghia's centreline tables at `re` (100 or 1000): `(y, u)` on x = 0.5 and `(x, v)` on
/// y = 0.5, in table order (the first and last rows are the walls); `None` for other `re`.
pub fn ghia(re: f64) -> Option<(Centreline, Centreline)> {
    let (u, v) = match re {
        100.0 => (GHIA_RE100_U, GHIA_RE100_V),
        1000.0 => (GHIA_RE1000_U, GHIA_RE1000_V),
        _ => return None,
    };
    let pairs = |text: &str| -> Vec<(f64, f64)> {
        let t = Table::parse(text).expect("Ghia tables in data/ parse");
        t.rows.iter().map(|r| (r[1], r[2])).collect()
    };
    Some((pairs(u), pairs(v)))
}

/// RMS difference of a centreline curve `(s, value)` (s increasing) against a Ghia table,
/// without its two wall points.
pub fn centreline_rms(curve: &[[f64; 2]], table: &[(f64, f64)]) -> f64 {
    let s: Vec<f64> = curve.iter().map(|r| r[0]).collect();
    let v: Vec<f64> = curve.iter().map(|r| r[1]).collect();
    let inner = &table[1..table.len() - 1];
    rms_against(&s, &v, inner.iter().copied()).0
}

/// Default end time: 10 at re <= 100, 30 at re >= 1000, log-linear between.
pub fn default_t_end(re: f64) -> f64 {
    let s = ((re / 100.0).log10()).clamp(0.0, 1.0);
    10.0 * 3f64.powf(s)
}

impl Case<2> for LidCavity {
    fn scene_file(&self, params: &Params, resolution: usize) -> Option<Result<String>> {
        export_case(self, params, resolution, |setup| {
            let mut layout = SceneLayout::walled_box(
                Vector::zeros(),
                Vector::<2>::new(1.0, 1.0),
                vec!["left", "right", "bottom", "top"],
                ExportBlock {
                    pressure: Some(setup.scene.background_pressure),
                    ..ExportBlock::hydrostatic(Vector::zeros(), Vector::<2>::new(1.0, 1.0))
                },
            );
            layout.lid = Some(("top", Vector::<2>::new(U, 0.0)));
            Ok(layout)
        })
    }

    fn info(&self) -> &'static CaseInfo {
        &INFO
    }

    /// wcsph: `hdx=1.5`, no shifting. Measured with wcsph of main at fc65604: re = 100,
    /// N = 50: u_centreline_rms 0.013, v_centreline_rms 0.015 (steady at t = 6.5); with
    /// `shifting=on` 0.0095 / 0.0086, but at re = 1000, N = 40 shifting blows up at t = 4.1
    /// (density deviation 0.3) where the run without it is stable (u 0.095, v 0.098). Before
    /// that merge: 0.057 / 0.055 with shifting at hdx 1.3, 0.025 / 0.015 without; hdx 1.5
    /// with shift_coeff 8, and a background pressure of 5, blew up.
    fn default_options(&self, variant: &str) -> &'static [(&'static str, &'static str)] {
        match variant {
            "wcsph" => &[("hdx", "1.5")],
            _ => &[],
        }
    }

    fn setup(&self, params: &Params, resolution: usize) -> Result<Setup<2>> {
        let re = params.f64_in("re", 1e-3, 1e6)?;
        let pb = params.f64_in("pb", 0.0, 1e6)?;
        anyhow::ensure!(
            resolution >= 8,
            "lid-cavity needs a resolution of at least 8, got {resolution}"
        );
        let dx = 1.0 / resolution as f64;
        let nu = U / re;
        let (lo, hi) = (Vector::<2>::zeros(), Vector::<2>::new(1.0, 1.0));
        let mut pts = lattice_box(lo, hi, dx);
        jitter(&mut pts, perturb(params)?, dx, None);
        let fluid = fluid_from_positions(&pts, dx, RHO0, |_| Vector::zeros(), |_| pb);
        let walls = box_walls(lo, hi, dx, RHO0, [[true, true], [true, true]], |x| {
            if x[1] > 1.0 {
                Vector::<2>::new(U, 0.0)
            } else {
                Vector::zeros()
            }
        });
        let ext = super::wall_layers(dx) as f64 * dx;
        let scene = Scene {
            name: INFO.name.into(),
            domain_min: Vector::<2>::new(-ext, -ext),
            domain_max: Vector::<2>::new(1.0 + ext, 1.0 + ext),
            dx,
            rho0: RHO0,
            c0: C0,
            background_pressure: pb,
            u_ref: U,
            physics: Physics {
                viscosity: Some(nu),
                walls: true,
                wall_slip: WallSlip::NoSlip,
                ..Default::default()
            },
            fluid,
            walls,
            t_end: default_t_end(re),
        };
        let derived = json_values([("c0", C0), ("nu", nu), ("dx", dx), ("rho0", RHO0)]);
        Ok(Setup {
            scene,
            derived,
            observer: Box::new(CavityObserver {
                ghia: ghia(re),
                energy: Vec::new(),
            }),
        })
    }
}

/// Records `kinetic_energy.csv`, stops at the steady state, probes the centrelines at the end.
struct CavityObserver {
    ghia: Option<(Centreline, Centreline)>,
    energy: Vec<Vec<f64>>,
}

/// Whether the kinetic energy curve `(t, E)` changes by less than [`STEADY_RATE`] per unit
/// time: the least-squares slope over the last [`STEADY_WINDOW`] (robust to the acoustic
/// noise on the energy, which a two-point difference is not). The curve must cover at least
/// two windows.
pub fn is_steady(energy: &[Vec<f64>]) -> bool {
    let Some(t) = energy.last().map(|r| r[0]) else {
        return false;
    };
    if t < 2.0 * STEADY_WINDOW {
        return false;
    }
    let k = energy.partition_point(|r| r[0] < t - STEADY_WINDOW);
    let (x, y): (Vec<f64>, Vec<f64>) = energy[k..].iter().map(|r| (r[0], r[1])).unzip();
    linear_fit(&x, &y).is_some_and(|(slope, _)| slope.abs() < STEADY_RATE)
}

impl Observer<2> for CavityObserver {
    super::table_state!(energy);

    fn record(&mut self, solver: &dyn Solver<2>) {
        let i = integrals(solver.fields().fluid, solver.time(), RHO0, None);
        self.energy.push(vec![solver.time(), i.kinetic]);
    }

    fn should_stop(&mut self, _solver: &dyn Solver<2>) -> bool {
        is_steady(&self.energy)
    }

    fn finish(&mut self, solver: Option<&dyn Solver<2>>) -> Outcome {
        let mut metrics = BTreeMap::new();
        let mut curves = Vec::new();
        if let Some(s) = solver {
            let n = CENTRELINE_POINTS - 1;
            let line = |a: Vector<2>, b: Vector<2>, axis: usize| -> Vec<[f64; 2]> {
                sample_line(s, a, b, n)
                    .into_iter()
                    .map(|(f, p)| [f, p.map_or(f64::NAN, |p| p.v[axis])])
                    .collect()
            };
            let u = line(Vector::<2>::new(0.5, 0.0), Vector::<2>::new(0.5, 1.0), 0);
            let v = line(Vector::<2>::new(0.0, 0.5), Vector::<2>::new(1.0, 0.5), 1);
            if let Some((gu, gv)) = &self.ghia {
                metrics.insert("u_centreline_rms".into(), centreline_rms(&u, gu));
                metrics.insert("v_centreline_rms".into(), centreline_rms(&v, gv));
            }
            let rows = |c: Vec<[f64; 2]>| c.into_iter().map(|r| r.to_vec()).collect();
            curves.push(Curve {
                file: "centreline_u.csv",
                header: &["y", "u"],
                rows: rows(u),
            });
            curves.push(Curve {
                file: "centreline_v.csv",
                header: &["x", "v"],
                rows: rows(v),
            });
        }
        curves.push(Curve {
            file: "kinetic_energy.csv",
            header: &["t", "E"],
            rows: std::mem::take(&mut self.energy),
        });
        Outcome { metrics, curves }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ghia_tables_load_and_the_rms_skips_the_walls() {
        for re in [100.0, 1000.0] {
            let (u, v) = ghia(re).unwrap();
            assert_eq!((u.len(), v.len()), (17, 17));
            // Wall rows: the lid (u = 1 at y = 1), the bottom and the side walls at rest.
            assert_eq!(u[0], (1.0, 1.0));
            assert_eq!(u[16], (0.0, 0.0));
            assert_eq!((v[0].1, v[16].1), (0.0, 0.0));
            // The table as the curve: 0; shifted by 0.01: 0.01 whatever the wall rows say.
            let mut curve: Vec<[f64; 2]> = u.iter().rev().map(|&(y, u)| [y, u]).collect();
            assert!(centreline_rms(&curve, &u).abs() < 1e-12);
            for r in &mut curve {
                r[1] += 0.01;
            }
            curve[0][1] = 5.0;
            assert!((centreline_rms(&curve, &u) - 0.01).abs() < 1e-12);
        }
        assert!(ghia(400.0).is_none());
        // Re = 100: the u minimum on the vertical centreline is -0.21 near y = 0.45.
        let (u, _) = ghia(100.0).unwrap();
        let min = u.iter().map(|r| r.1).fold(f64::INFINITY, f64::min);
        assert!((min + 0.2109).abs() < 1e-3, "{min}");
    }

    #[test]
    fn steady_state_detection_and_end_times() {
        let ramp: Vec<Vec<f64>> = (0..=40)
            .map(|k| vec![k as f64 * 0.1, 1e-3 * k as f64])
            .collect();
        assert!(!is_steady(&ramp), "1e-2 per unit time is not steady");
        let flat: Vec<Vec<f64>> = (0..=40)
            .map(|k| vec![k as f64 * 0.1, 0.02 + 1e-6 * k as f64])
            .collect();
        assert!(is_steady(&flat));
        assert!(!is_steady(&flat[..15]), "too early");
        // Acoustic noise of 2e-4 on a steady energy: steady; on a 1e-3 ramp: not.
        let noisy = |rate: f64| -> Vec<Vec<f64>> {
            (0..=40)
                .map(|k| {
                    let t = k as f64 * 0.1;
                    let noise = if k % 2 == 0 { 2e-4 } else { -2e-4 };
                    vec![t, 0.03 + rate * t + noise]
                })
                .collect()
        };
        assert!(is_steady(&noisy(0.0)));
        assert!(!is_steady(&noisy(1e-3)));
        assert_eq!(default_t_end(100.0), 10.0);
        assert!((default_t_end(1000.0) - 30.0).abs() < 1e-12);
        assert_eq!(default_t_end(10.0), 10.0);
    }

    #[test]
    fn scene_has_a_moving_lid_and_no_slip_walls() {
        let p = Params::new("lid-cavity", PARAMS, &[]).unwrap();
        let s = LidCavity.setup(&p, 10).unwrap();
        s.scene.validate().unwrap();
        assert_eq!(s.scene.fluid.len(), 100);
        assert_eq!(s.scene.physics.wall_slip, WallSlip::NoSlip);
        assert_eq!(s.scene.physics.viscosity, Some(0.01));
        let w = &s.scene.walls;
        for i in 0..w.len() {
            let expect = if w.x[i][1] > 1.0 { U } else { 0.0 };
            assert_eq!(w.v[i][0], expect);
        }
        assert!(w.x.iter().any(|x| x[1] > 1.0) && w.x.iter().any(|x| x[1] < 0.0));
    }
}
