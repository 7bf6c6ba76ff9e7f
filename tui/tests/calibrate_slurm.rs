//! `studies calibrate --executor slurm` on a real Slurm: a tiny calibration (the blade rheometer
//! on a shallow bed, one parameter, three design points, a hidden reference and the
//! verification run: three batches, five runs) whose runs go as job arrays. The task of the
//! first run seen with a checkpoint is killed (`kill -9` of its process, from its progress
//! file): it must be resubmitted within its batch, and every run's record, `calibration.json`
//! and `report.md` must still equal those of the same calibration run on this machine bit for
//! bit; a rerun of the Slurm command must reuse every run without submitting anything.
//!
//! It needs a running Slurm (`.ci/run` starts a single-node one with `.ci/slurm.sh start`;
//! `eval "$(.ci/slurm.sh env)"` points the clients at it) and fails without one;
//! `FEEDTWIN_SKIP_SLURM=1` skips it on purpose.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

mod common;

use common::studies;

const SKIP: &str = "FEEDTWIN_SKIP_SLURM";

/// Three design points and a reference of one seed each, on a 161-sphere bed whose blade
/// traverse is half a millimetre (each run a few seconds).
const CALIBRATION: &str = r#"
[calibration]
name = "slurm-cal"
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
bed_height_mm = 8
end_height_mm = 7.5
start_clearance_mm = 0
helix_angle_deg = -30
settle_ke_ratio = 1e-2

[[test]]
instrument = "blade"
reference = "hidden"
observables = ["bed_solid_fraction"]

[reference.hidden]
[reference.hidden.material]
surface_energy_j_m2 = 0.2

[design]
points = 3
"#;

fn calibrate(file: &Path, out: &Path, extra: &[&str]) -> Output {
    let o = studies()
        .arg("calibrate")
        .arg(file)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "studies calibrate {extra:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// Every `observables.json` below `dir`, by its path below `dir`.
fn records(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut found = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().is_some_and(|n| n == "observables.json") {
                found.push((
                    p.strip_prefix(dir).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                ));
            }
        }
    }
    found.sort();
    found
}

/// A run below `dir` whose task runs (its `progress.json` says so, with its pid) and has
/// written its checkpoint: the run's directory and the task's pid.
fn running_with_checkpoint(dir: &Path) -> Option<(PathBuf, u64)> {
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).ok()?.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().is_some_and(|n| n == "progress.json")
                && d.join("checkpoint.bin").exists()
            {
                let v: serde_json::Value =
                    serde_json::from_str(&std::fs::read_to_string(&p).ok()?).ok()?;
                if v["state"] == "running"
                    && let Some(pid) = v["pid"].as_u64()
                {
                    return Some((d, pid));
                }
            }
        }
    }
    None
}

#[test]
fn a_calibration_on_slurm_equals_the_local_one_bit_for_bit() {
    if common::skipped(SKIP, "calibrate_slurm") {
        return;
    }
    common::require_slurm();
    let t0 = Instant::now();
    let d = std::env::temp_dir().join(format!("feedtwin-calibrate-slurm-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let file = d.join("cal.toml");
    std::fs::write(&file, CALIBRATION).unwrap();
    let (local, cluster) = (d.join("local"), d.join("cluster"));

    let slurm = [
        "--executor",
        "slurm",
        "--cpus-per-task",
        "1",
        "--poll",
        "0.3",
    ];
    let log = d.join("cluster.err");
    let mut run = studies()
        .arg("calibrate")
        .arg(&file)
        .arg("--out")
        .arg(&cluster)
        .args(slurm)
        .stdout(Stdio::piped())
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .unwrap();
    // The first run seen with a checkpoint (the rheometer writes one before its first step):
    // its task is killed once, as a node failure or pre-emption would end it.
    let killed = loop {
        assert!(
            run.try_wait().unwrap().is_none(),
            "the calibration ended before a task was killed: {}",
            std::fs::read_to_string(&log).unwrap_or_default()
        );
        assert!(
            t0.elapsed() < Duration::from_secs(180),
            "no run checkpointed: {}",
            std::fs::read_to_string(&log).unwrap_or_default()
        );
        // NOTE: a task that ended between the look and the kill is passed over.
        if let Some((dir, pid)) = running_with_checkpoint(&cluster)
            && common::ok(Command::new("kill").args(["-9", &pid.to_string()]))
        {
            break dir;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let o = run.wait_with_output().unwrap();
    let err = std::fs::read_to_string(&log).unwrap();
    assert!(o.status.success(), "studies calibrate {slurm:?}: {err}");
    // The killed run's task ended without a result and was resubmitted once, in its batch.
    let label = killed.display().to_string();
    assert!(
        err.lines().any(|l| l.contains(&format!("{label}: task "))
            && l.contains("ended without a result")
            && l.contains("resubmitted (attempt 2 of 3)")),
        "the killed run ({label}) was resubmitted: {err}"
    );
    let mut resubmitted = Vec::new();
    for batch in ["reference", "round-1", "verify"] {
        assert!(
            err.contains(&format!("of {batch} -> ")),
            "{batch} went to Slurm: {err}"
        );
        let jobs = std::fs::read_to_string(cluster.join(format!("slurm/{batch}.jobs"))).unwrap();
        match jobs.lines().count() {
            1 => {}
            2 => resubmitted.push(batch),
            n => panic!("{batch}: {n} submissions: {jobs}"),
        }
    }
    assert_eq!(
        resubmitted.len(),
        1,
        "one batch submitted twice: {resubmitted:?}"
    );
    let runs = records(&cluster);
    assert_eq!(
        runs.len(),
        5,
        "reference, three points, verification: {runs:?}"
    );
    // Each run was a task of this binary: its progress file says so.
    for (rel, _) in &runs {
        let p = cluster.join(rel).with_file_name("progress.json");
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
        assert_eq!(v["state"], "done", "{}", p.display());
    }

    let o = calibrate(&file, &local, &["--jobs", "2"]);
    let local_out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert_eq!(records(&local), runs, "every run's record");
    for f in ["calibration.json", "report.md"] {
        assert_eq!(
            std::fs::read(cluster.join(f)).unwrap(),
            std::fs::read(local.join(f)).unwrap(),
            "{f}"
        );
    }

    // A rerun on Slurm finds every run done and submits nothing.
    let o = calibrate(&file, &cluster, &slurm);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("submitted array job"), "{err}");
    assert_eq!(err.matches("0 to run").count(), 3, "{err}");
    assert_eq!(String::from_utf8_lossy(&o.stdout), local_out);
    println!("calibrate_slurm: {:.1} s", t0.elapsed().as_secs_f64());
    let _ = std::fs::remove_dir_all(&d);
}
