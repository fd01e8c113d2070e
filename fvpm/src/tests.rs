//! Tests of the FVPM solver: the velocity gradient on a linear field, uniform flow, conservation
//! to round-off in a closed box, a tank at rest, the Taylor-Green rates, fixed particles,
//! restart and thread-count independence.

use crate::fluxes::{Node, NodePass};
use crate::interface::InterfaceGeometry;
use crate::method::{Fvpm, FvpmSolver};
use crate::options::{FvpmOptions, Motion};
use crate::walls::BoxWalls;
use sph_core::eos::EquationOfState;
use sph_core::kernel::WendlandC2;
use sph_core::samples::{hydrostatic_tank, taylor_green, taylor_green_acceleration};
use sph_core::{Kernel, OptionMap, Scene, Solver, Vector};

fn solver(scene: &Scene<2>, opts: &[&str]) -> FvpmSolver<WendlandC2, 2> {
    let items: Vec<String> = opts.iter().map(|s| s.to_string()).collect();
    let mut om = OptionMap::parse(&items).unwrap();
    let o = FvpmOptions::from_map(&mut om, scene).unwrap();
    Fvpm::build(scene, o).unwrap()
}

/// A jittered periodic lattice carrying a linear velocity field: the pair-weighted gradient
/// `G M^-1` is exact for every particle.
#[test]
fn velocity_gradient_of_a_linear_field_is_exact_on_a_jittered_lattice() {
    let mut scene = taylor_green(16, 100.0);
    let dx = scene.dx;
    let mut seed = 99u64;
    let mut jitter = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.3 * dx
    };
    let grad_v = nalgebra::Matrix2::new(0.2, -0.5, 1.1, 0.4);
    for i in 0..scene.fluid.len() {
        scene.fluid.x[i] += Vector::<2>::new(jitter(), jitter());
    }
    let s = solver(&scene, &["motion=eulerian"]);
    let (f, m) = (&s.frame.fluid, &s.method);
    let g = m.geometry();
    let mut fluid = f.clone();
    // A linear field: v_j - v_i = grad_v (x_j - x_i) along every pair away from the period's
    // seam (across it the minimum image and the field disagree).
    for i in 0..fluid.len() {
        fluid.v[i] = grad_v * fluid.x[i];
    }
    let eos = EquationOfState::for_scene(&scene);
    let kernel = Kernel::<WendlandC2, 2>::new(s.frame.kernel.h);
    let walls = BoxWalls::from_scene(&scene).unwrap();
    let mut nodes = vec![Node::default(); fluid.len()];
    NodePass {
        geometry: g,
        fluid: &fluid,
        eos: &eos,
        walls: &walls,
        gradients: true,
        motion: Motion::Eulerian,
        kernel: &kernel,
        w_dx: kernel.w(dx),
        correction_scale: 0.0,
        max_correction: 0.0,
        free_surface: false,
        face_slowdown: 0.0,
    }
    .run(&mut nodes);
    let mut checked = 0;
    for (i, (x, node)) in fluid.x.iter().zip(&nodes).enumerate() {
        // Away from the seam, where the minimum image and the field agree.
        if x.iter().all(|&c| c > 0.2 && c < 0.8) {
            let err = (node.grad_v - grad_v).norm();
            assert!(err < 1e-10, "particle {i}: {err:e}");
            checked += 1;
        }
    }
    assert!(checked > 50, "{checked}");
}

/// A periodic, jittered particle cloud in a uniform flow at `u` with motion `motion` and
/// options `extra`, run until `t_end` (0: 20 steps): the largest velocity change, the
/// largest relative density change and the time reached.
fn uniform_flow_change(motion: &str, extra: &[&str], t_end: f64) -> (f64, f64, f64) {
    let mut scene = taylor_green(12, 100.0);
    scene.physics.viscosity = None;
    let u = Vector::<2>::new(0.3, -0.2);
    let dx = scene.dx;
    for i in 0..scene.fluid.len() {
        scene.fluid.v[i] = u;
        scene.fluid.p[i] = 0.0;
        let k = i as f64;
        scene.fluid.x[i] += Vector::<2>::new((k * 0.37).sin(), (k * 0.61).cos()) * 0.15 * dx;
    }
    let motion = format!("motion={motion}");
    let opts: Vec<&str> = std::iter::once(motion.as_str())
        .chain(extra.iter().copied())
        .collect();
    let mut s = solver(&scene, &opts);
    let rho0 = s.frame.fluid.rho[0];
    let mut steps = 0;
    while if t_end > 0.0 {
        s.frame.clock.time < t_end
    } else {
        steps < 20
    } {
        s.step().unwrap();
        steps += 1;
    }
    let f = &s.frame.fluid;
    let dv = (0..f.len())
        .map(|i| (f.v[i] - u).norm())
        .fold(0.0, f64::max);
    let drho = (0..f.len())
        .map(|i| (f.rho[i] - rho0).abs())
        .fold(0.0, f64::max)
        / rho0;
    (dv, drho, s.frame.clock.time)
}

