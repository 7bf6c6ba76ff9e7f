//! End-to-end test of `studies tui` in a real terminal: tmux runs the built binary on a study
//! of two short scenarios (a shallow bed of the free powder, 0.3 s of feeding, some seconds
//! each), the test reads the screen with `capture-pane` until the scenarios have finished,
//! checks the gauges, sparklines and the results table, quits with `q` and checks that the shell
//! got its screen back, that the result files are on disk, and that `studies run` of the same
//! study finds them done. What the study simulates does not matter here, only that it runs
//! live; `tui/tests/front_door.rs` resolves the shipped examples' names.
//!
//! It needs tmux (`.ci/run` installs it) and fails without it; `FEEDTWIN_SKIP_TMUX=1` skips it
//! on purpose, and the test says so.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

mod common;

use common::Tmux;

/// The variable that skips this test when set (to anything but empty or `0`).
const SKIP: &str = "FEEDTWIN_SKIP_TMUX";

#[test]
fn tui_runs_a_study_in_tmux_and_restores_terminal() {
    if common::skipped(SKIP, "tui_e2e") {
        return;
    }
    common::require_tmux();
    let bin = Path::new(env!("CARGO_BIN_EXE_studies"));
    let scratch =
        PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("tui_e2e_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&scratch);
    std::fs::create_dir_all(&scratch).expect("scratch directory");
    std::fs::write(
        scratch.join("e2e.toml"),
        common::short_study("e2e", "3, 35", 0.1, 0.3, 0.1),
    )
    .expect("study file");
    let out = scratch.join("out");

    let tmux = Tmux::shell(format!("feedtwin-e2e-{}", std::process::id()), 100, "");
    let command = format!(
        "cd '{}' && '{}' tui e2e.toml --out '{}' --jobs 2",
        scratch.display(),
        bin.display(),
        out.display()
    );
    tmux.keys(&[&command, "Enter"]);

    let failed =
        |s: &str| s.contains(" failed ") || s.contains("runner error") || s.contains("Error:");
    // The header counts finished scenarios; the status line says when the study is written.
    let screen = tmux.wait_for(
        "the study to finish",
        Duration::from_secs(900),
        |s| s.contains("2/2 done") && s.contains("every scenario finished; wrote"),
        failed,
    );
    println!("overview:\n{screen}");
    assert!(screen.contains("1 Scenarios│2 Results"), "tab bar");
    // gauges: full, labelled 100 %, in the scenario rows
    let rows: Vec<&str> = screen
        .lines()
        .filter(|l| l.contains("_rep0") && l.contains("done"))
        .collect();
    assert!(rows.len() >= 2, "two list rows:\n{screen}");
    assert!(
        rows.iter()
            .filter(|r| r.contains("100%") && r.contains('█'))
            .count()
            >= 2,
        "gauges:\n{screen}"
    );
    // sparklines: the panel, a mean/sd title and bars of several heights
    assert!(screen.contains("Mass flow"), "sparkline panel:\n{screen}");
    assert!(
        screen.contains(" mean ") && screen.contains(" sd "),
        "mean and sd:\n{screen}"
    );
    // The study primes its screws, so its flow rises from zero: the bars have at least
    // two levels.
    let lines: Vec<&str> = screen.lines().collect();
    let title = lines
        .iter()
        .position(|l| l.contains("_rep0 done mean"))
        .unwrap_or_else(|| panic!("no sparkline title:\n{screen}"));
    // a slot is 3 to 8 rows (taller when the list leaves room); the bars are below the title
    let bars = lines[title + 1..(title + 9).min(lines.len())].concat();
    let mut levels: Vec<char> = bars.chars().filter(|c| "▁▂▃▄▅▆▇█".contains(*c)).collect();
    levels.sort();
    levels.dedup();
    assert!(
        levels.len() >= 2,
        "sparkline bars of several heights:\n{screen}"
    );

    // the results table has both rows with numbers
    tmux.keys(&["2"]);
    let table = tmux.wait_for(
        "the results table",
        Duration::from_secs(10),
        |s| s.contains("mean") && s.contains("kg/h") && s.contains("(2 of 2)"),
        failed,
    );
    println!("results:\n{table}");
    let rows: Vec<&str> = table.lines().filter(|l| l.contains("s243_r")).collect();
    assert_eq!(rows.len(), 2, "{table}");
    for r in &rows {
        assert!(r.contains("free") && r.contains("243"), "{r}");
        assert!(
            r.chars().filter(char::is_ascii_digit).count() > 6,
            "numbers in {r}"
        );
    }

    // the detail view draws the charts
    tmux.keys(&["4"]);
    tmux.wait_for(
        "the detail view",
        Duration::from_secs(10),
        |s| s.contains("Mass flow (kg/h) vs time (s)") && s.contains("Region forces"),
        failed,
    );

    // quit: the alternate screen is left, the prompt is back, the exit message printed
    tmux.keys(&["q"]);
    let after = tmux.wait_for(
        "the shell prompt after quitting",
        Duration::from_secs(20),
        |s| s.contains("study finished; results in") && s.trim_end().ends_with("E2E-PROMPT$"),
        |_| false,
    );
    println!("after quitting:\n{after}");
    assert!(!after.contains("Scenarios│"), "UI left on screen:\n{after}");
    let alt = tmux.cmd(&["display-message", "-p", "-t", "e2e", "#{alternate_on}"]);
    assert_eq!(
        String::from_utf8_lossy(&alt.stdout).trim(),
        "0",
        "still on the alternate screen"
    );
    // raw mode is off: the shell echoes what is typed
    tmux.keys(&["echo restored-$((40+2))", "Enter"]);
    tmux.wait_for(
        "the shell to echo",
        Duration::from_secs(10),
        |s| s.contains("restored-42"),
        |_| false,
    );

    // the same result files as `studies run`: the study tables and each scenario's files
    for f in ["summary.csv", "report.md"] {
        assert!(out.join(f).is_file(), "{f} in {}", out.display());
    }
    let csv = std::fs::read_to_string(out.join("summary.csv")).expect("summary.csv");
    assert_eq!(csv.lines().count(), 3, "header and two rows:\n{csv}");
    for name in ["s243_r3_free_rep0", "s243_r35_free_rep0"] {
        assert!(csv.contains(name), "{name} in summary.csv:\n{csv}");
        for f in ["summary.json", "timeseries.csv"] {
            let p = out.join(name).join(f);
            assert!(p.is_file(), "{} missing", p.display());
        }
    }

    // `studies run` of the same study finds both scenarios done and exits 0
    let rerun = Command::new(bin)
        .current_dir(&scratch)
        .args(["run", "e2e.toml", "--out"])
        .arg(&out)
        .output()
        .expect("run studies");
    let err = String::from_utf8_lossy(&rerun.stderr);
    assert!(rerun.status.success(), "studies run:\n{err}");
    assert_eq!(err.matches("already done,").count(), 2, "{err}");
    let _ = std::fs::remove_dir_all(&scratch);
}
