//! Integral diagnostics (energies, momenta, density deviation) and blow-up detection.

use crate::particles::{ParticleSet, Vector};
use crate::scene::Scene;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Integral quantities of a fluid set at one time.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Integrals {
    /// Time.
    pub t: f64,
    /// Kinetic energy `sum m |v|^2 / 2`.
    pub kinetic: f64,
    /// Potential energy `-sum m g . x` (zero without gravity).
    pub potential: f64,
    /// Linear momentum `sum m v`, padded to three components.
    pub momentum: [f64; 3],
    /// Angular momentum about the origin `sum m x cross v` (2D: the z component only).
    pub angular_momentum: [f64; 3],
    /// Largest `|rho - rho0| / rho0`.
    pub max_density_deviation: f64,
    /// Largest speed.
    pub max_speed: f64,
}

/// Computes the integrals of `set` at time `t`.
pub fn integrals<const D: usize>(
    set: &ParticleSet<D>,
    t: f64,
    rho0: f64,
    gravity: Option<Vector<D>>,
) -> Integrals {
    let mut out = Integrals {
        t,
        kinetic: 0.0,
        potential: 0.0,
        momentum: [0.0; 3],
        angular_momentum: [0.0; 3],
        max_density_deviation: 0.0,
        max_speed: 0.0,
    };
    for i in 0..set.len() {
        let (m, x, v) = (set.m[i], set.x[i], set.v[i]);
        let v2 = v.norm_squared();
        out.kinetic += 0.5 * m * v2;
        out.max_speed = out.max_speed.max(v2.sqrt());
        if let Some(g) = gravity {
            out.potential -= m * g.dot(&x);
        }
        for a in 0..D.min(3) {
            out.momentum[a] += m * v[a];
        }
        let x3 = pad3(&x);
        let v3 = pad3(&v);
        let l = [
            x3[1] * v3[2] - x3[2] * v3[1],
            x3[2] * v3[0] - x3[0] * v3[2],
            x3[0] * v3[1] - x3[1] * v3[0],
        ];
        for (acc, la) in out.angular_momentum.iter_mut().zip(l) {
            *acc += m * la;
        }
        out.max_density_deviation = out
            .max_density_deviation
            .max((set.rho[i] - rho0).abs() / rho0);
    }
    out
}

fn pad3<const D: usize>(v: &Vector<D>) -> [f64; 3] {
    let mut o = [0.0; 3];
    for a in 0..D.min(3) {
        o[a] = v[a];
    }
    o
}

/// Why a run was stopped.
#[derive(Debug, Error, Clone, PartialEq, Serialize, Deserialize)]
pub enum BlowUp {
    /// A field became NaN or infinite.
    #[error("non-finite {field} ({value}) at particle {particle} (id {id}) at t = {time:.6e}")]
    NonFinite {
        /// Field name.
        field: String,
        /// Particle index in the current order.
        particle: usize,
        /// Particle id (creation order).
        id: u32,
        /// The value.
        value: f64,
        /// Time.
        time: f64,
    },
    /// Density deviation beyond the bound.
    #[error("density deviation {deviation:.3} > {bound} at particle {particle} (id {id}, rho = {rho}) at t = {time:.6e}")]
    DensityDeviation {
        /// Particle index.
        particle: usize,
        /// Particle id.
        id: u32,
        /// Its density.
        rho: f64,
        /// |rho - rho0| / rho0.
        deviation: f64,
        /// Allowed bound.
        bound: f64,
        /// Time.
        time: f64,
    },
    /// A particle left the domain on a non-periodic axis.
    #[error("particle {particle} (id {id}) left the domain at {pos:?} at t = {time:.6e}")]
    LeftDomain {
        /// Particle index.
        particle: usize,
        /// Particle id.
        id: u32,
        /// Position.
        pos: Vec<f64>,
        /// Time.
        time: f64,
    },
    /// A particle moves far faster than the flow's reference speed.
    #[error("speed {speed:.3e} > {bound:.3e} (the reference speed times the allowed ratio) at particle {particle} (id {id}) at t = {time:.6e}")]
    Diverged {
        /// Particle index.
        particle: usize,
        /// Particle id.
        id: u32,
        /// Its speed.
        speed: f64,
        /// Allowed bound.
        bound: f64,
        /// Time.
        time: f64,
    },
    /// The time step collapsed.
    #[error("time step collapsed to {dt:.3e} (< {min_dt:.3e}) at t = {time:.6e}: {cause}")]
    StepCollapse {
        /// The step.
        dt: f64,
        /// Its floor.
        min_dt: f64,
        /// Time.
        time: f64,
        /// What set the step.
        cause: String,
    },
}

/// Bounds checked by [`check_state`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlowUpBounds<const D: usize> {
    /// Reference density.
    pub rho0: f64,
    /// Largest allowed `|rho - rho0| / rho0` (infinite to skip).
    pub max_density_deviation: f64,
    /// Domain lower corner.
    pub domain_min: Vector<D>,
    /// Domain upper corner.
    pub domain_max: Vector<D>,
    /// Axes not checked for leaving the domain (periodic).
    pub periodic: [bool; D],
    /// Largest allowed speed (infinite to skip).
    pub max_speed: f64,
}

