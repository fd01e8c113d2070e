//! Tests of the WCSPH method: rates against the exact Taylor-Green acceleration, restart,
//! blow-up reports, pass selection, options, a 3D column, the transport velocity.

use crate::integrate::Stepping;
use crate::method::{Wcsph, WcsphSolver};
use crate::options::WcsphOptions;
use sph_core::eos::EquationOfState;
use sph_core::io::Checkpoint;
use sph_core::kernel::{QuinticSpline, WendlandC2};
use sph_core::time::Integrable;
use sph_core::Physics;
use sph_core::{KernelShape, OptionMap, ParticleSet, Scene, Solver, SolverError, Vector};
use std::f64::consts::PI;

/// The Taylor-Green field on a periodic lattice with viscosity `nu` (sph-core's sample).
fn taylor_green(n: usize, nu: f64) -> Scene<2> {
    sph_core::samples::taylor_green(n, 1.0 / nu)
}

use sph_core::samples::taylor_green_velocity as tg_velocity;

use sph_core::samples::taylor_green_acceleration as tg_acceleration;

/// A solver of `scene` with options `opts`, its rates evaluated at the initial state.
fn rates_at_start<K: KernelShape>(scene: &Scene<2>, opts: &[&str]) -> WcsphSolver<K, 2> {
    let mut om = OptionMap::parse(&opts.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap();
    let o = WcsphOptions::from_map(&mut om, scene).unwrap();
    let mut s: WcsphSolver<K, 2> = Wcsph::build(scene, o).unwrap();
    Stepping {
        frame: &mut s.frame,
        m: &mut s.method,
    }
    .eval_rates(0.0)
    .unwrap();
    s
}

fn rates_error<K: KernelShape>(n: usize, opts: &[&str]) -> (f64, f64) {
    let nu = 0.01;
    let s = rates_at_start::<K>(&taylor_green(n, nu), opts);
    let (f, rates) = (&s.frame.fluid, &s.method.rates);
    let (mut ea, mut na, mut ed) = (0.0f64, 0.0f64, 0.0f64);
    for (x, r) in f.x.iter().zip(rates) {
        let ex = tg_acceleration(x, nu);
        ea = ea.max((r.a - ex).norm());
        na = na.max(ex.norm());
        ed = ed.max(r.drho.abs());
    }
    (ea / na, ed)
}

#[test]
fn taylor_green_rates_match_the_exact_acceleration() {
    // Exact to the kernel's truncation error: the pressure gradient and viscous term of
    // the initial field against b u + (u . grad) u, and a zero density rate (div u = 0).
    // Measured: 2.29e-2 at N = 40 and 6.5e-3 at N = 80 (second order); the bound on e1 is
    // the measured value with a margin, the ratio between the two is the real check.
    let (e1, d1) =
        rates_error::<QuinticSpline>(40, &["kernel=quintic-spline", "hdx=1.0", "delta=0"]);
    let (e2, d2) =
        rates_error::<QuinticSpline>(80, &["kernel=quintic-spline", "hdx=1.0", "delta=0"]);
    println!("accel rel err {e1:.3e} -> {e2:.3e}, drho {d1:.3e} -> {d2:.3e}");
    assert!(
        e1 < 0.03 && e2 < e1 * 0.6,
        "acceleration error {e1} -> {e2}"
    );
    // On the symmetric lattice the discrete divergence of the field cancels pair by pair.
    assert!(d1 < 1e-12 && d2 < 1e-12, "density rate {d1} -> {d2}");
    let (e3, _) = rates_error::<WendlandC2>(40, &["delta=0.1"]);
    assert!(e3 < 0.05, "wendland acceleration error {e3}");
}

fn solver(scene: &Scene<2>, opts: &[&str]) -> Box<dyn Solver<2> + Send> {
    let mut om = OptionMap::parse(&opts.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap();
    crate::new_solver(scene, &mut om).unwrap()
}

#[test]
fn checkpoint_restart_is_bit_for_bit() {
    let scene = taylor_green(16, 0.01);
    for opts in [
        vec!["shifting=on", "cleaning=on"],
        vec![
            "integrator=predictor-corrector",
            "shifting=on",
            "shift_correct=on",
        ],
        vec!["integrator=rk2"],
    ] {
        let mut a = solver(&scene, &opts);
        for _ in 0..15 {
            a.step().unwrap();
        }
        let cp = a.checkpoint();
        let dir = std::env::temp_dir().join(format!("wcsph-ckpt-{}", std::process::id()));
        let path = dir.join("state.ckpt");
        cp.write(&path).unwrap();
        for _ in 0..15 {
            a.step().unwrap();
        }
        let mut b = solver(&scene, &opts);
        b.restore(&Checkpoint::read(&path).unwrap()).unwrap();
        for _ in 0..15 {
            b.step().unwrap();
        }
        let _ = std::fs::remove_dir_all(dir);
        assert_eq!(a.time().to_bits(), b.time().to_bits(), "{opts:?}");
        assert_eq!(
            a.fields().fluid,
            b.fields().fluid,
            "{opts:?}: states differ"
        );
    }
}

#[test]
fn a_nan_is_a_blow_up_error_naming_the_particle() {
    let scene = taylor_green(12, 0.01);
    let mut s = solver(&scene, &[]);
    s.step().unwrap();
    let mut cp = s.checkpoint();
    let id = cp.fluid.id[7];
    cp.fluid.v[7][1] = f64::NAN;
    s.restore(&cp).unwrap();
    let err = s.step().unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, SolverError::BlowUp(_)), "{msg}");
    assert!(msg.contains("non-finite"), "{msg}");
    // The NaN velocity moves its particle to a NaN position, where no neighbour sees it:
    // the report names that particle (by id: the set is reordered by cell).
    assert!(msg.contains(&format!("(id {id})")), "{msg}");
    assert!(
        msg.contains("position") || msg.contains("velocity"),
        "{msg}"
    );
}

