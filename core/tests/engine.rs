//! Engine integration tests: collisions through the full step, neighbour search against brute
//! force, determinism across thread counts, and checkpoint/restart.

use feedtwin_contact_sdk::{Interaction, MaterialTable, Species};
use feedtwin_core::neighbors::brute_force_pairs;
use feedtwin_core::{Aabb, Body, Shape, Simulation, SimulationBuilder, SphereSpec};
use std::sync::Arc;

fn glass() -> MaterialTable {
    MaterialTable::single(
        Species {
            name: "glass".into(),
            youngs_modulus: 4.8e10,
            poisson_ratio: 0.2,
            density: 2800.0,
        },
        Interaction {
            restitution: 1.0,
            sliding_friction: 0.0,
            ..Default::default()
        },
    )
    .unwrap()
}

/// Chung & Ooi (2011) test 1, glass: two spheres R = 0.01 m at ±10 m/s, e = 1: rebound speed
/// equals impact speed and the peak overlap is 2.741e-4 m (δmax formula, 1 %).
#[test]
fn head_on_glass_rebounds_elastically() {
    let m = glass();
    let law = Arc::new(feedtwin_hertz_mindlin::hertz_mindlin(&m));
    let mut sim = SimulationBuilder::new(m, law, Aabb::new([-0.1; 3], [0.1; 3]), 4.0e-7)
        .gravity([0.0; 3])
        .skin(1e-3)
        .build()
        .unwrap();
    let mut a = SphereSpec::at_rest([-0.0101, 0.0, 0.0], 0.01, 2800.0, 0);
    a.velocity = [10.0, 0.0, 0.0];
    let mut b = SphereSpec::at_rest([0.0101, 0.0, 0.0], 0.01, 2800.0, 0);
    b.velocity = [-10.0, 0.0, 0.0];
    let ia = sim.add_sphere(&a).unwrap();
    let ib = sim.add_sphere(&b).unwrap();
    let mut max_overlap: f64 = 0.0;
    for _ in 0..400 {
        sim.step().unwrap();
        let st = sim.particles();
        let (ra, rb) = (st.row(ia).unwrap(), st.row(ib).unwrap());
        let d = st.x[rb][0] - st.x[ra][0];
        max_overlap = max_overlap.max(0.02 - d);
    }
    let st = sim.particles();
    let va = st.v[st.row(ia).unwrap()][0];
    assert!((va + 10.0).abs() < 1e-3, "rebound velocity {va}");
    assert!(
        (max_overlap - 2.741e-4).abs() / 2.741e-4 < 0.01,
        "max overlap {max_overlap}"
    );
}

fn random_bed(threads: usize, n_side: usize) -> Simulation {
    random_bed_with_skin(threads, n_side, 0.4e-3)
}

