//! `studies compare`, `studies diagnose` and `studies synthesize`: the measure-compare-diagnose
//! loop from the command line (studies/MEASUREMENTS.md), with `--json` for scripts.

use anyhow::{Context, Result, bail};
use feedtwin_studies::compare::{self, CompareOptions};
use feedtwin_studies::diagnose::{self, DiagnoseOptions, Diagnosis};
use feedtwin_studies::effects::Effect;
use feedtwin_studies::{history, measurements, synthesize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// `studies compare`: writes comparison.json and overlays into `out` (default
/// `RESULTS/compare`), records the error in the measured set's history, prints the table or
/// the JSON.
pub fn compare_cmd(
    measured: &Path,
    results: &Path,
    out: Option<PathBuf>,
    json: bool,
) -> Result<()> {
    let out = out.unwrap_or_else(|| results.join("compare"));
    let (cmp, h, files) =
        compare::compare_and_record(measured, results, &out, &CompareOptions::default())?;
    if json {
        println!("{}", serde_json::to_string_pretty(&cmp)?);
    } else {
        print!("{}", compare::table(&cmp));
        println!("history ({}):", history::path(measured).display());
        print!("{}", history::table(&h));
        for f in files {
            println!("wrote {}", f.display());
        }
    }
    Ok(())
}

/// What `studies diagnose` takes.
#[derive(Debug, clap::Args)]
pub struct DiagnoseArgs {
    /// Measured-data directory.
    #[arg(long)]
    pub measured: std::path::PathBuf,
    /// The baseline study file.
    #[arg(long)]
    pub study: std::path::PathBuf,
    /// Directory of the baseline and sensitivity runs (default results/diagnose/<study>).
    #[arg(long)]
    pub work: Option<std::path::PathBuf>,
    /// Worker threads in total (0 = all cores).
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// Print the diagnosis as JSON (`ranking`, `verdict`).
    #[arg(long)]
    pub json: bool,
    /// Write the study file amended with the flagged effect here.
    #[arg(long)]
    pub apply: Option<std::path::PathBuf>,
    /// An effect plugin (a contact-law library that declares an effect) to add to the
    /// candidates; repeatable. Its sensitivity run adds `+effect:PATH{param = strength}` to
    /// every material's law.
    #[arg(long = "plugin")]
    pub plugins: Vec<String>,
    /// Refinement runs per candidate: every plausible candidate is refined to its own best
    /// strength by at most N runs (fewer when it converges or cannot win), and the one whose
    /// best run removes the most misfit is named. 0 keeps the one-probe linear fit.
    #[arg(long, default_value_t = 4)]
    pub refine: usize,
    /// Replicates of every baseline, sensitivity and verification run (seeds s, s + 1, ...
    /// from the study's first seed s), run in parallel; with 2 or more the model's value is
    /// their mean and its measured scatter enters every uncertainty, and each replicate costs
    /// one more engine run per run (studies/MEASUREMENTS.md).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..=100))]
    pub replicates: u16,
    /// When candidates explain the misfit alike (verdict `unidentifiable`), do not run them at
    /// the three candidate operating points that the proposal of a separating measurement
    /// rests on (one run per tied candidate and point).
    #[arg(long)]
    pub no_propose: bool,
    #[command(flatten)]
    pub exec: crate::slurm_cmd::ExecutorArgs,
}

/// `studies diagnose`.
pub fn diagnose_cmd(a: &DiagnoseArgs) -> Result<()> {
    let (measured, study) = (&a.measured, &a.study);
    let slurm = match a.exec.executor {
        crate::slurm_cmd::Executor::Local => None,
        crate::slurm_cmd::Executor::Slurm if a.exec.no_wait => bail!(
            "--no-wait: a diagnosis' rounds follow from the runs before them, so `studies \
             diagnose --executor slurm` waits for each round"
        ),
        crate::slurm_cmd::Executor::Slurm => Some(feedtwin_studies::slurm::BatchSlurm {
            options: a.exec.slurm_options(),
            exe: std::env::current_exe().context("cannot find the studies binary")?,
        }),
    };
    let jobs = match slurm {
        Some(_) => a.exec.cpus_per_task as usize,
        None => a.jobs,
    };
    let plugin_effects = plugin_effects(&a.plugins)?;
    let m = measurements::load_dir(measured)?;
    let (text, file) = crate::study_file::read(study)?;
    let base = feedtwin_studies::study::parse_study(&text, &file)?;
    let work = a
        .work
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join("diagnose").join(&base.name));
    let opts = DiagnoseOptions {
        work_dir: work.clone(),
        jobs,
        compare: CompareOptions::default(),
        plugin_effects: plugin_effects.clone(),
        progress: true,
        refine: a.refine,
        replicates: usize::from(a.replicates),
        propose: !a.no_propose,
        slurm,
    };
    eprintln!(
        "diagnose: baseline and sensitivity runs in {}, {} replicate{} each (finished runs are reused)",
        work.display(),
        a.replicates,
        if a.replicates == 1 { "" } else { "s" }
    );
    let (d, cmp0) = diagnose::diagnose(&m, &text, &file, &opts)?;
    history::record(
        &history::path(measured),
        &work.join("baseline").display().to_string(),
        cmp0.overall_error,
    )?;
    feedtwin_core::io::atomic::write_atomic(
        &work.join("diagnosis.json"),
        serde_json::to_string_pretty(&d)?.as_bytes(),
    )?;
    report(&d, &text, &base, a, &plugin_effects, &mut std::io::stdout())
}

