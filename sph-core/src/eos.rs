//! Equations of state for weakly compressible flow: Tait (Batchelor 1967; Monaghan 1994)
//! and linear, each with a background pressure.

use crate::scene::Scene;
use serde::{Deserialize, Serialize};

/// Which equation of state a scene declares (`sph_core::scene::Physics::eos`); the solver
/// builds it with [`EquationOfState::for_scene`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum EosKind {
    /// Tait with gamma = 7 (water).
    #[default]
    Tait,
    /// Linear, `p = c0^2 (rho - rho0) + p_b`.
    Linear,
}

/// An equation of state p(rho) with its inverse and sound speed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum EquationOfState {
    /// `p = B ((rho/rho0)^gamma - 1) + p_b` with `B = rho0 c0^2 / gamma`.
    Tait {
        /// Reference density.
        rho0: f64,
        /// Reference sound speed.
        c0: f64,
        /// Exponent (7 for water).
        gamma: f64,
        /// Background pressure.
        p_b: f64,
    },
    /// `p = c0^2 (rho - rho0) + p_b`.
    Linear {
        /// Reference density.
        rho0: f64,
        /// Sound speed.
        c0: f64,
        /// Background pressure.
        p_b: f64,
    },
}

impl EquationOfState {
    /// Tait with gamma = 7.
    pub fn tait(rho0: f64, c0: f64, p_b: f64) -> Self {
        Self::Tait {
            rho0,
            c0,
            gamma: 7.0,
            p_b,
        }
    }
    /// Linear EOS.
    pub fn linear(rho0: f64, c0: f64, p_b: f64) -> Self {
        Self::Linear { rho0, c0, p_b }
    }
    /// The equation of state a scene declares, with its reference density, sound speed and
    /// background pressure.
    pub fn for_scene<const D: usize>(scene: &Scene<D>) -> Self {
        let (rho0, c0, p_b) = (scene.rho0, scene.c0, scene.background_pressure);
        match scene.physics.eos {
            EosKind::Tait => Self::tait(rho0, c0, p_b),
            EosKind::Linear => Self::linear(rho0, c0, p_b),
        }
    }
    /// Reference density.
    pub fn rho0(&self) -> f64 {
        match *self {
            Self::Tait { rho0, .. } | Self::Linear { rho0, .. } => rho0,
        }
    }
    /// Reference sound speed.
    pub fn c0(&self) -> f64 {
        match *self {
            Self::Tait { c0, .. } | Self::Linear { c0, .. } => c0,
        }
    }
    /// Background pressure.
    pub fn background(&self) -> f64 {
        match *self {
            Self::Tait { p_b, .. } | Self::Linear { p_b, .. } => p_b,
        }
    }
    /// Pressure at density `rho`.
    #[inline(always)]
    pub fn pressure(&self, rho: f64) -> f64 {
        match *self {
            Self::Tait {
                rho0,
                c0,
                gamma,
                p_b,
            } => {
                let b = rho0 * c0 * c0 / gamma;
                let r = rho / rho0;
                let rg = if gamma == 7.0 {
                    let r2 = r * r;
                    let r3 = r2 * r;
                    r3 * r3 * r
                } else {
                    r.powf(gamma)
                };
                b * (rg - 1.0) + p_b
            }
            Self::Linear { rho0, c0, p_b } => c0 * c0 * (rho - rho0) + p_b,
        }
    }
    /// Density at pressure `p` (inverse of [`pressure`](Self::pressure)).
    #[inline(always)]
    pub fn density(&self, p: f64) -> f64 {
        match *self {
            Self::Tait {
                rho0,
                c0,
                gamma,
                p_b,
            } => {
                let b = rho0 * c0 * c0 / gamma;
                rho0 * (1.0 + (p - p_b) / b).max(1e-12).powf(1.0 / gamma)
            }
            Self::Linear { rho0, c0, p_b } => rho0 + (p - p_b) / (c0 * c0),
        }
    }
    /// The Riemann-invariant integral `I(rho) = int_{rho0}^{rho} c(r) / r dr`: across a
    /// rarefaction `u + I(rho)` (left wave) or `u - I(rho)` (right wave) is constant. Tait:
    /// `2 (c(rho) - c0) / (gamma - 1)`; linear: `c0 ln(rho / rho0)`.
    #[inline]
    pub fn riemann_invariant(&self, rho: f64) -> f64 {
        match *self {
            Self::Tait { c0, gamma, .. } => 2.0 * (self.sound_speed(rho) - c0) / (gamma - 1.0),
            Self::Linear { rho0, c0, .. } => c0 * (rho / rho0).max(1e-12).ln(),
        }
    }
    /// Sound speed `sqrt(dp/drho)` at density `rho`.
    #[inline(always)]
    pub fn sound_speed(&self, rho: f64) -> f64 {
        match *self {
            Self::Tait {
                rho0, c0, gamma, ..
            } => {
                let r = (rho / rho0).max(1e-12);
                if gamma == 7.0 {
                    c0 * r * r * r
                } else {
                    c0 * r.powf(0.5 * (gamma - 1.0))
                }
            }
            Self::Linear { c0, .. } => c0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_and_sound_speed() {
        for eos in [
            EquationOfState::tait(1000.0, 30.0, 0.0),
            EquationOfState::linear(1000.0, 30.0, 5.0),
            EquationOfState::Tait {
                rho0: 1.0,
                c0: 10.0,
                gamma: 1.4,
                p_b: 2.0,
            },
        ] {
            for rho in [0.98, 1.0, 1.03].map(|f| f * eos.rho0()) {
                let p = eos.pressure(rho);
                assert!((eos.density(p) - rho).abs() < 1e-9 * rho);
                let e = 1e-6 * rho;
                let c2 = (eos.pressure(rho + e) - eos.pressure(rho - e)) / (2.0 * e);
                let c = eos.sound_speed(rho);
                assert!((c2.sqrt() - c).abs() < 1e-5 * c);
            }
            assert!((eos.pressure(eos.rho0()) - eos.background()).abs() < 1e-9);
        }
    }

    #[test]
    fn the_scene_declares_its_eos() {
        let mut scene = crate::samples::taylor_green(4, 100.0);
        scene.background_pressure = 5.0;
        let (rho0, c0) = (scene.rho0, scene.c0);
        assert_eq!(scene.physics.eos, EosKind::Tait);
        assert_eq!(
            EquationOfState::for_scene(&scene),
            EquationOfState::tait(rho0, c0, 5.0)
        );
        scene.physics.eos = EosKind::Linear;
        assert_eq!(
            EquationOfState::for_scene(&scene),
            EquationOfState::linear(rho0, c0, 5.0)
        );
    }
}
