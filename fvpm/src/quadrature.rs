//! FVPM geometry by numerical quadrature, for any smooth support function and any dimension
//! (the approach of Hietel, Steiner & Struckmeier 2000 and of Nestor, Basa, Lastiwka &
//! Quinlan 2009, who integrate over each particle's support numerically).
//!
//! The quadrature points are the cell centres of one regular lattice over the box: on each
//! axis `n_a = ceil(L_a / (R_min / resolution))` cells of width `h_a = L_a / n_a`, so the cells
//! tile the box exactly (walls lie on cell faces) and, on periodic axes, the lattice is
//! invariant under a shift by the period. The walls are tiled by the same lattice's face
//! centres. Particle i sums over the points inside its support, and at each point x
//! evaluates `W_k(x)` and `grad W_k(x)` for itself and its neighbours (every k whose support
//! can reach x), `sigma(x)`, and adds to
//!
//! - `V_i` the term `w psi_i`,
//! - the entry (i, j) both `w psi_i grad W_j / sigma` (its estimate of `Gamma_ij`) and
//!   `w psi_j grad W_i / sigma` (its estimate of `Gamma_ji`),
//! - `beta_i^b` the face term `w_f psi_i n` on the wall points inside its support.
//!
//! Obstacles (fixed boxes in the domain, [`Domain::obstacles`]) cut the lattice: on each axis
//! the box is split at the obstacles' faces into segments, each tiled by its own uniform
//! cells, so that an obstacle is a block of whole cells, which hold no point, and its faces
//! in the fluid are tiled by cell faces, whose centres give `int psi_i dS` per face
//! (`InterfaceVectors::obstacle`); the part of a box wall an obstacle stands on is no face.
//! A cell's measure is then its own (the product of its widths). Without obstacles the
//! lattice is uniform and every cell weight is exactly one.
//!
//! Particles i and j visit the same points of their common support, so their two estimates
//! of `Gamma_ij` differ by round-off only (sigma is summed in another order); the stored
//! `Gamma_ij` is their mean, which makes `beta_ij = -beta_ji` exact. Since `sum_i psi_i = 1`
//! at every point, `sum_i V_i` is the lattice's measure of the covered part of the box to
//! round-off. The conservation law `sum_j beta_ij + beta_i^b + beta_i^f = 0` holds up to the
//! quadrature error of `int grad psi_i` and of the boundary integrals, which falls as the
//! lattice is refined (the tests measure it).
//!
//! The free-surface vector (on request, [`Quadrature::with_free_surface`]): where the support
//! of i reaches beyond every other support, `psi_i = W_i / sigma = 1` up to the edge of its
//! own support and drops to 0 there, so `beta_i^f` is the integral of the outward normal over
//! the part of the sphere `|x - x_i| = R_i` that lies in `Omega` and in no other support. It
//! depends on the union of the supports only, not on the support function: the exact top-hat
//! geometry ([`crate::top_hat`]) computes the same vector from its arcs, which the tests
//! compare against. The sphere is sampled by a symmetric rule ([`SphereRule`]: the circle in
//! equal arcs, the sphere in bands of equal height cut into nearly square cells of equal area)
//! at an angular step of `1 / resolution`, so that its spacing on the smallest support matches
//! the lattice's; a point counts where no neighbour's support holds it and it lies in `Omega`
//! ([`FreeSurface::Arcs`]).
//!
//! Near the edge of the covered region the volume sums are the weak part: where two supports
//! meet close to both their rims, `psi_i grad W_j / sigma` grows like the inverse distance to
//! the rim, and the lattice sums of `Gamma_ij` converge slowly there. A blob with free
//! surfaces keeps a conservation residual of 0.48, 0.15 and 0.056 of the largest `|beta|`
//! at resolutions 4, 16 and 64 (the arcs themselves are within 0.22, 0.045 and 0.016 of the
//! exact ones), all of it at the particles whose supports reach the surface: the covered ones
//! of the same blob keep 2.2e-2, 7.7e-6 and 2.4e-8 (a walled box the supports cover:
//! 1.5e-2, 3.1e-3 and 7.4e-4 at 4, 8 and 16). A residual is a force on a uniform state
//! (`p + potential` is uniform at rest): the tank at rest (hydrostatic-3d N = 6) blew up at
//! t = 0.60 s with the arcs. So the method takes [`FreeSurface::Closed`]: where a support
//! reaches the free surface, `beta_i^f` is the vector that closes the law,
//! `-(sum_j beta_ij + beta_i^b)` (the arcs' error moved into the free-surface vector, the
//! law exact there), and the same tank stays at rest.
//!
//! The volume of a particle that reaches the free surface has a second weak part: where no
//! other support holds a point, `psi_i` is 1 up to the sphere `|x - x_i| = R_i` and 0 beyond,
//! so a lattice sum counts whole cells and the volume jumps by a cell each time the sphere
//! crosses a lattice point; a moving cloud takes its density from these volumes at every
//! step, and the jumps became pressure noise of a few per cent a step (a 2D dam break with
//! the quadrature blew up at t = 0.044 s). With the free-surface vectors on, such a
//! particle (one whose sphere has an uncovered point) counts each point that no other
//! support holds by the share of its cell inside the sphere: a linear ramp over the cell's
//! width along the radius, `clamp(1/2 + (R_i - r) / w, 0, 1)` with
//! `w = sum_a |n_a| h_a`, out to half the widest cell beyond the sphere. Its volume then
//! moves continuously with it (the tests measure the second difference of the volume along
//! a path), and the covered particles are summed as before.
//!
//! Cost per particle: (points in a support) x (neighbours + 1) kernel evaluations, with
//! about `pi resolution^2 (R_i / R_min)^2` points in 2D; the free-surface rule adds, per
//! sphere point, a distance test against the neighbours until one holds it.

