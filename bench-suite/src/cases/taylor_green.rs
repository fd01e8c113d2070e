//! taylor-green: the decaying Taylor-Green vortex on the periodic unit square (Taylor & Green
//! 1937; as in PySPH's `taylor_green` example, Adami et al. 2013).
//!
//! `u = -U e^{bt} cos(2 pi x) sin(2 pi y)`, `v = U e^{bt} sin(2 pi x) cos(2 pi y)`,
//! `p = -(U^2 e^{2bt} / 4)(cos 4 pi x + cos 4 pi y)`, `b = -8 pi^2 / re`.
//!
//! Background pressure (`--set pb`): the scene's pressure is `pb + p`. The default is 0:
//! with the symmetric pressure gradient a background pressure only adds its zeroth-order
//! error on a disordered particle set, and wcsph's shifting already keeps the particles
//! ordered (wcsph defaults, N = 50, t = 2: velocity_l1 0.0086 with pb = 0, 0.010 with 0.1,
//! 0.026 with 0.5, 0.048 with 1, 0.25 with 5). PySPH's `rho0 c0^2` is meant for the
//! transport-velocity formulation.

use super::{
    jitter, json_values, metric_map, perturb, Case, CaseInfo, Curve, Observer, Outcome, Setup,
    PERTURB_PARAM,
};
use crate::metrics::{weighted_mean, ErrorNorms};
use crate::params::{ParamSpec, Params};
use anyhow::Result;
use sph_core::diagnostics::integrals;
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
/// End time.
pub const T_END: f64 = 2.0;

const PARAMS: &[ParamSpec] = &[
    ParamSpec {
        name: "re",
        default: "100",
        help: "Reynolds number U L / nu",
    },
    PERTURB_PARAM,
    ParamSpec {
        name: "pb",
        default: "0",
        help: "background pressure (wcsph is most accurate with 0 here)",
    },
];

static INFO: CaseInfo = CaseInfo {
    name: "taylor-green",
    summary: "decaying vortex on the periodic unit square, exact solution",
    resolution: "particles per side",
    default_resolution: 50,
    params: PARAMS,
    metrics: &["velocity_l1", "velocity_l2", "decay_error", "pressure_l1"],
};

/// The taylor-green case.
pub struct TaylorGreen;

/// The exact solution at Reynolds number `re`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Exact {
    /// Reynolds number (nu = U L / re with L = 1).
    pub re: f64,
}

impl Exact {
    /// Decay rate `b = -8 pi^2 / re`.
    pub fn rate(&self) -> f64 {
        -8.0 * PI * PI / self.re
    }
    /// Velocity amplitude `U e^{bt}` (the largest speed).
    pub fn amplitude(&self, t: f64) -> f64 {
        U * (self.rate() * t).exp()
    }
    /// Velocity at `x`, time `t`.
    pub fn velocity(&self, x: &Vector<2>, t: f64) -> Vector<2> {
        let a = self.amplitude(t);
        let (sx, cx) = (2.0 * PI * x[0]).sin_cos();
        let (sy, cy) = (2.0 * PI * x[1]).sin_cos();
        Vector::<2>::new(-a * cx * sy, a * sx * cy)
    }
    /// Pressure at `x`, time `t` (mean zero, density [`RHO0`]).
    pub fn pressure(&self, x: &Vector<2>, t: f64) -> f64 {
        let a = self.amplitude(t);
        -RHO0 * a * a / 4.0 * ((4.0 * PI * x[0]).cos() + (4.0 * PI * x[1]).cos())
    }
}

/// The metrics of CASES.md at time `t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Errors {
    /// PySPH's L1: `sum | |u_i| - |u_e| | / sum |u_e|`, plain sums.
    pub velocity_l1: f64,
    /// Volume-weighted relative L2 of the velocity vector.
    pub velocity_l2: f64,
    /// `|max|u| - U e^{bt}| / (U e^{bt})`.
    pub decay_error: f64,
    /// Mean absolute pressure error, means removed, over `max|p_e|`.
    pub pressure_l1: f64,
}

impl Errors {
    /// The metrics by name.
    pub fn to_map(&self) -> BTreeMap<String, f64> {
        metric_map([
            ("velocity_l1", self.velocity_l1),
            ("velocity_l2", self.velocity_l2),
            ("decay_error", self.decay_error),
            ("pressure_l1", self.pressure_l1),
        ])
    }
}

