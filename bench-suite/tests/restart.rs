//! Restart: a run stopped with a checkpoint and resumed ends in the same state, bit for bit,
//! with the same curves and metrics, as one that ran straight through.

use bench_suite::run::{self, Interrupted, RunRequest, CHECKPOINT_FILE};
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sphbench-restart-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn request(variant: &str, out: &Path) -> RunRequest {
    // wcsph's default Verlet skin keeps a neighbour list over steps, so that the checkpoint
    // must carry the list's build positions; `wcsph-noskin` rebuilds it every evaluation.
    let (variant, options) = match variant {
        "wcsph-noskin" => ("wcsph", vec![("skin".to_string(), "0".to_string())]),
        v => (v, vec![]),
    };
    RunRequest {
        case: "dam-break".into(),
        variant: variant.into(),
        options,
        resolution: Some(8),
        t_end: Some(0.12),
        out: Some(out.to_path_buf()),
        checkpoint_every: Some(0.025),
        output_every: Some(0.03),
        ..Default::default()
    }
}

fn file(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn a_resumed_run_ends_bit_for_bit_where_an_uninterrupted_one_does() {
    for variant in ["wcsph", "wcsph-noskin", "isph", "sph-ale", "fvpm"] {
        let (straight, broken) = (
            scratch(&format!("{variant}-a")),
            scratch(&format!("{variant}-b")),
        );
        let a = run::run(&request(variant, &straight)).unwrap();
        assert!(a.summary.stable, "{variant}: {:?}", a.summary.failure);

        let mut stop = request(variant, &broken);
        stop.stop_at = Some(0.05);
        let err = run::run(&stop).unwrap_err();
        let why = err.downcast_ref::<Interrupted>().expect("an interruption");
        assert!(why.time >= 0.05 && why.time < 0.12, "{variant}: {why}");
        assert!(err.to_string().contains("--resume"), "{err}");
        assert!(broken.join(CHECKPOINT_FILE).exists());
        assert!(
            !broken.join("summary.json").exists(),
            "an interrupted run is not finished"
        );

        let resumed = RunRequest::resuming(&broken).unwrap();
        let b = run::run(&resumed).unwrap();
        assert_eq!(a.summary.steps, b.summary.steps, "{variant}");
        assert_eq!(a.summary.errors, b.summary.errors, "{variant}");
        let pvd = file(&straight, "snapshots.pvd");
        // t = 0 and every 0.03 up to 0.12: five snapshots.
        assert_eq!(pvd.matches("<DataSet").count(), 5, "{variant}: {pvd}");
        for f in [
            "final.csv",
            "front.csv",
            "height.csv",
            "integrals.csv",
            "snapshots.pvd",
            "snapshots/000001.csv",
            "snapshots/000004.csv",
            "snapshots/000004.vtp",
        ] {
            assert!(
                file(&straight, f) == file(&broken, f),
                "{variant}: {f} differs"
            );
        }
        for d in [straight, broken] {
            std::fs::remove_dir_all(d).unwrap();
        }
    }
}

/// A periodic scene with wcsph's skin: positions are wrapped only when the neighbour list is
/// rebuilt, so a checkpoint holds some outside the period; the resumed run must still end
/// where the uninterrupted one does.
#[test]
fn a_periodic_run_with_a_skin_resumes_bit_for_bit() {
    let (straight, broken) = (scratch("tg-a"), scratch("tg-b"));
    let request = |out: &Path| RunRequest {
        case: "taylor-green".into(),
        variant: "wcsph".into(),
        resolution: Some(20),
        t_end: Some(0.3),
        out: Some(out.to_path_buf()),
        checkpoint_every: Some(0.05),
        ..Default::default()
    };
    let a = run::run(&request(&straight)).unwrap();
    let mut stop = request(&broken);
    stop.stop_at = Some(0.15);
    let err = run::run(&stop).unwrap_err();
    assert!(err.downcast_ref::<Interrupted>().is_some(), "{err}");
    let b = run::run(&RunRequest::resuming(&broken).unwrap()).unwrap();
    assert_eq!(a.summary.steps, b.summary.steps);
    assert_eq!(a.summary.errors, b.summary.errors);
    for f in ["final.csv", "decay.csv", "integrals.csv"] {
        assert!(file(&straight, f) == file(&broken, f), "{f} differs");
    }
    for d in [straight, broken] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn resume_needs_a_run_folder() {
    let d = scratch("empty");
    std::fs::create_dir_all(&d).unwrap();
    let e = RunRequest::resuming(&d).unwrap_err().to_string();
    assert!(
        e.contains("request.json") && e.contains("not a run folder"),
        "{e}"
    );
    std::fs::remove_dir_all(d).unwrap();
}

#[test]
fn a_study_resumes_an_interrupted_run_from_its_checkpoint() {
    use bench_suite::study::{self, Study};
    let toml = "name = \"r\"\n[[variant]]\nname = \"wcsph\"\n[[case]]\nname = \"dam-break\"\nresolutions = [8]\nt_end = 0.12\n";
    let s = Study::parse(toml).unwrap();
    let (a, b) = (scratch("study-a"), scratch("study-b"));
    study::run_study(&s, &a, true).unwrap();
    // The study's run, stopped as Ctrl-C would stop it: a checkpoint, no summary.
    let plan = s.plan(&b);
    let mut stop = plan[0].request.clone();
    stop.stop_at = Some(0.05);
    assert!(run::run(&stop).unwrap_err().is::<Interrupted>());
    assert!(plan[0]
        .request
        .out
        .as_ref()
        .unwrap()
        .join(CHECKPOINT_FILE)
        .exists());
    let records = study::run_study(&s, &b, true).unwrap();
    assert!(records[0].summary.stable);
    let folder = |d: &Path| d.join("runs").join("dam-break-wcsph-8");
    for f in ["final.csv", "front.csv", "integrals.csv"] {
        assert!(file(&folder(&a), f) == file(&folder(&b), f), "{f} differs");
    }
    let rows = |d: &Path| {
        let t = file(d, "results.csv");
        t.lines()
            .map(|l| {
                let c: Vec<&str> = l.split(',').collect();
                // Wall times aside.
                [&c[..6], &c[8..]].concat().join(",")
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(rows(&a), rows(&b));
    for d in [a, b] {
        std::fs::remove_dir_all(d).unwrap();
    }
}
