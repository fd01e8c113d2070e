//! Error measures shared by the cases (CASES.md, common rules): weighted relative norms,
//! RMS differences and linear interpolation of sampled curves.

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
}
