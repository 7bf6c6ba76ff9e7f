//! The commands beyond one machine: `studies run --executor slurm` (a study as a Slurm job
//! array, followed to its end), the hidden `studies task` each array task runs, and
//! `studies collect DIR` (the study-level outputs once every scenario is done).

use anyhow::{Result, bail};
use feedtwin_studies::runner::{Collected, RunOptions};
use feedtwin_studies::slurm::{self, Report, SlurmOptions};
use feedtwin_studies::study::{Study, parse_study};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Where a study's scenarios run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Executor {
    /// This machine's worker pool.
    Local,
    /// A Slurm job array, one task per scenario.
    Slurm,
}

/// The arguments of `studies run`, `studies calibrate` and `studies tui` that choose and
/// configure the executor.
#[derive(clap::Args, Debug)]
pub struct ExecutorArgs {
    /// Where the scenarios run: this machine's pool, or a Slurm job array (one task per
    /// scenario, submitted with sbatch, followed with squeue).
    #[arg(long, value_enum, default_value_t = Executor::Local)]
    pub executor: Executor,
    /// Slurm: the partition of the tasks.
    #[arg(long)]
    pub partition: Option<String>,
    /// Slurm: the time limit of each task (sbatch's formats: `30`, `2:00:00`, `1-0`).
    #[arg(long)]
    pub time: Option<String>,
    /// Slurm: CPUs of each task, the threads of its scenario.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub cpus_per_task: u32,
    /// Slurm: tasks running at once (the array's `%K`; 0 = as many as the cluster gives).
    #[arg(long, default_value_t = 0)]
    pub max_parallel: usize,
    /// Slurm: a further sbatch argument, passed as it is; repeatable
    /// (`--sbatch-arg=--account=ABC --sbatch-arg=--qos=short`).
    #[arg(long = "sbatch-arg", allow_hyphen_values = true)]
    pub sbatch_args: Vec<String>,
    /// Slurm: submissions of one scenario at most; a task that ends without a result (failed,
    /// pre-empted, out of time) is resubmitted and resumes from its checkpoint.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub max_attempts: u32,
    /// Slurm: submit and return; `studies collect OUT` later builds the study outputs, and
    /// the same `studies run` command reattaches to the tasks still queued or running.
    #[arg(long)]
    pub no_wait: bool,
    /// Slurm: seconds between looks at the scheduler.
    #[arg(long, default_value_t = 2.0, hide = true)]
    pub poll: f64,
}

impl ExecutorArgs {
    /// The Slurm submission these arguments ask for.
    pub fn slurm_options(&self) -> SlurmOptions {
        SlurmOptions {
            partition: self.partition.clone(),
            time: self.time.clone(),
            cpus_per_task: self.cpus_per_task as usize,
            max_parallel: self.max_parallel,
            sbatch_args: self.sbatch_args.clone(),
            max_attempts: self.max_attempts,
            poll_s: self.poll,
        }
    }
}

/// `studies run --executor slurm`.
pub fn run(
    study: &Study,
    text: &str,
    out_dir: PathBuf,
    fidelity: Option<String>,
    a: &ExecutorArgs,
) -> Result<()> {
    let opts = RunOptions {
        out_dir: out_dir.clone(),
        jobs: a.cpus_per_task as usize,
        fidelity,
    };
    let o = a.slurm_options();
    let start = Instant::now();
    let mut on = |r: Report| match r {
        Report::Submitted(id, idx) => eprintln!(
            "submitted array job {id}: scenarios {} -> {}",
            slurm::array_spec(idx, 0),
            out_dir.display()
        ),
        Report::Done(i, name) => eprintln!("[{i}] {name}: done"),
        Report::Ended {
            name,
            task,
            how,
            next,
        } => match next {
            Some(n) => eprintln!(
                "{name}: task {task} ended without a result ({how}); resubmitting from its \
                 checkpoint (attempt {n} of {})",
                o.max_attempts
            ),
            None => eprintln!(
                "{name}: task {task} ended without a result ({how}); not resubmitted (at most \
                 {} attempts, none after an error of the scenario's own; see {}/slurm/{task}.out)",
                o.max_attempts,
                out_dir.display()
            ),
        },
        Report::Progress(name, p) => eprintln!(
            "{name}: {} t = {:.3}/{:.2} s, {} particles, ETA {:.0} s (on {}, pid {})",
            p.phase, p.sim_time, p.end_time, p.particles, p.eta_s, p.host, p.pid
        ),
    };
    let collected = slurm::submit_and_wait(study, text, &opts, &o, !a.no_wait, &mut on)?;
    let Some(c) = collected else {
        eprintln!(
            "not waiting: `squeue --me` shows the tasks, `studies collect {}` builds the \
             study outputs when they are done",
            out_dir.display()
        );
        return Ok(());
    };
    eprintln!("study ended in {:.0} s", start.elapsed().as_secs_f64());
    finish(&c, &out_dir)
}

