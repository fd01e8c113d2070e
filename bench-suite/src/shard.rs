//! Studies beyond one machine. A shard (`bench-suite study NAME --shard K/N --out DIR`) runs
//! the planned runs whose index in plan order is K mod N into `DIR/runs/`, and writes the
//! study as `DIR/study.toml` when it starts; it writes no `results.csv` and no report. The
//! merge (`bench-suite report DIR...`) reads the run folders of every shard folder back in plan
//! order and writes `results.csv` and the report through [`study::write_outputs`], as the study
//! on one machine does, so that the two agree in every column but the wall times.
//!
//! A run with no `summary.json` in any shard folder is taken from what the study itself would
//! write without running it: the failure of a variant that cannot run the case, or the
//! [`study::NOT_STARTED`] record of a run that could not start. Any other is missing, and the
//! merge fails with the list of missing runs.

use crate::records::{read_summary, RunRecord};
use crate::study::{self, PlannedRun, Study};
use anyhow::{bail, Context, Result};
use std::fmt;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// The file in a shard folder that names its study (the study's TOML, re-serialised).
pub const STUDY_FILE: &str = "study.toml";

/// One of N parts of a study: the planned runs whose index is `index` mod `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// K, from 0 to `count - 1`.
    pub index: usize,
    /// N, the number of shards.
    pub count: usize,
}

impl Shard {
    /// Whether the planned run at `plan_index` belongs to this shard.
    pub fn holds(&self, plan_index: usize) -> bool {
        plan_index % self.count == self.index
    }

    /// The planned runs of this shard, in plan order.
    pub fn pick<'a>(&self, plan: &'a [PlannedRun]) -> Vec<&'a PlannedRun> {
        plan.iter()
            .enumerate()
            .filter(|(i, _)| self.holds(*i))
            .map(|(_, p)| p)
            .collect()
    }
}

impl FromStr for Shard {
    type Err = String;

    /// Parses `K/N` with `0 <= K < N`.
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("--shard expects K/N with 0 <= K < N, got '{s}'");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) = match (k.trim().parse(), n.trim().parse()) {
            (Ok(k), Ok(n)) => (k, n),
            _ => return Err(bad()),
        };
        if index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// The text of [`STUDY_FILE`]: the study re-serialised (a study file that `Study::load` reads).
pub fn study_text(study: &Study) -> Result<String> {
    let body = toml::to_string(study).context("writing the study as TOML")?;
    Ok(format!(
        "# The study that this shard folder belongs to, written by `bench-suite study --shard`;\n\
         # `bench-suite report` reads it to merge the shards.\n{body}"
    ))
}

/// Reads the study of a shard folder from its [`STUDY_FILE`].
pub fn read_study(dir: &Path) -> Result<Study> {
    let path = dir.join(STUDY_FILE);
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    Study::parse(&text).with_context(|| format!("in {}", path.display()))
}

/// Writes the study into a shard folder, or checks that the study already there is the same;
/// a folder of another study (or of another version of it) is refused.
pub fn claim_folder(study: &Study, out: &Path) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let path = out.join(STUDY_FILE);
    if path.exists() {
        let there = read_study(out)?;
        if &there != study {
            bail!(
                "{} holds runs of {}; give this shard another --out",
                out.display(),
                which(&there, study)
            );
        }
        return Ok(());
    }
    // Written aside and renamed, so that shards starting together in one folder never read a
    // half-written file.
    let aside = out.join(format!("{STUDY_FILE}.{}", std::process::id()));
    std::fs::write(&aside, study_text(study)?)
        .with_context(|| format!("writing {}", aside.display()))?;
    std::fs::rename(&aside, &path).with_context(|| format!("writing {}", path.display()))
}

/// How a study `a` differs from `b`, in words: "study 'x'", or "another version of study 'x'".
fn which(a: &Study, b: &Study) -> String {
    if a.name == b.name {
        format!("another version of study '{}'", a.name)
    } else {
        format!("study '{}'", a.name)
    }
}

/// Runs one shard of a study into `out`: [`STUDY_FILE`], then its runs (resuming), as
/// [`study::run_all`] does. Returns their records, in plan order.
pub fn run_shard(study: &Study, shard: Shard, out: &Path, quiet: bool) -> Result<Vec<RunRecord>> {
    claim_folder(study, out)?;
    let plan = study.plan(out);
    let picked = shard.pick(&plan);
    let records = study::run_all(&picked, quiet);
    study::stop_if_interrupted(records.len(), picked.len())?;
    Ok(records)
}

/// The study of a merge: the one given, or the one that every shard folder names; shard
/// folders of different studies are refused.
pub fn merge_study(given: Option<&Study>, dirs: &[PathBuf]) -> Result<Study> {
    if dirs.is_empty() {
        bail!("no shard folder to merge");
    }
    let mut study: Option<(Study, String)> = given.map(|s| (s.clone(), "the command line".into()));
    for d in dirs {
        if !d.is_dir() {
            bail!("no shard folder {}", d.display());
        }
        if !d.join(STUDY_FILE).exists() {
            if given.is_some() {
                continue;
            }
            bail!(
                "{} has no {STUDY_FILE}, so it is no shard folder (a shard writes it when it \
                 starts); to merge plain study folders, name the study: \
                 bench-suite study NAME --merge DIR...",
                d.display()
            );
        }
        let s = read_study(d)?;
        match &study {
            None => study = Some((s, d.display().to_string())),
            Some((first, from)) if *first != s => bail!(
                "refusing to merge shards of different studies: {} holds {}, {from} names \
                 study '{}'",
                d.display(),
                which(&s, first),
                first.name
            ),
            Some(_) => {}
        }
    }
    Ok(study.expect("a study from the command line or a folder").0)
}