/// A uniform flow through a periodic, jittered particle cloud moving with it stays uniform
/// to round-off where the particles keep their relative places (fixed, or translated
/// rigidly): the geometric conservation law and the moving-frame fluxes leave nothing.
#[test]
fn uniform_flow_stays_uniform_where_the_particles_keep_their_places() {
    for motion in ["lagrangian", "eulerian"] {
        let (dv, drho, _) = uniform_flow_change(motion, &[], 0.0);
        assert!(dv < 1e-12, "{motion}: velocity change {dv:e}");
        assert!(drho < 1e-12, "{motion}: density change {drho:e}");
    }
}

/// Corrected motion moves the particles relative to each other, and the volumes taken from
/// the geometry at each step's start (`V_i = int psi_i`) carry each step's discrete geometric
/// conservation error into the density: a uniform flow is not kept to round-off (measured
/// over 20 steps: 7.9e-5 m/s of 0.36 m/s, density 1.4e-6). That error is the step's, and it
/// falls at least as the step does: over the same time, half the step leaves at most half the
/// change (measured: 1.5e-5 m/s and 2.7e-7, a fifth).
#[test]
fn uniform_flow_with_corrected_motion_changes_less_with_a_smaller_step() {
    let (dv, drho, t) = uniform_flow_change("corrected", &[], 0.0);
    let (dv2, drho2, _) = uniform_flow_change("corrected", &["cfl=0.6"], t);
    assert!(
        dv2 < 0.5 * dv && drho2 < 0.5 * drho,
        "{dv:e} -> {dv2:e}, {drho:e} -> {drho2:e}"
    );
}

/// Taylor-Green on fixed particles: mass and momentum of the periodic box are conserved to
/// round-off over many steps, and the volumes stay those of the geometry.
#[test]
fn mass_and_momentum_are_conserved_to_round_off() {
    let scene = taylor_green(16, 100.0);
    for motion in ["eulerian", "corrected"] {
        let mut s = solver(&scene, &[&format!("motion={motion}")]);
        let totals = |s: &FvpmSolver<WendlandC2, 2>| {
            let f = &s.frame.fluid;
            let m: f64 = f.m.iter().sum();
            let q = (0..f.len()).fold(Vector::<2>::zeros(), |q, i| q + f.v[i] * f.m[i]);
            let w: f64 = f.vol.iter().sum();
            (m, q, w)
        };
        let (m0, q0, w0) = totals(&s);
        for _ in 0..200 {
            s.step().unwrap();
        }
        let (m1, q1, w1) = totals(&s);
        assert!((m1 - m0).abs() < 1e-12 * m0, "{motion}: mass {m0} -> {m1}");
        assert!(
            (q1 - q0).norm() < 1e-12 * m0,
            "{motion}: momentum {q0:?} -> {q1:?}"
        );
        assert!((w1 - w0).abs() < 1e-12, "{motion}: volume {w0} -> {w1}");
        assert!(
            (w0 - 1.0).abs() < 1e-12,
            "the cells tile the unit square: {w0}"
        );
    }
}

/// A dam break in its closed tank (walls, free surface, moving particles): no mass crosses a
/// face or the surface, and the pair fluxes cancel, so the mass is conserved to round-off.
#[test]
fn mass_is_conserved_to_round_off_in_a_walled_tank() {
    let scene = sph_core::samples::dam_break(10);
    let mut s = solver(&scene, &[]);
    let mass = |s: &FvpmSolver<WendlandC2, 2>| s.frame.fluid.m.iter().sum::<f64>();
    let m0 = mass(&s);
    for _ in 0..300 {
        s.step().unwrap();
    }
    let moved = s.frame.fluid.max_speed();
    assert!(moved > 0.1, "the column collapses: {moved}");
    assert!((mass(&s) - m0).abs() < 1e-12 * m0, "{m0} -> {}", mass(&s));
}

