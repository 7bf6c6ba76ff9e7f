//! The scheduler side of a submission: the `--array` specification, `sbatch` of an array's
//! tasks and the list of submitted jobs, the tasks still queued or running (`squeue`), how an
//! ended task ended (the job-completion log), and [`run_array`], which submits a batch of
//! tasks, follows them to their ends and resubmits one that ended without its result.

use super::*;

/// The `--array` value of `indices` (`0-3`, `1,4,7`) with `%max_parallel`.
pub fn array_spec(indices: &[usize], max_parallel: usize) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut i = 0;
    while i < indices.len() {
        let mut j = i;
        while j + 1 < indices.len() && indices[j + 1] == indices[j] + 1 {
            j += 1;
        }
        parts.push(if j > i {
            format!("{}-{}", indices[i], indices[j])
        } else {
            indices[i].to_string()
        });
        i = j + 1;
    }
    let mut s = parts.join(",");
    if max_parallel > 0 {
        s.push_str(&format!("%{max_parallel}"));
    }
    s
}

/// Submits the array tasks `indices` of `script`, their output files beside `jobs` (the list
/// of submitted array jobs, which gains a line); returns the array job's id.
fn sbatch(
    script: &Path,
    jobs: &Path,
    name: &str,
    indices: &[usize],
    o: &SlurmOptions,
) -> crate::Result<String> {
    let d = jobs.parent().unwrap_or(Path::new("."));
    let mut cmd = Command::new("sbatch");
    cmd.arg("--parsable")
        .arg(format!("--array={}", array_spec(indices, o.max_parallel)))
        .arg(format!("--job-name=feedtwin-{name}"))
        .arg(format!("--output={}/%A_%a.out", d.display()))
        .arg(format!("--cpus-per-task={}", o.cpus_per_task.max(1)));
    if let Some(p) = &o.partition {
        cmd.arg(format!("--partition={p}"));
    }
    if let Some(t) = &o.time {
        cmd.arg(format!("--time={t}"));
    }
    cmd.args(&o.sbatch_args).arg(script);
    let text = output(&mut cmd)?;
    // `--parsable` prints `JOBID` or `JOBID;CLUSTER`.
    let id = text.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.bytes().all(|b| b.is_ascii_digit()) {
        return Err(Error::Scheduler {
            command: "sbatch --parsable".into(),
            message: format!("expected a job id, got `{}`", text.trim()),
        });
    }
    let list = indices
        .iter()
        .map(usize::to_string)
        .collect::<Vec<_>>()
        .join(",");
    let mut all = std::fs::read_to_string(jobs).unwrap_or_default();
    all.push_str(&format!("{id} {list}\n"));
    write(jobs, all.as_bytes())?;
    Ok(id)
}

/// The array jobs listed in `jobs` (submitted before), each with its indices.
fn submitted_jobs(jobs: &Path) -> Vec<(String, Vec<usize>)> {
    let text = std::fs::read_to_string(jobs).unwrap_or_default();
    text.lines()
        .filter_map(|l| {
            let (id, list) = l.split_once(' ')?;
            let idx = list.split(',').filter_map(|x| x.parse().ok()).collect();
            Some((id.to_string(), idx))
        })
        .collect()
}

/// The array tasks of `jobs` that the scheduler still holds (queued, running, completing,
/// requeued or suspended), keyed by (job, index), with their state.
pub fn active_tasks(jobs: &[String]) -> crate::Result<BTreeMap<(String, usize), String>> {
    let mut active = BTreeMap::new();
    if jobs.is_empty() {
        return Ok(active);
    }
    let mut cmd = Command::new("squeue");
    cmd.args(["-h", "-r", "-o", "%i %T", "-j"])
        .arg(jobs.join(","));
    let text = match output(&mut cmd) {
        Ok(t) => t,
        // Jobs the controller has forgotten are simply no longer active.
        Err(Error::Scheduler { message, .. }) if message.contains("Invalid job id") => {
            String::new()
        }
        Err(e) => return Err(e),
    };
    for line in text.lines() {
        let Some((id, state)) = line.trim().split_once(' ') else {
            continue;
        };
        let Some((job, idx)) = id.split_once('_') else {
            continue;
        };
        let Ok(idx) = idx.parse::<usize>() else {
            continue;
        };
        let ended = [
            "COMPLETED",
            "FAILED",
            "CANCELLED",
            "TIMEOUT",
            "PREEMPTED",
            "NODE_FAIL",
            "OUT_OF_MEMORY",
            "BOOT_FAIL",
            "DEADLINE",
        ];
        if !ended.iter().any(|e| state.starts_with(e)) {
            active.insert((job.to_string(), idx), state.to_string());
        }
    }
    Ok(active)
}

