//! The cost plan of a study before it runs: per scenario the particles it inserts, its time
//! step, steps and particle-steps, the engine's memory, and its wall time on this machine;
//! the study's total at the local pool's concurrency, and the executor that fits.
//!
//! The wall time comes from the throughput of the last finished scenario of the same kind in
//! the study's output directory (same engine, same fidelity) when there is one, otherwise from
//! a timed probe of the first scenario to run: its real fill and settling, then
//! [`PROBE_STEPS`] steps of the settled bed with the screws turning
//! ([`crate::feeder::probe`]), as many copies at once as the pool runs scenarios at once. A run's cost is its fill and settling (the probe's, scaled by
//! the particle count) plus its expected priming ([`expected_prime_s`]: from the barrel
//! length, the pitch and the screw speed) and its feeding at the bed's throughput. A
//! finished scenario costs nothing: the run reuses it.

use crate::Error;
use crate::feeder::scenario::{Scenario, Steps, expected_prime_s, steps_of};
use crate::feeder::setup::{fill_target, spheres_of};
use crate::results::SummaryFile;
use crate::runner::{self, RunOptions};
use crate::study::Study;
use serde::{Deserialize, Serialize};

/// The file a probe's rates are kept in, in the study's output directory, so that the
/// `studies run` after a `studies plan` shows the same wall times without probing again.
pub const PROBE_FILE: &str = "plan_probe.json";

/// A probe's rates and what they hold for: engine, fidelity, scenarios at once and threads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct ProbeCache {
    engine: String,
    fidelity: crate::feeder::Fidelity,
    concurrent: usize,
    threads: usize,
    source: String,
    rates: Rates,
}

/// Steps of the filled bed the probe times.
pub const PROBE_STEPS: u64 = 300;

/// Local wall time (s) above which a study is better sent to a cluster, when one is at hand.
pub const CLUSTER_ABOVE_S: f64 = 3600.0;

/// One scenario's cost.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioPlan {
    /// Scenario name.
    pub name: String,
    /// Spheres the fill inserts.
    pub particles: usize,
    /// Time step (s).
    pub dt_s: f64,
    /// Steps of the whole run (fill, settle as probed, the expected priming, feed).
    pub steps: u64,
    /// Particle-steps of the run.
    pub particle_steps: f64,
    /// Engine memory of the filled bed (bytes).
    pub memory_bytes: f64,
    /// Wall seconds on this machine at the scenario's thread count (0 when finished).
    pub wall_s: f64,
    /// True when its result is already stored.
    pub done: bool,
}

/// A study's cost.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Per scenario.
    pub scenarios: Vec<ScenarioPlan>,
    /// Where the throughput comes from, in words.
    pub source: String,
    /// Scenarios the local pool runs at once, and threads in each.
    pub concurrent: usize,
    /// Threads per scenario.
    pub threads: usize,
    /// The study's wall seconds on this machine with the local pool.
    pub total_wall_s: f64,
    /// `local` or `slurm`.
    pub recommend: &'static str,
    /// Why.
    pub reason: String,
}

/// The throughput model: per particle the wall seconds and steps of the fill and settling, and
/// the wall seconds of one particle-step of the bed with the screws turning.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Rates {
    fill_s_per_particle: f64,
    fill_steps_per_particle: f64,
    settle_steps: u64,
    bed_s_per_particle_step: f64,
    bytes_per_particle: f64,
}

/// The steps of scenario `s` after its settling: its priming (`prime_s`, in s) and the
/// feeding.
fn steps_after_settle(s: &Scenario, prime_s: f64) -> u64 {
    let f = &s.fidelity;
    let prime = if prime_s > 0.0 {
        steps_of(prime_s, f.dt_s)
    } else {
        0
    };
    prime + Steps::of(f).feed
}

/// Rates from a finished scenario: its whole run's particle-steps over its wall time, with
/// its settling and priming as they were (the priming as `asm` predicts it when the result
/// does not hold the measured one), the fill counted in with it.
fn stored_rates(done: &SummaryFile, asm: &feedtwin_geometry::Assembly) -> Rates {
    let s = &done.scenario;
    let m = &done.summary;
    let per = 1.0 / m.particle_steps_per_s.max(1e-30);
    let n = m.particles.max(1) as f64;
    let settle_steps = steps_of(done.settling.settle_s, s.fidelity.dt_s);
    let prime = if done.settling.prime_s > 0.0 {
        done.settling.prime_s
    } else {
        expected_prime_s(s, asm)
    };
    let after = steps_after_settle(s, prime) as f64;
    let before = (m.wall_seconds * m.particle_steps_per_s / n - after).max(0.0);
    Rates {
        fill_s_per_particle: before * per,
        fill_steps_per_particle: 0.0,
        settle_steps,
        bed_s_per_particle_step: per,
        bytes_per_particle: f64::NAN,
    }
}

