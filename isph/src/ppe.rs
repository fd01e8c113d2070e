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

use crate::linear::{RowBlock, SparseSystem};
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
    /// Fluid particle ids (distinct, below the number of fluid particles), which name the
    /// rows for the next step's solve ([`SparseSystem::row_key`]: the id for a fluid row,
    /// the number of fluid particles plus the index for a wall row); empty: rows not named.
    pub fluid_id: &'a [u32],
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
    /// The walls left out of the system (air to the fluid), one entry per wall; it then
    /// decides alone which walls are unknowns, and must leave out every wall without fluid in
    /// its support (isph's `dry_walls` does). Empty: a wall is an unknown when some fluid
    /// particle lies within its support.
    pub wall_dry: &'a [bool],
    /// The normal-flux part of the wall condition, when given (see [`WallFlux`]).
    pub wall_flux: Option<WallFlux<'a, D>>,
}

/// `sum_j V K_ij` over the neighbours of a particle in a full lattice of spacing `dx` (the
/// diagonal of a fluid row in a full support): the scale of the wall-wetting thresholds (`crate::walls`).
pub fn lattice_pair_weight_sum<K: KernelShape, const D: usize>(
    k: &Kernel<K, D>,
    dx: f64,
    eta2: f64,
) -> f64 {
    crate::sources::lattice_sum(k, dx, |r| {
        if r > 0.0 && r < k.support() {
            pair_weight(k, r, eta2)
        } else {
            0.0
        }
    })
}

/// The velocity part of the projection's wall condition,
/// `dp/dn = rho0 (g - a_w) . n + (rho0 / dt) (u_f - u_w) . n`: the pressure a wall needs to
/// stop, in one step, the fluid that moves towards it. Without it the wall pressure is the
/// hydrostatic extrapolation alone, which cannot take out a normal velocity once the fluid
/// has one. Only the normal part of the fluid velocity counts. The walls
/// of this solver do not move, so `u_w . n = 0`. Only walls at rest take the term (a sliding
/// lid drives the fluid along it; measured on the lid cavity at N = 50 with estimated normals,
/// the term on the lid halved the kinetic energy). The divergence source must then leave the
/// normal relative velocity at these walls out, or the wall is counted twice and the fluid
/// bounces off it (see the solver's `sources`).
#[derive(Clone, Copy)]
pub struct WallFlux<'a, const D: usize> {
    /// `rho0 / dt`.
    pub rho_over_dt: f64,
    /// Fluid velocity without the body-force increment (`u* - g dt`).
    pub fluid_v: &'a [Vector<D>],
    /// Wall velocities (a sliding wall takes no flux term).
    pub wall_v: &'a [Vector<D>],
    /// Unit wall normals, pointing into the fluid.
    pub wall_normal: &'a [Vector<D>],
    /// Only fluid moving towards the wall counts, so that the fluid may leave the wall (air
    /// taking its place; the solver's `wall_separation`, off by default). It makes the
    /// approximate projection amplify a mode in a tank at rest (isph's tests).
    pub one_sided: bool,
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

/// Particles per block of the parallel assembly.
const ASSEMBLY_BLOCK: usize = 256;

