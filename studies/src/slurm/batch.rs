//! Several studies' scenarios as one Slurm job array: what a diagnosis submits for each of
//! its rounds (the baseline with the sensitivity runs, each refinement round, the proposal's
//! runs), so that the runs of a round run side by side on the cluster as they do in the local
//! pool. Each task is this binary's hidden `studies study-task`, which reads its entry of the
//! batch's manifest, reparses the study's text, sets its seeds and runs the one scenario
//! exactly as `studies task` does ([`super::task`]: the same result files, checkpoints and
//! progress file in the same directory), so that the studies collected afterwards are the
//! local pool's bit for bit.
//!
//! A batch's files live in its directory (a diagnosis' `WORK/slurm/`): `NAME.json` (the
//! manifest: per task its study's text file, seeds, output directory and scenario index),
//! `NAME.sh` (the task script), `NAME.jobs` (the submitted array jobs) and each task's output
//! `JOBID_INDEX.out`. The name carries a digest of the manifest, so a rerun of the same
//! batch reattaches to its tasks still queued or running, and a changed batch is a new one.
//! Each study's text is kept in its own directory as `slurm/study.toml`.

use super::{Array, Report, SlurmOptions, read_progress};
use crate::Error;
use crate::results::files;
use crate::runner::{self, RunOptions};
use crate::study::{Study, parse_study};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Where a batch goes and what its tasks run.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchSlurm {
    /// The submission's options (`--partition`, `--time`, `--cpus-per-task`, ...).
    pub options: SlurmOptions,
    /// The binary a task runs (`studies`).
    pub exe: PathBuf,
}

/// One study of a batch: what it was parsed from, its seeds and its output directory.
#[derive(Debug, Clone)]
pub struct BatchStudy<'a> {
    /// The study as the front end runs it (its seeds included).
    pub study: &'a Study,
    /// The text it was parsed from (its seeds may differ: `study.seeds` is what runs).
    pub text: &'a str,
    /// The name the text goes by in errors.
    pub file: &'a str,
    /// The study's output directory.
    pub dir: &'a Path,
}

/// One task of a batch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Entry {
    /// The study's text file (absolute).
    study: PathBuf,
    /// The name its text goes by in errors.
    file: String,
    /// The seeds the study runs with.
    seeds: Vec<u64>,
    /// The study's output directory (absolute).
    out: PathBuf,
    /// The scenario's index in the study.
    index: usize,
    /// The scenario's name.
    scenario: String,
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |e| Error::io(path, e)
}

fn write(path: &Path, bytes: &[u8]) -> crate::Result<()> {
    feedtwin_core::io::atomic::write_atomic(path, bytes).map_err(|e| Error::io(path, e))
}

