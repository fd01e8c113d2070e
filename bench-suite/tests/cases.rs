//! Every registered case builds a valid scene at a small resolution, with its parameters, and
//! the command line lists every case and variant.

use bench_suite::cases::{AnyCase, Case, CASES};
use bench_suite::cli::list_text;
use bench_suite::run::{build, RunRequest, RunSummary};
use bench_suite::variants::VARIANTS;
use sph_core::boundary::WallSlip;

fn request(case: &str, set: &[(&str, &str)]) -> RunRequest {
    RunRequest {
        case: case.into(),
        variant: "wcsph".into(),
        resolution: Some(8),
        set: set
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
        ..Default::default()
    }
}

#[test]
fn every_case_builds_a_valid_scene_with_the_common_rules() {
    for c in CASES {
        match c {
            AnyCase::One(case) => check(*case),
            AnyCase::Two(case) => check(*case),
            AnyCase::Three(case) => check(*case),
        }
    }
}

fn check<const D: usize>(case: &dyn Case<D>) {
    {
        let name = case.info().name;
        let (setup, params, resolution) = build(case, &request(name, &[])).unwrap();
        let s = &setup.scene;
        s.validate().unwrap();
        assert_eq!(resolution, 8);
        assert_eq!(s.name, name);
        // c0 >= 10 U_max, with U_max the case's reference speed.
        assert!(
            s.c0 >= 10.0 * s.u_ref * (1.0 - 1e-12),
            "{name}: c0 {} u_ref {}",
            s.c0,
            s.u_ref
        );
        assert!(s.u_ref >= s.max_initial_speed(), "{name}");
        assert!(setup.derived.contains_key("c0"), "{name} reports c0");
        // Every declared parameter reaches the summary.
        let json = params.to_json();
        for p in case.info().params {
            assert!(json.contains_key(p.name), "{name}: {}", p.name);
        }
        // Walls (every wall case has a bottom): enough layers for a quintic kernel at
        // h = 1.5 dx; free-slip only without viscosity.
        if s.physics.walls {
            let lowest = s
                .walls
                .x
                .iter()
                .map(|x| x[D - 1])
                .fold(f64::INFINITY, f64::min);
            assert!(
                lowest < -4.5 * s.dx + 0.5 * s.dx + 1e-12,
                "{name}: walls reach {lowest}"
            );
            if s.physics.wall_slip == WallSlip::FreeSlip {
                assert!(
                    s.physics.viscosity.is_none() || name == "standing-wave",
                    "{name}"
                );
            }
        }
        assert!(!case.info().metrics.is_empty(), "{name}");
    }
}

#[test]
fn parameters_t_end_and_perturbation_apply() {
    let AnyCase::Two(tg) = CASES[0] else {
        panic!("taylor-green is 2D")
    };
    let (a, _, _) = build(
        tg,
        &request("taylor-green", &[("perturb", "0.2"), ("re", "1000")]),
    )
    .unwrap();
    let (b, _, _) = build(tg, &request("taylor-green", &[])).unwrap();
    assert_ne!(a.scene.fluid.x, b.scene.fluid.x);
    assert_eq!(a.scene.physics.viscosity, Some(1e-3));
    let mut r = request("taylor-green", &[]);
    r.t_end = Some(0.5);
    assert_eq!(build(tg, &r).unwrap().0.scene.t_end, 0.5);
    r.t_end = Some(-1.0);
    assert!(format!("{:#}", build(tg, &r).err().unwrap()).contains("--t-end"));
    let e = build(tg, &request("taylor-green", &[("perturb", "x")]))
        .err()
        .unwrap();
    assert!(format!("{e:#}").contains("perturb=x"), "{e:#}");
}

#[test]
fn list_names_every_case_and_variant_and_the_summary_has_the_contract_keys() {
    let text = list_text();
    for c in CASES {
        assert!(text.contains(c.info().name) && text.contains(c.info().resolution));
    }
    for v in VARIANTS {
        assert!(text.contains(v.name));
    }
    // Every variant has its solver: none is listed as not implemented.
    assert!(!text.contains("not implemented yet"), "{text}");
    let s = RunSummary {
        case: "taylor-green".into(),
        variant: "wcsph".into(),
        options: Default::default(),
        resolution: 8,
        dim: 2,
        particles: 64,
        steps: 0,
        t_end: 2.0,
        wall_s: 0.0,
        updates_per_s: 0.0,
        stable: false,
        failure: None,
        errors: [("velocity_l1".to_string(), f64::NAN)]
            .into_iter()
            .collect(),
        params: Default::default(),
        timings: Default::default(),
        warnings: Vec::new(),
    };
    let v: serde_json::Value = serde_json::to_value(&s).unwrap();
    let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    let mut want = vec![
        "case",
        "variant",
        "options",
        "resolution",
        "dim",
        "particles",
        "steps",
        "t_end",
        "wall_s",
        "updates_per_s",
        "stable",
        "failure",
        "errors",
        "params",
        "timings",
    ];
    want.sort();
    let mut got = keys.clone();
    got.sort();
    assert_eq!(got, want);
    assert!(v["failure"].is_null() && v["errors"]["velocity_l1"].is_null());
    // A NaN metric reads back as NaN.
    let back: RunSummary = serde_json::from_value(v).unwrap();
    assert!(back.errors["velocity_l1"].is_nan());
}
