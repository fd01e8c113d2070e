//! The sparse pressure system and the solvers behind [`LinearSolver`]: faer's sparse LU,
//! faer's sparse Cholesky (the assembled operator is symmetric: each row is scaled by its
//! particle volume), and, in rayon, a Jacobi-preconditioned BiCGSTAB (van der Vorst 1992)
//! and preconditioned conjugate gradients (Hestenes & Stiefel 1952; the operator is
//! symmetric positive definite) with a Jacobi or a multigrid ([`crate::amg`])
//! preconditioner. The Krylov solvers share the vector kernels (`dot`, `axpy_into`,
//! `update_each`), and start from the `x` they are given.
//!
//! Every solver reports the true relative residual `||b - A x|| / ||b||`, computed here
//! with the assembled matrix, not the solver's own estimate.

use crate::amg::Amg;
use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, Side};
use rayon::prelude::*;
use std::time::Instant;

/// Rows below this length run serially (rayon overhead).
pub(crate) const PAR_MIN: usize = 4096;

/// A square sparse matrix in compressed rows, with its diagonal kept apart for Jacobi.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SparseSystem {
    /// Row starts into `col` / `val` (length `n + 1`).
    pub row_ptr: Vec<usize>,
    /// Column of each stored entry.
    pub col: Vec<usize>,
    /// Value of each stored entry.
    pub val: Vec<f64>,
    /// The diagonal.
    pub diag: Vec<f64>,
    /// What each row's unknown is, as a key that names the same unknown in the next step's
    /// system (a particle's id), so that a solver may carry what it learnt from one system
    /// to the next ([`AmgPreconditioner`]); empty: rows not named. Keys are distinct and
    /// small (below a few times the number of rows: a solver may keep a table of them).
    pub row_key: Vec<u32>,
}

/// Consecutive rows of a [`SparseSystem`] and their right-hand sides, written by one task of
/// a parallel assembly ([`SparseSystem::from_blocks`]): no allocation per row.
#[derive(Clone, Debug, Default)]
pub struct RowBlock {
    row: usize,
    ends: Vec<usize>,
    col: Vec<usize>,
    val: Vec<f64>,
    diag: Vec<f64>,
    rhs: Vec<f64>,
}

impl RowBlock {
    /// Opens row `row` (its index in the whole system).
    #[inline]
    pub fn start_row(&mut self, row: usize) {
        self.row = row;
    }

    /// Adds entry `(col, val)` to the open row (no column twice in a row).
    #[inline(always)]
    pub fn push(&mut self, col: usize, val: f64) {
        self.col.push(col);
        self.val.push(val);
    }

    /// Sets the value of the open row's `k`-th entry.
    #[inline]
    pub fn set(&mut self, k: usize, val: f64) {
        let start = self.ends.last().copied().unwrap_or(0);
        self.val[start + k] = val;
    }

    /// Closes the open row with right-hand side `b`, taking its diagonal from its entries.
    pub fn end_row(&mut self, b: f64) {
        let start = self.ends.last().copied().unwrap_or(0);
        let row = self.row;
        let d = (start..self.col.len())
            .filter(|&k| self.col[k] == row)
            .map(|k| self.val[k])
            .sum();
        self.diag.push(d);
        self.rhs.push(b);
        self.ends.push(self.col.len());
    }
}

