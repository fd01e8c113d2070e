//! The shapes of a scene file's fluid blocks and obstacles, in any dimension: boxes, spheres
//! (circles in 2D) and, in 2D only, polygons.

use sph_core::Vector;

/// A region of space.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Region<const D: usize> {
    /// The box `[min, max]`.
    Box(Vector<D>, Vector<D>),
    /// The ball of a centre and a radius.
    Sphere(Vector<D>, f64),
    /// A simple polygon (2D scenes only: its points' first two components).
    Polygon(Vec<Vector<D>>),
}

impl<const D: usize> Region<D> {
    /// Whether `x` lies in the region (its boundary included).
    pub fn contains(&self, x: &Vector<D>) -> bool {
        match self {
            Region::Box(lo, hi) => (0..D).all(|a| x[a] >= lo[a] && x[a] <= hi[a]),
            Region::Sphere(c, r) => (x - c).norm() <= *r,
            Region::Polygon(p) => {
                // Even-odd rule.
                let mut inside = false;
                for k in 0..p.len() {
                    let (a, b) = (p[k], p[(k + 1) % p.len()]);
                    if (a[1] > x[1]) != (b[1] > x[1]) {
                        let at = a[0] + (x[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
                        if x[0] < at {
                            inside = !inside;
                        }
                    }
                }
                inside
            }
        }
    }

    /// The bounding box.
    pub fn bounds(&self) -> (Vector<D>, Vector<D>) {
        match self {
            Region::Box(lo, hi) => (*lo, *hi),
            Region::Sphere(c, r) => (c - Vector::<D>::repeat(*r), c + Vector::<D>::repeat(*r)),
            Region::Polygon(p) => p.iter().fold(
                (
                    Vector::<D>::repeat(f64::INFINITY),
                    Vector::<D>::repeat(f64::NEG_INFINITY),
                ),
                |(lo, hi), q| (lo.inf(q), hi.sup(q)),
            ),
        }
    }

    /// The highest point of the bounding box along the unit vector `up` (the top of a box,
    /// whose lattice rows end half a spacing below it).
    pub fn top(&self, up: &Vector<D>) -> f64 {
        let (lo, hi) = self.bounds();
        corners(&lo, &hi)
            .iter()
            .map(|c| up.dot(c))
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

/// The `2^D` corners of the box `[lo, hi]`.
pub(super) fn corners<const D: usize>(lo: &Vector<D>, hi: &Vector<D>) -> Vec<Vector<D>> {
    (0..1usize << D)
        .map(|mask| Vector::<D>::from_fn(|a, _| if mask >> a & 1 == 1 { hi[a] } else { lo[a] }))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_hold_their_points_in_2d_and_3d() {
        let b = Region::Box(Vector::<3>::zeros(), Vector::<3>::new(1.0, 2.0, 3.0));
        assert!(b.contains(&Vector::<3>::new(0.5, 2.0, 0.1)));
        assert!(!b.contains(&Vector::<3>::new(0.5, 2.1, 0.1)));
        let s = Region::Sphere(Vector::<3>::new(1.0, 1.0, 1.0), 0.5);
        assert!(s.contains(&Vector::<3>::new(1.0, 1.0, 1.49)));
        assert!(!s.contains(&Vector::<3>::new(1.3, 1.3, 1.3)));
        assert_eq!(
            s.bounds(),
            (Vector::<3>::repeat(0.5), Vector::<3>::repeat(1.5))
        );
        assert_eq!(s.top(&Vector::<3>::z()), 1.5);
        assert_eq!(b.top(&-Vector::<3>::y()), 0.0);
        let tri = Region::Polygon(vec![
            Vector::<2>::new(0.0, 0.0),
            Vector::<2>::new(2.0, 0.0),
            Vector::<2>::new(0.0, 2.0),
        ]);
        assert!(tri.contains(&Vector::<2>::new(0.5, 0.5)));
        assert!(!tri.contains(&Vector::<2>::new(1.5, 1.5)));
        assert_eq!(tri.top(&Vector::<2>::y()), 2.0);
        assert_eq!(
            corners(&Vector::<3>::zeros(), &Vector::<3>::repeat(1.0)).len(),
            8
        );
    }
}
