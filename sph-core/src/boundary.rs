//! Solid walls as dummy particles (Adami, Hu & Adams 2012, J. Comput. Phys. 231:7057):
//! the wall pressure is extrapolated from the fluid with the hydrostatic correction
//! `p_w = (sum_f p_f W_wf + (g - a_w) . sum_f rho_f r_wf W_wf) / sum_f W_wf`, the density
//! follows from the equation of state, and the velocity seen by viscous terms is
//! `2 v_w - v~_w` (no-slip) or `v~_w` (free-slip), with `v~_w` the Shepard fluid velocity.

use crate::eos::EquationOfState;
use crate::kernel::{Kernel, KernelShape};
use crate::neighbours::{par_gather, CellList};
use crate::particles::{ParticleSet, Vector};
use serde::{Deserialize, Serialize};

/// The tangential condition at a wall.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum WallSlip {
    /// The fluid sticks to the wall (viscous flows).
    #[default]
    NoSlip,
    /// The wall exerts no shear.
    FreeSlip,
}

/// What the fluid sees of one wall particle after extrapolation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallState<const D: usize> {
    /// Extrapolated pressure.
    pub p: f64,
    /// Density from the EOS at `p`.
    pub rho: f64,
    /// Velocity to use in viscous terms.
    pub v_visc: Vector<D>,
    /// Whether any fluid particle is within the support (otherwise the state is the rest state).
    pub wetted: bool,
}

/// Extrapolates the state of every wall particle from the fluid (Adami et al. 2012).
/// `accel` is the body acceleration (gravity + body force); `wall_accel`, when given, the
/// acceleration of each wall particle. Writes one state per wall particle into `out`.
#[allow(clippy::too_many_arguments)]
pub fn extrapolate_wall_state<K: KernelShape, const D: usize>(
    walls: &ParticleSet<D>,
    fluid: &ParticleSet<D>,
    fluid_list: &CellList<D>,
    kernel: &Kernel<K, D>,
    eos: &EquationOfState,
    accel: Option<Vector<D>>,
    wall_accel: Option<&[Vector<D>]>,
    slip: WallSlip,
    out: &mut [WallState<D>],
) {
    let (wx, wv) = (&walls.x, &walls.v);
    let g = accel.unwrap_or_else(Vector::zeros);
    par_gather(out, |w, o| {
        let a = wall_accel.map_or(g, |aw| g - aw[w]);
        *o = extrapolate_one(&wx[w], &wv[w], a, fluid, fluid_list, kernel, eos, slip);
    });
}

/// The state of one wall particle at `x` moving at `v` (Adami et al. 2012): `a` is the body
/// acceleration less the wall's own (`g - a_w`). The rest state (background pressure, rho0,
/// the wall velocity) where no fluid particle is within the support.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn extrapolate_one<K: KernelShape, const D: usize>(
    x: &Vector<D>,
    v: &Vector<D>,
    a: Vector<D>,
    fluid: &ParticleSet<D>,
    fluid_list: &CellList<D>,
    kernel: &Kernel<K, D>,
    eos: &EquationOfState,
    slip: WallSlip,
) -> WallState<D> {
    let (sw, sp, srx, sv) = fluid_list.fold_neighbours(
        x,
        &fluid.x,
        kernel.support(),
        (0.0, 0.0, Vector::<D>::zeros(), Vector::<D>::zeros()),
        |(sw, sp, srx, sv), f, d, r| {
            let wk = kernel.w(r);
            (
                sw + wk,
                sp + fluid.p[f] * wk,
                srx + d * (fluid.rho[f] * wk),
                sv + fluid.v[f] * wk,
            )
        },
    );
    if sw > 1e-12 * kernel.w(0.0) {
        let p = (sp + a.dot(&srx)) / sw;
        let v_fluid = sv / sw;
        WallState {
            p,
            rho: eos.density(p),
            v_visc: match slip {
                WallSlip::NoSlip => v * 2.0 - v_fluid,
                WallSlip::FreeSlip => v_fluid,
            },
            wetted: true,
        }
    } else {
        WallState {
            p: eos.background(),
            rho: eos.rho0(),
            v_visc: *v,
            wetted: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{lattice_box, wall_layers_box};
    use crate::kernel::WendlandC2;
    use crate::neighbours::GridSpec;

    /// A column at hydrostatic rest: the extrapolated wall pressure continues the linear profile.
    #[test]
    fn hydrostatic_wall_pressure_is_linear_continuation() {
        let dx = 0.02;
        let (rho0, g, depth) = (1000.0, 9.81, 0.4);
        let eos = EquationOfState::tait(rho0, 20.0, 0.0);
        let min = Vector::<2>::new(0.0, 0.0);
        let max = Vector::<2>::new(0.4, depth);
        let mut fluid = ParticleSet::new();
        for x in lattice_box(min, max, dx) {
            let p = rho0 * g * (depth - x[1]);
            fluid.push(x, Vector::zeros(), eos.density(p), p, rho0 * dx * dx);
        }
        let mut walls = ParticleSet::new();
        for x in wall_layers_box(min, max, dx, 3, [[false, false], [true, false]]) {
            walls.push(x, Vector::<2>::new(0.1, 0.0), rho0, 0.0, rho0 * dx * dx);
        }
        let kernel = Kernel::<WendlandC2, 2>::new(1.3 * dx);
        let spec = GridSpec::new(
            Vector::<2>::new(0.0, -0.1),
            Vector::<2>::new(0.4, 0.5),
            kernel.support(),
            [true, false],
        )
        .unwrap();
        let mut list = CellList::new(spec);
        list.build(&fluid.x);
        let mut out = vec![
            WallState {
                p: 0.0,
                rho: 0.0,
                v_visc: Vector::zeros(),
                wetted: false
            };
            walls.len()
        ];
        extrapolate_wall_state(
            &walls,
            &fluid,
            &list,
            &kernel,
            &eos,
            Some(Vector::<2>::new(0.0, -g)),
            None,
            WallSlip::NoSlip,
            &mut out,
        );
        for (w, s) in out.iter().enumerate() {
            let y = walls.x[w][1];
            let exact = rho0 * g * (depth - y);
            // Layers within the support of the first fluid row see the fluid.
            assert_eq!(s.wetted, y > -2.0 * dx, "wall at y={y}");
            if !s.wetted {
                assert_eq!(s.p, 0.0);
                continue;
            }
            // Exact up to the density variation in rho_f (about 2e-3 here).
            assert!(
                (s.p - exact).abs() < 3e-3 * exact,
                "wall at y={y}: {} vs {exact}",
                s.p
            );
            // No-slip ghost velocity: 2 v_w - 0.
            assert!((s.v_visc[0] - 0.2).abs() < 1e-12);
        }
    }
}
