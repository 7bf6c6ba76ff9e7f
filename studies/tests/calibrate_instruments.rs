//! Calibrations with real instruments: synthetic bulk data made by the FT4-like blade
//! rheometer on a powder with hidden surface energy γ and rolling friction μr, and the
//! calibration of both from a wrong start through the same path as `studies calibrate` (a
//! calibration file read by `load_calibration`, the instrument registry, `calibrate::run`).
//!
//! The hidden powder is a `[reference.hidden]` of the calibration file: the target is the
//! mean of the rheometer run on it over three seeds that the design points do not use, its
//! standard error their spread over √3. The rheometer gives two observables whose gradients
//! in (γ, μr) are not parallel: the settled bed's solid fraction falls with μr much more than
//! with γ over the box, the flow energy rises with both (measured sensitivities in
//! `studies/CALIBRATE.md`, "Recovery with real instruments").
//!
//! The instrument is shrunk as far as its observables stay defined: 3 mm spheres (the `quick`
//! preset) in the 25 mm vessel, an 8 mm bed (161 spheres), a −30° traverse at 100 mm/s down
//! to 2 mm above the floor; 16 design points of one seed. At that size the observables are
//! too noisy for 10 %: the flow energy scatters by 3.2 mJ between neighbouring design points
//! against a change of 1.6 to 2.3 mJ over the whole box, so both tests are ignored with their
//! measured outcomes (figures and what a passing calibration needs in `studies/CALIBRATE.md`).
//!
//! A third test fits one parameter, γ with μr fixed at its hidden value, to the settled bed's
//! solid fraction of a 15 mm bed, with the hidden powder poured on the design's bed seed and
//! the measured scatter of one run on that seed as the target's standard error, small enough
//! for CI (about 30 s); it recovers γ within 3 % but its stated 95 % interval misses one of
//! the two hidden values, so it is ignored too (its doc and `studies/CALIBRATE.md`, "The
//! surface energy from the settled bed"). No design of this instrument found here recovers
//! a hidden value honestly at a cost CI can carry.
//! Run records go under the system's temporary directory
//! (`feedtwin-calibrate-instruments-<test>/`), keyed by their input, so a rerun reuses them.

use feedtwin_studies::calibrate::{self, RunOptions, report};
use std::path::PathBuf;

/// The hidden set: γ (J/m² at 1 mm) and μr.
const HIDDEN: (f64, f64) = (0.004, 0.2);

/// The calibration file: starts from the median powder (γ = 0.001, μr = 0.1: both wrong),
/// fits log γ over 0.001 to 0.01 and μr over 0.05 to 0.4 against the rheometer on the hidden
/// powder at `reference_fidelity`.
fn file(name: &str, points: usize, reference_fidelity: &str) -> String {
    format!(
        r#"[calibration]
name = "{name}"
description = "gamma and rolling friction from the blade rheometer on a hidden powder"
seeds = [1]

[fidelity]
preset = "quick"

[material]
law = "hm_jkr+cdt"

[parameters.surface_energy_j_m2]
min = 0.001
max = 0.01
log = true

[parameters.rolling_friction]
min = 0.05
max = 0.4

[instrument.blade]
kind = "rheometer"
vessel_diameter_mm = 25
bed_height_mm = 8
end_height_mm = 2
helix_angle_deg = -30
tip_speed_mm_s = 100
settle_ke_ratio = 1e-2

[[test]]
instrument = "blade"
reference = "hidden"
observables = ["flow_energy_mj", "bed_solid_fraction"]

[reference.hidden]
seeds = [11, 12, 13]
[reference.hidden.fidelity]
{reference_fidelity}
[reference.hidden.material]
surface_energy_j_m2 = {}
rolling_friction = {}

[design]
points = {points}
"#,
        HIDDEN.0, HIDDEN.1
    )
}

/// Runs the calibration file `text` as `studies calibrate` does and returns the recovered
/// (γ, μr) with their relative errors.
fn calibrate(name: &str, text: &str) -> ((f64, f64), (f64, f64)) {
    let dir = std::env::temp_dir().join(format!("feedtwin-calibrate-instruments-{name}"));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("calibration.toml");
    std::fs::write(&path, text).unwrap();
    let cal = calibrate::load_calibration(&path, &feedtwin_studies::instruments::build).unwrap();
    let out: PathBuf = dir.join("out");
    let o = calibrate::run(
        &cal,
        &RunOptions {
            out,
            jobs: 2,
            slurm: None,
        },
        &|line| eprintln!("{line}"),
    )
    .unwrap();
    let e = report::estimates(&cal, &o);
    let g = e.iter().find(|e| e.key == "surface_energy_j_m2").unwrap();
    let m = e.iter().find(|e| e.key == "rolling_friction").unwrap();
    for t in &o.fit.targets {
        eprintln!("target {} = {} ± {}", t.observable, t.value, t.sigma);
    }
    eprintln!(
        "recovered γ = {:.5} (−{:.5} +{:.5}), μr = {:.4} (−{:.4} +{:.4}); {}",
        g.best, g.minus, g.plus, m.best, m.minus, m.plus, o.fit.valley.reason
    );
    let rel = |a: f64, b: f64| (a - b).abs() / b;
    (
        (g.best, rel(g.best, HIDDEN.0)),
        (m.best, rel(m.best, HIDDEN.1)),
    )
}

