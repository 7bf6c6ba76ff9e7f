//! Sample statistics of a scenario's time series: mean, standard deviation, regression slope.

/// Arithmetic mean; `None` for an empty slice.
pub fn mean(values: &[f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    Some(values.iter().sum::<f64>() / values.len() as f64)
}

/// Sample standard deviation (divisor n - 1, as the seed's "deviation of mass flow");
/// `None` for fewer than two values.
pub fn sd(values: &[f64]) -> Option<f64> {
    if values.len() < 2 {
        return None;
    }
    let m = mean(values)?;
    // NOTE: two-pass formula; the one-pass sum of squares loses digits when the mean is large
    // against the spread (a 30 kg/h flow with 0.5 kg/h scatter).
    let ss: f64 = values.iter().map(|v| (v - m) * (v - m)).sum();
    Some((ss / (values.len() - 1) as f64).sqrt())
}

/// Least-squares slope of `y` against `x` (units of y per unit of x); `None` when the lengths
/// differ, fewer than two points are given, or all `x` are equal.
pub fn slope(x: &[f64], y: &[f64]) -> Option<f64> {
    if x.len() != y.len() || x.len() < 2 {
        return None;
    }
    let mx = mean(x)?;
    let my = mean(y)?;
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    if sxx == 0.0 {
        return None;
    }
    Some(sxy / sxx)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_sd_of_a_small_sample() {
        // Hand computed: mean of 2,4,4,4,5,5,7,9 is 5; sum of squares 32, over n-1 = 7.
        let v = [2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0];
        assert_eq!(mean(&v), Some(5.0));
        assert!((sd(&v).unwrap() - (32.0f64 / 7.0).sqrt()).abs() < 1e-15);
        assert_eq!(mean(&[]), None);
        assert_eq!(sd(&[1.0]), None);
    }

    #[test]
    fn sd_keeps_digits_with_a_large_mean() {
        // 1e9 + {-1, 0, 1}: sd exactly 1 (two-pass formula is exact here).
        let v = [1e9 - 1.0, 1e9, 1e9 + 1.0];
        assert_eq!(sd(&v), Some(1.0));
    }

    #[test]
    fn slope_of_an_exact_line() {
        // y = 3 - 0.25 x exactly; tolerance is rounding only.
        let x: Vec<f64> = (0..20).map(|i| i as f64 * 0.5).collect();
        let y: Vec<f64> = x.iter().map(|x| 3.0 - 0.25 * x).collect();
        assert!((slope(&x, &y).unwrap() + 0.25).abs() < 1e-14);
        assert_eq!(slope(&[1.0, 1.0], &[0.0, 1.0]), None);
        assert_eq!(slope(&[1.0], &[0.0]), None);
    }
}
