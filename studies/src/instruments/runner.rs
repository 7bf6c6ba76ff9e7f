//! Runs an instrument study: one run per seed, each in `OUT/seed_<seed>/` with its records and
//! `observables.json` (written last, atomically: it marks the seed finished, and a rerun with
//! the same tables, the seed list, name and description aside, and engine reuses it), seeds in
//! parallel on a thread budget, and the
//! table of observables per seed with the mean ± sd over seeds (`OUT/observables.csv`).

use super::Observables;
use super::study::InstrumentStudy;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The file that marks a seed finished.
pub const OBSERVABLES_FILE: &str = "observables.json";
/// The study's table of observables per seed.
pub const TABLE_FILE: &str = "observables.csv";

/// What happens during a run, for progress lines.
#[derive(Debug, Clone)]
pub enum Event {
    /// A seed's run started.
    Started {
        /// The seed.
        seed: u64,
    },
    /// A seed's run progressed.
    Progress {
        /// The seed.
        seed: u64,
        /// Completed fraction (0 to 1).
        fraction: f64,
    },
    /// A seed finished (or was found finished).
    Finished(SeedResult),
    /// A seed's run failed.
    Failed {
        /// The seed.
        seed: u64,
        /// Why.
        message: String,
    },
}

/// One seed's observables.
#[derive(Debug, Clone, PartialEq)]
pub struct SeedResult {
    /// The seed.
    pub seed: u64,
    /// Its observables.
    pub observables: Observables,
    /// True when a finished run was found and reused.
    pub resumed: bool,
    /// Wall time of the run (s; 0 when reused).
    pub wall_seconds: f64,
}

/// `observables.json`.
#[derive(Debug, Serialize, Deserialize)]
struct ObservablesFile {
    study: String,
    kind: String,
    seed: u64,
    /// Digest of the study file's text.
    digest: String,
    /// The engine's trajectory version and source hash.
    engine: String,
    #[serde(deserialize_with = "super::nan_as_null")]
    observables: Observables,
    /// The same values as Rust's shortest round-trip text, read back bit for bit (a JSON
    /// number may be read back one unit in the last place off).
    exact: std::collections::BTreeMap<String, String>,
    /// Wall seconds of a run from its start to its end on `threads` engine threads; absent
    /// for a run resumed from a checkpoint (its time is only the rest's) and in older files.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    wall_seconds: Option<f64>,
    #[serde(default)]
    threads: usize,
}

/// How a finished seed's run went, for the plan's throughput.
#[derive(Debug, Clone, PartialEq)]
pub struct FinishedRun {
    /// Wall seconds from start to end (0 when it was resumed or not recorded).
    pub wall_seconds: f64,
    /// Engine threads it ran on (0 when not recorded).
    pub threads: usize,
}

/// The directory of seed `seed`'s run.
pub fn seed_dir(out: &Path, seed: u64) -> PathBuf {
    out.join(format!("seed_{seed}"))
}

/// The observables of a finished run of `study` at `seed` under `out`, if there is one of the
/// same tables ([`InstrumentStudy::digest`]) and engine.
pub fn finished(study: &InstrumentStudy, out: &Path, seed: u64) -> Option<Observables> {
    let text = std::fs::read_to_string(seed_dir(out, seed).join(OBSERVABLES_FILE)).ok()?;
    let f: ObservablesFile = serde_json::from_str(&text).ok()?;
    if f.digest != study.digest || f.engine != crate::results::engine_key() || f.seed != seed {
        return None;
    }
    f.observables
        .keys()
        .map(|k| Some((k.clone(), f.exact.get(k)?.parse::<f64>().ok()?)))
        .collect()
}

/// The wall time and threads of a finished run of `study` at `seed` under `out` (as
/// [`finished`] finds it).
pub fn finished_run(study: &InstrumentStudy, out: &Path, seed: u64) -> Option<FinishedRun> {
    let text = std::fs::read_to_string(seed_dir(out, seed).join(OBSERVABLES_FILE)).ok()?;
    let f: ObservablesFile = serde_json::from_str(&text).ok()?;
    if f.digest != study.digest || f.engine != crate::results::engine_key() || f.seed != seed {
        return None;
    }
    Some(FinishedRun {
        wall_seconds: f.wall_seconds.unwrap_or(0.0),
        threads: f.threads,
    })
}

/// The checkpoint file every instrument keeps in its run's directory while it runs.
const CHECKPOINT: &str = "checkpoint.bin";