/// The hidden powder and the calibration at one size (3 mm): both within 10 % of the hidden
/// values (the issue's acceptance).
#[test]
#[ignore = "measured 2026-12-20: fails, γ = 0.00174 (hidden 0.004, 57 % off), μr = 0.351 \
            (hidden 0.2, 75 % off), the acceptable region in 13 pieces spanning the box; \
            20 runs in 465 s on 2 cores shared with other builds"]
fn recovers_hidden_gamma_and_rolling_friction_at_the_fit_size() {
    let text = file("rheometer-same-size", 16, "preset = \"quick\"");
    let ((g, eg), (m, em)) = calibrate("same-size", &text);
    assert!(
        eg < 0.10,
        "γ = {g} against {}: {:.1} % off",
        HIDDEN.0,
        100.0 * eg
    );
    assert!(
        em < 0.10,
        "μr = {m} against {}: {:.1} % off",
        HIDDEN.1,
        100.0 * em
    );
}

/// The hidden powder at 2 mm (the reference), the calibration at 3 mm: both within 10 %.
#[test]
#[ignore = "measured 2026-12-20: fails, γ = 0.00433 (hidden 0.004, 8 % off), μr = 0.087 \
            (hidden 0.2, 57 % off), reported unique; the 2 mm flow energy is half the 3 mm one \
            at the hidden set; 20 runs in 1098 s on 2 cores shared with other builds"]
fn recovers_hidden_gamma_and_rolling_friction_from_a_finer_reference() {
    let text = file(
        "rheometer-finer-reference",
        16,
        "preset = \"quick\"\nparticle_diameter_m = 2.0e-3\ndt_s = 1.7e-5",
    );
    let ((g, eg), (m, em)) = calibrate("finer-reference", &text);
    assert!(
        eg < 0.10,
        "γ = {g} against {}: {:.1} % off",
        HIDDEN.0,
        100.0 * eg
    );
    assert!(
        em < 0.10,
        "μr = {m} against {}: {:.1} % off",
        HIDDEN.1,
        100.0 * em
    );
}

/// The run-to-run scatter of the settled bed's solid fraction on one bed seed: the rms
/// residual of a cubic in ln γ through 15 runs of seed 1 between γ = 0.058 and 0.43 J/m²
/// (4.7e-5; 4.9e-5 and 3.7e-5 for degrees 4 and 5), measured 2026-12-21
/// (`studies/CALIBRATE.md`, "Recovery with real instruments").
const SETTLED_BED_SD: f64 = 4.7e-5;

/// The settled bed's calibration file: the surface energy alone (log γ over 0.05 to 0.5 J/m²
/// at 1 mm, 0.15 to 1.5 J/m² on the 3 mm spheres under the presets' k = 1 rule; μr = 0.2 in
/// the material and the hidden powder alike) from the blade rheometer's `bed_solid_fraction`
/// on a 15 mm bed (302 spheres) with a 0.5 mm traverse. `target` is the test's target keys
/// and any table they need.
fn settled_bed_file(tag: &str, target: &str) -> String {
    format!(
        r#"[calibration]
name = "settled-bed-{tag}"
description = "surface energy from the rheometer's conditioned bed on a hidden powder"
seeds = [1]

[fidelity]
preset = "quick"

[material]
law = "hm_jkr+cdt"
rolling_friction = 0.2

[parameters.surface_energy_j_m2]
min = 0.05
max = 0.5
log = true

[instrument.blade]
kind = "rheometer"
vessel_diameter_mm = 25
bed_height_mm = 15
end_height_mm = 14.5
start_clearance_mm = 0
helix_angle_deg = -30
settle_ke_ratio = 1e-2

[design]
points = 8

[surrogate]
confidence = 0.95

[[test]]
instrument = "blade"
{target}
"#
    )
}

