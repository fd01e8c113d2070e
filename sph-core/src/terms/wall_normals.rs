//! Wall normals estimated from the fluid, for walls whose geometry gives none
//! ([`crate::geometry::WALL_NORMAL`] carries the exact ones of box walls): the unit vector from
//! a wall particle to the kernel-weighted centroid of the fluid in its support,
//! `n_w = -sum_f (x_w - x_f) W_wf / |.|`. It tilts where the fluid is thin (a splash beside a
//! wall).

use crate::kernel::{Kernel, KernelShape};
use crate::neighbours::{par_gather, CellList};
use crate::particles::Vector;

/// Normal into the fluid of every wall particle in `wall_x` (zero where no fluid is near).
pub fn estimate_wall_normals<K: KernelShape, const D: usize>(
    kernel: &Kernel<K, D>,
    wall_x: &[Vector<D>],
    fluid_x: &[Vector<D>],
    fluid_list: &CellList<D>,
    out: &mut Vec<Vector<D>>,
) {
    let support = kernel.support();
    out.resize(wall_x.len(), Vector::zeros());
    par_gather(out, |j, out| {
        // d = x_w - x_f: the normal is minus the weighted mean of d.
        let c = fluid_list.fold_neighbours(
            &wall_x[j],
            fluid_x,
            support,
            Vector::zeros(),
            |a, _, d, r| a - d * kernel.w(r),
        );
        let cn = c.norm();
        *out = if cn > 0.0 { c / cn } else { c };
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::WendlandC2;
    use crate::terms::testing::lattice;

    #[test]
    fn a_floor_under_a_fluid_block_has_upward_normals() {
        let dx = 0.05;
        let k = Kernel::<WendlandC2, 2>::new(1.5 * dx);
        let domain = (Vector::<2>::new(0.0, -0.5), Vector::<2>::new(1.0, 1.0));
        let (xs, _vol, list) = lattice(
            Vector::<2>::zeros(),
            Vector::<2>::new(1.0, 1.0),
            dx,
            &k,
            domain,
        );
        let walls: Vec<Vector<2>> = (0..20)
            .map(|i| Vector::<2>::new((i as f64 + 0.5) * dx, -0.5 * dx))
            .collect();
        let mut n = Vec::new();
        estimate_wall_normals(&k, &walls, &xs, &list, &mut n);
        for (w, ni) in walls.iter().zip(&n) {
            if w[0] > 0.2 && w[0] < 0.8 {
                assert!(
                    (ni - Vector::<2>::new(0.0, 1.0)).norm() < 1e-9,
                    "{w:?}: {ni:?}"
                );
            }
        }
        // A wall particle with no fluid in reach gets no normal.
        estimate_wall_normals(&k, &[Vector::<2>::new(0.5, -0.45)], &xs, &list, &mut n);
        assert_eq!(n[0], Vector::<2>::zeros());
    }
}
