//! Small reference scenes for the methods' unit tests and benchmarks, and the conservation
//! measure of their periodic-box tests (the bench-suite holds the real cases, with their
//! references and metrics).

use crate::geometry::{lattice_box, OpenTank};
use crate::scene::fluid_from_positions;
use crate::{ParticleSet, Physics, Scene, Solver, SolverError, Vector};
use std::f64::consts::PI;

/// Taylor-Green vortex on the periodic unit square, `n` particles a side, `nu = 1 / re`.
pub fn taylor_green(n: usize, re: f64) -> Scene<2> {
    let dx = 1.0 / n as f64;
    let pts = lattice_box(Vector::<2>::zeros(), Vector::<2>::new(1.0, 1.0), dx);
    let fluid = fluid_from_positions(&pts, dx, 1.0, taylor_green_velocity, |x| {
        -0.25 * ((4.0 * PI * x[0]).cos() + (4.0 * PI * x[1]).cos())
    });
    periodic_unit_box("taylor-green", fluid, dx, re)
}

/// The scene of the Taylor-Green samples: `fluid` in the periodic unit box of any dimension,
/// rho0 = 1, c0 = 10, U = 1, `nu = 1 / re`, to t = 1.
fn periodic_unit_box<const D: usize>(
    name: &str,
    fluid: ParticleSet<D>,
    dx: f64,
    re: f64,
) -> Scene<D> {
    Scene {
        name: name.into(),
        domain_min: Vector::<D>::zeros(),
        domain_max: Vector::<D>::from_element(1.0),
        dx,
        rho0: 1.0,
        c0: 10.0,
        background_pressure: 0.0,
        u_ref: 1.0,
        physics: Physics {
            viscosity: Some(1.0 / re),
            periodic: [true; D],
            ..Default::default()
        },
        fluid,
        walls: ParticleSet::new(),
        t_end: 1.0,
    }
}

/// The Taylor-Green velocity at t = 0 (U = 1).
pub fn taylor_green_velocity(x: &Vector<2>) -> Vector<2> {
    let (a, b) = (2.0 * PI * x[0], 2.0 * PI * x[1]);
    Vector::<2>::new(-a.cos() * b.sin(), a.sin() * b.cos())
}

/// The Lagrangian acceleration of the Taylor-Green field at t = 0 with viscosity `nu`:
/// `-8 pi^2 nu u + (u . grad) u`, the convective part being `-grad p / rho` with
/// `p = -(cos 4 pi x + cos 4 pi y) / 4` (for the methods' rate tests).
pub fn taylor_green_acceleration(x: &Vector<2>, nu: f64) -> Vector<2> {
    let b = -8.0 * PI * PI * nu;
    let (a1, a2) = (2.0 * PI * x[0], 2.0 * PI * x[1]);
    let conv = Vector::<2>::new(-PI * (2.0 * a1).sin(), -PI * (2.0 * a2).sin());
    taylor_green_velocity(x) * b + conv
}

/// The 3D Taylor-Green vortex on the periodic unit cube, `n` particles a side,
/// `nu = 1 / re`: `u = (sin a cos b cos c, -cos a sin b cos c, 0)` with `(a, b, c) = 2 pi x`,
/// `p = (cos 2a + cos 2b)(cos 2c + 2) / 16` (the bench-suite's `taylor-green-3d` scaled to
/// the unit cube).
pub fn taylor_green_3d(n: usize, re: f64) -> Scene<3> {
    let dx = 1.0 / n as f64;
    let (lo, hi) = (Vector::<3>::zeros(), Vector::<3>::from_element(1.0));
    let fluid = fluid_from_positions(
        &lattice_box(lo, hi, dx),
        dx,
        1.0,
        taylor_green_3d_velocity,
        |x| {
            let (a, b, c) = (2.0 * PI * x[0], 2.0 * PI * x[1], 2.0 * PI * x[2]);
            ((2.0 * a).cos() + (2.0 * b).cos()) * ((2.0 * c).cos() + 2.0) / 16.0
        },
    );
    periodic_unit_box("taylor-green-3d", fluid, dx, re)
}

/// The 3D Taylor-Green velocity at t = 0 on the unit cube (U = 1).
pub fn taylor_green_3d_velocity(x: &Vector<3>) -> Vector<3> {
    let (sa, ca) = (2.0 * PI * x[0]).sin_cos();
    let (sb, cb) = (2.0 * PI * x[1]).sin_cos();
    let cc = (2.0 * PI * x[2]).cos();
    Vector::<3>::new(sa * cb * cc, -ca * sb * cc, 0.0)
}

/// Adds a uniform `drift` and a deterministic pseudo-random velocity, each component uniform
/// in `[-noise / 2, noise / 2]` (a linear congruential sequence from `seed`), to every
/// particle of `set`: a disordered flow for the conservation tests, the same on every run.
pub fn stir<const D: usize>(set: &mut ParticleSet<D>, drift: Vector<D>, noise: f64, seed: u64) {
    let mut state = seed;
    for v in set.v.iter_mut() {
        for a in 0..D {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let r = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            v[a] += drift[a] + noise * r;
        }
    }
}

