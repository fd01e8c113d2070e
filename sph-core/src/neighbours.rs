//! Cell-linked neighbour search: counting sort by cell, periodic wrap by minimum image,
//! gather iteration that is generic over the closure.
//!
//! A [`GridSpec`] fixes the geometry (origin, cell size >= search radius, cells per axis,
//! periodic axes). A [`CellList`] indexes one point set on that grid; several sets (fluid,
//! walls) share one spec so that a fluid particle can query the wall list. Axis 0 is the
//! fastest-varying cell index, so the three cells of a row are one contiguous run of the
//! sorted points and a query visits 3^(D-1) runs.

use crate::particles::{ParticleSet, PermuteScratch, Vector};
use rayon::prelude::*;
use thiserror::Error;

/// Errors of the neighbour search set-up.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum GridError {
    /// A periodic axis shorter than three search radii would alias images.
    #[error("periodic axis {axis} has length {length}, too short for the search radius {cell} (needs about 2.5 radii)")]
    PeriodTooShort {
        /// Axis index.
        axis: usize,
        /// Period.
        length: f64,
        /// Cell size asked.
        cell: f64,
    },
    /// The domain box is empty or not finite.
    #[error("invalid grid box on axis {axis}: [{min}, {max}]")]
    BadBox {
        /// Axis index.
        axis: usize,
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// The grid would have too many cells.
    #[error("grid of {cells} cells is too large (cell size {cell} too small for the box)")]
    TooManyCells {
        /// Cell count.
        cells: usize,
        /// Cell size.
        cell: f64,
    },
}

/// Geometry of a uniform cell grid.
#[derive(Clone, Debug, PartialEq)]
pub struct GridSpec<const D: usize> {
    origin: Vector<D>,
    cell: Vector<D>,
    inv_cell: Vector<D>,
    dims: [usize; D],
    periodic: [bool; D],
    length: Vector<D>,
    any_periodic: bool,
    /// Cells searched on each side of a query cell.
    reach: usize,
}

impl<const D: usize> GridSpec<D> {
    /// A grid over `[min, max]` that answers queries of radius up to `radius`. On periodic
    /// axes `[min, max)` is the period and the cells divide it exactly. The cells are half
    /// the radius: a stencil of 5 cells a side visits about 30 % fewer candidates than one of
    /// 3 in 2D, 42 % fewer in 3D (15.6 against 27 radius cubes).
    pub fn new(
        min: Vector<D>,
        max: Vector<D>,
        radius: f64,
        periodic: [bool; D],
    ) -> Result<Self, GridError> {
        Self::with_reach(min, max, radius, periodic, 2)
    }

    /// A grid with cells of `radius / reach` (at least), searched `reach` cells each side.
    pub fn with_reach(
        min: Vector<D>,
        max: Vector<D>,
        radius: f64,
        periodic: [bool; D],
        reach: usize,
    ) -> Result<Self, GridError> {
        assert!(reach >= 1);
        let min_cell = radius / reach as f64;
        let mut dims = [1usize; D];
        let mut cell = Vector::<D>::zeros();
        for a in 0..D {
            let l = max[a] - min[a];
            if !(l > 0.0) || !l.is_finite() {
                return Err(GridError::BadBox {
                    axis: a,
                    min: min[a],
                    max: max[a],
                });
            }
            if periodic[a] {
                let n = (l / min_cell).floor() as usize;
                if n < 2 * reach + 1 {
                    return Err(GridError::PeriodTooShort {
                        axis: a,
                        length: l,
                        cell: radius,
                    });
                }
                dims[a] = n;
                cell[a] = l / n as f64;
            } else {
                let n = ((l / min_cell).ceil() as usize).max(1);
                dims[a] = n;
                cell[a] = min_cell;
            }
        }
        let cells: usize = dims.iter().product();
        if cells > 1 << 28 {
            return Err(GridError::TooManyCells {
                cells,
                cell: min_cell,
            });
        }
        Ok(Self {
            origin: min,
            inv_cell: cell.map(|c| 1.0 / c),
            cell,
            dims,
            periodic,
            length: max - min,
            any_periodic: periodic.iter().any(|&p| p),
            reach,
        })
    }

