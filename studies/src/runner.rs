//! The study runner: scenarios in parallel with the thread budget split between and within
//! them, each written atomically into its own directory; a rerun skips finished scenarios and
//! resumes interrupted ones from their checkpoints; study-level tables, analysis and plots are
//! written when every scenario has ended.

use crate::events::{Controls, Event, ScenarioInfo};
use crate::feeder::Scenario;
use crate::feeder::run;
use crate::results::{ScenarioSummary, SummaryFile};
use crate::study::{Outputs, Study};
use feedtwin_geometry::Assembly;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::Sender;
use std::sync::{Arc, Mutex};

/// How to run a study.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOptions {
    /// Output directory.
    pub out_dir: PathBuf,
    /// Worker threads in total (0 = all cores).
    pub jobs: usize,
    /// A fidelity preset replacing the study's, if given.
    pub fidelity: Option<String>,
}

/// Splits `total` threads between `n` scenarios: as many scenarios at once as there are
/// threads (scenarios scale perfectly, threads inside one only about 1.3-1.5× on two cores),
/// and the remainder spread inside them.
pub fn split_threads(total: usize, n: usize) -> (usize, usize) {
    let total = total.max(1);
    let concurrent = n.clamp(1, total);
    (concurrent, (total / concurrent).max(1))
}

/// One scenario to run: the scenario, its directory, the machine it runs in and that
/// machine's fingerprint (a stored result of another engine or machine is not reused).
pub struct ScenarioJob<'a> {
    /// The scenario, with its thread count.
    pub scenario: Scenario,
    /// Its output directory.
    pub dir: PathBuf,
    /// The machine.
    pub asm: &'a Assembly,
    /// [`crate::results::engine_fingerprint`] of the machine.
    pub engine: &'a str,
    /// What the scenario writes besides its summary.
    pub outputs: Outputs,
}

/// Runs `jobs`, `concurrent` at a time, each with its own thread count; a job finished before
/// by the same engine is reused, an interrupted one resumes from its checkpoint. Events carry
/// the job's index in `jobs`, and `controls` is indexed the same way. Returns each job's
/// stored result (None when it failed or was cancelled).
pub fn run_scenarios(
    jobs: &[ScenarioJob],
    concurrent: usize,
    events: &Sender<Event>,
    controls: &Controls,
) -> Vec<Option<SummaryFile>> {
    in_parallel(jobs.len(), concurrent, |i| {
        let job = &jobs[i];
        let (s, dir) = (&job.scenario, &job.dir);
        if let Some(done) = crate::results::finished(dir)
            && same_scenario(&done.scenario, s)
            && done.engine == job.engine
        {
            let _ = events.send(Event::ScenarioFinished {
                index: i,
                summary: done.summary.clone(),
                resumed: true,
            });
            return Some(done);
        }
        match run::run(s, job.asm, dir, i, events, controls, job.outputs) {
            Ok(summary) => {
                let _ = events.send(Event::ScenarioFinished {
                    index: i,
                    summary: summary.clone(),
                    resumed: false,
                });
                crate::results::finished(dir)
            }
            Err(crate::Error::Cancelled(_)) => None,
            Err(e) => {
                let _ = events.send(Event::ScenarioFailed {
                    index: i,
                    message: e.to_string(),
                });
                None
            }
        }
    })
}

/// The work pool every kind of run goes through (feeder scenarios, instrument seeds,
/// calibration runs): tasks `0..n` taken in order by `workers` threads, each as soon as a
/// thread is free, and their results in task order. A task's result does not depend on which
/// thread ran it or when, so neither does the returned list.
pub fn in_parallel<T: Send>(n: usize, workers: usize, task: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<T>>> = Mutex::new((0..n).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..workers.clamp(1, n.max(1)) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= n {
                        break;
                    }
                    let r = task(i);
                    results.lock().expect("no task panics holding the lock")[i] = Some(r);
                }
            });
        }
    });
    results
        .into_inner()
        .expect("no task panics holding the lock")
        .into_iter()
        .map(|r| r.expect("every task ran"))
        .collect()
}

/// A study made ready to run: its scenarios at a thread count, its machine and fingerprint.
struct Prepared {
    scenarios: Vec<Scenario>,
    asm: Assembly,
    engine: String,
}

/// Prepares `study` with `threads` per scenario and makes its output directory.
fn prepare(study: &Study, threads: usize, out_dir: &Path) -> crate::Result<Prepared> {
    let scenarios = study.scenarios(threads);
    let asm = crate::machines::build(&study.geometry, study.fidelity.particle_diameter_m)?;
    let engine = crate::results::engine_fingerprint(&asm);
    std::fs::create_dir_all(out_dir).map_err(|source| crate::Error::Io {
        path: out_dir.to_path_buf(),
        message: source.to_string(),
    })?;
    Ok(Prepared {
        scenarios,
        asm,
        engine,
    })
}

