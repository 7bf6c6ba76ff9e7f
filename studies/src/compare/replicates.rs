//! A measured record against several replicates of the model (the same design point run with
//! different seeds): the model value of each observable is the replicates' mean, and its spread
//! comes from the replicates in place of the fixed model-scatter floor.
//!
//! With n replicates of sample sd σ (of an observable's relative error), the model mean has the
//! standard error σ/√n. The measured record is a single realisation: were the model right, it
//! would be one more run of the same process, so it scatters about the model's expectation by
//! at least σ itself, however quiet its load cell. Its within-record uncertainty u_m (noise and
//! the flow's intermittency inside the record) cannot see variations that last the whole run
//! (the initial packing of the bed, the chaos of a granular flow), which σ measures; the
//! measured side therefore counts max(u_m, σ), and the misfit's uncertainty is
//!
//! `u = √(max(u_m, σ)² + σ²/n)`,
//!
//! at u_m ≤ σ the `σ √(1 + 1/n)` of the prediction interval of one future observation
//! (Montgomery and Runger, *Applied Statistics and Probability for Engineers*, the prediction
//! interval for a future observation). Because σ is estimated from n runs, a misfit is
//! significant beyond `t_{Φ(2), ν} · u` (the two-sided 2σ level of the normal, 95.45 %, from
//! Student's t), with ν from the Welch-Satterthwaite formula `ν = u⁴ / Σ cᵢ⁴/νᵢ` over the two
//! parts cᵢ (Satterthwaite 1946, *Biometrics Bulletin* 2, 110; Welch 1947, *Biometrika* 34,
//! 28): n − 1 for σ/√n and for σ when it sets the measured side, infinite for u_m. With one
//! replicate the floor of [`super::MODEL_SCATTER`] stands in for σ and the threshold is 2; so
//! it does for an observable whose replicates agree exactly (σ = 0: they measure no scatter).

use super::{ObservableMisfit, Observables, errors};
use crate::analysis::{mean, sd, t_quantile};

/// The normal's two-sided 2σ coverage, Φ(2) = 0.977 25 one-sided: the level at which a single
/// replicate's misfit is significant (|z| > 2), kept with replicates.
const TWO_SIGMA: f64 = 0.977_249_868_051_820_8;

/// Degrees of freedom above which the t quantile is taken from its expansion about the
/// normal's: statrs' inverse incomplete beta loses digits far above this.
const LARGE_DOF: f64 = 1e4;

/// The z beyond which a misfit of `dof` degrees of freedom is significant: Student's t at the
/// normal's 2σ level, 2 for infinite `dof`. Above [`LARGE_DOF`] the expansion
/// t = z + (z³ + z)/4ν + (5z⁵ + 16z³ + 3z)/96ν² (Abramowitz and Stegun 1964, 26.7.5) at z = 2,
/// good there to 1e-11.
pub fn z_threshold(dof: f64) -> f64 {
    if dof.is_nan() || dof <= 0.0 || dof.is_infinite() {
        2.0
    } else if dof > LARGE_DOF {
        2.0 + 10.0 / (4.0 * dof) + 294.0 / (96.0 * dof * dof)
    } else {
        t_quantile(TWO_SIGMA, dof)
    }
}

/// Welch-Satterthwaite degrees of freedom of √(Σ cᵢ²) from parts (cᵢ, νᵢ); infinite when every
/// part with a finite νᵢ is zero.
pub fn welch_dof(parts: &[(f64, f64)]) -> f64 {
    let u2: f64 = parts.iter().map(|(c, _)| c * c).sum();
    let den: f64 = parts
        .iter()
        .filter(|(_, nu)| nu.is_finite())
        .map(|(c, nu)| c.powi(4) / nu)
        .sum();
    if den > 0.0 {
        u2 * u2 / den
    } else {
        f64::INFINITY
    }
}