    /// Cells per axis.
    pub fn dims(&self) -> [usize; D] {
        self.dims
    }
    /// Cell size per axis.
    pub fn cell_size(&self) -> Vector<D> {
        self.cell
    }
    /// The largest search radius the grid answers.
    pub fn max_radius(&self) -> f64 {
        self.cell.min() * self.reach as f64
    }
    /// Periodic axes.
    pub fn periodic(&self) -> [bool; D] {
        self.periodic
    }
    /// Box lengths (the periods on periodic axes).
    pub fn length(&self) -> Vector<D> {
        self.length
    }
    /// Lower corner.
    pub fn origin(&self) -> Vector<D> {
        self.origin
    }
    /// Number of cells.
    pub fn cell_count(&self) -> usize {
        self.dims.iter().product()
    }

    /// Cell coordinates of a point, wrapped on periodic axes, clamped on the others.
    #[inline(always)]
    pub fn cell_coords(&self, x: &Vector<D>) -> [usize; D] {
        let mut c = [0usize; D];
        for a in 0..D {
            let f = (x[a] - self.origin[a]) * self.inv_cell[a];
            // floor without a libm call (the baseline x86-64 target has no roundsd).
            let t = f as i64;
            let i = t - ((t as f64) > f) as i64;
            let n = self.dims[a] as i64;
            c[a] = if self.periodic[a] {
                i.rem_euclid(n) as usize
            } else {
                i.clamp(0, n - 1) as usize
            };
        }
        c
    }

    /// Linear index of cell coordinates (axis 0 fastest).
    #[inline(always)]
    pub fn linear(&self, c: &[usize; D]) -> usize {
        let mut idx = 0;
        for a in (0..D).rev() {
            idx = idx * self.dims[a] + c[a];
        }
        idx
    }

    /// Maps a displacement to its minimum image on periodic axes.
    #[inline(always)]
    pub fn minimum_image(&self, d: &mut Vector<D>) {
        if self.any_periodic {
            for a in 0..D {
                if self.periodic[a] {
                    let l = self.length[a];
                    if d[a] > 0.5 * l {
                        d[a] -= l;
                    } else if d[a] < -0.5 * l {
                        d[a] += l;
                    }
                }
            }
        }
    }

    /// Moves a point back into the box on periodic axes.
    #[inline(always)]
    pub fn wrap(&self, x: &mut Vector<D>) {
        if self.any_periodic {
            for a in 0..D {
                if self.periodic[a] {
                    let l = self.length[a];
                    let mut r = x[a] - self.origin[a];
                    // One image away is the common case; fmod only beyond it.
                    if r < 0.0 {
                        r += l;
                    } else if r >= l {
                        r -= l;
                    }
                    if !(0.0..l).contains(&r) {
                        r = r.rem_euclid(l);
                        if r >= l {
                            r = 0.0;
                        }
                    }
                    x[a] = self.origin[a] + r;
                }
            }
        }
    }

    /// Displacement `xi - xj` with the minimum image applied.
    #[inline(always)]
    pub fn displacement(&self, xi: &Vector<D>, xj: &Vector<D>) -> Vector<D> {
        let mut d = xi - xj;
        self.minimum_image(&mut d);
        d
    }

    /// `target` moved by whole periods to its image nearest `current`.
    #[inline(always)]
    pub fn nearest_image(&self, target: &Vector<D>, current: &Vector<D>) -> Vector<D> {
        current + self.displacement(target, current)
    }
}

/// A cell-linked list of one point set on a [`GridSpec`].
#[derive(Clone, Debug)]
pub struct CellList<const D: usize> {
    spec: GridSpec<D>,
    cell_start: Vec<u32>,
    keys: Vec<u32>,
    order: Vec<u32>,
    /// True when the indexed set has been reordered by `order`, so point k of a cell run is
    /// point k of the set.
    direct: bool,
    len: usize,
    /// Per cell, whether any indexed point lies in the cells that a query from it visits
    /// (filled by [`mark_reach`](Self::mark_reach), emptied by every build): with it, a query
    /// far from every point returns at once instead of walking its empty cells.
    reached: Vec<bool>,
}

