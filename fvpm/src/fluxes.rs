//! The two passes of one FVPM rate evaluation over the interface geometry
//! ([`crate::InterfaceVectors`], fixed for the step): the particle pass ([`NodePass`]: state,
//! velocity gradient, transport velocity) and the flux pass ([`FluxPass`]).
//!
//! # Equations (Hietel, Steiner & Struckmeier 2000; Nestor, Basa, Lastiwka & Quinlan 2009)
//! For the conserved variables `U_i = V_i (rho, rho v)_i` of particle i,
//!
//! `d(V_i U_i)/dt = - sum_j [F(U_ij) . beta_ij - U_ij (Gamma_ij . x'_j - Gamma_ji . x'_i)]
//!                  - F_i^b . beta_i^b - F_i^f . beta_i^f + V_i rho_i a`,
//!
//! and `dV_i/dt = sum_j (Gamma_ij . x'_j - Gamma_ji . x'_i) + beta_i^f . x'_i`, `x'` the
//! particle velocity. Along `n = beta_ij / |beta_ij|` the bracket is the flux of a Riemann
//! problem in a frame moving at `w = (Gamma_ij . x'_j - Gamma_ji . x'_i) / |beta_ij|`
//! (`sph_core::riemann::flux`), so a uniform flow carried by any particle motion has no flux.
//! The left and right states are MUSCL reconstructions of the velocity at the pair midpoint
//! (`sph_core::reconstruction`, from the gradient `grad v_i = G_i M_i^-1`,
//! `G_i = sum_j (v_j - v_i) beta_ij^T`, `M_i = sum_j (x_j - x_i) beta_ij^T`, exact for linear
//! fields); the pressure jump is first order, about the hydrostatic profile
//! `p_i + rho_i g . (x - x_i)` so that a fluid at rest has none. Gravity is well balanced:
//! `rho0 g` enters as the flux of the potential `-rho0 g . x` added to every interface,
//! wall and free-surface pressure (only `(rho - rho0) g` stays a source), so that a fluid
//! whose `p - rho0 g . x` is constant feels no force, whatever the geometry, by the geometric
//! conservation law. The free surface lies half a spacing beyond its particles (where the
//! scene put it), not at the edge of their supports. The viscous flux is
//! `mu grad v_ij . beta_ij` with the interface gradient `grad v_ij = mean + ((v_j - v_i) / r -
//! mean . e) e^T` (the mean of the two particle gradients, its component along the pair
//! replaced by the two-point difference; consistent for quadratic fields).
//!
//! Walls (the box faces, [`crate::walls`]): no mass crosses; the pressure is the star pressure
//! of the partial Riemann problem between the particle and its mirror state, at the face
//! about the hydrostatic profile; no-slip walls add the shear `mu (v_wall - v_i)_t / d` over
//! the boundary vector, `d` the distance to the face. The free surface (`beta_i^f`, the edge
//! of the covered region) carries the outside pressure and moves with the particle.
//!
//! Each pair is evaluated once, in the row of its lower index, and stored per entry; the
//! gather then adds each particle's entries in row order (the higher index takes the
//! negation), so `F_ij = -F_ji` to the last bit and the sums do not depend on the thread
//! count.

use crate::interface::InterfaceVectors;
use crate::options::Motion;
use crate::rows::{leaf_count, par_rows, PerEntry};
use crate::walls::BoxWalls;
use sph_core::conservative::ConservedRates;
use sph_core::eos::EquationOfState;
use sph_core::neighbours::par_gather;
use sph_core::reconstruction::{hydrostatic_pair, Limiter};
use sph_core::riemann::{flux, star_pressure, RiemannChoice, Side};
use sph_core::terms::free_surface::min_eigenvalue;
use sph_core::terms::gradient::{guarded_inverse, moment_term, Mat};
use sph_core::terms::shifting::{anti_clustering_weight, cap_length, near_surface};
use sph_core::{Kernel, KernelShape, ParticleSet, Vector};

/// Below this smallest eigenvalue of `M_i / (2 V_i)` the velocity gradient is not used (a
/// particle with a few neighbours on one side).
const GRADIENT_GUARD: f64 = 0.2;

