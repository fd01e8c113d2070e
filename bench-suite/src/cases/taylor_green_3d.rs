//! taylor-green-3d: the Taylor-Green vortex at Re = 1600 in the periodic box [-pi, pi]^3
//! (Brachet et al. 1983; the High-Order CFD Workshop case C3.5), against the spectral DNS on
//! 512^3: the kinetic energy `K(t)` and its dissipation rate.
//!
//! `u = U sin x cos y cos z`, `v = -U cos x sin y cos z`, `w = 0`,
//! `p = pb + (rho0 U^2 / 16)(cos 2x + cos 2y)(cos 2z + 2)`, with `L = 1`, `nu = U L / re`.
//! The vortex stretches, breaks down to turbulence and dissipates fastest at t = 8.97.

use super::{json_values, metric_map, Case, CaseInfo, Curve, Observer, Outcome, Setup};
use crate::metrics::{interpolate, rms};
use crate::params::{ParamSpec, Params};
use crate::reference::{Table, TGV3D_SPECTRAL};
use anyhow::Result;
use sph_core::geometry::lattice_box;
use sph_core::scene::fluid_from_positions;
use sph_core::{ParticleSet, Physics, Scene, Solver, Vector};
use std::collections::BTreeMap;
use std::f64::consts::PI;

/// Density.
pub const RHO0: f64 = 1.0;
/// Velocity amplitude.
pub const U: f64 = 1.0;
/// Sound speed, 10 U (CASES.md common rules).
pub const C0: f64 = 10.0 * U;
/// End time (the dissipation peak is at 8.97).
pub const T_END: f64 = 10.0;
/// The kinetic energy at the start, `U^2 / 8`.
pub const K0: f64 = 0.125;
/// The time of the reference's dissipation peak.
pub const PEAK_TIME: f64 = 8.97;
/// The dissipation peak is measured only when a run reaches this time.
pub const PEAK_METRICS_FROM: f64 = 12.0;
/// Energy samples over the run: every 0.05 at the default end, every 0.1 to t = 20
/// (CASES.md: at least every 0.1).
pub const SAMPLES: usize = 200;

const PARAMS: &[ParamSpec] = &[
    ParamSpec {
        name: "re",
        default: "1600",
        help: "Reynolds number U L / nu (the reference is at 1600)",
    },
    ParamSpec {
        name: "pb",
        default: "0",
        help: "background pressure added to the initial pressure",
    },
];

static INFO: CaseInfo = CaseInfo {
    name: "taylor-green-3d",
    summary: "3D Taylor-Green vortex at Re = 1600, kinetic energy against a spectral DNS",
    resolution: "particles per side of the box",
    default_resolution: 32,
    params: PARAMS,
    metrics: &[
        "energy_rms",
        "dissipation_peak_error",
        "dissipation_peak_time_error",
    ],
};

/// The taylor-green-3d case.
pub struct TaylorGreen3d;

/// The initial velocity at `x`.
pub fn velocity(x: &Vector<3>) -> Vector<3> {
    let (sx, cx) = x[0].sin_cos();
    let (sy, cy) = x[1].sin_cos();
    let cz = x[2].cos();
    Vector::<3>::new(U * sx * cy * cz, -U * cx * sy * cz, 0.0)
}

/// The initial pressure at `x`, less the background pressure.
pub fn pressure(x: &Vector<3>) -> f64 {
    RHO0 * U * U / 16.0 * ((2.0 * x[0]).cos() + (2.0 * x[1]).cos()) * ((2.0 * x[2]).cos() + 2.0)
}

/// The reference `(t, K, eps)` of the spectral DNS.
pub fn reference() -> Vec<[f64; 3]> {
    let t = Table::parse(TGV3D_SPECTRAL).expect("data/tgv3d_re1600_spectral_512.csv parses");
    t.rows.iter().map(|r| [r[0], r[1], r[2]]).collect()
}

/// The box mean of `|u|^2 / 2`, with the particle volumes `V = m / rho`:
/// `sum V |u|^2 / 2 / sum V`.
pub fn kinetic_energy(fluid: &ParticleSet<3>) -> f64 {
    let (e, v) = (0..fluid.len()).fold((0.0, 0.0), |(e, v), i| {
        let vol = fluid.m[i] / fluid.rho[i];
        (e + 0.5 * vol * fluid.v[i].norm_squared(), v + vol)
    });
    e / v
}

