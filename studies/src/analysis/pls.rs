//! PLS regression (projection to latent structures) by NIPALS, with autoscaling, computed the
//! way scikit-learn's `PLSRegression(scale=True)` computes it, so its coefficients can be
//! checked against it digit for digit.
//!
//! Algorithm (Wold, Sjöström & Eriksson 2001, "PLS-regression: a basic tool of chemometrics",
//! Chemom. Intell. Lab. Syst. 58, 109-130; Geladi & Kowalski 1986, Anal. Chim. Acta 185, 1-17),
//! for each component k on the deflated, autoscaled `X_k` (n x p) and `Y_k` (n x q):
//!
//! 1. `u` = first column of `Y_k` that is not all zero;
//! 2. repeat: `w = X_kᵀu / uᵀu`, `w /= |w|`; `t = X_k w`; `c = Y_kᵀt / tᵀt`; `u = Y_k c / cᵀc`,
//!    until `|w - w_old|² < tol` (a single pass when q = 1, where it is exact);
//! 3. sign so the largest `|w_i|` is positive; loadings `p = X_kᵀt / tᵀt`, `y_l = Y_kᵀt / tᵀt`;
//! 4. deflate `X_{k+1} = X_k - t pᵀ`, `Y_{k+1} = Y_k - t y_lᵀ` (regression deflation).
//!
//! Then `B = W (PᵀW)⁻¹ Y_lᵀ` for autoscaled data, and in original units
//! `b_ij = B_ij s_y,j / s_x,i`, `b0_j = ȳ_j - Σ_i b_ij x̄_i`. Scales are sample standard
//! deviations (n - 1); a constant column keeps scale 1 (as scikit-learn does).
//!
//! PLS2 (all responses in one fit, shared latent variables) is what `PLSRegression` does with a
//! multi-column `Y`; fitting one response at a time (PLS1) is calling [`Pls::fit`] with one
//! column. Note that the default `tol = 1e-6` on the squared change of `w` is scikit-learn's;
//! PLS2 weights are converged only to about 1e-3 in `w` then, which is why the default is kept
//! (agreement with the reference) and a smaller `tol` is offered.

use nalgebra::{DMatrix, DVector};

/// Iteration controls of the NIPALS inner loop (scikit-learn's `max_iter` and `tol`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlsOptions {
    /// Largest number of inner iterations per component.
    pub max_iter: usize,
    /// Convergence threshold on the squared change of the X weights between iterations.
    pub tol: f64,
}

impl Default for PlsOptions {
    fn default() -> Self {
        // scikit-learn's defaults, so results agree with PLSRegression() out of the box.
        Self {
            max_iter: 500,
            tol: 1e-6,
        }
    }
}

/// A fitted PLS regression model; coefficients are in original units.
#[derive(Debug, Clone)]
pub struct Pls {
    x_mean: DVector<f64>,
    y_mean: DVector<f64>,
    coef: DMatrix<f64>,
    intercept: DVector<f64>,
    n_components: usize,
    x_weights: DMatrix<f64>,
    x_loadings: DMatrix<f64>,
    y_loadings: DMatrix<f64>,
    n_iter: Vec<usize>,
}

/// Centres the columns and divides them by their sample standard deviation (1 if constant).
fn autoscale(m: &DMatrix<f64>) -> (DMatrix<f64>, DVector<f64>, DVector<f64>) {
    let n = m.nrows();
    let mean = DVector::from_iterator(m.ncols(), m.column_iter().map(|c| c.sum() / n as f64));
    let mut scaled = m.clone();
    let mut std = DVector::zeros(m.ncols());
    for (j, mut col) in scaled.column_iter_mut().enumerate() {
        col.add_scalar_mut(-mean[j]);
        let s = (col.norm_squared() / (n as f64 - 1.0)).sqrt();
        std[j] = if s == 0.0 { 1.0 } else { s };
        col /= std[j];
    }
    (scaled, mean, std)
}

fn check_finite(m: &DMatrix<f64>, what: &'static str) -> crate::Result<()> {
    if m.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(crate::Error::NonFinite { what })
    }
}