/// Runs every seed of `study` under `out` on `jobs` threads in total (0 = all cores): as many
/// seeds at once as the budget allows, the rest of the budget to each run's engine (which
/// gives the same result on any thread count). Results in seed order.
pub fn run(
    study: &InstrumentStudy,
    out: &Path,
    jobs: usize,
    on: &(dyn Fn(Event) + Sync),
) -> Vec<crate::Result<SeedResult>> {
    let jobs = if jobs == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        jobs
    };
    let n = study.seeds.len();
    let workers = jobs.min(n).max(1);
    let threads = (jobs / workers).max(1);
    crate::runner::in_parallel(n, workers, |k| {
        let seed = study.seeds[k];
        let r = run_seed(study, out, seed, threads, on);
        match &r {
            Ok(s) => on(Event::Finished(s.clone())),
            Err(m) => on(Event::Failed {
                seed,
                message: m.to_string(),
            }),
        }
        r
    })
}

fn run_seed(
    study: &InstrumentStudy,
    out: &Path,
    seed: u64,
    threads: usize,
    on: &(dyn Fn(Event) + Sync),
) -> crate::Result<SeedResult> {
    if let Some(observables) = finished(study, out, seed) {
        return Ok(SeedResult {
            seed,
            observables,
            resumed: true,
            wall_seconds: 0.0,
        });
    }
    on(Event::Started { seed });
    let start = Instant::now();
    let dir = seed_dir(out, seed);
    let resumed = dir.join(CHECKPOINT).exists();
    let specimen = study.specimen(seed, threads);
    let observables = study.instrument.measure(&specimen, &dir, &mut |fraction| {
        on(Event::Progress { seed, fraction })
    })?;
    let file = ObservablesFile {
        study: study.name.clone(),
        kind: study.instrument.kind().to_string(),
        seed,
        digest: study.digest.clone(),
        engine: crate::results::engine_key(),
        observables: observables.clone(),
        exact: observables
            .iter()
            .map(|(k, v)| (k.clone(), format!("{v:?}")))
            .collect(),
        wall_seconds: (!resumed).then(|| start.elapsed().as_secs_f64()),
        threads,
    };
    let path = dir.join(OBSERVABLES_FILE);
    let text = serde_json::to_string_pretty(&file).map_err(|e| crate::Error::io(&path, e))?;
    feedtwin_core::io::atomic::write_atomic(&path, text.as_bytes())
        .map_err(|e| crate::Error::io(&path, e))?;
    Ok(SeedResult {
        seed,
        observables,
        resumed: false,
        wall_seconds: start.elapsed().as_secs_f64(),
    })
}

/// Mean and sample standard deviation (n − 1; 0 for one value) of `xs`.
pub fn mean_sd(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    if xs.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = xs.iter().sum::<f64>() / n;
    if xs.len() < 2 {
        return (m, 0.0);
    }
    let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, v.sqrt())
}

/// The observables `names` of `results` as a text table: a row per observable, a column per
/// seed and a last column of mean ± sd over the seeds. `cell(name, observables)` gives the
/// text of a cell where the number alone would mislead ([`super::Instrument::cell`]); the
/// last column then holds that text when every seed gives the same, else `mixed`.
pub fn table(
    names: &[String],
    results: &[SeedResult],
    cell: &dyn Fn(&str, &Observables) -> Option<String>,
) -> String {
    let rows: Vec<Vec<String>> = names
        .iter()
        .map(|n| {
            let mut row = vec![n.clone()];
            let texts: Vec<Option<String>> =
                results.iter().map(|r| cell(n, &r.observables)).collect();
            for (r, t) in results.iter().zip(&texts) {
                let v = r.observables.get(n).copied().unwrap_or(f64::NAN);
                row.push(t.clone().unwrap_or_else(|| num(v)));
            }
            let summary = if texts.iter().all(Option::is_some) && !texts.is_empty() {
                if texts.iter().all(|t| *t == texts[0]) {
                    texts[0].clone().unwrap_or_default()
                } else {
                    "mixed".into()
                }
            } else {
                let xs: Vec<f64> = results
                    .iter()
                    .filter_map(|r| r.observables.get(n).copied())
                    .collect();
                let (m, sd) = mean_sd(&xs);
                format!("{} ± {}", num(m), num(sd))
            };
            row.push(summary);
            row
        })
        .collect();
    let mut head = vec!["observable".to_string()];
    head.extend(results.iter().map(|r| format!("seed {}", r.seed)));
    head.push("mean ± sd".into());
    let widths: Vec<usize> = (0..head.len())
        .map(|k| {
            rows.iter()
                .map(|r| r[k].chars().count())
                .chain(std::iter::once(head[k].chars().count()))
                .max()
                .unwrap_or(0)
        })
        .collect();
    let line = |cells: &[String]| {
        let mut s = String::new();
        for (k, (c, w)) in cells.iter().zip(&widths).enumerate() {
            let pad = w - c.chars().count();
            if k == 0 {
                s.push_str(c);
                s.push_str(&" ".repeat(pad));
            } else {
                s.push_str("  ");
                s.push_str(&" ".repeat(pad));
                s.push_str(c);
            }
        }
        s.push('\n');
        s
    };
    let mut s = line(&head);
    for r in &rows {
        s.push_str(&line(r));
    }
    s
}

