//! Pure error and the lack-of-fit test of a regression model on replicated design points
//! (Montgomery, "Design and Analysis of Experiments", ch. 10, "Testing for lack of fit").
//!
//! With `n` runs at `m` distinct points (`n_i` at point i, mean `ȳ_i`) and a least-squares fit
//! of `p` parameters with predictions `ŷ_i`, the residual sum of squares splits into
//!
//! - pure error `SS_PE = Σ_i Σ_j (y_ij - ȳ_i)²`, `n - m` degrees of freedom: the scatter
//!   between replicates, which no model of the factors can explain;
//! - lack of fit `SS_LOF = Σ_i n_i (ȳ_i - ŷ_i)²`, `m - p` degrees of freedom: how far the
//!   point means are from the model;
//!
//! and `F₀ = (SS_LOF / (m - p)) / (SS_PE / (n - m))` follows F(m - p, n - m) when the model is
//! right; a small p-value says the model misses a systematic part of the response. The test
//! needs replicates (`n > m`) and more points than parameters (`m > p`).

use nalgebra::DMatrix;
use statrs::distribution::{ContinuousCDF, FisherSnedecor};

use super::{ols, quadratic_terms};

/// The split of a fit's residuals into pure error and lack of fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LackOfFit {
    /// Pure-error sum of squares.
    pub ss_pure_error: f64,
    /// Its degrees of freedom, n - m.
    pub dof_pure_error: usize,
    /// Lack-of-fit sum of squares.
    pub ss_lack_of_fit: f64,
    /// Its degrees of freedom, m - p.
    pub dof_lack_of_fit: usize,
    /// F₀ (module doc).
    pub f: f64,
    /// P(F(m - p, n - m) > F₀).
    pub p_value: f64,
}

impl LackOfFit {
    /// The pure-error standard deviation, √(SS_PE / (n - m)): the scatter of one run.
    pub fn pure_error_sd(&self) -> f64 {
        (self.ss_pure_error / self.dof_pure_error as f64).sqrt()
    }
}

/// Why a lack-of-fit test cannot be made.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum NoTest {
    /// No point was run more than once: no pure error.
    NoReplicates,
    /// No more distinct points than parameters: no degrees of freedom for lack of fit.
    NoLackOfFitDof {
        /// Distinct points.
        points: usize,
        /// Model parameters.
        parameters: usize,
    },
    /// The least-squares fit failed (rank deficiency, non-finite data).
    Fit(String),
}

impl std::fmt::Display for NoTest {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NoTest::NoReplicates => write!(
                f,
                "no replicates: pure error needs a design point run more than once"
            ),
            NoTest::NoLackOfFitDof { points, parameters } => write!(
                f,
                "no degrees of freedom for lack of fit: {points} design points for \
                 {parameters} model parameters"
            ),
            NoTest::Fit(e) => write!(f, "the least-squares fit failed: {e}"),
        }
    }
}

