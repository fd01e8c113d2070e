//! Symmetric pair sweeps: every fluid pair evaluated once, for both of its particles, in
//! parallel, race-free and deterministic.
//!
//! A pair term that both particles need (a Riemann flux, the moment matrix of a gradient) is
//! evaluated by the particle of lower index, which keeps its own share and hands the other
//! its share. The particles are cut into blocks of consecutive indices (of the cell-sorted
//! set, so a block is a band of cell rows, in 3D often a single layer of cells); each block
//! is one task. A share for a particle of the same block is added to it in place; one for a
//! later block (a pair across the cut: a few per cent of the pairs in 2D, most of them in 3D)
//! is summed into the block's halo, a dense array over the indices that follow the block, as
//! far as its pairs reach but at most [`HALO_BLOCKS`] blocks; a share beyond it (a pair
//! across a periodic side) is kept in the block's list. After the sweep each block adds the
//! halos and lists of the blocks before it, in the order of the blocks, again in parallel
//! over the blocks. The block size is a function of the particle count only, so the sums do
//! not depend on the number of threads.

use crate::neighbours::CellList;
use crate::particles::Vector;
use rayon::prelude::*;

/// How far a block's halo reaches past its end, in blocks: the pairs of a cell-sorted set
/// reach a few cell layers on its slowest axis, which is at most two or three blocks in the
/// 3D cases; only a pair across a periodic side reaches farther.
pub const HALO_BLOCKS: usize = 4;

/// The shares of a sweep's blocks for later blocks, kept between sweeps so that the time
/// loop does not allocate: `halos[b][k]` sums block `b`'s shares for the particle
/// `end_b + k` (`end_b` the first index after the block), and `far[b][c - b - 1]` lists its
/// shares beyond the halo for block `c`.
#[derive(Clone, Debug)]
pub struct PairShares<A> {
    halos: Vec<Vec<A>>,
    far: Vec<Vec<Vec<(u32, A)>>>,
}

impl<A> Default for PairShares<A> {
    fn default() -> Self {
        Self {
            halos: Vec::new(),
            far: Vec::new(),
        }
    }
}

/// The sums of a symmetric pair sweep, one per particle, with the halos of its blocks: the
/// buffers of one pass, kept between steps ([`PairSums::sweep`]).
#[derive(Clone, Debug)]
pub struct PairSums<A> {
    sums: Vec<A>,
    shares: PairShares<A>,
}

impl<A> Default for PairSums<A> {
    fn default() -> Self {
        Self {
            sums: Vec::new(),
            shares: PairShares::default(),
        }
    }
}

impl<A: Copy + Send + Sync> PairSums<A> {
    /// [`CellList::par_pair_sweep`] over the `xs.len()` particles of `list`, each starting
    /// from `start(i)` (its own terms, or `zero`); returns the full sums.
    #[allow(clippy::too_many_arguments)]
    pub fn sweep<const D: usize, P, S>(
        &mut self,
        list: &CellList<D>,
        xs: &[Vector<D>],
        radius: f64,
        zero: A,
        start: impl Fn(usize) -> A,
        pair: P,
        add: S,
    ) -> &[A]
    where
        P: Fn(A, usize, usize, Vector<D>, f64) -> (A, A) + Sync,
        S: Fn(&mut A, A) + Sync,
    {
        self.sums.clear();
        self.sums.extend((0..xs.len()).map(start));
        list.par_pair_sweep(
            xs,
            radius,
            &mut self.sums,
            &mut self.shares,
            zero,
            pair,
            add,
        );
        &self.sums
    }
}

/// Particles per block of a sweep over `n` particles: about sixteen blocks (two to eight
/// cell rows at the resolutions of the cases), at least 512 particles each.
pub fn block_len(n: usize) -> usize {
    n.div_ceil(16).max(512)
}

