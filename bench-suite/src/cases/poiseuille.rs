//! poiseuille: body-force driven flow between no-slip plates, from rest, against the exact
//! transient series (Morris, Fox & Zhu 1997, eq. 21).

use super::channel::{self, series, L, NU};
use super::{Case, CaseInfo, Setup};
use crate::params::{ParamSpec, Params};
use anyhow::Result;
use std::f64::consts::PI;

/// Body-force acceleration (m/s^2).
pub const F: f64 = 2e-4;

const PARAMS: &[ParamSpec] = &[];

static INFO: CaseInfo = CaseInfo {
    name: "poiseuille",
    summary: "body-force channel flow from rest, exact transient series",
    resolution: "particles across the channel width L",
    default_resolution: 20,
    params: PARAMS,
    metrics: &["velocity_linf", "transient_l2"],
};

/// The poiseuille case.
pub struct Poiseuille;

/// Steady centreline speed `F L^2 / (8 nu)`.
pub const U_MAX: f64 = F * L * L / (8.0 * NU);

/// The exact velocity `u(y, t)`.
pub fn exact(y: f64, t: f64) -> f64 {
    let steady = F * y * (L - y) / (2.0 * NU);
    let c = 4.0 * F * L * L / (NU * PI.powi(3));
    let decay = PI * PI * NU * t / (L * L);
    let term = |n: usize| {
        let m = (2 * n + 1) as f64;
        c / m.powi(3) * (m * PI * y / L).sin() * (-m * m * decay).exp()
    };
    let bound = |n: usize| {
        let m = (2 * n + 1) as f64;
        c / m.powi(3) * (-m * m * decay).exp()
    };
    steady - series(term, bound, U_MAX)
}

impl Case<2> for Poiseuille {
    fn info(&self) -> &'static CaseInfo {
        &INFO
    }

    /// wcsph: [`channel::WCSPH_OPTIONS`].
    fn default_options(&self, variant: &str) -> &'static [(&'static str, &'static str)] {
        match variant {
            "wcsph" => channel::WCSPH_OPTIONS,
            _ => &[],
        }
    }

    fn setup(&self, _params: &Params, resolution: usize) -> Result<Setup<2>> {
        let spec = channel::ChannelSpec::plates(INFO.name, F, 0.0, U_MAX, |x, t| exact(x[1], t));
        channel::setup(&spec, resolution)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_starts_at_rest_solves_the_diffusion_equation_and_becomes_steady() {
        for y in [0.1 * L, 0.5 * L, 0.9 * L] {
            assert!(exact(y, 0.0).abs() < 1e-6 * U_MAX, "{}", exact(y, 0.0));
            assert!((exact(y, 10.0) - F * y * (L - y) / (2.0 * NU)).abs() < 1e-12 * U_MAX);
        }
        assert!((exact(0.5 * L, 10.0) - U_MAX).abs() < 1e-12);
        assert_eq!(exact(0.0, 0.05), 0.0);
        // u_t = nu u_yy + F at a few points of the transient.
        let (dt, dy) = (1e-5, 1e-3 * L);
        for (y, t) in [(0.3 * L, 0.02), (0.5 * L, 0.1), (0.8 * L, 0.3)] {
            let ut = (exact(y, t + dt) - exact(y, t - dt)) / (2.0 * dt);
            let uyy = (exact(y + dy, t) - 2.0 * exact(y, t) + exact(y - dy, t)) / (dy * dy);
            assert!((ut - NU * uyy - F).abs() < 1e-4 * F, "{ut} {uyy}");
        }
    }

    #[test]
    fn scene_has_the_body_force_and_a_periodic_axis() {
        let p = Params::new("poiseuille", PARAMS, &[]).unwrap();
        let s = Poiseuille.setup(&p, 10).unwrap();
        s.scene.validate().unwrap();
        assert_eq!(s.scene.physics.periodic, [true, false]);
        assert_eq!(s.scene.physics.body_force.unwrap()[0], F);
        assert!(s.scene.walls.v.iter().all(|v| v.norm() == 0.0));
        assert_eq!(s.scene.fluid.len(), 10 * 16);
    }
}
