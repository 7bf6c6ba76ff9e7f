//! Engine invariants (docs/VERIFICATION.md "Engine invariants"): energy conservation of an elastic,
//! frictionless gas, the neighbour search against brute force, bit-identical results on 1 and 2
//! threads and across a checkpoint/restart, and the mass balance of a feeder run.
//!
//! Energy of the gas: E = Σ ½mv² + Σ over contacts (8/15) E*√R* δ^{5/2}, the potential of the
//! Hertz force 4/3 E*√R* δ^{3/2} (pairs and walls, a wall having 1/R = 0), evaluated at whole
//! steps where velocity Verlet's positions and velocities belong to the same time.

use super::CheckRow;
use super::util::{self, G};
use crate::laws;
use feedtwin_contact_sdk::vec3;
use feedtwin_contact_sdk::{MaterialTable, Species};
use feedtwin_core::clumps::ClumpTemplate;
use feedtwin_core::neighbors::brute_force_pairs;
use feedtwin_core::rng::SplitMix64;
use feedtwin_core::sink::{Sink, SinkRegion};
use feedtwin_core::{
    Aabb, Body, Factory, ParticleTemplate, Shape, Simulation, SimulationBuilder, SphereSpec,
};

/// The benchmark material of docs/BENCH_CASE.md (R 1 mm, E 5e6 Pa, ν 0.3, ρ 1500 kg/m³).
fn bench_material() -> Species {
    util::species("bench", 5.0e6, 0.3, 1500.0)
}

/// A simulation with `threads` workers.
fn build(
    m: MaterialTable,
    law: &str,
    domain: Aabb,
    dt: f64,
    gravity: [f64; 3],
    skin: f64,
    threads: usize,
) -> Simulation {
    let law = laws::builtin(law, &m).expect("built-in law");
    SimulationBuilder::new(m, law, domain, dt)
        .gravity(gravity)
        .skin(skin)
        .threads(threads)
        .build()
        .expect("valid set-up")
}