use crate::domain::Domain;
use crate::interface::{
    finish_pairs, FaceAreas, GeometryError, InterfaceGeometry, InterfaceVectors, PairList, Supports,
};
use crate::rows::{leaf_count, par_rows, PerEntry, PerRow};
use crate::support::SupportShape;
use sph_core::Vector;

/// The quadrature lattice: cell centres `origin + (k + 1/2) step`, uniform on each axis; in
/// a domain with obstacles, each axis is cut at the obstacles' faces into segments, each
/// tiled by its own uniform cells (`centre` and `width` tabulated), so that the obstacles'
/// faces lie on cell faces too and every cell is wholly fluid or wholly solid.
#[derive(Clone, Debug)]
struct Lattice<const D: usize> {
    origin: Vector<D>,
    step: Vector<D>,
    cells: [i64; D],
    periodic: [bool; D],
    /// Per axis the cell centres of a cut lattice (empty: uniform).
    centre: [Vec<f64>; D],
    /// Per axis the cell widths of a cut lattice.
    width: [Vec<f64>; D],
    /// Per obstacle its cells, `[first, last]` per axis.
    solid: Vec<[(i64, i64); D]>,
    /// The largest cell width on each axis.
    widest: Vector<D>,
}

impl<const D: usize> Lattice<D> {
    fn new(domain: &Domain<D>, target_step: f64) -> Self {
        let len = domain.length();
        let mut cells = [1i64; D];
        let mut step = Vector::<D>::zeros();
        for a in 0..D {
            cells[a] = ((len[a] / target_step).ceil() as i64).max(1);
            step[a] = len[a] / cells[a] as f64;
        }
        let mut lattice = Self {
            origin: domain.min(),
            step,
            cells,
            periodic: domain.periodic(),
            centre: std::array::from_fn(|_| Vec::new()),
            width: std::array::from_fn(|_| Vec::new()),
            solid: Vec::new(),
            widest: step,
        };
        if domain.obstacles().is_empty() {
            return lattice;
        }
        let tie = domain.tie();
        for a in 0..D {
            let (lo, hi) = (domain.min()[a], domain.max()[a]);
            let mut cuts: Vec<f64> = domain
                .obstacles()
                .iter()
                .flat_map(|o| [o.min[a], o.max[a]])
                .filter(|&c| c > lo + tie && c < hi - tie)
                .collect();
            cuts.push(lo);
            cuts.push(hi);
            cuts.sort_by(f64::total_cmp);
            cuts.dedup_by(|q, p| *q - *p <= tie);
            for w in cuts.windows(2) {
                let n = (((w[1] - w[0]) / target_step).ceil() as i64).max(1);
                let h = (w[1] - w[0]) / n as f64;
                for k in 0..n {
                    lattice.centre[a].push(w[0] + (k as f64 + 0.5) * h);
                    lattice.width[a].push(h);
                }
            }
            lattice.cells[a] = lattice.centre[a].len() as i64;
        }
        lattice.widest =
            Vector::<D>::from_fn(|a, _| lattice.width[a].iter().fold(0.0, |m: f64, &w| m.max(w)));
        lattice.solid = domain
            .obstacles()
            .iter()
            .map(|o| std::array::from_fn(|a| lattice.range(a, o.min[a], o.max[a])))
            .collect();
        lattice
    }

