//! Model against measurement: each measured condition is matched to the study scenario of the
//! same screw speed, ratio and material, both are reduced by the same functions to the
//! observables (mean and sd of the mass flow, feed factor against fill level, the cyclic part
//! at the agitator blade-passing frequency, tracer response), and the differences become a
//! signed error vector, an overall error, a "where it fails" summary in words,
//! `comparison.json` and overlay plots.
//!
//! Errors are relative: level observables (mean flow, feed factor) to their measured value,
//! variability and cyclic amplitude to the measured mean flow (so a few kg/h of pulsation on a
//! large flow counts little), tracer in fraction units. Each error carries an uncertainty: the
//! load-cell noise propagated through the same reduction, the flow's own intermittency (two
//! realisations of the same powder never discharge identically over a short span), and a
//! model-scatter floor, so a difference is called significant only beyond twice its
//! uncertainty. `overall_error` is the root mean square of all errors weighted by the inverse
//! variance of their measured side ([`weighted_rms`]); `rms_error` is the unweighted one.

use crate::measurements::{Conditions, MassSeries, Measurement};
pub use crate::results::read_model_series;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Relative run-to-run scatter assumed for a coarse DEM run (NOTE: a stated assumption, not
/// measured per study: replicates with other seeds would measure it; 3 % of the level is the
/// scatter of mean flows we see between quick-preset replicates).
pub const MODEL_SCATTER: f64 = 0.03;
/// Segments of the record in which the feed factor is evaluated against fill level.
pub const FILL_SEGMENTS: usize = 3;

/// How records are reduced.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CompareOptions {
    /// Start-up excluded from every observable (s from the first sample), for records whose
    /// conditions do not give their own `startup_s`.
    pub startup_s: f64,
    /// Shortest window of the mass-flow difference (s); at least two sample steps are used.
    pub flow_window_s: f64,
    /// Model scatter floor (relative).
    pub model_scatter: f64,
}

impl Default for CompareOptions {
    fn default() -> Self {
        Self {
            startup_s: 0.1,
            flow_window_s: 0.1,
            model_scatter: MODEL_SCATTER,
        }
    }
}

/// The observables of one record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Observables {
    /// Mean mass flow after start-up (kg/h): least-squares slope of the delivered mass.
    pub mean_flow_kg_h: f64,
    /// Standard error of that mean from the load-cell noise and the flow's own intermittency
    /// (kg/h).
    pub mean_flow_se_kg_h: f64,
    /// Standard deviation of the windowed mass flow, load-cell noise removed (kg/h).
    pub sd_flow_kg_h: f64,
    /// Standard error of that sd (kg/h).
    pub sd_flow_se_kg_h: f64,
    /// Feed factor against fill level: (mean fill %, feed factor g/rev, its se) per segment.
    pub feed_factor: Vec<(f64, f64, f64)>,
    /// Slope of the feed factor against fill level (g/rev per % fill); NaN with < 2 segments.
    pub feed_factor_trend: f64,
    /// Dominant frequency of the mass flow (Hz) and its amplitude (kg/h).
    pub dominant: Option<(f64, f64)>,
    /// Agitator blade-passing frequency, 6 × agitator rev/s (Hz).
    pub blade_freq_hz: f64,
    /// Amplitude of the mass flow near the blade-passing frequency (kg/h); NaN above Nyquist.
    pub blade_amplitude_kg_h: f64,
    /// Noise level of that amplitude (kg/h).
    pub blade_amplitude_se_kg_h: f64,
    /// Mean tracer fraction after start-up, if recorded.
    pub tracer_mean: Option<f64>,
    /// Flow window used (s).
    pub flow_window_s: f64,
    /// The record's span (first sample, first sample kept after start-up) in s; the
    /// observables use the record from the second on.
    #[serde(default)]
    pub startup_span_s: (f64, f64),
}

/// Windowed mass flow of an evenly sampled record: (times, kg/h), seed Eq. 1.
pub fn windowed_flow(time: &[f64], mass: &[f64], lag: usize) -> (Vec<f64>, Vec<f64>) {
    let mut t = Vec::new();
    let mut q = Vec::new();
    for k in lag..time.len() {
        let dt = time[k] - time[k - lag];
        if dt > 0.0 {
            t.push(time[k]);
            q.push((mass[k] - mass[k - lag]) / dt * 3600.0);
        }
    }
    (t, q)
}

/// Least-squares slope of y on x and its standard error for white noise of sd `sigma` on y.
fn slope_se(x: &[f64], y: &[f64], sigma: f64) -> (f64, f64) {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    if sxx <= 0.0 {
        return (f64::NAN, f64::NAN);
    }
    (sxy / sxx, sigma / sxx.sqrt())
}