/// The jobs of a prepared study writing into `out_dir`.
fn jobs_of<'a>(p: &'a Prepared, study: &Study, out_dir: &Path) -> Vec<ScenarioJob<'a>> {
    p.scenarios
        .iter()
        .map(|s| ScenarioJob {
            scenario: s.clone(),
            dir: out_dir.join(&s.name),
            asm: &p.asm,
            engine: &p.engine,
            outputs: study.outputs,
        })
        .collect()
}

/// Writes the study-level tables, analysis and plots.
fn write_study(
    study: &Study,
    out_dir: &Path,
    results: &[Option<SummaryFile>],
) -> crate::Result<Vec<String>> {
    crate::report::write_study(study, out_dir, results).map_err(|e| crate::Error::Io {
        path: out_dir.to_path_buf(),
        message: format!("study outputs: {e}"),
    })
}

/// Worker threads in total: `jobs`, or every core for 0.
pub fn total_threads(jobs: usize) -> usize {
    if jobs == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        jobs
    }
}

/// Runs `study`; returns true when every scenario finished. Events go to `events`; `controls`
/// pauses or cancels scenarios.
pub fn run_study(
    study: &Study,
    opts: &RunOptions,
    events: Sender<Event>,
    controls: Arc<Controls>,
) -> crate::Result<bool> {
    let study = study_with_fidelity(study, opts.fidelity.as_deref())?;
    let total = total_threads(opts.jobs);
    let n = study.scenarios(1).len();
    let (concurrent, threads) = split_threads(total, n);
    let prepared = prepare(&study, threads, &opts.out_dir)?;
    let _ = events.send(Event::StudyStarted {
        name: study.name.clone(),
        out_dir: opts.out_dir.display().to_string(),
        scenarios: infos_of(&study, &prepared),
    });
    let jobs = jobs_of(&prepared, &study, &opts.out_dir);
    let results = run_scenarios(&jobs, concurrent, &events, &controls);
    let ok = results.iter().all(Option::is_some);
    let outputs = write_study(&study, &opts.out_dir, &results)?;
    let _ = events.send(Event::StudyFinished { ok, outputs });
    Ok(ok)
}

/// What a front end is told of each scenario of a prepared study.
fn infos_of(study: &Study, prepared: &Prepared) -> Vec<ScenarioInfo> {
    prepared
        .scenarios
        .iter()
        .enumerate()
        .map(|(index, s)| ScenarioInfo {
            index,
            name: s.name.clone(),
            material: study.group_of(s),
            screw_rpm: s.screw_rpm,
            ratio: s.ratio,
            replicate: (index / study.points.len()) as u32,
            point: crate::study::point_name(&study.points[index % study.points.len()]),
            end_time: crate::feeder::scenario::expected_end_time(s, &prepared.asm),
        })
        .collect()
}

/// The [`Event::StudyStarted`] of `study` run with `opts`, for an executor that does not run
/// the scenarios through [`run_study`] (the Slurm executor's front ends).
pub fn study_started(study: &Study, opts: &RunOptions) -> crate::Result<Event> {
    let study = study_with_fidelity(study, opts.fidelity.as_deref())?;
    let prepared = prepare(&study, total_threads(opts.jobs), &opts.out_dir)?;
    Ok(Event::StudyStarted {
        name: study.name.clone(),
        out_dir: opts.out_dir.display().to_string(),
        scenarios: infos_of(&study, &prepared),
    })
}

/// `study` with the fidelity preset `fidelity` in place of its own, if given.
pub fn study_with_fidelity(study: &Study, fidelity: Option<&str>) -> crate::Result<Study> {
    Ok(match fidelity {
        Some(p) => study.clone().with_fidelity(p)?,
        None => study.clone(),
    })
}

/// Runs scenario `index` of `study` alone with `opts.jobs` threads inside it, into its
/// directory below `opts.out_dir`, exactly as the local pool runs it (the same reuse of a
/// finished result and resume from a checkpoint); the unit of work of a scheduler's task.
/// Its events carry index 0 and `controls` has one slot, the scenario's. Returns the stored
/// result, or None when the scenario failed (the failure is an event).
pub fn run_one(
    study: &Study,
    opts: &RunOptions,
    index: usize,
    events: &Sender<Event>,
    controls: &Controls,
) -> crate::Result<Option<SummaryFile>> {
    let study = study_with_fidelity(study, opts.fidelity.as_deref())?;
    let count = study.scenarios(1).len();
    if index >= count {
        return Err(crate::Error::Index { index, count });
    }
    let prepared = prepare(&study, total_threads(opts.jobs), &opts.out_dir)?;
    let mut jobs = jobs_of(&prepared, &study, &opts.out_dir);
    let job = jobs.swap_remove(index);
    let mut result = run_scenarios(std::slice::from_ref(&job), 1, events, controls);
    Ok(result.pop().flatten())
}

