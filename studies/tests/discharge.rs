//! The discharge instrument as a study: its file's errors located, a run that gives the same
//! observables on one and two threads and resumes, and the discharge of a flat-bottomed bin
//! from a bed read from CSV against Beverloo's correlation.

use feedtwin_studies::Located;
use feedtwin_studies::instruments::study::{load_instrument_study, parse_instrument_study};
use feedtwin_studies::instruments::{plan, runner};
use std::path::{Path, PathBuf};

const SMALL: &str = r#"
[instrument]
kind = "discharge"
name = "small"
seeds = [3]

[fidelity]
preset = "quick"

[material]
law = "hertz_mindlin+cdt"

[discharge]
machine = "cylindrical-bin"
fill_height_mm = 35
plane_below_mm = 8
settle_ke_ratio = 1e-3
settle_max_s = 1.0
discharge_max_s = 0.12

[discharge.set]
bin_diameter_mm = 30
bin_height_mm = 80
orifice_diameter_mm = 12
open_time_s = 0.05
"#;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("feedtwin-discharge-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn err(text: &str) -> Located {
    let e = parse_instrument_study(text, "bad.toml").unwrap_err();
    e.located()
        .cloned()
        .unwrap_or_else(|| panic!("not located: {e}"))
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

#[test]
fn errors_name_file_line_column_and_the_allowed_values() {
    let s = parse_instrument_study(SMALL, "small.toml").unwrap();
    assert_eq!(s.instrument.kind(), "discharge");
    // Unknown key: the nearest known one.
    let t = SMALL.replace("plane_below_mm = 8", "plane_below_m = 8");
    let e = err(&t);
    assert_eq!(
        (e.file.as_str(), e.line, e.column),
        ("bad.toml", line_of(&t, "plane_below_m"), 1),
        "{e}"
    );
    assert!(e.message.contains("did you mean `plane_below_mm`"), "{e}");
    // Out of range, with the range.
    let t = SMALL.replace("plane_below_mm = 8", "plane_below_mm = 80");
    let e = err(&t);
    assert_eq!(e.line, line_of(&t, "plane_below_mm"), "{e}");
    assert!(e.message.contains("allowed: 0.5 to 50 mm"), "{e}");
    // A machine dimension out of range and a misspelt one.
    let t = SMALL.replace("orifice_diameter_mm = 12", "orifice_diameter_mm = 0.1");
    let e = err(&t);
    assert_eq!(e.line, line_of(&t, "orifice_diameter_mm"), "{e}");
    assert!(e.message.contains("[discharge.set]"), "{e}");
    let t = SMALL.replace("orifice_diameter_mm = 12", "orifice_diam_mm = 12");
    let e = err(&t);
    assert!(e.message.contains("orifice_diameter_mm"), "{e}");
    // Unknown kind: the known ones listed.
    let t = SMALL.replace("kind = \"discharge\"", "kind = \"dischrage\"");
    let e = err(&t);
    assert_eq!((e.line, e.column), (line_of(&t, "dischrage"), 1), "{e}");
    assert!(e.message.contains("known: discharge"), "{e}");
    assert!(e.message.contains("did you mean `discharge`"), "{e}");
    // A feeder-only fidelity key means nothing here.
    let t = SMALL.replace("preset = \"quick\"", "preset = \"quick\"\nfeed_s = 2");
    let e = err(&t);
    assert_eq!(e.line, line_of(&t, "feed_s"), "{e}");
    assert!(e.message.contains("means nothing to an instrument"), "{e}");
    // A bisphere bed is refused at its key.
    let t = SMALL.replace(
        "preset = \"quick\"",
        "preset = \"quick\"\nbisphere_spacing = 0.5",
    );
    let e = err(&t);
    assert_eq!(e.line, line_of(&t, "bisphere_spacing"), "{e}");
    // A misspelt material key.
    let t = SMALL.replace("law = ", "sliding_fricton = 0.3\nlaw = ");
    let e = err(&t);
    assert_eq!(e.line, line_of(&t, "sliding_fricton"), "{e}");
    assert!(e.message.contains("did you mean `sliding_friction`"), "{e}");
    // Unknown table.
    let t = format!("{SMALL}\n[geometry]\nname = \"x\"\n");
    let e = err(&t);
    assert_eq!(e.line, line_of(&t, "[geometry]"), "{e}");
    // A missing bed file: at the `bed` key.
    let t = SMALL.replace("fill_height_mm = 35\n", "").replace(
        "machine = \"cylindrical-bin\"",
        "machine = \"cylindrical-bin\"\nbed = \"nowhere.csv\"",
    );
    let e = err(&t);
    assert_eq!(e.line, line_of(&t, "nowhere.csv"), "{e}");
    assert!(e.message.contains("nowhere.csv"), "{e}");
    // A bad CSV line: located in the CSV itself, the bed's path relative to the study file.
    let dir = tmp("badcsv");
    std::fs::write(
        dir.join("bed.csv"),
        "x,y,z,radius\n0,0,0.01,0.0015\n0,0,zz,0.0015\n",
    )
    .unwrap();
    let t = t.replace("nowhere.csv", "bed.csv");
    let study = dir.join("study.toml");
    std::fs::write(&study, &t).unwrap();
    let e = load_instrument_study(&study).unwrap_err();
    let e = e.located().expect("a located error");
    assert_eq!(
        (e.file.clone(), e.line, e.column),
        (dir.join("bed.csv").display().to_string(), 3, 3),
        "{e}"
    );
    assert!(e.message.contains("`zz` is not a finite number"), "{e}");
    // A fill height beside a bed file is refused.
    let t2 = t.replace(
        "plane_below_mm = 8",
        "plane_below_mm = 8\nfill_height_mm = 35",
    );
    std::fs::write(&study, &t2).unwrap();
    let e = load_instrument_study(&study).unwrap_err();
    let e = e.located().expect("a located error");
    assert!(e.message.contains("is for a generated bed"), "{e}");
}

/// Same file, same seed, one and two engine threads: the same observables and records; a
/// rerun reuses the finished seed.
#[test]
fn a_discharge_is_the_same_on_one_and_two_threads_and_resumes() {
    let s = parse_instrument_study(SMALL, "small.toml").unwrap();
    let (a, b) = (tmp("one"), tmp("two"));
    let one = s
        .instrument
        .measure(&s.specimen(3, 1), &a, &mut |_| {})
        .unwrap();
    let two = s
        .instrument
        .measure(&s.specimen(3, 2), &b, &mut |_| {})
        .unwrap();
    assert_eq!(one, two);
    let read = |d: &Path, f: &str| std::fs::read(d.join(f)).unwrap();
    assert_eq!(read(&a, "discharge.csv"), read(&b, "discharge.csv"));
    assert_eq!(read(&a, "settled_bed.csv"), read(&b, "settled_bed.csv"));
    // Something flowed through the 4 d orifice, and the observables are all there.
    assert!(one["discharged_fraction"] > 0.0, "{one:?}");
    assert_eq!(
        one.keys().cloned().collect::<Vec<_>>(),
        s.instrument.observable_names()
    );
    // Before the run the plan knows the bed and the stages' limits but not the wall time
    // unless it probes; the limits hold what the run took.
    let out = tmp("runner");
    let before = plan::plan(&s, &out, 2, false, &mut |_| {}).unwrap();
    assert!(before.total_wall_s.is_nan() && !before.seeds[0].done);
    assert_eq!(before.cost.spheres as f64, one["particles"]);
    let limit = |name: &str| {
        let st = before.cost.stages.iter().find(|x| x.name == name).unwrap();
        assert!(st.at_most, "{name}");
        st.steps as f64 * before.cost.dt_s
    };
    assert!(limit("settle") >= one["settle_time_s"], "{one:?}");
    assert!(limit("discharge") >= one["discharge_time_s"], "{one:?}");
    let probed = plan::plan(&s, &out, 2, true, &mut |_| {}).unwrap();
    assert!(
        probed.total_wall_s > 0.0 && probed.memory_bytes > 0.0,
        "{probed:?}"
    );
    assert!(probed.source.starts_with("a probe of"), "{}", probed.source);
    // The runner writes observables.json per seed; a rerun finds it.
    let first = runner::run(&s, &out, 2, &|_| {});
    let first = first[0].as_ref().unwrap();
    assert!(!first.resumed);
    assert_eq!(first.observables, one);
    assert!(
        runner::seed_dir(&out, 3)
            .join(runner::OBSERVABLES_FILE)
            .is_file()
    );
    let again = runner::run(&s, &out, 1, &|_| {});
    let again = again[0].as_ref().unwrap();
    assert!(again.resumed);
    assert_eq!(again.observables, one);
    // The finished seed's wall time is the throughput of the next plan on as many threads,
    // and the seed itself costs nothing.
    let after = plan::plan(&s, &out, 2, false, &mut |_| {}).unwrap();
    assert!(
        after.seeds[0].done && after.total_wall_s == 0.0,
        "{after:?}"
    );
    let rate = first.wall_seconds / after.cost.particle_steps();
    assert!(
        (after.s_per_particle_step / rate - 1.0).abs() < 0.01,
        "{} against {rate}",
        after.s_per_particle_step
    );
    assert!(
        after.source.starts_with("the finished seed 3"),
        "{}",
        after.source
    );
}

/// A slot bin (18 × 36 mm floor, 30 mm of 3 mm spheres without cohesion) with a slot narrower
/// than a sphere and one five diameters wide. Through the narrow one nothing can pass, and no
/// sphere is clear of its edges (the `arched` test's condition), so the flow's stop is told
/// from a finished discharge by the column over the opening: the bed stands in it, `blocked`.
/// Through the wide one the bed runs out to its stagnant zones beside the slot and the column
/// is left empty: the flow stops too, but nothing blocks. Measured 2026-12-21: the narrow
/// slot's column holds a solid fraction of 0.599 against the bed's 0.536, nothing discharged;
/// the wide one discharged 92 % (rate 0.96 of Beverloo's slot form), its column empty.
#[test]
fn a_slot_narrower_than_a_sphere_blocks_and_a_wide_one_runs_out_empty() {
    let file = |width: f64| {
        format!(
            r#"
[instrument]
kind = "discharge"
name = "slot"
seeds = [1]

[fidelity]
preset = "quick"

[material]
law = "hertz_mindlin+cdt"

[discharge]
machine = "slot-bin"
fill_height_mm = 30
plane_below_mm = 6
discharge_max_s = 1.5

[discharge.set]
bin_length_mm = 18
bin_width_mm = 36
bin_height_mm = 80
slot_length_mm = 17
slot_width_mm = {width}
open_time_s = 0.1
"#
        )
    };
    let run = |width: f64| {
        let s = parse_instrument_study(&file(width), "slot.toml").unwrap();
        let dir = tmp(&format!("slot-{width}"));
        s.instrument
            .measure(&s.specimen(1, 2), &dir, &mut |_| {})
            .unwrap()
    };
    let narrow = run(2.5);
    let solid = narrow["bulk_density_kg_m3"] / 1540.0;
    assert_eq!(narrow["discharged_fraction"], 0.0, "{narrow:?}");
    assert_eq!(narrow["arched"], 0.0, "{narrow:?}");
    assert_eq!(narrow["blocked"], 1.0, "{narrow:?}");
    assert!(narrow["column_fill"] >= 0.5 * solid, "{narrow:?}");
    let wide = run(15.0);
    assert!(wide["discharged_fraction"] > 0.3, "{wide:?}");
    assert!(wide["discharge_time_s"] < 1.5, "the flow stopped: {wide:?}");
    assert_eq!(wide["blocked"], 0.0, "{wide:?}");
    assert!(wide["column_fill"] < 0.1 * solid, "{wide:?}");
}

/// A flat-bottomed cylindrical bin (60 mm, 20 d; its side wall an exact cylinder, the floor a
/// mesh) with a central 21 mm orifice (7 d), 3 mm soft spheres (E = 2 MPa, μ = 0.5 against
/// each other and 0.4 against the walls, no rolling resistance), from the settled bed of
/// `tests/fixtures/discharge-bin/bed.csv` (5800 spheres, made by `studies run` of the same bin
/// with a generated lattice bed, seed 1; its `settled_bed.csv`). The rate fitted between 20 %
/// and 80 % of the mass discharged in 0.35 s is compared with Beverloo, Leniger & van de Velde
/// (1961), Chem. Eng. Sci. 15, 260–269: W = C ρ_b √g (D₀ − k d)^{5/2}, C = 0.58, k = 1.5,
/// with ρ_b measured in the settled bed's central volume. Tolerance ±15 % (Nedderman 1992 §10
/// gives C = 0.55–0.65 across materials, ±6 % around 0.6; the rest is the scatter of one short
/// discharge). Measured 2026-12-21: W = 50.89 g/s, W_B = 57.68 g/s (ratio 0.882), ρ_b = 908
/// kg/m³, fitted over 0.10-0.28 s, 58 s in release on two loaded cores. One discharge of this
/// bed is chaotic at the 5 % level: the same bed gave ratios of 0.846 and 0.965 with a
/// 64-segment mesh side wall (with and without merging the contacts of a smooth facet join)
/// and 0.833 with the exact wall and no merging; three beds generated from seeds 1-3
/// (`fill_height_mm = 50` in place of `bed`) gave 0.876, 0.873 and 0.927, 0.892 ± 0.030
/// (an effective C of 0.52). The bin is only 2.9 orifice diameters wide (D − D₀ = 13 d) so
/// that it runs in CI.
#[test]
fn a_flat_bin_discharges_at_beverloos_rate() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/discharge-bin");
    let s = load_instrument_study(&dir.join("study.toml")).unwrap();
    let out = tmp("beverloo");
    let start = std::time::Instant::now();
    let r = runner::run(&s, &out, 2, &|_| {});
    let o = &r[0].as_ref().unwrap().observables;
    let wall = start.elapsed().as_secs_f64();
    let (w, wb, rho) = (
        o["discharge_rate_g_s"],
        o["beverloo_rate_g_s"],
        o["bulk_density_kg_m3"],
    );
    println!(
        "W = {w:.2} g/s, Beverloo {wb:.2} g/s, ratio {:.3}, rho_b = {rho:.0} kg/m³, fitted over \
         {:.3}-{:.3} s, {:.0} particles, {wall:.0} s",
        w / wb,
        o["fit_start_s"],
        o["fit_end_s"],
        o["particles"]
    );
    // The record: discharged mass against time, never decreasing, ending at the discharged
    // fraction of the bed's mass.
    let csv = std::fs::read_to_string(runner::seed_dir(&out, 1).join("discharge.csv")).unwrap();
    let rows: Vec<(f64, f64)> = csv
        .lines()
        .skip(1)
        .map(|l| {
            let (t, m) = l.split_once(',').unwrap();
            (t.parse().unwrap(), m.parse().unwrap())
        })
        .collect();
    assert!(rows.len() > 50, "{} rows", rows.len());
    assert!(rows.windows(2).all(|p| p[1].1 >= p[0].1 && p[1].0 > p[0].0));
    // The fitted rate against the record's own mean slope over the fit window (a fit of a
    // steady flow and the chord of its ends agree within a few per cent).
    let at = |t: f64| rows.iter().find(|r| r.0 >= t - 1e-9).unwrap().1;
    let chord = (at(o["fit_end_s"]) - at(o["fit_start_s"])) / (o["fit_end_s"] - o["fit_start_s"]);
    assert!(
        (chord / w - 1.0).abs() < 0.05,
        "chord {chord} g/s, fit {w} g/s"
    );
    // A random loose to poured bed of spheres: solid fraction 0.53-0.64.
    assert!((0.53..0.64).contains(&(rho / 1540.0)), "rho_b = {rho}");
    assert_eq!(o["arched"], 0.0);
    assert!(
        (w / wb - 1.0).abs() < 0.15,
        "W = {w} g/s against Beverloo {wb} g/s"
    );
}