/// The largest `|V_i / int psi_i - 1|` of a solver's fluid: its volumes against the top-hat
/// geometry of its supports at their present positions.
fn volume_mismatch(s: &FvpmSolver<WendlandC2, 2>, radius: f64) -> f64 {
    let f = &s.frame.fluid;
    let mut geometry = crate::InterfaceVectors::new();
    let supports = crate::Supports {
        x: &f.x,
        radius: &vec![radius; f.len()],
    };
    crate::TopHat::new()
        .compute(&s.method.walls.domain, supports, &mut geometry)
        .unwrap();
    (0..f.len())
        .map(|i| (f.vol[i] / geometry.volume[i] - 1.0).abs())
        .fold(0.0, f64::max)
}

/// A dam break through its impact on the far wall (moving particles, free surface, walls):
/// the volume each particle carries stays the space its support owns, `V_i = int psi_i`
/// (Hietel, Steiner & Struckmeier 2000), up to one step's discrete geometric conservation
/// error. Carried from step to step instead, the volumes drifted from it without bound (the
/// step's geometry is frozen at a predicted midpoint), and a time step set by a drifting
/// volume collapsed in scenes with drops.
#[test]
fn moving_particles_keep_their_geometric_volumes() {
    let scene = sph_core::samples::dam_break(10);
    let mut s = solver(&scene, &[]);
    let radius = s.method.options().radius * scene.dx;
    let mut worst = 0.0f64;
    while s.frame.clock.time < 0.4 {
        s.step().unwrap();
        if s.frame.clock.steps.is_multiple_of(10) {
            worst = worst.max(volume_mismatch(&s, radius));
        }
    }
    let moved = s.frame.fluid.max_speed();
    assert!(moved > 0.5, "the surge runs up the far wall: {moved}");
    // Measured 1.8e-3 over 1111 steps; carried from step to step, 0.23.
    assert!(worst < 1e-2, "largest |V / int psi - 1| {worst:e}");
}

/// The rates of the Taylor-Green field at t = 0 converge to the exact acceleration.
#[test]
fn taylor_green_rates_converge_to_the_exact_acceleration() {
    let errors: Vec<f64> = [16usize, 32, 64]
        .iter()
        .map(|&n| {
            let scene = taylor_green(n, 100.0);
            let mut fresh = solver(&scene, &["motion=lagrangian"]);
            let (frame, m) = (&mut fresh.frame, &mut fresh.method);
            m.eval_rates(frame);
            let f = &frame.fluid;
            let nu = 1.0 / 100.0;
            let (mut err, mut norm) = (0.0, 0.0);
            for i in 0..f.len() {
                let a = m.rates[i].dq / f.m[i];
                let exact = taylor_green_acceleration(&f.x[i], nu);
                err += (a - exact).norm();
                norm += exact.norm();
            }
            err / norm
        })
        .collect();
    // Second order: measured 0.250, 0.0725, 0.0216 (radius 1.2).
    for k in 1..errors.len() {
        let order = (errors[k - 1] / errors[k]).log2();
        assert!(order > 1.6, "order {order}: {errors:?}");
    }
    assert!(errors[2] < 0.03, "{errors:?}");
}

/// A tank of water at rest stays at rest: walls and gravity are well balanced.
#[test]
fn tank_at_rest_stays_at_rest() {
    let scene = hydrostatic_tank(10, 0.5, 0.5);
    let mut s = solver(&scene, &[]);
    let u = (9.81f64 * 0.5).sqrt();
    let mut worst = 0.0f64;
    while s.frame.clock.time < 0.1 {
        s.step().unwrap();
        worst = worst.max(s.frame.fluid.max_speed());
    }
    // Measured 6.9e-4 m/s (3.1e-4 sqrt(gH)): the start-up compression of the column.
    assert!(worst < 1e-3 * u, "max speed {worst:e} (sqrt(gH) = {u})");
}

/// A restart from a checkpoint continues bit for bit, and the result does not depend on the
/// number of threads.
#[test]
fn restart_and_thread_count_leave_the_result_unchanged() {
    let scene = sph_core::samples::dam_break(8);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut a = solver(&scene, &[]);
            for _ in 0..10 {
                a.step().unwrap();
            }
            let cp = a.checkpoint();
            for _ in 0..10 {
                a.step().unwrap();
            }
            let mut b = solver(&scene, &[]);
            b.restore(&cp).unwrap();
            for _ in 0..10 {
                b.step().unwrap();
            }
            assert_eq!(a.frame.fluid.x, b.frame.fluid.x);
            assert_eq!(a.frame.fluid.v, b.frame.fluid.v);
            assert_eq!(a.frame.fluid.rho, b.frame.fluid.rho);
            a.frame.fluid.clone()
        })
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one.x, two.x);
    assert_eq!(one.v, two.v);
}

