//! The instrument runs of a calibration: each run's record keyed by what made it (the
//! instrument's table, the material, the particles, the seed and the engine), so a finished
//! run is reused and an interrupted calibration resumes; the runs go in parallel within a
//! thread budget, or as a Slurm job array ([`super::on_slurm`]), and their observables are
//! read back from the records in task order, so a fresh, a resumed and a cluster's
//! calibration agree exactly.

use crate::instruments::{Instrument, Observables, Specimen};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// One instrument run to do.
pub(super) struct Task<'a> {
    /// The run's directory.
    pub dir: PathBuf,
    /// The instrument at its conditions.
    pub instrument: &'a dyn Instrument,
    /// The instrument's table as TOML, part of the run record's key.
    pub conditions: &'a str,
    /// The material, particles and seed.
    pub specimen: Specimen,
    /// The test it runs (its name).
    pub test: &'a str,
    /// Where its material comes from, which an array task rebuilds it from.
    pub origin: Origin,
}

/// Where a run's material comes from: the calibration's material at parameter values (as
/// their bits, so that a task rebuilds exactly the same material), or a reference's.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub(super) enum Origin {
    /// [`super::Calibration::powder_at`] these values (`f64::to_bits`).
    Point(Vec<u64>),
    /// The reference material of this name, at its fidelity.
    Reference(String),
}

impl Origin {
    /// The origin of a material at parameter values `values`.
    pub fn point(values: &[f64]) -> Self {
        Origin::Point(values.iter().map(|v| v.to_bits()).collect())
    }
}

/// What a run gave: its observables, or why the instrument cannot measure this material at
/// these conditions (a bed that does not settle, a step the engine refuses). Such a failure is
/// a property of the material, as deterministic as the observables, so it is kept in the
/// run's record like them: a resumed calibration does not run it again.
pub(super) type Measured = std::result::Result<Observables, String>;

/// The record of a run: what made it and its observables, or why it could not measure.
#[derive(serde::Serialize, serde::Deserialize)]
struct Record {
    key: String,
    /// JSON has no NaN: an observable a run does not give (NaN, such as a drum's flowing
    /// angle in block rotation) is written as `null` and read back as NaN.
    #[serde(default, deserialize_with = "crate::instruments::nan_as_null")]
    observables: Observables,
    /// Why the run could not measure, when it could not.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    failed: Option<String>,
}

/// Whether a run's error says the material cannot be measured at these conditions (kept as
/// the run's result) rather than that the run could not be done (a file, a cancellation, an
/// input: the calibration stops).
fn is_a_measurement(e: &crate::Error) -> bool {
    use crate::Error as E;
    match e {
        E::Conditions(_) | E::Stopped { .. } | E::Setup { .. } => true,
        E::Material(_) | E::PluginScaled { .. } => true,
        E::Engine(core) => !matches!(core, feedtwin_core::Error::Checkpoint(_)),
        E::Run { source, .. } => is_a_measurement(source),
        _ => false,
    }
}

pub(super) fn record_key(conditions: &str, s: &Specimen) -> String {
    // The material's name (the calibration's) does not change a run: calibrations that share
    // a design at the same conditions share its runs.
    let mut powder = s.powder.clone();
    powder.name.clear();
    serde_json::json!({
        "instrument": conditions,
        "powder": powder,
        "particles": s.particles,
        "seed": s.seed,
        "engine": crate::results::engine_key(),
    })
    .to_string()
}

/// The stored result of a run at `dir` if it was made by this test and specimen.
pub(super) fn stored(dir: &Path, key: &str) -> Option<Measured> {
    let text = std::fs::read_to_string(dir.join("observables.json")).ok()?;
    let r: Record = serde_json::from_str(&text).ok()?;
    (r.key == key).then_some(match r.failed {
        Some(why) => Err(why),
        None => Ok(r.observables),
    })
}

/// Progress lines of a calibration (one per finished run, and a run's own progress at most
/// every 10 s).
pub type Log<'a> = dyn Fn(&str) + Sync + 'a;

/// Runs `task` with `threads` threads and writes its record (keyed `key`) atomically, with
/// its observables or, when the instrument cannot measure the material ([`is_a_measurement`]),
/// why; `progress` hears the run's fraction done.
pub(super) fn run_task(
    t: &Task<'_>,
    key: &str,
    threads: usize,
    progress: &mut dyn FnMut(f64),
) -> crate::Result<()> {
    let mut specimen = t.specimen.clone();
    specimen.threads = threads;
    std::fs::create_dir_all(&t.dir).map_err(|e| crate::Error::io(&t.dir, e))?;
    let r = match t.instrument.measure(&specimen, &t.dir, progress) {
        Ok(observables) => Record {
            key: key.to_string(),
            observables,
            failed: None,
        },
        Err(e) if is_a_measurement(&e) => Record {
            key: key.to_string(),
            observables: Observables::new(),
            failed: Some(e.to_string()),
        },
        Err(source) => {
            return Err(crate::Error::Run {
                dir: t.dir.clone(),
                source: Box::new(source),
            });
        }
    };
    let path = t.dir.join("observables.json");
    let text = serde_json::to_string_pretty(&r).map_err(|e| crate::Error::io(&path, e))?;
    feedtwin_core::io::atomic::write_atomic(&path, text.as_bytes())
        .map_err(|e| crate::Error::io(&path, e))
}

