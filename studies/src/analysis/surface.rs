//! The seed's response surface: mean and sd of mass flow against screw speed and
//! screw:agitator ratio, by PLS on the full quadratic model in the two factors.
//!
//! Terms (in this order everywhere): `x1 = speed` (rpm), `x2 = ratio` (-), `x1·x2`, `x1²`,
//! `x2²`. With a 3x3 design the five terms have rank 5; five components reproduce ordinary
//! least squares, fewer shrink the fit towards the dominant directions.

use nalgebra::DMatrix;

use super::{Pls, PlsOptions, choose_components};

/// Names of the model terms, in the order of [`quadratic_terms`] and of the coefficients.
pub const TERM_NAMES: [&str; 5] = ["speed", "ratio", "speed*ratio", "speed^2", "ratio^2"];

/// The model terms at one operating point.
pub fn quadratic_terms(speed: f64, ratio: f64) -> [f64; 5] {
    [speed, ratio, speed * ratio, speed * speed, ratio * ratio]
}

/// How many PLS components a [`ResponseSurface`] uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Components {
    /// Exactly this many.
    Fixed(usize),
    /// The count (up to `max`) with the largest leave-one-out Q².
    LeaveOneOut {
        /// Largest count tried.
        max: usize,
    },
}

impl Default for Components {
    fn default() -> Self {
        Self::LeaveOneOut { max: 5 }
    }
}

/// A PLS response surface over (speed, ratio) for one or more responses, fitted together
/// (PLS2, as scikit-learn's `PLSRegression` does for a multi-column `Y`).
#[derive(Debug, Clone)]
pub struct ResponseSurface {
    pls: Pls,
    q2: Vec<f64>,
}

impl ResponseSurface {
    /// Fits `responses` (each a column over the design points, e.g. `[&mean, &sd]`) on the
    /// quadratic terms of `speed` and `ratio`.
    pub fn fit(
        speed: &[f64],
        ratio: &[f64],
        responses: &[&[f64]],
        components: Components,
        options: &PlsOptions,
    ) -> crate::Result<Self> {
        let n = speed.len();
        crate::Error::check_len("ratio", n, ratio.len())?;
        crate::Error::check_points("response surface (responses)", 1, responses.len())?;
        for r in responses {
            crate::Error::check_len("response", n, r.len())?;
        }
        let x = DMatrix::from_fn(n, 5, |i, j| quadratic_terms(speed[i], ratio[i])[j]);
        let y = DMatrix::from_fn(n, responses.len(), |i, j| responses[j][i]);
        let (k, q2) = match components {
            Components::Fixed(k) => (k, Vec::new()),
            Components::LeaveOneOut { max } => choose_components(&x, &y, max, options)?,
        };
        let pls = Pls::fit(&x, &y, k, options)?;
        Ok(Self { pls, q2 })
    }

    /// Predicted responses at one operating point, in the order they were fitted.
    pub fn predict(&self, speed: f64, ratio: f64) -> Vec<f64> {
        self.pls.predict_one(&quadratic_terms(speed, ratio))
    }

    /// Coefficients of response `j` in original units, in the order of [`TERM_NAMES`].
    pub fn coefficients(&self, j: usize) -> [f64; 5] {
        let c = self.pls.coefficients();
        [c[(0, j)], c[(1, j)], c[(2, j)], c[(3, j)], c[(4, j)]]
    }

    /// Intercept of response `j` in original units.
    pub fn intercept(&self, j: usize) -> f64 {
        self.pls.intercept()[j]
    }

    /// Number of responses.
    pub fn n_responses(&self) -> usize {
        self.pls.coefficients().ncols()
    }

    /// Leave-one-out Q² for 1, 2, ... components when the count was chosen by
    /// cross-validation; empty for a fixed count.
    pub fn q2(&self) -> &[f64] {
        &self.q2
    }

    /// The underlying PLS model.
    pub fn pls(&self) -> &Pls {
        &self.pls
    }
}