/// Three dimensions (quadrature geometry): a periodic viscous shear wave conserves mass and
/// momentum to round-off and decays at the viscous rate.
#[test]
fn three_dimensional_shear_wave_conserves_and_decays() {
    use sph_core::geometry::lattice_box;
    use sph_core::scene::fluid_from_positions;
    use sph_core::{ParticleSet, Physics};
    // 10 a side: the periodic pair search needs at least three cells of twice the radius.
    let n = 10;
    let dx = 1.0 / n as f64;
    let pts = lattice_box(Vector::<3>::zeros(), Vector::<3>::from_element(1.0), dx);
    let fluid = fluid_from_positions(
        &pts,
        dx,
        1.0,
        |x| Vector::<3>::new((2.0 * std::f64::consts::PI * x[1]).sin(), 0.0, 0.0),
        |_| 0.0,
    );
    let scene = Scene {
        name: "shear-3d".into(),
        domain_min: Vector::<3>::zeros(),
        domain_max: Vector::<3>::from_element(1.0),
        dx,
        rho0: 1.0,
        c0: 10.0,
        background_pressure: 0.0,
        u_ref: 1.0,
        physics: Physics {
            viscosity: Some(0.01),
            periodic: [true; 3],
            ..Default::default()
        },
        fluid,
        walls: ParticleSet::new(),
        t_end: 1.0,
    };
    let mut om = OptionMap::default();
    let o = FvpmOptions::from_map(&mut om, &scene).unwrap();
    assert_eq!(o.geometry, crate::GeometryChoice::Quadrature);
    let mut s = Fvpm::<WendlandC2, 3>::build(&scene, o).unwrap();
    let totals = |s: &FvpmSolver<WendlandC2, 3>| {
        let f = &s.frame.fluid;
        let q = (0..f.len()).fold(Vector::<3>::zeros(), |q, i| q + f.v[i] * f.m[i]);
        let e: f64 = (0..f.len()).map(|i| f.m[i] * f.v[i].norm_squared()).sum();
        (f.m.iter().sum::<f64>(), q, e)
    };
    let (m0, q0, e0) = totals(&s);
    // The partition of unity: the volumes tile the cube to round-off (measured 6.7e-16).
    assert!(
        (m0 - 1.0).abs() < 1e-12,
        "the volumes tile the cube: mass {m0}"
    );
    for _ in 0..30 {
        s.step().unwrap();
    }
    let (m1, q1, e1) = totals(&s);
    assert!((m1 - m0).abs() < 1e-13, "mass {m0} -> {m1}");
    assert!((q1 - q0).norm() < 1e-13, "momentum {q0:?} -> {q1:?}");
    // The energy decays as exp(-2 nu k^2 t): at 10 particles a wavelength the viscous decay
    // rate is 0.952 of the exact one (measured).
    let t = s.frame.clock.time;
    let rate = (e1 / e0).ln() / (-2.0 * 0.01 * (2.0 * std::f64::consts::PI).powi(2) * t);
    assert!((rate - 1.0).abs() < 0.1, "decay rate / exact = {rate}");
}

/// The 3D Taylor-Green vortex on the periodic unit cube, 10 particles a side, with a uniform
/// drift and a pseudo-random velocity on top: a disordered flow in a box without walls.
fn stirred_box_3d() -> Scene<3> {
    let mut scene = sph_core::samples::taylor_green_3d(10, 100.0);
    sph_core::samples::stir(&mut scene.fluid, Vector::<3>::new(0.3, -0.2, 0.1), 0.2, 7);
    scene
}

/// The 3D drift of `steps` steps with `opts` (quadrature geometry, the only one in 3D).
fn drift_3d(scene: &Scene<3>, opts: &[&str], steps: usize) -> sph_core::samples::Drift {
    let items: Vec<String> = opts.iter().map(|s| s.to_string()).collect();
    let mut om = OptionMap::parse(&items).unwrap();
    let mut s = crate::new_solver(scene, &mut om).unwrap();
    sph_core::samples::drift_over(s.as_mut(), steps).unwrap()
}

/// Fixed particles in a 3D periodic box: the interface fluxes are evaluated once per pair
/// (F_ij = -F_ji to the last bit), so mass and momentum change by the round-off of the sums
/// only. Measured over 200 steps (t = 0.8): mass 3e-15 to 1.9e-14, momentum 7e-16 to 8e-15
/// of sum m |v|.
#[test]
fn a_3d_periodic_box_of_fixed_particles_conserves_mass_and_momentum_to_round_off() {
    let scene = stirred_box_3d();
    for opts in [
        &[][..],
        &["motion=eulerian", "riemann=exact"][..],
        &["motion=eulerian", "riemann=rusanov", "integrator=rk2"][..],
    ] {
        let d = drift_3d(&scene, opts, 200);
        assert!(d.mass < 1e-12, "{opts:?}: {d:?}");
        assert!(d.momentum < 1e-12, "{opts:?}: {d:?}");
        // The state moved: time advanced and the disordered velocities changed by a good
        // part of the largest speed.
        assert!(d.time > 0.5 && d.velocity_change > 0.3, "{opts:?}: {d:?}");
    }
}

