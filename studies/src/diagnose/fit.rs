//! The linear attribution of a residual to candidate effects: each candidate's signature
//! (the change of the error vector per unit strength), the one-parameter weighted
//! least-squares fit along it (refined by real runs in [`super::refine`]). The fitted
//! strength's standard error carries the measurement's uncertainty and,
//! when the runs have replicates, the model's scatter of every run it rests on
//! ([`propagated_sigma`]).

use super::{EXPLAINED_MIN, MISFIT_Z2, TARGETED_CHI2};
use crate::compare::Comparison;
use crate::effects::Effect;
use serde::{Deserialize, Serialize};

/// One ranked candidate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ranked {
    /// Stable effect name.
    pub effect: String,
    /// Share of the residual χ² it explains (0-1).
    pub explained: f64,
    /// Fitted strength (absolute, in `unit`).
    pub strength: f64,
    /// Standard error of the strength.
    pub uncertainty: f64,
    /// Unit of the strength.
    pub unit: String,
    /// Strength in the baseline.
    pub baseline_strength: f64,
    /// Strength of the sensitivity run.
    pub probe_strength: f64,
    /// The fit left the probed interval (a linear extrapolation).
    pub extrapolated: bool,
    /// The overall error the linear model predicts with the fitted strength.
    pub predicted_error: f64,
    /// χ² the fit removes (χ²₀ − χ²), the likelihood-ratio statistic of this candidate.
    #[serde(default)]
    pub chi2_drop: f64,
    /// Its best refinement run on the baseline's observables, for the tie margin
    /// ([`super::verdict::margin`]); `None` before a refinement run.
    #[serde(default)]
    pub best_run: Option<BestRun>,
    /// Named as the missing effect.
    pub flagged: bool,
    /// Why it is or is not named.
    pub note: String,
    /// Refinement runs, in order: the strength a run was made at and what it gave
    /// ([`super::refine::refine`]).
    #[serde(default)]
    pub refinements: Vec<Refinement>,
    /// The first refinement run removed far less χ² than the linear fit predicted there
    /// ([`super::refine::NONLINEAR_SHARE`]).
    #[serde(default)]
    pub nonlinear: bool,
}

/// A candidate's best run, per observable of the baseline's error vector, in units of the
/// observables' uncertainties u: what the χ² of two candidates' runs, and its scatter, are made
/// of ([`super::verdict::margin`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BestRun {
    /// Its errors over u (its χ² is Σ z²).
    pub z: Vec<f64>,
    /// The share of u² that is the run's own scatter between realisations, σ² / u²
    /// ([`run_scatter`]).
    pub model_share: Vec<f64>,
    /// The share of u² that is the measured record's noise and intermittency,
    /// (u_measured² − floor²) / u².
    pub measured_share: Vec<f64>,
}

/// One refinement run of a candidate ([`super::refine::refine`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Refinement {
    /// Strength of the run.
    pub strength: f64,
    /// Its overall error against the measurement.
    pub overall_error: f64,
    /// Its rms error in units of the uncertainties.
    pub rms_z: f64,
    /// χ² it removes from the baseline's (on the baseline's observables and weights).
    pub chi2_drop: f64,
    /// The fitted strength after this run.
    pub next_strength: f64,
}

/// A comparison's errors per observable: (name, error, uncertainty).
type ErrorVector = Vec<(String, f64, f64)>;

/// A comparison's error vector, its errors and their weights 1/u².
pub(super) fn residual(cmp: &Comparison) -> (ErrorVector, Vec<f64>, Vec<f64>) {
    let v = cmp.error_vector();
    let e = v.iter().map(|x| x.1).collect();
    let w = v.iter().map(|x| 1.0 / x.2.max(1e-9).powi(2)).collect();
    (v, e, w)
}

/// The standard error of the model mean of each observable of `names` in `cmp` (relative, from
/// its replicates), in the order of `names`; `None` when any is unknown (one replicate, or an
/// observable `cmp` lacks): the replicates' scatter is then the floor's, already in the
/// uncertainties.
pub(super) fn model_ses(names: &[(String, f64, f64)], cmp: &Comparison) -> Option<Vec<f64>> {
    let have: Vec<(String, Option<f64>)> = cmp
        .conditions
        .iter()
        .flat_map(|c| {
            c.errors
                .iter()
                .map(move |e| (format!("{}/{}", c.name, e.observable), e.model_se))
        })
        .collect();
    names
        .iter()
        .map(|(n, ..)| have.iter().find(|h| &h.0 == n).and_then(|h| h.1))
        .collect()
}

