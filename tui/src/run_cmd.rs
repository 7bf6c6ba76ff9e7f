//! `studies run`: a study headless, with one progress line per scenario on stderr (and, when
//! the last replicate of a design point ends, the point's mean flow with its confidence
//! interval and the replicates' range) and the results table at the end; the exit code says whether every scenario finished. A file with
//! an `[instrument]` table is an instrument study (`studies/INSTRUMENTS.md`), run seed by seed
//! with the table of its observables at the end.

use crate::slurm_cmd::{Executor, ExecutorArgs};
use anyhow::{Result, bail};
use feedtwin_studies::events::{Controls, Event, ScenarioInfo};
use feedtwin_studies::instruments::plan as instrument_plan;
use feedtwin_studies::instruments::runner as instrument_runner;
use feedtwin_studies::instruments::study::{
    InstrumentStudy, is_instrument_study, parse_instrument_study,
};
use feedtwin_studies::results::ScenarioSummary;
use feedtwin_studies::runner::{RunOptions, run_study};
use feedtwin_studies::study::default_study;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A finished scenario whose flow rose by more than this share between the halves of its
/// record ([`ScenarioSummary::flow_rise`]) is reported as still in its start-up.
const START_UP_RISE: f64 = 0.25;
use std::time::Instant;

/// The results table: per scenario (name, screw rpm, ratio, summary) one row.
pub fn print_table(rows: &[(&str, f64, f64, &ScenarioSummary)]) {
    println!(
        "{:<28} {:>8} {:>6} {:>10} {:>9} {:>10} {:>10}",
        "scenario", "rpm", "ratio", "mean kg/h", "sd kg/h", "FF g/rev", "L/R diff"
    );
    for (name, rpm, ratio, s) in rows {
        println!(
            "{:<28} {:>8} {:>6} {:>10.2} {:>9.2} {:>10.3} {:>9.1}%",
            name,
            rpm,
            ratio,
            s.mean_flow_kg_h,
            s.sd_flow_kg_h,
            s.feed_factor_medium_g_rev,
            100.0 * s.force_diff_rel()
        );
    }
}