impl<const D: usize> CellList<D> {
    /// Folds every pair `i < j` within `radius` of the indexed set `xs` once: `pair(acc_i, i,
    /// j, d, r)` with `d = x_i - x_j` (minimum image) returns particle `i`'s updated
    /// accumulator and `j`'s share, which `add` puts into `out[j]` (or into a halo that
    /// starts from `zero` and is added to `out[j]` after the sweep). `out` holds each
    /// particle's starting value (its own terms, or zero) and ends with the full sums; the
    /// order of the additions into each particle is fixed by the indices alone.
    #[allow(clippy::too_many_arguments)]
    pub fn par_pair_sweep<A, P, S>(
        &self,
        xs: &[Vector<D>],
        radius: f64,
        out: &mut [A],
        shares: &mut PairShares<A>,
        zero: A,
        pair: P,
        add: S,
    ) where
        A: Copy + Send + Sync,
        P: Fn(A, usize, usize, Vector<D>, f64) -> (A, A) + Sync,
        S: Fn(&mut A, A) + Sync,
    {
        let n = out.len();
        let block = block_len(n);
        let blocks = n.div_ceil(block);
        let reach = HALO_BLOCKS * block;
        shares.halos.resize_with(blocks, Vec::new);
        shares.far.resize_with(blocks, Vec::new);
        for (b, lists) in shares.far.iter_mut().enumerate() {
            lists.resize_with(blocks - b - 1, Vec::new);
        }
        out.par_chunks_mut(block)
            .zip(shares.halos.par_iter_mut().zip(shares.far.par_iter_mut()))
            .enumerate()
            .for_each(|(b, (slice, (halo, far)))| {
                halo.clear();
                far.iter_mut().for_each(Vec::clear);
                let start = b * block;
                let end = start + slice.len();
                for k in 0..slice.len() {
                    let i = start + k;
                    let acc = slice[k];
                    let acc = self.fold_neighbours_above(i, xs, radius, acc, |acc, j, d, r| {
                        let (acc, share) = pair(acc, i, j, d, r);
                        if j < end {
                            add(&mut slice[j - start], share);
                        } else if j - end < reach {
                            let h = j - end;
                            if h >= halo.len() {
                                halo.resize(h + 1, zero);
                            }
                            add(&mut halo[h], share);
                        } else {
                            far[j / block - b - 1].push((j as u32, share));
                        }
                        acc
                    });
                    slice[k] = acc;
                }
            });
        let (halos, far) = (&shares.halos, &shares.far);
        out.par_chunks_mut(block)
            .enumerate()
            .for_each(|(c, slice)| {
                let (start, end) = (c * block, c * block + slice.len());
                for (b, (halo, far)) in halos.iter().zip(far).enumerate().take(c) {
                    // Block b's halo covers [end_b, end_b + len); its part in this block:
                    let end_b = (b + 1) * block;
                    let (lo, hi) = (start.max(end_b), end.min(end_b + halo.len()));
                    for j in lo..hi {
                        add(&mut slice[j - start], halo[j - end_b]);
                    }
                    for &(j, share) in &far[c - b - 1] {
                        add(&mut slice[j as usize - start], share);
                    }
                }
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbours::GridSpec;

    /// A jittered periodic cloud, sorted by cell, and its list.
    fn sorted_cloud(n_side: usize) -> (Vec<Vector<2>>, CellList<2>, f64) {
        let dx = 1.0 / n_side as f64;
        let radius = 2.6 * dx;
        let mut x = Vec::new();
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for a in 0..n_side {
            for b in 0..n_side {
                x.push(Vector::<2>::new(
                    (a as f64 + 0.5 + 0.3 * rnd()) * dx,
                    (b as f64 + 0.5 + 0.3 * rnd()) * dx,
                ));
            }
        }
        let spec = GridSpec::new(
            Vector::<2>::zeros(),
            Vector::<2>::new(1.0, 1.0),
            radius,
            [true, true],
        )
        .unwrap();
        let mut list = CellList::new(spec);
        list.build(&x);
        let sorted: Vec<_> = list.order().iter().map(|&k| x[k as usize]).collect();
        list.mark_sorted();
        (sorted, list, radius)
    }

    /// An antisymmetric pair term (a flux) and a symmetric one (a count).
    fn term(i: usize, j: usize, d: Vector<2>, r: f64) -> (f64, f64) {
        ((i as f64 + 1.0) * d[0] + (j as f64) * d[1] * d[1], r)
    }

    #[test]
    fn every_pair_once_for_both_particles_as_a_full_sweep_sums_it() {
        let (x, list, radius) = sorted_cloud(70);
        let n = x.len();
        assert!(block_len(n) < n, "the test must cut the set into blocks");
        // Full sweep: particle i sums the term of every pair it is in, oriented lo -> hi.
        // The last entry is the sum of |terms|, the scale of the round-off.
        let full: Vec<(f64, f64, usize, f64)> = (0..n)
            .map(|i| {
                let init = (0.0, 0.0, 0, 0.0);
                list.fold_neighbours(&x[i], &x, radius, init, |(f, s, c, a), j, d, r| {
                    if j == i {
                        return (f, s, c, a);
                    }
                    let (lo, hi, d_lo) = if i < j { (i, j, d) } else { (j, i, -d) };
                    let (t, u) = term(lo, hi, d_lo, r);
                    let sign = if i < j { 1.0 } else { -1.0 };
                    (f + sign * t, s + u, c + 1, a + t.abs())
                })
            })
            .collect();
        let mut out = vec![(0.0, 0.0, 0usize); n];
        let mut shares = PairShares::default();
        let sweep = |out: &mut [(f64, f64, usize)], shares: &mut PairShares<(f64, f64, usize)>| {
            list.par_pair_sweep(
                &x,
                radius,
                out,
                shares,
                (0.0, 0.0, 0),
                |(f, s, c), i, j, d, r| {
                    let (t, u) = term(i, j, d, r);
                    ((f + t, s + u, c + 1), (-t, u, 1))
                },
                |o, (t, u, c)| {
                    o.0 += t;
                    o.1 += u;
                    o.2 += c;
                },
            )
        };
        sweep(&mut out, &mut shares);
        // Both ways across a cut are taken: the halos, and the lists of the pairs across
        // the periodic sides.
        assert!(shares.halos.iter().any(|h| !h.is_empty()));
        assert!(shares.far.iter().flatten().any(|f| !f.is_empty()));
        let total: f64 = out.iter().map(|o| o.0).sum();
        for i in 0..n {
            assert_eq!(out[i].2, full[i].2, "neighbour count of {i}");
            // The sums differ in their order of addition (and, across a periodic cut, the two
            // orientations of d round differently): equal to round-off of the terms' scale.
            let tol = 1e-14 * full[i].3;
            assert!(
                (out[i].0 - full[i].0).abs() < tol,
                "{i}: {:?} {:?}",
                out[i],
                full[i]
            );
            assert!((out[i].1 - full[i].1).abs() < 1e-13 * (1.0 + full[i].1));
        }
        // Antisymmetric shares cancel: the total is round-off of the sum of terms.
        let scale: f64 = out.iter().map(|o| o.0.abs()).sum();
        assert!(total.abs() < 1e-12 * scale, "{total} against {scale}");
        // The same sums, to the last bit, on one thread and again on the pool.
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let mut again = vec![(0.0, 0.0, 0usize); n];
        one.install(|| sweep(&mut again, &mut shares));
        assert_eq!(again, out);
    }
}
