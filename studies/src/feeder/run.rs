//! One feeder scenario, end to end: the seed's procedure (fill from the factory above the
//! agitator, settle under gravity, start screws and agitator together, feed at constant screw
//! speed until the duration ends or the hopper is empty), sampling the observables, writing
//! the results atomically and checkpointing so a killed run resumes where it stopped.
//!
//! All phase boundaries, samples and checkpoints fall on whole step counts, so a resumed run
//! takes exactly the steps an uninterrupted one takes and gives bit-identical results.

use super::fidelity::{Fidelity, ParticleShape};
use super::observe::{self, CatchScale, Sample};
use super::powder::Powder;
use crate::events::{Command, Controls, Event, ScenarioSummary};
use feedtwin_core::clumps::ClumpTemplate;
use feedtwin_core::particles::NO_INDEX;
use feedtwin_core::sdk::vec3;
use feedtwin_core::{Aabb, BodyHandle, Factory, ParticleTemplate, Simulation, SimulationBuilder};
use feedtwin_geometry::{Assembly, Role, region};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::mpsc::Sender;
use std::time::Instant;

/// What a scenario is: machine, powder, operating point, fidelity and seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    /// Directory-safe name.
    pub name: String,
    /// Powder.
    pub powder: Powder,
    /// Screw speed (rpm).
    pub screw_rpm: f64,
    /// Screw:agitator speed ratio.
    pub ratio: f64,
    /// Fidelity.
    pub fidelity: Fidelity,
    /// Seed of the factory.
    pub seed: u64,
    /// Worker threads inside the scenario.
    pub threads: usize,
}

/// Why a scenario stopped without results.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// Set-up failed (geometry, materials, guards).
    #[error("scenario `{scenario}`: {message}")]
    Setup {
        /// Scenario name.
        scenario: String,
        /// What failed.
        message: String,
    },
    /// The engine stopped the run.
    #[error("scenario `{scenario}` stopped at t = {time:.4} s in phase {phase}: {message}")]
    Step {
        /// Scenario name.
        scenario: String,
        /// Simulated time (s).
        time: f64,
        /// Phase.
        phase: String,
        /// The engine's message.
        message: String,
    },
    /// A file could not be written or read.
    #[error("{path}: {message}")]
    Io {
        /// Path.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// A front end cancelled it; its last checkpoint is kept.
    #[error("scenario `{0}` cancelled")]
    Cancelled(String),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
enum Phase {
    Fill,
    Settle,
    Prime,
    Feed,
}

impl Phase {
    fn name(self) -> &'static str {
        match self {
            Phase::Fill => "fill",
            Phase::Settle => "settle",
            Phase::Prime => "prime",
            Phase::Feed => "feed",
        }
    }
}

/// Everything besides the engine state that a checkpoint must restore.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct State {
    phase: Phase,
    /// Steps taken in the current phase.
    phase_steps: u64,
    target: usize,
    inserted: usize,
    stalled_inserts: u32,
    factory_rng: u64,
    mass_in_kg: f64,
    prime_out_kg: f64,
    feed_start_s: f64,
    band_edges: Vec<f64>,
    front0: usize,
    back0: usize,
    left_ids: Vec<u32>,
    right_ids: Vec<u32>,
    sink_seen: usize,
    scale: CatchScale,
    samples: Vec<Sample>,
    particle_steps: f64,
    wall_seconds: f64,
    feed_particle_steps: f64,
    feed_wall_seconds: f64,
}

impl State {
    fn new(m: &Machine) -> Self {
        State {
            phase: Phase::Fill,
            phase_steps: 0,
            target: m.target,
            inserted: 0,
            stalled_inserts: 0,
            factory_rng: m.factory.rng_state(),
            mass_in_kg: 0.0,
            prime_out_kg: 0.0,
            feed_start_s: 0.0,
            band_edges: Vec::new(),
            front0: 0,
            back0: 0,
            left_ids: Vec::new(),
            right_ids: Vec::new(),
            sink_seen: 0,
            scale: CatchScale::default(),
            samples: Vec::new(),
            particle_steps: 0.0,
            wall_seconds: 0.0,
            feed_particle_steps: 0.0,
            feed_wall_seconds: 0.0,
        }
    }
}

const CHECKPOINT_MAGIC: &[u8; 8] = b"FTWNSCN2";
/// Simulated interval between factory insertions during filling (s).
const INSERT_EVERY_S: f64 = 0.02;
/// A fill that inserts nothing for this many tries in a row is refused.
const MAX_STALLS: u32 = 200;

/// Output files of a scenario directory.
pub mod files {
    /// Time series (CSV), one row per sample.
    pub const TIMESERIES: &str = "timeseries.csv";
    /// Every exit from the outlet (CSV): time, mass, band.
    pub const EXITS: &str = "exits.csv";
    /// The summary (JSON); written last, so its presence marks a finished scenario.
    pub const SUMMARY: &str = "summary.json";
    /// The resumable checkpoint (removed when the scenario finishes).
    pub const CHECKPOINT: &str = "checkpoint.bin";
}

