//! Error measures shared by the cases (CASES.md, common rules): weighted relative norms,
//! RMS differences, linear interpolation of sampled curves, and the particle-scale noise of a
//! field about its local linear fit.

use sph_core::{CellList, Kernel, KernelShape, Vector};

/// Accumulates the sums behind the relative norms of a field `f` against its exact value `f_e`:
/// `L1 = sum w|f - f_e| / sum w|f_e|`, `L2 = sqrt(sum w |f - f_e|^2 / sum w |f_e|^2)`,
/// `Linf = max|f - f_e| / max|f_e|`. For vector fields pass the norms `|f - f_e|` and `|f_e|`.
/// A non-finite sample makes every norm NaN (reported as `null`), so that it cannot hide.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ErrorNorms {
    weight: f64,
    abs_err: f64,
    abs_exact: f64,
    sq_err: f64,
    sq_exact: f64,
    max_err: f64,
    max_exact: f64,
    non_finite: bool,
    count: usize,
}

impl ErrorNorms {
    /// An empty accumulator.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds one sample of weight `w` (a particle volume, or 1 for plain sums) with error norm
    /// `err = |f - f_e|` and exact norm `exact = |f_e|`.
    pub fn add(&mut self, w: f64, err: f64, exact: f64) {
        if !(w.is_finite() && err.is_finite() && exact.is_finite()) {
            self.non_finite = true;
        }
        let (err, exact) = (err.abs(), exact.abs());
        self.count += 1;
        self.weight += w;
        self.abs_err += w * err;
        self.abs_exact += w * exact;
        self.sq_err += w * err * err;
        self.sq_exact += w * exact * exact;
        self.max_err = self.max_err.max(err);
        self.max_exact = self.max_exact.max(exact);
    }

    fn checked(&self, v: f64) -> f64 {
        if self.non_finite || self.count == 0 {
            f64::NAN
        } else {
            v
        }
    }

    /// Number of samples.
    pub fn count(&self) -> usize {
        self.count
    }
    /// Relative L1 norm.
    pub fn l1(&self) -> f64 {
        self.checked(self.abs_err / self.abs_exact)
    }
    /// Relative L2 norm.
    pub fn l2(&self) -> f64 {
        self.checked((self.sq_err / self.sq_exact).sqrt())
    }
    /// Relative maximum norm.
    pub fn linf(&self) -> f64 {
        self.checked(self.max_err / self.max_exact)
    }
    /// Largest absolute error `max|f - f_e|`.
    pub fn max_error(&self) -> f64 {
        self.checked(self.max_err)
    }
    /// Weighted mean absolute error over the largest exact value,
    /// `(sum w|f - f_e| / sum w) / max|f_e|` (PySPH's pressure L1).
    pub fn mean_over_max(&self) -> f64 {
        self.checked(self.abs_err / self.weight / self.max_exact)
    }
}

/// Weighted mean `sum w f / sum w`.
pub fn weighted_mean(samples: impl IntoIterator<Item = (f64, f64)>) -> f64 {
    let (sw, swf) = samples
        .into_iter()
        .fold((0.0, 0.0), |(sw, swf), (w, f)| (sw + w, swf + w * f));
    swf / sw
}

/// Root mean square of differences (NaN when there is none).
pub fn rms(diffs: impl IntoIterator<Item = f64>) -> f64 {
    let (n, s) = diffs
        .into_iter()
        .fold((0usize, 0.0), |(n, s), d| (n + 1, s + d * d));
    if n == 0 {
        f64::NAN
    } else {
        (s / n as f64).sqrt()
    }
}

/// Linear interpolation of the curve `(xs, ys)` (xs increasing) at `x`; `None` outside
/// `[xs[0], xs[last]]`.
pub fn interpolate(xs: &[f64], ys: &[f64], x: f64) -> Option<f64> {
    debug_assert_eq!(xs.len(), ys.len());
    let (&first, &last) = (xs.first()?, xs.last()?);
    if !(first..=last).contains(&x) {
        return None;
    }
    let k = xs.partition_point(|&v| v < x);
    if k == 0 {
        return Some(ys[0]);
    }
    let (x0, x1) = (xs[k - 1], xs[k]);
    let s = if x1 > x0 { (x - x0) / (x1 - x0) } else { 1.0 };
    Some(ys[k - 1] + s * (ys[k] - ys[k - 1]))
}

/// RMS difference of a sampled curve `(xs, ys)` against reference points `(x, y)`, over the
/// reference points inside the sampled range; also returns how many points it used.
pub fn rms_against(
    xs: &[f64],
    ys: &[f64],
    reference: impl IntoIterator<Item = (f64, f64)>,
) -> (f64, usize) {
    let diffs: Vec<f64> = reference
        .into_iter()
        .filter_map(|(x, y)| interpolate(xs, ys, x).map(|v| v - y))
        .collect();
    (rms(diffs.iter().copied()), diffs.len())
}

