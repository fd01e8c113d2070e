//! One time step per implemented variant (with the case's default options for that variant):
//! taylor-green at 10k and 100k particles in 2D, taylor-green-3d at 97k (46^3) in 3D, for
//! every variant that runs the case.

use bench_suite::cases::taylor_green::TaylorGreen;
use bench_suite::cases::taylor_green_3d::TaylorGreen3d;
use bench_suite::cases::Case;
use bench_suite::run::{build, RunRequest};
use bench_suite::variants::{new_solver, VARIANTS};
use criterion::measurement::WallTime;
use criterion::{
    criterion_group, criterion_main, BenchmarkGroup, BenchmarkId, Criterion, Throughput,
};
use sph_core::OptionMap;

/// Benchmarks one step of `case` at each resolution for every implemented variant that runs
/// it, in the group `g`: the entries are `variant/particles`.
fn steps_of<const D: usize>(
    g: &mut BenchmarkGroup<'_, WallTime>,
    case: &dyn Case<D>,
    resolutions: &[usize],
) {
    let info = case.info();
    for variant in VARIANTS.iter().filter(|v| v.implemented) {
        if case.unsupported(variant.name).is_some() {
            continue;
        }
        for &n in resolutions {
            let req = RunRequest {
                case: info.name.into(),
                variant: variant.name.into(),
                resolution: Some(n),
                ..Default::default()
            };
            let (setup, _, _) =
                build(case, &req).unwrap_or_else(|e| panic!("{} builds at {n}: {e:#}", info.name));
            let mut opts = OptionMap::default();
            for (k, v) in case.default_options(variant.name) {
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
}

fn step(c: &mut Criterion) {
    let mut g = c.benchmark_group("step_taylor_green");
    g.sample_size(10);
    steps_of(&mut g, &TaylorGreen, &[100, 316]);
    g.finish();
    let mut g = c.benchmark_group("step_taylor_green_3d");
    g.sample_size(10);
    steps_of(&mut g, &TaylorGreen3d, &[46]);
    g.finish();
}

criterion_group!(benches, step);
criterion_main!(benches);
