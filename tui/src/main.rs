//! `studies`: feedtwin's command-line entry point.

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};

mod calibrate_cmd;
mod measure_cmd;
mod run_cmd;
mod slurm_cmd;

mod geometry_cmd;
mod plugins_cmd;
mod study_file;
mod tui;

#[derive(Parser)]
#[command(
    name = "studies",
    version,
    about = "feedtwin: DEM studies of twin-screw feeders"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// The arguments of the commands that run a study (`run`, `tui`).
#[derive(clap::Args)]
struct StudyArgs {
    /// The study file (TOML, see studies/STUDY.md), or the name of an example shipped with
    /// studies (quick, full-factorial, paracetamol, tiny, discharge, drum, drum-cohesive, lactose-flow) when
    /// no such file is here; the embedded quick study if omitted.
    file: Option<std::path::PathBuf>,
    /// Output directory (default: results/<study name>).
    #[arg(long)]
    out: Option<std::path::PathBuf>,
    /// Worker threads in total, split between and within scenarios (0 = all cores).
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Replace the study's fidelity preset: quick, standard or paper.
    #[arg(long, value_parser = ["quick", "standard", "paper"])]
    fidelity: Option<String>,
    /// A measured data set (studies/MEASUREMENTS.md) to compare the finished study with; the
    /// comparison is written to OUT/compare and appended to the set's history.
    #[arg(long)]
    measured: Option<std::path::PathBuf>,
}

/// The arguments of `studies run`: the study, and where its scenarios run.
#[derive(clap::Args)]
struct RunArgs {
    #[command(flatten)]
    study: StudyArgs,
    #[command(flatten)]
    exec: slurm_cmd::ExecutorArgs,
}

