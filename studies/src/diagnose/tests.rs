//! Attribution and verdict on made-up error vectors.

use super::*;
use crate::compare::{ConditionComparison, ObservableMisfit, Observables};
use crate::effects::Effect;
use refine::Z95;

fn obs() -> Observables {
    Observables {
        mean_flow_kg_h: 1.0,
        mean_flow_se_kg_h: 0.0,
        sd_flow_kg_h: 0.0,
        sd_flow_se_kg_h: 0.0,
        feed_factor: vec![],
        feed_factor_trend: f64::NAN,
        dominant: None,
        blade_freq_hz: 1.0,
        blade_amplitude_kg_h: 0.0,
        blade_amplitude_se_kg_h: 0.0,
        tracer_mean: None,
        flow_window_s: 0.1,
        startup_span_s: (0.0, 0.0),
    }
}

fn cmp(errors: &[f64]) -> Comparison {
    let errs = errors
        .iter()
        .enumerate()
        .map(|(k, &e)| ObservableMisfit {
            observable: format!("o{k}"),
            measured: 1.0,
            model: 1.0 + e,
            unit: "-".into(),
            error: e,
            uncertainty: 0.02,
            measured_uncertainty: 0.02,
            significant: e.abs() > 0.04,
            model_se: None,
            model_sd: None,
            threshold: 2.0,
        })
        .collect();
    Comparison {
        overall_error: 0.0,
        rms_error: 0.0,
        rms_z: 0.0,
        conditions: vec![ConditionComparison {
            name: "a".into(),
            scenario: "s".into(),
            replicates: vec!["s".into()],
            seeds: vec![1],
            conditions: crate::measurements::Conditions {
                screw_rpm: 1.0,
                ratio: 1.0,
                material: "m".into(),
                initial_fill_pct: 1.0,
                hopper_capacity_kg: 1.0,
                scale: crate::measurements::ScaleKind::Catch,
                noise_sd_kg: None,
                startup_s: None,
                agitator_blades: None,
                notes: String::new(),
            },
            measured: obs(),
            model: obs(),
            errors: errs,
            where_it_fails: vec![],
            error: 0.0,
        }],
        where_it_fails: vec![],
        measured_dir: String::new(),
        results_dir: String::new(),
    }
}

/// The comparison of a probe run at θp = θ0 + 0.2 along signature `s`: errors e0 + 0.2 s.
fn probe_run(e0: &[f64], s: &[f64]) -> Comparison {
    cmp(&e0
        .iter()
        .zip(s)
        .map(|(e, s)| e + 0.2 * s)
        .collect::<Vec<_>>())
}

#[test]
fn the_candidate_along_the_residual_explains_it_and_fits_its_strength() {
    // Residual = 0.6 × signature A (per unit strength [−0.5, 0.2, 0.1]); B is orthogonal-ish.
    let a = [-0.5, 0.2, 0.1];
    let e0: Vec<f64> = a.iter().map(|x| -0.6 * x).collect();
    let base = cmp(&e0);
    let probe = |s: &[f64]| probe_run(&e0, s);
    let b = [0.1, 0.3, -0.4];
    let probes = vec![
        (Effect::Rolling, 0.0, 0.2, probe(&b)),
        (Effect::Cohesion, 0.0, 0.2, probe(&a)),
    ];
    let (mut r, misfit, z2) = attribute(&base, &probes);
    assert!(misfit);
    assert_eq!(r[0].effect, "cohesion");
    assert!((r[0].strength - 0.6).abs() < 1e-9, "{:?}", r[0]);
    assert!(r[0].explained > 0.999);
    assert!(r[0].extrapolated);
    assert!(r[1].explained < 0.3, "{:?}", r[1]);
    let (v, f, _) = verdict(&mut r, misfit, z2);
    assert_eq!((v.as_str(), f.as_deref()), ("explained", Some("cohesion")));
}

