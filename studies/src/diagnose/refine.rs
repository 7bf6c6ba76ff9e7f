//! Refining a candidate to its own best strength from real runs of it.
//!
//! The one-probe fit is linear along the chord signature s from the baseline (θ₀) to the
//! probe (θₚ). A saturating effect makes that chord shallower than the response near a weak
//! hidden strength, so the linear estimate overshoots (a hidden γ well below the probe step
//! is put at two or three times its value), and its run then explains far less than the
//! chord predicted. Each candidate is therefore refined by a root search on its real runs.
//!
//! Every run of the candidate (baseline, probe, and each refinement run at θᵢ) is reduced to
//! one number, the residual's projection on the chord signature,
//! g(θ) = Σ w s e(θ) / Σ w s² (a strength: the chord's step from θ would be −g(θ)); the
//! projected normal equation g(θ̂) = 0 is the chord-Newton fixed point of the fit (Dennis &
//! Schnabel 1996, *Numerical Methods for Unconstrained Optimization and Nonlinear Equations*,
//! §5.4). The root is found as in Brent's method (Brent 1973, *Algorithms for Minimization
//! without Derivatives*, ch. 4): the two runs adjacent in strength whose g change sign
//! bracket it; inverse quadratic interpolation through them and the next-best run gives the
//! estimate when it falls inside the bracket, otherwise a secant between the bracket's ends,
//! in log strength when both are positive (every candidate's strength is positive-scale: a
//! power-law response is linear in ln θ). Without a bracket the secant through the two runs
//! nearest the root extrapolates, limited to a factor of three in strength (or one probe step
//! from zero). Strengths are rounded to three significant figures, so that a rerun names the
//! same runs, and the runner reuses them.
//!
//! The response is called not linear when the first run at the linear estimate removes less
//! than [`NONLINEAR_SHARE`] of the Δχ² the chord predicted there; its slope is then trusted
//! only after a second refinement run (a second strength near the root).
//!
//! The stated standard error of θ̂ combines in quadrature, scaled by the Birge ratio of the
//! fit at the estimate (its χ² as the runs' interpolation predicts it, or the best run's):
//! - the measured noise along the signature, √(Σ a² u_m²) / |g′| with a = w s / Σ w s² and
//!   g′ the local slope between the two runs nearest the estimate (first-order propagation, Bevington & Robinson 2003,
//!   *Data Reduction and Error Analysis*, §3.2); with one replicate u_m is the whole
//!   uncertainty less the model's scatter (its replicates', or the floor);
//! - the model's scatter of those two runs (from their replicates, or the comparison's floor
//!   for a run of one replicate, whose chaos is otherwise unmeasured), as if the root were
//!   interpolated between them:
//!   θ̂ = x_a + t (x_b − x_a), t = g_a / (g_a − g_b), so
//!   σ² = (x_b − x_a)² (g_b² σ_a² + g_a² σ_b²) / (g_a − g_b)⁴ (times θ̂² in log strength),
//!   σ_a² = Σ a² σ_model,a²;
//! - the linearisation: the difference between the quadratic and the linear interpolant
//!   (what the curvature between the runs could move the root), and the step from the
//!   estimate to the run whose strength is kept.
//!
//! The best run is kept per observable ([`BestRun`]): the difference of two candidates' best
//! runs' χ² scatters with the measured record's noise and with each run's own scatter between
//! realisations ([`super::fit::run_scatter`]: the standard error of its replicates' mean, or
//! for one run its own record's intermittency with the floor, as the comparison weighs it);
//! its standard deviation ([`chi2_difference_sd`]) sets the margin within which they count
//! as tied ([`super::verdict::margin`]).
//!
//! A candidate is refined until the next step is within the scatter's part of this standard
//! error of its last run (converged: the run's strength stands, and a run of the amended model is that run), or its
//! run limit is reached, or its predicted best cannot come within [`super::AMBIGUOUS_CHI2`]
//! of another candidate's achieved Δχ² (it cannot win, and a run of it would decide nothing).

use super::fit::{BestRun, Ranked, Refinement, chi2, model_ses, residual, run_scatter, signature};
use crate::compare::Comparison;

/// The first run at the linear estimate removes less than this share of the predicted Δχ²:
/// the response is not linear there.
pub const NONLINEAR_SHARE: f64 = 0.8;

