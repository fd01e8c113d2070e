//! A smoothed-aggregation algebraic multigrid V-cycle (Vaněk, Mandel & Brezina 1996), the
//! preconditioner of [`crate::linear::Pcg`] for the pressure Poisson matrix (`amg-cg`).
//!
//! Setup, for each level from the assembled matrix down: strong connections
//! `|a_ij| >= theta sqrt(a_ii a_jj)` (`theta` [`THETA`] on the finest level, halved on each
//! coarser one); aggregates grown greedily, in row order, from a node and its strong
//! neighbours (the leftovers then joined to a neighbouring aggregate); the tentative
//! prolongator `P_t`, the constant vector on each aggregate, smoothed by one damped Jacobi
//! step of the filtered matrix `A_F` (the strong connections, the weak ones added to the
//! diagonal): `P = (I - omega D_F^-1 A_F) P_t`, `omega = 4 / (3 rho)`, `rho` the Gershgorin
//! bound of `D_F^-1 A_F`; the Galerkin coarse matrix `P^T A P`. Coarsening stops at
//! [`COARSE_MAX`] rows, solved by a dense Cholesky factorisation.
//!
//! The cycle smooths with Gauss-Seidel sweeps in fixed blocks of [`GS_BLOCK`] rows
//! (Gauss-Seidel inside a block, Jacobi between blocks: a hybrid that runs the blocks in
//! parallel), forward before the coarse correction and backward after it, so that the cycle
//! is a symmetric positive definite operator and conjugate gradients may use it. The blocks
//! and the row chunks of the setup do not depend on the thread count, and every sum runs in a
//! fixed order: the cycle and the setup give the same bits on one thread and on many.

use crate::linear::{update_each, SparseSystem};
use rayon::prelude::*;
use std::ops::Range;

/// Rows of the coarsest level (or fewer): solved directly.
pub const COARSE_MAX: usize = 200;
/// Rows of one hybrid Gauss-Seidel block.
pub const GS_BLOCK: usize = 1024;
/// Strength threshold `theta` of the finest level.
pub const THETA: f64 = 0.05;
/// Most levels (the coarsest included).
const MAX_LEVELS: usize = 12;
/// Rows of one chunk of the parallel setup.
const ROW_CHUNK: usize = 256;

/// A borrowed square or rectangular matrix in compressed rows (columns in any order, each at
/// most once a row), with its diagonal (square matrices; empty otherwise).
#[derive(Clone, Copy, Debug)]
pub struct View<'a> {
    /// Number of columns.
    pub n_cols: usize,
    /// Row starts (length rows + 1).
    pub row_ptr: &'a [usize],
    /// Column of each entry.
    pub col: &'a [usize],
    /// Value of each entry.
    pub val: &'a [f64],
    /// The diagonal.
    pub diag: &'a [f64],
}

impl<'a> View<'a> {
    /// The assembled system.
    pub fn of(a: &'a SparseSystem) -> Self {
        Self {
            n_cols: a.n(),
            row_ptr: &a.row_ptr,
            col: &a.col,
            val: &a.val,
            diag: &a.diag,
        }
    }

    /// Number of rows.
    pub fn n_rows(&self) -> usize {
        self.row_ptr.len() - 1
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.val.len()
    }

    #[inline(always)]
    fn row(&self, i: usize) -> (&'a [usize], &'a [f64]) {
        let (a, b) = (self.row_ptr[i], self.row_ptr[i + 1]);
        (&self.col[a..b], &self.val[a..b])
    }

    #[inline(always)]
    fn row_dot(&self, i: usize, x: &[f64]) -> f64 {
        let (c, v) = self.row(i);
        c.iter().zip(v).map(|(&c, &v)| v * x[c]).sum()
    }

    /// `y = A x`.
    pub fn mul(&self, x: &[f64], y: &mut [f64]) {
        update_each(y, |i, yi| *yi = self.row_dot(i, x));
    }

    /// `y += A x`.
    pub fn mul_add(&self, x: &[f64], y: &mut [f64]) {
        update_each(y, |i, yi| *yi += self.row_dot(i, x));
    }

    /// The transpose (its rows in increasing column order of `self`).
    pub fn transpose(&self) -> Csr {
        let m = self.n_cols;
        let mut row_ptr = vec![0usize; m + 1];
        for &c in self.col {
            row_ptr[c + 1] += 1;
        }
        for j in 0..m {
            row_ptr[j + 1] += row_ptr[j];
        }
        let mut next = row_ptr.clone();
        let mut col = vec![0; self.nnz()];
        let mut val = vec![0.0; self.nnz()];
        for i in 0..self.n_rows() {
            let (c, v) = self.row(i);
            for (&c, &v) in c.iter().zip(v) {
                let k = next[c];
                next[c] += 1;
                col[k] = i;
                val[k] = v;
            }
        }
        Csr {
            n_cols: self.n_rows(),
            row_ptr,
            col,
            val,
            diag: Vec::new(),
        }
    }

