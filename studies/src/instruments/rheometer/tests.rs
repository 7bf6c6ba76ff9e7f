//! Tests of the blade rheometer: the flow-energy integral against its closed form, the parse
//! of `[rheometer]`, the blade's kinematics on the built machine, and small real runs.

use super::*;
use crate::feeder::{Fidelity, Powder};

/// The test of the `[rheometer]` table of study-file text `text` (named `file` in errors), as
/// [`parse`] checks it.
fn from_study_text(text: &str, file: &str) -> crate::Result<RheometerTest> {
    let ctx = Ctx { text, file };
    let doc: toml::Table = ctx.parse()?;
    match doc.get("rheometer") {
        Some(toml::Value::Table(keys)) => parse(&ctx, "rheometer", keys),
        Some(_) => Err(ctx.err("", "rheometer", "rheometer must be a table".into())),
        None => Err(ctx.err("", "", format!("{file} has no [rheometer] table"))),
    }
}

/// T = a + b h and F = c + d h on 1000 unevenly spaced heights from 20 mm down to 5 mm:
/// ∫ (T/(R tan 5°) + F) dh = (a k + c) Δ + (b k + d)(h₀² − h₁²)/2 with k = 1/(R tan 5°),
/// which the trapezoidal rule integrates exactly (1e-9 relative, rounding only).
#[test]
fn the_flow_energy_of_a_linear_signal_is_its_closed_form() {
    let (a, b, c, d) = (2e-3, -0.05, 0.8, 30.0);
    let (h0, h1, r) = (0.02, 0.005, 0.01175);
    let h: Vec<f64> = (0..=1000)
        .map(|i| {
            let s = i as f64 / 1000.0;
            h0 - (h0 - h1) * (s + 0.1 * (std::f64::consts::PI * s).sin() * (1.0 - s))
        })
        .collect();
    let t: Vec<f64> = h.iter().map(|&x| a + b * x).collect();
    let f: Vec<f64> = h.iter().map(|&x| c + d * x).collect();
    let k = 1.0 / (r * 5f64.to_radians().tan());
    let want = (a * k + c) * (h0 - h1) + (b * k + d) * (h0 * h0 - h1 * h1) / 2.0;
    let got = flow_energy(&h, &t, &f, r, -5.0);
    assert!((got / want - 1.0).abs() < 1e-9, "{got} vs {want}");
    // The torque term is the drive's work: a constant torque T over a traverse of depth D
    // turns the blade by D ω/|v| = D/(R tan 5°) rad.
    let tq = vec![0.01; h.len()];
    let zero = vec![0.0; h.len()];
    let turn = (h0 - h1) / (r * 5f64.to_radians().tan());
    assert!((flow_energy(&h, &tq, &zero, r, -5.0) / (0.01 * turn) - 1.0).abs() < 1e-12);
}

/// A simple cubic packing of spheres of diameter d in n layers, centres at d/2, 3d/2, …: its
/// mean centre height is n d / 2, so the solid fraction is the spheres' volume over the
/// vessel's up to n d, exactly.
#[test]
fn the_solid_fraction_of_a_layered_bed_is_its_volume_over_its_height() {
    let (d, n, per_layer) = (3e-3, 5, 40);
    let z: Vec<f64> = (0..n)
        .flat_map(|l| std::iter::repeat_n((l as f64 + 0.5) * d, per_layer))
        .collect();
    let v = std::f64::consts::PI / 6.0 * d * d * d;
    let r = 12.5e-3;
    let exact = (n * per_layer) as f64 * v / (std::f64::consts::PI * r * r * n as f64 * d);
    assert!((solid_fraction(&z, v, r) - exact).abs() < 1e-12 * exact);
    assert_eq!(solid_fraction(&[], v, r), 0.0);
}

fn parse_text(text: &str) -> crate::Result<RheometerTest> {
    from_study_text(text, "study.toml")
}

