//! The flux pass: the conservative SPH-ALE rates of every particle (Vila 1999; Marongiu,
//! Leboeuf, Caro & Parkinson 2010), with `A_ij = 2 f_ij r_ij` (`f = W'(r)/r`) and `e_ij` the
//! unit vector from `i` to `j`:
//!
//! - volume: `dw_i/dt = -sum_j w_i w_j f_ij r_ij (v0_j - v0_i) . e_ij` (the SPH divergence of
//!   the transport field);
//! - mass: `d(w_i rho_i)/dt = sum_j w_i w_j A_ij rho_E (u_E - v0_E . e_ij)`;
//! - momentum: `d(w_i rho_i v_i)/dt = sum_j w_i w_j A_ij [rho_E v_E (u_E - v0_E . e_ij) +
//!   p_E e_ij] + w_i rho_i g + viscous`;
//!
//! where `E` is the solution of the Riemann problem along `e_ij` at the midpoint, moving with
//! `v0_E = (v0_i + v0_j)/2` (`sph_core::riemann`), between the MUSCL states
//! (`sph_core::reconstruction`) of the velocity and, with `pressure_muscl`, of the pressure
//! (by default the pressure jump stays first order: through the interface velocity of the
//! Riemann solution it diffuses the density like a delta-SPH term and damps the acoustic
//! noise that a reconstructed pressure leaves, taylor-green N = 50 pressure_l1 0.98 -> 0.06);
//! the tangential velocity is the upwind one; the side densities follow from the reconstructed pressures by the EOS
//! linearised about each particle (exact for the linear EOS, second order for Tait). Gravity is well balanced: the pressure is reconstructed about the hydrostatic
//! profile, `p_L = p_i + rho_i g . (x_E - x_i) + ...`, so a fluid at rest has no jump at the
//! interface. The laminar viscosity is Morris et al. (1997, `sph_core::terms::viscosity`).
//!
//! Each pair flux is evaluated once, in one orientation (from the particle of lower index to
//! the higher), and the other particle takes its negation: `F_ij = -F_ji` to the last bit for
//! every Riemann solver, so the fluid's mass and momentum are conserved to round-off.
//!
//! Walls (Marongiu et al. 2010): a partial Riemann problem between the fluid state and its
//! mirror (the velocity reflected about the wall normal, the wall particle's extrapolated
//! pressure, `sph_core::boundary`); only its star pressure acts, no mass crosses; the no-slip condition through the viscous term
//! with the walls' extrapolated velocity.

use crate::gradients::Node;
use sph_core::boundary::WallState;
use sph_core::conservative::ConservedRates;
use sph_core::eos::EquationOfState;
use sph_core::pairs::PairShares;
use sph_core::reconstruction::{hydrostatic_pair, Limiter};
use sph_core::riemann::{flux, star_pressure, RiemannChoice};
use sph_core::terms::viscosity::{eta2, laplacian_factor, morris_coefficient, ViscousForm};
use sph_core::{CellList, Kernel, KernelShape, ParticleSet, Vector};

/// The flux pass's pair shares across block cuts (`sph_core::pairs`), kept between
/// evaluations so that the time loop does not allocate.
#[derive(Clone, Debug, Default)]
pub struct PairScratch<const D: usize> {
    shares: PairShares<ConservedRates<D>>,
}

/// What one pair gives the particle of lower index (the other takes `-mass`, `-momentum`
/// and the same `volume`).
#[derive(Clone, Copy, Debug)]
pub struct PairFlux<const D: usize> {
    mass: f64,
    momentum: Vector<D>,
    volume: f64,
}