/// Reduces a record (delivered mass, noise sd in kg) under `cond` to its observables.
pub fn observables(
    s: &MassSeries,
    cond: &Conditions,
    noise_sd_kg: f64,
    opts: &CompareOptions,
) -> Observables {
    let t0 = s.time_s.first().copied().unwrap_or(0.0);
    let keep: Vec<usize> = (0..s.time_s.len())
        .filter(|&k| s.time_s[k] - t0 >= cond.startup_s.unwrap_or(opts.startup_s) - TIME_SLACK_S)
        .collect();
    let time: Vec<f64> = keep.iter().map(|&k| s.time_s[k]).collect();
    let mass: Vec<f64> = keep.iter().map(|&k| s.delivered_kg[k]).collect();
    let n = time.len();
    let step = if n > 1 {
        (time[n - 1] - time[0]) / (n - 1) as f64
    } else {
        f64::NAN
    };
    let (slope, se) = slope_se(&time, &mass, noise_sd_kg);
    let lag = ((opts.flow_window_s / step).round() as usize).max(2);
    let window = lag as f64 * step;
    let (tf, flow) = windowed_flow(&time, &mass, lag);
    let (fm, fsd) = crate::feeder::observe::mean_sd(&flow);
    // The difference of two noisy readings adds 2σ² / W² to the flow variance.
    let noise_var = 2.0 * (noise_sd_kg * 3600.0 / window).powi(2);
    let sd = (fsd * fsd - noise_var).max(0.0).sqrt();
    // Granular discharge is intermittent: the windowed flow scatters about its trend even
    // without load-cell noise, and a mean over a span T averages about T / W independent
    // windows, so it carries a standard error of sd_trend · √(W / T) from the flow itself.
    // Two realisations with the same physics (a measurement and a run) differ by that much.
    let process_sd = {
        let (b, _) = slope_se(&tf, &flow, 0.0);
        let mt = tf.iter().sum::<f64>() / tf.len().max(1) as f64;
        let r: Vec<f64> = tf
            .iter()
            .zip(&flow)
            .map(|(t, q)| q - fm - if b.is_finite() { b * (t - mt) } else { 0.0 })
            .collect();
        let v = r.iter().map(|x| x * x).sum::<f64>() / (r.len().max(3) - 2) as f64;
        (v - noise_var).max(0.0).sqrt()
    };
    let process_se = |span: f64| {
        if span > 0.0 {
            process_sd * (window / span).min(1.0).sqrt()
        } else {
            f64::NAN
        }
    };
    let record_span = time.last().zip(time.first()).map_or(0.0, |(b, a)| b - a);
    let n_eff = (record_span / window).max(2.0);
    let sd_se = (fsd / (2.0 * (n_eff - 1.0)).sqrt()).max(noise_var.sqrt() / n_eff.sqrt());
    let mut feed_factor = Vec::new();
    let seg = n / FILL_SEGMENTS;
    if seg >= 3 {
        for k in 0..FILL_SEGMENTS {
            let r = k * seg..((k + 1) * seg).min(n);
            let (q, qse) = slope_se(&time[r.clone()], &mass[r.clone()], noise_sd_kg);
            let span = time[r.end - 1] - time[r.start];
            let qse = qse.hypot(process_se(span) / 3600.0);
            let mid = mass[r.clone()].iter().sum::<f64>() / r.len() as f64;
            let fill = cond.initial_fill_pct - 100.0 * mid / cond.hopper_capacity_kg;
            let ff = crate::feeder::observe::feed_factor_g_rev(q * 3600.0, cond.screw_rpm);
            let ffse = crate::feeder::observe::feed_factor_g_rev(qse * 3600.0, cond.screw_rpm);
            feed_factor.push((fill, ff, ffse));
        }
    }
    let trend = if feed_factor.len() >= 2 {
        let x: Vec<f64> = feed_factor.iter().map(|f| f.0).collect();
        let y: Vec<f64> = feed_factor.iter().map(|f| f.1).collect();
        slope_se(&x, &y, 0.0).0
    } else {
        f64::NAN
    };
    let nyquist = 0.5 / step;
    let f_max = (1.0 / window).min(0.95 * nyquist);
    let dominant = crate::analysis::dominant_frequency(&flow, step, 0.0, f_max)
        .map(|p| (p.frequency, p.amplitude));
    let fb = cond.blade_freq_hz();
    let blade = if 1.15 * fb < 0.95 * nyquist {
        crate::analysis::dominant_frequency(&flow, step, 0.85 * fb, 1.15 * fb)
            .map_or(0.0, |p| p.amplitude)
    } else {
        f64::NAN
    };
    // White noise of sd σ_q spreads to an amplitude of about 2 σ_q / √N per DFT bin.
    let blade_se = 2.0 * fsd.max(1e-12) / (flow.len().max(1) as f64).sqrt();
    let tracer_mean = s.tracer.as_ref().map(|tr| {
        let v: Vec<f64> = keep
            .iter()
            .map(|&k| tr[k])
            .filter(|v| v.is_finite())
            .collect();
        crate::feeder::observe::mean_sd(&v).0
    });
    Observables {
        mean_flow_kg_h: slope * 3600.0,
        mean_flow_se_kg_h: (se * 3600.0).hypot(process_se(record_span)),
        sd_flow_kg_h: if fm.is_finite() { sd } else { f64::NAN },
        sd_flow_se_kg_h: sd_se,
        feed_factor,
        feed_factor_trend: trend,
        dominant,
        blade_freq_hz: fb,
        blade_amplitude_kg_h: blade,
        blade_amplitude_se_kg_h: blade_se,
        tracer_mean,
        flow_window_s: window,
        startup_span_s: (t0, time.first().copied().unwrap_or(t0)),
    }
}

