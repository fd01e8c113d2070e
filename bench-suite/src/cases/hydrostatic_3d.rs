//! hydrostatic-3d: water at rest in an open 1 x 1 tank (plan) must stay at rest with
//! `p = rho0 g (H - z)`; the 2D case's tank, observer and metrics in three dimensions
//! ([`super::hydrostatic::tank_at_rest`]).

use super::hydrostatic::{tank_at_rest, PARAMS};
use super::{Case, CaseInfo, Setup};
use crate::params::Params;
use anyhow::Result;

/// Nominal tank width on both horizontal axes (CASES.md: 1 x 1 in plan).
pub const TANK_WIDTH: f64 = 1.0;

static INFO: CaseInfo = CaseInfo {
    name: "hydrostatic-3d",
    summary: "water at rest in an open 1 x 1 x 1 tank (3D), hydrostatic pressure",
    resolution: "particles across the depth H",
    default_resolution: 20,
    params: PARAMS,
    metrics: &["pressure_linf", "max_velocity", "surface_drift"],
};

/// The hydrostatic-3d case.
pub struct Hydrostatic3d;

impl Case<3> for Hydrostatic3d {
    fn info(&self) -> &'static CaseInfo {
        &INFO
    }

    fn setup(&self, params: &Params, resolution: usize) -> Result<Setup<3>> {
        tank_at_rest(&INFO, params, resolution, TANK_WIDTH)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cases::hydrostatic::{exact_pressure, G, RHO0};

    #[test]
    fn the_3d_tank_is_valid_and_starts_hydrostatic() {
        let p = Params::new("hydrostatic-3d", PARAMS, &[]).unwrap();
        let s = Hydrostatic3d.setup(&p, 6).unwrap();
        let sc = &s.scene;
        sc.validate().unwrap();
        // dx = 0.15: 7 x 7 columns (1.05 m wide) of 6 particles.
        assert_eq!(sc.fluid.len(), 7 * 7 * 6);
        assert_eq!(
            sc.physics.gravity,
            Some(sph_core::Vector::<3>::new(0.0, 0.0, -G))
        );
        for i in 0..sc.fluid.len() {
            let z = sc.fluid.x[i][2];
            assert!((sc.fluid.p[i] - exact_pressure(0.9, z)).abs() < 1e-9);
            assert!((sc.fluid.m[i] - RHO0 * 0.15f64.powi(3)).abs() < 1e-9);
        }
        // No wall particle overlaps the fluid; the nearest sit one spacing away, and the
        // walls cover the four sides and the floor, not the top.
        let gap = sc
            .walls
            .x
            .iter()
            .flat_map(|w| sc.fluid.x.iter().map(move |f| (w - f).norm()))
            .fold(f64::INFINITY, f64::min);
        assert!((gap - sc.dx).abs() < 1e-9, "gap {gap}");
        for a in 0..2 {
            assert!(sc.walls.x.iter().any(|w| w[a] < 0.0));
            assert!(sc.walls.x.iter().any(|w| w[a] > 1.05));
        }
        assert!(sc.walls.x.iter().all(|w| w[2] < sc.domain_max[2]));
    }
}
