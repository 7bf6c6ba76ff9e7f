//! The drum procedure's tests: the drum's kinematics, cohesion and rolling resistance against
//! the flowing angle, determinism across thread counts and the resume from a checkpoint.

use super::*;
use crate::feeder::{Fidelity, Powder};
use crate::instruments::{Instrument, Observables};

/// 4 mm spheres (the `quick` stiffness, the time step at the same share of the Rayleigh
/// time as its 3 mm) of the median powder with rolling friction `rolling` and surface
/// energy `gamma` between particles (J/m² at 1 mm); the walls (sliding friction 0.4,
fn specimen(name: &str, rolling: f64, gamma: f64, threads: usize) -> Specimen {
    let mut particles = Fidelity::preset("quick").unwrap();
    particles.particle_diameter_m = 4e-3;
    particles.dt_s = 3.3e-5;
    // The Bond rule, so that the 1 mm surface energy below is 16× at 4 mm.
    particles.cohesion_exponent = 2.0;
    let mut powder = Powder::median(name, gamma);
    powder.particle.rolling_friction = rolling;
    powder.wall.surface_energy_j_m2 = 0.0;
    Specimen {
        powder,
        particles,
        seed: 5,
        threads,
    }
}

/// The drum's bodies turn as a rigid drum: at ω about +y the shell's surface at the
/// bottom of the rim, (0, 0, −R), moves at ω R towards −x (ω ŷ × (−R ẑ) = −ω R x̂), the
/// side walls' surface at (R/2, ±L/2, 0) at ω R/2 downwards, and after n steps every
/// body has turned by ω n dt.
#[test]
fn the_drum_turns_at_its_speed() {
    let t = DrumTest::default();
    let s = specimen("free", 0.1, 0.0, 1);
    let mut m = t.build(&s, true).unwrap();
    assert_eq!(m.bodies.len(), 3);
    let omega = 30.0 * std::f64::consts::TAU / 60.0;
    for &h in &m.bodies {
        m.sim.set_body_speed(h, omega);
    }
    let (r, l) = (0.042, 0.02);
    let close = |a: [f64; 3], b: [f64; 3]| (0..3).all(|k| (a[k] - b[k]).abs() < 1e-12);
    let b = m.sim.bodies();
    let shell = &b[m.bodies[0].0 as usize];
    assert!(close(
        shell.surface_velocity([0.0, 0.0, -r]),
        [-omega * r, 0.0, 0.0]
    ));
    for (k, y) in [(1, -0.5 * l), (2, 0.5 * l)] {
        let side = &b[m.bodies[k].0 as usize];
        assert!(close(
            side.surface_velocity([0.5 * r, y, 0.0]),
            [0.0, 0.0, -0.5 * omega * r]
        ));
    }
    let n = 200;
    m.sim.run(n).unwrap();
    let turned = omega * n as f64 * m.sim.dt();
    for &h in &m.bodies {
        let a = m.sim.bodies()[h.0 as usize].angle;
        assert!((a - turned).abs() < 1e-12 * turned, "{a} vs {turned}");
    }
    // A specimen whose particles cannot fit across the drum's width is refused.
    let narrow = DrumTest {
        drum_length_mm: 6.0,
        ..DrumTest::default()
    };
    assert!(narrow.build(&s, true).is_err());
}

/// 30 rpm, a quarter revolution of transient, half a revolution recorded at 20 frames
/// per second: 20 frames.
fn quick_test() -> DrumTest {
    DrumTest {
        rpm: vec![30.0],
        transient_rev: 0.25,
        record_rev: 0.5,
        frame_interval_s: 0.05,
        ..DrumTest::default()
    }
}

