//! Each method's taylor-green error falls as the resolution doubles (issue 34), for the pair
//! of resolutions the test suite can afford. wcsph's test is in `wcsph_accuracy.rs` (N = 25
//! to 50, where its error stalled past N = 100 is out of reach: 95 s at N = 200) and isph's
//! in `isph_cases.rs` (N = 50 to 100, the pair where its error turned back). The two here:
//!
//! - sph-ale, N = 25 to 50 (3 s and 14 s; velocity_l1 0.0222 and 0.0104 measured). Its
//!   error turns back only from N = 100 to 200 (0.0020 to 0.0039, a run of about 7 minutes
//!   at N = 200, out of the suite's reach), so this pair guards the range below, where a
//!   defect that grows with the step count or with 1 / h first shows.
//! - fvpm, N = 50 to 100 (4 s and 31 s; 0.0081 and 0.0037 measured), the largest pair a
//!   fixed-particle fvpm run affords; it keeps converging to N = 200 (0.0015).

mod common;

use bench_suite::run::RunRequest;

/// taylor-green's velocity_l1 with `variant` at `resolution`, the run stable.
fn velocity_l1(variant: &str, resolution: usize) -> f64 {
    let req = RunRequest {
        case: "taylor-green".into(),
        variant: variant.into(),
        resolution: Some(resolution),
        ..Default::default()
    };
    let tag = format!("convergence-{variant}-{resolution}");
    let s = common::run_in_temp(&tag, req, |_| ());
    assert!(s.stable, "{variant} at N = {resolution}: {:?}", s.failure);
    s.errors["velocity_l1"]
}

fn assert_falls(variant: &str, coarse: usize) {
    let (e1, e2) = (
        velocity_l1(variant, coarse),
        velocity_l1(variant, 2 * coarse),
    );
    println!(
        "taylor-green {variant}: velocity_l1 N = {coarse} {e1:.5}, N = {} {e2:.5}, order {:.2}",
        2 * coarse,
        (e1 / e2).log2()
    );
    assert!(
        e2 < e1,
        "{variant}: velocity_l1 does not fall from N = {coarse} ({e1}) to N = {} ({e2})",
        2 * coarse
    );
}

#[test]
fn sph_ale_taylor_green_error_falls_from_n_25_to_50() {
    assert_falls("sph-ale", 25);
}

#[test]
fn fvpm_taylor_green_error_falls_from_n_50_to_100() {
    assert_falls("fvpm", 50);
}
