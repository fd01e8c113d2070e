//! The FVPM interface geometry: what both methods ([`crate::quadrature`], [`crate::top_hat`])
//! compute, the trait they share, and the particle pair list it is stored on.
//!
//! # Definitions (Hietel, Steiner & Struckmeier 2000; Keck 2002; Nestor, Basa, Lastiwka &
//! Quinlan 2009; Quinlan, Lobovsky & Nestor 2014)
//!
//! Particle i has a compact support function `W_i(x) = W(|x - x_i|, R_i)` of radius `R_i`.
//! With `sigma(x) = sum_k W_k(x)` the partition of unity is `psi_i = W_i / sigma`, and over the
//! fluid domain `Omega`
//!
//! - volume: `V_i = int_Omega psi_i dx`;
//! - interface vectors: `Gamma_ij = int_Omega psi_i grad W_j / sigma dx` (j != i);
//! - inter-particle vectors: `beta_ij = Gamma_ij - Gamma_ji` (antisymmetric);
//! - wall boundary vectors: `beta_i^b = int_{dOmega} psi_i n dS`, n the outward normal.
//!
//! These follow from the pointwise identity (use `sum_j psi_j = 1`)
//! `grad psi_i = grad W_i / sigma - psi_i grad sigma / sigma
//!             = sum_{j != i} (psi_j grad W_i - psi_i grad W_j) / sigma`,
//! so that `-int_Omega grad psi_i = sum_j beta_ij`: weighting a conservation law
//! `u_t + div F = 0` with `psi_i` gives `d(V_i u_i)/dt + sum_j F_ij . beta_ij + F_i^b . beta_i^b
//! = 0`, and the divergence theorem `int_Omega grad psi_i = int_{dOmega} psi_i n dS` gives the
//! geometric conservation law `sum_j beta_ij + beta_i^b = 0` (a uniform flux leaves every
//! particle unchanged). The text of the cited papers was not available to check against
//! (the search corpora held their abstracts and introductions only); the signs and index
//! order above are derived here from the identity and are the ones the tests check.
//!
//! For moving supports (`x_k` moving with velocity `v_k`, `Omega` fixed),
//! `d psi_i / d x_k = psi_i grad W_k / sigma - delta_ik grad W_i / sigma` gives
//! `dV_i/dt = sum_{j != i} (Gamma_ij . v_j - Gamma_ji . v_i)` ([`InterfaceVectors::volume_rate`]).
//!
//! A particle whose support pokes out of the covered region (a free surface, a hole in the
//! particle cloud) has one more boundary vector `beta_i^f`, the integral of `psi_i n` over the
//! edge of the covered region inside `Omega`. The exact top-hat method computes it (the
//! uncovered arcs of the circle of i; it also adds `beta_i^f . v_i` to `dV_i/dt`); the
//! quadrature leaves it zero, so that there a gap shows as a conservation residual.
//!
//! # Storage
//!
//! A pair interacts when `|x_i - x_j| < R_i + R_j`. [`PairList`] holds, per particle, the
//! range of its neighbours (CSR: `offsets[i]..offsets[i + 1]`), sorted by index, each entry
//! with the minimum-image displacement `r_ij = x_i - x_j` (the sign of
//! [`CellList::fold_neighbours`]) and the index of its mirror entry (j, i). [`InterfaceVectors`]
//! stores per entry `Gamma_ij`, `Gamma_ji` and `beta_ij`; `beta_ij = -beta_ji` holds to the
//! last bit because both are formed from the same two numbers.

use crate::domain::Domain;
use crate::rows::{leaf_count, par_rows, PerEntry};
use sph_core::neighbours::{par_gather, GridError};
use sph_core::{CellList, GridSpec, Vector};
use std::ops::Range;
use thiserror::Error;

