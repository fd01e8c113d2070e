//! The transport-velocity formulation (Adami, Hu & Adams 2013, J. Comput. Phys. 241:292),
//! for internal flows: summation density, and momentum with the background-pressure
//! transport velocity and its A term.

use crate::method::Wcsph;
use crate::rates::Rates;
use sph_core::boundary::WallSlip;
use sph_core::frame::Frame;
use sph_core::neighbours::par_gather;
use sph_core::terms::viscosity::eta2;
use sph_core::{KernelShape, Vector};

impl<K: KernelShape, const D: usize> Wcsph<K, D> {
    /// Summation density `rho_i = sum_j m_j W_ij` over fluid and wall particles (the
    /// transport-velocity formulation's density).
    pub(crate) fn density_pass(&mut self, frame: &mut Frame<K, D>) {
        let k = &frame.kernel;
        let support = k.support();
        let f = &frame.fluid;
        let w = &frame.walls;
        let (fl, wl) = (&frame.fluid_list, &frame.wall_list);
        let has_walls = frame.has_walls;
        par_gather(&mut self.summed_rho, |i, out| {
            let xi = f.x[i];
            let mut rho =
                fl.fold_neighbours(&xi, &f.x, support, 0.0, |s, j, _d, r| s + f.m[j] * k.w(r));
            if has_walls {
                rho +=
                    wl.fold_neighbours(&xi, &w.x, support, 0.0, |s, j, _d, r| s + w.m[j] * k.w(r));
            }
            *out = rho;
        });
        frame.fluid.rho.copy_from_slice(&self.summed_rho);
    }

    /// Momentum of the transport-velocity formulation (Adami, Hu & Adams 2013):
    /// `dv_i/dt = 1/m_i sum_j (V_i^2 + V_j^2) [-p~_ij grad W + (A_i + A_j)/2 . grad W
    /// + eta~_ij F_ij v_ij] + g`, with `p~_ij = (rho_j p_i + rho_i p_j) / (rho_i + rho_j)`,
    /// `A = rho v (v~ - v)`, and the transport velocity `v~ = v + dt a_b`,
    /// `a_b = -p_b / m_i sum_j (V_i^2 + V_j^2) grad W`. The A term uses the previous
    /// evaluation's `v~ - v`.
    pub(crate) fn rates_tvf(&mut self, frame: &Frame<K, D>) {
        let k = &frame.kernel;
        let support = k.support();
        let h = k.h;
        let eta2 = eta2(h);
        let f = &frame.fluid;
        let w = &frame.walls;
        let ws = &self.wall_state;
        let ps = &self.pair;
        let (fl, wl) = (&frame.fluid_list, &frame.wall_list);
        let has_walls = frame.has_walls;
        let nu = frame.nu;
        let free_slip = frame.slip == WallSlip::FreeSlip;
        let accel = frame.accel;
        let p_b = self.opts.tvf_pb;
        let dt = self.dt_step;
        let prev = &self.shift_prev;
        par_gather(&mut self.rates, |i, out| {
            let xi = f.x[i];
            let q_i = ps[i];
            let (rho_i, vol_i) = (q_i.rho, q_i.vol);
            let p_i = q_i.po * rho_i * rho_i;
            let m_i = vol_i * rho_i;
            let vi = q_i.v;
            let us_i = prev[i];
            let vi2 = vol_i * vol_i;
            // (momentum sum, background-pressure sum)
            let zero = (Vector::<D>::zeros(), Vector::<D>::zeros());
            let (mut a, mut ab) =
                fl.fold_neighbours(&xi, &f.x, support, zero, |(a, ab), j, d, r| {
                    let fr = k.f_ij(r);
                    let grad = d * fr;
                    let q = &ps[j];
                    let vv = vi2 + q.vol * q.vol;
                    let p_j = q.po * q.rho * q.rho;
                    let p_ij = (q.rho * p_i + rho_i * p_j) / (rho_i + q.rho);
                    let vij = vi - q.v;
                    // (A_i + A_j) . grad W / 2 with A = rho v (v~ - v)^T.
                    let a_term =
                        (vi * (rho_i * us_i.dot(&grad)) + q.v * (q.rho * prev[j].dot(&grad))) * 0.5;
                    let eta_i = rho_i * nu;
                    let eta_j = q.rho * nu;
                    let eta_ij = if nu > 0.0 {
                        2.0 * eta_i * eta_j / (eta_i + eta_j)
                    } else {
                        0.0
                    };
                    let visc = vij * (eta_ij * fr * r * r / (r * r + eta2));
                    (a + (grad * (-p_ij) + a_term + visc) * vv, ab + grad * vv)
                });
            if has_walls {
                let (aw, abw) = wl.fold_neighbours(&xi, &w.x, support, zero, |(a, ab), j, d, r| {
                    let fr = k.f_ij(r);
                    let grad = d * fr;
                    let st = &ws[j];
                    let vol_w = w.vol[j];
                    let vv = vi2 + vol_w * vol_w;
                    let p_ij = (st.rho * p_i + rho_i * st.p) / (rho_i + st.rho);
                    let a_term = vi * (0.5 * rho_i * us_i.dot(&grad));
                    let mut t = grad * (-p_ij) + a_term;
                    if nu > 0.0 && !free_slip {
                        let eta_i = rho_i * nu;
                        let eta_w = st.rho * nu;
                        let eta_ij = 2.0 * eta_i * eta_w / (eta_i + eta_w);
                        t += (vi - st.v_visc) * (eta_ij * fr * r * r / (r * r + eta2));
                    }
                    (a + t * vv, ab + grad * vv)
                });
                a += aw;
                ab += abw;
            }
            a /= m_i;
            ab *= -p_b / m_i;
            if let Some(g) = accel {
                a += g;
            }
            *out = Rates {
                a,
                drho: 0.0,
                dpsi: 0.0,
                shift: ab * dt,
            };
        });
    }
}
