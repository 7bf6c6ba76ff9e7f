//! Feeder simulations end to end at a reduced quick fidelity: exact mass balance, the feed
//! factor of Eq. 3 equal to the mass flow over the screw speed, volumetric feeding (mass flow
//! growing about in proportion to screw speed, feed factor falling with the fill level), and
//! a cancelled-then-resumed scenario bit-identical to an uninterrupted one on another thread
//! count.

use feedtwin_studies::events::{Command, Controls, Event};
use feedtwin_studies::results::{SummaryFile, files, finished};
use feedtwin_studies::runner::{RunOptions, run_study};
use feedtwin_studies::study::parse_study;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A study of `points` at the quick preset, shortened: a 30 mm barrel so the screws prime in
/// well under a second, and the given fill and feeding time.
fn study(points: &str, fill_pct: f64, feed_s: f64) -> String {
    format!(
        r#"
[study]
name = "t"
[design]
kind = "points"
points = [{points}]
[geometry]
name = "brabender"
[geometry.set]
barrel_length_mm = 30
[fidelity]
preset = "quick"
fill_pct = {fill_pct}
feed_s = {feed_s}
checkpoint_s = 0.1
[outputs]
plots = false
vtk = false
"#
    )
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("feedtwin-feeder-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn run(text: &str, out: &Path, jobs: usize) -> Vec<SummaryFile> {
    let s = parse_study(text, "test.toml").expect("valid study");
    let n = s.scenarios(1).len();
    let (tx, rx) = std::sync::mpsc::channel();
    let opts = RunOptions {
        out_dir: out.to_path_buf(),
        jobs,
        fidelity: None,
    };
    let ok = run_study(&s, &opts, tx, Arc::new(Controls::new(n))).expect("study runs");
    drop(rx);
    assert!(ok, "every scenario finishes");
    s.scenarios(1)
        .iter()
        .map(|sc| finished(&out.join(&sc.name)).expect("summary written"))
        .collect()
}

fn timeseries(dir: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(dir.join(files::TIMESERIES))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect()
}

#[test]
fn mass_balance_is_exact_and_flow_grows_with_screw_speed() {
    let out = out_dir("speed");
    let text = study(
        r#"{ screw_rpm = 96, ratio = 15, material = "free" }, { screw_rpm = 243, ratio = 15, material = "free" }"#,
        1.2,
        0.8,
    );
    let r = run(&text, &out, 2);
    for f in &r {
        let b = f.balance;
        // Every sphere is inside or on the catch scale; the masses are sums of the same
        // per-sphere masses, so they agree to rounding.
        assert_eq!(
            b.spheres_inserted,
            b.spheres_inside + b.spheres_out,
            "{b:?}"
        );
        assert!(
            b.spheres_out > 0,
            "{}: the outlet delivered",
            f.scenario.name
        );
        assert!((b.mass_in_kg - b.mass_inside_kg - b.mass_out_kg).abs() <= 1e-12 * b.mass_in_kg);
        // The run's cost is recorded, the feeding phase apart.
        assert_eq!(f.summary.threads, f.scenario.threads);
        let feed = f.summary.feed_particle_steps_per_s;
        assert!(feed.is_finite() && feed > 0.0, "feeding throughput {feed}");
        // `[outputs] plots = false, vtk = false`: results only.
        let dir = out.join(&f.scenario.name);
        let pngs = std::fs::read_dir(&dir)
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .path()
                    .extension()
                    .is_some_and(|x| x == "png")
            })
            .count();
        assert_eq!(pngs, 0, "no plots in {}", dir.display());
        assert!(!dir.join("vtk").exists(), "no VTK in {}", dir.display());
        // Eq. 3 on every row: g/s over rev/s.
        let rpm = f.scenario.screw_rpm;
        for row in timeseries(&out.join(&f.scenario.name)) {
            let (flow, ff) = (row[2], row[4]);
            let expect = flow * 1000.0 / 3600.0 / (rpm / 60.0);
            assert!(
                (ff - expect).abs() <= 1e-12 * expect.abs().max(1e-300),
                "{row:?}"
            );
        }
    }
    let (slow, fast) = (&r[0].summary, &r[1].summary);
    // Volumetric feeding of a free-flowing powder over filled screws: the mass flow rises with
    // the screw speed about in proportion, flow ∝ rpm^α with α between 0.5 and 1.6 (measured
    // α ≈ 1.5: in a 0.8 s run from first exit the 96 rpm screws are still priming the end of
    // the barrel, so their flow is low); the feed factors agree within a factor of two.
    let ratio = fast.mean_flow_kg_h / slow.mean_flow_kg_h;
    let alpha = ratio.ln() / (243.0f64 / 96.0).ln();
    assert!(
        (0.5..=1.6).contains(&alpha),
        "flow ratio {ratio} (α = {alpha}): {slow:?} {fast:?}"
    );
    let ff = fast.feed_factor_medium_g_rev / slow.feed_factor_medium_g_rev;
    assert!((0.5..=2.0).contains(&ff), "feed-factor ratio {ff}");
    eprintln!(
        "96 rpm: {:.2} kg/h, {:.3} g/rev; 243 rpm: {:.2} kg/h, {:.3} g/rev",
        slow.mean_flow_kg_h,
        slow.feed_factor_medium_g_rev,
        fast.mean_flow_kg_h,
        fast.feed_factor_medium_g_rev
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// Snapshots while feeding fall at the times `vtk_s` chooses: VTK files of the particles and
/// walls, and a bed view coloured by band, front and side, beside those of feed start and end.
#[test]
fn snapshots_fall_at_the_chosen_times() {
    let out = out_dir("snapshots");
    let text = study(
        r#"{ screw_rpm = 243, ratio = 15, material = "free" }"#,
        0.6,
        0.25,
    )
    .replace("checkpoint_s = 0.1", "checkpoint_s = 0.1\nvtk_s = 0.1")
    .replace("plots = false\nvtk = false", "plots = true\nvtk = true");
    let r = run(&text, &out, 2);
    let dir = out.join(&r[0].scenario.name);
    for t in ["t000.100", "t000.200"] {
        for f in [
            format!("bed_{t}.png"),
            format!("vtk/particles_{t}.vtk"),
            format!("vtk/walls_{t}.vtk"),
        ] {
            let p = dir.join(&f);
            let len = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
            assert!(
                len > 1000,
                "{} should hold a snapshot ({len} bytes)",
                p.display()
            );
        }
    }
    for f in ["bed_feed_start.png", "bed_end.png"] {
        assert!(dir.join(f).exists(), "{f}");
    }
    // Only the chosen times: none at 0.3 s, past the 0.25 s of feeding.
    assert!(!dir.join("bed_t000.300.png").exists());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn feed_factor_falls_with_the_fill_level() {
    let point = r#"{ screw_rpm = 243, ratio = 15, material = "free" }"#;
    let (lo_dir, hi_dir) = (out_dir("fill-lo"), out_dir("fill-hi"));
    let lo = &run(&study(point, 0.35, 0.6), &lo_dir, 2)[0].summary;
    let hi = &run(&study(point, 1.2, 0.6), &hi_dir, 2)[0].summary;
    eprintln!(
        "feed factor at 0.35 % fill {:.3} g/rev, at 1.2 % fill {:.3} g/rev",
        lo.feed_factor_medium_g_rev, hi.feed_factor_medium_g_rev
    );
    // The screws are starved at the lower fill (feed-factor decay as the hopper empties).
    assert!(
        lo.feed_factor_medium_g_rev < 0.9 * hi.feed_factor_medium_g_rev,
        "{lo:?} {hi:?}"
    );
    let _ = std::fs::remove_dir_all(&lo_dir);
    let _ = std::fs::remove_dir_all(&hi_dir);
}

#[test]
fn a_cancelled_scenario_resumes_bit_identically_on_another_thread_count() {
    let text = study(
        r#"{ screw_rpm = 243, ratio = 3, material = "intermediate" }"#,
        0.3,
        0.3,
    );
    let whole = out_dir("whole");
    run(&text, &whole, 2);
    // The same scenario on one thread, cancelled after 10 samples of feeding, then rerun.
    let parts = out_dir("parts");
    let s = parse_study(&text, "test.toml").unwrap();
    let controls = Arc::new(Controls::new(1));
    let (tx, rx) = std::sync::mpsc::channel();
    let opts = RunOptions {
        out_dir: parts.clone(),
        jobs: 1,
        fidelity: None,
    };
    let watcher = {
        let controls = controls.clone();
        std::thread::spawn(move || {
            let mut samples = 0;
            for ev in rx {
                if let Event::Sample { .. } = ev {
                    samples += 1;
                    if samples == 10 {
                        controls.set(0, Command::Cancel);
                    }
                }
            }
            samples
        })
    };
    let ok = run_study(&s, &opts, tx, controls).unwrap();
    assert!(!ok, "the cancelled scenario is not finished");
    assert!(watcher.join().unwrap() >= 10);
    let name = &s.scenarios(1)[0].name;
    assert!(
        parts.join(name).join(files::CHECKPOINT).exists(),
        "checkpoint kept"
    );
    assert!(
        !parts.join(name).join(files::SUMMARY).exists(),
        "no summary of an unfinished run"
    );
    run(&text, &parts, 1);
    let a = std::fs::read(whole.join(name).join(files::TIMESERIES)).unwrap();
    let b = std::fs::read(parts.join(name).join(files::TIMESERIES)).unwrap();
    assert_eq!(
        a, b,
        "resumed time series equals the uninterrupted one byte for byte"
    );
    let a = std::fs::read(whole.join(name).join(files::EXITS)).unwrap();
    let b = std::fs::read(parts.join(name).join(files::EXITS)).unwrap();
    assert_eq!(a, b);
    assert!(
        !parts.join(name).join(files::CHECKPOINT).exists(),
        "checkpoint removed when done"
    );
    // A finished scenario is reused by the engine that made it, and run again by another
    // (a result stored before a change to the engine or the meshes must not stand for it).
    let reused = |dir: &Path| {
        let (tx, rx) = std::sync::mpsc::channel();
        let opts = RunOptions {
            out_dir: dir.to_path_buf(),
            jobs: 1,
            fidelity: None,
        };
        assert!(run_study(&s, &opts, tx, Arc::new(Controls::new(1))).unwrap());
        rx.iter()
            .find_map(|ev| match ev {
                Event::ScenarioFinished { resumed, .. } => Some(resumed),
                _ => None,
            })
            .expect("the scenario finishes")
    };
    assert!(reused(&parts), "same engine: the stored result is taken");
    let summary = parts.join(name).join(files::SUMMARY);
    let mut f = finished(&parts.join(name)).unwrap();
    assert!(f.engine.starts_with("trajectory v"), "{}", f.engine);
    f.engine = "trajectory v0 machine 0".into();
    std::fs::write(&summary, serde_json::to_string(&f).unwrap()).unwrap();
    assert!(!reused(&parts), "another engine: the scenario runs again");
    assert_eq!(
        std::fs::read(whole.join(name).join(files::TIMESERIES)).unwrap(),
        std::fs::read(parts.join(name).join(files::TIMESERIES)).unwrap()
    );
    let _ = std::fs::remove_dir_all(&whole);
    let _ = std::fs::remove_dir_all(&parts);
}