impl Pls {
    /// Fits `n_components` latent variables of `y` (n x q) on `x` (n x p), both autoscaled.
    ///
    /// Stops early (with fewer components, see [`Pls::n_components`]) when the deflated `Y`
    /// is exhausted, as scikit-learn does.
    pub fn fit(
        x: &DMatrix<f64>,
        y: &DMatrix<f64>,
        n_components: usize,
        options: &PlsOptions,
    ) -> crate::Result<Self> {
        let (n, p, q) = (x.nrows(), x.ncols(), y.ncols());
        crate::Error::check_points("PLS", 2, n)?;
        crate::Error::check_len("PLS responses (rows)", n, y.nrows())?;
        check_finite(x, "PLS factors")?;
        check_finite(y, "PLS responses")?;
        let max = n.min(p);
        if n_components == 0 || n_components > max {
            return Err(crate::Error::TooManyComponents {
                requested: n_components,
                max,
            });
        }
        let (mut xk, x_mean, x_std) = autoscale(x);
        let (mut yk, y_mean, y_std) = autoscale(y);
        let eps = f64::EPSILON;
        let mut w_all = DMatrix::zeros(p, n_components);
        let mut p_all = DMatrix::zeros(p, n_components);
        let mut q_all = DMatrix::zeros(q, n_components);
        let mut n_iter = Vec::with_capacity(n_components);
        for k in 0..n_components {
            // Residual columns at rounding level are exact zeros for the start vector choice.
            for mut col in yk.column_iter_mut() {
                if col.iter().all(|v| v.abs() < 10.0 * eps) {
                    col.fill(0.0);
                }
            }
            let Some(start) = yk
                .column_iter()
                .find(|c| c.iter().any(|v| v.abs() > eps))
                .map(|c| c.clone_owned())
            else {
                break; // Y fully explained: no further component carries information.
            };
            let mut u = start;
            let mut w_old: Option<DVector<f64>> = None;
            let mut w = DVector::zeros(p);
            let mut iterations = 0;
            for i in 0..options.max_iter {
                iterations = i + 1;
                w = xk.tr_mul(&u) / u.dot(&u);
                w /= w.norm() + eps;
                let t = &xk * &w;
                let c = yk.tr_mul(&t) / t.dot(&t);
                u = &yk * &c / (c.dot(&c) + eps);
                let converged = match &w_old {
                    Some(old) => (&w - old).norm_squared() < options.tol,
                    None => false,
                };
                if converged || q == 1 {
                    break;
                }
                w_old = Some(w.clone());
            }
            n_iter.push(iterations);
            // Sign convention: largest |w_i| positive (first one on ties, as numpy's argmax).
            let mut imax = 0;
            for i in 1..p {
                if w[i].abs() > w[imax].abs() {
                    imax = i;
                }
            }
            if w[imax] < 0.0 {
                w = -w;
            }
            let t = &xk * &w;
            let tt = t.dot(&t);
            let pl = xk.tr_mul(&t) / tt;
            let ql = yk.tr_mul(&t) / tt;
            xk -= &t * pl.transpose();
            yk -= &t * ql.transpose();
            w_all.set_column(k, &w);
            p_all.set_column(k, &pl);
            q_all.set_column(k, &ql);
        }
        let k = n_iter.len();
        let w_all = w_all.columns(0, k).into_owned();
        let p_all = p_all.columns(0, k).into_owned();
        let q_all = q_all.columns(0, k).into_owned();
        let ptw = p_all.tr_mul(&w_all);
        // PᵀW is triangular and well conditioned for a proper fit; the pseudo-inverse is the
        // fallback scikit-learn always uses.
        let ptw_inv = match ptw.clone().try_inverse() {
            Some(inv) => inv,
            None => ptw
                .pseudo_inverse(1e-15)
                .map_err(|_| crate::Error::RankDeficient {
                    rank: 0,
                    columns: k,
                })?,
        };
        let rotations = &w_all * ptw_inv;
        let mut coef = rotations * q_all.transpose();
        for i in 0..p {
            for j in 0..q {
                coef[(i, j)] *= y_std[j] / x_std[i];
            }
        }
        let intercept = &y_mean - coef.tr_mul(&x_mean);
        Ok(Self {
            x_mean,
            y_mean,
            coef,
            intercept,
            n_components: k,
            x_weights: w_all,
            x_loadings: p_all,
            y_loadings: q_all,
            n_iter,
        })
    }

    /// Predictions (n x q) for the rows of `x` (n x p), in original units.
    pub fn predict(&self, x: &DMatrix<f64>) -> DMatrix<f64> {
        // Centred form, as scikit-learn's predict, so the last digits agree with it too.
        let mut centred = x.clone();
        for (j, mut col) in centred.column_iter_mut().enumerate() {
            col.add_scalar_mut(-self.x_mean[j]);
        }
        let mut out = centred * &self.coef;
        for (j, mut col) in out.column_iter_mut().enumerate() {
            col.add_scalar_mut(self.y_mean[j]);
        }
        out
    }

    /// Predictions for one point (`x.len()` = p), one value per response.
    pub fn predict_one(&self, x: &[f64]) -> Vec<f64> {
        (0..self.coef.ncols())
            .map(|j| {
                let dot: f64 = x
                    .iter()
                    .zip(self.x_mean.iter())
                    .enumerate()
                    .map(|(i, (xi, mi))| (xi - mi) * self.coef[(i, j)])
                    .sum();
                self.y_mean[j] + dot
            })
            .collect()
    }

    /// Regression coefficients in original units, p x q (column j: response j).
    pub fn coefficients(&self) -> &DMatrix<f64> {
        &self.coef
    }