#[test]
fn periodic_scene_runs_no_wall_pass_and_stays_in_the_period() {
    let scene = taylor_green(16, 0.01);
    let mut s = solver(&scene, &["shifting=on"]);
    for _ in 0..40 {
        s.step().unwrap();
    }
    let t = s.timings();
    assert!(!t.ran("walls"), "a scene without walls ran the wall pass");
    assert!(t.ran("rates") && t.ran("neighbours"));
    // Without gravity or free surface the diffusive term needs no gradient pass.
    assert!(
        !t.ran("geometry"),
        "periodic shifting flow ran the geometry pass"
    );
    let mut antuono = solver(&scene, &["delta_form=antuono"]);
    antuono.step().unwrap();
    assert!(
        antuono.timings().ran("geometry"),
        "Antuono's term needs the gradient pass"
    );
    for x in &s.fields().fluid.x {
        assert!(
            x.iter().all(|&c| (0.0..1.0).contains(&c)),
            "{x:?} outside the period"
        );
    }
    // Probes answer before the first step and at the lattice they reproduce the field.
    // (Shepard smoothing of the peak: error O((k h)^2), 2% here.)
    let fresh = solver(&taylor_green(40, 0.01), &[]);
    let pr = fresh.probe(&Vector::<2>::new(0.25, 0.5)).unwrap();
    let ex = tg_velocity(&Vector::<2>::new(0.25, 0.5));
    assert!((pr.v - ex).norm() < 0.03, "probe {:?} vs {ex:?}", pr.v);
}

#[test]
fn options_reject_unknown_keys_and_bad_values() {
    let scene = taylor_green(8, 0.01);
    for bad in [
        "kernal=cubic-spline",
        "hdx=0.1",
        "cfl=2",
        "kernel=gauss",
        "alpha=-1",
    ] {
        let mut om = OptionMap::parse(&[bad.to_string()]).unwrap();
        let e = crate::new_solver(&scene, &mut om).err().expect(bad);
        assert!(matches!(e, SolverError::Option(_)), "{bad}: {e}");
    }
}