/// The record of a planned run from the shard folders (the first that has it, in the order
/// given), or from what the study writes without running it; `None` when it is missing.
fn find_run(p: &PlannedRun, dirs: &[PathBuf]) -> Result<Option<RunRecord>> {
    let planned = p.request.out.clone().expect("planned runs have a folder");
    let folder = planned.file_name().expect("a run folder has a name");
    let candidates: Vec<PathBuf> = dirs.iter().map(|d| d.join("runs").join(folder)).collect();
    let record = |summary, dir| RunRecord {
        case: p.case.clone(),
        variant: p.variant.clone(),
        summary,
        dir,
    };
    if let Some(dir) = candidates.iter().find(|d| d.join("summary.json").exists()) {
        return Ok(Some(record(
            read_summary(&dir.join("summary.json"))?,
            dir.clone(),
        )));
    }
    if let Some(s) = study::unrunnable(p) {
        return Ok(Some(record(s, planned)));
    }
    match candidates
        .iter()
        .find(|d| d.join(study::NOT_STARTED).exists())
    {
        Some(dir) => Ok(Some(record(
            read_summary(&dir.join(study::NOT_STARTED))?,
            dir.clone(),
        ))),
        None => Ok(None),
    }
}

/// Reads every planned run of `study` back from the shard folders, in plan order; fails with
/// the list of runs that no folder holds and how to rerun them.
pub fn merge_records(study: &Study, dirs: &[PathBuf]) -> Result<Vec<RunRecord>> {
    let plan = study.plan(&dirs[0]);
    let mut records = Vec::with_capacity(plan.len());
    let mut missing = String::new();
    let mut n_missing = 0;
    for (i, p) in plan.iter().enumerate() {
        match find_run(p, dirs)? {
            Some(r) => records.push(r),
            None => {
                n_missing += 1;
                let folder = p.request.out.as_ref().and_then(|o| o.file_name());
                let _ = writeln!(
                    missing,
                    "  run {i}: {} {} N={} (runs/{})",
                    p.case,
                    p.variant,
                    p.request.resolution.unwrap_or(0),
                    folder.map_or("?".into(), |f| f.to_string_lossy())
                );
            }
        }
    }
    if n_missing > 0 {
        let dirs: Vec<String> = dirs.iter().map(|d| d.display().to_string()).collect();
        bail!(
            "{n_missing} of {} runs of study '{}' are in none of the shard folders ({}):\n\
             {missing}rerun the shards that hold them (run i is in shard i mod N; a shard \
             resumes and runs only what its folder lacks): \
             bench-suite study DIR/{STUDY_FILE} --shard K/N --out DIR",
            plan.len(),
            study.name,
            dirs.join(", ")
        );
    }
    Ok(records)
}

/// Merges shard folders into `out`: the study (given, or from the folders), every run in
/// plan order, then `results.csv` and the report through [`study::write_outputs`].
pub fn merge(
    given: Option<&Study>,
    dirs: &[PathBuf],
    out: &Path,
) -> Result<(Study, Vec<RunRecord>)> {
    let study = merge_study(given, dirs)?;
    let records = merge_records(&study, dirs)?;
    study::write_outputs(&study, &records, out)?;
    Ok((study, records))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_parses_k_of_n_and_refuses_the_rest() {
        assert_eq!("2/8".parse(), Ok(Shard { index: 2, count: 8 }));
        assert_eq!("0/1".parse::<Shard>().unwrap().to_string(), "0/1");
        for bad in ["3/3", "0/0", "1", "-1/3", "a/b", "1/2/3", ""] {
            let e = bad.parse::<Shard>().unwrap_err();
            assert!(
                e.starts_with("--shard expects K/N with 0 <= K < N, got"),
                "{bad}: {e}"
            );
        }
    }

    #[test]
    fn shards_cover_the_plan_once() {
        let s = Study::load("smoke").unwrap();
        let plan = s.plan(Path::new("x"));
        let mut seen: Vec<&PlannedRun> = (0..3)
            .flat_map(|k| Shard { index: k, count: 3 }.pick(&plan))
            .collect();
        assert_eq!(seen.len(), plan.len());
        seen.sort_by_key(|p| p.request.out.clone());
        seen.dedup();
        assert_eq!(seen.len(), plan.len());
    }

    #[test]
    fn built_in_studies_round_trip_through_the_study_file() {
        for (name, _, _) in study::BUILT_IN {
            let s = Study::load(name).unwrap();
            let back = Study::parse(&study_text(&s).unwrap()).unwrap();
            assert_eq!(back, s, "{name}");
        }
        let t = "name = \"t\"\n[[variant]]\nname = \"wcsph\"\nlabel = \"c4\"\n\
                 options = { kernel = \"wendland-c4\", hdx = 1.5 }\n[[case]]\n\
                 name = \"lid-cavity\"\nresolutions = [10]\nt_end = 0.05\nset = { re = 1000 }\n";
        let s = Study::parse(t).unwrap();
        assert_eq!(Study::parse(&study_text(&s).unwrap()).unwrap(), s);
    }
}
