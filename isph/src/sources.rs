//! The sources of the pressure Poisson equation `-lap p = b` and the role of each fluid
//! particle: the velocity divergence of the predicted field, `rho0 div u* / dt` (Cummins &
//! Rudman 1999), optionally with the density-invariance term `(sigma / sigma0 - 1) rho0 /
//! dt^2` (Shao & Lo 2003); at walls the predicted relative velocity with the normal approach
//! left to the wall condition; where the free surface cuts the support, the first-order term
//! of the Laplacian moved to the source with the previous pressure gradient. Free-surface
//! particles hold the pressure of the layer above them (Dirichlet); without one, the source's
//! mean is removed and one particle pinned.

use crate::method::{Isph, SourceSums};
use crate::options::{LaplacianCorrection, SourceChoice};
use crate::ppe::Role;
use crate::walls::WALL_WET;
use sph_core::frame::Frame;
use sph_core::neighbours::par_gather;
use sph_core::terms::free_surface::NEAR_FRACTION;
use sph_core::terms::viscosity::laplacian_factor;
use sph_core::{Kernel, KernelShape, Vector};

impl<K: KernelShape, const D: usize> Isph<K, D> {
    /// The projection makes `theta u(n+1) + (1 - theta) u(n)` divergence-free
    /// (`projection_theta`): with `u(n+1) = u* - dt grad p / rho`, the source is the
    /// divergence of `u* + c u(n)`, `c = (1 - theta) / theta`, this weight (zero by default).
    /// Whatever `theta`, the pressure is the physical one to first order; with `theta = 1`
    /// the projection removes `dt^2 |grad p|^2 / 2` of kinetic energy a step (u(n) was made
    /// divergence-free half a step behind the positions it is projected at), with
    /// `theta = 1/2` the pressure does no work on the step's mean velocity.
    pub(crate) fn old_velocity_weight(&self) -> f64 {
        (1.0 - self.opts.projection_theta) / self.opts.projection_theta
    }

