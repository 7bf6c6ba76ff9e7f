//! A scenario set up on its machine: the engine with the machine's parts as bodies and its
//! sinks, the factory above the agitator, and the fill target; then the fill, settle and
//! priming that bring it to the start of feeding.

use super::fidelity::ParticleShape;
use super::scenario::{Scenario, Steps};
use super::state::{Phase, State};
use feedtwin_core::sdk::vec3;
use feedtwin_core::{Aabb, BodyHandle, Factory, Simulation, SimulationBuilder};
use feedtwin_geometry::{Assembly, Role, region};

/// A fill that inserts nothing for this many tries in a row is refused.
const MAX_STALLS: u32 = 200;

/// The settle criterion: the bed is at rest when its kinetic energy (translation and rotation)
/// per unit mass is below this fraction of g d, i.e. when the mean particle carries less kinetic
/// energy than a fall through 1 % of its own diameter would give it (an rms speed of
/// √(0.02 g d), 24 mm/s for 3 mm particles, a tenth of the quick preset's flight tip speed at
/// 243 rpm). A bed still landing from the factory is far above it (a particle arriving at
/// 1 m/s carries about 17 m g d at d = 3 mm).
pub const SETTLED_KE_PER_MGD: f64 = 0.01;

/// The bed's kinetic energy relative to M g d (M its mass, d the particle diameter): the
/// measure [`SETTLED_KE_PER_MGD`] bounds. Zero for an empty machine.
pub fn kinetic_energy_per_mgd(sim: &Simulation, particle_diameter_m: f64) -> f64 {
    let m = alive_mass(sim);
    if m <= 0.0 {
        return 0.0;
    }
    sim.kinetic_energy() / (m * vec3::norm(sim.gravity()) * particle_diameter_m)
}

/// The engine of a scenario with the handles of its driven bodies and its factory.
pub(crate) struct ScenarioSim {
    /// The engine.
    pub sim: Simulation,
    /// Each screw's body and its part index in the assembly.
    pub screws: Vec<(BodyHandle, usize)>,
    /// The agitator's body and part index, when the machine has one.
    pub agitator: Option<(BodyHandle, usize)>,
    /// The factory that fills the hopper.
    pub factory: Factory,
    /// Mass of the full hopper (kg), the fill level's reference.
    pub full_mass_kg: f64,
    /// Particles the fill inserts.
    pub target: usize,
}

/// Particles the fill of fidelity `f` inserts into the machine `asm` with a powder of density
/// `rho`: `fill_pct` of the full hopper's mass at the fidelity's solid fraction.
pub fn fill_target(f: &super::Fidelity, asm: &Assembly, rho: f64) -> usize {
    let full_mass_kg = asm.full_volume_m3 * f.solid_fraction() * rho;
    (f.fill_pct / 100.0 * full_mass_kg / (f.particle_volume_m3() * rho)).round() as usize
}

/// The spheres of `particles` particles of fidelity `f`'s shape.
pub fn spheres_of(f: &super::Fidelity, particles: usize) -> usize {
    match f.shape {
        ParticleShape::Sphere => particles,
        ParticleShape::Bisphere { .. } => 2 * particles,
    }
}

/// Builds the engine of scenario `s` on the machine `asm`, before any particle.
pub(crate) fn build(s: &Scenario, asm: &Assembly) -> crate::Result<ScenarioSim> {
    let f = &s.fidelity;
    let setup = |e: &dyn std::fmt::Display| crate::feeder::scenario::setup_error(s, e);
    let table = s.powder.table(f).map_err(|e| setup(&e))?;
    let law = s.powder.law(&table, f).map_err(|e| setup(&e))?;
    let r = 0.5 * f.particle_diameter_m;
    let mut sim = SimulationBuilder::new(table, law, asm.domain, f.dt_s)
        .skin(0.4 * r)
        .threads(s.threads.max(1))
        .build()
        .map_err(|e| setup(&e))?;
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
            .map_err(|e| setup(&e))?;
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
    let template = f.particle_template(&mut sim, rho);
    let factory_box = asm
        .region(region::FACTORY)
        .ok_or_else(|| setup(&format!("geometry `{}` has no factory region", asm.name)))?
        .aabb;
    let mut factory = Factory::new(factory_box, template, 0, s.seed);
    factory.gap = 0.05 * r;
    // Thrown down at 0.5 m/s so the fill takes less simulated time than a fall from rest.
    factory.velocity = [0.0, 0.0, -0.5];
    let full_mass_kg = asm.full_volume_m3 * f.solid_fraction() * rho;
    let target = fill_target(f, asm, rho);
    if target == 0 {
        return Err(setup(&format!(
            "fill_pct = {} % of the {:.3} L hopper is less than one particle",
            f.fill_pct,
            asm.full_volume_m3 * 1e3
        )));
    }
    let spheres = spheres_of(f, target);
    if spheres > f.max_particles {
        return Err(setup(&format!(
            "fill_pct = {} % needs {spheres} spheres, above max_particles = {} of fidelity `{}`; \
             lower fill_pct or raise max_particles",
            f.fill_pct, f.max_particles, f.name
        )));
    }
    sim.reserve(spheres);
    Ok(ScenarioSim {
        sim,
        screws,
        agitator,
        factory,
        full_mass_kg,
        target,
    })
}