impl SparseSystem {
    /// The system of the rows of `blocks`, in order, and its right-hand side; the blocks are
    /// joined in parallel.
    pub fn from_blocks(blocks: &[RowBlock]) -> (Self, Vec<f64>) {
        let n: usize = blocks.iter().map(|b| b.ends.len()).sum();
        let nnz: usize = blocks.iter().map(|b| b.col.len()).sum();
        let mut row_ptr = vec![0usize; n + 1];
        let mut col = vec![0usize; nnz];
        let mut val = vec![0.0; nnz];
        let mut diag = vec![0.0; n];
        let mut rhs = vec![0.0; n];
        // Each block's pieces of the outputs.
        struct Piece<'a> {
            blk: &'a RowBlock,
            base: usize,
            row_ptr: &'a mut [usize],
            col: &'a mut [usize],
            val: &'a mut [f64],
            diag: &'a mut [f64],
            rhs: &'a mut [f64],
        }
        let mut pieces = Vec::with_capacity(blocks.len());
        let (mut rp, mut c, mut v) = (&mut row_ptr[1..], &mut col[..], &mut val[..]);
        let (mut d, mut b) = (&mut diag[..], &mut rhs[..]);
        let mut base = 0;
        for blk in blocks {
            let (rows, len) = (blk.ends.len(), blk.col.len());
            let (rp0, rp1) = std::mem::take(&mut rp).split_at_mut(rows);
            let (c0, c1) = std::mem::take(&mut c).split_at_mut(len);
            let (v0, v1) = std::mem::take(&mut v).split_at_mut(len);
            let (d0, d1) = std::mem::take(&mut d).split_at_mut(rows);
            let (b0, b1) = std::mem::take(&mut b).split_at_mut(rows);
            (rp, c, v, d, b) = (rp1, c1, v1, d1, b1);
            pieces.push(Piece {
                blk,
                base,
                row_ptr: rp0,
                col: c0,
                val: v0,
                diag: d0,
                rhs: b0,
            });
            base += len;
        }
        let join = |p: Piece<'_>| {
            for (r, e) in p.row_ptr.iter_mut().zip(&p.blk.ends) {
                *r = p.base + e;
            }
            p.col.copy_from_slice(&p.blk.col);
            p.val.copy_from_slice(&p.blk.val);
            p.diag.copy_from_slice(&p.blk.diag);
            p.rhs.copy_from_slice(&p.blk.rhs);
        };
        if nnz >= PAR_MIN {
            pieces.into_par_iter().for_each(join);
        } else {
            pieces.into_iter().for_each(join);
        }
        let a = Self {
            row_ptr,
            col,
            val,
            diag,
            row_key: Vec::new(),
        };
        (a, rhs)
    }

    /// From rows of `(column, value)` entries (no duplicate columns within a row).
    pub fn from_rows(rows: &[Vec<(usize, f64)>]) -> Self {
        let n = rows.len();
        let mut row_ptr = Vec::with_capacity(n + 1);
        row_ptr.push(0);
        let nnz: usize = rows.iter().map(Vec::len).sum();
        let mut col = Vec::with_capacity(nnz);
        let mut val = Vec::with_capacity(nnz);
        let mut diag = vec![0.0; n];
        for (i, r) in rows.iter().enumerate() {
            for &(c, v) in r {
                if c == i {
                    diag[i] += v;
                }
                col.push(c);
                val.push(v);
            }
            row_ptr.push(col.len());
        }
        Self {
            row_ptr,
            col,
            val,
            diag,
            row_key: Vec::new(),
        }
    }

    /// The same system with its rows named by `keys` (one a row, each once).
    pub fn with_row_keys(mut self, keys: Vec<u32>) -> Self {
        assert_eq!(keys.len(), self.n(), "one key a row");
        self.row_key = keys;
        self
    }

    /// Number of rows.
    pub fn n(&self) -> usize {
        self.diag.len()
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.val.len()
    }

    fn row_dot(&self, i: usize, x: &[f64]) -> f64 {
        let (a, b) = (self.row_ptr[i], self.row_ptr[i + 1]);
        self.col[a..b]
            .iter()
            .zip(&self.val[a..b])
            .map(|(&c, &v)| v * x[c])
            .sum()
    }

    /// `y = A x`.
    pub fn mul(&self, x: &[f64], y: &mut [f64]) {
        if y.len() >= PAR_MIN {
            y.par_iter_mut()
                .with_min_len(1024)
                .enumerate()
                .for_each(|(i, yi)| *yi = self.row_dot(i, x));
        } else {
            for (i, yi) in y.iter_mut().enumerate() {
                *yi = self.row_dot(i, x);
            }
        }
    }

    /// `r = b - A x`; returns `||r||`.
    pub fn residual_into(&self, x: &[f64], b: &[f64], r: &mut [f64]) -> f64 {
        axpy_into(r, |i| b[i] - self.row_dot(i, x));
        dot(r, r).sqrt()
    }

    /// The true relative residual `||b - A x|| / ||b||` (`||b - A x||` when `b = 0`).
    pub fn relative_residual(&self, x: &[f64], b: &[f64]) -> f64 {
        let mut r = vec![0.0; b.len()];
        let rn = self.residual_into(x, b, &mut r);
        let nb = dot(b, b).sqrt();
        if nb > 0.0 {
            rn / nb
        } else {
            rn
        }
    }

    /// Largest `|A_ij - A_ji|` over stored entries, relative to the largest diagonal.
    pub fn asymmetry(&self) -> f64 {
        let mut worst = 0.0f64;
        for i in 0..self.n() {
            for k in self.row_ptr[i]..self.row_ptr[i + 1] {
                let j = self.col[k];
                let a = self.val[k];
                let (lo, hi) = (self.row_ptr[j], self.row_ptr[j + 1]);
                let t = self.col[lo..hi]
                    .iter()
                    .position(|&c| c == i)
                    .map_or(0.0, |p| self.val[lo + p]);
                worst = worst.max((a - t).abs());
            }
        }
        worst
            / self
                .diag
                .iter()
                .fold(0.0f64, |m, d| m.max(d.abs()))
                .max(1e-300)
    }

    /// The matrix as a faer sparse column matrix (built from triplets).
    pub fn to_faer(&self) -> Result<SparseColMat<usize, f64>, String> {
        let mut t = Vec::with_capacity(self.nnz());
        for i in 0..self.n() {
            for k in self.row_ptr[i]..self.row_ptr[i + 1] {
                t.push(Triplet::new(i, self.col[k], self.val[k]));
            }
        }
        SparseColMat::try_new_from_triplets(self.n(), self.n(), &t).map_err(|e| format!("{e:?}"))
    }
}

/// `f(i, &mut out[i])` for every `i` (in place: `x += alpha p`), in rayon above `PAR_MIN`.
pub(crate) fn update_each(out: &mut [f64], f: impl Fn(usize, &mut f64) + Sync) {
    if out.len() >= PAR_MIN {
        out.par_iter_mut()
            .with_min_len(2048)
            .enumerate()
            .for_each(|(i, o)| f(i, o));
    } else {
        for (i, o) in out.iter_mut().enumerate() {
            f(i, o);
        }
    }
}

/// `out[i] = f(i)` for every `i`.
fn axpy_into(out: &mut [f64], f: impl Fn(usize) -> f64 + Sync) {
    update_each(out, |i, o| *o = f(i));
}

/// The Jacobi preconditioner: `inv_d[i] = 1 / diag[i]` (1 where the diagonal is zero).
fn jacobi_inverse(diag: &[f64], inv_d: &mut Vec<f64>) {
    inv_d.clear();
    inv_d.extend(diag.iter().map(|&d| if d != 0.0 { 1.0 / d } else { 1.0 }));
}

/// Length of the serial leaves of the parallel dot product.
const DOT_LEAF: usize = 2048;

/// `a . b`, in rayon above `PAR_MIN`. The parallel sum follows a fixed tree (halves down to
/// `DOT_LEAF`), so that its rounding does not depend on how rayon schedules it (its adaptive
/// `sum` does, run to run when the cores are busy) and the Krylov solvers are reproducible.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    if a.len() >= PAR_MIN {
        dot_tree(a, b)
    } else {
        a.iter().zip(b).map(|(x, y)| x * y).sum()
    }
}