/// How far one realisation of the run compared in `cmp` scatters, per observable of `names`
/// (relative, as the errors): the standard error of its replicates' mean where it has
/// replicates; for one run, the model side of the comparison's uncertainty, its own record's
/// intermittency and the floor `floor` (the uncertainty u of an error is
/// √(u_m² + u_model² + floor²) and its measured part √(u_m² + floor²), so the model's share is
/// √(u² − measured² + floor²), [`crate::compare::errors`]). An observable the run lacks gets
/// the floor.
pub(super) fn run_scatter(names: &[(String, f64, f64)], cmp: &Comparison, floor: f64) -> Vec<f64> {
    names
        .iter()
        .map(|(n, ..)| {
            cmp.conditions
                .iter()
                .flat_map(|c| c.errors.iter().map(move |e| (c, e)))
                .find(|(c, e)| format!("{}/{}", c.name, e.observable) == *n)
                .map_or(floor, |(_, e)| {
                    e.model_se.unwrap_or_else(|| {
                        (e.uncertainty.powi(2) - e.measured_uncertainty.powi(2) + floor * floor)
                            .max(0.0)
                            .sqrt()
                    })
                })
        })
        .collect()
}

/// The model's standard errors of the runs a fitted strength rests on (relative, per
/// observable of the baseline's error vector): the run whose residual is fitted, the baseline
/// and the probe the signature is the chord of. In [`attribute`] the fitted run is the
/// baseline (`run: None`).
pub struct RunErrors<'a> {
    /// The fitted run's, when it is not the baseline.
    pub run: Option<&'a [f64]>,
    /// The baseline's.
    pub base: &'a [f64],
    /// The probe's.
    pub probe: &'a [f64],
}

/// The standard error of a strength θ + Δ fitted along the chord signature
/// `s = (x_p − x_0) / dt` to the residual `e = x_r − x_m` with weights `w`, Δ = −Σ w s e / Σ w s²
/// (first-order propagation, Bevington and Robinson 2003, *Data Reduction and Error Analysis*,
/// §3.2): with S = Σ w s², ∂Δ/∂e_k = −a_k and ∂Δ/∂s_k = −b_k dt, where a_k = w_k s_k / S and
/// b_k = w_k (e_k + 2 s_k Δ) / (S dt). The measured value x_m enters e only (it cancels in
/// the signature): a_k; the fitted run x_r: −a_k; the baseline x_0: b_k; the probe x_p: −b_k,
/// and when the fitted run is the baseline, b_k − a_k. `um2` is the variance of each error
/// that is not the fitted run's model mean (its measured side). For one observable this is
/// the variance of a linear interpolation, (u_m² + σ_0² (1 − Δ/dt)² + σ_p² (Δ/dt)²) / s².
pub fn propagated_sigma(
    w: &[f64],
    s: &[f64],
    e: &[f64],
    um2: &[f64],
    dt: f64,
    se: &RunErrors,
) -> f64 {
    let big_s: f64 = s.iter().zip(w).map(|(s, w)| w * s * s).sum();
    let d = -s
        .iter()
        .zip(w)
        .zip(e)
        .map(|((s, w), e)| w * s * e)
        .sum::<f64>()
        / big_s;
    let mut var = 0.0;
    for k in 0..e.len() {
        let a = w[k] * s[k] / big_s;
        let b = w[k] * (e[k] + 2.0 * s[k] * d) / (big_s * dt);
        var += a * a * um2[k];
        var += match se.run {
            None => (b - a).powi(2) * se.base[k].powi(2),
            Some(r) => a * a * r[k].powi(2) + b * b * se.base[k].powi(2),
        };
        var += b * b * se.probe[k].powi(2);
    }
    var.sqrt()
}

/// The variance of each error of `v` that is not its run's model mean: u² − σ_model².
fn measured_var(v: &[(String, f64, f64)], model_se: &[f64]) -> Vec<f64> {
    v.iter()
        .zip(model_se)
        .map(|(x, m)| (x.2 * x.2 - m * m).max(0.0))
        .collect()
}

