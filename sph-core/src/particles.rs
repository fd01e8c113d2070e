//! Structure-of-arrays particle sets: the fluid set and the wall set share this type.
//!
//! Every field is a `Vec` of equal length. Method-specific state that must survive a
//! reordering (e.g. a cleaning scalar) lives in the named `scalars` / `vectors`, so that
//! [`ParticleSet::permute`] keeps every field consistent.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

/// A vector of `D` components.
pub type Vector<const D: usize> = SVector<f64, D>;

/// A set of particles in structure-of-arrays form.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct ParticleSet<const D: usize> {
    /// Positions.
    pub x: Vec<Vector<D>>,
    /// Velocities (for walls: the prescribed wall velocity).
    pub v: Vec<Vector<D>>,
    /// Densities.
    pub rho: Vec<f64>,
    /// Pressures.
    pub p: Vec<f64>,
    /// Masses.
    pub m: Vec<f64>,
    /// Volumes (m / rho for SPH; the particle volume itself for ALE / FVPM).
    pub vol: Vec<f64>,
    /// Original index at creation, unchanged by reordering (to follow a particle).
    pub id: Vec<u32>,
    /// Extra named scalar fields.
    pub scalars: Vec<(String, Vec<f64>)>,
    /// Extra named vector fields.
    pub vectors: Vec<(String, Vec<Vector<D>>)>,
}

impl<const D: usize> ParticleSet<D> {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether the set has no particle.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// The largest speed `|v|` (0 when empty).
    pub fn max_speed(&self) -> f64 {
        self.v
            .iter()
            .map(|v| v.norm_squared())
            .fold(0.0, f64::max)
            .sqrt()
    }

    /// Appends one particle; extra fields get zeros.
    pub fn push(&mut self, x: Vector<D>, v: Vector<D>, rho: f64, p: f64, m: f64) {
        let id = self.x.len() as u32;
        self.x.push(x);
        self.v.push(v);
        self.rho.push(rho);
        self.p.push(p);
        self.m.push(m);
        self.vol.push(m / rho);
        self.id.push(id);
        for (_, f) in &mut self.scalars {
            f.push(0.0);
        }
        for (_, f) in &mut self.vectors {
            f.push(Vector::zeros());
        }
    }

    /// Adds (or returns the index of) a named scalar field filled with `value`.
    pub fn add_scalar(&mut self, name: &str, value: f64) -> usize {
        if let Some(k) = self.scalar_index(name) {
            return k;
        }
        self.scalars
            .push((name.to_string(), vec![value; self.len()]));
        self.scalars.len() - 1
    }

    /// Adds (or returns the index of) a named vector field filled with zeros.
    pub fn add_vector(&mut self, name: &str) -> usize {
        if let Some(k) = self.vectors.iter().position(|(n, _)| n == name) {
            return k;
        }
        self.vectors
            .push((name.to_string(), vec![Vector::zeros(); self.len()]));
        self.vectors.len() - 1
    }

    /// Index of a named scalar field.
    pub fn scalar_index(&self, name: &str) -> Option<usize> {
        self.scalars.iter().position(|(n, _)| n == name)
    }

    /// A named scalar field.
    pub fn scalar(&self, name: &str) -> Option<&[f64]> {
        self.scalar_index(name)
            .map(|k| self.scalars[k].1.as_slice())
    }

    /// A named scalar field, mutable.
    pub fn scalar_mut(&mut self, name: &str) -> Option<&mut Vec<f64>> {
        self.scalar_index(name).map(move |k| &mut self.scalars[k].1)
    }

