//! Assembly of the pressure Poisson equation (Cummins & Rudman 1999; Lind et al. 2012).
//!
//! The Laplacian is the standard SPH form
//! `lap p_i = sum_j 2 V_j (p_i - p_j) r_ij . grad W_ij / (r_ij^2 + eta^2)`; the system holds
//! `-lap p = b`, so that its matrix is positive. Row `i` is scaled by `V_i`: the entries
//! become `V_i V_j K_ij` with `K_ij = K_ji`, and the matrix is symmetric.
//!
//! Unknowns: the fluid particles not held by a Dirichlet value (free surface, or one pinned
//! particle where nothing else fixes the level), then the wall particles that see fluid.
//! A wall row is the Neumann condition of Adami et al. (2012) in the weights of the
//! Laplacian: `sum_f K_wf V_f (p_w - p_f - rho0 (g - a_w) . r_wf) = 0`, i.e. the wall
//! pressure is the weighted mean of `p_f + rho0 (g - a_w) . r_wf`. Its rows are
//! symmetric with the fluid rows after the same volume scaling.

use crate::linear::SparseSystem;
use rayon::prelude::*;
use sph_core::{CellList, Kernel, KernelShape, Vector};

/// What a fluid particle is in the system.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Role {
    /// Its pressure is an unknown.
    Unknown,
    /// Its pressure is given (free surface, or the pinned particle).
    Dirichlet(f64),
}

/// The layout and sources the assembly reads.
pub struct PpeInput<'a, K: KernelShape, const D: usize> {
    /// The kernel.
    pub kernel: &'a Kernel<K, D>,
    /// Regularisation `eta^2` of `1 / r^2`.
    pub eta2: f64,
    /// Fluid positions (indexed by `fluid_list`).
    pub fluid_x: &'a [Vector<D>],
    /// Fluid volumes.
    pub fluid_vol: &'a [f64],
    /// Fluid cell list.
    pub fluid_list: &'a CellList<D>,
    /// Role of each fluid particle.
    pub role: &'a [Role],
    /// Source `b_i` of `-lap p = b` for each fluid particle (unscaled).
    pub source: &'a [f64],
    /// Wall positions (empty without walls).
    pub wall_x: &'a [Vector<D>],
    /// Wall volumes.
    pub wall_vol: &'a [f64],
    /// Wall cell list (unused without walls).
    pub wall_list: &'a CellList<D>,
    /// `rho0 (g - a_w)` for each wall particle (the Neumann gradient).
    pub wall_gradient: &'a [Vector<D>],
    /// Walls above a free surface, left out of the system (air to the fluid); empty: none.
    pub wall_dry: &'a [bool],
}

/// The assembled system and the map from particles to rows.
#[derive(Clone, Debug, Default)]
pub struct Ppe {
    /// The matrix (symmetric).
    pub a: SparseSystem,
    /// The right-hand side.
    pub b: Vec<f64>,
    /// Row of each fluid particle (`None`: Dirichlet).
    pub fluid_row: Vec<Option<usize>>,
    /// Row of each wall particle (`None`: no fluid within its support).
    pub wall_row: Vec<Option<usize>>,
}

/// The pair weight `K_ij = -2 (dW/dr / r) r^2 / (r^2 + eta^2)` (positive).
#[inline(always)]
fn pair_weight<K: KernelShape, const D: usize>(k: &Kernel<K, D>, r: f64, eta2: f64) -> f64 {
    let r2 = r * r;
    -2.0 * k.f_ij(r) * r2 / (r2 + eta2)
}