/// Runs every scenario of `studies` without a result as one job array named after `name`
/// (its files in `dir`), follows the tasks to their ends (resubmitting a task that ended
/// without a result, up to `s.options.max_attempts` submissions), then collects each study
/// (its study-level files written as the local runner writes them). `log` hears of each
/// submission, each scenario done and each task that ended without a result. Errors name the
/// scenarios still without a result.
pub fn run_batch(
    studies: &[BatchStudy<'_>],
    s: &BatchSlurm,
    dir: &Path,
    name: &str,
    log: &mut dyn FnMut(&str),
) -> crate::Result<()> {
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let dir = dir.canonicalize().map_err(io_err(dir))?;
    let mut entries = Vec::new();
    let mut done_before = Vec::new();
    let mut outs = Vec::new();
    for b in studies {
        let sd = b.dir.join(super::SLURM_DIR);
        std::fs::create_dir_all(&sd).map_err(io_err(&sd))?;
        let sd = sd.canonicalize().map_err(io_err(&sd))?;
        let out = sd.parent().unwrap_or(&sd).to_path_buf();
        outs.push(out.clone());
        let text_file = sd.join(super::STUDY_FILE);
        write(&text_file, b.text.as_bytes())?;
        let opts = options(&out, s.options.cpus_per_task);
        let results = runner::collect_results(b.study, &opts)?;
        for (index, (sc, r)) in b.study.scenarios(1).iter().zip(results).enumerate() {
            done_before.push(r.is_some());
            entries.push(Entry {
                study: text_file.clone(),
                file: b.file.to_string(),
                seeds: b.study.seeds.clone(),
                out: out.clone(),
                index,
                scenario: sc.name.clone(),
            });
        }
    }
    let text = serde_json::to_string_pretty(&entries).map_err(|e| Error::io(&dir, e))?;
    let digest = format!("{:016x}", feedtwin_core::fnv1a(text.bytes()));
    let batch = format!("{name}-{}", &digest[..8]);
    let manifest = dir.join(format!("{batch}.json"));
    write(&manifest, text.as_bytes())?;
    let script = dir.join(format!("{batch}.sh"));
    let q = |p: &Path| super::quote(&p.display().to_string());
    let body = format!(
        "#!/bin/sh\n# One scenario of the batch `{batch}` per array task.\n\
         exec {} study-task {} --index \"$SLURM_ARRAY_TASK_ID\" --jobs \"${{SLURM_CPUS_PER_TASK:-1}}\"\n",
        q(&s.exe),
        q(&manifest),
    );
    write(&script, body.as_bytes())?;
    let labels: Vec<String> = entries
        .iter()
        .map(|e| e.out.join(&e.scenario).display().to_string())
        .collect();
    let todo: Vec<usize> = (0..entries.len()).filter(|&i| !done_before[i]).collect();
    let scenario_dir = |i: usize| entries[i].out.join(&entries[i].scenario);
    let jobs = dir.join(format!("{batch}.jobs"));
    let mut finished = 0;
    let mut report = |r: Report| match r {
        Report::Submitted(id, idx) => log(&format!(
            "submitted array job {id}: {} scenario{} of batch {batch} -> {}",
            idx.len(),
            if idx.len() == 1 { "" } else { "s" },
            dir.display()
        )),
        Report::Done(_, label) => {
            finished += 1;
            log(&format!("[{finished}/{}] {label}: done", todo.len()));
        }
        Report::Ended {
            name,
            task,
            how,
            next,
        } => log(&format!(
            "{name}: task {task} ended without a result ({how}){}",
            match next {
                Some(k) => format!("; resubmitted, attempt {k}"),
                None => "; not resubmitted".to_string(),
            }
        )),
        Report::Progress(..) => {}
    };
    if !todo.is_empty() {
        super::run_array(
            &Array {
                script: &script,
                jobs: &jobs,
                name: &batch,
                labels: &labels,
                todo: &todo,
                done: &|i| scenario_dir(i).join(files::SUMMARY).exists(),
                progress: &|i| read_progress(&scenario_dir(i)),
            },
            &s.options,
            true,
            &mut report,
        )?;
    }
    let mut missing = Vec::new();
    for (b, out) in studies.iter().zip(&outs) {
        let c = runner::collect(b.study, &options(out, s.options.cpus_per_task))?;
        missing.extend(c.missing.iter().map(|m| out.join(m).display().to_string()));
    }
    if missing.is_empty() {
        Ok(())
    } else {
        Err(Error::RunsFailed(
            missing
                .into_iter()
                .map(|m| format!("{m}: no result after the Slurm batch {batch}"))
                .collect(),
        ))
    }
}

fn options(out: &Path, jobs: usize) -> RunOptions {
    RunOptions {
        out_dir: out.to_path_buf(),
        jobs: jobs.max(1),
        fidelity: None,
    }
}

/// Runs task `index` of the batch `manifest` on `jobs` threads: its study reparsed from its
/// text with its seeds, and its one scenario as [`super::task`] runs it. True when the
/// scenario finished.
pub fn study_task(manifest: &Path, index: usize, jobs: usize) -> crate::Result<bool> {
    let text = std::fs::read_to_string(manifest).map_err(io_err(manifest))?;
    let entries: Vec<Entry> = serde_json::from_str(&text).map_err(|e| Error::io(manifest, e))?;
    let e = entries.get(index).ok_or(Error::Index {
        index,
        count: entries.len(),
    })?;
    let st = std::fs::read_to_string(&e.study).map_err(io_err(&e.study))?;
    let mut study = parse_study(&st, &e.file)?;
    study.seeds = e.seeds.clone();
    super::task(&study, &options(&e.out, jobs), e.index)
}
