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
//! that saturate (cohesion does), which it overestimates. With `--refine N` (one by default)
//! every candidate that passed the gates is therefore run at its fitted strength, and the one
//! whose real run removes the most χ² is named if that Δχ² is at least [`TARGETED_CHI2`]
//! ([`choose_verified`]); otherwise no candidate explains the misfit. Each such run also
//! corrects the strength along the same chord signature, θₖ₊₁ = θₖ − Σ w s e(θₖ) / Σ w s²
//! ([`refine`], a chord-Newton step; Dennis & Schnabel 1996, *Numerical Methods for
//! Unconstrained Optimization and Nonlinear Equations*, §5.4), and rounds 2..N refine the
//! named effect alone. The explained share then comes from the real run.

use crate::compare::{self, CompareOptions, Comparison};
use crate::measurements::Measurement;
use crate::study::{Study, parse_study};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Misfit threshold: mean squared error in units of its uncertainty (rms z > 2).
pub const MISFIT_Z2: f64 = 4.0;
/// Δχ² one candidate must remove for a significant misfit along it (3σ for one parameter).
pub const TARGETED_CHI2: f64 = 9.0;
/// Verified candidates whose runs remove within this much χ² of the best one's are reported
/// as alternatives the data cannot tell apart (same number of parameters, so Δχ² is ΔAIC;
/// Burnham & Anderson 2002, *Model Selection and Multimodel Inference*, §2.6: below 2 both
/// models have substantial support).
pub const AMBIGUOUS_CHI2: f64 = 2.0;
/// Smallest share of the residual χ² an effect must remove to be named.
pub const EXPLAINED_MIN: f64 = 0.6;
/// Smallest |Δθ| / σ_θ for a named effect.
pub const STRENGTH_Z: f64 = 2.0;

/// A physical effect the model may be missing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Effect {
    /// JKR surface energy γ at the 1 mm reference size (J/m²).
    Cohesion,
    /// Particle–particle rolling resistance μr.
    Rolling,
    /// Particle–wall sliding friction μs.
    WallFriction,
    /// Particle density (kg/m³): not a candidate; the generator's effect outside the list.
    Density,
    /// An effect declared by a contact-law plugin, switched on by adding
    /// `+effect:PATH{param = strength}` to every material's law.
    Plugin {
        /// Declared effect name.
        name: String,
        /// The parameter that sets its strength.
        param: String,
        /// The plugin library.
        path: String,
        /// Its unit.
        unit: String,
        /// Declared range and default of the parameter.
        min: f64,
        /// Declared default (the plugin author's typical strength).
        default: f64,
        /// Declared maximum.
        max: f64,
    },
}

impl Effect {
    /// The built-in candidates, in the order they are reported when tied.
    pub fn candidates() -> Vec<Effect> {
        vec![Effect::Cohesion, Effect::Rolling, Effect::WallFriction]
    }

    /// The effect a plugin at `path` declares; an error names the path when it cannot be
    /// loaded or declares none.
    pub fn from_plugin(path: &str) -> anyhow::Result<Effect> {
        let pl = feedtwin_core::plugin::Plugin::load(path)?;
        let info = pl.info();
        let e = info.effect.as_ref().ok_or_else(|| {
            anyhow::anyhow!(
                "{path}: plugin `{}` declares no effect, so it cannot be a candidate (see `studies plugins check {path}`)",
                info.name
            )
        })?;
        let p = info
            .params
            .iter()
            .find(|p| p.name == e.strength_param)
            .ok_or_else(|| {
                anyhow::anyhow!(
                    "{path}: strength parameter `{}` is not declared",
                    e.strength_param
                )
            })?;
        Ok(Effect::Plugin {
            name: e.name.clone(),
            param: p.name.clone(),
            path: path.to_string(),
            unit: p.unit.clone(),
            min: p.min,
            default: p.default,
            max: p.max,
        })
    }

    /// Parses a stable name (`cohesion`, `rolling`, `wall_friction`, `density`).
    pub fn parse(name: &str) -> Option<Effect> {
        Some(match name {
            "cohesion" => Effect::Cohesion,
            "rolling" => Effect::Rolling,
            "wall_friction" => Effect::WallFriction,
            "density" => Effect::Density,
            _ => return None,
        })
    }

    /// The stable name scripts rely on.
    pub fn name(&self) -> String {
        match self {
            Effect::Cohesion => "cohesion".into(),
            Effect::Rolling => "rolling".into(),
            Effect::WallFriction => "wall_friction".into(),
            Effect::Density => "density".into(),
            Effect::Plugin { name, .. } => name.clone(),
        }
    }

