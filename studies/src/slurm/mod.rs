//! A study as a Slurm job array: one array task per scenario, each running this binary on one
//! scenario index ([`task`], the same [`runner::run_one`] the local pool's workers run) into
//! the same output directory, with the same atomic writes and checkpoints. [`submit_and_wait`]
//! submits the scenarios not yet done, follows the tasks (`squeue` while they are queued or
//! running, the job-completion log for how an ended one ended), resubmits a task that ended
//! without a result so that it resumes from its checkpoint, up to a limit, and finally
//! collects the study ([`runner::collect`]).
//!
//! The submission's files live in `OUT/slurm/`: the study as it was submitted (`study.toml`,
//! and `fidelity` when a preset replaced the study's), the task script (`task.sh`), the
//! list of submitted array jobs (`jobs.txt`, one `JOBID INDEX,INDEX,...` a line, which a later
//! `studies run --executor slurm` reattaches to instead of submitting twice) and each task's
//! output (`JOBID_INDEX.out`). Each running scenario writes `progress.json` into its own
//! directory, which is what the submitting command shows, and its samples as they come
//! (`samples.live`, [`live`]), which is what the terminal UI draws.

use crate::Error;
use crate::events::{Command as Control, Controls, Event};
use crate::results::files;
use crate::runner::{self, RunOptions};
use crate::study::Study;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::mpsc::Sender;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

mod array;
mod batch;
mod live;
pub use array::*;
pub use batch::*;
pub use live::*;

/// The directory of a submission's own files, inside the study's output directory.
pub const SLURM_DIR: &str = "slurm";
/// The study text as submitted.
pub const STUDY_FILE: &str = "study.toml";
/// The fidelity preset that replaced the study's, when one did.
pub const FIDELITY_FILE: &str = "fidelity";
/// The submitted array jobs.
pub const JOBS_FILE: &str = "jobs.txt";
/// A running scenario's progress, in its directory.
pub const PROGRESS_FILE: &str = "progress.json";

/// Looks at the scheduler in a row that may fail before the wait gives up.
const SILENT_POLLS: u32 = 30;

/// How a study is submitted.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SlurmOptions {
    /// `--partition`.
    pub partition: Option<String>,
    /// `--time` of each task (Slurm's formats, e.g. `30`, `2:00:00`).
    pub time: Option<String>,
    /// CPUs of each task, which are its scenario's threads.
    pub cpus_per_task: usize,
    /// Tasks running at once (`%K` of the array), 0 for no limit.
    pub max_parallel: usize,
    /// Further `sbatch` arguments, passed as they are.
    pub sbatch_args: Vec<String>,
    /// Submissions of one scenario at most (the first included).
    pub max_attempts: u32,
    /// Seconds between looks at the scheduler.
    pub poll_s: f64,
}

/// What a running scenario last reported, written atomically into its directory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct ProgressFile {
    /// The task's process id and host.
    pub pid: u32,
    /// Host name.
    pub host: String,
    /// `running`, `done` or `failed`.
    pub state: String,
    /// Current phase.
    pub phase: String,
    /// Simulated time reached (s).
    pub sim_time: f64,
    /// Simulated time it is expected to end at (s).
    pub end_time: f64,
    /// Particles.
    pub particles: usize,
    /// Estimated wall seconds left.
    pub eta_s: f64,
    /// Recent throughput (particle-steps per wall-clock second).
    #[serde(default)]
    pub particle_steps_per_s: f64,
    /// The failure, when failed.
    pub message: String,
}

/// The progress of the scenario in `dir`, if it wrote any.
pub fn read_progress(dir: &Path) -> Option<ProgressFile> {
    serde_json::from_str(&std::fs::read_to_string(dir.join(PROGRESS_FILE)).ok()?).ok()
}

/// Writes `p` into `dir`'s progress file, atomically; a failed write is ignored.
pub fn write_progress(dir: &Path, p: &ProgressFile) {
    // Progress is advisory: a failed write costs a stale line in a front end, not a result.
    if let Ok(text) = serde_json::to_string(p) {
        let _ = feedtwin_core::io::atomic::write_atomic(&dir.join(PROGRESS_FILE), text.as_bytes());
    }
}

