//! Built-in cases exported as scene files (2D and 3D) build the same scene, bit for bit, and
//! a run of the exported file ends where the built-in run ends, its sensor series equal.

use bench_suite::cases::user_scene::UserScene;
use bench_suite::cases::{self, AnyCase, Case};
use bench_suite::params::Params;
use bench_suite::run::{self, RunRequest};
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sphbench-scenes-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn exported(case: &str, set: &[(String, String)], n: usize) -> (Params, String) {
    let AnyCase::Two(c) = cases::find(case).unwrap() else {
        unreachable!()
    };
    let params = Params::new(c.info().name, c.info().params, set).unwrap();
    let text = c.scene_file(&params, n).expect("exportable").unwrap();
    (params, text)
}

#[test]
fn exported_cases_build_the_built_in_scene_exactly() {
    let set = |k: &str, v: &str| vec![(k.to_string(), v.to_string())];
    for (case, set, n) in [
        ("dam-break", vec![], 8),
        ("dam-break", set("nu", "1e-6"), 9),
        ("hydrostatic", vec![], 8),
        ("dam-break-impact", vec![], 6),
        ("lid-cavity", set("re", "400"), 10),
    ] {
        let AnyCase::Two(c) = cases::find(case).unwrap() else {
            unreachable!()
        };
        let (params, text) = exported(case, &set, n);
        let built = c.setup(&params, n).unwrap().scene;
        let user = UserScene::<2>::parse(&text, Path::new("exported.toml")).unwrap();
        let none = Params::new(user.info().name, &[], &[]).unwrap();
        let from_file = user.setup(&none, 1).unwrap().scene;
        let what = format!("{case} {set:?}");
        assert_eq!(from_file.fluid, built.fluid, "{what}: fluid");
        assert_eq!(from_file.walls, built.walls, "{what}: walls");
        assert_eq!(from_file.physics, built.physics, "{what}: physics");
        for (a, b, k) in [
            (from_file.dx, built.dx, "dx"),
            (from_file.rho0, built.rho0, "rho0"),
            (from_file.c0, built.c0, "c0"),
            (from_file.u_ref, built.u_ref, "u_ref"),
            (from_file.t_end, built.t_end, "t_end"),
            (
                from_file.background_pressure,
                built.background_pressure,
                "pb",
            ),
        ] {
            assert_eq!(a.to_bits(), b.to_bits(), "{what}: {k}");
        }
        assert_eq!(from_file.domain_min, built.domain_min, "{what}");
        assert_eq!(from_file.domain_max, built.domain_max, "{what}");
    }
    // In 3D too (the export checks it as well).
    let AnyCase::Three(c) = cases::find("dam-break-3d").unwrap() else {
        unreachable!()
    };
    let params = Params::new(c.info().name, c.info().params, &[]).unwrap();
    let text = c.scene_file(&params, 6).expect("exportable").unwrap();
    let built = c.setup(&params, 6).unwrap().scene;
    let user = UserScene::<3>::parse(&text, Path::new("exported.toml")).unwrap();
    let none = Params::new(user.info().name, &[], &[]).unwrap();
    let from_file = user.setup(&none, 1).unwrap().scene;
    assert_eq!(from_file.fluid, built.fluid, "dam-break-3d: fluid");
    assert_eq!(from_file.walls, built.walls, "dam-break-3d: walls");
    assert_eq!(from_file.physics, built.physics, "dam-break-3d: physics");
    assert_eq!(
        (from_file.c0.to_bits(), from_file.u_ref.to_bits()),
        (built.c0.to_bits(), built.u_ref.to_bits())
    );
    assert_eq!(
        (from_file.domain_min, from_file.domain_max),
        (built.domain_min, built.domain_max)
    );
    // A jittered lattice is not a scene file.
    let AnyCase::Two(c) = cases::find("hydrostatic").unwrap() else {
        unreachable!()
    };
    let p = Params::new(
        "hydrostatic",
        c.info().params,
        &[("perturb".into(), "0.1".into())],
    );
    assert!(c.scene_file(&p.unwrap(), 8).is_none());
}