#[test]
fn no_misfit_flags_nothing_and_an_unrelated_residual_is_unexplained() {
    let small = cmp(&[0.01, -0.01, 0.005]);
    let probes = vec![(Effect::Cohesion, 0.0, 0.2, cmp(&[0.11, -0.01, 0.005]))];
    let (mut r, misfit, z2) = attribute(&small, &probes);
    assert!(!misfit);
    let (v, f, m) = verdict(&mut r, misfit, z2);
    assert_eq!((v.as_str(), f), ("no-misfit", None));
    assert!(m.contains("no effect is flagged"), "{m}");
    // A residual the signature could only reduce with a negative γ: clamped at 0.
    let e0 = [-0.3, 0.0, 0.0];
    let probes = vec![(Effect::Cohesion, 0.0, 0.2, cmp(&[-0.4, 0.0, 0.0]))];
    let (mut r, misfit, z2) = attribute(&cmp(&e0), &probes);
    assert!(misfit);
    assert_eq!(r[0].strength, 0.0);
    assert_eq!(r[0].explained, 0.0);
    let (v, _, m) = verdict(&mut r, misfit, z2);
    assert_eq!(v, "unexplained");
    assert!(m.starts_with("no candidate explains the misfit"), "{m}");
}

/// A residual below the omnibus threshold (χ²₀ / n = 3.5 < 4) that lies along one
/// candidate's signature is still a significant misfit (Δχ² = 10.5 ≥ 9); along no
/// candidate it is not.
#[test]
fn a_residual_along_one_signature_is_found_below_the_omnibus_threshold() {
    let a = [-0.5, 0.2, 0.1];
    // χ²₀ = c² |a|² / u² = c² · 0.3 / 0.0004 = 10.5.
    let c = (10.5f64 * 0.0004 / 0.3).sqrt();
    let e0: Vec<f64> = a.iter().map(|x| -c * x).collect();
    let probe = |s: &[f64]| probe_run(&e0, s);
    let (mut r, misfit, z2) = attribute(&cmp(&e0), &[(Effect::Cohesion, 0.0, 0.2, probe(&a))]);
    assert!((z2 - 3.5).abs() < 1e-9, "{z2}");
    assert!(misfit);
    assert!((r[0].chi2_drop - 10.5).abs() < 1e-6, "{:?}", r[0]);
    let (_, f, _) = verdict(&mut r, misfit, z2);
    assert_eq!(f.as_deref(), Some("cohesion"));
    // The same residual against an orthogonal signature: nothing significant.
    let b = [0.1, 0.0, 0.5];
    let (mut r, misfit, z2) = attribute(&cmp(&e0), &[(Effect::Rolling, 0.0, 0.2, probe(&b))]);
    assert!(!misfit, "{:?}", r[0]);
    assert_eq!(verdict(&mut r, misfit, z2).1, None);
}

/// The errors of a saturating effect at strength θ against data made at θ*:
/// a (g(θ) − g(θ*)) with g(θ) = 1 − e^(−θ/τ), a = [−0.5, 0.2, 0.1], each observable
/// moved by `noise` (the model's scatter of that run) and with the model mean's standard
/// error `se` recorded.
fn saturating(t: f64, hidden: f64, tau: f64, noise: &[f64], se: Option<f64>) -> Comparison {
    let a = [-0.5, 0.2, 0.1];
    let g = |t: f64| 1.0 - (-t / tau).exp();
    let mut c = cmp(&a
        .iter()
        .zip(noise)
        .map(|(x, n)| x * (g(t) - g(hidden)) + n)
        .collect::<Vec<_>>());
    for e in &mut c.conditions[0].errors {
        e.model_se = se;
        if let Some(se) = se {
            e.uncertainty = (0.02f64.powi(2) + se * se).sqrt();
        }
    }
    c
}

/// Refines the one candidate of `base` and `probe` with runs made by `run`, at most `limit`;
/// returns it and the number of runs.
fn refined(
    base: &Comparison,
    probe: &Comparison,
    limit: usize,
    mut run: impl FnMut(f64) -> Comparison,
) -> (Ranked, usize) {
    let (mut r, misfit, z2) = attribute(base, &[(Effect::Cohesion, 0.0, 0.2, probe.clone())]);
    verdict(&mut r, misfit, z2);
    let mut r = r.remove(0);
    let mut made = Vec::new();
    let mut next = Some(round_sig(r.strength));
    while let Some(t) = next {
        made.push((t, run(t)));
        next = refine(
            &mut r,
            base,
            probe,
            &made,
            Effect::Cohesion.range(),
            limit,
            0.0,
        )
        .next;
    }
    (r, made.len())
}

