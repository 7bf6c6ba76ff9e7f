//! p-values of the operating factors by ordinary least squares on the response-surface terms.
//!
//! PLS has no closed-form standard errors, and with 9 points jack-knife or permutation
//! estimates of the PLS coefficients rest on 8 or 9 refits and are coarse. The seed reports
//! one p-value per factor and response; we take it from the same quadratic model fitted by
//! OLS (which the PLS fit becomes with all 5 components):
//!
//! - per term: `t_i = b_i / se(b_i)`, `se² = diag(s² (AᵀA)⁻¹)`, `s² = RSS / (n - p)`, two-sided
//!   Student-t with `n - p` degrees of freedom;
//! - per factor: partial F-test of the full model against the model without every term that
//!   contains the factor (for speed: `x1, x1·x2, x1²`, q = 3 terms):
//!   `F = ((RSS_reduced - RSS_full) / q) / (RSS_full / (n - p))`, F(q, n - p).
//!
//! With the 3x3 design, n = 9 and p = 6 (intercept + 5 terms): **3 residual degrees of
//! freedom**, so the p-values are indicative; replicates raise the count. Reference: Montgomery,
//! "Design and Analysis of Experiments", ch. 10 (regression tests on coefficients).

use nalgebra::{DMatrix, DVector};
use statrs::distribution::{ContinuousCDF, FisherSnedecor, StudentsT};

use super::quadratic_terms;

/// An ordinary least-squares fit with coefficient tests.
#[derive(Debug, Clone, PartialEq)]
pub struct OlsFit {
    /// Coefficients, one per column of the design matrix.
    pub beta: Vec<f64>,
    /// Standard errors of the coefficients.
    pub std_err: Vec<f64>,
    /// Two-sided p-values of `beta_i = 0`.
    pub p_values: Vec<f64>,
    /// Residual sum of squares.
    pub rss: f64,
    /// Residual degrees of freedom, n - p.
    pub dof: usize,
    /// Coefficient of determination (about the mean).
    pub r2: f64,
}

/// Fits `y` on the columns of `a` (include a column of ones for an intercept).
pub fn ols(a: &DMatrix<f64>, y: &[f64]) -> crate::Result<OlsFit> {
    let (n, p) = (a.nrows(), a.ncols());
    crate::Error::check_len("OLS response", n, y.len())?;
    crate::Error::check_points("OLS with residual degrees of freedom", p + 1, n)?;
    if !y.iter().chain(a.iter()).all(|v| v.is_finite()) {
        return Err(crate::Error::NonFinite { what: "OLS data" });
    }
    let yv = DVector::from_column_slice(y);
    // SVD: robust for the badly scaled columns of speed² (1e4) next to ratio (1-35).
    let svd = a.clone().svd(true, true);
    let smax = svd.singular_values.max();
    let tol = smax * (n.max(p) as f64) * f64::EPSILON;
    let rank = svd.singular_values.iter().filter(|s| **s > tol).count();
    if rank < p {
        return Err(crate::Error::RankDeficient { rank, columns: p });
    }
    let beta = svd
        .solve(&yv, tol)
        .map_err(|_| crate::Error::RankDeficient { rank, columns: p })?;
    let resid = &yv - a * &beta;
    let rss = resid.norm_squared();
    let dof = n - p;
    let s2 = rss / dof as f64;
    // (AᵀA)⁻¹ = V S⁻² Vᵀ.
    let v_t = svd.v_t.as_ref().expect("V requested");
    let mut std_err = Vec::with_capacity(p);
    for i in 0..p {
        let d: f64 = (0..p)
            .map(|k| (v_t[(k, i)] / svd.singular_values[k]).powi(2))
            .sum();
        std_err.push((s2 * d).sqrt());
    }
    let t_dist = StudentsT::new(0.0, 1.0, dof as f64).expect("dof >= 1");
    let p_values = beta
        .iter()
        .zip(&std_err)
        .map(|(b, se)| 2.0 * t_dist.sf((b / se).abs()))
        .collect();
    let y_mean = yv.mean();
    let ss_tot: f64 = yv.iter().map(|v| (v - y_mean).powi(2)).sum();
    Ok(OlsFit {
        beta: beta.iter().copied().collect(),
        std_err,
        p_values,
        rss,
        dof,
        r2: 1.0 - rss / ss_tot,
    })
}

/// Significance of screw speed and ratio for one response.
#[derive(Debug, Clone, PartialEq)]
pub struct FactorEffects {
    /// Partial F-test p-value of screw speed (terms speed, speed·ratio, speed²).
    pub speed_p: f64,
    /// Partial F-test p-value of the ratio (terms ratio, speed·ratio, ratio²).
    pub ratio_p: f64,
    /// The full OLS fit: `beta[0]` intercept, then the terms in `TERM_NAMES` order.
    pub full: OlsFit,
}

/// Factor p-values of `y` over the design points (`speed`, `ratio`), see the module doc.
pub fn factor_p_values(speed: &[f64], ratio: &[f64], y: &[f64]) -> crate::Result<FactorEffects> {
    let n = speed.len();
    crate::Error::check_len("ratio", n, ratio.len())?;
    let row = |i: usize| {
        let t = quadratic_terms(speed[i], ratio[i]);
        [1.0, t[0], t[1], t[2], t[3], t[4]]
    };
    let full_a = DMatrix::from_fn(n, 6, |i, j| row(i)[j]);
    let full = ols(&full_a, y)?;
    let partial = |keep: [usize; 3]| -> crate::Result<f64> {
        let a = DMatrix::from_fn(n, 3, |i, j| row(i)[keep[j]]);
        let reduced = ols(&a, y)?;
        let q = 3.0;
        let f = ((reduced.rss - full.rss) / q) / (full.rss / full.dof as f64);
        let dist = FisherSnedecor::new(q, full.dof as f64).expect("positive dof");
        Ok(dist.sf(f.max(0.0)))
    };
    // Without speed: 1, ratio, ratio²; without ratio: 1, speed, speed².
    let speed_p = partial([0, 2, 5])?;
    let ratio_p = partial([0, 1, 4])?;
    Ok(FactorEffects {
        speed_p,
        ratio_p,
        full,
    })
}
