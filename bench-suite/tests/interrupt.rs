//! Ctrl-C: a running `bench-suite run` writes its checkpoint and exits with 130, and
//! `run --resume` ends where an uninterrupted run ends.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sphbench-int-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn run(out: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_bench-suite"));
    c.args([
        "run",
        "dam-break",
        "--variant",
        "wcsph",
        "--resolution",
        "30",
        "--t-end",
        "0.25",
        "--quiet",
        "--checkpoint-every",
        "0.01",
        "--out",
    ])
    .arg(out);
    c
}

#[test]
fn ctrl_c_writes_a_checkpoint_and_the_run_resumes_to_the_same_end() {
    let (a, b) = (scratch("a"), scratch("b"));
    assert!(run(&a).status().unwrap().success());
    let mut child = run(&b).spawn().unwrap();
    // Signal once the run is under way (its first checkpoint is written at t = 0.01 of 0.25).
    let clock = Instant::now();
    while !b.join("checkpoint.ckpt").exists() {
        assert!(
            clock.elapsed() < Duration::from_secs(120),
            "no checkpoint appeared"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let status = child.wait().unwrap();
    assert_eq!(
        status.code(),
        Some(130),
        "an interrupted run exits with 130"
    );
    assert!(
        !b.join("summary.json").exists(),
        "the interrupted run is not finished"
    );
    let resumed = Command::new(env!("CARGO_BIN_EXE_bench-suite"))
        .args(["run", "--quiet", "--resume"])
        .arg(&b)
        .status()
        .unwrap();
    assert!(resumed.success());
    for f in ["final.csv", "front.csv", "height.csv"] {
        let read = |d: &Path| std::fs::read_to_string(d.join(f)).unwrap();
        assert!(read(&a) == read(&b), "{f} differs after the resume");
    }
    for d in [a, b] {
        std::fs::remove_dir_all(d).unwrap();
    }
}