    /// Sources of `-lap p = b` and the role of each fluid particle.
    pub(crate) fn sources(&mut self, frame: &Frame<K, D>, dt: f64) {
        // Where the support is cut by the free surface, or the particles are not on a
        // lattice, the Laplacian of a linear field is not zero: the first-order term
        // (sum_j a_ij r_ij) . grad p is moved to the source, with the gradient of the
        // previous pressure. Left uncorrected, a hydrostatic pressure on a disordered
        // arrangement is no longer the solution, and the spurious pressure moves the
        // particles further (measured: a tank at rest with walls on all sides, velocities
        // growing from round-off at 7 per second; a periodic channel between two walls the
        // same; corrected, they stay at round-off).
        let correction = self.opts.laplacian_correction;
        let lagged = match correction {
            LaplacianCorrection::All => true,
            LaplacianCorrection::Surface => frame.free_surface,
            LaplacianCorrection::Off => false,
        };
        let everywhere = correction == LaplacianCorrection::All;
        let (mut dry, mut wet) = (std::mem::take(&mut self.dry), std::mem::take(&mut self.wet));
        let mut flags = std::mem::take(&mut self.wall_flags);
        let before = frame.walls.scalar(WALL_WET).unwrap_or(&[]);
        self.dry_walls(frame, before, &mut flags, &mut dry, &mut wet);
        (self.dry, self.wet, self.wall_flags) = (dry, wet, flags);
        let mut gl = std::mem::take(&mut self.grad_p);
        if lagged {
            gl.resize(frame.fluid.len(), Vector::zeros());
            self.pressure_gradient(frame, &mut gl);
        }
        let k = &frame.kernel;
        let support = k.support();
        let (f, w) = (&frame.fluid, &frame.walls);
        let (fl, wl) = (&frame.fluid_list, &frame.wall_list);
        let has_walls = frame.has_walls;
        let c_old = self.old_velocity_weight();
        let (us_raw, v_old) = (&self.u_star, &frame.fluid.v);
        let ue = |i: usize| {
            if c_old == 0.0 {
                us_raw[i]
            } else {
                us_raw[i] + v_old[i] * c_old
            }
        };
        let g = frame.accel.unwrap_or_else(Vector::zeros);
        let wall_a = frame.walls.vector("a");
        let rho0 = frame.rho0;
        let relax = match self.opts.source {
            SourceChoice::Div => 0.0,
            SourceChoice::Density => 1.0,
            SourceChoice::Blend => self.opts.density_relax,
        };
        let need_sigma = relax > 0.0;
        let sigma0 = self.sigma0;
        let surf = &self.surface;
        let free_surface = frame.free_surface;
        let near = NEAR_FRACTION * D as f64;
        let eta2 = self.eta2;
        let glr = &gl;
        let dry = &self.dry;
        let flux = has_walls && self.opts.wall_flux;
        let one_sided = frame.free_surface && self.opts.wall_separation;
        let normals = &self.wall_normal;
        let cut = |i: usize| lagged && (everywhere || surf[i].div_r < near);
        // The fluid pairs in one symmetric sweep: each factor once, the neighbour's volume
        // applied for each side; the kernel sum (where the source reads it) starts from the
        // particle's own term.
        let own_kernel = if need_sigma { k.w(0.0) } else { 0.0 };
        let sums = self.sweeps.sources.sweep(
            fl,
            &f.x,
            support,
            SourceSums::default(),
            |i| SourceSums {
                kernel: f.vol[i] * own_kernel,
                ..SourceSums::default()
            },
            |mut acc: SourceSums<D>, i, j, d, r| {
                let (vi, vj) = (f.vol[i], f.vol[j]);
                let mut share = SourceSums::default();
                if need_sigma {
                    let wr = k.w(r);
                    acc.kernel += vj * wr;
                    share.kernel = vi * wr;
                }
                if r > 0.0 {
                    let fij = k.f_ij(r);
                    if lagged {
                        let t = d * laplacian_factor(-2.0, fij, r * r, eta2);
                        acc.first_order += t * vj;
                        share.first_order = -(t * vi);
                    }
                    let div = (ue(i) - ue(j)).dot(&d) * fij;
                    acc.neg_div += vj * div;
                    share.neg_div = vi * div;
                }
                (acc, share)
            },
            |o, share| o.add(&share),
        );
        par_gather(&mut self.source, |i, out| {
            let xi = f.x[i];
            let ui = ue(i);
            let cut = cut(i);
            // The first-order term where the support is cut (zero elsewhere).
            let first_order = |acc: Vector<D>, vol: f64, d: Vector<D>, r: f64| {
                if !cut || r <= 0.0 {
                    return acc;
                }
                acc + d * laplacian_factor(-2.0 * vol, k.f_ij(r), r * r, eta2)
            };
            let fluid = sums[i];
            let acc = (fluid.first_order, fluid.neg_div, fluid.kernel);
            let (s1, ndiv, sig) = if has_walls {
                wl.fold_neighbours(&xi, &w.x, support, acc, |(s1, a, s), j, d, r| {
                    if dry.get(j).copied().unwrap_or(false) {
                        return (s1, a, s);
                    }
                    // The wall's predicted velocity carries the body force: the Neumann
                    // condition of the wall rows already holds the fluid against it.
                    let aw = wall_a.map_or(g, |aw| g - aw[j]);
                    let uw = w.v[j] * (1.0 + c_old) + aw * dt;
                    let mut rel = ui - uw;
                    if flux && w.v[j] == Vector::<D>::zeros() {
                        // The wall condition takes out the normal approach (ppe::WallFlux).
                        let n = normals[j];
                        let un = rel.dot(&n);
                        if !one_sided || un < 0.0 {
                            rel -= n * un;
                        }
                    }
                    (
                        first_order(s1, w.vol[j], d, r),
                        a + w.vol[j] * rel.dot(&d) * k.f_ij(r),
                        s + w.vol[j] * k.w(r),
                    )
                })
            } else {
                acc
            };
            let lag = if cut { s1.dot(&glr[i]) } else { 0.0 };
            let mut b = rho0 * ndiv / dt + lag;
            if need_sigma && !(free_surface && surf[i].div_r < near) {
                b += relax * rho0 * (sig / sigma0 - 1.0) / (dt * dt);
            }
            *out = b;
        });
        self.grad_p = gl;
        // Roles: free-surface particles hold the pressure of the layer above them.
        let depth = self.opts.surface_offset * frame.dx;
        let mut any_dirichlet = false;
        for i in 0..frame.fluid.len() {
            self.role[i] = if frame.free_surface && self.on_surface[i] {
                any_dirichlet = true;
                // The surface lies `depth` above the particle where it faces up; the normal
                // is only a kernel estimate (tilted at walls), so its tilt enters smoothly.
                let gn = g.norm();
                let up = if gn > 0.0 {
                    -g.dot(&self.surface[i].normal) / gn
                } else {
                    0.0
                };
                Role::Dirichlet(rho0 * depth * gn * ((up - 0.3) / 0.5).clamp(0.0, 1.0))
            } else {
                Role::Unknown
            };
        }
        if !any_dirichlet {
            // Nothing fixes the pressure level: remove the mean of the source (the
            // compatibility condition of the singular problem) and pin one particle.
            let (sv, sb) = frame
                .fluid
                .vol
                .iter()
                .zip(&self.source)
                .fold((0.0, 0.0), |(sv, sb), (v, b)| (sv + v, sb + v * b));
            let mean = sb / sv;
            for b in &mut self.source {
                *b -= mean;
            }
            self.role[0] = Role::Dirichlet(0.0);
        }
    }
}

/// `sum_j V W(|x_i - x_j|)` over a full lattice of spacing `dx` around a particle.
pub(crate) fn lattice_kernel_sum<K: KernelShape, const D: usize>(k: &Kernel<K, D>, dx: f64) -> f64 {
    lattice_sum(k, dx, |r| k.w(r))
}

/// `sum_j V f(|x_i - x_j|)` over a full lattice of spacing `dx` around a particle, `j = i`
/// included (`r = 0`) and the support with a layer to spare.
pub(crate) fn lattice_sum<K: KernelShape, const D: usize>(
    k: &Kernel<K, D>,
    dx: f64,
    f: impl Fn(f64) -> f64,
) -> f64 {
    let m = (k.support() / dx).ceil() as i64 + 1;
    let vol = dx.powi(D as i32);
    let mut idx = [-m; D];
    let mut s = 0.0;
    loop {
        let r = Vector::<D>::from_fn(|a, _| idx[a] as f64 * dx).norm();
        s += vol * f(r);
        let mut a = 0;
        loop {
            if a == D {
                return s;
            }
            idx[a] += 1;
            if idx[a] <= m {
                break;
            }
            idx[a] = -m;
            a += 1;
        }
    }
}
