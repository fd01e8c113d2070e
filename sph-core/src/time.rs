//! Time-step limits (acoustic CFL, viscous diffusion, body force; Monaghan 1992, Morris et al.
//! 1997) and the integrators every method can use: predict-evaluate-correct with one rate
//! evaluation per step (the midpoint rule whose predictor reuses the previous step's rates,
//! as PySPH's PECIntegrator), the two-evaluation midpoint predictor-corrector (Monaghan 1989)
//! and Heun's RK2.
//!
//! A kick-drift-kick leapfrog is not offered: with the density as a kicked variable it
//! integrates the acoustic (rho, v) pair by forward-Euler half steps and is unstable at
//! CFL 0.25 (measured on Taylor-Green, N = 50: blow-up at t = 0.4).

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Coefficients of the time-step limits; `dt = min(cfl h/(c+u), visc h^2/nu, force sqrt(h/a))`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepLimits {
    /// Acoustic CFL number.
    pub cfl: f64,
    /// Viscous coefficient.
    pub viscous: f64,
    /// Body-force coefficient.
    pub force: f64,
}

impl Default for StepLimits {
    fn default() -> Self {
        Self {
            cfl: 0.25,
            viscous: 0.125,
            force: 0.25,
        }
    }
}

/// Which limit set the step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum StepLimit {
    /// Acoustic / advective CFL.
    Cfl,
    /// Viscous diffusion.
    Viscous,
    /// Body force / acceleration.
    Force,
}

impl StepLimits {
    /// The step for smoothing length `h`, signal speed `c_max + u_max`, viscosity `nu`
    /// and largest acceleration `a_max`, with the limit that set it.
    pub fn dt(&self, h: f64, signal: f64, nu: f64, a_max: f64) -> (f64, StepLimit) {
        let mut dt = if signal > 0.0 {
            self.cfl * h / signal
        } else {
            f64::INFINITY
        };
        let mut which = StepLimit::Cfl;
        if nu > 0.0 {
            let d = self.viscous * h * h / nu;
            if d < dt {
                dt = d;
                which = StepLimit::Viscous;
            }
        }
        if a_max > 0.0 {
            let d = self.force * (h / a_max).sqrt();
            if d < dt {
                dt = d;
                which = StepLimit::Force;
            }
        }
        (dt, which)
    }
}

/// A system whose state advances as `dy/dt = f(y)`, split into a velocity-like part
/// (kicked) and a position-like part (drifted). Methods implement it on their state.
pub trait Integrable {
    /// Error of a rate evaluation.
    type Error;
    /// Evaluates the rates at the current state and time `t`.
    fn eval_rates(&mut self, t: f64) -> Result<(), Self::Error>;
    /// Saves the current state as `y0`.
    fn store(&mut self);
    /// Velocity-like variables: `v <- base + dt * f`, base = `v0` when `from_stored`, else `v`.
    fn kick(&mut self, dt: f64, from_stored: bool);
    /// Position-like variables: `x <- base + dt * u`, with the current velocity `u`.
    fn drift(&mut self, dt: f64, from_stored: bool);
    /// `y <- a * y0 + (1 - a) * y` for every variable (for Heun's average).
    fn blend_with_stored(&mut self, a: f64);
}

/// The time integrators.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Integrator {
    /// Predict-evaluate-correct: `y* = y_n + dt/2 f_prev`, evaluate `f(y*)` at the midpoint,
    /// `y_{n+1} = y_n + dt f(y*)`. One rate evaluation per step; the rates on exit are the
    /// midpoint ones, reused by the next predictor.
    #[default]
    Pec,
    /// Midpoint predictor-corrector: second order, two evaluations.
    PredictorCorrector,
    /// Heun's method (RK2): second order, two evaluations.
    Rk2,
}

impl Integrator {
    /// Half-width of the stability interval on the negative real axis (for `y' = lambda y`,
    /// stable while `|lambda dt|` stays below it): PEC 1, the two-stage methods 2.
    pub fn real_stability_limit(self) -> f64 {
        match self {
            Integrator::Pec => 1.0,
            Integrator::PredictorCorrector | Integrator::Rk2 => 2.0,
        }
    }

