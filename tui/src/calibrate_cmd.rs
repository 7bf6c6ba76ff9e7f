//! `studies calibrate`: fits material parameters to bulk tests (studies/CALIBRATE.md), with one
//! progress line per finished run on stderr and the best set, its uncertainty and whether it is
//! unique on stdout; a rerun reuses every finished run.

use anyhow::Result;
use feedtwin_studies::calibrate::{self, RunOptions, report};
use std::path::PathBuf;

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
    let o = calibrate::run(
        &cal,
        &RunOptions {
            out: out.clone(),
            jobs: a.jobs,
        },
        &|line| eprintln!("{line}"),
    )?;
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
    for f in &o.files {
        eprintln!("wrote {}", f.display());
    }
    if let Some(path) = &a.apply {
        report::apply(&cal, &o, path)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
