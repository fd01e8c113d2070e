//! couette: flow between a plate at rest and one moving at `v0`, from rest, against the exact
//! transient series (Morris, Fox & Zhu 1997, eq. 22).

use super::channel::{self, series, L, NU};
use super::{Case, CaseInfo, Setup};
use crate::params::{ParamSpec, Params};
use anyhow::Result;
use std::f64::consts::PI;

/// Upper plate speed (m/s).
pub const V0: f64 = 2.5e-5;

const PARAMS: &[ParamSpec] = &[];

static INFO: CaseInfo = CaseInfo {
    name: "couette",
    summary: "plate-driven channel flow from rest, exact transient series",
    resolution: "particles across the channel width L",
    default_resolution: 20,
    params: PARAMS,
    metrics: &["velocity_linf", "transient_l2"],
};

/// The couette case.
pub struct Couette;

/// The exact velocity `u(y, t)`.
pub fn exact(y: f64, t: f64) -> f64 {
    let decay = PI * PI * NU * t / (L * L);
    let term = |k: usize| {
        let n = (k + 1) as f64;
        let sign = if k.is_multiple_of(2) { -1.0 } else { 1.0 };
        2.0 * V0 * sign / (n * PI) * (n * PI * y / L).sin() * (-n * n * decay).exp()
    };
    let bound = |k: usize| {
        let n = (k + 1) as f64;
        2.0 * V0 / (n * PI) * (-n * n * decay).exp()
    };
    V0 * y / L + series(term, bound, V0)
}

impl Case<2> for Couette {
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
        let spec = channel::ChannelSpec::plates(INFO.name, 0.0, V0, V0, |x, t| exact(x[1], t));
        channel::setup(&spec, resolution)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_starts_at_rest_solves_the_diffusion_equation_and_becomes_linear() {
        // At t = 0 the sine series of -v0 y / L converges slowly (alternating, 1/n).
        for y in [0.2 * L, 0.5 * L, 0.8 * L] {
            assert!(exact(y, 0.0).abs() < 2e-3 * V0, "{}", exact(y, 0.0));
            assert!((exact(y, 10.0) - V0 * y / L).abs() < 1e-12 * V0);
        }
        assert!((exact(L, 0.05) - V0).abs() < 1e-12 * V0);
        let (dt, dy) = (1e-5, 1e-3 * L);
        for (y, t) in [(0.3 * L, 0.02), (0.5 * L, 0.1), (0.9 * L, 0.3)] {
            let ut = (exact(y, t + dt) - exact(y, t - dt)) / (2.0 * dt);
            let uyy = (exact(y + dy, t) - 2.0 * exact(y, t) + exact(y - dy, t)) / (dy * dy);
            assert!((ut - NU * uyy).abs() < 1e-4 * V0, "{ut} {uyy}");
        }
    }

    #[test]
    fn scene_moves_the_upper_plate() {
        let p = Params::new("couette", PARAMS, &[]).unwrap();
        let s = Couette.setup(&p, 10).unwrap();
        s.scene.validate().unwrap();
        assert!(s.scene.physics.body_force.is_none());
        let w = &s.scene.walls;
        assert!((0..w.len()).all(|i| w.v[i][0] == if w.x[i][1] > L { V0 } else { 0.0 }));
    }
}
