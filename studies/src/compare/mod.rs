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
//! realisations of the same powder never discharge identically over a short span), and the
//! model's scatter: measured by the replicates of the matched design point when the results
//! hold several (the model value is then their mean, [`replicate_errors`]), else a fixed
//! model-scatter floor. A difference is called significant only beyond twice its uncertainty
//! (with replicates, Student's t at that level for the degrees of freedom of the estimate). `overall_error` is the root mean square of all errors weighted by the inverse
//! variance of their measured side ([`weighted_rms`]); `rms_error` is the unweighted one.

mod errors;
mod failures;
mod matching;
mod observables;
mod plots;
mod replicates;
mod series;
#[cfg(test)]
mod tests_support;

pub use errors::{Comparison, ConditionComparison, ObservableMisfit, errors, weighted_rms};
pub use failures::where_it_fails;
pub use observables::{
    CompareOptions, FILL_SEGMENTS, MODEL_SCATTER, Observables, observables, windowed_flow,
};
pub use plots::write_outputs;
pub use replicates::{mean_observables, replicate_errors, welch_dof, z_threshold};
pub use series::{overlap, resample};

use crate::measurements::{Conditions, MassSeries, Measurement};
use crate::results::read_model_series;
use errors::rms;
use matching::matching_scenario;
use std::path::{Path, PathBuf};

/// Compares the measured runs with the finished scenarios in `results`.
pub fn compare(
    measured: &[Measurement],
    results: &Path,
    opts: &CompareOptions,
) -> crate::Result<Comparison> {
    let mut conditions = Vec::new();
    for m in measured {
        let c = &m.conditions;
        let matched = matching_scenario(results, c).ok_or_else(|| crate::Error::NoScenario {
            csv: m.csv.clone(),
            results: results.to_path_buf(),
            screw_rpm: c.screw_rpm,
            ratio: c.ratio,
            material: c.material.clone(),
        })?;
        // Every replicate of the matched design point, each over the measured samples all
        // of them cover.
        let mut series = Vec::new();
        for (_, dir, _) in &matched.replicates {
            series.push(read_model_series(dir)?);
        }
        let keep = series
            .iter()
            .map(|s| overlap(s, &m.series.time_s))
            .reduce(|a, b| a.start.max(b.start)..a.end.min(b.end).max(a.start.max(b.start)))
            .unwrap_or(0..0);
        let times = &m.series.time_s[keep.clone()];
        let models: Vec<MassSeries> = series.iter().map(|s| resample(s, times)).collect();
        if models.iter().any(|s| s.time_s.len() < 8) {
            return Err(crate::Error::TooShort {
                csv: m.csv.clone(),
                dir: matched.dir.clone(),
            });
        }
        // Each record at its own machine's blade-passing frequency: the model's from its
        // assembly, the measured one's from its conditions, else the same machine's.
        let model_cond = Conditions {
            agitator_blades: matched.blades.or(c.agitator_blades),
            ..c.clone()
        };
        let measured_cond = Conditions {
            agitator_blades: c.agitator_blades.or(matched.blades),
            ..c.clone()
        };
        let ms = MassSeries {
            time_s: times.to_vec(),
            delivered_kg: m.series.delivered_kg[keep.clone()].to_vec(),
            tracer: m.series.tracer.as_ref().map(|tr| tr[keep.clone()].to_vec()),
        };
        let mo = observables(&ms, &measured_cond, m.noise_sd_kg, opts);
        let reps: Vec<Observables> = models
            .iter()
            .map(|s| observables(s, &model_cond, 0.0, opts))
            .collect();
        let md = mean_observables(&reps);
        let errs = replicate_errors(&mo, &reps, opts.model_scatter);
        let words = where_it_fails(&m.name, &mo, &md, &errs);
        conditions.push(ConditionComparison {
            name: m.name.clone(),
            scenario: matched.name,
            replicates: matched.replicates.iter().map(|r| r.0.clone()).collect(),
            seeds: matched.replicates.iter().map(|r| r.2).collect(),
            conditions: c.clone(),
            error: weighted_rms(errs.iter()),
            measured: mo,
            model: md,
            errors: errs,
            where_it_fails: words,
        });
    }
    let all: Vec<&ObservableMisfit> = conditions.iter().flat_map(|c| c.errors.iter()).collect();
    let mut words: Vec<String> = conditions
        .iter()
        .flat_map(|c| c.where_it_fails.clone())
        .collect();
    if words.is_empty() {
        words.push("nowhere beyond the uncertainties: every observable agrees within twice its uncertainty (with replicates, within Student's t at that level)".into());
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
) -> crate::Result<(Comparison, Vec<crate::history::Entry>, Vec<PathBuf>)> {
    let m = crate::measurements::load_dir(measured_dir)?;
    let mut cmp = compare(&m, results, opts)?;
    cmp.measured_dir = measured_dir.display().to_string();
    let mut files = write_outputs(&cmp, &m, out)?;
    let history = crate::history::path(measured_dir);
    let h = crate::history::record(&history, &results.display().to_string(), cmp.overall_error)?;
    let png = measured_dir.join("history.png");
    crate::history::plot(&h, &png)?;
    files.push(png);
    Ok((cmp, h, files))
}

/// The comparison as a text table with the "where it fails" lines.
pub fn table(cmp: &Comparison) -> String {
    let mut s = String::new();
    for c in &cmp.conditions {
        let reps = if c.replicates.len() > 1 {
            let seeds: Vec<String> = c.seeds.iter().map(u64::to_string).collect();
            format!(
                ", model = mean of {} replicates, seeds {}",
                c.replicates.len(),
                seeds.join(" ")
            )
        } else {
            String::new()
        };
        s.push_str(&format!(
            "condition {} (scenario {}{reps}): error {:.3}\n",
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
