//! wcsph: weakly compressible SPH.
//!
//! - Continuity with the delta-SPH diffusive term and renormalised density gradient
//!   (Antuono, Colagrossi, Marrone & Molteni 2010; Antuono et al. 2012), with the equation of state the scene declares (Tait or linear).
//! - Momentum with the symmetric pressure gradient, Monaghan (1992) artificial viscosity and
//!   the laminar viscosity of Morris, Fox & Zhu (1997).
//! - Walls as dummy particles with extrapolated pressure (Adami, Hu & Adams 2012), in sph-core.
//! - Particle shifting (Lind et al. 2012; Sun et al. 2017, delta-plus-SPH) with the
//!   free-surface treatment (Marrone et al. 2010 detection).
//! - Velocity-divergence cleaning (Tricco & Price 2012).
//!
//! Layout: [`method`] (the state on the sph-core frame, construction, one step, checkpoint),
//! [`pair_state`] (the EOS pass), [`walls`], [`geometry`] (renormalisation and free-surface
//! detection), [`rates`] (the fused sweep) with its terms in [`continuity`], [`momentum`] and
//! [`cleaning`], [`tvf`] (transport velocity), [`integrate`]. The terms shared with other
//! methods (Morris viscosity, shifting, gradients) are in `sph_core::terms`.
//!
//! Build a solver with [`new_solver`]; options are declared in [`OPTIONS`] and their values
//! in effect are [`options::WcsphOptions`].

// `!(x > 0.0)` is deliberate: it is true for NaN as well.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod cleaning;
pub mod continuity;
pub mod geometry;
pub mod integrate;
pub mod method;
pub mod momentum;
pub mod options;
pub mod pair_state;
pub mod rates;
pub mod tvf;
pub mod walls;

#[cfg(test)]
mod tests;

pub use method::{Wcsph, WcsphSolver};
pub use options::{WcsphOptions, OPTIONS};
use sph_core::{with_kernel, OptionMap, Scene, Solver, SolverError};

/// Builds a WCSPH solver for a scene from `--opt` options (the kernel shape is chosen at run
/// time and monomorphised inside). `options` records the values used, defaults included.
pub fn new_solver<const D: usize>(
    scene: &Scene<D>,
    options: &mut OptionMap,
) -> Result<Box<dyn Solver<D> + Send>, SolverError> {
    let opts = WcsphOptions::from_map(options, scene)?;
    with_kernel!(opts.kernel, K => {
        let s: Box<dyn Solver<D> + Send> = Box::new(Wcsph::<K, D>::build(scene, opts)?);
        Ok(s)
    })
}