/// The misfits of `meas` against the model replicates `reps` (each reduced like the measured
/// record): one replicate keeps [`errors`] with the floor; several give per observable the mean
/// model value, the standard error of that mean and the combined uncertainty of the module doc.
/// An observable some replicate lacks is left out.
pub fn replicate_errors(
    meas: &Observables,
    reps: &[Observables],
    floor: f64,
) -> Vec<ObservableMisfit> {
    match reps {
        [] => Vec::new(),
        [one] => errors(meas, one, floor),
        _ => {
            // Floor-free misfits per replicate: their `measured_uncertainty` is then u_m alone.
            let each: Vec<Vec<ObservableMisfit>> =
                reps.iter().map(|r| errors(meas, r, 0.0)).collect();
            let floored = errors(meas, &reps[0], floor);
            each[0]
                .iter()
                .filter_map(|first| {
                    let same: Vec<&ObservableMisfit> = each
                        .iter()
                        .filter_map(|v| v.iter().find(|e| e.observable == first.observable))
                        .collect();
                    if same.len() < reps.len() {
                        return None;
                    }
                    // Replicates that agree exactly (an observable the seed does not
                    // change) measure no scatter: the floor stands for it, as with one.
                    combine(&same, floor).or_else(|| {
                        floored
                            .iter()
                            .find(|e| e.observable == first.observable)
                            .cloned()
                    })
                })
                .collect()
        }
    }
}

/// One observable's misfit over its replicates' misfits (all against the same measured value
/// and reference, so their errors differ only by the model's values); `None` when they do not
/// scatter.
fn combine(same: &[&ObservableMisfit], floor: f64) -> Option<ObservableMisfit> {
    let n = same.len();
    let errs: Vec<f64> = same.iter().map(|e| e.error).collect();
    let models: Vec<f64> = same.iter().map(|e| e.model).collect();
    let error = mean(&errs).unwrap_or(f64::NAN);
    let sigma = sd(&errs).unwrap_or(f64::NAN);
    if sigma.is_nan() || sigma <= 0.0 {
        return None;
    }
    let u_m = same[0].measured_uncertainty;
    let se = sigma / (n as f64).sqrt();
    let nu = (n - 1) as f64;
    let measured_side = if sigma > u_m {
        (sigma, nu)
    } else {
        (u_m, f64::INFINITY)
    };
    let uncertainty = measured_side.0.hypot(se);
    let dof = welch_dof(&[measured_side, (se, nu)]);
    let threshold = z_threshold(dof);
    Some(ObservableMisfit {
        observable: same[0].observable.clone(),
        measured: same[0].measured,
        model: mean(&models).unwrap_or(f64::NAN),
        unit: same[0].unit.clone(),
        error,
        uncertainty,
        measured_uncertainty: u_m.hypot(floor),
        significant: error.abs() > threshold * uncertainty,
        model_se: Some(se),
        model_sd: Some(sigma),
        threshold,
    })
}