fn out_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("feedtwin-drum-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Runs `t` on each specimen on its own thread; returns the observables in order.
fn run_all(t: &DrumTest, specimens: &[Specimen]) -> Vec<Observables> {
    std::thread::scope(|sc| {
        let handles: Vec<_> = specimens
            .iter()
            .map(|s| {
                sc.spawn(move || {
                    let dir = out_dir(&format!("{}-{}", s.powder.name, s.threads));
                    let clock = std::time::Instant::now();
                    let o = t.measure(s, &dir, &mut |_| {}).unwrap();
                    println!(
                        "{} on {} thread(s): {:.1} s wall, {o:?}",
                        s.powder.name,
                        s.threads,
                        clock.elapsed().as_secs_f64()
                    );
                    for f in [
                        "drum_interfaces.csv",
                        "drum_observables.csv",
                        "drum_walls.vtk",
                    ] {
                        assert!(dir.join(f).is_file(), "{f}");
                    }
                    o
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    })
}

fn angle(o: &Observables) -> (f64, f64) {
    (
        o["flowing_angle_deg@30rpm"],
        o["flowing_angle_sd_deg@30rpm"],
    )
}

/// A real drum run at 30 rpm in the 84 × 20 mm cell half full of 4 mm spheres (959 of
/// them), a cohesionless powder (sliding friction 0.5, rolling friction 0.02) against the
/// same with a surface energy of 0.005 J/m² at 1 mm between particles (0.08 J/m² at 4 mm
/// by the Bond rule, a granular Bond number F_pull-off / m g of 0.75). Cohesion raises the
/// flowing angle of a drum and the fluctuations of its surface, the cohesive index
/// (Lumay et al. 2012). Both beds roll (Froude number ω² R / g = 0.04); the cohesive
/// mean angle must exceed the cohesionless one by more than three standard errors of the
/// difference of the two means, √((s₀² + s₁²)/n) over the n = 20 frames of each (frames
/// taken as independent samples: 0.05 s apart the drum has turned 9°, longer than a
/// surface fluctuation of a rolling bed lasts), and its cohesive index must be the
/// larger.
/// Measured (2026-12-20): 45.6 ± 3.5°, cohesive index 1.30 mm, rolling (flowing layer in
/// every frame, 19 % of the mass, bed rotation 0.92) without cohesion; 53.4 ± 8.8°,
/// 2.80 mm, rolling (17 %, 0.99) with it.
#[test]
fn flowing_angle_and_cohesive_index_rise_with_cohesion() {
    let t = quick_test();
    let o = run_all(
        &t,
        &[
            specimen("free", 0.02, 0.0, 1),
            specimen("cohesive", 0.02, COHESIVE_GAMMA, 1),
        ],
    );
    let ((a0, s0), (a1, s1)) = (angle(&o[0]), angle(&o[1]));
    assert_eq!(o[0]["frames@30rpm"], 20.0);
    assert_eq!(o[0]["particles"], 959.0);
    // Froude number ω² R / g = 0.04: the beds roll (Mellmann 2001).
    for o in &o {
        assert_eq!(o["regime@30rpm"], Regime::Rolling.code(), "{o:?}");
    }
    let n = o[0]["frames@30rpm"];
    let se = ((s0 * s0 + s1 * s1) / n).sqrt();
    assert!(a1 - a0 > 3.0 * se, "{a1} ± {s1} vs {a0} ± {s0}, se {se}");
    let ci = |o: &Observables| o["cohesive_index_mm@30rpm"];
    assert!(ci(&o[1]) > ci(&o[0]), "{} vs {}", ci(&o[1]), ci(&o[0]));
}

/// The same specimen and seed give the same observables on one and two threads, through
/// the cohesionless preparation, the transfer and the rotation (a short record of a
/// cohesive powder: 4 frames).
#[test]
fn the_drum_gives_the_same_result_on_any_thread_count() {
    let t = DrumTest {
        transient_rev: 0.05,
        record_rev: 0.1,
        ..quick_test()
    };
    let o = run_all(
        &t,
        &[
            specimen("cohesive", 0.02, COHESIVE_GAMMA, 1),
            specimen("cohesive", 0.02, COHESIVE_GAMMA, 2),
        ],
    );
    assert_eq!(o[0]["frames@30rpm"], 4.0);
    // Bit for bit, NaN (a value the regime does not give) included.
    let bits = |o: &Observables| -> Vec<(String, u64)> {
        o.iter().map(|(k, v)| (k.clone(), v.to_bits())).collect()
    };
    assert_eq!(bits(&o[0]), bits(&o[1]));
}

/// A run stopped in its record resumes from its last checkpoint (it reports no progress
/// of the fill and settle again) and ends with the observables and records of a run that
/// was never stopped, bit for bit, NaN included; the finished run leaves no checkpoint.
/// The specimen is cohesive, so the cohesionless pour and the transfer are part of what is
/// compared, and the test has two speeds, so that a resumed run carries a finished speed's
/// record and takes up the next.
#[test]
fn an_interrupted_run_resumes_to_the_same_result() {
    let t = DrumTest {
        rpm: vec![30.0, 45.0],
        transient_rev: 0.05,
        record_rev: 0.1,
        ..quick_test()
    };
    let sp = specimen("cohesive", 0.02, COHESIVE_GAMMA, 1);
    let whole_dir = out_dir("resume-whole");
    let whole = t.measure(&sp, &whole_dir, &mut |_| {}).unwrap();
    // The plan's stages: the settlings within their limits, the turning exactly, and the
    // pour (an estimate from free fall, which collisions slow) between its estimate and
    // twice it. Measured 2026-12-21: 0.24 s poured against 0.14 s planned.
    let cost = t.run_cost(&sp).unwrap();
    let of = |which: &dyn Fn(&str) -> bool| {
        cost.stages
            .iter()
            .filter(|s| which(&s.name))
            .map(|s| s.steps as f64 * cost.dt_s)
            .sum::<f64>()
    };
    assert!(
        whole["settle_s"] <= of(&|n| n.starts_with("settle")),
        "{whole:?}"
    );
    let turning = of(&|n| n.ends_with("rpm"));
    let pour = of(&|n| n.starts_with("pour"));
    let poured = whole["simulated_s"] - whole["settle_s"] - turning;
    assert!(
        poured >= pour - 1e-9 && poured <= 2.0 * pour,
        "poured in {poured} s, planned {pour} s"
    );
    assert_eq!(cost.spheres as f64, whole["particles"]);
    let dir = out_dir("resume-stopped");
    let (resumed, earliest) =
        crate::instruments::test_support::stop_and_resume(&t, &sp, &dir, (0.7, 0.95), CHECKPOINT);
    assert!(
        earliest >= 0.1,
        "the resumed run prepared the bed again ({earliest})"
    );
    let bits = |o: &Observables| -> Vec<(String, u64)> {
        o.iter().map(|(k, v)| (k.clone(), v.to_bits())).collect()
    };
    assert_eq!(bits(&resumed), bits(&whole));
    for f in ["drum_interfaces.csv", "drum_observables.csv"] {
        let read = |d: &Path| std::fs::read_to_string(d.join(f)).unwrap();
        assert_eq!(read(&dir), read(&whole_dir), "{f}");
    }
    for d in [dir, whole_dir] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// Rolling resistance raises the flowing angle of a rolling bed (Zhou et al. 2002,
/// Powder Technol. 125, 45, for heaps; Yang et al. 2003, Powder Technol. 130, 138, in DEM
/// drums): the cohesionless powder of
/// [`flowing_angle_and_cohesive_index_rise_with_cohesion`] at rolling friction 0.02, 0.1
/// and 0.3; the means must rise in that order and 0.3 exceed 0.02 by more than the larger
/// frame-to-frame deviation.
#[test]
#[ignore = "3 runs in parallel, about 2 min on 2 loaded cores; 2026-12-20, with the column-wise \
            interface detector before the contour one (not re-run since): 42.7 ± 2.2°, 48.3 ± 2.7°, \
            50.0 ± 4.6° at rolling friction 0.02, 0.1, 0.3"]
fn flowing_angle_rises_with_rolling_friction() {
    let t = quick_test();
    let o = run_all(
        &t,
        &[0.02, 0.1, 0.3].map(|mr| specimen(&format!("rolling{mr}"), mr, 0.0, 1)),
    );
    let a: Vec<(f64, f64)> = o.iter().map(angle).collect();
    assert!(a[0].0 < a[1].0 && a[1].0 < a[2].0, "{a:?}");
    assert!(a[2].0 - a[0].0 > a[0].1.max(a[2].1), "{a:?}");
}

const COHESIVE_GAMMA: f64 = 0.005;
