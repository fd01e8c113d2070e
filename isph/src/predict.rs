//! The prediction of the projection: `u* = u + dt (nu lap u + g)`, with the laminar term of
//! Morris, Fox & Zhu (1997) in its incompressible form (`sph_core::terms::viscosity`) and the
//! walls' no-slip ghost velocities.

use crate::method::Isph;
use sph_core::boundary::WallSlip;
use sph_core::frame::Frame;
use sph_core::neighbours::par_gather;
use sph_core::terms::viscosity::laplacian_factor;
use sph_core::{KernelShape, Vector};

impl<K: KernelShape, const D: usize> Isph<K, D> {
    /// `u* = u + dt (nu lap u + g)` with the laminar term of Morris et al. (1997).
    pub(crate) fn predict(&mut self, frame: &Frame<K, D>, dt: f64) {
        let k = &frame.kernel;
        let support = k.support();
        let eta2 = self.eta2;
        let (f, w, ws) = (&frame.fluid, &frame.walls, &self.wall_state);
        let (fl, wl) = (&frame.fluid_list, &frame.wall_list);
        let nu = frame.nu;
        let viscous = nu > 0.0;
        let wall_visc = viscous && frame.has_walls && frame.slip == WallSlip::NoSlip;
        let g = frame.accel.unwrap_or_else(Vector::zeros);
        par_gather(&mut self.u_star, |i, out| {
            let vi = f.v[i];
            let mut a = g;
            if viscous {
                let xi = f.x[i];
                let lap = |acc: Vector<D>, vol: f64, vj: &Vector<D>, r: f64| {
                    // Morris et al. (1997) with rho = rho0: m_j nu (2 / rho0) = 2 nu V_j.
                    acc + (vi - vj) * laplacian_factor(2.0 * vol, k.f_ij(r), r * r, eta2)
                };
                a += fl.fold_neighbours(&xi, &f.x, support, Vector::zeros(), |acc, j, _, r| {
                    if j == i {
                        acc
                    } else {
                        lap(acc, f.vol[j], &f.v[j], r)
                    }
                }) * nu;
                if wall_visc {
                    a += wl.fold_neighbours(&xi, &w.x, support, Vector::zeros(), |acc, j, _, r| {
                        lap(acc, w.vol[j], &ws[j].v_visc, r)
                    }) * nu;
                }
            }
            *out = vi + a * dt;
        });
    }
}