/// Defaults where not given; a value out of range, an unknown key, a vessel that is not an
/// FT4 vessel, a non-boolean `conditioning` and an end above the bed are refused at their
/// line and column with the key and the allowed values named.
#[test]
fn the_rheometer_table_is_checked_key_by_key() {
    let t = parse_text("[rheometer]\nvessel_diameter_mm = 50\nconditioning = true\n").unwrap();
    assert_eq!(t.vessel_diameter_mm, 50.0);
    assert!(t.conditioning);
    assert_eq!(t.helix_angle_deg, -5.0);
    assert_eq!(t.tip_speed_mm_s, 100.0);
    let e = parse_text("[rheometer]\nbed_height_mm = 20\n  helix_angle_deg = 5\n")
        .unwrap_err()
        .located()
        .cloned()
        .unwrap();
    assert_eq!((e.line, e.column), (3, 3), "{e}");
    assert!(
        e.message
            .contains("helix_angle_deg = 5 is out of range (allowed: -30 to -1 deg)")
    );
    let e = parse_text("[rheometer]\nbed_heigth_mm = 20\n")
        .unwrap_err()
        .located()
        .cloned()
        .unwrap();
    assert!(e.message.contains("did you mean `bed_height_mm`"), "{e}");
    let e = parse_text("[rheometer]\nvessel_diameter_mm = 30\n")
        .unwrap_err()
        .located()
        .cloned()
        .unwrap();
    assert!(e.message.contains("allowed: 25 or 50 mm"), "{e}");
    let e = parse_text("[rheometer]\nconditioning = 1\n")
        .unwrap_err()
        .located()
        .cloned()
        .unwrap();
    assert!(
        e.message.contains("conditioning must be true or false"),
        "{e}"
    );
    let e = parse_text("[rheometer]\nbed_height_mm = 10\nend_height_mm = 12\n")
        .unwrap_err()
        .located()
        .cloned()
        .unwrap();
    assert_eq!(e.line, 3, "{e}");
    let e = parse_text("[drum]\nspeed_rpm = 10\n")
        .unwrap_err()
        .located()
        .cloned()
        .unwrap();
    assert!(e.message.contains("no [rheometer] table"), "{e}");
}

/// A specimen of 3 mm spheres (the `quick` preset) with sliding friction `mu` between
/// particles and against the walls, no rolling friction and no cohesion.
fn specimen(mu: f64, seed: u64, threads: usize) -> Specimen {
    let mut p = Powder::median("test", 0.0);
    p.particle.sliding_friction = mu;
    p.wall.sliding_friction = mu;
    p.particle.rolling_friction = 0.0;
    p.wall.rolling_friction = 0.0;
    Specimen {
        powder: p,
        particles: Fidelity::preset("quick").unwrap(),
        seed,
        threads,
    }
}

/// The CI-sized test: the 25 mm vessel, a 15 mm bed of 3 mm spheres, the traverse from 2 mm
/// above the bed to 8 mm above the floor.
fn small() -> RheometerTest {
    RheometerTest {
        bed_height_mm: 15.0,
        end_height_mm: 8.0,
        settle_max_s: 1.0,
        settle_ke_ratio: 1e-3,
        ..RheometerTest::default()
    }
}

/// On the built machine the blade's tip (radius 11.75 mm) moves at ω R = 100 mm/s around the
/// axis and at v = −100 tan 5° mm/s along it, so its helix angle atan(v / ωR) is −5° (1e-12),
/// and its lower edge goes down by |v| t in the traverse (1e-12 m).
#[test]
fn the_blade_moves_at_the_ft4_tip_speed_and_helix_angle() {
    let t = RheometerTest {
        bed_height_mm: 5.0,
        end_height_mm: 1.0,
        ..small()
    };
    let sp = specimen(0.3, 1, 1);
    let mut rig = t.engine(&sp, true).unwrap();
    t.fill(&mut rig, &sp).unwrap();
    let start = RheometerTest::edge(&rig);
    let target = start - 2e-4;
    let (w, v, steps) = t.path(&rig, -5.0, target);
    let mut seen = Vec::new();
    rig.sim.set_helical_speed(rig.blade, w, v);
    for _ in 0..steps {
        rig.sim.step().unwrap();
        seen.push(rig.sim.bodies()[rig.blade.0 as usize].motion);
    }
    let Some(Motion::Helical {
        omega, axial_speed, ..
    }) = seen.first().copied()
    else {
        panic!("the blade is not on a helix")
    };
    assert!((omega * rig.tip_radius - 0.1).abs() < 1e-12, "{omega}");
    assert!((axial_speed + 0.1 * 5f64.to_radians().tan()).abs() < 1e-12);
    assert!(((axial_speed / (omega * rig.tip_radius)).atan().to_degrees() + 5.0).abs() < 1e-12);
    let moved = start - RheometerTest::edge(&rig);
    let expect = axial_speed.abs() * seen.len() as f64 * rig.sim.dt();
    assert!((moved - expect).abs() < 1e-12, "{moved} vs {expect}");
    assert!((moved - 2e-4).abs() <= axial_speed.abs() * rig.sim.dt());
}