impl<const D: usize> CellList<D> {
    /// An empty list on `spec`.
    pub fn new(spec: GridSpec<D>) -> Self {
        let cells = spec.cell_count();
        Self {
            spec,
            cell_start: vec![0; cells + 1],
            keys: Vec::new(),
            order: Vec::new(),
            direct: false,
            len: 0,
            reached: Vec::new(),
        }
    }

    /// The grid geometry.
    pub fn spec(&self) -> &GridSpec<D> {
        &self.spec
    }

    /// Number of indexed points.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no point is indexed.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Indexes `x` by counting sort on cells. Afterwards `order()` lists the points cell by
    /// cell; queries return indices into `x` as given.
    pub fn build(&mut self, x: &[Vector<D>]) {
        let n = x.len();
        assert!(n < u32::MAX as usize, "too many points");
        self.len = n;
        self.keys.resize(n, 0);
        let spec = &self.spec;
        if n > 20_000 {
            self.keys
                .par_iter_mut()
                .zip(x.par_iter())
                .with_min_len(4096)
                .for_each(|(k, xi)| *k = spec.linear(&spec.cell_coords(xi)) as u32);
        } else {
            for (k, xi) in self.keys.iter_mut().zip(x) {
                *k = spec.linear(&spec.cell_coords(xi)) as u32;
            }
        }
        // Counting sort: histogram, exclusive prefix sum, stable scatter.
        let cells = spec.cell_count();
        self.cell_start.clear();
        self.cell_start.resize(cells + 1, 0);
        for &k in &self.keys {
            self.cell_start[k as usize + 1] += 1;
        }
        for c in 0..cells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.order.resize(n, 0);
        // Scatter with a moving cursor per cell; the cursor array reuses `keys` afterwards
        // is not possible (keys are read), so walk with the start array and undo the shift.
        for (i, &k) in self.keys.iter().enumerate() {
            let slot = &mut self.cell_start[k as usize];
            self.order[*slot as usize] = i as u32;
            *slot += 1;
        }
        // Each start was advanced to the next cell's start: shift back by one cell.
        for c in (1..=cells).rev() {
            self.cell_start[c] = self.cell_start[c - 1];
        }
        self.cell_start[0] = 0;
        self.direct = false;
        self.reached.clear();
    }

    /// Records, per cell, whether a query from it would find any cell run non-empty, so that
    /// later queries far from every point skip their walk; their results are unchanged (an
    /// empty fold returns its initial value). For a list queried many times from far away:
    /// the walls, queried by every fluid particle at every rate evaluation, and the fluid,
    /// queried by every wall particle in the wall pass. The next build forgets it.
    pub fn mark_reach(&mut self) {
        self.reached.clear();
        let spec = &self.spec;
        let dims = spec.dims;
        let reached: Vec<bool> = (0..spec.cell_count())
            .into_par_iter()
            .with_min_len(4096)
            .map(|idx| {
                let mut centre = spec.origin;
                let mut rest = idx;
                for a in 0..D {
                    let c = rest % dims[a];
                    rest /= dims[a];
                    centre[a] += (c as f64 + 0.5) * spec.cell[a];
                }
                self.fold_runs(&centre, false, |any, lo, hi, _| any || hi > lo)
            })
            .collect();
        self.reached = reached;
    }

    /// Indexes a particle set and reorders it (every field) into cell order, so that
    /// neighbours are near in memory and queries need no indirection.
    pub fn build_and_sort(&mut self, set: &mut ParticleSet<D>, scratch: &mut PermuteScratch<D>) {
        self.build(&set.x);
        if !self.order_is_identity() {
            set.permute(&self.order, scratch);
        }
        self.direct = true;
    }

    /// Declares that the caller has reordered the indexed set by `order()`.
    pub fn mark_sorted(&mut self) {
        self.direct = true;
    }

