//! duct: body-force flow from rest in a square duct of side W, periodic along x, no-slip
//! walls on its four sides, against the exact double series (the 3D counterpart of
//! poiseuille; the channel's scene and observer, [`super::channel`]).
//!
//! With `y, z` in `[-a, a]`, `a = W / 2`, the solution of `u_t = nu (u_yy + u_zz) + F` from rest
//! with `u = 0` on the walls is, in the eigenfunctions `cos(m pi y / 2a) cos(n pi z / 2a)` (m, n
//! odd; CASES.md),
//! `u = sum 16 F (-1)^((m+n)/2 - 1) / (m n pi^2 nu l_mn) (1 - exp(-nu l_mn t)) cos(..) cos(..)`,
//! `l_mn = (pi / 2a)^2 (m^2 + n^2)`: the coefficients of the constant F in that basis over
//! the eigenvalues.

use super::channel::{self, NU};
use super::{Case, CaseInfo, Setup};
use crate::params::{ParamSpec, Params};
use anyhow::Result;
use sph_core::Vector;
use std::f64::consts::PI;

/// Side of the duct W (m).
pub const W: f64 = 1e-3;
/// Half side a.
pub const A: f64 = 0.5 * W;
/// Body-force acceleration along x (m/s^2).
pub const F: f64 = 2e-4;
/// Largest odd m and n of the series (CASES.md).
pub const MAX_MODE: usize = 99;
/// The steady centre-line speed over `F a^2 / nu` (the known value of the square duct).
pub const CENTRE_SPEED_FACTOR: f64 = 0.294_685;

const PARAMS: &[ParamSpec] = &[];

static INFO: CaseInfo = CaseInfo {
    name: "duct",
    summary: "body-force flow from rest in a square duct (3D), exact double series",
    resolution: "particles across the duct side W",
    default_resolution: 20,
    params: PARAMS,
    metrics: &["velocity_linf", "transient_l2"],
};

/// The duct case.
pub struct Duct;

/// The exact `u(y, z, t)`, `y, z` in `[-a, a]` (the module doc).
pub fn exact_yz(y: f64, z: f64, t: f64) -> f64 {
    let k = PI / (2.0 * A);
    let mut sum = 0.0;
    for m in (1..=MAX_MODE).step_by(2) {
        let cy = (m as f64 * k * y).cos();
        for n in (1..=MAX_MODE).step_by(2) {
            let l = k * k * ((m * m + n * n) as f64);
            let sign = if ((m + n) / 2 - 1) % 2 == 0 {
                1.0
            } else {
                -1.0
            };
            let growth = -(-NU * l * t).exp_m1();
            sum += sign * 16.0 * F / ((m * n) as f64 * PI * PI * NU * l)
                * growth
                * cy
                * (n as f64 * k * z).cos();
        }
    }
    sum
}

/// The exact velocity at a particle position (its y and z).
fn exact(x: &Vector<3>, t: f64) -> f64 {
    exact_yz(x[1], x[2], t)
}

/// The steady speed on the duct's axis.
pub fn u_max() -> f64 {
    exact_yz(0.0, 0.0, f64::INFINITY)
}

impl Case<3> for Duct {
    fn info(&self) -> &'static CaseInfo {
        &INFO
    }

    fn setup(&self, _params: &Params, resolution: usize) -> Result<Setup<3>> {
        let spec = channel::ChannelSpec {
            name: INFO.name,
            lo: -A,
            width: W,
            // CASES.md: the periodic length is W / 2 (at least the channel's minimum).
            length_per_resolution: 0.5,
            body_force: F,
            plate_speed: 0.0,
            u_max: u_max(),
            exact,
        };
        channel::setup(&spec, resolution)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_series_starts_at_rest_meets_the_walls_and_solves_the_equation() {
        // The known steady centre speed of the square duct, 0.2947 F a^2 / nu.
        let centre = u_max() / (F * A * A / NU);
        assert!((centre - CENTRE_SPEED_FACTOR).abs() < 1e-4, "{centre}");
        for (y, z) in [(0.0, 0.0), (0.3 * A, -0.6 * A), (0.9 * A, 0.9 * A)] {
            assert!(exact_yz(y, z, 0.0).abs() < 1e-15);
        }
        // u = 0 on the walls (cos of odd multiples of pi / 2).
        for s in [-0.7, 0.0, 0.4] {
            assert!(exact_yz(A, s * A, 0.5).abs() < 1e-12 * u_max());
            assert!(exact_yz(s * A, -A, 0.5).abs() < 1e-12 * u_max());
        }
        // u_t = nu (u_yy + u_zz) + F by central differences at an inner point and time.
        let (y, z, t, h, dt) = (0.3 * A, -0.2 * A, 0.05, 1e-3 * A, 1e-4);
        let lap = (exact_yz(y + h, z, t)
            + exact_yz(y - h, z, t)
            + exact_yz(y, z + h, t)
            + exact_yz(y, z - h, t)
            - 4.0 * exact_yz(y, z, t))
            / (h * h);
        let ut = (exact_yz(y, z, t + dt) - exact_yz(y, z, t - dt)) / (2.0 * dt);
        let residual = (ut - NU * lap - F).abs() / F;
        // The truncation at m, n <= 99 leaves the sharpest modes out of the Laplacian.
        assert!(residual < 1e-3, "residual {residual}");
    }

    #[test]
    fn the_scene_is_a_walled_square_periodic_along_x() {
        let p = Params::new("duct", PARAMS, &[]).unwrap();
        let s = Duct.setup(&p, 8).unwrap();
        let sc = &s.scene;
        sc.validate().unwrap();
        assert_eq!(sc.physics.periodic, [true, false, false]);
        assert_eq!(sc.physics.body_force, Some(Vector::<3>::new(F, 0.0, 0.0)));
        // 16 spacings along x (the minimum), 8 x 8 across.
        assert_eq!(sc.fluid.len(), 16 * 8 * 8);
        for x in &sc.fluid.x {
            assert!(x[1].abs() < A && x[2].abs() < A);
        }
        assert!(sc.walls.x.iter().all(|w| w[1].abs() > A || w[2].abs() > A));
        assert!((sc.c0 - 10.0 * u_max()).abs() < 1e-15);
    }
}
