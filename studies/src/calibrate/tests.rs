//! Calibrations end to end with a mock instrument whose observables are smooth analytic
//! functions of the surface energy γ and the rolling friction μr plus seeded noise.

use super::*;
use crate::Located;
use crate::study::checks::did_you_mean;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The mock bulk test. Its cohesion enters through the surface energy that keeps the bed's
/// cohesive strength, γ · cohesion_scale / (d / 1 mm) (equal to γ under the bulk-strength rule
/// k = 1, which the calibration files here set), so a reference at a finer size and the fit
/// size agree at the same γ, as that rule intends for real beds:
///
/// angle_deg = 25 + 40 μr + 20 √γ, energy_mj = 10 + 30 γ − 8 μr + 4 μr², each plus normal
/// noise of sd `noise` seeded by the specimen. Above `fails_above` in γ its "bed does not
/// settle": the run fails as a real instrument's does.
struct Mock {
    noise: f64,
    fails_above: f64,
    calls: Arc<AtomicUsize>,
}

impl Mock {
    fn exact(gamma: f64, mu_r: f64) -> (f64, f64) {
        (
            25.0 + 40.0 * mu_r + 20.0 * gamma.sqrt(),
            10.0 + 30.0 * gamma - 8.0 * mu_r + 4.0 * mu_r * mu_r,
        )
    }
}

impl Instrument for Mock {
    fn kind(&self) -> &'static str {
        "mock"
    }
    fn observable_names(&self) -> Vec<String> {
        vec!["angle_deg".into(), "energy_mj".into()]
    }
    fn cost(&self, s: &Specimen) -> crate::Result<crate::instruments::RunCost> {
        Ok(crate::instruments::RunCost {
            spheres: 1,
            dt_s: s.particles.dt_s,
            stages: vec![crate::instruments::Stage::new("formula", 1, false)],
        })
    }
    fn probe_bed(&self, _: &Specimen) -> crate::Result<feedtwin_core::Simulation> {
        Err(crate::Error::Conditions("the mock has no engine".into()))
    }
    fn measure(
        &self,
        s: &Specimen,
        _out: &Path,
        progress: &mut dyn FnMut(f64),
    ) -> crate::Result<Observables> {
        self.calls.fetch_add(1, Ordering::SeqCst);
        let d = s.particles.particle_diameter_m / Fidelity::REFERENCE_DIAMETER_M;
        let gamma = s.powder.particle.surface_energy_j_m2 * s.particles.cohesion_scale() / d;
        let mu_r = s.powder.particle.rolling_friction;
        let mut rng = feedtwin_core::rng::SplitMix64::new(
            s.seed ^ gamma.to_bits() ^ mu_r.to_bits().rotate_left(17),
        );
        let mut normal = || {
            let (a, b) = (rng.uniform().max(1e-300), rng.uniform());
            (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
        };
        if gamma > self.fails_above {
            return Err(crate::Error::Conditions(format!(
                "the bed did not settle (γ {gamma:.3} above {})",
                self.fails_above
            )));
        }
        let (a, e) = Self::exact(gamma, mu_r);
        progress(1.0);
        Ok(Observables::from([
            ("angle_deg".to_string(), a + self.noise * normal()),
            ("energy_mj".to_string(), e + self.noise * normal()),
        ]))
    }
}

/// The registry of the tests: `mock` with its `noise` key.
fn registry(
    calls: Arc<AtomicUsize>,
) -> impl Fn(&Ctx, &str, &toml::Table, &str) -> crate::Result<Box<dyn Instrument>> {
    move |ctx, kind, keys, table| {
        if kind != "mock" {
            return crate::instruments::build(ctx, kind, keys, table);
        }
        let (mut noise, mut fails_above) = (0.0, f64::INFINITY);
        for (k, v) in keys {
            match k.as_str() {
                "noise" => noise = v.as_float().unwrap_or(0.0),
                "fails_above" => fails_above = v.as_float().unwrap_or(f64::INFINITY),
                _ => {
                    let hint = did_you_mean(k, ["noise", "fails_above", "kind"]);
                    return Err(ctx.err(table, k, format!("unknown key `{k}` in [{table}]{hint}")));
                }
            }
        }
        Ok(Box::new(Mock {
            noise,
            fails_above,
            calls: calls.clone(),
        }))
    }
}