/// The job-completion log's file, when the cluster keeps one as text (`jobcomp/filetxt`).
fn jobcomp_log() -> Option<PathBuf> {
    let text = output(Command::new("scontrol").args(["show", "config"])).ok()?;
    let get = |key: &str| {
        text.lines().find_map(|l| {
            let (k, v) = l.split_once('=')?;
            (k.trim() == key).then(|| v.trim().to_string())
        })
    };
    if get("JobCompType")? != "jobcomp/filetxt" {
        return None;
    }
    get("JobCompLoc").map(PathBuf::from)
}

/// How array task `job_idx` ended, from the job-completion log: `STATE (exit CODE)`.
pub(super) fn ended_as(log: Option<&Path>, job: &str, idx: usize) -> Option<String> {
    let text = std::fs::read_to_string(log?).ok()?;
    let want = (format!("ArrayJobId={job}"), format!("ArrayTaskId={idx}"));
    text.lines().rev().find_map(|l| {
        let fields: Vec<&str> = l.split_whitespace().collect();
        if !fields.contains(&want.0.as_str()) || !fields.contains(&want.1.as_str()) {
            return None;
        }
        let get = |k: &str| fields.iter().find_map(|f| f.strip_prefix(k));
        Some(format!(
            "{} (exit {})",
            get("JobState=")?,
            get("ExitCode=").unwrap_or("?")
        ))
    })
}

/// What [`submit_and_wait`] reports as it goes.
pub enum Report<'a> {
    /// Tasks submitted: the array job and the scenario indices.
    Submitted(&'a str, &'a [usize]),
    /// Scenario `index` (named) is done.
    Done(usize, &'a str),
    /// A task ended without a result: scenario, how it ended, and whether it is resubmitted.
    Ended {
        /// Scenario name.
        name: &'a str,
        /// `JOBID_INDEX`.
        task: String,
        /// `STATE (exit CODE)` from the job-completion log, or `unknown`.
        how: String,
        /// The attempt that is submitted next, or None when the limit is reached or the
        /// scenario stopped with an error of its own.
        next: Option<u32>,
    },
    /// A running scenario's progress.
    Progress(&'a str, &'a ProgressFile),
}

/// A job array to run to its end: the task script (run with `SLURM_ARRAY_TASK_ID` set to a
/// task's index), the list of its submitted array jobs, and how to tell a task's outcome from
/// the files it writes.
pub struct Array<'a> {
    /// The task script.
    pub script: &'a Path,
    /// The list of submitted array jobs (`JOBID INDEX,INDEX,...` a line); the tasks' output
    /// files go beside it.
    pub jobs: &'a Path,
    /// The array job's name (after `feedtwin-`).
    pub name: &'a str,
    /// Per index, what the reports call it.
    pub labels: &'a [String],
    /// The indices to run: those without a result.
    pub todo: &'a [usize],
    /// Whether task `index` has its result.
    pub done: &'a dyn Fn(usize) -> bool,
    /// Task `index`'s last progress (a task that stopped with an error of its own has
    /// state `failed`).
    pub progress: &'a dyn Fn(usize) -> Option<ProgressFile>,
}

/// Runs `a.todo` as array tasks of `a.script` (reattaching to tasks of an earlier submission
/// listed in `a.jobs` that are still queued or running), then, when `wait`, follows them to
/// their ends, resubmitting a task that ended without a result (killed, pre-empted, out of
/// time; not one that stopped with an error of its own) up to `o.max_attempts` submissions.
pub fn run_array(
    a: &Array<'_>,
    o: &SlurmOptions,
    wait: bool,
    report: &mut dyn FnMut(Report),
) -> crate::Result<()> {
    run_array_with_cancel(a, o, wait, report, &|_| false)
}

