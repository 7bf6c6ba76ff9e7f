//! Observables against observables: the misfit of each (its signed relative error with its
//! uncertainty) and the records of a comparison and of one condition.

use super::Observables;
use crate::measurements::Conditions;
use serde::{Deserialize, Serialize};

/// One compared observable.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObservableMisfit {
    /// Observable name (`mean_flow`, `sd_flow`, `feed_factor@fill`, `blade_amplitude`,
    /// `tracer_mean`).
    pub observable: String,
    /// Measured value (in `unit`).
    pub measured: f64,
    /// Model value.
    pub model: f64,
    /// Unit of both values.
    pub unit: String,
    /// Signed relative error (model − measured) / reference.
    pub error: f64,
    /// Uncertainty of that error (same scale): measurement, model and floor together.
    pub uncertainty: f64,
    /// The part of `uncertainty` that comes from the measured record and the model-scatter
    /// floor alone; `overall_error` weighs this observable by its inverse square, so the
    /// weights are fixed by the measured data and stay the same from one iteration to the next.
    #[serde(default)]
    pub measured_uncertainty: f64,
    /// |error| > `threshold` × uncertainty.
    pub significant: bool,
    /// Standard error of the model mean (relative, as `error`), from the replicates of the
    /// matched design point; `None` with one replicate, whose scatter is the floor's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_se: Option<f64>,
    /// Sample sd of the replicates' errors (the model's run-to-run scatter); `None` with one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_sd: Option<f64>,
    /// The |z| beyond which this misfit is significant: 2, or with replicates Student's t at
    /// the same level for the uncertainty's degrees of freedom ([`super::replicates`]).
    #[serde(default = "two")]
    pub threshold: f64,
}

fn two() -> f64 {
    2.0
}

/// The comparison of one condition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConditionComparison {
    /// Measured record name.
    pub name: String,
    /// Matched scenario directory name.
    pub scenario: String,
    /// The replicates of its design point the model values are the mean of (directory
    /// names; the matched one among them).
    #[serde(default)]
    pub replicates: Vec<String>,
    /// Their seeds, in the same order: which realisations of the chaotic flow were compared.
    #[serde(default)]
    pub seeds: Vec<u64>,
    /// Conditions.
    pub conditions: Conditions,
    /// Measured observables.
    pub measured: Observables,
    /// Model observables.
    pub model: Observables,
    /// Errors per observable.
    pub errors: Vec<ObservableMisfit>,
    /// Where the model fails here, in words.
    pub where_it_fails: Vec<String>,
    /// This condition's errors combined as `overall_error` combines all ([`weighted_rms`]).
    pub error: f64,
}

/// The whole comparison (`comparison.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Root mean square of every relative error, weighted by the inverse square of its
    /// measured uncertainty ([`weighted_rms`]; dimensionless).
    pub overall_error: f64,
    /// Root mean square of every relative error, unweighted (dimensionless).
    #[serde(default)]
    pub rms_error: f64,
    /// Root mean square of the errors in units of their uncertainties.
    pub rms_z: f64,
    /// Per condition.
    pub conditions: Vec<ConditionComparison>,
    /// Where the model fails, over all conditions, most important first.
    pub where_it_fails: Vec<String>,
    /// Measured-data directory.
    pub measured_dir: String,
    /// Results directory.
    pub results_dir: String,
}

impl Comparison {
    /// Every error in a fixed order (conditions, then observables), for the diagnosis.
    pub fn error_vector(&self) -> Vec<(String, f64, f64)> {
        self.conditions
            .iter()
            .flat_map(|c| {
                c.errors.iter().map(move |e| {
                    (
                        format!("{}/{}", c.name, e.observable),
                        e.error,
                        e.uncertainty,
                    )
                })
            })
            .collect()
    }
}

fn obs_err(
    observable: String,
    measured: f64,
    model: f64,
    unit: &str,
    reference: f64,
    (u_meas, u_model): (f64, f64),
    floor: f64,
) -> Option<ObservableMisfit> {
    if !(measured.is_finite() && model.is_finite() && reference.abs() > 0.0) {
        return None;
    }
    let error = (model - measured) / reference.abs();
    let rel = |u: f64| u / reference.abs();
    // NOTE: combined in this order so the uncertainty keeps its bits: the diagnosis fits on
    // it, and a fitted strength one ulp off names a new run, which a chaotic bed makes differ.
    let u_abs = (u_meas * u_meas + u_model * u_model).sqrt();
    let uncertainty = (rel(u_abs).powi(2) + floor * floor).sqrt();
    Some(ObservableMisfit {
        observable,
        measured,
        model,
        unit: unit.into(),
        error,
        uncertainty,
        measured_uncertainty: rel(u_meas).hypot(floor),
        significant: error.abs() > 2.0 * uncertainty,
        model_se: None,
        model_sd: None,
        threshold: 2.0,
    })
}