/// Everything the flux pass reads.
pub struct FluxPass<'a, K: KernelShape, const D: usize> {
    /// The kernel.
    pub kernel: &'a Kernel<K, D>,
    /// The equation of state.
    pub eos: &'a EquationOfState,
    /// The Riemann solver.
    pub riemann: RiemannChoice,
    /// The MUSCL limiter.
    pub limiter: Limiter,
    /// Whether the pressure is reconstructed too (else its jump is first order).
    pub pressure_muscl: bool,
    /// Gravity (zero without): the hydrostatic part of the reconstruction.
    pub gravity: Vector<D>,
    /// Total body acceleration (gravity and body force).
    pub accel: Vector<D>,
    /// Kinematic viscosity (0: inviscid).
    pub nu: f64,
    /// The form of the viscous term between fluid particles.
    pub viscous_form: ViscousForm,
    /// Whether the walls are no-slip (their viscous term applies).
    pub no_slip: bool,
    /// Fluid positions.
    pub x: &'a [Vector<D>],
    /// Fluid nodes.
    pub nodes: &'a [Node<D>],
    /// Fluid cell list.
    pub fluid_list: &'a CellList<D>,
    /// Whether the scene has walls.
    pub has_walls: bool,
    /// Walls.
    pub walls: &'a ParticleSet<D>,
    /// Wall cell list.
    pub wall_list: &'a CellList<D>,
    /// Extrapolated wall states.
    pub wall_state: &'a [WallState<D>],
    /// Unit wall normals into the fluid (zero where unknown: the pair axis stands in).
    pub wall_normal: &'a [Vector<D>],
}