    /// `self * b`, by chunks of rows with a dense accumulator each; each entry sums its
    /// products in the order of the rows of `b` it meets, so the result does not depend on
    /// threads. The diagonal is kept when the product is square.
    pub fn matmul(&self, b: &View<'_>) -> Csr {
        assert_eq!(self.n_cols, b.n_rows());
        let m = b.n_cols;
        build_rows(self.n_rows(), m, true, |rows, out| {
            // The accumulator is zero between rows; `seen` lists the columns of the row in
            // the order of their first product (branch-free: a column is written at the end
            // of the list each time, and the end moves only on a first touch).
            let mut acc = vec![0.0f64; m];
            let mut mark = vec![usize::MAX; m];
            let mut seen = vec![0usize; m + 1];
            for i in rows {
                let mut len = 0;
                let (ac, av) = self.row(i);
                for (&k, &aik) in ac.iter().zip(av) {
                    let (bc, bv) = b.row(k);
                    for (&j, &bkj) in bc.iter().zip(bv) {
                        seen[len] = j;
                        len += usize::from(mark[j] != i);
                        mark[j] = i;
                        acc[j] += aik * bkj;
                    }
                }
                for &j in &seen[..len] {
                    out.col.push(j);
                    out.val.push(acc[j]);
                    acc[j] = 0.0;
                }
                out.end_row();
            }
        })
    }
}

/// An owned matrix in compressed rows (see [`View`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Csr {
    /// Number of columns.
    pub n_cols: usize,
    /// Row starts (length rows + 1).
    pub row_ptr: Vec<usize>,
    /// Column of each entry.
    pub col: Vec<usize>,
    /// Value of each entry.
    pub val: Vec<f64>,
    /// The diagonal (square matrices; empty otherwise).
    pub diag: Vec<f64>,
}

impl Csr {
    /// The borrowed form.
    pub fn view(&self) -> View<'_> {
        View {
            n_cols: self.n_cols,
            row_ptr: &self.row_ptr,
            col: &self.col,
            val: &self.val,
            diag: &self.diag,
        }
    }

    /// Number of rows.
    pub fn n_rows(&self) -> usize {
        self.row_ptr.len() - 1
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.val.len()
    }
}

/// The rows one chunk of [`build_rows`] writes.
struct ChunkOut {
    row: usize,
    ends: Vec<usize>,
    col: Vec<usize>,
    val: Vec<f64>,
    diag: Vec<f64>,
    square: bool,
}

impl ChunkOut {
    /// Closes the current row (entries pushed since the last one), taking its diagonal.
    fn end_row(&mut self) {
        let start = self.ends.last().copied().unwrap_or(0);
        if self.square {
            let i = self.row;
            let d = (start..self.col.len())
                .find(|&k| self.col[k] == i)
                .map_or(0.0, |k| self.val[k]);
            self.diag.push(d);
        }
        self.ends.push(self.col.len());
        self.row += 1;
    }
}

/// A matrix of `n_rows` rows built by `f(rows, out)` on fixed chunks of [`ROW_CHUNK`] rows (in
/// rayon when there are several), each row closed by `out.end_row()`; with `keep_diag` (and
/// square) the diagonal is taken from the entries, otherwise `f` pushes what it wants there.
fn build_rows(
    n_rows: usize,
    n_cols: usize,
    keep_diag: bool,
    f: impl Fn(Range<usize>, &mut ChunkOut) + Sync,
) -> Csr {
    let square = keep_diag && n_rows == n_cols;
    let chunk = |c: usize| {
        let rows = c * ROW_CHUNK..((c + 1) * ROW_CHUNK).min(n_rows);
        let mut out = ChunkOut {
            row: rows.start,
            ends: Vec::with_capacity(rows.len()),
            col: Vec::new(),
            val: Vec::new(),
            diag: Vec::new(),
            square,
        };
        f(rows, &mut out);
        out
    };
    let n_chunks = n_rows.div_ceil(ROW_CHUNK);
    let chunks: Vec<ChunkOut> = if n_chunks > 1 {
        (0..n_chunks).into_par_iter().map(chunk).collect()
    } else {
        (0..n_chunks).map(chunk).collect()
    };
    let nnz = chunks.iter().map(|c| c.col.len()).sum();
    let mut row_ptr = Vec::with_capacity(n_rows + 1);
    row_ptr.push(0);
    let mut col = Vec::with_capacity(nnz);
    let mut val = Vec::with_capacity(nnz);
    let mut diag = Vec::with_capacity(n_rows);
    for c in chunks {
        let base = col.len();
        row_ptr.extend(c.ends.iter().map(|e| base + e));
        col.extend_from_slice(&c.col);
        val.extend_from_slice(&c.val);
        diag.extend_from_slice(&c.diag);
    }
    Csr {
        n_cols,
        row_ptr,
        col,
        val,
        diag,
    }
}

/// The strong connections of a matrix, `|a_ij| >= theta sqrt(|a_ii a_jj|)`, `j != i`, as a
/// matrix of their own (entries in the stored order), its diagonal the filtered diagonal:
/// `a_ii` plus the weak connections of the row (where that stays positive; `a_ii`
/// otherwise).
pub fn strength(a: &View<'_>, theta: f64) -> Csr {
    let n = a.n_rows();
    let d = a.diag;
    build_rows(n, n, false, |rows, out| {
        for i in rows {
            let (cols, vals) = a.row(i);
            let mut fd = d[i];
            for (&j, &v) in cols.iter().zip(vals) {
                if j == i {
                    continue;
                }
                if v != 0.0 && v.abs() >= theta * (d[i] * d[j]).abs().sqrt() {
                    out.col.push(j);
                    out.val.push(v);
                } else {
                    fd += v;
                }
            }
            out.diag.push(if fd > 0.0 { fd } else { d[i] });
            out.end_row();
        }
    })
}

