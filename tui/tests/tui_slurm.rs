//! `studies tui --executor slurm` in a real terminal on a real Slurm: tmux runs the built
//! binary on a two-scenario study submitted as a job array; the screen must show a scenario
//! running (its state and phase, read from the task's progress file) before both are done and
//! the study is written, refuse `p` on it with a line saying so and never show it paused, and
//! draw each scenario's mass-flow sparkline from the samples its task writes, while it runs
//! (a mean so far) and once done (its last flow that of its time series; the samples file
//! equal to the time series' columns);
//! quitting restores the shell, the submission's files are those of `studies run --executor
//! slurm` (one array job, both scenarios), and `studies run` of the same study finds both done.
//! A second study of one scenario is cancelled with `c` while it runs: its task must end
//! without being resubmitted, the UI show it cancelled, and its checkpoint stay.
//!
//! It needs tmux and a running Slurm (`.ci/run` installs tmux and starts a single-node Slurm;
//! by hand `.ci/slurm.sh start` and `eval "$(.ci/slurm.sh env)"`) and fails without them;
//! `FEEDTWIN_SKIP_SLURM=1` or `FEEDTWIN_SKIP_TMUX=1` skips it on purpose.

use std::path::PathBuf;
use std::process::Command;
use std::thread::sleep;
use std::time::{Duration, Instant};

mod common;

use common::Tmux;

const SKIP: [&str; 2] = ["FEEDTWIN_SKIP_SLURM", "FEEDTWIN_SKIP_TMUX"];

const NAMES: [&str; 2] = ["s243_r3_free_rep0", "s243_r35_free_rep0"];

#[test]
fn tui_follows_a_study_running_on_slurm() {
    if SKIP.iter().any(|v| common::skipped(v, "tui_slurm")) {
        return;
    }
    common::require_tmux();
    common::require_slurm();
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_studies"));
    let scratch = std::env::temp_dir().join(format!("feedtwin-tui-slurm-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&scratch);
    std::fs::create_dir_all(&scratch).unwrap();
    let file = scratch.join("study.toml");
    std::fs::write(
        &file,
        common::short_study("tui-slurm", "3, 35", 0.05, 0.15, 0.05),
    )
    .unwrap();
    let out = scratch.join("out");

    // The tasks' clients and the UI's need the same Slurm: pass SLURM_CONF through.
    let conf = std::env::var("SLURM_CONF").unwrap_or_default();
    let tmux = Tmux::shell(
        format!("feedtwin-tui-slurm-{}", std::process::id()),
        110,
        &format!("SLURM_CONF='{conf}'"),
    );
    let command = format!(
        "'{}' tui '{}' --out '{}' --executor slurm --cpus-per-task 1 --poll 0.3",
        bin.display(),
        file.display(),
        out.display()
    );
    tmux.keys(&[&command, "Enter"]);

    let t0 = Instant::now();
    let mut saw_running = None;
    let mut saw_submitted = false;
    let mut refused = None;
    let mut saw_flowing = None;
    let screen = loop {
        let s = tmux.capture();
        assert!(
            !s.contains("runner error") && !s.contains(" failed ") && !s.contains("Error:"),
            "{s}"
        );
        assert!(
            !s.lines()
                .any(|l| l.contains("_rep0") && l.contains("paused")),
            "nothing pauses a Slurm task:\n{s}"
        );
        // A scenario row with its state and the phase its task reported.
        if saw_running.is_none()
            && s.lines().any(|l| {
                l.contains("_rep0")
                    && l.contains("running")
                    && ["fill", "settle", "prime", "start", "feed"]
                        .iter()
                        .any(|p| l.contains(p))
            })
        {
            saw_running = Some(s.clone());
            // The selected (first) scenario runs: `p` is refused, with what can be done.
            tmux.keys(&["p"]);
        }
        // A running scenario's sparkline title with the mean of the samples so far.
        if saw_flowing.is_none()
            && s.lines()
                .any(|l| l.contains("_rep0 running mean ") && !l.contains("running mean –"))
        {
            saw_flowing = Some(s.clone());
        }
        if refused.is_none() && s.contains("cannot pause a Slurm scenario from the TUI") {
            refused = Some(s.clone());
        }
        saw_submitted |= s.contains("submitted array job");
        if s.contains("2/2 done") && s.contains("every scenario finished; wrote") {
            break s;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "timed out waiting for the study; screen:\n{s}"
        );
        sleep(Duration::from_millis(200));
    };
    println!("running:\n{}", saw_running.as_deref().unwrap_or("-"));
    println!("done:\n{screen}");
    assert!(
        saw_running.is_some(),
        "no scenario was ever shown running with its phase"
    );
    assert!(
        saw_submitted,
        "the submission was never shown in the status line"
    );
    let rows = screen
        .lines()
        .filter(|l| l.contains("_rep0") && l.contains("done") && l.contains("100%"))
        .count();
    assert!(rows >= 2, "two rows done at 100 %:\n{screen}");
    println!("flowing:\n{}", saw_flowing.as_deref().unwrap_or("-"));
    assert!(
        saw_flowing.is_some(),
        "no running scenario's sparkline ever showed its samples"
    );
    let refused = refused.expect("`p` on a running Slurm scenario said nothing");
    assert!(
        refused.contains("; c cancels it"),
        "the refusal names what can be done:\n{refused}"
    );

    // Each task's samples file holds its run's samples as its time series does, and the
    // sparklines were drawn from them: each scenario's slot shows its mean so far and, as
    // `now`, its time series' last mass flow.
    for name in NAMES {
        let dir = out.join(name);
        let ts = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
        let want: Vec<String> = ts
            .lines()
            .skip(1)
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                [f[0], f[2], f[3], f[4]].join(",")
            })
            .collect();
        assert!(!want.is_empty(), "{name}: a time series");
        let live = std::fs::read_to_string(dir.join("samples.live")).unwrap();
        let mut lines = live.lines();
        assert!(lines.next().unwrap().starts_with("# "), "{live}");
        assert_eq!(lines.collect::<Vec<_>>(), want, "{name}: samples.live");
        let last: f64 = want
            .last()
            .unwrap()
            .split(',')
            .nth(1)
            .unwrap()
            .parse()
            .unwrap();
        let slot = screen
            .lines()
            .find(|l| l.contains(&format!("{name} done mean ")))
            .unwrap_or_else(|| panic!("{name}: no sparkline title:\n{screen}"));
        assert!(
            !slot.contains("mean –") && slot.contains(&format!("now {last:.2}")),
            "{name}: mean and last flow {last:.2}: {slot}"
        );
    }

    tmux.keys(&["q"]);
    let t = Instant::now();
    loop {
        let s = tmux.capture();
        if s.contains("study finished; results in") && s.trim_end().ends_with("E2E-PROMPT$") {
            break;
        }
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "after quitting:\n{s}"
        );
        sleep(Duration::from_millis(200));
    }

    // The submission's files, as `studies run --executor slurm` writes them: one array job of
    // both scenarios.
    let jobs = std::fs::read_to_string(out.join("slurm/jobs.txt")).unwrap();
    assert_eq!(jobs.lines().count(), 1, "{jobs}");
    assert!(jobs.trim_end().ends_with(" 0,1"), "{jobs}");
    let csv = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "{csv}");
    let rerun = Command::new(&bin)
        .arg("run")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&rerun.stderr);
    assert!(rerun.status.success(), "{err}");
    assert_eq!(err.matches("already done,").count(), 2, "{err}");
    for name in NAMES {
        assert!(out.join(name).join("summary.json").is_file(), "{name}");
    }
    println!("tui_slurm: {:.1} s", t0.elapsed().as_secs_f64());
    let _ = std::fs::remove_dir_all(&scratch);
}