    /// The material key of the study file it sets (None for a plugin, which sets `law`).
    pub fn key(&self) -> Option<&'static str> {
        match self {
            Effect::Cohesion => Some("surface_energy_j_m2"),
            Effect::Rolling => Some("rolling_friction"),
            Effect::WallFriction => Some("wall_sliding_friction"),
            Effect::Density => Some("density_kg_m3"),
            Effect::Plugin { .. } => None,
        }
    }

    /// Unit of the strength.
    pub fn unit(&self) -> String {
        match self {
            Effect::Cohesion => "J/m²".into(),
            Effect::Density => "kg/m³".into(),
            Effect::Plugin { unit, .. } if !unit.is_empty() => unit.clone(),
            _ => "-".into(),
        }
    }

    /// Allowed strengths (the study file's range, or the plugin's declared one).
    pub fn range(&self) -> (f64, f64) {
        if let Effect::Plugin { min, max, .. } = self {
            return (min.max(0.0), *max);
        }
        let key = self.key().unwrap_or("");
        crate::study::MATERIAL_KEYS
            .iter()
            .find(|k| k.0 == key)
            .map_or((0.0, f64::INFINITY), |k| (k.1, k.2))
    }

    /// The effect for a study at a fidelity whose surface energies are multiplied by
    /// `cohesion_scale`: a plugin strength in units of a surface energy is coarse-grained by
    /// that factor when the law is built ([`crate::laws::build_scaled`]), so its declared range
    /// holds for the scaled value and, in the study's (1 mm reference) units, shrinks by it.
    pub fn at_cohesion_scale(mut self, cohesion_scale: f64) -> Self {
        if let Effect::Plugin { unit, min, max, .. } = &mut self
            && crate::laws::is_surface_energy(unit)
            && cohesion_scale > 0.0
        {
            *min /= cohesion_scale;
            *max /= cohesion_scale;
        }
        self
    }

    /// Step from the baseline strength to the probe strength: large enough that the response
    /// stands above the run-to-run scatter of a coarse run, small enough to stay near linear.
    pub fn probe_step(&self) -> f64 {
        match self {
            Effect::Cohesion => 0.2,
            Effect::Rolling => 0.3,
            Effect::WallFriction => 0.4,
            Effect::Density => 500.0,
            // The author's default is the typical strength; a quarter of the range without one.
            Effect::Plugin {
                min, default, max, ..
            } => {
                if *default > 0.0 {
                    *default
                } else {
                    0.25 * (max - min)
                }
            }
        }
    }

    /// Strengths the generator hides (absolute, in the effect's unit): plausible values for a
    /// pharmaceutical powder whose signal in the CI case (examples/hidden-effect, 1 s of
    /// steady feeding) stands at least about three times above the scatter of two runs of the
    /// same physics (measured: wall μs 0.36 against the baseline's 0.1 gives an overall error
    /// of only 0.20 against a floor of 0.07). Rolling resistance leaves no trace over the
    /// starved screws of that case at any μr (0.29 gives 0.04, below the floor); over flooded
    /// screws (`flooded.toml` beside it) μr 0.5 lowers the feed factor by 12 %.
    pub fn hidden_range(&self) -> (f64, f64) {
        match self {
            Effect::Cohesion => (0.08, 0.2),
            Effect::Rolling => (0.3, 0.6),
            Effect::WallFriction => (0.45, 0.7),
            Effect::Density => (2000.0, 2500.0),
            Effect::Plugin { .. } => {
                let d = self.probe_step();
                (0.5 * d, 1.5 * d)
            }
        }
    }

    /// The strength in `study` (of its first material).
    pub fn strength_in(&self, study: &Study) -> f64 {
        let Some(p) = study.materials.values().next() else {
            return f64::NAN;
        };
        match self {
            Effect::Cohesion => p.particle.surface_energy_j_m2,
            Effect::Rolling => p.particle.rolling_friction,
            Effect::WallFriction => p.wall.sliding_friction,
            Effect::Density => p.density_kg_m3,
            // Absent from the law is off: strength 0.
            Effect::Plugin { path, param, .. } => crate::laws::LawSpec::parse(&p.law)
                .ok()
                .and_then(|s| {
                    s.effects
                        .iter()
                        .find(|e| &e.path == path)
                        .map(|e| e.param(param).unwrap_or(self.probe_step()))
                })
                .unwrap_or(0.0),
        }
    }

    /// The study with this effect at `strength` in every material, made by amending the study
    /// text (so a run and the file `--apply` writes are the same study).
    pub fn apply(
        &self,
        text: &str,
        file: &str,
        base: &Study,
        strength: f64,
    ) -> anyhow::Result<Study> {
        let amended = self.amend(text, base, strength)?;
        Ok(parse_study(&amended, file)?)
    }

    /// The study text with this effect at `strength` in every material of `base`.
    pub fn amend(&self, text: &str, base: &Study, strength: f64) -> anyhow::Result<String> {
        let mut t = text.to_string();
        if let Effect::Plugin { path, param, .. } = self {
            for (m, p) in &base.materials {
                let mut spec =
                    crate::laws::LawSpec::parse(&p.law).map_err(|e| anyhow::anyhow!("{e}"))?;
                match spec.effects.iter_mut().find(|e| &e.path == path) {
                    Some(e) => e.set_param(param, strength),
                    None => {
                        let mut e = crate::laws::PluginRef {
                            path: path.clone(),
                            params: String::new(),
                        };
                        e.set_param(param, strength);
                        spec.effects.push(e);
                    }
                }
                t = set_material_raw(
                    &t,
                    m,
                    "law",
                    &toml::Value::String(spec.to_spec()).to_string(),
                );
            }
            return Ok(t);
        }
        let key = self.key().expect("a built-in effect has a material key");
        for m in base.materials.keys() {
            t = set_material_key(&t, m, key, strength);
        }
        Ok(t)
    }
}