/// This machine's host name, for progress files.
pub fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_default()
}

/// One array task: scenario `index` of `study` run into `opts.out_dir` as the local pool runs
/// it (resumed from its checkpoint, or reused when finished), its progress written to
/// [`PROGRESS_FILE`] and its events to stderr (the task's output file). True when the
/// scenario has its result.
pub fn task(study: &Study, opts: &RunOptions, index: usize) -> crate::Result<bool> {
    let s = runner::study_with_fidelity(study, opts.fidelity.as_deref())?;
    let name = s
        .scenarios(1)
        .get(index)
        .map(|x| x.name.clone())
        .ok_or(Error::Index {
            index,
            count: s.scenarios(1).len(),
        })?;
    let dir = opts.out_dir.join(&name);
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let (tx, rx) = std::sync::mpsc::channel();
    let printer = std::thread::spawn({
        let (dir, name) = (dir.clone(), name.clone());
        move || follow(rx, &dir, &name)
    });
    let result = runner::run_one(study, opts, index, &tx, &Controls::new(1));
    drop(tx);
    let _ = printer.join();
    Ok(result?.is_some())
}

/// Prints a task's events and keeps its progress file and its samples file current.
fn follow(rx: std::sync::mpsc::Receiver<Event>, dir: &Path, name: &str) {
    let mut p = ProgressFile {
        pid: std::process::id(),
        host: host(),
        state: "running".into(),
        ..Default::default()
    };
    write_progress(dir, &p);
    let mut last = Instant::now();
    let mut samples: Option<SampleWriter> = None;
    for ev in rx {
        match ev {
            Event::Sample {
                time,
                mass_flow_kg_h,
                fill_pct,
                feed_factor_g_rev,
                ..
            } => {
                if let Some(w) = &mut samples {
                    w.push([time, mass_flow_kg_h, fill_pct, feed_factor_g_rev]);
                }
            }
            Event::Progress {
                sim_time,
                phase,
                particles,
                eta_s,
                end_time,
                particle_steps_per_s,
                ..
            } => {
                (p.sim_time, p.phase, p.particles) = (sim_time, phase, particles);
                (p.eta_s, p.end_time) = (eta_s, end_time);
                p.particle_steps_per_s = particle_steps_per_s;
                if last.elapsed() >= Duration::from_secs(1) {
                    write_progress(dir, &p);
                    last = Instant::now();
                }
            }
            Event::ScenarioStarted { from_time, .. } => {
                samples = Some(SampleWriter::start(dir, &p.host, p.pid, from_time));
                if from_time > 0.0 {
                    eprintln!("{name}: resuming from t = {from_time:.3} s");
                } else {
                    eprintln!("{name}: started");
                }
            }
            Event::ScenarioFinished {
                summary, resumed, ..
            } => {
                p.state = "done".into();
                write_progress(dir, &p);
                eprintln!(
                    "{name}: {} mean {:.2} kg/h ({:.0} s)",
                    if resumed { "already done," } else { "done," },
                    summary.mean_flow_kg_h,
                    summary.wall_seconds
                );
            }
            Event::ScenarioFailed { message, .. } => {
                p.state = "failed".into();
                p.message = message.clone();
                write_progress(dir, &p);
                eprintln!("{name}: FAILED: {message}");
            }
            Event::Log(l) => eprintln!("{l}"),
            _ => {}
        }
    }
}

/// Runs `cmd`, returning its stdout, or a [`Error::Scheduler`] with its stderr.
fn output(cmd: &mut Command) -> crate::Result<String> {
    let line = format!("{cmd:?}").replace('"', "");
    let o = cmd.output().map_err(|e| Error::Scheduler {
        command: line.clone(),
        message: format!("{e} (is Slurm's client installed and on PATH?)"),
    })?;
    if !o.status.success() {
        return Err(Error::Scheduler {
            command: line,
            message: String::from_utf8_lossy(&o.stderr).trim().to_string(),
        });
    }
    Ok(String::from_utf8_lossy(&o.stdout).into_owned())
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |e| Error::io(path, e)
}