/// The replicates' observables averaged field by field (what `comparison.json` shows as the
/// model and the words of "where it fails" quote); a part some replicate lacks is the first
/// replicate's.
pub fn mean_observables(reps: &[Observables]) -> Observables {
    let mut m = reps[0].clone();
    let n = reps.len() as f64;
    let avg = |f: &dyn Fn(&Observables) -> f64| reps.iter().map(f).sum::<f64>() / n;
    m.mean_flow_kg_h = avg(&|o| o.mean_flow_kg_h);
    m.mean_flow_se_kg_h = avg(&|o| o.mean_flow_se_kg_h);
    m.sd_flow_kg_h = avg(&|o| o.sd_flow_kg_h);
    m.sd_flow_se_kg_h = avg(&|o| o.sd_flow_se_kg_h);
    m.feed_factor_trend = avg(&|o| o.feed_factor_trend);
    m.blade_amplitude_kg_h = avg(&|o| o.blade_amplitude_kg_h);
    m.blade_amplitude_se_kg_h = avg(&|o| o.blade_amplitude_se_kg_h);
    if reps
        .iter()
        .all(|o| o.feed_factor.len() == m.feed_factor.len())
    {
        for (k, f) in m.feed_factor.iter_mut().enumerate() {
            *f = (
                avg(&|o| o.feed_factor[k].0),
                avg(&|o| o.feed_factor[k].1),
                avg(&|o| o.feed_factor[k].2),
            );
        }
    }
    if reps.iter().all(|o| o.dominant.is_some()) {
        m.dominant = Some((
            avg(&|o| o.dominant.map_or(0.0, |d| d.0)),
            avg(&|o| o.dominant.map_or(0.0, |d| d.1)),
        ));
    }
    if reps.iter().all(|o| o.tracer_mean.is_some()) {
        m.tracer_mean = Some(avg(&|o| o.tracer_mean.unwrap_or(0.0)));
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Observables with only the mean flow and its se set.
    fn flow(q: f64, se: f64) -> Observables {
        let mut o = crate::compare::observables(
            &crate::compare::tests_support::record(36.0, 0.0),
            &crate::compare::tests_support::cond(),
            0.0,
            &Default::default(),
        );
        o.mean_flow_kg_h = q;
        o.mean_flow_se_kg_h = se;
        o
    }

    fn mean_flow(e: &[ObservableMisfit]) -> &ObservableMisfit {
        e.iter().find(|e| e.observable == "mean_flow").unwrap()
    }

    /// Measured 40 ± 0.4 kg/h against replicates 42, 44, 46: errors 0.05, 0.10, 0.15 of the
    /// measured 40, mean 0.10, σ = 0.05, σ/√3 = 0.028 87; σ > u_m = 0.01, so
    /// u = 0.05 √(1 + 1/3) = 0.057 74, and ν = (0.05² · 4/3)² / (0.05⁴/2 + 0.05⁴/9/2)
    /// = 2 · (16/9) / (10/9) = 3.2.
    #[test]
    fn replicates_give_the_mean_and_the_spread_of_the_prediction_interval() {
        let meas = flow(40.0, 0.4);
        let reps = [flow(42.0, 0.3), flow(44.0, 0.3), flow(46.0, 0.3)];
        let e = replicate_errors(&meas, &reps, 0.03);
        let m = mean_flow(&e);
        assert_eq!(m.model, 44.0);
        assert!((m.error - 0.10).abs() < 1e-12);
        assert!((m.model_sd.unwrap() - 0.05).abs() < 1e-12);
        assert!((m.model_se.unwrap() - 0.05 / 3f64.sqrt()).abs() < 1e-12);
        assert!((m.uncertainty - 0.05 * (4.0f64 / 3.0).sqrt()).abs() < 1e-12);
        // The weights stay those of the measured side with the floor: √(0.01² + 0.03²).
        assert!((m.measured_uncertainty - 0.01f64.hypot(0.03)).abs() < 1e-12);
        assert!((welch_dof(&[(0.05, 2.0), (0.05 / 3f64.sqrt(), 2.0)]) - 3.2).abs() < 1e-12);
        assert!((m.threshold - t_quantile(TWO_SIGMA, 3.2)).abs() < 1e-12);
        // 3.188 42: the root of F(t) = Φ(2) with F from a trapezoid integral of Student's
        // density at ν = 3.2 (2 · 10⁵ steps, bisection), computed independently of statrs.
        assert!((m.threshold - 3.188_42).abs() < 1e-4, "{}", m.threshold);
        // z = 0.10 / 0.0577 = 1.73: not significant; the 3 % floor alone (one replicate,
        // 44 against 40, u = √(0.01² + 0.0075² + 0.03²)) called the 10 % offset significant.
        assert!(!m.significant);
        let one = replicate_errors(&meas, &reps[1..2], 0.03);
        let o = mean_flow(&one);
        assert!(o.significant && o.model_se.is_none() && o.threshold == 2.0);
    }

    /// A quiet model (replicates 44.0, 44.1, 44.2) against a measured record of u_m = 0.01:
    /// σ = 0.0025 < u_m sets nothing on the measured side, u = √(0.01² + 0.0025²/3), ν is
    /// then (u²)² / ((0.0025²/3)²/2), large, and the 10 % offset is significant.
    #[test]
    fn a_quiet_model_flags_what_the_floor_would_hide_no_more() {
        let meas = flow(40.0, 0.4);
        let reps = [flow(44.0, 0.0), flow(44.1, 0.0), flow(44.2, 0.0)];
        let m = replicate_errors(&meas, &reps, 0.03)
            .into_iter()
            .find(|e| e.observable == "mean_flow")
            .unwrap();
        let se: f64 = 0.0025 / 3f64.sqrt();
        assert!((m.uncertainty - 0.01f64.hypot(se)).abs() < 1e-12);
        let nu = (0.01f64.powi(2) + se * se).powi(2) / (se.powi(4) / 2.0);
        assert!((m.threshold - t_quantile(TWO_SIGMA, nu)).abs() < 1e-9);
        assert!(m.threshold < 2.01 && m.significant);
        // The z threshold tends to 2 with the degrees of freedom.
        assert_eq!(z_threshold(f64::INFINITY), 2.0);
        assert!((z_threshold(1e6) - 2.0).abs() < 1e-5);
        // The two branches meet at LARGE_DOF.
        let below = t_quantile(TWO_SIGMA, LARGE_DOF);
        assert!(
            (z_threshold(LARGE_DOF * (1.0 + 1e-12)) - below).abs() < 1e-8,
            "{below}"
        );
        // ν = 3: t_{0.97725, 3} = 3.307 (the 2σ point of t, e.g. in the GUM, JCGM 100:2008,
        // Table G.2, k for p = 95.45 %, given to two decimals there: 3.31).
        assert!((z_threshold(3.0) - 3.31).abs() < 0.005);
    }

    /// `compare` end to end on a results directory: a measured record of a steady 40 kg/h
    /// against three stored replicates of steady 44, 42 and 46 kg/h (the numbers of
    /// [`replicates_give_the_mean_and_the_spread_of_the_prediction_interval`]); with the first
    /// replicate alone the 3 % floor makes its 10 % offset a failure.
    #[test]
    fn compare_takes_the_model_from_the_stored_replicates() {
        use crate::compare::{CompareOptions, compare};
        let text = crate::study::DEFAULT_STUDY.replace("seeds = [1]", "replicates = 3");
        let study = crate::study::parse_study(&text, "quick.toml").unwrap();
        let root = std::env::temp_dir().join(format!("feedtwin-cmp-reps-{}", std::process::id()));
        let reps: Vec<_> = study
            .scenarios(1)
            .into_iter()
            .filter(|s| s.name.starts_with("s96_r3_poor_rep"))
            .collect();
        let store = |s: &crate::feeder::Scenario, q: f64| {
            let dir = root.join(&s.name);
            std::fs::create_dir_all(&dir).unwrap();
            let mut ts = String::from("time_s,catch_mass_kg,tracer_fraction\n");
            for k in 0..=2000 {
                let t = 0.01 * k as f64;
                ts.push_str(&format!("{t},{},0\n", q * t / 3600.0));
            }
            std::fs::write(dir.join(crate::results::files::TIMESERIES), ts).unwrap();
            crate::compare::tests_support::store_summary(&root, s.clone(), "e");
        };
        let measured = crate::measurements::Measurement {
            name: "m".into(),
            csv: root.join("m.csv"),
            conditions: crate::measurements::Conditions {
                screw_rpm: 96.0,
                ratio: 3.0,
                material: "poor".into(),
                initial_fill_pct: 1.0,
                ..crate::compare::tests_support::cond()
            },
            series: crate::compare::tests_support::record(40.0, 0.0),
            noise_sd_kg: 0.0,
        };
        let opts = CompareOptions::default();
        store(&reps[0], 44.0);
        let one = compare(std::slice::from_ref(&measured), &root, &opts).unwrap();
        let m1 = mean_flow(&one.conditions[0].errors).clone();
        assert!((m1.error - 0.1).abs() < 1e-6 && m1.significant, "{m1:?}");
        assert!(
            one.where_it_fails[0].contains("offset"),
            "{:?}",
            one.where_it_fails
        );
        store(&reps[1], 42.0);
        store(&reps[2], 46.0);
        let three = compare(std::slice::from_ref(&measured), &root, &opts).unwrap();
        let c = &three.conditions[0];
        assert_eq!(c.seeds, [1, 2, 3]);
        assert_eq!(c.replicates.len(), 3);
        let m = mean_flow(&c.errors);
        assert!((m.model - 44.0).abs() < 1e-6, "{m:?}");
        assert!((m.model_sd.unwrap() - 0.05).abs() < 1e-6, "{m:?}");
        assert!(!m.significant, "{m:?}");
        assert!(
            three.where_it_fails[0].starts_with("nowhere beyond the uncertainties"),
            "{:?}",
            three.where_it_fails
        );
        assert!(crate::compare::table(&three).contains("mean of 3 replicates, seeds 1 2 3"));
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn observables_are_averaged_field_by_field() {
        let reps = [flow(42.0, 0.2), flow(46.0, 0.4)];
        let m = mean_observables(&reps);
        assert_eq!(m.mean_flow_kg_h, 44.0);
        assert!((m.mean_flow_se_kg_h - 0.3).abs() < 1e-12);
        assert_eq!(m.feed_factor.len(), reps[0].feed_factor.len());
    }
}
