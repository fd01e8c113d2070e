//! The probe-based observers (hydrostatic, dam-break) on a fluid at rest in its initial state,
//! through the runner: what each metric reads when the method does nothing wrong but the
//! probe is the Shepard sum over fluid particles.

mod common;

use bench_suite::cases::{self, AnyCase};
use bench_suite::run::{run_with, RunOutput, RunRequest};
use common::{at_rest, Scripted};
use sph_core::{OptionMap, Scene, Solver};

fn frozen(scene: &Scene<2>, options: &mut OptionMap) -> anyhow::Result<Box<dyn Solver<2> + Send>> {
    Scripted::boxed(scene, options, at_rest)
}

fn run_frozen(case: &str, resolution: usize) -> RunOutput {
    let out = std::env::temp_dir().join(format!("bench-suite-test-{}-{case}", std::process::id()));
    let req = RunRequest {
        case: case.into(),
        variant: "frozen".into(),
        resolution: Some(resolution),
        options: vec![("steps".into(), "5".into())],
        out: Some(out.clone()),
        ..Default::default()
    };
    let AnyCase::Two(c) = cases::find(case).unwrap() else {
        panic!("{case} is not 2D");
    };
    let r = run_with(c, &req, &frozen).unwrap();
    assert!(r.summary.stable);
    r
}

fn csv_rows(path: &std::path::Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect()
}

#[test]
fn hydrostatic_at_rest() {
    let r = run_frozen("hydrostatic", 20);
    let e = &r.summary.errors;
    assert_eq!(e["max_velocity"], 0.0);
    // The Shepard half level on a lattice is the surface to a small fraction of dx.
    assert!(e["surface_drift"] < 0.01 / 20.0, "{e:?}");
    // The fluid-only Shepard probe reads low near the bottom, where the kernel is cut by the
    // wall: 0.28 dx of hydrostatic head at h = 1.3 dx (Wendland C2). That is all a method at rest shows.
    assert!(
        e["pressure_linf"] > 0.25 / 20.0 && e["pressure_linf"] < 0.31 / 20.0,
        "{e:?}"
    );
    let prof = csv_rows(&r.out_dir.join("pressure_profile.csv"));
    assert_eq!(prof.len(), 20);
    // In the bulk the interpolation of a linear field on a symmetric lattice is exact.
    let mid = &prof[10];
    assert!((mid[1] - mid[2]).abs() < 1e-6 * mid[2], "{mid:?}");
    assert_eq!(csv_rows(&r.out_dir.join("max_velocity.csv")).len(), 6);
    std::fs::remove_dir_all(&r.out_dir).unwrap();
}

#[test]
fn dam_break_at_rest() {
    let r = run_frozen("dam-break", 10);
    let front = csv_rows(&r.out_dir.join("front.csv"));
    let height = csv_rows(&r.out_dir.join("height.csv"));
    assert_eq!((front.len(), height.len()), (6, 6));
    // The front is the column's last particle, the wall height the column height (2a).
    assert!((front[0][1] - (1.0 - 0.05)).abs() < 1e-12, "{front:?}");
    assert!((height[5][1] - 1.0).abs() < 0.01 / 10.0, "{height:?}");
    // A column that never moves stays at Z = 1 - dx / (2a): its RMS against the 13 Martin &
    // Moyce points with 0 < T and Z < 3.8 follows from the table alone.
    let z = 1.0 - 0.05;
    let used: Vec<f64> = bench_suite::cases::dam_break::martin_moyce()
        .into_iter()
        .filter(|&(t, zr)| t > 0.0 && zr < 3.8)
        .map(|(_, zr)| z - zr)
        .collect();
    assert_eq!(used.len(), 13);
    let expected = (used.iter().map(|d| d * d).sum::<f64>() / 13.0).sqrt();
    assert!(
        (r.summary.errors["front_rms"] - expected).abs() < 1e-12,
        "{:?}",
        r.summary.errors
    );
    std::fs::remove_dir_all(&r.out_dir).unwrap();
}
