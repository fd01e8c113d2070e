//! The geometry pass: one sweep over the fluid pairs (each pair once for both particles,
//! `sph_core::pairs`) and one over the wall neighbours for the renormalisation
//! (Randles & Libersky 1996; Bonet & Lok 1999) that delta-SPH's density gradient (Antuono et
//! al. 2010), the shift correction and the renormalised velocity divergence need, and the
//! free-surface detection of Marrone et al. (2010) from the smallest moment eigenvalue. Each
//! quantity only when needed; the per-pair terms are `sph_core::terms::gradient`'s.

use crate::method::Wcsph;
use crate::options::DeltaForm;
use sph_core::frame::Frame;
use sph_core::neighbours::par_gather;
use sph_core::pairs::PairSums;
use sph_core::terms::free_surface::{min_eigenvalue, LAMBDA_NEAR};
use sph_core::terms::gradient::{
    renormalise_vector_with, renormalise_with, GradientSet, Mat, RawGradients,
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

/// The geometry pass's buffers, kept between evaluations.
#[derive(Default)]
pub(crate) struct GeometryScratch<const D: usize> {
    sums: PairSums<RawGradients<D>>,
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
        // The free-surface indicator and normal serve the shifting only.
        let free_surface = frame.free_surface && self.opts.shifting;
        // The moment over the walls too: for the surface indicator and the divergence
        // correction (the density and velocity gradients take the fluid's).
        let need_m_all = free_surface || div_correction;
        // The fluid sums: the moment, the density gradient, the kernel sum of the surface
        // normal, the velocity gradient; the walls' take the moment and the kernel sum.
        let set = GradientSet {
            scalar: need_grad_rho,
            vector: need_grad_v,
            kernel: free_surface,
        };
        let wall_set = GradientSet {
            scalar: false,
            vector: false,
            kernel: free_surface,
        };
        let fluid_pair = |mut s: RawGradients<D>, i: usize, j: usize, d: Vector<D>, r: f64| {
            let grad = d * k.f_ij(r);
            let (p, q) = (&ps[i], &ps[j]);
            let share = s.add_pair(set, &grad, &d, p.vol, q.vol, q.rho - p.rho, &(q.v - p.v));
            (s, share)
        };
        let sums = self.geometry_scratch.sums.sweep(
            fl,
            &f.x,
            support,
            RawGradients::zero(),
            |_| RawGradients::zero(),
            fluid_pair,
            |o, share| o.add(&share, set),
        );
        par_gather(&mut self.geometry, |i, out| {
            let xi = f.x[i];
            let fluid = sums[i];
            let (m_f, g, c, gv) = (fluid.moment, fluid.scalar, fluid.kernel, fluid.vector);
            let (m_all, c) = if has_walls && need_m_all {
                let zero = RawGradients::zero();
                let walls = wl.fold_neighbours(&xi, &w.x, support, zero, |mut s, j, d, r| {
                    let grad = d * k.f_ij(r);
                    s.add_neighbour(wall_set, &grad, &d, w.vol[j], 0.0, &Vector::zeros());
                    s
                });
                (m_f + walls.moment, c + walls.kernel)
            } else {
                (m_f, c)
            };
            let l_f = (need_grad_rho || need_grad_v)
                .then(|| m_f.try_inverse())
                .flatten();
            let l_all = if need_m_all {
                m_all.try_inverse()
            } else {
                None
            };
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