fn dot_tree(a: &[f64], b: &[f64]) -> f64 {
    if a.len() <= DOT_LEAF {
        return a.iter().zip(b).map(|(x, y)| x * y).sum();
    }
    let mid = a.len() / 2;
    let (l, r) = rayon::join(
        || dot_tree(&a[..mid], &b[..mid]),
        || dot_tree(&a[mid..], &b[mid..]),
    );
    l + r
}

/// What one solve did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolveReport {
    /// Krylov iterations (0 for direct solvers).
    pub iterations: u32,
    /// True relative residual `||b - A x|| / ||b||` of the returned solution.
    pub residual: f64,
    /// Seconds spent factorising (direct solvers) or setting up the preconditioner (`amg-cg`;
    /// 0 for the other Krylov solvers).
    pub factorisation_s: f64,
    /// Whether the preconditioner was carried over from the last system instead of set up
    /// anew (`amg-cg`, [`AmgPreconditioner`]).
    pub reused_setup: bool,
    /// Seconds spent solving (triangular solves, or the Krylov iterations).
    pub solve_s: f64,
}

/// A solver of `A x = b` for the assembled pressure system.
pub trait LinearSolver: Send + Sync {
    /// Its `--opt solver=` name.
    fn name(&self) -> &'static str;
    /// Solves `A x = b`; `x` holds the initial guess on entry (Krylov) and the solution on exit.
    fn solve(&mut self, a: &SparseSystem, b: &[f64], x: &mut [f64]) -> Result<SolveReport, String>;
}

/// Which linear solver (`--opt solver=`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolverChoice {
    /// faer sparse LU with partial pivoting.
    Lu,
    /// faer sparse Cholesky (LL^T) of the symmetric operator.
    Cholesky,
    /// Jacobi-preconditioned BiCGSTAB.
    Bicgstab,
    /// Jacobi-preconditioned conjugate gradients (the operator must be symmetric positive
    /// definite).
    Cg,
    /// Conjugate gradients preconditioned by a smoothed-aggregation multigrid V-cycle.
    AmgCg,
}

impl sph_core::options::Choice for SolverChoice {
    const VALUES: &'static [(&'static str, Self, &'static str)] = &[
        (
            "lu",
            SolverChoice::Lu,
            "faer sparse LU with partial pivoting",
        ),
        (
            "cholesky",
            SolverChoice::Cholesky,
            "faer sparse Cholesky of the symmetrised operator",
        ),
        (
            "bicgstab",
            SolverChoice::Bicgstab,
            "Jacobi-preconditioned BiCGSTAB",
        ),
        (
            "cg",
            SolverChoice::Cg,
            "Jacobi-preconditioned conjugate gradients",
        ),
        (
            "amg-cg",
            SolverChoice::AmgCg,
            "conjugate gradients preconditioned by a smoothed-aggregation multigrid V-cycle",
        ),
    ];
}
sph_core::choice_str!(SolverChoice);

impl SolverChoice {
    /// A boxed solver of this kind, with the Krylov tolerance and iteration cap.
    pub fn build(self, tol: f64, max_iter: u32) -> Box<dyn LinearSolver> {
        match self {
            Self::Lu => Box::new(FaerLu),
            Self::Cholesky => Box::new(FaerCholesky),
            Self::Bicgstab => Box::new(Bicgstab { tol, max_iter }),
            Self::Cg => Box::new(Cg::new(tol, max_iter)),
            Self::AmgCg => Box::new(AmgCg::new(tol, max_iter)),
        }
    }
}

fn direct_solve(
    a: &SparseSystem,
    b: &[f64],
    x: &mut [f64],
    factor: impl FnOnce(&SparseColMat<usize, f64>) -> Result<Box<dyn Fn(&mut Mat<f64>)>, String>,
) -> Result<SolveReport, String> {
    let t0 = Instant::now();
    let m = a.to_faer()?;
    let solve = factor(&m)?;
    let factorisation_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let mut rhs = Mat::<f64>::from_fn(b.len(), 1, |i, _| b[i]);
    solve(&mut rhs);
    for (i, xi) in x.iter_mut().enumerate() {
        *xi = rhs[(i, 0)];
    }
    let residual = a.relative_residual(x, b);
    Ok(SolveReport {
        iterations: 0,
        residual,
        factorisation_s,
        reused_setup: false,
        solve_s: t1.elapsed().as_secs_f64(),
    })
}

/// faer sparse LU (symbolic and numeric factorisation each call: the pattern follows the
/// particles).
#[derive(Clone, Copy, Debug, Default)]
pub struct FaerLu;

impl LinearSolver for FaerLu {
    fn name(&self) -> &'static str {
        "lu"
    }
    fn solve(&mut self, a: &SparseSystem, b: &[f64], x: &mut [f64]) -> Result<SolveReport, String> {
        direct_solve(a, b, x, |m| {
            let lu = m.sp_lu().map_err(|e| format!("sparse LU: {e:?}"))?;
            Ok(Box::new(move |r: &mut Mat<f64>| {
                lu.solve_in_place(r.as_mut())
            }))
        })
    }
}

/// faer sparse Cholesky of the lower triangle (the operator must be symmetric positive definite).
#[derive(Clone, Copy, Debug, Default)]
pub struct FaerCholesky;

impl LinearSolver for FaerCholesky {
    fn name(&self) -> &'static str {
        "cholesky"
    }
    fn solve(&mut self, a: &SparseSystem, b: &[f64], x: &mut [f64]) -> Result<SolveReport, String> {
        direct_solve(a, b, x, |m| {
            let llt = m
                .sp_cholesky(Side::Lower)
                .map_err(|e| format!("sparse Cholesky: {e:?}"))?;
            Ok(Box::new(move |r: &mut Mat<f64>| {
                llt.solve_in_place(r.as_mut())
            }))
        })
    }
}

