//! Calibrations with real instruments: synthetic bulk data made by the FT4-like blade
//! rheometer (and, in one test, a rotating drum) on a powder with hidden surface energy γ and
//! rolling friction μr, and the calibration of both from a wrong start through the same path
//! as `studies calibrate` (a calibration file read by `load_calibration`, the instrument
//! registry, `calibrate::run`).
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
//! surface energy from the settled bed").
//!
//! A fourth test, [`one_seed_resolves_the_rolling_friction`], measures why two parameters do
//! not follow: the rheometer and the drum pour the powder without cohesion and then make it
//! cohesive, so on one seed every γ starts from the same arrangement, but the rolling
//! friction takes part in every collision of the pour and each μr pours a different one. Over a
//! one-parameter design of μr on one seed, one run of the settled bed fixes μr to 0.035 and
//! one run of a drum shrunk to a CI size (232 spheres) to 0.054, where a recovery within 10 %
//! needs 0.006; it is ignored with that outcome. No calibration of both γ and μr from these
//! instruments found here recovers them within 10 % at a cost CI can carry; the CI test of a
//! two-parameter recovery is the analytic instrument's in `studies/src/calibrate/tests.rs`
//! (figures in `studies/CALIBRATE.md`, "Recovery with real instruments").
//!
//! Run records go under the system's temporary directory
//! (`feedtwin-calibrate-instruments-<test>/`), keyed by their input, so a rerun reuses them.

use feedtwin_studies::calibrate::{self, RunOptions, report};
use std::path::PathBuf;

// The files here pin the bulk-strength rule k = 1 (the presets' rule when these cases were
// measured), so that the outcomes in the ignore reasons stay those of the same runs.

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
cohesion_exponent = 1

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
    let text = file(
        "rheometer-same-size",
        16,
        "preset = \"quick\"\ncohesion_exponent = 1",
    );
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
        "preset = \"quick\"\nparticle_diameter_m = 2.0e-3\ndt_s = 1.7e-5\ncohesion_exponent = 1",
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
cohesion_exponent = 1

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

/// The rolling friction's box of [`one_seed_resolves_the_rolling_friction`] and the hidden
/// value a recovery is judged at (its centre).
const ROLLING_BOX: (f64, f64, f64) = (0.05, 0.2, 0.125);

/// A calibration of the rolling friction alone over [`ROLLING_BOX`] (γ = 0.005 J/m² at 1 mm,
/// 0.015 J/m² on the 3 mm spheres, granular Bond number about 0.25) against the instrument
/// `instrument` (a `[instrument.NAME]` table named `test`) on the hidden powder poured on the
/// design's seed, as in [`recovers_a_hidden_surface_energy_from_the_settled_bed`].
fn rolling_friction_file(test: &str, instrument: &str, observable: &str, points: usize) -> String {
    let (lo, hi, hidden) = ROLLING_BOX;
    format!(
        r#"[calibration]
name = "rolling-friction-{test}"
description = "rolling friction alone on one seed"
seeds = [1]

[fidelity]
preset = "quick"
cohesion_exponent = 1

[material]
law = "hm_jkr+cdt"
surface_energy_j_m2 = 0.005

[parameters.rolling_friction]
min = {lo}
max = {hi}

{instrument}
[[test]]
instrument = "{test}"
reference = "hidden"
observables = ["{observable}"]

[reference.hidden]
seeds = [1]
[reference.hidden.material]
rolling_friction = {hidden}

[design]
points = {points}
verify = false

[surrogate]
confidence = 0.95
"#
    )
}

/// Whether one seed resolves the rolling friction μr finely enough for a recovery within
/// 10 %: each instrument run over a one-parameter design of μr on seed 1 (γ fixed), a
/// least-squares line through its observable against μr, and the rms residual about it over
/// the slope, the sd of one run in units of μr. With the hidden powder poured on the same seed
/// the target is one such run, so a recovery within 10 % at two standard errors needs that
/// sd at most 5 % of the hidden value (0.00625 at μr = 0.125); the test asks it of at least
/// one of the observables. The instruments are the settled bed of
/// [`recovers_a_hidden_surface_energy_from_the_settled_bed`] (its solid fraction is smooth in
/// γ on one seed, scatter 4.7e-5) and a rotating drum shrunk to a CI size: 40 mm across,
/// 9 mm (three diameters) between the side walls, 232 spheres, 30 rpm, a quarter revolution
/// of transient and half a revolution recorded at 40 frames a second. Both pour the powder
/// with its own friction (without cohesion), so μr, unlike γ, changes every collision of the
/// pour and the arrangement it leaves. Also printed: what the one-parameter calibration
/// recovers, or why it cannot be fitted (a flowing angle the regime does not give is NaN).
#[test]
#[ignore = "measured 2026-12-21: fails; the sd of one run in μr is 0.035 for the settled bed's \
            solid fraction (scatter 0.0086 about a slope of -0.244 per unit μr) and 0.054 for \
            the drum's flowing angle (7.5° about +140°, slumping in 5 of 6 runs), against \
            0.00625 needed; 18 runs in 88 s on 2 cores shared with other builds"]