/// Times the probe on the first scenario without a result.
fn run_probe(
    scenarios: &[Scenario],
    collected: &[Option<SummaryFile>],
    asm: &feedtwin_geometry::Assembly,
    (concurrent, threads): (usize, usize),
    opts: &RunOptions,
    log: &mut dyn FnMut(&str),
) -> crate::Result<(Rates, String)> {
    let first = scenarios
        .iter()
        .zip(collected)
        .find(|(_, r)| r.is_none())
        .map_or(&scenarios[0], |x| x.0);
    log(&format!(
        "probing {}: its fill, its settling and {PROBE_STEPS} steps of the settled bed, {concurrent} \
         at once on {threads} thread{} each",
        first.name,
        if threads == 1 { "" } else { "s" }
    ));
    // As many copies side by side as the pool runs scenarios at once, so that the probe
    // meets the contention for cores and memory the run will meet; their times are averaged.
    let probes: Vec<_> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..concurrent.max(1))
            .map(|_| scope.spawn(|| crate::feeder::probe(first, asm, PROBE_STEPS)))
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("probe thread"))
            .collect()
    });
    let mut p = None::<crate::feeder::Probe>;
    let k = probes.len() as f64;
    for r in probes {
        let r = r.map_err(|e| Error::io(&opts.out_dir, format!("probe: {e}")))?;
        let mean = p.get_or_insert(crate::feeder::Probe {
            fill_seconds: 0.0,
            settle_seconds: 0.0,
            bed_seconds: 0.0,
            ..r
        });
        mean.fill_seconds += r.fill_seconds / k;
        mean.settle_seconds += r.settle_seconds / k;
        mean.bed_seconds += r.bed_seconds / k;
    }
    let p = p.expect("at least one probe");
    let n = p.particles.max(1) as f64;
    let bed = p.bed_seconds / (n * p.bed_steps as f64);
    Ok((
        Rates {
            fill_s_per_particle: (p.fill_seconds + p.settle_seconds) / n,
            fill_steps_per_particle: p.fill_steps as f64 / n,
            settle_steps: p.settle_steps,
            bed_s_per_particle_step: bed,
            bytes_per_particle: p.bytes_per_particle,
        },
        format!(
            "a probe of {}: fill and settle {:.1} s, then {:.2e} particle-steps/s on the bed",
            first.name,
            p.fill_seconds + p.settle_seconds,
            1.0 / bed
        ),
    ))
}