/// Compares observables; `floor` is the model-scatter floor.
pub fn errors(meas: &Observables, model: &Observables, floor: f64) -> Vec<ObservableMisfit> {
    let q = meas.mean_flow_kg_h;
    let mut out = Vec::new();
    out.extend(obs_err(
        "mean_flow".into(),
        q,
        model.mean_flow_kg_h,
        "kg/h",
        q,
        (meas.mean_flow_se_kg_h, model.mean_flow_se_kg_h),
        floor,
    ));
    out.extend(obs_err(
        "sd_flow".into(),
        meas.sd_flow_kg_h,
        model.sd_flow_kg_h,
        "kg/h",
        q,
        (meas.sd_flow_se_kg_h, model.sd_flow_se_kg_h),
        floor,
    ));
    let ff_ref =
        meas.feed_factor.iter().map(|f| f.1).sum::<f64>() / meas.feed_factor.len().max(1) as f64;
    for (a, b) in meas.feed_factor.iter().zip(&model.feed_factor) {
        out.extend(obs_err(
            format!("feed_factor@{:.3}%", a.0),
            a.1,
            b.1,
            "g/rev",
            ff_ref,
            (a.2, b.2),
            floor,
        ));
    }
    out.extend(obs_err(
        "blade_amplitude".into(),
        meas.blade_amplitude_kg_h,
        model.blade_amplitude_kg_h,
        "kg/h",
        q,
        (meas.blade_amplitude_se_kg_h, model.blade_amplitude_se_kg_h),
        floor,
    ));
    if let (Some(a), Some(b)) = (meas.tracer_mean, model.tracer_mean) {
        out.extend(obs_err(
            "tracer_mean".into(),
            a,
            b,
            "-",
            1.0,
            (0.0, 0.0),
            floor,
        ));
    }
    out
}

/// Root mean square of the errors, each weighted by 1/u² of its measured uncertainty
/// ([`ObservableMisfit::measured_uncertainty`]): sqrt(Σ wᵢeᵢ² / Σ wᵢ). An observable the
/// measurement pins down counts more than one its noise leaves loose, as in the χ² the diagnosis
/// fits; the weights come from the measured data alone, so a model cannot lower its error by
/// being noisier, and the errors of successive iterations against one measured set compare.
pub fn weighted_rms<'a>(errs: impl Iterator<Item = &'a ObservableMisfit>) -> f64 {
    let (mut s, mut w) = (0.0, 0.0);
    for e in errs {
        let wi = 1.0 / e.measured_uncertainty.max(1e-9).powi(2);
        s += wi * e.error * e.error;
        w += wi;
    }
    if w > 0.0 { (s / w).sqrt() } else { f64::NAN }
}

/// Root mean square, unweighted; NaN without values.
pub(super) fn rms(x: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for v in x {
        s += v * v;
        n += 1;
    }
    if n == 0 {
        f64::NAN
    } else {
        (s / n as f64).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compare::tests_support::{cond, record};
    use crate::compare::{CompareOptions, observables};

    #[test]
    fn the_overall_error_weighs_by_the_measured_uncertainty_alone() {
        let opts = CompareOptions::default();
        let meas = observables(&record(36.0, 6.0), &cond(), 0.0, &opts);
        let model = observables(&record(45.0, 0.0), &cond(), 0.0, &opts);
        let e = errors(&meas, &model, 0.03);
        // By hand: sqrt(Σ e²/u² / Σ 1/u²) over the measured uncertainties.
        let (num, den) = e.iter().fold((0.0, 0.0), |(n, d), x| {
            let w = x.measured_uncertainty.powi(-2);
            (n + w * x.error * x.error, d + w)
        });
        assert!((weighted_rms(e.iter()) - (num / den).sqrt()).abs() < 1e-12);
        // Two errors 0.1 ± 0.01 and 0.5 ± 0.1: sqrt((100 + 25) / 10100) = 0.11125.
        let two: Vec<ObservableMisfit> = [(0.1, 0.01), (0.5, 0.1)]
            .iter()
            .map(|&(error, u)| ObservableMisfit {
                observable: "o".into(),
                measured: 1.0,
                model: 1.0 + error,
                unit: "-".into(),
                error,
                uncertainty: u,
                measured_uncertainty: u,
                significant: true,
                model_se: None,
                model_sd: None,
                threshold: 2.0,
            })
            .collect();
        assert!((weighted_rms(two.iter()) - 0.111_249).abs() < 1e-5);
        // A noisier model widens the uncertainties but not the weights.
        let mut noisy = model.clone();
        noisy.mean_flow_se_kg_h += 5.0;
        noisy.sd_flow_se_kg_h += 5.0;
        let en = errors(&meas, &noisy, 0.03);
        assert!(en[0].uncertainty > e[0].uncertainty);
        assert_eq!(weighted_rms(en.iter()), weighted_rms(e.iter()));
        // The floor keeps a noise-free measurement from taking all the weight.
        assert!(e.iter().all(|x| x.measured_uncertainty >= 0.03));
    }
}
