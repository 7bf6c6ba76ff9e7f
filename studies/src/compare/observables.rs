//! The observables of one mass record: the mean flow and its variability, the feed factor
//! against fill level, the dominant frequency and the cyclic part at the blade-passing
//! frequency, the tracer response, each with the standard error the comparison weighs it by.

use super::series::TIME_SLACK_S;
use crate::measurements::{Conditions, MassSeries};
use serde::{Deserialize, Serialize};

/// Relative run-to-run scatter assumed for a coarse DEM run when the results hold one
/// replicate of the matched point (NOTE: a stated assumption; with several replicates the
/// comparison measures the scatter instead, `super::replicates`; 3 % of the level is the
/// scatter of mean flows between quick-preset replicates).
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
    /// Model scatter floor (relative), used when the results hold one replicate of the matched
    /// point; the floor also bounds the weights of `overall_error` from below.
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
    /// Agitator blade-passing frequency, blades × agitator rev/s (Hz).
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compare::tests_support::{cond, record};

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
}
