//! Tests of the ISPH method: the projection on known fields, decay, rest, solver agreement,
//! the wall condition, options and restart.

use crate::method::{Isph, IsphSolver};
use crate::options::IsphOptions;
use sph_core::kernel::WendlandC2;
use sph_core::samples::{hydrostatic_tank, taylor_green, taylor_green_velocity};
use sph_core::{OptionMap, Scene, Solver, SolverError, Vector};
use std::f64::consts::PI;

fn isph(scene: &Scene<2>, opts: &[&str]) -> IsphSolver<WendlandC2, 2> {
    let mut om = OptionMap::parse(&opts.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap();
    let o = IsphOptions::from_map(&mut om, scene).unwrap();
    Isph::<WendlandC2, 2>::build(scene, o).unwrap()
}

/// One projection of length `dt`, without time bookkeeping.
fn project(s: &mut IsphSolver<WendlandC2, 2>, dt: f64) {
    s.method.project(&mut s.frame, dt).unwrap();
}

/// The discrete velocity divergence on a fresh index.
fn divergence(s: &mut IsphSolver<WendlandC2, 2>) -> Vec<f64> {
    s.ensure_index();
    s.method.velocity_divergence(&s.frame)
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

#[test]
fn a_projection_removes_divergence_and_keeps_a_solenoidal_field() {
    let scene = taylor_green(32, 1e6);
    // A solenoidal field stays solenoidal. (A step short enough that the particles do
    // not move: the divergence is measured on the lattice the projection saw.)
    let mut s = isph(&scene, &["shifting=off"]);
    project(&mut s, 1e-6);
    let d0 = max_abs(&divergence(&mut s));
    assert!(
        d0 < 1e-2,
        "divergence of the projected Taylor-Green field {d0}"
    );
    // A field with a gradient part: the projection removes it.
    let mut s = isph(&scene, &["shifting=off", "solver=lu"]);
    for (x, v) in s
        .frame
        .fluid
        .x
        .clone()
        .iter()
        .zip(s.frame.fluid.v.iter_mut())
    {
        let (a, b) = (2.0 * PI * x[0], 2.0 * PI * x[1]);
        *v = taylor_green_velocity(x)
            + Vector::<2>::new(a.cos() * b.sin(), a.sin() * b.cos()) * (0.3 * 2.0 * PI);
    }
    let before = max_abs(&divergence(&mut s));
    project(&mut s, 1e-6);
    let after = max_abs(&divergence(&mut s));
    println!("divergence {before:.3e} -> {after:.3e} (solenoidal: {d0:.3e})");
    // Approximate projection: div(grad) and the SPH Laplacian differ at O((k h)^2), 4% here.
    assert!(after < 0.06 * before, "divergence {before} -> {after}");
}

#[test]
fn taylor_green_decays_at_the_viscous_rate() {
    let re = 50.0;
    let scene = taylor_green(24, re);
    let mut s = isph(&scene, &[]);
    s.set_end_time(0.2);
    let mut iterations = 0;
    while s.time() < 0.2 - 1e-12 {
        iterations += s.step().unwrap().iterations;
    }
    assert!(iterations > 0);
    let vmax = s.frame.fluid.max_speed();
    let exact = (-8.0 * PI * PI / re * 0.2).exp();
    println!("max speed {vmax:.5} vs {exact:.5} in {} steps", s.steps());
    assert!(((vmax - exact) / exact).abs() < 0.03, "{vmax} vs {exact}");
    let st = s.method.ppe_stats();
    assert!(st.max_residual < 1e-8, "residual {}", st.max_residual);
    assert!(s.timings().ran("ppe_assembly") && s.timings().ran("ppe_solve"));
    assert!(!s.timings().ran("free_surface") && !s.timings().ran("walls"));
}

#[test]
fn hydrostatic_tank_stays_at_rest() {
    let scene = hydrostatic_tank(10, 0.5, 0.6);
    let mut s = isph(&scene, &[]);
    for _ in 0..40 {
        s.step().unwrap();
    }
    let vmax = s.frame.fluid.max_speed();
    let (rho, g, h) = (1000.0, 9.81, 0.5);
    let perr = s
        .frame
        .fluid
        .x
        .iter()
        .zip(&s.frame.fluid.p)
        .map(|(x, p)| (p - rho * g * (h - x[1])).abs())
        .fold(0.0, f64::max)
        / (rho * g * h);
    println!("max speed {vmax:.3e}, pressure error {perr:.3e}");
    assert!(vmax < 1e-3 * (g * h).sqrt(), "{vmax}");
    assert!(perr < 0.02, "{perr}");
    assert!(s.timings().ran("free_surface"));
}

#[test]
fn cg_runs_the_same_as_bicgstab() {
    // Periodic with one pinned particle, and walls with a free surface (from zero
    // pressure: the tank starts at its hydrostatic pressure, which needs no iteration).
    for (name, scene, steps) in [
        ("taylor-green", taylor_green(16, 100.0), 5),
        ("hydrostatic", hydrostatic_tank(10, 0.5, 0.6), 3),
    ] {
        let run = |solver: &str| {
            let mut s = isph(&scene, &[solver]);
            s.frame.fluid.p.iter_mut().for_each(|p| *p = 0.0);
            let mut iterations = 0;
            for _ in 0..steps {
                iterations += s.step().unwrap().iterations;
            }
            let mut p: Vec<(u32, f64)> = s
                .frame
                .fluid
                .id
                .iter()
                .zip(&s.frame.fluid.p)
                .map(|(&i, &p)| (i, p))
                .collect();
            p.sort_by_key(|e| e.0);
            (p, iterations, s.method.ppe_stats().max_residual)
        };
        let (pb, ib, rb) = run("solver=bicgstab");
        let (pc, ic, rc) = run("solver=cg");
        let scale = pb.iter().fold(0.0f64, |m, e| m.max(e.1.abs()));
        let diff = pb
            .iter()
            .zip(&pc)
            .fold(0.0f64, |m, (b, c)| m.max((b.1 - c.1).abs()));
        println!(
            "{name}: bicgstab {ib} iterations (residual {rb:.1e}), cg {ic} ({rc:.1e}), \
             |p_cg - p_bicgstab| / |p| {:.1e}",
            diff / scale
        );
        assert!(ic > 0 && rc < 1e-8, "{name}: cg residual {rc}");
        assert!(diff < 1e-5 * scale, "{name}: {diff} of {scale}");
    }
}

/// A column falling on the floor of a tank is stopped by one projection: the wall flux
/// condition takes out the normal velocity at the floor, and incompressibility the rest of
/// the column's. Without it the floor only pushes back through the divergence source.
#[test]
fn a_falling_column_is_stopped_at_the_floor_in_one_step() {
    let scene = hydrostatic_tank(12, 0.5, 0.6);
    let fall = 0.5;
    let run = |opts: &[&str]| {
        let mut s = isph(&scene, opts);
        for v in &mut s.frame.fluid.v {
            v[1] = -fall;
        }
        project(&mut s, 1e-3);
        let bottom = s
            .frame
            .fluid
            .x
            .iter()
            .zip(&s.frame.fluid.v)
            .filter(|(x, _)| x[1] < 2.0 * scene.dx)
            .map(|(_, v)| v[1].abs())
            .fold(0.0, f64::max);
        let mean = s.frame.fluid.v.iter().map(|v| v[1]).sum::<f64>() / s.frame.fluid.len() as f64;
        (bottom, mean)
    };
    let (bottom, mean) = run(&["shifting=off"]);
    let (bottom0, mean0) = run(&["shifting=off", "wall_flux=false"]);
    println!(
        "after one step: floor layer |v_y| {bottom:.3e}, mean v_y {mean:.3e} \
         (without the flux term {bottom0:.3e}, {mean0:.3e}; falling at {fall})"
    );
    // Measured: floor layer 0.062 (12% of the fall), mean -0.016; without the term 0.40
    // and -0.28. (Before the source left the normal approach to the wall condition, the
    // wall counted twice and the column bounced back at +0.22.)
    assert!(
        bottom < 0.15 * fall && mean.abs() < 0.05 * fall,
        "{bottom} {mean}"
    );
    assert!(bottom0 > bottom && mean0.abs() > mean.abs());
}

/// Water pulled up off the floor in one step: the projection holds it to the floor with a
/// tension, which `max_tension` cuts where the liquid would cavitate; the cut pressure then
/// no longer stops the lift there. Without a free surface the option is refused.
#[test]
fn a_liquid_pulled_off_the_floor_cavitates_at_its_tension_limit() {
    let scene = hydrostatic_tank(12, 0.5, 0.6);
    let lift = 0.5;
    let limit = 2.0e3;
    let run = |opts: &[&str]| {
        let mut s = isph(&scene, opts);
        for v in &mut s.frame.fluid.v {
            v[1] = lift;
        }
        project(&mut s, 1e-3);
        let f = &s.frame.fluid;
        let p_min =
            f.p.iter()
                .chain(&s.frame.walls.p)
                .fold(f64::INFINITY, |m, &p| m.min(p));
        let floor_v =
            f.x.iter()
                .zip(&f.v)
                .filter(|(x, _)| x[1] < 2.0 * scene.dx)
                .map(|(_, v)| v[1])
                .sum::<f64>()
                / f.x.iter().filter(|x| x[1] < 2.0 * scene.dx).count() as f64;
        (p_min, floor_v)
    };
    let (p_free, v_free) = run(&["shifting=off"]);
    let limit_opt = format!("max_tension={limit}");
    let (p_cut, v_cut) = run(&["shifting=off", &limit_opt]);
    println!(
        "lowest pressure {p_free:.4e} Pa, floor layer v_y {v_free:.4} without a limit; \
         {p_cut:.4e} Pa, {v_cut:.4} with max_tension = {limit} (lifted at {lift})"
    );
    // Measured: -2.566e5 Pa and 0.022 without the limit, -2.000e3 Pa and 0.490 with it.
    assert!(p_free < -2.0 * limit, "no tension to cut: {p_free}");
    assert!(p_cut >= -limit, "{p_cut}");
    assert!(v_cut > v_free + 0.1 * lift, "{v_cut} against {v_free}");
    let closed = taylor_green(8, 100.0);
    let mut om = OptionMap::parse(&[limit_opt]).unwrap();
    let e = IsphOptions::from_map(&mut om, &closed)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("max_tension") && e.contains("free surface"),
        "{e}"
    );
}

/// Prints the fastest particle every 5 steps of a dam break (N = 40): a diagnostic of the
/// open problem at the top of the left wall, where the run blows up near t = 0.12.
#[test]
#[ignore]
fn dam_break_trace() {
    let scene = sph_core::samples::dam_break(40);
    let mut s = isph(&scene, &[]);
    for k in 0..200 {
        s.step().unwrap();
        if k % 5 != 0 {
            continue;
        }
        let (mut vm, mut im) = (0.0, 0);
        for i in 0..s.frame.fluid.len() {
            if s.frame.fluid.v[i].norm() > vm {
                vm = s.frame.fluid.v[i].norm();
                im = i;
            }
        }
        let i = im;
        println!(
            "t {:.4} vmax {:.3e} id {} at {:?} v {:?} p {:.2} divr {:.3} role {:?} ndry {}",
            s.frame.clock.time,
            vm,
            s.frame.fluid.id[i],
            s.frame.fluid.x[i],
            s.frame.fluid.v[i],
            s.frame.fluid.p[i],
            s.method.surface[i].div_r,
            s.method.role[i],
            s.method.dry.iter().filter(|d| **d).count()
        );
    }
}

#[test]
fn options_reject_unknown_keys_and_bad_values() {
    let scene = taylor_green(8, 100.0);
    for bad in ["solvr=lu", "solver=gmres", "source=x", "tol=0", "hdx=0.1"] {
        let mut om = OptionMap::parse(&[bad.to_string()]).unwrap();
        let e = crate::new_solver(&scene, &mut om).err().expect(bad);
        assert!(matches!(e, SolverError::Option(_)), "{bad}: {e}");
    }
}

#[test]
fn checkpoint_restart_is_bit_for_bit() {
    let scene = taylor_green(12, 100.0);
    let mut a = isph(&scene, &[]);
    for _ in 0..5 {
        a.step().unwrap();
    }
    let cp = a.checkpoint();
    for _ in 0..5 {
        a.step().unwrap();
    }
    let mut b = isph(&scene, &[]);
    b.restore(&cp).unwrap();
    for _ in 0..5 {
        b.step().unwrap();
    }
    assert_eq!(a.fields().fluid, b.fields().fluid);
}

/// Repeated projections of one velocity field on a fixed arrangement (a step so short that
/// the particles do not move): the ratio of the field's norm over the last projection.
fn projection_gain(opts: &[&str]) -> f64 {
    let scene = hydrostatic_tank(12, 0.9, 2.0);
    let mut s = isph(&scene, opts);
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    for v in s.frame.fluid.v.iter_mut() {
        *v = Vector::<2>::new(rnd(), rnd()) * 1e-3;
    }
    s.frame.accel = None;
    let x0 = s.frame.fluid.x.clone();
    let norm = |s: &IsphSolver<WendlandC2, 2>| {
        s.frame
            .fluid
            .v
            .iter()
            .map(|v| v.norm_squared())
            .sum::<f64>()
            .sqrt()
    };
    let mut gain = 0.0;
    for _ in 0..60 {
        s.frame.fluid.x.clone_from(&x0);
        s.frame.invalidate_index();
        let before = norm(&s);
        project(&mut s, 1e-7);
        gain = norm(&s) / before;
    }
    gain
}

#[test]
fn repeated_projections_do_not_amplify_a_velocity_field() {
    // The approximate projection P = I - G L^-1 D must not grow any mode. With a free
    // surface, the earlier defaults (the one-sided wall flux that lets fluid leave a wall,
    // the Laplacian corrected at the surface only, trapezoidal motion) grow one by 0.18 %
    // a projection (measured 1.0018 after 60), a mode that then grows from round-off in a
    // tank at rest. The defaults keep P contractive (measured 0.989).
    let two_sided = projection_gain(&["shifting=off"]);
    let one_sided = projection_gain(&[
        "shifting=off",
        "wall_separation=on",
        "laplacian_correction=surface",
        "advection=trapezoid",
    ]);
    println!("gain per projection: defaults {two_sided:.6}, earlier defaults {one_sided:.6}");
    assert!(two_sided < 1.0, "defaults: gain {two_sided}");
    assert!(one_sided > 1.0, "earlier defaults: gain {one_sided}");
}

#[test]
fn a_tank_at_rest_stays_at_rest_over_a_long_run() {
    // Fifteen seconds, 2.5 times the hydrostatic case's end time. With the earlier defaults
    // (Laplacian correction at the surface only, one-sided wall flux, trapezoidal motion) the
    // largest speed grew from round-off by a factor 10 every 1.7 s and passed 1e-3 m/s
    // before t = 15 (N = 12); now it stays at round-off.
    let (g, h) = (9.81, 0.9);
    let scene = hydrostatic_tank(10, h, 2.0);
    let mut s = isph(&scene, &[]);
    s.set_end_time(15.0);
    let mut worst = 0.0f64;
    while s.time() < 15.0 - 1e-9 {
        s.step().unwrap();
        worst = worst.max(s.frame.fluid.max_speed());
    }
    println!(
        "largest speed over 15 s: {worst:.3e} m/s in {} steps",
        s.steps()
    );
    assert!(worst < 1e-4 * (g * h).sqrt(), "largest speed {worst}");
}

#[test]
fn the_shift_correction_moves_the_velocity_with_the_particle() {
    // Taylor-Green on a lattice: a particle shifted by dr should carry u(x + dr), not u(x).
    // The Taylor step with the renormalised gradient leaves an error of order dr^2 and the
    // gradient's (small on a lattice); without it the error is (grad u) dr.
    let scene = taylor_green(32, 100.0);
    let mut s = isph(&scene, &["shift_correct=on"]);
    s.ensure_index();
    let dx = 1.0 / 32.0;
    let dr = Vector::<2>::new(0.1, 0.07) * dx;
    let n = s.frame.fluid.len();
    s.method.shift = vec![dr; n];
    let before: Vec<Vector<2>> = s.frame.fluid.v.clone();
    s.method.shift_velocity_correction(&mut s.frame);
    let (mut plain, mut corrected) = (0.0f64, 0.0f64);
    let f = &s.frame.fluid;
    for ((x, v0), v1) in f.x.iter().zip(&before).zip(&f.v) {
        let exact = taylor_green_velocity(&(x + dr));
        plain = plain.max((v0 - exact).norm());
        corrected = corrected.max((v1 - exact).norm());
    }
    println!("largest error of the shifted velocity: plain {plain:.3e}, corrected {corrected:.3e}");
    assert!(
        corrected < 0.05 * plain,
        "plain {plain}, corrected {corrected}"
    );
}

/// The 3D ISPH solver of `scene` with `opts`.
fn isph3(scene: &Scene<3>, opts: &[&str]) -> IsphSolver<WendlandC2, 3> {
    let mut om = OptionMap::parse(&opts.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap();
    let o = IsphOptions::from_map(&mut om, scene).unwrap();
    Isph::<WendlandC2, 3>::build(scene, o).unwrap()
}

/// ISPH is not momentum conserving by design: its pressure gradient is the difference form
/// `sum_j V_j (p_j - p_i) grad W_ij` (renormalised with `grad_correction`), exact for a
/// linear pressure but not antisymmetric in the pair. With `m = rho0 V` its net force is
/// `(2 / rho0) sum_j m_j p_j S_j`, `S_j = sum_i V_i grad_j W_ji` (without renormalisation),
/// which vanishes where every particle's `S_j` does: on a regular lattice. So the parts
/// that should conserve to round-off are tested as such: the viscous prediction (the Morris
/// pair term, antisymmetric) on any arrangement, and a whole projection step taken at the
/// positions of the periodic lattice (`advection=trapezoid` projects before moving; the
/// default drift-kick-drift moves half a step first). Over a run the momentum drifts at
/// the discretisation's level, which shifting keeps small by keeping the particles regular.
#[test]
fn a_3d_periodic_box_conserves_momentum_where_the_scheme_is_antisymmetric() {
    let mut scene = sph_core::samples::taylor_green_3d(10, 100.0);
    sph_core::samples::stir(&mut scene.fluid, Vector::<3>::new(0.3, -0.2, 0.1), 0.2, 7);
    let momentum = |s: &IsphSolver<WendlandC2, 3>, v: &[Vector<3>]| {
        let f = &s.frame.fluid;
        let q = (0..f.len()).fold(Vector::<3>::zeros(), |q, i| q + v[i] * f.m[i]);
        let scale: f64 = (0..f.len()).map(|i| f.m[i] * f.v[i].norm()).sum();
        (q, scale)
    };
    // The prediction on a disordered arrangement (30 steps without shifting): measured
    // 3.7e-16 of sum m |v|, for a velocity change of 6.6e-3 at dt = 0.01. Without the
    // viscous first-order correction, which is not antisymmetric (`crate::predict`).
    let mut s = isph3(&scene, &["shifting=off", "viscous_correction=off"]);
    for _ in 0..30 {
        s.step().unwrap();
    }
    s.ensure_index();
    let n = s.frame.fluid.len();
    s.method.u_star.resize(n, Vector::zeros());
    s.method.predict(&s.frame, 0.01);
    let (q0, scale) = momentum(&s, &s.frame.fluid.v);
    let (q1, _) = momentum(&s, &s.method.u_star);
    let dv = (0..n)
        .map(|i| (s.method.u_star[i] - s.frame.fluid.v[i]).norm())
        .fold(0.0, f64::max);
    assert!((q1 - q0).norm() < 1e-12 * scale, "prediction: {q0} -> {q1}");
    assert!(dv > 1e-3, "the prediction changed the velocities: {dv}");
    // One step projected on the lattice: measured 2.4e-16 (2.6e-16 without the gradient
    // correction); the second step, from moved particles, drifts by 1.2e-5.
    for opts in [
        &["advection=trapezoid"][..],
        &["advection=trapezoid", "grad_correction=off"][..],
    ] {
        let mut s = isph3(&scene, opts);
        let d = sph_core::samples::drift_over(&mut s, 1).unwrap();
        assert!(d.mass < 1e-12 && d.momentum < 1e-12, "{opts:?}: {d:?}");
        assert!(d.time > 0.01 && d.velocity_change > 0.01, "{opts:?}: {d:?}");
    }
    // A run with the defaults (shifting on): the masses are fixed, the momentum drifts by
    // 2.2e-4 of sum m |v| over 200 steps (t = 5.7), 8.1e-3 without shifting.
    let mut s = isph3(&scene, &[]);
    let d = sph_core::samples::drift_over(&mut s, 200).unwrap();
    assert!(d.mass < 1e-12 && d.momentum < 1e-3, "{d:?}");
    assert!(d.time > 5.0 && d.velocity_change > 0.3, "{d:?}");
}

/// RMS over the particles of `(u* - u) / (nu dt)` against the exact Laplacian `-8 pi^2 u`
/// of the Taylor-Green field on an `n x n` lattice jittered by a tenth of a spacing (fixed
/// seed), relative to the RMS of the exact Laplacian.
fn viscous_laplacian_error(n: usize, opts: &[&str]) -> f64 {
    viscous_laplacian_error_at(n, 0.1, opts)
}

/// [`viscous_laplacian_error`] on a lattice jittered by `jitter` spacings.
fn viscous_laplacian_error_at(n: usize, jitter: f64, opts: &[&str]) -> f64 {
    let re = 100.0;
    let mut s = isph(&taylor_green(n, re), opts);
    let dx = 1.0 / n as f64;
    let mut seed: u64 = 0x5eed;
    let mut uniform = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for x in s.frame.fluid.x.iter_mut() {
        for a in 0..2 {
            x[a] = (x[a] + jitter * dx * (2.0 * uniform() - 1.0)).rem_euclid(1.0);
        }
    }
    s.frame.invalidate_index();
    s.ensure_index();
    let xs = s.frame.fluid.x.clone();
    for (v, x) in s.frame.fluid.v.iter_mut().zip(&xs) {
        *v = taylor_green_velocity(x);
    }
    let dt = 1e-3;
    s.method.predict(&s.frame, dt);
    let nu = 1.0 / re;
    let (mut e2, mut x2) = (0.0, 0.0);
    for (us, v) in s.method.u_star.iter().zip(&s.frame.fluid.v) {
        let exact = v * (-8.0 * PI * PI);
        e2 += ((us - v) / (nu * dt) - exact).norm_squared();
        x2 += exact.norm_squared();
    }
    (e2 / x2).sqrt()
}

#[test]
fn the_corrected_viscous_laplacian_does_not_grow_with_resolution_on_a_disordered_set() {
    // The plain SPH sum sees a linear field on a disordered set as a term of order
    // |grad u| delta / h: at a given relative disorder its error grows as the lattice is
    // refined, which turned isph's taylor-green error back above N = 50. With the
    // first-order term removed the error is of order delta (the second moments) and
    // does not grow.
    let ns = [20, 40, 80];
    let plain: Vec<f64> = ns
        .iter()
        .map(|&n| viscous_laplacian_error(n, &["viscous_correction=off"]))
        .collect();
    let corrected: Vec<f64> = ns
        .iter()
        .map(|&n| viscous_laplacian_error(n, &[]))
        .collect();
    println!("N {ns:?}: plain {plain:.4?}, corrected {corrected:.4?}");
    for k in 1..ns.len() {
        // The plain error grows about in proportion to N.
        assert!(plain[k] > 1.5 * plain[k - 1], "plain {plain:?}");
        assert!(
            corrected[k] < 1.1 * corrected[k - 1],
            "corrected {corrected:?}"
        );
    }
    assert!(corrected[2] < 0.25 * plain[2], "{corrected:?} vs {plain:?}");
}

#[test]
fn the_second_moment_division_lets_the_viscous_laplacian_converge_on_a_lattice() {
    // On a lattice the corrected sum returns the Laplacian times the kernel's second moment
    // (0.9974 at h/dx 1.5) plus the kernel's smoothing of the field, of order h^2: its error
    // stalls at the moment's deficit. Divided by the moment (`viscous_moment`), only the
    // smoothing is left, and it falls as h^2.
    let ns = [40, 80, 160];
    let err = |opts: &[&str]| -> Vec<f64> {
        ns.iter()
            .map(|&n| viscous_laplacian_error_at(n, 0.0, opts))
            .collect()
    };
    let first = err(&[]);
    let divided = err(&["viscous_moment=on"]);
    println!("N {ns:?}: first-order corrected {first:.5?}, divided {divided:.5?}");
    for k in 1..ns.len() {
        assert!(divided[k] < 0.3 * divided[k - 1], "{divided:?}");
        assert!(divided[k] < first[k], "{divided:?} vs {first:?}");
    }
    // Without the division the error stalls: it falls by less than half at the last doubling.
    assert!(first[2] > 0.5 * first[1], "{first:?}");
}

/// Kinetic energy `sum m |v|^2 / 2` (`sph_core::diagnostics::integrals`).
fn kinetic_energy(s: &IsphSolver<WendlandC2, 2>) -> f64 {
    sph_core::diagnostics::integrals(&s.frame.fluid, 0.0, s.frame.rho0, None).kinetic
}

#[test]
fn a_projection_on_the_steps_mean_velocity_keeps_the_inviscid_energy() {
    // Projecting u(n+1) onto a divergence-free field at the step's midpoint positions
    // (`projection_theta=1`) removes `dt^2 |grad p|^2 / 2` of energy a step, since u(n) was
    // made divergence-free half a step behind its positions: for the vortex `2 pi^2 dt^2`
    // of its energy a step. Projecting the step's mean velocity (`projection_theta=0.5`)
    // removes that loss to the next order. An inviscid vortex on its lattice, 10 steps,
    // without shifting and with the plain pressure gradient, which adds no energy of its
    // own there (measured: the loss is within 6 % of the prediction): the renormalised one
    // adds energy once the flow shears the lattice (docs/isph.md), from about the tenth step
    // here.
    let scene = taylor_green(32, 1e12);
    let opts = ["shifting=off", "grad_correction=off"];
    let loss = |theta: &str| {
        let mut s = isph(&scene, &[&opts[..], &[theta]].concat());
        let e0 = kinetic_energy(&s);
        let mut dt2 = 0.0;
        for _ in 0..10 {
            dt2 += s.step().unwrap().dt.powi(2);
        }
        ((e0 - kinetic_energy(&s)) / e0, dt2)
    };
    let (first, dt2) = loss("projection_theta=1");
    let (mean, _) = loss("projection_theta=0.5");
    let expected = 2.0 * PI * PI * dt2;
    println!("relative energy loss over 10 steps: theta 1 {first:.3e} (expected {expected:.3e}), theta 0.5 {mean:.3e}");
    assert!(
        (first / expected - 1.0).abs() < 0.15,
        "{first} vs {expected}"
    );
    assert!(mean.abs() < 0.05 * first, "{mean} vs {first}");
}