/// The engine of scenario `s` as set up, before any particle: a simulation that a checkpoint
/// of [`primed`] restores into.
pub fn simulation(s: &Scenario, asm: &Assembly) -> crate::Result<Simulation> {
    Ok(build(s, asm)?.sim)
}

/// Scenario `s` filled, settled and primed, with screws and agitator turning, as
/// [`super::run()`] has it when the measured feeding begins (the same steps, so the same
/// state), but without outputs: for benchmarks of the feeding phase.
pub fn primed(s: &Scenario, asm: &Assembly) -> crate::Result<Simulation> {
    let mut m = build(s, asm)?;
    let mut st = State::new(m.target, m.factory.rng_state());
    fill(s, &mut m, &mut st)?;
    settle(s, &mut m)?;
    start_feed(s, asm, &mut m, &mut st);
    if s.fidelity.prime_max_s > 0.0 {
        let n = Steps::of(&s.fidelity);
        let earliest =
            super::scenario::steps_of(super::scenario::earliest_prime_s(s, asm), s.fidelity.dt_s);
        let mut done = 0;
        while done < n.prime_max {
            if done < earliest {
                st.sink_seen = m.sim.sink_log().len();
            } else if m.sim.sink_log().len() > st.sink_seen {
                break;
            }
            m.sim
                .run(n.sample)
                .map_err(|e| stopped(&s.name, &m.sim, Phase::Prime, e))?;
            done += n.sample;
        }
    }
    Ok(m.sim)
}

/// [`primed`] run on through the preset's start-up: the state a summary starts measuring at.
pub fn past_startup(s: &Scenario, asm: &Assembly) -> crate::Result<Simulation> {
    let mut sim = primed(s, asm)?;
    sim.run(Steps::of(&s.fidelity).startup)
        .map_err(|e| stopped(&s.name, &sim, Phase::Feed, e))?;
    Ok(sim)
}

/// Inserts scenario `s`'s particles as [`super::run()`] does, stepping between insertions.
fn fill(s: &Scenario, m: &mut ScenarioSim, st: &mut State) -> crate::Result<()> {
    let n = Steps::of(&s.fidelity);
    loop {
        insert(s, m, st)?;
        if st.inserted >= st.target {
            return Ok(());
        }
        m.sim
            .run(n.insert)
            .map_err(|e| stopped(&s.name, &m.sim, Phase::Fill, e))?;
    }
}

/// Settles the bed in the chunks [`super::run()`] takes, ending at the same check; returns
/// the steps taken.
fn settle(s: &Scenario, m: &mut ScenarioSim) -> crate::Result<u64> {
    let n = Steps::of(&s.fidelity);
    let mut done = 0;
    loop {
        let chunk = (n.settle - done).min(n.sample);
        m.sim
            .run(chunk)
            .map_err(|e| stopped(&s.name, &m.sim, Phase::Settle, e))?;
        done += chunk;
        let ke = kinetic_energy_per_mgd(&m.sim, s.fidelity.particle_diameter_m);
        if ke < SETTLED_KE_PER_MGD || done >= n.settle {
            return Ok(done);
        }
    }
}

/// The engine's refusal of a step of scenario `name` in `phase`, at the simulation's time.
fn stopped(name: &str, sim: &Simulation, phase: Phase, e: feedtwin_core::Error) -> crate::Error {
    crate::Error::Stopped {
        scenario: name.into(),
        time: sim.time(),
        phase: phase.name().into(),
        message: e.to_string(),
    }
}

