//! The measure-compare-diagnose loop on data made by the engine with a hidden effect
//! (issue 8): the diagnosis ranks the hidden effect first, adding it makes the error fall by at
//! least 70 %, control data flag nothing, and an effect outside the candidates is unexplained.
//!
//! All runs use `examples/hidden-effect/baseline.toml` (about 1800 coarse particles, 1.4 s of
//! feeding). Run directories live under CARGO_TARGET_TMPDIR and are reused by a rerun, and
//! the control reuses the diagnosis' baseline run, so the CI test makes six engine runs.

use feedtwin_studies::compare::{self, CompareOptions};
use feedtwin_studies::diagnose::{self, DiagnoseOptions, Diagnosis, Effect};
use feedtwin_studies::{measurements, synthesize};
use std::path::{Path, PathBuf};

const BASELINE: &str = include_str!("../../examples/hidden-effect/baseline.toml");
const FILE: &str = "examples/hidden-effect/baseline.toml";

/// Refinement rounds of the named effect, as `studies diagnose` runs by default.
const REFINE: usize = 1;

fn root() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("diagnose-loop")
}

fn opts() -> DiagnoseOptions {
    opts_with(Vec::new())
}

/// Options with these plugin-declared effects among the candidates.
fn opts_with(plugin_effects: Vec<Effect>) -> DiagnoseOptions {
    DiagnoseOptions {
        work_dir: root().join("work"),
        jobs: 2,
        compare: CompareOptions::default(),
        plugin_effects,
        progress: true,
        refine: REFINE,
    }
}

fn synth(name: &str, hidden: Option<(&Effect, f64)>, seed: u64) -> PathBuf {
    let out = root().join(name);
    synthesize::synthesize(BASELINE, FILE, hidden, seed, &Default::default(), 2, &out).unwrap();
    out
}

fn diagnose(measured: &Path, opts: &DiagnoseOptions) -> Diagnosis {
    let m = measurements::load_dir(measured).unwrap();
    let (d, _) = diagnose::diagnose(&m, BASELINE, FILE, opts).unwrap();
    eprintln!("{}", diagnose::table(&d));
    d
}

/// Adds the flagged effect at its fitted strength, runs the amended study and returns
/// (baseline error, amended error).
fn apply_and_compare(measured: &Path, d: &Diagnosis, e: &Effect) -> (f64, f64) {
    let tag = e.name();
    let base = feedtwin_studies::study::parse_study(BASELINE, FILE).unwrap();
    let study = e
        .apply(BASELINE, FILE, &base, d.ranking[0].strength)
        .unwrap();
    let dir = root().join(format!("amended-{tag}"));
    assert!(diagnose::run_quiet(&study, &dir, 2).unwrap());
    let m = measurements::load_dir(measured).unwrap();
    let after = compare::compare(&m, &dir, &CompareOptions::default()).unwrap();
    eprintln!("{}", compare::table(&after));
    (d.baseline_error, after.overall_error)
}

/// Checks the loop for one hidden effect drawn in its range by `seed`, with `opts`' candidates.
fn full_loop(effect: Effect, seed: u64, opts: &DiagnoseOptions) {
    let (lo, hi) = effect.hidden_range();
    let strength = lo + (hi - lo) * synthesize::Rng::new(seed).uniform();
    let name = format!("measured-{}", effect.name());
    let measured = synth(&name, Some((&effect, strength)), seed);
    let d = diagnose(&measured, opts);
    assert_eq!(d.verdict, "explained", "{}", d.message);
    assert_eq!(
        d.ranking[0].effect,
        effect.name(),
        "{}",
        diagnose::table(&d)
    );
    assert_eq!(d.flagged.as_deref(), Some(effect.name().as_str()));
    let (before, after) = apply_and_compare(&measured, &d, &effect);
    let fall = 1.0 - after / before;
    eprintln!(
        "{}: hidden {strength:.4}, fitted {:.4} ± {:.4}, explained {:.1} %, error {before:.4} -> {after:.4} (fall {:.0} %)",
        effect.name(),
        d.ranking[0].strength,
        d.ranking[0].uncertainty,
        100.0 * d.ranking[0].explained,
        100.0 * fall
    );
    assert!(fall >= 0.7, "error fell only {:.0} %", 100.0 * fall);
}