#[derive(Subcommand)]
enum Command {
    /// Compare a study's results with measured data: per condition and observable, the error,
    /// and where the model fails (offset, trend with fill, cyclic part, variability).
    ///
    /// Writes comparison.json and overlay PNGs into --out (default RESULTS/compare) and adds
    /// the overall error to the measured set's history (history.json, history.png).
    ///
    /// Example: `studies compare --measured examples/hidden-effect/measured --results results/baseline --json`
    Compare {
        /// Measured-data directory (NAME.csv + NAME.toml, see studies/MEASUREMENTS.md).
        #[arg(long)]
        measured: std::path::PathBuf,
        /// A finished study's output directory.
        #[arg(long)]
        results: std::path::PathBuf,
        /// Where to write comparison.json and the overlays.
        #[arg(long)]
        out: Option<std::path::PathBuf>,
        /// Print the comparison as JSON (`overall_error`, per-condition errors).
        #[arg(long)]
        json: bool,
    },
    /// Diagnose which effect the model is missing: sensitivity runs of cohesion, rolling,
    /// wall_friction and each `--plugin` effect, ranked by the share of the residual each
    /// explains.
    ///
    /// Example: `studies diagnose --measured examples/hidden-effect/measured --study examples/hidden-effect/baseline.toml --apply amended.toml`
    Diagnose(measure_cmd::DiagnoseArgs),
    /// Make measured-looking data with the engine: the study plus a hidden effect, with
    /// load-cell noise, balance sampling and slow drift, seeded.
    ///
    /// Example: `studies synthesize --study examples/hidden-effect/baseline.toml --hidden cohesion=0.12 --seed 3 --out measured`
    Synthesize {
        /// The study file.
        #[arg(long)]
        study: std::path::PathBuf,
        /// EFFECT=STRENGTH (cohesion, rolling, wall_friction, density, or the effect of a
        /// `--plugin`), `random` or `none`.
        #[arg(long)]
        hidden: String,
        /// An effect plugin whose declared effect may be hidden; repeatable.
        #[arg(long = "plugin")]
        plugins: Vec<String>,
        /// Seed of the artefacts (and of a `random` effect).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Seed of the engine run the record is made from (default: the study's largest seed
        /// + 1000, so the record repeats no run of the study).
        #[arg(long)]
        engine_seed: Option<u64>,
        /// Output directory.
        #[arg(long)]
        out: std::path::PathBuf,
        /// Balance sampling interval (s, 0.1-1).
        #[arg(long, default_value_t = 0.1)]
        sample: f64,
        /// Worker threads in total (0 = all cores).
        #[arg(long, default_value_t = 0)]
        jobs: usize,
    },
    /// Calibrate material parameters against bulk tests: a design over the parameters, every
    /// test at every point, a surrogate per observable, and the best set with its uncertainty
    /// and the other sets that fit as well (studies/CALIBRATE.md).
    ///
    /// A rerun of the same command reuses every finished run.
    ///
    /// Example: `studies calibrate drum.toml --out results/cal --apply calibrated.toml`
    Calibrate(calibrate_cmd::CalibrateArgs),
    /// Run a study headless: every scenario, then the summary table, analysis and plots.
    ///
    /// Without a file, runs the embedded quick study (examples/quick.toml). A rerun of the
    /// same command skips finished scenarios and resumes interrupted ones. A file with an
    /// `[instrument]` table is an instrument study (studies/INSTRUMENTS.md), run once per seed.
    ///
    /// With `--executor slurm` the scenarios run as a Slurm job array, one task per scenario
    /// (README, "Running on a cluster").
    ///
    /// Example: `studies run examples/full-factorial.toml --fidelity quick --out results/ff`
    Run(RunArgs),
    /// The cost of a study before it runs: per scenario the particles, time step, steps,
    /// particle-steps, memory and wall time on this machine, the total and the executor that
    /// fits. The wall time comes from the last finished scenario of the same kind in the
    /// output directory, or a timed probe (the first scenario's fill and settling, then 300
    /// steps of its bed with the screws turning), kept for the `studies run` that follows.
    ///
    /// Example: `studies plan examples/quick.toml`
    Plan(StudyArgs),
    /// Build a study directory's summary table, report and plots when every scenario is done,
    /// or say which are missing (what `studies run --executor slurm` does at its end).
    ///
    /// Example: `studies collect results/ff`
    Collect {
        /// The study's output directory.
        dir: std::path::PathBuf,
        /// The study file, for a directory the local pool wrote (a Slurm submission keeps its
        /// own copy in DIR/slurm/study.toml).
        #[arg(long)]
        study: Option<std::path::PathBuf>,
        /// The fidelity preset the study ran with, if it replaced the study's.
        #[arg(long, value_parser = ["quick", "standard", "paper"])]
        fidelity: Option<String>,
    },
    /// One scenario of a study, by index: what each Slurm array task runs.
    #[command(hide = true)]
    Task {
        /// The study file.
        file: std::path::PathBuf,
        /// The study's output directory.
        #[arg(long)]
        out: std::path::PathBuf,
        /// The scenario's index in the study (0-based).
        #[arg(long)]
        index: usize,
        /// Threads of the scenario.
        #[arg(long, default_value_t = 1)]
        jobs: usize,
        /// The fidelity preset replacing the study's.
        #[arg(long, value_parser = ["quick", "standard", "paper"])]
        fidelity: Option<String>,
    },
    /// One scenario of a batch of several studies, by index: what each Slurm array task of
    /// `studies diagnose --executor slurm` runs.
    #[command(hide = true)]
    StudyTask {
        /// The batch's manifest (`WORK/slurm/NAME.json`).
        manifest: std::path::PathBuf,
        /// The task's index in the batch (0-based).
        #[arg(long)]
        index: usize,
        /// Threads of the scenario.
        #[arg(long, default_value_t = 1)]
        jobs: usize,
    },
    /// One run of a calibration's batch, by index: what each Slurm array task of
    /// `studies calibrate --executor slurm` runs.
    #[command(hide = true)]
    CalibrateTask {
        /// The calibration file.
        file: std::path::PathBuf,
        /// The calibration's output directory.
        #[arg(long)]
        out: std::path::PathBuf,
        /// The batch (`reference`, `round-1`, `round-2`, `verify`).
        #[arg(long)]
        batch: String,
        /// The run's index in the batch (0-based).
        #[arg(long)]
        index: usize,
        /// Threads of the run.
        #[arg(long, default_value_t = 1)]
        jobs: usize,
    },
    /// Run a study under a live terminal UI: progress gauges, mass-flow sparklines, results
    /// table, heat maps and a detail view per scenario.
    ///
    /// Writes the same results as `studies run` and resumes the same way. Keys: Tab or 1-5
    /// switch views, arrows select, p pauses or resumes, c cancels, q quits (running
    /// scenarios are cancelled and keep their checkpoints). With `--measured DIR` the finished
    /// study is compared with the measurements and view 5 shows the error of every iteration.
    ///
    /// With `--executor slurm` the scenarios run as a Slurm job array, as with `studies run`,
    /// and the UI follows their progress and samples files; c cancels a scenario by ending
    /// its task (scancel; its checkpoint is kept, it is not resubmitted), p is refused (a
    /// Slurm scenario cannot be paused from the UI), and tasks left running when the UI quits
    /// keep running (the same command reattaches).
    ///
    /// Example: `studies tui examples/quick.toml --jobs 2 --out results/quick`
    Tui(RunArgs),
    /// Run the analytical physics checks of docs/VERIFICATION.md and print a table.
    ///
    /// Example: `studies verify` or `studies verify --only chung-ooi-1`
    Verify {
        /// Run only the checks whose name contains this text.
        #[arg(long)]
        only: Option<String>,
        /// List the checks without running them.
        #[arg(long)]
        list: bool,
    },
    /// Time a benchmark case (the last lines are key=value figures).
    ///
    /// Example: `studies bench --case sheared-box --variant a --threads 1`
    Bench {
        /// The case: `sheared-box` (docs/BENCH_CASE.md) or `feeder` (the quick brabender scenario,
        /// feeding steps timed after an untimed, cached fill, settle, prime and start-up).
        #[arg(long, default_value = "sheared-box", value_parser = ["sheared-box", "feeder"])]
        case: String,
        /// Contact-model variant of the sheared box: a (HM + rolling), b (a + JKR cohesion),
        /// c (HM); of the feeder: analytic (exact helical screws, the default) or mesh
        /// (triangle-mesh screws, `screws = "mesh"`).
        #[arg(long, default_value = "a", value_parser = ["a", "b", "c", "mesh", "analytic"])]
        variant: String,
        /// Worker threads.
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// Timed steps.
        #[arg(long, default_value_t = 3000)]
        steps: u64,
        /// Settling steps of the sheared box before the timed phase (untimed).
        #[arg(long, default_value_t = 20000)]
        settle_steps: u64,
        /// Spheres of the sheared box: the case's 20,000, or a box of the same depth made
        /// wider to the square lattice of 32 layers nearest this count (200000 gives 79 × 79
        /// × 32 = 199,712), settled and cached apart; 1000 to 4000000.
        #[arg(long, default_value_t = 20000)]
        particles: usize,
    },
    /// List contact-law plugins, check one, or time one against the compiled-in law.
    ///
    /// Example: `studies plugins check target/release/libfeedtwin_plugin_capillary.so`
    Plugins {
        #[command(subcommand)]
        cmd: plugins_cmd::PluginsCmd,
    },
    /// Write an example study to start from (a commented study file; default: quick).
    ///
    /// Refuses to replace an existing file unless --force.
    ///
    /// Example: `studies init full-factorial --out my-study.toml`
    Init {
        /// The shipped example: quick, full-factorial, paracetamol or tiny.
        example: Option<String>,
        /// Where to write it (default: EXAMPLE.toml here).
        #[arg(long)]
        out: Option<std::path::PathBuf>,
        /// Replace the file if it exists.
        #[arg(long)]
        force: bool,
    },
    /// Export a geometry's parts (STL, VTK) or print its dimensions, volumes and clearances.
    ///
    /// Example: `studies geometry info brabender`
    Geometry {
        #[command(subcommand)]
        cmd: geometry_cmd::GeometryCmd,
    },
}