/// The lack-of-fit test of the least-squares fit of `y` on the columns of `a`; `point[k]` is
/// the design point (any label; equal labels are replicates) of row `k`.
pub fn lack_of_fit(a: &DMatrix<f64>, y: &[f64], point: &[usize]) -> Result<LackOfFit, NoTest> {
    let (n, p) = (a.nrows(), a.ncols());
    let mut labels: Vec<usize> = point.to_vec();
    labels.sort_unstable();
    labels.dedup();
    let m = labels.len();
    if n != y.len() || n != point.len() {
        return Err(NoTest::Fit(format!(
            "{n} rows, {} responses, {} point labels",
            y.len(),
            point.len()
        )));
    }
    if n <= m {
        return Err(NoTest::NoReplicates);
    }
    if m <= p {
        return Err(NoTest::NoLackOfFitDof {
            points: m,
            parameters: p,
        });
    }
    let fit = ols(a, y).map_err(|e| NoTest::Fit(e.to_string()))?;
    // Point means and the pure error about them, in label order (the sums do not depend on
    // the order of the rows beyond rounding, and the rows come in the study's fixed order).
    let mut sum = vec![0.0; m];
    let mut count = vec![0usize; m];
    let at = |k: usize| labels.binary_search(&point[k]).expect("a known label");
    for k in 0..n {
        sum[at(k)] += y[k];
        count[at(k)] += 1;
    }
    let means: Vec<f64> = sum.iter().zip(&count).map(|(s, &c)| s / c as f64).collect();
    let ss_pure_error: f64 = (0..n).map(|k| (y[k] - means[at(k)]).powi(2)).sum();
    // SS_LOF = SS_E - SS_PE, written as Σ n_i (ȳ_i - ŷ_i)² to keep its digits when the fit is
    // close (SS_E and SS_PE nearly equal).
    let beta = nalgebra::DVector::from_column_slice(&fit.beta);
    let mut ss_lack_of_fit = 0.0;
    let mut seen = vec![false; m];
    for k in 0..n {
        let i = at(k);
        if !seen[i] {
            seen[i] = true;
            let pred = (a.row(k) * &beta)[(0, 0)];
            ss_lack_of_fit += count[i] as f64 * (means[i] - pred).powi(2);
        }
    }
    let (dof_pe, dof_lof) = (n - m, m - p);
    let f = (ss_lack_of_fit / dof_lof as f64) / (ss_pure_error / dof_pe as f64);
    let p_value = if f.is_finite() {
        FisherSnedecor::new(dof_lof as f64, dof_pe as f64).map_or(f64::NAN, |d| d.sf(f.max(0.0)))
    } else {
        // No scatter between replicates: any misfit is infinitely significant, none is not.
        if ss_lack_of_fit > 0.0 { 0.0 } else { f64::NAN }
    };
    Ok(LackOfFit {
        ss_pure_error,
        dof_pure_error: dof_pe,
        ss_lack_of_fit,
        dof_lack_of_fit: dof_lof,
        f,
        p_value,
    })
}