/// Centred moving average of `(t, y)` (t increasing) over a window of `width` in `t`.
pub fn moving_average(t: &[f64], y: &[f64], width: f64) -> Vec<f64> {
    let half = 0.5 * width;
    let (mut lo, mut hi, mut sum) = (0usize, 0usize, 0.0);
    t.iter()
        .map(|&ti| {
            while hi < t.len() && t[hi] <= ti + half {
                sum += y[hi];
                hi += 1;
            }
            while t[lo] < ti - half {
                sum -= y[lo];
                lo += 1;
            }
            sum / (hi - lo) as f64
        })
        .collect()
}

/// First `t` at which `y` reaches `level` from below, interpolated linearly between samples.
pub fn first_rise(t: &[f64], y: &[f64], level: f64) -> Option<f64> {
    (1..t.len()).find_map(|k| {
        (y[k - 1] < level && y[k] >= level)
            .then(|| t[k - 1] + (t[k] - t[k - 1]) * (level - y[k - 1]) / (y[k] - y[k - 1]))
    })
}

/// Times where `y - mean` changes sign, interpolated linearly.
pub fn zero_crossings(t: &[f64], y: &[f64]) -> Vec<f64> {
    let m = y.iter().sum::<f64>() / y.len().max(1) as f64;
    (1..t.len())
        .filter_map(|k| {
            let (a, b) = (y[k - 1] - m, y[k] - m);
            (a != 0.0 && a.signum() != b.signum())
                .then(|| t[k - 1] + (t[k] - t[k - 1]) * a / (a - b))
        })
        .collect()
}

/// Indices of the strict local maxima of `y` (interior samples only).
pub fn local_maxima(y: &[f64]) -> Vec<usize> {
    (1..y.len().saturating_sub(1))
        .filter(|&k| y[k] > y[k - 1] && y[k] >= y[k + 1])
        .collect()
}

/// Least-squares line `y = slope x + intercept`; `None` with fewer than two distinct `x`.
pub fn linear_fit(x: &[f64], y: &[f64]) -> Option<(f64, f64)> {
    let n = x.len() as f64;
    if x.len() < 2 {
        return None;
    }
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    (sxx > 0.0).then(|| (sxy / sxx, my - sxy / sxx * mx))
}