/// Prints the diagnosis (as JSON with `--json`), then writes the study amended with the
/// flagged effect for `--apply`. What was found is printed before anything is applied, so
/// that `--json` always gives the diagnosis, also when there is nothing to apply (then the
/// error says so and no file is written).
fn report(
    d: &Diagnosis,
    text: &str,
    base: &feedtwin_studies::study::Study,
    a: &DiagnoseArgs,
    plugin_effects: &[Effect],
    out: &mut dyn Write,
) -> Result<()> {
    if a.json {
        writeln!(out, "{}", serde_json::to_string_pretty(d)?)?;
    } else {
        writeln!(out, "where the baseline fails:")?;
        for w in &d.where_it_fails {
            writeln!(out, "  - {w}")?;
        }
        write!(out, "{}", diagnose::table(d))?;
    }
    out.flush()?;
    if let Some(path) = &a.apply {
        let Some(name) = &d.flagged else {
            bail!(
                "--apply: nothing to apply (verdict `{}`: {}); no study file written",
                d.verdict,
                d.message
            );
        };
        let e = effect_named(name, plugin_effects)?;
        let strength = d.ranking[0].strength;
        let mut amended = format!(
            "# Amended by `studies diagnose --apply`: {name} = {strength:.5} {} (explains {:.0} % of the residual against {}).\n",
            e.unit(),
            100.0 * d.ranking[0].explained,
            a.measured.display()
        );
        amended.push_str(&e.amend(text, base, strength)?);
        feedtwin_studies::study::parse_study(&amended, &path.display().to_string())?;
        feedtwin_core::io::atomic::write_atomic(path, amended.as_bytes())?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

/// `studies synthesize`.
pub fn synthesize_cmd(
    study: &Path,
    hidden: &str,
    seeds: synthesize::Seeds,
    out: &Path,
    sample_s: f64,
    jobs: usize,
    plugins: &[String],
) -> Result<()> {
    let plugin_effects = plugin_effects(plugins)?;
    let (text, file) = crate::study_file::read(study)?;
    let seed = seeds.artefacts;
    let engine_seed = match seeds.engine {
        Some(s) => s,
        None => {
            synthesize::default_engine_seed(&feedtwin_studies::study::parse_study(&text, &file)?)
        }
    };
    let (effect, strength) = if hidden == "none" {
        (None, 0.0)
    } else if hidden == "random" {
        let (e, s) = synthesize::draw(seed);
        (Some(e), s)
    } else {
        let (name, value) = hidden
            .split_once('=')
            .context("--hidden takes EFFECT=STRENGTH, `random` or `none`")?;
        let e = effect_named(name.trim(), &plugin_effects)?;
        let s: f64 = value
            .trim()
            .parse()
            .with_context(|| format!("strength `{value}` is not a number"))?;
        let (lo, hi) = e.range();
        if !(lo..=hi).contains(&s) {
            bail!(
                "{name} = {s} is out of range (allowed: {lo} to {hi} {})",
                e.unit()
            );
        }
        (Some(e), s)
    };
    if !(0.1..=1.0).contains(&sample_s) {
        bail!("--sample {sample_s} is outside the balance intervals 0.1-1 s");
    }
    let art = synthesize::Artefacts {
        sample_s,
        ..Default::default()
    };
    let files = synthesize::synthesize(
        &text,
        &file,
        effect.as_ref().map(|e| (e, strength)),
        synthesize::Seeds {
            artefacts: seed,
            engine: Some(engine_seed),
        },
        &art,
        jobs,
        out,
    )?;
    for f in files {
        println!("wrote {}", f.display());
    }
    println!(
        "hidden: {} = {strength} (artefact seed {seed}, engine seed {engine_seed}); the truth is in {}",
        effect.map_or("none".into(), |e| e.name()),
        out.join("hidden.json").display()
    );
    Ok(())
}

/// The effects the `--plugin` libraries declare.
fn plugin_effects(paths: &[String]) -> Result<Vec<Effect>> {
    paths
        .iter()
        .map(|p| Effect::from_plugin(p).map_err(anyhow::Error::from))
        .collect()
}

/// A built-in effect by its stable name, or a plugin's declared one.
fn effect_named(name: &str, plugins: &[Effect]) -> Result<Effect> {
    if let Some(e) = Effect::parse(name) {
        return Ok(e);
    }
    plugins
        .iter()
        .find(|e| e.name() == name)
        .cloned()
        .with_context(|| {
            let mut known: Vec<String> = ["cohesion", "rolling", "wall_friction", "density"]
                .map(String::from)
                .to_vec();
            known.extend(plugins.iter().map(|e| e.name()));
            format!(
                "unknown effect `{name}` (known: {}; a plugin's effect needs --plugin PATH)",
                known.join(", ")
            )
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        a: DiagnoseArgs,
    }

    /// A diagnosis that names nothing (`unidentifiable`, two candidates tied).
    fn tied() -> Diagnosis {
        Diagnosis {
            verdict: "unidentifiable".into(),
            flagged: None,
            alternatives: vec!["cohesion".into()],
            ranking: vec![],
            baseline_error: 0.5,
            baseline_rms_error: 0.6,
            baseline_rms_z: 3.0,
            misfit: true,
            message: "these data cannot tell `wall_friction` from `cohesion`".into(),
            where_it_fails: vec![],
            proposal: None,
        }
    }

    /// `--json --apply` on a diagnosis with nothing to apply: the JSON is written in full
    /// first, with its verdict, then the command fails saying so, and no study file is
    /// written.
    #[test]
    fn json_is_written_also_when_apply_has_nothing_to_apply() {
        let dir = std::env::temp_dir().join(format!("feedtwin-report-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out_file = dir.join("amended.toml");
        let _ = std::fs::remove_file(&out_file);
        let text = feedtwin_studies::study::DEFAULT_STUDY;
        let base = feedtwin_studies::study::default_study();
        let cli = Cli::parse_from([
            "diagnose",
            "--measured",
            "m",
            "--study",
            "s.toml",
            "--json",
            "--apply",
            out_file.to_str().unwrap(),
        ]);
        let mut out = Vec::new();
        let err = report(&tied(), text, &base, &cli.a, &[], &mut out).unwrap_err();
        assert!(err.to_string().contains("nothing to apply"), "{err}");
        assert!(
            err.to_string().contains("verdict `unidentifiable`"),
            "{err}"
        );
        let back: Diagnosis = serde_json::from_slice(&out).unwrap();
        assert_eq!(back.verdict, "unidentifiable");
        assert_eq!(back, tied());
        assert!(!out_file.exists());
        // Without --json the table says the same.
        let cli = Cli::parse_from(["diagnose", "--measured", "m", "--study", "s.toml"]);
        let mut out = Vec::new();
        report(&tied(), text, &base, &cli.a, &[], &mut out).unwrap();
        let s = String::from_utf8(out).unwrap();
        assert!(
            s.contains("verdict: unidentifiable - these data cannot tell"),
            "{s}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