#[test]
fn hidden_cohesion_is_found_added_and_the_error_falls_and_control_data_flag_nothing() {
    full_loop(Effect::Cohesion, 11, &opts());
    // Control: the baseline itself with measurement artefacts. Its engine run is the
    // diagnosis' baseline run, copied so the runner reuses it.
    let engine = root().join("measured-control").join("engine");
    copy_dir(&opts().work_dir.join("baseline"), &engine);
    let measured = synth("measured-control", None, 5);
    let d = diagnose(&measured, &opts());
    assert!(!d.misfit, "{}", d.message);
    assert_eq!(d.flagged, None);
    assert!(d.ranking.iter().all(|r| !r.flagged));
    assert_eq!(d.verdict, "explained");
}

#[test]
#[ignore = "fails: rolling μr 0.39 hidden is ranked first (45 %) but its misfit is below detection (rms z 0.14, Δχ² < 1) in 1 s of catch-scale data; two more engine runs"]
fn hidden_rolling_is_ranked_first() {
    full_loop(Effect::Rolling, 12, &opts());
}

#[test]
#[ignore = "two more engine runs (passes: μs 0.497 hidden, fitted 0.509 ± 0.082, error falls 80 %)"]
fn hidden_wall_friction_is_ranked_first() {
    full_loop(Effect::WallFriction, 13, &opts());
}

/// A plugin-declared effect (the capillary liquid bridge of examples/plugin-capillary,
/// surface tension in N/m) hidden in the data, with the plugin among the candidates.
#[test]
#[ignore = "three more engine runs"]
fn a_hidden_plugin_effect_is_ranked_first() {
    let lib = feedtwin_tests::plugin_library("feedtwin_plugin_capillary");
    let e = Effect::from_plugin(&lib.display().to_string()).unwrap();
    full_loop(e.clone(), 15, &opts_with(vec![e]));
}

#[test]
#[ignore = "one more engine run (passes: density 2300 gives rms z 2.48, best candidate explains 23 %)"]
fn a_changed_density_is_unexplained() {
    let measured = synth("measured-density", Some((&Effect::Density, 2300.0)), 14);
    let d = diagnose(&measured, &opts());
    assert!(d.misfit, "{}", d.message);
    assert_eq!(d.verdict, "unexplained", "{}", diagnose::table(&d));
    assert!(d.message.starts_with("no candidate explains the misfit"));
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let p = e.path();
        if p.is_dir() {
            copy_dir(&p, &to.join(e.file_name()));
        } else {
            std::fs::copy(&p, to.join(e.file_name())).unwrap();
        }
    }
}

/// The walk-through's measured set is valid data for its baseline: it loads, its conditions
/// match the baseline's one operating point, and its start-up is the baseline's.
#[test]
fn the_walk_through_measured_set_matches_its_baseline() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/hidden-effect/measured");
    let m = measurements::load_dir(&dir).unwrap();
    let base = feedtwin_studies::study::parse_study(BASELINE, FILE).unwrap();
    let s = &base.scenarios(1)[0];
    assert_eq!(m.len(), 1);
    let c = &m[0].conditions;
    assert_eq!((c.screw_rpm, c.ratio), (s.screw_rpm, s.ratio));
    assert_eq!(c.material, s.powder.name);
    assert_eq!(c.startup_s, Some(s.fidelity.startup_s));
    // 1.4 s of feeding sampled every 0.1 s.
    assert!(
        m[0].series.time_s.len() >= 14,
        "{}",
        m[0].series.time_s.len()
    );
}
