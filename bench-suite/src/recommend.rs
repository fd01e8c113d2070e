//! Variant recommendation from a results table: the variant and resolution that reach a
//! target error in the least wall time (with the runner-up and the time ratio), or, without
//! a target, the Pareto front of error against time.

use crate::records::ResultRow;
use anyhow::{bail, Result};
use std::fmt::Write as _;

/// One stable run of a case with the value of one metric.
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate {
    /// Variant label.
    pub variant: String,
    /// Options in effect.
    pub options: String,
    /// Resolution.
    pub resolution: usize,
    /// Solver seconds.
    pub wall_s: f64,
    /// The metric's value (its magnitude: errors are compared as `|value|`).
    pub error: f64,
}

/// The choice for a target error.
#[derive(Clone, Debug, PartialEq)]
pub struct Choice {
    /// The fastest run that reaches the target.
    pub best: Candidate,
    /// The fastest run of another variant (or option set) that reaches it, if any.
    pub runner_up: Option<Candidate>,
    /// `runner_up.wall_s / best.wall_s`.
    pub ratio: Option<f64>,
}

/// The stable runs of `case` with a finite value of `metric` (the case's first metric in the
/// table when `None`); also returns the metric used. The error names what is missing.
pub fn candidates(
    rows: &[ResultRow],
    case: &str,
    metric: Option<&str>,
) -> Result<(String, Vec<Candidate>)> {
    let of_case: Vec<&ResultRow> = rows.iter().filter(|r| r.case == case).collect();
    if of_case.is_empty() {
        let mut known: Vec<&str> = rows.iter().map(|r| r.case.as_str()).collect();
        known.dedup();
        known.sort();
        known.dedup();
        bail!(
            "no run of case '{case}' in the results (cases there: {})",
            known.join(", ")
        );
    }
    let metric = match metric {
        Some(m) => m.to_string(),
        None => {
            let name = case.split('[').next().unwrap_or(case);
            let declared = crate::cases::find(name)
                .map(|c| c.info().metrics)
                .unwrap_or(&[]);
            let present = |m: &str| of_case.iter().any(|r| r.metric == m);
            match declared.iter().find(|m| present(m)) {
                Some(m) => m.to_string(),
                None => match of_case.iter().find(|r| r.value.parse::<f64>().is_ok()) {
                    Some(r) => r.metric.clone(),
                    None => bail!(
                        "case '{case}' has no metric value in the results (every run failed?)"
                    ),
                },
            }
        }
    };
    let list: Vec<Candidate> = of_case
        .iter()
        .filter(|r| r.stable && r.metric == metric)
        .filter_map(|r| {
            let v: f64 = r.value.parse().ok()?;
            v.is_finite().then(|| Candidate {
                variant: r.variant.clone(),
                options: r.options.clone(),
                resolution: r.resolution,
                wall_s: r.wall_s,
                error: v.abs(),
            })
        })
        .collect();
    if list.is_empty() {
        bail!("case '{case}' has no stable run with metric '{metric}'");
    }
    Ok((metric, list))
}

/// The fastest candidate with `error <= target`, and the fastest of a different variant or
/// option set; `None` when no run reaches the target.
pub fn choose(list: &[Candidate], target: f64) -> Option<Choice> {
    let mut ok: Vec<&Candidate> = list.iter().filter(|c| c.error <= target).collect();
    ok.sort_by(|a, b| a.wall_s.total_cmp(&b.wall_s));
    let best = (*ok.first()?).clone();
    let runner_up = ok
        .iter()
        .find(|c| c.variant != best.variant || c.options != best.options)
        .map(|c| (*c).clone());
    let ratio = runner_up.as_ref().map(|r| r.wall_s / best.wall_s);
    Some(Choice {
        best,
        runner_up,
        ratio,
    })
}

/// The Pareto front: runs that no other run beats in both error and time, fastest first.
pub fn pareto(list: &[Candidate]) -> Vec<Candidate> {
    let mut sorted: Vec<&Candidate> = list.iter().collect();
    sorted.sort_by(|a, b| {
        a.wall_s
            .total_cmp(&b.wall_s)
            .then(a.error.total_cmp(&b.error))
    });
    let mut front: Vec<Candidate> = Vec::new();
    for c in sorted {
        if front.last().is_none_or(|f| c.error < f.error) {
            front.push(c.clone());
        }
    }
    front
}

fn describe(c: &Candidate) -> String {
    format!(
        "{} at resolution {} (error {:.3e}, {:.3} s)",
        c.variant, c.resolution, c.error, c.wall_s
    )
}

