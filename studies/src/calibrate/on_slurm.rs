//! A calibration's instrument runs as Slurm job arrays: each batch of runs (the reference, a
//! design round, the verification) that is not done is one array, each task one run, through
//! the same [`crate::slurm::run_array`] as a study's scenarios (reattach, resubmission of a
//! task ended from outside, up to a limit). A task is this binary's hidden `studies
//! calibrate-task`, which reloads the calibration file, rebuilds its run from the batch's
//! manifest and runs it exactly as the local pool does ([`execute::run_task`]: the same
//! record, keyed by the same input, written atomically into the same directory), so the
//! calibration that reads the records back is the local one bit for bit.
//!
//! A batch's files live in `OUT/slurm/`: `BATCH.json` (the manifest: every run of the batch in
//! task order, its directory below `OUT`, test, seed and where its material comes from),
//! `BATCH.sh` (the task script), `BATCH.jobs` (the submitted array jobs) and each task's
//! output `JOBID_INDEX.out`. A running task writes `progress.json` into its run's directory
//! (its fraction done as `sim_time` of an `end_time` of 1).

use super::execute::{self, Log, Origin, Task};
use super::{Calibration, Target};
use crate::Error;
use crate::instruments::Specimen;
use crate::slurm::{self, Array, ProgressFile, Report, SlurmOptions};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The directory of the batches' files, inside the calibration's output directory.
pub const SLURM_DIR: &str = "slurm";

/// How a calibration's runs go to Slurm.
#[derive(Debug, Clone, PartialEq)]
pub struct SlurmRun {
    /// The submission's options (`--partition`, `--time`, `--cpus-per-task`, ...).
    pub options: SlurmOptions,
    /// The calibration file, which every task reloads (an absolute path).
    pub file: PathBuf,
    /// The binary a task runs (`studies`).
    pub exe: PathBuf,
}

/// One run of a batch, as its task finds it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
struct Entry {
    /// The run's directory, below the output directory.
    dir: PathBuf,
    /// The test.
    test: String,
    /// The seed.
    seed: u64,
    /// Where its material comes from.
    origin: Origin,
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |e| Error::io(path, e)
}

fn manifest_path(out: &Path, batch: &str) -> PathBuf {
    out.join(SLURM_DIR).join(format!("{batch}.json"))
}