/// The result file of a finished scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SummaryFile {
    /// The scenario that produced it.
    pub scenario: Scenario,
    /// Its summary.
    pub summary: ScenarioSummary,
    /// Where every sphere went.
    #[serde(default)]
    pub balance: Balance,
    /// The engine and machine that produced it ([`engine_fingerprint`]): a stored result is
    /// reused only by the same engine on the same meshes.
    #[serde(default)]
    pub engine: String,
}

/// The engine's trajectory version and a hash of the machine's parts (surfaces and axes),
/// which a finished scenario records: a change to either (a new engine, or a mesh that now
/// follows the particle size) means its results must be computed again.
pub fn engine_fingerprint(asm: &Assembly) -> String {
    let words = asm.parts.iter().flat_map(|p| {
        let b = feedtwin_core::Body::new(&p.name, p.shape.clone(), 0);
        std::iter::once(b.fingerprint()).chain(p.origin.iter().chain(&p.axis).map(|c| c.to_bits()))
    });
    format!(
        "trajectory v{} machine {:016x}",
        feedtwin_core::TRAJECTORY_VERSION,
        feedtwin_core::fnv1a(words.flat_map(u64::to_le_bytes))
    )
}

/// The mass balance at the end of a scenario: inserted = inside + removed, sphere by sphere.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Balance {
    /// Spheres inserted by the factory.
    pub spheres_inserted: usize,
    /// Spheres still in the machine.
    pub spheres_inside: usize,
    /// Spheres the outlet took (priming included).
    pub spheres_out: usize,
    /// Mass inserted (kg).
    pub mass_in_kg: f64,
    /// Mass still in the machine (kg).
    pub mass_inside_kg: f64,
    /// Mass the outlet took (kg).
    pub mass_out_kg: f64,
}

/// Reads a finished scenario's summary, if `dir` holds one that parses.
pub fn finished(dir: &Path) -> Option<SummaryFile> {
    let text = std::fs::read_to_string(dir.join(files::SUMMARY)).ok()?;
    serde_json::from_str(&text).ok()
}

struct Machine {
    sim: Simulation,
    screws: Vec<(BodyHandle, usize)>,
    agitator: Option<(BodyHandle, usize)>,
    factory: Factory,
    full_mass_kg: f64,
    target: usize,
}

