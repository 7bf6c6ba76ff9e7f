//! Which physical effect is the model missing? Candidate effects (cohesion, rolling
//! resistance, particle–wall friction, and plugin-declared effects) are each switched on at a
//! probe strength in a sensitivity run; the change of the comparison's error vector per unit
//! strength is the effect's signature; the baseline residual is attributed to each candidate
//! by a one-parameter weighted least-squares fit along its signature; candidates are ranked by
//! the share of the residual's χ² each removes, with the fitted strength and its standard
//! error, and the verdict is "no candidate explains the misfit" when the best removes too
//! little.
//!
//! Method (one-at-a-time local sensitivity analysis, Saltelli et al. 2008, *Global Sensitivity
//! Analysis: The Primer*, ch. 1; residual attribution by linearised weighted least squares,
//! Bevington & Robinson 2003, *Data Reduction and Error Analysis*, ch. 6-8):
//!
//! | symbol | meaning |
//! |---|---|
//! | e₀ | signed relative errors of the baseline model against the measurement (compare) |
//! | u | their uncertainties; weights w = 1 / u² |
//! | θ₀, θₚ | the effect's strength in the baseline and in the probe run |
//! | s = (e(θₚ) − e₀) / (θₚ − θ₀) | the signature |
//! | Δθ = −Σ w s e₀ / Σ w s² | the fitted change of strength (clamped to the allowed range) |
//! | χ²₀ = Σ w e₀², χ² = Σ w (e₀ + s Δθ)² | misfit before and after |
//! | explained = 1 − χ² / χ²₀ | share of the residual the effect explains |
//! | σ_θ = √(1 / Σ w s²) · max(1, √(χ² / (n − 1))) | standard error (Birge-ratio scaled) |
//!
//! The misfit is significant when χ²₀ / n > [`MISFIT_Z2`] (the omnibus test), or when the
//! best candidate alone removes Δχ² = χ²₀ − χ² ≥ [`TARGETED_CHI2`] (a one-parameter
//! likelihood-ratio test, Bevington & Robinson ch. 11: against a named alternative it has far
//! more power than the omnibus test, which spreads its threshold over every observable;
//! at 3σ its false-alarm rate is 0.27 % per candidate, about 1 % over three or four);
//! otherwise nothing is flagged. An effect is named only when it explains at least
//! [`EXPLAINED_MIN`] and its strength change is at least [`STRENGTH_Z`] standard errors from
//! zero.
//!
//! The one-probe fit is linear. Two things can fool it: candidates whose signatures are nearly
//! collinear (cohesion, wall friction and rolling resistance all lower the flow), and effects
//! that saturate (cohesion does), which it overestimates. With `--refine N` (three by
//! default) every candidate that passed the gates is therefore refined to its own best
//! strength by up to N real runs ([`refine`]: a Brent-style root search on the runs'
//! projected residual, in log strength, with a second run near the root where the first
//! showed the response is not linear), the candidates' runs of one round side by side; the
//! candidate whose best run removes the most χ² is named if that Δχ² is at least
//! [`TARGETED_CHI2`] ([`choose_verified`]); otherwise no candidate explains the misfit. A
//! candidate whose predicted best falls more than [`AMBIGUOUS_CHI2`] short of another's
//! achieved Δχ² stops early (one whose response is not linear only after its second run). The explained share is that of the best real run, and the
//! stated standard error includes the measured noise, the model's scatter and the
//! linearisation ([`refine`]); the 95 % interval is ±[`refine::Z95`] of it.
//!
//! When the data cannot tell, no effect is named: when another verified candidate's best run
//! removes χ² within [`margin`] of the best one's (Δχ² [`AMBIGUOUS_CHI2`], or [`TIE_Z`]
//! standard deviations of the difference of the two runs' χ², from the record's noise and the
//! runs' scatter between realisations of the model, when that is larger), the verdict is `unidentifiable`, and with [`DiagnoseOptions::propose`]
//! the tied candidates are run at their fitted strengths at three other operating points (the
//! design's first point with its fill doubled, its screw speed halved, its ratio halved), and
//! the point and observable where their predictions differ most relative to the noise of a
//! record there are proposed, with the study files and command lines that make the
//! measurement and diagnose again ([`propose`]). A tie costs those runs (one per candidate
//! and point); a named effect costs none of them. Where nothing is significant (`no-misfit`,
//! as hidden rolling resistance over starved screws leaves it) nothing is proposed: with no
//! fitted strengths there is no pair of predictions to separate, and a proposal would have to
//! run every candidate at a guessed strength and the baseline at every point (twelve runs
//! for three candidates, more than the diagnosis itself) on every control, whose data match
//! the model as they should.
//!
//! With `--replicates R` every run is R runs of different seeds ([`with_replicates`]), all
//! through the study runner at once. The comparisons then take the model's value as the
//! replicates' mean with its measured scatter ([`crate::compare`]), and the standard error of
//! a fitted strength propagates the standard errors of the baseline's, the probe's and the
//! verification run's means through the fit with the measurement's uncertainty
//! ([`fit::propagated_sigma`]) in place of √(1 / Σ w s²), still Birge-ratio scaled.