fn random_bed_with_skin(threads: usize, n_side: usize, skin: f64) -> Simulation {
    let m = MaterialTable::single(
        Species {
            name: "p".into(),
            youngs_modulus: 5.0e6,
            poisson_ratio: 0.3,
            density: 1500.0,
        },
        Interaction {
            restitution: 0.5,
            sliding_friction: 0.5,
            rolling_friction: 0.1,
            ..Default::default()
        },
    )
    .unwrap();
    let law = Arc::new(feedtwin_hertz_mindlin::hertz_mindlin_rolling(&m));
    let l = 0.0024 * n_side as f64 + 0.001;
    let mut sim = SimulationBuilder::new(m, law, Aabb::new([0.0; 3], [l, l, 0.1]), 1e-5)
        .skin(skin)
        .threads(threads)
        .build()
        .unwrap();
    for (name, p, n) in [
        ("floor", [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
        ("x0", [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
        ("x1", [l, 0.0, 0.0], [-1.0, 0.0, 0.0]),
        ("y0", [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ("y1", [0.0, l, 0.0], [0.0, -1.0, 0.0]),
    ] {
        sim.add_body(Body::new(
            name,
            Shape::Plane {
                point: p,
                normal: n,
            },
            0,
        ))
        .unwrap();
    }
    let mut f = feedtwin_core::Factory::new(
        Aabb::new([0.0011; 3], [l - 0.0011, l - 0.0011, 0.04]),
        feedtwin_core::ParticleTemplate::Sphere {
            radius: 0.001,
            spread: 0.1,
            density: 1500.0,
        },
        0,
        7,
    );
    let n = n_side * n_side * 5;
    let made = f.insert(&mut sim, n, |p| (p[2] * 1000.0) as u32).unwrap();
    assert_eq!(made, n);
    sim
}

/// Same ids in the same rows, and bit-identical positions and spins.
fn assert_same_positions_and_spins(a: &Simulation, b: &Simulation) {
    let (pa, pb) = (a.particles(), b.particles());
    assert_eq!(pa.id, pb.id);
    for k in 0..pa.len() {
        for c in 0..3 {
            assert_eq!(pa.x[k][c].to_bits(), pb.x[k][c].to_bits(), "row {k}");
            assert_eq!(
                pa.omega[k][c].to_bits(),
                pb.omega[k][c].to_bits(),
                "row {k}"
            );
        }
    }
}

/// The half list built from the cell grid holds exactly the pairs a brute-force search finds.
#[test]
fn neighbor_list_matches_brute_force() {
    let mut sim = random_bed(1, 6);
    sim.run(300).unwrap();
    let st = sim.particles().clone();
    let range = 0.4e-3;
    let mut brute = brute_force_pairs(&st, range);
    let list = sim.neighbor_pairs_now(range);
    let mut got = list;
    brute.sort_unstable();
    got.sort_unstable();
    assert_eq!(got, brute);
}

/// 1 and 2 threads give bit-identical positions after 10⁴ steps (docs/VERIFICATION.md, engine
/// invariants): the bed falls, lands and settles, so contacts form, slide and break.
#[test]
fn one_and_two_threads_are_bit_identical() {
    let mut a = random_bed(1, 6);
    let mut b = random_bed(2, 6);
    a.run(12_000).unwrap();
    b.run(12_000).unwrap();
    assert!(
        a.stats().contacts > 100,
        "the bed should be in contact: {:?}",
        a.stats()
    );
    let (pa, pb) = (a.particles(), b.particles());
    assert_eq!(pa.id, pb.id);
    for k in 0..pa.len() {
        for c in 0..3 {
            assert_eq!(pa.x[k][c].to_bits(), pb.x[k][c].to_bits(), "row {k}");
        }
    }
}

/// With blocks of 64 list entries a small bed runs many blocks in both phases and holds terms
/// for rows beyond the next block: 1 and 3 threads still agree bit for bit.
#[test]
fn many_blocks_on_one_and_three_threads_are_bit_identical() {
    let run = |threads| {
        let mut s = random_bed(threads, 6);
        s.set_pair_block(64);
        let mut held = 0;
        for _ in 0..120 {
            s.run(100).unwrap();
            held = held.max(s.stats().held_terms);
        }
        (s, held)
    };
    let ((a, held_a), (b, held_b)) = (run(1), run(3));
    assert!(held_a > 0, "some terms must be held for the merge");
    assert_eq!(held_a, held_b);
    assert!(a.stats().contacts > 100, "in contact: {:?}", a.stats());
    assert_same_positions_and_spins(&a, &b);
}

/// The block partition changes only the order of each particle's sum: from one state, blocks
/// of 64 entries and one block give forces and torques equal to within 1e-12 of the largest
/// (a few roundings of terms of similar size; a lost or doubled term would be of order 1).
#[test]
fn block_partition_changes_forces_only_by_rounding() {
    let mut a = random_bed(2, 6);
    a.run(12_000).unwrap();
    let bytes = a.checkpoint_bytes();
    let mut b = random_bed(2, 6);
    b.restore_bytes(&bytes).unwrap();
    a.set_pair_block(64);
    a.run(1).unwrap();
    b.run(1).unwrap();
    assert!(a.stats().held_terms > 0, "the small blocks must hold terms");
    assert_eq!(b.stats().held_terms, 0, "one block holds nothing");
    let (pa, pb) = (a.particles(), b.particles());
    let scale = |v: &[[f64; 3]]| v.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
    let (fs, ts) = (scale(&pb.force), scale(&pb.torque));
    assert!(fs > 0.0 && ts > 0.0);
    let mut differ = 0;
    for k in 0..pa.len() {
        for c in 0..3 {
            let (df, dt) = (
                (pa.force[k][c] - pb.force[k][c]).abs(),
                (pa.torque[k][c] - pb.torque[k][c]).abs(),
            );
            assert!(
                df <= 1e-12 * fs,
                "row {k} force {:?} vs {:?}",
                pa.force[k],
                pb.force[k]
            );
            assert!(
                dt <= 1e-12 * ts,
                "row {k} torque {:?} vs {:?}",
                pa.torque[k],
                pb.torque[k]
            );
            differ += (df > 0.0) as usize;
        }
    }
    // The orders do differ somewhere, or the test would not test the merge.
    assert!(differ > 0, "some sums should round differently");
}

/// A run checkpointed at step k and resumed in a fresh simulation matches the uninterrupted run
/// bit for bit.
#[test]
fn restart_is_bit_identical() {
    let mut a = random_bed(1, 4);
    a.run(9_000).unwrap();
    let bytes = a.checkpoint_bytes();
    a.run(4_000).unwrap();
    assert!(
        a.stats().contacts > 50,
        "the bed should be in contact: {:?}",
        a.stats()
    );
    let mut b = random_bed(1, 4);
    b.restore_bytes(&bytes).unwrap();
    b.run(4_000).unwrap();
    assert_same_positions_and_spins(&a, &b);
}

/// A checkpoint restores only into the same walls: a moved plane (or a mesh made finer since)
/// is refused with the body named, and the simulation is left to start afresh.
#[test]
fn a_checkpoint_is_refused_by_changed_walls() {
    let mut a = random_bed(1, 3);
    a.run(100).unwrap();
    let bytes = a.checkpoint_bytes();
    let mut b = random_bed(1, 3);
    b.add_body(Body::new(
        "lid",
        Shape::Plane {
            point: [0.0, 0.0, 0.09],
            normal: [0.0, 0.0, -1.0],
        },
        0,
    ))
    .unwrap();
    let err = b.restore_bytes(&bytes).unwrap_err().to_string();
    assert!(err.contains("body count"), "{err}");
    // Two otherwise equal simulations whose floors differ by 1 mm.
    let floored = |z: f64| {
        let law = Arc::new(feedtwin_hertz_mindlin::hertz_mindlin_rolling(&glass()));
        let mut sim = SimulationBuilder::new(glass(), law, Aabb::new([0.0; 3], [0.1; 3]), 1e-5)
            .build()
            .unwrap();
        sim.add_body(Body::new(
            "floor",
            Shape::Plane {
                point: [0.0, 0.0, z],
                normal: [0.0, 0.0, 1.0],
            },
            0,
        ))
        .unwrap();
        sim
    };
    let (c, mut d) = (floored(0.0), floored(0.001));
    let err = d
        .restore_bytes(&c.checkpoint_bytes())
        .unwrap_err()
        .to_string();
    assert!(err.contains("`floor`"), "{err}");
    // The same walls restore.
    let mut e = random_bed(1, 3);
    e.restore_bytes(&bytes).unwrap();
}

/// A checkpoint written by an engine built from other sources is refused, naming the sources;
/// the same bytes with this build's hash restore.
#[test]
fn a_checkpoint_of_other_sources_is_refused() {
    let mut a = random_bed(1, 3);
    a.run(50).unwrap();
    let bytes = a.checkpoint_bytes();
    let hash = feedtwin_core::SOURCE_HASH.as_bytes();
    assert_eq!(hash.len(), 16);
    assert!(hash.iter().all(|b| b.is_ascii_hexdigit()));
    let at = bytes
        .windows(hash.len())
        .position(|w| w == hash)
        .expect("the header holds the source hash");
    let mut other = bytes.clone();
    let flipped: Vec<u8> = hash
        .iter()
        .map(|&b| if b == b'0' { b'1' } else { b'0' })
        .collect();
    other[at..at + hash.len()].copy_from_slice(&flipped);
    let mut b = random_bed(1, 3);
    let err = b.restore_bytes(&other).unwrap_err();
    assert!(
        matches!(&err, feedtwin_core::Error::Checkpoint(m) if m.contains("engine and law sources")),
        "{err}"
    );
    b.restore_bytes(&bytes).unwrap();
    assert_eq!(b.step_count(), a.step_count());
}

/// A checkpoint restored into a simulation with a larger skin keeps every contact: the
/// restored lists cover the skin they were built with, not the new one, until the next
/// rebuild takes the new skin.
#[test]
fn a_restore_into_a_larger_skin_misses_no_contact() {
    let mut a = random_bed(1, 6);
    a.run(4000).unwrap();
    let mut b = random_bed_with_skin(1, 6, 2.0e-3);
    b.restore_bytes(&a.checkpoint_bytes()).unwrap();
    let mut checked = 0;
    for _ in 0..3000 {
        b.run(1).unwrap();
        let mut touching = brute_force_pairs(b.particles(), 0.0);
        let mut listed = b.neighbor_pairs_now(0.0);
        touching.sort_unstable();
        listed.sort_unstable();
        assert_eq!(listed, touching, "at step {}", b.stats().steps);
        checked += touching.len();
    }
    assert!(checked > 1000, "the bed must be in contact: {checked}");
}

/// The per-stage clock charges the stages that ran, no more than the wall time of the run,
/// nothing while it is off, and leaves the trajectory as it is.
#[test]
fn phase_times_cover_the_run_and_change_nothing() {
    use feedtwin_core::timing::Phase;
    let mut a = random_bed(1, 4);
    let mut b = random_bed(1, 4);
    a.run(10).unwrap();
    b.run(10).unwrap();
    a.time_phases(true);
    let t = std::time::Instant::now();
    a.run(200).unwrap();
    let wall = t.elapsed().as_secs_f64();
    b.run(200).unwrap();
    let p = a.phase_times();
    assert!(p.seconds(Phase::Pairs) > 0.0 && p.seconds(Phase::FirstHalf) > 0.0);
    assert!(p.total() <= wall, "{} s charged in {wall} s", p.total());
    assert_eq!(b.phase_times().total(), 0.0, "off by default");
    assert_same_positions_and_spins(&a, &b);
}