/// A hidden strength well below the probe step of a saturating effect (θ* = 0.04 against
/// θₚ = 0.2, τ = 0.05): the chord slope (g(0.2) − g(0)) / 0.2 = 4.91 against g(θ*) = 0.551
/// puts the linear estimate at 0.112, 2.8 θ*, where the run removes far less χ² than the
/// chord predicts (the failing case). The refinement notices the non-linearity,
/// finds θ* from the runs (five of them: 0.112, 0.069, 0.0259, 0.0341, 0.0403), and its 95 %
/// interval holds it.
#[test]
fn refinement_finds_a_saturating_effect_well_below_the_probe_step() {
    let hidden = 0.04;
    let z = [0.0; 3];
    let base = saturating(0.0, hidden, 0.05, &z, None);
    let probe = saturating(0.2, hidden, 0.05, &z, None);
    let (r, runs) = refined(&base, &probe, 6, |t| saturating(t, hidden, 0.05, &z, None));
    let first = r.refinements[0].strength;
    assert!((first - 0.112).abs() < 0.001, "{first}");
    assert!(r.nonlinear, "{:?}", r.refinements);
    assert!(runs <= 5, "{runs} runs: {:?}", r.refinements);
    assert!(r.note.contains("converged"), "{}", r.note);
    assert!(
        (r.strength - hidden).abs() <= Z95 * r.uncertainty,
        "{} ± {} against {hidden}",
        r.strength,
        r.uncertainty
    );
    // Noise-free runs: the fit is close, and the stated error is the measured noise along the
    // signature (u = 0.02) over the local slope, not the chord's.
    assert!((r.strength - hidden).abs() < 0.004, "{}", r.strength);
    assert!(r.uncertainty < 0.01, "{}", r.uncertainty);
    assert!(r.explained > 0.99, "{}", r.explained);
}

/// The stated 95 % interval over noisy runs: every run (baseline, probe, refinements) carries
/// a model scatter of sd 0.02 per observable, which its replicates measured (model_se 0.02),
/// the effect saturates with τ = 0.1, and the hidden strength is drawn over 0.03..0.2. The interval must hold θ* in at least
/// 90 % of 200 draws (its nominal coverage is 95 %; 90 % is the acceptance of the
/// hidden-effect cases).
#[test]
fn the_stated_interval_holds_the_hidden_strength_over_noisy_runs() {
    let mut rng = crate::synthesize::Rng::new(7);
    let (mut hit, n, mut missed) = (0, 200, Vec::new());
    for _ in 0..n {
        let hidden = 0.03 + 0.17 * rng.uniform();
        let noisy = |t: f64, rng: &mut crate::synthesize::Rng| {
            let noise: Vec<f64> = (0..3).map(|_| 0.02 * rng.normal()).collect();
            saturating(t, hidden, 0.1, &noise, Some(0.02))
        };
        let base = noisy(0.0, &mut rng);
        let probe = noisy(0.2, &mut rng);
        let (r, runs) = refined(&base, &probe, 6, |t| noisy(t, &mut rng));
        if (r.strength - hidden).abs() <= Z95 * r.uncertainty {
            hit += 1;
        } else {
            missed.push(format!(
                "{hidden:.4}: {:.4} ± {:.4} in {runs} runs",
                r.strength, r.uncertainty
            ));
        }
    }
    let coverage = f64::from(hit) / f64::from(n);
    assert!(coverage >= 0.9, "coverage {coverage}: {missed:#?}");
}