    #[inline(always)]
    fn is_cut(&self) -> bool {
        !self.centre[0].is_empty()
    }

    /// Cell indices on `axis` whose centres lie in `(lo, hi)`, clamped to the box on walled axes.
    fn range(&self, axis: usize, lo: f64, hi: f64) -> (i64, i64) {
        if self.is_cut() {
            let c = &self.centre[axis];
            let first = c.partition_point(|&x| x < lo) as i64;
            let last = c.partition_point(|&x| x <= hi) as i64 - 1;
            return (first, last);
        }
        let t = |c: f64| (c - self.origin[axis]) / self.step[axis] - 0.5;
        let mut first = t(lo).ceil() as i64;
        let mut last = t(hi).floor() as i64;
        if !self.periodic[axis] {
            first = first.max(0);
            last = last.min(self.cells[axis] - 1);
        }
        (first, last)
    }

    #[inline(always)]
    fn coordinate(&self, axis: usize, k: i64) -> f64 {
        if self.is_cut() {
            self.centre[axis][k as usize]
        } else {
            self.origin[axis] + (k as f64 + 0.5) * self.step[axis]
        }
    }

    /// The measure every cell of a uniform lattice has (1 on a cut lattice, whose cells carry
    /// their own, [`Lattice::weight`]).
    fn cell_measure(&self) -> f64 {
        if self.is_cut() {
            1.0
        } else {
            self.step.iter().product()
        }
    }

    /// The measure of cell `k` over [`Lattice::cell_measure`] (1 on a uniform lattice).
    #[inline(always)]
    fn weight(&self, k: &[i64; D]) -> f64 {
        if self.is_cut() {
            (0..D).map(|a| self.width[a][k[a] as usize]).product()
        } else {
            1.0
        }
    }

    /// The measure of a cell face normal to `axis` on a uniform lattice (1 on a cut one).
    fn face_measure(&self, axis: usize) -> f64 {
        if self.is_cut() {
            1.0
        } else {
            self.cell_measure() / self.step[axis]
        }
    }

    /// The measure of the face normal to `axis` of cell `k` over [`Lattice::face_measure`].
    #[inline(always)]
    fn face_weight(&self, axis: usize, k: &[i64; D]) -> f64 {
        if self.is_cut() {
            (0..D)
                .filter(|&b| b != axis)
                .map(|b| self.width[b][k[b] as usize])
                .product()
        } else {
            1.0
        }
    }

    /// The width of cell `k` on `axis`.
    #[inline(always)]
    fn width(&self, axis: usize, k: i64) -> f64 {
        if self.is_cut() {
            self.width[axis][k as usize]
        } else {
            self.step[axis]
        }
    }

    /// Whether cell `k`, on every axis but `skip` (`D`: none), lies in obstacle `o`'s cells.
    #[inline(always)]
    fn in_solid(&self, o: usize, k: &[i64; D], skip: usize) -> bool {
        let s = &self.solid[o];
        (0..D).all(|a| a == skip || (k[a] >= s[a].0 && k[a] <= s[a].1))
    }
}

/// Calls `f(index)` for every index in the box `first..=last` (empty when any last < first).
fn for_each_index<const D: usize, F: FnMut(&[i64; D])>(first: [i64; D], last: [i64; D], mut f: F) {
    if (0..D).any(|a| last[a] < first[a]) {
        return;
    }
    let mut k = first;
    loop {
        f(&k);
        let mut a = 0;
        loop {
            if a == D {
                return;
            }
            if k[a] < last[a] {
                k[a] += 1;
                break;
            }
            k[a] = first[a];
            a += 1;
        }
    }
}

/// Per-leaf scratch: the supports around one particle (itself first) and their values at
/// one point.
#[derive(Clone, Debug)]
struct Scratch<T, const D: usize> {
    /// `x_k - x_i` of the particle itself (zero) and of each neighbour.
    offset: Vec<Vector<D>>,
    scaled: Vec<T>,
    radius2: Vec<f64>,
    w: Vec<f64>,
    g: Vec<Vector<D>>,
    /// The supports that reach the current lattice line (the particle itself first).
    active: Vec<usize>,
    /// The obstacles whose cells meet the support's.
    near: Vec<usize>,
    /// The cells on the current line that an obstacle holds, `[first, last]` on axis 0.
    blocked: Vec<(i64, i64)>,
}