/// The lack-of-fit test of the response surface's full quadratic model (intercept and the
/// five terms of [`super::TERM_NAMES`], fitted by least squares as in
/// [`super::factor_p_values`]) on runs at (`speed`, `ratio`); runs at equal factors are
/// replicates.
pub fn quadratic_lack_of_fit(speed: &[f64], ratio: &[f64], y: &[f64]) -> Result<LackOfFit, NoTest> {
    let n = speed.len();
    if ratio.len() != n {
        return Err(NoTest::Fit(format!("{n} speeds, {} ratios", ratio.len())));
    }
    let mut distinct: Vec<(f64, f64)> = speed.iter().copied().zip(ratio.iter().copied()).collect();
    distinct.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    distinct.dedup();
    let point: Vec<usize> = (0..n)
        .map(|k| {
            distinct
                .iter()
                .position(|&d| d == (speed[k], ratio[k]))
                .expect("every run is a point")
        })
        .collect();
    let a = DMatrix::from_fn(n, 6, |i, j| {
        if j == 0 {
            1.0
        } else {
            quadratic_terms(speed[i], ratio[i])[j - 1]
        }
    });
    lack_of_fit(&a, y, &point)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 3 × 3 design (speed 100/200/300, ratio 5/10/15), three replicates per point with
    /// offsets +d, 0, -d (d = 1) about y = (speed - 200)² / 100.
    fn replicated() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (mut s, mut r, mut y) = (Vec::new(), Vec::new(), Vec::new());
        for rep in [1.0, 0.0, -1.0] {
            for speed in [100.0, 200.0, 300.0] {
                for ratio in [5.0, 10.0, 15.0] {
                    s.push(speed);
                    r.push(ratio);
                    y.push((speed - 200.0f64).powi(2) / 100.0 + rep);
                }
            }
        }
        (s, r, y)
    }

    #[test]
    fn a_quadratic_model_of_quadratic_data_has_no_lack_of_fit() {
        // The point means lie on the quadratic exactly, so SS_LOF = 0 (rounding only) and
        // SS_PE = 9 points × (1 + 0 + 1) = 18 on 27 - 9 = 18 dof; m - p = 9 - 6 = 3.
        let (s, r, y) = replicated();
        let t = quadratic_lack_of_fit(&s, &r, &y).unwrap();
        assert!((t.ss_pure_error - 18.0).abs() < 1e-9, "{t:?}");
        assert_eq!((t.dof_pure_error, t.dof_lack_of_fit), (18, 3));
        assert!(t.ss_lack_of_fit < 1e-12, "{t:?}");
        assert!(t.p_value > 0.999, "{t:?}");
        assert!((t.pure_error_sd() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn a_linear_model_of_quadratic_data_lacks_fit() {
        // By hand: the balanced design makes the linear fit of the means flat at their mean,
        // 200/3; the residuals per speed are 100/3, -200/3, 100/3 at three ratios each, so
        // Σ (ȳ_i - ŷ_i)² = 3 (2 (100/3)² + (200/3)²) = 20000 and SS_LOF = 3 replicates ×
        // 20000 = 60000 on 9 - 3 = 6 dof; MS_PE = 18 / 18 = 1, so F₀ = 10000.
        let (s, r, y) = replicated();
        let point: Vec<usize> = (0..27).map(|k| k % 9).collect();
        let a = DMatrix::from_fn(27, 3, |i, j| [1.0, s[i], r[i]][j]);
        let t = lack_of_fit(&a, &y, &point).unwrap();
        assert!((t.ss_lack_of_fit - 60000.0).abs() < 1e-6, "{t:?}");
        assert!((t.ss_pure_error - 18.0).abs() < 1e-9);
        assert_eq!((t.dof_lack_of_fit, t.dof_pure_error), (6, 18));
        assert!((t.f - 10000.0).abs() < 1e-6, "{t:?}");
        assert!(t.p_value < 1e-20, "{t:?}");
    }

    #[test]
    fn a_known_f_gives_the_tabulated_p_value() {
        // F(3, 18) upper 5 % point is 3.16 (Montgomery, Appendix Table IV): a lack of fit
        // built to give F₀ = 3.16 has p = 0.05 to the table's rounding.
        let (s, r, y) = replicated();
        // Adding c·speed²·ratio² (a direction the quadratic model lacks on the 3 × 3 grid)
        // at every replicate raises SS_LOF only; c for F₀ = 3.16 by bisection.
        let f_of = |c: f64| {
            let y2: Vec<f64> = (0..y.len())
                .map(|k| y[k] + c * (s[k] * r[k]).powi(2) * 1e-6)
                .collect();
            quadratic_lack_of_fit(&s, &r, &y2).unwrap()
        };
        let (mut lo, mut hi) = (0.0, 10.0);
        assert!(f_of(hi).f > 3.16);
        for _ in 0..100 {
            let c = 0.5 * (lo + hi);
            if f_of(c).f < 3.16 { lo = c } else { hi = c }
        }
        let t = f_of(lo);
        assert!((t.f - 3.16).abs() < 1e-6, "{t:?}");
        assert!((t.ss_pure_error - 18.0).abs() < 1e-9, "{t:?}");
        assert!((t.p_value - 0.05).abs() < 1e-3, "{t:?}");
    }

    #[test]
    fn the_test_says_why_it_cannot_be_made() {
        let (s, r, y) = replicated();
        // One replicate: no pure error.
        assert_eq!(
            quadratic_lack_of_fit(&s[..9], &r[..9], &y[..9]),
            Err(NoTest::NoReplicates)
        );
        // Four points replicated, six parameters: no dof for lack of fit.
        let pick: Vec<usize> = (0..27)
            .filter(|k| [0, 2, 6, 8].contains(&(k % 9)))
            .collect();
        let g = |v: &[f64]| pick.iter().map(|&k| v[k]).collect::<Vec<_>>();
        let e = quadratic_lack_of_fit(&g(&s), &g(&r), &g(&y)).unwrap_err();
        assert_eq!(
            e,
            NoTest::NoLackOfFitDof {
                points: 4,
                parameters: 6
            }
        );
        assert!(
            e.to_string()
                .contains("no degrees of freedom for lack of fit")
        );
    }
}