/// Plans `study` as `studies run` with `opts` would run it. Without a stored throughput or a
/// kept probe, `probe` times one (`log` hears of it); otherwise the wall times are unknown
/// (NaN) and the steps, particle-steps and particles stand alone.
pub fn plan(
    study: &Study,
    opts: &RunOptions,
    probe: bool,
    log: &mut dyn FnMut(&str),
) -> crate::Result<Plan> {
    let study = runner::study_with_fidelity(study, opts.fidelity.as_deref())?;
    let count = study.scenarios(1).len();
    let (concurrent, threads) = runner::split_threads(runner::total_threads(opts.jobs), count);
    let collected = runner::collect_results(&study, opts)?;
    let scenarios = study.scenarios(threads);
    let asm = crate::machines::build(&study.geometry, study.fidelity.particle_diameter_m)?;
    let same_kind = collected
        .iter()
        .flatten()
        .rfind(|d| d.scenario.fidelity == study.fidelity);
    let (rates, source) = match same_kind {
        Some(d) => (
            Some(stored_rates(d, &asm)),
            format!(
                "the stored throughput of {} ({:.2e} particle-steps/s on {} thread{})",
                d.scenario.name,
                d.summary.particle_steps_per_s,
                d.summary.threads,
                if d.summary.threads == 1 { "" } else { "s" }
            ),
        ),
        None => {
            let engine = crate::results::engine_fingerprint(&asm);
            let path = opts.out_dir.join(PROBE_FILE);
            let cached = std::fs::read_to_string(&path)
                .ok()
                .and_then(|t| serde_json::from_str::<ProbeCache>(&t).ok())
                .filter(|c| {
                    c.engine == engine
                        && c.fidelity == study.fidelity
                        && (c.concurrent, c.threads) == (concurrent, threads)
                });
            match cached {
                Some(c) => (Some(c.rates), c.source),
                None if !probe => (
                    None,
                    "nothing yet: `studies plan` times a probe".to_string(),
                ),
                None => {
                    let (rates, source) = run_probe(
                        &scenarios,
                        &collected,
                        &asm,
                        (concurrent, threads),
                        opts,
                        log,
                    )?;
                    let c = ProbeCache {
                        engine,
                        fidelity: study.fidelity.clone(),
                        concurrent,
                        threads,
                        source: source.clone(),
                        rates: rates.clone(),
                    };
                    // The cache saves the next plan a probe; without it the plan still stands.
                    if std::fs::create_dir_all(&opts.out_dir).is_ok()
                        && let Ok(text) = serde_json::to_string_pretty(&c)
                    {
                        let _ = feedtwin_core::io::atomic::write_atomic(&path, text.as_bytes());
                    }
                    (Some(rates), source)
                }
            }
        }
    };
    let rows: Vec<ScenarioPlan> = scenarios
        .iter()
        .zip(&collected)
        .map(|(s, done)| {
            let f = &s.fidelity;
            let n = spheres_of(f, fill_target(f, &asm, s.powder.density_kg_m3));
            let nf = n as f64;
            // Without rates the fill is taken as expected_end_time's 0.3 s and settling as
            // its longest.
            let (fill_steps, settle_steps) = match &rates {
                Some(r) => (
                    (r.fill_steps_per_particle * nf).round() as u64,
                    r.settle_steps,
                ),
                None => (steps_of(0.3, f.dt_s), Steps::of(f).settle),
            };
            let after = steps_after_settle(s, expected_prime_s(s, &asm));
            let particle_steps = 0.5 * nf * fill_steps as f64 + nf * (settle_steps + after) as f64;
            let (wall, memory) = match &rates {
                Some(r) => (
                    r.fill_s_per_particle * nf + r.bed_s_per_particle_step * nf * after as f64,
                    r.bytes_per_particle * nf,
                ),
                None => (f64::NAN, f64::NAN),
            };
            ScenarioPlan {
                name: s.name.clone(),
                particles: n,
                dt_s: f.dt_s,
                steps: fill_steps + settle_steps + after,
                particle_steps,
                memory_bytes: memory,
                wall_s: if done.is_some() { 0.0 } else { wall },
                done: done.is_some(),
            }
        })
        .collect();
    let total_wall_s = pool_wall(
        &rows.iter().map(|r| r.wall_s).collect::<Vec<_>>(),
        concurrent,
    );
    let at_hand = which("sbatch");
    let (recommend, reason) = if total_wall_s.is_nan() {
        (
            "local",
            "the wall time is not measured yet: `studies plan` measures it".to_string(),
        )
    } else if total_wall_s > CLUSTER_ABOVE_S && at_hand {
        (
            "slurm",
            format!(
                "{:.1} h here; sbatch is at hand: `--executor slurm` runs the scenarios side by side",
                total_wall_s / 3600.0
            ),
        )
    } else if total_wall_s > CLUSTER_ABOVE_S {
        (
            "local",
            format!(
                "{:.1} h here, but no sbatch on PATH: on a cluster's login node use `--executor slurm`",
                total_wall_s / 3600.0
            ),
        )
    } else {
        (
            "local",
            format!(
                "under {:.0} min here: a cluster's queue would not pay",
                CLUSTER_ABOVE_S / 60.0
            ),
        )
    };
    Ok(Plan {
        scenarios: rows,
        source,
        concurrent,
        threads,
        total_wall_s,
        recommend,
        reason,
    })
}

/// The wall time of the local pool: `walls` taken in order by `concurrent` workers, each
/// starting the next scenario when it is free (as [`runner::run_scenarios`] does).
pub fn pool_wall(walls: &[f64], concurrent: usize) -> f64 {
    if walls.iter().any(|w| w.is_nan()) {
        return f64::NAN;
    }
    let mut free = vec![0.0f64; concurrent.max(1)];
    for &w in walls {
        let k = (0..free.len())
            .min_by(|&a, &b| free[a].total_cmp(&free[b]))
            .unwrap_or(0);
        free[k] += w;
    }
    free.into_iter().fold(0.0, f64::max)
}

/// True when `cmd` is an executable on PATH.
fn which(cmd: &str) -> bool {
    std::env::var_os("PATH")
        .is_some_and(|p| std::env::split_paths(&p).any(|d| d.join(cmd).is_file()))
}

/// The plan as a table with its total and recommendation.
pub fn table(p: &Plan) -> String {
    let mut t = format!(
        "{:<28} {:>9} {:>9} {:>9} {:>12} {:>9} {:>10}\n",
        "scenario", "particles", "dt s", "steps", "part.-steps", "memory", "wall"
    );
    for r in &p.scenarios {
        t.push_str(&format!(
            "{:<28} {:>9} {:>9.1e} {:>9} {:>12.3e} {:>9} {:>10}\n",
            r.name,
            r.particles,
            r.dt_s,
            r.steps,
            r.particle_steps,
            if r.memory_bytes.is_nan() {
                "?".to_string()
            } else {
                format!("{:.1} MB", r.memory_bytes / 1e6)
            },
            if r.done {
                "done".to_string()
            } else if r.wall_s.is_nan() {
                "?".to_string()
            } else {
                duration(r.wall_s)
            }
        ));
    }
    t.push_str(&format!(
        "total: {} on this machine ({} at once, {} thread{} each); from {}\n",
        duration(p.total_wall_s),
        p.concurrent,
        p.threads,
        if p.threads == 1 { "" } else { "s" },
        p.source
    ));
    t.push_str(&format!("executor: {} ({})\n", p.recommend, p.reason));
    t
}

