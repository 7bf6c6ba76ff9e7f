//! `studies calibrate`: fits material parameters to bulk tests (studies/CALIBRATE.md), with one
//! progress line per finished run on stderr and the best set, its uncertainty and whether it is
//! unique on stdout; a rerun reuses every finished run. With `--executor slurm` each batch of
//! runs is a Slurm job array whose tasks are the hidden `studies calibrate-task`.

use crate::slurm_cmd::{Executor, ExecutorArgs};
use anyhow::{Context, Result, bail};
use feedtwin_studies::calibrate::on_slurm::SlurmRun;
use feedtwin_studies::calibrate::{self, RunOptions, report};
use std::path::{Path, PathBuf};

/// The arguments of `studies calibrate`.
#[derive(clap::Args)]
pub struct CalibrateArgs {
    /// The calibration file (TOML, see studies/CALIBRATE.md).
    pub file: PathBuf,
    /// Output directory (default: results/calibrate/<name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write the calibrated `[materials.NAME]` table to this TOML file.
    #[arg(long)]
    pub apply: Option<PathBuf>,
    /// Worker threads in total, split between and within runs (0 = all cores).
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    #[command(flatten)]
    pub exec: ExecutorArgs,
}

/// `studies plan` of a calibration file: the cost of each batch, probed.
pub fn plan(file: &Path, out: Option<PathBuf>, jobs: usize) -> Result<()> {
    let cal = calibrate::load_calibration(file, &feedtwin_studies::instruments::build)?;
    let opts = RunOptions {
        out: out.unwrap_or_else(|| cal.default_out()),
        jobs,
        slurm: None,
    };
    let p = calibrate::plan::plan(&cal, &opts, true, &mut |m| eprintln!("{m}"))?;
    print!("{}", calibrate::plan::table(&p));
    Ok(())
}

/// Runs the calibration.
pub fn run(a: &CalibrateArgs) -> Result<()> {
    let cal = calibrate::load_calibration(&a.file, &feedtwin_studies::instruments::build)?;
    let out = a.out.clone().unwrap_or_else(|| cal.default_out());
    eprintln!(
        "calibration `{}`: {} parameters, {} tests, {} design points × {} seeds -> {}",
        cal.name,
        cal.parameters.len(),
        cal.tests.len(),
        cal.points,
        cal.seeds.len(),
        out.display()
    );
    let slurm = match a.exec.executor {
        Executor::Local => None,
        Executor::Slurm => {
            if a.exec.no_wait {
                bail!(
                    "--no-wait: a calibration's rounds follow from the runs before them, so \
                     `studies calibrate --executor slurm` waits for each batch"
                );
            }
            Some(SlurmRun {
                options: a.exec.slurm_options(),
                file: a
                    .file
                    .canonicalize()
                    .with_context(|| format!("cannot resolve {}", a.file.display()))?,
                exe: std::env::current_exe().context("cannot find the studies binary")?,
            })
        }
    };
    let opts = RunOptions {
        out: out.clone(),
        jobs: match slurm {
            Some(_) => a.exec.cpus_per_task as usize,
            None => a.jobs,
        },
        slurm,
    };
    // The plan first, without probing (`studies plan` times the probes): runs, what is done
    // and the particle-steps.
    match calibrate::plan::plan(&cal, &opts, false, &mut |_| {}) {
        Ok(p) => eprint!("{}", calibrate::plan::table(&p)),
        Err(e) => eprintln!("plan: {e}"),
    }
    let o = calibrate::run(&cal, &opts, &|line| eprintln!("{line}"))?;
    let v = &o.fit.valley;
    println!(
        "best set (χ² = {:.3}; ranges: χ² ≤ χ²_min + {:.2}, {:.1} % joint confidence):",
        v.best.chi2,
        v.delta,
        100.0 * cal.confidence
    );
    for e in report::estimates(&cal, &o) {
        println!(
            "  {:<26} {:>12.5}  −{:<10.4} +{:<10.4} ({:.5} to {:.5})",
            e.key, e.best, e.minus, e.plus, e.low, e.high
        );
    }
    println!(
        "{}: {}",
        if v.unique { "unique" } else { "NOT unique" },
        v.reason
    );
    if let Some(c) = report::verification(&cal, &o) {
        println!(
            "verification at the best set: χ² = {:.2} ({} dof, 95 % limit {:.2}): {}",
            c.chi2,
            c.dof,
            c.limit,
            if c.confirmed {
                "confirms the fit"
            } else {
                "does NOT confirm the fit (report.md, Verification)"
            }
        );
    }
    for f in &o.files {
        eprintln!("wrote {}", f.display());
    }
    if let Some(path) = &a.apply {
        report::apply(&cal, &o, path)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

/// `studies calibrate-task`: one run of a calibration's batch, as a Slurm array task runs it.
pub fn task(file: &Path, out: &Path, batch: &str, index: usize, jobs: usize) -> Result<()> {
    let cal = calibrate::load_calibration(file, &feedtwin_studies::instruments::build)?;
    if !calibrate::on_slurm::task(&cal, out, batch, index, jobs)? {
        bail!("run {index} of {batch} has no result");
    }
    Ok(())
}
