//! Measured-looking data from the engine: the study's model plus one hidden effect of a chosen
//! strength is run, and its catch-scale record is resampled at a balance's interval (0.1-1 s)
//! with load-cell noise and a slow drift, all drawn from a seed, then written as a measured
//! data set (`studies/MEASUREMENTS.md`) with the truth in `hidden.json` beside it. The engine
//! run has its own seed ([`default_engine_seed`] unless given), so the measured record is a
//! realisation of the flow that no run of the study repeats, as a real measurement is.
//!
//! The generator is what the diagnosis is tested against: the tests hide each candidate
//! effect, a control with none, and an effect outside the candidate list (`density`).

use crate::effects::Effect;
use crate::measurements::{self, Conditions, ScaleKind};
use crate::study::Study;
use feedtwin_core::rng::SplitMix64;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Measurement artefacts of the generator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Artefacts {
    /// Sampling interval of the balance (s); realistic balances give 0.1-1 s.
    pub sample_s: f64,
    /// Load-cell white noise, standard deviation (kg).
    pub noise_sd_kg: f64,
    /// Largest slow drift of the reading over the record (kg): a seeded slow sine plus ramp.
    pub drift_kg: f64,
}

impl Default for Artefacts {
    fn default() -> Self {
        // NOTE: a lab catch balance reads to 0.01 g with a few 0.01 g of noise, and drifts by
        // a few 0.01 g over a minute (thermal); the coarse model's records are short, so the
        // drift is given for the whole record.
        Self {
            sample_s: 0.1,
            noise_sd_kg: 2e-5,
            drift_kg: 5e-5,
        }
    }
}

/// What was hidden (`hidden.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hidden {
    /// Effect name (`none` for a control).
    pub effect: String,
    /// Its strength, in the effect's unit.
    pub strength: f64,
    /// The seed of the artefacts (and of a random draw of the effect).
    pub seed: u64,
    /// The seed of the engine run the record was made from; `None` in a set made before it was
    /// recorded, which used the study's own seed (its first).
    #[serde(default)]
    pub engine_seed: Option<u64>,
    /// The artefacts.
    pub artefacts: Artefacts,
    /// Study it was made from.
    pub study: String,
}

/// The artefacts' generator: core's SplitMix64 under a salted seed (so an artefact seed and
/// an engine seed of the same number draw different streams), with a normal deviate on top.
#[derive(Debug, Clone)]
pub struct Rng(SplitMix64);

impl Rng {
    /// Seeded.
    pub fn new(seed: u64) -> Self {
        Self(SplitMix64::new(seed ^ 0x5EED_F00D_CAFE_0001))
    }
    /// Next 64 bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0.uniform()
    }
    /// Standard normal (Box-Muller).
    pub fn normal(&mut self) -> f64 {
        let u = self.uniform().max(1e-300);
        let v = self.uniform();
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// Draws a hidden effect and strength from the candidates by seed: the effect uniformly, the
/// strength uniformly in the middle of its range of [`Effect::hidden_range`].
pub fn draw(seed: u64) -> (Effect, f64) {
    let mut r = Rng::new(seed.wrapping_mul(31).wrapping_add(7));
    let all = Effect::candidates();
    let e = all[(r.next_u64() % all.len() as u64) as usize].clone();
    let (lo, hi) = e.hidden_range();
    let s = lo + (hi - lo) * r.uniform();
    (e, s)
}

/// Adds the artefacts to a model record (time s, catch mass kg) sampled at `art.sample_s`.
pub fn artefacts(time: &[f64], mass: &[f64], art: &Artefacts, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = Rng::new(seed);
    let (t0, t1) = (time[0], time[time.len() - 1]);
    let span = (t1 - t0).max(1e-9);
    // Slow drift: half a sine period over the record with a random phase, and a ramp.
    let phase = 2.0 * std::f64::consts::PI * rng.uniform();
    let (a, b) = (rng.uniform() - 0.5, rng.uniform() - 0.5);
    let mut ts = Vec::new();
    let mut ms = Vec::new();
    let n = ((span / art.sample_s).floor() as usize) + 1;
    for k in 0..n {
        let t = t0 + k as f64 * art.sample_s;
        let j = time.partition_point(|&x| x <= t).clamp(1, time.len() - 1);
        let w = ((t - time[j - 1]) / (time[j] - time[j - 1])).clamp(0.0, 1.0);
        let m = mass[j - 1] + w * (mass[j] - mass[j - 1]);
        let x = (t - t0) / span;
        let drift = art.drift_kg * (a * (std::f64::consts::PI * x + phase).sin() + b * x);
        ts.push(t);
        ms.push(m + drift + art.noise_sd_kg * rng.normal());
    }
    (ts, ms)
}

/// The seeds of a synthesis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Seeds {
    /// Of the artefacts (and of a random draw of the effect).
    pub artefacts: u64,
    /// Of the engine run; `None` for [`default_engine_seed`].
    pub engine: Option<u64>,
}

