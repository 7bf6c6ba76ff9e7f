//! Benchmark cases for `studies bench`: the "sheared box bed" of `docs/BENCH_CASE.md`, built
//! from its specification alone so the same case runs in LIGGGHTS beside it.
//!
//! 20,000 spheres (d = 2 mm, ρ = 1500 kg/m³, E = 5 MPa, ν = 0.3, e = 0.5, μ = 0.5) on a jittered
//! 25 × 25 × 32 lattice settle for 20,000 steps (variant a, untimed; the settled state is cached
//! on disk like the LIGGGHTS script caches its data file), then 3,000 steps at dt = 1e-5 s with
//! the floor moving as a belt at +0.2 m/s along x are timed.
//!
//! The "feeder" case times the engine on the machine it is for: the quick brabender scenario of
//! [`FEEDER_STUDY`] (exact helical screws, [`feedtwin_core::walls::HelicalScrew`], a rotating
//! triangle-mesh agitator, JKR law) is filled, settled, primed and run through its start-up
//! untimed (that feeding state is cached on disk as an engine checkpoint), then feeding steps
//! are timed. Its `mesh` variant replaces the screws of that same state by their triangle
//! meshes before the timed steps.

use feedtwin_contact_sdk::{ContactLaw, Interaction, MaterialTable, Species};
use feedtwin_core::fnv1a;
use feedtwin_core::timing::Phase;
use feedtwin_core::{Aabb, Body, Error, Motion, Shape, Simulation, SimulationBuilder, SphereSpec};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

/// Contact-model variants of the case.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variant {
    /// Hertz–Mindlin + constant-torque rolling friction μr = 0.1.
    A,
    /// (a) + JKR cohesion with γ = 0.05 J/m².
    B,
    /// Hertz–Mindlin only.
    C,
}

impl Variant {
    /// Parses `a`, `b` or `c`.
    pub fn parse(s: &str) -> crate::Result<Self> {
        match s {
            "a" => Ok(Variant::A),
            "b" => Ok(Variant::B),
            "c" => Ok(Variant::C),
            other => Err(crate::Error::Unknown {
                what: "variant",
                name: other.to_string(),
                known: "a, b, c".into(),
            }),
        }
    }
}

/// What a benchmark measured.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchResult {
    /// Particles.
    pub particles: usize,
    /// Timed steps.
    pub steps: u64,
    /// Worker threads.
    pub threads: usize,
    /// Wall-clock time of the timed phase (s).
    pub seconds: f64,
    /// Peak resident set size of the process (MiB).
    pub peak_rss_mb: f64,
    /// Contacts at the end.
    pub contacts: usize,
    /// Pair-contact terms held for the merge at the end (see `StepStats::held_terms`).
    pub held_terms: usize,
    /// Neighbour-list builds during the timed steps.
    pub rebuilds: u64,
    /// Bytes held by the engine per particle.
    pub bytes_per_particle: f64,
    /// FNV-1a of the final positions, velocities and spins in id order: equal digests mean
    /// bit-identical trajectories (1 and 2 threads, or an optimisation that must not change
    /// results).
    pub digest: u64,
    /// Wall-clock seconds per stage of the step over the timed phase, in step order.
    pub phases: Vec<(&'static str, f64)>,
}

impl BenchResult {
    /// N × steps / time.
    pub fn particle_steps_per_s(&self) -> f64 {
        self.particles as f64 * self.steps as f64 / self.seconds
    }
}

/// Lattice sites per side of the specified case (25 × 25 × 32 = 20,000 spheres).
pub const SIDE: usize = 25;
/// Lattice layers.
const LAYERS: usize = 32;
/// Lattice spacing (m).
const SPACING: f64 = 2.4e-3;
/// Lid height (m).
const HEIGHT: f64 = 0.10;
const RADIUS: f64 = 1.0e-3;
const DENSITY: f64 = 1500.0;
const DT: f64 = 1.0e-5;
const SKIN: f64 = 0.4e-3;

/// The jittered lattice of `docs/BENCH_CASE.md` (same LCG, order and offsets as
/// `bench/gen_lattice.py`).
pub fn lattice() -> Vec<[f64; 3]> {
    lattice_of(SIDE)
}

