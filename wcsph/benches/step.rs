//! One WCSPH time step on the Taylor-Green scene (periodic, viscous, shifting on as the
//! bench-suite's taylor-green defaults), at 10k and 100k particles.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sph_core::geometry::lattice_box;
use sph_core::scene::fluid_from_positions;
use sph_core::{OptionMap, ParticleSet, Physics, Scene, Vector};
use std::f64::consts::PI;

fn taylor_green(n: usize) -> Scene<2> {
    let dx = 1.0 / n as f64;
    let pts = lattice_box(Vector::<2>::zeros(), Vector::<2>::new(1.0, 1.0), dx);
    let fluid = fluid_from_positions(
        &pts,
        dx,
        1.0,
        |x| {
            let (a, b) = (2.0 * PI * x[0], 2.0 * PI * x[1]);
            Vector::<2>::new(-a.cos() * b.sin(), a.sin() * b.cos())
        },
        |x| -0.25 * ((4.0 * PI * x[0]).cos() + (4.0 * PI * x[1]).cos()),
    );
    Scene {
        name: "taylor-green".into(),
        domain_min: Vector::<2>::zeros(),
        domain_max: Vector::<2>::new(1.0, 1.0),
        dx,
        rho0: 1.0,
        c0: 10.0,
        background_pressure: 0.0,
        u_ref: 1.0,
        physics: Physics {
            viscosity: Some(0.01),
            periodic: [true, true],
            ..Default::default()
        },
        fluid,
        walls: ParticleSet::new(),
        t_end: 1.0,
    }
}

fn step(c: &mut Criterion) {
    let mut g = c.benchmark_group("wcsph_step_taylor_green");
    g.sample_size(10);
    for n in [100usize, 316] {
        let scene = taylor_green(n);
        let opts: Vec<String> = ["shifting=on", "hdx=1.7", "shift_coeff=8"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let mut om = OptionMap::parse(&opts).unwrap();
        let mut solver = wcsph::new_solver(&scene, &mut om).unwrap();
        solver.step().unwrap();
        let particles = scene.fluid.len();
        g.throughput(Throughput::Elements(particles as u64));
        g.bench_with_input(
            BenchmarkId::from_parameter(particles),
            &particles,
            |b, _| b.iter(|| solver.step().unwrap()),
        );
    }
    g.finish();
}

criterion_group!(benches, step);
criterion_main!(benches);