#[test]
fn a_run_of_the_exported_dam_break_ends_where_the_built_in_run_ends() {
    let dir = scratch("db");
    let (_, text) = exported("dam-break", &[], 8);
    let file = dir.join("dam-break.toml");
    std::fs::write(&file, text).unwrap();
    for variant in ["wcsph", "fvpm"] {
        let common = RunRequest {
            variant: variant.into(),
            t_end: Some(0.1),
            ..Default::default()
        };
        let built = RunRequest {
            case: "dam-break".into(),
            resolution: Some(8),
            out: Some(dir.join(format!("built-{variant}"))),
            ..common.clone()
        };
        let user = RunRequest {
            scene: Some(file.clone()),
            out: Some(dir.join(format!("user-{variant}"))),
            ..common
        };
        let a = run::run(&built).unwrap();
        let b = run::run(&user).unwrap();
        assert_eq!(a.summary.steps, b.summary.steps, "{variant}");
        let read =
            |o: &run::RunOutput| std::fs::read_to_string(o.out_dir.join("final.csv")).unwrap();
        assert!(read(&a) == read(&b), "{variant}: final states differ");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_study_runs_a_user_scene_beside_a_case_and_recommends_by_speed_without_a_reference() {
    use bench_suite::cases::user_scene::EXAMPLE;
    use bench_suite::study::{self, Study};
    let dir = scratch("study");
    let scene = dir.join("tank.toml");
    let text = EXAMPLE
        .replace("t_end = 0.5 ", "t_end = 0.02")
        .replace("dx = 0.01 ", "dx = 0.03 ")
        .replace("output_every = 0.05", "# no snapshots");
    std::fs::write(&scene, text).unwrap();
    let toml = format!(
        "name = \"mine\"\n[[variant]]\nname = \"wcsph\"\n[[variant]]\nname = \"fvpm\"\n\
         [[case]]\nname = \"my-tank\"\nscene = \"{}\"\n[[case]]\nname = \"hydrostatic\"\nresolutions = [6]\nt_end = 0.05\n",
        scene.display()
    );
    let s = Study::parse(&toml).unwrap();
    let out = dir.join("out");
    let records = study::run_study(&s, &out, true).unwrap();
    assert_eq!(records.len(), 4);
    assert!(records.iter().all(|r| r.summary.stable), "{records:?}");
    let rows = study::read_results(&out.join("results.csv")).unwrap();
    let text = bench_suite::recommend::recommend_text(&rows, "my-tank", None, None).unwrap();
    assert!(
        text.contains("no reference") && text.contains("1. ") && text.contains("2. "),
        "{text}"
    );
    let bad = toml.replace("scene = ", "resolutions = [4]\nscene = ");
    let e = format!("{:#}", Study::parse(&bad).unwrap_err());
    assert!(e.contains("is a scene file"), "{e}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn the_exported_dam_break_3d_runs_to_the_built_in_result_bit_for_bit() {
    let dir = scratch("db3d");
    let AnyCase::Three(c) = cases::find("dam-break-3d").unwrap() else {
        unreachable!()
    };
    let n = 10;
    let params = Params::new(c.info().name, c.info().params, &[]).unwrap();
    let text = c.scene_file(&params, n).expect("exportable").unwrap();
    for key in [
        "dim = 3",
        "lattice = \"block\"",
        "[[obstacle]]",
        "name = \"P8\"",
        "name = \"h_x2638\"",
    ] {
        assert!(text.contains(key), "{key}");
    }
    let file = dir.join("dam-break-3d.toml");
    std::fs::write(&file, &text).unwrap();
    // Past the first impact on the box's front face (P1 wets at t = 0.38 s at N = 10).
    let common = RunRequest {
        variant: "wcsph".into(),
        t_end: Some(0.4),
        ..Default::default()
    };
    let built = run::run(&RunRequest {
        case: "dam-break-3d".into(),
        resolution: Some(n),
        out: Some(dir.join("built")),
        ..common.clone()
    })
    .unwrap();
    let user = run::run(&RunRequest {
        scene: Some(file),
        out: Some(dir.join("user")),
        ..common
    })
    .unwrap();
    assert!(built.summary.stable && user.summary.stable);
    assert_eq!(built.summary.steps, user.summary.steps);
    let read = |o: &run::RunOutput, f: &str| std::fs::read_to_string(o.out_dir.join(f)).unwrap();
    assert!(
        read(&built, "final.csv") == read(&user, "final.csv"),
        "final states differ"
    );
    // The case's P1 ... P8 and gauges, and the file's sensors and gauges of the same names.
    let pressure = read(&built, "pressure.csv");
    assert_eq!(pressure, read(&user, "wall_pressure.csv"));
    assert_eq!(read(&built, "heights.csv"), read(&user, "heights.csv"));
    let wet = pressure
        .lines()
        .skip(1)
        .filter(|l| {
            l.split(',')
                .nth(1)
                .is_some_and(|p1| p1.parse::<f64>().unwrap() > 0.0)
        })
        .count();
    assert!(wet > 0, "the series reach the impact on P1");
    std::fs::remove_dir_all(dir).unwrap();
}