/// Adds the planes of an axis-aligned box, inward normals; `lid` adds the top.
fn add_box(sim: &mut Simulation, l: [f64; 3], lid: bool) {
    let mut planes = vec![
        ("floor", [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
        ("x0", [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
        ("x1", [l[0], 0.0, 0.0], [-1.0, 0.0, 0.0]),
        ("y0", [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ("y1", [0.0, l[1], 0.0], [0.0, -1.0, 0.0]),
    ];
    if lid {
        planes.push(("lid", [0.0, 0.0, l[2]], [0.0, 0.0, -1.0]));
    }
    for (name, point, normal) in planes {
        sim.add_body(Body::new(name, Shape::Plane { point, normal }, 0))
            .expect("wall");
    }
}

/// Hertz potential (8/15) E*√R* δ^{5/2} (J).
fn hertz_potential(e_star: f64, r_eff: f64, delta: f64) -> f64 {
    if delta > 0.0 {
        8.0 / 15.0 * e_star * r_eff.sqrt() * delta.powf(2.5)
    } else {
        0.0
    }
}

/// Kinetic plus elastic energy of a gas of one species in the box [0, l]³ (J).
fn gas_energy(sim: &Simulation, e_star: f64, l: f64) -> f64 {
    let st = sim.particles();
    let mut e = sim.kinetic_energy();
    for (i, j) in brute_force_pairs(st, 0.0) {
        let (i, j) = (i as usize, j as usize);
        let d = st.radius[i] + st.radius[j] - vec3::norm(vec3::sub(st.x[i], st.x[j]));
        let r_eff = st.radius[i] * st.radius[j] / (st.radius[i] + st.radius[j]);
        e += hertz_potential(e_star, r_eff, d);
    }
    for k in 0..st.len() {
        let r = st.radius[k];
        for c in 0..3 {
            e += hertz_potential(e_star, r, r - st.x[k][c]);
            e += hertz_potential(e_star, r, r - (l - st.x[k][c]));
        }
    }
    e
}

/// 1000 elastic (e = 1), frictionless spheres (R 1 mm, E 1e7 Pa) at 10 % solids in a closed box,
/// random velocities up to 0.5 m/s per component, no gravity, 10⁴ steps of 2e-6 s (the contact
/// at 1.5 m/s lasts 1.9e-4 s, ~95 steps): largest drift of E over 11 samples below 0.1 %
/// (docs/VERIFICATION.md). About 3-4 collisions per particle happen in the run.
pub fn energy_gas() -> Vec<CheckRow> {
    const C: &str = "energy-gas";
    let sp = util::species("gas", 1.0e7, 0.3, 2500.0);
    let e_star = util::e_star(&sp, &sp);
    let (r, n_side, spacing) = (1e-3, 10, 3.5e-3);
    let l = n_side as f64 * spacing;
    let table = util::table(vec![sp.clone()], util::interaction(1.0, 0.0, 0.0));
    let mut sim = build(
        table,
        "hertz_mindlin",
        Aabb::new([-0.001; 3], [l + 0.001; 3]),
        2e-6,
        [0.0; 3],
        0.4 * r,
        0,
    );
    add_box(&mut sim, [l; 3], true);
    let mut rng = SplitMix64::new(11);
    for i in 0..n_side {
        for j in 0..n_side {
            for k in 0..n_side {
                let p = [i, j, k].map(|a| (a as f64 + 0.5) * spacing);
                let mut s = SphereSpec::at_rest(p, r, sp.density, 0);
                s.velocity = [0, 1, 2].map(|_| rng.range(-0.5, 0.5));
                sim.add_sphere(&s).expect("gas sphere");
            }
        }
    }
    let v0: Vec<_> = sim.particles().v.clone();
    let e0 = gas_energy(&sim, e_star, l);
    let mut drift: f64 = 0.0;
    for _ in 0..10 {
        if sim.run(1000).is_err() {
            return util::failed_rows(C, "run failed");
        }
        drift = drift.max((gas_energy(&sim, e_star, l) - e0).abs() / e0);
    }
    // Rows are indexed by id only while no sort happened; compare by id.
    let st = sim.particles();
    let collided = (0..v0.len())
        .filter(|&id| vec3::norm(vec3::sub(st.v[util::row(&sim, id as u32)], v0[id])) > 1e-6)
        .count() as f64
        / v0.len() as f64;
    vec![
        CheckRow::abs(C, "max |E(t) − E(0)|/E(0)", 0.0, drift, 1e-3),
        CheckRow::abs(
            C,
            "most particles collided: share > 0.9 (1 = yes)",
            1.0,
            (collided > 0.9) as u8 as f64,
            0.0,
        ),
    ]
}

/// A bed of the benchmark material (radius spread 10 %) falling into a box of n_side² × 5
/// particles, the set-up of core/tests/engine.rs.
fn bed(threads: usize, n_side: usize) -> Simulation {
    let sp = bench_material();
    let table = util::table(vec![sp], util::interaction(0.5, 0.5, 0.1));
    let l = 0.0024 * n_side as f64 + 0.001;
    let mut sim = build(
        table,
        "hertz_mindlin+rolling",
        Aabb::new([0.0; 3], [l, l, 0.1]),
        1e-5,
        [0.0, 0.0, -G],
        0.4e-3,
        threads,
    );
    add_box(&mut sim, [l, l, 0.1], false);
    let mut f = Factory::new(
        Aabb::new([0.0011; 3], [l - 0.0011, l - 0.0011, 0.04]),
        ParticleTemplate::Sphere {
            radius: 0.001,
            spread: 0.1,
            density: 1500.0,
        },
        0,
        7,
    );
    let n = n_side * n_side * 5;
    let made = f
        .insert(&mut sim, n, |p| (p[2] * 1000.0) as u32)
        .expect("bed");
    assert_eq!(made, n, "the bed must fit its box");
    sim
}

/// The contact set (pairs with overlap, range 0: the only range the list guarantees between
/// rebuilds for a repulsive law) from the neighbour list against brute force, every 1200 steps
/// of a falling (0.09 s), landing and settling bed of 320 spheres; exact (abs 0).
pub fn neighbour_search() -> Vec<CheckRow> {
    const C: &str = "neighbour-search";
    let mut sim = bed(1, 8);
    let (mut missing, mut extra, mut compared) = (0usize, 0usize, 0usize);
    for _ in 0..10 {
        if sim.run(1200).is_err() {
            return util::failed_rows(C, "run failed");
        }
        let norm = |v: Vec<(u32, u32)>| {
            let mut v: Vec<(u32, u32)> = v.into_iter().map(|(a, b)| (a.min(b), a.max(b))).collect();
            v.sort_unstable();
            v
        };
        let brute = norm(brute_force_pairs(sim.particles(), 0.0));
        let list = norm(sim.neighbor_pairs_now(0.0));
        missing += brute
            .iter()
            .filter(|p| list.binary_search(p).is_err())
            .count();
        extra += list
            .iter()
            .filter(|p| brute.binary_search(p).is_err())
            .count();
        compared += brute.len();
    }
    vec![
        CheckRow::abs(
            C,
            "contacts missing from the list",
            0.0,
            missing as f64,
            0.0,
        ),
        CheckRow::abs(
            C,
            "list contacts brute force does not find",
            0.0,
            extra as f64,
            0.0,
        ),
        CheckRow::abs(
            C,
            "contacts compared > 1000 (1 = yes)",
            1.0,
            (compared > 1000) as u8 as f64,
            0.0,
        ),
    ]
}

/// Number of coordinates whose bits differ between two stores (by row; the ids must match).
fn mismatches(a: &[[f64; 3]], b: &[[f64; 3]]) -> usize {
    a.iter()
        .zip(b)
        .map(|(p, q)| (0..3).filter(|&c| p[c].to_bits() != q[c].to_bits()).count())
        .sum()
}

/// Rows asserting that two runs of the same bed hold the same rows and bit-identical
/// positions, velocities and spins (abs 0).
fn identity_rows(c: &str, a: &Simulation, b: &Simulation) -> Vec<CheckRow> {
    let (pa, pb) = (a.particles(), b.particles());
    let ids =
        pa.id.iter().zip(&pb.id).filter(|(x, y)| x != y).count() + pa.len().abs_diff(pb.len());
    let row = |what: &str, n: usize| CheckRow::abs(c, what, 0.0, n as f64, 0.0);
    vec![
        row("rows whose ids differ", ids),
        row("position coordinates that differ", mismatches(&pa.x, &pb.x)),
        row("velocity coordinates that differ", mismatches(&pa.v, &pb.v)),
        row(
            "spin coordinates that differ",
            mismatches(&pa.omega, &pb.omega),
        ),
    ]
}

/// Fewest list entries per pair block in [`determinism`]: small enough that its bed of 180
/// spheres cuts its list into several blocks per phase from the first samples on, so two
/// threads run blocks side by side and terms are held across them.
const DETERMINISM_BLOCK: usize = 16;
/// The blocks the pair stage aims at (`core/src/contacts.rs`), half in each phase.
const PAIR_TASKS: usize = 16;

/// Pair blocks per phase for `pairs` list entries and at least `least` entries per block, as
/// the pair stage cuts its list (`core/src/contacts.rs`, `prepare`).
fn blocks_per_phase(pairs: usize, least: usize) -> usize {
    let task_len = least.max(pairs.div_ceil(PAIR_TASKS));
    pairs.div_ceil(task_len).max(1) / 2
}

/// The same bed (180 spheres) run 10⁴ steps with 1 and with 2 threads, its pair stage cut into
/// blocks of at least [`DETERMINISM_BLOCK`] entries so that every phase runs several blocks
/// (the default block of 1024 entries would give this bed one): bit-identical ids, positions
/// and spins (abs 0).
pub fn determinism() -> Vec<CheckRow> {
    const C: &str = "determinism-threads";
    let mut a = bed(1, 6);
    let mut b = bed(2, 6);
    a.set_pair_block(DETERMINISM_BLOCK);
    b.set_pair_block(DETERMINISM_BLOCK);
    // The fewest blocks per phase seen after each 1000 steps, and whether any term was held
    // for a row of another block (the merge's path).
    let (mut fewest, mut held) = (usize::MAX, false);
    for _ in 0..10 {
        if a.run(1_000).is_err() || b.run(1_000).is_err() {
            return util::failed_rows(C, "run failed");
        }
        let st = b.stats();
        fewest = fewest.min(blocks_per_phase(st.pairs, DETERMINISM_BLOCK));
        held |= st.held_terms > 0;
    }
    let mut rows = identity_rows(C, &a, &b);
    rows.extend([
        CheckRow::abs(
            C,
            "bed in contact: contacts > 100 (1 = yes)",
            1.0,
            (a.stats().contacts > 100) as u8 as f64,
            0.0,
        ),
        // The most a phase can run is half of PAIR_TASKS; two or more is "several".
        CheckRow::abs(
            C,
            "fewest pair blocks per phase over the samples (at least 2)",
            (PAIR_TASKS / 2) as f64,
            if fewest == usize::MAX { 0 } else { fewest } as f64,
            (PAIR_TASKS / 2 - 2) as f64,
        ),
        CheckRow::abs(
            C,
            "terms held across blocks (1 = yes)",
            1.0,
            held as u8 as f64,
            0.0,
        ),
    ]);
    rows
}

/// A bed (80 spheres) checkpointed at step 9000 and resumed in a fresh simulation for 4000 steps
/// against the uninterrupted run: bit-identical (abs 0).
pub fn restart() -> Vec<CheckRow> {
    const C: &str = "restart";
    let mut a = bed(1, 4);
    if a.run(9_000).is_err() {
        return util::failed_rows(C, "run failed");
    }
    let bytes = a.checkpoint_bytes();
    if a.run(4_000).is_err() {
        return util::failed_rows(C, "run failed");
    }
    let mut b = bed(1, 4);
    if b.restore_bytes(&bytes).is_err() || b.run(4_000).is_err() {
        return util::failed_rows(C, "restore or resumed run failed");
    }
    let mut rows = identity_rows(C, &a, &b);
    rows.extend([
        CheckRow::abs(
            C,
            "step counters equal (1 = yes)",
            1.0,
            (a.step_count() == b.step_count()) as u8 as f64,
            0.0,
        ),
        CheckRow::abs(
            C,
            "bed in contact: contacts > 50 (1 = yes)",
            1.0,
            (a.stats().contacts > 50) as u8 as f64,
            0.0,
        ),
    ]);
    rows
}

/// A feeder run: spheres and bi-sphere clumps inserted every 1000 steps at the top of a chute
/// (gravity tilted 30° along x over a floor, walls at x = 0 and y = 0, W), roll and slide into a
/// sink at x > 0.04 m. Inserted = inside + removed: the count exactly, the mass to 1e-12 (the
/// same masses summed in another order).
pub fn mass_balance() -> Vec<CheckRow> {
    const C: &str = "mass-balance";
    let sp = bench_material();
    let table = util::table(vec![sp], util::interaction(0.5, 0.3, 0.0));
    let w = 0.012;
    let th = 30f64.to_radians();
    let mut sim = build(
        table,
        "hertz_mindlin",
        Aabb::new([-0.001, -0.001, -0.001], [0.06, w + 0.001, 0.03]),
        1e-5,
        [G * th.sin(), 0.0, -G * th.cos()],
        0.4e-3,
        1,
    );
    for (name, point, normal) in [
        ("floor", [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
        ("back", [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
        ("y0", [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ("y1", [0.0, w, 0.0], [0.0, -1.0, 0.0]),
    ] {
        sim.add_body(Body::new(name, Shape::Plane { point, normal }, 0))
            .expect("wall");
    }
    sim.add_sink(Sink {
        name: "end".into(),
        region: SinkRegion::Box(Aabb::new([0.04, -0.001, -0.001], [0.06, w + 0.001, 0.03])),
    });
    let k = sim.add_clump_template(ClumpTemplate::bisphere(0.001, 0.0012, 1500.0));
    let region = Aabb::new([0.0015, 0.0015, 0.0015], [0.012, w - 0.0015, 0.012]);
    let mut spheres = Factory::new(
        region,
        ParticleTemplate::Sphere {
            radius: 0.001,
            spread: 0.1,
            density: 1500.0,
        },
        0,
        3,
    );
    let mut clumps = Factory::new(region, ParticleTemplate::Clump { template: k }, 0, 5);
    let (mut n_in, mut m_in) = (0usize, 0.0f64);
    for round in 0..20 {
        let before = sim.particles().index_of.len();
        let f = if round % 2 == 0 {
            &mut spheres
        } else {
            &mut clumps
        };
        if f.insert(&mut sim, 8, |_| 0).is_err() {
            return util::failed_rows(C, "insertion failed");
        }
        let st = sim.particles();
        for id in before..st.index_of.len() {
            n_in += 1;
            m_in += st.own_mass[st.row(id as u32).expect("new particle")];
        }
        if sim.run(1000).is_err() {
            return util::failed_rows(C, "run failed");
        }
    }
    let st = sim.particles();
    let inside: Vec<usize> = (0..st.len()).filter(|&k| st.alive[k] != 0).collect();
    let m_inside: f64 = inside.iter().map(|&k| st.own_mass[k]).sum();
    let m_out: f64 = sim.sink_log().iter().map(|r| r.mass).sum();
    let n_out = sim.sink_log().len();
    vec![
        CheckRow::abs(
            C,
            "inserted − inside − removed (spheres)",
            0.0,
            n_in as f64 - inside.len() as f64 - n_out as f64,
            0.0,
        ),
        CheckRow::rel(
            C,
            "mass inside + removed (kg)",
            m_in,
            m_inside + m_out,
            1e-12,
        ),
        CheckRow::abs(
            C,
            "some removed, some inside (1 = yes)",
            1.0,
            (n_out > 0 && !inside.is_empty()) as u8 as f64,
            0.0,
        ),
    ]
}