#[test]
fn cancel_ends_a_slurm_task_without_resubmitting_it() {
    if SKIP.iter().any(|v| common::skipped(v, "tui_slurm")) {
        return;
    }
    common::require_tmux();
    common::require_slurm();
    let t0 = Instant::now();
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_studies"));
    let scratch =
        std::env::temp_dir().join(format!("feedtwin-tui-slurm-cancel-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&scratch);
    std::fs::create_dir_all(&scratch).unwrap();
    let file = scratch.join("study.toml");
    std::fs::write(
        &file,
        common::short_study("tui-slurm-cancel", "35", 0.05, 0.15, 0.05),
    )
    .unwrap();
    let out = scratch.join("out");
    let conf = std::env::var("SLURM_CONF").unwrap_or_default();
    let tmux = Tmux::shell(
        format!("feedtwin-tui-slurm-cancel-{}", std::process::id()),
        110,
        &format!("SLURM_CONF='{conf}'"),
    );
    tmux.keys(&[
        &format!(
            "'{}' tui '{}' --out '{}' --executor slurm --cpus-per-task 1 --poll 0.3",
            bin.display(),
            file.display(),
            out.display()
        ),
        "Enter",
    ]);
    let name = "s243_r35_free_rep0";
    let bad =
        |s: &str| s.contains("runner error") || s.contains("Error:") || s.contains("1/1 done");
    tmux.wait_for(
        "the scenario running",
        Duration::from_secs(120),
        |s| s.lines().any(|l| l.contains(name) && l.contains("running")),
        bad,
    );
    tmux.keys(&["c"]);
    let screen = tmux.wait_for(
        "the scenario cancelled and the study ended",
        Duration::from_secs(60),
        |s| s.contains("1 failed/cancelled") && s.contains("some scenarios did not finish"),
        |s| bad(s) || s.contains("resubmitted"),
    );
    println!("cancelled:\n{screen}");
    assert!(
        screen
            .lines()
            .any(|l| l.contains(name) && l.contains("cancelled")),
        "{screen}"
    );
    // One submission, its task gone from the queue, no result; the scenario's directory (and
    // a checkpoint, if it had reached one) stays for a rerun.
    let jobs = std::fs::read_to_string(out.join("slurm/jobs.txt")).unwrap();
    assert_eq!(jobs.lines().count(), 1, "not resubmitted: {jobs}");
    let job = jobs.split(' ').next().unwrap();
    let q = Command::new("squeue")
        .args(["-h", "-r", "-j", job])
        .output()
        .unwrap();
    let queued = String::from_utf8_lossy(&q.stdout);
    assert!(
        queued.trim().is_empty() || !q.status.success(),
        "the task still queued: {queued}"
    );
    assert!(!out.join(name).join("summary.json").exists());
    assert!(out.join(name).join("progress.json").exists());
    tmux.keys(&["q"]);
    tmux.wait_for(
        "the shell",
        Duration::from_secs(20),
        |s| s.contains("study incomplete") && s.trim_end().ends_with("E2E-PROMPT$"),
        |_| false,
    );
    println!("tui_slurm cancel: {:.1} s", t0.elapsed().as_secs_f64());
    let _ = std::fs::remove_dir_all(&scratch);
}
