//! The surrogate of one observable over the normalised parameter box: Gaussian-process
//! regression (kriging) with a constant mean, a squared-exponential kernel with one length
//! scale per parameter and a noise variance (Rasmussen & Williams 2006, *Gaussian Processes
//! for Machine Learning*, MIT Press, Eqs. 2.25–2.26 and 5.8), the hyperparameters by maximum
//! marginal likelihood.
//!
//! Why a Gaussian process rather than a quadratic response surface: the bulk responses of a
//! cohesive powder bend (an angle rises with √γ, saturates with μr), which a quadratic cannot
//! follow across a wide box, and the process gives a predictive variance, which the χ² uses
//! so that a best set in a sparsely sampled corner is not trusted beyond its data. The noise
//! variance it learns is the run-to-run scatter of a DEM measurement at one seed.
//!
//! The leave-one-out predictions (Rasmussen & Williams 2006, Eq. 5.12) come from one
//! inversion and check the surrogate against each design point it did not see.

use super::optimize::nelder_mead;
use nalgebra::{DMatrix, DVector};

/// A fitted Gaussian process.
#[derive(Debug, Clone)]
pub struct Gp {
    x: Vec<Vec<f64>>,
    y: DVector<f64>,
    mean: f64,
    scale: f64,
    /// Length scales per parameter (normalised units).
    pub length: Vec<f64>,
    /// Signal variance (of the normalised observable).
    pub signal_var: f64,
    /// Noise variance (of the normalised observable).
    pub noise_var: f64,
    alpha: DVector<f64>,
    chol: nalgebra::Cholesky<f64, nalgebra::Dyn>,
}

fn kernel(a: &[f64], b: &[f64], length: &[f64], sf2: f64) -> f64 {
    let r2: f64 = a
        .iter()
        .zip(b)
        .zip(length)
        .map(|((x, y), l)| ((x - y) / l).powi(2))
        .sum();
    sf2 * (-0.5 * r2).exp()
}

/// Length scales, signal and noise variance from log-hyperparameters, kept in bounds.
fn unpack(theta: &[f64], p: usize) -> (Vec<f64>, f64, f64) {
    let length = theta[..p]
        .iter()
        .map(|t| t.clamp(0.02f64.ln(), 20f64.ln()).exp())
        .collect();
    let sf2 = theta[p].clamp(1e-3f64.ln(), 1e3f64.ln()).exp();
    let sn2 = theta[p + 1].clamp(1e-10f64.ln(), 1.0f64.ln()).exp();
    (length, sf2, sn2)
}

type Factor = (nalgebra::Cholesky<f64, nalgebra::Dyn>, DVector<f64>);

fn factor(x: &[Vec<f64>], y: &DVector<f64>, length: &[f64], sf2: f64, sn2: f64) -> Option<Factor> {
    let n = x.len();
    let k = DMatrix::from_fn(n, n, |i, j| {
        kernel(&x[i], &x[j], length, sf2) + if i == j { sn2 + 1e-10 } else { 0.0 }
    });
    let chol = k.cholesky()?;
    let alpha = chol.solve(y);
    Some((chol, alpha))
}

/// Negative log marginal likelihood (Rasmussen & Williams 2006, Eq. 5.8).
fn nlml(x: &[Vec<f64>], y: &DVector<f64>, theta: &[f64]) -> f64 {
    let p = x[0].len();
    let (length, sf2, sn2) = unpack(theta, p);
    let Some((chol, alpha)) = factor(x, y, &length, sf2, sn2) else {
        return f64::INFINITY;
    };
    let logdet: f64 = chol.l_dirty().diagonal().iter().map(|d| d.ln()).sum();
    // The clamp in `unpack` makes the likelihood flat outside the bounds; a small penalty
    // keeps the simplex from wandering there.
    let outside: f64 = theta
        .iter()
        .zip(theta_bounds(p))
        .map(|(t, (lo, hi))| (lo - t).max(0.0) + (t - hi).max(0.0))
        .sum();
    0.5 * y.dot(&alpha)
        + logdet
        + 0.5 * y.len() as f64 * (2.0 * std::f64::consts::PI).ln()
        + outside
}

