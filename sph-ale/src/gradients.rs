//! The gradient pass: one sweep over the fluid pairs (each pair once for both particles,
//! `sph_core::pairs`) and one over the wall neighbours that gives each particle what
//! its pair fluxes read ([`Node`]): its state, the renormalised gradients of pressure and
//! velocity for the MUSCL reconstruction (`sph_core::terms::gradient`; Vila 1999 reconstructs
//! from particle gradients), and its transport velocity `v0` (with the shifting velocity of
//! Oger et al. 2016 for the shifted transport: `dv = -A h U grad C` with the anti-clustering
//! weight of Sun et al. 2017, `sph_core::terms::shifting`, tangential near a free surface and
//! never into a wall, `sph_core::terms::wall_normals::off_the_walls`).

use crate::options::Transport;
use sph_core::boundary::WallState;
use sph_core::neighbours::par_gather;
use sph_core::pairs::PairShares;
use sph_core::reconstruction::barth_jespersen;
use sph_core::riemann::Side;
use sph_core::terms::free_surface::min_eigenvalue;
use sph_core::terms::gradient::{
    guarded_inverse, renormalise_vector_with, renormalise_with, GradientSet, Mat, RawGradients,
};
use sph_core::terms::shifting::{anti_clustering_weight, cap_length, near_surface};
use sph_core::terms::wall_normals::off_the_walls;
use sph_core::{CellList, Kernel, KernelShape, ParticleSet, Vector};

/// Below this smallest moment eigenvalue the gradients are not renormalised (a particle with
/// a few neighbours on one side, whose inverse would amplify round-off).
const LAMBDA_GUARD: f64 = 0.2;

/// What the pair fluxes read of one fluid particle, packed together.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Node<const D: usize> {
    /// Velocity.
    pub v: Vector<D>,
    /// Transport velocity.
    pub v0: Vector<D>,
    /// Pressure.
    pub p: f64,
    /// Density.
    pub rho: f64,
    /// Volume.
    pub w: f64,
    /// `1 / c^2` at the particle's density (the EOS inverse linearised about the particle,
    /// for the reconstructed side densities).
    pub inv_c2: f64,
    /// Renormalised pressure gradient (zero at first order).
    pub grad_p: Vector<D>,
    /// Renormalised velocity gradient `d v_a / d x_b` (zero at first order).
    pub grad_v: Mat<D>,
}

impl<const D: usize> Node<D> {
    /// One side of a pair's Riemann problem: the reconstructed pressure `p` at the midpoint
    /// as a density through the EOS linearised about this particle, and the velocity `u`
    /// along the pair axis.
    #[inline(always)]
    pub fn side(&self, p: f64, u: f64) -> Side {
        Side::linearised(self.rho, self.p, self.inv_c2, p, u)
    }
}

impl<const D: usize> Default for Node<D> {
    fn default() -> Self {
        Self {
            v: Vector::zeros(),
            v0: Vector::zeros(),
            p: 0.0,
            rho: 0.0,
            w: 0.0,
            inv_c2: 0.0,
            grad_p: Vector::zeros(),
            grad_v: Mat::zeros(),
        }
    }
}