/// [`run_array`], where `cancel(index)` turning true ends index's task (`scancel
/// JOBID_INDEX`, queued or running; its checkpoint is kept) and keeps it from being
/// resubmitted: it ends with [`Report::Ended`] and no next attempt, or [`Report::Done`] when
/// its result came first.
pub fn run_array_with_cancel(
    a: &Array<'_>,
    o: &SlurmOptions,
    wait: bool,
    report: &mut dyn FnMut(Report),
    cancel: &dyn Fn(usize) -> bool,
) -> crate::Result<()> {
    // Index -> (its current task's job, attempts so far).
    let mut flight: BTreeMap<usize, (String, u32)> = BTreeMap::new();
    let earlier: Vec<String> = submitted_jobs(a.jobs).into_iter().map(|j| j.0).collect();
    for (job, idx) in active_tasks(&earlier)?.into_keys() {
        if a.todo.contains(&idx) {
            flight.insert(idx, (job, 1));
        }
    }
    let todo: Vec<usize> = a
        .todo
        .iter()
        .copied()
        .filter(|i| !flight.contains_key(i))
        .collect();
    if !todo.is_empty() {
        let id = sbatch(a.script, a.jobs, a.name, &todo, o)?;
        report(Report::Submitted(&id, &todo));
        for &i in &todo {
            flight.insert(i, (id.clone(), 1));
        }
    }
    if !wait {
        return Ok(());
    }
    let log = jobcomp_log();
    let mut shown = Instant::now();
    let mut silent = 0;
    // The indices whose task was cancelled.
    let mut cancelled = BTreeSet::new();
    while !flight.is_empty() {
        std::thread::sleep(Duration::from_secs_f64(o.poll_s.max(0.1)));
        for (&idx, (job, _)) in &flight {
            if cancel(idx) && cancelled.insert(idx) {
                // A task that has just ended makes scancel fail; its end is seen below either way.
                let _ = output(Command::new("scancel").arg(format!("{job}_{idx}")));
            }
        }
        let jobs: BTreeSet<String> = flight.values().map(|f| f.0.clone()).collect();
        // A controller that does not answer for a while (a restart, a busy moment) is waited
        // for; one that stays silent for [`SILENT_POLLS`] looks in a row ends the wait.
        let active = match active_tasks(&jobs.into_iter().collect::<Vec<_>>()) {
            Ok(a) => {
                silent = 0;
                a
            }
            Err(e) if silent + 1 >= SILENT_POLLS => return Err(e),
            Err(_) => {
                silent += 1;
                continue;
            }
        };
        let mut again = Vec::new();
        for (&idx, (job, attempts)) in &flight {
            if active.contains_key(&(job.clone(), idx)) {
                continue;
            }
            if (a.done)(idx) {
                report(Report::Done(idx, &a.labels[idx]));
                again.push((idx, None));
                continue;
            }
            // A task that stopped with an error of its own would stop the same way again
            // (same input, same bits); only a task that was ended from outside is resubmitted.
            let failed = (a.progress)(idx).filter(|p| p.state == "failed");
            let next =
                (*attempts < o.max_attempts && failed.is_none() && !cancelled.contains(&idx))
                    .then_some(*attempts + 1);
            let mut how = ended_as(log.as_deref(), job, idx).unwrap_or_else(|| "unknown".into());
            if let Some(p) = failed {
                how.push_str(&format!(": {}", p.message));
            }
            report(Report::Ended {
                name: &a.labels[idx],
                task: format!("{job}_{idx}"),
                how,
                next,
            });
            again.push((idx, next));
        }
        let resubmit: Vec<usize> = again
            .iter()
            .filter(|(_, n)| n.is_some())
            .map(|x| x.0)
            .collect();
        let id = if resubmit.is_empty() {
            None
        } else {
            Some(sbatch(a.script, a.jobs, a.name, &resubmit, o)?)
        };
        if let Some(id) = &id {
            report(Report::Submitted(id, &resubmit));
        }
        for (idx, next) in again {
            match (next, &id) {
                (Some(n), Some(id)) => {
                    flight.insert(idx, (id.clone(), n));
                }
                _ => {
                    flight.remove(&idx);
                }
            }
        }
        if shown.elapsed() >= Duration::from_secs(10) {
            shown = Instant::now();
            for &idx in flight.keys() {
                if let Some(p) = (a.progress)(idx)
                    && p.state == "running"
                {
                    report(Report::Progress(&a.labels[idx], &p));
                }
            }
        }
    }
    Ok(())
}
