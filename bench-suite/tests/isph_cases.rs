//! isph on every case that it can run (every case for which `variants::cannot_run(case,
//! "isph")` is `None`), at a small resolution and the case's own end time: the run finishes
//! stable with every metric of the case finite, or it is one of the known blow-ups below,
//! which must blow up no earlier than measured and run stable, with finite metrics, up to
//! that time. Each run takes well under a second on 2 cores (dam-break-impact the longest).

use bench_suite::cases::{self, CASES};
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
];

/// A known isph blow-up at the resolution of [`RESOLUTIONS`]: the case, and the time (s)
/// before which the run must not blow up.
struct KnownBlowUp {
    case: &'static str,
    stable_until: f64,
}

/// The known isph blow-ups at these resolutions.
const KNOWN_BLOW_UPS: &[KnownBlowUp] = &[
    // Spray particles driven to 20-30 m/s after the impact, then a particle leaves the
    // domain (README: t = 0.55 s at N = 40). Measured at N = 10: t = 1.36 s (N = 16: 1.16 s).
    KnownBlowUp {
        case: "dam-break-impact",
        stable_until: 1.0,
    },
];

fn run_isph(case: &str, resolution: usize, t_end: Option<f64>) -> RunSummary {
    let out = std::env::temp_dir().join(format!(
        "bench-suite-isph-{}-{case}-{resolution}",
        std::process::id()
    ));
    let req = RunRequest {
        case: case.into(),
        variant: "isph".into(),
        resolution: Some(resolution),
        t_end,
        out: Some(out.clone()),
        ..Default::default()
    };
    let s = run(&req)
        .unwrap_or_else(|e| panic!("isph on {case} does not start: {e:#}"))
        .summary;
    let _ = std::fs::remove_dir_all(&out);
    s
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
        let s = run_isph(name, n, None);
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