    /// The permutation from the last build: sorted position k holds point `order()[k]`.
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// Whether the last build left the points in their order (an already sorted set).
    pub fn order_is_identity(&self) -> bool {
        self.order.iter().enumerate().all(|(i, &k)| i as u32 == k)
    }

    /// Calls `f(j, x_i - x_j, |x_i - x_j|)` for every indexed point j with distance below
    /// `radius` from `xi` (including j = i itself at distance 0 when xi is indexed).
    /// `xs` are the current positions of the indexed set (they may have moved since the
    /// build by less than the skin, and are not wrapped between builds). `radius` must not
    /// exceed [`GridSpec::max_radius`]. For sums prefer [`fold_neighbours`](Self::fold_neighbours),
    /// whose accumulator stays in registers.
    #[inline(always)]
    pub fn for_each_neighbour<F: FnMut(usize, Vector<D>, f64)>(
        &self,
        xi: &Vector<D>,
        xs: &[Vector<D>],
        radius: f64,
        mut f: F,
    ) {
        self.fold_neighbours(xi, xs, radius, (), |(), j, d, r| f(j, d, r))
    }

    /// Folds `f(acc, j, x_i - x_j, |x_i - x_j|)` over the neighbours of `xi` within `radius`
    /// (see [`for_each_neighbour`](Self::for_each_neighbour)). Periodic images are handled per
    /// run of cells by shifting `xi`, so the inner loop has no branch but the distance test.
    /// The closure has a single call site so that it inlines into the loop.
    #[inline(always)]
    pub fn fold_neighbours<T, F: FnMut(T, usize, Vector<D>, f64) -> T>(
        &self,
        xi: &Vector<D>,
        xs: &[Vector<D>],
        radius: f64,
        init: T,
        f: F,
    ) -> T {
        self.fold_from(xi, xs, radius, 0, init, f)
    }

    /// Folds `f` as [`fold_neighbours`](Self::fold_neighbours) over the neighbours `j > i` of
    /// indexed point `i` only (each pair of the set once). On a sorted set the runs are cut
    /// below `i + 1`, so the points of lower index are not even distance-tested; the order of
    /// the calls is that of `fold_neighbours` with the others left out.
    #[inline(always)]
    pub fn fold_neighbours_above<T, F: FnMut(T, usize, Vector<D>, f64) -> T>(
        &self,
        i: usize,
        xs: &[Vector<D>],
        radius: f64,
        init: T,
        f: F,
    ) -> T {
        self.fold_from(&xs[i], xs, radius, i + 1, init, f)
    }

    /// The fold of [`fold_neighbours`](Self::fold_neighbours) over the neighbours of index
    /// `j >= first` (a sorted set's runs are cut below it; an unsorted set's indices tested).
    #[inline(always)]
    fn fold_from<T, F: FnMut(T, usize, Vector<D>, f64) -> T>(
        &self,
        xi: &Vector<D>,
        xs: &[Vector<D>],
        radius: f64,
        first: usize,
        init: T,
        mut f: F,
    ) -> T {
        debug_assert!(radius <= self.spec.max_radius() * (1.0 + 1e-12));
        let r2 = radius * radius;
        let order: &[u32] = if self.direct { &[] } else { &self.order };
        // One call site of `f`, so that it inlines into the loop.
        self.fold_runs(xi, init, |mut acc, lo, hi, xq| {
            let start = if order.is_empty() {
                lo.max(first).min(hi)
            } else {
                lo
            };
            for k in start..hi {
                let j = if order.is_empty() {
                    k
                } else {
                    let j = order[k] as usize;
                    if j < first {
                        continue;
                    }
                    j
                };
                let d = xq - xs[j];
                let d2 = d.norm_squared();
                if d2 < r2 {
                    acc = f(acc, j, d, d2.sqrt());
                }
            }
            acc
        })
    }

