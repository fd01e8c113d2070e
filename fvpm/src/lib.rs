//! fvpm: the finite volume particle method (Hietel, Steiner & Struckmeier 2000; Keck 2002;
//! Nestor, Basa, Lastiwka & Quinlan 2009; Quinlan, Lobovsky & Nestor 2014).
//!
//! - The geometry: particle volumes, the interface vectors `beta_ij` and the wall and
//!   free-surface boundary vectors, by two methods behind the [`InterfaceGeometry`] trait
//!   (exact top-hat arcs in 2D, quadrature of any kernel in any dimension).
//! - The solver ([`Fvpm`], built by [`new_solver`]): Riemann fluxes through `beta_ij`
//!   (`sph_core::riemann`) with MUSCL reconstruction of the velocity, viscous fluxes, walls as
//!   boundary fluxes through the box faces and the faces of box obstacles, a free surface,
//!   well-balanced gravity; particles Lagrangian, fixed, or Lagrangian with a correction
//!   velocity; SSP-RK3 or RK2 with the geometry fixed at each step's midpoint. Options are declared in [`OPTIONS`].
//!
//! | module | holds |
//! |---|---|
//! | [`method`] | the state on the sph-core frame, construction, one step |
//! | [`fluxes`] | the particle pass (gradients, particle velocity) and the flux pass |
//! | [`walls`] | the box faces of a scene's walls, their velocities, the box obstacles |
//! | [`options`] | the `--opt` options |
//! | [`interface`] | definitions, the result [`InterfaceVectors`] (structure of arrays on a CSR pair list), the trait |
//! | [`domain`] | the box domain: periodic or walled axes, fixed box obstacles |
//! | [`quadrature`] | the geometry by lattice quadrature, any smooth support, any dimension |
//! | [`top_hat`] | the exact geometry of top-hat supports in 2D (arcs of circles) |
//! | [`support`] | support functions for the quadrature (sph-core kernels, mollified top-hat) |
//! | [`rows`] | parallel in-place iteration over the rows of a CSR layout |
//!
//! ```
//! use fvpm::{Domain, InterfaceGeometry, InterfaceVectors, Supports, TopHat};
//! use sph_core::Vector;
//!
//! // A periodic 8 x 8 lattice of spacing 1 with top-hat supports of radius 0.8.
//! let domain = Domain::new(Vector::<2>::zeros(), Vector::<2>::new(8.0, 8.0), [true; 2])?;
//! let x: Vec<Vector<2>> = (0..64)
//!     .map(|k| Vector::<2>::new((k % 8) as f64 + 0.5, (k / 8) as f64 + 0.5))
//!     .collect();
//! let radius = vec![0.8; x.len()];
//! let mut geometry = InterfaceVectors::new();
//! TopHat::new().compute(&domain, Supports { x: &x, radius: &radius }, &mut geometry)?;
//! // Each particle meets its 8 nearest neighbours and owns one cell of the lattice.
//! assert_eq!(geometry.pairs.row(0).len(), 8);
//! assert!((geometry.volume[0] - 1.0).abs() < 1e-12);
//! assert!(geometry.conservation_residual(0).norm() < 1e-12);
//! # Ok::<(), fvpm::GeometryError>(())
//! ```

// `!(x > 0.0)` is deliberate throughout: it is true for NaN as well.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod domain;
pub mod fluxes;
pub mod interface;
pub mod method;
pub mod options;
pub mod quadrature;
pub mod rows;
pub mod support;
pub mod top_hat;
pub mod walls;

#[cfg(test)]
mod tests;

pub use domain::{Domain, Obstacle, ObstacleFace, Wall};
pub use interface::{
    FaceAreas, GeometryError, InterfaceGeometry, InterfaceVectors, PairList, Supports,
};
pub use method::{Fvpm, FvpmSolver};
pub use options::{FvpmOptions, GeometryChoice, Motion, OPTIONS};
pub use quadrature::{FreeSurface, Quadrature, SphereRule};
use sph_core::{with_kernel, OptionMap, Scene, Solver, SolverError};
pub use support::{KernelSupport, MollifiedTopHat, SupportShape};
pub use top_hat::TopHat;

/// Builds an FVPM solver for a scene from `--opt` options (the kernel shape is chosen at run
/// time and monomorphised inside). `options` records the values used, defaults included.
pub fn new_solver<const D: usize>(
    scene: &Scene<D>,
    options: &mut OptionMap,
) -> Result<Box<dyn Solver<D> + Send>, SolverError> {
    let opts = FvpmOptions::from_map(options, scene)?;
    with_kernel!(opts.kernel, K => {
        let s: Box<dyn Solver<D> + Send> = Box::new(Fvpm::<K, D>::build(scene, opts)?);
        Ok(s)
    })
}
