//! `bench-suite study smoke` end to end: the output folder holds results.csv (every planned
//! run present), REPORT.md, index.html and the PNGs it links; a second call resumes.

use bench_suite::cases;
use bench_suite::study::{read_results, CaseSpec, Study};
use bench_suite::variants::cannot_run;
use std::collections::BTreeSet;
use std::path::Path;
use std::process::Command;

fn run_smoke(out: &Path) {
    let status = Command::new(env!("CARGO_BIN_EXE_bench-suite"))
        .args(["study", "smoke", "--quiet", "--out"])
        .arg(out)
        .status()
        .expect("bench-suite runs");
    assert!(status.success(), "study smoke failed: {status}");
}

#[test]
fn smoke_study_writes_results_report_and_plots_and_resumes() {
    let out = std::env::temp_dir().join(format!("bench-suite-smoke-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    run_smoke(&out);
    for f in ["results.csv", "REPORT.md", "index.html"] {
        assert!(out.join(f).exists(), "{f}");
    }
    // The options a case sets for a variant are in the report, beside the case.
    let report = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    for shown in [
        "wcsph: viscous_form=monaghan-cleary",
        "wcsph: max_density_deviation=0.5",
    ] {
        assert!(report.contains(shown), "REPORT.md lacks '{shown}'");
    }
    let study = Study::load("smoke").unwrap();
    let plan = study.plan(&out);
    let rows = read_results(&out.join("results.csv")).unwrap();
    let seen: BTreeSet<(String, String, usize)> = rows
        .iter()
        .map(|r| (r.case.clone(), r.variant.clone(), r.resolution))
        .collect();
    for p in &plan {
        let key = (
            p.case.clone(),
            p.variant.clone(),
            p.request.resolution.unwrap(),
        );
        assert!(seen.contains(&key), "missing run {key:?}");
    }
    // Every run of the smoke study is stable except where the case says that the variant
    // cannot run it (shock-tube with isph, rotating-square with fvpm): those are failure rows that give the case's
    // reason. No known blow-up falls inside the smoke study's end times (dam-break-impact
    // with isph blows up after the impact, t = 0.55 s at N = 40; the smoke study stops at
    // 0.05 s), so any other failure fails the test.
    let mut cannot = 0;
    for r in &rows {
        let case = cases::find(&r.case).expect("a smoke case is registered");
        match cannot_run(&case, &r.variant) {
            Some(reason) => {
                assert!(
                    !r.stable && r.metric == "failure" && r.value == reason,
                    "{r:?}: expected the failure '{reason}'"
                );
                cannot += 1;
            }
            None => assert!(r.stable && r.metric != "failure", "{r:?}"),
        }
    }
    // shock-tube x isph and rotating-square x fvpm, two resolutions each.
    assert_eq!(cannot, 4, "runs that the variant cannot run");
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    let md = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    let mut pngs = 0;
    for part in html.split("src=\"").skip(1) {
        let link = part.split('"').next().unwrap();
        assert!(link.ends_with(".png") && out.join(link).exists(), "{link}");
        assert!(md.contains(link), "REPORT.md lacks {link}");
        pngs += 1;
    }
    for c in &study.cases {
        for chart in [
            "work_precision.png",
            "convergence.png",
            "snapshot_wcsph.png",
        ] {
            let p = out.join("plots").join(c.label()).join(chart);
            assert!(p.exists(), "{}", p.display());
        }
        assert!(md.contains(&format!("## {}", c.label())));
    }
    assert!(pngs >= 4 * study.cases.len(), "{pngs} images");
    // The convergence table: a row per case, each stable pair of resolutions with its order.
    let conv = md
        .split("## Convergence")
        .nth(1)
        .expect("REPORT.md has a convergence section");
    let conv = conv.split("\n## ").next().unwrap();
    let tg = conv
        .lines()
        .find(|l| l.starts_with("| taylor-green (velocity_l1) |"))
        .expect("a row for taylor-green");
    assert_eq!(tg.matches("12→16").count(), 4, "{tg}");
    // (Each case with two resolutions and a metric at the smoke study's end times.)
    let with_metric = |c: &&CaseSpec| {
        let section = md.split(&format!("\n## {}\n", c.label())).nth(1).unwrap();
        !section.starts_with("\nNo stable run with a metric")
    };
    for c in study
        .cases
        .iter()
        .filter(|c| c.resolutions.len() > 1)
        .filter(with_metric)
    {
        assert!(
            conv.contains(&format!("| {} (", c.label())),
            "{}",
            c.label()
        );
    }
    // Resumable: a second call reads the summaries back instead of running again.
    let summary = plan[1].request.out.as_ref().unwrap().join("summary.json");
    let before = std::fs::metadata(&summary).unwrap().modified().unwrap();
    run_smoke(&out);
    assert_eq!(
        std::fs::metadata(&summary).unwrap().modified().unwrap(),
        before
    );
    assert_eq!(read_results(&out.join("results.csv")).unwrap(), rows);
    std::fs::remove_dir_all(&out).unwrap();
}
