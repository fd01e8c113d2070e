//! One projection step (Cummins & Rudman 1999; Lind, Xu, Stansby & Rogers 2012): predict,
//! find the free surface, assemble and solve the pressure Poisson equation, correct the
//! velocity with the pressure gradient `u = u* - dt grad p / rho0` (renormalised where the
//! moment matrix is well conditioned, `sph_core::terms::gradient`), move the particles and
//! shift them. The default motion is drift-kick-drift (Stoermer-Verlet): half a step with
//! the old velocity, the projection at those positions, half a step with the new one. It is
//! symplectic, so an oscillation (a surface wave, particles about a hydrostatic balance) is
//! neither damped nor amplified by the time stepping; moving with the mean of the old and
//! new velocities after a projection at the step's start (Lind et al. 2012, `advection =
//! trapezoid`) amplifies it by `1 + (omega dt)^2 / 2` a step.

use crate::linear::SolveReport;
use crate::method::{Isph, Surface, MIN_MOMENT_EIGENVALUE};
use crate::options::{Advection, SurfaceDetection};
use crate::ppe::{assemble, Ppe, PpeInput, Role};
use rayon::prelude::*;
use sph_core::boundary::WallSlip;
use sph_core::frame::Frame;
use sph_core::neighbours::par_gather;
use sph_core::terms::free_surface::{mark_free_surface, position_divergence, ScanWalls};
use sph_core::terms::gradient::{renormalise_guarded, GradientSet, RawGradients};
use sph_core::terms::wall_normals::{estimate_wall_normals, off_the_walls};
use sph_core::{KernelShape, SolverError, Vector};

/// How near (in spacings) a wall particle must be to a free-surface particle for its velocity
/// into the walls to be removed ([`Isph::keep_off_the_walls`]): a quarter spacing nearer than
/// a particle resting on the wall.
pub const CONTACT_SURFACE: f64 = 0.75;

/// The same for any particle: half a spacing, where it has passed the wall line.
pub const CONTACT_INSIDE: f64 = 0.5;

impl<K: KernelShape, const D: usize> Isph<K, D> {
    fn record(&mut self, frame: &mut Frame<K, D>, rep: &SolveReport, rows: usize) {
        self.stats.solves += 1;
        self.stats.iterations += rep.iterations as u64;
        self.stats.reused_setups += u64::from(rep.reused_setup);
        self.stats.last = *rep;
        self.stats.rows = rows;
        frame.timings.add("ppe_factorisation", rep.factorisation_s);
        frame.timings.add("ppe_solve", rep.solve_s);
        if rep.residual > self.stats.max_residual {
            self.stats.max_residual = rep.residual;
        }
    }