impl<K: KernelShape, const D: usize> FluxPass<'_, K, D> {
    /// Writes every particle's rates. Each fluid pair is evaluated once, by its particle of
    /// lower index, which adds the flux to its own sums and hands the negation (the same
    /// volume rate) to the other (`sph_core::pairs::par_pair_sweep`: the sums do not depend
    /// on the thread count); then each particle adds its walls and the body force.
    pub fn run(&self, rates: &mut [ConservedRates<D>], scratch: &mut PairScratch<D>) {
        use rayon::prelude::*;
        let support = self.kernel.support();
        let eta2 = eta2(self.kernel.h);
        rates.fill(ConservedRates::default());
        self.fluid_list.par_pair_sweep(
            self.x,
            support,
            rates,
            &mut scratch.shares,
            ConservedRates::default(),
            |mut acc, i, j, d, r| {
                // delta = x_j - x_i, from the lower index to the higher.
                let p = self.pair(&self.nodes[i], &self.nodes[j], -d, r, eta2);
                acc.dm += p.mass;
                acc.dq += p.momentum;
                acc.dw += p.volume;
                let share = ConservedRates {
                    dm: -p.mass,
                    dq: -p.momentum,
                    dw: p.volume,
                    v0: Vector::zeros(),
                };
                (acc, share)
            },
            |o, share| {
                o.dm += share.dm;
                o.dq += share.dq;
                o.dw += share.dw;
            },
        );
        rates
            .par_iter_mut()
            .with_min_len(256)
            .enumerate()
            .for_each(|(i, o)| self.finish(i, o, support, eta2));
    }

    /// Particle `i`'s walls, body force and transport velocity, added to its fluid sums.
    #[inline(always)]
    fn finish(&self, i: usize, o: &mut ConservedRates<D>, support: f64, eta2: f64) {
        let me = &self.nodes[i];
        if self.has_walls {
            let (dq, dw) = self.wall_list.fold_neighbours(
                &self.x[i],
                &self.walls.x,
                support,
                (o.dq, o.dw),
                |(dq, dw), k, d, r| {
                    let (q, v) = self.wall_pair(me, k, -d, r, eta2);
                    (dq + q, dw + v)
                },
            );
            (o.dq, o.dw) = (dq, dw);
        }
        o.dq += self.accel * (me.w * me.rho);
        o.v0 = me.v0;
    }

    /// The MUSCL pressure states either side of the midpoint, about the hydrostatic
    /// profile: `delta = x_hi - x_lo`, `g_delta = g . delta`, `b` the centred increment of the
    /// non-hydrostatic pressure.
    #[inline(always)]
    fn pressure_states(&self, lo: &Node<D>, hi: &Node<D>, delta: &Vector<D>) -> (f64, f64) {
        let g_delta = self.gravity.dot(delta);
        let (mut pl, mut pr) = hydrostatic_pair(lo.p, lo.rho, hi.p, hi.rho, g_delta);
        if self.pressure_muscl && self.limiter.reconstructs() {
            let b = (hi.p - lo.p) - 0.5 * (lo.rho + hi.rho) * g_delta;
            pl += 0.5 * self.limiter.phi(lo.grad_p.dot(delta) - lo.rho * g_delta, b);
            pr -= 0.5 * self.limiter.phi(hi.grad_p.dot(delta) - hi.rho * g_delta, b);
        }
        (pl, pr)
    }

    /// The MUSCL velocity states (component by component).
    #[inline(always)]
    fn velocity_states(
        &self,
        lo: &Node<D>,
        v_hi: &Vector<D>,
        grad_hi: Option<&sph_core::terms::gradient::Mat<D>>,
        delta: &Vector<D>,
    ) -> (Vector<D>, Vector<D>) {
        if !self.limiter.reconstructs() {
            return (lo.v, *v_hi);
        }
        // A wall has no slope of its own (phi(0, b) = 0).
        let gr = grad_hi.map_or_else(Vector::zeros, |gh| gh * delta);
        self.limiter
            .pair_vector(&lo.v, v_hi, &(lo.grad_v * delta), &gr)
    }

    /// The flux of a fluid pair, `delta = x_hi - x_lo`.
    #[inline(always)]
    fn pair(&self, lo: &Node<D>, hi: &Node<D>, delta: Vector<D>, r: f64, eta2: f64) -> PairFlux<D> {
        let e = delta * (1.0 / r);
        let (pl, pr) = self.pressure_states(lo, hi, &delta);
        let (vl, vr) = self.velocity_states(lo, &hi.v, Some(&hi.grad_v), &delta);
        let w = 0.5 * (lo.v0 + hi.v0).dot(&e);
        let left = lo.side(pl, vl.dot(&e));
        let right = hi.side(pr, vr.dot(&e));
        let f = flux(self.riemann, self.eos, left, right, w);
        let up = if f.upwind_left { vl } else { vr };
        let tangential = up - e * up.dot(&e);
        let fr = self.kernel.f_ij(r);
        let ww = lo.w * hi.w;
        let coef = ww * (2.0 * fr * r);
        let mut momentum = (e * f.momentum + tangential * f.mass) * coef;
        if self.nu > 0.0 {
            let visc = self.nu * ww * (lo.rho + hi.rho);
            let vij = lo.v - hi.v;
            momentum += self.viscous_form.pair(visc, fr, r * r, eta2, &vij, &delta);
        }
        PairFlux {
            mass: coef * f.mass,
            momentum,
            volume: -0.5 * coef * (hi.v0 - lo.v0).dot(&e),
        }
    }

    /// What wall particle `k` gives fluid node `me` (momentum, volume rate), `delta = x_k -
    /// x_i`: the partial Riemann problem against the mirrored state, the viscous term.
    #[inline(always)]
    fn wall_pair(
        &self,
        me: &Node<D>,
        k: usize,
        delta: Vector<D>,
        r: f64,
        eta2: f64,
    ) -> (Vector<D>, f64) {
        let st = &self.wall_state[k];
        let vol = self.walls.vol[k];
        // The wall's pressure gradient is the hydrostatic one: no slope of its own.
        let c_w = self.eos.sound_speed(st.rho);
        let wall = Node {
            p: st.p,
            rho: st.rho,
            inv_c2: 1.0 / (c_w * c_w),
            grad_p: self.gravity * st.rho,
            ..Node::default()
        };
        let e = delta * (1.0 / r);
        let (pl, pr) = self.pressure_states(me, &wall, &delta);
        let (vl, _) = self.velocity_states(me, &st.v_visc, None, &delta);
        // The mirrored state reflects the velocity about the wall (normal `n` into the fluid;
        // the walls do not move normal to themselves): a fluid sliding along the wall sees no
        // jump, one moving into it a compression.
        let n = self.wall_normal[k];
        let n = if n.norm_squared() > 0.0 { n } else { -e };
        let mirrored = vl - n * (2.0 * vl.dot(&n));
        let left = me.side(pl, vl.dot(&e));
        let right = wall.side(pr, mirrored.dot(&e));
        let p_star = star_pressure(self.riemann, self.eos, left, right);
        let fr = self.kernel.f_ij(r);
        let coef = me.w * vol * (2.0 * fr * r);
        let mut momentum = e * (p_star * coef);
        if self.nu > 0.0 && self.no_slip {
            let visc = morris_coefficient(st.rho * vol, self.nu, 1.0 / me.rho, 1.0 / st.rho);
            momentum +=
                (me.v - st.v_visc) * (me.w * me.rho * laplacian_factor(visc, fr, r * r, eta2));
        }
        (momentum, 0.5 * coef * me.v0.dot(&e))
    }
}