/// Three candidates pass the linear gates; the verification runs decide: the one whose run
/// removed the most χ² is named (rolling here, although the linear fit ranked it last),
/// and when no run removes Δχ² ≥ 9 nothing is.
#[test]
fn verification_runs_decide_between_collinear_candidates() {
    let ranked = |effect: &str, explained: f64, drop: Option<f64>| Ranked {
        effect: effect.into(),
        explained,
        strength: 0.3,
        uncertainty: 0.05,
        unit: "-".into(),
        baseline_strength: 0.0,
        probe_strength: 0.3,
        extrapolated: false,
        predicted_error: 0.0,
        chi2_drop: drop.unwrap_or(20.0),
        best_run: None,
        flagged: effect == "cohesion",
        note: String::new(),
        refinements: drop
            .map(|d| Refinement {
                strength: 0.3,
                overall_error: 0.1,
                rms_z: 1.0,
                chi2_drop: d,
                next_strength: 0.3,
            })
            .into_iter()
            .collect(),
        nonlinear: false,
    };
    let mut r = vec![
        ranked("cohesion", 0.95, Some(-11.0)),
        ranked("wall_friction", 0.93, Some(12.0)),
        ranked("rolling", 0.88, Some(16.0)),
        ranked("capillary", 0.2, None),
    ];
    let (v, f, m) = choose_verified(&mut r, 4.0);
    assert_eq!((v.as_str(), f.as_deref()), ("explained", Some("rolling")));
    let order: Vec<&str> = r.iter().map(|r| r.effect.as_str()).collect();
    assert_eq!(order, ["rolling", "wall_friction", "cohesion", "capillary"]);
    assert!(r[0].flagged && r.iter().skip(1).all(|r| !r.flagged));
    assert!(m.contains("missing `rolling`"), "{m}");
    assert!(ambiguous(&r).is_empty(), "16 against 12: apart");
    r[1].chi2_drop = 14.5;
    assert_eq!(ambiguous(&r), ["wall_friction"]);
    let mut r = vec![
        ranked("cohesion", 0.95, Some(3.0)),
        ranked("rolling", 0.88, Some(5.0)),
    ];
    let (v, f, m) = choose_verified(&mut r, 4.0);
    assert_eq!((v.as_str(), f), ("unexplained", None));
    assert!(m.starts_with("no candidate explains the misfit"), "{m}");
    assert!(m.contains("Δχ² = 5.00") && m.contains("by rolling"), "{m}");
}

/// A one-observable comparison: error `e` of uncertainty `u` whose model mean has the standard
/// error `se` (None: one replicate).
fn one(e: f64, u: f64, se: Option<f64>) -> Comparison {
    let mut c = cmp(&[e]);
    let m = &mut c.conditions[0].errors[0];
    m.uncertainty = u;
    m.model_se = se;
    c
}

/// One observable, baseline error e₀ = 0.2 of uncertainty u = 0.05 of which the model mean's
/// standard error is σ₀ = 0.04 (so the measured part is u_m = 0.03), a probe at θₚ = 0.2 with
/// error 0.1 (signature s = −0.5 per unit) and σₚ = 0.02. The fit is Δθ = −e₀/s = 0.4, twice
/// the probe step dt = 0.2: θ̂ = θ₀ + dt · e₀ / (e₀ − eₚ), a linear extrapolation of the two
/// runs, whose variance is
/// (u_m² + σ₀² (1 − Δθ/dt)² + σₚ² (Δθ/dt)²) / s² = (0.0009 + 0.0016 + 4 · 0.0004) / 0.25
/// = 0.0164. Without replicates the standard error is u / |s| = 0.1.
#[test]
fn the_fitted_strength_carries_the_model_scatter_of_both_runs() {
    let probes = |se: Option<f64>| vec![(Effect::Cohesion, 0.0, 0.2, one(0.1, 0.05, se))];
    let (r, ..) = attribute(&one(0.2, 0.05, Some(0.04)), &probes(Some(0.02)));
    assert!((r[0].strength - 0.4).abs() < 1e-12, "{:?}", r[0]);
    assert!(
        (r[0].uncertainty - 0.0164f64.sqrt()).abs() < 1e-12,
        "{:?}",
        r[0]
    );
    // Either run with one replicate: its scatter is unknown, the floor in u stands for it.
    let (r, ..) = attribute(&one(0.2, 0.05, Some(0.04)), &probes(None));
    assert!((r[0].uncertainty - 0.1).abs() < 1e-12, "{:?}", r[0]);
    let (r, ..) = attribute(&one(0.2, 0.05, None), &probes(Some(0.02)));
    assert!((r[0].uncertainty - 0.1).abs() < 1e-12, "{:?}", r[0]);
    // Noise-free model means: only the measured part u_m = 0.03 is left, 0.03 / 0.5.
    let (r, ..) = attribute(&one(0.2, 0.03, Some(0.0)), &probes(Some(0.0)));
    assert!((r[0].uncertainty - 0.06).abs() < 1e-12, "{:?}", r[0]);
}

