//! The cost plan of an instrument study before it runs (`studies plan`, and the first lines
//! of `studies run`): the spheres of a seed's bed, its time step, the steps of each stage of
//! its procedure (a settling or a discharge at its limit), its particle-steps, the engine's
//! memory, and the wall time of each seed and of the study on this machine with the seeds
//! side by side as the runner puts them.
//!
//! The wall time is the particle-steps at a throughput taken from, in order: a finished seed
//! of the same study in the output directory that ran from start to end (its wall time over
//! its planned particle-steps, so that settlings shorter than their limits count as they
//! were); a probe kept there ([`PROBE_FILE`]); or a probe timed now, [`PROBE_STEPS`] steps of
//! the engine with the bed's spheres on a dense lattice ([`super::Instrument::probe_bed`]), as
//! many side by side as the run puts. A probe counts every settling at its limit, so its wall time
//! is an upper bound where the plan says "at most".

use super::RunCost;
use super::runner;
use super::study::InstrumentStudy;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The file a probe's throughput is kept in, in the study's output directory.
pub const PROBE_FILE: &str = "plan_probe.json";

/// Steps of the probe bed the probe times.
pub const PROBE_STEPS: u64 = 300;

/// One seed's cost.
#[derive(Debug, Clone, PartialEq)]
pub struct SeedPlan {
    /// The seed.
    pub seed: u64,
    /// True when its result is already stored (it costs nothing).
    pub done: bool,
    /// Wall seconds on this machine (0 when done, NaN without a throughput).
    pub wall_s: f64,
}

/// An instrument study's cost.
#[derive(Debug, Clone, PartialEq)]
pub struct InstrumentPlan {
    /// The run of one seed (every seed's is the same but for its placement).
    pub cost: RunCost,
    /// Per seed.
    pub seeds: Vec<SeedPlan>,
    /// Engine memory of the bed (bytes; NaN when not probed).
    pub memory_bytes: f64,
    /// Seeds run at once, and engine threads of each.
    pub concurrent: usize,
    /// Engine threads per seed.
    pub threads: usize,
    /// Wall seconds of one particle-step (NaN when unknown).
    pub s_per_particle_step: f64,
    /// Where the throughput comes from, in words.
    pub source: String,
    /// The study's wall seconds on this machine.
    pub total_wall_s: f64,
}

/// A probe's throughput and what it holds for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct ProbeCache {
    engine: String,
    run: String,
    concurrent: usize,
    threads: usize,
    s_per_particle_step: f64,
    bytes_per_particle: f64,
    source: String,
}

/// Plans `study` as `studies run --out out --jobs jobs` would run it. Without a finished
/// seed or a kept probe, `probe` times one (`log` hears of it); otherwise the wall times are
/// unknown (NaN) and the rest stands alone.
pub fn plan(
    study: &InstrumentStudy,
    out: &Path,
    jobs: usize,
    probe: bool,
    log: &mut dyn FnMut(&str),
) -> crate::Result<InstrumentPlan> {
    let n = study.seeds.len();
    let (concurrent, threads) = crate::runner::split_threads(crate::runner::total_threads(jobs), n);
    let first = study.specimen(study.seeds[0], threads);
    let cost = study.instrument.cost(&first)?;
    let stored = study
        .seeds
        .iter()
        .find_map(|&s| runner::finished_run(study, out, s).map(|r| (s, r)))
        .filter(|(_, r)| r.threads == threads && r.wall_seconds > 0.0);
    let (rate, bytes, source) = match stored {
        Some((seed, r)) => {
            // Every seed's run is planned alike: the finished one's cost is the same.
            let rate = r.wall_seconds / cost.particle_steps().max(1.0);
            (
                rate,
                f64::NAN,
                format!(
                    "the finished seed {seed} ({:.0} s on {threads} thread{}, {:.2e} planned \
                     particle-steps/s)",
                    r.wall_seconds,
                    if threads == 1 { "" } else { "s" },
                    1.0 / rate
                ),
            )
        }
        None => {
            let engine = crate::results::engine_key();
            let run = first.run_key(&study.digest);
            let path = out.join(PROBE_FILE);
            let kept = std::fs::read_to_string(&path)
                .ok()
                .and_then(|t| serde_json::from_str::<ProbeCache>(&t).ok())
                .filter(|c| {
                    c.engine == engine
                        && c.run == run
                        && (c.concurrent, c.threads) == (concurrent, threads)
                });
            match kept {
                Some(c) => (c.s_per_particle_step, c.bytes_per_particle, c.source),
                None if !probe => (
                    f64::NAN,
                    f64::NAN,
                    "nothing yet: `studies plan` times a probe".to_string(),
                ),
                None => {
                    let c = run_probe(study, (concurrent, threads), log)?;
                    let c = ProbeCache { engine, run, ..c };
                    // The kept probe saves the next plan a probe; without it the plan stands.
                    if std::fs::create_dir_all(out).is_ok()
                        && let Ok(text) = serde_json::to_string_pretty(&c)
                    {
                        let _ = feedtwin_core::io::atomic::write_atomic(&path, text.as_bytes());
                    }
                    (c.s_per_particle_step, c.bytes_per_particle, c.source)
                }
            }
        }
    };
    let seeds: Vec<SeedPlan> = study
        .seeds
        .iter()
        .map(|&seed| {
            let done = runner::finished(study, out, seed).is_some();
            SeedPlan {
                seed,
                done,
                wall_s: if done {
                    0.0
                } else {
                    rate * cost.particle_steps()
                },
            }
        })
        .collect();
    let walls: Vec<f64> = seeds.iter().map(|s| s.wall_s).collect();
    Ok(InstrumentPlan {
        memory_bytes: bytes * cost.spheres as f64,
        total_wall_s: crate::plan::pool_wall(&walls, concurrent),
        cost,
        seeds,
        concurrent,
        threads,
        s_per_particle_step: rate,
        source,
    })
}