/// Errors of the geometry computation.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum GeometryError {
    /// The neighbour grid could not be set up (box, period too short for the supports).
    #[error(transparent)]
    Grid(#[from] GridError),
    /// Positions and radii differ in length.
    #[error("{positions} positions but {radii} radii")]
    LengthMismatch {
        /// Number of positions.
        positions: usize,
        /// Number of radii.
        radii: usize,
    },
    /// A support radius is not positive and finite.
    #[error("particle {particle} has support radius {radius}")]
    BadRadius {
        /// Particle index.
        particle: usize,
        /// Its radius.
        radius: f64,
    },
    /// A particle lies outside the box on a walled axis (or is not finite).
    #[error("particle {particle} at {position:?} is outside the domain")]
    OutsideDomain {
        /// Particle index.
        particle: usize,
        /// Its position.
        position: Vec<f64>,
    },
    /// A support meets more obstacle faces than [`FACES_PER_SUPPORT`].
    #[error("the support of particle {particle} meets more than {FACES_PER_SUPPORT} obstacle faces: obstacles closer together than a support")]
    TooManyFaces {
        /// Particle index.
        particle: usize,
    },
    /// The geometry method cannot cut supports by obstacles.
    #[error("the {method} geometry takes no obstacles; use geometry=quadrature")]
    NoObstacles {
        /// The method's name.
        method: &'static str,
    },
    /// Two particles with the same centre and radius: their supports coincide and the
    /// top-hat partition of unity is not defined on the common circle.
    #[error("particles {first} and {second} have coincident supports")]
    Coincident {
        /// One particle.
        first: usize,
        /// The other.
        second: usize,
    },
}

/// The particle supports the geometry is computed for: centres and radii.
#[derive(Clone, Copy, Debug)]
pub struct Supports<'a, const D: usize> {
    /// Centres `x_i`, inside the box on every axis (wrap periodic positions first: the cell
    /// search misses the pairs of a centre outside the period).
    pub x: &'a [Vector<D>],
    /// Support radii `R_i`.
    pub radius: &'a [f64],
}

impl<const D: usize> Supports<'_, D> {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }
    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
    /// Checks lengths, radii and that every centre is inside the box (the period on periodic
    /// axes).
    pub fn validate(&self, domain: &Domain<D>) -> Result<(), GeometryError> {
        if self.x.len() != self.radius.len() {
            return Err(GeometryError::LengthMismatch {
                positions: self.x.len(),
                radii: self.radius.len(),
            });
        }
        for (i, &r) in self.radius.iter().enumerate() {
            if !(r > 0.0) || !r.is_finite() {
                return Err(GeometryError::BadRadius {
                    particle: i,
                    radius: r,
                });
            }
        }
        for (i, x) in self.x.iter().enumerate() {
            if !x.iter().all(|c| c.is_finite())
                || !domain.contains_wrapped(x)
                || domain.obstacle_holding(x).is_some()
            {
                return Err(GeometryError::OutsideDomain {
                    particle: i,
                    position: x.iter().copied().collect(),
                });
            }
        }
        Ok(())
    }
    /// The largest radius (0 when empty).
    pub fn max_radius(&self) -> f64 {
        self.radius.iter().fold(0.0, |m, &r| m.max(r))
    }
}

/// The interacting pairs, per particle (CSR), each with its displacement and mirror entry.
#[derive(Clone, Debug, Default)]
pub struct PairList<const D: usize> {
    /// Row starts: the entries of particle i are `offsets[i]..offsets[i + 1]`.
    pub offsets: Vec<usize>,
    /// Neighbour index j of each entry (ascending within a row).
    pub neighbour: Vec<u32>,
    /// Minimum-image displacement `r_ij = x_i - x_j` of each entry.
    pub r_ij: Vec<Vector<D>>,
    /// Index of the entry (j, i) that mirrors each entry (i, j).
    pub mirror: Vec<u32>,
    list: Option<CellList<D>>,
    counts: Vec<usize>,
    sort_scratch: Vec<Vec<(u32, Vector<D>)>>,
}