    /// One projection step of length `dt` (public for tests: no time bookkeeping).
    pub fn project(
        &mut self,
        frame: &mut Frame<K, D>,
        dt: f64,
    ) -> Result<SolveReport, SolverError> {
        self.dt = dt;
        let leapfrog = self.opts.advection == Advection::Leapfrog;
        if leapfrog {
            // Drift: the projection sees the half-step positions.
            frame.timed("integrate", |frame| {
                let spec = frame.fluid_list.spec().clone();
                let f = &mut frame.fluid;
                for (x, v) in f.x.iter_mut().zip(&f.v) {
                    *x += v * (0.5 * dt);
                    spec.wrap(x);
                }
            });
            frame.invalidate_index();
        }
        if !frame.index_current() {
            // ISPH carries no per-particle arrays between steps: nothing to reorder with
            // the fluid.
            frame.refresh_neighbours(|_, _| {});
        }
        let n = frame.fluid.len();
        self.u_star.resize(n, Vector::zeros());
        self.surface.resize(n, Surface::default());
        self.on_surface.resize(n, false);
        self.shift.resize(n, Vector::zeros());
        self.role.resize(n, Role::Unknown);
        self.source.resize(n, 0.0);
        if frame.has_walls && frame.nu > 0.0 && frame.slip == WallSlip::NoSlip {
            frame.timed("walls", |frame| self.walls_pass(frame));
        }
        frame.timed("predict", |frame| self.predict(frame, dt));
        let scan = frame.free_surface && self.opts.surface_detection == SurfaceDetection::Scan;
        let scan_walls = frame.has_walls && scan;
        if frame.has_walls && self.opts.wall_flux {
            let g = frame.accel.unwrap_or_else(Vector::zeros) * dt;
            self.u_adv.clear();
            self.u_adv.extend(self.u_star.iter().map(|u| u - g));
            // The constraint on theta u(n+1) + (1 - theta) u(n) (`crate::sources`).
            let c_old = self.old_velocity_weight();
            if c_old != 0.0 {
                for (u, v) in self.u_adv.iter_mut().zip(&frame.fluid.v) {
                    *u += v * c_old;
                }
            }
        }
        // The wall normals serve the wall flux, the scan and the shifting at a free surface.
        if frame.has_walls && (self.opts.wall_flux || frame.free_surface) && !self.normals_given {
            estimate_wall_normals(
                &frame.kernel,
                &frame.walls.x,
                &frame.fluid.x,
                &frame.fluid_list,
                &mut self.wall_normal,
            );
        }
        if frame.free_surface {
            frame.timed("free_surface", |frame| {
                position_divergence(
                    &frame.kernel,
                    &frame.fluid.x,
                    &frame.fluid.vol,
                    &frame.fluid_list,
                    frame.wall_positions(),
                    &frame.walls.vol,
                    &frame.wall_list,
                    &mut self.surface,
                );
                match self.opts.surface_detection {
                    SurfaceDetection::Scan => mark_free_surface(
                        &frame.kernel,
                        self.opts.surface_threshold,
                        &self.surface,
                        &frame.fluid.x,
                        &frame.fluid_list,
                        scan_walls.then_some(ScanWalls {
                            x: &frame.walls.x,
                            list: &frame.wall_list,
                            normals: &self.wall_normal,
                        }),
                        &mut self.on_surface,
                    ),
                    SurfaceDetection::Divergence => {
                        let limit = self.opts.surface_threshold * D as f64;
                        for (on, s) in self.on_surface.iter_mut().zip(&self.surface) {
                            *on = s.div_r < limit;
                        }
                    }
                }
            });
        }
        frame.timed("ppe_sources", |frame| self.sources(frame, dt));
        if frame.has_walls {
            // This step's wall weight test, kept with the walls (and so checkpointed).
            let k = frame.walls.add_scalar(crate::walls::WALL_WET, 0.0);
            for (kept, &wet) in frame.walls.scalars[k].1.iter_mut().zip(&self.wet) {
                *kept = f64::from(u8::from(wet));
            }
        }
        let mut ppe = frame.timed("ppe_assembly", |frame| self.assemble(frame));
        if self.opts.pin_floating {
            // Each pass pins a particle of every floating block; the pieces a block may
            // split into each hold a neighbour of its pinned particle.
            while frame.timed("ppe_floating", |frame| self.pin_floating(frame, &ppe)) {
                ppe = frame.timed("ppe_assembly", |frame| self.assemble(frame));
            }
        }
        let rep = self.solve(frame, &ppe)?;
        self.record(frame, &rep, ppe.b.len());
        let mut v_old = std::mem::take(&mut self.v_old);
        v_old.clear();
        v_old.extend_from_slice(&frame.fluid.v);
        frame.timed("correct", |frame| self.correct(frame, dt));
        if self.opts.wall_contact && frame.free_surface && frame.has_walls {
            frame.timed("wall_contact", |frame| self.keep_off_the_walls(frame));
        }
        if self.opts.shifting {
            frame.timed("shifting", |frame| self.shifting_pass(frame, dt));
            if self.opts.shift_correct {
                frame.timed("shifting", |frame| self.shift_velocity_correction(frame));
            }
        }
        frame.timed("integrate", |frame| {
            let shifting = self.opts.shifting;
            let f = &mut frame.fluid;
            for (i, (x, (v0, v1))) in f.x.iter_mut().zip(v_old.iter().zip(&f.v)).enumerate() {
                *x += if leapfrog {
                    v1 * (0.5 * dt)
                } else {
                    (v0 + v1) * (0.5 * dt)
                };
                if shifting {
                    *x += self.shift[i];
                }
            }
            let spec = frame.fluid_list.spec().clone();
            for x in &mut frame.fluid.x {
                spec.wrap(x);
            }
        });
        frame.invalidate_index();
        self.v_old = v_old;
        Ok(rep)
    }

    /// Gives the highest fluid particle (against gravity; the smallest id without gravity or
    /// on a tie) of each block of `ppe` that no Dirichlet value holds
    /// (`crate::floating::FloatingBlocks`) the ambient pressure, 0; returns whether it
    /// pinned any (a block of wall rows alone has no particle to pin, and is left as it is).
    pub(crate) fn pin_floating(&mut self, frame: &Frame<K, D>, ppe: &Ppe) -> bool {
        let mut search = std::mem::take(&mut self.floating);
        let pinned = self.pin_blocks(frame, ppe, search.find(&ppe.a));
        self.floating = search;
        pinned
    }

