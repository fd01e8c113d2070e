//! The integral quantities of a run over time: the runner records them at each observation
//! (the case's curve samples), writes them as `integrals.csv` and folds them into drift
//! figures for the summary. The stress tests' long runs read these figures.
//!
//! Drifts are measured between the first and the last record, relative to the run's scales:
//! - `energy_drift` = |E(t) - E(0)| / (M U^2 / 2), E = kinetic + potential energy (a viscous
//!   flow loses its kinetic energy physically: taylor-green's drift includes its decay);
//! - `momentum_drift` = |P(t) - P(0)| / (M U);
//! - `density_drift` = |mean rho(t) - mean rho(0)| / rho0;
//! - `max_speed` = the largest particle speed of any record, over U;
//!
//! with M the fluid mass and U the scene's reference speed.
//!
//! `mass` is the fluid's mass in the domain and `mass_out` the mass removed at the outflow
//! sides so far (`sph_core::solver::Outflow`): their sum is the initial mass to round-off.

use sph_core::diagnostics::integrals;
use sph_core::{ParticleSet, Vector};

/// The file the runner writes.
pub const FILE: &str = "integrals.csv";

/// Its columns.
pub const HEADER: [&str; COLUMNS] = [
    "t",
    "kinetic_energy",
    "potential_energy",
    "momentum_x",
    "momentum_y",
    "momentum_z",
    "angular_momentum_z",
    "mean_density",
    "max_density_deviation",
    "max_speed",
    "mass",
    "mass_out",
];

/// The number of columns.
const COLUMNS: usize = 12;

/// The drift figures of a history, with the names the summary's `params` give them.
pub const DRIFT_KEYS: [&str; 4] = [
    "history_energy_drift",
    "history_momentum_drift",
    "history_density_drift",
    "history_max_speed",
];

/// The records of one run.
#[derive(Clone, Debug)]
pub struct History<const D: usize> {
    rho0: f64,
    gravity: Option<Vector<D>>,
    rows: Vec<[f64; COLUMNS]>,
    mass: f64,
    u_ref: f64,
}

impl<const D: usize> History<D> {
    /// An empty history for a fluid of reference density `rho0` under `gravity`, with the
    /// scene's reference speed `u_ref` as the velocity scale.
    pub fn new(rho0: f64, gravity: Option<Vector<D>>, u_ref: f64) -> Self {
        Self {
            rho0,
            gravity,
            rows: Vec::new(),
            mass: 0.0,
            u_ref,
        }
    }

    /// Records the fluid at time `t`, after `mass_out` has left through the outflow sides.
    pub fn record(&mut self, fluid: &ParticleSet<D>, t: f64, mass_out: f64) {
        let i = integrals(fluid, t, self.rho0, self.gravity);
        let n = fluid.len().max(1) as f64;
        let mean_rho = fluid.rho.iter().sum::<f64>() / n;
        self.mass = fluid.m.iter().sum();
        self.rows.push([
            t,
            i.kinetic,
            i.potential,
            i.momentum[0],
            i.momentum[1],
            i.momentum[2],
            i.angular_momentum[2],
            mean_rho,
            i.max_density_deviation,
            i.max_speed,
            self.mass,
            mass_out,
        ]);
    }

    /// Takes back the rows of [`rows`](Self::rows) (a resumed run), with the fluid it goes on
    /// from.
    pub fn load(&mut self, rows: Vec<Vec<f64>>, fluid: &ParticleSet<D>) -> anyhow::Result<()> {
        self.rows = rows
            .into_iter()
            .map(|r| {
                <[f64; COLUMNS]>::try_from(r.as_slice()).map_err(|_| {
                    anyhow::anyhow!(
                        "a history row of {} numbers, not {COLUMNS} (a checkpoint of an older \
                         version: start the run again)",
                        r.len()
                    )
                })
            })
            .collect::<anyhow::Result<_>>()?;
        self.mass = fluid.m.iter().sum();
        Ok(())
    }

    /// The rows, for `integrals.csv`.
    pub fn rows(&self) -> Vec<Vec<f64>> {
        self.rows.iter().map(|r| r.to_vec()).collect()
    }

    /// The drift figures ([`DRIFT_KEYS`] order); `None` before two records.
    pub fn drifts(&self) -> Option<[f64; 4]> {
        let (first, last) = (self.rows.first()?, self.rows.last()?);
        if self.rows.len() < 2 {
            return None;
        }
        let energy = |r: &[f64; COLUMNS]| r[1] + r[2];
        let u = if self.u_ref > 0.0 { self.u_ref } else { 1.0 };
        let energy_scale = 0.5 * self.mass * u * u;
        let momentum = ((3..6).map(|k| (last[k] - first[k]).powi(2)).sum::<f64>()).sqrt();
        let max_speed = self.rows.iter().map(|r| r[9]).fold(0.0, f64::max);
        Some([
            (energy(last) - energy(first)).abs() / energy_scale,
            momentum / (self.mass * u),
            (last[7] - first[7]).abs() / self.rho0,
            max_speed / u,
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_core::ParticleSet;

    fn set(v: f64, rho: f64) -> ParticleSet<2> {
        let mut s = ParticleSet::<2>::new();
        for k in 0..2 {
            let x = Vector::<2>::new(k as f64, 0.0);
            s.push(x, Vector::<2>::new(v, 0.0), rho, 0.0, 2.0);
        }
        s
    }

    #[test]
    fn drifts_measure_energy_momentum_density_and_speed_against_the_scales() {
        let mut h = History::<2>::new(1.0, None, 2.0);
        h.record(&set(1.0, 1.0), 0.0, 0.0);
        assert!(h.drifts().is_none());
        h.record(&set(2.0, 1.1), 1.0, 0.5);
        let [e, p, rho, speed] = h.drifts().unwrap();
        // M = 4, U = 2: E 2 -> 8 over M U^2 / 2 = 8; P 4 -> 8 over M U = 8.
        assert!((e - 0.75).abs() < 1e-12, "{e}");
        assert!((p - 0.5).abs() < 1e-12, "{p}");
        assert!((rho - 0.1).abs() < 1e-12, "{rho}");
        assert!((speed - 1.0).abs() < 1e-12, "{speed}");
        assert_eq!(h.rows().len(), 2);
        assert_eq!(h.rows()[1].len(), HEADER.len());
        assert_eq!(h.rows()[1][10..], [4.0, 0.5]);
    }
}