mod fit;
pub mod propose;
pub mod refine;
mod runs;
#[cfg(test)]
mod tests;
mod verdict;

use crate::effects::Effect;
pub use fit::{Ranked, Refinement, RunErrors, attribute, propagated_sigma};
pub use propose::{Proposal, proposal_table};
pub use refine::{Step, refine, round_sig};
pub use runs::{Run, run_local, run_quiet, run_round};
pub use verdict::{ambiguous, choose_verified, margin, unidentifiable, verdict};

use crate::compare::{self, CompareOptions, Comparison};
use crate::effects::fmt_value;
use crate::measurements::Measurement;
use crate::study::{Study, parse_study};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use verdict::{named, passes_gates};

/// Misfit threshold: mean squared error in units of its uncertainty (rms z > 2).
pub const MISFIT_Z2: f64 = 4.0;
/// Δχ² one candidate must remove for a significant misfit along it (3σ for one parameter).
pub const TARGETED_CHI2: f64 = 9.0;
/// Verified candidates whose runs remove within this much χ² of the best one's are reported
/// as alternatives the data cannot tell apart (same number of parameters, so Δχ² is ΔAIC;
/// Burnham & Anderson 2002, *Model Selection and Multimodel Inference*, §2.6: below 2 both
/// models have substantial support), or within [`TIE_Z`] standard deviations of the
/// difference of their runs' χ² when that is larger ([`margin`]).
pub const AMBIGUOUS_CHI2: f64 = 2.0;
/// Standard deviations of the difference of two runs' χ² (between realisations of the model)
/// within which their candidates count as tied: the 2σ of every other significance here.
pub const TIE_Z: f64 = 2.0;
/// Smallest share of the residual χ² an effect must remove to be named.
pub const EXPLAINED_MIN: f64 = 0.6;
/// Smallest |Δθ| / σ_θ for a named effect.
pub const STRENGTH_Z: f64 = 2.0;

/// How to diagnose.
#[derive(Debug, Clone, PartialEq)]
pub struct DiagnoseOptions {
    /// Directory of the baseline and sensitivity runs (reused when finished).
    pub work_dir: PathBuf,
    /// Worker threads in total (0 = all cores).
    pub jobs: usize,
    /// Comparison options.
    pub compare: CompareOptions,
    /// Effects declared by loaded plugins ([`Effect::from_plugin`]), probed like the built-in
    /// candidates.
    pub plugin_effects: Vec<Effect>,
    /// One line on stderr per finished run.
    pub progress: bool,
    /// Refinement runs per candidate: every candidate that passed the gates is refined to its
    /// own best strength by at most this many runs ([`refine`]) and the best real run is named
    /// ([`choose_verified`]); 0 keeps the one-probe linear fit.
    pub refine: usize,
    /// Replicates of every run (baseline, sensitivity, verification): each is its study with
    /// the seeds of [`with_replicates`]; 0 counts as 1. With two or more the comparisons
    /// measure the model's scatter and the fitted strengths' standard errors include it.
    pub replicates: usize,
    /// When the verdict is `unidentifiable`, run the tied candidates at a few other operating
    /// points and propose the measurement that would separate them ([`propose`]).
    pub propose: bool,
    /// Run every round as a Slurm job array ([`crate::slurm::run_batch`], its files in
    /// `WORK/slurm/`) instead of on this machine's pool.
    pub slurm: Option<crate::slurm::BatchSlurm>,
}

/// `study` with `r` replicate seeds: its first seed s and s + 1, ..., s + r − 1 (one run, the
/// study's first seed, for `r` ≤ 1). The replicate with the first seed is the run a
/// diagnosis with fewer replicates made, so more replicates reuse it.
pub fn with_replicates(mut study: Study, r: usize) -> Study {
    let s0 = study.seeds.first().copied().unwrap_or(1);
    study.seeds = (0..r.max(1) as u64).map(|k| s0 + k).collect();
    study
}