/// Moving particles in a 3D periodic box: the volumes and interface vectors are recomputed
/// every stage (0.4 s a step at 1000 particles, hence few steps) and the fluxes still cancel
/// pair by pair. Measured: mass 2.7e-15 and 4.1e-15, momentum 1.4e-15 and 1.7e-15 of
/// sum m |v| (corrected, lagrangian).
#[test]
fn a_3d_periodic_box_of_moving_particles_conserves_mass_and_momentum_to_round_off() {
    let scene = stirred_box_3d();
    for (opts, steps) in [
        (&["motion=corrected", "riemann=hll"][..], 15),
        (&["motion=lagrangian", "riemann=acoustic"][..], 10),
    ] {
        let d = drift_3d(&scene, opts, steps);
        assert!(d.mass < 1e-12, "{opts:?}: {d:?}");
        assert!(d.momentum < 1e-12, "{opts:?}: {d:?}");
        assert!(d.time > 0.03 && d.velocity_change > 0.05, "{opts:?}: {d:?}");
    }
}

/// [`hydrostatic_tank`] `(n, 1, 1)` with a block `[lo, hi]` standing on its floor: wall
/// particles in three layers inside it (`sph_core::geometry::add_box_obstacle`, its bottom
/// not exposed), the fluid it holds removed.
pub(crate) fn tank_with_block(n: usize, lo: Vector<2>, hi: Vector<2>) -> Scene<2> {
    let mut scene = hydrostatic_tank(n, 1.0, 1.0);
    let mut exposed = [[true; 2]; 2];
    exposed[1][0] = false;
    let dx = scene.dx;
    sph_core::geometry::add_box_obstacle(&mut scene.walls, &lo, &hi, dx, 1000.0, 3, exposed);
    let f = std::mem::take(&mut scene.fluid);
    for i in 0..f.len() {
        let x = f.x[i];
        if !(x[0] > lo[0] && x[0] < hi[0] && x[1] > lo[1] && x[1] < hi[1]) {
            scene.fluid.push(x, f.v[i], f.rho[i], f.p[i], f.m[i]);
        }
    }
    scene
}

/// A column of water collapsing onto a block on the floor (2D, the quadrature geometry):
/// the flow runs up the block's face and over it, no particle centre enters it (the run would
/// stop), and the mass is kept to round-off.
#[test]
fn a_collapsing_column_runs_up_a_block_and_never_enters_it() {
    let (lo, hi) = (Vector::<2>::new(0.5, 0.0), Vector::<2>::new(0.8, 0.3));
    let mut scene = tank_with_block(10, lo, hi);
    let f = std::mem::take(&mut scene.fluid);
    for i in (0..f.len()).filter(|&i| f.x[i][0] < 0.4) {
        scene.fluid.push(f.x[i], f.v[i], f.rho[i], f.p[i], f.m[i]);
    }
    let mut s = solver(&scene, &[]);
    assert_eq!(
        s.method.options().geometry,
        crate::GeometryChoice::Quadrature
    );
    let m0: f64 = s.frame.fluid.m.iter().sum();
    let mut run_up = 0.0f64;
    while s.frame.clock.time < 0.3 {
        s.step().unwrap();
        let f = &s.frame.fluid;
        for i in 0..f.len() {
            let x = f.x[i];
            assert!(
                !(x[0] > lo[0] && x[0] < hi[0] && x[1] < hi[1]),
                "particle {i} at {x:?} inside the block"
            );
            // The column's particles start at x < 0.4: none in this band before the flow.
            if x[0] < lo[0] && x[0] > lo[0] - 0.08 {
                run_up = run_up.max(x[1]);
            }
        }
    }
    let m1: f64 = s.frame.fluid.m.iter().sum();
    println!(
        "run-up at the block's face {run_up:.3} m in {} steps, mass change {:.1e}",
        s.frame.clock.steps,
        m1 / m0 - 1.0
    );
    assert!((m1 / m0 - 1.0).abs() < 1e-12);
    assert!(
        run_up > hi[1],
        "the water rose to {run_up} m only by the 0.3 m block"
    );
}
