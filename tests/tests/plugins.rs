//! Contact-law plugins through the real host path: the built-in laws built as `cdylib`s and
//! loaded by `feedtwin_core::plugin` give bit-identical trajectories to the compiled-in laws,
//! and every load or run failure (missing file, not a library, missing symbol, other ABI
//! version, refused parameters, runtime error code, panic in create or compute) is reported as
//! its own error with its message, without crashing the host.
//!
//! The plugin libraries are found by [`feedtwin_tests::plugin_library`].

use feedtwin_contact_sdk::{ContactBatch, ContactLaw, ContactOutput, Interaction, MaterialTable};
use feedtwin_core::Error;
use feedtwin_core::plugin::Plugin;
use feedtwin_studies::{bench, laws, plugins};
use std::path::PathBuf;
use std::sync::Arc;

fn so(name: &str) -> PathBuf {
    feedtwin_tests::plugin_library(name)
}

fn hm() -> String {
    so("feedtwin_plugin_hertz_mindlin").display().to_string()
}
fn jkr() -> String {
    so("feedtwin_plugin_hm_jkr").display().to_string()
}
fn linear() -> String {
    so("feedtwin_plugin_linear_spring").display().to_string()
}
fn capillary() -> String {
    so("feedtwin_plugin_capillary").display().to_string()
}
fn faulty() -> String {
    so("feedtwin_fixture_plugin_faulty").display().to_string()
}

/// A bed of 8 × 8 × 6 spheres of the sheared-box case (d = 2 mm) from its jittered lattice,
/// with small deterministic velocities, so it collides and settles from the first step.
fn bed() -> bench::State {
    bench::lattice()
        .into_iter()
        .enumerate()
        .filter(|(k, _)| {
            let (i, j, l) = (k % 25, (k / 25) % 25, k / 625);
            i < 8 && j < 8 && l < 6
        })
        .map(|(k, x)| {
            let s = (k as f64 * 0.618).fract() - 0.5;
            let x = [x[0], x[1], x[2] - 0.15e-3];
            (x, [0.2 * s, -0.1 * s, 0.3 * s], [0.0, 50.0 * s, 0.0])
        })
        .collect()
}

/// Runs the bed for `steps` steps with `law`; returns the state and the contact count.
fn settle(m: &MaterialTable, law: Arc<dyn ContactLaw>, steps: u64) -> (bench::State, usize) {
    let mut sim = bench::build_with(m.clone(), law, 1, 0.0, &bed());
    sim.run(steps).expect("the bed runs");
    let s = sim.stats();
    (bench::state_of(&sim), s.contacts + s.wall_contacts)
}

fn bits(s: &bench::State) -> Vec<[u64; 9]> {
    s.iter()
        .map(|(x, v, w)| {
            let mut b = [0u64; 9];
            for (k, c) in x.iter().chain(v).chain(w).enumerate() {
                b[k] = c.to_bits();
            }
            b
        })
        .collect()
}

#[test]
fn built_in_laws_as_plugins_are_bit_identical_on_a_settling_bed() {
    let steps = 5000;
    let mut linear_m = bench::materials(bench::Variant::C);
    let it = Interaction {
        normal_stiffness: 100.0,
        ..*linear_m.interaction(0, 0)
    };
    linear_m.set(0, 0, it).unwrap();
    let cases = [
        (
            bench::Variant::C,
            "hertz_mindlin",
            format!("plugin:{}", hm()),
        ),
        (
            bench::Variant::A,
            "hertz_mindlin+cdt",
            format!("plugin:{}+cdt", hm()),
        ),
        (
            bench::Variant::A,
            "hertz_mindlin+rolling",
            format!("plugin:{}+rolling", hm()),
        ),
        (bench::Variant::B, "hm_jkr", format!("plugin:{}", jkr())),
        (
            bench::Variant::B,
            "hm_jkr+cdt",
            format!("plugin:{}+cdt", jkr()),
        ),
    ];
    let start = bits(&bed());
    for (v, compiled, spec) in &cases {
        let m = bench::materials(*v);
        let (a, contacts) = settle(&m, laws::builtin(compiled, &m).unwrap(), steps);
        let (b, _) = settle(&m, laws::build(spec, &m).unwrap(), steps);
        assert!(contacts > 150, "{compiled}: only {contacts} contacts");
        assert_ne!(bits(&a), start, "{compiled}: the bed did not move");
        assert!(
            bits(&a) == bits(&b),
            "{compiled} vs {spec}: trajectories differ"
        );
    }
    let (a, _) = settle(
        &linear_m,
        laws::builtin("linear_spring", &linear_m).unwrap(),
        steps,
    );
    let (b, _) = settle(
        &linear_m,
        laws::build(&format!("plugin:{}", linear()), &linear_m).unwrap(),
        steps,
    );
    assert!(bits(&a) == bits(&b), "linear_spring: trajectories differ");
}