/// The diagnosis (`diagnosis.json`, `--json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Diagnosis {
    /// `explained` (an effect explains the misfit), `unexplained` (none does), `unidentifiable`
    /// (two or more candidates' runs explain it alike, [`margin`]: none is named, and
    /// `proposal` says which measurement would tell them apart) or `no-misfit` (the baseline
    /// matches the measurement within its uncertainty; nothing to explain).
    pub verdict: String,
    /// The named effect, if any.
    pub flagged: Option<String>,
    /// Other candidates whose verification runs explain the misfit as well as the best one's,
    /// `ranking[0]` (within [`margin`]): these data cannot tell them apart, and the verdict is
    /// `unidentifiable`.
    #[serde(default)]
    pub alternatives: Vec<String>,
    /// Candidates, best first.
    pub ranking: Vec<Ranked>,
    /// The baseline's overall error (`Comparison::overall_error`, weighted).
    pub baseline_error: f64,
    /// The baseline's unweighted rms error (`Comparison::rms_error`).
    #[serde(default)]
    pub baseline_rms_error: f64,
    /// The baseline's rms error in units of the uncertainties.
    pub baseline_rms_z: f64,
    /// Whether the baseline misfit is significant.
    pub misfit: bool,
    /// The conclusion in words.
    pub message: String,
    /// Where the baseline fails, from the comparison.
    pub where_it_fails: Vec<String>,
    /// With `unidentifiable`: the operating points where the tied candidates were run, ranked
    /// by how far a record there would set them apart, and the commands that make it.
    #[serde(default)]
    pub proposal: Option<Proposal>,
}

/// Work directory name of a sensitivity run.
pub fn probe_dir(work: &Path, effect: &Effect, strength: f64) -> PathBuf {
    work.join(format!("{}_{}", effect.name(), fmt_value(strength)))
}