/// The metrics of a fluid set at time `t` against the exact solution.
pub fn errors(fluid: &ParticleSet<2>, t: f64, exact: &Exact) -> Errors {
    let n = fluid.len();
    let vol = |i: usize| fluid.m[i] / fluid.rho[i];
    let mut l1 = ErrorNorms::new();
    let mut l2 = ErrorNorms::new();
    let mut max_speed = 0.0f64;
    let pe: Vec<f64> = fluid.x.iter().map(|x| exact.pressure(x, t)).collect();
    for i in 0..n {
        let ue = exact.velocity(&fluid.x[i], t);
        let u = fluid.v[i];
        l1.add(1.0, u.norm() - ue.norm(), ue.norm());
        l2.add(vol(i), (u - ue).norm(), ue.norm());
        max_speed = max_speed.max(u.norm());
    }
    let p_mean = weighted_mean((0..n).map(|i| (vol(i), fluid.p[i])));
    let pe_mean = weighted_mean((0..n).map(|i| (vol(i), pe[i])));
    let mut pl1 = ErrorNorms::new();
    for (i, &pe_i) in pe.iter().enumerate() {
        let pe_i = pe_i - pe_mean;
        pl1.add(vol(i), (fluid.p[i] - p_mean) - pe_i, pe_i);
    }
    let amp = exact.amplitude(t);
    Errors {
        velocity_l1: l1.l1(),
        velocity_l2: l2.l2(),
        decay_error: (max_speed - amp).abs() / amp,
        pressure_l1: pl1.mean_over_max(),
    }
}

/// Lattice of `n x n` cell-centred points on the unit square, jittered by `perturb dx`
/// ([`jitter`]) and wrapped into it.
pub fn positions(n: usize, perturb: f64) -> Vec<Vector<2>> {
    let dx = 1.0 / n as f64;
    let (lo, hi) = (Vector::<2>::zeros(), Vector::<2>::new(1.0, 1.0));
    let mut pts = lattice_box(lo, hi, dx);
    jitter(&mut pts, perturb, dx, Some((lo, hi)));
    pts
}

impl Case<2> for TaylorGreen {
    /// WCSPH needs particle shifting here (plain WCSPH loses the vortex, L1 ~ 0.9 at t = 2),
    /// with a wide kernel and strong shifting: at N = 50, hdx = 1.7 and shift_coeff = 8 give
    /// velocity_l1 0.009 where the 1.3 / 4 defaults give 0.45.
    fn default_options(&self, variant: &str) -> &'static [(&'static str, &'static str)] {
        match variant {
            "wcsph" => &[("shifting", "on"), ("hdx", "1.7"), ("shift_coeff", "8")],
            _ => &[],
        }
    }

    fn info(&self) -> &'static CaseInfo {
        &INFO
    }

    fn setup(&self, params: &Params, resolution: usize) -> Result<Setup<2>> {
        let re = params.f64_in("re", 1e-6, 1e12)?;
        let perturb = perturb(params)?;
        let pb = params.f64_in("pb", 0.0, 1e12)?;
        anyhow::ensure!(
            resolution >= 4,
            "taylor-green needs a resolution of at least 4, got {resolution}"
        );
        let exact = Exact { re };
        let dx = 1.0 / resolution as f64;
        let pts = positions(resolution, perturb);
        let fluid = fluid_from_positions(
            &pts,
            dx,
            RHO0,
            |x| exact.velocity(x, 0.0),
            |x| pb + exact.pressure(x, 0.0),
        );
        let scene = Scene {
            name: INFO.name.into(),
            domain_min: Vector::<2>::zeros(),
            domain_max: Vector::<2>::new(1.0, 1.0),
            dx,
            rho0: RHO0,
            c0: C0,
            background_pressure: pb,
            u_ref: U,
            physics: Physics {
                viscosity: Some(U / re),
                periodic: [true, true],
                ..Default::default()
            },
            fluid,
            walls: ParticleSet::new(),
            t_end: T_END,
        };
        let derived = json_values([
            ("c0", C0),
            ("nu", U / re),
            ("dx", dx),
            ("rho0", RHO0),
            ("u_max", U),
        ]);
        Ok(Setup {
            scene,
            derived,
            observer: Box::new(DecayObserver {
                exact,
                rows: Vec::new(),
            }),
        })
    }
}

/// Records `decay.csv` and computes the metrics at the end.
struct DecayObserver {
    exact: Exact,
    rows: Vec<Vec<f64>>,
}

impl Observer<2> for DecayObserver {
    super::table_state!(rows);

    fn record(&mut self, solver: &dyn Solver<2>) {
        let t = solver.time();
        let i = integrals(solver.fields().fluid, t, RHO0, None);
        self.rows
            .push(vec![t, i.max_speed, self.exact.amplitude(t), i.kinetic]);
    }