fn setup_err(s: &Scenario, m: impl std::fmt::Display) -> ScenarioError {
    ScenarioError::Setup {
        scenario: s.name.clone(),
        message: m.to_string(),
    }
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> ScenarioError {
    ScenarioError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

fn build(s: &Scenario, asm: &Assembly) -> Result<Machine, ScenarioError> {
    let f = &s.fidelity;
    let table = s.powder.table(f).map_err(|e| setup_err(s, e))?;
    let law = s.powder.law(&table, f).map_err(|e| setup_err(s, e))?;
    let r = 0.5 * f.particle_diameter_m;
    let mut sim = SimulationBuilder::new(table, law, asm.domain, f.dt_s)
        .skin(0.4 * r)
        .threads(s.threads.max(1))
        .build()
        .map_err(|e| setup_err(s, e))?;
    let mut screws = Vec::new();
    let mut agitator = None;
    for (k, part) in asm.parts.iter().enumerate() {
        // The dividing wall of a simplified domain takes particle–particle parameters.
        let species = if part.role == Role::DividingWall {
            0
        } else {
            1
        };
        let h = sim
            .add_body(part.body(species, 0.0))
            .map_err(|e| setup_err(s, e))?;
        match part.role {
            Role::Screw { .. } => screws.push((h, k)),
            Role::Agitator { .. } => agitator = Some((h, k)),
            _ => {}
        }
    }
    for sink in &asm.sinks {
        sim.add_sink(sink.clone());
    }
    let rho = s.powder.density_kg_m3;
    let template = match f.shape {
        ParticleShape::Sphere => ParticleTemplate::Sphere {
            radius: r,
            spread: 0.0,
            density: rho,
        },
        ParticleShape::Bisphere { spacing } => {
            let t = sim.add_clump_template(ClumpTemplate::bisphere(
                r,
                spacing * f.particle_diameter_m,
                rho,
            ));
            ParticleTemplate::Clump { template: t }
        }
    };
    let factory_box = asm
        .region(region::FACTORY)
        .ok_or_else(|| setup_err(s, format!("geometry `{}` has no factory region", asm.name)))?
        .aabb;
    let mut factory = Factory::new(factory_box, template, 0, s.seed);
    factory.gap = 0.05 * r;
    // Thrown down at 0.5 m/s so the fill takes less simulated time than a fall from rest.
    factory.velocity = [0.0, 0.0, -0.5];
    let full_mass_kg = asm.full_volume_m3 * f.solid_fraction() * rho;
    let target =
        (f.fill_pct / 100.0 * full_mass_kg / (f.particle_volume_m3() * rho)).round() as usize;
    if target == 0 {
        return Err(setup_err(
            s,
            format!(
                "fill_pct = {} % of the {:.3} L hopper is less than one particle",
                f.fill_pct,
                asm.full_volume_m3 * 1e3
            ),
        ));
    }
    let spheres = match f.shape {
        ParticleShape::Sphere => target,
        ParticleShape::Bisphere { .. } => 2 * target,
    };
    if spheres > f.max_particles {
        return Err(setup_err(
            s,
            format!(
                "fill_pct = {} % needs {spheres} spheres, above max_particles = {} of fidelity `{}`; \
             lower fill_pct or raise max_particles",
                f.fill_pct, f.max_particles, f.name
            ),
        ));
    }
    sim.reserve(spheres);
    Ok(Machine {
        sim,
        screws,
        agitator,
        factory,
        full_mass_kg,
        target,
    })
}

pub(crate) fn steps_of(t: f64, dt: f64) -> u64 {
    (t / dt).round().max(1.0) as u64
}

/// The simulated time a scenario is expected to end at (s), for progress gauges: filling takes
/// about a fall through the hopper (0.3 s) and priming, when on, about half a second.
pub fn expected_end_time(f: &Fidelity) -> f64 {
    let prime = if f.prime_max_s > 0.0 {
        0.5f64.min(f.prime_max_s)
    } else {
        0.0
    };
    0.3 + f.settle_s + prime + f.feed_s
}

/// The engine of scenario `s` as set up, before any particle: a simulation that a checkpoint
/// of [`primed`] restores into.
pub fn machine(s: &Scenario, asm: &Assembly) -> Result<Simulation, ScenarioError> {
    Ok(build(s, asm)?.sim)
}

/// Scenario `s` filled, settled and primed, with screws and agitator turning, as [`run`] has it
/// when the measured feeding begins (the same steps, so the same state), but without outputs:
/// for benchmarks of the feeding phase.
pub fn primed(s: &Scenario, asm: &Assembly) -> Result<Simulation, ScenarioError> {
    let mut m = build(s, asm)?;
    let mut st = State::new(&m);
    let f = &s.fidelity;
    let step_err =
        |sim: &Simulation, phase: Phase, e: feedtwin_core::StepError| ScenarioError::Step {
            scenario: s.name.clone(),
            time: sim.time(),
            phase: phase.name().into(),
            message: e.to_string(),
        };
    loop {
        insert(s, &mut m, &mut st)?;
        if st.inserted >= st.target {
            break;
        }
        let n = steps_of(INSERT_EVERY_S, f.dt_s);
        m.sim.run(n).map_err(|e| step_err(&m.sim, Phase::Fill, e))?;
    }
    let n = steps_of(f.settle_s, f.dt_s);
    m.sim
        .run(n)
        .map_err(|e| step_err(&m.sim, Phase::Settle, e))?;
    start_feed(s, asm, &mut m, &mut st);
    if f.prime_max_s > 0.0 {
        let (n, max) = (
            steps_of(f.sample_s, f.dt_s),
            steps_of(f.prime_max_s, f.dt_s),
        );
        let mut done = 0;
        while m.sim.sink_log().len() == st.sink_seen && done < max {
            m.sim
                .run(n)
                .map_err(|e| step_err(&m.sim, Phase::Prime, e))?;
            done += n;
        }
    }
    Ok(m.sim)
}

/// Runs (or resumes) scenario `s` on the machine `asm`, writing into `dir` the results and
/// the PNG plots and VTK snapshots that `outputs` asks for.
pub fn run(
    s: &Scenario,
    asm: &Assembly,
    dir: &Path,
    index: usize,
    events: &Sender<Event>,
    controls: &Controls,
    outputs: crate::study::Outputs,
) -> Result<ScenarioSummary, ScenarioError> {
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    let mut m = build(s, asm)?;
    let ckpt = dir.join(files::CHECKPOINT);
    let mut st = match read_checkpoint(&ckpt, &mut m)? {
        Some(st) => st,
        None => State::new(&m),
    };
    m.factory.set_rng_state(st.factory_rng);
    let _ = events.send(Event::ScenarioStarted {
        index,
        from_time: m.sim.time(),
    });
    let f = &s.fidelity;
    let dt = f.dt_s;
    let n_insert = steps_of(INSERT_EVERY_S, dt);
    let n_settle = steps_of(f.settle_s, dt);
    let n_feed = steps_of(f.feed_s, dt);
    let n_prime_max = steps_of(f.prime_max_s, dt);
    let n_sample = steps_of(f.sample_s, dt);
    let n_ckpt = if f.checkpoint_s > 0.0 {
        steps_of(f.checkpoint_s, dt)
    } else {
        u64::MAX
    };
    let n_vtk = if f.vtk_s > 0.0 {
        steps_of(f.vtk_s, dt)
    } else {
        u64::MAX
    };
    let vtk_dir = dir.join("vtk");
    let end_estimate = expected_end_time(f);
    let t_wall = Instant::now();
    let wall_before = st.wall_seconds;
    let mut last_progress = Instant::now();
    let mut steps_since = 0u64;
    let mut rate_clock = Instant::now();

    loop {
        // Front-end commands are polled between chunks of steps.
        match controls.get(index) {
            Command::Run => {}
            Command::Pause => {
                std::thread::sleep(std::time::Duration::from_millis(50));
                continue;
            }
            Command::Cancel => {
                st.wall_seconds = wall_before + t_wall.elapsed().as_secs_f64();
                write_checkpoint(&ckpt, &m, &st)?;
                let _ = events.send(Event::ScenarioCancelled { index });
                return Err(ScenarioError::Cancelled(s.name.clone()));
            }
        }
        // Steps to the next event of the phase.
        let chunk = match st.phase {
            Phase::Fill => n_insert - st.phase_steps % n_insert,
            Phase::Settle => (n_settle - st.phase_steps).min(n_sample),
            Phase::Prime | Phase::Feed => n_sample - st.phase_steps % n_sample,
        };
        if st.phase == Phase::Fill && st.phase_steps % n_insert == 0 {
            insert(s, &mut m, &mut st)?;
            if st.inserted >= st.target {
                st.mass_in_kg = alive_mass(&m.sim);
                st.phase = Phase::Settle;
                st.phase_steps = 0;
                continue;
            }
        }
        let np = m.sim.stats().particles as f64;
        let t_chunk = Instant::now();
        m.sim.run(chunk).map_err(|e| ScenarioError::Step {
            scenario: s.name.clone(),
            time: m.sim.time(),
            phase: st.phase.name().into(),
            message: e.to_string(),
        })?;
        st.phase_steps += chunk;
        st.particle_steps += np * chunk as f64;
        steps_since += chunk;
        match st.phase {
            Phase::Fill => {}
            Phase::Settle => {
                if st.phase_steps >= n_settle {
                    start_feed(s, asm, &mut m, &mut st);
                    if f.prime_max_s > 0.0 {
                        st.phase = Phase::Prime;
                    }
                    if outputs.vtk {
                        write_vtk(&m.sim, &vtk_dir, "feed_start")?;
                    }
                    if outputs.plots {
                        bed_png(s, asm, &m.sim, &dir.join("bed_feed_start.png"), 0.0)?;
                    }
                }
            }
            Phase::Prime => {
                // Primed when the outlet delivers its first particle: the catch scale is tared
                // there, as in the experiments (tare, fill, prime, then measure).
                let log = m.sim.sink_log();
                if log.len() > st.sink_seen || st.phase_steps >= n_prime_max {
                    if log.len() == st.sink_seen {
                        let _ = events.send(Event::Log(format!(
                            "{}: no particle reached the outlet within prime_max_s = {} s; \
                             measuring from here",
                            s.name, f.prime_max_s
                        )));
                    }
                    st.prime_out_kg += log[st.sink_seen..].iter().map(|r| r.mass).sum::<f64>();
                    st.sink_seen = log.len();
                    st.feed_start_s = m.sim.time();
                    st.phase = Phase::Feed;
                    st.phase_steps = 0;
                }
            }
            Phase::Feed => {
                record(s, asm, &mut m, &mut st);
                st.feed_particle_steps += np * chunk as f64;
                st.feed_wall_seconds += t_chunk.elapsed().as_secs_f64();
                let _ = events.send(Event::Sample {
                    index,
                    time: st.samples.last().map_or(0.0, |x| x.time_s),
                    mass_flow_kg_h: st.samples.last().map_or(0.0, |x| x.mass_flow_kg_h),
                    fill_pct: st.samples.last().map_or(0.0, |x| x.fill_pct),
                    feed_factor_g_rev: st.samples.last().map_or(0.0, |x| x.feed_factor_g_rev),
                });
                if st.phase_steps % n_vtk == 0 {
                    // The snapshot times are the user's (`vtk_s`); a bed view goes with each.
                    let t = m.sim.time() - st.feed_start_s;
                    let stem = format!("t{t:07.3}");
                    if outputs.vtk {
                        write_vtk(&m.sim, &vtk_dir, &stem)?;
                    }
                    if outputs.plots {
                        bed_png(s, asm, &m.sim, &dir.join(format!("bed_{stem}.png")), t)?;
                    }
                }
                let net = st.mass_in_kg - st.prime_out_kg - st.scale.total();
                if st.phase_steps >= n_feed || net <= 0.005 * st.mass_in_kg {
                    break;
                }
            }
        }
        // Checkpoints fall on whole multiples of the interval in total steps.
        if m.sim.step_count() % n_ckpt < chunk {
            st.factory_rng = m.factory.rng_state();
            st.wall_seconds = wall_before + t_wall.elapsed().as_secs_f64();
            write_checkpoint(&ckpt, &m, &st)?;
        }
        if last_progress.elapsed().as_secs_f64() > 0.25 {
            let el = rate_clock.elapsed().as_secs_f64();
            let rate = np * steps_since as f64 / el.max(1e-9);
            steps_since = 0;
            rate_clock = Instant::now();
            let t = m.sim.time();
            let elapsed = t_wall.elapsed().as_secs_f64();
            // Priming lasts until the first exit, which the estimate can only guess; once
            // feeding has begun the end is known.
            let end = match st.phase {
                Phase::Feed => st.feed_start_s + f.feed_s,
                Phase::Prime => end_estimate.max(t + f.feed_s),
                _ => end_estimate,
            };
            let eta = if t > 0.0 {
                elapsed / t * (end - t).max(0.0)
            } else {
                f64::NAN
            };
            let _ = events.send(Event::Progress {
                index,
                sim_time: t,
                phase: st.phase.name().into(),
                particles: np as usize,
                particle_steps_per_s: rate,
                eta_s: eta,
                end_time: end,
            });
            last_progress = Instant::now();
        }
    }
    st.wall_seconds = wall_before + t_wall.elapsed().as_secs_f64();
    let t_end = m.sim.time() - st.feed_start_s;
    if outputs.vtk {
        write_vtk(&m.sim, &vtk_dir, "end")?;
    }
    if outputs.plots {
        bed_png(s, asm, &m.sim, &dir.join("bed_end.png"), t_end)?;
    }
    let summary = summarize(s, asm, &m, &st);
    if outputs.plots {
        scenario_plots(s, dir, &st)?;
    }
    let p = m.sim.particles();
    let balance = Balance {
        spheres_inserted: p.index_of.len(),
        spheres_inside: (0..p.len()).filter(|&i| p.alive[i] != 0).count(),
        spheres_out: m.sim.sink_log().len(),
        mass_in_kg: st.mass_in_kg,
        mass_inside_kg: alive_mass(&m.sim),
        mass_out_kg: m.sim.sink_log().iter().map(|r| r.mass).sum(),
    };
    write_outputs(dir, s, &st, &summary, balance, engine_fingerprint(asm))?;
    let _ = std::fs::remove_file(&ckpt);
    Ok(summary)
}

fn alive_mass(sim: &Simulation) -> f64 {
    let p = sim.particles();
    (0..p.len())
        .filter(|&i| p.alive[i] != 0)
        .map(|i| p.own_mass[i])
        .sum()
}

fn insert(s: &Scenario, m: &mut Machine, st: &mut State) -> Result<(), ScenarioError> {
    let want = st.target - st.inserted;
    let got = m
        .factory
        .insert(&mut m.sim, want, |_| 0)
        .map_err(|e| setup_err(s, e))?;
    st.inserted += got;
    st.factory_rng = m.factory.rng_state();
    if got == 0 {
        st.stalled_inserts += 1;
        if st.stalled_inserts > MAX_STALLS {
            return Err(setup_err(
                s,
                format!(
                    "the factory region could not take more particles for {MAX_STALLS} tries \
                 ({} of {} inserted): the hopper is full below it; lower fill_pct",
                    st.inserted, st.target
                ),
            ));
        }
    } else {
        st.stalled_inserts = 0;
    }
    Ok(())
}

fn in_region(asm: &Assembly, name: &str) -> Option<Aabb> {
    asm.region(name).map(|r| r.aabb)
}

fn start_feed(s: &Scenario, asm: &Assembly, m: &mut Machine, st: &mut State) {
    let up = asm.up;
    let f = &s.fidelity;
    // Height bands of equal particle count over the settled bed (the seed's coloured layers).
    let p = m.sim.particles();
    let mut h: Vec<f64> = (0..p.len())
        .filter(|&i| p.alive[i] != 0)
        .map(|i| vec3::dot(p.x[i], up))
        .collect();
    h.sort_by(f64::total_cmp);
    let nb = f.bands.max(1) as usize;
    st.band_edges = (1..nb)
        .map(|k| h[(k * h.len() / nb).min(h.len() - 1)])
        .collect();
    let edges = st.band_edges.clone();
    m.sim.retag(move |x| {
        let z = vec3::dot(x, up);
        edges.partition_point(|&e| e <= z) as u32
    });
    let p = m.sim.particles();
    let ids_in = |b: Option<Aabb>| -> Vec<u32> {
        match b {
            Some(b) => (0..p.len())
                .filter(|&i| p.alive[i] != 0 && b.contains(p.x[i]))
                .map(|i| p.id[i])
                .collect(),
            None => Vec::new(),
        }
    };
    st.left_ids = ids_in(in_region(asm, region::LEFT_CORNER));
    st.right_ids = ids_in(in_region(asm, region::RIGHT_CORNER));
    st.front0 = ids_in(in_region(asm, region::FRONT)).len();
    st.back0 = ids_in(in_region(asm, region::BACK)).len();
    st.feed_start_s = m.sim.time();
    st.sink_seen = m.sim.sink_log().len();
    st.phase = Phase::Feed;
    st.phase_steps = 0;
    for &(h, k) in m.screws.iter().chain(m.agitator.iter()) {
        let w = asm.parts[k].omega(s.screw_rpm, s.ratio, 0.0);
        m.sim.set_body_speed(h, w);
    }
}

fn region_force(sim: &Simulation, sums: &[f64], b: Option<Aabb>) -> f64 {
    let Some(b) = b else { return f64::NAN };
    let p = sim.particles();
    let (mut total, mut n) = (0.0, 0usize);
    for i in 0..p.len() {
        if p.alive[i] != 0 && b.contains(p.x[i]) {
            total += sums[i];
            n += 1;
        }
    }
    if n == 0 { f64::NAN } else { total / n as f64 }
}

fn record(s: &Scenario, asm: &Assembly, m: &mut Machine, st: &mut State) {
    let f = &s.fidelity;
    let t0 = st.feed_start_s;
    for r in &m.sim.sink_log()[st.sink_seen..] {
        st.scale.push(r.time - t0, r.mass, r.tag);
    }
    st.sink_seen = m.sim.sink_log().len();
    let t = m.sim.time() - t0;
    let flow_kg_h = st.scale.flow_at(t, f.flow_window_s) * 3600.0;
    let net = st.mass_in_kg - st.prime_out_kg - st.scale.total();
    let sums = m.sim.normal_force_sums();
    let angle = |x: Option<&(BodyHandle, usize)>| {
        x.map_or(f64::NAN, |&(h, _)| m.sim.bodies()[h.0 as usize].angle)
    };
    st.samples.push(Sample {
        time_s: t,
        catch_mass_kg: st.scale.total(),
        mass_flow_kg_h: flow_kg_h,
        fill_pct: observe::fill_level_pct(net, m.full_mass_kg),
        feed_factor_g_rev: observe::feed_factor_g_rev(flow_kg_h, s.screw_rpm),
        screw_angle_rad: angle(m.screws.first()),
        agitator_angle_rad: angle(m.agitator.as_ref()),
        tracer_fraction: st
            .scale
            .band_share(t, f.flow_window_s, f.bands.saturating_sub(1)),
        force_left_n: region_force(&m.sim, &sums, in_region(asm, region::LEFT_CORNER)),
        force_right_n: region_force(&m.sim, &sums, in_region(asm, region::RIGHT_CORNER)),
    });
}

fn stagnant_share(sim: &Simulation, ids: &[u32], d: f64) -> f64 {
    if ids.is_empty() {
        return f64::NAN;
    }
    let p = sim.particles();
    let still = ids
        .iter()
        .filter(|&&id| {
            let row = p.index_of[id as usize];
            row != NO_INDEX
                && p.alive[row as usize] != 0
                && vec3::norm(vec3::sub(p.x[row as usize], p.x_initial[row as usize])) < d
        })
        .count();
    still as f64 / ids.len() as f64
}

fn summarize(s: &Scenario, asm: &Assembly, m: &Machine, st: &State) -> ScenarioSummary {
    let f = &s.fidelity;
    let after: Vec<&Sample> = st
        .samples
        .iter()
        .filter(|x| x.time_s >= f.startup_s)
        .collect();
    let flows: Vec<f64> = after.iter().map(|x| x.mass_flow_kg_h).collect();
    let (mean, sd) = observe::mean_sd(&flows);
    let initial_fill = observe::fill_level_pct(st.mass_in_kg - st.prime_out_kg, m.full_mass_kg);
    let [medium, low] = observe::fill_bands(initial_fill);
    // Periods shorter than the flow window are smoothed away by Eq. 1, so scan up to 1/window.
    let (freq, amp) = crate::analysis::dominant_frequency(
        &flows,
        f.sample_s,
        0.0,
        (1.0 / f.flow_window_s).min(0.5 / f.sample_s),
    )
    .map_or((f64::NAN, f64::NAN), |p| (p.frequency, p.amplitude));
    let agitator_rev_s = s.screw_rpm / s.ratio / 60.0;
    let blades = asm
        .parts
        .iter()
        .find(|p| matches!(p.role, Role::Agitator { .. }))
        .map_or(0.0, |_| 6.0);
    let mean_of = |g: &dyn Fn(&Sample) -> f64| {
        let v: Vec<f64> = after
            .iter()
            .map(|x| g(x))
            .filter(|v| v.is_finite())
            .collect();
        observe::mean_sd(&v).0
    };
    let fl = mean_of(&|x| x.force_left_n);
    let fr = mean_of(&|x| x.force_right_n);
    let p = m.sim.particles();
    let count_in = |name: &str| {
        in_region(asm, name).map_or(0, |b| {
            (0..p.len())
                .filter(|&i| p.alive[i] != 0 && b.contains(p.x[i]))
                .count()
        })
    };
    let drawdown = |now: usize, start: usize| {
        if start == 0 {
            f64::NAN
        } else {
            1.0 - now as f64 / start as f64
        }
    };
    let back = drawdown(count_in(region::BACK), st.back0);
    let front = drawdown(count_in(region::FRONT), st.front0);
    ScenarioSummary {
        mean_flow_kg_h: mean,
        sd_flow_kg_h: sd,
        feed_factor_medium_g_rev: observe::feed_factor_in_band(&st.samples, f.startup_s, medium),
        feed_factor_low_g_rev: observe::feed_factor_in_band(&st.samples, f.startup_s, low),
        dominant_freq_hz: freq,
        dominant_amplitude_kg_h: amp,
        blade_freq_hz: blades * agitator_rev_s,
        bypass_top_share: st.scale.early_band_share(0.1, f.bands.saturating_sub(1)),
        stagnant_left: stagnant_share(&m.sim, &st.left_ids, f.particle_diameter_m),
        stagnant_right: stagnant_share(&m.sim, &st.right_ids, f.particle_diameter_m),
        back_front_drawdown: if front > 0.0 { back / front } else { f64::NAN },
        force_left_n: fl,
        force_right_n: fr,
        // Against the mean of both sides, not one side: the seed's percentages are the same
        // when the sides are close, and a nearly empty right corner no longer gives 5000 %.
        // An empty corner (no compressed particle in it) has no accumulation to compare:
        // undefined rather than ±200 %.
        force_diff_rel: if fl > 0.0 && fr > 0.0 {
            (fl - fr) / (0.5 * (fl + fr))
        } else {
            f64::NAN
        },
        mass_in_kg: st.mass_in_kg,
        mass_out_kg: st.prime_out_kg + st.scale.total(),
        particles: st.inserted,
        wall_seconds: st.wall_seconds,
        particle_steps_per_s: st.particle_steps / st.wall_seconds.max(1e-9),
        feed_particle_steps_per_s: st.feed_particle_steps / st.feed_wall_seconds.max(1e-9),
        threads: s.threads,
    }
}

fn write_vtk(sim: &Simulation, dir: &Path, stem: &str) -> Result<(), ScenarioError> {
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    let p = dir.join(format!("particles_{stem}.vtk"));
    feedtwin_core::vtk::write_particles(sim, &p).map_err(|e| io_err(&p, e))?;
    let w = dir.join(format!("walls_{stem}.vtk"));
    feedtwin_core::vtk::write_walls(sim, &w).map_err(|e| io_err(&w, e))
}

fn plot_err(path: &Path, e: impl std::fmt::Display) -> ScenarioError {
    io_err(path, e)
}

/// Front and side views of the bed coloured by band, at `t` s after the screws started.
fn bed_png(
    s: &Scenario,
    asm: &Assembly,
    sim: &Simulation,
    path: &Path,
    t: f64,
) -> Result<(), ScenarioError> {
    let p = sim.particles();
    let rows: Vec<usize> = (0..p.len()).filter(|&i| p.alive[i] != 0).collect();
    let x: Vec<[f64; 3]> = rows.iter().map(|&i| p.x[i]).collect();
    let radius: Vec<f64> = rows.iter().map(|&i| p.radius[i]).collect();
    let band: Vec<u32> = rows.iter().map(|&i| p.tag[i]).collect();
    // The machine's lower part, where the bed is: up to twice the bed's top.
    let top = x.iter().map(|v| v[2]).fold(asm.domain.min[2], f64::max);
    let (lo, mut hi) = (asm.domain.min, asm.domain.max);
    hi[2] = (top + 0.5 * (top - lo[2])).min(hi[2]);
    let title = format!(
        "{}, {} rpm, ratio {}: t = {t:.2} s",
        s.powder.name, s.screw_rpm, s.ratio
    );
    crate::plot::bed_views(
        path,
        &crate::plot::BedViews {
            title: &title,
            x: &x,
            radius: &radius,
            band: &band,
            bands: s.fidelity.bands,
            bounds: (lo, hi),
        },
        (1400, 650),
    )
    .map_err(|e| plot_err(path, e))
}

/// Times (s) at which an agitator blade passes a fixed direction: the angle crosses a multiple
/// of 2π / blades.
fn blade_passages(samples: &[Sample], blades: f64) -> Vec<f64> {
    let step = std::f64::consts::TAU / blades;
    let mut out = Vec::new();
    for w in samples.windows(2) {
        let (a, b) = (
            w[0].agitator_angle_rad.abs() / step,
            w[1].agitator_angle_rad.abs() / step,
        );
        if a.is_finite() && b.is_finite() && b.floor() > a.floor() {
            // Linear interpolation inside the sample interval.
            let frac = (b.floor() - a) / (b - a);
            out.push(w[0].time_s + frac * (w[1].time_s - w[0].time_s));
        }
    }
    out
}

fn scenario_plots(s: &Scenario, dir: &Path, st: &State) -> Result<(), ScenarioError> {
    let t: Vec<f64> = st.samples.iter().map(|x| x.time_s).collect();
    let flow: Vec<f64> = st.samples.iter().map(|x| x.mass_flow_kg_h).collect();
    let title = format!("{}, {} rpm, ratio {}", s.powder.name, s.screw_rpm, s.ratio);
    let markers = blade_passages(&st.samples, 6.0);
    let p = dir.join("mass_flow.png");
    crate::plot::time_series(
        &p,
        &crate::plot::TimeSeriesPlot {
            title: &title,
            flow: crate::plot::Series {
                label: "mass flow (Eq. 1)",
                x: &t,
                y: &flow,
            },
            overlay: None,
            markers: &markers,
            marker_label: "agitator blade passage",
        },
        (1200, 600),
    )
    .map_err(|e| plot_err(&p, e))?;
    let fill: Vec<f64> = st.samples.iter().map(|x| x.fill_pct).collect();
    let ff: Vec<f64> = st.samples.iter().map(|x| x.feed_factor_g_rev).collect();
    let p = dir.join("feed_factor.png");
    crate::plot::feed_factor(
        &p,
        &crate::plot::FeedFactorPlot {
            title: &title,
            series: &[crate::plot::Series {
                label: "feed factor (Eq. 3)",
                x: &fill,
                y: &ff,
            }],
        },
        (1000, 600),
    )
    .map_err(|e| plot_err(&p, e))
}

fn atomic(path: &Path, bytes: &[u8]) -> Result<(), ScenarioError> {
    feedtwin_core::vtk::write_atomic(path, bytes).map_err(|e| io_err(path, e))
}

fn write_outputs(
    dir: &Path,
    s: &Scenario,
    st: &State,
    summary: &ScenarioSummary,
    balance: Balance,
    engine: String,
) -> Result<(), ScenarioError> {
    let mut ts = String::from(
        "time_s,catch_mass_kg,mass_flow_kg_h,fill_pct,feed_factor_g_rev,screw_angle_rad,\
         agitator_angle_rad,tracer_fraction,force_left_n,force_right_n\n",
    );
    for x in &st.samples {
        ts.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{}\n",
            x.time_s,
            x.catch_mass_kg,
            x.mass_flow_kg_h,
            x.fill_pct,
            x.feed_factor_g_rev,
            x.screw_angle_rad,
            x.agitator_angle_rad,
            x.tracer_fraction,
            x.force_left_n,
            x.force_right_n
        ));
    }
    atomic(&dir.join(files::TIMESERIES), ts.as_bytes())?;
    let mut ex = String::from("time_s,mass_kg,band\n");
    for k in 0..st.scale.time_s.len() {
        ex.push_str(&format!(
            "{},{},{}\n",
            st.scale.time_s[k], st.scale.mass_kg[k], st.scale.tag[k]
        ));
    }
    atomic(&dir.join(files::EXITS), ex.as_bytes())?;
    let file = SummaryFile {
        scenario: s.clone(),
        summary: summary.clone(),
        balance,
        engine,
    };
    let json = serde_json::to_string_pretty(&file).map_err(|e| io_err(dir, e))?;
    atomic(&dir.join(files::SUMMARY), json.as_bytes())
}