/// The propagation against finite differences of the fit itself, on three observables with
/// a separate fitted run (the verification run of [`refine`]): Δθ(x_m, x_r, x_0, x_p) with
/// e = x_r − x_m and s = (x_p − x_0)/dt, each input moved by ±h.
#[test]
fn the_propagated_error_matches_the_fit_s_numerical_derivatives() {
    let w = [
        1.0 / 0.02f64.powi(2),
        1.0 / 0.05f64.powi(2),
        1.0 / 0.03f64.powi(2),
    ];
    let (xm, xr, x0, xp) = (
        [1.0, 0.5, 0.2],
        [1.2, 0.45, 0.3],
        [1.25, 0.4, 0.28],
        [1.05, 0.47, 0.22],
    );
    let (um, sr, s0, sp) = (
        [0.01, 0.03, 0.02],
        [0.02, 0.01, 0.015],
        [0.01, 0.02, 0.01],
        [0.03, 0.01, 0.02],
    );
    let dt = 0.2;
    let delta = |xm: &[f64; 3], xr: &[f64; 3], x0: &[f64; 3], xp: &[f64; 3]| {
        let (mut num, mut den) = (0.0, 0.0);
        for k in 0..3 {
            let (e, s) = (xr[k] - xm[k], (xp[k] - x0[k]) / dt);
            num += w[k] * s * e;
            den += w[k] * s * s;
        }
        -num / den
    };
    let h = 1e-6;
    let mut var = 0.0;
    for k in 0..3 {
        for (which, sigma) in [(0, um[k]), (1, sr[k]), (2, s0[k]), (3, sp[k])] {
            let mut v = [xm, xr, x0, xp];
            v[which][k] += h;
            let up = delta(&v[0], &v[1], &v[2], &v[3]);
            v[which][k] -= 2.0 * h;
            let down = delta(&v[0], &v[1], &v[2], &v[3]);
            var += ((up - down) / (2.0 * h) * sigma).powi(2);
        }
    }
    let e: Vec<f64> = (0..3).map(|k| xr[k] - xm[k]).collect();
    let s: Vec<f64> = (0..3).map(|k| (xp[k] - x0[k]) / dt).collect();
    let um2: Vec<f64> = um.iter().map(|u| u * u).collect();
    let got = propagated_sigma(
        &w,
        &s,
        &e,
        &um2,
        dt,
        &RunErrors {
            run: Some(&sr),
            base: &s0,
            probe: &sp,
        },
    );
    assert!(
        (got - var.sqrt()).abs() < 1e-6 * var.sqrt(),
        "{got} against {}",
        var.sqrt()
    );
}

#[test]
fn replicates_extend_the_study_s_first_seed() {
    let mut st = crate::study::default_study();
    st.seeds = vec![7, 3];
    assert_eq!(with_replicates(st.clone(), 1).seeds, [7]);
    assert_eq!(with_replicates(st.clone(), 0).seeds, [7]);
    assert_eq!(with_replicates(st, 3).seeds, [7, 8, 9]);
}

/// The error vectors of the two comparisons of a pair of candidates at one point, from their
/// predicted changes (relative, per observable `o0`, `o1`, ...) and the noise of a record
/// there: b's run against a's record gives the error Δb − Δa, and the reverse Δa − Δb.
fn pair(da: &[f64], db: &[f64], noise: &[f64]) -> Vec<(String, f64)> {
    let v = |x: &[f64], y: &[f64]| -> Vec<(String, f64, f64)> {
        x.iter()
            .zip(y)
            .zip(noise)
            .enumerate()
            .map(|(k, ((x, y), u))| (format!("o{k}"), y - x, *u))
            .collect()
    };
    propose::pair_separation(&v(da, db), &v(db, da))
}