/// Sets `key = value` in `[materials.NAME]` of a study text, keeping every other line (and
/// comments); adds the key or the table when missing.
pub fn set_material_key(text: &str, material: &str, key: &str, value: f64) -> String {
    set_material_raw(text, material, key, &fmt_value(value))
}

/// Sets `key = VALUE` (VALUE as TOML text) in `[materials.NAME]`, as [`set_material_key`].
pub fn set_material_raw(text: &str, material: &str, key: &str, value: &str) -> String {
    let header = format!("[materials.{material}]");
    let line = format!("{key} = {value}");
    let lines: Vec<&str> = text.lines().collect();
    let Some(h) = lines.iter().position(|l| l.trim() == header) else {
        let mut t = text.trim_end().to_string();
        t.push_str(&format!("\n\n{header}\n{line}\n"));
        return t;
    };
    let end = (h + 1..lines.len())
        .find(|&k| lines[k].trim_start().starts_with('['))
        .unwrap_or(lines.len());
    let mut out: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    match (h + 1..end).find(|&k| lines[k].split('=').next().is_some_and(|x| x.trim() == key)) {
        Some(k) => out[k] = line,
        None => out.insert(h + 1, line),
    }
    let mut t = out.join("\n");
    t.push('\n');
    t
}

/// A strength written so a reread gives the same f64.
fn fmt_value(v: f64) -> String {
    let s = format!("{v}");
    if s.contains('.') || s.contains('e') {
        s
    } else {
        format!("{s}.0")
    }
}

/// Runs `study` into `dir` without a front end; true when every scenario finished. A scenario
/// this engine finished before is reused (the runner skips it).
pub fn run_quiet(study: &Study, dir: &Path, jobs: usize) -> anyhow::Result<bool> {
    run_counting_reuse(study, dir, jobs).map(|(ok, _)| ok)
}

/// [`run_quiet`], and whether every scenario was a stored result of this engine, reused.
fn run_counting_reuse(study: &Study, dir: &Path, jobs: usize) -> anyhow::Result<(bool, bool)> {
    let (tx, rx) = std::sync::mpsc::channel();
    let n = study.scenarios(1).len();
    let controls = Arc::new(crate::events::Controls::new(n));
    let ok = crate::runner::run_study(
        study,
        &crate::runner::RunOptions {
            out_dir: dir.to_path_buf(),
            jobs,
            fidelity: None,
        },
        tx,
        controls,
    )?;
    let (mut failures, mut reused) = (Vec::new(), 0);
    for e in rx.try_iter() {
        match e {
            crate::events::Event::ScenarioFailed { message, .. } => failures.push(message),
            crate::events::Event::ScenarioFinished { resumed: true, .. } => reused += 1,
            _ => {}
        }
    }
    // A failed scenario's reason travels only as an event: keep it in the error.
    if !failures.is_empty() {
        anyhow::bail!("{}: {}", dir.display(), failures.join("; "));
    }
    Ok((ok, reused == n))
}