impl<const D: usize> BlowUpBounds<D> {
    /// Bounds from a scene, with a density deviation limit.
    pub fn from_scene(scene: &Scene<D>, max_density_deviation: f64) -> Self {
        Self {
            rho0: scene.rho0,
            max_density_deviation,
            domain_min: scene.domain_min,
            domain_max: scene.domain_max,
            periodic: scene.physics.periodic,
            max_speed: f64::INFINITY,
        }
    }
}

/// Scans a fluid set for NaN/inf (position, velocity, density, pressure), excessive density
/// deviation and particles outside the domain. Returns the first problem found.
pub fn check_state<const D: usize>(
    set: &ParticleSet<D>,
    t: f64,
    bounds: &BlowUpBounds<D>,
) -> Result<(), BlowUp> {
    let bad = (0..set.len())
        .into_par_iter()
        .with_min_len(2048)
        .find_first(|&i| {
            !set.x[i].iter().all(|c| c.is_finite())
                || !set.v[i].iter().all(|c| c.is_finite())
                || !set.rho[i].is_finite()
                || !set.p[i].is_finite()
                || (set.rho[i] - bounds.rho0).abs() > bounds.max_density_deviation * bounds.rho0
                || set.v[i].norm_squared() > bounds.max_speed * bounds.max_speed
                || (0..D).any(|a| {
                    !bounds.periodic[a]
                        && (set.x[i][a] < bounds.domain_min[a]
                            || set.x[i][a] > bounds.domain_max[a])
                })
        });
    let Some(i) = bad else { return Ok(()) };
    let id = set.id[i];
    let nonfinite = |field: &str, value: f64| BlowUp::NonFinite {
        field: field.to_string(),
        particle: i,
        id,
        value,
        time: t,
    };
    if let Some(c) = set.x[i].iter().find(|c| !c.is_finite()) {
        return Err(nonfinite("position", *c));
    }
    if let Some(c) = set.v[i].iter().find(|c| !c.is_finite()) {
        return Err(nonfinite("velocity", *c));
    }
    if !set.rho[i].is_finite() {
        return Err(nonfinite("density", set.rho[i]));
    }
    if !set.p[i].is_finite() {
        return Err(nonfinite("pressure", set.p[i]));
    }
    let dev = (set.rho[i] - bounds.rho0).abs() / bounds.rho0;
    if dev > bounds.max_density_deviation {
        return Err(BlowUp::DensityDeviation {
            particle: i,
            id,
            rho: set.rho[i],
            deviation: dev,
            bound: bounds.max_density_deviation,
            time: t,
        });
    }
    let speed = set.v[i].norm();
    if speed > bounds.max_speed {
        return Err(BlowUp::Diverged {
            particle: i,
            id,
            speed,
            bound: bounds.max_speed,
            time: t,
        });
    }
    Err(BlowUp::LeftDomain {
        particle: i,
        id,
        pos: set.x[i].iter().copied().collect(),
        time: t,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set() -> ParticleSet<2> {
        let mut s = ParticleSet::new();
        s.push(
            Vector::<2>::new(1.0, 0.0),
            Vector::<2>::new(0.0, 2.0),
            1.0,
            0.0,
            2.0,
        );
        s.push(
            Vector::<2>::new(0.5, 0.5),
            Vector::<2>::new(1.0, 0.0),
            1.01,
            0.0,
            1.0,
        );
        s
    }

    #[test]
    fn integrals_of_two_particles() {
        let s = set();
        let i = integrals(&s, 0.0, 1.0, Some(Vector::<2>::new(0.0, -10.0)));
        assert!((i.kinetic - (0.5 * 2.0 * 4.0 + 0.5)).abs() < 1e-12);
        assert!((i.potential - 5.0).abs() < 1e-12);
        assert_eq!(i.momentum, [1.0, 4.0, 0.0]);
        // L_z = 2 (1*2 - 0) + 1 (0.5*0 - 0.5*1) = 3.5
        assert!((i.angular_momentum[2] - 3.5).abs() < 1e-12);
        assert!((i.max_density_deviation - 0.01).abs() < 1e-12);
    }

    #[test]
    fn blow_up_names_particle_field_and_time() {
        let b = BlowUpBounds {
            rho0: 1.0,
            max_density_deviation: 0.5,
            domain_min: Vector::<2>::new(-2.0, -2.0),
            domain_max: Vector::<2>::new(2.0, 2.0),
            periodic: [false, false],
            max_speed: 10.0,
        };
        let mut s = set();
        check_state(&s, 0.1, &b).unwrap();
        s.v[1][0] = f64::NAN;
        let e = check_state(&s, 0.1, &b).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("velocity") && msg.contains("particle 1") && msg.contains("1.0"),
            "{msg}"
        );
        s.v[1][0] = 0.0;
        s.x[0][1] = 3.0;
        assert!(matches!(
            check_state(&s, 0.1, &b),
            Err(BlowUp::LeftDomain { particle: 0, .. })
        ));
        s.x[0][1] = 0.0;
        s.v[1][1] = 11.0;
        assert!(matches!(
            check_state(&s, 0.1, &b),
            Err(BlowUp::Diverged { particle: 1, .. })
        ));
        s.v[1][1] = 0.0;
        s.rho[0] = 2.0;
        assert!(matches!(
            check_state(&s, 0.1, &b),
            Err(BlowUp::DensityDeviation { particle: 0, .. })
        ));
    }
}
