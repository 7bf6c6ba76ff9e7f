//! "Where it fails" in words: the significant errors of a condition named by the feature
//! they show (an offset, a trend with fill, a cyclic part, variability, tracer response).

use super::{ObservableMisfit, Observables};

/// "Where it fails" in words, for one condition: the significant errors by feature.
pub fn where_it_fails(
    name: &str,
    meas: &Observables,
    model: &Observables,
    errs: &[ObservableMisfit],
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
    let ff: Vec<&ObservableMisfit> = errs
        .iter()
        .filter(|e| e.observable.starts_with("feed_factor@"))
        .collect();
    if ff.len() >= 2 {
        // A trend is a change of the error between the first and the last fill segment
        // beyond twice the uncertainty of that difference (with replicates, the segments'
        // larger significance threshold in place of 2). The range of all segments would
        // pass 2 mean uncertainties by chance one time in three with three segments.
        let (first, last) = (ff[0], ff[ff.len() - 1]);
        let change = (last.error - first.error).abs();
        let u = first.uncertainty.hypot(last.uncertainty);
        if change > first.threshold.max(last.threshold) * u {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compare::tests_support::{cond, record};
    use crate::compare::{CompareOptions, errors, observables};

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
        let seg = |errs: [f64; 3], u: f64| -> Vec<ObservableMisfit> {
            errs.iter()
                .zip(["0.57%", "0.55%", "0.53%"])
                .map(|(&error, fill)| ObservableMisfit {
                    observable: format!("feed_factor@{fill}"),
                    measured: 1.0,
                    model: 1.0 + error,
                    unit: "g/rev".into(),
                    error,
                    uncertainty: u,
                    measured_uncertainty: u,
                    significant: error.abs() > 2.0 * u,
                    model_se: None,
                    model_sd: None,
                    threshold: 2.0,
                })
                .collect()
        };
        let trend = |e: &[ObservableMisfit]| {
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
}