/// What a study directory holds: each scenario's stored result (None when missing), in the
/// study's order, and the names of the missing ones.
pub struct Collected {
    /// Per scenario, its result when finished by this engine.
    pub results: Vec<Option<SummaryFile>>,
    /// The names of the scenarios without a result.
    pub missing: Vec<String>,
    /// The study-level files written (empty when some scenario is missing).
    pub outputs: Vec<String>,
}

/// Gathers the results of `study` in `opts.out_dir`, however its scenarios were run, and when
/// every scenario is done writes the study-level tables, analysis and plots as [`run_study`]
/// does at its end; a result of another engine or another scenario counts as missing.
pub fn collect(study: &Study, opts: &RunOptions) -> crate::Result<Collected> {
    let study = study_with_fidelity(study, opts.fidelity.as_deref())?;
    let results = collect_results(&study, opts)?;
    let missing: Vec<String> = study
        .scenarios(1)
        .iter()
        .zip(&results)
        .filter(|(_, r)| r.is_none())
        .map(|(s, _)| s.name.clone())
        .collect();
    let outputs = if missing.is_empty() {
        write_study(&study, &opts.out_dir, &results)?
    } else {
        Vec::new()
    };
    Ok(Collected {
        results,
        missing,
        outputs,
    })
}

/// Each scenario's stored result in `opts.out_dir` (None when missing, or made by another
/// engine or for another scenario), in the study's order; `study` is taken as it is
/// (`opts.fidelity` is not applied) and nothing is written.
pub fn collect_results(
    study: &Study,
    opts: &RunOptions,
) -> crate::Result<Vec<Option<SummaryFile>>> {
    let asm = crate::machines::build(&study.geometry, study.fidelity.particle_diameter_m)?;
    let engine = crate::results::engine_fingerprint(&asm);
    Ok(study
        .scenarios(1)
        .iter()
        .map(|s| {
            crate::results::finished(&opts.out_dir.join(&s.name))
                .filter(|d| same_scenario(&d.scenario, s) && d.engine == engine)
        })
        .collect())
}

/// Runs several studies, each into its directory, as one list of scenarios: the threads are
/// split between the studies as between the scenarios of one study ([`split_threads`]), and
/// each study's share between its own scenarios, so a scenario gets the thread count it would
/// get if the studies ran side by side. Events carry the index of the scenario in the list
/// (the studies' scenarios in order; `offsets[k]` is where study k's begin). Returns, per
/// study, whether every scenario finished.
pub fn run_studies(
    runs: &[(Study, PathBuf)],
    jobs: usize,
    events: &Sender<Event>,
    controls: &Controls,
) -> crate::Result<Vec<bool>> {
    let total = total_threads(jobs);
    let (_, per) = split_threads(total, runs.len());
    let mut prepared = Vec::with_capacity(runs.len());
    for (study, dir) in runs {
        let (_, threads) = split_threads(per, study.scenarios(1).len());
        prepared.push(prepare(study, threads, dir)?);
    }
    let jobs: Vec<ScenarioJob> = prepared
        .iter()
        .zip(runs)
        .flat_map(|(p, (study, dir))| jobs_of(p, study, dir))
        .collect();
    let (concurrent, _) = split_threads(total, jobs.len());
    let results = run_scenarios(&jobs, concurrent, events, controls);
    let mut ok = Vec::with_capacity(runs.len());
    let mut at = 0;
    for (p, (study, dir)) in prepared.iter().zip(runs) {
        let mine = &results[at..at + p.scenarios.len()];
        at += p.scenarios.len();
        write_study(study, dir, mine)?;
        ok.push(mine.iter().all(Option::is_some));
    }
    Ok(ok)
}

/// Number of scenarios of each study, in order: the sizes of [`run_studies`]' index ranges.
pub fn scenario_counts(runs: &[(Study, PathBuf)]) -> Vec<usize> {
    runs.iter().map(|(s, _)| s.scenarios(1).len()).collect()
}

/// A stored result counts for a scenario when everything but the thread count is the same
/// (results do not depend on threads), and it was made by this engine on these meshes
/// (checked beside this, by [`crate::results::engine_fingerprint`]).
fn same_scenario(a: &Scenario, b: &Scenario) -> bool {
    let mut a = a.clone();
    a.threads = b.threads;
    &a == b
}

/// Summaries of a finished study directory, in file order, for commands that only analyse.
pub fn read_results(dir: &Path) -> Vec<(String, ScenarioSummary)> {
    let mut out = Vec::new();
    if let Ok(rd) = std::fs::read_dir(dir) {
        let mut dirs: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
        dirs.sort();
        for d in dirs {
            if let Some(f) = crate::results::finished(&d) {
                out.push((f.scenario.name.clone(), f.summary));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threads_split_between_and_within_scenarios() {
        assert_eq!(split_threads(2, 27), (2, 1));
        assert_eq!(split_threads(2, 1), (1, 2));
        assert_eq!(split_threads(8, 3), (3, 2));
        assert_eq!(split_threads(0, 0), (1, 1));
    }
}