    /// Pins the highest fluid particle of each of `blocks` (rows of `ppe`).
    fn pin_blocks(&mut self, frame: &Frame<K, D>, ppe: &Ppe, blocks: &[Vec<usize>]) -> bool {
        if blocks.is_empty() {
            return false;
        }
        let mut fluid_of = vec![usize::MAX; ppe.b.len()];
        for (i, r) in ppe.fluid_row.iter().enumerate() {
            if let Some(r) = r {
                fluid_of[*r] = i;
            }
        }
        let up = frame
            .accel
            .filter(|g| g.norm() > 0.0)
            .map_or(Vector::<D>::zeros(), |g| -g / g.norm());
        let f = &frame.fluid;
        let mut pinned = false;
        for rows in blocks {
            let top = rows
                .iter()
                .map(|&r| fluid_of[r])
                .filter(|&i| i != usize::MAX)
                .max_by(|&a, &b| {
                    up.dot(&f.x[a])
                        .total_cmp(&up.dot(&f.x[b]))
                        .then(f.id[b].cmp(&f.id[a]))
                });
            let Some(top) = top else { continue };
            self.role[top] = Role::Dirichlet(0.0);
            self.stats.pinned += 1;
            pinned = true;
        }
        pinned
    }

    /// The pressure Poisson system of this step (`crate::ppe::assemble`).
    pub(crate) fn assemble(&self, frame: &Frame<K, D>) -> Ppe {
        let empty: [Vector<D>; 0] = [];
        let wall_dry = &self.dry;
        let wall_flux = (frame.has_walls && self.opts.wall_flux).then(|| crate::ppe::WallFlux {
            rho_over_dt: frame.rho0 / self.dt,
            fluid_v: &self.u_adv,
            wall_v: &frame.walls.v,
            wall_normal: &self.wall_normal,
            one_sided: frame.free_surface && self.opts.wall_separation,
        });
        let wall_gradient = &self.wall_gradient;
        assemble(&PpeInput {
            kernel: &frame.kernel,
            eta2: self.eta2,
            fluid_x: &frame.fluid.x,
            fluid_vol: &frame.fluid.vol,
            fluid_id: &frame.fluid.id,
            fluid_list: &frame.fluid_list,
            role: &self.role,
            source: &self.source,
            wall_x: if frame.has_walls {
                &frame.walls.x
            } else {
                &empty
            },
            wall_vol: &frame.walls.vol,
            wall_list: &frame.wall_list,
            wall_gradient,
            wall_dry,
            wall_flux,
        })
    }