/// Writes `bytes` to `path` atomically.
fn write(path: &Path, bytes: &[u8]) -> crate::Result<()> {
    feedtwin_core::io::atomic::write_atomic(path, bytes).map_err(|e| Error::io(path, e))
}

/// A shell word: `s` in single quotes.
pub fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// Writes the submission's study copy and task script into `OUT/slurm/`; returns the script.
pub fn write_submission(study_text: &str, opts: &RunOptions, exe: &Path) -> crate::Result<PathBuf> {
    let d = opts.out_dir.join(SLURM_DIR);
    std::fs::create_dir_all(&d).map_err(io_err(&d))?;
    let d = d.canonicalize().map_err(io_err(&d))?;
    let out = d.parent().unwrap_or(&d).to_path_buf();
    let study = d.join(STUDY_FILE);
    write(&study, study_text.as_bytes())?;
    let fid = d.join(FIDELITY_FILE);
    let mut fidelity_arg = String::new();
    match &opts.fidelity {
        Some(f) => {
            write(&fid, f.as_bytes())?;
            fidelity_arg = format!(" --fidelity {}", quote(f));
        }
        None => {
            let _ = std::fs::remove_file(&fid);
        }
    }
    let script = d.join("task.sh");
    let text = format!(
        "#!/bin/sh\n# One scenario of the study per array task (written by `studies run --executor slurm`).\n\
         exec {} task {} --out {} --index \"$SLURM_ARRAY_TASK_ID\" --jobs \"${{SLURM_CPUS_PER_TASK:-1}}\"{fidelity_arg}\n",
        quote(&exe.display().to_string()),
        quote(&study.display().to_string()),
        quote(&out.display().to_string()),
    );
    write(&script, text.as_bytes())?;
    Ok(script)
}

/// The study and fidelity a submission in `out` was made with (for `studies collect`).
pub fn submitted_study(out: &Path) -> crate::Result<(String, Option<String>)> {
    let d = out.join(SLURM_DIR);
    let p = d.join(STUDY_FILE);
    let text = std::fs::read_to_string(&p).map_err(io_err(&p))?;
    let fidelity = std::fs::read_to_string(d.join(FIDELITY_FILE))
        .ok()
        .map(|f| f.trim().to_string());
    Ok((text, fidelity))
}

/// Submits the scenarios of `study` in `opts.out_dir` that are not done (reattaching to tasks
/// of an earlier submission that are still queued or running), then, when `wait`, follows them
/// to their ends as [`run_array`] does and collects the study. Returns the collected study
/// when it waited.
pub fn submit_and_wait(
    study: &Study,
    study_text: &str,
    opts: &RunOptions,
    o: &SlurmOptions,
    wait: bool,
    report: &mut dyn FnMut(Report),
) -> crate::Result<Option<runner::Collected>> {
    submit_and_follow(study, study_text, opts, o, wait, report, &|_| false)
}

/// [`submit_and_wait`], ending the task of a scenario `cancel` names
/// ([`run_array_with_cancel`]).
fn submit_and_follow(
    study: &Study,
    study_text: &str,
    opts: &RunOptions,
    o: &SlurmOptions,
    wait: bool,
    report: &mut dyn FnMut(Report),
    cancel: &dyn Fn(usize) -> bool,
) -> crate::Result<Option<runner::Collected>> {
    let exe = std::env::current_exe().map_err(io_err(Path::new("studies")))?;
    let script = write_submission(study_text, opts, &exe)?;
    let out = opts.out_dir.as_path();
    let before = runner::collect(study, opts)?;
    let names = scenario_names(study, opts)?;
    let todo: Vec<usize> = (0..names.len())
        .filter(|i| before.results[*i].is_none())
        .collect();
    let jobs = out.join(SLURM_DIR).join(JOBS_FILE);
    run_array_with_cancel(
        &Array {
            script: &script,
            jobs: &jobs,
            name: &study.name,
            labels: &names,
            todo: &todo,
            done: &|i| out.join(&names[i]).join(files::SUMMARY).exists(),
            progress: &|i| read_progress(&out.join(&names[i])),
        },
        o,
        wait,
        report,
        cancel,
    )?;
    if !wait {
        return Ok(None);
    }
    runner::collect(study, opts).map(Some)
}