    /// Intercepts in original units (for uncentred `x`), one per response.
    pub fn intercept(&self) -> &DVector<f64> {
        &self.intercept
    }

    /// Number of components actually fitted.
    pub fn n_components(&self) -> usize {
        self.n_components
    }

    /// X weights `W` (p x k), for autoscaled data.
    pub fn x_weights(&self) -> &DMatrix<f64> {
        &self.x_weights
    }

    /// X loadings `P` (p x k), for autoscaled data.
    pub fn x_loadings(&self) -> &DMatrix<f64> {
        &self.x_loadings
    }

    /// Y loadings (q x k), for autoscaled data.
    pub fn y_loadings(&self) -> &DMatrix<f64> {
        &self.y_loadings
    }

    /// Inner NIPALS iterations used per component.
    pub fn n_iter(&self) -> &[usize] {
        &self.n_iter
    }
}

/// Leave-one-out cross-validated Q² = 1 - PRESS / SS, both summed over responses in units of
/// each response's standard deviation (so mean and sd of flow weigh the same); each left-out
/// point is predicted by a model fitted (and autoscaled) on the others.
pub fn loo_q2(
    x: &DMatrix<f64>,
    y: &DMatrix<f64>,
    n_components: usize,
    options: &PlsOptions,
) -> crate::Result<f64> {
    let n = x.nrows();
    crate::Error::check_points("leave-one-out cross-validation", 3, n)?;
    crate::Error::check_len("PLS responses (rows)", n, y.nrows())?;
    let (_, _, y_std) = autoscale(y);
    let y_mean: Vec<f64> = y.column_iter().map(|c| c.sum() / n as f64).collect();
    let (mut press, mut ss) = (0.0, 0.0);
    for i in 0..n {
        let xi = x.clone().remove_row(i);
        let yi = y.clone().remove_row(i);
        let model = Pls::fit(&xi, &yi, n_components, options)?;
        let row: Vec<f64> = x.row(i).iter().copied().collect();
        let pred = model.predict_one(&row);
        for j in 0..y.ncols() {
            press += ((y[(i, j)] - pred[j]) / y_std[j]).powi(2);
            ss += ((y[(i, j)] - y_mean[j]) / y_std[j]).powi(2);
        }
    }
    Ok(1.0 - press / ss)
}

/// Q² for 1..=`max_components` components (capped by the rank bound of the leave-one-out
/// folds) and the count with the largest Q² (the smaller count on a tie).
pub fn choose_components(
    x: &DMatrix<f64>,
    y: &DMatrix<f64>,
    max_components: usize,
    options: &PlsOptions,
) -> crate::Result<(usize, Vec<f64>)> {
    let n = x.nrows();
    let cap = max_components.min(x.ncols()).min(n.saturating_sub(1));
    if cap == 0 {
        return Err(crate::Error::TooFewPoints {
            what: "choosing PLS components",
            needed: 3,
            found: n,
        });
    }
    let mut q2 = Vec::with_capacity(cap);
    for k in 1..=cap {
        q2.push(loo_q2(x, y, k, options)?);
    }
    let mut best = 0;
    for k in 1..q2.len() {
        if q2[k] > q2[best] {
            best = k;
        }
    }
    Ok((best + 1, q2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_factor_line_is_recovered_exactly() {
        // y = 2 + 3 x exactly: one component on one factor is the least-squares line, so the
        // coefficient is 3 and the intercept 2 up to rounding (1e-12).
        let x = DMatrix::from_column_slice(5, 1, &[1.0, 2.0, 4.0, 7.0, 11.0]);
        let y = x.map(|v| 2.0 + 3.0 * v);
        let m = Pls::fit(&x, &y, 1, &PlsOptions::default()).unwrap();
        assert!((m.coefficients()[(0, 0)] - 3.0).abs() < 1e-12);
        assert!((m.intercept()[0] - 2.0).abs() < 1e-12);
        assert!((m.predict_one(&[5.0])[0] - 17.0).abs() < 1e-12);
        assert_eq!(m.n_iter(), &[1]);
    }

    #[test]
    fn component_count_is_bounded_by_rank() {
        let x = DMatrix::from_fn(4, 2, |i, j| (i * (j + 1)) as f64 + (j as f64).powi(2));
        let y = DMatrix::from_fn(4, 1, |i, _| i as f64);
        let e = Pls::fit(&x, &y, 3, &PlsOptions::default()).unwrap_err();
        assert_eq!(
            e,
            crate::Error::TooManyComponents {
                requested: 3,
                max: 2
            }
        );
        let bad = DMatrix::from_fn(4, 1, |i, _| if i == 2 { f64::NAN } else { 0.0 });
        assert!(matches!(
            Pls::fit(&x, &bad, 1, &PlsOptions::default()),
            Err(crate::Error::NonFinite { .. })
        ));
    }
}