    /// Command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Integrator::Pec => "pec",
            Integrator::PredictorCorrector => "predictor-corrector",
            Integrator::Rk2 => "rk2",
        }
    }

    /// Advances `sys` from `t` by `dt`. On entry the rates must have been evaluated (on the
    /// first step: at the current state); on exit they are those of the new state (PEC: of the
    /// last midpoint).
    pub fn step<S: Integrable>(self, sys: &mut S, t: f64, dt: f64) -> Result<(), S::Error> {
        match self {
            Integrator::Pec => {
                sys.store();
                sys.kick(0.5 * dt, false);
                sys.drift(0.5 * dt, false);
                sys.eval_rates(t + 0.5 * dt)?;
                sys.drift(dt, true);
                sys.kick(dt, true);
            }
            Integrator::PredictorCorrector => {
                sys.store();
                sys.kick(0.5 * dt, false);
                sys.drift(0.5 * dt, false);
                sys.eval_rates(t + 0.5 * dt)?;
                // Positions advance with the midpoint velocity, then the velocity.
                sys.drift(dt, true);
                sys.kick(dt, true);
                sys.eval_rates(t + dt)?;
            }
            Integrator::Rk2 => {
                sys.store();
                sys.drift(dt, false);
                sys.kick(dt, false);
                sys.eval_rates(t + dt)?;
                sys.drift(dt, false);
                sys.kick(dt, false);
                sys.blend_with_stored(0.5);
                sys.eval_rates(t + dt)?;
            }
        }
        Ok(())
    }
}

impl fmt::Display for Integrator {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Integrator {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "pec" => Ok(Integrator::Pec),
            "predictor-corrector" | "pc" => Ok(Integrator::PredictorCorrector),
            "rk2" | "heun" => Ok(Integrator::Rk2),
            _ => Err(format!(
                "unknown integrator '{s}' (known: pec, predictor-corrector, rk2)"
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Harmonic oscillator x'' = -x as an Integrable.
    struct Osc {
        x: f64,
        v: f64,
        a: f64,
        x0: f64,
        v0: f64,
    }
    impl Integrable for Osc {
        type Error = ();
        fn eval_rates(&mut self, _t: f64) -> Result<(), ()> {
            self.a = -self.x;
            Ok(())
        }
        fn store(&mut self) {
            self.x0 = self.x;
            self.v0 = self.v;
        }
        fn kick(&mut self, dt: f64, s: bool) {
            self.v = if s { self.v0 } else { self.v } + dt * self.a;
        }
        fn drift(&mut self, dt: f64, s: bool) {
            self.x = if s { self.x0 } else { self.x } + dt * self.v;
        }
        fn blend_with_stored(&mut self, a: f64) {
            self.x = a * self.x0 + (1.0 - a) * self.x;
            self.v = a * self.v0 + (1.0 - a) * self.v;
        }
    }

    fn error(i: Integrator, n: usize) -> f64 {
        let mut o = Osc {
            x: 1.0,
            v: 0.0,
            a: 0.0,
            x0: 0.0,
            v0: 0.0,
        };
        o.eval_rates(0.0).unwrap();
        let dt = 1.0 / n as f64;
        for k in 0..n {
            i.step(&mut o, k as f64 * dt, dt).unwrap();
        }
        (o.x - 1f64.cos()).abs() + (o.v + 1f64.sin()).abs()
    }

    #[test]
    fn integrators_are_second_order() {
        for i in [
            Integrator::Pec,
            Integrator::PredictorCorrector,
            Integrator::Rk2,
        ] {
            let (e1, e2) = (error(i, 50), error(i, 100));
            let order = (e1 / e2).log2();
            assert!(order > 1.8 && order < 2.3, "{i}: order {order}");
        }
    }

    #[test]
    fn step_limits_pick_the_smallest() {
        let l = StepLimits::default();
        let (dt, w) = l.dt(0.01, 10.0, 0.0, 0.0);
        assert!((dt - 0.25e-3).abs() < 1e-15 && w == StepLimit::Cfl);
        let (_, w) = l.dt(0.01, 10.0, 1.0, 0.0);
        assert_eq!(w, StepLimit::Viscous);
        let (_, w) = l.dt(0.01, 1e-3, 0.0, 9.81);
        assert_eq!(w, StepLimit::Force);
    }
}
