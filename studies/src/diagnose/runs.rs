//! The engine runs a diagnosis makes: the baseline, one sensitivity run per candidate and
//! the verification runs at fitted strengths, each round as one list of scenarios through the
//! study runner ([`crate::runner::run_studies`]) or, with a Slurm executor, as one job array
//! ([`crate::slurm::run_batch`]).

use crate::events::{Controls, Event};
use crate::runner::{run_studies, scenario_counts};
use crate::study::Study;
use std::path::{Path, PathBuf};
use std::sync::mpsc::Receiver;
use std::time::Instant;

/// Runs `study` into `dir` on this machine without a front end; true when every scenario
/// finished. A scenario this engine finished before is reused (the runner skips it).
pub fn run_quiet(study: &Study, dir: &Path, jobs: usize) -> crate::Result<bool> {
    run_local(&[(study.clone(), dir.to_path_buf())], jobs, false).map(|()| true)
}

/// One engine run of a diagnosis: the study (its replicates' seeds set), the text it was
/// parsed from and the name that text goes by, and its directory.
#[derive(Debug, Clone)]
pub struct Run {
    /// The study as it runs.
    pub study: Study,
    /// Its text (a Slurm task parses it again and sets the study's seeds).
    pub text: String,
    /// The name of the text in errors.
    pub file: String,
    /// The output directory.
    pub dir: PathBuf,
}

/// Runs a round of a diagnosis' runs: on this machine's pool within `opts.jobs`, or with
/// `opts.slurm` as one Slurm job array named `batch` (files in `WORK/slurm/`); with
/// `opts.progress`, a line on stderr per study ended (locally) or per submission and scenario
/// done (on Slurm).
pub fn run_round(runs: &[Run], opts: &super::DiagnoseOptions, batch: &str) -> crate::Result<()> {
    match &opts.slurm {
        None => {
            let pairs: Vec<(Study, PathBuf)> = runs
                .iter()
                .map(|r| (r.study.clone(), r.dir.clone()))
                .collect();
            run_local(&pairs, opts.jobs, opts.progress)
        }
        Some(s) => {
            let studies: Vec<crate::slurm::BatchStudy<'_>> = runs
                .iter()
                .map(|r| crate::slurm::BatchStudy {
                    study: &r.study,
                    text: &r.text,
                    file: &r.file,
                    dir: &r.dir,
                })
                .collect();
            let progress = opts.progress;
            crate::slurm::run_batch(
                &studies,
                s,
                &opts.work_dir.join(crate::slurm::SLURM_DIR),
                batch,
                &mut |line| {
                    if progress {
                        eprintln!("{line}");
                    }
                },
            )
        }
    }
}

/// What became of one study's scenarios, gathered from the runner's events.
#[derive(Default)]
struct Tally {
    /// Scenarios that ended (finished, reused or failed).
    ended: usize,
    /// Of those, reused from a stored result.
    reused: usize,
    /// Why scenarios failed.
    failures: Vec<String>,
    /// When its first scenario was heard of.
    started: Option<Instant>,
}

/// Runs several studies on this machine, their scenarios as one list through the runner; with
/// `progress`, one line on stderr as each study ends (the runs take minutes and say nothing
/// otherwise).
pub fn run_local(runs: &[(Study, PathBuf)], jobs: usize, progress: bool) -> crate::Result<()> {
    let counts = scenario_counts(runs);
    let n: usize = counts.iter().sum();
    let (tx, rx) = std::sync::mpsc::channel();
    let controls = Controls::new(n);
    let (ok, tallies) = std::thread::scope(|scope| {
        let listener = scope.spawn(|| listen(rx, runs, &counts, progress));
        let ok = run_studies(runs, jobs, &tx, &controls);
        drop(tx);
        (ok, listener.join().expect("event listener"))
    });
    let ok = ok?;
    let mut failed = Vec::new();
    for (((_, dir), done), t) in runs.iter().zip(ok).zip(tallies) {
        if !t.failures.is_empty() {
            // A failed scenario's reason travels only as an event: keep it in the error.
            failed.push(format!("{}: {}", dir.display(), t.failures.join("; ")));
        } else if !done {
            failed.push(format!("{}: not every scenario finished", dir.display()));
        }
    }
    if failed.is_empty() {
        Ok(())
    } else {
        Err(crate::Error::RunsFailed(failed))
    }
}

/// Follows the runner's events until it is done: tallies each study's scenarios and, with
/// `progress`, prints one line per study as its last scenario ends.
fn listen(
    rx: Receiver<Event>,
    runs: &[(Study, PathBuf)],
    counts: &[usize],
    progress: bool,
) -> Vec<Tally> {
    let mut tallies: Vec<Tally> = counts.iter().map(|_| Tally::default()).collect();
    let study_of = |index: usize| {
        let mut at = 0;
        counts.iter().position(|&c| {
            at += c;
            index < at
        })
    };
    let mut done = 0;
    for e in rx {
        let (index, ended) = match &e {
            Event::ScenarioStarted { index, .. } | Event::Progress { index, .. } => (*index, false),
            Event::ScenarioFinished { index, .. } | Event::ScenarioFailed { index, .. } => {
                (*index, true)
            }
            _ => continue,
        };
        let Some(k) = study_of(index) else { continue };
        let t = &mut tallies[k];
        t.started.get_or_insert_with(Instant::now);
        match e {
            Event::ScenarioFinished { resumed: true, .. } => t.reused += 1,
            Event::ScenarioFailed { message, .. } => t.failures.push(message),
            _ => {}
        }
        if !ended {
            continue;
        }
        t.ended += 1;
        if progress && t.ended == counts[k] {
            done += 1;
            let secs = t.started.map_or(0.0, |s| s.elapsed().as_secs_f64());
            eprintln!(
                "[{done}/{}] {}: {}",
                runs.len(),
                runs[k].1.display(),
                if !t.failures.is_empty() {
                    "failed".to_string()
                } else if t.reused == counts[k] {
                    "finished before, reused".to_string()
                } else {
                    format!("finished in {secs:.0} s")
                }
            );
        }
    }
    tallies
}