/// Seconds as `42 s`, `12.5 min` or `3.2 h`.
pub fn duration(s: f64) -> String {
    if s.is_nan() {
        "unknown".to_string()
    } else if s < 120.0 {
        format!("{s:.0} s")
    } else if s < 7200.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The priming estimate against the primings measured on the examples with engine
    /// trajectory version 5 (`studies run`: the quick study 2026-12-20, 2.4-2.7 s at 96 rpm and
    /// 0.9-1.0 s at 243 rpm over its 30 mm barrel; the paracetamol study with the presets'
    /// cohesion rule 2026-12-21, 3.24-3.25 s at 243 rpm over the 100 mm barrel), within 10 %.
    #[test]
    fn the_priming_estimate_follows_barrel_pitch_and_speed() {
        for (text, file, measured) in [
            (
                include_str!("../../examples/quick.toml"),
                "quick.toml",
                [(96.0, 2.4, 2.7), (243.0, 0.9, 1.0)].as_slice(),
            ),
            (
                include_str!("../../examples/paracetamol.toml"),
                "paracetamol.toml",
                [(243.0, 3.24, 3.25)].as_slice(),
            ),
        ] {
            let study = crate::study::parse_study(text, file).unwrap();
            let asm = crate::machines::build(&study.geometry, study.fidelity.particle_diameter_m)
                .unwrap();
            for &(rpm, lo, hi) in measured {
                let s = study
                    .scenarios(1)
                    .into_iter()
                    .find(|s| s.screw_rpm == rpm)
                    .unwrap();
                let t = expected_prime_s(&s, &asm);
                assert!(
                    t > 0.9 * lo && t < 1.1 * hi,
                    "{file} at {rpm} rpm: {t} s against {lo}-{hi} s"
                );
                // No measured priming came before the plug-flow bound a study may wait for.
                let mut one = s.clone();
                one.fidelity.prime_min_barrels = 1.0;
                let earliest = crate::feeder::scenario::earliest_prime_s(&one, &asm);
                assert!(
                    earliest < lo && earliest < t,
                    "{file} at {rpm} rpm: {earliest} s"
                );
            }
        }
    }

    /// The plug-flow bound of the priming with `prime_min_barrels = 1`: the barrel's length at
    /// one pitch per revolution (100 mm at the Brabender's 20 mm pitch: 5 revolutions, 1.235 s
    /// at 243 rpm), capped by the longest priming; none by default or without priming.
    #[test]
    fn priming_cannot_end_before_the_flights_have_crossed_the_barrel() {
        let study = crate::study::parse_study(
            include_str!("../../examples/paracetamol.toml"),
            "paracetamol.toml",
        )
        .unwrap();
        let asm =
            crate::machines::build(&study.geometry, study.fidelity.particle_diameter_m).unwrap();
        let mut s = study.scenarios(1).remove(0);
        s.screw_rpm = 243.0;
        // Off by default: the first exit ends the priming.
        assert_eq!(crate::feeder::scenario::earliest_prime_s(&s, &asm), 0.0);
        s.fidelity.prime_min_barrels = 1.0;
        let t = crate::feeder::scenario::earliest_prime_s(&s, &asm);
        assert!((t - 5.0 * 60.0 / 243.0).abs() < 1e-12, "{t}");
        s.fidelity.prime_max_s = 1.0;
        assert_eq!(crate::feeder::scenario::earliest_prime_s(&s, &asm), 1.0);
        s.fidelity.prime_max_s = 0.0;
        assert_eq!(crate::feeder::scenario::earliest_prime_s(&s, &asm), 0.0);
    }

    #[test]
    fn the_pool_takes_scenarios_in_order_on_the_first_free_worker() {
        assert_eq!(pool_wall(&[10.0, 10.0, 10.0], 2), 20.0);
        assert_eq!(pool_wall(&[30.0, 10.0, 10.0, 10.0], 2), 30.0);
        assert_eq!(pool_wall(&[5.0, 7.0], 1), 12.0);
        assert_eq!(pool_wall(&[], 2), 0.0);
        assert!(pool_wall(&[1.0, f64::NAN], 2).is_nan());
    }

    #[test]
    fn durations_read_in_their_unit() {
        assert_eq!(duration(42.0), "42 s");
        assert_eq!(duration(750.0), "12.5 min");
        assert_eq!(duration(3.0 * 3600.0), "3.0 h");
    }
}