/// Runs `tasks` (skipping finished ones) on `opts.jobs` threads, or as the Slurm array
/// `batch` when `opts.slurm` is given; returns their results in task order, read back from
/// their records so a fresh and a resumed run agree exactly.
pub(super) fn execute(
    tasks: &[Task<'_>],
    opts: &super::RunOptions,
    batch: &str,
    what: &str,
    log: &Log<'_>,
) -> crate::Result<Vec<Measured>> {
    let jobs = if opts.jobs == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        opts.jobs
    };
    let keys: Vec<String> = tasks
        .iter()
        .map(|t| record_key(t.conditions, &t.specimen))
        .collect();
    let todo: Vec<usize> = (0..tasks.len())
        .filter(|&i| stored(&tasks[i].dir, &keys[i]).is_none())
        .collect();
    let reused = tasks.len() - todo.len();
    log(&format!(
        "{what}: {} runs, {reused} already done, {} to run",
        tasks.len(),
        todo.len()
    ));
    if let (Some(s), false) = (&opts.slurm, todo.is_empty()) {
        super::on_slurm::submit(tasks, &keys, &todo, s, &opts.out, batch, log)?;
    } else if !todo.is_empty() {
        let concurrency = jobs.min(todo.len()).max(1);
        let threads_each = (jobs / concurrency).max(1);
        let done = AtomicUsize::new(0);
        let start = Instant::now();
        let first_error: Mutex<Option<crate::Error>> = Mutex::new(None);
        crate::runner::in_parallel(todo.len(), concurrency, |j| {
            let i = todo[j];
            if first_error.lock().map(|e| e.is_some()).unwrap_or(true) {
                return;
            }
            let t = &tasks[i];
            let t0 = Instant::now();
            let mut last = Instant::now();
            let label = t.dir.display().to_string();
            let mut progress = |f: f64| {
                if last.elapsed().as_secs_f64() >= 10.0 {
                    last = Instant::now();
                    log(&format!("  {label}: {:.0} %", 100.0 * f));
                }
            };
            match run_task(t, &keys[i], threads_each, &mut progress) {
                Ok(()) => {
                    let k = done.fetch_add(1, Ordering::SeqCst) + 1;
                    let elapsed = start.elapsed().as_secs_f64();
                    let eta = elapsed / k as f64 * (todo.len() - k) as f64;
                    let how = match stored(&t.dir, &keys[i]) {
                        Some(Err(why)) => format!("could not measure ({why})"),
                        _ => "done".into(),
                    };
                    log(&format!(
                        "[{k}/{}] {label}: {how} in {:.1} s, ETA {eta:.0} s",
                        todo.len(),
                        t0.elapsed().as_secs_f64()
                    ));
                }
                Err(e) => {
                    if let Ok(mut slot) = first_error.lock() {
                        slot.get_or_insert(e);
                    }
                }
            }
        });
        if let Some(e) = first_error.into_inner().ok().flatten() {
            return Err(e);
        }
    }
    tasks
        .iter()
        .zip(&keys)
        .map(|(t, k)| {
            stored(&t.dir, k).ok_or_else(|| {
                crate::Error::io(
                    &t.dir.join("observables.json"),
                    "the run's record is missing or was made by another input",
                )
            })
        })
        .collect()
}

/// The observables of every run in `results`, or an error naming the runs that could not
/// measure (`what`: the batch, such as the reference runs, whose every run is needed).
pub(super) fn all_measured(
    tasks: &[Task<'_>],
    results: Vec<Measured>,
    what: &str,
) -> crate::Result<Vec<Observables>> {
    let failed: Vec<String> = tasks
        .iter()
        .zip(&results)
        .filter_map(|(t, r)| {
            r.as_ref()
                .err()
                .map(|why| format!("{}: {why}", t.dir.display()))
        })
        .collect();
    if !failed.is_empty() {
        return Err(crate::Error::Fit(format!(
            "{} of the {what} could not measure: {}",
            failed.len(),
            failed.join("; ")
        )));
    }
    Ok(results.into_iter().filter_map(|r| r.ok()).collect())
}

/// The mean and sample standard deviation of each observable over `runs`.
pub(super) fn mean_of(runs: &[&Observables]) -> (Observables, Observables) {
    let mut mean = Observables::new();
    let mut sd = Observables::new();
    if let Some(first) = runs.first() {
        for k in first.keys() {
            let v: Vec<f64> = runs.iter().filter_map(|r| r.get(k).copied()).collect();
            let n = v.len() as f64;
            let m = v.iter().sum::<f64>() / n;
            let s = if v.len() > 1 {
                (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
            } else {
                f64::NAN
            };
            mean.insert(k.clone(), m);
            sd.insert(k.clone(), s);
        }
    }
    (mean, sd)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run whose observables include a NaN (written as `null`) is read back, NaN and all,
    /// rather than taken for a missing record and run again.
    #[test]
    fn a_record_with_a_nan_observable_is_read_back() {
        let dir = std::env::temp_dir().join(format!("feedtwin-record-nan-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let r = Record {
            key: "k".into(),
            observables: Observables::from([("angle".into(), f64::NAN), ("n".into(), 2.5)]),
            failed: None,
        };
        let text = serde_json::to_string_pretty(&r).unwrap();
        assert!(text.contains("null"), "{text}");
        std::fs::write(dir.join("observables.json"), text).unwrap();
        let back = stored(&dir, "k")
            .expect("the record is read back")
            .expect("a measured run");
        assert!(back["angle"].is_nan());
        assert_eq!(back["n"], 2.5);
        assert!(stored(&dir, "other").is_none());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
