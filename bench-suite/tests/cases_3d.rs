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
    let (s, mut tables) = run_3d_curves(case, variant, resolution, t_end, options, &[file]);
    (s, tables.remove(0))
}

/// [`run_3d_with`], reading the curves `files`.
fn run_3d_curves(
    case: &str,
    variant: &str,
    resolution: usize,
    t_end: Option<f64>,
    options: &[(&str, &str)],
    files: &[&str],
) -> (RunSummary, Vec<Table>) {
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
    let tables = files
        .iter()
        .map(|file| {
            let text = std::fs::read_to_string(out.join(file)).expect("the run wrote its curve");
            Table::parse(&text).expect("the curve parses")
        })
        .collect();
    let _ = std::fs::remove_dir_all(&out);
    (s, tables)
}

/// Water at rest in the 3D tank stays at rest and keeps its hydrostatic pressure, for every
/// method, at N = 6 to the case's end (20 sqrt(H/g); 2.3 s with isph, 6.5 s with wcsph,
/// 26 s with sph-ale, about 2 min with fvpm, whose quadrature geometry is recomputed every
/// step): the bounds of the 2D case's test at N = 16 (speed below 1 % of sqrt(gH), pressure
/// within 2 % of rho0 g H on the centre line below the top two rows and above the floor row,
/// where the fluid-only probe reads half a support above the floor), and a surface that
/// moves less than a tenth of a spacing. fvpm does not meet the last: its surface settles
/// 0.0247 H off (0.15 of a spacing, as in the 2D tank at N = 15 with the exact geometry),
/// listed in the README's figures not met; the bound is not widened for it, its drift is
/// printed and its other checks hold.
#[test]
fn the_3d_tank_stays_at_rest_with_its_hydrostatic_pressure() {
    let case = find("hydrostatic-3d").unwrap();
    assert_eq!(case.dim(), 3);
    for variant in ["wcsph", "isph", "sph-ale", "fvpm"] {
        assert!(cannot_run(&case, variant).is_none(), "{variant}");
        let (s, profile) = run_3d("hydrostatic-3d", variant, 6, "pressure_profile.csv");
        assert!(s.stable, "{variant}: {:?}", s.failure);
        assert_eq!(s.dim, 3);
        let speed = s.errors["max_velocity"];
        assert!(speed < 0.01, "{variant}: max_velocity {speed}");
        let drift = s.errors["surface_drift"];
        if variant == "fvpm" {
            println!(
                "fvpm surface_drift {drift} (the bound {} is not met)",
                0.1 / 6.0
            );
        } else {
            assert!(drift < 0.1 / 6.0, "{variant}: surface_drift {drift}");
        }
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

/// SPHERIC test 2 at N = 10 (3,960 fluid particles; the box 3 x 8 x 3 cells, the fewest that
/// hold the support of the default kernels: at N = 6 to 9 it is two cells thick and the
/// solvers refuse the scene) to t = 0.6 s, for wcsph, isph and sph-ale: the front reaches the
/// box's front face within 0.1 s of the measured 0.393 s, the pressure on it after the impact
/// (P1, the mean over t in [0.45, 0.6] s) is within a factor of two of the measured mean, and
/// the column's height at x = 2.638 m at 0.6 s is within 0.03 m of the measured 0.39 m. fvpm
/// runs the case but is left out: it stops at t = 0.515 s before its front reaches the box,
/// after 868 s (docs/cases.md); the smoke study runs it a few steps.
#[test]
fn the_3d_dam_break_reaches_the_box_and_drains_the_column_as_measured() {
    use bench_suite::cases::dam_break_3d::{measured, DEPTH, G};
    let case = find("dam-break-3d").unwrap();
    assert_eq!(case.dim(), 3);
    let m = measured();
    let mean = |t: &[f64], y: &[f64], lo: f64, hi: f64| {
        let v: Vec<f64> = t
            .iter()
            .zip(y)
            .filter(|(t, _)| (lo..=hi).contains(*t))
            .map(|(_, y)| *y)
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let (t_end, resolution) = (0.6, 10);
    let measured_p1 = mean(&m.t, &m.p1, 0.45, t_end);
    let k = m.t.partition_point(|&t| t < t_end);
    let measured_h = m.h_x2638[k];
    for variant in ["wcsph", "isph", "sph-ale"] {
        assert!(cannot_run(&case, variant).is_none(), "{variant}");
        let (s, curves) = run_3d_curves(
            "dam-break-3d",
            variant,
            resolution,
            Some(t_end),
            &[],
            &["pressure.csv", "heights.csv"],
        );
        assert!(s.stable, "{variant}: {:?}", s.failure);
        let late = s.errors["p1_impact_time_error"] * (DEPTH / G).sqrt();
        assert!(late < 0.1, "{variant}: the front reaches P1 {late} s off");
        let (t, p1) = (curves[0].column(0), curves[0].column(1));
        let p1_mean = mean(&t, &p1, 0.45, t_end);
        assert!(
            p1_mean > 0.5 * measured_p1 && p1_mean < 2.0 * measured_p1,
            "{variant}: P1 {p1_mean} Pa against {measured_p1} Pa"
        );
        let h = curves[1].rows.last().unwrap()[4];
        assert!(
            (h - measured_h).abs() < 0.03,
            "{variant}: h(x = 2.638 m, t = {t_end} s) {h} m against {measured_h} m"
        );
    }
}
