//! The verdict: which candidate is named as the missing effect, or why none is, and the
//! sentences that say so.

use super::fit::Ranked;
use super::refine::Z95;
use super::{AMBIGUOUS_CHI2, EXPLAINED_MIN, STRENGTH_Z, TARGETED_CHI2, TIE_Z};

/// The linear fit's gates for naming a candidate: it explains enough of the residual, at a
/// strength far enough from the baseline's.
pub(super) fn passes_gates(r: &Ranked) -> bool {
    r.explained >= EXPLAINED_MIN
        && (r.strength - r.baseline_strength).abs() / r.uncertainty >= STRENGTH_Z
}

/// After the refinement runs of each gated candidate ([`super::refine::refine`]): puts the
/// verified candidates first, by the χ² their best runs removed, and names the best if that is
/// significant (Δχ² ≥ [`TARGETED_CHI2`]); otherwise no candidate explains the misfit.
pub fn choose_verified(ranking: &mut [Ranked], z2: f64) -> (String, Option<String>, String) {
    ranking.sort_by(|a, b| {
        let key = |r: &Ranked| (!r.refinements.is_empty(), r.chi2_drop);
        let (ka, kb) = (key(a), key(b));
        kb.0.cmp(&ka.0).then(kb.1.total_cmp(&ka.1))
    });
    for r in ranking.iter_mut() {
        r.flagged = false;
    }
    match ranking.first_mut().filter(|b| !b.refinements.is_empty()) {
        Some(b) if b.chi2_drop >= TARGETED_CHI2 => name(b),
        best => (
            "unexplained".into(),
            None,
            format!(
                "no candidate explains the misfit (rms z = {:.2}): a run at each fitted strength removes at most Δχ² = {:.2} (< {TARGETED_CHI2}){}",
                z2.sqrt(),
                best.as_ref().map_or(0.0, |b| b.chi2_drop),
                best.as_ref()
                    .map_or(String::new(), |b| format!(", by {}", b.effect))
            ),
        ),
    }
}

/// The Δχ² within which the best runs of `a` and `b` count as tied: [`AMBIGUOUS_CHI2`], or
/// [`TIE_Z`] standard deviations of the difference of their χ² (from the measured record's
/// noise and each run's own scatter, [`super::refine::chi2_difference_sd`]), whichever is
/// larger. Where two candidates predict nearly the same record, a difference of a few units
/// between their runs' χ² is what the noise of one record and the chaos of one run each make.
pub fn margin(a: &Ranked, b: &Ranked) -> f64 {
    AMBIGUOUS_CHI2
        .max(TIE_Z * super::refine::chi2_difference_sd(a.best_run.as_ref(), b.best_run.as_ref()))
}

/// The verified candidates whose runs remove within [`margin`] of the named one's χ².
pub fn ambiguous(ranking: &[Ranked]) -> Vec<String> {
    let Some(b) = ranking.first().filter(|b| b.flagged) else {
        return Vec::new();
    };
    ranking[1..]
        .iter()
        .filter(|r| !r.refinements.is_empty() && b.chi2_drop - r.chi2_drop < margin(b, r))
        .map(|r| r.effect.clone())
        .collect()
}

/// Flags `b` and gives the verdict that names it.
fn name(b: &mut Ranked) -> (String, Option<String>, String) {
    b.flagged = true;
    ("explained".into(), Some(b.effect.clone()), named(b))
}

/// The verdict's sentence for the named effect.
pub(super) fn named(b: &Ranked) -> String {
    let rounds = match b.refinements.len() {
        0 => String::new(),
        1 => "; refined by a run at the fitted strength".into(),
        n => format!("; refined over {n} runs"),
    };
    let h = Z95 * b.uncertainty;
    format!(
        "the model is missing `{}`: it explains {:.0} % of the residual at strength {:.4} ± {:.4} {} (95 % interval {:.4} to {:.4}; baseline {}{rounds})",
        b.effect,
        100.0 * b.explained,
        b.strength,
        b.uncertainty,
        b.unit,
        b.strength - h,
        b.strength + h,
        b.baseline_strength
    )
}

/// Names the effect, or none, and says why.
pub fn verdict(ranking: &mut [Ranked], misfit: bool, z2: f64) -> (String, Option<String>, String) {
    for r in ranking.iter_mut() {
        let z = (r.strength - r.baseline_strength).abs() / r.uncertainty;
        r.note = if !misfit {
            "no significant misfit to explain".into()
        } else if r.explained < EXPLAINED_MIN {
            format!(
                "explains {:.0} % of the residual (< {:.0} %)",
                100.0 * r.explained,
                100.0 * EXPLAINED_MIN
            )
        } else if z < STRENGTH_Z {
            format!("strength change only {z:.1} standard errors from zero")
        } else {
            format!(
                "explains {:.0} % of the residual; strength {:.1} standard errors from the baseline",
                100.0 * r.explained,
                z
            )
        };
    }
    if !misfit {
        return (
            "no-misfit".into(),
            None,
            format!(
                "the baseline matches the measurement within its uncertainty (rms z = {:.2}); no effect is flagged",
                z2.sqrt()
            ),
        );
    }
    match ranking.first_mut() {
        Some(b) if passes_gates(b) => name(b),
        best => (
            "unexplained".into(),
            None,
            format!(
                "no candidate explains the misfit (rms z = {:.2}; best: {})",
                z2.sqrt(),
                best.map_or("none".into(), |b| format!(
                    "{} explains {:.0} %",
                    b.effect,
                    100.0 * b.explained
                ))
            ),
        ),
    }
}

/// The verdict when the best verified candidate's run does no better than those of `tied`
/// (within [`margin`]): no effect is named, since these data cannot say which it is.
pub fn unidentifiable(ranking: &mut [Ranked], tied: &[String]) -> (String, Option<String>, String) {
    for r in ranking.iter_mut() {
        r.flagged = false;
    }
    let say = |r: &Ranked| {
        format!(
            "`{}` (best run Δχ² {:.1}, fitted {:.4} ± {:.4} {})",
            r.effect, r.chi2_drop, r.strength, r.uncertainty, r.unit
        )
    };
    let b = &ranking[0];
    let others: Vec<&Ranked> = ranking
        .iter()
        .filter(|r| tied.contains(&r.effect))
        .collect();
    let m = others.iter().map(|r| margin(b, r)).fold(0.0, f64::max);
    (
        "unidentifiable".into(),
        None,
        format!(
            "these data cannot tell {} from {}: their best runs remove χ² within {m:.1} of each other (the larger of Δχ² {AMBIGUOUS_CHI2} and {TIE_Z} standard deviations of that difference from the record's noise and the runs' scatter), so no effect is named",
            say(b),
            others.iter().map(|r| say(r)).collect::<Vec<_>>().join(", ")
        ),
    )
}