impl<const D: usize> PairList<D> {
    /// An empty list.
    pub fn new() -> Self {
        Self {
            offsets: Vec::new(),
            neighbour: Vec::new(),
            r_ij: Vec::new(),
            mirror: Vec::new(),
            list: None,
            counts: Vec::new(),
            sort_scratch: Vec::new(),
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }
    /// Whether the list has no particles.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Number of directed entries (twice the number of pairs).
    pub fn entries(&self) -> usize {
        self.neighbour.len()
    }
    /// The entries of particle i.
    pub fn row(&self, i: usize) -> Range<usize> {
        self.offsets[i]..self.offsets[i + 1]
    }

    /// Finds every pair with `|x_i - x_j| < R_i + R_j` (minimum image on periodic axes), on a
    /// cell list with a query radius of `2 R_max`. Buffers are reused between calls; the grid
    /// is rebuilt only when the box or the largest radius changes.
    pub fn build(&mut self, domain: &Domain<D>, s: Supports<'_, D>) -> Result<(), GeometryError> {
        s.validate(domain)?;
        let n = s.len();
        if n == 0 {
            self.offsets.clear();
            self.offsets.push(0);
            self.neighbour.clear();
            self.r_ij.clear();
            self.mirror.clear();
            return Ok(());
        }
        let reach = 2.0 * s.max_radius();
        // Queried a little wider than the largest criterion: the criterion itself is tested
        // on the symmetric displacement below.
        let query = reach * (1.0 + 1e-9);
        let spec_ok = self.list.as_ref().is_some_and(|l| {
            let spec: &GridSpec<D> = l.spec();
            spec.max_radius() >= query
                && spec.max_radius() <= 1.5 * reach
                && spec.origin() == domain.min()
                && spec.length() == domain.length()
                && spec.periodic() == domain.periodic()
        });
        if !spec_ok {
            // Cells 10% larger than needed so that a slowly growing R_max does not rebuild.
            let spec = domain.grid_spec(1.1 * reach.max(f64::MIN_POSITIVE))?;
            self.list = Some(CellList::new(spec));
        }
        let list = self.list.as_mut().expect("cell list");
        list.build(s.x);
        let list = &*list;
        // Every pair criterion R_i + R_j is within 2 R_max, which the grid answers.
        let spec = list.spec();
        // `x_i - x_j` by the minimum image, the exact negation of `x_j - x_i`, so that the
        // criterion holds for both or neither orientation of a pair at its edge.
        let offset = |i: usize, j: usize| spec.displacement(&s.x[i], &s.x[j]);

        // Pass 1: counts.
        self.counts.clear();
        self.counts.resize(n, 0);
        par_gather(&mut self.counts, |i, c| {
            let (xi, ri) = (s.x[i], s.radius[i]);
            *c = list.fold_neighbours(&xi, s.x, query, 0usize, |acc, j, _d, _r| {
                acc + usize::from(j != i && offset(i, j).norm() < ri + s.radius[j])
            });
        });
        self.offsets.clear();
        self.offsets.push(0);
        let mut total = 0;
        for &c in &self.counts {
            total += c;
            self.offsets.push(total);
        }
        assert!(total < u32::MAX as usize, "too many pairs");

        // Pass 2: fill each row, sorted by neighbour index.
        self.neighbour.resize(total, 0);
        self.r_ij.resize(total, Vector::<D>::zeros());
        self.sort_scratch.resize_with(leaf_count(n), Vec::new);
        par_rows(
            &self.offsets,
            (PerEntry(&mut self.neighbour), PerEntry(&mut self.r_ij)),
            &mut self.sort_scratch,
            &|i, (PerEntry(nb), PerEntry(rij)), tmp: &mut Vec<(u32, Vector<D>)>| {
                tmp.clear();
                let (xi, ri) = (s.x[i], s.radius[i]);
                list.for_each_neighbour(&xi, s.x, query, |j, _d, _r| {
                    if j != i {
                        let d = offset(i, j);
                        if d.norm() < ri + s.radius[j] {
                            tmp.push((j as u32, d));
                        }
                    }
                });
                tmp.sort_unstable_by_key(|e| e.0);
                for (k, (j, d)) in tmp.iter().enumerate() {
                    nb[k] = *j;
                    rij[k] = *d;
                }
            },
        );

        // Pass 3: mirrors by binary search in the neighbour's row.
        self.mirror.resize(total, 0);
        let (offsets, neighbour) = (&self.offsets, &self.neighbour);
        let mut no_scratch = vec![(); leaf_count(n)];
        par_rows(
            offsets,
            PerEntry(&mut self.mirror),
            &mut no_scratch,
            &|i, PerEntry(m), _: &mut ()| {
                for (k, e) in (offsets[i]..offsets[i + 1]).enumerate() {
                    let j = neighbour[e] as usize;
                    let row = &neighbour[offsets[j]..offsets[j + 1]];
                    let pos = row
                        .binary_search(&(i as u32))
                        .expect("the pair criterion is symmetric");
                    m[k] = (offsets[j] + pos) as u32;
                }
            },
        );
        Ok(())
    }
}

/// The FVPM geometry of a particle set, structure of arrays (see the module doc).
#[derive(Clone, Debug, Default)]
pub struct InterfaceVectors<const D: usize> {
    /// The interacting pairs the per-entry arrays refer to.
    pub pairs: PairList<D>,
    /// Volume `V_i` per particle.
    pub volume: Vec<f64>,
    /// `Gamma_ij` per entry (i, j).
    pub gamma: Vec<Vector<D>>,
    /// `Gamma_ji` per entry (i, j).
    pub gamma_rev: Vec<Vector<D>>,
    /// `beta_ij = Gamma_ij - Gamma_ji` per entry (i, j).
    pub beta: Vec<Vector<D>>,
    /// Wall boundary vector `beta_i^b` per particle.
    pub beta_wall: Vec<Vector<D>>,
    /// Free-surface boundary vector `beta_i^f` per particle (zero where the support is
    /// covered; the quadrature leaves it zero).
    pub beta_free: Vec<Vector<D>>,
    /// Per particle, the obstacle faces its support meets and `int psi_i dS` over each
    /// (empty when the domain has no obstacles).
    pub obstacle: Vec<FaceAreas>,
    /// Per particle, the boundary vector of the obstacle faces, `sum_f int psi_i n_f dS`
    /// (empty when the domain has no obstacles).
    pub beta_obstacle: Vec<Vector<D>>,
}

/// The most obstacle faces one support may meet (a support at a box's corner meets three in
/// 3D; more means obstacles closer together than a support).
pub const FACES_PER_SUPPORT: usize = 6;

/// The obstacle faces one support meets: the index of each face in
/// [`Domain::obstacle_faces`] and `int psi_i dS` over it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FaceAreas {
    len: u8,
    face: [u32; FACES_PER_SUPPORT],
    area: [f64; FACES_PER_SUPPORT],
}

