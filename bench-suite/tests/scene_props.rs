//! Mutated scene files (keys dropped, values replaced by other types, numbers by NaN, huge,
//! negative or zero ones) end in an error message or a scene that runs, never in a panic.

use bench_suite::cases::user_scene::{UserScene, EXAMPLE};
use bench_suite::cases::Case;
use bench_suite::params::Params;
use bench_suite::variants::new_solver;
use proptest::prelude::*;
use sph_core::OptionMap;
use std::path::Path;

/// The example without snapshots, short enough to step.
fn base() -> Vec<String> {
    EXAMPLE
        .lines()
        .filter(|l| !l.starts_with("output_every"))
        .map(|l| l.replace("dx = 0.01 ", "dx = 0.025"))
        .collect()
}

/// Replacements for a value: other types, NaN, infinities, huge, negative and zero numbers.
const VALUES: [&str; 12] = [
    "nan", "inf", "-inf", "1e300", "-1.0", "0", "\"text\"", "true", "[1.0]", "[]", "{}", "1e-300",
];

#[derive(Clone, Debug)]
enum Mutation {
    Drop(usize),
    Replace(usize, usize),
    Duplicate(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let n = base().len();
    prop_oneof![
        (0..n).prop_map(Mutation::Drop),
        (0..n, 0..VALUES.len()).prop_map(|(l, v)| Mutation::Replace(l, v)),
        (0..n).prop_map(Mutation::Duplicate),
    ]
}

fn apply(lines: &mut Vec<String>, m: &Mutation) {
    match *m {
        Mutation::Drop(l) if l < lines.len() => {
            lines.remove(l);
        }
        Mutation::Replace(l, v) if l < lines.len() => {
            if let Some((key, _)) = lines[l].split_once('=') {
                lines[l] = format!("{key}= {}", VALUES[v]);
            }
        }
        Mutation::Duplicate(l) if l < lines.len() => {
            let copy = lines[l].clone();
            lines.insert(l, copy);
        }
        _ => {}
    }
}

/// Parses, builds and takes a few steps with every variant; any error is fine.
fn exercise(text: &str) -> Result<(), String> {
    let scene =
        UserScene::<2>::parse(text, Path::new("mutated.toml")).map_err(|e| format!("{e:#}"))?;
    let params = Params::new(scene.info().name, &[], &[]).map_err(|e| e.to_string())?;
    let setup = scene.setup(&params, 1).map_err(|e| format!("{e:#}"))?;
    setup.scene.validate().map_err(|e| e.to_string())?;
    for variant in ["wcsph", "isph", "sph-ale", "fvpm"] {
        let mut options = OptionMap::new(Vec::new());
        let Ok(mut solver) = new_solver::<2>(variant, &setup.scene, &mut options) else {
            continue;
        };
        for _ in 0..3 {
            if solver.step().is_err() {
                break;
            }
        }
    }
    Ok(())
}

#[test]
fn the_unmutated_base_runs() {
    exercise(&base().join("\n")).unwrap();
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn mutated_scene_files_never_panic(ms in proptest::collection::vec(mutation(), 1..4)) {
        let mut lines = base();
        for m in &ms {
            apply(&mut lines, m);
        }
        let text = lines.join("\n");
        // Every refusal says which file or scene it is about.
        if let Err(e) = exercise(&text) {
            prop_assert!(e.contains("mutated.toml") || e.contains("scene"), "{e}");
        }
    }
}