/// `-dK/dt` of a sampled `K(t)`: central differences, one-sided at the ends.
pub fn dissipation(t: &[f64], k: &[f64]) -> Vec<f64> {
    let n = t.len();
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            if a == b {
                0.0
            } else {
                -(k[b] - k[a]) / (t[b] - t[a])
            }
        })
        .collect()
}

/// The metrics of a sampled `K(t)` against the reference (CASES.md): `energy_rms` always,
/// the dissipation peak's errors when the samples reach [`PEAK_METRICS_FROM`].
pub fn energy_metrics(t: &[f64], k: &[f64]) -> BTreeMap<String, f64> {
    let r = reference();
    let (rt, rk): (Vec<f64>, Vec<f64>) = r.iter().map(|x| (x[0], x[1])).unzip();
    let diffs = t
        .iter()
        .zip(k)
        .filter_map(|(&ti, &ki)| interpolate(&rt, &rk, ti).map(|kr| (ki - kr) / K0));
    let mut m = metric_map([("energy_rms", rms(diffs))]);
    if t.last().is_some_and(|&end| end >= PEAK_METRICS_FROM) {
        let eps = dissipation(t, k);
        let (peak_t, peak) =
            t.iter()
                .zip(&eps)
                .fold((0.0, f64::NEG_INFINITY), |best, (&ti, &e)| {
                    if e > best.1 {
                        (ti, e)
                    } else {
                        best
                    }
                });
        let ref_peak = r.iter().map(|x| x[2]).fold(f64::NEG_INFINITY, f64::max);
        m.insert(
            "dissipation_peak_error".into(),
            (peak - ref_peak).abs() / ref_peak,
        );
        m.insert(
            "dissipation_peak_time_error".into(),
            (peak_t - PEAK_TIME).abs() / PEAK_TIME,
        );
    }
    m
}

impl Case<3> for TaylorGreen3d {
    fn info(&self) -> &'static CaseInfo {
        &INFO
    }

    fn setup(&self, params: &Params, resolution: usize) -> Result<Setup<3>> {
        let re = params.f64_in("re", 1e-6, 1e12)?;
        let pb = params.f64_in("pb", 0.0, 1e12)?;
        // Below 10 the period is shorter than 2.5 search radii of the wider kernels: wcsph,
        // isph and sph-ale refuse it naming the radius (fvpm runs N = 8).
        anyhow::ensure!(
            resolution >= 4,
            "taylor-green-3d needs a resolution of at least 4, got {resolution}"
        );
        let dx = 2.0 * PI / resolution as f64;
        let (lo, hi) = (
            Vector::<3>::from_element(-PI),
            Vector::<3>::from_element(PI),
        );
        let fluid = fluid_from_positions(&lattice_box(lo, hi, dx), dx, RHO0, velocity, |x| {
            pb + pressure(x)
        });
        let nu = U / re;
        let scene = Scene {
            name: INFO.name.into(),
            domain_min: lo,
            domain_max: hi,
            dx,
            rho0: RHO0,
            c0: C0,
            background_pressure: pb,
            u_ref: U,
            physics: Physics {
                viscosity: Some(nu),
                periodic: [true; 3],
                ..Default::default()
            },
            fluid,
            walls: ParticleSet::new(),
            t_end: T_END,
        };
        let derived = json_values([
            ("c0", C0),
            ("nu", nu),
            ("dx", dx),
            ("rho0", RHO0),
            ("u_max", U),
        ]);
        Ok(Setup {
            scene,
            derived,
            observer: Box::new(EnergyObserver { rows: Vec::new() }),
        })
    }
}

/// Records `K(t)`; at the end writes `energy.csv` (t, K, eps, K_ref, eps_ref) and the metrics.
struct EnergyObserver {
    rows: Vec<Vec<f64>>,
}

impl Observer<3> for EnergyObserver {
    super::table_state!(rows);