    /// Folds `run(acc, lo, hi, xq)` over each contiguous run of sorted points in the cells
    /// within reach of `xi`, with `xq` = `xi` shifted by the periodic image offset of that run.
    #[inline(always)]
    fn fold_runs<T, R: FnMut(T, usize, usize, Vector<D>) -> T>(
        &self,
        xi: &Vector<D>,
        mut acc: T,
        mut run: R,
    ) -> T {
        let spec = &self.spec;
        // The query point is brought into the box on periodic axes (it may have drifted out
        // since the last wrap), so that its cell and the run shifts agree.
        let mut xi = *xi;
        if spec.any_periodic {
            for a in 0..D {
                if spec.periodic[a] {
                    if xi[a] < spec.origin[a] {
                        xi[a] += spec.length[a];
                    } else if xi[a] >= spec.origin[a] + spec.length[a] {
                        xi[a] -= spec.length[a];
                    }
                }
            }
        }
        let c = spec.cell_coords(&xi);
        if !self.reached.is_empty() && !self.reached[spec.linear(&c)] {
            return acc;
        }
        let reach = spec.reach as i64;
        let width = (2 * reach + 1) as usize;
        let rows = width.pow((D - 1) as u32);
        let n0 = spec.dims[0] as i64;
        let c0 = c[0] as i64;
        let (lo, hi) = (c0 - reach, c0 + reach);
        // The axis-0 extent of a row as at most two parts (split where a periodic row wraps),
        // each with its cell range and image shift; the same for every row.
        let l0 = spec.length[0];
        let parts: [(i64, i64, f64); 2];
        let nparts;
        if spec.periodic[0] && lo < 0 {
            parts = [(n0 + lo, n0 - 1, l0), (0, hi, 0.0)];
            nparts = 2;
        } else if spec.periodic[0] && hi >= n0 {
            parts = [(lo, n0 - 1, 0.0), (0, hi - n0, -l0)];
            nparts = 2;
        } else {
            parts = [(lo.max(0), hi.min(n0 - 1), 0.0), (0, -1, 0.0)];
            nparts = 1;
        }
        for r in 0..rows * nparts {
            let (part, r) = (r % nparts, r / nparts);
            // Row offsets on axes 1..D from the base-`width` digits of r.
            let mut row_index = 0usize;
            let mut rr = r;
            let mut stride = spec.dims[0];
            let mut xq = xi;
            let mut inside = true;
            for a in 1..D {
                let o = (rr % width) as i64 - reach;
                rr /= width;
                let n = spec.dims[a] as i64;
                let mut ca = c[a] as i64 + o;
                if ca < 0 || ca >= n {
                    if !spec.periodic[a] {
                        inside = false;
                        break;
                    }
                    if ca < 0 {
                        ca += n;
                        xq[a] += spec.length[a];
                    } else {
                        ca -= n;
                        xq[a] -= spec.length[a];
                    }
                }
                row_index += ca as usize * stride;
                stride *= spec.dims[a];
            }
            if !inside {
                continue;
            }
            let (first, last, shift) = parts[part];
            xq[0] += shift;
            let lo = self.cell_start[row_index + first as usize] as usize;
            let hi = self.cell_start[row_index + last as usize + 1] as usize;
            acc = run(acc, lo, hi, xq);
        }
        acc
    }
}

/// Verlet-skin bookkeeping: says when points have moved far enough that a cell list built
/// with cell size `radius + skin` no longer answers `radius` queries correctly.
#[derive(Clone, Debug, Default)]
pub struct SkinTracker<const D: usize> {
    skin: f64,
    x_at_build: Vec<Vector<D>>,
}

