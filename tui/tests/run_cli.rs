//! `studies run` through the binary: a tiny study end to end (files, table, exit code), a
//! study file error reported before anything runs, and `kill -9` in the middle of a study:
//! nothing finished is lost, no partial file is read as a result, and the rerun resumes the
//! interrupted scenario from its checkpoint to the result of an uninterrupted run; then
//! `replicates = 2` over a finished run adds only the second replicate and reports the
//! point's interval.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

mod common;

use common::studies;

/// Two scenarios of a few seconds each.
fn study() -> String {
    common::short_study("cli", "3, 35", 0.1, 0.3, 0.05)
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("feedtwin-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn summaries(out: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(out)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.path().join("summary.json"))
                .filter(|p| p.exists())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

#[test]
fn a_bad_study_file_is_refused_before_anything_runs() {
    let d = dir("bad");
    let f = d.join("bad.toml");
    std::fs::write(&f, study().replace("feed_s = 0.3", "feed_sec = 0.3")).unwrap();
    let o = studies()
        .arg("run")
        .arg(&f)
        .arg("--out")
        .arg(d.join("out"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("bad.toml:17:1"), "{err}");
    assert!(err.contains("did you mean `feed_s`"), "{err}");
    assert!(!d.join("out").exists(), "nothing was started");
}

/// The simulated time the rerun says `scenario` resumed from, if it resumed.
fn resumed_from(stderr: &str, scenario: &str) -> Option<f64> {
    let tail = stderr
        .lines()
        .find_map(|l| l.split_once(&format!("{scenario}: resuming from t = ")))?
        .1;
    tail.trim_end_matches(" s").parse().ok()
}

#[test]
fn kill_9_loses_nothing_finished_and_the_rerun_resumes() {
    let d = dir("kill");
    let f = d.join("cli.toml");
    std::fs::write(&f, study()).unwrap();
    let out = d.join("out");
    // The second scenario alone, uninterrupted, beside the run that is killed: what the
    // resumed scenario must reproduce.
    let alone = d.join("cli-alone.toml");
    std::fs::write(&alone, study().replace("ratio = [3, 35]", "ratio = [35]")).unwrap();
    let whole = d.join("whole");
    let mut reference = studies()
        .arg("run")
        .arg(&alone)
        .args(["--jobs", "1", "--out"])
        .arg(&whole)
        .stderr(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // One worker: the scenarios run one after the other, so the first finishes while the
    // second is running when the process is killed.
    let mut child = studies()
        .arg("run")
        .arg(&f)
        .args(["--jobs", "1", "--out"])
        .arg(&out)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let second = "s243_r35_free_rep0";
    let t0 = Instant::now();
    // Killed once the first scenario has finished and the second has a checkpoint.
    while summaries(&out).is_empty() || !out.join(second).join("checkpoint.bin").exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(900),
            "the first scenario never finished or the second never checkpointed"
        );
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it was killed"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let done = summaries(&out);
    assert_eq!(done.len(), 1, "exactly the finished scenario has a summary");
    let first: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&done[0]).unwrap()).unwrap();
    assert!(first["summary"]["mass_out_kg"].as_f64().unwrap() > 0.0);
    // The rerun skips the finished scenario, resumes the other and completes the study.
    let o = studies()
        .arg("run")
        .arg(&f)
        .args(["--jobs", "1", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("already done"), "{err}");
    let from = resumed_from(&err, second);
    assert!(
        from.is_some_and(|t| t > 0.0),
        "{second} resumed from its checkpoint: {err}"
    );
    assert_eq!(summaries(&out).len(), 2);
    // The resumed scenario's results are the uninterrupted run's, byte for byte.
    assert!(reference.wait().unwrap().success(), "the reference run");
    for file in ["timeseries.csv", "exits.csv"] {
        assert_eq!(
            std::fs::read(out.join(second).join(file)).unwrap(),
            std::fs::read(whole.join(second).join(file)).unwrap(),
            "{file} of the resumed run"
        );
    }
    let summary = |dir: &Path| -> serde_json::Value {
        let p = dir.join(second).join("summary.json");
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        // What the run cost differs between any two runs.
        for k in [
            "wall_seconds",
            "particle_steps_per_s",
            "feed_particle_steps_per_s",
        ] {
            v["summary"][k] = serde_json::Value::Null;
        }
        v
    };
    assert_eq!(summary(&out), summary(&whole));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("s243_r3_free_rep0") && stdout.contains("s243_r35_free_rep0"),
        "{stdout}"
    );
    for file in ["summary.csv", "report.md"] {
        assert!(out.join(file).exists(), "{file}");
    }
    let csv = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "header and two rows: {csv}");
    let s = out.join("s243_r3_free_rep0");
    for file in [
        "timeseries.csv",
        "exits.csv",
        "mass_flow.png",
        "feed_factor.png",
        "bed_feed_start.png",
        "bed_end.png",
    ] {
        assert!(s.join(file).exists(), "{file}");
    }
    // Without replicates points.csv has one row per point and no interval.
    let points = std::fs::read_to_string(out.join("points.csv")).unwrap();
    let row: Vec<&str> = points.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(
        row[..7],
        ["s243_r3_free", "free", "243", "3", "0.3", "1", "1"]
    );
    assert_eq!(
        row[8..11],
        ["", "", ""],
        "no interval of one replicate: {points}"
    );
    replicates_reuse_the_finished_run(&d, &whole);
    let _ = std::fs::remove_dir_all(&d);
}

