//! isph on every case that it can run (every case for which `variants::cannot_run(case,
//! "isph")` is `None`), at a small resolution and the case's own end time: the run finishes
//! stable with every metric of the case finite, or it is one of the known blow-ups below,
//! which must blow up no earlier than measured and run stable, with finite metrics, up to
//! that time. Each run takes well under a second on 2 cores (dam-break-impact the longest).

mod common;

use bench_suite::cases::{self, CASES};
use bench_suite::metrics::interpolate;
use bench_suite::reference::Table;
use bench_suite::run::{run, RunRequest, RunSummary};
use bench_suite::variants::cannot_run;

/// The resolution each case runs at (a case isph can run that is missing here fails the
/// test: add it).
const RESOLUTIONS: &[(&str, usize)] = &[
    ("taylor-green", 16),
    ("lid-cavity", 12),
    ("hydrostatic", 8),
    ("dam-break", 8),
    ("dam-break-impact", 10),
    ("elliptic-drop", 8),
    ("standing-wave", 12),
    ("poiseuille", 6),
    ("couette", 6),
    ("rotating-square", 10),
    ("hydrostatic-3d", 6),
    ("duct", 8),
    ("taylor-green-3d", 10),
    ("dam-break-3d", 10),
];

/// Cases run to another end than their own: taylor-green-3d measures its dissipation peak
/// only from t = 12 on (CASES.md); dam-break-3d's 6 s take minutes at N = 10, the coarsest
/// lattice whose box holds the kernel's support (the impact on the box at 0.39 s and the
/// column's fall are in its first 0.6 s).
const RUN_ENDS: &[(&str, f64)] = &[("taylor-green-3d", 12.5), ("dam-break-3d", 0.6)];

/// A known isph blow-up at the resolution of [`RESOLUTIONS`]: the case, and the time (s)
/// before which the run must not blow up.
struct KnownBlowUp {
    case: &'static str,
    stable_until: f64,
}

/// The known isph blow-ups at these resolutions: none since the scan of the free surface
/// (dam-break-impact runs to its end at N = 10 to 40 since the wall-gap fix: docs/isph.md).
const KNOWN_BLOW_UPS: &[KnownBlowUp] = &[];

fn run_isph(case: &str, resolution: usize, t_end: Option<f64>) -> RunSummary {
    run_isph_with(case, resolution, t_end, &[], &[], |_| ())
}

/// Runs isph with case parameters `set` and method `options`; `inspect` sees the output
/// folder before it is removed.
fn run_isph_with(
    case: &str,
    resolution: usize,
    t_end: Option<f64>,
    set: &[(&str, &str)],
    options: &[(&str, &str)],
    inspect: impl FnOnce(&std::path::Path),
) -> RunSummary {
    let pairs = |kv: &[(&str, &str)]| -> Vec<(String, String)> {
        kv.iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    };
    let req = RunRequest {
        case: case.into(),
        variant: "isph".into(),
        resolution: Some(resolution),
        set: pairs(set),
        options: pairs(options),
        t_end,
        ..Default::default()
    };
    let tag = format!("isph-{case}-{resolution}-{}", set.len() + options.len());
    common::run_in_temp(&tag, req, inspect)
}

/// The run is stable and every metric the case declares is there and finite.
fn assert_stable_with_finite_metrics(s: &RunSummary) {
    let what = format!("isph on {} at N = {}", s.case, s.resolution);
    assert!(s.stable, "{what} failed: {:?}", s.failure);
    let declared = cases::find(&s.case).unwrap().info().metrics;
    for m in declared {
        let v = s.errors.get(*m);
        assert!(
            v.is_some_and(|v| v.is_finite()),
            "{what}: metric {m} = {v:?} ({:?})",
            s.errors
        );
    }
}

#[test]
fn isph_runs_every_case_it_supports() {
    let mut ran = 0;
    for case in CASES {
        let name = case.info().name;
        if cannot_run(case, "isph").is_some() {
            continue;
        }
        let &(_, n) = RESOLUTIONS
            .iter()
            .find(|(c, _)| *c == name)
            .unwrap_or_else(|| panic!("no test resolution for {name}: add it to RESOLUTIONS"));
        let t_end = RUN_ENDS.iter().find(|(c, _)| *c == name).map(|r| r.1);
        let s = run_isph(name, n, t_end);
        println!(
            "{name} N={n}: {} steps, stable {}, {:?}, {:?}",
            s.steps, s.stable, s.failure, s.errors
        );
        match KNOWN_BLOW_UPS.iter().find(|k| k.case == name) {
            None => assert_stable_with_finite_metrics(&s),
            Some(known) => {
                let failure = s.failure.as_deref().unwrap_or("");
                assert!(
                    !s.stable && failure.starts_with("blow-up"),
                    "{name}: the known blow-up did not happen (fixed? then remove it from \
                     KNOWN_BLOW_UPS): {:?}",
                    s.failure
                );
                let t = s.params["t_reached"].as_f64().unwrap();
                assert!(
                    t >= known.stable_until,
                    "{name} blew up at t = {t}, before {}: {failure}",
                    known.stable_until
                );
                assert_stable_with_finite_metrics(&run_isph(name, n, Some(known.stable_until)));
            }
        }
        ran += 1;
    }
    // Every case but shock-tube (incompressible isph has no acoustic waves to capture).
    assert_eq!(ran, CASES.len() - 1);
}

