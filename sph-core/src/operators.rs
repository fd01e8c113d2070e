//! Discrete SPH operators shared by the methods: kernel sums (Shepard) and the Shepard probe.
//! The renormalised gradients are in [`crate::terms::gradient`].

use crate::kernel::{Kernel, KernelShape};
use crate::neighbours::{par_gather, CellList};
use crate::particles::{ParticleSet, Vector};
use crate::solver::Probe;

/// `out[i] = sum_j V_j W(x_i - x_j)` over the indexed set (with `vol`), for query points `xq`.
pub fn kernel_sum<K: KernelShape, const D: usize>(
    xq: &[Vector<D>],
    xs: &[Vector<D>],
    vol: &[f64],
    list: &CellList<D>,
    kernel: &Kernel<K, D>,
    out: &mut [f64],
) {
    let h = kernel.support();
    par_gather(out, |i, o| {
        *o = list.fold_neighbours(&xq[i], xs, h, 0.0, |s, j, _d, r| s + vol[j] * kernel.w(r));
    });
}

/// Shepard-normalised kernel interpolation of a fluid set's velocity, pressure and density
/// at a point (CASES.md probes): `f(x) = sum_j V_j f_j W / sum_j V_j W`. `None` where no
/// particle is within the support.
pub fn shepard_probe<K: KernelShape, const D: usize>(
    x: &Vector<D>,
    fluid: &ParticleSet<D>,
    list: &CellList<D>,
    kernel: &Kernel<K, D>,
) -> Option<Probe<D>> {
    let f = fluid;
    let (sw, sv, sp, sr) = list.fold_neighbours(
        x,
        &f.x,
        kernel.support(),
        (0.0, Vector::<D>::zeros(), 0.0, 0.0),
        |(sw, sv, sp, sr), j, _d, r| {
            let wv = f.vol[j] * kernel.w(r);
            (
                sw + wv,
                sv + f.v[j] * wv,
                sp + f.p[j] * wv,
                sr + f.rho[j] * wv,
            )
        },
    );
    (sw > 0.0).then(|| Probe {
        v: sv / sw,
        p: sp / sw,
        rho: sr / sw,
        shepard: sw,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::lattice_box;
    use crate::kernel::{CubicSpline, QuinticSpline, WendlandC2, WendlandC4};
    use crate::neighbours::GridSpec;

    fn lattice<const D: usize>(n: usize) -> (Vec<Vector<D>>, f64) {
        let dx = 1.0 / n as f64;
        (
            lattice_box(Vector::<D>::zeros(), Vector::<D>::from_element(1.0), dx),
            dx,
        )
    }

    fn interior<const D: usize>(x: &Vector<D>, margin: f64) -> bool {
        x.iter().all(|&c| c > margin && c < 1.0 - margin)
    }

    /// `unity_tol`: bound on |sum V W - 1| in the interior at h/dx = 1.3. It is a property of
    /// the kernel on a lattice (exact lattice sums, not tuned): quintic 4.5e-5 (2D) and
    /// 1.2e-4 (3D); cubic 5.3e-5 (2D) and 2.7e-3 (3D); Wendland C2 1.05e-2 / 9.5e-3;
    /// Wendland C4 8.5e-3 / 8.5e-3. Only the first three meet 1e-3.
    fn check_partition_and_gradient<K: KernelShape, const D: usize>(n: usize, unity_tol: f64) {
        let (xs, dx) = lattice::<D>(n);
        let h = 1.3 * dx;
        let kernel = Kernel::<K, D>::new(h);
        let spec = GridSpec::new(
            Vector::<D>::zeros(),
            Vector::<D>::from_element(1.0),
            kernel.support(),
            [false; D],
        )
        .unwrap();
        let mut list = CellList::new(spec);
        list.build(&xs);
        let vol = vec![dx.powi(D as i32); xs.len()];
        let mut sum = vec![0.0; xs.len()];
        kernel_sum(&xs, &xs, &vol, &list, &kernel, &mut sum);
        let margin = kernel.support() + 1e-9;
        for (x, s) in xs.iter().zip(&sum) {
            if interior(x, margin) {
                assert!(
                    (s - 1.0).abs() < unity_tol,
                    "{} {D}D: sum V W = {s}",
                    K::NAME
                );
            }
        }
        // Linear field: the corrected gradient is exact everywhere, boundaries included.
        let a = Vector::<D>::from_fn(|k, _| 0.7 - 1.3 * k as f64);
        let f: Vec<f64> = xs.iter().map(|x| 2.5 + a.dot(x)).collect();
        let sets = crate::terms::gradient::Sets {
            kernel: &kernel,
            fluid_x: &xs,
            fluid_vol: &vol,
            fluid_list: &list,
            wall_x: &[],
            wall_vol: &[],
            wall_list: &list,
        };
        let mut g = vec![Vector::<D>::zeros(); xs.len()];
        crate::terms::gradient::scalar_gradient(&sets, &f, &[], None, &mut g);
        for gi in &g {
            assert!(
                (gi - a).norm() < 1e-10,
                "{} {D}D gradient {gi:?} vs {a:?}",
                K::NAME
            );
        }
    }

    #[test]
    fn lattice_partition_of_unity_and_exact_linear_gradient_2d() {
        check_partition_and_gradient::<CubicSpline, 2>(40, 1e-3);
        check_partition_and_gradient::<QuinticSpline, 2>(40, 1e-3);
        check_partition_and_gradient::<WendlandC2, 2>(40, 1.1e-2);
        check_partition_and_gradient::<WendlandC4, 2>(40, 9e-3);
    }

    #[test]
    fn lattice_partition_of_unity_and_exact_linear_gradient_3d() {
        check_partition_and_gradient::<CubicSpline, 3>(16, 3e-3);
        check_partition_and_gradient::<QuinticSpline, 3>(18, 1e-3);
        check_partition_and_gradient::<WendlandC2, 3>(16, 1e-2);
        check_partition_and_gradient::<WendlandC4, 3>(16, 9e-3);
    }
}
