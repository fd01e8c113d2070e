//! Criterion benchmarks of the pressure Poisson equation: assembly and each linear solver
//! (BiCGSTAB, CG, AMG-CG, Cholesky, LU; the Krylov solvers from zero to a tolerance of 1e-8, each
//! solver's iteration count printed first), on a 2D periodic lattice with a slightly
//! jittered Taylor-Green-like source, at 10k and 100k particles (one pinned particle fixes
//! the level).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use isph::linear::SolverChoice;
use isph::ppe::{assemble, Ppe, PpeInput, Role};
use sph_core::geometry::lattice_box;
use sph_core::kernel::WendlandC2;
use sph_core::{CellList, GridSpec, Kernel, Vector};
use std::f64::consts::PI;

struct Setup {
    kernel: Kernel<WendlandC2, 2>,
    x: Vec<Vector<2>>,
    vol: Vec<f64>,
    list: CellList<2>,
    empty: CellList<2>,
    role: Vec<Role>,
    source: Vec<f64>,
}

fn setup(n_side: usize) -> Setup {
    let dx = 1.0 / n_side as f64;
    let kernel = Kernel::<WendlandC2, 2>::new(1.5 * dx);
    let mut x = lattice_box(Vector::<2>::zeros(), Vector::<2>::new(1.0, 1.0), dx);
    // A deterministic jitter of 5% of dx, so that the matrix is not a lattice stencil.
    for (i, p) in x.iter_mut().enumerate() {
        let s = (i as f64 * 12.9898).sin() * 43758.5453;
        let t = (i as f64 * 78.233).sin() * 12345.6789;
        p[0] = (p[0] + 0.05 * dx * (s - s.floor() - 0.5)).rem_euclid(1.0);
        p[1] = (p[1] + 0.05 * dx * (t - t.floor() - 0.5)).rem_euclid(1.0);
    }
    let spec = GridSpec::new(
        Vector::<2>::zeros(),
        Vector::<2>::new(1.0, 1.0),
        kernel.support(),
        [true, true],
    )
    .unwrap();
    let mut list = CellList::new(spec.clone());
    list.build(&x);
    let n = x.len();
    let mut role = vec![Role::Unknown; n];
    role[0] = Role::Dirichlet(0.0);
    let mut source: Vec<f64> = x
        .iter()
        .map(|p| (2.0 * PI * p[0]).cos() * (2.0 * PI * p[1]).cos())
        .collect();
    let mean = source.iter().sum::<f64>() / n as f64;
    source.iter_mut().for_each(|s| *s -= mean);
    Setup {
        kernel,
        vol: vec![dx * dx; n],
        x,
        list,
        empty: CellList::new(spec),
        role,
        source,
    }
}

fn build(s: &Setup) -> Ppe {
    let h = s.kernel.h;
    assemble(&PpeInput {
        kernel: &s.kernel,
        eta2: 1e-4 * h * h,
        fluid_x: &s.x,
        fluid_vol: &s.vol,
        fluid_id: &[],
        fluid_list: &s.list,
        role: &s.role,
        source: &s.source,
        wall_x: &[],
        wall_vol: &[],
        wall_list: &s.empty,
        wall_gradient: &[],
        wall_dry: &[],
        wall_flux: None,
    })
}

fn bench_ppe(c: &mut Criterion) {
    let mut g = c.benchmark_group("ppe");
    g.sample_size(10);
    for n_side in [100usize, 316] {
        let s = setup(n_side);
        let n = s.x.len();
        g.bench_with_input(BenchmarkId::new("assembly", n), &s, |b, s| {
            b.iter(|| build(s))
        });
        let ppe = build(&s);
        for choice in [
            SolverChoice::Bicgstab,
            SolverChoice::Cg,
            SolverChoice::AmgCg,
            SolverChoice::Cholesky,
            SolverChoice::Lu,
        ] {
            let mut solver = choice.build(1e-8, 10_000);
            // One solve outside the timing, for its iteration count and residual.
            let mut x = vec![0.0; ppe.b.len()];
            let rep = solver.solve(&ppe.a, &ppe.b, &mut x).unwrap();
            println!(
                "ppe/{choice}/{n}: {} iterations, true residual {:.2e}",
                rep.iterations, rep.residual
            );
            g.bench_function(BenchmarkId::new(choice.to_string(), n), |b| {
                b.iter(|| {
                    let mut x = vec![0.0; ppe.b.len()];
                    solver.solve(&ppe.a, &ppe.b, &mut x).unwrap()
                })
            });
        }
        // amg-cg as in a run: the rows named, the hierarchy of the first solve carried to the
        // next (the same matrix here, so every timed solve reuses it: the saving of the setup).
        let keyed = ppe
            .a
            .clone()
            .with_row_keys((0..ppe.b.len() as u32).collect());
        let mut solver = SolverChoice::AmgCg.build(1e-8, 10_000);
        solver
            .solve(&keyed, &ppe.b, &mut vec![0.0; ppe.b.len()])
            .unwrap();
        g.bench_function(BenchmarkId::new("amg-cg-carried", n), |b| {
            b.iter(|| {
                let mut x = vec![0.0; ppe.b.len()];
                let rep = solver.solve(&keyed, &ppe.b, &mut x).unwrap();
                assert!(rep.reused_setup);
                rep
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench_ppe);
criterion_main!(benches);