/// The lattice with `side` × `side` sites per layer (the case's 25, or a wider box of the same
/// depth for [`side_for`]): the same generator, order and offsets, so `side = 25` is the case.
pub fn lattice_of(side: usize) -> Vec<[f64; 3]> {
    let mut s: u64 = 12345;
    let mut u = || {
        s = (1664525 * s + 1013904223) % (1u64 << 32);
        s as f64 / (1u64 << 32) as f64
    };
    let mut out = Vec::with_capacity(side * side * LAYERS);
    for k in 0..LAYERS {
        for j in 0..side {
            for i in 0..side {
                let x = 1.2e-3 + SPACING * i as f64 + 0.15e-3 * (2.0 * u() - 1.0);
                let y = 1.2e-3 + SPACING * j as f64 + 0.15e-3 * (2.0 * u() - 1.0);
                let z = 1.2e-3 + SPACING * k as f64;
                out.push([x, y, z]);
            }
        }
    }
    out
}

/// The box of a lattice `side` sites wide: side × 2.4 mm square (60 mm for the case), 0.10 m
/// high.
pub fn box_of(side: usize) -> [f64; 3] {
    let w = SPACING * side as f64;
    [w, w, HEIGHT]
}

/// Sites per side of the square lattice of 32 layers nearest to `particles` spheres: 25 for
/// 20,000 (the case), 79 for 200,000 (199,712 spheres). The large box has the case's depth,
/// law and shear, wider: its throughput per particle against the case's shows whether the
/// engine is bound by the cache at that size.
/// `None` outside [`PARTICLES_RANGE`].
pub fn side_for(particles: usize) -> Option<usize> {
    PARTICLES_RANGE
        .contains(&particles)
        .then(|| (particles as f64 / LAYERS as f64).sqrt().round() as usize)
}

/// The sphere counts [`side_for`] takes.
pub const PARTICLES_RANGE: std::ops::RangeInclusive<usize> = 1_000..=4_000_000;

/// The case's material table for variant `v`.
pub fn materials(v: Variant) -> MaterialTable {
    let p = Species {
        name: "bench".into(),
        youngs_modulus: 5.0e6,
        poisson_ratio: 0.3,
        density: DENSITY,
    };
    let it = Interaction {
        restitution: 0.5,
        sliding_friction: 0.5,
        rolling_friction: if v == Variant::C { 0.0 } else { 0.1 },
        surface_energy: if v == Variant::B { 0.05 } else { 0.0 },
        ..Default::default()
    };
    MaterialTable::single(p, it).expect("benchmark materials are valid")
}

/// The compiled-in law of variant `v`.
pub fn law(v: Variant, m: &MaterialTable) -> Arc<dyn ContactLaw> {
    match v {
        Variant::A => Arc::new(feedtwin_hertz_mindlin::hertz_mindlin_cdt(m)),
        Variant::B => Arc::new(feedtwin_hm_jkr::hm_jkr_cdt(m)),
        Variant::C => Arc::new(feedtwin_hertz_mindlin::hertz_mindlin(m)),
    }
}

/// The closed box with the floor as a belt moving at `belt` m/s along x.
pub fn build(
    v: Variant,
    threads: usize,
    belt: f64,
    state: &[([f64; 3], [f64; 3], [f64; 3])],
) -> Simulation {
    build_sized(v, SIDE, threads, belt, state)
}

/// [`build`] for the box of a lattice `side` sites wide ([`box_of`]).
pub fn build_sized(
    v: Variant,
    side: usize,
    threads: usize,
    belt: f64,
    state: &[([f64; 3], [f64; 3], [f64; 3])],
) -> Simulation {
    let m = materials(v);
    let l = law(v, &m);
    build_in(box_of(side), m, l, threads, belt, state)
}

/// The closed box of [`build`] with any material table and law (for plugin laws and tests).
pub fn build_with(
    m: MaterialTable,
    l: Arc<dyn ContactLaw>,
    threads: usize,
    belt: f64,
    state: &[([f64; 3], [f64; 3], [f64; 3])],
) -> Simulation {
    build_in(box_of(SIDE), m, l, threads, belt, state)
}