fn theta_bounds(p: usize) -> Vec<(f64, f64)> {
    let mut b = vec![(0.02f64.ln(), 20f64.ln()); p];
    b.push((1e-3f64.ln(), 1e3f64.ln()));
    b.push((1e-10f64.ln(), 0.0));
    b
}

impl Gp {
    /// Fits the process to observations `y` at points `x` (normalised, all of one dimension);
    /// `None` when there are fewer than two points or no finite value.
    pub fn fit(x: &[Vec<f64>], y: &[f64]) -> Option<Self> {
        if x.len() < 2 || x.len() != y.len() || y.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let p = x[0].len();
        let n = y.len() as f64;
        let mean = y.iter().sum::<f64>() / n;
        let var = y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
        let scale = if var > 0.0 { var.sqrt() } else { 1.0 };
        let yn = DVector::from_iterator(y.len(), y.iter().map(|v| (v - mean) / scale));
        // Multi-start: short and long length scales, quiet and noisy data; the best optimum
        // of the likelihood wins (its surface has several local optima).
        let mut best: Option<(Vec<f64>, f64)> = None;
        for l0 in [0.25f64, 0.7, 2.0] {
            for n0 in [1e-6f64, 1e-2, 0.2] {
                let mut theta0 = vec![l0.ln(); p];
                theta0.push(0.0);
                theta0.push(n0.ln());
                let step = vec![0.7; p + 2];
                let (t, v) = nelder_mead(&mut |t| nlml(x, &yn, t), &theta0, &step, 600, 1e-9);
                if best.as_ref().is_none_or(|b| v < b.1) {
                    best = Some((t, v));
                }
            }
        }
        let (theta, _) = best?;
        let (length, signal_var, noise_var) = unpack(&theta, p);
        let (chol, alpha) = factor(x, &yn, &length, signal_var, noise_var)?;
        Some(Self {
            x: x.to_vec(),
            y: yn,
            mean,
            scale,
            length,
            signal_var,
            noise_var,
            alpha,
            chol,
        })
    }

    /// The predicted mean and variance of the observable's noise-free value at `u`
    /// (Rasmussen & Williams 2006, Eqs. 2.25–2.26), in the observable's units.
    pub fn predict(&self, u: &[f64]) -> (f64, f64) {
        let ks = DVector::from_iterator(
            self.x.len(),
            self.x
                .iter()
                .map(|xi| kernel(xi, u, &self.length, self.signal_var)),
        );
        let m = ks.dot(&self.alpha);
        let v = self
            .chol
            .l_dirty()
            .solve_lower_triangular(&ks)
            .map_or(0.0, |w| w.norm_squared());
        let var = (self.signal_var - v).max(0.0);
        (self.mean + self.scale * m, self.scale * self.scale * var)
    }

    /// The noise variance in the observable's units: the scatter of one run about the mean.
    pub fn noise_variance(&self) -> f64 {
        self.noise_var * self.scale * self.scale
    }