impl FaceAreas {
    /// Adds a face; false when [`FACES_PER_SUPPORT`] are held already.
    #[inline(always)]
    pub fn push(&mut self, face: usize, area: f64) -> bool {
        let n = usize::from(self.len);
        if n == FACES_PER_SUPPORT {
            return false;
        }
        self.face[n] = face as u32;
        self.area[n] = area;
        self.len += 1;
        true
    }
    /// The faces and their areas `int psi_i dS`.
    #[inline(always)]
    pub fn iter(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        (0..usize::from(self.len)).map(|k| (self.face[k] as usize, self.area[k]))
    }
}

impl<const D: usize> InterfaceVectors<D> {
    /// An empty result.
    pub fn new() -> Self {
        Self {
            pairs: PairList::new(),
            ..Default::default()
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.volume.len()
    }
    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.volume.is_empty()
    }

    /// Resizes the per-particle and per-entry arrays to the current pair list.
    pub(crate) fn resize_to_pairs(&mut self) {
        let n = self.pairs.len();
        let m = self.pairs.entries();
        let z = Vector::<D>::zeros();
        self.volume.resize(n, 0.0);
        self.beta_wall.resize(n, z);
        self.beta_free.resize(n, z);
        self.obstacle.clear();
        self.beta_obstacle.clear();
        self.gamma.resize(m, z);
        self.gamma_rev.resize(m, z);
        self.beta.resize(m, z);
    }

