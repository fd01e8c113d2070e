//! Neighbour grid build + one gather sweep summing W over neighbours, 2D lattice, h/dx = 1.3.
//! Reports time per iteration; divide by the particle count for ns per particle.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sph_core::geometry::lattice_box;
use sph_core::kernel::{CubicSpline, Kernel, WendlandC2};
use sph_core::neighbours::{par_gather, CellList, GridSpec};
use sph_core::particles::{ParticleSet, PermuteScratch, Vector};
use sph_core::KernelShape;

fn setup(n_side: usize) -> (ParticleSet<2>, f64) {
    let dx = 1.0 / n_side as f64;
    let pts = lattice_box(Vector::<2>::zeros(), Vector::<2>::new(1.0, 1.0), dx);
    let mut set = ParticleSet::new();
    for p in pts {
        set.push(p, Vector::<2>::zeros(), 1.0, 0.0, dx * dx);
    }
    (set, dx)
}

fn sweep<K: KernelShape>(c: &mut Criterion, label: &str) {
    let mut g = c.benchmark_group(format!("build_and_sweep_{label}"));
    g.sample_size(10);
    for n_side in [100usize, 317, 1000] {
        let (mut set, dx) = setup(n_side);
        let n = set.len();
        let kernel = Kernel::<K, 2>::new(1.3 * dx);
        let spec = GridSpec::new(
            Vector::<2>::zeros(),
            Vector::<2>::new(1.0, 1.0),
            kernel.support(),
            [true, true],
        )
        .unwrap();
        let mut list = CellList::new(spec);
        let mut scratch = PermuteScratch::default();
        let mut sum = vec![0.0; n];
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                list.build_and_sort(&mut set, &mut scratch);
                let h = kernel.support();
                let (x, vol) = (&set.x, &set.vol);
                par_gather(&mut sum, |i, o| {
                    *o = list
                        .fold_neighbours(&x[i], x, h, 0.0, |s, j, _d, r| s + vol[j] * kernel.w(r));
                });
                std::hint::black_box(sum[n / 2]);
            })
        });
    }
    g.finish();
}

fn benches(c: &mut Criterion) {
    sweep::<CubicSpline>(c, "cubic");
    sweep::<WendlandC2>(c, "wendland_c2");
}

criterion_group!(neighbour_benches, benches);
criterion_main!(neighbour_benches);
