//! Particle shifting of ISPH (Lind, Xu, Stansby & Rogers 2012): `dr = -A h U dt grad C`,
//! with the anti-clustering weight and the free-surface rule of `sph_core::terms::shifting`;
//! never towards a wall (the free-surface tangent at a wall corner points into it), and at
//! most a fifth of a spacing per step. With `shift_correct`, the velocity moves with the
//! particle by a Taylor step, `u += (grad u) dr`, as Lind et al. (2012) correct their
//! hydrodynamic variables; without, a shifted particle carries its velocity across the
//! streamlines.

use crate::method::Isph;
use sph_core::boundary::WallSlip;
use sph_core::frame::Frame;
use sph_core::neighbours::par_gather;
use sph_core::terms::free_surface::{wall_fills_scan_region, ScanWalls, NEAR_FRACTION};
use sph_core::terms::gradient::{vector_gradient, Mat, Sets};
use sph_core::terms::shifting::{
    anti_clustering_weight, cap_length, free_surface_rule, shift_speed,
};
use sph_core::{KernelShape, Vector};

impl<K: KernelShape, const D: usize> Isph<K, D> {
    /// Shifting displacement (Lind et al. 2012): `dr = -A h U dt grad C`, with the
    /// anti-clustering weight `1 + 0.2 (W / W(dx))^4`; tangential only near a free surface.
    pub(crate) fn shifting_pass(&mut self, frame: &Frame<K, D>, dt: f64) {
        let k = &frame.kernel;
        let support = k.support();
        let (f, w) = (&frame.fluid, &frame.walls);
        let (fl, wl) = (&frame.fluid_list, &frame.wall_list);
        let has_walls = frame.has_walls;
        let speed = shift_speed(frame.free_surface, f.max_speed(), frame.u_ref);
        let coef = self.opts.shift_coeff * k.h * speed * dt;
        let w_dx = k.w(frame.dx);
        let max_shift = 0.2 * frame.dx;
        let surf = &self.surface;
        let free_surface = frame.free_surface;
        let near = NEAR_FRACTION * D as f64;
        let on_surface = &self.on_surface;
        // The wall normals (`project` keeps them with a free surface).
        let scan_walls = (has_walls && free_surface).then_some(ScanWalls {
            x: &w.x,
            list: wl,
            normals: &self.wall_normal,
        });
        // The concentration-gradient weight without the neighbour's volume, shared by both
        // particles of a pair.
        let weight = |r: f64| k.f_ij(r) * anti_clustering_weight(k.w(r) / w_dx);
        let sums = self.sweeps.vectors.sweep(
            fl,
            &f.x,
            support,
            Vector::zeros(),
            |_| Vector::zeros(),
            |acc, i, j, d, r| {
                if r <= 0.0 {
                    return (acc, Vector::zeros());
                }
                let c = d * weight(r);
                (acc + c * f.vol[j], -c * f.vol[i])
            },
            |o, share| *o += share,
        );
        par_gather(&mut self.shift, |i, out| {
            let xi = f.x[i];
            let mut c = sums[i];
            // Direction away from the walls (zero without wall neighbours) and the distance
            // to the nearest wall particle.
            let mut away = Vector::<D>::zeros();
            let mut nearest = f64::INFINITY;
            if has_walls {
                (c, away, nearest) = wl.fold_neighbours(
                    &xi,
                    &w.x,
                    support,
                    (c, away, nearest),
                    |(c, a, m), j, d, r| {
                        if r <= 0.0 {
                            return (c, a, m);
                        }
                        let vol = w.vol[j];
                        (c + d * (vol * weight(r)), a + d * (vol * k.w(r)), m.min(r))
                    },
                );
            }
            let mut s = -c * coef;
            // Near the free surface the shift keeps to the surface; a support cut by a gap at
            // a wall (its normal points into the wall) is no free surface.
            let at_surface = free_surface
                && surf[i].div_r < near
                && (on_surface[i]
                    || !scan_walls
                        .is_some_and(|sw| wall_fills_scan_region(k, &xi, &surf[i].normal, sw)));
            if at_surface {
                s = free_surface_rule(s, &surf[i].normal, on_surface[i]);
            }
            // Towards a wall only while the particle stays a spacing from the wall particles,
            // so that a gap between the fluid and a wall closes; never at the free surface
            // (its tangent at a wall corner points into the wall).
            let an = away.norm();
            if an > 0.0 {
                let nw = away / an;
                let into = s.dot(&nw);
                let room = if at_surface {
                    0.0
                } else {
                    (nearest - frame.dx).max(0.0)
                };
                if into < -room {
                    s -= nw * (into + room);
                }
            }
            *out = cap_length(s, max_shift);
        });
    }

    /// The Taylor correction of the velocity for the shift: `u_i += (grad u)_i dr_i`, with the
    /// renormalised velocity gradient over the fluid, and over the walls with their own
    /// velocities where they hold the fluid by no-slip (a free-slip wall says nothing of the
    /// tangential velocity next to it).
    pub(crate) fn shift_velocity_correction(&mut self, frame: &mut Frame<K, D>) {
        let n = frame.fluid.len();
        self.grad_v.resize(n, Mat::zeros());
        let no_slip = frame.has_walls && frame.nu > 0.0 && frame.slip == WallSlip::NoSlip;
        let sets = Sets {
            kernel: &frame.kernel,
            fluid_x: &frame.fluid.x,
            fluid_vol: &frame.fluid.vol,
            fluid_list: &frame.fluid_list,
            wall_x: if no_slip { &frame.walls.x } else { &[] },
            wall_vol: &frame.walls.vol,
            wall_list: &frame.wall_list,
        };
        vector_gradient(&sets, &frame.fluid.v, &frame.walls.v, &mut self.grad_v);
        for ((v, g), dr) in frame.fluid.v.iter_mut().zip(&self.grad_v).zip(&self.shift) {
            *v += g * dr;
        }
    }
}
