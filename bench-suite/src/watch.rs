//! What a run watches while it goes on and warns about once, with the figure and the remedy:
//! - the flow outrunning its reference speed: the sound speed of a weakly compressible
//!   method is set from `u_ref` (c0 = 10 u_ref by default, Mach 0.1), so where the water
//!   moves faster than `u_ref` the Mach number passes 0.1 and the density errors, which grow
//!   as Mach^2, pass the 1 % the sound speed was chosen for;
//! - the fluid leaving through the open sides of the domain (`sph_core::Physics::outflow`):
//!   once more than [`MASS_LEFT_SHARE`] of its mass has gone, the flow the scene set up may
//!   be gone with it.
//!
//! The runner checks after every step, prints a warning once on stderr, keeps the state in
//! its checkpoint (a resumed run warns as an uninterrupted one) and lists the warnings in the
//! summary.

use rayon::prelude::*;
use sph_core::io::Checkpoint;
use sph_core::{Scene, Solver};

/// The share of the initial fluid mass whose leaving is warned about.
pub const MASS_LEFT_SHARE: f64 = 0.1;

/// The checkpoint values of a [`Watch`].
const KEYS: [&str; 4] = [
    "runner.fast_t",
    "runner.fast_speed",
    "runner.mass_left_t",
    "runner.mass_left_share",
];

/// The watch of one run.
#[derive(Clone, Debug)]
pub struct Watch {
    u_ref: f64,
    c0: f64,
    mass0: f64,
    /// When the largest speed first passed `u_ref`, and that speed.
    fast: Option<(f64, f64)>,
    /// When the mass that left first passed [`MASS_LEFT_SHARE`], and the share then.
    mass_left: Option<(f64, f64)>,
}

impl Watch {
    /// The watch of a run of `scene` (its reference speed as the frame takes it: at least
    /// the largest initial speed).
    pub fn new<const D: usize>(scene: &Scene<D>) -> Self {
        Self {
            u_ref: scene.u_ref.max(scene.max_initial_speed()),
            c0: scene.c0,
            mass0: scene.fluid.m.iter().sum(),
            fast: None,
            mass_left: None,
        }
    }

    /// Checks the solver's state after a step; returns the warnings raised now.
    pub fn check<const D: usize>(&mut self, solver: &dyn Solver<D>) -> Vec<String> {
        let mut raised = Vec::new();
        let t = solver.time();
        if self.fast.is_none() && self.u_ref > 0.0 {
            let v = &solver.fields().fluid.v;
            let vmax = v
                .par_iter()
                .with_min_len(4096)
                .map(|v| v.norm_squared())
                .reduce(|| 0.0, f64::max)
                .sqrt();
            if vmax > self.u_ref {
                self.fast = Some((t, vmax));
                raised.push(self.fast_message(t, vmax));
            }
        }
        if self.mass_left.is_none() && self.mass0 > 0.0 {
            let share = solver.outflow().mass / self.mass0;
            if share > MASS_LEFT_SHARE {
                self.mass_left = Some((t, share));
                raised.push(self.mass_message(t, share));
            }
        }
        raised
    }

    fn fast_message(&self, t: f64, v: f64) -> String {
        // A round figure half as large again as the speed seen.
        let suggest = {
            let want = 1.5 * v;
            let e = want.log10().floor() as i32 - 1;
            let q = (want / 10f64.powi(e)).ceil();
            format!("{:.*}", (-e).max(0) as usize, q * 10f64.powi(e))
        };
        format!(
            "at t = {t:.4e} s the largest speed, {v:.3} m/s, passed the reference speed \
             u_ref = {:.3} m/s: the Mach number against c0 = {:.3} m/s is {:.3} (the sound \
             speed is chosen for 0.1 at u_ref), and a weakly compressible method's density \
             errors grow as its square; give the scene `u_ref = {suggest}` (or a larger `c0`)",
            self.u_ref,
            self.c0,
            v / self.c0
        )
    }

    fn mass_message(&self, t: f64, share: f64) -> String {
        format!(
            "by t = {t:.4e} s, {:.1} % of the fluid's mass had left through the open sides of \
             the domain (more than {:.0} %): the flow the scene describes may have left with \
             it; close the side with a wall or enlarge the domain",
            100.0 * share,
            100.0 * MASS_LEFT_SHARE
        )
    }

    /// The warnings raised so far, in the order they are checked.
    pub fn messages(&self) -> Vec<String> {
        let mut m = Vec::new();
        if let Some((t, v)) = self.fast {
            m.push(self.fast_message(t, v));
        }
        if let Some((t, s)) = self.mass_left {
            m.push(self.mass_message(t, s));
        }
        m
    }

    /// Its state for a checkpoint (NaN for a warning not raised).
    pub fn checkpoint_values(&self) -> Vec<(String, f64)> {
        let (ft, fv) = self.fast.unwrap_or((f64::NAN, f64::NAN));
        let (mt, ms) = self.mass_left.unwrap_or((f64::NAN, f64::NAN));
        KEYS.iter()
            .zip([ft, fv, mt, ms])
            .map(|(k, v)| (k.to_string(), v))
            .collect()
    }

    /// Takes its state back from a checkpoint (nothing raised where it has none).
    pub fn restore<const D: usize>(&mut self, cp: &Checkpoint<D>) {
        let pair = |a: &str, b: &str| match (cp.value(a), cp.value(b)) {
            (Some(x), Some(y)) if !x.is_nan() => Some((x, y)),
            _ => None,
        };
        self.fast = pair(KEYS[0], KEYS[1]);
        self.mass_left = pair(KEYS[2], KEYS[3]);
    }

    /// The times of the warnings, for the summary's parameters.
    pub fn params(&self) -> Vec<(&'static str, f64)> {
        let mut p = Vec::new();
        if let Some((t, v)) = self.fast {
            p.push(("speed_passed_u_ref_t", t));
            p.push(("speed_passed_u_ref_mps", v));
        }
        if let Some((t, _)) = self.mass_left {
            p.push(("mass_left_warning_t", t));
        }
        p
    }

    /// The initial fluid mass.
    pub fn initial_mass(&self) -> f64 {
        self.mass0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_remedy_rounds_half_again_the_speed_up_to_two_figures() {
        let w = Watch {
            u_ref: 1.25,
            c0: 12.5,
            mass0: 1.0,
            fast: None,
            mass_left: None,
        };
        let m = w.fast_message(0.1, 2.13);
        assert!(m.contains("u_ref = 3.2") && m.contains("0.170"), "{m}");
        let m = w.fast_message(0.1, 41.0);
        assert!(m.contains("u_ref = 62"), "{m}");
    }
}
