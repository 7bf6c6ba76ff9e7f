//! `studies run --executor slurm` on a real Slurm: a two-scenario study as a job array, one of
//! whose tasks is killed (`kill -9` of the task's process, from its progress file) once it has
//! a checkpoint. The run must resubmit that scenario, the new task must resume from the
//! checkpoint, and every result must equal the local pool's run of the same study bit for bit
//! (the cost columns aside: wall time and throughput differ between any two runs).
//! `studies collect` on a directory with a scenario missing must name it.
//!
//! It needs a running Slurm (`.ci/run` starts a single-node one with `.ci/slurm.sh start`;
//! `eval "$(.ci/slurm.sh env)"` points the clients at it) and fails without one;
//! `FEEDTWIN_SKIP_SLURM=1` skips it on purpose.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;

use common::{ok, studies};

const SKIP: &str = "FEEDTWIN_SKIP_SLURM";

/// The scenario whose task is killed.
const KILLED: &str = "s243_r35_free_rep0";
const NAMES: [&str; 2] = ["s243_r3_free_rep0", KILLED];
/// What a run cost, which differs between any two runs.
const COST: [&str; 3] = [
    "wall_seconds",
    "particle_steps_per_s",
    "feed_particle_steps_per_s",
];

/// summary.csv without its cost columns.
fn results_of(csv: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let keep: Vec<bool> = header.iter().map(|h| !COST.contains(h)).collect();
    assert_eq!(
        keep.iter().filter(|k| !**k).count(),
        COST.len(),
        "{header:?}"
    );
    text.lines()
        .map(|l| {
            l.split(',')
                .zip(&keep)
                .filter(|(_, k)| **k)
                .map(|(f, _)| f)
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect()
}

fn summary_json(dir: &Path) -> serde_json::Value {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    for k in COST {
        v["summary"][k] = serde_json::Value::Null;
    }
    v
}

#[test]
fn a_killed_task_is_resubmitted_resumes_and_matches_the_local_pool() {
    if common::skipped(SKIP, "slurm_e2e") {
        return;
    }
    assert!(
        ok(Command::new("sbatch").arg("--version")),
        "sbatch is not installed: `.ci/slurm.sh start` installs and starts a single-node Slurm \
         (.ci/run does), or set {SKIP}=1 to skip this test"
    );
    common::require_slurm();
    let t0 = Instant::now();
    let d: PathBuf = std::env::temp_dir().join(format!("feedtwin-slurm-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let file = d.join("slurm.toml");
    std::fs::write(
        &file,
        common::short_study("slurm", "3, 35", 0.05, 0.15, 0.05),
    )
    .unwrap();
    let (local, cluster) = (d.join("local"), d.join("cluster"));

    // The local pool's run, beside the cluster's: the reference.
    let mut reference = studies()
        .arg("run")
        .arg(&file)
        .args(["--jobs", "1", "--out"])
        .arg(&local)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let log = d.join("run.err");
    let mut run = studies()
        .arg("run")
        .arg(&file)
        .args([
            "--executor",
            "slurm",
            "--cpus-per-task",
            "1",
            "--poll",
            "0.3",
        ])
        .arg("--out")
        .arg(&cluster)
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .unwrap();

    // The killed scenario's task, once it has a checkpoint: its process from its progress file.
    let dir = cluster.join(KILLED);
    let pid = loop {
        assert!(
            t0.elapsed() < Duration::from_secs(180),
            "{KILLED} never checkpointed: {}",
            std::fs::read_to_string(&log).unwrap_or_default()
        );
        assert!(
            run.try_wait().unwrap().is_none(),
            "the run ended before its task was killed: {}",
            std::fs::read_to_string(&log).unwrap_or_default()
        );
        let progress = std::fs::read_to_string(dir.join("progress.json")).ok();
        let pid = progress
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| v["pid"].as_u64());
        if let Some(pid) = pid
            && dir.join("checkpoint.bin").exists()
        {
            break pid;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(ok(Command::new("kill").args(["-9", &pid.to_string()])));
    assert!(run.wait().unwrap().success(), "{}", {
        std::fs::read_to_string(&log).unwrap()
    });
    let err = std::fs::read_to_string(&log).unwrap();
    assert!(
        err.contains(&format!("{KILLED}: task"))
            && err.contains("resubmitting from its checkpoint (attempt 2 of 3)"),
        "the killed task was resubmitted: {err}"
    );
    // Two submissions: both scenarios, then the killed one alone; its task resumed.
    let jobs = std::fs::read_to_string(cluster.join("slurm/jobs.txt")).unwrap();
    let lines: Vec<&str> = jobs.lines().collect();
    assert_eq!(lines.len(), 2, "{jobs}");
    assert!(
        lines[0].ends_with(" 0,1") && lines[1].ends_with(" 1"),
        "{jobs}"
    );
    let second = lines[1].split(' ').next().unwrap();
    let out = std::fs::read_to_string(cluster.join(format!("slurm/{second}_1.out"))).unwrap();
    let from: f64 = out
        .lines()
        .find_map(|l| l.strip_prefix(&format!("{KILLED}: resuming from t = ")))
        .and_then(|t| t.trim_end_matches(" s").parse().ok())
        .unwrap_or_else(|| panic!("the resubmitted task did not resume: {out}"));
    assert!(from > 0.0, "{out}");

    // Bit for bit the local pool's results.
    assert!(reference.wait().unwrap().success(), "the local run");
    for name in NAMES {
        for f in ["timeseries.csv", "exits.csv"] {
            assert_eq!(
                std::fs::read(cluster.join(name).join(f)).unwrap(),
                std::fs::read(local.join(name).join(f)).unwrap(),
                "{name}/{f}"
            );
        }
        assert_eq!(
            summary_json(&cluster.join(name)),
            summary_json(&local.join(name)),
            "{name}/summary.json"
        );
    }
    let (a, b) = (
        results_of(&cluster.join("summary.csv")),
        results_of(&local.join("summary.csv")),
    );
    assert_eq!(a.len(), 3, "header and two rows");
    assert_eq!(a, b, "summary.csv");
    assert!(cluster.join("report.md").exists());

    // `studies collect` names what is missing.
    let partial = d.join("partial");
    std::fs::create_dir_all(partial.join("slurm")).unwrap();
    std::fs::copy(
        cluster.join("slurm/study.toml"),
        partial.join("slurm/study.toml"),
    )
    .unwrap();
    std::fs::create_dir_all(partial.join(NAMES[0])).unwrap();
    std::fs::copy(
        cluster.join(NAMES[0]).join("summary.json"),
        partial.join(NAMES[0]).join("summary.json"),
    )
    .unwrap();
    let o = studies().arg("collect").arg(&partial).output().unwrap();
    let msg = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{msg}");
    assert!(
        msg.contains(&format!("1 of 2 scenarios have no result: {KILLED}")),
        "{msg}"
    );
    assert!(!partial.join("summary.csv").exists());
    let o = studies().arg("collect").arg(&cluster).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    println!("slurm_e2e: {:.1} s", t0.elapsed().as_secs_f64());
    let _ = std::fs::remove_dir_all(&d);
}
