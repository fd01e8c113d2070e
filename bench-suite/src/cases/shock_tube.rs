//! shock-tube: the 1D water-hammer impact of two streams meeting at x = 0 with speeds +-U
//! (linear EOS `p = c0^2 (rho - rho0)`). Exact: two shocks leave the centre, with the fluid at
//! rest between them at `d rho / rho0 = (M^2 + M sqrt(M^2 + 4)) / 2`.
//!
//! The tube reported is `[-1, 1]`; the fluid fills the periodic `[-2, 2]` so that the
//! expansion waves from the periodic seam (where the streams part) stay outside the tube
//! until `t_end`.

use super::{json_values, metric_map, Case, CaseInfo, Curve, Observer, Outcome, Setup};
use crate::metrics::{weighted_mean, ErrorNorms};
use crate::params::{ParamSpec, Params};
use anyhow::Result;
use sph_core::eos::EosKind;
use sph_core::geometry::lattice_box;
use sph_core::scene::fluid_from_positions;
use sph_core::{ParticleSet, Physics, Scene, Solver, Vector};

/// Density.
pub const RHO0: f64 = 1000.0;
/// Sound speed (scale-free).
pub const C0: f64 = 1.0;
/// Half-length of the tube reported.
pub const TUBE: f64 = 1.0;
/// Half-length of the periodic domain.
pub const PAD: f64 = 2.0;
/// End time, over `1 / c0`.
pub const T_END: f64 = 0.5;

const PARAMS: &[ParamSpec] = &[ParamSpec {
    name: "mach",
    default: "0.05",
    help: "stream speed U over c0",
}];

static INFO: CaseInfo = CaseInfo {
    name: "shock-tube",
    summary: "1D water-hammer: two shocks, plateau pressure against the exact solution",
    resolution: "particles across the tube [-1, 1]",
    default_resolution: 200,
    params: PARAMS,
    metrics: &["plateau_error", "density_l1", "overshoot"],
};

/// The shock-tube case.
pub struct ShockTube;

/// The exact two-shock solution at Mach number `mach`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Exact {
    /// Stream speed U.
    pub u: f64,
    /// Density jump over rho0.
    pub jump: f64,
}

impl Exact {
    /// The solution for `U = mach c0`.
    pub fn new(mach: f64) -> Self {
        Self {
            u: mach * C0,
            jump: (mach * mach + mach * (mach * mach + 4.0).sqrt()) / 2.0,
        }
    }
    /// Plateau pressure `c0^2 d rho`.
    pub fn plateau(&self) -> f64 {
        C0 * C0 * self.jump * RHO0
    }
    /// Shock speed `rho0 U / d rho`.
    pub fn shock_speed(&self) -> f64 {
        self.u / self.jump
    }
    /// `(rho, u, p)` at `x`, time `t` (inside the tube).
    pub fn state(&self, x: f64, t: f64) -> (f64, f64, f64) {
        if x.abs() < self.shock_speed() * t {
            (RHO0 * (1.0 + self.jump), 0.0, self.plateau())
        } else {
            (RHO0, -self.u * x.signum(), 0.0)
        }
    }
}

