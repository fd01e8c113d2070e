//! Shared helpers of the geometry tests: a tiny LCG, jittered lattices, residual norms.
#![allow(dead_code)]

use fvpm::{Domain, InterfaceGeometry, InterfaceVectors, Supports, TopHat};
use sph_core::Vector;

pub type V2 = Vector<2>;

/// Knuth's MMIX linear congruential generator (fixed seed, no dependency).
pub struct Lcg(u64);

impl Lcg {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [-1, 1).
    pub fn symmetric(&mut self) -> f64 {
        2.0 * self.uniform() - 1.0
    }
}

/// Cell-centred `nx x ny` lattice of spacing `dx` from the origin, each point moved by up to
/// `jitter * dx` per axis.
pub fn lattice(nx: usize, ny: usize, dx: f64, jitter: f64, seed: u64) -> Vec<V2> {
    let mut rng = Lcg::new(seed);
    let mut x = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            let p = V2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
            x.push(p + V2::new(rng.symmetric(), rng.symmetric()) * (jitter * dx));
        }
    }
    x
}

/// The box `[0, nx dx] x [0, ny dx]`, periodic or walled on both axes.
pub fn square(nx: usize, ny: usize, dx: f64, periodic: bool) -> Domain<2> {
    Domain::new(
        V2::zeros(),
        V2::new(nx as f64 * dx, ny as f64 * dx),
        [periodic; 2],
    )
    .unwrap()
}

/// Largest `|sum_j beta_ij + beta_i^b + beta_i^f|` over the particles.
pub fn max_residual<const D: usize>(g: &InterfaceVectors<D>) -> f64 {
    (0..g.len())
        .map(|i| g.conservation_residual(i).norm())
        .fold(0.0, f64::max)
}

/// Largest `|a_i - b_i|` over two lists of vectors.
pub fn max_difference(a: &[V2], b: &[V2]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max)
}

/// Largest `|beta_ij|`, the scale residuals are measured against.
pub fn max_beta<const D: usize>(g: &InterfaceVectors<D>) -> f64 {
    g.beta.iter().map(|b| b.norm()).fold(0.0, f64::max)
}

/// Checks `beta_ij == -beta_ji` and `Gamma_ij` of (i, j) == `Gamma_ji` of (j, i), bitwise.
pub fn assert_antisymmetric<const D: usize>(g: &InterfaceVectors<D>) {
    assert!(g.pairs.entries() > 0);
    for e in 0..g.pairs.entries() {
        let m = g.pairs.mirror[e] as usize;
        assert_eq!(g.beta[e], -g.beta[m], "entry {e}");
        assert_eq!(g.gamma[e], g.gamma_rev[m], "entry {e}");
        assert_eq!(g.pairs.mirror[m] as usize, e);
    }
}

/// The exact top-hat geometry of discs of `radius` at `x` in `domain`.
pub fn top_hat(domain: &Domain<2>, x: &[V2], radius: &[f64]) -> InterfaceVectors<2> {
    let mut g = InterfaceVectors::new();
    TopHat::new()
        .compute(domain, Supports { x, radius }, &mut g)
        .unwrap();
    g
}