/// The whole diagnosis: baseline and sensitivity runs (reused when finished), comparisons,
/// attribution and verdict.
pub fn diagnose(
    measured: &[Measurement],
    study_text: &str,
    study_file: &str,
    opts: &DiagnoseOptions,
) -> crate::Result<(Diagnosis, Comparison)> {
    let base = parse_study(study_text, study_file)?;
    let reps = |st: Study| with_replicates(st, opts.replicates);
    let run_of = |(st, text): (Study, String), dir: PathBuf| Run {
        study: reps(st),
        text,
        file: study_file.to_string(),
        dir,
    };
    let mut runs = vec![run_of(
        (base.clone(), study_text.to_string()),
        opts.work_dir.join("baseline"),
    )];
    let mut probes = Vec::new();
    let scale = base.fidelity.cohesion_scale();
    for e in Effect::candidates()
        .into_iter()
        .chain(opts.plugin_effects.iter().cloned())
        .map(|e| e.at_cohesion_scale(scale))
    {
        let t0 = e.strength_in(&base);
        let (_, hi) = e.range();
        let tp = (t0 + e.probe_step()).min(hi);
        let s = e.apply_with_text(study_text, study_file, &base, tp)?;
        runs.push(run_of(s, probe_dir(&opts.work_dir, &e, tp)));
        probes.push((e, t0, tp));
    }
    run_round(&runs, opts, "probes")?;
    let cmp0 = compare::compare(measured, &runs[0].dir, &opts.compare)?;
    let mut cmps = Vec::new();
    for ((e, t0, tp), r) in probes.into_iter().zip(runs.iter().skip(1)) {
        cmps.push((
            e,
            t0,
            tp,
            compare::compare(measured, &r.dir, &opts.compare)?,
        ));
    }
    let (mut ranking, misfit, z2) = attribute(&cmp0, &cmps);
    let (mut verdict, mut flagged, mut message) = verdict(&mut ranking, misfit, z2);
    let mut alternatives = Vec::new();
    let mut proposal = None;
    if misfit && opts.refine > 0 && ranking.iter().any(passes_gates) {
        let effect_of = |r: &Ranked| {
            cmps.iter()
                .find(|c| c.0.name() == r.effect)
                .expect("a ranked effect was probed")
        };
        // Every candidate that passed the linear gates is refined on its own real runs, the
        // runs of one round side by side. Nearly collinear signatures (cohesion, wall friction
        // and rolling all lower the flow) are told apart here, not by the linear fit.
        let gated: Vec<usize> = (0..ranking.len())
            .filter(|&k| passes_gates(&ranking[k]))
            .collect();
        let mut made: Vec<Vec<(f64, Comparison)>> = vec![Vec::new(); gated.len()];
        let mut next: Vec<Option<f64>> = gated
            .iter()
            .map(|&k| Some(round_sig(ranking[k].strength)))
            .collect();
        for round in 1..=opts.refine {
            let todo: Vec<(usize, f64)> = next
                .iter()
                .enumerate()
                .filter_map(|(i, t)| t.map(|t| (i, t)))
                .collect();
            if todo.is_empty() {
                break;
            }
            let runs: Vec<Run> = todo
                .iter()
                .map(|&(i, t)| {
                    let (e, ..) = effect_of(&ranking[gated[i]]);
                    let st = e.apply_with_text(study_text, study_file, &base, t)?;
                    Ok(run_of(st, probe_dir(&opts.work_dir, e, t)))
                })
                .collect::<crate::Result<_>>()?;
            run_round(&runs, opts, &format!("refine-{round}"))?;
            let mut predicted = vec![f64::INFINITY; gated.len()];
            for (&(i, t), r) in todo.iter().zip(&runs) {
                let (e, _, _, probe) = effect_of(&ranking[gated[i]]);
                made[i].push((t, compare::compare(measured, &r.dir, &opts.compare)?));
                let step = refine(
                    &mut ranking[gated[i]],
                    &cmp0,
                    probe,
                    &made[i],
                    e.range(),
                    opts.refine,
                    opts.compare.model_scatter,
                );
                next[i] = step.next;
                predicted[i] = step.predicted_drop;
            }
            // A candidate whose predicted best cannot come near another's achieved Δχ²
            // cannot win: its further runs would decide nothing.
            let achieved = gated
                .iter()
                .map(|&k| ranking[k].chi2_drop)
                .fold(f64::NEG_INFINITY, f64::max);
            // One whose response is not linear is judged only after its second run: its
            // interpolated prediction rests on a slope not yet trusted.
            for (i, n) in next.iter_mut().enumerate() {
                let r = &ranking[gated[i]];
                let untrusted = r.nonlinear && r.refinements.len() < 2;
                if n.is_some() && !untrusted && predicted[i] < achieved - AMBIGUOUS_CHI2 {
                    *n = None;
                    let r = &mut ranking[gated[i]];
                    r.note.push_str(&format!(
                        "; stopped: its predicted best Δχ² {:.1} is below another candidate's {achieved:.1}",
                        predicted[i]
                    ));
                }
            }
        }
        (verdict, flagged, message) = choose_verified(&mut ranking, z2);
        if let Some(b) = ranking.first().filter(|b| b.flagged) {
            message = named(b);
        }
        alternatives = ambiguous(&ranking);
        if !alternatives.is_empty() {
            (verdict, flagged, message) = unidentifiable(&mut ranking, &alternatives);
            if opts.propose {
                let tied: Vec<(Effect, f64)> = ranking
                    .iter()
                    .filter(|r| r.effect == ranking[0].effect || alternatives.contains(&r.effect))
                    .map(|r| (effect_of(r).0.clone(), round_sig(r.strength)))
                    .collect();
                let setting = propose::Setting {
                    measured,
                    text: study_text,
                    base: &base,
                    opts,
                };
                let p = propose::propose(&setting, &tied)?;
                message.push_str(&match p.points.first() {
                    Some(b) if p.separates => format!(
                        "; a record at {} would set them apart by Δχ² {:.1} (most in {}, z {:.1}): see the proposal",
                        b.change, b.separation, b.observable, b.z
                    ),
                    Some(b) => format!(
                        "; none of the proposed points would set them apart (best: {}, Δχ² {:.2} < {AMBIGUOUS_CHI2}): longer records or replicates would",
                        b.change, b.separation
                    ),
                    None => "; no proposed point could be run".into(),
                });
                proposal = Some(p);
            }
        }
    }
    Ok((
        Diagnosis {
            verdict,
            flagged,
            alternatives,
            ranking,
            baseline_error: cmp0.overall_error,
            baseline_rms_error: cmp0.rms_error,
            baseline_rms_z: cmp0.rms_z,
            misfit,
            message,
            where_it_fails: cmp0.where_it_fails.clone(),
            proposal,
        },
        cmp0,
    ))
}

/// The diagnosis as text.
pub fn table(d: &Diagnosis) -> String {
    let mut s = format!(
        "baseline overall_error {:.4} (weighted; unweighted rms {:.4}, rms z {:.2})\n",
        d.baseline_error, d.baseline_rms_error, d.baseline_rms_z
    );
    s.push_str(&format!(
        "{:<4} {:<14} {:>9} {:>10} {:>10} {:<5} {}\n",
        "rank", "effect", "explained", "strength", "±", "unit", "note"
    ));
    for (i, r) in d.ranking.iter().enumerate() {
        s.push_str(&format!(
            "{:<4} {:<14} {:>8.1}% {:>10.4} {:>10.4} {:<5} {}{}\n",
            i + 1,
            r.effect,
            100.0 * r.explained,
            r.strength,
            r.uncertainty,
            r.unit,
            r.note,
            if r.extrapolated {
                " (extrapolated beyond the probe)"
            } else {
                ""
            }
        ));
    }
    s.push_str(&format!("verdict: {} - {}\n", d.verdict, d.message));
    if let Some(p) = &d.proposal {
        s.push_str(&proposal_table(p));
    }
    s
}