const HIDDEN: (f64, f64) = (0.12, 0.3);

/// The calibration: start from `poor` (γ = 0.25, μr = 0.1: both wrong), fit γ (log) and μr.
const FILE: &str = r#"[calibration]
name = "mock-recovery"
seeds = [1]

[fidelity]
preset = "quick"
cohesion_exponent = 1

[material]
base = "poor"

[parameters.surface_energy_j_m2]
min = 0.01
max = 0.5
log = true

[parameters.rolling_friction]
min = 0.02
max = 0.5

[instrument.tester]
kind = "mock"
noise = 0.05

[[test]]
instrument = "tester"
measured = "target.csv"

[design]
points = 30
"#;

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("feedtwin-calibrate-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Synthetic measured data: the mock at the hidden set, mean of 4 seeds, sd 0.1.
fn write_target(dir: &Path, observables: &[&str]) {
    let calls = Arc::new(AtomicUsize::new(0));
    let m = Mock {
        noise: 0.05,
        fails_above: f64::INFINITY,
        calls,
    };
    let mut f = Fidelity::preset("quick").unwrap();
    f.cohesion_exponent = 1.0;
    let mut p = Powder::median("hidden", HIDDEN.0);
    p.particle.rolling_friction = HIDDEN.1;
    let runs: Vec<Observables> = (100..104)
        .map(|seed| {
            let s = Specimen {
                powder: p.clone(),
                particles: f.clone(),
                seed,
                threads: 1,
            };
            m.measure(&s, dir, &mut |_| {}).unwrap()
        })
        .collect();
    let refs: Vec<&Observables> = runs.iter().collect();
    let (mean, _) = mean_of(&refs);
    let mut csv = String::from("# synthetic target at the hidden set\nobservable,value,sd\n");
    for o in observables {
        csv.push_str(&format!("{o},{},0.1\n", mean[*o]));
    }
    std::fs::write(dir.join("target.csv"), csv).unwrap();
}

fn calibrate(
    text: &str,
    dir: &Path,
    out: &Path,
    jobs: usize,
    calls: &Arc<AtomicUsize>,
) -> (Calibration, Outcome) {
    let reg = registry(calls.clone());
    let cal = parse_calibration(text, "cal.toml", dir, &reg).unwrap();
    let o = run(
        &cal,
        &RunOptions {
            out: out.to_path_buf(),
            jobs,
            slurm: None,
        },
        &|_| {},
    )
    .unwrap();
    (cal, o)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Two observables, two parameters: γ and μr recovered within 10 % of the hidden values (the
/// issue's acceptance), the hidden set inside the reported ranges, the calibration unique;
/// the verification run at the best set within 3 σ of each target.
#[test]
fn recovers_hidden_gamma_and_rolling_friction_from_a_wrong_start() {
    let dir = temp("recover");
    write_target(&dir, &["angle_deg", "energy_mj"]);
    let calls = Arc::new(AtomicUsize::new(0));
    let (cal, o) = calibrate(FILE, &dir, &dir.join("out"), 2, &calls);
    let e = report::estimates(&cal, &o);
    let (g, m) = (&e[1], &e[0]);
    assert_eq!(
        (g.key.as_str(), m.key.as_str()),
        ("surface_energy_j_m2", "rolling_friction")
    );
    eprintln!(
        "recovered γ = {} (−{} +{}), μr = {} (−{} +{})",
        g.best, g.minus, g.plus, m.best, m.minus, m.plus
    );
    assert!(rel(g.best, HIDDEN.0) < 0.10, "γ {} vs {}", g.best, HIDDEN.0);
    assert!(
        rel(m.best, HIDDEN.1) < 0.10,
        "μr {} vs {}",
        m.best,
        HIDDEN.1
    );
    assert!(g.low <= HIDDEN.0 && HIDDEN.0 <= g.high, "{g:?}");
    assert!(m.low <= HIDDEN.1 && HIDDEN.1 <= m.high, "{m:?}");
    assert!(o.fit.valley.unique, "{}", o.fit.valley.reason);
    let v = o.verification.as_ref().unwrap();
    for t in &o.fit.targets {
        let got = v[&t.test][&t.observable];
        assert!(
            (got - t.value).abs() < 3.0 * t.sigma,
            "{}: {got} vs {}",
            t.observable,
            t.value
        );
    }
    let check = report::verification(&cal, &o).expect("a verification ran");
    assert!(check.confirmed, "{check:?}");
    assert_eq!(check.dof, 1);
    // The start was wrong: poor is γ = 0.25, μr = 0.1.
    assert_eq!(cal.start.particle.surface_energy_j_m2, 0.25);
    // Outputs exist; --apply's table is a material a study file accepts, equal to the best.
    for f in [
        "calibration.json",
        "report.md",
        "plots/tester__angle_deg.png",
        "plots/tester__energy_mj.png",
    ] {
        assert!(dir.join("out").join(f).is_file(), "{f}");
    }
    let table = dir.join("material.toml");
    report::apply(&cal, &o, &table).unwrap();
    let study = format!(
        "[study]\nname = \"uses\"\n[design]\nkind = \"full-factorial\"\nscrew_rpm = [96]\nratio = [15]\nmaterial = [\"mock-recovery\"]\n{}",
        std::fs::read_to_string(&table).unwrap()
    );
    let s = crate::study::parse_study(&study, "uses.toml").unwrap();
    let mut expect = o.best_powder.clone();
    expect.name = "mock-recovery".into();
    assert_eq!(s.materials["mock-recovery"], expect);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// One observable (the angle) for two parameters: the valley 40 μr + 20 √γ = const runs across
/// the box, so the calibration must say it is not unique, and its ranges must still hold the
/// hidden set.
#[test]
fn one_observable_for_two_parameters_is_reported_not_unique() {
    let dir = temp("nonunique");
    write_target(&dir, &["angle_deg"]);
    let calls = Arc::new(AtomicUsize::new(0));
    let (cal, o) = calibrate(FILE, &dir, &dir.join("out"), 2, &calls);
    let v = &o.fit.valley;
    assert!(!v.unique, "{}", v.reason);
    let e = report::estimates(&cal, &o);
    eprintln!("{}; {e:?}", v.reason);
    assert!(e[1].low <= HIDDEN.0 && HIDDEN.0 <= e[1].high, "{:?}", e[1]);
    assert!(e[0].low <= HIDDEN.1 && HIDDEN.1 <= e[0].high, "{:?}", e[0]);
    // The ends of the valley are far apart and each fits: χ² within Δ of the minimum.
    assert!(v.ends.len() >= 2);
    let spread = v.extent.iter().map(|(a, b)| b - a).fold(0.0, f64::max);
    assert!(spread > 0.5, "{spread}");
    for s in &v.ends {
        assert!(s.chi2 <= v.best.chi2 + v.delta, "{s:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The target from the same mock run on the reference material (hidden γ and μr) at half the
/// particle size, three seeds; recovered within 10 % at the fit size.
#[test]
fn recovers_the_reference_materials_parameters_from_a_finer_size() {
    let dir = temp("reference");
    let text = FILE.replace(
        "measured = \"target.csv\"",
        "reference = \"fine\"\n\n[reference.fine]\nseeds = [11, 12, 13]\n\n[reference.fine.fidelity]\npreset = \"quick\"\nparticle_diameter_m = 1.5e-3\ncohesion_exponent = 1\n\n[reference.fine.material]\nsurface_energy_j_m2 = 0.12\nrolling_friction = 0.3\n",
    );
    let calls = Arc::new(AtomicUsize::new(0));
    let (cal, o) = calibrate(&text, &dir, &dir.join("out"), 2, &calls);
    assert_eq!(cal.references["fine"].fidelity.particle_diameter_m, 1.5e-3);
    let e = report::estimates(&cal, &o);
    eprintln!("from the reference: {e:?}");
    assert!(rel(e[1].best, HIDDEN.0) < 0.10, "{:?}", e[1]);
    assert!(rel(e[0].best, HIDDEN.1) < 0.10, "{:?}", e[0]);
    assert!(
        dir.join("out/reference/fine/tester/seed-12/observables.json")
            .is_file()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A rerun makes no new measure call and writes the same calibration.json; a fresh run on
/// one thread gives the same file as the first on two; the second round adds its points.
#[test]
fn a_rerun_resumes_without_measuring_and_results_do_not_depend_on_threads() {
    let dir = temp("resume");
    write_target(&dir, &["angle_deg", "energy_mj"]);
    let calls = Arc::new(AtomicUsize::new(0));
    let out = dir.join("out");
    // The plan before, of each batch: runs, and those done.
    let planned = |text: &str| -> Vec<(String, usize, usize)> {
        let cal = parse_calibration(text, "cal.toml", &dir, &registry(calls.clone())).unwrap();
        let opts = RunOptions {
            out: out.clone(),
            jobs: 2,
            slurm: None,
        };
        let p = plan::plan(&cal, &opts, false, &mut |_| {}).unwrap();
        assert!(p.total_wall_s.is_nan() || p.total_wall_s == 0.0, "{p:?}");
        p.batches
            .iter()
            .filter(|b| b.runs > 0)
            .map(|b| (b.name.clone(), b.runs, b.done))
            .collect()
    };
    let batch = |n: &str, runs, done| (n.to_string(), runs, done);
    assert_eq!(
        planned(FILE),
        [batch("round 1", 30, 0), batch("verification", 1, 0)]
    );
    calibrate(FILE, &dir, &out, 2, &calls);
    // 30 design points and the verification run, one seed, one test.
    assert_eq!(calls.load(Ordering::SeqCst), 31);
    assert_eq!(
        planned(FILE),
        [batch("round 1", 30, 30), batch("verification", 1, 1)]
    );
    let first = std::fs::read(out.join("calibration.json")).unwrap();
    calibrate(FILE, &dir, &out, 1, &calls);
    assert_eq!(calls.load(Ordering::SeqCst), 31, "the rerun measured again");
    assert_eq!(first, std::fs::read(out.join("calibration.json")).unwrap());
    let other = dir.join("one-thread");
    calibrate(FILE, &dir, &other, 1, &calls);
    assert_eq!(
        first,
        std::fs::read(other.join("calibration.json")).unwrap()
    );
    // An interrupted run: one record gone, only it is measured again.
    std::fs::remove_file(out.join("points/007/tester/seed-1/observables.json")).unwrap();
    assert_eq!(planned(FILE)[0], batch("round 1", 30, 29));
    let before = calls.load(Ordering::SeqCst);
    calibrate(FILE, &dir, &out, 2, &calls);
    assert_eq!(calls.load(Ordering::SeqCst), before + 1);
    // Two rounds: 15 more points near the first round's best set.
    let two = FILE.replace("points = 30", "points = 30\nrounds = 2");
    assert_eq!(
        planned(&two),
        [
            batch("round 1", 30, 30),
            batch("round 2", 15, 0),
            batch("verification", 1, 0)
        ]
    );
    let before = calls.load(Ordering::SeqCst);
    let (_, o) = calibrate(&two, &dir, &out, 2, &calls);
    assert_eq!(o.points.len(), 45);
    // The first 30 are reused; the verification set moves, so it runs again.
    assert_eq!(calls.load(Ordering::SeqCst), before + 15 + 1);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Design points where the instrument cannot measure (γ above 0.3: the bed "does not
/// settle") stay out of the fit and are reported with why; the calibration still recovers
/// the hidden set from the rest, and a rerun does not measure them again.
#[test]
fn design_points_that_cannot_be_measured_are_left_out_and_reported() {
    let dir = temp("failing");
    write_target(&dir, &["angle_deg", "energy_mj"]);
    let text = FILE.replace("noise = 0.05", "noise = 0.05\nfails_above = 0.3");
    let calls = Arc::new(AtomicUsize::new(0));
    let out = dir.join("out");
    let (cal, o) = calibrate(&text, &dir, &out, 2, &calls);
    let gamma = |p: &PointResult| p.values[1];
    let failed: Vec<&PointResult> = o.points.iter().filter(|p| !p.measured()).collect();
    assert!(!failed.is_empty(), "the design reaches γ = 0.5");
    for p in &o.points {
        assert_eq!(p.measured(), gamma(p) <= 0.3, "{p:?}");
    }
    for p in &failed {
        let why = p.failed.as_deref().unwrap();
        assert!(
            why.contains("did not settle") && why.contains("seed-1"),
            "{why}"
        );
        assert!(p.observables.is_empty());
    }
    let e = report::estimates(&cal, &o);
    assert!(rel(e[1].best, HIDDEN.0) < 0.10, "{:?}", e[1]);
    assert!(rel(e[0].best, HIDDEN.1) < 0.10, "{:?}", e[0]);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains("## Design points that could not be measured")
            && md.contains(&format!("{} of 30 design points", failed.len())),
        "{md}"
    );
    let json = std::fs::read_to_string(out.join("calibration.json")).unwrap();
    assert_eq!(json.matches("did not settle").count(), failed.len());
    // The failures are results: a rerun measures nothing.
    let before = calls.load(Ordering::SeqCst);
    calibrate(&text, &dir, &out, 2, &calls);
    assert_eq!(calls.load(Ordering::SeqCst), before);
    // With every point failing the calibration says so instead of fitting nothing.
    let none = FILE.replace("noise = 0.05", "noise = 0.05\nfails_above = 0.001");
    let reg = registry(calls.clone());
    let cal = parse_calibration(&none, "cal.toml", &dir, &reg).unwrap();
    let opts = RunOptions {
        out: dir.join("none"),
        jobs: 2,
        slurm: None,
    };
    let err = run(&cal, &opts, &|_| {})
        .err()
        .expect("no point can be measured");
    assert!(
        err.to_string()
            .contains("only 0 design points could be measured"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Targets no material in the box gives (an angle of 200° where the mock reaches at most
/// 85°): the surrogate's best set sits on the edge, and the runs there do not confirm it,
/// which the report and the material table say.
#[test]
fn a_verification_that_misses_the_targets_does_not_confirm_the_fit() {
    let dir = temp("unconfirmed");
    std::fs::write(
        dir.join("target.csv"),
        "observable,value,sd\nangle_deg,200,0.5\nenergy_mj,14,0.1\n",
    )
    .unwrap();
    let calls = Arc::new(AtomicUsize::new(0));
    let out = dir.join("out");
    let (cal, o) = calibrate(FILE, &dir, &out, 2, &calls);
    let check = report::verification(&cal, &o).expect("a verification ran");
    assert!(!check.confirmed && check.chi2 > 1e3, "{check:?}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("They do not confirm the fit"), "{md}");
    assert!(report::material_table(&cal, &o).contains("# NOT confirmed"));
    std::fs::remove_dir_all(&dir).unwrap();
}

fn bad(text: &str) -> Located {
    let dir = temp("bad");
    write_target(&dir, &["angle_deg", "energy_mj"]);
    let calls = Arc::new(AtomicUsize::new(0));
    let reg = registry(calls);
    let e = match parse_calibration(text, "cal.toml", &dir, &reg) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.located().cloned().expect("a located error"),
    };
    std::fs::remove_dir_all(&dir).unwrap();
    e
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

/// Unknown keys (with the nearest), a parameter that is no material key, a range outside the
/// key's allowed values, min ≥ max, an unknown instrument kind and key: each at its line and
/// column.
#[test]
fn bad_calibration_files_are_located() {
    let t = FILE.replace("seeds = [1]", "seed = [1]");
    let e = bad(&t);
    assert_eq!((e.line, e.column), (line_of(&t, "seed = [1]"), 1), "{e}");
    assert!(e.message.contains("did you mean `seeds`"), "{e}");

    let t = FILE.replace(
        "[parameters.rolling_friction]",
        "[parameters.rolling_fricton]",
    );
    let e = bad(&t);
    assert_eq!(
        (e.line, e.column),
        (line_of(&t, "rolling_fricton"), 1),
        "{e}"
    );
    assert!(e.message.contains("did you mean `rolling_friction`"), "{e}");

    let t = FILE.replace("min = 0.02", "min = -0.2");
    let e = bad(&t);
    assert_eq!(e.line, line_of(&t, "min = -0.2"), "{e}");
    assert!(e.message.contains("allowed: 0 to 1"), "{e}");

    let t = FILE.replace("min = 0.02", "min = 0.6");
    let e = bad(&t);
    assert_eq!(
        e.line,
        line_of(&t, "[parameters.rolling_friction]") + 2,
        "{e}"
    );
    assert!(e.message.contains("must be greater than min = 0.6"), "{e}");

    let t = FILE.replace("kind = \"mock\"", "kind = \"drums\"");
    let e = bad(&t);
    assert_eq!(e.line, line_of(&t, "kind = \"drums\""), "{e}");
    assert!(
        e.message.contains(
            "is not a known instrument (known: discharge, drum, rheometer); did you mean `drum`?"
        ),
        "{e}"
    );

    // A known kind reads its own keys: the mock's `noise` is unknown to the drum.
    let t = FILE.replace("kind = \"mock\"", "kind = \"drum\"");
    let e = bad(&t);
    assert_eq!(e.line, line_of(&t, "noise"), "{e}");
    assert!(
        e.message
            .contains("unknown key `noise` in [instrument.tester]"),
        "{e}"
    );

    let t = FILE.replace("noise = 0.05", "noize = 0.05");
    let e = bad(&t);
    assert_eq!(e.line, line_of(&t, "noize"), "{e}");
    assert!(e.message.contains("did you mean `noise`"), "{e}");

    let t = FILE.replace("instrument = \"tester\"", "instrument = \"testr\"");
    let e = bad(&t);
    assert_eq!((e.line, e.column), (line_of(&t, "\"testr\""), 1), "{e}");
    assert!(e.message.contains("did you mean `tester`"), "{e}");

    let t = FILE.replace("base = \"poor\"", "base = \"pooor\"\nrolling_frictio = 0.1");
    let e = bad(&t);
    assert_eq!(e.line, line_of(&t, "pooor"), "{e}");
    assert!(e.message.contains("did you mean `poor`"), "{e}");
}

/// A CSV value that is no number, an unknown observable, a zero sd, a wrong header and an
/// extra field: each at its line and column.
#[test]
fn bad_measured_csvs_are_located() {
    let names = vec!["angle_deg".to_string(), "energy_mj".to_string()];
    let e = parse_measured("observable,value,sd\nangle_deg,abc,0.1\n", "t.csv", &names)
        .unwrap_err()
        .located()
        .cloned()
        .unwrap();
    assert_eq!((e.file.as_str(), e.line, e.column), ("t.csv", 2, 11), "{e}");
    assert!(e.message.contains("`abc` is not a finite number"), "{e}");
    let e = parse_measured(
        "observable,value,sd\n# c\nangel_deg, 1, 0.1\n",
        "t.csv",
        &names,
    )
    .unwrap_err()
    .located()
    .cloned()
    .unwrap();
    assert_eq!((e.line, e.column), (3, 1), "{e}");
    assert!(e.message.contains("did you mean `angle_deg`"), "{e}");
    let e = parse_measured("observable,value,sd\nangle_deg,1, 0\n", "t.csv", &names)
        .unwrap_err()
        .located()
        .cloned()
        .unwrap();
    assert_eq!((e.line, e.column), (2, 14), "{e}");
    assert!(e.message.contains("must be positive"), "{e}");
    let e = parse_measured("observable,value\nangle_deg,1\n", "t.csv", &names)
        .unwrap_err()
        .located()
        .cloned()
        .unwrap();
    assert_eq!((e.line, e.column), (1, 1), "{e}");
    let e = parse_measured("observable,value,sd\nangle_deg,1,0.1,9\n", "t.csv", &names)
        .unwrap_err()
        .located()
        .cloned()
        .unwrap();
    assert_eq!((e.line, e.column), (2, 17), "{e}");
    // Through a calibration file the CSV's own name and line are reported.
    let dir = temp("badcsv");
    std::fs::write(
        dir.join("target.csv"),
        "observable,value,sd\nangle_deg,30,0.1\nenergy_mj,x,0.1\n",
    )
    .unwrap();
    let reg = registry(Arc::new(AtomicUsize::new(0)));
    let e = parse_calibration(FILE, "cal.toml", &dir, &reg)
        .err()
        .and_then(|e| e.located().cloned())
        .unwrap();
    assert!(
        e.file.ends_with("target.csv") && e.line == 3 && e.column == 11,
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