/// Runs several studies, as many at once as there are threads; with `progress`, one line on
/// stderr as each finishes (the runs take minutes and say nothing otherwise).
pub fn run_many(runs: &[(Study, PathBuf)], jobs: usize, progress: bool) -> anyhow::Result<()> {
    let total = if jobs == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        jobs
    };
    let workers = total.min(runs.len()).max(1);
    let per = (total / workers).max(1);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let failures = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some((study, dir)) = runs.get(i) else {
                        break;
                    };
                    let t = std::time::Instant::now();
                    let r = run_counting_reuse(study, dir, per);
                    if progress {
                        let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                        let secs = t.elapsed().as_secs_f64();
                        eprintln!(
                            "[{k}/{}] {}: {}",
                            runs.len(),
                            dir.display(),
                            match &r {
                                Ok((true, true)) => "finished before, reused".to_string(),
                                Ok((true, false)) => format!("finished in {secs:.0} s"),
                                Ok((false, _)) => "did not finish".to_string(),
                                Err(_) => "failed".to_string(),
                            }
                        );
                    }
                    match r {
                        Ok((true, _)) => {}
                        Ok((false, _)) => failures
                            .lock()
                            .expect("failures lock")
                            .push(format!("{}: not every scenario finished", dir.display())),
                        Err(e) => failures
                            .lock()
                            .expect("failures lock")
                            .push(format!("{}: {e}", dir.display())),
                    }
                }
            });
        }
    });
    let f = failures.into_inner().expect("failures lock");
    if f.is_empty() {
        Ok(())
    } else {
        anyhow::bail!("sensitivity runs failed: {}", f.join("; "))
    }
}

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
    /// Verification and refinement rounds: round 1 runs every candidate that passed the gates
    /// at its fitted strength and names the best real run ([`choose_verified`]); rounds 2..N
    /// refine the named effect ([`refine`]); 0 keeps the one-probe linear fit.
    pub refine: usize,
}

/// One ranked candidate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ranked {
    /// Stable effect name.
    pub effect: String,
    /// Share of the residual χ² it explains (0-1).
    pub explained: f64,
    /// Fitted strength (absolute, in `unit`).
    pub strength: f64,
    /// Standard error of the strength.
    pub uncertainty: f64,
    /// Unit of the strength.
    pub unit: String,
    /// Strength in the baseline.
    pub baseline_strength: f64,
    /// Strength of the sensitivity run.
    pub probe_strength: f64,
    /// The fit left the probed interval (a linear extrapolation).
    pub extrapolated: bool,
    /// The overall error the linear model predicts with the fitted strength.
    pub predicted_error: f64,
    /// χ² the fit removes (χ²₀ − χ²), the likelihood-ratio statistic of this candidate.
    #[serde(default)]
    pub chi2_drop: f64,
    /// Named as the missing effect.
    pub flagged: bool,
    /// Why it is or is not named.
    pub note: String,
    /// Refinement rounds, in order: the strength a run was made at and what it gave.
    #[serde(default)]
    pub refinements: Vec<Refinement>,
}

/// One refinement round of the named effect ([`refine`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Refinement {
    /// Strength of the run.
    pub strength: f64,
    /// Its overall error against the measurement.
    pub overall_error: f64,
    /// Its rms error in units of the uncertainties.
    pub rms_z: f64,
    /// χ² it removes from the baseline's (on the baseline's observables and weights).
    pub chi2_drop: f64,
    /// The corrected strength.
    pub next_strength: f64,
}

/// The diagnosis (`diagnosis.json`, `--json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Diagnosis {
    /// `explained` (an effect explains the misfit, or there is no misfit) or `unexplained`.
    pub verdict: String,
    /// The named effect, if any.
    pub flagged: Option<String>,
    /// Other candidates whose verification runs explain the misfit as well as the named one's
    /// (within [`AMBIGUOUS_CHI2`]): these data cannot tell them apart.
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
}

/// A comparison's errors per observable: (name, error, uncertainty).
type ErrorVector = Vec<(String, f64, f64)>;

/// A comparison's error vector, its errors and their weights 1/u².
fn residual(cmp: &Comparison) -> (ErrorVector, Vec<f64>, Vec<f64>) {
    let v = cmp.error_vector();
    let e = v.iter().map(|x| x.1).collect();
    let w = v.iter().map(|x| 1.0 / x.2.max(1e-9).powi(2)).collect();
    (v, e, w)
}

