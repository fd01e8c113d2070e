//! wcsph: weakly compressible SPH (work in progress).
use sph_core::{OptionMap, Scene, Solver, SolverError};

/// Builds a WCSPH solver for a scene, with `--opt` options (kernel monomorphised inside).
pub fn new_solver<const D: usize>(
    scene: &Scene<D>,
    options: &mut OptionMap,
) -> Result<Box<dyn Solver<D> + Send>, SolverError> {
    let _ = (scene, options);
    Err(SolverError::Unsupported("wcsph is being written".into()))
}