/// Slack when a measured time is matched to the ends of a model record (s): measured files
/// carry times rounded to a few decimals, the model's are sums of time steps, so 0.0100 must
/// count as inside a record that starts at 0.010000000000000009.
const TIME_SLACK_S: f64 = 1e-6;

/// The measured samples `at` that lie inside the model record's time range, within
/// [`TIME_SLACK_S`].
pub fn overlap(model: &MassSeries, at: &[f64]) -> std::ops::Range<usize> {
    let (lo, hi) = (
        model.time_s.first().copied().unwrap_or(0.0),
        model.time_s.last().copied().unwrap_or(0.0),
    );
    let a = at.partition_point(|&t| t < lo - TIME_SLACK_S);
    let b = at.partition_point(|&t| t <= hi + TIME_SLACK_S).max(a);
    a..b
}

/// A model series resampled (linear interpolation) at the measured times of [`overlap`], so
/// both records have the same samples, the same origin of the start-up and the same windows.
pub fn resample(model: &MassSeries, at: &[f64]) -> MassSeries {
    let interp = |y: &[f64], t: f64| {
        let x = &model.time_s;
        let k = x.partition_point(|&v| v <= t).clamp(1, x.len() - 1);
        let (x0, x1) = (x[k - 1], x[k]);
        let w = if x1 > x0 {
            ((t - x0) / (x1 - x0)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        y[k - 1] + w * (y[k] - y[k - 1])
    };
    let times: Vec<f64> = at[overlap(model, at)].to_vec();
    let d0 = times
        .first()
        .map_or(0.0, |&t| interp(&model.delivered_kg, t));
    MassSeries {
        delivered_kg: times
            .iter()
            .map(|&t| interp(&model.delivered_kg, t) - d0)
            .collect(),
        tracer: model.tracer.as_ref().map(|tr| {
            times
                .iter()
                .map(|&t| {
                    let v = interp(tr, t);
                    if v.is_finite() { v } else { f64::NAN }
                })
                .collect()
        }),
        time_s: times,
    }
}

/// One compared observable.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObservableError {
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
    /// |error| > 2 × uncertainty.
    pub significant: bool,
}

/// The comparison of one condition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConditionComparison {
    /// Measured record name.
    pub name: String,
    /// Matched scenario directory name.
    pub scenario: String,
    /// Conditions.
    pub conditions: Conditions,
    /// Measured observables.
    pub measured: Observables,
    /// Model observables.
    pub model: Observables,
    /// Errors per observable.
    pub errors: Vec<ObservableError>,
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
) -> Option<ObservableError> {
    if !(measured.is_finite() && model.is_finite() && reference.abs() > 0.0) {
        return None;
    }
    let error = (model - measured) / reference.abs();
    let rel = |u: f64| u / reference.abs();
    // NOTE: combined in this order so the uncertainty keeps its bits: the diagnosis fits on
    // it, and a fitted strength one ulp off names a new run, which a chaotic bed makes differ.
    let u_abs = (u_meas * u_meas + u_model * u_model).sqrt();
    let uncertainty = (rel(u_abs).powi(2) + floor * floor).sqrt();
    Some(ObservableError {
        observable,
        measured,
        model,
        unit: unit.into(),
        error,
        uncertainty,
        measured_uncertainty: rel(u_meas).hypot(floor),
        significant: error.abs() > 2.0 * uncertainty,
    })
}