fn num(v: f64) -> String {
    if v == 0.0 || (v.abs() >= 0.01 && v.abs() < 1e5) {
        format!("{v:.4}")
    } else {
        format!("{v:.3e}")
    }
}

/// Writes `OUT/observables.csv`: a row per seed, then `mean` and `sd` rows.
pub fn write_table(out: &Path, names: &[String], results: &[SeedResult]) -> crate::Result<PathBuf> {
    let mut s = format!("seed,{}\n", names.join(","));
    let row = |label: String, f: &dyn Fn(&String) -> f64| {
        let cells: Vec<String> = names.iter().map(|n| format!("{}", f(n))).collect();
        format!("{label},{}\n", cells.join(","))
    };
    for r in results {
        s.push_str(&row(r.seed.to_string(), &|n| {
            r.observables.get(n).copied().unwrap_or(f64::NAN)
        }));
    }
    let stats = |n: &String| {
        let xs: Vec<f64> = results
            .iter()
            .filter_map(|r| r.observables.get(n).copied())
            .collect();
        mean_sd(&xs)
    };
    s.push_str(&row("mean".into(), &|n| stats(n).0));
    s.push_str(&row("sd".into(), &|n| stats(n).1));
    let path = out.join(TABLE_FILE);
    feedtwin_core::io::atomic::write_atomic(&path, s.as_bytes())
        .map_err(|e| crate::Error::io(&path, e))?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A finished seed whose observables include a NaN (`null` in JSON) reads back with the NaN
    /// and its other values bit for bit, so the seed is reused, not run again.
    #[test]
    fn a_seed_record_with_a_nan_observable_reads_back() {
        let observables: Observables = [("angle".into(), f64::NAN), ("n".into(), 0.1 + 0.2)].into();
        let f = ObservablesFile {
            study: "s".into(),
            kind: "drum".into(),
            seed: 3,
            digest: "d".into(),
            engine: "e".into(),
            exact: observables
                .iter()
                .map(|(k, v)| (k.clone(), format!("{v:?}")))
                .collect(),
            observables,
            wall_seconds: None,
            threads: 1,
        };
        let text = serde_json::to_string_pretty(&f).unwrap();
        assert!(text.contains("null"), "{text}");
        let back: ObservablesFile = serde_json::from_str(&text).expect("the record reads back");
        assert!(back.observables["angle"].is_nan());
        assert!(back.exact["angle"].parse::<f64>().unwrap().is_nan());
        assert_eq!(back.exact["n"].parse::<f64>().unwrap(), 0.1 + 0.2);
    }

    #[test]
    fn mean_and_sample_sd() {
        let (m, sd) = mean_sd(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(m, 2.5);
        // Σ (x − m)² = 5, over n − 1 = 3.
        assert!((sd - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!(mean_sd(&[7.0]), (7.0, 0.0));
    }

    /// A row per observable and a column per seed; a cell the instrument names is its text,
    /// and the summary is the common text or `mixed`.
    #[test]
    fn the_table_has_a_row_per_observable_and_the_instruments_texts() {
        let seed = |seed: u64, a: f64, r: f64| SeedResult {
            seed,
            observables: [("a".to_string(), a), ("r".to_string(), r)].into(),
            resumed: false,
            wall_seconds: 0.0,
        };
        let cell = |n: &str, o: &Observables| (n == "r").then(|| format!("kind {}", o["r"]));
        let t = table(
            &["a".into(), "r".into()],
            &[seed(1, 1.0, 2.0), seed(2, 3.0, 2.0)],
            &cell,
        );
        // Cells are two or more spaces apart.
        let cells = |line: &str| -> Vec<String> {
            line.split("  ")
                .map(str::trim)
                .filter(|c| !c.is_empty())
                .map(String::from)
                .collect()
        };
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 3, "{t}");
        assert_eq!(
            cells(lines[0]),
            ["observable", "seed 1", "seed 2", "mean ± sd"]
        );
        assert_eq!(
            cells(lines[1]),
            ["a", "1.0000", "3.0000", "2.0000 ± 1.4142"]
        );
        assert_eq!(cells(lines[2]), ["r", "kind 2", "kind 2", "kind 2"]);
        let t = table(
            &["r".into()],
            &[seed(1, 1.0, 2.0), seed(2, 3.0, 5.0)],
            &cell,
        );
        let last = t.lines().nth(1).unwrap();
        assert_eq!(cells(last), ["r", "kind 2", "kind 5", "mixed"]);
    }
}
