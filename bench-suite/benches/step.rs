//! One time step per implemented variant on the taylor-green case (with the case's default
//! options for that variant), at 10k and 100k particles.

use bench_suite::cases::taylor_green::TaylorGreen;
use bench_suite::cases::Case;
use bench_suite::run::{build, RunRequest};
use bench_suite::variants::{new_solver, VARIANTS};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sph_core::OptionMap;

fn step(c: &mut Criterion) {
    let mut g = c.benchmark_group("step_taylor_green");
    g.sample_size(10);
    for variant in VARIANTS.iter().filter(|v| v.implemented) {
        for n in [100usize, 316] {
            let req = RunRequest {
                case: "taylor-green".into(),
                variant: variant.name.into(),
                resolution: Some(n),
                ..Default::default()
            };
            let (setup, _, _) = build(&TaylorGreen, &req).expect("taylor-green builds");
            let mut opts = OptionMap::default();
            for (k, v) in TaylorGreen.default_options(variant.name) {
                opts.default_for(k, v);
            }
            let mut solver = new_solver(variant.name, &setup.scene, &mut opts).expect("solver");
            solver.step().expect("first step");
            let particles = setup.scene.fluid.len();
            g.throughput(Throughput::Elements(particles as u64));
            g.bench_with_input(
                BenchmarkId::new(variant.name, particles),
                &particles,
                |b, _| b.iter(|| solver.step().expect("step")),
            );
        }
    }
    g.finish();
}

criterion_group!(benches, step);
criterion_main!(benches);
