//! Runs an instrument study: one run per seed, each in `OUT/seed_<seed>/` with its records and
//! `observables.json` (written last, atomically: it marks the seed finished, and a rerun with
//! the same study text and engine reuses it), seeds in parallel on a thread budget, and the
//! table of observables per seed with the mean ± sd over seeds (`OUT/observables.csv`).

use super::study::InstrumentStudy;
use super::{InstrumentError, Observables};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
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
    observables: Observables,
    /// The same values as Rust's shortest round-trip text, read back bit for bit (a JSON
    /// number may be read back one unit in the last place off).
    exact: std::collections::BTreeMap<String, String>,
}

/// The directory of seed `seed`'s run.
pub fn seed_dir(out: &Path, seed: u64) -> PathBuf {
    out.join(format!("seed_{seed}"))
}

/// The observables of a finished run of `study` at `seed` under `out`, if there is one of the
/// same study text and engine.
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

/// Runs every seed of `study` under `out` on `jobs` threads in total (0 = all cores): as many
/// seeds at once as the budget allows, the rest of the budget to each run's engine (which
/// gives the same result on any thread count). Results in seed order.
pub fn run(
    study: &InstrumentStudy,
    out: &Path,
    jobs: usize,
    on: &(dyn Fn(Event) + Sync),
) -> Vec<Result<SeedResult, String>> {
    let jobs = if jobs == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        jobs
    };
    let n = study.seeds.len();
    let workers = jobs.min(n).max(1);
    let threads = (jobs / workers).max(1);
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<SeedResult, String>>>> = Mutex::new(vec![None; n]);
    std::thread::scope(|sc| {
        for _ in 0..workers {
            sc.spawn(|| {
                loop {
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    if k >= n {
                        break;
                    }
                    let seed = study.seeds[k];
                    let r = run_seed(study, out, seed, threads, on);
                    match &r {
                        Ok(s) => on(Event::Finished(s.clone())),
                        Err(m) => on(Event::Failed {
                            seed,
                            message: m.clone(),
                        }),
                    }
                    results.lock().expect("no panic holds the lock")[k] = Some(r);
                }
            });
        }
    });
    results
        .into_inner()
        .expect("no panic holds the lock")
        .into_iter()
        .map(|r| r.expect("every seed ran"))
        .collect()
}

fn run_seed(
    study: &InstrumentStudy,
    out: &Path,
    seed: u64,
    threads: usize,
    on: &(dyn Fn(Event) + Sync),
) -> Result<SeedResult, String> {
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
    let specimen = study.specimen(seed, threads);
    let observables = study
        .instrument
        .measure(&specimen, &dir, &mut |fraction| {
            on(Event::Progress { seed, fraction })
        })
        .map_err(|e| e.to_string())?;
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
    };
    let path = dir.join(OBSERVABLES_FILE);
    let text = serde_json::to_string_pretty(&file).map_err(|e| e.to_string())?;
    feedtwin_core::io::atomic::write_atomic(&path, text.as_bytes()).map_err(|e| {
        InstrumentError::Io {
            source: std::io::Error::other(e.to_string()),
            path: path.clone(),
        }
        .to_string()
    })?;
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

/// The observables `names` of `results` as a text table, a row per seed and a last row of
/// mean ± sd over the seeds.
pub fn table(names: &[String], results: &[SeedResult]) -> String {
    let w = names.iter().map(|n| n.len().max(12)).collect::<Vec<_>>();
    let mut s = format!("{:<10}", "seed");
    for (n, w) in names.iter().zip(&w) {
        s.push_str(&format!(" {n:>w$}"));
    }
    s.push('\n');
    for r in results {
        s.push_str(&format!("{:<10}", r.seed));
        for (n, w) in names.iter().zip(&w) {
            let v = r.observables.get(n).copied().unwrap_or(f64::NAN);
            s.push_str(&format!(" {:>w$}", num(v)));
        }
        s.push('\n');
    }
    s.push_str(&format!("{:<10}", "mean ± sd"));
    for (n, w) in names.iter().zip(&w) {
        let xs: Vec<f64> = results
            .iter()
            .filter_map(|r| r.observables.get(n).copied())
            .collect();
        let (m, sd) = mean_sd(&xs);
        s.push_str(&format!(" {:>w$}", format!("{} ± {}", num(m), num(sd))));
    }
    s.push('\n');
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
pub fn write_table(
    out: &Path,
    names: &[String],
    results: &[SeedResult],
) -> Result<PathBuf, InstrumentError> {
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
    feedtwin_core::io::atomic::write_atomic(&path, s.as_bytes()).map_err(|e| {
        InstrumentError::Io {
            source: std::io::Error::other(e.to_string()),
            path: path.clone(),
        }
    })?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_sample_sd() {
        let (m, sd) = mean_sd(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(m, 2.5);
        // Σ (x − m)² = 5, over n − 1 = 3.
        assert!((sd - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!(mean_sd(&[7.0]), (7.0, 0.0));
    }
}