/// The stress test's disorder at 10 % (`bench-suite stress hydrostatic`): with the threshold
/// on div r alone, the jittered top-right corner particle, whose wall above the water fills
/// part of its support, was not on the surface, held 1110 Pa instead of 276 and was thrown out
/// of the tank at t = 3.6 s (over the open top: it is removed and counted, and the run goes
/// on); the scan of Marrone et al. (2010) finds it (N = 16: largest speed 0.061 sqrt(gH) at
/// t_end, no water lost).
#[test]
fn a_jittered_tank_keeps_its_water() {
    let left = |s: &RunSummary| {
        s.params
            .get("outflow_particles")
            .and_then(|v| v.as_f64())
            .unwrap_or(0.0)
    };
    let jitter = [("perturb", "0.1")];
    let s = run_isph_with("hydrostatic", 16, None, &jitter, &[], |_| ());
    assert_stable_with_finite_metrics(&s);
    assert!(s.errors["max_velocity"] < 0.2, "{:?}", s.errors);
    assert_eq!(left(&s), 0.0, "water left the tank: {:?}", s.params);
    let old = run_isph_with(
        "hydrostatic",
        16,
        None,
        &jitter,
        &[("surface_detection", "divergence")],
        |_| (),
    );
    assert!(
        !old.stable || left(&old) > 0.0,
        "the threshold alone now keeps its water: {:?}",
        old.errors
    );
}

/// The residual height on the left wall, `height.csv` as its `tau` and `H` columns.
fn height_curve(out: &std::path::Path) -> (Vec<f64>, Vec<f64>) {
    let text = std::fs::read_to_string(out.join("height.csv")).expect("height.csv");
    let t = Table::parse(&text).expect("height.csv parses");
    assert_eq!(t.headers, ["tau", "H"]);
    t.rows.iter().map(|r| (r[0], r[1])).unzip()
}

/// The back wall (issue 14): the water column must slide down the left wall as it collapses,
/// not leave it, and isph's residual height H(tau) must stay within 0.05 of wcsph's over
/// tau <= 3 at N = 40. With the threshold on div r alone, H fell by 0.35 from one sample to
/// the next at tau = 1.72 and reached 0.11; with the scan it declines smoothly (at most 0.004
/// a sample) to 0.39 at the case's end (wcsph: 0.43). Both run past the case's end to
/// t = 0.37 s (tau = 3.03), where isph stays within 0.034 of wcsph (the walls' headroom keeps
/// the run-up inside). Lower resolutions do not show the drop, hence N = 40 (about 30 s).
#[test]
fn the_dam_break_column_keeps_touching_the_back_wall() {
    const T_END: f64 = 0.37;
    let (mut tau, mut h) = (Vec::new(), Vec::new());
    let s = run_isph_with("dam-break", 40, Some(T_END), &[], &[], |out| {
        (tau, h) = height_curve(out);
    });
    assert_stable_with_finite_metrics(&s);
    let &tau_end = tau.last().expect("a height curve");
    assert!(tau_end > 3.0, "the curve ends at tau = {tau_end}");
    for k in 1..tau.len() {
        assert!(
            h[k - 1] - h[k] < 0.02,
            "H falls from {} to {} between tau = {} and {}",
            h[k - 1],
            h[k],
            tau[k - 1],
            tau[k]
        );
    }
    // Up to the case's own end (tau = T / sqrt 2).
    let case_end = cases::dam_break::T_END / 2f64.sqrt();
    let lowest = tau
        .iter()
        .zip(&h)
        .filter(|c| *c.0 <= case_end)
        .map(|c| *c.1)
        .fold(f64::INFINITY, f64::min);
    assert!(lowest > 0.3, "H falls to {lowest} by tau = {case_end}");
    let out = std::env::temp_dir().join(format!("bench-suite-backwall-{}", std::process::id()));
    let req = RunRequest {
        case: "dam-break".into(),
        variant: "wcsph".into(),
        resolution: Some(40),
        t_end: Some(T_END),
        out: Some(out.clone()),
        ..Default::default()
    };
    let w = run(&req).expect("wcsph runs the dam break").summary;
    let (tau_w, h_w) = height_curve(&out);
    let _ = std::fs::remove_dir_all(&out);
    assert!(w.stable, "wcsph: {:?}", w.failure);
    let gaps: Vec<(f64, f64)> = tau
        .iter()
        .zip(&h)
        .filter(|c| *c.0 <= 3.0)
        .filter_map(|(&t, &hi)| interpolate(&tau_w, &h_w, t).map(|hw| ((hi - hw).abs(), t)))
        .collect();
    // Both curves cover tau <= 3 (about 400 samples of isph's).
    assert!(gaps.len() > 300, "{} samples compared", gaps.len());
    let (worst, at) = gaps
        .into_iter()
        .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a });
    println!("isph's H within {worst} of wcsph's (at tau = {at})");
    assert!(
        worst < 0.05,
        "isph's H is {worst} off wcsph's at tau = {at}"
    );
}