/// A 3D water column at hydrostatic rest in a box open at the top.
fn column_3d(n: usize) -> Scene<3> {
    use sph_core::geometry::{lattice_box, wall_layers_box};
    let (rho0, g, depth) = (1000.0, 9.81, 0.5);
    let dx = depth / n as f64;
    let c0 = 10.0 * (g * depth).sqrt();
    let eos = EquationOfState::tait(rho0, c0, 0.0);
    let lo = Vector::<3>::zeros();
    let hi = Vector::<3>::new(0.5, 0.5, depth);
    let mut fluid = ParticleSet::new();
    for x in lattice_box(lo, hi, dx) {
        let p = rho0 * g * (depth - x[2]);
        fluid.push(
            x,
            Vector::zeros(),
            eos.density(p),
            p,
            eos.density(p) * dx.powi(3),
        );
    }
    let layers = 4;
    let mut walls = ParticleSet::new();
    for x in wall_layers_box(
        lo,
        hi,
        dx,
        layers,
        [[true, true], [true, true], [true, false]],
    ) {
        walls.push(x, Vector::zeros(), rho0, 0.0, rho0 * dx.powi(3));
    }
    let ext = layers as f64 * dx;
    Scene {
        name: "column-3d".into(),
        domain_min: Vector::<3>::from_element(-ext),
        domain_max: Vector::<3>::new(0.5 + ext, 0.5 + ext, 2.0 * depth),
        dx,
        rho0,
        c0,
        background_pressure: 0.0,
        u_ref: (g * depth).sqrt(),
        physics: Physics {
            gravity: Some(Vector::<3>::new(0.0, 0.0, -g)),
            walls: true,
            free_surface: true,
            ..Default::default()
        },
        fluid,
        walls,
        t_end: 1.0,
    }
}

#[test]
fn three_dimensional_column_stays_at_rest() {
    let scene = column_3d(8);
    let mut om = OptionMap::default();
    let mut s = crate::new_solver(&scene, &mut om).unwrap();
    for _ in 0..150 {
        s.step().unwrap();
    }
    let vmax = s.fields().fluid.max_speed();
    let u_ref = (9.81f64 * 0.5).sqrt();
    println!(
        "3D column after {} steps (t = {:.4}): max |v| / sqrt(gH) = {:.2e}",
        s.steps(),
        s.time(),
        vmax / u_ref
    );
    assert!(vmax < 0.02 * u_ref, "3D column moves: {vmax}");
    // Under gravity the delta term is Fourtakas's, which needs no gradient pass.
    assert!(s.timings().ran("walls") && !s.timings().ran("geometry"));
    // The pressure probe in the middle of the column reads the hydrostatic value.
    let pr = s.probe(&Vector::<3>::new(0.25, 0.25, 0.25)).unwrap();
    let exact = 1000.0 * 9.81 * 0.25;
    assert!(
        (pr.p - exact).abs() < 0.05 * exact,
        "probe p {} vs {exact}",
        pr.p
    );
}

#[test]
fn transport_velocity_formulation_runs_and_decays() {
    let scene = taylor_green(20, 0.01);
    let mut s = solver(&scene, &["tvf=on", "hdx=1.7"]);
    let ke = |s: &dyn Solver<2>| {
        let f = s.fields().fluid;
        (0..f.len())
            .map(|i| 0.5 * f.m[i] * f.v[i].norm_squared())
            .sum::<f64>()
    };
    let e0 = ke(s.as_ref());
    while s.time() < 0.1 {
        s.step().unwrap();
    }
    // Kinetic energy decays as exp(2 b t), b = -8 pi^2 nu.
    let ratio = ke(s.as_ref()) / e0;
    let exact = (2.0 * -8.0 * PI * PI * 0.01 * s.time()).exp();
    assert!(
        (ratio - exact).abs() < 0.05 * exact,
        "energy ratio {ratio} vs {exact}"
    );
    assert!(s.timings().ran("density") && !s.timings().ran("geometry"));
    // The transport velocity is not for free surfaces, and replaces shifting.
    let mut om = OptionMap::parse(&["tvf=on".into(), "shifting=on".into()]).unwrap();
    assert!(crate::new_solver(&scene, &mut om).is_err());
}

