//! The 3D cases at tiny resolutions, for every method that runs them: physics checks that CI
//! can afford (seconds each). The figures at the resolutions are measured by
//! `bench-suite run` and recorded in the docs.

use bench_suite::cases::{find, hydrostatic::exact_pressure};
use bench_suite::reference::Table;
use bench_suite::run::{run, RunRequest, RunSummary};
use bench_suite::variants::cannot_run;

/// Runs `case` with `variant` at `resolution` to its end; the summary and the curve `file`.
fn run_3d(case: &str, variant: &str, resolution: usize, file: &str) -> (RunSummary, Table) {
    run_3d_with(case, variant, resolution, None, &[], file)
}

/// [`run_3d`] to `t_end` (the case's end if `None`) with method `options`.
fn run_3d_with(
    case: &str,
    variant: &str,
    resolution: usize,
    t_end: Option<f64>,
    options: &[(&str, &str)],
    file: &str,
) -> (RunSummary, Table) {
    let out = std::env::temp_dir().join(format!(
        "bench-suite-3d-{}-{case}-{variant}-{resolution}-{}",
        std::process::id(),
        options.len()
    ));
    let req = RunRequest {
        case: case.into(),
        variant: variant.into(),
        resolution: Some(resolution),
        t_end,
        options: options
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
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

/// Flow driven by a body force in the square duct, from rest to steady (1 s), for every
/// method, at 8 particles across (2 to 10 s each): the speed everywhere within 10 % of the
/// exact steady axis speed at the end, and the transient within 15 % on average (measured:
/// velocity_linf 0.053 with wcsph, isph and sph-ale, 0.038 with fvpm; transient_l2 0.077,
/// 0.091, 0.078, 0.047). A viscous term off by a factor, or walls that do not hold the fluid,
/// miss these by far.
#[test]
fn the_duct_flow_follows_the_exact_series_for_every_method() {
    let case = find("duct").unwrap();
    assert_eq!(case.dim(), 3);
    for variant in ["wcsph", "isph", "sph-ale", "fvpm"] {
        assert!(cannot_run(&case, variant).is_none(), "{variant}");
        let (s, profiles) = run_3d("duct", variant, 8, "profiles.csv");
        assert!(s.stable, "{variant}: {:?}", s.failure);
        let linf = s.errors["velocity_linf"];
        let transient = s.errors["transient_l2"];
        assert!(linf < 0.1, "{variant}: velocity_linf {linf}");
        assert!(transient < 0.15, "{variant}: transient_l2 {transient}");
        // Profiles on the two centre lines at the four transient times and the end.
        assert_eq!(profiles.rows.len(), 5 * 2 * 8);
        assert_eq!(profiles.rows[0].len(), 5);
    }
}

/// The 3D Taylor-Green vortex to t = 2 (the laminar start, K falling by 1 % in the DNS):
/// for every method the energy error against the DNS falls from N = 10 to N = 14 (0.6 to
/// 7.5 s a run). wcsph runs with `shifting=on`: with its default it loses the same energy at
/// both resolutions (energy_rms 0.084 and 0.089; K = 0.108 at t = 1.7 at both, the DNS 0.124),
/// a particle disorder that resolution does not cure; with shifting 0.049 and 0.033 (isph
/// 0.125 and 0.077, sph-ale 0.172 and 0.084, fvpm 0.053 and 0.026).
#[test]
fn the_3d_vortex_comes_nearer_the_dns_as_the_resolution_grows() {
    for (variant, options) in [
        ("wcsph", &[("shifting", "on")][..]),
        ("isph", &[]),
        ("sph-ale", &[]),
        ("fvpm", &[]),
    ] {
        let error = |n: usize| {
            let (s, energy) = run_3d_with(
                "taylor-green-3d",
                variant,
                n,
                Some(2.0),
                options,
                "energy.csv",
            );
            assert!(s.stable, "{variant} N = {n}: {:?}", s.failure);
            // The kinetic energy decays from K(0) = 1/8 and is sampled to the end.
            let k = energy.column(1);
            assert!((k[0] - 0.125).abs() < 1e-12, "{variant}: K(0) = {}", k[0]);
            assert!(k.last().unwrap() < &0.125);
            assert!((energy.rows.last().unwrap()[0] - 2.0).abs() < 1e-9);
            s.errors["energy_rms"]
        };
        let (coarse, fine) = (error(10), error(14));
        assert!(
            fine < coarse,
            "{variant}: energy_rms {coarse} at N = 10, {fine} at 14"
        );
    }
}