    fn finish(&mut self, solver: Option<&dyn Solver<2>>) -> Outcome {
        let metrics = solver
            .map(|s| errors(s.fields().fluid, s.time(), &self.exact).to_map())
            .unwrap_or_default();
        let curves = vec![Curve {
            file: "decay.csv",
            header: &["t", "max_speed", "exact", "kinetic_energy"],
            rows: std::mem::take(&mut self.rows),
        }];
        Outcome { metrics, curves }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    /// Navier-Stokes residuals of the exact field by central differences.
    #[test]
    fn exact_field_solves_navier_stokes() {
        let ex = Exact { re: 100.0 };
        let nu = 1.0 / ex.re;
        let e = 1e-4;
        let mut rng = SplitMix64::new(3);
        for _ in 0..20 {
            let x = Vector::<2>::new(rng.next_f64(), rng.next_f64());
            let t = 2.0 * rng.next_f64();
            let ex_x = Vector::<2>::new(e, 0.0);
            let ex_y = Vector::<2>::new(0.0, e);
            let u = ex.velocity(&x, t);
            let du_dt = (ex.velocity(&x, t + e) - ex.velocity(&x, t - e)) / (2.0 * e);
            let du_dx = (ex.velocity(&(x + ex_x), t) - ex.velocity(&(x - ex_x), t)) / (2.0 * e);
            let du_dy = (ex.velocity(&(x + ex_y), t) - ex.velocity(&(x - ex_y), t)) / (2.0 * e);
            let lap = (ex.velocity(&(x + ex_x), t)
                + ex.velocity(&(x - ex_x), t)
                + ex.velocity(&(x + ex_y), t)
                + ex.velocity(&(x - ex_y), t)
                - 4.0 * u)
                / (e * e);
            let grad_p = Vector::<2>::new(
                (ex.pressure(&(x + ex_x), t) - ex.pressure(&(x - ex_x), t)) / (2.0 * e),
                (ex.pressure(&(x + ex_y), t) - ex.pressure(&(x - ex_y), t)) / (2.0 * e),
            );
            let momentum = du_dt + du_dx * u[0] + du_dy * u[1] + grad_p / RHO0 - nu * lap;
            let divergence = du_dx[0] + du_dy[1];
            // Terms are of order 2 pi U^2 = 6; the differences are accurate to about 1e-6.
            assert!(
                momentum.norm() < 1e-5,
                "momentum residual {momentum:?} at {x:?}, t = {t}"
            );
            assert!(divergence.abs() < 1e-6, "divergence {divergence}");
        }
        // The amplitude CASES.md quotes.
        assert!((ex.amplitude(2.0) - 0.206).abs() < 5e-4);
    }

    fn exact_set(n: usize, t: f64, ex: &Exact) -> ParticleSet<2> {
        let pts = positions(n, 0.2);
        fluid_from_positions(
            &pts,
            1.0 / n as f64,
            RHO0,
            |x| ex.velocity(x, t),
            |x| 7.0 + ex.pressure(x, t),
        )
    }

    #[test]
    fn metrics_vanish_on_the_exact_field_and_measure_a_scaling() {
        let ex = Exact { re: 100.0 };
        let t = 0.7;
        let mut set = exact_set(40, t, &ex);
        let e = errors(&set, t, &ex);
        // max |u| on the particles falls short of the amplitude by the lattice's sampling of
        // the field: that gap is what decay_error reads on the exact field.
        let sampled = set
            .x
            .iter()
            .map(|x| ex.velocity(x, t).norm())
            .fold(0.0, f64::max);
        let gap = 1.0 - sampled / ex.amplitude(t);
        assert!(
            (e.decay_error - gap).abs() < 1e-12 && gap < 0.01,
            "{e:?}, gap {gap}"
        );
        for (k, v) in e.to_map().into_iter().filter(|(k, _)| k != "decay_error") {
            assert!(v.abs() < 1e-12, "{k} = {v}");
        }
        // Velocity 5 % too large, pressure 10 % too large: every relative error is that fraction.
        for i in 0..set.len() {
            set.v[i] *= 1.05;
            set.p[i] = 7.0 + 1.1 * ex.pressure(&set.x[i], t);
        }
        let e = errors(&set, t, &ex);
        assert!((e.velocity_l1 - 0.05).abs() < 1e-12, "{e:?}");
        assert!((e.velocity_l2 - 0.05).abs() < 1e-12, "{e:?}");
        // max |u| on a jittered lattice is slightly below the amplitude.
        assert!((e.decay_error - 0.05).abs() < 0.01, "{e:?}");
        // mean |0.1 p_e| / max |p_e| with p_e = -(a^2/4)(cos 4 pi x + cos 4 pi y):
        // the mean of |cos A + cos B| over the square is 8 / pi^2, the maximum 2.
        let expected = 0.1 * (8.0 / (PI * PI)) / 2.0;
        assert!(
            (e.pressure_l1 - expected).abs() < 2e-3,
            "{e:?} vs {expected}"
        );
    }

    #[test]
    fn scene_is_valid_and_jitter_is_deterministic() {
        let p = Params::new("taylor-green", PARAMS, &[("perturb".into(), "0.1".into())]).unwrap();
        let s = TaylorGreen.setup(&p, 20).unwrap();
        s.scene.validate().unwrap();
        assert_eq!(s.scene.fluid.len(), 400);
        assert_eq!(s.scene.physics.periodic, [true, true]);
        assert!(
            s.scene.physics.gravity.is_none()
                && !s.scene.physics.walls
                && !s.scene.physics.free_surface
        );
        assert_eq!(s.scene.physics.viscosity, Some(0.01));
        assert!(s.scene.c0 >= 10.0 * s.scene.max_initial_speed());
        assert_eq!(positions(20, 0.1), positions(20, 0.1));
        let moved = positions(20, 0.1)
            .iter()
            .zip(positions(20, 0.0))
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        assert!(moved > 0.0 && moved <= 0.1 / 20.0 * 0.5 * 2f64.sqrt() + 1e-12);
    }
}