#[test]
fn a_missing_file_is_reported_with_its_path() {
    let e = Plugin::load("/no/such/libplugin.so").unwrap_err();
    assert!(matches!(e, Error::FileMissing { .. }), "{e:?}");
    assert_eq!(
        e.to_string(),
        "plugin file `/no/such/libplugin.so` does not exist"
    );
}

#[test]
fn a_file_that_is_not_a_library_is_refused_by_the_loader() {
    let p = std::env::temp_dir().join(format!("feedtwin-not-a-lib-{}.so", std::process::id()));
    std::fs::write(&p, "this is text, not ELF\n").unwrap();
    let e = Plugin::load(&p).unwrap_err();
    std::fs::remove_file(&p).ok();
    assert!(matches!(e, Error::NotALibrary { .. }), "{e:?}");
    assert!(
        e.to_string().contains("is not a loadable shared library"),
        "{e}"
    );
}

#[test]
fn a_library_without_the_entry_symbol_is_refused() {
    let e = Plugin::load(so("feedtwin_fixture_plugin_no_entry")).unwrap_err();
    assert!(
        matches!(
            e,
            Error::SymbolMissing {
                symbol: "feedtwin_contact_plugin_v1",
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        e.to_string()
            .contains("does not export `feedtwin_contact_plugin_v1`")
    );
}

#[test]
fn a_plugin_built_for_another_abi_version_is_refused_with_both_versions() {
    let e = Plugin::load(so("feedtwin_fixture_plugin_abi_mismatch")).unwrap_err();
    assert!(
        matches!(
            e,
            Error::AbiMismatch {
                expected: 1,
                found: 2,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        e.to_string()
            .contains("built for contact-plugin ABI version 2, this host implements version 1"),
        "{e}"
    );
}

#[test]
fn refused_parameters_carry_the_plugin_message() {
    let m = plugins::check_materials();
    let p = Plugin::load(faulty()).unwrap();
    let e = p.create_law("mode = 7", &m).unwrap_err();
    assert_eq!(
        e,
        Error::InvalidParameters {
            plugin: "faulty".into(),
            message: "parameter `mode` = 7 is out of range [0, 2] -".into()
        }
    );
    let e = p.create_law("speed = 1", &m).unwrap_err();
    assert_eq!(
        e.to_string(),
        "plugin `faulty` refused its parameters: unknown parameter `speed`; known: mode"
    );
    // The linear spring plugin validates the material table like the compiled-in law.
    let e = Plugin::load(linear())
        .unwrap()
        .create_law("", &bench::materials(bench::Variant::C))
        .unwrap_err();
    assert!(matches!(e, Error::InvalidParameters { .. }), "{e:?}");
    assert!(e.to_string().contains("normal_stiffness"), "{e}");
}

#[test]
fn a_panic_in_create_becomes_an_error() {
    let e = Plugin::load(faulty())
        .unwrap()
        .create_law("mode = 2", &plugins::check_materials())
        .unwrap_err();
    assert_eq!(
        e,
        Error::Panic {
            plugin: "faulty".into(),
            entry: "create",
            message: "faulty plugin: deliberate panic in create".into()
        }
    );
}

fn one_contact_batch<R>(f: impl FnOnce(&ContactBatch<'_>, &mut ContactOutput<'_>) -> R) -> R {
    let b = ContactBatch {
        delta: &[1e-6, 2e-6],
        normal: &[[0.0, 0.0, 1.0]; 2],
        v_rel: &[[0.0; 3]; 2],
        w_rel: &[[0.0; 3]; 2],
        r_eff: &[5e-4; 2],
        m_eff: &[1e-6; 2],
        arm_i: &[1e-3; 2],
        arm_j: &[1e-3; 2],
        inv_inertia_i: &[1.0; 2],
        inv_inertia_j: &[1.0; 2],
        pair: &[0; 2],
        dt: 1e-6,
    };
    let (mut fo, mut ti, mut tj, mut fnn, mut keep) = (
        [[0.0; 3]; 2],
        [[0.0; 3]; 2],
        [[0.0; 3]; 2],
        [0.0; 2],
        [0u8; 2],
    );
    f(
        &b,
        &mut ContactOutput {
            force: &mut fo,
            torque_i: &mut ti,
            torque_j: &mut tj,
            f_normal: &mut fnn,
            keep: &mut keep,
        },
    )
}

#[test]
fn a_panic_in_compute_becomes_an_error_and_stops_a_run_cleanly() {
    let m = bench::materials(bench::Variant::C);
    let law = Arc::new(
        Plugin::load(faulty())
            .unwrap()
            .create_law("mode = 1", &m)
            .unwrap(),
    );
    let e = one_contact_batch(|b, out| law.try_compute(b, &mut [0.0; 2], out)).unwrap_err();
    assert_eq!(
        e,
        Error::Panic {
            plugin: "faulty".into(),
            entry: "compute",
            message: "faulty plugin: deliberate panic in compute (2 contacts)".into()
        }
    );
    // Through the engine: the forces become NaN, the step guard stops the run with an error,
    // and the plugin's error is kept on the law.
    let mut sim = bench::build_with(m, law.clone(), 1, 0.0, &bed());
    assert!(sim.run(50).is_err(), "the run must stop");
    assert!(
        matches!(
            law.error(),
            Some(Error::Panic {
                entry: "compute",
                ..
            })
        ),
        "{:?}",
        law.error()
    );
    // The host is still fine: the same plugin builds a working law.
    let ok = Plugin::load(faulty())
        .unwrap()
        .create_law("mode = 0", &plugins::check_materials())
        .unwrap();
    one_contact_batch(|b, out| ok.try_compute(b, &mut [0.0; 2], out)).unwrap();
}

#[test]
fn a_runtime_error_code_is_reported_with_the_plugin_message() {
    // The capillary law does not report the normal columns a host rolling part needs.
    let m = plugins::check_materials();
    let law = Plugin::load(capillary())
        .unwrap()
        .create_law("", &m)
        .unwrap();
    let e = one_contact_batch(|b, out| {
        law.compute_with_normal_columns(b, &mut [0.0; 2], out, &mut [0.0; 2], &mut [0.0; 2])
    })
    .unwrap_err();
    match &e {
        Error::Runtime {
            plugin,
            entry,
            code,
            message,
        } => {
            assert_eq!(
                (plugin.as_str(), *entry, *code),
                ("capillary", "compute", 2)
            );
            assert!(
                message.contains("does not report its normal force parts"),
                "{message}"
            );
        }
        other => panic!("expected a runtime error, got {other:?}"),
    }
    let e = laws::build(&format!("plugin:{}+rolling", capillary()), &m)
        .err()
        .unwrap();
    assert!(
        matches!(
            e,
            feedtwin_studies::Error::Plugin(Error::Runtime { code: 2, .. })
        ),
        "{e:?}"
    );
    assert!(
        e.to_string().contains("failed in `compute` with code 2"),
        "{e}"
    );
}

#[test]
fn a_plugin_is_loaded_once_and_declares_its_metadata() {
    let a = Plugin::load(capillary()).unwrap();
    let b = Plugin::load(capillary()).unwrap();
    assert!(Arc::ptr_eq(&a, &b));
    let i = a.info();
    assert_eq!(
        (i.name.as_str(), i.version.as_str()),
        ("capillary", "0.1.0")
    );
    let names: Vec<&str> = i.params.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["liquid_volume", "surface_tension", "contact_angle"]);
    assert_eq!(
        (i.params[1].unit.as_str(), i.params[1].default),
        ("N/m", 0.072)
    );
    let e = i.effect.as_ref().unwrap();
    assert_eq!(
        (e.name.as_str(), e.strength_param.as_str()),
        ("capillary", "surface_tension")
    );
    let law = a
        .create_law(&i.default_params_toml(), &plugins::check_materials())
        .unwrap();
    assert_eq!(law.history_len(), 1);
    assert_eq!(law.reach(1e-3), 1e-4);
    let hm = Plugin::load(hm()).unwrap();
    assert!(hm.info().params.is_empty() && hm.info().effect.is_none());
}

#[test]
fn every_built_in_plugin_and_the_capillary_effect_pass_plugins_check() {
    for path in [hm(), jkr(), linear()] {
        let r = plugins::check(&path, "").unwrap();
        assert!(r.passed(), "{r}");
        assert!((r.collision.restitution - 0.5).abs() < 0.02, "{r}");
    }
    let wet = plugins::check(&capillary(), "surface_tension = 0.072").unwrap();
    let dry = plugins::check(&capillary(), "surface_tension = 0").unwrap();
    assert!(wet.passed() && dry.passed(), "{wet}\n{dry}");
    assert_eq!(wet.law, "hertz_mindlin+effect:capillary");
    // The bridge dissipates energy: a wet rebound is slower than a dry one, which is plain
    // Hertz–Mindlin.
    assert!(
        wet.collision.restitution < dry.collision.restitution - 0.01,
        "wet {} dry {}",
        wet.collision.restitution,
        dry.collision.restitution
    );
    let failing = plugins::check(&faulty(), "mode = 1").unwrap_err();
    assert!(matches!(failing, Error::Panic { .. }), "{failing:?}");
}

/// A plugin effect is a diagnosis candidate through configuration alone: a study names it in
/// a material's `law`, the candidate read from the library switches it on by amending that
/// key, and a bad plugin in a study file is refused at parse time with the file and key.
#[test]
fn a_plugin_effect_is_a_candidate_set_by_the_study_law_key() {
    use feedtwin_studies::effects::Effect;
    use feedtwin_studies::study::parse_study;
    let study = |law: &str| {
        format!(
            "[study]\nname = \"p\"\nseeds = [1]\n[design]\nkind = \"points\"\n\
             points = [{{ screw_rpm = 120, ratio = 10, material = \"m\" }}]\n\
             [materials.m]\nlaw = \"{law}\"\nsurface_energy_j_m2 = 0.0\n"
        )
    };
    let text = study("hertz_mindlin");
    let base = parse_study(&text, "p.toml").unwrap();
    let e = Effect::from_plugin(&capillary()).unwrap();
    assert_eq!(e.name(), "capillary");
    assert_eq!(e.unit(), "N/m");
    // Declared range 0-1 N/m; the probe is the author's default, water's 0.072 N/m.
    assert_eq!(e.range(), (0.0, 1.0));
    assert_eq!(e.probe_step(), 0.072);
    assert_eq!(e.strength_in(&base), 0.0, "absent from the law is off");
    let amended = e.apply(&text, "p.toml", &base, 0.03).unwrap();
    let law = &amended.materials["m"].law;
    assert_eq!(
        law,
        &format!(
            "hertz_mindlin+effect:{}{{surface_tension = 0.03}}",
            capillary()
        )
    );
    assert_eq!(e.strength_in(&amended), 0.03);
    // Amending again replaces the strength instead of adding a second effect.
    let again_text = e
        .amend(&e.amend(&text, &base, 0.03).unwrap(), &amended, 0.05)
        .unwrap();
    let again = parse_study(&again_text, "p.toml").unwrap();
    assert_eq!(again.materials["m"].law.matches("+effect:").count(), 1);
    assert_eq!(e.strength_in(&again), 0.05);
    // A law that is not an effect is not a candidate; a missing library fails the study file.
    let err = Effect::from_plugin(&hm()).unwrap_err().to_string();
    assert!(err.contains("declares no effect"), "{err}");
    let err = parse_study(&study("hertz_mindlin+effect:/no/such.so"), "p.toml")
        .unwrap_err()
        .to_string();
    assert!(err.starts_with("p.toml:"), "{err}");
    assert!(
        err.contains("law") && err.contains("does not exist"),
        "{err}"
    );
}

/// A coarse-grained build multiplies a plugin's surface-energy parameters (N/m) by the cohesion
/// scale, as the built-in JKR surface energy is: the capillary effect built at scale 9 with
/// γ = 0.01 N/m gives the forces of γ = 0.09 N/m built as given (to rounding of 0.01 × 9), and
/// not those of γ = 0.01 N/m.
#[test]
fn coarse_graining_scales_a_plugins_surface_tension() {
    let m = plugins::check_materials();
    let spec = |g: f64| {
        format!(
            "hertz_mindlin+effect:{}{{surface_tension = {g}}}",
            capillary()
        )
    };
    let forces = |law: Arc<dyn ContactLaw>| {
        one_contact_batch(|b, out| {
            let mut h = vec![0.0; 2 * law.history_len()];
            law.compute(b, &mut h, out);
            out.force.iter().map(|f| f[2]).collect::<Vec<f64>>()
        })
    };
    let scaled = forces(laws::build_scaled(&spec(0.01), &m, 9.0).unwrap());
    let direct = forces(laws::build(&spec(0.09), &m).unwrap());
    let raw = forces(laws::build(&spec(0.01), &m).unwrap());
    for ((s, d), r) in scaled.iter().zip(&direct).zip(&raw) {
        assert!((s - d).abs() <= 1e-12 * d.abs(), "{s} vs {d}");
        assert!(
            (s - r).abs() > 1e-3 * r.abs(),
            "scaling must change the force: {s} vs {r}"
        );
    }
    // In range at the reference size, out of the plugin's range (0-1 N/m) once scaled: refused,
    // naming the rule.
    let e = laws::build_scaled(&spec(0.5), &m, 9.0).err().unwrap();
    assert!(
        matches!(&e, feedtwin_studies::Error::PluginScaled { scale, .. } if *scale == 9.0),
        "{e:?}"
    );
    assert!(e.to_string().contains("coarse-graining"), "{e}");
}