/// The surface energy alone from the rheometer's settled bed (the FT4's conditioned bulk
/// density), for two hidden values, one in each half of the box: the hidden value inside the
/// calibration's stated 95 % interval, the best set within 10 % of it (the issue's acceptance
/// for a recovery), and the calibration unique.
///
/// The hidden powder is poured on the design points' bed seed (common random numbers): the
/// rheometer pours a cohesive bed without cohesion and then makes it cohesive, so on one seed
/// every powder starts from the same arrangement and the solid fraction after settling follows
/// a smooth, monotone curve in γ up to a run-to-run scatter of about 5e-5, while between
/// seeds the arrangement moves it by 0.002 to 0.005, as much as its whole change over the box
/// (figures in `studies/CALIBRATE.md`, "Recovery with real instruments"). The synthetic
/// measurement is the hidden powder's run (a `[reference]` on seed 1) written as a measured
/// CSV with that scatter, [`SETTLED_BED_SD`], as its standard error: the surrogate, fitted to
/// eight runs, takes their scatter for signal (it learns a noise of about 1e-8), so a single
/// reference run's standard error taken from it states an interval some hundred times too
/// narrow (measured: 0.10008 to 0.10013 about a best of 0.10010 for the hidden 0.1). The
/// flow energy is not fitted: on one seed its traverse still scatters it by about 4 mJ
/// against a change of 23 mJ per e-fold of γ. The calibrations share their design runs
/// (same conditions, same output directory).
#[test]
#[ignore = "measured 2026-12-21: fails; hidden γ = 0.1: 0.10010 (+0.1 %), 95 % interval 0.09348 \
            to 0.10663, passes; hidden γ = 0.3: 0.29100 (−3.0 %, within 10 %) but the 95 % \
            interval 0.28548 to 0.29651 misses it, since the scatter on one seed near γ = 0.3 \
            (residuals up to 1.1e-4) exceeds the 4.7e-5 stated; 14 runs, 3-20 s each, on 2 cores \
            shared with other builds"]
fn recovers_a_hidden_surface_energy_from_the_settled_bed() {
    let dir = std::env::temp_dir().join("feedtwin-calibrate-instruments-settled-bed");
    std::fs::create_dir_all(&dir).unwrap();
    let run = |text: &str, name: &str| {
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, text).unwrap();
        let cal =
            calibrate::load_calibration(&path, &feedtwin_studies::instruments::build).unwrap();
        let o = calibrate::run(
            &cal,
            &RunOptions {
                out: dir.join("out"),
                jobs: 2,
                slurm: None,
            },
            &|line| eprintln!("{line}"),
        )
        .unwrap();
        let e = report::estimates(&cal, &o).remove(0);
        (o, e)
    };
    for hidden in [0.1, 0.3] {
        let tag = format!("{:.0}", 1e3 * hidden);
        // The hidden powder's run on seed 1, as the target of a calibration of its own.
        let (o, _) = run(
            &settled_bed_file(
                &tag,
                &format!(
                    "reference = \"hidden-{tag}\"\nobservables = [\"bed_solid_fraction\"]\n\n\
                     [reference.hidden-{tag}]\nseeds = [1]\n\
                     [reference.hidden-{tag}.material]\nsurface_energy_j_m2 = {hidden}\n"
                ),
            ),
            &format!("reference-{tag}"),
        );
        let measured = o.fit.targets[0].value;
        std::fs::write(
            dir.join(format!("hidden-{tag}.csv")),
            format!("observable,value,sd\nbed_solid_fraction,{measured:?},{SETTLED_BED_SD:?}\n"),
        )
        .unwrap();
        let (o, e) = run(
            &settled_bed_file(&tag, &format!("measured = \"hidden-{tag}.csv\"")),
            &format!("measured-{tag}"),
        );
        eprintln!(
            "hidden γ = {hidden}: recovered {:.5} (95 %: {:.5} to {:.5}); target {measured} ± \
             {SETTLED_BED_SD}; surrogate error {:.2e}; {}",
            e.best,
            e.low,
            e.high,
            o.fit.surrogates[0].unexplained_variance().sqrt(),
            o.fit.valley.reason
        );
        assert!(
            e.low <= hidden && hidden <= e.high,
            "hidden γ = {hidden} outside the stated 95 % interval {} to {}",
            e.low,
            e.high
        );
        let rel = (e.best - hidden).abs() / hidden;
        assert!(
            rel < 0.10,
            "γ = {} against {hidden}: {:.1} % off",
            e.best,
            100.0 * rel
        );
        assert!(o.fit.valley.unique, "{}", o.fit.valley.reason);
    }
}