/// Aggregates (one aggregate index per row) and their number, from the strong connections
/// `strong` ([`strength`]).
///
/// First pass, in row order: a row with strong neighbours, all of them free, starts an
/// aggregate of itself and them. Second pass: a free row joins the first-pass aggregate of
/// its strongest neighbour among the aggregated ones. Third pass: what is left starts
/// aggregates with its free strong neighbours; a row without strong neighbours is an
/// aggregate of its own.
pub fn aggregate(strong: &Csr) -> (Vec<usize>, usize) {
    let n = strong.n_rows();
    let s = strong.view();
    const FREE: usize = usize::MAX;
    let mut agg = vec![FREE; n];
    let mut na = 0;
    for i in 0..n {
        if agg[i] != FREE {
            continue;
        }
        let (c, _) = s.row(i);
        if !c.is_empty() && c.iter().all(|&j| agg[j] == FREE) {
            agg[i] = na;
            for &j in c {
                agg[j] = na;
            }
            na += 1;
        }
    }
    // Second pass: decide from the first pass's aggregates only (not those joined here).
    let first = agg.clone();
    for i in 0..n {
        if first[i] != FREE {
            continue;
        }
        let (c, v) = s.row(i);
        let mut best: Option<(f64, usize)> = None;
        for (&j, &v) in c.iter().zip(v) {
            if first[j] != FREE && best.is_none_or(|(bs, _)| v.abs() > bs) {
                best = Some((v.abs(), first[j]));
            }
        }
        if let Some((_, g)) = best {
            agg[i] = g;
        }
    }
    for i in 0..n {
        if agg[i] != FREE {
            continue;
        }
        agg[i] = na;
        for &j in s.row(i).0 {
            if agg[j] == FREE {
                agg[j] = na;
            }
        }
        na += 1;
    }
    (agg, na)
}

/// The smoothed prolongator `(I - omega D_F^-1 A_F) P_t` of the aggregates (`P_t` the
/// indicator of each aggregate, `A_F` the filtered matrix: the strong connections `strong`
/// with its diagonal, [`strength`]).
pub fn smoothed_prolongator(strong: &Csr, agg: &[usize], n_agg: usize) -> Csr {
    let n = strong.n_rows();
    let s = strong.view();
    let fd = &strong.diag;
    // Gershgorin bound of the spectral radius of D_F^-1 A_F.
    let rho = (0..n)
        .map(|i| {
            if fd[i] > 0.0 {
                1.0 + s.row(i).1.iter().map(|v| v.abs()).sum::<f64>() / fd[i]
            } else {
                0.0
            }
        })
        .fold(1.0f64, f64::max);
    let omega = 4.0 / (3.0 * rho);
    build_rows(n, n_agg, false, |rows, out| {
        for i in rows {
            let start = out.col.len();
            let (w, first) = if fd[i] > 0.0 {
                (omega / fd[i], 1.0 - omega)
            } else {
                (0.0, 1.0)
            };
            out.col.push(agg[i]);
            out.val.push(first);
            let (c, v) = s.row(i);
            for (&j, &v) in c.iter().zip(v) {
                let g = agg[j];
                let v = -w * v;
                match out.col[start..].iter().position(|&c| c == g) {
                    Some(p) => out.val[start + p] += v,
                    None => {
                        out.col.push(g);
                        out.val.push(v);
                    }
                }
            }
            out.end_row();
        }
    })
}

/// A level's matrix laid out for the hybrid Gauss-Seidel sweeps: each row holds first its
/// entries in its own block up to the diagonal (`[row_ptr[i], lower_end[i])`), then the rest
/// of its block (to `inner_end[i]`), then the entries of other blocks.
#[derive(Clone, Debug, Default)]
struct Smoother {
    row_ptr: Vec<usize>,
    lower_end: Vec<usize>,
    inner_end: Vec<usize>,
    col: Vec<usize>,
    val: Vec<f64>,
    diag: Vec<f64>,
    inv_d: Vec<f64>,
}

impl Smoother {
    fn new(a: &View<'_>) -> Self {
        let mut s = Self::default();
        s.rebuild(a);
        s
    }

    /// Lays out `a` anew, in the buffers of the last layout. Each row keeps its place and
    /// its length: only its entries are reordered (each part in the order of `a`), so the
    /// rows are written in parallel, in place.
    fn rebuild(&mut self, a: &View<'_>) {
        let n = a.n_rows();
        let nnz = a.nnz();
        let base = a.row_ptr[0];
        self.row_ptr.clear();
        self.row_ptr.extend(a.row_ptr.iter().map(|&p| p - base));
        self.lower_end.resize(n, 0);
        self.inner_end.resize(n, 0);
        self.col.resize(nnz, 0);
        self.val.resize(nnz, 0.0);
        self.diag.clear();
        self.diag.extend_from_slice(a.diag);
        self.inv_d.clear();
        self.inv_d
            .extend(a.diag.iter().map(|&d| if d > 0.0 { 1.0 / d } else { 0.0 }));
        // Disjoint pieces of the outputs, one for each chunk of rows.
        let mut pieces = Vec::with_capacity(n.div_ceil(ROW_CHUNK));
        let (mut col, mut val) = (&mut self.col[..], &mut self.val[..]);
        let mut ends = self
            .lower_end
            .chunks_mut(ROW_CHUNK)
            .zip(self.inner_end.chunks_mut(ROW_CHUNK));
        for start in (0..n).step_by(ROW_CHUNK) {
            let end = (start + ROW_CHUNK).min(n);
            let len = self.row_ptr[end] - self.row_ptr[start];
            let (c, c_rest) = std::mem::take(&mut col).split_at_mut(len);
            let (v, v_rest) = std::mem::take(&mut val).split_at_mut(len);
            (col, val) = (c_rest, v_rest);
            let (lower, inner) = ends.next().expect("one chunk of ends a chunk of rows");
            pieces.push((start, c, v, lower, inner));
        }
        let row_ptr = &self.row_ptr;
        let lay_out = |(start, col, val, lower, inner): (
            usize,
            &mut [usize],
            &mut [f64],
            &mut [usize],
            &mut [usize],
        )| {
            let offset = row_ptr[start];
            for (r, (le, ie)) in lower.iter_mut().zip(inner.iter_mut()).enumerate() {
                let i = start + r;
                let lo = i / GS_BLOCK * GS_BLOCK;
                let hi = (lo + GS_BLOCK).min(n);
                let part = |j: usize| {
                    if j < lo || j >= hi {
                        2
                    } else if j <= i {
                        0
                    } else {
                        1
                    }
                };
                let (c, v) = a.row(i);
                let (mut n0, mut n1) = (0, 0);
                for &j in c {
                    match part(j) {
                        0 => n0 += 1,
                        1 => n1 += 1,
                        _ => {}
                    }
                }
                let first = row_ptr[i];
                let mut next = [first, first + n0, first + n0 + n1];
                (*le, *ie) = (next[1], next[2]);
                for (&j, &v) in c.iter().zip(v) {
                    let k = &mut next[part(j)];
                    col[*k - offset] = j;
                    val[*k - offset] = v;
                    *k += 1;
                }
            }
        };
        if pieces.len() > 1 {
            pieces.into_par_iter().for_each(lay_out);
        } else {
            pieces.into_iter().for_each(lay_out);
        }
    }