/// The metrics of a fluid set at time `t`: `plateau_error`, `density_l1` (of the density
/// change), `overshoot`.
pub fn errors(fluid: &ParticleSet<1>, t: f64, exact: &Exact) -> [(&'static str, f64); 3] {
    let ps = exact.plateau();
    let inside = |i: &usize| fluid.x[*i][0].abs() <= TUBE;
    let vol = |i: usize| fluid.m[i] / fluid.rho[i];
    let middle = (0..fluid.len()).filter(|&i| fluid.x[i][0].abs() < TUBE / 3.0);
    let p_mid = weighted_mean(middle.map(|i| (vol(i), fluid.p[i])));
    let mut rho = ErrorNorms::new();
    let mut p_max = f64::NEG_INFINITY;
    for i in (0..fluid.len()).filter(inside) {
        let (re, _, _) = exact.state(fluid.x[i][0], t);
        rho.add(vol(i), fluid.rho[i] - re, re - RHO0);
        p_max = p_max.max(fluid.p[i]);
    }
    [
        ("plateau_error", (p_mid - ps).abs() / ps),
        ("density_l1", rho.l1()),
        ("overshoot", p_max / ps - 1.0),
    ]
}

impl Case<1> for ShockTube {
    fn info(&self) -> &'static CaseInfo {
        &INFO
    }

    /// The water hammer is an acoustic problem: an incompressible method has no sound speed
    /// (isph ran it to plateau_error 1.31, i.e. no shock at all).
    fn unsupported(&self, variant: &str) -> Option<&'static str> {
        (variant == "isph").then_some("incompressible (no acoustic waves to capture)")
    }

    fn setup(&self, params: &Params, resolution: usize) -> Result<Setup<1>> {
        let mach = params.f64_in("mach", 1e-4, 0.1)?;
        anyhow::ensure!(
            resolution >= 8,
            "shock-tube needs a resolution of at least 8, got {resolution}"
        );
        let exact = Exact::new(mach);
        let dx = 2.0 * TUBE / resolution as f64;
        let (lo, hi) = (Vector::<1>::new(-PAD), Vector::<1>::new(PAD));
        let fluid = fluid_from_positions(
            &lattice_box(lo, hi, dx),
            dx,
            RHO0,
            |x| Vector::<1>::new(-exact.u * x[0].signum()),
            |_| 0.0,
        );
        let scene = Scene {
            name: INFO.name.into(),
            domain_min: lo,
            domain_max: hi,
            dx,
            rho0: RHO0,
            c0: C0,
            background_pressure: 0.0,
            u_ref: exact.u,
            physics: Physics {
                periodic: [true],
                // The exact solution is that of the linear EOS.
                eos: EosKind::Linear,
                ..Default::default()
            },
            fluid,
            walls: ParticleSet::new(),
            t_end: T_END / C0,
        };
        let derived = json_values([
            ("c0", C0),
            ("dx", dx),
            ("rho0", RHO0),
            ("p_star", exact.plateau()),
            ("shock_speed", exact.shock_speed()),
        ]);
        Ok(Setup {
            scene,
            derived,
            observer: Box::new(ProfileObserver { exact }),
        })
    }
}

/// Writes `profile.csv` and computes the metrics at the end.
struct ProfileObserver {
    exact: Exact,
}

impl Observer<1> for ProfileObserver {
    fn record(&mut self, _solver: &dyn Solver<1>) {}

    fn finish(&mut self, solver: Option<&dyn Solver<1>>) -> Outcome {
        let Some(s) = solver else {
            return Outcome::default();
        };
        let (f, t) = (s.fields().fluid, s.time());
        let mut rows: Vec<Vec<f64>> = (0..f.len())
            .filter(|&i| f.x[i][0].abs() <= TUBE)
            .map(|i| {
                let x = f.x[i][0];
                vec![x, f.rho[i], f.v[i][0], f.p[i], self.exact.state(x, t).2]
            })
            .collect();
        rows.sort_by(|a, b| a[0].total_cmp(&b[0]));
        Outcome {
            metrics: metric_map(errors(f, t, &self.exact)),
            curves: vec![Curve {
                file: "profile.csv",
                header: &["x", "rho", "u", "p", "exact_p"],
                rows,
            }],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jump_conditions_hold_and_the_exact_state_has_zero_error() {
        for mach in [0.01, 0.05, 0.1] {
            let e = Exact::new(mach);
            let (rho1, s) = (RHO0 * (1.0 + e.jump), e.shock_speed());
            // Mass: rho0 (U + s) = rho1 s; momentum: rho0 U (U + s) = p*.
            assert!((RHO0 * (e.u + s) - rho1 * s).abs() < 1e-9 * RHO0);
            assert!((RHO0 * e.u * (e.u + s) - e.plateau()).abs() < 1e-9 * e.plateau());
        }
        let e = Exact::new(0.05);
        let t = 0.5;
        let dx = 0.01;
        let pts = lattice_box(Vector::<1>::new(-PAD), Vector::<1>::new(PAD), dx);
        let mut set = ParticleSet::new();
        for x in pts {
            let (rho, u, p) = e.state(x[0], t);
            set.push(x, Vector::<1>::new(u), rho, p, rho * dx);
        }
        for (k, v) in errors(&set, t, &e) {
            assert!(v.abs() < 1e-12, "{k} = {v}");
        }
        for i in 0..set.len() {
            set.p[i] *= 1.02;
        }
        let m = errors(&set, t, &e);
        assert!((m[0].1 - 0.02).abs() < 1e-12 && (m[2].1 - 0.02).abs() < 1e-12);
    }

    #[test]
    fn scene_is_periodic_1d_with_colliding_streams() {
        let p = Params::new("shock-tube", PARAMS, &[]).unwrap();
        let s = ShockTube.setup(&p, 40).unwrap();
        s.scene.validate().unwrap();
        assert_eq!(s.scene.fluid.len(), 80);
        assert!(s
            .scene
            .fluid
            .x
            .iter()
            .zip(&s.scene.fluid.v)
            .all(|(x, v)| x[0] * v[0] < 0.0));
    }
}