/// What the gradient pass needs besides the particles.
pub struct GradientPass<'a, K: KernelShape, const D: usize> {
    /// The kernel.
    pub kernel: &'a Kernel<K, D>,
    /// The equation of state.
    pub eos: &'a sph_core::eos::EquationOfState,
    /// The fluid.
    pub fluid: &'a ParticleSet<D>,
    /// The fluid cell list.
    pub fluid_list: &'a CellList<D>,
    /// Whether the scene has walls.
    pub has_walls: bool,
    /// The walls.
    pub walls: &'a ParticleSet<D>,
    /// The wall cell list.
    pub wall_list: &'a CellList<D>,
    /// The extrapolated wall states.
    pub wall_state: &'a [WallState<D>],
    /// Whether the gradients are needed (MUSCL).
    pub gradients: bool,
    /// Whether the pressure is reconstructed (its gradient and range are summed).
    pub pressure: bool,
    /// Whether the gradients are bounded by the neighbour range (Barth & Jespersen 1989).
    pub bounded: bool,
    /// Gravity (zero without): the pressure range is taken about the hydrostatic profile.
    pub gravity: Vector<D>,
    /// The transport velocity.
    pub transport: Transport,
    /// `A h U` of the shifting velocity.
    pub shift_scale: f64,
    /// Largest shifting speed.
    pub max_shift_speed: f64,
    /// Whether the scene has a free surface (the shift is then tangential near it).
    pub free_surface: bool,
    /// `1 / W(dx)`, the reference of the anti-clustering weight.
    pub inv_w_dx: f64,
    /// Unit normals of the wall particles into the fluid (zero where unknown): the shift
    /// does not carry a particle into a wall ([`GradientPass::shift`]).
    pub wall_normal: &'a [Vector<D>],
}

/// The sums of one particle over its neighbours (and, in the pair sweep, one pair's share of
/// them for its second particle, its pressure difference as both ends of the range): the
/// renormalisation sums of `sph_core::terms::gradient` (the pressure as the scalar, the
/// velocity as the vector field), and the shifting's weighted concentration gradient.
#[derive(Clone, Copy)]
pub struct Sums<const D: usize> {
    raw: RawGradients<D>,
    conc: Vector<D>,
    /// `sum_k W_ik n_k` over the wall neighbours (with the shifting): the direction out of
    /// the walls at the particle.
    wall_n: Vector<D>,
    /// Smallest and largest `p_j - p_i - rho_i g . (x_j - x_i)` over the neighbours.
    p_range: (f64, f64),
}

impl<const D: usize> Sums<D> {
    #[inline(always)]
    fn zero() -> Self {
        Self {
            raw: RawGradients::zero(),
            conc: Vector::zeros(),
            wall_n: Vector::zeros(),
            p_range: (0.0, 0.0),
        }
    }

    /// The renormalisation sums taken: the pressure gradient with `PRESSURE`, the kernel
    /// sum (for the surface normal) with `SHIFT`.
    #[inline(always)]
    fn set<const PRESSURE: bool, const SHIFT: bool>() -> GradientSet {
        GradientSet {
            scalar: PRESSURE,
            vector: true,
            kernel: SHIFT,
        }
    }

    /// Adds a share (the sums a configuration does not need are left out).
    #[inline(always)]
    fn add<const PRESSURE: bool, const SHIFT: bool>(&mut self, o: &Self) {
        self.raw.add(&o.raw, Self::set::<PRESSURE, SHIFT>());
        if PRESSURE {
            self.p_range = (
                self.p_range.0.min(o.p_range.0),
                self.p_range.1.max(o.p_range.1),
            );
        }
        if SHIFT {
            self.conc += o.conc;
            self.wall_n += o.wall_n;
        }
    }

    /// Widens the pressure range by `dp`.
    #[inline(always)]
    fn widen(&mut self, dp: f64) {
        self.p_range = (self.p_range.0.min(dp), self.p_range.1.max(dp));
    }
}

/// The gradient pass's buffers, kept between evaluations so that the time loop does not
/// allocate.
#[derive(Clone, Default)]
pub struct GradientScratch<const D: usize> {
    sums: Vec<Sums<D>>,
    shares: PairShares<Sums<D>>,
}