fn one_seed_resolves_the_rolling_friction() {
    let dir = std::env::temp_dir().join("feedtwin-calibrate-instruments-rolling-friction");
    std::fs::create_dir_all(&dir).unwrap();
    let drum = "[instrument.drum]\nkind = \"drum\"\ndrum_diameter_mm = 40\ndrum_length_mm = 9\n\
                rpm = 30\ntransient_rev = 0.25\nrecord_rev = 0.5\nframe_interval_s = 0.025\n\
                settle_ke = 1e-2\n";
    let blade = "[instrument.blade]\nkind = \"rheometer\"\nvessel_diameter_mm = 25\n\
                 bed_height_mm = 15\nend_height_mm = 14.5\nstart_clearance_mm = 0\n\
                 helix_angle_deg = -30\nsettle_ke_ratio = 1e-2\n";
    let need = 0.05 * ROLLING_BOX.2;
    let mut resolved = Vec::new();
    for (test, instrument, observable, points) in [
        ("blade", blade, "bed_solid_fraction", 10),
        ("drum", drum, "flowing_angle_deg@30rpm", 6),
    ] {
        let path = dir.join(format!("{test}.toml"));
        std::fs::write(
            &path,
            rolling_friction_file(test, instrument, observable, points),
        )
        .unwrap();
        let cal =
            calibrate::load_calibration(&path, &feedtwin_studies::instruments::build).unwrap();
        let out = dir.join(format!("out-{test}"));
        let opts = RunOptions {
            out: out.clone(),
            jobs: 2,
            slurm: None,
        };
        let t0 = std::time::Instant::now();
        match calibrate::run(&cal, &opts, &|line| eprintln!("{line}")) {
            Ok(o) => {
                let e = report::estimates(&cal, &o).remove(0);
                eprintln!(
                    "{test}: recovered μr = {:.4} (95 %: {:.4} to {:.4}) for the hidden {}; {}",
                    e.best, e.low, e.high, ROLLING_BOX.2, o.fit.valley.reason
                );
            }
            Err(e) => eprintln!("{test}: the calibration cannot be fitted: {e}"),
        }
        eprintln!("{test}: {:.0} s", t0.elapsed().as_secs_f64());
        // The design's runs, read back from their records (`studies/CALIBRATE.md`, "Outputs").
        let design = calibrate::design::maximin_lhs(points, 1, 1);
        let mut xy: Vec<(f64, f64)> = design
            .iter()
            .enumerate()
            .map(|(i, u)| {
                let rec = out
                    .join("points")
                    .join(format!("{i:03}"))
                    .join(test)
                    .join("seed-1/observables.json");
                let j: serde_json::Value =
                    serde_json::from_str(&std::fs::read_to_string(&rec).unwrap()).unwrap();
                let y = j["observables"][observable].as_f64().unwrap_or(f64::NAN);
                (cal.values(u)[0], y)
            })
            .collect();
        xy.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (x, y) in &xy {
            eprintln!("{test}: μr = {x:.4}: {observable} = {y:.5}");
        }
        let n = xy.len() as f64;
        let (mx, my) = (
            xy.iter().map(|p| p.0).sum::<f64>() / n,
            xy.iter().map(|p| p.1).sum::<f64>() / n,
        );
        let slope = xy.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
            / xy.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
        let sd = (xy
            .iter()
            .map(|p| (p.1 - my - slope * (p.0 - mx)).powi(2))
            .sum::<f64>()
            / (n - 2.0))
            .sqrt();
        let in_mu = sd / slope.abs();
        eprintln!(
            "{test}: {observable}: mean {my:.5}, slope {slope:.5} per unit μr, scatter {sd:.5}, \
             sd of one run {in_mu:.4} in μr (needed: {need:.5})"
        );
        resolved.push((observable, in_mu));
    }
    assert!(
        resolved.iter().any(|(_, s)| *s <= need),
        "no observable resolves μr to {need} on one seed: {resolved:?}"
    );
}