fn separation_at(change: &str, pairs: &[Vec<(String, f64)>]) -> propose::PointSeparation {
    let (separation, z) = propose::point_score(pairs);
    let (observable, zmax) = propose::chi2_of(&z).1.unwrap();
    propose::PointSeparation {
        point: crate::study::Point {
            screw_rpm: 243.0,
            ratio: 10.0,
            material: "m".into(),
            fill_pct: None,
        },
        change: change.into(),
        particles: 1000,
        separation,
        observable,
        z: zmax,
        observables: z,
        study_file: String::new(),
    }
}

/// Two candidates that both lower the flow: at the fill point their predicted changes differ
/// in the feed factor (o1) by 0.10 against a noise of 0.02 (z 5), elsewhere they are nearly
/// the same. The fill point ranks first, with Δχ² = 25 + 0.25 + 0 and o1 as its observable.
#[test]
fn the_point_where_the_candidates_differ_most_against_the_noise_ranks_first() {
    let noise = [0.02, 0.02, 0.05];
    let fill = pair(&[-0.30, -0.20, 0.0], &[-0.31, -0.30, 0.0], &noise);
    let speed = pair(&[-0.30, -0.25, 0.1], &[-0.32, -0.26, 0.05], &noise);
    let ratio = pair(&[-0.2, -0.2, 0.0], &[-0.2, -0.2, 0.0], &noise);
    let mut pts = vec![
        separation_at("speed", &[speed]),
        separation_at("ratio", &[ratio]),
        separation_at("fill", &[fill]),
    ];
    propose::rank(&mut pts);
    let order: Vec<&str> = pts.iter().map(|p| p.change.as_str()).collect();
    assert_eq!(order, ["fill", "speed", "ratio"]);
    assert!((pts[0].separation - 25.25).abs() < 1e-9, "{:?}", pts[0]);
    assert_eq!(pts[0].observable, "o1");
    assert!((pts[0].z - 5.0).abs() < 1e-9);
    // Speed: z 1, 0.5, 1: Δχ² 2.25; ratio: nothing.
    assert!((pts[1].separation - 2.25).abs() < 1e-9, "{:?}", pts[1]);
    assert_eq!(pts[2].separation, 0.0);
}

/// The smaller z of the two directions counts (a record from either candidate must show it);
/// an observable one direction lacks or cannot weigh is left out.
#[test]
fn a_pair_s_separation_holds_whichever_candidate_is_true() {
    let ab = vec![
        ("o0".to_string(), 0.10, 0.02),
        ("o1".to_string(), -0.06, 0.02),
        ("o2".to_string(), 0.5, 0.0),
    ];
    let ba = vec![
        ("o0".to_string(), -0.09, 0.03),
        ("o2".to_string(), -0.5, 0.1),
    ];
    let z = propose::pair_separation(&ab, &ba);
    assert_eq!(z.len(), 1, "{z:?}");
    assert_eq!(z[0].0, "o0");
    assert!((z[0].1 - 3.0).abs() < 1e-9, "min(5, 3): {z:?}");
}

/// With three tied candidates a point counts only as far as it separates the pair it sets
/// apart least: here a and c differ (z 4) but a and b do not (z 0.5), so the point adds
/// Δχ² 0.25, and that pair's observable is reported.
#[test]
fn with_three_tied_candidates_the_pair_set_apart_least_decides() {
    let noise = [0.02, 0.02];
    let (a, b, c) = ([-0.3, -0.2], [-0.3, -0.21], [-0.38, -0.2]);
    let pairs = [
        pair(&a, &b, &noise),
        pair(&a, &c, &noise),
        pair(&b, &c, &noise),
    ];
    let p = separation_at("fill", &pairs);
    assert!((p.separation - 0.25).abs() < 1e-9, "{p:?}");
    assert_eq!(p.observable, "o1");
    assert!((pairs[1].iter().map(|x| x.1 * x.1).sum::<f64>() - 16.0).abs() < 1e-9);
}