/// BiCGSTAB with a Jacobi (diagonal) right preconditioner, the initial guess taken from `x`.
#[derive(Clone, Copy, Debug)]
pub struct Bicgstab {
    /// Relative residual to reach.
    pub tol: f64,
    /// Iteration cap.
    pub max_iter: u32,
}

impl LinearSolver for Bicgstab {
    fn name(&self) -> &'static str {
        "bicgstab"
    }
    fn solve(&mut self, a: &SparseSystem, b: &[f64], x: &mut [f64]) -> Result<SolveReport, String> {
        let t0 = Instant::now();
        let n = b.len();
        let nb = dot(b, b).sqrt();
        if nb == 0.0 {
            x.iter_mut().for_each(|v| *v = 0.0);
            return Ok(SolveReport::default());
        }
        let mut inv_d = Vec::with_capacity(n);
        jacobi_inverse(&a.diag, &mut inv_d);
        let mut r = vec![0.0; n];
        a.residual_into(x, b, &mut r);
        let r_hat = r.clone();
        let (mut rho, mut alpha, mut omega) = (1.0f64, 1.0f64, 1.0f64);
        let mut v = vec![0.0; n];
        let mut p = vec![0.0; n];
        let mut y = vec![0.0; n];
        let mut s = vec![0.0; n];
        let mut z = vec![0.0; n];
        let mut t = vec![0.0; n];
        let mut it = 0u32;
        let target = self.tol * nb;
        let mut rn = dot(&r, &r).sqrt();
        let mut r_hat = r_hat;
        let mut restarts = 0;
        let mut need_restart = false;
        while rn > target && it < self.max_iter {
            it += 1;
            let rho_new = dot(&r_hat, &r);
            if !rho_new.is_finite() {
                break;
            }
            if need_restart || rho_new.abs() < 1e-14 * rn * dot(&r_hat, &r_hat).sqrt() {
                need_restart = false;
                // Breakdown: restart with the current residual as the shadow vector.
                if restarts > 20 {
                    break;
                }
                restarts += 1;
                r_hat.copy_from_slice(&r);
                rho = 1.0;
                alpha = 1.0;
                omega = 1.0;
                v.iter_mut().for_each(|e| *e = 0.0);
                p.iter_mut().for_each(|e| *e = 0.0);
                continue;
            }
            let beta = (rho_new / rho) * (alpha / omega);
            rho = rho_new;
            update_each(&mut p, |i, pi| *pi = r[i] + beta * (*pi - omega * v[i]));
            axpy_into(&mut y, |i| inv_d[i] * p[i]);
            a.mul(&y, &mut v);
            let rv = dot(&r_hat, &v);
            if rv == 0.0 || !rv.is_finite() {
                need_restart = true;
                continue;
            }
            alpha = rho / rv;
            axpy_into(&mut s, |i| r[i] - alpha * v[i]);
            if dot(&s, &s).sqrt() <= target {
                update_each(x, |i, xi| *xi += alpha * y[i]);
                break;
            }
            axpy_into(&mut z, |i| inv_d[i] * s[i]);
            a.mul(&z, &mut t);
            let tt = dot(&t, &t);
            omega = if tt > 0.0 { dot(&t, &s) / tt } else { 0.0 };
            update_each(x, |i, xi| *xi += alpha * y[i] + omega * z[i]);
            axpy_into(&mut r, |i| s[i] - omega * t[i]);
            rn = dot(&r, &r).sqrt();
            if omega == 0.0 {
                need_restart = true;
            }
        }
        let residual = a.relative_residual(x, b);
        if !residual.is_finite() {
            return Err(format!("bicgstab diverged after {it} iterations"));
        }
        Ok(SolveReport {
            iterations: it,
            residual,
            factorisation_s: 0.0,
            reused_setup: false,
            solve_s: t0.elapsed().as_secs_f64(),
        })
    }
}

/// A preconditioner `M^-1` of conjugate gradients: symmetric positive definite, built from the
/// matrix once a solve.
pub trait Preconditioner: Send + Sync {
    /// The solver's `--opt solver=` name with this preconditioner.
    fn solver_name(&self) -> &'static str;
    /// Prepares `M^-1` for `a` (its diagonal is positive and finite); true when it carried
    /// over what it had from the last system instead of starting anew.
    fn setup(&mut self, a: &SparseSystem) -> Result<bool, String>;
    /// Whether the setup time is reported as factorisation time (otherwise it is part of
    /// the solve time).
    fn setup_is_factorisation(&self) -> bool {
        true
    }
    /// `z = M^-1 r`, `a` the matrix of the last setup.
    fn apply(&mut self, a: &SparseSystem, r: &[f64], z: &mut [f64]);
    /// What the solve after the last setup did: its iterations and the reduction of the
    /// residual norm it reached (final over initial).
    fn solved(&mut self, _iterations: u32, _reduction: f64) {}
    /// Sets up anew for `a`, carrying nothing over (after [`Self::carried_budget`] ran out).
    fn rebuild(&mut self, a: &SparseSystem) -> Result<(), String> {
        self.setup(a).map(|_| ())
    }
    /// After a setup that carried something over: the iterations the solve may take to reduce
    /// its residual by `reduction` before the preconditioner is set up anew; `None`: no limit.
    fn carried_budget(&self, _reduction: f64) -> Option<u32> {
        None
    }
}

/// The Jacobi (diagonal) preconditioner.
#[derive(Clone, Debug, Default)]
pub struct Jacobi {
    inv_d: Vec<f64>,
}

impl Preconditioner for Jacobi {
    fn solver_name(&self) -> &'static str {
        "cg"
    }
    fn setup(&mut self, a: &SparseSystem) -> Result<bool, String> {
        jacobi_inverse(&a.diag, &mut self.inv_d);
        Ok(false)
    }
    fn setup_is_factorisation(&self) -> bool {
        false
    }
    fn apply(&mut self, _a: &SparseSystem, r: &[f64], z: &mut [f64]) {
        let inv_d = &self.inv_d;
        axpy_into(z, |i| inv_d[i] * r[i]);
    }
}