/// Times the probe bed of the study's first seed ([`time_probe`]).
fn run_probe(
    study: &InstrumentStudy,
    (concurrent, threads): (usize, usize),
    log: &mut dyn FnMut(&str),
) -> crate::Result<ProbeCache> {
    let sp = study.specimen(study.seeds[0], threads);
    log(&format!(
        "probing seed {}: {PROBE_STEPS} steps of its engine with its bed on a dense lattice, \
         {concurrent} at once on {threads} thread{} each",
        sp.seed,
        if threads == 1 { "" } else { "s" }
    ));
    let p = time_probe(study.instrument.as_ref(), &sp, concurrent)?;
    Ok(ProbeCache {
        engine: String::new(),
        run: String::new(),
        concurrent,
        threads,
        s_per_particle_step: p.s_per_particle_step,
        bytes_per_particle: p.bytes_per_particle,
        source: format!(
            "a probe of {} spheres ({:.2e} particle-steps/s)",
            p.particles,
            1.0 / p.s_per_particle_step
        ),
    })
}

/// What a probe measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProbeTiming {
    /// Wall seconds of one particle-step.
    pub s_per_particle_step: f64,
    /// Spheres of the probe bed.
    pub particles: usize,
    /// Engine memory per sphere (bytes).
    pub bytes_per_particle: f64,
}

/// Times [`PROBE_STEPS`] steps of `instrument`'s probe bed on `sp`
/// ([`super::Instrument::probe_bed`]), `concurrent` copies side by side on `sp.threads` threads
/// each, so that the probe meets the contention for cores and memory the runs will meet; their
/// times are averaged.
pub fn time_probe(
    instrument: &dyn super::Instrument,
    sp: &super::Specimen,
    concurrent: usize,
) -> crate::Result<ProbeTiming> {
    let timed: Vec<crate::Result<ProbeTiming>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..concurrent.max(1))
            .map(|_| {
                scope.spawn(|| {
                    let mut sim = instrument.probe_bed(sp)?;
                    // The first step builds the neighbour list from nothing: untimed.
                    sim.step()?;
                    let t = std::time::Instant::now();
                    sim.run(PROBE_STEPS)?;
                    let s = t.elapsed().as_secs_f64();
                    let stats = sim.stats();
                    let n = stats.particles.max(1);
                    Ok(ProbeTiming {
                        s_per_particle_step: s / (n as f64 * PROBE_STEPS as f64),
                        particles: stats.particles,
                        bytes_per_particle: stats.bytes as f64 / n as f64,
                    })
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("probe thread"))
            .collect()
    });
    let k = timed.len() as f64;
    let mut mean = ProbeTiming {
        s_per_particle_step: 0.0,
        particles: 0,
        bytes_per_particle: 0.0,
    };
    for r in timed {
        let r = r?;
        mean.s_per_particle_step += r.s_per_particle_step / k;
        mean.particles = r.particles;
        mean.bytes_per_particle = r.bytes_per_particle;
    }
    Ok(mean)
}

/// The plan as text: the stages of a seed's run, then a line per seed and the total.
pub fn table(p: &InstrumentPlan) -> String {
    let c = &p.cost;
    let mut t = format!(
        "one seed's run: {} spheres, dt {:.2e} s, {} steps, {:.3e} particle-steps, memory {}\n",
        c.spheres,
        c.dt_s,
        c.steps(),
        c.particle_steps(),
        if p.memory_bytes.is_nan() {
            "?".to_string()
        } else {
            format!("{:.1} MB", p.memory_bytes / 1e6)
        }
    );
    t.push_str(&format!(
        "{:<34} {:>10} {:>12}\n",
        "stage", "steps", "simulated s"
    ));
    for s in &c.stages {
        t.push_str(&format!(
            "{:<34} {:>10} {:>12}\n",
            s.name,
            format!("{}{}", if s.at_most { "≤ " } else { "" }, s.steps),
            format!("{:.3}", s.steps as f64 * c.dt_s)
        ));
    }
    // A throughput from a finished seed counts its settlings as they were; a probe's counts
    // them at their limits.
    let bound = c.at_most() && !p.source.starts_with("the finished seed");
    for s in &p.seeds {
        t.push_str(&format!(
            "seed {:<6} {}\n",
            s.seed,
            if s.done {
                "done".to_string()
            } else if s.wall_s.is_nan() {
                "?".to_string()
            } else {
                format!(
                    "{}{}",
                    if bound { "at most " } else { "" },
                    crate::plan::duration(s.wall_s)
                )
            }
        ));
    }
    t.push_str(&format!(
        "total: {}{} on this machine ({} at once, {} thread{} each); from {}\n",
        if bound && !p.total_wall_s.is_nan() {
            "at most "
        } else {
            ""
        },
        crate::plan::duration(p.total_wall_s),
        p.concurrent,
        p.threads,
        if p.threads == 1 { "" } else { "s" },
        p.source
    ));
    t
}