/// Prints a collected study: the files written, the results table, and the missing scenarios
/// as an error.
fn finish(c: &Collected, out_dir: &Path) -> Result<()> {
    for o in &c.outputs {
        eprintln!("wrote {o}");
    }
    let rows: Vec<_> = c
        .results
        .iter()
        .flatten()
        .map(|r| {
            (
                r.scenario.name.as_str(),
                r.scenario.screw_rpm,
                r.scenario.ratio,
                &r.summary,
            )
        })
        .collect();
    crate::run_cmd::print_table(&rows);
    if !c.missing.is_empty() {
        bail!(
            "{} of {} scenarios have no result: {}; rerun the same command to run them (finished \
             ones are kept), then `studies collect {}`",
            c.missing.len(),
            c.results.len(),
            c.missing.join(", "),
            out_dir.display()
        );
    }
    Ok(())
}

/// `studies task`: one scenario of a submitted study, as an array task runs it.
pub fn task(
    file: &Path,
    out: PathBuf,
    index: usize,
    jobs: usize,
    fidelity: Option<String>,
) -> Result<()> {
    let text = std::fs::read_to_string(file)
        .map_err(|e| anyhow::anyhow!("cannot read the study file {}: {e}", file.display()))?;
    let study = parse_study(&text, &file.display().to_string())?;
    let opts = RunOptions {
        out_dir: out,
        jobs,
        fidelity,
    };
    if !slurm::task(&study, &opts, index)? {
        bail!("scenario {index} has no result; its checkpoint is kept for the next attempt");
    }
    Ok(())
}

/// `studies study-task MANIFEST --index I`: one scenario of a batch of several studies (a
/// diagnosis' round on Slurm, `feedtwin_studies::slurm::run_batch`).
pub fn study_task(manifest: &Path, index: usize, jobs: usize) -> Result<()> {
    if !slurm::study_task(manifest, index, jobs)? {
        bail!(
            "task {index} of {} has no result; its checkpoint is kept for the next attempt",
            manifest.display()
        );
    }
    Ok(())
}

/// `studies collect DIR`: the study outputs of a study directory when every scenario is done;
/// the study is the one submitted into DIR, or `study` for a directory the local pool wrote.
pub fn collect(dir: &Path, study: Option<&Path>, fidelity: Option<String>) -> Result<()> {
    let (study, fidelity) = match study {
        Some(f) => (crate::study_file::load(f)?, fidelity),
        None => {
            let (text, submitted) = slurm::submitted_study(dir).map_err(|e| {
                anyhow::anyhow!(
                    "{e}\n{} holds no submitted study; name the study file with --study FILE",
                    dir.display()
                )
            })?;
            let name = dir.join(slurm::SLURM_DIR).join(slurm::STUDY_FILE);
            (
                parse_study(&text, &name.display().to_string())?,
                fidelity.or(submitted),
            )
        }
    };
    let opts = RunOptions {
        out_dir: dir.to_path_buf(),
        jobs: 1,
        fidelity,
    };
    let c = feedtwin_studies::runner::collect(&study, &opts)?;
    finish(&c, dir)
}