/// What the fluxes read of one particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Node<const D: usize> {
    /// Velocity.
    pub v: Vector<D>,
    /// Particle (transport) velocity `x'`.
    pub v0: Vector<D>,
    /// Pressure.
    pub p: f64,
    /// Density.
    pub rho: f64,
    /// `1 / c^2` at the particle's density.
    pub inv_c2: f64,
    /// Velocity gradient `d v_a / d x_b` (zero at first order).
    pub grad_v: Mat<D>,
}

impl<const D: usize> Default for Node<D> {
    fn default() -> Self {
        Self {
            v: Vector::zeros(),
            v0: Vector::zeros(),
            p: 0.0,
            rho: 0.0,
            inv_c2: 0.0,
            grad_v: Mat::zeros(),
        }
    }
}

impl<const D: usize> Node<D> {
    /// The node of a particle's own state (no gradient, the transport velocity its velocity).
    pub fn of_state(v: Vector<D>, p: f64, rho: f64, eos: &EquationOfState) -> Self {
        let c = eos.sound_speed(rho);
        Self {
            v,
            v0: v,
            p,
            rho,
            inv_c2: 1.0 / (c * c),
            grad_v: Mat::zeros(),
        }
    }

    /// A Riemann side from a pressure `p` at the interface, as a density through the EOS
    /// linearised about this particle, and a normal velocity `u`.
    #[inline(always)]
    fn side(&self, p: f64, u: f64) -> Side {
        Side::linearised(self.rho, self.p, self.inv_c2, p, u)
    }

    /// The pressure at a wall face `offset` away along `axis` (`sign` the outward direction
    /// of the face): the star pressure of the partial Riemann problem between this particle,
    /// its pressure carried to the face along the hydrostatic profile (`gravity` the component
    /// along the axis), and its mirror state (the normal velocity reversed).
    #[inline(always)]
    pub fn face_pressure(
        &self,
        riemann: RiemannChoice,
        eos: &EquationOfState,
        gravity: f64,
        axis: usize,
        offset: f64,
        sign: f64,
    ) -> f64 {
        let p = self.p + self.rho * gravity * offset;
        let u = self.v[axis] * sign;
        let side = self.side(p, u);
        star_pressure(
            riemann,
            eos,
            side,
            Side {
                rho: side.rho,
                u: -u,
            },
        )
    }
}

/// One pair's flux for its lower-index particle (the other takes `-mass`, `-momentum`,
/// `-volume`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairFlux<const D: usize> {
    mass: f64,
    momentum: Vector<D>,
    volume: f64,
}

impl<const D: usize> Default for PairFlux<D> {
    fn default() -> Self {
        Self {
            mass: 0.0,
            momentum: Vector::zeros(),
            volume: 0.0,
        }
    }
}

/// The particle pass: nodes from the fluid state and the geometry.
pub struct NodePass<'a, K: KernelShape, const D: usize> {
    /// The geometry of the step.
    pub geometry: &'a InterfaceVectors<D>,
    /// The fluid.
    pub fluid: &'a ParticleSet<D>,
    /// The equation of state.
    pub eos: &'a EquationOfState,
    /// The box faces.
    pub walls: &'a BoxWalls<D>,
    /// Whether the velocity gradient is needed (MUSCL or viscosity).
    pub gradients: bool,
    /// The particle motion.
    pub motion: Motion,
    /// The kernel of the correction velocity (support: the pair reach).
    pub kernel: &'a Kernel<K, D>,
    /// `W(dx)`, the reference of the anti-clustering weight.
    pub w_dx: f64,
    /// `coeff h U` of the correction velocity.
    pub correction_scale: f64,
    /// Largest correction speed (the flow's largest speed).
    pub max_correction: f64,
    /// Whether the scene has a free surface.
    pub free_surface: bool,
    /// Distance to a face below which the particle velocity towards it is scaled down (the
    /// support radius).
    pub face_slowdown: f64,
}

