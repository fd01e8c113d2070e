//! The 3D cases at tiny resolutions, for every method that runs them: physics checks that CI
//! can afford (seconds each). The figures at the resolutions are measured by
//! `bench-suite run` and recorded in the docs.

use bench_suite::cases::{find, hydrostatic::exact_pressure};
use bench_suite::reference::Table;
use bench_suite::run::{run, RunRequest, RunSummary};
use bench_suite::variants::cannot_run;

/// Runs `case` with `variant` at `resolution` to its end; the summary and the curve `file`.
fn run_3d(case: &str, variant: &str, resolution: usize, file: &str) -> (RunSummary, Table) {
    let out = std::env::temp_dir().join(format!(
        "bench-suite-3d-{}-{case}-{variant}-{resolution}",
        std::process::id()
    ));
    let req = RunRequest {
        case: case.into(),
        variant: variant.into(),
        resolution: Some(resolution),
        out: Some(out.clone()),
        ..Default::default()
    };
    let s = run(&req).expect("run starts").summary;
    let text = std::fs::read_to_string(out.join(file)).expect("the run wrote its curve");
    let _ = std::fs::remove_dir_all(&out);
    (s, Table::parse(&text).expect("the curve parses"))
}

/// Water at rest in the 3D tank stays at rest and keeps its hydrostatic pressure, for every
/// method that runs the case (fvpm says why it cannot), at N = 6 to the case's end (20
/// sqrt(H/g); 2.3 s with isph, 6.5 s with wcsph, 26 s with sph-ale): the bounds of the 2D
/// case's test at N = 16 (speed below 1 % of sqrt(gH), pressure within 2 % of rho0 g H on
/// the centre line below the top two rows and above the floor row, where the fluid-only
/// probe reads half a support above the floor), and a surface that moves less than a tenth
/// of a spacing.
#[test]
fn the_3d_tank_stays_at_rest_with_its_hydrostatic_pressure() {
    let case = find("hydrostatic-3d").unwrap();
    assert_eq!(case.dim(), 3);
    for variant in ["wcsph", "isph", "sph-ale", "fvpm"] {
        if let Some(why) = cannot_run(&case, variant) {
            assert_eq!(variant, "fvpm", "{why}");
            assert!(why.contains("free-surface"), "{why}");
            continue;
        }
        let (s, profile) = run_3d("hydrostatic-3d", variant, 6, "pressure_profile.csv");
        assert!(s.stable, "{variant}: {:?}", s.failure);
        assert_eq!(s.dim, 3);
        let speed = s.errors["max_velocity"];
        assert!(speed < 0.01, "{variant}: max_velocity {speed}");
        let drift = s.errors["surface_drift"];
        assert!(drift < 0.1 / 6.0, "{variant}: surface_drift {drift}");
        let scale = exact_pressure(0.9, 0.0);
        let rows = &profile.rows;
        assert_eq!(rows.len(), 6);
        for r in &rows[1..rows.len() - 2] {
            let err = (r[1] - exact_pressure(0.9, r[0])).abs() / scale;
            assert!(err < 0.02, "{variant}: z {} p {} err {err}", r[0], r[1]);
        }
    }
}
