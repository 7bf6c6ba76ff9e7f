//! Records and conditions the comparison's unit tests share.

use crate::measurements::{Conditions, MassSeries, ScaleKind};

pub(crate) fn cond() -> Conditions {
    Conditions {
        screw_rpm: 120.0,
        ratio: 2.0,
        material: "m".into(),
        initial_fill_pct: 50.0,
        hopper_capacity_kg: 10.0,
        scale: ScaleKind::Catch,
        noise_sd_kg: None,
        startup_s: None,
        agitator_blades: None,
        notes: String::new(),
    }
}

/// 36 kg/h with a pulsation of amplitude `a` kg/h at the blade frequency, sampled at 0.05 s.
pub(crate) fn record(q: f64, a: f64) -> MassSeries {
    let fb = cond().blade_freq_hz();
    let w = 2.0 * std::f64::consts::PI * fb;
    let t: Vec<f64> = (0..400).map(|k| 0.05 * k as f64).collect();
    // ∫ (q + a sin ωt) dt in kg.
    let m = t
        .iter()
        .map(|&t| (q * t + a * (1.0 - (w * t).cos()) / w) / 3600.0)
        .collect();
    MassSeries {
        time_s: t,
        delivered_kg: m,
        tracer: None,
    }
}

/// Writes a finished `summary.json` of `s` (default observables) under `root/<name>`, as made
/// by engine `engine`.
pub(crate) fn store_summary(root: &std::path::Path, s: crate::feeder::Scenario, engine: &str) {
    let dir = root.join(&s.name);
    std::fs::create_dir_all(&dir).unwrap();
    let f = crate::results::SummaryFile {
        scenario: s,
        summary: Default::default(),
        balance: Default::default(),
        settling: Default::default(),
        engine: engine.into(),
    };
    let path = dir.join(crate::results::files::SUMMARY);
    std::fs::write(path, serde_json::to_string(&f).unwrap()).unwrap();
}