/// Runs the tasks `todo` of `tasks` (their record keys `keys`) as the Slurm array `batch`,
/// follows them to their ends and returns when every one has its record, or with an error
/// naming those that have none.
pub(super) fn submit(
    tasks: &[Task<'_>],
    keys: &[String],
    todo: &[usize],
    s: &SlurmRun,
    out: &Path,
    batch: &str,
    log: &Log<'_>,
) -> crate::Result<()> {
    let d = out.join(SLURM_DIR);
    std::fs::create_dir_all(&d).map_err(io_err(&d))?;
    let d = d.canonicalize().map_err(io_err(&d))?;
    let abs_out = d.parent().unwrap_or(&d).to_path_buf();
    let entries: Vec<Entry> = tasks
        .iter()
        .map(|t| Entry {
            dir: t.dir.strip_prefix(out).unwrap_or(&t.dir).to_path_buf(),
            test: t.test.to_string(),
            seed: t.specimen.seed,
            origin: t.origin.clone(),
        })
        .collect();
    let manifest = manifest_path(&abs_out, batch);
    let text = serde_json::to_string_pretty(&entries).map_err(|e| Error::io(&manifest, e))?;
    feedtwin_core::io::atomic::write_atomic(&manifest, text.as_bytes())
        .map_err(|e| Error::io(&manifest, e))?;
    let script = d.join(format!("{batch}.sh"));
    let q = |p: &Path| slurm::quote(&p.display().to_string());
    let body = format!(
        "#!/bin/sh\n# One run of the calibration's batch `{batch}` per array task (written by \
         `studies calibrate --executor slurm`).\n\
         exec {} calibrate-task {} --out {} --batch {} --index \"$SLURM_ARRAY_TASK_ID\" --jobs \"${{SLURM_CPUS_PER_TASK:-1}}\"\n",
        q(&s.exe),
        q(&s.file),
        q(&abs_out),
        slurm::quote(batch),
    );
    feedtwin_core::io::atomic::write_atomic(&script, body.as_bytes())
        .map_err(|e| Error::io(&script, e))?;
    let jobs = d.join(format!("{batch}.jobs"));
    let labels: Vec<String> = tasks.iter().map(|t| t.dir.display().to_string()).collect();
    let done = |i: usize| execute::stored(&tasks[i].dir, &keys[i]).is_some();
    let progress = |i: usize| slurm::read_progress(&tasks[i].dir);
    let start = Instant::now();
    let mut finished = 0;
    let max_attempts = s.options.max_attempts;
    let mut report = |r: Report| match r {
        Report::Submitted(id, idx) => log(&format!(
            "submitted array job {id}: runs {} of {batch} -> {}",
            slurm::array_spec(idx, 0),
            d.display()
        )),
        Report::Done(_, label) => {
            finished += 1;
            let elapsed = start.elapsed().as_secs_f64();
            let eta = elapsed / finished as f64 * (todo.len() - finished) as f64;
            log(&format!(
                "[{finished}/{}] {label}: done, ETA {eta:.0} s",
                todo.len()
            ));
        }
        Report::Ended {
            name,
            task,
            how,
            next,
        } => log(&match next {
            Some(n) => format!(
                "{name}: task {task} ended without a result ({how}); resubmitted (attempt {n} \
                 of {max_attempts})"
            ),
            None => format!(
                "{name}: task {task} ended without a result ({how}); not resubmitted (see {}/{task}.out)",
                d.display()
            ),
        }),
        Report::Progress(label, p) => log(&format!(
            "  {label}: {:.0} % (on {}, pid {})",
            100.0 * p.sim_time,
            p.host,
            p.pid
        )),
    };
    let name = format!("cal-{batch}");
    slurm::run_array(
        &Array {
            script: &script,
            jobs: &jobs,
            name: &name,
            labels: &labels,
            todo,
            done: &done,
            progress: &progress,
        },
        &s.options,
        true,
        &mut report,
    )?;
    let missing: Vec<String> = todo
        .iter()
        .filter(|&&i| !done(i))
        .map(|&i| match progress(i).filter(|p| p.state == "failed") {
            Some(p) => format!("{}: {}", labels[i], p.message),
            None => format!("{}: no result", labels[i]),
        })
        .collect();
    if !missing.is_empty() {
        return Err(Error::Scheduler {
            command: format!("the Slurm array of {batch}"),
            message: format!(
                "{} of {} runs have no result ({}); the tasks' output is in {}; the same \
                 command runs them again (finished runs are kept)",
                missing.len(),
                todo.len(),
                missing.join("; "),
                d.display()
            ),
        });
    }
    Ok(())
}

/// One array task: run `index` of the batch `batch` of the calibration `cal` into `out`, with
/// `jobs` threads, its progress in the run's `progress.json`. True when the run has its record
/// (made now, or found made by the same input).
pub fn task(
    cal: &Calibration,
    out: &Path,
    batch: &str,
    index: usize,
    jobs: usize,
) -> crate::Result<bool> {
    let path = manifest_path(out, batch);
    let text = std::fs::read_to_string(&path).map_err(io_err(&path))?;
    let entries: Vec<Entry> = serde_json::from_str(&text).map_err(|e| Error::io(&path, e))?;
    let e = entries.get(index).ok_or(Error::Index {
        index,
        count: entries.len(),
    })?;
    let bad = |what: String| Error::io(&path, what);
    let test = cal
        .tests
        .iter()
        .find(|t| t.name == e.test)
        .ok_or_else(|| bad(format!("the calibration has no test `{}`", e.test)))?;
    let (powder, particles) = match &e.origin {
        Origin::Point(bits) => {
            let values: Vec<f64> = bits.iter().map(|b| f64::from_bits(*b)).collect();
            if values.len() != cal.parameters.len() {
                return Err(bad(format!(
                    "run {index} has {} parameter values, the calibration {} parameters",
                    values.len(),
                    cal.parameters.len()
                )));
            }
            (cal.powder_at(&values)?, cal.fidelity.clone())
        }
        Origin::Reference(name) => {
            let r = cal
                .references
                .get(name)
                .ok_or_else(|| bad(format!("the calibration has no reference `{name}`")))?;
            if !matches!(&test.target, Target::Reference { name: n, .. } if n == name) {
                return Err(bad(format!(
                    "test `{}` is not fitted to the reference `{name}`",
                    test.name
                )));
            }
            (r.powder.clone(), r.fidelity.clone())
        }
    };
    let t = Task {
        dir: out.join(&e.dir),
        instrument: test.instrument.as_ref(),
        conditions: &test.conditions,
        specimen: Specimen {
            powder,
            particles,
            seed: e.seed,
            threads: 1,
        },
        test: &test.name,
        origin: e.origin.clone(),
    };
    let key = execute::record_key(t.conditions, &t.specimen);
    if execute::stored(&t.dir, &key).is_some() {
        return Ok(true);
    }
    std::fs::create_dir_all(&t.dir).map_err(io_err(&t.dir))?;
    let mut p = ProgressFile {
        pid: std::process::id(),
        host: slurm::host(),
        state: "running".into(),
        phase: "measure".into(),
        end_time: 1.0,
        ..Default::default()
    };
    slurm::write_progress(&t.dir, &p);
    let mut last = Instant::now();
    let mut shown = p.clone();
    let result = execute::run_task(&t, &key, jobs.max(1), &mut |f| {
        if last.elapsed().as_secs_f64() >= 1.0 {
            last = Instant::now();
            shown.sim_time = f;
            slurm::write_progress(&t.dir, &shown);
        }
    });
    match result {
        Ok(()) => {
            p.state = "done".into();
            p.sim_time = 1.0;
            slurm::write_progress(&t.dir, &p);
            Ok(true)
        }
        Err(err) => {
            p.state = "failed".into();
            p.message = err.to_string();
            slurm::write_progress(&t.dir, &p);
            Err(err)
        }
    }
}