/// A support is left out of a lattice line or a face's disc when its squared distance to it
/// passes its squared radius by this factor: far beyond round-off, so that it holds no point.
const REACH_MARGIN: f64 = 1.0 + 1e-9;

impl<T, const D: usize> Default for Scratch<T, D> {
    fn default() -> Self {
        Self {
            offset: Vec::new(),
            scaled: Vec::new(),
            radius2: Vec::new(),
            w: Vec::new(),
            g: Vec::new(),
            active: Vec::new(),
            near: Vec::new(),
            blocked: Vec::new(),
        }
    }
}

impl<T: Copy, const D: usize> Scratch<T, D> {
    /// Evaluates the supports `some` (in increasing order; the others hold no point here) at
    /// `q` (relative to the particle) into `w` and `g`, and returns sigma: the other values
    /// are left as they are, sigma adds the same non-zero terms in the same order as a sum
    /// over all.
    #[inline(always)]
    fn evaluate<S: SupportShape<D, Scaled = T>>(&mut self, q: &Vector<D>, some: &[usize]) -> f64 {
        let mut sigma = 0.0;
        for &k in some {
            let rel = q - self.offset[k];
            let r2 = rel.norm_squared();
            let (w, g) = if r2 < self.radius2[k] {
                let (w, f) = S::value_and_factor(&self.scaled[k], r2.sqrt());
                (w, rel * f)
            } else {
                (0.0, Vector::<D>::zeros())
            };
            self.w[k] = w;
            self.g[k] = g;
            sigma += w;
        }
        sigma
    }
}

/// A quadrature rule on the unit sphere of dimension `D` (the circle in 2D, the two points
/// +-1 in 1D): unit directions with weights that add up to the sphere's measure. Every
/// direction comes with its opposite and the same weight, so that the rule integrates the
/// normal over the whole sphere to zero exactly.
#[derive(Clone, Debug)]
pub struct SphereRule<const D: usize> {
    points: Vec<(Vector<D>, f64)>,
}

impl<const D: usize> SphereRule<D> {
    /// The rule at angular step `step` (radians): in 2D `ceil(2 pi / step)` (made even) equal
    /// arcs; in 3D `ceil(2 / step)` (even) bands of equal height in `z`, each cut into
    /// `ceil(2 pi sqrt(1 - z^2) / step)` cells of equal longitude, so that every cell of a band
    /// has the same area and the bands have equal areas (Archimedes).
    pub fn new(step: f64) -> Self {
        assert!(step > 0.0 && step.is_finite(), "sphere rule step {step}");
        let mut points = Vec::new();
        let mut pair = |n: Vector<D>, w: f64| {
            points.push((n, w));
            points.push((-n, w));
        };
        match D {
            1 => pair(Vector::<D>::from_fn(|_, _| 1.0), 1.0),
            2 => {
                let half = (std::f64::consts::PI / step).ceil().max(1.0) as usize;
                let w = std::f64::consts::PI / half as f64;
                for k in 0..half {
                    let t = (k as f64 + 0.5) * w;
                    pair(Vector::<D>::from_fn(|a, _| [t.cos(), t.sin()][a]), w);
                }
            }
            3 => {
                let half = (1.0 / step).ceil().max(1.0) as usize;
                let dz = 1.0 / half as f64;
                for k in 0..half {
                    let z = (k as f64 + 0.5) * dz;
                    let rho = (1.0 - z * z).sqrt();
                    let cells = (std::f64::consts::TAU * rho / step).ceil().max(3.0) as usize;
                    let dphi = std::f64::consts::TAU / cells as f64;
                    for c in 0..cells {
                        let phi = (c as f64 + 0.5) * dphi;
                        let n = [rho * phi.cos(), rho * phi.sin(), z];
                        pair(Vector::<D>::from_fn(|a, _| n[a]), dz * dphi);
                    }
                }
            }
            _ => panic!("no sphere rule in {D} dimensions"),
        }
        Self { points }
    }

    /// The directions and their weights.
    pub fn points(&self) -> &[(Vector<D>, f64)] {
        &self.points
    }
}

/// How the quadrature computes the free-surface vectors `beta_i^f` (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FreeSurface {
    /// Left zero: the supports cover the domain.
    None,
    /// The normal integrated over the uncovered part of each support's sphere.
    Arcs,
    /// Where a support reaches the surface (a point of its sphere is uncovered), the vector
    /// that closes the conservation law, `-(sum_j beta_ij + beta_i^b)`.
    Closed,
}