impl Seeds {
    /// Artefacts from `seed`, the engine run with the default engine seed.
    pub fn artefacts(seed: u64) -> Self {
        Self {
            artefacts: seed,
            engine: None,
        }
    }
}

/// The engine seed a synthesis uses unless told: the study's largest seed + 1000, so that the
/// measured record is another realisation of the chaotic flow than any run of the study (or
/// of a diagnosis of it with up to 100 replicates from its first seed), never a copy of one.
pub fn default_engine_seed(study: &Study) -> u64 {
    study.seeds.iter().copied().max().unwrap_or(1) + 1000
}

/// Runs `study` with `hidden` applied (or none), as one run of the engine seed of `seeds`,
/// into `out/engine` and writes one measured run per scenario into `out`; returns the CSV
/// files written.
pub fn synthesize(
    study_text: &str,
    study_file: &str,
    hidden: Option<(&Effect, f64)>,
    seeds: Seeds,
    art: &Artefacts,
    jobs: usize,
    out: &Path,
) -> crate::Result<Vec<PathBuf>> {
    let base = crate::study::parse_study(study_text, study_file)?;
    let engine_seed = seeds.engine.unwrap_or_else(|| default_engine_seed(&base));
    let seed = seeds.artefacts;
    let mut study: Study = match hidden {
        Some((e, s)) => e.apply(study_text, study_file, &base, s)?,
        None => base,
    };
    study.seeds = vec![engine_seed];
    let engine = out.join("engine");
    let ok = crate::diagnose::run_quiet(&study, &engine, jobs)?;
    if !ok {
        return Err(crate::Error::NotFinished(engine));
    }
    let mut files = Vec::new();
    for (name, cond, t, m) in records(&study, &engine, art, seed)? {
        measurements::write(out, &name, &cond, &t, &m, None)?;
        files.push(out.join(format!("{name}.csv")));
    }
    let truth = Hidden {
        effect: hidden.map_or("none".into(), |h| h.0.name()),
        strength: hidden.map_or(0.0, |h| h.1),
        seed,
        engine_seed: Some(engine_seed),
        artefacts: *art,
        study: study_file.into(),
    };
    let path = out.join("hidden.json");
    let write = |e: &dyn std::fmt::Display| crate::Error::Io {
        path: path.clone(),
        message: e.to_string(),
    };
    let text = serde_json::to_string_pretty(&truth).map_err(|e| write(&e))?;
    feedtwin_core::io::atomic::write_atomic(&path, text.as_bytes()).map_err(|e| write(&e))?;
    Ok(files)
}

/// One record of [`records`]: the scenario's name, its conditions, time (s) and catch mass (kg).
pub type Record = (String, Conditions, Vec<f64>, Vec<f64>);

/// The catch-scale record of every scenario of `study` (one per scenario of its first seed),
/// finished in `engine`: the model's delivered mass resampled at `art.sample_s` with the
/// artefacts of `art` drawn from `seed` (none when its noise and drift are 0), under the
/// conditions a measurement of it states.
pub fn records(
    study: &Study,
    engine: &Path,
    art: &Artefacts,
    seed: u64,
) -> crate::Result<Vec<Record>> {
    let mut out = Vec::new();
    let mut first = study.clone();
    first.seeds.truncate(1);
    for (i, s) in first.scenarios(1).iter().enumerate() {
        let dir = engine.join(&s.name);
        let ts = crate::results::read_model_series(&dir)?;
        let fill = read_fill(&dir)?;
        let (t, m) = artefacts(
            &ts.time_s,
            &ts.delivered_kg,
            art,
            seed.wrapping_add(i as u64 * 7919),
        );
        let (f0, f1) = (fill[0], fill[fill.len() - 1]);
        let out_kg = ts.delivered_kg[ts.delivered_kg.len() - 1] - ts.delivered_kg[0];
        // Seed Eq. 2 backwards: Δfill = −100 Δm / capacity.
        let capacity = if f0 > f1 {
            100.0 * out_kg / (f0 - f1)
        } else {
            f64::NAN
        };
        let cond = Conditions {
            screw_rpm: s.screw_rpm,
            ratio: s.ratio,
            material: s.powder.name.clone(),
            initial_fill_pct: f0,
            hopper_capacity_kg: capacity,
            scale: ScaleKind::Catch,
            noise_sd_kg: Some(art.noise_sd_kg),
            // The record starts when the screws do, as the model's does; its start-up is the
            // study's.
            startup_s: Some(s.fidelity.startup_s),
            // A count the study sets is the feeder's; the default one is left to the default.
            agitator_blades: study
                .geometry
                .set
                .iter()
                .find(|(k, _)| k == "agitator_blades")
                .map(|&(_, b)| b.round() as u32),
            notes: "synthesized by `studies synthesize` (see hidden.json)".into(),
        };
        out.push((s.name.clone(), cond, t, m));
    }
    Ok(out)
}