/// One smoothed-aggregation multigrid V-cycle ([`crate::amg`]).
///
/// The hierarchy is built for a matrix and then carried from one system to the next
/// ([`Amg::reuse`]) while it still works: the rows are followed by their keys
/// ([`SparseSystem::row_key`]), the finest smoother is rebuilt from each new matrix, and the
/// hierarchy is built anew when the last solve converged more slowly per iteration than
/// [`REUSE_RATE`] of the first solve after the last build, when the unknowns are not those of
/// the last system (a row added or gone: a wall wetted, a particle reaching the free surface)
/// or not named, and within a solve that a carried hierarchy does not finish in three times
/// the iterations the last build's rate predicts (plus ten): the iteration then goes on from
/// where it is with a new hierarchy. (A hierarchy carried over to a system with a few rows
/// added or gone, those left out of the coarse correction, is still a valid preconditioner,
/// but on the nearly singular systems of closed or periodic domains its coarse matrix no
/// longer matches the near-null mode: the lid cavity at N = 100, re = 1000, with 1.4 % of the
/// rows changed, did not converge in 2000 iterations.) The choice depends only on the
/// systems and the iteration counts: it is the same on any thread count.
#[derive(Clone, Debug, Default)]
pub struct AmgPreconditioner {
    amg: Option<Amg>,
    /// The row of each key in the system the hierarchy now follows (`NO_ROW`: none), and
    /// those keys.
    row_of_key: Vec<u32>,
    keys: Vec<u32>,
    /// `ln(reduction) / iterations` of the first solve after the last build, and of the last.
    base_rate: Option<f64>,
    last_rate: Option<f64>,
    old_row: Vec<Option<u32>>,
    builds: u64,
    reuses: u64,
}

/// A hierarchy is rebuilt when the last solve's convergence rate per iteration,
/// `ln(reduction) / iterations`, fell below this fraction of the rate after the last build.
pub const REUSE_RATE: f64 = 0.85;
const NO_ROW: u32 = u32::MAX;

impl AmgPreconditioner {
    /// The hierarchy of the last setup.
    pub fn hierarchy(&self) -> Option<&Amg> {
        self.amg.as_ref()
    }

    /// Hierarchies built, and setups that carried the last one over instead.
    pub fn setups(&self) -> (u64, u64) {
        (self.builds, self.reuses)
    }

    /// Whether the rows of `a` are named by keys small enough for the table.
    fn keyed(a: &SparseSystem) -> bool {
        a.n() > 0
            && a.row_key.len() == a.n()
            && a.row_key.iter().all(|&k| (k as usize) < 4 * a.n() + 1024)
    }

    /// Remembers the rows of `a` by key (unnamed rows: nothing to follow).
    fn remember_rows(&mut self, a: &SparseSystem) {
        for &k in &self.keys {
            self.row_of_key[k as usize] = NO_ROW;
        }
        self.keys.clear();
        if !Self::keyed(a) {
            return;
        }
        let top = a.row_key.iter().max().map_or(0, |&k| k as usize + 1);
        if self.row_of_key.len() < top {
            self.row_of_key.resize(top, NO_ROW);
        }
        for (i, &k) in a.row_key.iter().enumerate() {
            self.row_of_key[k as usize] = i as u32;
        }
        self.keys.extend_from_slice(&a.row_key);
    }

    /// Carries the hierarchy over to `a` when the policy allows it.
    fn try_reuse(&mut self, a: &SparseSystem) -> bool {
        let (Some(amg), Some(base), Some(last)) =
            (self.amg.as_mut(), self.base_rate, self.last_rate)
        else {
            return false;
        };
        if self.keys.is_empty() || !Self::keyed(a) || last > REUSE_RATE * base {
            return false;
        }
        if a.n() != self.keys.len() {
            return false;
        }
        self.old_row.clear();
        let map = &self.row_of_key;
        self.old_row.extend(
            a.row_key
                .iter()
                .map(|&k| map.get(k as usize).copied().filter(|&r| r != NO_ROW)),
        );
        if self.old_row.iter().any(Option::is_none) || !amg.reuse(a, &self.old_row) {
            return false;
        }
        self.reuses += 1;
        true
    }
}

impl Preconditioner for AmgPreconditioner {
    fn solver_name(&self) -> &'static str {
        "amg-cg"
    }
    fn setup(&mut self, a: &SparseSystem) -> Result<bool, String> {
        let reused = self.try_reuse(a);
        if !reused {
            self.amg = Some(Amg::setup(a));
            self.builds += 1;
            self.base_rate = None;
        }
        self.last_rate = None;
        self.remember_rows(a);
        Ok(reused)
    }
    fn rebuild(&mut self, a: &SparseSystem) -> Result<(), String> {
        self.amg = Some(Amg::setup(a));
        self.builds += 1;
        self.base_rate = None;
        self.last_rate = None;
        self.remember_rows(a);
        Ok(())
    }
    fn carried_budget(&self, reduction: f64) -> Option<u32> {
        let base = self.base_rate?;
        let expected = (reduction.ln() / base).max(1.0);
        Some((3.0 * expected).ceil() as u32 + 10)
    }
    fn apply(&mut self, a: &SparseSystem, r: &[f64], z: &mut [f64]) {
        self.amg
            .as_mut()
            .expect("AmgPreconditioner::apply before setup")
            .apply(a, r, z);
    }
    fn solved(&mut self, iterations: u32, reduction: f64) {
        if iterations == 0 || !(reduction > 0.0 && reduction < 1.0) {
            return;
        }
        let rate = reduction.ln() / f64::from(iterations);
        self.base_rate.get_or_insert(rate);
        self.last_rate = Some(rate);
    }
}

