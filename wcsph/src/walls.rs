//! The wall pass: the state of the dummy wall particles extrapolated from the fluid (Adami,
//! Hu & Adams 2012, `sph_core::boundary`), written to the wall set so that the other passes
//! read the walls' pressure and density like the fluid's.

use crate::method::Wcsph;
use sph_core::frame::Frame;
use sph_core::KernelShape;

impl<K: KernelShape, const D: usize> Wcsph<K, D> {
    /// Extrapolates the wall state and copies its pressure and density to the walls.
    pub(crate) fn walls_pass(&mut self, frame: &mut Frame<K, D>) {
        frame.extrapolate_walls(&mut self.wall_state);
        for (w, s) in self.wall_state.iter().enumerate() {
            frame.walls.p[w] = s.p;
            frame.walls.rho[w] = s.rho;
        }
    }
}