/// For a case without an error metric (a user scene with no reference): the stable runs
/// ranked by wall time, and the runs that failed. `None` when the case has a metric value.
fn without_reference(rows: &[ResultRow], case: &str) -> Option<String> {
    let of_case: Vec<&ResultRow> = rows.iter().filter(|r| r.case == case).collect();
    if of_case.is_empty() || of_case.iter().any(|r| r.value.parse::<f64>().is_ok()) {
        return None;
    }
    let mut stable: Vec<&&ResultRow> = of_case.iter().filter(|r| r.stable).collect();
    stable.sort_by(|a, b| a.wall_s.total_cmp(&b.wall_s));
    stable.dedup_by(|a, b| a.variant == b.variant && a.resolution == b.resolution);
    let mut s = format!(
        "{case} has no reference, so no error to rank by: the variants that ran it to the end, fastest first\n"
    );
    for (k, r) in stable.iter().enumerate() {
        let _ = writeln!(
            s,
            "  {}. {} ({} particles, {} steps): {:.3} s, {:.3e} particle updates/s",
            k + 1,
            r.variant,
            r.particles,
            r.steps,
            r.wall_s,
            r.updates_per_s
        );
    }
    let mut failed: Vec<&str> = of_case
        .iter()
        .filter(|r| !r.stable)
        .map(|r| r.variant.as_str())
        .collect();
    failed.dedup();
    if !failed.is_empty() {
        let _ = writeln!(s, "  unstable or not run: {}", failed.join(", "));
    }
    Some(s)
}

/// What `bench-suite recommend` prints.
pub fn recommend_text(
    rows: &[ResultRow],
    case: &str,
    target: Option<f64>,
    metric: Option<&str>,
) -> Result<String> {
    if metric.is_none() {
        if let Some(text) = without_reference(rows, case) {
            return Ok(text);
        }
    }
    let (metric, list) = candidates(rows, case, metric)?;
    let mut s = String::new();
    match target {
        Some(t) => match choose(&list, t) {
            Some(c) => {
                let _ = writeln!(s, "{case}, {metric} <= {t:e}: {}", describe(&c.best));
                match (&c.runner_up, c.ratio) {
                    (Some(r), Some(q)) => {
                        let _ = writeln!(s, "runner-up: {} ({q:.2}x the time)", describe(r));
                    }
                    _ => s.push_str("runner-up: none (no other variant reaches the target)\n"),
                }
            }
            None => {
                let least = list.iter().map(|c| c.error).fold(f64::INFINITY, f64::min);
                bail!("no run of '{case}' reaches {metric} <= {t:e} (smallest: {least:.3e})");
            }
        },
        None => {
            let _ = writeln!(
                s,
                "{case}: Pareto front of {metric} against wall time (fastest first)"
            );
            for c in pareto(&list) {
                let _ = writeln!(s, "  {}", describe(&c));
            }
        }
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(
        variant: &str,
        res: usize,
        wall: f64,
        metric: &str,
        value: &str,
        stable: bool,
    ) -> ResultRow {
        ResultRow {
            case: "couette".into(),
            variant: variant.into(),
            options: String::new(),
            resolution: res,
            particles: res * res,
            steps: 10,
            wall_s: wall,
            updates_per_s: 1.0,
            stable,
            metric: metric.into(),
            value: value.into(),
        }
    }

    fn table() -> Vec<ResultRow> {
        vec![
            row("a", 10, 1.0, "velocity_linf", "0.1", true),
            row("a", 20, 4.0, "velocity_linf", "0.03", true),
            row("a", 40, 16.0, "velocity_linf", "0.01", true),
            row("b", 10, 2.0, "velocity_linf", "0.04", true),
            row("b", 20, 8.0, "velocity_linf", "0.005", true),
            row("b", 40, 0.5, "failure", "blow-up", false),
            row("a", 10, 1.0, "transient_l2", "0.2", true),
        ]
    }

    #[test]
    fn least_time_to_a_target_with_the_runner_up() {
        let (m, list) = candidates(&table(), "couette", None).unwrap();
        assert_eq!(m, "velocity_linf");
        assert_eq!(list.len(), 5);
        let c = choose(&list, 0.045).unwrap();
        assert_eq!((c.best.variant.as_str(), c.best.resolution), ("b", 10));
        let r = c.runner_up.unwrap();
        assert_eq!((r.variant.as_str(), r.resolution), ("a", 20));
        assert_eq!(c.ratio, Some(2.0));
        let c = choose(&list, 0.006).unwrap();
        assert_eq!((c.best.variant.as_str(), c.best.resolution), ("b", 20));
        assert!(c.runner_up.is_none());
        assert!(choose(&list, 1e-4).is_none());
        let text = recommend_text(&table(), "couette", Some(0.045), None).unwrap();
        assert!(
            text.contains("b at resolution 10") && text.contains("2.00x"),
            "{text}"
        );
        assert!(recommend_text(&table(), "couette", Some(1e-4), None)
            .unwrap_err()
            .to_string()
            .contains("smallest: 5.000e-3"));
    }

    #[test]
    fn pareto_front_and_errors() {
        let (_, list) = candidates(&table(), "couette", None).unwrap();
        let front: Vec<(String, usize)> = pareto(&list)
            .into_iter()
            .map(|c| (c.variant, c.resolution))
            .collect();
        assert_eq!(
            front,
            vec![
                ("a".into(), 10),
                ("b".into(), 10),
                ("a".into(), 20),
                ("b".into(), 20)
            ]
        );
        let (m, l2) = candidates(&table(), "couette", Some("transient_l2")).unwrap();
        assert_eq!((m.as_str(), l2.len()), ("transient_l2", 1));
        assert!(candidates(&table(), "lid", None)
            .unwrap_err()
            .to_string()
            .contains("cases there: couette"));
        assert!(candidates(&table(), "couette", Some("nope")).is_err());
    }
}