impl<K: KernelShape, const D: usize> NodePass<'_, K, D> {
    /// Writes every particle's node.
    pub fn run(&self, nodes: &mut [Node<D>]) {
        let (f, g) = (self.fluid, self.geometry);
        par_gather(nodes, |i, node| {
            let c = self.eos.sound_speed(f.rho[i]);
            *node = Node {
                v: f.v[i],
                v0: match self.motion {
                    Motion::Eulerian => Vector::zeros(),
                    _ => f.v[i],
                },
                p: f.p[i],
                rho: f.rho[i],
                inv_c2: 1.0 / (c * c),
                grad_v: Mat::zeros(),
            };
            let row = g.pairs.row(i);
            if self.gradients {
                let (mut grad, mut moment) = (Mat::<D>::zeros(), Mat::<D>::zeros());
                for e in row.clone() {
                    let j = g.pairs.neighbour[e] as usize;
                    let b = g.beta[e].transpose();
                    grad += (f.v[j] - f.v[i]) * b;
                    moment -= g.pairs.r_ij[e] * b;
                }
                let scale = 1.0 / (2.0 * f.vol[i]);
                if let Some(inv) = guarded_inverse(&(moment * scale), GRADIENT_GUARD) {
                    node.grad_v = grad * scale * inv;
                }
            }
            if self.motion == Motion::Corrected {
                node.v0 += self.correction(i);
            }
            if self.motion != Motion::Eulerian {
                self.slow_towards_faces(&f.x[i], &mut node.v0);
            }
        });
    }

    /// Scales the particle velocity towards a face (of the box or of an obstacle, the
    /// component towards its nearest point) by the distance to it over the support radius
    /// (below one radius), so that no particle centre reaches a wall: a particle at the wall
    /// moves along it. The fluxes carry the difference to the flow velocity (ALE).
    #[inline(always)]
    fn slow_towards_faces(&self, x: &Vector<D>, v0: &mut Vector<D>) {
        let d = &self.walls.domain;
        let (lo, hi) = (d.min(), d.max());
        for a in (0..D).filter(|&a| !d.periodic()[a]) {
            let upper = !(v0[a] < 0.0);
            if d.is_open(a, upper) {
                // The fluid leaves there, particles with it.
                continue;
            }
            let gap = if upper { hi[a] - x[a] } else { x[a] - lo[a] };
            if gap < self.face_slowdown {
                v0[a] *= (gap / self.face_slowdown).max(0.0);
            }
        }
        for o in d.obstacles() {
            let (n, gap) = o.away(x);
            let towards = v0.dot(&n);
            if gap < self.face_slowdown && towards < 0.0 {
                *v0 -= n * (towards * (1.0 - gap / self.face_slowdown));
            }
        }
    }

    /// The correction velocity of particle i: `-coeff h U grad C` with the anti-clustering
    /// concentration gradient of Sun et al. (2017) over the pairs, tangential at a free
    /// surface (its normal from `beta_i^f`) and along the faces the kernel reaches (no
    /// particles beyond them to push back).
    fn correction(&self, i: usize) -> Vector<D> {
        let (f, g) = (self.fluid, self.geometry);
        // The moment matrix only serves the free-surface rule.
        let (mut conc, mut moment) = (Vector::<D>::zeros(), Mat::<D>::zeros());
        for e in g.pairs.row(i) {
            let j = g.pairs.neighbour[e] as usize;
            let d = g.pairs.r_ij[e];
            let (w, fr) = self.kernel.w_and_f_ij(d.norm());
            let grad = d * fr;
            conc += grad * (f.vol[j] * anti_clustering_weight(w / self.w_dx));
            if self.free_surface {
                moment -= moment_term(&grad, f.vol[j], &d);
            }
        }
        let mut shift = -conc * self.correction_scale;
        if self.free_surface {
            // On the surface where the supports leave it uncovered (beta_f, its outward
            // normal); near it by the moment eigenvalue, the normal against the
            // concentration gradient.
            let bf = g.beta_free[i];
            let on = bf.norm_squared() > 0.0;
            shift = near_surface(shift, min_eigenvalue(&moment), on, || {
                if on {
                    bf
                } else {
                    -conc
                }
            });
        }
        let support = self.kernel.support();
        let (lo, hi) = (self.walls.domain.min(), self.walls.domain.max());
        let x = f.x[i];
        let d = &self.walls.domain;
        for a in (0..D).filter(|&a| !d.periodic()[a]) {
            if (x[a] - lo[a] < support && !d.is_open(a, false))
                || (hi[a] - x[a] < support && !d.is_open(a, true))
            {
                shift[a] = 0.0;
            }
        }
        for o in d.obstacles() {
            let (n, gap) = o.away(&x);
            if gap < support {
                shift -= n * shift.dot(&n);
            }
        }
        cap_length(shift, self.max_correction)
    }
}

