//! The geometry pass: one sweep over fluid and wall neighbours for the renormalisation
//! (Randles & Libersky 1996; Bonet & Lok 1999) that delta-SPH's density gradient (Antuono et
//! al. 2010), the shift correction and the renormalised velocity divergence need, and the
//! free-surface detection of Marrone et al. (2010) from the smallest moment eigenvalue. Each
//! quantity only when needed; the per-pair terms are `sph_core::terms::gradient`'s.

use crate::method::Wcsph;
use crate::options::DeltaForm;
use sph_core::frame::Frame;
use sph_core::neighbours::par_gather;
use sph_core::terms::free_surface::{min_eigenvalue, LAMBDA_NEAR};
use sph_core::terms::gradient::{
    moment_term, renormalise_vector_with, renormalise_with, scalar_term, vector_term, Mat,
};
use sph_core::{KernelShape, Vector};

/// Per-particle output of the geometry pass (renormalisation-based quantities).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Geometry<const D: usize> {
    /// Renormalised density gradient (delta-SPH of Antuono et al.; shift correction).
    pub grad_rho: Vector<D>,
    /// Renormalised velocity gradient, `G_ab = d v_a / d x_b` (shift correction).
    pub grad_v: Mat<D>,
    /// Smallest eigenvalue of the moment matrix (1 inside, below 0.55 on a free surface).
    pub lambda: f64,
    /// Outward unit normal where the kernel support is cut (zero inside).
    pub normal: Vector<D>,
    /// Inverse moment matrix over fluid and wall neighbours (velocity-divergence correction).
    pub l_all: Mat<D>,
}

impl<const D: usize> Default for Geometry<D> {
    fn default() -> Self {
        Self {
            grad_rho: Vector::zeros(),
            grad_v: Mat::zeros(),
            lambda: 1.0,
            normal: Vector::zeros(),
            l_all: Mat::identity(),
        }
    }
}

impl<K: KernelShape, const D: usize> Wcsph<K, D> {
    /// Whether the geometry pass is needed.
    pub(crate) fn needs_geometry(&self, free_surface: bool) -> bool {
        !self.opts.tvf && self.needs_grad_rho()
            || self.opts.div_correction
            || (self.opts.shifting && free_surface)
    }

    /// Whether the renormalised density gradient is needed (Antuono's delta term, or the
    /// shift correction).
    pub(crate) fn needs_grad_rho(&self) -> bool {
        (self.opts.delta > 0.0 && self.opts.delta_form == DeltaForm::Antuono)
            || (self.opts.shifting && self.opts.shift_correct)
    }

    /// Renormalised density and velocity gradients, free-surface indicator and normal, and
    /// the inverse moment matrix, from one sweep over the neighbours; each only when needed.
    pub(crate) fn geometry_pass(&mut self, frame: &Frame<K, D>) {
        let k = &frame.kernel;
        let support = k.support();
        let f = &frame.fluid;
        let ps = &self.pair;
        let w = &frame.walls;
        let (fl, wl) = (&frame.fluid_list, &frame.wall_list);
        let has_walls = frame.has_walls;
        let need_grad_rho = self.needs_grad_rho();
        let need_grad_v = self.opts.shifting && self.opts.shift_correct;
        let div_correction = self.opts.div_correction;
        let free_surface = frame.free_surface;
        par_gather(&mut self.geometry, |i, out| {
            let xi = f.x[i];
            let (rho_i, v_i) = (f.rho[i], f.v[i]);
            // (moment matrix, raw density gradient, kernel-gradient sum, raw velocity gradient)
            type Acc<const D: usize> = (Mat<D>, Vector<D>, Vector<D>, Mat<D>);
            let zero: Acc<D> = (Mat::zeros(), Vector::zeros(), Vector::zeros(), Mat::zeros());
            let pair = |(m, g, c, gv): Acc<D>,
                        vol: f64,
                        rho_j: f64,
                        v_j: &Vector<D>,
                        d: Vector<D>,
                        r: f64|
             -> Acc<D> {
                let grad = d * k.f_ij(r);
                let m = m - moment_term(&grad, vol, &d);
                let g = if need_grad_rho {
                    g + scalar_term(&grad, vol, rho_j - rho_i)
                } else {
                    g
                };
                let c = if free_surface { c + grad * vol } else { c };
                let gv = if need_grad_v {
                    gv + vector_term(&grad, vol, &(v_j - v_i))
                } else {
                    gv
                };
                (m, g, c, gv)
            };
            let (m_f, g, c, gv) = fl.fold_neighbours(&xi, &f.x, support, zero, |acc, j, d, r| {
                let q = &ps[j];
                pair(acc, q.vol, q.rho, &q.v, d, r)
            });
            let (m_all, c) = if has_walls {
                let (mw, _, cw, _) =
                    wl.fold_neighbours(&xi, &w.x, support, zero, |acc, j, d, r| {
                        pair(acc, w.vol[j], w.rho[j], &w.v[j], d, r)
                    });
                (m_f + mw, c + cw)
            } else {
                (m_f, c)
            };
            let l_f = m_f.try_inverse();
            let l_all = m_all.try_inverse();
            let mut geo = Geometry::default();
            if need_grad_rho {
                geo.grad_rho = renormalise_with(l_f, g);
            }
            if need_grad_v {
                geo.grad_v = renormalise_vector_with(l_f, gv);
            }
            if free_surface {
                geo.lambda = min_eigenvalue(&m_all);
                // Outward: the kernel sum decreases across the surface.
                let gc = renormalise_with(l_all, c);
                let nn = gc.norm();
                if geo.lambda < LAMBDA_NEAR && nn > 0.0 {
                    geo.normal = -gc / nn;
                }
            }
            if div_correction {
                geo.l_all = l_all.unwrap_or_else(Mat::identity);
            }
            *out = geo;
        });
        if need_grad_rho {
            for (p, g) in self.pair.iter_mut().zip(&self.geometry) {
                p.grad_rho = g.grad_rho;
            }
        }
    }
}