/// Compares observables; `floor` is the model-scatter floor.
pub fn errors(meas: &Observables, model: &Observables, floor: f64) -> Vec<ObservableError> {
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

/// "Where it fails" in words, for one condition: the significant errors by feature.
pub fn where_it_fails(
    name: &str,
    meas: &Observables,
    model: &Observables,
    errs: &[ObservableError],
) -> Vec<String> {
    let mut out: Vec<(f64, String)> = Vec::new();
    let get = |n: &str| errs.iter().find(|e| e.observable == n);
    if let Some(e) = get("mean_flow").filter(|e| e.significant) {
        out.push((e.error.abs(), format!(
            "{name}: offset: the model feeds {:.0} % {} than measured ({:.2} against {:.2} kg/h)",
            100.0 * e.error.abs(),
            if e.error > 0.0 { "more" } else { "less" },
            e.model,
            e.measured
        )));
    }
    let ff: Vec<&ObservableError> = errs
        .iter()
        .filter(|e| e.observable.starts_with("feed_factor@"))
        .collect();
    if ff.len() >= 2 {
        // A trend is a change of the error between the first and the last fill segment
        // beyond twice the uncertainty of that difference. The range of all segments would
        // pass 2 mean uncertainties by chance one time in three with three segments.
        let (first, last) = (ff[0], ff[ff.len() - 1]);
        let change = (last.error - first.error).abs();
        let u = first.uncertainty.hypot(last.uncertainty);
        if change > 2.0 * u {
            out.push((change, format!(
                "{name}: trend with fill: the feed factor changes by {:+.3} g/rev per % fill in the measurement and {:+.3} in the model; the error is largest at fill {}",
                meas.feed_factor_trend,
                model.feed_factor_trend,
                ff.iter().max_by(|a, b| a.error.abs().total_cmp(&b.error.abs())).map_or("?", |e| e.observable.trim_start_matches("feed_factor@"))
            )));
        }
    }
    if let Some(e) = get("blade_amplitude").filter(|e| e.significant) {
        let what = if e.model < e.measured {
            "missing"
        } else {
            "extra"
        };
        out.push((e.error.abs(), format!(
            "{name}: {what} cyclic part at the blade-passing frequency {:.2} Hz: {:.2} kg/h measured, {:.2} kg/h in the model",
            meas.blade_freq_hz, e.measured, e.model
        )));
    }
    if let Some(e) = get("sd_flow").filter(|e| e.significant) {
        out.push((e.error.abs(), format!(
            "{name}: variability: the mass-flow sd is {:.2} kg/h in the model against {:.2} kg/h measured",
            e.model, e.measured
        )));
    }
    if let Some(e) = get("tracer_mean").filter(|e| e.significant) {
        out.push((e.error.abs(), format!(
            "{name}: tracer response: mean tracer fraction {:.3} in the model against {:.3} measured",
            e.model, e.measured
        )));
    }
    out.sort_by(|a, b| b.0.total_cmp(&a.0));
    out.into_iter().map(|x| x.1).collect()
}

/// Root mean square of the errors, each weighted by 1/u² of its measured uncertainty
/// ([`ObservableError::measured_uncertainty`]): sqrt(Σ wᵢeᵢ² / Σ wᵢ). An observable the
/// measurement pins down counts more than one its noise leaves loose, as in the χ² the diagnosis
/// fits; the weights come from the measured data alone, so a model cannot lower its error by
/// being noisier, and the errors of successive iterations against one measured set compare.
pub fn weighted_rms<'a>(errs: impl Iterator<Item = &'a ObservableError>) -> f64 {
    let (mut s, mut w) = (0.0, 0.0);
    for e in errs {
        let wi = 1.0 / e.measured_uncertainty.max(1e-9).powi(2);
        s += wi * e.error * e.error;
        w += wi;
    }
    if w > 0.0 { (s / w).sqrt() } else { f64::NAN }
}