/// `studies … | head` closes the pipe before the output ends, and `println!` then panics;
/// a command whose reader has gone has nothing left to say, so it ends quietly with the
/// shell's status for a broken pipe instead of a panic and a backtrace.
fn quiet_on_broken_pipe() {
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let text = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if text.contains("failed printing to stdout") && text.contains("Broken pipe") {
            std::process::exit(141);
        }
        previous(info);
    }));
}

/// Runs the command; an error is printed with its causes, one per line, and exit status 1.
/// A user's mistake is not a crash: no backtrace, even when `RUST_BACKTRACE` is set (for the
/// shell's other programs), which `Result`'s default report of `main` would print.
fn main() -> std::process::ExitCode {
    quiet_on_broken_pipe();
    match command(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("Error: {e}");
            let causes: Vec<String> = e.chain().skip(1).map(|c| c.to_string()).collect();
            if !causes.is_empty() {
                eprintln!("\nCaused by:");
                for (i, c) in causes.iter().enumerate() {
                    eprintln!("    {i}: {c}");
                }
            }
            std::process::ExitCode::FAILURE
        }
    }
}

fn command(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Compare {
            measured,
            results,
            out,
            json,
        } => measure_cmd::compare_cmd(&measured, &results, out, json),
        Command::Diagnose(a) => measure_cmd::diagnose_cmd(&a),
        Command::Calibrate(a) => calibrate_cmd::run(&a),
        Command::Synthesize {
            study,
            hidden,
            seed,
            engine_seed,
            out,
            sample,
            jobs,
            plugins,
        } => measure_cmd::synthesize_cmd(
            &study,
            &hidden,
            feedtwin_studies::synthesize::Seeds {
                artefacts: seed,
                engine: engine_seed,
            },
            &out,
            sample,
            jobs,
            &plugins,
        ),
        Command::Run(RunArgs { study: a, exec }) => run_cmd::run(
            a.file.as_deref(),
            a.out,
            a.jobs,
            a.fidelity,
            a.measured.as_deref(),
            &exec,
        ),
        Command::Plan(a) => run_cmd::plan(a.file.as_deref(), a.out, a.jobs, a.fidelity),
        Command::Collect {
            dir,
            study,
            fidelity,
        } => slurm_cmd::collect(&dir, study.as_deref(), fidelity),
        Command::Task {
            file,
            out,
            index,
            jobs,
            fidelity,
        } => slurm_cmd::task(&file, out, index, jobs, fidelity),
        Command::StudyTask {
            manifest,
            index,
            jobs,
        } => slurm_cmd::study_task(&manifest, index, jobs),
        Command::CalibrateTask {
            file,
            out,
            batch,
            index,
            jobs,
        } => calibrate_cmd::task(&file, &out, &batch, index, jobs),
        Command::Tui(RunArgs { study: a, exec }) => {
            let slurm = match exec.executor {
                slurm_cmd::Executor::Local => None,
                slurm_cmd::Executor::Slurm if exec.no_wait => bail!(
                    "--no-wait: the terminal UI follows the study; submit without waiting with \
                     `studies run --executor slurm --no-wait`"
                ),
                slurm_cmd::Executor::Slurm => Some(exec.slurm_options()),
            };
            tui::run(tui::Options {
                file: a.file,
                out: a.out,
                jobs: match slurm {
                    Some(_) => exec.cpus_per_task as usize,
                    None => a.jobs,
                },
                fidelity: a.fidelity,
                measured: a.measured,
                slurm,
            })
        }
        Command::Init {
            example,
            out,
            force,
        } => {
            let path = study_file::init(example.as_deref(), out.as_deref(), force)?;
            println!("wrote {}", path.display());
            eprintln!(
                "run it with `studies run {}` (keys and units: studies/STUDY.md)",
                path.display()
            );
            Ok(())
        }
        Command::Plugins { cmd } => plugins_cmd::run(cmd),
        Command::Geometry { cmd } => geometry_cmd::run(cmd),
        Command::Verify { only, list } => verify(only.as_deref(), list),
        Command::Bench {
            case,
            variant,
            threads,
            steps,
            settle_steps,
            particles,
        } => {
            let Some(side) = feedtwin_studies::bench::side_for(particles) else {
                anyhow::bail!(
                    "--particles {particles}: allowed {} to {}",
                    feedtwin_studies::bench::PARTICLES_RANGE.start(),
                    feedtwin_studies::bench::PARTICLES_RANGE.end()
                );
            };
            if case == "feeder" && particles != 20000 {
                anyhow::bail!("--particles {particles}: only the sheared box takes a size");
            }
            let r = if case == "feeder" {
                let analytic = match variant.as_str() {
                    "a" | "analytic" => true,
                    "mesh" => false,
                    other => anyhow::bail!(
                        "--variant {other}: the feeder's variants are analytic (the default) and mesh"
                    ),
                };
                feedtwin_studies::bench::feeder(threads, steps, analytic, &mut |m| {
                    eprintln!("{m}")
                })?
            } else {
                let v = feedtwin_studies::bench::Variant::parse(&variant)
                    .map_err(anyhow::Error::msg)
                    .context("--variant")?;
                feedtwin_studies::bench::sheared_box_sized(
                    v,
                    side,
                    threads,
                    settle_steps,
                    steps,
                    &mut |m| eprintln!("{m}"),
                )?
            };
            let total: f64 = r.phases.iter().map(|p| p.1).sum();
            eprintln!("stage           seconds   share");
            for (name, secs) in &r.phases {
                eprintln!(
                    "{name:<14} {secs:>8.3} {:>6.1} %",
                    100.0 * secs / total.max(1e-30)
                );
            }
            println!("case={case}");
            if case != "feeder" {
                println!("variant={variant}");
            }
            println!("particles={}", r.particles);
            println!("steps={}", r.steps);
            println!("threads={}", r.threads);
            println!("loop_time_s={:.4}", r.seconds);
            println!("contacts={}", r.contacts);
            println!("held_terms={}", r.held_terms);
            println!("rebuilds={}", r.rebuilds);
            println!("engine_bytes_per_particle={:.0}", r.bytes_per_particle);
            println!("state_digest={:016x}", r.digest);
            println!("particle_steps_per_s={:.0}", r.particle_steps_per_s());
            println!("peak_rss_mb={:.1}", r.peak_rss_mb);
            Ok(())
        }
    }
}

fn verify(only: Option<&str>, list: bool) -> Result<()> {
    let checks: Vec<_> = feedtwin_studies::verify::all()
        .into_iter()
        .filter(|c| only.is_none_or(|o| c.name.contains(o)))
        .collect();
    if checks.is_empty() {
        bail!("no check matches `{}`", only.unwrap_or(""));
    }
    if list {
        for c in &checks {
            println!("{:<22} {}", c.name, c.about);
        }
        return Ok(());
    }
    println!("{}", feedtwin_studies::verify::header());
    let mut failed = 0;
    let mut total = 0;
    for c in &checks {
        let t = std::time::Instant::now();
        let rows = (c.run)();
        if rows.is_empty() {
            println!("{:<22} produced no rows: FAIL", c.name);
            failed += 1;
        }
        for r in &rows {
            println!("{r}");
            total += 1;
            if !r.pass() {
                failed += 1;
            }
        }
        eprintln!("  {} done in {:.1} s", c.name, t.elapsed().as_secs_f64());
    }
    println!("{} rows, {} failed", total, failed);
    if failed > 0 {
        bail!("{failed} verification rows failed");
    }
    Ok(())
}