/// Issue 14: isph's dam-break pressure was noise (particle pressures spanning +-1.5e5 Pa
/// against a hydrostatic scale of 2.9e3). `pressure_noise`, the mean over the run of the
/// pressure's RMS about its local linear fit, must stay within 3 times wcsph's. Measured at
/// N = 16: isph 0.0156, wcsph 0.0281; at N = 40: 0.0115 and 0.0110 (docs/wcsph.md, notes).
#[test]
fn the_dam_break_pressure_is_no_noisier_than_three_times_wcsph() {
    let noise = |variant: &str| {
        let req = RunRequest {
            case: "dam-break".into(),
            variant: variant.into(),
            resolution: Some(16),
            ..Default::default()
        };
        let s = common::run_in_temp(&format!("noise-{variant}"), req, |_| ());
        assert!(s.stable, "{variant}: {:?}", s.failure);
        s.errors["pressure_noise"]
    };
    let (isph, wcsph) = (noise("isph"), noise("wcsph"));
    assert!(isph.is_finite() && wcsph > 0.0);
    assert!(isph < 3.0 * wcsph, "isph {isph} against wcsph {wcsph}");
}

/// Issue 14, the cause of isph's lid-cavity error: the shifting never moved a particle towards
/// a wall, so a gap that opened between the fluid and a wall stayed, and the particle volumes
/// drifted in the recirculation. Now a particle may move towards a wall while it stays a
/// spacing from the wall particles. re = 100, N = 30: u / v centreline RMS 0.044 / 0.035
/// before, 0.022 / 0.0091 after (N = 50: 0.029 / 0.041 before, 0.0055 / 0.0073 after).
#[test]
fn the_lid_cavity_centrelines_follow_ghia() {
    let s = run_isph("lid-cavity", 30, None);
    assert_stable_with_finite_metrics(&s);
    let (u, v) = (s.errors["u_centreline_rms"], s.errors["v_centreline_rms"]);
    assert!(u < 0.03 && v < 0.02, "u {u}, v {v}");
}

/// Issue 14: dam-break-impact blew up at every resolution from 16 to 40 (N = 16 at t = 1.25 s,
/// a particle thrown out of the tank), from particles beside the floor taken for a free surface
/// (their normal pointed into the floor, where the scan found no fluid) and gaps at the walls
/// that the shifting could not close. N = 16 now runs to its end (about 3 s; also N = 20, 30
/// and 40).
#[test]
fn the_dam_break_impact_runs_to_its_end() {
    let s = run_isph("dam-break-impact", 16, None);
    assert_stable_with_finite_metrics(&s);
}

/// isph's taylor-green error falls from N = 50 to N = 100 at the case's own end time (issue
/// 34). The pair is where the plain viscous sum turned the error back (velocity_l1 0.0020 ->
/// 0.0026): its first-order error on the sheared, shifted particle set grows as 1 / h, and
/// N = 100 is also the first of these resolutions whose step is set by the viscous limit (712
/// steps, 267 at N = 50). To t = 1 the old code still fell (0.0031 -> 0.0014), so the test
/// runs the whole decay. About a minute in release on two cores, nearly all of it N = 100.
#[test]
fn isph_taylor_green_error_falls_from_n_50_to_100() {
    let l1 = |n: usize| {
        let s = run_isph("taylor-green", n, None);
        assert_stable_with_finite_metrics(&s);
        s.errors["velocity_l1"]
    };
    let (coarse, fine) = (l1(50), l1(100));
    println!("taylor-green isph velocity_l1: N = 50 {coarse:.5}, N = 100 {fine:.5}");
    assert!(
        fine < coarse,
        "velocity_l1 does not fall from N = 50 ({coarse}) to N = 100 ({fine})"
    );
}