fn write_checkpoint(path: &Path, m: &Machine, st: &State) -> Result<(), ScenarioError> {
    // bincode, not JSON: the state holds NaN samples, which JSON cannot carry.
    let json = bincode::serialize(st).map_err(|e| io_err(path, e))?;
    let sim = m.sim.checkpoint_bytes();
    let mut bytes = Vec::with_capacity(16 + json.len() + sim.len());
    bytes.extend_from_slice(CHECKPOINT_MAGIC);
    bytes.extend_from_slice(&(json.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&json);
    bytes.extend_from_slice(&sim);
    atomic(path, &bytes)
}

fn read_checkpoint(path: &PathBuf, m: &mut Machine) -> Result<Option<State>, ScenarioError> {
    let Ok(bytes) = std::fs::read(path) else {
        return Ok(None);
    };
    let bad = |what: &str| {
        io_err(
            path,
            format!("not a scenario checkpoint ({what}); delete it to start over"),
        )
    };
    if bytes.len() < 16 || &bytes[..8] != CHECKPOINT_MAGIC {
        return Err(bad("bad header"));
    }
    let n = u64::from_le_bytes(bytes[8..16].try_into().expect("8 bytes")) as usize;
    if bytes.len() < 16 + n {
        return Err(bad("truncated"));
    }
    let st: State = bincode::deserialize(&bytes[16..16 + n]).map_err(|e| bad(&e.to_string()))?;
    m.sim
        .restore_bytes(&bytes[16 + n..])
        .map_err(|e| io_err(path, e))?;
    Ok(Some(st))
}
