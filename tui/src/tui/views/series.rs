//! Downsampling of long sample series to what a widget can show: a sparkline gets one value a
//! column, a chart two points (min and max) a column, so a frame costs O(samples) arithmetic
//! and O(width) widget work however long the run.

/// Means of `n` equal index buckets of `v` (or `v` itself when it is no longer than `n`).
pub fn bucket_means(v: &[f64], n: usize) -> Vec<f64> {
    if n == 0 || v.is_empty() {
        return Vec::new();
    }
    if v.len() <= n {
        return v.to_vec();
    }
    (0..n)
        .map(|b| {
            let (lo, hi) = (b * v.len() / n, (b + 1) * v.len() / n);
            v[lo..hi].iter().sum::<f64>() / (hi - lo) as f64
        })
        .collect()
}

/// The min/max envelope of the points (`xs`, `ys`) in `bins` equal bins of x over
/// [`x_lo`, `x_hi`]: for every non-empty bin its min then its max at the bin's centre, in bin
/// order, so a line through them draws the envelope and a scatter shows the spread. Non-finite
/// points are skipped.
pub fn envelope(xs: &[f64], ys: &[f64], x_lo: f64, x_hi: f64, bins: usize) -> Vec<(f64, f64)> {
    // NOTE: also catches a NaN bound
    if bins == 0 || x_hi.is_nan() || x_lo.is_nan() || x_hi <= x_lo {
        return xs
            .iter()
            .zip(ys)
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .map(|(x, y)| (*x, *y))
            .take(2)
            .collect();
    }
    let mut lo = vec![f64::INFINITY; bins];
    let mut hi = vec![f64::NEG_INFINITY; bins];
    let w = (x_hi - x_lo) / bins as f64;
    for (&x, &y) in xs.iter().zip(ys) {
        if !(x.is_finite() && y.is_finite()) {
            continue;
        }
        let b = (((x - x_lo) / w) as isize).clamp(0, bins as isize - 1) as usize;
        lo[b] = lo[b].min(y);
        hi[b] = hi[b].max(y);
    }
    let mut out = Vec::with_capacity(2 * bins);
    for b in 0..bins {
        if lo[b] <= hi[b] {
            let x = x_lo + (b as f64 + 0.5) * w;
            out.push((x, lo[b]));
            if hi[b] > lo[b] {
                out.push((x, hi[b]));
            }
        }
    }
    out
}

/// (min, max) of the finite values, or `None`.
pub fn finite_range(v: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    v.into_iter()
        .filter(|x| x.is_finite())
        .fold(None, |r, x| match r {
            None => Some((x, x)),
            Some((a, b)) => Some((a.min(x), b.max(x))),
        })
}

/// Widens a degenerate or tight range so an axis has room around the data.
pub fn padded(range: Option<(f64, f64)>) -> (f64, f64) {
    match range {
        None => (0.0, 1.0),
        Some((a, b)) if b - a < 1e-9 => (a - 0.5 * a.abs().max(1.0), b + 0.5 * b.abs().max(1.0)),
        Some((a, b)) => (a - 0.05 * (b - a), b + 0.05 * (b - a)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bucket_means_keeps_short_series_and_averages_long_ones() {
        assert_eq!(bucket_means(&[1.0, 2.0], 5), vec![1.0, 2.0]);
        assert_eq!(bucket_means(&[1.0, 3.0, 5.0, 7.0], 2), vec![2.0, 6.0]);
        let long: Vec<f64> = (0..10_000).map(f64::from).collect();
        let b = bucket_means(&long, 80);
        assert_eq!(b.len(), 80);
        assert!(
            (b[0] - 62.0).abs() < 1e-9,
            "first bucket is 0..125, mean 62"
        );
        assert!(bucket_means(&long, 0).is_empty());
    }

    #[test]
    fn envelope_is_min_and_max_per_bin() {
        let xs: Vec<f64> = (0..1000).map(|i| i as f64 / 1000.0).collect();
        let ys: Vec<f64> = (0..1000)
            .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let e = envelope(&xs, &ys, 0.0, 1.0, 10);
        assert_eq!(e.len(), 20);
        assert_eq!((e[0].1, e[1].1), (-1.0, 1.0));
        assert!((e[0].0 - 0.05).abs() < 1e-12);
        // NaN points (a feed factor before the fill level is known) are skipped
        let e = envelope(&[0.1, 0.2], &[f64::NAN, 2.0], 0.0, 1.0, 4);
        assert_eq!(e, vec![(0.125, 2.0)]);
    }

    #[test]
    fn ranges() {
        assert_eq!(finite_range([3.0, f64::NAN, -1.0]), Some((-1.0, 3.0)));
        assert_eq!(finite_range([f64::NAN]), None);
        assert_eq!(padded(None), (0.0, 1.0));
        assert_eq!(padded(Some((2.0, 2.0))), (1.0, 3.0));
        let (a, b) = padded(Some((0.0, 10.0)));
        assert!((a + 0.5).abs() < 1e-12 && (b - 10.5).abs() < 1e-12);
    }
}
