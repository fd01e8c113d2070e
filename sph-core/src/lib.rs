//! sph-core: what every particle method of sphbench shares.
//!
//! | module | holds |
//! |---|---|
//! | [`kernel`] | smoothing kernels (cubic, quintic, Wendland C2/C4), 1D/2D/3D |
//! | [`particles`] | structure-of-arrays particle sets and their reordering |
//! | [`neighbours`] | cell-linked lists, periodic minimum image, Verlet skin, parallel gather |
//! | [`pairs`] | symmetric pair sweeps: each pair evaluated once for both particles, in parallel and deterministic |
//! | [`samples`] | small reference scenes for unit tests and benchmarks |
//! | [`sensors`] | wall pressure sensors and height gauges |
//! | [`scene`] | scenes: domain, particles, walls, physics switches |
//! | [`boundary`] | wall particles: Adami pressure extrapolation, no-slip / free-slip |
//! | [`geometry`] | lattice fills (box, sphere, polygon), wall layers |
//! | [`operators`] | kernel sums, renormalised gradients |
//! | [`eos`] | Tait and linear equations of state |
//! | [`reconstruction`] | MUSCL reconstruction along a pair with slope limiters (minmod, van Leer, van Albada) |
//! | [`riemann`] | Riemann solvers of the barotropic Euler equations (exact, acoustic, HLL, Rusanov) for the flux methods |
//! | [`time`] | time-step limits and integrators |
//! | [`conservative`] | the Runge-Kutta stages of the conservative methods (volume, mass, momentum) |
//! | [`diagnostics`] | energies, momenta, blow-up detection |
//! | [`io`] | CSV, VTK (.vtp), checkpoints |
//! | [`options`] | method options declared once (`OptionSpec`, `Choice`) and the `--opt` map |
//! | [`solver`] | the `Solver` trait, errors, timings |
//! | [`frame`] | the solver frame: particles, cell lists, clock, checkpoint, probes; a method implements [`frame::Method`] and gets [`Solver`] |
//! | [`terms`] | per-pair physics terms shared by the methods (viscosity, shifting, gradients, free surface, wall normals) |

// `!(x > 0.0)` is deliberate throughout: it is true for NaN as well.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod boundary;
pub mod conservative;
pub mod diagnostics;
pub mod eos;
pub mod frame;
pub mod geometry;
pub mod io;
pub mod kernel;
pub mod neighbours;
pub mod operators;
pub mod options;
pub mod pairs;
pub mod particles;
pub mod reconstruction;
pub mod riemann;
pub mod samples;
pub mod scene;
pub mod sensors;
pub mod solver;
pub mod terms;
pub mod time;

pub use kernel::{Kernel, KernelChoice, KernelShape};
pub use neighbours::{CellList, GridSpec};
pub use options::{Choice, OptionMap, OptionSpec};
pub use particles::{ParticleKind, ParticleSet, Vector};
pub use scene::{Physics, Scene};
pub use solver::{Fields, Solver, SolverError, StepInfo, Timings};