/// Preconditioned conjugate gradients (Hestenes & Stiefel 1952) for a symmetric positive
/// definite matrix, the initial guess taken from `x`; [`Cg`] with the Jacobi preconditioner,
/// [`AmgCg`] with a multigrid V-cycle.
///
/// Converged when the true relative residual `||b - A x|| / ||b||` is at most `tol`: when the
/// recursive residual gets there, the true one is computed and, if it is not there yet, it
/// replaces the recursive one and the iteration restarts from it (it stops when that no
/// longer helps, at round-off). As with BiCGSTAB, a solve that reaches `max_iter` returns its
/// true residual for the caller to judge; a breakdown (`p^T A p <= 0`, a non-positive
/// diagonal, anything non-finite: the matrix is not SPD, or the data is bad) is an error.
///
/// The work vectors live in the struct and are reused from solve to solve. On an error, `x`
/// holds the last iterate. The multigrid setup time is reported as factorisation time.
#[derive(Clone, Debug, Default)]
pub struct Pcg<M> {
    /// Relative residual to reach.
    pub tol: f64,
    /// Iteration cap.
    pub max_iter: u32,
    /// The preconditioner.
    pub precond: M,
    r: Vec<f64>,
    z: Vec<f64>,
    p: Vec<f64>,
    ap: Vec<f64>,
}

/// Jacobi-preconditioned conjugate gradients (`cg`).
pub type Cg = Pcg<Jacobi>;

/// Conjugate gradients preconditioned by a smoothed-aggregation multigrid V-cycle (`amg-cg`).
pub type AmgCg = Pcg<AmgPreconditioner>;

/// Residual replacements (restarts from the true residual) allowed in one CG solve.
const MAX_REPLACEMENTS: u32 = 20;

impl<M: Default> Pcg<M> {
    /// A solver with this tolerance and iteration cap (no work vectors until the first solve).
    pub fn new(tol: f64, max_iter: u32) -> Self {
        Self {
            tol,
            max_iter,
            ..Self::default()
        }
    }
}