impl<const D: usize> SkinTracker<D> {
    /// A tracker for a skin width `skin` (zero: rebuild every time).
    pub fn new(skin: f64) -> Self {
        Self {
            skin,
            x_at_build: Vec::new(),
        }
    }
    /// Skin width.
    pub fn skin(&self) -> f64 {
        self.skin
    }
    /// The positions recorded at the last rebuild (empty before one, and without a skin).
    pub fn positions(&self) -> &[Vector<D>] {
        &self.x_at_build
    }
    /// Records the positions at a rebuild.
    pub fn record(&mut self, x: &[Vector<D>]) {
        self.x_at_build.clear();
        self.x_at_build.extend_from_slice(x);
    }
    /// True when a rebuild is needed: no record yet, the count changed, or some point moved
    /// more than skin / 2 (minimum image on periodic axes).
    pub fn needs_rebuild(&self, x: &[Vector<D>], spec: &GridSpec<D>) -> bool {
        if self.skin <= 0.0 || self.x_at_build.len() != x.len() {
            return true;
        }
        let lim2 = 0.25 * self.skin * self.skin;
        x.par_iter()
            .zip(self.x_at_build.par_iter())
            .with_min_len(4096)
            .any(|(a, b)| spec.displacement(a, b).norm_squared() > lim2)
    }
}

