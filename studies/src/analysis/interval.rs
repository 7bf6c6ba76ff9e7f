//! The mean of replicates with its confidence interval: Student's t quantile and the interval
//! `mean ± t_{1-α/2, n-1} · s / √n` of the mean of n runs at one design point (Montgomery,
//! "Design and Analysis of Experiments", ch. 2, the confidence interval on a mean).
//!
//! The quantile is computed, for every degree of freedom, from the relation of Student's t to
//! the regularized incomplete beta function (Abramowitz and Stegun 1964, "Handbook of
//! Mathematical Functions", §26.7): for `T` with ν degrees of freedom,
//! `P(|T| > t) = I_x(ν/2, 1/2)` with `x = ν / (ν + t²)`, so the upper quantile of
//! probability `p > 1/2` is `t = √(ν (1 - x) / x)` with `x = I⁻¹_{2(1-p)}(ν/2, 1/2)`;
//! statrs' `StudentsT::inverse_cdf` evaluates exactly this. Its inverse incomplete beta loses
//! digits beyond about 10⁵ degrees of freedom, far above the 99 of the most replicates a study
//! may have.

use statrs::distribution::{ContinuousCDF, StudentsT};

use super::{mean, sd};

/// The confidence level of every interval of replicate means.
pub const CONFIDENCE: f64 = 0.95;

/// The `p` quantile of Student's t with `dof` degrees of freedom (module doc); NaN for
/// `dof <= 0` or `p` outside (0, 1).
pub fn t_quantile(p: f64, dof: f64) -> f64 {
    if !(dof > 0.0 && p > 0.0 && p < 1.0) {
        return f64::NAN;
    }
    StudentsT::new(0.0, 1.0, dof).map_or(f64::NAN, |t| t.inverse_cdf(p))
}

/// The mean of the replicates of one metric at one design point, their sample sd and the
/// half-width of the [`CONFIDENCE`] interval of the mean. With one replicate the sd and the
/// interval are undefined (NaN), never a zero width.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeanInterval {
    /// Replicates the estimate rests on.
    pub n: usize,
    /// Their mean; NaN when some replicate has no value (not measured in that run).
    pub mean: f64,
    /// Their sample sd (divisor n - 1); NaN below two replicates.
    pub sd: f64,
    /// `t_{(1+CONFIDENCE)/2, n-1} · sd / √n`; NaN below two replicates.
    pub half_width: f64,
}

impl MeanInterval {
    /// The estimate from the replicates' `values`. A non-finite value (an observable a run did
    /// not measure) makes the whole estimate undefined, so that a mean never silently rests
    /// on fewer runs than the point has.
    pub fn of(values: &[f64]) -> Self {
        let n = values.len();
        if n == 0 || values.iter().any(|v| !v.is_finite()) {
            return Self {
                n,
                mean: f64::NAN,
                sd: f64::NAN,
                half_width: f64::NAN,
            };
        }
        let m = mean(values).unwrap_or(f64::NAN);
        let s = sd(values).unwrap_or(f64::NAN);
        let t = t_quantile(0.5 * (1.0 + CONFIDENCE), (n as f64) - 1.0);
        Self {
            n,
            mean: m,
            sd: s,
            half_width: t * s / (n as f64).sqrt(),
        }
    }

    /// True when the interval exists (two or more replicates, each with a value).
    pub fn has_interval(&self) -> bool {
        self.half_width.is_finite()
    }

    /// Lower end of the interval (NaN when undefined).
    pub fn lo(&self) -> f64 {
        self.mean - self.half_width
    }

    /// Upper end of the interval (NaN when undefined).
    pub fn hi(&self) -> f64 {
        self.mean + self.half_width
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two-sided 95 % points t_{0.975, ν} of Montgomery, "Design and Analysis of
    /// Experiments", Appendix Table II (percentage points of the t distribution), given there
    /// to three decimals: the tolerance is half a unit of the last.
    #[test]
    fn t_quantiles_match_the_table() {
        for (dof, table) in [
            (1.0, 12.706),
            (2.0, 4.303),
            (4.0, 2.776),
            (9.0, 2.262),
            (29.0, 2.045),
            (120.0, 1.980),
        ] {
            let t = t_quantile(0.975, dof);
            assert!(
                (t - table).abs() < 5e-4,
                "t(0.975, {dof}) = {t}, table {table}"
            );
        }
        // ν = 1 is Cauchy: t = tan(π (p - 1/2)) exactly.
        let exact = (std::f64::consts::PI * 0.475).tan();
        assert!((t_quantile(0.975, 1.0) - exact).abs() < 1e-9 * exact);
        assert!((t_quantile(0.025, 4.0) + t_quantile(0.975, 4.0)).abs() < 1e-9);
        // Symmetric.
        assert!((t_quantile(0.025, 4.0) + t_quantile(0.975, 4.0)).abs() < 1e-9);
        // Large ν: the expansion about the normal quantile z (Abramowitz and Stegun 26.7.5),
        // t = z + (z³ + z) / 4ν + (5z⁵ + 16z³ + 3z) / 96ν² + O(ν⁻³), at ν = 1000 good to 1e-8.
        let (z, nu) = (1.959_963_984_540_054_f64, 1000.0);
        let expansion = z
            + (z.powi(3) + z) / (4.0 * nu)
            + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * nu * nu);
        assert!((t_quantile(0.975, nu) - expansion).abs() < 1e-7);
        assert!(t_quantile(0.975, 0.0).is_nan());
    }

    #[test]
    fn the_interval_of_a_hand_computed_sample() {
        // 9, 10, 14: mean 11, deviations -2, -1, 3, sum of squares 14, s² = 7;
        // half-width t_{0.975,2} √(7/3) = 4.302653 × 1.527525 = 6.572...
        let e = MeanInterval::of(&[9.0, 10.0, 14.0]);
        assert_eq!(e.n, 3);
        assert_eq!(e.mean, 11.0);
        assert!((e.sd - 7f64.sqrt()).abs() < 1e-12);
        let hw = 4.302_652_73 * (7.0f64 / 3.0).sqrt();
        assert!((e.half_width - hw).abs() < 1e-6, "{}", e.half_width);
        assert!((e.lo() - (11.0 - hw)).abs() < 1e-6 && (e.hi() - (11.0 + hw)).abs() < 1e-6);
        assert!(e.has_interval());
    }

    #[test]
    fn one_replicate_or_a_missing_value_leaves_the_interval_undefined() {
        let one = MeanInterval::of(&[27.0]);
        assert_eq!((one.n, one.mean), (1, 27.0));
        assert!(one.sd.is_nan() && one.half_width.is_nan() && !one.has_interval());
        assert!(one.lo().is_nan() && one.hi().is_nan());
        let gap = MeanInterval::of(&[1.0, f64::NAN, 2.0]);
        assert_eq!(gap.n, 3);
        assert!(gap.mean.is_nan() && !gap.has_interval());
        // Equal replicates: a true zero width, not an undefined one.
        let same = MeanInterval::of(&[6.0, 6.0]);
        assert_eq!((same.half_width, same.has_interval()), (0.0, true));
    }
}