fn read_fill(dir: &Path) -> crate::Result<Vec<f64>> {
    let path = dir.join(crate::results::files::TIMESERIES);
    let fail = |message: String| crate::Error::Io {
        path: path.clone(),
        message,
    };
    let text = std::fs::read_to_string(&path).map_err(|e| fail(e.to_string()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let i = header
        .iter()
        .position(|c| *c == "fill_pct")
        .ok_or_else(|| fail("no fill_pct column".into()))?;
    let v: Vec<f64> = lines
        .filter_map(|l| l.split(',').nth(i).and_then(|x| x.parse().ok()))
        .collect();
    if v.is_empty() {
        return Err(fail("no rows".into()));
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn artefacts_are_seeded_sampled_and_of_the_requested_size() {
        let t: Vec<f64> = (0..=200).map(|k| 0.01 * k as f64).collect();
        let m: Vec<f64> = t.iter().map(|t| 0.01 * t).collect();
        let art = Artefacts {
            sample_s: 0.25,
            noise_sd_kg: 1e-4,
            drift_kg: 0.0,
        };
        let (ts, a) = artefacts(&t, &m, &art, 3);
        let (_, b) = artefacts(&t, &m, &art, 3);
        let (_, c) = artefacts(&t, &m, &art, 4);
        assert_eq!(ts.len(), 9);
        assert!((ts[8] - 2.0).abs() < 1e-12);
        assert_eq!(a, b);
        assert_ne!(a, c);
        let resid: Vec<f64> = a.iter().zip(&ts).map(|(x, t)| x - 0.01 * t).collect();
        let sd = crate::feeder::observe::mean_sd(&resid).1;
        assert!(sd > 3e-5 && sd < 3e-4, "{sd}");
        // Drift alone stays within its bound.
        let art = Artefacts {
            noise_sd_kg: 0.0,
            drift_kg: 1e-3,
            ..art
        };
        let (_, d) = artefacts(&t, &m, &art, 5);
        assert!(d.iter().zip(&ts).all(|(x, t)| (x - 0.01 * t).abs() <= 1e-3));
    }

    #[test]
    fn the_default_engine_seed_is_none_of_the_study_s() {
        let mut study = crate::study::default_study();
        study.seeds = vec![3, 17, 5];
        assert_eq!(default_engine_seed(&study), 1017);
        // Nor any seed of a diagnosis with the most replicates from the study's first seed.
        let diag = crate::diagnose::with_replicates(study.clone(), 100);
        assert!(!diag.seeds.contains(&default_engine_seed(&study)));
        assert!(!study.seeds.contains(&default_engine_seed(&study)));
        // A hidden.json without the field is one made with the study's own seed.
        let old = r#"{"effect":"none","strength":0.0,"seed":5,"artefacts":{"sample_s":0.1,
            "noise_sd_kg":2e-5,"drift_kg":5e-5},"study":"b.toml"}"#;
        let h: Hidden = serde_json::from_str(old).unwrap();
        assert_eq!(h.engine_seed, None);
    }

    #[test]
    fn draws_cover_every_candidate() {
        let mut seen: Vec<String> = (0..64).map(|s| draw(s).0.name()).collect();
        seen.sort();
        seen.dedup();
        assert_eq!(seen, ["cohesion", "rolling", "wall_friction"]);
        for s in 0..16 {
            let (e, x) = draw(s);
            let (lo, hi) = e.hidden_range();
            assert!(x >= lo && x <= hi);
        }
    }
}