    /// A named vector field.
    pub fn vector(&self, name: &str) -> Option<&[Vector<D>]> {
        self.vectors
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, f)| f.as_slice())
    }

    /// Checks that every field has the set's length.
    pub fn is_consistent(&self) -> bool {
        let n = self.len();
        self.v.len() == n
            && self.rho.len() == n
            && self.p.len() == n
            && self.m.len() == n
            && self.vol.len() == n
            && self.id.len() == n
            && self.scalars.iter().all(|(_, f)| f.len() == n)
            && self.vectors.iter().all(|(_, f)| f.len() == n)
    }

    /// Reorders every field so that the new particle `i` is the old particle `perm[i]`.
    /// `perm` may be shorter than the set: the particles it does not list are dropped (the
    /// fluid that left the domain, [`crate::frame::Frame::remove_outflow`]).
    /// `scratch` is reused between calls so that a reordering allocates nothing once warm.
    pub fn permute(&mut self, perm: &[u32], scratch: &mut PermuteScratch<D>) {
        assert!(perm.len() <= self.len(), "permutation longer than the set");
        fn apply<T: Copy + Send + Sync>(field: &mut Vec<T>, perm: &[u32], tmp: &mut Vec<T>) {
            use rayon::prelude::*;
            tmp.clear();
            tmp.reserve(perm.len());
            if perm.len() > 50_000 {
                tmp.par_extend(perm.par_iter().map(|&k| field[k as usize]));
            } else {
                tmp.extend(perm.iter().map(|&k| field[k as usize]));
            }
            std::mem::swap(field, tmp);
        }
        apply(&mut self.x, perm, &mut scratch.vectors);
        apply(&mut self.v, perm, &mut scratch.vectors);
        for (_, f) in &mut self.vectors {
            apply(f, perm, &mut scratch.vectors);
        }
        apply(&mut self.rho, perm, &mut scratch.scalars);
        apply(&mut self.p, perm, &mut scratch.scalars);
        apply(&mut self.m, perm, &mut scratch.scalars);
        apply(&mut self.vol, perm, &mut scratch.scalars);
        for (_, f) in &mut self.scalars {
            apply(f, perm, &mut scratch.scalars);
        }
        apply(&mut self.id, perm, &mut scratch.ids);
    }
}

/// Buffers reused by [`ParticleSet::permute`] and by solvers that reorder their own arrays.
#[derive(Clone, Debug, Default)]
pub struct PermuteScratch<const D: usize> {
    /// Vector buffer.
    pub vectors: Vec<Vector<D>>,
    /// Scalar buffer.
    pub scalars: Vec<f64>,
    /// Index buffer.
    pub ids: Vec<u32>,
}

/// Reorders a solver-owned field the same way as [`ParticleSet::permute`] (a shorter `perm`
/// drops the particles it does not list).
pub fn permute_field<T: Copy>(field: &mut Vec<T>, perm: &[u32], tmp: &mut Vec<T>) {
    tmp.clear();
    tmp.extend(perm.iter().map(|&k| field[k as usize]));
    std::mem::swap(field, tmp);
}

/// What a particle is, in output and in `Fields`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ParticleKind {
    /// A fluid particle.
    Fluid = 0,
    /// A wall (boundary) particle.
    Wall = 1,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> ParticleSet<2> {
        let mut s = ParticleSet::<2>::new();
        s.add_scalar("psi", 0.0);
        s.add_vector("shift");
        for i in 0..37 {
            let f = i as f64;
            s.push(
                Vector::<2>::new(f, -f),
                Vector::<2>::new(0.5 * f, 2.0),
                1000.0 + f,
                f * f,
                0.1 + f,
            );
            s.scalars[0].1[i] = 3.0 * f;
            s.vectors[0].1[i] = Vector::<2>::new(f, f + 1.0);
        }
        s
    }

    #[test]
    fn permute_and_back_is_identity() {
        let orig = sample();
        let mut s = orig.clone();
        let n = s.len();
        // A scrambled permutation: i -> (7 i + 3) mod n with n prime.
        let perm: Vec<u32> = (0..n).map(|i| ((7 * i + 3) % n) as u32).collect();
        let mut inv = vec![0u32; n];
        for (i, &p) in perm.iter().enumerate() {
            inv[p as usize] = i as u32;
        }
        let mut scratch = PermuteScratch::default();
        s.permute(&perm, &mut scratch);
        assert_ne!(s, orig);
        assert!(s.is_consistent());
        // Fields travel together.
        for i in 0..n {
            let id = s.id[i] as usize;
            assert_eq!(s.x[i], orig.x[id]);
            assert_eq!(s.scalars[0].1[i], orig.scalars[0].1[id]);
            assert_eq!(s.vectors[0].1[i], orig.vectors[0].1[id]);
        }
        s.permute(&inv, &mut scratch);
        assert_eq!(s, orig);
    }
}
