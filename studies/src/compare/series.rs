//! A model record on the measured samples: the measured samples a scenario's time series
//! covers, and the model resampled at them.

use crate::measurements::MassSeries;

/// Slack when a measured time is matched to the ends of a model record (s): measured files
/// carry times rounded to a few decimals, the model's are sums of time steps, so 0.0100 must
/// count as inside a record that starts at 0.010000000000000009.
pub(super) const TIME_SLACK_S: f64 = 1e-6;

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compare::CompareOptions;
    use crate::compare::observables;
    use crate::compare::tests_support::{cond, record};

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
    /// false offset (a 14 % error on identical data).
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