/// The flux pass: pair fluxes, then each particle's rates.
pub struct FluxPass<'a, const D: usize> {
    /// The geometry of the step.
    pub geometry: &'a InterfaceVectors<D>,
    /// The nodes.
    pub nodes: &'a [Node<D>],
    /// Volumes of the current state.
    pub volume: &'a [f64],
    /// Positions of the current state (distance to the faces).
    pub x: &'a [Vector<D>],
    /// The equation of state.
    pub eos: &'a EquationOfState,
    /// The Riemann solver.
    pub riemann: RiemannChoice,
    /// The MUSCL limiter.
    pub limiter: Limiter,
    /// Gravity (the hydrostatic part of the reconstruction).
    pub gravity: Vector<D>,
    /// Total body acceleration.
    pub accel: Vector<D>,
    /// Kinematic viscosity (0: inviscid).
    pub nu: f64,
    /// Whether the walls are no-slip.
    pub no_slip: bool,
    /// The box faces.
    pub walls: &'a BoxWalls<D>,
    /// The pressure outside a free surface.
    pub outside_pressure: f64,
    /// The smallest particle-to-face distance of the wall shear (a guard).
    pub min_wall_distance: f64,
    /// Reference density: the gravity potential is `-rho0 g . x`.
    pub rho0: f64,
    /// How far beyond a free-surface particle the surface lies (half a spacing).
    pub surface_offset: f64,
}

