//! The records that the runner writes and the study, the report and the recommendation
//! read: a run's [`RunSummary`] (`summary.json`, `run --json`), a study's [`RunRecord`], and the
//! rows of `results.csv` ([`ResultRow`], [`write_results`], [`read_results`]). It imports no
//! other module of the crate, so that each of them can import it.

use anyhow::{Context, Result};
use serde::{Deserialize, Deserializer, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The columns of `results.csv` (DESIGN.md section 4).
pub const RESULT_COLUMNS: [&str; 11] = [
    "case",
    "variant",
    "options",
    "resolution",
    "particles",
    "steps",
    "wall_s",
    "updates_per_s",
    "stable",
    "metric",
    "value",
];

/// The result of one run: the object of `run --json` and of `summary.json` (DESIGN.md
/// section 4). Metrics that could not be computed are `null` (NaN here).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Case name.
    pub case: String,
    /// Variant name.
    pub variant: String,
    /// Method options in effect (given or default), from `OptionMap::used`.
    pub options: BTreeMap<String, String>,
    /// Resolution.
    pub resolution: usize,
    /// Dimension.
    pub dim: usize,
    /// Fluid particles.
    pub particles: usize,
    /// Steps taken.
    pub steps: u64,
    /// End time asked for.
    pub t_end: f64,
    /// Seconds spent in the solver's steps (construction and observation not included).
    pub wall_s: f64,
    /// `particles * steps / wall_s`.
    pub updates_per_s: f64,
    /// Whether the run reached `t_end` (or a steady state before it) without an error.
    pub stable: bool,
    /// The error that stopped the run, if any.
    pub failure: Option<String>,
    /// Error metrics by their CASES.md names.
    #[serde(deserialize_with = "null_as_nan")]
    pub errors: BTreeMap<String, f64>,
    /// Case parameters, derived values (c0, dx, ...) and step statistics (h, dt).
    pub params: BTreeMap<String, serde_json::Value>,
    /// Seconds per solver pass.
    pub timings: BTreeMap<String, f64>,
    /// What the run warned about while it went on (the flow outran the sound speed's
    /// reference speed, much of the fluid left): each once, with its figure and remedy.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
}

fn null_as_nan<'de, D: Deserializer<'de>>(d: D) -> Result<BTreeMap<String, f64>, D::Error> {
    let m: BTreeMap<String, Option<f64>> = BTreeMap::deserialize(d)?;
    Ok(m.into_iter()
        .map(|(k, v)| (k, v.unwrap_or(f64::NAN)))
        .collect())
}

/// Writes a summary as pretty JSON.
pub fn write_summary(path: &Path, summary: &RunSummary) -> Result<()> {
    let text = serde_json::to_string_pretty(summary)?;
    std::fs::write(path, text + "\n").with_context(|| format!("writing {}", path.display()))
}

/// Reads a `summary.json`.
pub fn read_summary(path: &Path) -> Result<RunSummary> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
}

/// A run of a study with its summary (a failure that kept it from starting included).
#[derive(Clone, Debug, PartialEq)]
pub struct RunRecord {
    /// Case label.
    pub case: String,
    /// Variant label.
    pub variant: String,
    /// The summary.
    pub summary: RunSummary,
    /// Its folder.
    pub dir: PathBuf,
}

/// The options of a summary as `k=v;k=v`.
pub fn options_text(s: &RunSummary) -> String {
    let o: Vec<String> = s.options.iter().map(|(k, v)| format!("{k}={v}")).collect();
    o.join(";")
}

/// Writes `results.csv`: one row per run and metric; a failed run is one row with metric
/// `failure` and the reason as its value; a run without metrics one row with metric `none`.
pub fn write_results(path: &Path, records: &[RunRecord]) -> Result<()> {
    let mut w =
        csv::Writer::from_path(path).with_context(|| format!("writing {}", path.display()))?;
    w.write_record(RESULT_COLUMNS)?;
    for r in records {
        let s = &r.summary;
        let head = [
            r.case.clone(),
            r.variant.clone(),
            options_text(s),
            s.resolution.to_string(),
            s.particles.to_string(),
            s.steps.to_string(),
            format!("{:.6}", s.wall_s),
            format!("{:.6e}", s.updates_per_s),
            s.stable.to_string(),
        ];
        let mut rows: Vec<(String, String)> = s
            .errors
            .iter()
            .map(|(k, v)| (k.clone(), format!("{v:.6e}")))
            .collect();
        if let Some(f) = &s.failure {
            rows.insert(0, ("failure".into(), f.replace('\n', " ")));
        } else if rows.is_empty() {
            rows.push(("none".into(), String::new()));
        }
        for (m, v) in rows {
            let mut rec = head.to_vec();
            rec.push(m);
            rec.push(v);
            w.write_record(&rec)?;
        }
    }
    w.flush()?;
    Ok(())
}

/// One row of `results.csv`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct ResultRow {
    /// Case label.
    pub case: String,
    /// Variant label.
    pub variant: String,
    /// Options in effect, `k=v;k=v`.
    pub options: String,
    /// Resolution.
    pub resolution: usize,
    /// Fluid particles.
    pub particles: usize,
    /// Steps.
    pub steps: u64,
    /// Solver seconds.
    pub wall_s: f64,
    /// Particle updates per second.
    pub updates_per_s: f64,
    /// Whether the run reached its end.
    pub stable: bool,
    /// Metric name (`failure` or `none` when there is no metric).
    pub metric: String,
    /// Its value (the reason for `failure`).
    pub value: String,
}

/// Reads a `results.csv`.
pub fn read_results(path: &Path) -> Result<Vec<ResultRow>> {
    let mut r =
        csv::Reader::from_path(path).with_context(|| format!("reading {}", path.display()))?;
    r.deserialize()
        .map(|row| row.with_context(|| format!("parsing {}", path.display())))
        .collect()
}