/// Runs `study` as [`submit_and_wait`] does and tells `events` what the local runner would
/// ([`runner::run_study`]'s events, for the terminal UI): the study, the scenarios already
/// done, each running scenario's progress read from its progress file and its samples from its
/// samples file about twice a second (a resubmitted task's as a fresh start), each one's end
/// as its task ends, and the study's end with the files collected. A scenario whose command
/// in `controls` turns to [`Control::Cancel`] has its task ended (`scancel`, its checkpoint
/// kept, not resubmitted) and is told cancelled; pausing has no Slurm counterpart here and is
/// not read. True when every scenario finished.
pub fn run_study_on_slurm(
    study: &Study,
    study_text: &str,
    opts: &RunOptions,
    o: &SlurmOptions,
    events: Sender<Event>,
    controls: &Controls,
) -> crate::Result<bool> {
    let _ = events.send(runner::study_started(study, opts)?);
    let names = scenario_names(study, opts)?;
    let out = opts.out_dir.clone();
    // Per scenario: whether its end was told, and how far its samples were read. Held while
    // an event about it is sent, so no progress or sample follows its end.
    let followed = Arc::new(Mutex::new(vec![Followed::default(); names.len()]));
    for (i, r) in runner::collect_results(study, opts)?
        .into_iter()
        .enumerate()
    {
        if let Some(r) = r {
            followed.lock().map(|mut f| f[i].ended = true).ok();
            let _ = events.send(Event::ScenarioFinished {
                index: i,
                summary: r.summary,
                resumed: true,
            });
        }
    }
    let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let poller = std::thread::spawn({
        let (events, followed, stop, names, out) = (
            events.clone(),
            followed.clone(),
            stop.clone(),
            names.clone(),
            out.clone(),
        );
        move || {
            let mut last: Vec<Option<ProgressFile>> = vec![None; names.len()];
            while !stop.load(std::sync::atomic::Ordering::SeqCst) {
                for (i, name) in names.iter().enumerate() {
                    let dir = out.join(name);
                    let Ok(mut all) = followed.lock() else { return };
                    let f = &mut all[i];
                    if f.ended {
                        continue;
                    }
                    if let Some(p) = read_progress(&dir).filter(|p| p.state == "running")
                        && last[i].as_ref() != Some(&p)
                    {
                        if !f.started {
                            f.started = true;
                            let _ = events.send(Event::ScenarioStarted {
                                index: i,
                                from_time: p.sim_time,
                            });
                        }
                        let _ = events.send(Event::Progress {
                            index: i,
                            sim_time: p.sim_time,
                            phase: p.phase.clone(),
                            particles: p.particles,
                            particle_steps_per_s: p.particle_steps_per_s,
                            eta_s: p.eta_s,
                            end_time: p.end_time,
                        });
                        last[i] = Some(p);
                    }
                    if f.started {
                        f.send_samples(i, &dir, &events);
                    }
                }
                std::thread::sleep(Duration::from_millis(500));
            }
        }
    });
    let mut report = |r: Report| {
        // A scenario's last samples before its end, then its end.
        let tell = |i: usize, e: Event| {
            if let Ok(mut all) = followed.lock() {
                let f = &mut all[i];
                if !f.ended {
                    f.send_samples(i, &out.join(&names[i]), &events);
                }
                f.ended = true;
                let _ = events.send(e);
            }
        };
        match r {
            Report::Submitted(id, idx) => {
                let _ = events.send(Event::Log(format!(
                    "submitted array job {id}: scenarios {}",
                    array_spec(idx, 0)
                )));
            }
            Report::Done(i, name) => match crate::results::finished(&out.join(name)) {
                Some(r) => tell(
                    i,
                    Event::ScenarioFinished {
                        index: i,
                        summary: r.summary,
                        resumed: false,
                    },
                ),
                None => tell(
                    i,
                    Event::ScenarioFailed {
                        index: i,
                        message: format!("{name}: its summary cannot be read"),
                    },
                ),
            },
            Report::Ended {
                name,
                task,
                how,
                next: Some(n),
            } => {
                let _ = events.send(Event::Log(format!(
                    "{name}: task {task} ended without a result ({how}); resubmitted (attempt {n})"
                )));
            }
            Report::Ended {
                name,
                task,
                how,
                next: None,
            } => {
                if let Some(i) = names.iter().position(|n| n == name) {
                    if controls.get(i) == Control::Cancel {
                        tell(i, Event::ScenarioCancelled { index: i });
                        return;
                    }
                    tell(
                        i,
                        Event::ScenarioFailed {
                            index: i,
                            message: format!(
                                "task {task} ended without a result ({how}); see {}",
                                out.join(SLURM_DIR).join(format!("{task}.out")).display()
                            ),
                        },
                    );
                }
            }
            Report::Progress(..) => {}
        }
    };
    let cancel = |i: usize| controls.get(i) == Control::Cancel;
    let result = submit_and_follow(study, study_text, opts, o, true, &mut report, &cancel);
    stop.store(true, std::sync::atomic::Ordering::SeqCst);
    let _ = poller.join();
    let c = result?.expect("submit_and_wait returns the study when it waits");
    let ok = c.missing.is_empty();
    let _ = events.send(Event::StudyFinished {
        ok,
        outputs: c.outputs,
    });
    Ok(ok)
}