fn build_in(
    walls_at: [f64; 3],
    m: MaterialTable,
    l: Arc<dyn ContactLaw>,
    threads: usize,
    belt: f64,
    state: &[([f64; 3], [f64; 3], [f64; 3])],
) -> Simulation {
    // The domain guard box is a little larger than the walls so overlapping particles are
    // inside it.
    let domain = Aabb::new(
        [-0.002; 3],
        [
            walls_at[0] + 0.002,
            walls_at[1] + 0.002,
            walls_at[2] + 0.002,
        ],
    );
    let mut sim = SimulationBuilder::new(m, l, domain, DT)
        .skin(SKIN)
        .threads(threads)
        .build()
        .expect("benchmark set-up is valid");
    let walls = [
        ("x0", [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
        ("x1", [walls_at[0], 0.0, 0.0], [-1.0, 0.0, 0.0]),
        ("y0", [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ("y1", [0.0, walls_at[1], 0.0], [0.0, -1.0, 0.0]),
        ("lid", [0.0, 0.0, walls_at[2]], [0.0, 0.0, -1.0]),
    ];
    for (name, p, n) in walls {
        sim.add_body(Body::new(
            name,
            Shape::Plane {
                point: p,
                normal: n,
            },
            0,
        ))
        .expect("wall");
    }
    let floor = Body::new(
        "floor",
        Shape::Plane {
            point: [0.0; 3],
            normal: [0.0, 0.0, 1.0],
        },
        0,
    )
    .with_motion(Motion::SurfaceVelocity {
        velocity: [belt, 0.0, 0.0],
    });
    sim.add_body(floor).expect("floor");
    sim.reserve(state.len());
    for &(x, vel, w) in state {
        let mut s = SphereSpec::at_rest(x, RADIUS, DENSITY, 0);
        s.velocity = vel;
        s.omega = w;
        sim.add_sphere(&s).expect("particle inside the box");
    }
    sim
}

fn cache_path(settle: u64, side: usize) -> PathBuf {
    let dir = std::env::var_os("FEEDTWIN_BENCH_CACHE")
        .map(PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join("feedtwin-bench"));
    if side == SIDE {
        dir.join(format!("sheared-box-settled-{settle}.bin"))
    } else {
        dir.join(format!("sheared-box-{side}x{side}-settled-{settle}.bin"))
    }
}

/// The state of `sim` in particle-id order.
pub fn state_of(sim: &Simulation) -> State {
    let st = sim.particles();
    let mut rows: Vec<usize> = (0..st.len()).collect();
    rows.sort_by_key(|&k| st.id[k]);
    rows.into_iter()
        .map(|k| (st.x[k], st.v[k], st.omega[k]))
        .collect()
}

fn save(path: &PathBuf, s: &State) -> std::io::Result<()> {
    let mut b = Vec::with_capacity(s.len() * 72);
    for (x, v, w) in s {
        for c in x.iter().chain(v).chain(w) {
            b.extend_from_slice(&c.to_le_bytes());
        }
    }
    std::fs::create_dir_all(path.parent().unwrap_or(std::path::Path::new(".")))?;
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, b)?;
    std::fs::rename(tmp, path)
}

fn load(path: &PathBuf, n: usize) -> Option<State> {
    let b = std::fs::read(path).ok()?;
    if b.len() != n * 72 {
        return None;
    }
    let f = |k: usize| f64::from_le_bytes(b[8 * k..8 * k + 8].try_into().unwrap_or_default());
    Some(
        (0..n)
            .map(|p| {
                let o = p * 9;
                (
                    [f(o), f(o + 1), f(o + 2)],
                    [f(o + 3), f(o + 4), f(o + 5)],
                    [f(o + 6), f(o + 7), f(o + 8)],
                )
            })
            .collect(),
    )
}

/// The state of a simulation (position, velocity, angular velocity) in particle-id order.
pub type State = Vec<([f64; 3], [f64; 3], [f64; 3])>;

/// The settled bed: from the cache when present, otherwise settled now (variant a, floor at
/// rest, `settle` steps) and cached.
pub fn settled(threads: usize, settle: u64, log: &mut dyn FnMut(&str)) -> Result<State, Error> {
    settled_sized(SIDE, threads, settle, log)
}

/// [`settled`] for the box of a lattice `side` sites wide, cached apart.
pub fn settled_sized(
    side: usize,
    threads: usize,
    settle: u64,
    log: &mut dyn FnMut(&str),
) -> Result<State, Error> {
    let path = cache_path(settle, side);
    if let Some(s) = load(&path, side * side * LAYERS) {
        log(&format!("settled bed from {}", path.display()));
        return Ok(s);
    }
    let init: State = lattice_of(side)
        .into_iter()
        .map(|x| (x, [0.0; 3], [0.0; 3]))
        .collect();
    let mut sim = build_sized(Variant::A, side, threads, 0.0, &init);
    log(&format!(
        "settling {} particles for {settle} steps (untimed, cached afterwards)",
        init.len()
    ));
    let t = Instant::now();
    let chunk = 2000;
    let mut done = 0;
    while done < settle {
        let n = chunk.min(settle - done);
        sim.run(n)?;
        done += n;
        log(&format!(
            "  settle {done}/{settle} steps, {:.0} s",
            t.elapsed().as_secs_f64()
        ));
    }
    let s = state_of(&sim);
    let zmax = s.iter().map(|p| p.0[2]).fold(0.0, f64::max);
    let zmean = s.iter().map(|p| p.0[2]).sum::<f64>() / s.len() as f64;
    log(&format!(
        "settled: highest centre {:.1} mm, mean centre height {:.1} mm",
        zmax * 1e3,
        zmean * 1e3
    ));
    if let Err(e) = save(&path, &s) {
        log(&format!(
            "could not cache the settled bed at {}: {e}",
            path.display()
        ));
    }
    Ok(s)
}

/// Peak resident set size of this process (MiB), from /proc (0 where unavailable).
pub fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map(|kb| kb / 1024.0)
        .unwrap_or(0.0)
}

/// Runs the case: settle (or load), then time `steps` sheared steps.
pub fn sheared_box(
    v: Variant,
    threads: usize,
    settle: u64,
    steps: u64,
    log: &mut dyn FnMut(&str),
) -> Result<BenchResult, Error> {
    sheared_box_sized(v, SIDE, threads, settle, steps, log)
}

/// [`sheared_box`] in the box of a lattice `side` sites wide ([`side_for`]).
pub fn sheared_box_sized(
    v: Variant,
    side: usize,
    threads: usize,
    settle: u64,
    steps: u64,
    log: &mut dyn FnMut(&str),
) -> Result<BenchResult, Error> {
    let state = settled_sized(side, threads, settle, log)?;
    let mut sim = build_sized(v, side, threads, 0.2, &state);
    drop(state);
    time_steps(&mut sim, threads, steps)
}

/// Wall-clock times of the timed phase for the compiled-in law and for a law spec, measured
/// alternately in one process (A/B, B/A, ...), because this machine's timings drift by tens
/// of percent between runs (`docs/STACK.md`).
#[derive(Debug, Clone, PartialEq)]
pub struct AbResult {
    /// Seconds per round with the compiled-in law of the variant.
    pub compiled: Vec<f64>,
    /// Seconds per round with the law spec.
    pub spec: Vec<f64>,
    /// Contacts at the end of the last spec run.
    pub contacts: usize,
}

/// The median of `x` (NaN when empty).
pub fn median(x: &[f64]) -> f64 {
    let mut v = x.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// Runs the sheared box `rounds` times with the compiled-in law of `v` and with the law
/// `spec` (e.g. `plugin:PATH` for variant c), alternating which goes first.
pub fn sheared_box_ab(
    v: Variant,
    spec: &str,
    threads: usize,
    settle: u64,
    steps: u64,
    rounds: usize,
    log: &mut dyn FnMut(&str),
) -> crate::Result<AbResult> {
    let state = settled(threads, settle, log)?;
    let m = materials(v);
    let spec_law = crate::laws::build(spec, &m)?;
    let mut out = AbResult {
        compiled: Vec::new(),
        spec: Vec::new(),
        contacts: 0,
    };
    let time = |l: Arc<dyn ContactLaw>| -> crate::Result<(f64, usize)> {
        let mut sim = build_with(m.clone(), l, threads, 0.2, &state);
        sim.run(1)?;
        let t = Instant::now();
        sim.run(steps)?;
        let s = sim.stats();
        Ok((t.elapsed().as_secs_f64(), s.contacts + s.wall_contacts))
    };
    for r in 0..rounds {
        for k in 0..2 {
            let plugin_turn = (r + k) % 2 == 1;
            if plugin_turn {
                let (t, c) = time(spec_law.clone())?;
                out.spec.push(t);
                out.contacts = c;
                log(&format!("  round {r}: {spec}: {t:.3} s"));
            } else {
                let (t, _) = time(law(v, &m))?;
                out.compiled.push(t);
                log(&format!("  round {r}: compiled-in: {t:.3} s"));
            }
        }
    }
    Ok(out)
}

/// The feeder case's study: the 243 rpm, ratio-3 scenario of the embedded quick study
/// (`examples/quick.toml`, which `studies run` runs without a file), frozen here so the
/// benchmark stays comparable when that study or the presets change: about 3000 coarse
/// spheres of the cohesive `poor` powder at the quick preset over a 30 mm barrel, with the
/// Bond-number cohesion rule (k = 2) its first figures were measured with.
pub const FEEDER_STUDY: &str = r#"
[study]
name = "bench-feeder"
seeds = [1]

[design]
kind = "points"
points = [{ screw_rpm = 243, ratio = 3, material = "poor" }]

[geometry]
name = "brabender"
set = { barrel_length_mm = 30 }

[fidelity]
preset = "quick"
cohesion_exponent = 2
checkpoint_s = 0
"#;

/// [`BenchResult::digest`] of `sim`.
pub fn digest(sim: &Simulation) -> u64 {
    fnv1a(
        state_of(sim)
            .into_iter()
            .flat_map(|(x, v, w)| x.into_iter().chain(v).chain(w))
            .flat_map(f64::to_le_bytes),
    )
}

fn feeder_cache_path() -> PathBuf {
    cache_path(0, SIDE).with_file_name(format!(
        "feeder-primed-{:016x}.bin",
        fnv1a(
            FEEDER_STUDY
                .bytes()
                .chain(*b"+startup")
                .chain(crate::results::engine_key().into_bytes())
        )
    ))
}

/// The feeder case: the machine of [`FEEDER_STUDY`] feeding steadily (from the cache when it
/// restores, otherwise filled, settled, primed and run through the preset's start-up now,
/// untimed, and cached), then `steps` feeding steps timed. The start-up is left out as a
/// scenario's summary leaves it out: right after priming the last of the fill is still
/// falling, and the neighbour list is rebuilt three times as often as while feeding.
pub fn feeder(
    threads: usize,
    steps: u64,
    analytic: bool,
    log: &mut dyn FnMut(&str),
) -> crate::Result<BenchResult> {
    let study = crate::study::parse_study(FEEDER_STUDY, "<feeder bench>")?;
    let s = study
        .scenarios(threads.max(1))
        .into_iter()
        .next()
        .ok_or_else(|| crate::Error::Conditions("the feeder bench study has no scenario".into()))?;
    let asm = crate::machines::build(&study.geometry, study.fidelity.particle_diameter_m)?;
    let path = feeder_cache_path();
    let mut sim = crate::feeder::simulation(&s, &asm)?;
    let cached = std::fs::read(&path)
        .ok()
        .is_some_and(|b| sim.restore_bytes(&b).is_ok());
    if cached {
        log(&format!("primed feeder from {}", path.display()));
    } else {
        log("filling, settling, priming and starting the feeder (untimed, cached afterwards)");
        let t = Instant::now();
        sim = crate::feeder::past_startup(&s, &asm)?;
        log(&format!(
            "feeding at t = {:.3} s with {} particles after {:.0} s",
            sim.time(),
            sim.stats().particles,
            t.elapsed().as_secs_f64()
        ));
        let saved = std::fs::create_dir_all(path.parent().unwrap_or(std::path::Path::new(".")))
            .map_err(|e| e.to_string())
            .and_then(|()| {
                feedtwin_core::io::atomic::write_atomic(&path, &sim.checkpoint_bytes())
                    .map_err(|e| e.to_string())
            });
        if let Err(e) = saved {
            log(&format!(
                "could not cache the primed feeder at {}: {e}",
                path.display()
            ));
        }
    }
    if analytic != study.geometry.analytic_screws {
        // The other screws on the same primed bed (restored or primed with the study's own),
        // so the two variants time the same bed.
        let spec = crate::machines::GeometrySpec {
            analytic_screws: analytic,
            ..study.geometry.clone()
        };
        let other = crate::machines::build(&spec, study.fidelity.particle_diameter_m)?;
        for part in &other.parts {
            if let feedtwin_geometry::Role::Screw { .. } = part.role {
                let h = (0..sim.bodies().len())
                    .find(|&i| sim.bodies()[i].name == part.name)
                    .ok_or_else(|| {
                        crate::Error::Conditions(format!("no body `{}` to replace", part.name))
                    })?;
                sim.body_mut(feedtwin_core::walls::BodyHandle(h as u16))
                    .shape = part.shape.clone();
            }
        }
        log(if analytic {
            "screws replaced by their exact surfaces (the analytic variant)"
        } else {
            "screws replaced by their triangle meshes (the mesh variant)"
        });
    }
    Ok(time_steps(&mut sim, threads, steps)?)
}

/// Times `steps` steps of `sim` after one untimed step (which builds lists and forces for a new
/// or restored state, like LIGGGHTS' set-up phase). Particles count as the mean of the alive
/// ones before and after, since an outlet removes some.
fn time_steps(sim: &mut Simulation, threads: usize, steps: u64) -> Result<BenchResult, Error> {
    sim.run(1)?;
    let before = sim.stats();
    sim.time_phases(true);
    let t = Instant::now();
    sim.run(steps)?;
    let seconds = t.elapsed().as_secs_f64();
    let stats = sim.stats();
    let times = sim.phase_times();
    let phases = Phase::ALL
        .iter()
        .map(|&p| (p.name(), times.seconds(p)))
        .collect();
    sim.time_phases(false);
    Ok(BenchResult {
        particles: (before.particles + stats.particles).div_ceil(2),
        steps,
        threads: if threads == 0 {
            rayon::current_num_threads()
        } else {
            threads
        },
        seconds,
        peak_rss_mb: peak_rss_mb(),
        contacts: stats.contacts + stats.wall_contacts,
        held_terms: stats.held_terms,
        rebuilds: stats.rebuilds - before.rebuilds,
        bytes_per_particle: stats.bytes as f64 / stats.particles as f64,
        digest: digest(sim),
        phases,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_large_box_is_the_case_made_wider() {
        assert_eq!(side_for(20_000), Some(SIDE));
        assert_eq!(side_for(200_000), Some(79));
        assert_eq!(side_for(999), None);
        assert_eq!(side_for(4_000_001), None);
        // The case's lattice: 20,000 sites in the 60 mm box, the first at (1.2, 1.2, 1.2) mm
        // shifted by at most 0.15 mm in x and y (docs/BENCH_CASE.md).
        let case = lattice();
        assert_eq!(case.len(), 20_000);
        assert_eq!(box_of(SIDE), [0.06, 0.06, 0.10]);
        assert!((case[0][0] - 1.2e-3).abs() <= 0.15e-3 && case[0][2] == 1.2e-3);
        let big = lattice_of(79);
        assert_eq!(big.len(), 79 * 79 * 32);
        let w = box_of(79);
        // Every sphere inside the wider box with the case's 0.05 mm wall gap, none closer to
        // another than the case's 0.1 mm gap (neighbours in a layer differ by at most
        // 2.4 − 2 × 0.15 mm).
        for p in &big {
            for c in 0..3 {
                assert!(
                    p[c] - RADIUS >= 0.05e-3 - 1e-12 && p[c] + RADIUS <= w[c],
                    "{p:?}"
                );
            }
        }
        // The first layer's first row of the wider box starts as the case's does: the same
        // generator in the same order.
        assert_eq!(big[0], case[0]);
    }
}