/// The candidate points of a one-point study: its fill doubled, speed halved and ratio
/// halved, each written as a study of that point alone that parses with the other tables
/// unchanged; a point the design already has is left out.
#[test]
fn candidate_points_change_one_factor_of_the_design_s_first_point() {
    let text = "[study]\nname = \"t\"\nseeds = [1]\n\n[design]\nkind = \"points\"\npoints = [{ screw_rpm = 243, ratio = 10, material = \"m\" }]\n\n[materials.m]\nrolling_friction = 0.0\n\n[fidelity]\npreset = \"quick\"\nfill_pct = 0.6\n";
    let base = parse_study(text, "t.toml").unwrap();
    let pts = propose::candidate_points(&base);
    let got: Vec<(f64, f64, Option<f64>)> = pts
        .iter()
        .map(|(p, _)| (p.screw_rpm, p.ratio, p.fill_pct))
        .collect();
    assert_eq!(
        got,
        [
            (243.0, 10.0, Some(1.2)),
            (122.0, 10.0, None),
            (243.0, 5.0, None)
        ]
    );
    assert_eq!(pts[0].1, "fill level 0.6 -> 1.2 %");
    let at = propose::with_points(text, std::slice::from_ref(&pts[0].0));
    let st = parse_study(&at, "p.toml").unwrap();
    assert_eq!(st.points, [pts[0].0.clone()]);
    assert_eq!(st.materials, base.materials);
    assert_eq!(st.scenarios(1)[0].fidelity.fill_pct, 1.2);
    assert!(
        at.contains("[materials.m]\nrolling_friction = 0.0\n"),
        "{at}"
    );
    // The design plus the fill point: a two-point study; its candidate points skip the ones
    // it already holds.
    let both = propose::with_points(text, &[base.points[0].clone(), pts[0].0.clone()]);
    let st2 = parse_study(&both, "b.toml").unwrap();
    assert_eq!(st2.points.len(), 2);
    let half = propose::with_points(text, &[base.points[0].clone(), pts[1].0.clone()]);
    let st3 = parse_study(&half, "h.toml").unwrap();
    let again: Vec<f64> = propose::candidate_points(&st3)
        .iter()
        .map(|(p, _)| p.screw_rpm)
        .collect();
    assert_eq!(again, [243.0, 243.0], "the halved speed is in the design");
}

/// The difference of two runs' χ² scatters with the measurement through the difference of
/// their errors, var 4 Σ (z_a − z_b)² M, and with each run's own scatter, var Σ (4 z² C +
/// 2 C²); the tie margin is the larger of Δχ² 2 and twice its sd.
#[test]
fn the_tie_margin_widens_with_the_record_s_noise_and_the_runs_scatter() {
    let run = |z: Vec<f64>, c: f64, m: f64| fit::BestRun {
        model_share: vec![c; z.len()],
        measured_share: vec![m; z.len()],
        z,
    };
    // The same errors: the measurement cancels; each run adds 4·1·0.5 + 2·0.25 = 2.5 per
    // observable, so var = 2 × 2 × 2.5 = 10.
    let a = run(vec![1.0, -1.0], 0.5, 0.5);
    let sd = refine::chi2_difference_sd(Some(&a), Some(&a));
    assert!((sd - 10f64.sqrt()).abs() < 1e-12, "{sd}");
    // Errors apart by 2 and 1 with no run scatter: var = 4 (4 + 1) · 0.5 = 10.
    let (b, c) = (run(vec![2.0, 0.0], 0.0, 0.5), run(vec![0.0, 1.0], 0.0, 0.5));
    let sd = refine::chi2_difference_sd(Some(&b), Some(&c));
    assert!((sd - 10f64.sqrt()).abs() < 1e-12, "{sd}");
    // Without a best run only the other's own scatter counts.
    assert_eq!(refine::chi2_difference_sd(Some(&b), None), 0.0);
    let r = |best_run: Option<fit::BestRun>| Ranked {
        effect: "x".into(),
        explained: 0.9,
        strength: 0.1,
        uncertainty: 0.01,
        unit: "-".into(),
        baseline_strength: 0.0,
        probe_strength: 0.2,
        extrapolated: false,
        predicted_error: 0.0,
        chi2_drop: 50.0,
        best_run,
        flagged: false,
        note: String::new(),
        refinements: vec![],
        nonlinear: false,
    };
    assert_eq!(margin(&r(None), &r(None)), AMBIGUOUS_CHI2);
    let m = margin(&r(Some(a.clone())), &r(Some(a)));
    assert!((m - 2.0 * 10f64.sqrt()).abs() < 1e-12, "{m}");
    // A small scatter leaves the Δχ² 2 floor.
    let tiny = run(vec![0.1, 0.0], 0.01, 0.01);
    assert_eq!(
        margin(&r(Some(tiny.clone())), &r(Some(tiny))),
        AMBIGUOUS_CHI2
    );
}