/// What [`run_study_on_slurm`] told a front end about one scenario.
#[derive(Debug, Clone, Default)]
struct Followed {
    /// Its start was told.
    started: bool,
    /// Its end was told: nothing more is.
    ended: bool,
    /// How far its samples were read.
    samples: LiveSamples,
}

impl Followed {
    /// Sends scenario `index`'s samples written into `dir` since the last look, with a fresh
    /// start first when a new attempt replaced the one read before.
    fn send_samples(&mut self, index: usize, dir: &Path, events: &Sender<Event>) {
        let seen = self.samples != LiveSamples::default();
        if let Some(fresh) = self.samples.poll(dir) {
            for e in LiveSamples::events(index, fresh, seen) {
                let _ = events.send(e);
            }
        }
    }
}

/// The names of the scenarios of `study` run with `opts`, in index order (each the name of
/// its directory under `opts.out_dir`).
pub fn scenario_names(study: &Study, opts: &RunOptions) -> crate::Result<Vec<String>> {
    Ok(
        runner::study_with_fidelity(study, opts.fidelity.as_deref())?
            .scenarios(1)
            .into_iter()
            .map(|s| s.name)
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn array_specs_join_runs_of_indices() {
        assert_eq!(array_spec(&[0, 1, 2, 3], 2), "0-3%2");
        assert_eq!(array_spec(&[1, 4, 5, 7], 0), "1,4-5,7");
        assert_eq!(array_spec(&[3], 1), "3%1");
    }

    #[test]
    fn a_shell_word_survives_quotes() {
        assert_eq!(quote("a b"), "'a b'");
        assert_eq!(quote("it's"), r"'it'\''s'");
    }

    #[test]
    fn the_completion_log_names_how_a_task_ended() {
        let d = std::env::temp_dir().join(format!("feedtwin-jobcomp-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let log = d.join("jobcomp.log");
        std::fs::write(
            &log,
            "JobId=2 UserId=root(0) JobState=COMPLETED ArrayJobId=1 ArrayTaskId=0 ExitCode=0:0\n\
             JobId=3 UserId=root(0) JobState=FAILED ArrayJobId=1 ArrayTaskId=1 ExitCode=0:9\n",
        )
        .unwrap();
        assert_eq!(
            ended_as(Some(&log), "1", 1).as_deref(),
            Some("FAILED (exit 0:9)")
        );
        assert_eq!(ended_as(Some(&log), "1", 2), None);
        assert_eq!(ended_as(Some(&log), "11", 1), None);
        let _ = std::fs::remove_dir_all(&d);
    }
}