    fn n(&self) -> usize {
        self.diag.len()
    }

    #[inline(always)]
    fn dot(&self, k: Range<usize>, x: &[f64]) -> f64 {
        self.col[k.clone()]
            .iter()
            .zip(&self.val[k])
            .map(|(&c, &v)| v * x[c])
            .sum()
    }

    /// `x = M^-1 b` (one forward sweep from zero, `M` the block-lower part of the matrix with
    /// its diagonal) and `res = b - A x`.
    fn forward_and_residual(&self, b: &[f64], x: &mut [f64], res: &mut [f64]) {
        let block = |(k, (xb, rb)): (usize, (&mut [f64], &mut [f64]))| {
            let lo = k * GS_BLOCK;
            for (r, i) in (lo..lo + xb.len()).enumerate() {
                let mut s = b[i];
                for k in self.row_ptr[i]..self.lower_end[i] {
                    let j = self.col[k];
                    if j < i {
                        s -= self.val[k] * xb[j - lo];
                    }
                }
                let xi = s * self.inv_d[i];
                xb[r] = xi;
                // What the row leaves of b, its upper part still to come.
                rb[r] = s - self.diag[i] * xi;
            }
        };
        if self.n() >= 2 * GS_BLOCK {
            x.par_chunks_mut(GS_BLOCK)
                .zip(res.par_chunks_mut(GS_BLOCK))
                .enumerate()
                .for_each(block);
        } else {
            x.chunks_mut(GS_BLOCK)
                .zip(res.chunks_mut(GS_BLOCK))
                .enumerate()
                .for_each(block);
        }
        // The upper part of each row, and the other blocks: x is final now.
        let x: &[f64] = x;
        update_each(res, |i, r| {
            *r -= self.dot(self.lower_end[i]..self.row_ptr[i + 1], x)
        });
    }

    /// One backward sweep `x += M^-T (b - A x)`, `old` a copy of `x`.
    fn backward(&self, b: &[f64], x: &mut [f64], old: &[f64]) {
        let block = |(k, xb): (usize, &mut [f64])| {
            let lo = k * GS_BLOCK;
            for i in (lo..lo + xb.len()).rev() {
                let mut s = b[i] - self.dot(self.inner_end[i]..self.row_ptr[i + 1], old);
                for k in self.row_ptr[i]..self.inner_end[i] {
                    s -= self.val[k] * xb[self.col[k] - lo];
                }
                xb[i - lo] += s * self.inv_d[i];
            }
        };
        if self.n() >= 2 * GS_BLOCK {
            x.par_chunks_mut(GS_BLOCK).enumerate().for_each(block);
        } else {
            x.chunks_mut(GS_BLOCK).enumerate().for_each(block);
        }
    }
}

/// One level of the hierarchy above the coarsest: its matrix for the smoother, the
/// prolongator from the next coarser level and its transpose, and work vectors.
#[derive(Clone, Debug, Default)]
struct Level {
    smoother: Smoother,
    p: Csr,
    r: Csr,
    res: Vec<f64>,
    old: Vec<f64>,
    bc: Vec<f64>,
    xc: Vec<f64>,
}

/// A dense Cholesky factor (lower, row-major); pivots at round-off are dropped (their
/// unknown set to zero), so that a semidefinite matrix still gives a symmetric operator.
#[derive(Clone, Debug, Default)]
struct Dense {
    n: usize,
    l: Vec<f64>,
    keep: Vec<bool>,
}

impl Dense {
    fn factor(a: &View<'_>) -> Self {
        let n = a.n_rows();
        let mut l = vec![0.0; n * n];
        for i in 0..n {
            let (c, v) = a.row(i);
            for (&j, &v) in c.iter().zip(v) {
                l[i * n + j] += v;
            }
        }
        let scale = (0..n).fold(0.0f64, |m, i| m.max(l[i * n + i].abs()));
        let mut keep = vec![true; n];
        for j in 0..n {
            let mut djj = l[j * n + j];
            for k in 0..j {
                djj -= l[j * n + k] * l[j * n + k];
            }
            if !(djj > 1e-13 * scale) {
                keep[j] = false;
                for i in j..n {
                    l[i * n + j] = 0.0;
                }
                continue;
            }
            let ljj = djj.sqrt();
            l[j * n + j] = ljj;
            for i in j + 1..n {
                let mut s = l[i * n + j];
                for k in 0..j {
                    s -= l[i * n + k] * l[j * n + k];
                }
                l[i * n + j] = s / ljj;
            }
        }
        // Only the lower triangle is used.
        Self { n, l, keep }
    }