#[test]
fn shifting_leaves_a_tank_at_rest_at_rest() {
    // With a free surface the shifting speed is the present largest speed, so a fluid at
    // rest is not shifted. With the reference speed sqrt(gH) instead, the surface particles
    // were shifted against a density field that did not follow: the bench-suite tank at
    // N = 8, 10, 12 reached 0.069, 0.41, 2.7 sqrt(gH) by t_end (now 0.0010 to 0.0016), and
    // at N = 16 it blew up at t = 5.4 s. Here: the largest speed over 6 s with shifting stays
    // within 1.5 times that without (the start-up transient both share).
    let (g, h) = (9.81, 0.9);
    let scene = sph_core::samples::hydrostatic_tank(8, h, 2.0);
    let largest = |opts: &[&str]| {
        let mut s = solver(&scene, opts);
        s.set_end_time(6.0);
        let mut worst = 0.0f64;
        while s.time() < 6.0 - 1e-9 {
            s.step().unwrap();
            worst = worst.max(s.fields().fluid.max_speed());
        }
        worst / (g * h).sqrt()
    };
    let (plain, shifted) = (largest(&[]), largest(&["shifting=on"]));
    println!("largest speed over 6 s / sqrt(gH): {plain:.3e} plain, {shifted:.3e} shifted");
    assert!(shifted < 1.5 * plain, "plain {plain}, shifted {shifted}");
}

/// The largest density rate at t = 0 of a tank at rest whose pressure is the EOS's own
/// hydrostatic profile (`dp/dy = -rho(p) g`, integrated down from the surface with the
/// scene's EOS), with options `opts`: at rest the velocity divergence is zero, so the rate is
/// the delta term alone.
fn delta_rate_at_rest(opts: &[&str]) -> f64 {
    let (depth, g) = (0.9, 9.81);
    let mut scene = sph_core::samples::hydrostatic_tank(16, depth, 1.0);
    let eos = EquationOfState::for_scene(&scene);
    for (x, p) in scene.fluid.x.iter().zip(scene.fluid.p.iter_mut()) {
        // Classical RK4 on dp/ds = rho(p) g, s the depth below the surface.
        let steps = 200;
        let ds = (depth - x[1]) / steps as f64;
        let f = |p: f64| eos.density(p) * g;
        *p = (0..steps).fold(0.0, |p, _| {
            let k1 = f(p);
            let k2 = f(p + 0.5 * ds * k1);
            let k3 = f(p + 0.5 * ds * k2);
            let k4 = f(p + ds * k3);
            p + ds / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        });
    }
    let s = rates_at_start::<WendlandC2>(&scene, opts);
    s.method
        .rates
        .iter()
        .map(|r| r.drho.abs())
        .fold(0.0, f64::max)
}

#[test]
fn fourtakas_delta_term_vanishes_at_rest_under_gravity() {
    // Molteni & Colagrossi's difference term diffuses the hydrostatic stratification where
    // the support is cut (the free surface, the walls, whose particles the delta term does
    // not see); Antuono's renormalised gradients and Fourtakas's hydrostatic difference both
    // take it out, the latter without a gradient pass (and it is the gravity default).
    let molteni = delta_rate_at_rest(&["delta_form=molteni"]);
    let antuono = delta_rate_at_rest(&["delta_form=antuono"]);
    let fourtakas = delta_rate_at_rest(&["delta_form=fourtakas"]);
    println!("largest drho/dt at rest: molteni {molteni:.3e}, antuono {antuono:.3e}, fourtakas {fourtakas:.3e}");
    assert!(molteni > 1.0, "molteni {molteni}");
    // Measured: molteni 41.6, antuono 0.053, fourtakas 1.1e-4 (the pair-mean linearisation's
    // second-order remainder).
    assert!(
        fourtakas < 1e-4 * molteni && fourtakas < antuono,
        "fourtakas {fourtakas}, antuono {antuono}, molteni {molteni}"
    );
    assert!(
        antuono < 0.1 * molteni,
        "antuono {antuono}, molteni {molteni}"
    );
    let scene = sph_core::samples::hydrostatic_tank(8, 0.9, 1.0);
    let mut om = OptionMap::default();
    let o = WcsphOptions::from_map(&mut om, &scene).unwrap();
    assert_eq!(o.delta_form, crate::options::DeltaForm::Fourtakas);
}