/// FVPM geometry by quadrature over a regular lattice (see the module doc).
#[derive(Clone, Debug)]
pub struct Quadrature<S: SupportShape<D>, const D: usize> {
    shape: S,
    resolution: usize,
    free_surface: FreeSurface,
    /// The rule of the free-surface vectors, when they are computed.
    surface: Option<SphereRule<D>>,
    /// Per particle: whether a point of its sphere is uncovered (it reaches the surface).
    uncovered: Vec<bool>,
    /// Per particle: the obstacle faces its support meets, their vector, and whether there
    /// were more than it can hold.
    faces: Vec<(FaceAreas, Vector<D>, bool)>,
    raw_fwd: Vec<Vector<D>>,
    raw_rev: Vec<Vector<D>>,
    scratch: Vec<Scratch<S::Scaled, D>>,
}

impl<S: SupportShape<D>, const D: usize> Quadrature<S, D> {
    /// A quadrature of `resolution` lattice cells per smallest support radius (at least 1).
    pub fn new(shape: S, resolution: usize) -> Self {
        assert!(resolution >= 1, "quadrature resolution must be at least 1");
        Self {
            shape,
            resolution,
            free_surface: FreeSurface::None,
            surface: None,
            uncovered: Vec::new(),
            faces: Vec::new(),
            raw_fwd: Vec::new(),
            raw_rev: Vec::new(),
            scratch: Vec::new(),
        }
    }
    /// The same quadrature with the free-surface vectors `beta_i^f` computed as `mode` says
    /// (see the module doc).
    pub fn with_free_surface(mut self, mode: FreeSurface) -> Self {
        self.free_surface = mode;
        self.surface =
            (mode != FreeSurface::None).then(|| SphereRule::new(1.0 / self.resolution as f64));
        self
    }
    /// Lattice cells per smallest support radius.
    pub fn resolution(&self) -> usize {
        self.resolution
    }
}

impl<S: SupportShape<D>, const D: usize> InterfaceGeometry<D> for Quadrature<S, D> {
    fn name(&self) -> &'static str {
        "quadrature"
    }

    fn compute(
        &mut self,
        domain: &Domain<D>,
        s: Supports<'_, D>,
        out: &mut InterfaceVectors<D>,
    ) -> Result<(), GeometryError> {
        out.pairs.build(domain, s)?;
        out.resize_to_pairs();
        let n = s.len();
        let r_min = s.radius.iter().fold(f64::INFINITY, |m, &r| m.min(r));
        let lattice = Lattice::new(domain, r_min / self.resolution as f64);

        let m = out.pairs.entries();
        self.raw_fwd.resize(m, Vector::<D>::zeros());
        self.raw_rev.resize(m, Vector::<D>::zeros());
        self.scratch.resize_with(leaf_count(n), Scratch::default);
        self.uncovered.resize(n, false);
        self.faces
            .resize(n, (FaceAreas::default(), Vector::<D>::zeros(), false));
        out.resize_obstacles(!domain.obstacles().is_empty());
        let (shape, surface) = (&self.shape, self.surface.as_ref());
        let pairs: &PairList<D> = &out.pairs;
        par_rows(
            &pairs.offsets,
            (
                (PerEntry(&mut self.raw_fwd), PerEntry(&mut self.raw_rev)),
                (
                    (PerRow(&mut out.volume), PerRow(&mut self.faces)),
                    (
                        PerRow(&mut out.beta_wall),
                        (PerRow(&mut out.beta_free), PerRow(&mut self.uncovered)),
                    ),
                ),
            ),
            &mut self.scratch,
            &|i,
              (
                (PerEntry(fwd), PerEntry(rev)),
                ((PerRow(vol), PerRow(faces)), (PerRow(wall), (PerRow(free), PerRow(open)))),
            ),
              sc| {
                load_supports(shape, s, pairs, i, sc);
                (free[0], open[0]) = surface.map_or((Vector::<D>::zeros(), false), |rule| {
                    uncovered_normal(rule, domain, s, i, sc)
                });
                let (v, b) = integrate_row::<S, D>(domain, &lattice, open[0], s, i, fwd, rev, sc);
                vol[0] = v;
                wall[0] = b.wall;
                faces[0] = (b.faces, b.obstacle, b.overflow);
            },
        );
        if !domain.obstacles().is_empty() {
            if let Some(i) = self.faces.iter().position(|f| f.2) {
                return Err(GeometryError::TooManyFaces { particle: i });
            }
            for (i, f) in self.faces.iter().enumerate() {
                out.obstacle[i] = f.0;
                out.beta_obstacle[i] = f.1;
            }
        }
        finish_pairs(
            pairs,
            &self.raw_fwd,
            &self.raw_rev,
            &mut out.gamma,
            &mut out.gamma_rev,
            &mut out.beta,
        );
        if self.surface.is_some() && self.free_surface == FreeSurface::Closed {
            close_free_surface(out, &self.uncovered);
        }
        Ok(())
    }
}