/// d(error)/d(strength) per observable of `base` from a run `dt` away with errors `other`;
/// observables missing in either run get 0, so they are left out of the fit.
pub(super) fn signature(
    base: &[(String, f64, f64)],
    other: &[(String, f64, f64)],
    dt: f64,
) -> Vec<f64> {
    base.iter()
        .map(|(name, e, _)| {
            other
                .iter()
                .find(|x| &x.0 == name)
                .map_or(0.0, |p| (p.1 - e) / dt)
        })
        .collect()
}

/// Fits one signature to the residual: (Δθ unclamped, χ² for a given Δθ closure inputs).
fn fit(e0: &[f64], w: &[f64], s: &[f64]) -> (f64, f64) {
    let sws: f64 = s.iter().zip(w).map(|(s, w)| w * s * s).sum();
    let swe: f64 = s.iter().zip(w).zip(e0).map(|((s, w), e)| w * s * e).sum();
    if sws <= 0.0 {
        return (0.0, f64::INFINITY);
    }
    (-swe / sws, sws)
}

/// χ² of the errors `e0` moved by `d` along `s`.
pub(super) fn chi2(e0: &[f64], w: &[f64], s: &[f64], d: f64) -> f64 {
    e0.iter()
        .zip(w)
        .zip(s)
        .map(|((e, w), s)| w * (e + s * d).powi(2))
        .sum()
}

/// Attributes the residual of `base` to candidates with sensitivity comparisons `probes`
/// ((effect, θ₀, θₚ, comparison)); pure, so it is unit-tested on made-up vectors.
pub fn attribute(
    base: &Comparison,
    probes: &[(Effect, f64, f64, Comparison)],
) -> (Vec<Ranked>, bool, f64) {
    let (v0, e0, w) = residual(base);
    let n = e0.len().max(1);
    let chi0 = chi2(&e0, &w, &vec![0.0; e0.len()], 0.0);
    // The omnibus test; the targeted one is added once the candidates are fitted.
    let misfit = chi0 / n as f64 > MISFIT_Z2;
    let se0 = model_ses(&v0, base);
    let mut out = Vec::new();
    for (effect, t0, tp, cmp) in probes {
        let s = signature(&v0, &cmp.error_vector(), tp - t0);
        let (d, sws) = fit(&e0, &w, &s);
        let (lo, hi) = effect.range();
        let strength = (t0 + d).clamp(lo, hi);
        let d = strength - t0;
        let c = chi2(&e0, &w, &s, d);
        let explained = if chi0 > 0.0 {
            (1.0 - c / chi0).max(0.0)
        } else {
            0.0
        };
        let birge = (c / (n.saturating_sub(1).max(1)) as f64).sqrt().max(1.0);
        // With replicates in both runs the model's scatter is known: the baseline's and the
        // probe's standard errors are propagated through the fit with the measurement's;
        // with one replicate the floor in the weights stands for it.
        let replicated = match (&se0, model_ses(&v0, cmp)) {
            (Some(b), Some(p)) => Some(propagated_sigma(
                &w,
                &s,
                &e0,
                &measured_var(&v0, b),
                tp - t0,
                &RunErrors {
                    run: None,
                    base: b,
                    probe: &p,
                },
            )),
            _ => None,
        };
        let sigma = replicated.map_or(birge / sws.sqrt(), |p| birge * p);
        let pred: Vec<f64> = e0.iter().zip(&s).map(|(e, s)| e + s * d).collect();
        let predicted_error = (pred.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
        let lo_p = t0.min(*tp);
        let hi_p = t0.max(*tp);
        out.push(Ranked {
            effect: effect.name(),
            explained,
            strength,
            uncertainty: sigma,
            unit: effect.unit(),
            baseline_strength: *t0,
            probe_strength: *tp,
            extrapolated: strength < lo_p - 1e-12 || strength > hi_p + 1e-12,
            predicted_error,
            chi2_drop: chi0 - c,
            best_run: None,
            flagged: false,
            note: String::new(),
            refinements: Vec::new(),
            nonlinear: false,
        });
    }
    out.sort_by(|a, b| b.explained.total_cmp(&a.explained));
    let targeted = out
        .first()
        .is_some_and(|b| b.chi2_drop >= TARGETED_CHI2 && b.explained >= EXPLAINED_MIN);
    (out, misfit || targeted, chi0 / n as f64)
}