    /// Solves the assembled system (previous pressures as the initial guess) and scatters
    /// the pressures to the particles.
    pub(crate) fn solve(
        &mut self,
        frame: &mut Frame<K, D>,
        ppe: &Ppe,
    ) -> Result<SolveReport, SolverError> {
        let n = ppe.b.len();
        let mut x = vec![0.0; n];
        // The guess must agree with the Dirichlet values: where one particle is pinned, the
        // previous pressure is shifted to its level (a constant offset is the slowest mode).
        let offset = match ppe.fluid_row.iter().position(Option::is_none) {
            Some(i) if !frame.free_surface => frame.fluid.p[i],
            _ => 0.0,
        };
        // A source at round-off level (a divergence-free lattice) is no source: a relative
        // tolerance on it would chase noise.
        let mean_vol = frame.fluid.vol.iter().sum::<f64>() / frame.fluid.len() as f64;
        let b_scale = mean_vol * frame.rho0 * frame.u_ref.max(1e-12)
            / (frame.kernel.h * self.dt.max(1e-300))
            * (n as f64).sqrt();
        let nb = ppe.b.iter().map(|b| b * b).sum::<f64>().sqrt();
        let mut b_owned;
        let mut b = &ppe.b;
        if nb < 1e-11 * b_scale {
            b_owned = ppe.b.clone();
            b_owned.iter_mut().for_each(|v| *v = 0.0);
            b = &b_owned;
        }
        for (i, r) in ppe.fluid_row.iter().enumerate() {
            if let Some(r) = r {
                x[*r] = frame.fluid.p[i] - offset;
            }
        }
        for (w, r) in ppe.wall_row.iter().enumerate() {
            if let Some(r) = r {
                x[*r] = frame.walls.p[w] - offset;
            }
        }
        let rep = self
            .linear
            .solve(&ppe.a, b, &mut x)
            .map_err(SolverError::LinearSolver)?;
        if !rep.residual.is_finite() || rep.residual > 1e-3_f64.max(100.0 * self.opts.tol) {
            return Err(SolverError::LinearSolver(format!(
                "{} left a relative residual of {:.3e} after {} iterations at t = {:.6e}",
                self.linear.name(),
                rep.residual,
                rep.iterations,
                frame.clock.time
            )));
        }
        for (i, r) in ppe.fluid_row.iter().enumerate() {
            frame.fluid.p[i] = match (r, self.role[i]) {
                (Some(r), _) => x[*r],
                (None, Role::Dirichlet(p)) => p,
                (None, Role::Unknown) => 0.0,
            };
        }
        for (w, r) in ppe.wall_row.iter().enumerate() {
            frame.walls.p[w] = r.map_or(0.0, |r| x[r]);
        }
        if self.opts.max_tension.is_finite() {
            // Cavitation: a liquid pulled below its vapour pressure opens a void instead of
            // holding the tension, so its pressure stops there and the velocity correction
            // leaves it the divergence of the opening void.
            let floor = -self.opts.max_tension;
            for p in frame.fluid.p.iter_mut().chain(frame.walls.p.iter_mut()) {
                *p = p.max(floor);
            }
        }
        if !frame.free_surface && !frame.has_walls {
            // Periodic: report the pressure with zero volume-weighted mean.
            let (sv, sp) = frame
                .fluid
                .vol
                .iter()
                .zip(&frame.fluid.p)
                .fold((0.0, 0.0), |(a, b), (v, p)| (a + v, b + v * p));
            let mean = sp / sv;
            for p in &mut frame.fluid.p {
                *p -= mean;
            }
        }
        Ok(rep)
    }

    /// Pressure gradient in difference form over fluid and wall neighbours, renormalised
    /// (exact for linear fields, also where the support is cut) when asked: the fluid pairs
    /// in one symmetric sweep, the walls and the renormalisation particle by particle.
    pub(crate) fn pressure_gradient(&mut self, frame: &Frame<K, D>, out: &mut [Vector<D>]) {
        let k = &frame.kernel;
        let support = k.support();
        let (f, w) = (&frame.fluid, &frame.walls);
        let (fl, wl) = (&frame.fluid_list, &frame.wall_list);
        let has_walls = frame.has_walls;
        let renorm = self.opts.grad_correction;
        let dry = &self.dry;
        let set = GradientSet {
            scalar: true,
            vector: false,
            kernel: false,
        };
        let no_v = Vector::<D>::zeros();
        let sums = self.sweeps.gradients.sweep(
            fl,
            &f.x,
            support,
            RawGradients::zero(),
            |_| RawGradients::zero(),
            |mut acc: RawGradients<D>, i, j, d, r| {
                if r <= 0.0 {
                    return (acc, RawGradients::zero());
                }
                let grad = d * k.f_ij(r);
                let share =
                    acc.add_pair(set, &grad, &d, f.vol[i], f.vol[j], f.p[j] - f.p[i], &no_v);
                (acc, share)
            },
            |o, share| o.add(&share, set),
        );
        par_gather(out, |i, out| {
            let mut acc = sums[i];
            if has_walls {
                let (xi, pi) = (f.x[i], f.p[i]);
                acc = wl.fold_neighbours(&xi, &w.x, support, acc, |mut a, j, d, r| {
                    if r > 0.0 && !dry.get(j).copied().unwrap_or(false) {
                        let grad = d * k.f_ij(r);
                        a.add_neighbour(set, &grad, &d, w.vol[j], w.p[j] - pi, &no_v);
                    }
                    a
                });
            }
            // The moment matrix is the identity in a full support and about I / 2 at a flat
            // free surface; a particle with a few neighbours on one side (spray) has a nearly
            // singular one, whose inverse would turn round-off into a huge gradient. Such a
            // particle keeps the plain gradient.
            // (The Frobenius norm of the inverse bounds 1 / lambda_min from above.)
            *out = if renorm {
                renormalise_guarded(&acc.moment, acc.scalar, MIN_MOMENT_EIGENVALUE)
            } else {
                acc.scalar
            };
        });
    }

