//! Response-surface analysis of a study: PLS regression of the flow responses on the operating
//! conditions, factor p-values, contour grids, the favourable operating window, and the small
//! signal statistics (mean, sd, dominant frequency, slope) the runner reports per scenario.
//!
//! The chain follows the seed's scenario analysis and case study: 9 DEM scenarios per material
//! (screw speed x screw:agitator ratio, 3x3) -> [`ResponseSurface`] (NIPALS PLS on
//! `speed, ratio, speed*ratio, speed², ratio²`, autoscaled) -> [`predict_grids`] over the
//! operating ranges -> [`favourable_window`] for the flow requirements; [`factor_p_values`]
//! gives each factor's significance by ordinary least squares on the same terms. With
//! replicates, [`MeanInterval`] gives each design point's mean and confidence interval,
//! [`quadratic_lack_of_fit`] the pure error and lack of fit of the model, and
//! [`Requirements::judge`] whether a point is in the window, out of it or uncertain.

mod grid;
mod interval;
mod lack_of_fit;
mod pls;
mod significance;
mod spectrum;
mod stats;
mod surface;
mod window;

pub use grid::{Grid, linspace, predict_grids};
pub use interval::{CONFIDENCE, MeanInterval, t_quantile};
pub use lack_of_fit::{LackOfFit, NoTest, lack_of_fit, quadratic_lack_of_fit};
pub use pls::{Pls, PlsOptions, choose_components, loo_q2};
pub use significance::{FactorEffects, OlsFit, factor_p_values, ols};
pub use spectrum::{Peak, dominant_frequency};
pub use stats::{mean, sd, slope};
pub use surface::{Components, ResponseSurface, TERM_NAMES, quadratic_terms};
pub use window::{OperatingWindow, Requirements, Verdict, WindowPoint, favourable_window};
