//! bench-suite: the sphbench test cases, the runner that drives a method through one of them,
//! and the command line (DESIGN.md section 4).
//!
//! | module | holds |
//! |---|---|
//! | [`cli`] | the command line (clap) and the `list` text |
//! | [`cases`] | the case registry, the `Case` / `Observer` traits, one file per case |
//! | [`variants`] | the method registry (`wcsph`, `isph`, `sph-ale`, `fvpm`) |
//! | [`run`] | the runner: one case, one variant, one resolution |
//! | [`history`] | the integral quantities of a run over time (`integrals.csv`) and their drifts |
//! | [`watch`] | what a run warns about once: the flow outrunning `u_ref`, the fluid leaving |
//! | [`records`] | what runs leave behind: `RunSummary` (`summary.json`), `RunRecord`, `results.csv` rows |
//! | [`params`] | `--set key=value` case parameters |
//! | [`machine`] | what the machine offers a run (available memory) |
//! | [`metrics`] | relative error norms, RMS, curve interpolation |
//! | [`reference`](mod@reference) | reference tables (`data/*.csv`) |
//! | [`rng`] | a small deterministic random generator for lattice jitter |
//! | [`study`] | studies (TOML): cases x variants x resolutions, `results.csv` |
//! | [`shard`] | a study over several machines: `--shard K/N`, `study.toml`, the merge (`report`) |
//! | [`stress`] | the stability stress tests (CFL sweep, long run, disorder, high Re, tension) |
//! | [`stress_report`] | `stability.csv` and the stress report |
//! | [`report`] | a study's charts, `REPORT.md` and `index.html` |
//! | [`plot`] | charts and particle scatter plots (plotters) |
//! | [`recommend`] | the variant recommendation from a results table |
//!
//! # Layers
//!
//! A module imports only modules of the layers below its own (no import circles):
//!
//! ```text
//! cli                                    the command line
//! shard                                  runs one shard of a study; merges shard folders
//! stress                                 plans and runs the stress tests (uses study's run_one), calls stress_report
//! stress_report                          stability.csv, its tables and plots
//! study                                  plans and runs a study, writes results.csv, calls report
//! report                                 charts, REPORT.md, index.html
//! recommend                              ranks the rows of a results table
//! run                                    the runner (builds a case, drives a variant)
//! variants                               the method registry; which case a variant cannot run
//! cases/                                 the cases: a leaf above the base (imports neither run nor variants)
//! history  watch                         integrals.csv and drifts; run warnings (import no crate module)
//! records                                RunSummary, RunRecord, ResultRow (imports no crate module)
//! params  metrics  reference  rng  plot  machine  the base (import no crate module)
//! ```
//!
//! `run` re-exports `RunSummary`, `read_summary`, `write_summary` and `CURVE_SAMPLES`, and
//! `study` re-exports the `results.csv` items of [`records`], so that their older paths still
//! work.

pub mod cases;
pub mod cli;
pub mod history;
pub mod machine;
pub mod metrics;
pub mod params;
pub mod plot;
pub mod recommend;
pub mod records;
pub mod reference;
pub mod report;
pub mod rng;
pub mod run;
pub mod shard;
pub mod stress;
pub mod stress_report;
pub mod study;
pub mod variants;
pub mod watch;
