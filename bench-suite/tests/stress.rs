//! The stress command end to end on a small case: its rows, its report, and that the rows do
//! not depend on how many runs go at once, and come back unchanged when a sweep resumes.

use std::path::{Path, PathBuf};
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sphbench-stress-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn stress(out: &Path, jobs: usize) -> String {
    let status = Command::new(env!("CARGO_BIN_EXE_bench-suite"))
        .args([
            "stress",
            "taylor-green",
            "--variant",
            "wcsph",
            "--resolution",
            "12",
            "--quiet",
            "--jobs",
        ])
        .arg(jobs.to_string())
        .arg("--out")
        .arg(out)
        .status()
        .unwrap();
    assert!(status.success());
    std::fs::read_to_string(out.join("stability.csv")).unwrap()
}

/// The CSV without its `wall_s` column (the only one that differs between two runs).
fn without_wall_time(csv: &str) -> Vec<String> {
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let k = header.iter().position(|h| *h == "wall_s").unwrap();
    let mut reader = csv::Reader::from_reader(csv.as_bytes());
    reader
        .records()
        .map(|r| {
            let r = r.unwrap();
            r.iter()
                .enumerate()
                .filter(|(i, _)| *i != k)
                .map(|(_, f)| f.to_string())
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect()
}

#[test]
fn stress_rows_are_the_same_serial_parallel_and_resumed() {
    let (a, b) = (scratch("two-jobs"), scratch("one-job"));
    let parallel = stress(&a, 2);
    let rows: Vec<&str> = parallel.lines().collect();
    // Taylor-green takes the CFL sweep, the long run, four jitter levels and two Reynolds
    // numbers: eight rows after the header, each stable at this size.
    assert_eq!(rows.len(), 9, "{parallel}");
    for test in ["cfl_sweep", "long_run", "disorder", "high_re"] {
        assert!(
            rows.iter().any(|r| r.contains(&format!(",{test},"))),
            "{test}: {parallel}"
        );
    }
    let sweep = rows.iter().find(|r| r.contains(",cfl_sweep,")).unwrap();
    assert!(sweep.contains(",true,"), "{sweep}");
    let report = std::fs::read_to_string(a.join("REPORT.md")).unwrap();
    assert!(report.contains("## cfl_sweep") && report.contains("- wcsph: taylor-green "));
    assert!(a.join("index.html").exists());
    assert!(a.join("plots").join("disorder_taylor-green.png").exists());

    let serial = stress(&b, 1);
    assert_eq!(without_wall_time(&parallel), without_wall_time(&serial));
    // Run again into the same folder: every run is read back, the rows (wall times too,
    // they come from the summaries) are the same.
    let resumed = stress(&a, 2);
    assert_eq!(parallel, resumed);
    for d in [a, b] {
        std::fs::remove_dir_all(d).unwrap();
    }
}
