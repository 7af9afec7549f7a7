//! A box's statistics as matplotlib's `cbook.boxplot_stats(whis=1.5)` computes them.

/// Quartiles (numpy's default linear interpolation), whiskers at the furthest data within
/// 1.5 IQR of the box, the outliers beyond them, and the mean.
#[derive(Clone, Debug, PartialEq)]
pub struct BoxStats {
    pub q1: f64,
    pub median: f64,
    pub q3: f64,
    pub mean: f64,
    pub whislo: f64,
    pub whishi: f64,
    /// In the sample's sorted order.
    pub fliers: Vec<f64>,
}

/// `numpy.percentile(sorted, 100 * q)` (method "linear") of sorted values.
pub fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    let n = sorted.len();
    if n == 0 {
        return f64::NAN;
    }
    let pos = q * (n - 1) as f64;
    let j = (pos.floor() as usize).min(n - 1);
    let g = pos - j as f64;
    if j + 1 >= n {
        return sorted[n - 1];
    }
    let (a, b) = (sorted[j], sorted[j + 1]);
    // numpy's _lerp: exact at both ends
    let diff = b - a;
    if g >= 0.5 {
        b - diff * (1.0 - g)
    } else {
        a + diff * g
    }
}

/// The statistics of the finite values of `sample` (None if there are none).
pub fn box_stats(sample: &[f64]) -> Option<BoxStats> {
    let mut x: Vec<f64> = sample.iter().copied().filter(|v| v.is_finite()).collect();
    if x.is_empty() {
        return None;
    }
    x.sort_by(f64::total_cmp);
    let q1 = quantile_sorted(&x, 0.25);
    let median = quantile_sorted(&x, 0.5);
    let q3 = quantile_sorted(&x, 0.75);
    let iqr = q3 - q1;
    let (loval, hival) = (q1 - 1.5 * iqr, q3 + 1.5 * iqr);
    let whishi = match x.iter().copied().filter(|&v| v <= hival).reduce(f64::max) {
        Some(m) if m >= q3 => m,
        _ => q3,
    };
    let whislo = match x.iter().copied().filter(|&v| v >= loval).reduce(f64::min) {
        Some(m) if m <= q1 => m,
        _ => q1,
    };
    let fliers = x
        .iter()
        .copied()
        .filter(|&v| v < whislo || v > whishi)
        .collect();
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    Some(BoxStats {
        q1,
        median,
        q3,
        mean,
        whislo,
        whishi,
        fliers,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quartiles_interpolate_linearly() {
        let x = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile_sorted(&x, 0.25), 1.75);
        assert_eq!(quantile_sorted(&x, 0.5), 2.5);
        assert_eq!(quantile_sorted(&x, 0.75), 3.25);
        assert_eq!(quantile_sorted(&[7.0], 0.25), 7.0);
    }

    #[test]
    fn whiskers_and_outliers_by_hand() {
        // sorted: -4, 0.5, 1, 1.5, 2, 2.5, 3, 9 (n = 8, positions 1.75, 3.5, 5.25)
        // q1 = 0.5 + 0.75 * 0.5 = 0.875, median = 1.75, q3 = 2.5 + 0.25 * 0.5 = 2.625
        // iqr = 1.75: whiskers may reach -1.75 .. 5.25, so they end at 0.5 and 3;
        // -4 and 9 are outliers; the mean is 15.5 / 8
        let s = box_stats(&[0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 9.0, -4.0]).unwrap();
        assert_eq!(s.q1, 0.875);
        assert_eq!(s.median, 1.75);
        assert_eq!(s.q3, 2.625);
        assert_eq!((s.whislo, s.whishi), (0.5, 3.0));
        assert_eq!(s.fliers, vec![-4.0, 9.0]);
        assert_eq!(s.mean, 15.5 / 8.0);
    }

    #[test]
    fn non_finite_values_are_ignored() {
        // 1, 2, 3, 4, 12: q1 2, median 3, q3 4, iqr 2: upper reach 7, so 12 is an outlier
        let s = box_stats(&[1.0, f64::NAN, 2.0, 3.0, f64::INFINITY, 4.0, 12.0]).unwrap();
        assert_eq!((s.q1, s.median, s.q3), (2.0, 3.0, 4.0));
        assert_eq!((s.whislo, s.whishi), (1.0, 4.0));
        assert_eq!(s.fliers, vec![12.0]);
        assert_eq!(box_stats(&[f64::NAN]), None);
        assert_eq!(box_stats(&[]), None);
        // one value: everything at it
        let s = box_stats(&[2.0]).unwrap();
        assert_eq!(
            (s.q1, s.q3, s.whislo, s.whishi, s.mean),
            (2.0, 2.0, 2.0, 2.0, 2.0)
        );
        assert!(s.fliers.is_empty());
    }
}
