//! The equation-of-state pass: pressure from density through the scene's EOS (Tait,
//! Batchelor 1967 / Monaghan 1994, or linear; `sph_core::eos`), the volume `m / rho`, and the
//! packed state that the pair loops read of each neighbour.

use sph_core::eos::EquationOfState;
use sph_core::{ParticleSet, Vector};

/// The state of a fluid particle as its neighbours read it, in one cache line (2D; two in
/// 3D).
#[derive(Clone, Copy, Debug)]
#[repr(align(64))]
pub(crate) struct PairState<const D: usize> {
    pub v: Vector<D>,
    pub rho: f64,
    pub vol: f64,
    /// p / rho^2.
    pub po: f64,
    pub inv_rho: f64,
    /// The sound speed at `rho`.
    pub c: f64,
    /// Renormalised density gradient (zero unless the geometry pass computes it).
    pub grad_rho: Vector<D>,
}

impl<const D: usize> Default for PairState<D> {
    fn default() -> Self {
        Self {
            v: Vector::zeros(),
            rho: 1.0,
            vol: 0.0,
            po: 0.0,
            inv_rho: 1.0,
            c: 0.0,
            grad_rho: Vector::zeros(),
        }
    }
}

/// Pressure from density, the volume `m / rho` and the packed pair state of every particle
/// (with its sound speed, which the artificial viscosity of every approaching pair reads).
pub(crate) fn eos_pass<const D: usize>(
    eos: &EquationOfState,
    f: &mut ParticleSet<D>,
    pair: &mut [PairState<D>],
) {
    use rayon::prelude::*;
    let eos = *eos;
    f.p.par_iter_mut()
        .zip(f.vol.par_iter_mut())
        .zip(pair.par_iter_mut())
        .zip(f.rho.par_iter().zip(f.m.par_iter()).zip(f.v.par_iter()))
        .with_min_len(1024)
        .for_each(|(((p, vol), ps), ((rho, m), v))| {
            *p = eos.pressure(*rho);
            let ir = 1.0 / rho;
            *vol = m * ir;
            *ps = PairState {
                v: *v,
                rho: *rho,
                vol: *vol,
                po: *p * ir * ir,
                inv_rho: ir,
                c: eos.sound_speed(*rho),
                grad_rho: Vector::zeros(),
            };
        });
}