    /// Sizes the per-particle obstacle arrays (emptied for a domain without obstacles).
    pub(crate) fn resize_obstacles(&mut self, obstacles: bool) {
        let n = if obstacles { self.pairs.len() } else { 0 };
        self.obstacle.resize(n, FaceAreas::default());
        self.beta_obstacle.resize(n, Vector::<D>::zeros());
    }

    /// The boundary vector of the walls, `beta_i^b`: the box faces' and the obstacles'.
    #[inline(always)]
    pub fn boundary(&self, i: usize) -> Vector<D> {
        match self.beta_obstacle.get(i) {
            Some(b) => self.beta_wall[i] + b,
            None => self.beta_wall[i],
        }
    }

    /// `sum_j beta_ij + beta_i^b + beta_i^f`: zero by the geometric conservation law.
    pub fn conservation_residual(&self, i: usize) -> Vector<D> {
        let sum = self.beta[self.pairs.row(i)]
            .iter()
            .fold(Vector::<D>::zeros(), |a, b| a + b);
        sum + self.boundary(i) + self.beta_free[i]
    }

    /// `dV_i/dt = sum_j (Gamma_ij . v_j - Gamma_ji . v_i) + beta_i^f . v_i` for particle
    /// velocities `v`, into `out`.
    pub fn volume_rate(&self, v: &[Vector<D>], out: &mut [f64]) {
        assert_eq!(v.len(), self.len());
        assert_eq!(out.len(), self.len());
        par_gather(out, |i, o| {
            let vi = v[i];
            let mut rate = self.beta_free[i].dot(&vi);
            for e in self.pairs.row(i) {
                let j = self.pairs.neighbour[e] as usize;
                rate += self.gamma[e].dot(&v[j]) - self.gamma_rev[e].dot(&vi);
            }
            *o = rate;
        });
    }
}

/// A way of computing the FVPM geometry (numerical quadrature, exact top-hat).
pub trait InterfaceGeometry<const D: usize> {
    /// A short name for reports.
    fn name(&self) -> &'static str;
    /// Whether [`InterfaceGeometry::compute`] computes the volumes (on unless switched off;
    /// a method that switches them off finds NaN there). A solver that integrates the
    /// volumes needs them at the start only.
    fn set_volumes(&mut self, _on: bool) {}
    /// Computes pairs, volumes, interface and boundary vectors of `supports` in `domain`
    /// into `out`, reusing its buffers.
    fn compute(
        &mut self,
        domain: &Domain<D>,
        supports: Supports<'_, D>,
        out: &mut InterfaceVectors<D>,
    ) -> Result<(), GeometryError>;
}

/// Finalises the per-entry arrays from one raw vector per entry, `raw_fwd[e]` an estimate
/// of `Gamma_ij` and `raw_rev[e]` one of `Gamma_ji` for e = (i, j): `Gamma_ij` is the mean
/// of `raw_fwd[e]` and `raw_rev[mirror(e)]` (both estimates of the same integral), and
/// `beta_ij = Gamma_ij - Gamma_ji`. The result is bitwise antisymmetric.
pub(crate) fn finish_pairs<const D: usize>(
    pairs: &PairList<D>,
    raw_fwd: &[Vector<D>],
    raw_rev: &[Vector<D>],
    gamma: &mut [Vector<D>],
    gamma_rev: &mut [Vector<D>],
    beta: &mut [Vector<D>],
) {
    let mut none = vec![(); leaf_count(pairs.len())];
    par_rows(
        &pairs.offsets,
        (PerEntry(gamma), (PerEntry(gamma_rev), PerEntry(beta))),
        &mut none,
        &|i, (PerEntry(g), (PerEntry(gr), PerEntry(b))), _: &mut ()| {
            for (k, e) in pairs.row(i).enumerate() {
                let m = pairs.mirror[e] as usize;
                // x + y == y + x exactly, so entry m gets the same two numbers swapped.
                let fwd = (raw_fwd[e] + raw_rev[m]) * 0.5;
                let rev = (raw_rev[e] + raw_fwd[m]) * 0.5;
                g[k] = fwd;
                gr[k] = rev;
                b[k] = fwd - rev;
            }
        },
    );
}