fn rms(x: impl Iterator<Item = f64>) -> f64 {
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

/// Finds the scenario of `results` that matches a condition: the same screw rpm, ratio and
/// material and, among those (a design that varies the fill level), the initial fill nearest
/// the measured one, by ratio, because fill levels span decades.
fn matching_scenario(results: &Path, c: &Conditions) -> Option<(String, std::path::PathBuf)> {
    let mut dirs: Vec<_> = std::fs::read_dir(results)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    dirs.sort();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * a.abs().max(b.abs()).max(1.0);
    let mut best: Option<(f64, String, std::path::PathBuf)> = None;
    for d in dirs {
        let Some(f) = crate::feeder::run::finished(&d) else {
            continue;
        };
        let s = &f.scenario;
        if !(close(s.screw_rpm, c.screw_rpm)
            && close(s.ratio, c.ratio)
            && s.powder.name == c.material)
        {
            continue;
        }
        let miss = (s.fidelity.fill_pct / c.initial_fill_pct).ln().abs();
        if best.as_ref().is_none_or(|b| miss < b.0) {
            best = Some((miss, s.name.clone(), d));
        }
    }
    best.map(|(_, name, d)| (name, d))
}

/// Compares the measured runs with the finished scenarios in `results`.
pub fn compare(
    measured: &[Measurement],
    results: &Path,
    opts: &CompareOptions,
) -> anyhow::Result<Comparison> {
    let mut conditions = Vec::new();
    for m in measured {
        let c = &m.conditions;
        let (scenario, dir) = matching_scenario(results, c).ok_or_else(|| {
            anyhow::anyhow!(
                "{}: no finished scenario in {} has screw_rpm = {}, ratio = {}, material = {}",
                m.csv.display(),
                results.display(),
                c.screw_rpm,
                c.ratio,
                c.material
            )
        })?;
        let series = read_model_series(&dir)?;
        let model = resample(&series, &m.series.time_s);
        if model.time_s.len() < 8 {
            anyhow::bail!(
                "{}: the model record in {} overlaps the measured times in fewer than 8 samples",
                m.csv.display(),
                dir.display()
            );
        }
        // Both records over the same samples: the measured span the model covers.
        let keep = overlap(&series, &m.series.time_s);
        let ms = MassSeries {
            time_s: m.series.time_s[keep.clone()].to_vec(),
            delivered_kg: m.series.delivered_kg[keep.clone()].to_vec(),
            tracer: m.series.tracer.as_ref().map(|tr| tr[keep.clone()].to_vec()),
        };
        let mo = observables(&ms, c, m.noise_sd_kg, opts);
        let md = observables(&model, c, 0.0, opts);
        let errs = errors(&mo, &md, opts.model_scatter);
        let words = where_it_fails(&m.name, &mo, &md, &errs);
        conditions.push(ConditionComparison {
            name: m.name.clone(),
            scenario,
            conditions: c.clone(),
            error: weighted_rms(errs.iter()),
            measured: mo,
            model: md,
            errors: errs,
            where_it_fails: words,
        });
    }
    let all: Vec<&ObservableError> = conditions.iter().flat_map(|c| c.errors.iter()).collect();
    let mut words: Vec<String> = conditions
        .iter()
        .flat_map(|c| c.where_it_fails.clone())
        .collect();
    if words.is_empty() {
        words.push("nowhere beyond the uncertainties: every observable agrees within twice its uncertainty".into());
    }
    Ok(Comparison {
        overall_error: weighted_rms(all.iter().copied()),
        rms_error: rms(all.iter().map(|e| e.error)),
        rms_z: rms(all.iter().map(|e| e.error / e.uncertainty)),
        conditions,
        where_it_fails: words,
        measured_dir: String::new(),
        results_dir: results.display().to_string(),
    })
}

/// One iteration of the loop as `studies compare` does it: loads the measured set in
/// `measured_dir`, compares it with the finished scenarios in `results`, writes
/// `comparison.json` and the overlays into `out`, and records the overall error in the
/// measured set's history (also drawn as `history.png` there). Returns the comparison, the
/// history and the files written.
pub fn compare_and_record(
    measured_dir: &Path,
    results: &Path,
    out: &Path,
    opts: &CompareOptions,
) -> anyhow::Result<(
    Comparison,
    Vec<crate::history::Entry>,
    Vec<std::path::PathBuf>,
)> {
    let m = crate::measurements::load_dir(measured_dir)?;
    let mut cmp = compare(&m, results, opts)?;
    cmp.measured_dir = measured_dir.display().to_string();
    let mut files = write_outputs(&cmp, &m, out)?;
    let h = crate::history::record(
        &crate::history::path(measured_dir),
        &results.display().to_string(),
        cmp.overall_error,
    )?;
    let png = measured_dir.join("history.png");
    crate::history::plot(&h, &png)?;
    files.push(png);
    Ok((cmp, h, files))
}

/// Writes `comparison.json` and one overlay PNG per condition (mass flow against time,
/// measured and model) into `out`; returns the files written.
pub fn write_outputs(
    cmp: &Comparison,
    measured: &[Measurement],
    out: &Path,
) -> anyhow::Result<Vec<std::path::PathBuf>> {
    std::fs::create_dir_all(out)?;
    let mut files = Vec::new();
    let json = out.join("comparison.json");
    feedtwin_core::vtk::write_atomic(&json, serde_json::to_string_pretty(cmp)?.as_bytes())?;
    files.push(json);
    for (c, m) in cmp.conditions.iter().zip(measured) {
        let Ok(series) = read_model_series(&Path::new(&cmp.results_dir).join(&c.scenario)) else {
            continue;
        };
        let model = resample(&series, &m.series.time_s);
        let lag = |s: &MassSeries| {
            let n = s.time_s.len().max(2);
            let step = (s.time_s[n - 1] - s.time_s[0]) / (n - 1) as f64;
            ((c.measured.flow_window_s / step).round() as usize).max(2)
        };
        let (tm, qm) = windowed_flow(&m.series.time_s, &m.series.delivered_kg, lag(&m.series));
        let (tq, qq) = windowed_flow(&model.time_s, &model.delivered_kg, lag(&model));
        let series = [
            crate::plot::Series {
                label: "measured",
                x: &tm,
                y: &qm,
            },
            crate::plot::Series {
                label: "model",
                x: &tq,
                y: &qq,
            },
        ];
        let path = out.join(format!("overlay_{}.png", c.name));
        let title = format!(
            "{}: mass flow, measured and model (error {:.3})",
            c.name, c.error
        );
        crate::plot::xy_lines(
            &path,
            &crate::plot::XyPlot {
                title: &title,
                x_label: "time (s)",
                y_label: "mass flow (kg/h)",
                series: &series,
                points: false,
                shade: Some((
                    c.measured.startup_span_s.0,
                    c.measured.startup_span_s.1,
                    "start-up (not compared)",
                )),
            },
            (900, 600),
        )?;
        files.push(path);
    }
    Ok(files)
}

/// The comparison as a text table with the "where it fails" lines.
pub fn table(cmp: &Comparison) -> String {
    let mut s = String::new();
    for c in &cmp.conditions {
        s.push_str(&format!(
            "condition {} (scenario {}): error {:.3}\n",
            c.name, c.scenario, c.error
        ));
        s.push_str(&format!(
            "  {:<22} {:>12} {:>12} {:>8} {:>9} {:>8}\n",
            "observable", "measured", "model", "unit", "error", "±"
        ));
        for e in &c.errors {
            s.push_str(&format!(
                "  {:<22} {:>12.4} {:>12.4} {:>8} {:>+9.3} {:>8.3}{}\n",
                e.observable,
                e.measured,
                e.model,
                e.unit,
                e.error,
                e.uncertainty,
                if e.significant { " *" } else { "" }
            ));
        }
    }
    s.push_str(&format!(
        "overall_error {:.4} (weighted; unweighted rms {:.4}, rms z {:.2})\nwhere it fails:\n",
        cmp.overall_error, cmp.rms_error, cmp.rms_z
    ));
    for w in &cmp.where_it_fails {
        s.push_str(&format!("  - {w}\n"));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measurements::ScaleKind;

    fn cond() -> Conditions {
        Conditions {
            screw_rpm: 120.0,
            ratio: 2.0,
            material: "m".into(),
            initial_fill_pct: 50.0,
            hopper_capacity_kg: 10.0,
            scale: ScaleKind::Catch,
            noise_sd_kg: None,
            startup_s: None,
            notes: String::new(),
        }
    }

    #[test]
    fn a_condition_matches_the_scenario_of_the_nearest_fill_level() {
        let study = crate::study::parse_study(
            include_str!("../../examples/hidden-effect/two-fills.toml"),
            "two-fills.toml",
        )
        .unwrap();
        let root = std::env::temp_dir().join(format!("feedtwin-match-{}", std::process::id()));
        for s in study.scenarios(1) {
            let dir = root.join(&s.name);
            std::fs::create_dir_all(&dir).unwrap();
            let f = crate::feeder::run::SummaryFile {
                scenario: s,
                summary: Default::default(),
                balance: Default::default(),
                engine: String::new(),
            };
            let path = dir.join(crate::feeder::run::files::SUMMARY);
            std::fs::write(path, serde_json::to_string(&f).unwrap()).unwrap();
        }
        let at = |fill: f64| {
            let c = Conditions {
                screw_rpm: 243.0,
                ratio: 10.0,
                material: "lactose".into(),
                initial_fill_pct: fill,
                ..cond()
            };
            matching_scenario(&root, &c).map(|m| m.0)
        };
        // A record starts a little below the fill the factory made (priming).
        assert_eq!(at(0.55).as_deref(), Some("s243_r10_lactose_f0p6_rep0"));
        assert_eq!(at(2.8).as_deref(), Some("s243_r10_lactose_f3_rep0"));
        // Between them by ratio: √(0.6 × 3) = 1.34.
        assert_eq!(at(1.2).as_deref(), Some("s243_r10_lactose_f0p6_rep0"));
        assert_eq!(at(1.5).as_deref(), Some("s243_r10_lactose_f3_rep0"));
        let other = Conditions {
            material: "other".into(),
            ..cond()
        };
        assert!(matching_scenario(&root, &other).is_none());
        std::fs::remove_dir_all(&root).unwrap();
    }

    /// 36 kg/h with a pulsation of amplitude `a` kg/h at the blade frequency, sampled at 0.05 s.
    fn record(q: f64, a: f64) -> MassSeries {
        let fb = cond().blade_freq_hz();
        let w = 2.0 * std::f64::consts::PI * fb;
        let t: Vec<f64> = (0..400).map(|k| 0.05 * k as f64).collect();
        // ∫ (q + a sin ωt) dt in kg.
        let m = t
            .iter()
            .map(|&t| (q * t + a * (1.0 - (w * t).cos()) / w) / 3600.0)
            .collect();
        MassSeries {
            time_s: t,
            delivered_kg: m,
            tracer: None,
        }
    }

    #[test]
    fn observables_recover_flow_feed_factor_and_the_blade_pulsation() {
        let o = observables(
            &record(36.0, 6.0),
            &cond(),
            0.0,
            &CompareOptions {
                flow_window_s: 0.1,
                ..Default::default()
            },
        );
        assert!(
            (o.mean_flow_kg_h - 36.0).abs() < 0.2,
            "{}",
            o.mean_flow_kg_h
        );
        // 36 kg/h = 10 g/s at 2 rev/s: 5 g/rev in every fill segment.
        assert_eq!(o.feed_factor.len(), FILL_SEGMENTS);
        for f in &o.feed_factor {
            assert!((f.1 - 5.0).abs() < 0.05, "{f:?}");
        }
        // Blade frequency 6 × 1 rev/s = 6 Hz; the 2-sample window (0.1 s) attenuates a 6 Hz
        // sine by sinc(π f W) = sin(0.6π)/(0.6π) ≈ 0.505.
        assert!((o.blade_freq_hz - 6.0).abs() < 1e-12);
        let expected = 6.0 * (0.6 * std::f64::consts::PI).sin() / (0.6 * std::f64::consts::PI);
        assert!(
            (o.blade_amplitude_kg_h - expected).abs() < 0.3,
            "{}",
            o.blade_amplitude_kg_h
        );
        let (f, _) = o.dominant.unwrap();
        assert!((f - 6.0).abs() < 0.1, "{f}");
    }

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
        let two: Vec<ObservableError> = [(0.1, 0.01), (0.5, 0.1)]
            .iter()
            .map(|&(error, u)| ObservableError {
                observable: "o".into(),
                measured: 1.0,
                model: 1.0 + error,
                unit: "-".into(),
                error,
                uncertainty: u,
                measured_uncertainty: u,
                significant: true,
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

    #[test]
    fn errors_say_offset_and_missing_cyclic_part() {
        let opts = CompareOptions::default();
        let meas = observables(&record(36.0, 6.0), &cond(), 0.0, &opts);
        let model = observables(&record(45.0, 0.0), &cond(), 0.0, &opts);
        let e = errors(&meas, &model, 0.03);
        let mean = e.iter().find(|e| e.observable == "mean_flow").unwrap();
        assert!(
            (mean.error - 0.25).abs() < 0.01 && mean.significant,
            "{mean:?}"
        );
        let words = where_it_fails("a", &meas, &model, &e).join("\n");
        assert!(
            words.contains("offset: the model feeds 25 % more"),
            "{words}"
        );
        assert!(
            words.contains("missing cyclic part at the blade-passing frequency 6.00 Hz"),
            "{words}"
        );
        // The same record against itself: no error, nothing fails.
        let same = errors(&meas, &meas, 0.03);
        assert!(same.iter().all(|e| e.error == 0.0 && !e.significant));
        assert!(where_it_fails("a", &meas, &meas, &same).is_empty());
    }

    #[test]
    fn a_trend_with_fill_is_named_only_beyond_the_segments_uncertainty() {
        let opts = CompareOptions::default();
        let obs = observables(&record(36.0, 0.0), &cond(), 0.0, &opts);
        let seg = |errs: [f64; 3], u: f64| -> Vec<ObservableError> {
            errs.iter()
                .zip(["0.57%", "0.55%", "0.53%"])
                .map(|(&error, fill)| ObservableError {
                    observable: format!("feed_factor@{fill}"),
                    measured: 1.0,
                    model: 1.0 + error,
                    unit: "g/rev".into(),
                    error,
                    uncertainty: u,
                    measured_uncertainty: u,
                    significant: error.abs() > 2.0 * u,
                })
                .collect()
        };
        let trend = |e: &[ObservableError]| {
            where_it_fails("a", &obs, &obs, e)
                .iter()
                .any(|w| w.contains("trend with fill"))
        };
        // The walk-through's baseline: an offset with scatter (range 2.15 > 2 × 0.652, but
        // first to last changes by 0.60 against 2 × 0.92).
        assert!(!trend(&seg([3.075, 1.526, 3.679], 0.652)));
        // Error growing steadily as the hopper empties: 1.8 against 2 × 0.28.
        assert!(trend(&seg([0.1, 0.9, 1.9], 0.2)));
    }

    /// Samples at 0.01 + 0.1 k s with a 0.4 s start-up: the sample at 0.41 s is kept although
    /// 0.41 − 0.01 is 0.39999999999999997 in floating point, and the span is reported.
    #[test]
    fn the_start_up_ends_on_the_sample_it_names() {
        // Times as a measured file gives them: decimal text, parsed.
        let t: Vec<f64> = (0..20)
            .map(|k| format!("{:.4}", 0.01 + 0.1 * k as f64).parse().unwrap())
            .collect();
        assert!(t[4] - t[0] < 0.4);
        let s = MassSeries {
            delivered_kg: t.iter().map(|t| t * 0.01).collect(),
            time_s: t,
            tracer: None,
        };
        let c = Conditions {
            startup_s: Some(0.4),
            ..cond()
        };
        let o = observables(&s, &c, 0.0, &CompareOptions::default());
        assert_eq!(o.startup_span_s, (0.01, 0.41));
    }

    #[test]
    fn resampling_keeps_the_model_inside_its_range() {
        let m = record(36.0, 0.0);
        let at: Vec<f64> = (0..30).map(|k| 0.7 * k as f64).collect();
        let r = resample(&m, &at);
        assert_eq!(r.time_s.len(), 29); // 0.7 × 28 = 19.6 ≤ 19.95 < 20.3
        assert_eq!(r.delivered_kg[0], 0.0);
        assert!((r.delivered_kg[10] - 36.0 * 7.0 / 3600.0).abs() < 1e-9);
    }

    /// A measured record written with rounded times (0.0100 s) against the model record it was
    /// made from (times that are sums of steps, 0.010000000000000009 s): the first sample must
    /// not be dropped, or the start-up is cut at a different time and the flow ramp makes a
    /// false offset (a 14 % error on identical data before this was fixed).
    #[test]
    fn rounded_measured_times_keep_the_first_sample_and_the_same_start_up() {
        let mut model = record(36.0, 0.0);
        for (k, t) in model.time_s.iter_mut().enumerate() {
            *t = (0..=k).map(|_| 0.05).sum::<f64>() - 0.04 + 1e-17;
        }
        // A start-up ramp: the flow grows over the first second.
        for (m, t) in model.delivered_kg.iter_mut().zip(&model.time_s) {
            *m = 36.0 / 3600.0 * (t * t / (t + 1.0));
        }
        let at: Vec<f64> = model
            .time_s
            .iter()
            .map(|t| (t * 1e4).round() / 1e4)
            .collect();
        assert!(at[0] < model.time_s[0]);
        assert_eq!(overlap(&model, &at), 0..at.len());
        let r = resample(&model, &at);
        assert_eq!(r.time_s, at);
        let opts = CompareOptions::default();
        let measured = MassSeries {
            time_s: at,
            delivered_kg: model.delivered_kg.clone(),
            tracer: None,
        };
        let a = observables(&measured, &cond(), 0.0, &opts);
        let b = observables(&r, &cond(), 0.0, &opts);
        let rel = (a.mean_flow_kg_h - b.mean_flow_kg_h).abs() / a.mean_flow_kg_h;
        assert!(
            rel < 1e-3,
            "{} against {}",
            a.mean_flow_kg_h,
            b.mean_flow_kg_h
        );
        assert_eq!(a.feed_factor.len(), b.feed_factor.len());
    }
}