impl<K: KernelShape, const D: usize> GradientPass<'_, K, D> {
    /// Writes every particle's node.
    pub fn run(&self, nodes: &mut [Node<D>], scratch: &mut GradientScratch<D>) {
        let pressure = self.gradients && self.pressure;
        match (pressure, self.transport == Transport::Shifted) {
            (true, true) => self.run_with::<true, true>(nodes, scratch),
            (true, false) => self.run_with::<true, false>(nodes, scratch),
            (false, true) => self.run_with::<false, true>(nodes, scratch),
            (false, false) => self.run_with::<false, false>(nodes, scratch),
        }
    }

    /// [`run`](Self::run) with the pressure sums (`PRESSURE`) and the shifting sums
    /// (`SHIFT`) or without.
    fn run_with<const PRESSURE: bool, const SHIFT: bool>(
        &self,
        nodes: &mut [Node<D>],
        scratch: &mut GradientScratch<D>,
    ) {
        let f = self.fluid;
        let sweep = self.gradients || SHIFT;
        let support = self.kernel.support();
        if sweep {
            scratch.sums.clear();
            scratch.sums.resize(f.len(), Sums::zero());
            self.fluid_list.par_pair_sweep(
                &f.x,
                support,
                &mut scratch.sums,
                &mut scratch.shares,
                Sums::zero(),
                |s, i, j, d, r| self.fluid_pair::<PRESSURE, SHIFT>(s, i, j, d, r),
                |o, share| o.add::<PRESSURE, SHIFT>(&share),
            );
        }
        let sums = &scratch.sums;
        par_gather(nodes, |i, node| {
            let (xi, vi, pi, rhoi) = (f.x[i], f.v[i], f.p[i], f.rho[i]);
            let rho_g = self.gravity * rhoi;
            *node = Node {
                v: vi,
                v0: match self.transport {
                    Transport::Eulerian => Vector::zeros(),
                    _ => vi,
                },
                p: pi,
                rho: rhoi,
                w: f.vol[i],
                inv_c2: {
                    let c = self.eos.sound_speed(rhoi);
                    1.0 / (c * c)
                },
                ..Node::default()
            };
            if !sweep {
                return;
            }
            let s = self.wall_sums::<PRESSURE, SHIFT>(sums[i], xi, vi, pi, rho_g);
            let inverse = guarded_inverse(&s.raw.moment, LAMBDA_GUARD);
            if self.gradients {
                if PRESSURE {
                    node.grad_p = renormalise_with(inverse, s.raw.scalar);
                }
                node.grad_v = renormalise_vector_with(inverse, s.raw.vector);
                if self.bounded {
                    self.bound(node, &s, rho_g, support);
                }
            }
            if SHIFT {
                node.v0 = vi + self.shift(&s, inverse);
            }
        });
    }

    /// One fluid pair `i < j` (`d = x_i - x_j`): `i`'s sums with the pair added, and `j`'s
    /// share (the renormalisation sums' factors evaluated once, `RawGradients::add_pair`).
    #[inline(always)]
    fn fluid_pair<const PRESSURE: bool, const SHIFT: bool>(
        &self,
        mut s: Sums<D>,
        i: usize,
        j: usize,
        d: Vector<D>,
        r: f64,
    ) -> (Sums<D>, Sums<D>) {
        let f = self.fluid;
        let (w, fr) = self.kernel.w_and_f_ij(r);
        let grad = d * fr;
        let (vol_i, vol_j) = (f.vol[i], f.vol[j]);
        let dp = f.p[j] - f.p[i];
        let set = Sums::<D>::set::<PRESSURE, SHIFT>();
        let mut share = Sums::zero();
        share.raw = s
            .raw
            .add_pair(set, &grad, &d, vol_i, vol_j, dp, &(f.v[j] - f.v[i]));
        if PRESSURE {
            // About each particle's own hydrostatic profile.
            s.widen(dp + (self.gravity * f.rho[i]).dot(&d));
            share.widen(-dp - (self.gravity * f.rho[j]).dot(&d));
        }
        if SHIFT {
            let weighted = grad * anti_clustering_weight(w * self.inv_w_dx);
            s.conc += weighted * vol_j;
            share.conc = -(weighted * vol_i);
        }
        (s, share)
    }

    /// Particle `i`'s sums `s` over its fluid neighbours with its wall neighbours added.
    #[inline(always)]
    fn wall_sums<const PRESSURE: bool, const SHIFT: bool>(
        &self,
        s: Sums<D>,
        xi: Vector<D>,
        vi: Vector<D>,
        pi: f64,
        rho_g: Vector<D>,
    ) -> Sums<D> {
        if !self.has_walls {
            return s;
        }
        let support = self.kernel.support();
        let (wx, wvol, ws) = (&self.walls.x, &self.walls.vol, self.wall_state);
        let set = Sums::<D>::set::<PRESSURE, SHIFT>();
        self.wall_list
            .fold_neighbours(&xi, wx, support, s, |mut s, k, d, r| {
                let (w, fr) = self.kernel.w_and_f_ij(r);
                let grad = d * fr;
                let (vol, p) = (wvol[k], ws[k].p);
                s.raw
                    .add_neighbour(set, &grad, &d, vol, p - pi, &(ws[k].v_visc - vi));
                if PRESSURE {
                    s.widen(p - pi + rho_g.dot(&d));
                }
                if SHIFT {
                    s.conc += grad * (vol * anti_clustering_weight(w * self.inv_w_dx));
                    if let Some(n) = self.wall_normal.get(k) {
                        s.wall_n += n * w;
                    }
                }
                s
            })
    }

    /// Scales the pressure gradient so that no reconstructed pressure leaves the neighbour
    /// range about the hydrostatic profile (`sph_core::reconstruction::barth_jespersen`): this
    /// keeps shocks monotone (shock-tube overshoot 0.089 -> 0.009 at N = 400). The velocity is
    /// not bounded: the bound clips every smooth extremum, and a vortical flow has them
    /// everywhere (Taylor-Green inviscid rates error 0.70 against 0.15 at N = 40).
    fn bound(&self, node: &mut Node<D>, s: &Sums<D>, rho_g: Vector<D>, support: f64) {
        let reach = 0.5 * support;
        let dynamic = node.grad_p - rho_g;
        let a = barth_jespersen(s.p_range.0, s.p_range.1, dynamic.norm() * reach);
        node.grad_p = rho_g + dynamic * a;
    }

    /// The shifting velocity of one particle from its sums (near a free surface the outward
    /// normal is the renormalised kernel gradient, reversed).
    ///
    /// The shift loses its part into the walls (`sph_core::terms::wall_normals::off_the_walls`,
    /// with `wall_n` the kernel-weighted sum of the wall neighbours' normals). The particles
    /// move with the transport velocity `v0 = v + dv`, but the wall's partial Riemann problem
    /// ([`crate::fluxes`]) resists only the material velocity `v` moving into it: a shift into
    /// a wall meets no pressure, and where the first wall particles are a staircase of
    /// lattice points (a sloped polygon obstacle) it carries particles between them, more
    /// than two spacings inside the solid (measured in docs/impacts.md). The ALE frame of
    /// Vila (1999) is arbitrary inside the fluid, but at a fixed wall its normal velocity is
    /// the wall's, as an ALE mesh's is at a fixed boundary (Donea, Huerta, Ponthot &
    /// Rodríguez-Ferran 2004); sph-core keeps the shift off a free surface the same way, by
    /// removing its normal part there (Lind, Xu, Stansby & Rogers 2012,
    /// `sph_core::terms::shifting`).
    fn shift(&self, s: &Sums<D>, inverse: Option<Mat<D>>) -> Vector<D> {
        let mut shift = -s.conc * self.shift_scale;
        if self.free_surface {
            let lambda = min_eigenvalue(&s.raw.moment);
            shift = near_surface(shift, lambda, false, || {
                -renormalise_with(inverse, s.raw.kernel)
            });
        }
        cap_length(off_the_walls(shift, &s.wall_n), self.max_shift_speed)
    }
}