/// Water at rest, `n` particles deep (depth `h`), in an open tank `width` wide with three
/// wall layers, gravity 9.81, hydrostatic pressure.
pub fn hydrostatic_tank(n: usize, depth: f64, width: f64) -> Scene<2> {
    let (rho0, g) = (1000.0, 9.81);
    let dx = depth / n as f64;
    let width = (width / dx).round() * dx;
    let height = ((1.2 * depth) / dx).round() * dx;
    let pts = lattice_box(Vector::<2>::zeros(), Vector::<2>::new(width, depth), dx);
    let fluid = fluid_from_positions(
        &pts,
        dx,
        rho0,
        |_| Vector::zeros(),
        |x| rho0 * g * (depth - x[1]),
    );
    let tank = OpenTank::new(width, height, dx, rho0, 3);
    Scene {
        name: "hydrostatic".into(),
        domain_min: tank.domain_min,
        domain_max: tank.domain_max,
        dx,
        rho0,
        c0: 10.0 * (g * depth).sqrt(),
        background_pressure: 0.0,
        u_ref: (g * depth).sqrt(),
        physics: Physics {
            gravity: Some(Vector::<2>::new(0.0, -g)),
            walls: true,
            free_surface: true,
            ..Default::default()
        },
        fluid,
        walls: tank.walls,
        t_end: 1.0,
    }
}

/// Dam break (Martin & Moyce 1952): a column `a` wide and `2a` high (a = 0.146 m, `n`
/// particles across it) against the left wall of a tank `4a` long, free-slip walls.
pub fn dam_break(n: usize) -> Scene<2> {
    let (rho0, g, a) = (1000.0, 9.81, 0.146);
    let dx = a / n as f64;
    let pts = lattice_box(Vector::<2>::zeros(), Vector::<2>::new(a, 2.0 * a), dx);
    let fluid = fluid_from_positions(
        &pts,
        dx,
        rho0,
        |_| Vector::zeros(),
        |x| rho0 * g * (2.0 * a - x[1]),
    );
    let (width, height) = (4.0 * a, 3.0 * a);
    let tank = OpenTank::new(width, height, dx, rho0, 3);
    Scene {
        name: "dam-break".into(),
        domain_min: tank.domain_min,
        domain_max: tank.domain_max,
        dx,
        rho0,
        c0: 10.0 * (2.0 * g * 2.0 * a).sqrt(),
        background_pressure: 0.0,
        u_ref: (2.0 * g * 2.0 * a).sqrt(),
        physics: Physics {
            gravity: Some(Vector::<2>::new(0.0, -g)),
            walls: true,
            wall_slip: crate::boundary::WallSlip::FreeSlip,
            free_surface: true,
            ..Default::default()
        },
        fluid,
        walls: tank.walls,
        t_end: 1.0,
    }
}

/// What a run did to the totals of its fluid, for the conservation tests: the drifts of the
/// mass and the momentum, and how far the state moved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drift {
    /// `|M(t) - M(0)| / M(0)`.
    pub mass: f64,
    /// `|Q(t) - Q(0)| / sum m |v|` at the start, `Q = sum m v`.
    pub momentum: f64,
    /// The time reached.
    pub time: f64,
    /// The largest change of a particle's velocity (particles matched by id) over the
    /// largest speed at the start.
    pub velocity_change: f64,
}

/// The fluid's mass, momentum and `sum m |v|`.
fn fluid_totals<const D: usize>(f: &ParticleSet<D>) -> (f64, Vector<D>, f64) {
    (0..f.len()).fold((0.0, Vector::zeros(), 0.0), |(m, q, s), i| {
        (m + f.m[i], q + f.v[i] * f.m[i], s + f.m[i] * f.v[i].norm())
    })
}

/// Runs `solver` for `steps` steps and measures the [`Drift`] of its fluid.
pub fn drift_over<const D: usize>(
    solver: &mut dyn Solver<D>,
    steps: usize,
) -> Result<Drift, SolverError> {
    let by_id = |f: &ParticleSet<D>| {
        let mut v: Vec<(u32, Vector<D>)> = f.id.iter().copied().zip(f.v.iter().copied()).collect();
        v.sort_unstable_by_key(|p| p.0);
        v
    };
    let start = solver.fields().fluid;
    let (m0, q0, s0) = fluid_totals(start);
    let (v0, u0) = (by_id(start), start.max_speed());
    for _ in 0..steps {
        solver.step()?;
    }
    let end = solver.fields().fluid;
    let (m1, q1, _) = fluid_totals(end);
    let velocity_change = v0
        .iter()
        .zip(by_id(end))
        .map(|((i0, a), (i1, b))| {
            assert_eq!(*i0, i1, "the particle ids are kept");
            (b - a).norm()
        })
        .fold(0.0, f64::max)
        / u0;
    Ok(Drift {
        mass: (m1 - m0).abs() / m0,
        momentum: (q1 - q0).norm() / s0,
        time: solver.time(),
        velocity_change,
    })
}