/// d(error)/d(strength) per observable of `base` from a run `dt` away with errors `other`;
/// observables missing in either run get 0, so they are left out of the fit.
fn signature(base: &[(String, f64, f64)], other: &[(String, f64, f64)], dt: f64) -> Vec<f64> {
    base.iter()
        .map(|(name, e, _)| {
            other
                .iter()
                .find(|x| &x.0 == name)
                .map_or(0.0, |p| (p.1 - e) / dt)
        })
        .collect()
}

/// One refinement round of `r` (the named effect): `at` is the comparison of a run at
/// `r.strength`, `probe` the candidate's sensitivity comparison and `base` the baseline's.
/// The residual left at the fitted strength is removed along the chord signature from the
/// baseline to the probe (a chord-Newton step): a later run more than a probe step away
/// would not give a better local slope, since the scatter between two runs of the same
/// physics dominates a difference over a short interval. A saturating effect, whose chord
/// is steeper than its slope at the fit, is approached from one side without overshoot.
/// Updates the strength and its uncertainty, and sets the explained share and Δχ² to what the
/// run really gave (not the linear prediction).
pub fn refine(
    r: &mut Ranked,
    base: &Comparison,
    probe: &Comparison,
    at: &Comparison,
    range: (f64, f64),
) {
    let (v0, e0, w) = residual(base);
    let s = signature(
        &v0,
        &probe.error_vector(),
        r.probe_strength - r.baseline_strength,
    );
    // The run's errors on the baseline's observables (missing ones keep the prediction).
    let v1 = at.error_vector();
    let d0 = r.strength - r.baseline_strength;
    let e1: Vec<f64> = v0
        .iter()
        .enumerate()
        .map(|(k, (name, _, _))| {
            v1.iter()
                .find(|x| &x.0 == name)
                .map_or(e0[k] + s[k] * d0, |p| p.1)
        })
        .collect();
    let (d, sws) = fit(&e1, &w, &s);
    let mut next = (r.strength + d).clamp(range.0, range.1);
    let chi0 = chi2(&e0, &w, &s, 0.0);
    // The run's own χ² (what the effect at that strength really removes), and the linear
    // prediction for the corrected strength only for its uncertainty.
    let c_run = chi2(&e1, &w, &s, 0.0);
    let c = chi2(&e1, &w, &s, next - r.strength);
    let n = e0.len().max(1);
    let birge = (c / (n.saturating_sub(1).max(1)) as f64).sqrt().max(1.0);
    let sigma = birge / sws.sqrt();
    // A correction smaller than the strength's standard error is the scatter between runs,
    // not information: the run's strength stands (converged).
    if (next - r.strength).abs() < sigma {
        next = r.strength;
    }
    let d = next - r.strength;
    r.refinements.push(Refinement {
        strength: r.strength,
        overall_error: at.overall_error,
        rms_z: at.rms_z,
        chi2_drop: chi0 - c_run,
        next_strength: next,
    });
    r.strength = next;
    r.uncertainty = sigma;
    r.explained = if chi0 > 0.0 {
        (1.0 - c_run / chi0).max(0.0)
    } else {
        0.0
    };
    let pred: Vec<f64> = e1.iter().zip(&s).map(|(e, s)| e + s * d).collect();
    r.predicted_error = (pred.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
    r.chi2_drop = chi0 - c_run;
    let (lo, hi) = (
        r.baseline_strength.min(r.probe_strength),
        r.baseline_strength.max(r.probe_strength),
    );
    r.extrapolated = next < lo - 1e-12 || next > hi + 1e-12;
    let last = r.refinements.last().expect("pushed above");
    let then = if next == last.strength {
        "within its standard error of the measurement, kept".to_string()
    } else {
        format!("corrected to {next:.4}")
    };
    r.note = format!(
        "a run at {:.4} explains {:.0} % (Δχ² {:.1}, error {:.3}); {then}",
        last.strength,
        100.0 * r.explained,
        last.chi2_drop,
        at.overall_error,
    );
}

/// Fits one signature to the residual: (Δθ unclamped, χ² for a given Δθ closure inputs).
fn fit(e0: &[f64], w: &[f64], s: &[f64]) -> (f64, f64) {
    let sws: f64 = s.iter().zip(w).map(|(s, w)| w * s * s).sum();
    let swe: f64 = s.iter().zip(w).zip(e0).map(|((s, w), e)| w * s * e).sum();
    if sws <= 0.0 {
        return (0.0, f64::INFINITY);
    }
    (-swe / sws, sws)
}

fn chi2(e0: &[f64], w: &[f64], s: &[f64], d: f64) -> f64 {
    e0.iter()
        .zip(w)
        .zip(s)
        .map(|((e, w), s)| w * (e + s * d).powi(2))
        .sum()
}

/// Attributes the residual of `base` to candidates with sensitivity comparisons `probes`
/// ((effect, θ₀, θₚ, comparison)); pure, so it is unit-tested on made-up vectors.
pub fn attribute(
    base: &Comparison,
    probes: &[(Effect, f64, f64, Comparison)],
) -> (Vec<Ranked>, bool, f64) {
    let (v0, e0, w) = residual(base);
    let n = e0.len().max(1);
    let chi0 = chi2(&e0, &w, &vec![0.0; e0.len()], 0.0);
    // The omnibus test; the targeted one is added once the candidates are fitted.
    let misfit = chi0 / n as f64 > MISFIT_Z2;
    let mut out = Vec::new();
    for (effect, t0, tp, cmp) in probes {
        let s = signature(&v0, &cmp.error_vector(), tp - t0);
        let (d, sws) = fit(&e0, &w, &s);
        let (lo, hi) = effect.range();
        let strength = (t0 + d).clamp(lo, hi);
        let d = strength - t0;
        let c = chi2(&e0, &w, &s, d);
        let explained = if chi0 > 0.0 {
            (1.0 - c / chi0).max(0.0)
        } else {
            0.0
        };
        let birge = (c / (n.saturating_sub(1).max(1)) as f64).sqrt().max(1.0);
        let sigma = birge / sws.sqrt();
        let pred: Vec<f64> = e0.iter().zip(&s).map(|(e, s)| e + s * d).collect();
        let predicted_error = (pred.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
        let lo_p = t0.min(*tp);
        let hi_p = t0.max(*tp);
        out.push(Ranked {
            effect: effect.name(),
            explained,
            strength,
            uncertainty: sigma,
            unit: effect.unit(),
            baseline_strength: *t0,
            probe_strength: *tp,
            extrapolated: strength < lo_p - 1e-12 || strength > hi_p + 1e-12,
            predicted_error,
            chi2_drop: chi0 - c,
            flagged: false,
            note: String::new(),
            refinements: Vec::new(),
        });
    }
    out.sort_by(|a, b| b.explained.total_cmp(&a.explained));
    let targeted = out
        .first()
        .is_some_and(|b| b.chi2_drop >= TARGETED_CHI2 && b.explained >= EXPLAINED_MIN);
    (out, misfit || targeted, chi0 / n as f64)
}

/// The linear fit's gates for naming a candidate: it explains enough of the residual, at a
/// strength far enough from the baseline's.
fn passes_gates(r: &Ranked) -> bool {
    r.explained >= EXPLAINED_MIN
        && (r.strength - r.baseline_strength).abs() / r.uncertainty >= STRENGTH_Z
}

/// After a run of each gated candidate at its fitted strength ([`refine`] round 1): puts the
/// verified candidates first, by the χ² their runs removed, and names the best if that is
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

/// The verified candidates whose runs remove within [`AMBIGUOUS_CHI2`] of the named one's χ².
pub fn ambiguous(ranking: &[Ranked]) -> Vec<String> {
    let Some(b) = ranking.first().filter(|b| b.flagged) else {
        return Vec::new();
    };
    ranking[1..]
        .iter()
        .filter(|r| !r.refinements.is_empty() && b.chi2_drop - r.chi2_drop < AMBIGUOUS_CHI2)
        .map(|r| r.effect.clone())
        .collect()
}

/// Flags `b` and gives the verdict that names it.
fn name(b: &mut Ranked) -> (String, Option<String>, String) {
    b.flagged = true;
    ("explained".into(), Some(b.effect.clone()), named(b))
}

/// The verdict's sentence for the named effect.
fn named(b: &Ranked) -> String {
    let rounds = match b.refinements.len() {
        0 => String::new(),
        1 => "; checked by a run at the fitted strength".into(),
        n => format!("; checked and refined over {n} runs"),
    };
    format!(
        "the model is missing `{}`: it explains {:.0} % of the residual at strength {:.4} ± {:.4} {} (baseline {}{rounds})",
        b.effect,
        100.0 * b.explained,
        b.strength,
        b.uncertainty,
        b.unit,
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
            "explained".into(),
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
) -> anyhow::Result<(Diagnosis, Comparison)> {
    let base = parse_study(study_text, study_file)?;
    let mut runs = vec![(base.clone(), opts.work_dir.join("baseline"))];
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
        let s = e.apply(study_text, study_file, &base, tp)?;
        runs.push((s, probe_dir(&opts.work_dir, &e, tp)));
        probes.push((e, t0, tp));
    }
    run_many(&runs, opts.jobs, opts.progress)?;
    let cmp0 = compare::compare(measured, &runs[0].1, &opts.compare)?;
    let mut cmps = Vec::new();
    for ((e, t0, tp), (_, dir)) in probes.into_iter().zip(runs.iter().skip(1)) {
        cmps.push((e, t0, tp, compare::compare(measured, dir, &opts.compare)?));
    }
    let (mut ranking, misfit, z2) = attribute(&cmp0, &cmps);
    let (mut verdict, mut flagged, mut message) = verdict(&mut ranking, misfit, z2);
    let mut alternatives = Vec::new();
    if misfit && opts.refine > 0 && ranking.iter().any(passes_gates) {
        let effect_of = |r: &Ranked| {
            cmps.iter()
                .find(|c| c.0.name() == r.effect)
                .expect("a ranked effect was probed")
        };
        // Round 1: a run of every candidate that passed the linear gates, at its fitted
        // strength; the one whose real run removes the most χ² is named, if that is
        // significant. Nearly collinear signatures (cohesion, wall friction and rolling all
        // lower the flow) are told apart here, not by the linear fit.
        let gated: Vec<usize> = (0..ranking.len())
            .filter(|&k| passes_gates(&ranking[k]))
            .collect();
        let runs: Vec<(Study, PathBuf)> = gated
            .iter()
            .map(|&k| {
                let (e, ..) = effect_of(&ranking[k]);
                let st = e.apply(study_text, study_file, &base, ranking[k].strength)?;
                Ok((st, probe_dir(&opts.work_dir, e, ranking[k].strength)))
            })
            .collect::<anyhow::Result<_>>()?;
        run_many(&runs, opts.jobs, opts.progress)?;
        for (&k, (_, dir)) in gated.iter().zip(&runs) {
            let (e, _, _, probe) = effect_of(&ranking[k]);
            let at = compare::compare(measured, dir, &opts.compare)?;
            refine(&mut ranking[k], &cmp0, probe, &at, e.range());
        }
        (verdict, flagged, message) = choose_verified(&mut ranking, z2);
        if let Some(b) = ranking.first_mut().filter(|b| b.flagged) {
            // Further rounds refine the named effect alone.
            let (e, _, _, probe) = effect_of(b);
            for _ in 1..opts.refine {
                let dir = probe_dir(&opts.work_dir, e, b.strength);
                let st = e.apply(study_text, study_file, &base, b.strength)?;
                run_many(&[(st, dir.clone())], opts.jobs, opts.progress)?;
                let at = compare::compare(measured, &dir, &opts.compare)?;
                refine(b, &cmp0, probe, &at, e.range());
            }
            message = named(b);
        }
        alternatives = ambiguous(&ranking);
        if !alternatives.is_empty() {
            // What more data would separate them depends on what was measured.
            let advice = if measured.len() < 2 {
                "one operating point cannot tell them apart, a second (another fill level or screw speed) would"
            } else {
                "these records cannot tell them apart; a condition where they act differently, or longer records or replicates of the noisiest, would"
            };
            message = format!(
                "{message}; {} explain{} it as well (Δχ² within {AMBIGUOUS_CHI2}): {advice}",
                alternatives
                    .iter()
                    .map(|a| format!("`{a}`"))
                    .collect::<Vec<_>>()
                    .join(", "),
                if alternatives.len() == 1 { "s" } else { "" }
            );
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
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compare::{ConditionComparison, ObservableError, Observables};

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
            .map(|(k, &e)| ObservableError {
                observable: format!("o{k}"),
                measured: 1.0,
                model: 1.0 + e,
                unit: "-".into(),
                error: e,
                uncertainty: 0.02,
                measured_uncertainty: 0.02,
                significant: e.abs() > 0.04,
            })
            .collect();
        Comparison {
            overall_error: 0.0,
            rms_error: 0.0,
            rms_z: 0.0,
            conditions: vec![ConditionComparison {
                name: "a".into(),
                scenario: "s".into(),
                conditions: crate::measurements::Conditions {
                    screw_rpm: 1.0,
                    ratio: 1.0,
                    material: "m".into(),
                    initial_fill_pct: 1.0,
                    hopper_capacity_kg: 1.0,
                    scale: crate::measurements::ScaleKind::Catch,
                    noise_sd_kg: None,
                    startup_s: None,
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
    fn a_plugin_surface_energy_range_shrinks_by_the_cohesion_scale() {
        let e = |unit: &str| Effect::Plugin {
            name: "x".into(),
            param: "g".into(),
            path: "/p.so".into(),
            unit: unit.into(),
            min: 0.0,
            default: 0.07,
            max: 0.9,
        };
        assert_eq!(e("N/m").at_cohesion_scale(9.0).range(), (0.0, 0.1));
        assert_eq!(e("m").at_cohesion_scale(9.0).range(), (0.0, 0.9));
        assert_eq!(Effect::Rolling.at_cohesion_scale(9.0), Effect::Rolling);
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
        assert_eq!((v.as_str(), f), ("explained", None));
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

    /// A saturating effect: errors(θ) = a (1 − e^(−θ/τ)) − a (1 − e^(−θ*/τ)) with τ = 0.1 and
    /// the hidden θ* = 0.15. The one-probe chord (0 → 0.2) overestimates θ*; chord-Newton
    /// rounds, each from a "run" at the current fit, approach it from above without overshoot.
    #[test]
    fn refinement_rounds_approach_a_saturating_effect_from_one_side() {
        let a = [-0.5, 0.2, 0.1];
        let g = |t: f64| 1.0 - (-t / 0.1f64).exp();
        let run = |t: f64| cmp(&a.iter().map(|x| x * (g(t) - g(0.15))).collect::<Vec<_>>());
        let base = run(0.0);
        let probe = run(0.2);
        let (mut r, misfit, z2) = attribute(&base, &[(Effect::Cohesion, 0.0, 0.2, probe.clone())]);
        verdict(&mut r, misfit, z2);
        let r = &mut r[0];
        assert!(r.flagged);
        // Chord slope (g(0.2) − g(0)) / 0.2 = 4.32 against the root's g(0.15) = 0.777: θ₁ = 0.180.
        let first = r.strength;
        assert!((first - g(0.15) / (g(0.2) / 0.2)).abs() < 1e-9, "{first}");
        let mut last = first;
        for _ in 0..4 {
            let at = run(r.strength);
            refine(r, &base, &probe, &at, Effect::Cohesion.range());
            assert!(
                r.strength <= last && r.strength > 0.15,
                "{:?}",
                r.refinements
            );
            last = r.strength;
        }
        assert_eq!(r.refinements.len(), 4);
        assert_eq!(r.refinements[0].strength, first);
        // θ₁ = 0.180 was 0.030 above θ*; the rounds move it down until the step is below the
        // strength's standard error, then keep it.
        assert!(r.refinements[0].next_strength < first - r.uncertainty);
        assert!(last - 0.15 < 0.6 * (first - 0.15), "{last}");
        let done = r.refinements.last().unwrap();
        assert_eq!(done.next_strength, done.strength, "{:?}", r.refinements);
        assert!(r.note.starts_with("a run at"), "{}", r.note);
        // The explained share is the last run's: it removed most of the baseline's χ².
        assert!(r.explained > 0.9 && r.explained < 1.0, "{}", r.explained);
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

    #[test]
    fn amending_a_study_keeps_comments_and_adds_missing_keys() {
        let t = "# c\n[materials.m]\nrolling_friction = 0.0 # keep?\n\n[fidelity]\npreset = \"quick\"\n";
        let a = set_material_key(t, "m", "rolling_friction", 0.25);
        assert!(
            a.contains("[materials.m]\nrolling_friction = 0.25\n"),
            "{a}"
        );
        assert!(a.starts_with("# c\n"));
        let b = set_material_key(t, "m", "surface_energy_j_m2", 1.0);
        assert!(
            b.contains("[materials.m]\nsurface_energy_j_m2 = 1.0\nrolling_friction"),
            "{b}"
        );
        let c = set_material_key(t, "poor", "rolling_friction", 0.2);
        assert!(
            c.ends_with("[materials.poor]\nrolling_friction = 0.2\n"),
            "{c}"
        );
        let study = include_str!("../../examples/hidden-effect/baseline.toml");
        let base = parse_study(study, "baseline.toml").unwrap();
        let s = Effect::WallFriction
            .apply(study, "baseline.toml", &base, 0.45)
            .unwrap();
        assert_eq!(Effect::WallFriction.strength_in(&s), 0.45);
        let s = Effect::Cohesion
            .apply(study, "baseline.toml", &base, 0.15)
            .unwrap();
        assert_eq!(s.materials["lactose"].wall.surface_energy_j_m2, 0.075);
    }
}
