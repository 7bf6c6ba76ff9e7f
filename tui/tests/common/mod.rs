//! What the binary's end-to-end tests share: the `studies` command, a short study, a tmux
//! server of a test's own, the switches that skip a test on purpose, and the check that a
//! Slurm controller answers. Each test binary uses part of it.
#![allow(dead_code)]

use std::process::{Command, Output, Stdio};
use std::thread::sleep;
use std::time::{Duration, Instant};

/// A study of the quick preset on a shallow bed (0.3 % fill) of the free powder at 243 rpm
/// through the 30 mm barrel, a few seconds a scenario: what the binary's tests run when what
/// matters is the command around it, not the powder. `ratios` is the list inside `ratio = [...]`;
/// `feed_s` is on line 17 of the text.
pub fn short_study(
    name: &str,
    ratios: &str,
    settle_s: f64,
    feed_s: f64,
    checkpoint_s: f64,
) -> String {
    format!(
        r#"
[study]
name = "{name}"
[design]
kind = "full-factorial"
screw_rpm = [243]
ratio = [{ratios}]
material = ["free"]
[geometry]
name = "brabender"
[geometry.set]
barrel_length_mm = 30
[fidelity]
preset = "quick"
fill_pct = 0.3
settle_s = {settle_s}
feed_s = {feed_s}
startup_s = 0.05
checkpoint_s = {checkpoint_s}
"#
    )
}

/// The binary under test.
pub fn studies() -> Command {
    Command::new(env!("CARGO_BIN_EXE_studies"))
}

/// Runs `cmd` with its output discarded: whether it exited 0.
pub fn ok(cmd: &mut Command) -> bool {
    cmd.stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// Whether variable `var` (set to anything but empty or `0`) skips test `test`; says so.
pub fn skipped(var: &str, test: &str) -> bool {
    let on = std::env::var(var).is_ok_and(|v| !v.is_empty() && v != "0");
    if on {
        println!("SKIPPED {test}: {var} is set");
    }
    on
}

/// Panics unless a Slurm controller answers `sinfo`, saying how to start one.
pub fn require_slurm() {
    assert!(
        ok(Command::new("sinfo").arg("-h")),
        "no Slurm controller answers: start one with `.ci/slurm.sh start` and \
         `eval \"$(.ci/slurm.sh env)\"`, or set FEEDTWIN_SKIP_SLURM=1 to skip this test"
    );
}

/// Panics unless tmux is installed.
pub fn require_tmux() {
    assert!(
        Command::new("tmux").arg("-V").output().is_ok(),
        "tmux is not installed: install it (.ci/run does) or set FEEDTWIN_SKIP_TMUX=1 to skip \
         this test"
    );
}

/// A tmux server of its own (its own socket), killed when dropped.
pub struct Tmux {
    /// The server's socket name (`tmux -L`).
    pub socket: String,
}

impl Tmux {
    /// Starts a server on `socket` with one session `e2e`, `width` × 30 cells, running a plain
    /// bash whose prompt is `E2E-PROMPT$ ` (so "the terminal was restored" can be checked as
    /// "the prompt is back and no UI is on the screen") with `env` (`NAME='value' ...`, may be
    /// empty) in its environment.
    pub fn shell(socket: String, width: u16, env: &str) -> Tmux {
        let tmux = Tmux { socket };
        let started = tmux.cmd(&[
            "new-session",
            "-d",
            "-s",
            "e2e",
            "-x",
            &width.to_string(),
            "-y",
            "30",
            &format!("env PS1='E2E-PROMPT$ ' {env} bash --norc --noprofile"),
        ]);
        assert!(started.status.success(), "tmux new-session: {started:?}");
        tmux
    }

    /// Runs one tmux command on this server.
    pub fn cmd(&self, args: &[&str]) -> Output {
        Command::new("tmux")
            .arg("-L")
            .arg(&self.socket)
            .args(args)
            .output()
            .expect("run tmux")
    }

    /// The text of the `e2e` pane.
    pub fn capture(&self) -> String {
        String::from_utf8_lossy(&self.cmd(&["capture-pane", "-p", "-t", "e2e"]).stdout).into_owned()
    }

    /// Types `keys` into the `e2e` pane.
    pub fn keys(&self, keys: &[&str]) {
        let mut args = vec!["send-keys", "-t", "e2e"];
        args.extend_from_slice(keys);
        assert!(self.cmd(&args).status.success(), "tmux send-keys {keys:?}");
    }

    /// Captures the pane until `ok` holds (returns the screen) or `timeout` passes (panics
    /// with the last screen); panics at once when `bad` holds.
    pub fn wait_for(
        &self,
        what: &str,
        timeout: Duration,
        ok: impl Fn(&str) -> bool,
        bad: impl Fn(&str) -> bool,
    ) -> String {
        let t = Instant::now();
        loop {
            let screen = self.capture();
            if ok(&screen) {
                return screen;
            }
            assert!(!bad(&screen), "while waiting for {what}:\n{screen}");
            assert!(
                t.elapsed() < timeout,
                "timed out after {:.0} s waiting for {what}; screen:\n{screen}",
                timeout.as_secs_f64()
            );
            sleep(Duration::from_millis(300));
        }
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = self.cmd(&["kill-server"]);
    }
}