/// Assembles the system from triplet rows (in parallel over rows).
pub fn assemble<K: KernelShape, const D: usize>(inp: &PpeInput<'_, K, D>) -> Ppe {
    let k = inp.kernel;
    let support = k.support();
    let nf = inp.fluid_x.len();
    let nw = inp.wall_x.len();
    let mut fluid_row = vec![None; nf];
    let mut n = 0usize;
    for (i, r) in inp.role.iter().enumerate() {
        if *r == Role::Unknown {
            fluid_row[i] = Some(n);
            n += 1;
        }
    }
    // A wall is an unknown when some fluid particle lies within its support.
    let wetted: Vec<bool> = if nw > 0 {
        inp.wall_x
            .par_iter()
            .with_min_len(512)
            .map(|xw| {
                inp.fluid_list
                    .fold_neighbours(xw, inp.fluid_x, support, false, |a, _, _, r| a || r > 0.0)
            })
            .collect()
    } else {
        Vec::new()
    };
    let mut wall_row = vec![None; nw];
    for (w, &wet) in wetted.iter().enumerate() {
        if wet && !inp.wall_dry.get(w).copied().unwrap_or(false) {
            wall_row[w] = Some(n);
            n += 1;
        }
    }
    let fr = &fluid_row;
    let wr = &wall_row;
    let eta2 = inp.eta2;
    // Fluid rows.
    let fluid_rows: Vec<(Vec<(usize, f64)>, f64)> = (0..nf)
        .into_par_iter()
        .with_min_len(256)
        .filter_map(|i| {
            let row = fr[i]?;
            let xi = inp.fluid_x[i];
            let vi = inp.fluid_vol[i];
            let mut e = Vec::with_capacity(40);
            e.push((row, 0.0));
            let (mut diag, mut b) = (0.0, inp.source[i]);
            inp.fluid_list
                .for_each_neighbour(&xi, inp.fluid_x, support, |j, _, r| {
                    if j == i || r <= 0.0 {
                        return;
                    }
                    let c = inp.fluid_vol[j] * pair_weight(k, r, eta2);
                    diag += c;
                    match inp.role[j] {
                        Role::Unknown => e.push((fr[j].unwrap_or(0), -c * vi)),
                        Role::Dirichlet(p) => b += c * p,
                    }
                });
            if nw > 0 {
                inp.wall_list
                    .for_each_neighbour(&xi, inp.wall_x, support, |w, _, r| {
                        // A dry wall is air to the fluid.
                        if r <= 0.0 || inp.wall_dry.get(w).copied().unwrap_or(false) {
                            return;
                        }
                        let c = inp.wall_vol[w] * pair_weight(k, r, eta2);
                        diag += c;
                        if let Some(col) = wr[w] {
                            e.push((col, -c * vi));
                        }
                    });
            }
            e[0].1 = diag * vi;
            Some((e, b * vi))
        })
        .collect();
    // Wall rows.
    let wall_rows: Vec<(Vec<(usize, f64)>, f64)> = (0..nw)
        .into_par_iter()
        .with_min_len(256)
        .filter_map(|w| {
            let row = wr[w]?;
            let xw = inp.wall_x[w];
            let vw = inp.wall_vol[w];
            let g = inp.wall_gradient[w];
            let mut e = Vec::with_capacity(30);
            e.push((row, 0.0));
            let (mut diag, mut b) = (0.0, 0.0);
            inp.fluid_list
                .for_each_neighbour(&xw, inp.fluid_x, support, |f, d, r| {
                    if r <= 0.0 {
                        return;
                    }
                    let c = inp.fluid_vol[f] * pair_weight(k, r, eta2);
                    diag += c;
                    // d = x_w - x_f.
                    b += c * g.dot(&d);
                    match inp.role[f] {
                        Role::Unknown => e.push((fr[f].unwrap_or(0), -c * vw)),
                        Role::Dirichlet(p) => b += c * p,
                    }
                });
            e[0].1 = diag * vw;
            Some((e, b * vw))
        })
        .collect();
    let mut rows = Vec::with_capacity(n);
    let mut b = Vec::with_capacity(n);
    for (e, bi) in fluid_rows.into_iter().chain(wall_rows) {
        rows.push(e);
        b.push(bi);
    }
    Ppe {
        a: SparseSystem::from_rows(&rows),
        b,
        fluid_row,
        wall_row,
    }
}
