//! The walls of ISPH: the ghost velocity of the no-slip condition (Adami, Hu & Adams 2012,
//! `sph_core::boundary`), the per-wall arrays of the Neumann pressure condition (the wall
//! normals, exact from the scene's geometry or estimated by `sph_core::terms::wall_normals`,
//! and `rho0 (g - a_w)`), and the walls above the free surface that the pressure equation
//! leaves out.

use crate::method::Isph;
use sph_core::frame::Frame;
use sph_core::neighbours::par_gather;
use sph_core::{KernelShape, Vector};

impl<K: KernelShape, const D: usize> Isph<K, D> {
    /// The wall state (Adami et al. 2012): the no-slip ghost velocity the viscous term reads.
    pub(crate) fn walls_pass(&mut self, frame: &Frame<K, D>) {
        frame.extrapolate_walls(&mut self.wall_state);
    }

    /// The per-wall-particle arrays that follow from the (fixed) walls, in their current
    /// order: the scene's normals when it has them, and the Neumann gradient `rho0 (g - a_w)`.
    pub(crate) fn wall_fields(&mut self, frame: &Frame<K, D>) {
        if let Some(n) = frame.walls.vector(sph_core::geometry::WALL_NORMAL) {
            self.wall_normal = n.to_vec();
            self.normals_given = true;
        }
        let g = frame.accel.unwrap_or_else(Vector::zeros);
        let wa = frame.walls.vector("a");
        self.wall_gradient = (0..frame.walls.len())
            .map(|w| wa.map_or(g, |a| g - a[w]) * frame.rho0)
            .collect();
    }

    /// Walls above the free surface: no fluid neighbour lies level with them or higher
    /// (along gravity). Their Neumann extrapolation would be a suction that pulls the fluid up
    /// the wall; they are left out (air to the fluid). A geometric test, so that the set does
    /// not flicker from step to step.
    pub(crate) fn dry_walls(&self, frame: &Frame<K, D>, out: &mut Vec<bool>) {
        out.clear();
        let Some(g) = frame.accel.filter(|g| g.norm() > 0.0) else {
            return;
        };
        if !(frame.has_walls && frame.free_surface) {
            return;
        }
        let up = -g / g.norm();
        let k = &frame.kernel;
        let support = k.support();
        let f = &frame.fluid;
        let fl = &frame.fluid_list;
        let tol = 0.5 * frame.dx;
        out.resize(frame.walls.len(), false);
        par_gather(out, |w, o| {
            let (any, level) = fl.fold_neighbours(
                &frame.walls.x[w],
                &f.x,
                support,
                (false, false),
                |(_, level), _, d, _| {
                    // d = x_w - x_f: the fluid is level or above when up . d <= tol.
                    (true, level || up.dot(&d) <= tol)
                },
            );
            *o = any && !level;
        });
    }
}
