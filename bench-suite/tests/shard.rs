//! A study over several processes: `study smoke --shard K/3` into three folders (three
//! processes, one after the other), merged by `report`, gives the results.csv of `study smoke`
//! in one process row for row but the wall times; the merge of an incomplete set of shard
//! folders, or of shards of different studies, fails and says why; `--shard` checks K/N.

use bench_suite::shard::{study_text, STUDY_FILE};
use bench_suite::study::{read_results, ResultRow, Study};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs bench-suite with these arguments.
fn bench_suite(args: &[&str], paths: &[&Path]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bench-suite"))
        .args(args)
        .args(paths)
        .output()
        .expect("bench-suite runs")
}

/// Runs bench-suite and asserts that it succeeds.
fn ok(args: &[&str], paths: &[&Path]) {
    let o = bench_suite(args, paths);
    assert!(
        o.status.success(),
        "bench-suite {args:?} {paths:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Runs bench-suite, asserts that it fails, and returns its stderr.
fn fails(args: &[&str], paths: &[&Path]) -> String {
    let o = bench_suite(args, paths);
    assert!(
        !o.status.success(),
        "bench-suite {args:?} {paths:?} succeeded"
    );
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A fresh folder under the temp folder, unique to this test and process.
fn fresh(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bench-suite-shard-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The rows of a results.csv with the wall-time columns cleared.
fn rows_but_wall_times(results: &Path) -> Vec<ResultRow> {
    let mut rows = read_results(results).unwrap();
    for r in &mut rows {
        r.wall_s = 0.0;
        r.updates_per_s = 0.0;
    }
    rows
}

/// The files under `dir/plots`, relative to it.
fn plots(dir: &Path) -> BTreeSet<PathBuf> {
    let mut files = BTreeSet::new();
    let mut todo = vec![dir.join("plots")];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                todo.push(p);
            } else {
                files.insert(p.strip_prefix(dir).unwrap().to_path_buf());
            }
        }
    }
    files
}

#[test]
fn three_shards_merged_give_the_study_of_one_process() {
    let root = fresh("three");
    let whole = root.join("whole");
    ok(&["study", "smoke", "--quiet", "--out"], &[&whole]);

    let shards: Vec<PathBuf> = (0..3).map(|k| root.join(format!("shard-{k}"))).collect();
    for (k, dir) in shards.iter().enumerate() {
        let shard = format!("{k}/3");
        ok(
            &["study", "smoke", "--quiet", "--shard", &shard, "--out"],
            &[dir],
        );
        assert!(dir.join(STUDY_FILE).exists(), "{}", dir.display());
        for f in ["results.csv", "REPORT.md", "index.html"] {
            assert!(!dir.join(f).exists(), "a shard wrote {f}");
        }
    }
    // Each shard ran a third of the plan (every run folder with a summary.json is one run; a
    // run that the variant cannot run has none).
    let plan = Study::load("smoke").unwrap().plan(&whole);
    let counts: Vec<usize> = shards
        .iter()
        .map(|d| std::fs::read_dir(d.join("runs")).unwrap().count())
        .collect();
    assert!(
        counts.iter().all(|&c| c > 0 && c <= plan.len().div_ceil(3)),
        "{counts:?} of {}",
        plan.len()
    );

    let merged = root.join("merged");
    let dirs: Vec<&Path> = shards.iter().map(PathBuf::as_path).collect();
    let mut args: Vec<&Path> = dirs.clone();
    args.extend([Path::new("--out"), merged.as_path()]);
    ok(&["report"], &args);
    let expected = rows_but_wall_times(&whole.join("results.csv"));
    assert_eq!(rows_but_wall_times(&merged.join("results.csv")), expected);
    for f in ["REPORT.md", "index.html"] {
        assert!(merged.join(f).exists(), "{f}");
    }
    assert_eq!(plots(&merged), plots(&whole));

    // `study NAME --merge` with no --out writes into the first folder.
    let mut args: Vec<&Path> = dirs.clone();
    args.push(Path::new("--quiet"));
    ok(&["study", "smoke", "--merge"], &args);
    assert_eq!(
        rows_but_wall_times(&shards[0].join("results.csv")),
        expected
    );

    // A run that no folder holds: the merge fails, names it and says how to rerun it.
    let gone = plan
        .iter()
        .map(|p| p.request.out.as_ref().unwrap().file_name().unwrap())
        .find(|f| shards[1].join("runs").join(f).join("summary.json").exists())
        .unwrap();
    let aside = root.join("aside");
    std::fs::rename(shards[1].join("runs").join(gone), &aside).unwrap();
    let e = fails(&["report"], &dirs);
    assert!(
        e.contains(&format!("1 of {} runs of study 'smoke'", plan.len())),
        "{e}"
    );
    assert!(
        e.contains(&*gone.to_string_lossy()) && e.contains("--shard K/N"),
        "{e}"
    );
    // Rerunning the shard runs only that run again, and the merge goes through.
    ok(
        &["study", "smoke", "--quiet", "--shard", "1/3", "--out"],
        &[&shards[1]],
    );
    ok(
        &["report", "--out"],
        &[&merged, shards[0].as_path(), &shards[1], &shards[2]],
    );
    assert_eq!(rows_but_wall_times(&merged.join("results.csv")), expected);

    // Shards of different studies are not merged, nor is a folder without study.toml.
    let other = root.join("other");
    std::fs::create_dir_all(&other).unwrap();
    let default = study_text(&Study::load("default").unwrap()).unwrap();
    std::fs::write(other.join(STUDY_FILE), default).unwrap();
    let e = fails(&["report"], &[&shards[0], &other]);
    assert!(
        e.contains("different studies") && e.contains("'default'"),
        "{e}"
    );
    let e = fails(
        &["study", "default", "--shard", "0/2", "--out"],
        &[&shards[0]],
    );
    assert!(e.contains("holds runs of study 'smoke'"), "{e}");
    let e = fails(&["report"], &[&whole]);
    assert!(e.contains("has no study.toml"), "{e}");
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn shard_wants_k_below_n() {
    let out = fresh("bad");
    for bad in ["3/3", "0/0", "2", "a/b", "1/2/3"] {
        let e = fails(&["study", "smoke", "--shard", bad, "--out"], &[&out]);
        assert!(
            e.contains(&format!("--shard expects K/N with 0 <= K < N, got '{bad}'")),
            "{bad}: {e}"
        );
        assert!(!out.exists(), "{bad}: a refused shard made its folder");
    }
}