    fn record(&mut self, solver: &dyn Solver<3>) {
        self.rows
            .push(vec![solver.time(), kinetic_energy(solver.fields().fluid)]);
    }

    fn samples(&self) -> usize {
        SAMPLES
    }

    fn finish(&mut self, solver: Option<&dyn Solver<3>>) -> Outcome {
        let t: Vec<f64> = self.rows.iter().map(|r| r[0]).collect();
        let k: Vec<f64> = self.rows.iter().map(|r| r[1]).collect();
        let metrics = if solver.is_some() {
            energy_metrics(&t, &k)
        } else {
            BTreeMap::new()
        };
        let r = reference();
        let rt: Vec<f64> = r.iter().map(|x| x[0]).collect();
        let column = |c: usize| -> Vec<f64> { r.iter().map(|x| x[c]).collect() };
        let (rk, re) = (column(1), column(2));
        let eps = dissipation(&t, &k);
        let rows = (0..t.len())
            .map(|i| {
                let at = |col: &[f64]| interpolate(&rt, col, t[i]).unwrap_or(f64::NAN);
                vec![t[i], k[i], eps[i], at(&rk), at(&re)]
            })
            .collect();
        Outcome {
            metrics,
            curves: vec![Curve {
                file: "energy.csv",
                header: &["t", "K", "eps", "K_ref", "eps_ref"],
                rows,
            }],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_initial_field_is_the_vortex_with_the_reference_energy() {
        let p = Params::new("taylor-green-3d", PARAMS, &[]).unwrap();
        let s = TaylorGreen3d.setup(&p, 16).unwrap();
        let sc = &s.scene;
        sc.validate().unwrap();
        assert_eq!(sc.fluid.len(), 16 * 16 * 16);
        assert_eq!(sc.physics.viscosity, Some(1.0 / 1600.0));
        // The lattice mean of |u|^2 / 2 is the box mean, U^2 / 8, to round-off.
        let k = kinetic_energy(&sc.fluid);
        assert!((k - K0).abs() < 1e-12, "{k}");
        // Divergence free: the lattice sum of the discrete div over a cell is 0 by symmetry;
        // check the analytic field instead at a point.
        let x = Vector::<3>::new(0.3, -1.1, 2.0);
        let h = 1e-6;
        let div: f64 = (0..3)
            .map(|a| {
                let mut e = Vector::<3>::zeros();
                e[a] = h;
                (velocity(&(x + e))[a] - velocity(&(x - e))[a]) / (2.0 * h)
            })
            .sum();
        assert!(div.abs() < 1e-8, "{div}");
        let r = reference();
        assert_eq!(r.len(), 2000);
        assert_eq!(r[0], [0.0, 0.125, 0.00046874284]);
    }

    #[test]
    fn the_metrics_vanish_on_the_reference_and_see_an_offset_and_a_late_peak() {
        let r = reference();
        let t: Vec<f64> = r.iter().step_by(5).map(|x| x[0]).collect();
        let k: Vec<f64> = r.iter().step_by(5).map(|x| x[1]).collect();
        let m = energy_metrics(&t, &k);
        assert!(m["energy_rms"] < 1e-12);
        // Central differences of the sampled reference K give its dissipation peak.
        assert!(m["dissipation_peak_error"] < 0.01, "{m:?}");
        assert!(m["dissipation_peak_time_error"] < 0.01, "{m:?}");
        // An offset of 1 % of K0 everywhere.
        let shifted: Vec<f64> = k.iter().map(|v| v + 0.01 * K0).collect();
        assert!((energy_metrics(&t, &shifted)["energy_rms"] - 0.01).abs() < 1e-12);
        // The same curve one time unit late: the peak 1 / 8.97 late.
        let late: Vec<f64> = t.iter().map(|v| v + 1.0).collect();
        let m = energy_metrics(&late, &k);
        assert!((m["dissipation_peak_time_error"] - 1.0 / PEAK_TIME).abs() < 0.01);
        // Before t = 12 there is no peak figure.
        let k10 = t.partition_point(|&v| v <= 10.0);
        assert!(!energy_metrics(&t[..k10], &k[..k10]).contains_key("dissipation_peak_error"));
    }
}