/// The pair weight `K_ij = -2 (dW/dr / r) r^2 / (r^2 + eta^2)` (positive).
#[inline(always)]
pub(crate) fn pair_weight<K: KernelShape, const D: usize>(
    k: &Kernel<K, D>,
    r: f64,
    eta2: f64,
) -> f64 {
    // The Laplacian of Morris et al. (1997), with the volume applied by the caller.
    sph_core::terms::viscosity::laplacian_factor(-2.0, k.f_ij(r), r * r, eta2)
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
    // A wall is an unknown where `wall_dry` does not leave it out, or without it when some
    // fluid particle lies within its support.
    let decided = inp.wall_dry.len() == nw;
    let wetted: Vec<bool> = if nw > 0 && !decided {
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
    for w in 0..nw {
        let unknown = if decided { !inp.wall_dry[w] } else { wetted[w] };
        if unknown {
            wall_row[w] = Some(n);
            n += 1;
        }
    }
    let fr = &fluid_row;
    let wr = &wall_row;
    let eta2 = inp.eta2;
    // The rows in blocks of consecutive particles (fluid, then walls), assembled in
    // parallel and joined in order.
    let blocks_of =
        |count: usize, row_of: &(dyn Fn(usize, &mut RowBlock) + Sync)| -> Vec<RowBlock> {
            (0..count.div_ceil(ASSEMBLY_BLOCK))
                .into_par_iter()
                .map(|c| {
                    let items = c * ASSEMBLY_BLOCK..((c + 1) * ASSEMBLY_BLOCK).min(count);
                    let mut blk = RowBlock::default();
                    for i in items {
                        row_of(i, &mut blk);
                    }
                    blk
                })
                .collect()
        };
    // Fluid rows: the diagonal first, its value known at the end of the row.
    let fluid_row_of = |i: usize, blk: &mut RowBlock| {
        let Some(row) = fr[i] else { return };
        let xi = inp.fluid_x[i];
        let vi = inp.fluid_vol[i];
        blk.start_row(row);
        blk.push(row, 0.0);
        let (mut diag, mut b) = (0.0, inp.source[i]);
        inp.fluid_list
            .for_each_neighbour(&xi, inp.fluid_x, support, |j, _, r| {
                if j == i || r <= 0.0 {
                    return;
                }
                let c = inp.fluid_vol[j] * pair_weight(k, r, eta2);
                diag += c;
                match inp.role[j] {
                    Role::Unknown => blk.push(fr[j].unwrap_or(0), -c * vi),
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
                        blk.push(col, -c * vi);
                    }
                });
        }
        blk.set(0, diag * vi);
        blk.end_row(b * vi);
    };
    // Wall rows.
    let wall_row_of = |w: usize, blk: &mut RowBlock| {
        let Some(row) = wr[w] else { return };
        let xw = inp.wall_x[w];
        let vw = inp.wall_vol[w];
        let g = inp.wall_gradient[w];
        let flux = inp
            .wall_flux
            .filter(|fl| fl.wall_v[w] == Vector::<D>::zeros())
            .map(|fl| (fl, fl.wall_normal[w]));
        blk.start_row(row);
        blk.push(row, 0.0);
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
                if let Some((fl, n)) = flux {
                    let un = fl.fluid_v[f].dot(&n);
                    let un = if fl.one_sided { un.min(0.0) } else { un };
                    b += c * fl.rho_over_dt * un * n.dot(&d);
                }
                match inp.role[f] {
                    Role::Unknown => blk.push(fr[f].unwrap_or(0), -c * vw),
                    Role::Dirichlet(p) => b += c * p,
                }
            });
        blk.set(0, diag * vw);
        blk.end_row(b * vw);
    };
    let mut blocks = blocks_of(nf, &fluid_row_of);
    blocks.extend(blocks_of(nw, &wall_row_of));
    let (mut a, b) = SparseSystem::from_blocks(&blocks);
    debug_assert_eq!(a.n(), n);
    if inp.fluid_id.len() == nf {
        let fluid_keys = fluid_row
            .iter()
            .zip(inp.fluid_id)
            .filter_map(|(r, &id)| r.map(|_| id));
        let wall_keys = (0..nw)
            .filter(|&w| wall_row[w].is_some())
            .map(|w| (nf + w) as u32);
        a = a.with_row_keys(fluid_keys.chain(wall_keys).collect());
    }
    Ppe {
        a,
        b,
        fluid_row,
        wall_row,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linear::{SolverChoice, SparseSystem};
    use sph_core::geometry::{lattice_box, wall_layers_box};
    use sph_core::kernel::WendlandC2;
    use sph_core::GridSpec;
    use std::f64::consts::PI;

    struct Layout {
        kernel: Kernel<WendlandC2, 2>,
        x: Vec<Vector<2>>,
        vol: Vec<f64>,
        list: CellList<2>,
        wx: Vec<Vector<2>>,
        wvol: Vec<f64>,
        wlist: CellList<2>,
    }

    /// The unit square at `n` a side, with three wall layers below it when `walls`.
    fn layout(n: usize, walls: bool) -> Layout {
        let dx = 1.0 / n as f64;
        let kernel = Kernel::<WendlandC2, 2>::new(1.5 * dx);
        let x = lattice_box(Vector::<2>::zeros(), Vector::<2>::new(1.0, 1.0), dx);
        let wx = if walls {
            wall_layers_box(
                Vector::<2>::zeros(),
                Vector::<2>::new(1.0, 1.0),
                dx,
                3,
                [[false, false], [true, false]],
            )
        } else {
            Vec::new()
        };
        let spec = GridSpec::new(
            Vector::<2>::new(-0.2, -0.2),
            Vector::<2>::new(1.2, 1.2),
            kernel.support(),
            [false, false],
        )
        .unwrap();
        let mut list = CellList::new(spec.clone());
        list.build(&x);
        let mut wlist = CellList::new(spec);
        wlist.build(&wx);
        Layout {
            kernel,
            vol: vec![dx * dx; x.len()],
            wvol: vec![dx * dx; wx.len()],
            x,
            list,
            wx,
            wlist,
        }
    }

    fn system(l: &Layout, role: &[Role], source: &[f64], dry: &[bool]) -> Ppe {
        let h = l.kernel.h;
        let grad = vec![Vector::<2>::zeros(); l.wx.len()];
        assemble(&PpeInput {
            kernel: &l.kernel,
            eta2: sph_core::terms::viscosity::eta2(h),
            fluid_x: &l.x,
            fluid_vol: &l.vol,
            fluid_id: &[],
            fluid_list: &l.list,
            role,
            source,
            wall_x: &l.wx,
            wall_vol: &l.wvol,
            wall_list: &l.wlist,
            wall_gradient: &grad,
            wall_dry: dry,
            wall_flux: None,
        })
    }

    #[test]
    fn laplacian_of_a_quadratic_is_four_in_the_interior() {
        let l = layout(40, false);
        let n = l.x.len();
        let ppe = system(&l, &vec![Role::Unknown; n], &vec![0.0; n], &[]);
        assert!(ppe.a.asymmetry() < 1e-12, "asymmetry {}", ppe.a.asymmetry());
        let p: Vec<f64> = l.x.iter().map(|x| x.norm_squared()).collect();
        let mut ap = vec![0.0; n];
        ppe.a.mul(&p, &mut ap);
        let support = l.kernel.support();
        let mut worst = 0.0f64;
        for (i, x) in l.x.iter().enumerate() {
            if x.iter().all(|&c| c > support && c < 1.0 - support) {
                // The rows hold -V_i lap p.
                let lap = -ap[i] / l.vol[i];
                worst = worst.max((lap - 4.0).abs());
            }
        }
        println!("interior Laplacian of x^2 + y^2: max |lap - 4| = {worst:.3e}");
        // The lattice second moment of the Wendland C2 kernel at h = 1.5 dx is 0.3% low.
        assert!(worst < 0.02, "{worst}");
    }

    /// `-lap p = 2 pi^2 p` for `p = sin(pi x) cos(pi y)`: Dirichlet values on the particles
    /// within a support of the left, right and top sides, the homogeneous Neumann condition
    /// dp/dy = 0 at y = 0 by wall particles. Returns the largest error over the largest value.
    fn manufactured(n: usize, solver: SolverChoice) -> (f64, Vec<f64>, SparseSystem, Vec<f64>) {
        let l = layout(n, true);
        let support = l.kernel.support();
        let exact = |x: &Vector<2>| (PI * x[0]).sin() * (PI * x[1]).cos();
        let role: Vec<Role> =
            l.x.iter()
                .map(|x| {
                    if x[0] < support || x[0] > 1.0 - support || x[1] > 1.0 - support {
                        Role::Dirichlet(exact(x))
                    } else {
                        Role::Unknown
                    }
                })
                .collect();
        let source: Vec<f64> = l.x.iter().map(|x| 2.0 * PI * PI * exact(x)).collect();
        let ppe = system(&l, &role, &source, &[]);
        let mut sol = vec![0.0; ppe.b.len()];
        let rep = solver
            .build(1e-12, 5000)
            .solve(&ppe.a, &ppe.b, &mut sol)
            .unwrap();
        assert!(rep.residual < 1e-10, "{solver}: residual {}", rep.residual);
        let mut err = 0.0f64;
        for (i, x) in l.x.iter().enumerate() {
            if let Some(r) = ppe.fluid_row[i] {
                err = err.max((sol[r] - exact(x)).abs());
            }
        }
        (err, sol, ppe.a, ppe.b)
    }

    #[test]
    fn manufactured_poisson_problem_converges_with_resolution() {
        let (e1, ..) = manufactured(20, SolverChoice::Lu);
        let (e2, ..) = manufactured(40, SolverChoice::Lu);
        println!(
            "max error {e1:.3e} (N = 20) -> {e2:.3e} (N = 40), order {:.2}",
            (e1 / e2).log2()
        );
        // Measured: 2.1e-2 -> 1.4e-2 (order 0.6). At fixed h / dx the SPH Laplacian keeps the
        // lattice-moment error of its kernel (0.3% here) and the averaged Neumann rows are
        // first order, so the order is below 2.
        assert!(e2 < 0.75 * e1 && e2 < 0.02, "{e1} -> {e2}");
    }

    #[test]
    fn every_solver_gives_the_same_solution_with_a_true_residual_below_tolerance() {
        let (_, lu, a, b) = manufactured(24, SolverChoice::Lu);
        assert!(a.asymmetry() < 1e-12, "asymmetry {}", a.asymmetry());
        let scale = lu.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for choice in [
            SolverChoice::Cholesky,
            SolverChoice::Bicgstab,
            SolverChoice::Cg,
            SolverChoice::AmgCg,
        ] {
            let mut x = vec![0.0; b.len()];
            let tol = 1e-12;
            let rep = choice.build(tol, 5000).solve(&a, &b, &mut x).unwrap();
            let diff = x
                .iter()
                .zip(&lu)
                .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
            println!(
                "{choice}: {} iterations, residual {:.2e}, |x - x_lu| {diff:.2e}",
                rep.iterations, rep.residual
            );
            assert!(diff < 1e-8 * scale, "{choice}: differs from LU by {diff}");
            // The Krylov solvers stop on the true residual.
            assert!(
                rep.residual <= tol * 1.0001 || choice == SolverChoice::Cholesky,
                "{choice}: residual {}",
                rep.residual
            );
            assert!((rep.residual - a.relative_residual(&x, &b)).abs() < 1e-15);
        }
        // A looser tolerance is met by the true residual, from a nonzero initial guess.
        for choice in [
            SolverChoice::Bicgstab,
            SolverChoice::Cg,
            SolverChoice::AmgCg,
        ] {
            let mut x = vec![1.0; b.len()];
            let rep = choice.build(1e-6, 5000).solve(&a, &b, &mut x).unwrap();
            println!("{choice} from x = 1, tol 1e-6: {rep:?}");
            assert!(
                rep.residual < 1e-6 && rep.iterations > 0,
                "{choice}: {rep:?}"
            );
        }
    }
}
