//! The walls of ISPH: the ghost velocity of the no-slip condition (Adami, Hu & Adams 2012,
//! `sph_core::boundary`), the per-wall arrays of the Neumann pressure condition (the wall
//! normals, exact from the scene's geometry or estimated by `sph_core::terms::wall_normals`,
//! and `rho0 (g - a_w)`), and the walls above the free surface that the pressure equation
//! leaves out.

use crate::method::Isph;
use crate::ppe::pair_weight;
use sph_core::frame::Frame;
use sph_core::neighbours::par_gather;
use sph_core::{KernelShape, Vector};

/// A wall enters the pressure system when its fluid weight sum reaches this fraction of a
/// full lattice's (the first wall layer under a flat fluid has about a third of it)...
pub(crate) const WET_ENTER: f64 = 0.02;
/// ...and stays in it while the sum is above this fraction.
pub(crate) const WET_EXIT: f64 = 0.005;

/// The wall field that keeps each wall's weight test of the last step (1 entered, 0 not), so
/// that a checkpoint carries it.
pub(crate) const WALL_WET: &str = "ppe_wet";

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

    /// The walls left out of the pressure system (air to the fluid), in `dry`:
    /// - above a free surface: no fluid neighbour lies level with them or higher (along
    ///   gravity). Their Neumann extrapolation would be a suction that pulls the fluid up the
    ///   wall. A geometric test, so that the set does not flicker from step to step;
    /// - at the edge of the fluid's support, by their fluid weight sum `sum_f V_f K_wf`, with
    ///   hysteresis: a wall enters when the sum reaches [`WET_ENTER`] of a full lattice's and
    ///   stays while it is above [`WET_EXIT`]. A wall whose row would hold nothing but the
    ///   vanishing weights of fluid at the support's edge then does not enter and leave the
    ///   system from step to step (measured, lid-cavity re = 1000, N = 50: 1 multigrid
    ///   hierarchy of 3950 carried to the next step before, 3679 of 4000 after), and what it
    ///   leaves out is below 2 % of a row's weight.
    ///
    /// `wet_before` holds the last step's weight test (1 entered, 0 not; empty: none
    /// entered); `wet` receives this step's; `both` is scratch (kept by the caller, so that
    /// the step allocates nothing).
    pub(crate) fn dry_walls(
        &self,
        frame: &Frame<K, D>,
        wet_before: &[f64],
        both: &mut Vec<(bool, bool)>,
        dry: &mut Vec<bool>,
        wet: &mut Vec<bool>,
    ) {
        dry.clear();
        wet.clear();
        if !frame.has_walls {
            return;
        }
        let up = frame
            .accel
            .filter(|g| g.norm() > 0.0 && frame.free_surface)
            .map(|g| -g / g.norm());
        let k = &frame.kernel;
        let support = k.support();
        let f = &frame.fluid;
        let fl = &frame.fluid_list;
        let tol = 0.5 * frame.dx;
        let (enter, exit) = (WET_ENTER * self.wet_scale, WET_EXIT * self.wet_scale);
        let eta2 = self.eta2;
        let nw = frame.walls.len();
        dry.resize(nw, false);
        wet.resize(nw, false);
        // (dry, entered) of each wall, gathered in parallel into the caller's buffer.
        both.clear();
        both.resize(nw, (false, false));
        par_gather(both, |w, o| {
            let (any, level, sum) = fl.fold_neighbours(
                &frame.walls.x[w],
                &f.x,
                support,
                (false, false, 0.0),
                |(_, level, sum), j, d, r| {
                    let weight = if r > 0.0 {
                        f.vol[j] * pair_weight(k, r, eta2)
                    } else {
                        0.0
                    };
                    // d = x_w - x_f: the fluid is level or above when up . d <= tol.
                    let level = level || up.is_none_or(|up| up.dot(&d) <= tol);
                    (true, level, sum + weight)
                },
            );
            let before = wet_before.get(w).is_some_and(|&b| b > 0.0);
            let entered = sum >= enter || (before && sum > exit);
            *o = (!entered || (any && !level), entered);
        });
        for (w, &(d, e)) in both.iter().enumerate() {
            dry[w] = d;
            wet[w] = e;
        }
    }
}