/// `replicates = 2` over the point `whole` holds one run of (seed 1): the finished replicate
/// is taken as it is, only the second (seed 2) runs, the point's spread is printed when it
/// ends, and `points.csv` holds the mean and interval of the two (t_{0.975,1} = 12.7062047,
/// Montgomery, Design and Analysis of Experiments, Appendix Table II, to its 3 decimals).
fn replicates_reuse_the_finished_run(d: &Path, whole: &Path) {
    let two = d.join("cli-two.toml");
    let text = study()
        .replace("ratio = [3, 35]", "ratio = [35]")
        .replace("name = \"cli\"", "name = \"cli\"\nreplicates = 2");
    std::fs::write(&two, text).unwrap();
    let o = studies()
        .arg("run")
        .arg(&two)
        .args(["--jobs", "1", "--out"])
        .arg(whole)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("s243_r35_free_rep0: already done"), "{err}");
    assert!(err.contains("s243_r35_free_rep1: done,"), "{err}");
    let flow = |rep: &str| -> f64 {
        let p = whole
            .join(format!("s243_r35_free_{rep}"))
            .join("summary.json");
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        assert_eq!(v["scenario"]["seed"], if rep == "rep0" { 1 } else { 2 });
        v["summary"]["mean_flow_kg_h"].as_f64().unwrap()
    };
    let (a, b) = (flow("rep0"), flow("rep1"));
    // n = 2: sd = |a - b| / √2, so the half-width t sd / √2 is t |a - b| / 2.
    let (mean, hw) = ((a + b) / 2.0, 12.706_204_7 * (a - b).abs() / 2.0);
    let line = format!(
        "point s243_r35_free: mean flow {mean:.2} ± {hw:.2} kg/h (95 % CI) over 2 replicates, \
         replicates {:.2}-{:.2} kg/h",
        a.min(b),
        a.max(b)
    );
    assert!(err.contains(&line), "{line} in:\n{err}");
    let points = std::fs::read_to_string(whole.join("points.csv")).unwrap();
    assert_eq!(points.lines().count(), 2, "{points}");
    let row: Vec<&str> = points.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(
        row[..7],
        ["s243_r35_free", "free", "243", "35", "0.3", "2", "1 2"]
    );
    let col = |k: usize| row[k].parse::<f64>().unwrap();
    assert!(
        (col(7) - mean).abs() < 1e-9 * mean.abs().max(1.0),
        "{points}"
    );
    assert!(
        (col(9) - (mean - hw)).abs() < 1e-6 * hw.max(1.0),
        "{points}"
    );
    assert!(
        (col(10) - (mean + hw)).abs() < 1e-6 * hw.max(1.0),
        "{points}"
    );
    let report = std::fs::read_to_string(whole.join("report.md")).unwrap();
    assert!(
        report.contains("| s243_r35_free | free | 243 | 35 | 0.3 | 2/2 | 1 2 |"),
        "{report}"
    );
}
