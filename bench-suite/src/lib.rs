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

pub mod cases;
pub mod cli;
pub mod metrics;
pub mod params;
pub mod reference;
pub mod rng;
pub mod run;
pub mod variants;