    /// The surrogate's error beyond what it predicts (variance, in the observable's units):
    /// the e² ≥ 0 that gives the standardised leave-one-out errors r_i / √(v_i + e²) unit
    /// mean square, zero when they have it already. The standardised leave-one-out errors of
    /// a valid emulator have unit variance (Bastos & O'Hagan 2009, Technometrics 51, 425–438),
    /// so this is about zero for one; a surrogate that took the runs' scatter for signal (a
    /// small learned noise, wiggles through the points) has about that scatter's variance.
    /// Standardising each error by its own predicted variance keeps the points whose
    /// variance is large (the design's corners, extrapolated) from hiding the errors of those
    /// whose variance is small.
    pub fn unexplained_variance(&self) -> f64 {
        let loo = self.leave_one_out();
        let terms: Vec<(f64, f64)> = loo
            .iter()
            .zip(self.y.iter())
            .map(|(&(mu, var), &yn)| ((self.mean + self.scale * yn - mu).powi(2), var.max(0.0)))
            .collect();
        if terms.is_empty() {
            return 0.0;
        }
        let n = terms.len() as f64;
        let msz = |e2: f64| {
            terms
                .iter()
                .map(|&(r2, v)| {
                    if v + e2 > 0.0 {
                        r2 / (v + e2)
                    } else if r2 > 0.0 {
                        f64::INFINITY
                    } else {
                        0.0
                    }
                })
                .sum::<f64>()
                / n
        };
        if msz(0.0) <= 1.0 {
            return 0.0;
        }
        // The mean square falls as e² grows, and at e² = mean r² it is at most 1.
        let (mut lo, mut hi) = (0.0, terms.iter().map(|t| t.0).sum::<f64>() / n);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if msz(mid) > 1.0 { lo = mid } else { hi = mid }
        }
        hi
    }

    /// Leave-one-out predicted mean and variance at every design point (Rasmussen & Williams
    /// 2006, Eq. 5.12; the variance includes the noise).
    pub fn leave_one_out(&self) -> Vec<(f64, f64)> {
        let n = self.x.len();
        let kinv = self.chol.solve(&DMatrix::identity(n, n));
        (0..n)
            .map(|i| {
                let kii = kinv[(i, i)];
                let mu = self.y[i] - self.alpha[i] / kii;
                (self.mean + self.scale * mu, self.scale * self.scale / kii)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::design::maximin_lhs;

    /// f(u, v) = 30 + 12 u + 8 sin(3 v) + 5 u v over [0, 1]², smooth and bent; from a
    /// 25-point maximin design, noise-free. At 200 held-out points of another design the
    /// prediction error stays within 1 % of 25 (the function spans about 23 over the box), and
    /// the leave-one-out errors at the design points within 3 %.
    #[test]
    fn the_surrogate_reproduces_a_known_function_at_held_out_points() {
        let f = |u: &[f64]| 30.0 + 12.0 * u[0] + 8.0 * (3.0 * u[1]).sin() + 5.0 * u[0] * u[1];
        let x = maximin_lhs(25, 2, 1);
        let y: Vec<f64> = x.iter().map(|u| f(u)).collect();
        let gp = Gp::fit(&x, &y).unwrap();
        let test = maximin_lhs(200, 2, 99);
        let range = 25.0;
        let worst = test
            .iter()
            .map(|u| (gp.predict(u).0 - f(u)).abs())
            .fold(0.0, f64::max);
        assert!(worst < 0.01 * range, "worst held-out error {worst}");
        let loo = gp.leave_one_out();
        let worst_loo = loo
            .iter()
            .zip(&y)
            .map(|(p, y)| (p.0 - y).abs())
            .fold(0.0, f64::max);
        assert!(
            worst_loo < 0.03 * range,
            "worst leave-one-out error {worst_loo}"
        );
        // At a design point the noise-free variance is near zero; far from them it grows.
        let (_, v_at) = gp.predict(&x[0]);
        assert!(v_at < 1e-3, "{v_at}");
    }

    /// With noise of sd 0.5 added to a linear function, the learned noise variance is the
    /// noise's (0.25) within a factor of two over 40 points (its sampling spread is about
    /// ±25 %).
    #[test]
    fn the_noise_variance_is_learned() {
        let mut rng = feedtwin_core::rng::SplitMix64::new(5);
        let x = maximin_lhs(40, 2, 2);
        let y: Vec<f64> = x
            .iter()
            .map(|u| {
                // Box–Muller normal deviate.
                let (a, b) = (rng.uniform().max(1e-300), rng.uniform());
                let z = (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos();
                10.0 + 5.0 * u[0] - 3.0 * u[1] + 0.5 * z
            })
            .collect();
        let gp = Gp::fit(&x, &y).unwrap();
        let nv = gp.noise_variance();
        assert!(nv > 0.125 && nv < 0.5, "noise variance {nv}");
        // Its leave-one-out errors are what it predicts: little unexplained variance left
        // (under a fifth of the noise's; the estimate's own sampling spread over 40 points
        // is about a quarter of it).
        let ev = gp.unexplained_variance();
        assert!(ev < 0.05, "unexplained variance {ev}");
    }
}