fn run(t: &RheometerTest, sp: &Specimen, tag: &str) -> (Observables, String) {
    let dir = std::env::temp_dir().join(format!("feedtwin-rheometer-{tag}-{}", std::process::id()));
    let o = t.measure(sp, &dir, &mut |_| {}).unwrap();
    let csv = std::fs::read_to_string(dir.join("rheometer.csv")).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    (o, csv)
}

/// Small real runs. Before the blade's lower edge reaches the top of the bed no particle
/// touches it, so T and F are exactly zero there; the flow energy is positive and grows with
/// sliding friction: μ = 0.8 against μ = 0.1 on two seeds, by more than five times the two
/// seeds' difference at μ = 0.1 (the reference: a frictionless-like bed lets the blade pass
/// with less resistance, Freeman 2007 reports higher flow energy for more cohesive and
/// frictional powders).
#[test]
fn the_flow_energy_is_zero_above_the_bed_and_grows_with_friction() {
    let t = small();
    let (lo1, csv) = run(&t, &specimen(0.1, 1, 1), "lo1");
    let (lo2, _) = run(&t, &specimen(0.1, 2, 1), "lo2");
    let (hi, _) = run(&t, &specimen(0.8, 1, 1), "hi");
    let top = lo1["bed_top_mm"];
    let mut above = 0;
    for row in csv.lines().skip(1) {
        let c: Vec<f64> = row.split(',').map(|x| x.parse().unwrap()).collect();
        // Rows wholly above the bed: their mid-height half a record above the top.
        if c[0] > top + 0.5 * t.record_mm {
            assert_eq!((c[1], c[2]), (0.0, 0.0), "{row}");
            above += 1;
        }
    }
    assert!(above >= 2, "{above} rows above the bed");
    let (e1, e2, eh) = (
        lo1["flow_energy_mj"],
        lo2["flow_energy_mj"],
        hi["flow_energy_mj"],
    );
    eprintln!("flow energy: mu 0.1 seeds 1, 2: {e1:.4} {e2:.4} mJ; mu 0.8: {eh:.4} mJ; {lo1:?}");
    assert!(e1 > 0.0 && e2 > 0.0);
    assert!(
        eh - 0.5 * (e1 + e2) > 5.0 * (e1 - e2).abs(),
        "{e1} {e2} {eh}"
    );
}

/// The same specimen and seed on one and two threads give the same observables and records,
/// bit for bit.
#[test]
fn the_rheometer_gives_the_same_result_on_one_and_two_threads() {
    let t = RheometerTest {
        conditioning: true,
        ..small()
    };
    let (a, ca) = run(&t, &specimen(0.5, 3, 1), "t1");
    let (b, cb) = run(&t, &specimen(0.5, 3, 2), "t2");
    assert_eq!(a, b);
    assert_eq!(ca, cb);
    assert!(a["flow_energy_mj"] > 0.0);
}

/// A run stopped in its test traverse resumes from its last checkpoint (it reports no progress
/// of the fill and settle again) and ends with the observables and records of a run that was
/// never stopped, bit for bit; the finished run leaves no checkpoint. The specimen is cohesive
/// (0.02 J/m² at 1 mm), so the cohesionless pour and the transfer into the cohesive engine are
/// part of what is compared.
#[test]
fn an_interrupted_run_resumes_to_the_same_result() {
    let t = small();
    let mut sp = specimen(0.5, 4, 1);
    sp.powder.particle.surface_energy_j_m2 = 0.02;
    sp.powder.wall.surface_energy_j_m2 = 0.01;
    let (whole, csv_whole) = run(&t, &sp, "whole");
    let dir =
        std::env::temp_dir().join(format!("feedtwin-rheometer-resume-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (resumed, earliest) =
        crate::instruments::test_support::stop_and_resume(&t, &sp, &dir, (0.6, 0.95), CHECKPOINT);
    let csv = std::fs::read_to_string(dir.join("rheometer.csv")).unwrap();
    assert!(
        earliest >= 0.5,
        "the resumed run prepared the bed again ({earliest})"
    );
    assert_eq!(resumed, whole);
    assert_eq!(csv, csv_whole);
    let _ = std::fs::remove_dir_all(&dir);
}