impl<const D: usize> FluxPass<'_, D> {
    /// Writes every particle's rates, using `pair` (one entry per geometry entry) as scratch.
    pub fn run(&self, pair: &mut Vec<PairFlux<D>>, rates: &mut [ConservedRates<D>]) {
        let g = self.geometry;
        pair.resize(g.pairs.entries(), PairFlux::default());
        let mut none = vec![(); leaf_count(g.pairs.len())];
        par_rows(
            &g.pairs.offsets,
            PerEntry(pair.as_mut_slice()),
            &mut none,
            &|i, PerEntry(out), _: &mut ()| {
                for (k, e) in g.pairs.row(i).enumerate() {
                    let j = g.pairs.neighbour[e] as usize;
                    if j > i {
                        out[k] = self.pair(i, j, e);
                    }
                }
            },
        );
        let pair = &*pair;
        par_gather(rates, |i, r| {
            let (mut dm, mut dq, mut dw) = (0.0, Vector::<D>::zeros(), 0.0);
            for e in g.pairs.row(i) {
                let j = g.pairs.neighbour[e] as usize;
                if j > i {
                    let p = &pair[e];
                    dm += p.mass;
                    dq += p.momentum;
                    dw += p.volume;
                } else {
                    let p = &pair[g.pairs.mirror[e] as usize];
                    dm -= p.mass;
                    dq -= p.momentum;
                    dw -= p.volume;
                }
            }
            let me = &self.nodes[i];
            let bf = g.beta_free[i];
            let len = bf.norm();
            if len > 0.0 {
                let surface = self.x[i] + bf * (self.surface_offset / len);
                dq -= bf * (self.outside_pressure + self.potential(&surface));
                dw += bf.dot(&me.v0);
            }
            dq += self.wall_momentum(i, me);
            // rho0 g is in the fluxes, as the potential.
            dq += (self.accel * me.rho - self.gravity * self.rho0) * self.volume[i];
            *r = ConservedRates {
                dm,
                dq,
                dw,
                v0: me.v0,
            };
        });
    }

    /// The gravity potential `-rho0 g . x`, whose flux is the body force `rho0 g` (the
    /// well-balanced form: a fluid at rest has `p + potential` constant, and the geometric
    /// conservation law leaves it no force).
    #[inline(always)]
    fn potential(&self, x: &Vector<D>) -> f64 {
        -self.rho0 * self.gravity.dot(x)
    }

    /// The flux of pair (i, j), i < j, at entry e of row i.
    #[inline(always)]
    fn pair(&self, i: usize, j: usize, e: usize) -> PairFlux<D> {
        let g = self.geometry;
        let beta = g.beta[e];
        let area = beta.norm();
        if !(area > 0.0) {
            return PairFlux::default();
        }
        let n = beta / area;
        let (lo, hi) = (&self.nodes[i], &self.nodes[j]);
        let volume = g.gamma[e].dot(&hi.v0) - g.gamma_rev[e].dot(&lo.v0);
        let w = volume / area;
        let delta = -g.pairs.r_ij[e];
        let (pl, pr) = hydrostatic_pair(lo.p, lo.rho, hi.p, hi.rho, self.gravity.dot(&delta));
        let (vl, vr) = if self.limiter.reconstructs() {
            self.limiter
                .pair_vector(&lo.v, &hi.v, &(lo.grad_v * delta), &(hi.grad_v * delta))
        } else {
            (lo.v, hi.v)
        };
        let dv = hi.v - lo.v;
        let left = lo.side(pl, vl.dot(&n));
        let right = hi.side(pr, vr.dot(&n));
        let f = flux(self.riemann, self.eos, left, right, w);
        let up = if f.upwind_left { vl } else { vr };
        let tangential = up - n * up.dot(&n);
        let midpoint = self.x[i] + delta * 0.5;
        let p_total = f.momentum + self.potential(&midpoint);
        let mut momentum = -(n * p_total + tangential * f.mass) * area;
        if self.nu > 0.0 {
            let r = delta.norm();
            let e_ij = delta / r;
            let mean = (lo.grad_v + hi.grad_v) * 0.5;
            let along = dv / r - mean * e_ij;
            let mu = self.nu * 0.5 * (lo.rho + hi.rho);
            momentum += (mean * beta + along * e_ij.dot(&beta)) * mu;
        }
        PairFlux {
            mass: -f.mass * area,
            momentum,
            volume,
        }
    }

    /// The momentum the walls give particle i (the box faces, then the obstacle faces its
    /// support meets): per face, the star pressure of the partial Riemann problem against
    /// the mirror state, and the wall shear on no-slip walls.
    #[inline(always)]
    fn wall_momentum(&self, i: usize, me: &Node<D>) -> Vector<D> {
        let bw = self.geometry.beta_wall[i];
        let mut dq = Vector::<D>::zeros();
        if bw.norm_squared() > 0.0 {
            let periodic = self.walls.domain.periodic();
            for a in (0..D).filter(|&a| !periodic[a] && bw[a] != 0.0) {
                let face = self.walls.face_position(a, bw[a]);
                let velocity = self.walls.face_velocity(a, bw[a]);
                dq += self.face_momentum(i, me, a, bw[a].signum(), bw[a].abs(), face, velocity);
            }
        }
        if let Some(faces) = self.geometry.obstacle.get(i) {
            let solid = self.walls.domain.obstacle_faces();
            for (n, area) in faces.iter() {
                let f = &solid[n];
                let still = Vector::<D>::zeros();
                dq += self.face_momentum(i, me, f.axis, f.sign(), area, f.position, still);
            }
        }
        dq
    }

    /// The momentum of one wall face normal to axis `a` at `face`, its normal out of the
    /// fluid `sign e_a`, with `int psi_i dS = area` and tangential velocity `velocity`.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn face_momentum(
        &self,
        i: usize,
        me: &Node<D>,
        a: usize,
        sign: f64,
        area: f64,
        face: f64,
        velocity: Vector<D>,
    ) -> Vector<D> {
        let mut dq = Vector::<D>::zeros();
        let offset = face - self.x[i][a];
        let p_star = me.face_pressure(self.riemann, self.eos, self.gravity[a], a, offset, sign);
        let mut at_face = self.x[i];
        at_face[a] = face;
        dq[a] -= sign * area * (p_star + self.potential(&at_face));
        if self.nu > 0.0 && self.no_slip {
            let mut dv = velocity - me.v;
            dv[a] = 0.0;
            let d = offset.abs().max(self.min_wall_distance);
            dq += dv * (self.nu * me.rho * area / d);
        }
        dq
    }
}
