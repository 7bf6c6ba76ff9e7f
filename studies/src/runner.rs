//! The study runner: scenarios in parallel with the thread budget split between and within
//! them, each written atomically into its own directory; a rerun skips finished scenarios and
//! resumes interrupted ones from their checkpoints; study-level tables, analysis and plots are
//! written when every scenario has ended.

use crate::events::{Controls, Event, ScenarioInfo, ScenarioSummary};
use crate::feeder::run::{self, ScenarioError, SummaryFile};
use crate::study::Study;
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

/// Runs `study`; returns true when every scenario finished. Events go to `events`; `controls`
/// pauses or cancels scenarios.
pub fn run_study(
    study: &Study,
    opts: &RunOptions,
    events: Sender<Event>,
    controls: Arc<Controls>,
) -> anyhow::Result<bool> {
    let study = match &opts.fidelity {
        Some(p) => study.clone().with_fidelity(p)?,
        None => study.clone(),
    };
    let total = if opts.jobs == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        opts.jobs
    };
    let n = study.scenarios(1).len();
    let (concurrent, threads) = split_threads(total, n);
    let scenarios = study.scenarios(threads);
    let asm = crate::machines::build(&study.geometry, study.fidelity.particle_diameter_m)?;
    let engine = run::engine_fingerprint(&asm);
    std::fs::create_dir_all(&opts.out_dir)?;
    let infos: Vec<ScenarioInfo> = scenarios
        .iter()
        .enumerate()
        .map(|(index, s)| ScenarioInfo {
            index,
            name: s.name.clone(),
            material: study.group_of(s),
            screw_rpm: s.screw_rpm,
            ratio: s.ratio,
            replicate: study.seeds.iter().position(|&x| x == s.seed).unwrap_or(0) as u32,
            end_time: crate::feeder::run::expected_end_time(&s.fidelity),
        })
        .collect();
    let _ = events.send(Event::StudyStarted {
        name: study.name.clone(),
        out_dir: opts.out_dir.display().to_string(),
        scenarios: infos,
    });
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<SummaryFile>>> = Mutex::new(vec![None; n]);
    std::thread::scope(|scope| {
        for _ in 0..concurrent {
            let events = events.clone();
            let controls = controls.clone();
            let (next, results, scenarios, asm) = (&next, &results, &scenarios, &asm);
            let engine = &engine;
            let out = &opts.out_dir;
            scope.spawn(move || {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= scenarios.len() {
                        break;
                    }
                    let s = &scenarios[i];
                    let dir = out.join(&s.name);
                    if let Some(done) = run::finished(&dir)
                        && same_scenario(&done.scenario, s)
                        && done.engine == *engine
                    {
                        let _ = events.send(Event::ScenarioFinished {
                            index: i,
                            summary: done.summary.clone(),
                            resumed: true,
                        });
                        results.lock().expect("results lock")[i] = Some(done);
                        continue;
                    }
                    match run::run(s, asm, &dir, i, &events, &controls, study.outputs) {
                        Ok(summary) => {
                            let _ = events.send(Event::ScenarioFinished {
                                index: i,
                                summary: summary.clone(),
                                resumed: false,
                            });
                            results.lock().expect("results lock")[i] = run::finished(&dir);
                        }
                        Err(ScenarioError::Cancelled(_)) => {}
                        Err(e) => {
                            let _ = events.send(Event::ScenarioFailed {
                                index: i,
                                message: e.to_string(),
                            });
                        }
                    }
                }
            });
        }
    });
    let results = results.into_inner().expect("results lock");
    let ok = results.iter().all(Option::is_some);
    let outputs = crate::report::write_study(&study, &opts.out_dir, &results)?;
    let _ = events.send(Event::StudyFinished { ok, outputs });
    Ok(ok)
}

/// A stored result counts for a scenario when everything but the thread count is the same
/// (results do not depend on threads), and it was made by this engine on these meshes
/// (checked beside this, by [`run::engine_fingerprint`]).
fn same_scenario(a: &crate::feeder::Scenario, b: &crate::feeder::Scenario) -> bool {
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
            if let Some(f) = run::finished(&d) {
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