/// Compares the finished study in `out_dir` with the measured set `m` and records it.
fn compare_measured(m: &Path, out_dir: &Path) -> Result<()> {
    let (cmp, h, files) = feedtwin_studies::compare::compare_and_record(
        m,
        out_dir,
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
    Ok(())
}

/// `studies plan`: the cost plan of a feeder study, probed when nothing measured is at hand.
pub fn plan(
    file: Option<&Path>,
    out: Option<PathBuf>,
    jobs: usize,
    fidelity: Option<String>,
) -> Result<()> {
    let study = match file {
        Some(p) => {
            let (text, name) = crate::study_file::read(p)?;
            if feedtwin_studies::calibrate::is_calibration(&text) {
                if fidelity.is_some() {
                    bail!(
                        "{name}: --fidelity is for feeder studies; a calibration sets its \
                         particles in [fidelity] (studies/CALIBRATE.md)"
                    );
                }
                return crate::calibrate_cmd::plan(p, out, jobs);
            }
            if is_instrument_study(&text) {
                if fidelity.is_some() {
                    bail!(
                        "{name}: --fidelity is for feeder studies; an instrument study sets its \
                         particles in [fidelity] (studies/INSTRUMENTS.md)"
                    );
                }
                let study = parse_instrument_study(&text, &name)?;
                let out = out.unwrap_or_else(|| study.default_out());
                let p = instrument_plan::plan(&study, &out, jobs, true, &mut |m| eprintln!("{m}"))?;
                print!("{}", instrument_plan::table(&p));
                return Ok(());
            }
            crate::study_file::load(p)?
        }
        None => default_study(),
    };
    let opts = RunOptions {
        out_dir: out.unwrap_or_else(|| study.default_out()),
        jobs,
        fidelity,
    };
    let p = feedtwin_studies::plan::plan(&study, &opts, true, &mut |m| eprintln!("{m}"))?;
    print!("{}", feedtwin_studies::plan::table(&p));
    Ok(())
}

/// Runs the study; returns an error unless every scenario finished.
pub fn run(
    file: Option<&Path>,
    out: Option<PathBuf>,
    jobs: usize,
    fidelity: Option<String>,
    measured: Option<&Path>,
    exec: &ExecutorArgs,
) -> Result<()> {
    let (study, text) = match file {
        Some(p) => {
            let (text, name) = crate::study_file::read(p)?;
            if is_instrument_study(&text) {
                if exec.executor != Executor::Local {
                    bail!(
                        "{name}: an instrument study runs on this machine only (--executor local)"
                    );
                }
                if fidelity.is_some() || measured.is_some() {
                    bail!(
                        "{name}: --fidelity and --measured are for feeder studies; an instrument \
                         study sets its particles in [fidelity] (studies/INSTRUMENTS.md)"
                    );
                }
                return run_instrument(&parse_instrument_study(&text, &name)?, out, jobs);
            }
            (feedtwin_studies::study::parse_study(&text, &name)?, text)
        }
        None => (
            default_study(),
            feedtwin_studies::study::DEFAULT_STUDY.to_string(),
        ),
    };
    // A bad measured set fails here, before any simulation.
    if let Some(m) = measured {
        feedtwin_studies::measurements::load_dir(m)?;
    }
    let out_dir = out.unwrap_or_else(|| study.default_out());
    let opts = RunOptions {
        out_dir: out_dir.clone(),
        jobs: match exec.executor {
            Executor::Local => jobs,
            Executor::Slurm => exec.cpus_per_task as usize,
        },
        fidelity: fidelity.clone(),
    };
    let p = feedtwin_studies::plan::plan(&study, &opts, false, &mut |m| eprintln!("{m}"))?;
    eprint!("{}", feedtwin_studies::plan::table(&p));
    if exec.executor == Executor::Slurm {
        crate::slurm_cmd::run(&study, &text, out_dir.clone(), fidelity, exec)?;
        if let Some(m) = measured {
            compare_measured(m, &out_dir)?;
        }
        return Ok(());
    }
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
    // Per design point: its replicates that have ended, and the mean flows of those that
    // finished; when the last ends, the point's spread is printed.
    let mut ended: std::collections::BTreeMap<String, (usize, Vec<f64>)> = Default::default();
    let mut point_ended = |infos: &[ScenarioInfo], index: usize, flow: Option<f64>| {
        let point = &infos[index].point;
        let total = infos.iter().filter(|i| i.point == *point).count();
        let e = ended.entry(point.clone()).or_default();
        e.0 += 1;
        e.1.extend(flow);
        if total > 1 && e.0 == total {
            if e.1.is_empty() {
                eprintln!("point {point}: no replicate finished");
            } else {
                eprintln!("point {point}: {}", feedtwin_studies::points::spread(&e.1));
            }
        }
    };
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
                if summary.flow_rise > START_UP_RISE {
                    // The first half's flow from the second's and the rise between them.
                    let r = summary.flow_rise;
                    let first = summary.late_flow_kg_h * (2.0 - r) / (2.0 + r);
                    eprintln!(
                        "      {}: the record's second half fed {:.2} kg/h against its first \
                         half's {first:.2}: still in its start-up, so the mean is not the \
                         steady flow (a longer feed_s gives it)",
                        i.name, summary.late_flow_kg_h,
                    );
                }
                point_ended(&infos, index, Some(summary.mean_flow_kg_h));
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
                point_ended(&infos, index, None);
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
    let table: Vec<_> = rows
        .iter()
        .map(|(i, s)| {
            let info = &infos[*i];
            (info.name.as_str(), info.screw_rpm, info.ratio, s)
        })
        .collect();
    print_table(&table);
    if !ok {
        bail!(
            "{} of {} scenarios did not finish; rerun the same command to resume",
            infos.len() - rows.len(),
            infos.len()
        );
    }
    if let Some(m) = measured {
        compare_measured(m, &out_dir)?;
    }
    Ok(())
}

/// Runs an instrument study: progress on stderr (a line when a seed starts, at most every 10 s
/// while it runs, and when it ends), then the observables per seed with their mean ± sd.
fn run_instrument(study: &InstrumentStudy, out: Option<PathBuf>, jobs: usize) -> Result<()> {
    let out_dir = out.unwrap_or_else(|| study.default_out());
    let n = study.seeds.len();
    eprintln!(
        "instrument study `{}` ({}): {n} seed{} -> {}",
        study.name,
        study.instrument.kind(),
        if n == 1 { "" } else { "s" },
        out_dir.display()
    );
    // The plan first, from what `studies plan` measured or a finished seed (no probe here).
    match instrument_plan::plan(study, &out_dir, jobs, false, &mut |_| {}) {
        Ok(p) => eprint!("{}", instrument_plan::table(&p)),
        Err(e) => eprintln!("plan: {e}"),
    }
    let start = Instant::now();
    let last = std::sync::Mutex::new(std::collections::BTreeMap::<u64, Instant>::new());
    let done = std::sync::atomic::AtomicUsize::new(0);
    let on = |ev: instrument_runner::Event| match ev {
        instrument_runner::Event::Started { seed } => {
            last.lock().expect("lock").remove(&seed);
            eprintln!("seed {seed}: started");
        }
        instrument_runner::Event::Progress { seed, fraction } => {
            // The first report of a run is shown at once (a resumed run says where it
            // resumed), the others at most every 10 s.
            let mut l = last.lock().expect("lock");
            let due = l
                .get(&seed)
                .is_none_or(|t| t.elapsed().as_secs_f64() >= 10.0);
            if due {
                l.insert(seed, Instant::now());
                eprintln!(
                    "seed {seed}: {:.0} % ({:.0} s since the start)",
                    100.0 * fraction,
                    start.elapsed().as_secs_f64()
                );
            }
        }
        instrument_runner::Event::Finished(r) => {
            let k = done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
            if r.resumed {
                eprintln!("[{k}/{n}] seed {}: already done", r.seed);
            } else {
                eprintln!("[{k}/{n}] seed {}: done in {:.0} s", r.seed, r.wall_seconds);
            }
        }
        instrument_runner::Event::Failed { seed, message } => {
            let k = done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
            eprintln!("[{k}/{n}] seed {seed}: FAILED: {message}");
        }
    };
    let results = instrument_runner::run(study, &out_dir, jobs, &on);
    let ok: Vec<_> = results
        .iter()
        .filter_map(|r| r.as_ref().ok())
        .cloned()
        .collect();
    let names = study.instrument.observable_names();
    if !ok.is_empty() {
        let path = instrument_runner::write_table(&out_dir, &names, &ok)?;
        eprintln!("wrote {}", path.display());
        let cell = |name: &str, o: &_| study.instrument.cell(name, o);
        print!("{}", instrument_runner::table(&names, &ok, &cell));
    }
    eprintln!(
        "study {} in {:.0} s",
        if ok.len() == n {
            "finished"
        } else {
            "incomplete"
        },
        start.elapsed().as_secs_f64()
    );
    if ok.len() < n {
        bail!(
            "{} of {n} seeds did not finish; rerun the same command to run them (finished seeds \
             are kept)",
            n - ok.len()
        );
    }
    Ok(())
}