/// Runs `f(i, &mut out[i])` for every element in parallel, in chunks (the gather pattern:
/// each particle writes only its own result).
#[inline]
pub fn par_gather<T: Send, F: Fn(usize, &mut T) + Sync + Send>(out: &mut [T], f: F) {
    const CHUNK: usize = 256;
    if out.len() <= CHUNK {
        for (i, o) in out.iter_mut().enumerate() {
            f(i, o);
        }
        return;
    }
    out.par_chunks_mut(CHUNK)
        .enumerate()
        .for_each(|(c, chunk)| {
            let base = c * CHUNK;
            for (k, o) in chunk.iter_mut().enumerate() {
                f(base + k, o);
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::collections::BTreeSet;

    fn brute<const D: usize>(
        q: &[Vector<D>],
        x: &[Vector<D>],
        spec: &GridSpec<D>,
        r: f64,
    ) -> BTreeSet<(usize, usize)> {
        let mut s = BTreeSet::new();
        for (i, xi) in q.iter().enumerate() {
            for (j, xj) in x.iter().enumerate() {
                if spec.displacement(xi, xj).norm() < r {
                    s.insert((i, j));
                }
            }
        }
        s
    }

    fn via_grid<const D: usize>(
        q: &[Vector<D>],
        x: &[Vector<D>],
        list: &CellList<D>,
        r: f64,
    ) -> BTreeSet<(usize, usize)> {
        let mut s = BTreeSet::new();
        for (i, xi) in q.iter().enumerate() {
            list.for_each_neighbour(xi, x, r, |j, d, dist| {
                assert!((d.norm() - dist).abs() < 1e-12);
                assert!(s.insert((i, j)), "pair ({i},{j}) visited twice");
            });
        }
        s
    }

    fn cloud<const D: usize>(coords: &[f64], lo: f64, hi: f64) -> Vec<Vector<D>> {
        coords
            .chunks_exact(D)
            .map(|c| Vector::<D>::from_fn(|a, _| lo + (hi - lo) * c[a]))
            .collect()
    }

    fn check<const D: usize>(coords: &[f64], queries: &[f64], r: f64, periodic: [bool; D]) {
        let min = Vector::<D>::zeros();
        let max = Vector::<D>::from_element(1.0);
        let spec = GridSpec::new(min, max, r, periodic).unwrap();
        // Points may sit slightly outside the box on open axes (walls do).
        let lo = if periodic[0] { 0.0 } else { -0.05 };
        let x = cloud::<D>(coords, lo, 1.0);
        let mut x_wrapped = x.clone();
        for p in &mut x_wrapped {
            spec.wrap(p);
        }
        let q = cloud::<D>(queries, lo, 1.0);
        let mut list = CellList::new(spec.clone());
        list.build(&x_wrapped);
        let expected = brute(&q, &x_wrapped, &spec, r);
        assert_eq!(via_grid(&q, &x_wrapped, &list, r), expected);
        list.mark_reach();
        assert_eq!(via_grid(&q, &x_wrapped, &list, r), expected);
        // Self-queries on a sorted set.
        let mut set = ParticleSet::<D>::new();
        for p in &x_wrapped {
            set.push(*p, Vector::zeros(), 1.0, 0.0, 1.0);
        }
        let mut scratch = PermuteScratch::default();
        list.build_and_sort(&mut set, &mut scratch);
        assert_eq!(
            via_grid(&set.x, &set.x, &list, r),
            brute(&set.x, &set.x, &spec, r)
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        #[test]
        fn matches_brute_force_2d(
            coords in proptest::collection::vec(0.0f64..1.0, 2..600),
            queries in proptest::collection::vec(0.0f64..1.0, 2..100),
            r in 0.05f64..0.33,
            px in any::<bool>(), py in any::<bool>(),
        ) {
            check::<2>(&coords, &queries, r, [px, py]);
        }

        #[test]
        fn matches_brute_force_3d(
            coords in proptest::collection::vec(0.0f64..1.0, 3..900),
            queries in proptest::collection::vec(0.0f64..1.0, 3..90),
            r in 0.08f64..0.33,
            px in any::<bool>(), py in any::<bool>(), pz in any::<bool>(),
        ) {
            check::<3>(&coords, &queries, r, [px, py, pz]);
        }

        #[test]
        fn matches_brute_force_1d(
            coords in proptest::collection::vec(0.0f64..1.0, 1..200),
            queries in proptest::collection::vec(0.0f64..1.0, 1..50),
            r in 0.01f64..0.33,
            p in any::<bool>(),
        ) {
            check::<1>(&coords, &queries, r, [p]);
        }
    }

    /// Points on a strip along one side (walls, say): queries far from it skip their walk,
    /// and every query still finds what brute force finds, across the periodic axis too.
    #[test]
    fn a_marked_list_skips_queries_far_from_its_points_with_the_same_answers() {
        let r = 0.06;
        let spec = GridSpec::<2>::new(
            Vector::<2>::zeros(),
            Vector::<2>::new(1.0, 1.0),
            r,
            [false, true],
        )
        .unwrap();
        let x: Vec<Vector<2>> = (0..200)
            .map(|k| Vector::<2>::new(-0.02 + 0.01 * (k % 4) as f64, 0.005 * (k / 4) as f64 * 4.0))
            .map(|mut p| {
                spec.wrap(&mut p);
                p
            })
            .collect();
        let q: Vec<Vector<2>> = (0..41 * 41)
            .map(|k| {
                Vector::<2>::new(
                    -0.03 + 0.026 * (k % 41) as f64,
                    -0.01 + 0.025 * (k / 41) as f64,
                )
            })
            .collect();
        let mut list = CellList::new(spec.clone());
        list.build(&x);
        let expected = brute(&q, &x, &spec, r);
        assert!(!expected.is_empty());
        list.mark_reach();
        let unreached = list.reached.iter().filter(|&&b| !b).count();
        assert!(
            unreached * 2 > list.reached.len(),
            "{unreached} of {} cells unreached",
            list.reached.len()
        );
        assert_eq!(via_grid(&q, &x, &list, r), expected);
        list.build(&x);
        assert!(list.reached.is_empty(), "a build forgets the marks");
    }

    #[test]
    fn short_period_is_an_error() {
        let e = GridSpec::<2>::new(
            Vector::<2>::zeros(),
            Vector::<2>::new(0.2, 1.0),
            0.1,
            [true, false],
        );
        assert!(matches!(e, Err(GridError::PeriodTooShort { axis: 0, .. })));
    }

    #[test]
    fn skin_tracker_triggers_after_half_skin() {
        let spec = GridSpec::<2>::new(
            Vector::<2>::zeros(),
            Vector::<2>::new(1.0, 1.0),
            0.2,
            [true, true],
        )
        .unwrap();
        let mut t = SkinTracker::new(0.02);
        let mut x = vec![Vector::<2>::new(0.995, 0.5)];
        assert!(t.needs_rebuild(&x, &spec));
        t.record(&x);
        x[0][0] = 0.004; // wrapped: moved 0.009 < 0.01
        assert!(!t.needs_rebuild(&x, &spec));
        x[0][0] = 0.006; // moved 0.011
        assert!(t.needs_rebuild(&x, &spec));
    }
}
