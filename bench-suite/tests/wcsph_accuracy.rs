//! wcsph on the core cases at small resolutions, with the case defaults: the physics checks
//! that CI can afford (each run takes seconds). The figures at the resolutions are
//! measured by `bench-suite run` and recorded in README.md.

use bench_suite::run::{run, RunRequest, RunSummary};
use std::path::PathBuf;

fn run_case(case: &str, resolution: usize, set: &[(&str, &str)]) -> RunSummary {
    let out: PathBuf = std::env::temp_dir().join(format!(
        "bench-suite-wcsph-{}-{case}-{resolution}",
        std::process::id()
    ));
    let req = RunRequest {
        case: case.into(),
        variant: "wcsph".into(),
        resolution: Some(resolution),
        set: set
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
        out: Some(out.clone()),
        ..Default::default()
    };
    let s = run(&req).expect("run starts").summary;
    let _ = std::fs::remove_dir_all(&out);
    assert!(s.stable, "{case} at {resolution} blew up: {:?}", s.failure);
    s
}

#[test]
fn taylor_green_error_falls_as_resolution_doubles() {
    let coarse = run_case("taylor-green", 25, &[]);
    let fine = run_case("taylor-green", 50, &[]);
    let (e1, e2) = (coarse.errors["velocity_l1"], fine.errors["velocity_l1"]);
    let order = (e1 / e2).log2();
    println!(
        "taylor-green velocity_l1: N=25 {e1:.4}, N=50 {e2:.4}, order {order:.2}; decay_error {:.4} -> {:.4}",
        coarse.errors["decay_error"], fine.errors["decay_error"]
    );
    // The bounds at N = 50.
    assert!(e2 < 0.02, "velocity_l1 at N=50: {e2}");
    assert!(fine.errors["decay_error"] < 0.03);
    assert!(order > 0.8, "order {order}");
    // Periodic, no walls, no gravity: no wall pass ran.
    assert!(!fine.timings.contains_key("walls"));
}

#[test]
fn hydrostatic_column_stays_at_rest() {
    let s = run_case("hydrostatic", 16, &[]);
    println!("hydrostatic N=16: {:?}", s.errors);
    // The bounds (set for N = 40) already hold at N = 16.
    assert!(s.errors["pressure_linf"] < 0.02, "{:?}", s.errors);
    assert!(s.errors["max_velocity"] < 0.01, "{:?}", s.errors);
    assert!(s.errors["surface_drift"] < 0.005, "{:?}", s.errors);
    assert!(s.timings.contains_key("walls"));
}

#[test]
fn elliptic_drop_tracks_the_exact_semi_axis() {
    let s = run_case("elliptic-drop", 20, &[]);
    println!("elliptic-drop N=20: {:?}", s.errors);
    // Measured 0.012 at N = 20 and 0.0076 at N = 40 (issue bound 0.01 at N = 40).
    assert!(s.errors["semi_axis_error"] < 0.015, "{:?}", s.errors);
    assert!(s.errors["shape_rms"] < 0.01, "{:?}", s.errors);
}

#[test]
fn dam_break_front_reaches_the_far_wall() {
    let s = run_case("dam-break", 12, &[]);
    println!("dam-break N=12: {:?}", s.errors);
    // No time shift: inviscid SPH leads Martin & Moyce (see README); here only the run and
    // a front error of the right size are checked.
    let e = s.errors["front_rms"];
    assert!(e.is_finite() && e < 0.6, "{e}");
}