/// The sums of particle i over the box walls and over the obstacle faces: `beta_i^b` of the
/// box, and per obstacle face `int psi_i dS` with their vector.
struct RowBoundary<const D: usize> {
    wall: Vector<D>,
    faces: FaceAreas,
    obstacle: Vector<D>,
    overflow: bool,
}

/// Loads the supports of particle i and of its neighbours into `sc` (offsets from `x_i`,
/// scaled radii, squared radii), the particle itself first.
fn load_supports<S: SupportShape<D>, const D: usize>(
    shape: &S,
    s: Supports<'_, D>,
    pairs: &PairList<D>,
    i: usize,
    sc: &mut Scratch<S::Scaled, D>,
) {
    let ri = s.radius[i];
    sc.offset.clear();
    sc.scaled.clear();
    sc.radius2.clear();
    sc.offset.push(Vector::<D>::zeros());
    sc.scaled.push(shape.scaled(ri));
    sc.radius2.push(ri * ri);
    for e in pairs.row(i) {
        let rj = s.radius[pairs.neighbour[e] as usize];
        sc.offset.push(-pairs.r_ij[e]);
        sc.scaled.push(shape.scaled(rj));
        sc.radius2.push(rj * rj);
    }
}

/// The quadrature sums of particle i (its supports loaded, [`load_supports`]): returns `V_i`
/// and the boundary sums, and writes the raw estimates of `Gamma_ij` (`fwd`) and `Gamma_ji`
/// (`rev`) of its entries. With `rim` (the particle reaches the free surface) its volume
/// takes the cells' shares at its sphere where no other support holds them.
#[allow(clippy::too_many_arguments)]
fn integrate_row<S: SupportShape<D>, const D: usize>(
    domain: &Domain<D>,
    lattice: &Lattice<D>,
    rim: bool,
    s: Supports<'_, D>,
    i: usize,
    fwd: &mut [Vector<D>],
    rev: &mut [Vector<D>],
    sc: &mut Scratch<S::Scaled, D>,
) -> (f64, RowBoundary<D>) {
    let (xi, ri) = (s.x[i], s.radius[i]);
    let k_all = sc.offset.len();
    sc.w.resize(k_all, 0.0);
    sc.g.resize(k_all, Vector::<D>::zeros());
    fwd.fill(Vector::<D>::zeros());
    rev.fill(Vector::<D>::zeros());

    // Volume lattice inside the support of i, line by line along axis 0 (the order of the
    // box's lexicographic sweep), each line evaluating only the supports that reach it:
    // a support left out holds no point of the line, where it would add exact zeros. The
    // cells of an obstacle hold no fluid.
    // With `rim`, the volume of the support's part that no other support holds is summed
    // with each cell weighted by the share of it inside the sphere, a linear ramp over the
    // cell's width along the radius, out to half that width beyond the sphere: that volume
    // then moves smoothly with the particle instead of by whole cells as the sphere crosses
    // the lattice (a free surface's volumes, whose density follows them).
    let reach = if rim {
        ri + 0.5 * lattice.widest.sum()
    } else {
        ri
    };
    let mut first = [0i64; D];
    let mut last = [0i64; D];
    for a in 0..D {
        (first[a], last[a]) = lattice.range(a, xi[a] - reach, xi[a] + reach);
    }
    sc.near.clear();
    sc.near.extend((0..lattice.solid.len()).filter(|&o| {
        let c = &lattice.solid[o];
        (0..D).all(|a| c[a].0 <= last[a] && c[a].1 >= first[a])
    }));
    let r2 = ri * ri;
    let reach2 = reach * reach;
    let mut vol = 0.0;
    let (mut line_first, mut line_last) = (first, last);
    (line_first[0], line_last[0]) = (0, 0);
    let mut active = std::mem::take(&mut sc.active);
    let mut blocked = std::mem::take(&mut sc.blocked);
    for_each_index(line_first, line_last, |line| {
        let across = (1..D)
            .map(|a| (lattice.coordinate(a, line[a]) - xi[a]).powi(2))
            .sum::<f64>();
        if across >= reach2 {
            return;
        }
        let half = (reach2 - across).sqrt();
        active.clear();
        active.push(0);
        active.extend((1..k_all).filter(|&k| {
            let o = &sc.offset[k];
            let along = o[0] - o[0].clamp(-half, half);
            let d2 = along * along
                + (1..D)
                    .map(|a| (o[a] - (lattice.coordinate(a, line[a]) - xi[a])).powi(2))
                    .sum::<f64>();
            d2 < sc.radius2[k] * REACH_MARGIN
        }));
        blocked.clear();
        blocked.extend(
            sc.near
                .iter()
                .filter(|&&o| lattice.in_solid(o, line, 0))
                .map(|&o| lattice.solid[o][0]),
        );
        let mut k = *line;
        for k0 in first[0]..=last[0] {
            k[0] = k0;
            if blocked.iter().any(|&(lo, hi)| k0 >= lo && k0 <= hi) {
                continue;
            }
            let q = Vector::<D>::from_fn(|a, _| lattice.coordinate(a, k[a]) - xi[a]);
            let d2 = q.norm_squared();
            if d2 >= reach2 {
                continue;
            }
            let sigma = sc.evaluate::<S>(&q, &active);
            if rim && sigma == sc.w[0] {
                // No other support holds the point: psi_i is 1 inside the sphere, 0 beyond.
                let r = d2.sqrt();
                let width: f64 = (0..D).map(|a| q[a].abs() * lattice.width(a, k[a])).sum();
                let share = if r > 0.0 {
                    (0.5 + (ri - r) * r / width).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                vol += share * lattice.weight(&k);
                continue;
            }
            if d2 >= r2 || !(sigma > 0.0) || sc.w[0] == 0.0 {
                continue;
            }
            let weight = lattice.weight(&k);
            let inv = 1.0 / sigma;
            let psi_i = sc.w[0] * inv;
            vol += psi_i * weight;
            let psi_over_sigma = psi_i * inv * weight;
            let gi = sc.g[0] * (inv * inv * weight);
            for &k in &active[1..] {
                fwd[k - 1] += sc.g[k] * psi_over_sigma;
                rev[k - 1] += gi * sc.w[k];
            }
        }
    });
    sc.active = active;
    sc.blocked = blocked;
    let cell = lattice.cell_measure();
    vol *= cell;
    for (f, r) in fwd.iter_mut().zip(rev.iter_mut()) {
        *f *= cell;
        *r *= cell;
    }

    // Wall faces cutting the support of i, but where an obstacle stands on them.
    let mut b = RowBoundary {
        wall: Vector::<D>::zeros(),
        faces: FaceAreas::default(),
        obstacle: Vector::<D>::zeros(),
        overflow: false,
    };
    let tie = domain.tie();
    let obstacles = domain.obstacles();
    for w in domain.walls() {
        let a = w.axis;
        let at = domain.wall_position(w);
        let delta = at - xi[a];
        if delta.abs() >= ri {
            continue;
        }
        let (mut ff, mut fl) = (first, last);
        (ff[a], fl[a]) = (0, 0);
        let on = |o: usize| obstacles[o].min[a] <= at + tie && obstacles[o].max[a] >= at - tie;
        let sum = face_integral::<S, D>(lattice, sc, &xi, a, delta, ff, fl, |k| {
            held_by(lattice, obstacles.len(), k, a, on)
        });
        b.wall += w.normal::<D>() * (sum * lattice.face_measure(a));
    }

    // Obstacle faces cutting the support of i, but where another obstacle touches them.
    for (n, f) in domain.obstacle_faces().iter().enumerate() {
        let a = f.axis;
        let delta = f.position - xi[a];
        if delta.abs() >= ri {
            continue;
        }
        let cells = &lattice.solid[f.obstacle];
        let (mut ff, mut fl) = (first, last);
        for c in (0..D).filter(|&c| c != a) {
            ff[c] = ff[c].max(cells[c].0);
            fl[c] = fl[c].min(cells[c].1);
        }
        (ff[a], fl[a]) = (0, 0);
        let on = |o: usize| {
            o != f.obstacle
                && obstacles[o].min[a] <= f.position + tie
                && obstacles[o].max[a] >= f.position - tie
        };
        let area = face_integral::<S, D>(lattice, sc, &xi, a, delta, ff, fl, |k| {
            held_by(lattice, obstacles.len(), k, a, on)
        }) * lattice.face_measure(a);
        if area > 0.0 {
            b.overflow |= !b.faces.push(n, area);
            b.obstacle[a] += f.sign() * area;
        }
    }
    (vol, b)
}

/// Whether one of the obstacles that `on` accepts holds the face point of cell `k` (axis `a`
/// left out).
#[inline(always)]
fn held_by<const D: usize>(
    lattice: &Lattice<D>,
    count: usize,
    k: &[i64; D],
    a: usize,
    on: impl Fn(usize) -> bool,
) -> bool {
    (0..count).any(|o| on(o) && lattice.in_solid(o, k, a))
}

/// `int psi_i dS / face_measure` over the plane `x_a = x_i,a + delta`, at the face centres of
/// the cells `ff..=fl` (axis `a` ignored) that lie in the support of i and that `skip` lets
/// through; `sc` holds the supports of [`integrate_row`].
#[allow(clippy::too_many_arguments)]
fn face_integral<S: SupportShape<D>, const D: usize>(
    lattice: &Lattice<D>,
    sc: &mut Scratch<S::Scaled, D>,
    xi: &Vector<D>,
    a: usize,
    delta: f64,
    ff: [i64; D],
    fl: [i64; D],
    skip: impl Fn(&[i64; D]) -> bool,
) -> f64 {
    let r2 = sc.radius2[0];
    // The supports that reach the disc the face cuts from the support of i.
    let disc = (r2 - delta * delta).sqrt();
    let mut active = std::mem::take(&mut sc.active);
    active.clear();
    active.push(0);
    active.extend((1..sc.offset.len()).filter(|&k| {
        let o = &sc.offset[k];
        let normal = o[a] - delta;
        let in_plane = (0..D)
            .filter(|&b| b != a)
            .map(|b| o[b] * o[b])
            .sum::<f64>()
            .sqrt();
        let beyond = (in_plane - disc).max(0.0);
        normal * normal + beyond * beyond < sc.radius2[k] * REACH_MARGIN
    }));
    let mut sum = 0.0;
    for_each_index(ff, fl, |k| {
        let q = Vector::<D>::from_fn(|b, _| {
            if b == a {
                delta
            } else {
                lattice.coordinate(b, k[b]) - xi[b]
            }
        });
        if q.norm_squared() >= r2 || skip(k) {
            return;
        }
        let sigma = sc.evaluate::<S>(&q, &active);
        if sigma > 0.0 {
            sum += sc.w[0] / sigma * lattice.face_weight(a, k);
        }
    });
    sc.active = active;
    sum
}

/// `beta_i^f`: the integral of the outward normal over the part of the sphere of i that lies
/// in the domain and in no neighbour's support (`sc` holds the neighbours' offsets and
/// squared radii from [`integrate_row`]), and whether any point of the sphere is there.
fn uncovered_normal<T, const D: usize>(
    rule: &SphereRule<D>,
    domain: &Domain<D>,
    s: Supports<'_, D>,
    i: usize,
    sc: &Scratch<T, D>,
) -> (Vector<D>, bool) {
    let (xi, ri) = (s.x[i], s.radius[i]);
    let measure = ri.powi(D as i32 - 1);
    let (mut free, mut any) = (Vector::<D>::zeros(), false);
    for (n, w) in rule.points() {
        let q = n * ri;
        let held = (1..sc.offset.len()).any(|k| (q - sc.offset[k]).norm_squared() < sc.radius2[k]);
        if !held && domain.contains(&(xi + q)) {
            free += n * (w * measure);
            any = true;
        }
    }
    (free, any)
}

/// Where a particle's support reaches the free surface (`uncovered`: a point of its sphere
/// is in the domain and in no other support), `beta_i^f = -(sum_j beta_ij + beta_i^b)`.
fn close_free_surface<const D: usize>(out: &mut InterfaceVectors<D>, uncovered: &[bool]) {
    let mut free = std::mem::take(&mut out.beta_free);
    let geometry = &*out;
    sph_core::neighbours::par_gather(&mut free, |i, bf| {
        if uncovered[i] {
            let sum = geometry.beta[geometry.pairs.row(i)]
                .iter()
                .fold(Vector::<D>::zeros(), |a, b| a + b);
            *bf = -(sum + geometry.boundary(i));
        }
    });
    out.beta_free = free;
}