    fn solve(&self, b: &[f64], x: &mut [f64]) {
        let n = self.n;
        let l = &self.l;
        for i in 0..n {
            if !self.keep[i] {
                x[i] = 0.0;
                continue;
            }
            let mut s = b[i];
            for k in 0..i {
                s -= l[i * n + k] * x[k];
            }
            x[i] = s / l[i * n + i];
        }
        for i in (0..n).rev() {
            if !self.keep[i] {
                x[i] = 0.0;
                continue;
            }
            let mut s = x[i];
            for k in i + 1..n {
                s -= l[k * n + i] * x[k];
            }
            x[i] = s / l[i * n + i];
        }
    }
}

/// The hierarchy of one matrix and its V-cycle. The finest matrix is not copied: the cycle
/// is given it again ([`Amg::apply`]).
#[derive(Clone, Debug, Default)]
pub struct Amg {
    levels: Vec<Level>,
    /// The matrices below the finest, the coarsest last.
    coarse_a: Vec<Csr>,
    coarse: Dense,
    fine: (usize, usize),
}

/// What a hierarchy looks like (for reports and tests).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AmgShape {
    /// Rows of each level, finest first (the coarsest solved directly).
    pub rows: Vec<usize>,
    /// Stored entries of each level's matrix.
    pub nnz: Vec<usize>,
}

impl AmgShape {
    /// Operator complexity: all levels' entries over the finest level's.
    pub fn complexity(&self) -> f64 {
        self.nnz.iter().sum::<usize>() as f64 / self.nnz[0].max(1) as f64
    }
}

impl Amg {
    /// The hierarchy of `a` (symmetric, positive definite or semidefinite).
    pub fn setup(a: &SparseSystem) -> Self {
        let mut levels = Vec::new();
        let mut coarse_a: Vec<Csr> = Vec::new();
        let mut theta = THETA;
        loop {
            let cur = coarse_a.last().map_or(View::of(a), Csr::view);
            if cur.n_rows() <= COARSE_MAX || levels.len() + 1 >= MAX_LEVELS {
                break;
            }
            let strong = strength(&cur, theta);
            let (agg, na) = aggregate(&strong);
            if na == 0 || na * 10 > cur.n_rows() * 9 {
                // Coarsening stalls: solve this level directly.
                break;
            }
            let p = smoothed_prolongator(&strong, &agg, na);
            let r = p.view().transpose();
            let ac = r.view().matmul(&cur.matmul(&p.view()).view());
            let n = cur.n_rows();
            levels.push(Level {
                smoother: Smoother::new(&cur),
                p,
                r,
                res: vec![0.0; n],
                old: vec![0.0; n],
                bc: vec![0.0; na],
                xc: vec![0.0; na],
            });
            coarse_a.push(ac);
            theta *= 0.5;
        }
        let coarse = Dense::factor(&coarse_a.last().map_or(View::of(a), Csr::view));
        Self {
            levels,
            coarse_a,
            coarse,
            fine: (a.n(), a.nnz()),
        }
    }

    /// Carries the hierarchy over to `a`, a matrix of the same unknowns as the last one
    /// (reordered, some added or gone, the values moved on): the finest smoother is built from
    /// `a`, the rows of the finest prolongator follow their unknowns (`old_row[i]`: the row
    /// of `a`'s unknown `i` in the last matrix; `None`: new, left out of the coarse
    /// correction), and the coarser levels stay as they are. The cycle stays a symmetric
    /// positive definite operator (smoothing is still on `a`, the coarse correction
    /// `P C P^T` with `C` positive semidefinite); it approximates `a^-1` less well as `a`
    /// moves away from the matrix of the full setup. False (nothing changed) when the
    /// hierarchy has no level above the coarsest: its direct solve is of the old matrix.
    pub fn reuse(&mut self, a: &SparseSystem, old_row: &[Option<u32>]) -> bool {
        assert_eq!(
            old_row.len(),
            a.n(),
            "one old row for each row of the matrix"
        );
        let Some(level) = self.levels.first_mut() else {
            return false;
        };
        let old_p = &level.p;
        let mut p = Csr {
            n_cols: old_p.n_cols,
            row_ptr: Vec::with_capacity(a.n() + 1),
            col: Vec::with_capacity(old_p.nnz()),
            val: Vec::with_capacity(old_p.nnz()),
            diag: Vec::new(),
        };
        p.row_ptr.push(0);
        for o in old_row {
            if let Some(o) = o {
                let (c, v) = old_p.view().row(*o as usize);
                p.col.extend_from_slice(c);
                p.val.extend_from_slice(v);
            }
            p.row_ptr.push(p.col.len());
        }
        level.r = p.view().transpose();
        level.p = p;
        level.smoother.rebuild(&View::of(a));
        level.res.resize(a.n(), 0.0);
        level.old.resize(a.n(), 0.0);
        self.fine = (a.n(), a.nnz());
        true
    }