/// Two-sided 95 % quantile of the normal distribution: the stated interval is θ̂ ± 1.96 σ.
pub const Z95: f64 = 1.959_964;

/// What [`refine`] decided after a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// The strength to run next; `None` when the candidate has converged.
    pub next: Option<f64>,
    /// Δχ² the linear interpolation predicts at the estimate (at most what refining further
    /// could give).
    pub predicted_drop: f64,
}

/// `x` rounded to three significant figures.
pub fn round_sig(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let p = 10f64.powi(2 - x.abs().log10().floor() as i32);
    (x * p).round() / p
}

/// One run on the baseline's observables: strength, errors, and the model means' standard
/// errors when replicated.
struct Point {
    t: f64,
    e: Vec<f64>,
    se: Option<Vec<f64>>,
    g: f64,
    chi2: f64,
}

/// Updates `r` from the runs of it so far (`runs`, in the order they were made, each its
/// strength and comparison; the last is the newest) and says what to run next. `base` and
/// `probe` are the baseline's and the sensitivity run's comparisons; `range` the allowed
/// strengths; `limit` the most runs of this candidate; `floor` the model's relative scatter
/// of a run with one replicate (the comparison's floor, [`crate::compare::CompareOptions`]),
/// which stands for the unmeasured scatter of each such run.
pub fn refine(
    r: &mut Ranked,
    base: &Comparison,
    probe: &Comparison,
    runs: &[(f64, Comparison)],
    range: (f64, f64),
    limit: usize,
    floor: f64,
) -> Step {
    let (v0, e0, w) = residual(base);
    let dt = r.probe_strength - r.baseline_strength;
    let s = signature(&v0, &probe.error_vector(), dt);
    let big_s: f64 = s.iter().zip(&w).map(|(s, w)| w * s * s).sum();
    let n = e0.len().max(1);
    let chi0 = chi2(&e0, &w, &s, 0.0);
    let proj = |e: &[f64]| {
        if big_s > 0.0 {
            s.iter()
                .zip(&w)
                .zip(e)
                .map(|((s, w), e)| w * s * e)
                .sum::<f64>()
                / big_s
        } else {
            0.0
        }
    };
    // A run's errors on the baseline's observables; one it lacks keeps the chord's value.
    let on_base = |t: f64, c: &Comparison| -> Vec<f64> {
        let v = c.error_vector();
        v0.iter()
            .enumerate()
            .map(|(k, (name, ..))| {
                v.iter()
                    .find(|x| &x.0 == name)
                    .map_or(e0[k] + s[k] * (t - r.baseline_strength), |p| p.1)
            })
            .collect()
    };
    let point = |t: f64, e: Vec<f64>, se: Option<Vec<f64>>| Point {
        se: se.or_else(|| (floor > 0.0).then(|| vec![floor; e.len()])),
        t,
        g: proj(&e),
        chi2: chi2(&e, &w, &s, 0.0),
        e,
    };
    let mut pts = vec![
        point(r.baseline_strength, e0.clone(), model_ses(&v0, base)),
        point(
            r.probe_strength,
            on_base(r.probe_strength, probe),
            model_ses(&v0, probe),
        ),
    ];
    for (t, c) in runs {
        pts.push(point(*t, on_base(*t, c), model_ses(&v0, c)));
    }
    let last = pts.last().expect("at least the baseline");
    let last_t = last.t;
    // The first run's real Δχ² against what the chord predicted at it.
    let nonlinear = runs.first().is_some_and(|(t, _)| {
        let predicted = chi0 - chi2(&e0, &w, &s, t - r.baseline_strength);
        let real = chi0 - pts[2].chi2;
        predicted > 0.0 && real < NONLINEAR_SHARE * predicted
    });

    let est = estimate(&pts, range, dt.abs());
    // Measured noise along the signature: the baseline's uncertainties, less the model
    // scatter its replicates measured (with one replicate the floor in u stands for it).
    let um2: Vec<f64> = w
        .iter()
        .enumerate()
        .map(|(k, w)| {
            let u2 = 1.0 / w;
            let m = pts[0].se.as_ref().map_or(0.0, |se| se[k] * se[k]);
            (u2 - m).max(0.0)
        })
        .collect();
    let a: Vec<f64> = s.iter().zip(&w).map(|(s, w)| w * s / big_s).collect();
    let var_of = |v: &[f64]| a.iter().zip(v).map(|(a, v)| a * a * v).sum::<f64>();
    // The local slope and the model's scatter come from the two runs nearest the estimate in
    // strength: a wide bracket's chord says nothing of the slope at the root, and where the
    // response is flat the data cannot fix the strength, which only a local slope shows.
    let mut near: Vec<usize> = (0..pts.len()).collect();
    near.sort_by(|&i, &j| {
        let d = |k: usize| (pts[k].t - est.t).abs();
        d(i).total_cmp(&d(j)).then(pts[i].t.total_cmp(&pts[j].t))
    });
    near.dedup_by(|i, j| pts[*i].t == pts[*j].t);
    let (pa, pb) = (&pts[near[0]], &pts[near[1]]);
    let log = pa.t > 0.0 && pb.t > 0.0;
    let x = |t: f64| if log { t.ln() } else { t };
    let (xa, xb) = (x(pa.t), x(pb.t));
    let dg = pb.g - pa.g;
    let slope = if log {
        dg / (xb - xa) / est.t.max(1e-300)
    } else {
        dg / (pb.t - pa.t)
    };
    let sigma_m = var_of(&um2).sqrt() / slope.abs().max(1e-12);
    let sigma_model = match (&pa.se, &pb.se) {
        (Some(sa), Some(sb)) if dg.abs() > 0.0 => {
            let sq = |v: &[f64]| v.iter().map(|x| x * x).collect::<Vec<_>>();
            let (va, vb) = (var_of(&sq(sa)), var_of(&sq(sb)));
            let sx = ((xb - xa).powi(2) * (pb.g * pb.g * va + pa.g * pa.g * vb)).sqrt() / (dg * dg);
            if log { sx * est.t } else { sx }
        }
        _ => 0.0,
    };
    let best = pts[2..]
        .iter()
        .min_by(|x, y| x.chi2.total_cmp(&y.chi2))
        .expect("a refinement run");
    // The errors the interpolation predicts at the estimate; the Birge ratio is that of the
    // fit there (a run short of the root would count the step still to go as misfit).
    let pred = interpolate(pa, pb, est.t, log);
    let c_pred = chi2(&pred, &w, &s, 0.0);
    let birge = (c_pred.min(best.chi2) / (n.saturating_sub(1).max(1)) as f64)
        .sqrt()
        .max(1.0);
    // The scatter alone decides convergence: the linearisation's part shrinks by more runs.
    let sigma_stat = birge * sigma_m.hypot(sigma_model);
    let sigma = sigma_stat.hypot(birge * est.lin);

    let next = round_sig(est.t);
    let own = runs.len();
    // After a non-linear first run, the slope near the root is trusted only from a second
    // refinement run.
    let converged = ((next - last_t).abs() < sigma_stat || pts[2..].iter().any(|p| p.t == next))
        && !(nonlinear && own < 2);
    let strength = if converged { last_t } else { est.t };
    // Keeping the run's strength moves the estimate by a known step: it counts.
    let sigma = sigma.hypot(strength - est.t);
    r.refinements.push(Refinement {
        strength: last_t,
        overall_error: runs.last().map_or(0.0, |c| c.1.overall_error),
        rms_z: runs.last().map_or(0.0, |c| c.1.rms_z),
        chi2_drop: chi0 - last.chi2,
        next_strength: strength,
    });
    r.strength = strength;
    r.uncertainty = sigma;
    r.chi2_drop = chi0 - best.chi2;
    // The best run's own comparison says how far one realisation of it scatters.
    let best_run = runs
        .iter()
        .zip(&pts[2..])
        .find(|(_, p)| std::ptr::eq(*p, best))
        .map(|(c, _)| &c.1);
    r.best_run = best_run.map(|c| {
        let sigma = run_scatter(&v0, c, floor);
        let measured = measured_var(base, &v0, floor);
        BestRun {
            z: best.e.iter().zip(&w).map(|(e, w)| e * w.sqrt()).collect(),
            model_share: sigma.iter().zip(&w).map(|(s, w)| w * s * s).collect(),
            measured_share: measured.iter().zip(&w).map(|(m, w)| w * m).collect(),
        }
    });
    r.explained = if chi0 > 0.0 {
        (1.0 - best.chi2 / chi0).max(0.0)
    } else {
        0.0
    };
    r.predicted_error = (pred.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
    r.extrapolated = !est.bracketed;
    r.nonlinear = nonlinear;
    let stop = converged || own >= limit;
    let then = if converged {
        format!(
            "converged after {own} run{}",
            if own == 1 { "" } else { "s" }
        )
    } else if stop {
        format!("run limit {limit} reached; estimate {strength:.4} not run")
    } else {
        format!("next run at {next}")
    };
    r.note = format!(
        "best run at {:.4} explains {:.0} % (Δχ² {:.1}); fitted {:.4} ± {:.4} (95 %: ±{:.4}){}; {then}",
        best.t,
        100.0 * r.explained,
        r.chi2_drop,
        strength,
        sigma,
        Z95 * sigma,
        if nonlinear {
            "; response not linear: slope from runs near the root"
        } else {
            ""
        },
    );
    Step {
        next: (!stop).then_some(next),
        predicted_drop: (chi0 - c_pred).max(r.chi2_drop),
    }
}

/// The measured record's variance of each error of `names` (relative): its part of the
/// comparison's measured uncertainty, less the model-scatter floor counted in it.
fn measured_var(base: &Comparison, names: &[(String, f64, f64)], floor: f64) -> Vec<f64> {
    names
        .iter()
        .map(|(n, ..)| {
            base.conditions
                .iter()
                .flat_map(|c| c.errors.iter().map(move |e| (c, e)))
                .find(|(c, e)| format!("{}/{}", c.name, e.observable) == *n)
                .map_or(0.0, |(_, e)| {
                    (e.measured_uncertainty.powi(2) - floor * floor).max(0.0)
                })
        })
        .collect()
}

/// The standard deviation of the difference of the χ² of two candidates' best runs, from the
/// measured record's noise and each run's own scatter between realisations. With the runs'
/// errors r = μ − m in units of u (z), the measured value m scattering by a share M of u²
/// and each run's μ by a share C: the measurement enters the difference Σ (z_a² − z_b²)
/// through z_a − z_b, with variance Σ 4 (z_a − z_b)² M, and each run's own scatter with
/// Σ (4 z² C + 2 C²) (the variance of a non-central quadratic form in normal deviates; Mathai
/// & Provost 1992, *Quadratic Forms in Random Variables*, ch. 3). This is the variance of the
/// likelihood-ratio statistic of two non-nested models, whose size decides whether the data
/// prefer one (Vuong 1989, *Econometrica* 57, 307-333), here with the noise known rather
/// than estimated from the observations. A candidate without a best run adds nothing.
pub fn chi2_difference_sd(a: Option<&BestRun>, b: Option<&BestRun>) -> f64 {
    let own = |r: Option<&BestRun>| {
        r.map_or(0.0, |r| {
            r.z.iter()
                .zip(&r.model_share)
                .map(|(z, c)| 4.0 * z * z * c + 2.0 * c * c)
                .sum::<f64>()
        })
    };
    let shared = match (a, b) {
        (Some(a), Some(b)) => {
            a.z.iter()
                .zip(&b.z)
                .zip(&a.measured_share)
                .map(|((za, zb), m)| 4.0 * (za - zb).powi(2) * m)
                .sum::<f64>()
        }
        _ => 0.0,
    };
    (shared + own(a) + own(b)).sqrt()
}

/// The root estimate of [`refine`]: the strength, the linearisation's uncertainty, and
/// whether runs on both sides of the root bracket it.
struct Estimate {
    t: f64,
    lin: f64,
    bracketed: bool,
}

/// The errors linearly interpolated between two runs at strength `t` (in ln θ with `log`).
fn interpolate(pa: &Point, pb: &Point, t: f64, log: bool) -> Vec<f64> {
    let x = |t: f64| if log { t.ln() } else { t };
    let f = if (x(pb.t) - x(pa.t)).abs() > 0.0 {
        (x(t) - x(pa.t)) / (x(pb.t) - x(pa.t))
    } else {
        0.0
    };
    pa.e.iter()
        .zip(&pb.e)
        .map(|(a, b)| a + f * (b - a))
        .collect()
}

/// Brent-style root estimate of g over the runs `pts` (see the module doc).
fn estimate(pts: &[Point], range: (f64, f64), step: f64) -> Estimate {
    let mut order: Vec<usize> = (0..pts.len()).collect();
    order.sort_by(|&i, &j| pts[i].t.total_cmp(&pts[j].t));
    order.dedup_by(|i, j| pts[*i].t == pts[*j].t);
    let newest = pts.len() - 1;
    // Brackets: neighbours in strength whose g change sign; the one holding the run with the
    // smallest |g| (the newest on a tie) is the tightest information.
    let brackets: Vec<(usize, usize)> = order
        .windows(2)
        .filter(|p| pts[p[0]].g * pts[p[1]].g <= 0.0 && pts[p[0]].g != pts[p[1]].g)
        .map(|p| (p[0], p[1]))
        .collect();
    let key = |&(i, j): &(usize, usize)| {
        let m = pts[i].g.abs().min(pts[j].g.abs());
        (m, usize::from(i != newest && j != newest))
    };
    let bracket = brackets
        .iter()
        .copied()
        .min_by(|x, y| key(x).0.total_cmp(&key(y).0).then(key(x).1.cmp(&key(y).1)));
    let (a, b, bracketed) = match bracket {
        Some((a, b)) => (a, b, true),
        None => {
            // The two runs of distinct strength nearest the root.
            let mut by_g = order.clone();
            by_g.sort_by(|&i, &j| pts[i].g.abs().total_cmp(&pts[j].g.abs()));
            (by_g[0], by_g[1], false)
        }
    };
    let (pa, pb) = (&pts[a], &pts[b]);
    let log = pa.t > 0.0 && pb.t > 0.0;
    let x = |t: f64| if log { t.ln() } else { t };
    let un = |x: f64| if log { x.exp() } else { x };
    let (xa, xb) = (x(pa.t), x(pb.t));
    let dg = pb.g - pa.g;
    let secant = if dg != 0.0 {
        xa - pa.g * (xb - xa) / dg
    } else {
        0.5 * (xa + xb)
    };
    let mut t_lin = un(secant);
    if !bracketed {
        // An extrapolation goes at most a factor of three (or one probe step from zero)
        // beyond the nearer run.
        let near = pa.t;
        t_lin = if near > 0.0 && t_lin > 0.0 {
            t_lin.clamp(near / 3.0, near * 3.0)
        } else {
            t_lin.clamp(near - step, near + step)
        };
    }
    t_lin = t_lin.clamp(range.0, range.1);
    // Inverse quadratic interpolation through the bracket and the third run nearest the root
    // (in strength, where a zero strength is allowed).
    let third = order
        .iter()
        .copied()
        .filter(|&k| k != a && k != b)
        .min_by(|&i, &j| pts[i].g.abs().total_cmp(&pts[j].g.abs()));
    let t_quad = third.and_then(|c| {
        let (p, q, r) = (&pts[a], &pts[b], &pts[c]);
        let (ga, gb, gc) = (p.g, q.g, r.g);
        if ga == gb || gb == gc || ga == gc {
            return None;
        }
        let t = p.t * gb * gc / ((ga - gb) * (ga - gc))
            + q.t * ga * gc / ((gb - ga) * (gb - gc))
            + r.t * ga * gb / ((gc - ga) * (gc - gb));
        t.is_finite().then_some(t)
    });
    let (lo, hi) = (pa.t.min(pb.t), pa.t.max(pb.t));
    let inside = |t: f64| bracketed && t > lo && t < hi;
    let t = match t_quad {
        Some(q) if inside(q) => q,
        _ => t_lin,
    };
    let lin = match t_quad {
        // Curvature between the runs: what the other interpolant says, at most the bracket.
        Some(q) if inside(q) => (q - t_lin).abs().min(hi - lo),
        // A curvature the quadratic cannot follow: anywhere in the bracket's nearer half.
        _ if bracketed => 0.5 * (hi - lo),
        // An extrapolation: no curvature is known; its step is all the linearisation's.
        _ => (t_lin - pa.t).abs().min(pb.t.abs().max(pa.t.abs())),
    };
    Estimate { t, lin, bracketed }
}
