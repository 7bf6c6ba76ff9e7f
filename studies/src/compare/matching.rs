//! Which finished scenario a measured condition is compared with.

use crate::measurements::Conditions;
use std::path::{Path, PathBuf};

/// The finished scenario a condition is compared with.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Matched {
    /// Scenario name.
    pub name: String,
    /// Its directory.
    pub dir: PathBuf,
    /// Blades of its machine's agitator, from the blade-passing frequency it reported (None
    /// without an agitator).
    pub blades: Option<u32>,
    /// Every finished replicate of its design point (the scenarios whose names differ from
    /// its only in `_rep<k>` and that differ from it in nothing else but the seed, run by the
    /// same engine and machine), (name, directory, seed), ordered by seed; the matched scenario
    /// is one of them. A leftover run of another model in the directory is not one.
    pub replicates: Vec<(String, PathBuf, u64)>,
}

/// A scenario name without its `_rep<k>`: the design point's name ([`crate::study::point_name`]).
pub(super) fn point_of(name: &str) -> &str {
    match name.rsplit_once("_rep") {
        Some((point, k)) if !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()) => point,
        _ => name,
    }
}

/// Finds the scenario of `results` that matches a condition: the same screw rpm, ratio and
/// material and, among those (a design that varies the fill level), the initial fill nearest
/// the measured one, by ratio, because fill levels span decades. The replicates of that
/// scenario's design point come with it.
pub(super) fn matching_scenario(results: &Path, c: &Conditions) -> Option<Matched> {
    let mut dirs: Vec<_> = std::fs::read_dir(results)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    dirs.sort();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * a.abs().max(b.abs()).max(1.0);
    let mut best: Option<(f64, Matched)> = None;
    let mut all = Vec::new();
    for d in dirs {
        let Some(f) = crate::results::finished(&d) else {
            continue;
        };
        all.push((f.scenario.clone(), f.engine.clone(), d.clone()));
        let s = &f.scenario;
        if !(close(s.screw_rpm, c.screw_rpm)
            && close(s.ratio, c.ratio)
            && s.powder.name == c.material)
        {
            continue;
        }
        let miss = (s.fidelity.fill_pct / c.initial_fill_pct).ln().abs();
        if best.as_ref().is_none_or(|b| miss < b.0) {
            let blades = f.summary.blade_freq_hz / (s.screw_rpm / s.ratio / 60.0);
            let blades = (blades.is_finite() && blades >= 0.5).then(|| blades.round() as u32);
            let name = s.name.clone();
            best = Some((
                miss,
                Matched {
                    name,
                    dir: d,
                    blades,
                    replicates: Vec::new(),
                },
            ));
        }
    }
    let (_, mut m) = best?;
    let (me, engine) = all
        .iter()
        .find(|(s, ..)| s.name == m.name)
        .map(|(s, e, _)| (s.clone(), e.clone()))?;
    let same = |s: &crate::feeder::Scenario| {
        let mut s = s.clone();
        (s.seed, s.threads) = (me.seed, me.threads);
        s.name = me.name.clone();
        s == me
    };
    let mut reps: Vec<(String, PathBuf, u64)> = all
        .into_iter()
        .filter(|(s, e, _)| point_of(&s.name) == point_of(&me.name) && same(s) && *e == engine)
        .map(|(s, _, d)| (s.name, d, s.seed))
        .collect();
    reps.sort_by_key(|r| r.2);
    // Two stored runs of one seed are one replicate.
    reps.dedup_by_key(|r| r.2);
    m.replicates = reps;
    Some(m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compare::tests_support::cond;

    #[test]
    fn the_point_of_a_scenario_is_its_name_without_the_replicate() {
        assert_eq!(point_of("s243_r10_lactose_rep0"), "s243_r10_lactose");
        assert_eq!(
            point_of("s243_r10_lactose_f0p6_rep12"),
            "s243_r10_lactose_f0p6"
        );
        assert_eq!(point_of("s243_r10_lactose_rep"), "s243_r10_lactose_rep");
        assert_eq!(point_of("plain"), "plain");
    }

    use crate::compare::tests_support::store_summary as store;

    /// Four replicates of the quick study's first point: seeds 1-3 of one model, and a fourth
    /// left over from a run of another feed time; a run of another engine is not one either.
    #[test]
    fn the_replicates_of_the_matched_point_are_its_runs_with_other_seeds_only() {
        let text = crate::study::DEFAULT_STUDY.replace("seeds = [1]", "replicates = 4");
        let study = crate::study::parse_study(&text, "quick.toml").unwrap();
        let root = std::env::temp_dir().join(format!("feedtwin-reps-{}", std::process::id()));
        let first: Vec<_> = study
            .scenarios(1)
            .into_iter()
            .filter(|s| s.name.starts_with("s96_r3_poor_rep"))
            .collect();
        assert_eq!(first.len(), 4);
        for (k, mut s) in first.into_iter().enumerate() {
            if k == 3 {
                s.fidelity.feed_s += 1.0;
            }
            store(&root, s, "engine-a");
        }
        let mut other = study.scenarios(1)[0].clone();
        other.name = "s96_r3_poor_rep7".into();
        other.seed = 77;
        store(&root, other, "engine-b");
        let c = Conditions {
            screw_rpm: 96.0,
            ratio: 3.0,
            material: "poor".into(),
            initial_fill_pct: 1.0,
            ..cond()
        };
        let m = matching_scenario(&root, &c).unwrap();
        let seeds: Vec<u64> = m.replicates.iter().map(|r| r.2).collect();
        let names: Vec<&str> = m.replicates.iter().map(|r| r.0.as_str()).collect();
        assert_eq!(m.name, "s96_r3_poor_rep0");
        assert_eq!(seeds, [1, 2, 3]);
        assert_eq!(
            names,
            ["s96_r3_poor_rep0", "s96_r3_poor_rep1", "s96_r3_poor_rep2"]
        );
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn a_condition_matches_the_scenario_of_the_nearest_fill_level() {
        let study = crate::study::parse_study(
            include_str!("../../../examples/hidden-effect/two-fills.toml"),
            "two-fills.toml",
        )
        .unwrap();
        let root = std::env::temp_dir().join(format!("feedtwin-match-{}", std::process::id()));
        for s in study.scenarios(1) {
            let dir = root.join(&s.name);
            std::fs::create_dir_all(&dir).unwrap();
            // A four-blade agitator, as a study with `agitator_blades = 4` reports it.
            let summary = crate::results::ScenarioSummary {
                blade_freq_hz: 4.0 * (s.screw_rpm / s.ratio / 60.0),
                ..Default::default()
            };
            let f = crate::results::SummaryFile {
                scenario: s,
                summary,
                balance: Default::default(),
                settling: Default::default(),
                engine: String::new(),
            };
            let path = dir.join(crate::results::files::SUMMARY);
            std::fs::write(path, serde_json::to_string(&f).unwrap()).unwrap();
        }
        let at = |fill: f64| {
            let c = Conditions {
                screw_rpm: 243.0,
                ratio: 10.0,
                material: "lactose".into(),
                initial_fill_pct: fill,
                ..cond()
            };
            matching_scenario(&root, &c).map(|m| m.name)
        };
        // A record starts a little below the fill the factory made (priming).
        assert_eq!(at(0.55).as_deref(), Some("s243_r10_lactose_f0p6_rep0"));
        assert_eq!(at(2.8).as_deref(), Some("s243_r10_lactose_f3_rep0"));
        // Between them by ratio: √(0.6 × 3) = 1.34.
        assert_eq!(at(1.2).as_deref(), Some("s243_r10_lactose_f0p6_rep0"));
        assert_eq!(at(1.5).as_deref(), Some("s243_r10_lactose_f3_rep0"));
        let c = Conditions {
            screw_rpm: 243.0,
            ratio: 10.0,
            material: "lactose".into(),
            ..cond()
        };
        assert_eq!(matching_scenario(&root, &c).unwrap().blades, Some(4));
        let other = Conditions {
            material: "other".into(),
            ..cond()
        };
        assert!(matching_scenario(&root, &other).is_none());
        // One replicate per point here; the matched scenario is its own.
        let m = matching_scenario(&root, &c).unwrap();
        assert_eq!(m.replicates.len(), 1);
        assert_eq!(m.replicates[0].0, m.name);
        std::fs::remove_dir_all(&root).unwrap();
    }
}