/// Two verified candidates whose best runs differ by less than the margin: the verdict is
/// `unidentifiable`, nothing is flagged, and the message names both.
#[test]
fn candidates_tied_within_the_margin_are_unidentifiable() {
    let ranked = |effect: &str, drop: f64, z: Vec<f64>| Ranked {
        effect: effect.into(),
        explained: 0.9,
        strength: 0.3,
        uncertainty: 0.05,
        unit: "-".into(),
        baseline_strength: 0.0,
        probe_strength: 0.3,
        extrapolated: false,
        predicted_error: 0.0,
        chi2_drop: drop,
        best_run: Some(fit::BestRun {
            model_share: vec![0.3; z.len()],
            measured_share: vec![0.7; z.len()],
            z,
        }),
        flagged: false,
        note: String::new(),
        refinements: vec![Refinement {
            strength: 0.3,
            overall_error: 0.1,
            rms_z: 1.0,
            chi2_drop: drop,
            next_strength: 0.3,
        }],
        nonlinear: false,
    };
    // 90.7 against 84.1, best runs with nearly the same small errors: the margin is about 2
    // (2.09: the runs' own scatter), and they are apart.
    let small = || vec![0.05, -0.05, 0.0];
    let mut r = vec![
        ranked("cohesion", 84.1, small()),
        ranked("wall_friction", 90.7, small()),
    ];
    choose_verified(&mut r, 20.0);
    assert!(ambiguous(&r).is_empty());
    // The same difference where the runs' errors differ by 2 and 1.5 standard errors: the
    // record's noise alone moves the difference by sd √(4 · 6.25 · 0.7) = 4.2, so they tie.
    let mut r = vec![
        ranked("cohesion", 84.1, vec![2.0, 0.5, 0.0]),
        ranked("wall_friction", 90.7, vec![0.0, -1.0, 0.0]),
    ];
    choose_verified(&mut r, 20.0);
    let tied = ambiguous(&r);
    assert_eq!(tied, ["cohesion"]);
    let (v, f, m) = unidentifiable(&mut r, &tied);
    assert_eq!((v.as_str(), f), ("unidentifiable", None));
    assert!(r.iter().all(|r| !r.flagged));
    assert!(
        m.contains("cannot tell `wall_friction`") && m.contains("from `cohesion`"),
        "{m}"
    );
}

/// One run's scatter per observable: its replicates' standard error where known, else the
/// model side of its comparison's uncertainty, √(u² − u_measured² + floor²).
#[test]
fn a_single_run_scatters_by_the_model_side_of_its_uncertainty() {
    let mut c = cmp(&[0.1, 0.2]);
    c.conditions[0].errors[0].uncertainty = 0.05;
    c.conditions[0].errors[0].measured_uncertainty = 0.04;
    c.conditions[0].errors[1].model_se = Some(0.02);
    let names = c.error_vector();
    let mut with_missing = names.clone();
    with_missing.push(("a/absent".into(), 0.0, 1.0));
    let s = fit::run_scatter(&with_missing, &c, 0.03);
    assert!((s[0] - 0.0018f64.sqrt()).abs() < 1e-12, "{s:?}");
    assert_eq!(s[1], 0.02);
    assert_eq!(s[2], 0.03);
}