/// One factory insertion towards the fill target; a fill that stalls too long is refused.
pub(crate) fn insert(s: &Scenario, m: &mut ScenarioSim, st: &mut State) -> crate::Result<()> {
    let want = st.target - st.inserted;
    let got = m
        .factory
        .insert(&mut m.sim, want, |_| 0)
        .map_err(|e| crate::feeder::scenario::setup_error(s, e))?;
    st.inserted += got;
    st.factory_rng = m.factory.rng_state();
    if got == 0 {
        st.stalled_inserts += 1;
        if st.stalled_inserts > MAX_STALLS {
            return Err(crate::feeder::scenario::setup_error(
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

/// The box of region `name` of the machine, if it has one.
pub(crate) fn in_region(asm: &Assembly, name: &str) -> Option<Aabb> {
    asm.region(name).map(|r| r.aabb)
}

/// The rows of the alive particles of `sim` inside `b` (none without a box).
pub(crate) fn rows_in(sim: &Simulation, b: Option<Aabb>) -> Vec<usize> {
    let p = sim.particles();
    match b {
        Some(b) => (0..p.len())
            .filter(|&i| p.alive[i] != 0 && b.contains(p.x[i]))
            .collect(),
        None => Vec::new(),
    }
}

/// The end of settling: the bed tagged in height bands, the corner and front/back particles
/// noted, screws and agitator started.
pub(crate) fn start_feed(s: &Scenario, asm: &Assembly, m: &mut ScenarioSim, st: &mut State) {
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
    let ids_in = |name: &str| -> Vec<u32> {
        let p = m.sim.particles();
        rows_in(&m.sim, in_region(asm, name))
            .into_iter()
            .map(|i| p.id[i])
            .collect()
    };
    st.left_ids = ids_in(region::LEFT_CORNER);
    st.right_ids = ids_in(region::RIGHT_CORNER);
    st.front0 = ids_in(region::FRONT).len();
    st.back0 = ids_in(region::BACK).len();
    st.feed_start_s = m.sim.time();
    st.sink_seen = m.sim.sink_log().len();
    st.phase = Phase::Feed;
    st.phase_steps = 0;
    for &(h, k) in m.screws.iter().chain(m.agitator.iter()) {
        let w = asm.parts[k].omega(s.screw_rpm, s.ratio, 0.0);
        m.sim.set_body_speed(h, w);
    }
}

/// Mass of the alive particles (kg).
pub(crate) fn alive_mass(sim: &Simulation) -> f64 {
    let p = sim.particles();
    (0..p.len())
        .filter(|&i| p.alive[i] != 0)
        .map(|i| p.own_mass[i])
        .sum()
}

/// What [`probe`] measured: the real fill of a scenario, then steps of its filled bed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Probe {
    /// Particles (spheres) in the filled bed.
    pub particles: usize,
    /// Steps the fill took.
    pub fill_steps: u64,
    /// Wall seconds of the fill.
    pub fill_seconds: f64,
    /// Steps the settling took (to the run's criterion, at most `settle_s`).
    pub settle_steps: u64,
    /// Wall seconds of the settling.
    pub settle_seconds: f64,
    /// Steps timed on the filled bed.
    pub bed_steps: u64,
    /// Wall seconds of those steps.
    pub bed_seconds: f64,
    /// Engine memory per particle (bytes).
    pub bytes_per_particle: f64,
}

/// Fills and settles scenario `s` as [`super::run()`] does (the same insertions and the same
/// settling criterion, each timed) and then times `bed_steps` steps of the settled bed with
/// the screws and agitator turning: a run's cost measured on this machine at the scenario's
/// thread count.
pub fn probe(s: &Scenario, asm: &Assembly, bed_steps: u64) -> crate::Result<Probe> {
    let mut m = build(s, asm)?;
    let mut st = State::new(m.target, m.factory.rng_state());
    let t = std::time::Instant::now();
    fill(s, &mut m, &mut st)?;
    let fill_seconds = t.elapsed().as_secs_f64();
    let fill_steps = m.sim.step_count();
    let t = std::time::Instant::now();
    let settle_steps = settle(s, &mut m)?;
    let settle_seconds = t.elapsed().as_secs_f64();
    start_feed(s, asm, &mut m, &mut st);
    let t = std::time::Instant::now();
    m.sim
        .run(bed_steps)
        .map_err(|e| stopped(&s.name, &m.sim, Phase::Feed, e))?;
    let stats = m.sim.stats();
    Ok(Probe {
        particles: stats.particles,
        fill_steps,
        fill_seconds,
        settle_steps,
        settle_seconds,
        bed_steps,
        bed_seconds: t.elapsed().as_secs_f64(),
        bytes_per_particle: stats.bytes as f64 / stats.particles.max(1) as f64,
    })
}
