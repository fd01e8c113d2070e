//! bench-suite: the sphbench test cases, the runner that drives a method through one of them,
//! and the command line (DESIGN.md section 4).
//!
//! | module | holds |
//! |---|---|
//! | [`cli`] | the command line (clap) and the `list` text |
//! | [`cases`] | the case registry, the `Case` / `Observer` traits, one file per case |
//! | [`variants`] | the method registry (`wcsph`, `isph`, `sph-ale`, `fvpm`) |
//! | [`run`] | the runner: one case, one variant, one resolution; its `RunSummary` |
//! | [`params`] | `--set key=value` case parameters |
//! | [`metrics`] | relative error norms, RMS, curve interpolation |
//! | [`reference`](mod@reference) | reference tables (`data/*.csv`) |
//! | [`rng`] | a small deterministic random generator for lattice jitter |
//! | [`study`] | studies (TOML): cases x variants x resolutions, `results.csv` |
//! | [`report`] | a study's charts, `REPORT.md` and `index.html` |
//! | [`plot`] | charts and particle scatter plots (plotters) |
//! | [`recommend`] | the variant recommendation from a results table |

pub mod cases;
pub mod cli;
pub mod metrics;
pub mod params;
pub mod plot;
pub mod recommend;
pub mod reference;
pub mod report;
pub mod rng;
pub mod run;
pub mod study;
pub mod variants;