    /// Rows and entries of each level.
    pub fn shape(&self) -> AmgShape {
        let mut rows = vec![self.fine.0];
        let mut nnz = vec![self.fine.1];
        rows.extend(self.coarse_a.iter().map(Csr::n_rows));
        nnz.extend(self.coarse_a.iter().map(Csr::nnz));
        AmgShape { rows, nnz }
    }

    /// `x = B b`, one V-cycle from zero; `a` the matrix of the setup.
    pub fn apply(&mut self, a: &SparseSystem, b: &[f64], x: &mut [f64]) {
        debug_assert_eq!((a.n(), a.nnz()), self.fine);
        vcycle(&mut self.levels, &self.coarse, b, x);
    }
}

fn vcycle(levels: &mut [Level], coarse: &Dense, b: &[f64], x: &mut [f64]) {
    let Some((l, rest)) = levels.split_first_mut() else {
        coarse.solve(b, x);
        return;
    };
    l.smoother.forward_and_residual(b, x, &mut l.res);
    l.r.view().mul(&l.res, &mut l.bc);
    vcycle(rest, coarse, &l.bc, &mut l.xc);
    l.p.view().mul_add(&l.xc, x);
    l.old.copy_from_slice(x);
    l.smoother.backward(b, x, &l.old);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linear::SolverChoice;

    /// `-u''` on `n` points, Dirichlet at both ends (a tridiagonal 2, -1 matrix).
    fn poisson_1d(n: usize) -> SparseSystem {
        let rows: Vec<Vec<(usize, f64)>> = (0..n)
            .map(|i| {
                let mut r = vec![(i, 2.0)];
                if i > 0 {
                    r.push((i - 1, -1.0));
                }
                if i + 1 < n {
                    r.push((i + 1, -1.0));
                }
                r
            })
            .collect();
        SparseSystem::from_rows(&rows)
    }

    /// The five-point `-lap` on an `m x m` grid with a coefficient varying over a decade.
    /// `periodic`: wrapped, with node 0 held at zero (left out, as the PPE pins a particle);
    /// otherwise Dirichlet outside the grid.
    fn poisson_2d(m: usize, periodic: bool) -> SparseSystem {
        let coef = |i: usize, j: usize| 1.0 + 9.0 * ((i * 7 + j * 3) % 11) as f64 / 10.0;
        // Unknown index of grid node (i, j) (node 0 left out when periodic).
        let first = usize::from(periodic);
        let idx = |i: usize, j: usize| (i * m + j).checked_sub(first);
        let mut rows = Vec::new();
        for i in 0..m {
            for j in 0..m {
                let Some(me) = idx(i, j) else { continue };
                let mut r = vec![(me, 0.0)];
                let mut d = 0.0;
                let nbrs = [
                    (i as isize - 1, j as isize),
                    (i as isize + 1, j as isize),
                    (i as isize, j as isize - 1),
                    (i as isize, j as isize + 1),
                ];
                for (a, b) in nbrs {
                    let inside = a >= 0 && b >= 0 && (a as usize) < m && (b as usize) < m;
                    let (a, b) = if periodic {
                        (
                            a.rem_euclid(m as isize) as usize,
                            b.rem_euclid(m as isize) as usize,
                        )
                    } else if inside {
                        (a as usize, b as usize)
                    } else {
                        // A Dirichlet neighbour outside the grid.
                        d += 2.0;
                        continue;
                    };
                    let w = 0.5 * (coef(i, j) + coef(a, b));
                    d += w;
                    if let Some(o) = idx(a, b) {
                        r.push((o, -w));
                    }
                }
                r[0].1 = d;
                rows.push(r);
            }
        }
        SparseSystem::from_rows(&rows)
    }

    fn rhs(n: usize) -> Vec<f64> {
        (0..n).map(|i| (i as f64 * 0.37).sin() + 0.3).collect()
    }

    /// The direct solution of `a x = b`.
    fn cholesky(a: &SparseSystem, b: &[f64]) -> Vec<f64> {
        let mut x = vec![0.0; b.len()];
        SolverChoice::Cholesky
            .build(1e-12, 1)
            .solve(a, b, &mut x)
            .unwrap();
        x
    }

    /// Asserts that one V-cycle `B` of `amg` is a symmetric positive definite operator (on
    /// two fixed vectors `u`, `v`), `a` the matrix it serves; returns `(u, v, B u, B v)`.
    #[allow(clippy::type_complexity)]
    fn assert_spd_cycle(
        amg: &mut Amg,
        a: &SparseSystem,
    ) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = a.n();
        let u: Vec<f64> = (0..n).map(|i| (i as f64 * 0.71).sin()).collect();
        let v: Vec<f64> = (0..n).map(|i| (i as f64 * 1.93).cos() + 0.1).collect();
        let (mut bu, mut bv) = (vec![0.0; n], vec![0.0; n]);
        amg.apply(a, &u, &mut bu);
        amg.apply(a, &v, &mut bv);
        let d = |p: &[f64], q: &[f64]| p.iter().zip(q).map(|(x, y)| x * y).sum::<f64>();
        let (ubv, vbu) = (d(&u, &bv), d(&v, &bu));
        let scale = d(&u, &u).sqrt() * d(&bv, &bv).sqrt();
        println!("n = {n}: u.Bv {ubv:.6e}, v.Bu {vbu:.6e}");
        assert!((ubv - vbu).abs() <= 1e-12 * scale, "{ubv} {vbu}");
        assert!(d(&u, &bu) > 0.0 && d(&v, &bv) > 0.0);
        (u, v, bu, bv)
    }

    fn max_abs(v: &[f64]) -> f64 {
        v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
    }

    fn max_diff(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()))
    }

    #[test]
    fn amg_cg_gives_cholesky_answer_on_poisson_matrices_in_few_iterations() {
        for (label, a) in [
            ("1d, 2000", poisson_1d(2000)),
            ("2d, 80 x 80", poisson_2d(80, false)),
            ("2d periodic pinned, 90 x 90", poisson_2d(90, true)),
        ] {
            let n = a.n();
            let b = rhs(n);
            let exact = cholesky(&a, &b);
            let tol = 1e-10;
            let mut x = vec![0.0; n];
            let rep = SolverChoice::AmgCg
                .build(tol, 500)
                .solve(&a, &b, &mut x)
                .unwrap();
            let mut xj = vec![0.0; n];
            let jac = SolverChoice::Cg
                .build(tol, 100_000)
                .solve(&a, &b, &mut xj)
                .unwrap();
            let shape = Amg::setup(&a).shape();
            let diff = max_diff(&x, &exact) / max_abs(&exact);
            println!(
                "{label}: amg-cg {} iterations (cg {}), residual {:.2e}, |x - x_chol| / |x| \
                 {diff:.2e}, levels {:?}, complexity {:.2}",
                rep.iterations,
                jac.iterations,
                rep.residual,
                shape.rows,
                shape.complexity()
            );
            assert!(rep.residual <= tol, "{label}: {rep:?}");
            assert_eq!(rep.residual, a.relative_residual(&x, &b));
            assert!(diff < 1e-6, "{label}: {diff}");
            assert!(rep.iterations <= 30, "{label}: {rep:?}");
            assert!(
                5 * rep.iterations < jac.iterations,
                "{label}: {rep:?} {jac:?}"
            );
            assert!(shape.rows.len() >= 2 && *shape.rows.last().unwrap() <= COARSE_MAX);
            assert!(shape.complexity() < 2.5, "{label}: {shape:?}");
        }
    }

    #[test]
    fn v_cycle_is_a_symmetric_positive_definite_operator() {
        for a in [poisson_1d(700), poisson_2d(75, true), poisson_2d(40, false)] {
            let n = a.n();
            let mut amg = Amg::setup(&a);
            let (u, v, bu, bv) = assert_spd_cycle(&mut amg, &a);
            // Linear: B (u + 2 v) = B u + 2 B v.
            let w: Vec<f64> = u.iter().zip(&v).map(|(p, q)| p + 2.0 * q).collect();
            let mut bw = vec![0.0; n];
            amg.apply(&a, &w, &mut bw);
            let lin: Vec<f64> = bu.iter().zip(&bv).map(|(p, q)| p + 2.0 * q).collect();
            assert!(max_diff(&bw, &lin) <= 1e-12 * max_abs(&lin));
        }
    }

    /// `a` with its unknowns reordered (new unknown `i` is old `order[i]`) and each value
    /// `a_ij` scaled by `1 + eps c_ij` (`c` symmetric in the old indices, so the matrix stays
    /// symmetric; the diagonal rebuilt to keep each row's sum), its rows named by their old
    /// index.
    fn reordered(a: &SparseSystem, order: &[usize], eps: f64) -> SparseSystem {
        let n = a.n();
        let mut new_of = vec![0; n];
        for (i, &o) in order.iter().enumerate() {
            new_of[o] = i;
        }
        let c = |p: usize, q: usize| ((p.min(q) * 13 + p.max(q) * 5) % 17) as f64 / 16.0;
        let rows: Vec<Vec<(usize, f64)>> = order
            .iter()
            .map(|&o| {
                let (cols, vals) = View::of(a).row(o);
                let (mut e, mut off, mut sum) = (vec![(new_of[o], 0.0)], 0.0, 0.0);
                for (&j, &v) in cols.iter().zip(vals) {
                    sum += v;
                    if j != o {
                        let w = v * (1.0 + eps * c(o, j));
                        off += w;
                        e.push((new_of[j], w));
                    }
                }
                // The old row sum (Dirichlet part) kept, the off-diagonals scaled.
                e[0].1 = sum - off;
                e
            })
            .collect();
        SparseSystem::from_rows(&rows).with_row_keys(order.iter().map(|&o| o as u32).collect())
    }

    #[test]
    fn a_carried_hierarchy_follows_its_unknowns_and_stays_positive_definite() {
        use crate::linear::LinearSolver;
        let a = poisson_2d(60, false);
        let n = a.n();
        let keyed = a.clone().with_row_keys((0..n as u32).collect());
        // Every unknown moved, locally as cell-sorted particles move (neighbours swapped, all
        // shifted by five), and the values changed by up to 5 %.
        let order: Vec<usize> = (0..n).map(|i| ((i ^ 1) + 5) % n).collect();
        let moved = reordered(&a, &order, 0.05);
        assert!(moved.asymmetry() < 1e-14, "{}", moved.asymmetry());
        let b = rhs(n);
        let exact = cholesky(&moved, &b);
        let tol = 1e-10;
        let mut solver = crate::linear::AmgCg::new(tol, 500);
        let mut x = vec![0.0; n];
        let first = solver.solve(&keyed, &b, &mut x).unwrap();
        assert!(!first.reused_setup);
        let mut x = vec![0.0; n];
        let carried = solver.solve(&moved, &b, &mut x).unwrap();
        assert!(carried.reused_setup, "{carried:?}");
        assert_eq!(solver.precond.setups(), (1, 1));
        let diff = max_diff(&x, &exact) / max_abs(&exact);
        // The same hierarchy with the rows not followed (named as if nothing moved).
        let mut blind = crate::linear::AmgCg::new(tol, 500);
        blind.solve(&keyed, &b, &mut vec![0.0; n]).unwrap();
        let misnamed = moved.clone().with_row_keys((0..n as u32).collect());
        let lost = blind.solve(&misnamed, &b, &mut vec![0.0; n]).unwrap();
        println!(
            "first solve {} iterations, carried over {} (rows followed) and {} (not),              |x - x_chol| / |x| {diff:.2e}",
            first.iterations, carried.iterations, lost.iterations
        );
        assert!(carried.residual <= tol && diff < 1e-6, "{carried:?} {diff}");
        assert!(
            carried.iterations <= first.iterations + 4,
            "{carried:?} {first:?}"
        );
        assert!(
            lost.iterations > 2 * carried.iterations,
            "{lost:?} {carried:?}"
        );
        // The carried cycle is a symmetric positive definite operator of the new matrix.
        let mut amg = Amg::setup(&a);
        let old_row: Vec<Option<u32>> = order.iter().map(|&o| Some(o as u32)).collect();
        assert!(amg.reuse(&moved, &old_row));
        assert_spd_cycle(&mut amg, &moved);
    }

    #[test]
    fn the_hierarchy_is_built_anew_when_carrying_it_stops_paying() {
        use crate::linear::{AmgPreconditioner, Preconditioner, REUSE_RATE};
        let a = poisson_2d(40, false);
        let n = a.n();
        let keyed = a.clone().with_row_keys((0..n as u32).collect());
        let mut p = AmgPreconditioner::default();
        // Unnamed rows: built each time.
        assert!(!p.setup(&a).unwrap());
        p.solved(10, 1e-8);
        assert!(!p.setup(&a).unwrap());
        assert_eq!(p.setups(), (2, 0));
        // Named rows: carried while the convergence rate holds.
        assert!(!p.setup(&keyed).unwrap());
        let base = 1e-8f64;
        p.solved(10, base);
        assert!(p.setup(&keyed).unwrap());
        p.solved(10, base.powf(REUSE_RATE * 1.01));
        assert!(p.setup(&keyed).unwrap());
        // Slower than REUSE_RATE of the first solve after the build: built anew.
        p.solved(10, base.powf(REUSE_RATE * 0.99));
        assert!(!p.setup(&keyed).unwrap());
        assert_eq!(p.setups(), (4, 2));
        // One row not found in the last system: built anew.
        p.solved(10, base);
        let renamed = a.clone().with_row_keys(
            (0..n as u32)
                .map(|k| if k == 7 { n as u32 } else { k })
                .collect(),
        );
        assert!(!p.setup(&renamed).unwrap());
        assert_eq!(p.setups(), (5, 2));
        // A carried hierarchy gets three times the iterations the build's rate predicts.
        p.solved(10, base);
        assert!(p.setup(&renamed).unwrap());
        // (ln 1e-4 / (ln 1e-8 / 10) = 5 iterations predicted, to round-off.)
        let budget = p.carried_budget(1e-4).unwrap();
        assert!((25..=26).contains(&budget), "{budget}");
    }

    #[test]
    fn amg_cg_is_bit_identical_on_one_and_two_threads() {
        // Large enough for the rayon paths on the finest level and the hybrid blocks.
        let a = poisson_2d(110, true);
        let b = rhs(a.n());
        let solve = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut x = vec![0.5; a.n()];
                let rep = SolverChoice::AmgCg
                    .build(1e-9, 500)
                    .solve(&a, &b, &mut x)
                    .unwrap();
                (rep.iterations, rep.residual.to_bits(), x)
            })
        };
        let one = solve(1);
        assert_eq!(one, solve(2));
        assert_eq!(one, solve(2));
    }

    #[test]
    fn aggregates_cover_every_row_and_the_prolongator_keeps_constants_inside() {
        let sys = poisson_2d(30, false);
        let a = View::of(&sys);
        let strong = strength(&a, THETA);
        let (agg, na) = aggregate(&strong);
        assert!(agg.iter().all(|&g| g < na));
        let mut size = vec![0; na];
        agg.iter().for_each(|&g| size[g] += 1);
        assert!(size.iter().all(|&s| s > 0));
        println!("{} rows, {na} aggregates", a.n_rows());
        assert!(na * 3 < a.n_rows(), "{na}");
        // P 1 = (I - omega D^-1 A) 1: 1 where the row sums of A vanish (away from the
        // Dirichlet edges).
        let p = smoothed_prolongator(&strong, &agg, na);
        let mut p1 = vec![0.0; a.n_rows()];
        p.view().mul(&vec![1.0; na], &mut p1);
        for i in 1..29 {
            for j in 1..29 {
                assert!((p1[i * 30 + j] - 1.0).abs() < 1e-12, "{i} {j}");
            }
        }
        // The Galerkin product is symmetric, with the diagonal kept.
        let ac = p
            .view()
            .transpose()
            .view()
            .matmul(&a.matmul(&p.view()).view());
        let dense = |m: &Csr| {
            let mut d = vec![0.0; na * na];
            for i in 0..na {
                for k in m.row_ptr[i]..m.row_ptr[i + 1] {
                    d[i * na + m.col[k]] += m.val[k];
                }
            }
            d
        };
        let (d, t) = (dense(&ac), dense(&ac.view().transpose()));
        assert!(max_diff(&d, &t) < 1e-12 * max_abs(&d));
        for i in 0..na {
            assert_eq!(ac.diag[i], d[i * na + i]);
        }
    }
}
