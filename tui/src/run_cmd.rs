//! `studies run`: a study headless, with one progress line per scenario on stderr and the
//! results table at the end; the exit code says whether every scenario finished.

use anyhow::{Result, bail};
use feedtwin_studies::events::{Controls, Event, ScenarioInfo};
use feedtwin_studies::runner::{RunOptions, run_study};
use feedtwin_studies::study::{Study, default_study};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// Loads the study at `file` (or the shipped example of that name), or the embedded quick study.
pub fn study_of(file: Option<&Path>) -> Result<Study> {
    Ok(match file {
        Some(p) => crate::study_file::load(p)?,
        None => default_study(),
    })
}

/// Runs the study; returns an error unless every scenario finished.
pub fn run(
    file: Option<&Path>,
    out: Option<PathBuf>,
    jobs: usize,
    fidelity: Option<String>,
    measured: Option<&Path>,
) -> Result<()> {
    let study = study_of(file)?;
    // A bad measured set fails here, before any simulation.
    if let Some(m) = measured {
        feedtwin_studies::measurements::load_dir(m)?;
    }
    let out_dir = out.unwrap_or_else(|| study.default_out());
    let opts = RunOptions {
        out_dir: out_dir.clone(),
        jobs,
        fidelity,
    };
    let (tx, rx) = std::sync::mpsc::channel();
    let n = study.scenarios(1).len();
    let controls = Arc::new(Controls::new(n));
    let runner = std::thread::spawn({
        let study = study.clone();
        let controls = controls.clone();
        move || run_study(&study, &opts, tx, controls)
    });
    let start = Instant::now();
    let mut infos: Vec<ScenarioInfo> = Vec::new();
    let mut done = 0usize;
    let mut last_line = vec![Instant::now(); n];
    let mut rows = Vec::new();
    for ev in rx {
        // Progress is printed at most every 10 s per scenario.
        if let Some(p) = ev.progress() {
            if last_line[p.index].elapsed().as_secs_f64() >= 10.0 {
                last_line[p.index] = Instant::now();
                eprintln!(
                    "[{}/{}] {}: {} t = {:.3}/{:.2} s, {} particles, {:.2e} particle-steps/s, ETA {:.0} s",
                    done,
                    infos.len(),
                    infos[p.index].name,
                    p.phase,
                    p.sim_time,
                    p.end_time,
                    p.particles,
                    p.particle_steps_per_s,
                    p.eta_s
                );
            }
            continue;
        }
        match ev {
            Event::StudyStarted {
                name,
                out_dir,
                scenarios,
            } => {
                eprintln!("study `{name}`: {} scenarios -> {out_dir}", scenarios.len());
                infos = scenarios;
            }
            Event::ScenarioStarted { index, from_time } => {
                let name = infos.get(index).map_or("?", |i| i.name.as_str());
                if from_time > 0.0 {
                    eprintln!(
                        "[{}/{}] {name}: resuming from t = {from_time:.3} s",
                        done,
                        infos.len()
                    );
                } else {
                    eprintln!("[{}/{}] {name}: started", done, infos.len());
                }
            }
            Event::ScenarioFinished {
                index,
                summary,
                resumed,
            } => {
                done += 1;
                let i = &infos[index];
                eprintln!(
                    "[{}/{}] {}: {} mean {:.2} kg/h, sd {:.2} kg/h ({:.0} s; feeding at {:.2} \
                     million particle-steps/s on {} thread{})",
                    done,
                    infos.len(),
                    i.name,
                    if resumed { "already done," } else { "done," },
                    summary.mean_flow_kg_h,
                    summary.sd_flow_kg_h,
                    summary.wall_seconds,
                    summary.feed_particle_steps_per_s * 1e-6,
                    summary.threads,
                    if summary.threads == 1 { "" } else { "s" },
                );
                rows.push((index, summary));
            }
            Event::ScenarioFailed { index, message } => {
                done += 1;
                eprintln!(
                    "[{}/{}] {}: FAILED: {message}",
                    done,
                    infos.len(),
                    infos[index].name
                );
            }
            Event::ScenarioCancelled { index } => {
                eprintln!("{}: cancelled", infos[index].name);
            }
            Event::StudyFinished { ok, outputs } => {
                for o in outputs {
                    eprintln!("wrote {o}");
                }
                eprintln!(
                    "study {} in {:.0} s",
                    if ok { "finished" } else { "incomplete" },
                    start.elapsed().as_secs_f64()
                );
            }
            Event::Progress { .. } | Event::Sample { .. } => {}
            Event::Log(l) => eprintln!("{l}"),
        }
    }
    let ok = runner
        .join()
        .map_err(|_| anyhow::anyhow!("the runner panicked"))??;
    rows.sort_by_key(|r| r.0);
    println!(
        "{:<28} {:>8} {:>6} {:>10} {:>9} {:>10} {:>10}",
        "scenario", "rpm", "ratio", "mean kg/h", "sd kg/h", "FF g/rev", "L/R diff"
    );
    for (i, s) in &rows {
        let info = &infos[*i];
        println!(
            "{:<28} {:>8} {:>6} {:>10.2} {:>9.2} {:>10.3} {:>9.1}%",
            info.name,
            info.screw_rpm,
            info.ratio,
            s.mean_flow_kg_h,
            s.sd_flow_kg_h,
            s.feed_factor_medium_g_rev,
            100.0 * s.force_diff_rel
        );
    }
    if !ok {
        bail!(
            "{} of {} scenarios did not finish; rerun the same command to resume",
            infos.len() - rows.len(),
            infos.len()
        );
    }
    if let Some(m) = measured {
        let (cmp, h, files) = feedtwin_studies::compare::compare_and_record(
            m,
            &out_dir,
            &out_dir.join("compare"),
            &Default::default(),
        )?;
        println!("\nagainst the measurements in {}:", m.display());
        print!("{}", feedtwin_studies::compare::table(&cmp));
        println!("history:");
        print!("{}", feedtwin_studies::history::table(&h));
        for f in files {
            eprintln!("wrote {}", f.display());
        }
    }
    Ok(())
}