/// The particle-scale noise of a field: the RMS over the particles of `f_i - a_i`, where
/// `a_i + b_i . (x - x_i)` is the least-squares plane through the neighbours within the
/// kernel's support, weighted by the kernel (the particle itself included). Exact for a
/// linear field, at a free surface too, so a smooth field gives nearly zero and only the part
/// of `f` that varies from particle to particle counts. Particles with fewer than four
/// neighbours besides themselves (loose drops) are left out, and so are those whose fit is
/// singular (all neighbours on a line). `grid` must be built on `x`, with a radius of at least
/// the support. `None` when no particle has a fit.
pub fn noise_about_linear_fit<K: KernelShape>(
    kernel: &Kernel<K, 2>,
    x: &[Vector<2>],
    f: &[f64],
    grid: &CellList<2>,
) -> Option<f64> {
    use rayon::prelude::*;
    let radius = kernel.support();
    // Each particle's residual in parallel, summed in index order (the same bits on any
    // number of threads).
    let residual = |i: usize, xi: &Vector<2>| -> Option<f64> {
        // Normal equations of the weighted fit in (1, dx, dy).
        let mut m = nalgebra::Matrix3::<f64>::zeros();
        let mut rhs = nalgebra::Vector3::<f64>::zeros();
        let mut n = 0usize;
        grid.for_each_neighbour(xi, x, radius, |j, _, r| {
            let w = kernel.w(r);
            let d = x[j] - xi;
            let basis = nalgebra::Vector3::new(1.0, d[0], d[1]);
            m += basis * basis.transpose() * w;
            rhs += basis * (w * f[j]);
            n += 1;
        });
        if n < 5 {
            return None;
        }
        // Scaled so that the conditioning test does not depend on the units of x.
        let s = nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(
            1.0,
            1.0 / radius,
            1.0 / radius,
        ));
        let ms = s * m * s;
        let inv = ms.try_inverse()?;
        if ms.norm() * inv.norm() > 1e8 {
            return None;
        }
        let coef = s * inv * s * rhs;
        Some(f[i] - coef[0])
    };
    let residuals: Vec<Option<f64>> = x
        .par_iter()
        .enumerate()
        .with_min_len(256)
        .map(|(i, xi)| residual(i, xi))
        .collect();
    let (mut sum, mut count) = (0.0, 0usize);
    for e in residuals.into_iter().flatten() {
        sum += e * e;
        count += 1;
    }
    (count > 0).then(|| (sum / count as f64).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn norms_of_a_known_error() {
        let mut n = ErrorNorms::new();
        // f_e = 1, 2, 3 with weights 1, 1, 2; f = f_e + 0.1 f_e.
        for (w, fe) in [(1.0, 1.0), (1.0, 2.0), (2.0, 3.0)] {
            n.add(w, 0.1 * fe, fe);
        }
        assert!((n.l1() - 0.1).abs() < 1e-12);
        assert!((n.l2() - 0.1).abs() < 1e-12);
        assert!((n.linf() - 0.1).abs() < 1e-12);
        assert!((n.max_error() - 0.3).abs() < 1e-12);
        assert!((n.mean_over_max() - (0.1 + 0.2 + 0.6) / 4.0 / 3.0).abs() < 1e-12);
        let mut z = ErrorNorms::new();
        z.add(1.0, 0.0, 2.0);
        assert_eq!(z.l1(), 0.0);
        z.add(1.0, f64::NAN, 1.0);
        assert!(z.l2().is_nan());
        assert!(ErrorNorms::new().l1().is_nan());
    }

    #[test]
    fn interpolation_and_rms() {
        let xs = [0.0, 1.0, 2.0];
        let ys = [0.0, 10.0, 30.0];
        assert_eq!(interpolate(&xs, &ys, 0.5), Some(5.0));
        assert_eq!(interpolate(&xs, &ys, 2.0), Some(30.0));
        assert_eq!(interpolate(&xs, &ys, 0.0), Some(0.0));
        assert_eq!(interpolate(&xs, &ys, 2.5), None);
        assert_eq!(rms([3.0, 4.0]), (12.5f64).sqrt());
        let (r, n) = rms_against(&xs, &ys, [(0.5, 4.0), (1.5, 22.0), (9.0, 0.0)]);
        assert_eq!(n, 2);
        assert!((r - 2.5f64.sqrt()).abs() < 1e-12);
        assert!((weighted_mean([(1.0, 1.0), (3.0, 5.0)]) - 4.0).abs() < 1e-12);
    }

    #[test]
    fn series_helpers() {
        let t: Vec<f64> = (0..101).map(|k| k as f64 * 0.01).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|&x| (2.0 * std::f64::consts::PI * x).cos())
            .collect();
        let z = zero_crossings(&t, &y);
        assert_eq!(z.len(), 2);
        assert!(
            (z[0] - 0.25).abs() < 3e-3 && (z[1] - 0.75).abs() < 3e-3,
            "{z:?}"
        );
        assert_eq!(local_maxima(&y), Vec::<usize>::new());
        assert_eq!(local_maxima(&[0.0, 1.0, 0.0, 2.0, 1.0]), vec![1, 3]);
        assert!((first_rise(&t, &t, 0.505).unwrap() - 0.505).abs() < 1e-12);
        assert_eq!(first_rise(&t, &t, 2.0), None);
        let (a, b) = linear_fit(&[0.0, 1.0, 2.0], &[1.0, 3.0, 5.0]).unwrap();
        assert!((a - 2.0).abs() < 1e-12 && (b - 1.0).abs() < 1e-12);
        assert!(linear_fit(&[1.0, 1.0], &[0.0, 1.0]).is_none());
        let ramp = moving_average(&t, &t, 0.1);
        assert!((ramp[50] - 0.5).abs() < 1e-9 && (ramp[0] - 0.025).abs() < 1e-9);
    }

    #[test]
    fn noise_about_the_linear_fit_is_zero_for_a_plane_and_finds_a_checkerboard() {
        // In metres and in millimetres: the fit's conditioning test must not see the units.
        for dx in [0.1, 1e-3] {
            checkerboard_on_a_plane(dx);
        }
    }

    fn checkerboard_on_a_plane(dx: f64) {
        use sph_core::kernel::WendlandC2;
        use sph_core::GridSpec;
        let mut x = Vec::new();
        let mut parity = Vec::new();
        let mut seed = 99_u64;
        let mut jitter = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            0.2 * dx * ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
        };
        for i in 0..20 {
            for j in 0..10 {
                let p = Vector::<2>::new(
                    (i as f64 + 0.5) * dx + jitter(),
                    (j as f64 + 0.5) * dx + jitter(),
                );
                x.push(p);
                parity.push(if (i + j) % 2 == 0 { 1.0 } else { -1.0 });
            }
        }
        // A loose drop far away is left out.
        x.push(Vector::<2>::new(50.0, 50.0) * dx);
        parity.push(1.0);
        let spec = GridSpec::new(
            Vector::<2>::new(-10.0, -10.0) * dx,
            Vector::<2>::new(60.0, 60.0) * dx,
            2.0 * dx,
            [false, false],
        )
        .unwrap();
        let mut grid = CellList::new(spec);
        let plane: Vec<f64> = x
            .iter()
            .map(|p| 3.0 + (-2.0 * p[0] + 7.0 * p[1]) / dx)
            .collect();
        grid.build(&x);
        let kernel = Kernel::<WendlandC2, 2>::new(dx);
        let n = noise_about_linear_fit(&kernel, &x, &plane, &grid).unwrap();
        assert!(n < 1e-12, "{n}");
        // A checkerboard of amplitude 0.01 on top: the fit averages it out, so the noise is of
        // the amplitude's order.
        let noisy: Vec<f64> = plane
            .iter()
            .zip(&parity)
            .map(|(f, s)| f + 0.01 * s)
            .collect();
        let n = noise_about_linear_fit(&kernel, &x, &noisy, &grid).unwrap();
        assert!(n > 0.005 && n < 0.015, "{n}");
    }
}