#[test]
fn the_delta_form_is_the_one_named_when_the_shift_correction_needs_the_density_gradient() {
    // The shift correction (`shift_correct`) makes the geometry pass compute the renormalised
    // density gradient; only Antuono's form may subtract it in the delta term. At rest the
    // shifting speed is zero, so the density rate is the delta term alone and must not
    // depend on the shift options.
    for form in ["molteni", "fourtakas", "antuono"] {
        let named = format!("delta_form={form}");
        let plain = delta_rate_at_rest(&[&named]);
        let corrected = delta_rate_at_rest(&[&named, "shifting=on", "shift_correct=on"]);
        println!("{form}: largest drho/dt at rest {plain:.6e}, with the shift correction {corrected:.6e}");
        // Equal to round-off: with shifting the pair loop evaluates the kernel and its
        // derivative together (`w_and_f_ij`), which may round the last bit differently.
        assert!(
            (plain - corrected).abs() <= 1e-12 * plain,
            "{form}: {plain} against {corrected}"
        );
    }
}

/// The 3D Taylor-Green vortex on the periodic unit cube, 10 particles a side, with a uniform
/// drift and a pseudo-random velocity on top: a disordered flow in a box without walls.
fn stirred_box_3d() -> Scene<3> {
    let mut scene = sph_core::samples::taylor_green_3d(10, 100.0);
    sph_core::samples::stir(&mut scene.fluid, Vector::<3>::new(0.3, -0.2, 0.1), 0.2, 7);
    scene
}

#[test]
fn a_3d_periodic_box_conserves_mass_and_momentum_to_round_off() {
    // Every pair term of WCSPH is antisymmetric (the symmetric pressure gradient, Monaghan's
    // artificial viscosity, the Morris and Monaghan-Cleary laminar terms, the transport
    // velocity's extra stress, the cleaning force), so the momentum changes by round-off
    // only, whatever the particle arrangement; the masses are fixed. Shifting moves the
    // particles, not their velocities. Measured over 150 steps (t = 0.49 to 0.50): 7e-16 to
    // 1.2e-15 of sum m |v| for the momentum, at most 7e-16 for the mass; a term that is not
    // antisymmetric shows orders of magnitude above (below).
    let scene = stirred_box_3d();
    for opts in [
        &[][..],
        &["alpha=0.1", "viscous_form=monaghan-cleary"][..],
        &["delta_form=antuono"][..],
        &["shifting=on"][..],
        &["tvf=on"][..],
        &["cleaning=on"][..],
        &["div_correction=on"][..],
        &["integrator=rk2", "kernel=cubic-spline"][..],
    ] {
        let mut s = solver3(&scene, opts);
        let d = sph_core::samples::drift_over(s.as_mut(), 150).unwrap();
        assert!(d.mass < 1e-12, "{opts:?}: {d:?}");
        assert!(d.momentum < 1e-12, "{opts:?}: {d:?}");
        // The state moved: time advanced and the disordered velocities changed by a good
        // part of the largest speed (measured 0.66 to 0.76).
        assert!(d.time > 0.4 && d.velocity_change > 0.3, "{opts:?}: {d:?}");
    }
    // The measure sees a term that is not antisymmetric: the shift correction's Taylor step
    // u += (grad u) dr is per particle, not per pair (measured 5.0e-5).
    let mut s = solver3(&scene, &["shifting=on", "shift_correct=on"]);
    let d = sph_core::samples::drift_over(s.as_mut(), 150).unwrap();
    assert!(d.momentum > 1e-9, "shift_correct: {d:?}");
}

/// A 3D solver of `scene` with `opts`, with the kernel the options choose.
fn solver3(scene: &Scene<3>, opts: &[&str]) -> Box<dyn Solver<3> + Send> {
    let items: Vec<String> = opts.iter().map(|s| s.to_string()).collect();
    let mut om = OptionMap::parse(&items).unwrap();
    crate::new_solver(scene, &mut om).unwrap()
}
