//! `studies diagnose --executor slurm` on a real Slurm: a diagnosis of a short study (a
//! measured set synthesized with a hidden wall friction) whose baseline and sensitivity runs go
//! as one job array and whose refinement rounds as one array each. Its `diagnosis.json` and
//! every run's results must equal those of the same diagnosis run on this machine bit for bit
//! (the cost columns aside), and a rerun of the Slurm command must reuse every run without
//! submitting anything.
//!
//! It needs a running Slurm (`.ci/run` starts a single-node one with `.ci/slurm.sh start`;
//! `eval "$(.ci/slurm.sh env)"` points the clients at it) and fails without one;
//! `FEEDTWIN_SKIP_SLURM=1` skips it on purpose.

use std::path::{Path, PathBuf};
use std::process::Output;

mod common;

use common::{short_study, studies};

const SKIP: &str = "FEEDTWIN_SKIP_SLURM";

fn diagnose(study: &Path, measured: &Path, work: &Path, extra: &[&str]) -> Output {
    let o = studies()
        .args(["diagnose", "--refine", "1", "--no-propose", "--jobs", "2"])
        .arg("--study")
        .arg(study)
        .arg("--measured")
        .arg(measured)
        .arg("--work")
        .arg(work)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "studies diagnose {extra:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// Every scenario's `summary.json` under `work`, by its path below `work`, without the cost
/// fields (wall time and throughput differ between any two runs) and the thread count (a
/// Slurm task runs on its `--cpus-per-task`, the local pool splits its `--jobs`; results do
/// not depend on it).
fn results(work: &Path) -> Vec<(PathBuf, serde_json::Value)> {
    let mut out = Vec::new();
    let mut stack = vec![work.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().is_some_and(|n| n == "summary.json") {
                let mut v: serde_json::Value =
                    serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
                for k in [
                    "wall_seconds",
                    "particle_steps_per_s",
                    "feed_particle_steps_per_s",
                ] {
                    v["summary"][k] = serde_json::Value::Null;
                }
                v["summary"]["threads"] = serde_json::Value::Null;
                v["scenario"]["threads"] = serde_json::Value::Null;
                out.push((p.strip_prefix(work).unwrap().to_path_buf(), v));
            }
        }
    }
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

#[test]
fn a_diagnosis_on_slurm_equals_the_local_one() {
    if common::skipped(SKIP, "a_diagnosis_on_slurm_equals_the_local_one") {
        return;
    }
    common::require_slurm();
    let root = Path::new(env!("CARGO_TARGET_TMPDIR")).join("diagnose-slurm");
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    let study = root.join("study.toml");
    std::fs::write(&study, short_study("diag-slurm", "3", 0.05, 0.8, 0.2)).unwrap();
    let measured = root.join("measured");
    // 0.38 J/m² at 1 mm is 0.9 J/m² on the 3 mm spheres under the presets' k = 0.78: a hidden
    // cohesion strong enough that the diagnosis refines its candidate.
    let o = studies()
        .arg("synthesize")
        .arg("--study")
        .arg(&study)
        .args(["--hidden", "cohesion=0.38", "--jobs", "2", "--out"])
        .arg(&measured)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "studies synthesize: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let local = root.join("local");
    diagnose(&study, &measured, &local, &[]);
    let on_slurm = root.join("slurm");
    let slurm_args = ["--executor", "slurm", "--poll", "0.5"];
    let o = diagnose(&study, &measured, &on_slurm, &slurm_args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("submitted array job"), "{err}");
    let batches: Vec<String> = std::fs::read_dir(on_slurm.join("slurm"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".json"))
        .collect();
    for round in ["probes-", "refine-1-"] {
        assert!(
            batches.iter().any(|n| n.starts_with(round)),
            "no batch {round}: {batches:?}"
        );
    }
    let read = |d: &Path| std::fs::read_to_string(d.join("diagnosis.json")).unwrap();
    assert_eq!(read(&on_slurm), read(&local));
    let (a, b) = (results(&on_slurm), results(&local));
    // The baseline, three sensitivity runs and at least one refinement run.
    assert!(a.len() >= 5, "{} runs", a.len());
    assert_eq!(
        a.iter().map(|r| &r.0).collect::<Vec<_>>(),
        b.iter().map(|r| &r.0).collect::<Vec<_>>()
    );
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.1, y.1, "{}", x.0.display());
    }
    // A rerun finds every run done and submits nothing.
    let o = diagnose(&study, &measured, &on_slurm, &slurm_args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("submitted array job"), "{err}");
    assert_eq!(read(&on_slurm), read(&local));
    let _ = std::fs::remove_dir_all(&root);
}