impl<M: Preconditioner + Default> LinearSolver for Pcg<M> {
    fn name(&self) -> &'static str {
        self.precond.solver_name()
    }
    fn solve(&mut self, a: &SparseSystem, b: &[f64], x: &mut [f64]) -> Result<SolveReport, String> {
        let t0 = Instant::now();
        let name = self.precond.solver_name();
        let n = b.len();
        if a.n() != n || x.len() != n {
            return Err(format!(
                "{name}: matrix of {} rows, right-hand side of {n}, solution of {}",
                a.n(),
                x.len()
            ));
        }
        let nb = dot(b, b).sqrt();
        if !nb.is_finite() {
            return Err(format!("{name}: the right-hand side is not finite"));
        }
        if nb == 0.0 {
            x.iter_mut().for_each(|v| *v = 0.0);
            return Ok(SolveReport {
                solve_s: t0.elapsed().as_secs_f64(),
                ..SolveReport::default()
            });
        }
        if let Some(i) = a.diag.iter().position(|&d| !(d > 0.0 && d.is_finite())) {
            return Err(format!(
                "{name}: diagonal entry {i} is {:e}: the matrix is not positive definite",
                a.diag[i]
            ));
        }
        let Self {
            tol,
            max_iter,
            precond,
            r,
            z,
            p,
            ap,
        } = self;
        for v in [&mut *r, &mut *z, &mut *p, &mut *ap] {
            v.resize(n, 0.0);
        }
        let target = *tol * nb;
        let mut it = 0u32;
        let mut rn = a.residual_into(x, b, r);
        if !rn.is_finite() {
            return Err(format!(
                "{name}: the initial residual is not finite (initial guess?)"
            ));
        }
        // No preconditioner is needed when the initial guess is already converged (a flow at
        // rest): the multigrid setup costs tens of matrix products.
        let mut factorisation_s = 0.0;
        let rn0 = rn;
        let set_up = rn > target;
        let mut reused_setup = false;
        if set_up {
            let ts = Instant::now();
            reused_setup = precond.setup(a)?;
            if precond.setup_is_factorisation() {
                factorisation_s = ts.elapsed().as_secs_f64();
            }
        }
        // A carried-over preconditioner that has not finished within its budget is set up
        // anew, and the iteration goes on from the current residual; the rate reported is
        // then that of the iterations after the new setup.
        let mut budget = if reused_setup {
            precond.carried_budget(target / rn0)
        } else {
            None
        };
        let (mut rate_it, mut rate_rn) = (0, rn0);
        // The last true residual norm, for the replacement test, and whether `rn` is the true
        // residual of the current `x`.
        let mut true_rn = rn;
        let mut rn_is_true = true;
        let mut replacements = 0;
        'restart: while rn > target && it < *max_iter {
            // (Re)start from the residual in `r`: p = z = M^-1 r.
            precond.apply(a, r, z);
            p.copy_from_slice(z);
            let mut rz = dot(r, z);
            while it < *max_iter {
                if budget.is_some_and(|b| it >= b) {
                    budget = None;
                    let ts = Instant::now();
                    precond.rebuild(a)?;
                    factorisation_s += ts.elapsed().as_secs_f64();
                    reused_setup = false;
                    (rate_it, rate_rn) = (it, rn);
                    continue 'restart;
                }
                it += 1;
                a.mul(p, ap);
                let pap = dot(p, ap);
                if !(pap > 0.0) || !pap.is_finite() {
                    return Err(format!(
                        "{name} broke down at iteration {it}: p^T A p = {pap:e} (the matrix is \
                         not positive definite, or the data is not finite)"
                    ));
                }
                let alpha = rz / pap;
                update_each(x, |i, xi| *xi += alpha * p[i]);
                update_each(r, |i, ri| *ri -= alpha * ap[i]);
                rn = dot(r, r).sqrt();
                rn_is_true = false;
                if !rn.is_finite() {
                    return Err(format!(
                        "{name} broke down at iteration {it}: the residual is not finite"
                    ));
                }
                if rn <= target {
                    // The recursive residual drifts from the true one: check the true one.
                    rn = a.residual_into(x, b, r);
                    rn_is_true = true;
                    if rn <= target || !(rn < true_rn) || replacements >= MAX_REPLACEMENTS {
                        // Converged, or the replacement no longer helps (round-off).
                        break 'restart;
                    }
                    replacements += 1;
                    true_rn = rn;
                    continue 'restart;
                }
                precond.apply(a, r, z);
                let rz_new = dot(r, z);
                let beta = rz_new / rz;
                rz = rz_new;
                update_each(p, |i, pi| *pi = z[i] + beta * *pi);
            }
        }
        if !rn_is_true {
            rn = a.residual_into(x, b, r);
        }
        if !rn.is_finite() {
            return Err(format!("{name} diverged after {it} iterations"));
        }
        if set_up {
            precond.solved(it - rate_it, rn / rate_rn);
        }
        Ok(SolveReport {
            iterations: it,
            residual: rn / nb,
            factorisation_s,
            reused_setup,
            solve_s: t0.elapsed().as_secs_f64() - factorisation_s,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_assembled_in_blocks_equal_rows_assembled_one_by_one() {
        let n: usize = 700;
        let rows: Vec<Vec<(usize, f64)>> = (0..n)
            .map(|i| {
                let mut r = vec![(i, 4.0 + (i % 5) as f64)];
                for j in [i.wrapping_sub(3), i + 1, (i * 7 + 11) % n] {
                    if j < n && j != i && r.iter().all(|e| e.0 != j) {
                        r.push((j, -0.1 * ((i + j) % 7) as f64));
                    }
                }
                r
            })
            .collect();
        let rhs: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        // Blocks of uneven sizes, one of them empty.
        let mut blocks = Vec::new();
        let mut start = 0;
        for len in [0usize, 1, 250, 0, 99, 350] {
            let mut blk = RowBlock::default();
            for i in start..start + len {
                blk.start_row(i);
                blk.push(rows[i][0].0, 0.0);
                for &(c, v) in &rows[i][1..] {
                    blk.push(c, v);
                }
                blk.set(0, rows[i][0].1);
                blk.end_row(rhs[i]);
            }
            start += len;
            blocks.push(blk);
        }
        assert_eq!(start, n);
        let (a, b) = SparseSystem::from_blocks(&blocks);
        assert_eq!(a, SparseSystem::from_rows(&rows));
        assert_eq!(b, rhs);
    }

    /// A symmetric positive definite tridiagonal matrix of `n` rows with diagonals spread over
    /// four decades (so that the Jacobi scaling matters), its off-diagonals scaled to keep it
    /// diagonally dominant.
    fn spd_tridiagonal(n: usize) -> SparseSystem {
        let d: Vec<f64> = (0..n)
            .map(|i| 10f64.powf(4.0 * (i as f64 * 0.618).fract()))
            .collect();
        let rows: Vec<Vec<(usize, f64)>> = (0..n)
            .map(|i| {
                let mut r = vec![(i, d[i])];
                for j in [i.wrapping_sub(1), i + 1] {
                    if j < n {
                        r.push((j, -0.45 * d[i].min(d[j])));
                    }
                }
                r
            })
            .collect();
        SparseSystem::from_rows(&rows)
    }

    fn max_diff(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()))
    }

    #[test]
    fn cg_solves_a_small_spd_system_with_a_known_answer() {
        // A = [4 1 0; 1 3 1; 0 1 2], x = (1, -2, 3): b = A x = (2, -2, 4). In exact arithmetic
        // CG ends in at most 3 iterations.
        let a = SparseSystem::from_rows(&[
            vec![(0, 4.0), (1, 1.0)],
            vec![(0, 1.0), (1, 3.0), (2, 1.0)],
            vec![(1, 1.0), (2, 2.0)],
        ]);
        assert_eq!(a.asymmetry(), 0.0);
        let exact = [1.0, -2.0, 3.0];
        let b = [2.0, -2.0, 4.0];
        let mut x = [0.0; 3];
        let tol = 1e-12;
        let rep = SolverChoice::Cg
            .build(tol, 100)
            .solve(&a, &b, &mut x)
            .unwrap();
        assert!(max_diff(&x, &exact) < 1e-12, "{x:?}");
        assert!(rep.iterations >= 1 && rep.iterations <= 4, "{rep:?}");
        assert!(rep.residual <= tol, "{rep:?}");
        assert_eq!(rep.residual, a.relative_residual(&x, &b));
        assert_eq!(rep.factorisation_s, 0.0);
    }

    #[test]
    fn cg_agrees_with_the_known_answer_on_a_large_badly_scaled_system() {
        // Large enough for the rayon paths.
        let n = 3 * PAR_MIN;
        let a = spd_tridiagonal(n);
        let exact: Vec<f64> = (0..n).map(|i| (i as f64 * 0.01).sin() + 0.5).collect();
        let mut b = vec![0.0; n];
        a.mul(&exact, &mut b);
        let tol = 1e-10;
        let mut cg = Cg::new(tol, 1000);
        let mut x = vec![0.0; n];
        let rep = cg.solve(&a, &b, &mut x).unwrap();
        println!(
            "cg, n = {n}: {rep:?}, |x - exact| {:.2e}",
            max_diff(&x, &exact)
        );
        assert!(rep.residual <= tol, "{rep:?}");
        assert!(max_diff(&x, &exact) < 1e-8, "{}", max_diff(&x, &exact));
        // The same solver again (work vectors reused) gives the same answer, bit for bit:
        // `dot` sums in a fixed tree, so the parallel reductions do not depend on scheduling.
        let mut x2 = vec![0.0; n];
        let rep2 = cg.solve(&a, &b, &mut x2).unwrap();
        assert_eq!(rep2.iterations, rep.iterations);
        assert_eq!(x2, x);
    }

    #[test]
    fn cg_starts_from_the_initial_guess_it_is_given() {
        let n = 200;
        let a = spd_tridiagonal(n);
        let exact: Vec<f64> = (0..n).map(|i| (i as f64).cos()).collect();
        let mut b = vec![0.0; n];
        a.mul(&exact, &mut b);
        let tol = 1e-9;
        let mut cg = Cg::new(tol, 1000);
        // From zero.
        let mut x0 = vec![0.0; n];
        let from_zero = cg.solve(&a, &b, &mut x0).unwrap();
        // From a nonzero guess far from the answer.
        let mut x = vec![3.0; n];
        let rep = cg.solve(&a, &b, &mut x).unwrap();
        assert!(rep.iterations > 0 && rep.residual <= tol, "{rep:?}");
        assert!(max_diff(&x, &exact) < 1e-6, "{}", max_diff(&x, &exact));
        // From a guess close to the answer: fewer iterations than from zero.
        let mut x = exact.clone();
        x.iter_mut()
            .enumerate()
            .for_each(|(i, v)| *v += 1e-5 * (i as f64 * 0.37).sin());
        let near = cg.solve(&a, &b, &mut x).unwrap();
        assert!(near.residual <= tol, "{near:?}");
        assert!(
            near.iterations < from_zero.iterations,
            "{near:?} {from_zero:?}"
        );
        // From the answer itself: nothing to do.
        let mut x = exact.clone();
        let at = cg.solve(&a, &b, &mut x).unwrap();
        assert_eq!(at.iterations, 0, "{at:?}");
        assert_eq!(x, exact);
        // A zero right-hand side gives zero, whatever the guess.
        let mut x = vec![1.0; n];
        let zero = cg.solve(&a, &vec![0.0; n], &mut x).unwrap();
        assert_eq!((zero.iterations, zero.residual), (0, 0.0));
        assert!(x.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn cg_stops_at_round_off_when_the_tolerance_is_out_of_reach() {
        let n = 500;
        let a = spd_tridiagonal(n);
        let exact: Vec<f64> = (0..n).map(|i| (i as f64 * 0.1).sin()).collect();
        let mut b = vec![0.0; n];
        a.mul(&exact, &mut b);
        let mut x = vec![0.0; n];
        let rep = Cg::new(1e-20, 100_000).solve(&a, &b, &mut x).unwrap();
        println!("cg, tol 1e-20: {rep:?}");
        // The true residual reaches round-off, and the replacements stop there instead of
        // running to the cap.
        assert!(rep.residual < 1e-14, "{rep:?}");
        assert!(rep.iterations < 1000, "{rep:?}");
        assert_eq!(rep.residual, a.relative_residual(&x, &b));
    }

    #[test]
    fn cg_reports_a_breakdown_instead_of_an_answer() {
        // Symmetric, positive diagonal, indefinite (eigenvalues 3 and -1): p^T A p < 0 on the
        // first direction.
        let a = SparseSystem::from_rows(&[vec![(0, 1.0), (1, 2.0)], vec![(0, 2.0), (1, 1.0)]]);
        let mut x = [0.0; 2];
        let e = Cg::new(1e-10, 100)
            .solve(&a, &[1.0, -1.0], &mut x)
            .unwrap_err();
        assert!(e.contains("p^T A p"), "{e}");
        // A non-positive diagonal.
        let a = SparseSystem::from_rows(&[vec![(0, 1.0)], vec![(1, -1.0)]]);
        let e = Cg::new(1e-10, 100)
            .solve(&a, &[1.0, 1.0], &mut x)
            .unwrap_err();
        assert!(e.contains("diagonal entry 1"), "{e}");
        // A non-finite initial guess.
        let a = spd_tridiagonal(10);
        let mut x = vec![0.0; 10];
        x[3] = f64::NAN;
        let e = Cg::new(1e-10, 100)
            .solve(&a, &[1.0; 10], &mut x)
            .unwrap_err();
        assert!(e.contains("not finite"), "{e}");
    }

    #[test]
    fn parallel_dot_sums_in_a_fixed_order() {
        // The same split tree, serially: the parallel dot must match it bit for bit.
        fn reference(a: &[f64], b: &[f64]) -> f64 {
            if a.len() <= DOT_LEAF {
                return a.iter().zip(b).map(|(x, y)| x * y).sum();
            }
            let mid = a.len() / 2;
            reference(&a[..mid], &b[..mid]) + reference(&a[mid..], &b[mid..])
        }
        for n in [PAR_MIN, 10_007, 100_000] {
            let a: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
            let b: Vec<f64> = (0..n).map(|i| (i as f64 * 1.3).cos() * 1e3).collect();
            let want = reference(&a, &b).to_bits();
            for _ in 0..200 {
                assert_eq!(dot(&a, &b).to_bits(), want, "n = {n}");
            }
        }
    }

    #[test]
    fn solver_names_round_trip() {
        for c in [
            SolverChoice::Lu,
            SolverChoice::Cholesky,
            SolverChoice::Bicgstab,
            SolverChoice::Cg,
            SolverChoice::AmgCg,
        ] {
            assert_eq!(c.to_string().parse::<SolverChoice>(), Ok(c));
            assert_eq!(c.build(1e-8, 10).name(), c.to_string());
        }
        let e = "gmres".parse::<SolverChoice>().unwrap_err();
        assert!(e.contains("bicgstab, cg, amg-cg"), "{e}");
    }
}