    /// `u = u* - dt grad p / rho0`.
    pub(crate) fn correct(&mut self, frame: &mut Frame<K, D>, dt: f64) {
        let mut g = std::mem::take(&mut self.grad_p);
        g.resize(frame.fluid.len(), Vector::zeros());
        self.pressure_gradient(frame, &mut g);
        let scale = dt / frame.rho0;
        for ((v, us), gp) in frame.fluid.v.iter_mut().zip(&self.u_star).zip(&g) {
            *v = us - gp * scale;
        }
        self.grad_p = g;
    }

    /// The impermeability of the walls, `u . n >= 0`, for the particles that the pressure
    /// does not keep out of them: a particle's velocity loses its part into the walls
    /// (`sph_core::terms::wall_normals::off_the_walls`, the normals weighted by the kernel)
    /// where a wall particle is nearer than [`CONTACT_SURFACE`] spacings to a free-surface
    /// particle or [`CONTACT_INSIDE`] to any particle.
    ///
    /// The projection keeps the fluid out of a wall through the pressure: the Neumann
    /// condition and the wall flux raise the pressure of a particle moving into it (Cummins
    /// & Rudman 1999). A free-surface particle's pressure is given (Lind et al. 2012), so
    /// nothing holds it back: measured on the impact scenes `dam-break-triangle` and
    /// `wedge30-drop-3`, a lone particle of the film that runs along the floor at 10 to
    /// 11 m/s meets the foot of the obstacle head on, passes between its wall particles
    /// (0.34 dx from one 2 ms later) and, walled in, is no longer on the surface: its row of
    /// the pressure system sees only walls, its pressure runs to -5e6 Pa and beyond, and the
    /// run stops at the speed bound (t = 0.737 and 0.105 s). With the surface particles alone
    /// kept out, `dam-break-triangle` ran on to t = 0.950 s, where a particle inside the
    /// fluid, pressed at 4.8 m/s into the sliver between the obstacle's acute foot and the
    /// floor (no wall particle fits there), went through the floor's first row (0.50 dx from
    /// it) and was caught below it.
    ///
    /// The distances leave alone a particle that rests on a wall, one spacing from its first
    /// row (the wall lies half a spacing in front of it): taking only the part of its
    /// velocity that points into the wall would bias it away, step after step. With the
    /// surface particles kept out from one spacing, the dam break's column left the back
    /// wall faster (its residual height at tau = 2.6 0.279 against 0.339, and a fall of 0.022
    /// in one sample, the test `the_dam_break_column_keeps_touching_the_back_wall`).
    pub(crate) fn keep_off_the_walls(&mut self, frame: &mut Frame<K, D>) {
        let k = &frame.kernel;
        let support = k.support();
        let contact = CONTACT_SURFACE * frame.dx;
        let (walls, list, normals) = (&frame.walls.x, &frame.wall_list, &self.wall_normal);
        let on_surface = &self.on_surface;
        let f = &mut frame.fluid;
        let stopped: u64 =
            f.v.par_iter_mut()
                .zip(f.x.par_iter())
                .zip(on_surface.par_iter())
                .with_min_len(1024)
                .map(|((v, x), &on)| {
                    let (n, nearest) = list.fold_neighbours(
                        x,
                        walls,
                        support,
                        (Vector::<D>::zeros(), f64::INFINITY),
                        |(n, m), j, _, r| (n + normals[j] * k.w(r), m.min(r)),
                    );
                    if nearest
                        >= if on {
                            contact
                        } else {
                            CONTACT_INSIDE * frame.dx
                        }
                    {
                        return 0;
                    }
                    let kept = off_the_walls(*v, &n);
                    let changed = u64::from(kept != *v);
                    *v = kept;
                    changed
                })
                .sum();
        self.stats.wall_stops += stopped;
    }

    /// Discrete velocity divergence `-sum_j V_j (u_i - u_j) . grad W_ij` of the fluid (walls
    /// at their own velocity), on the current neighbour lists (for tests).
    pub fn velocity_divergence(&self, frame: &Frame<K, D>) -> Vec<f64> {
        let k = &frame.kernel;
        let support = k.support();
        let f = &frame.fluid;
        let fl = &frame.fluid_list;
        let mut out = vec![0.0; f.len()];
        par_gather(&mut out, |i, o| {
            let xi = f.x[i];
            let ui = f.v[i];
            *o = -fl.fold_neighbours(&xi, &f.x, support, 0.0, |a, j, d, r| {
                if j == i {
                    a
                } else {
                    a + f.vol[j] * (ui - f.v[j]).dot(&d) * k.f_ij(r)
                }
            });
        });
        out
    }
}
