//! The event stream of a running study: what the runner tells its front ends (the headless
//! progress printer and the terminal UI), and the controls a front end can send back. Events are
//! plain data sent over an `std::sync::mpsc` channel, so a front end never blocks a simulation.

use crate::results::ScenarioSummary;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicU8, Ordering};

/// What a study is made of, announced once before any scenario starts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioInfo {
    /// Position in the study (0-based), the key of every later event about it.
    pub index: usize,
    /// Directory-safe name, e.g. `s243_r15_poor_rep0`.
    pub name: String,
    /// Material name (a design factor level, e.g. `poor`), or `<material>_f<fill>` when the
    /// design varies the fill level (`Study::group_of`), so views grouped by material keep
    /// fill levels apart.
    pub material: String,
    /// Screw speed (rpm).
    pub screw_rpm: f64,
    /// Screw:agitator speed ratio.
    pub ratio: f64,
    /// Replicate number (0-based).
    pub replicate: u32,
    /// The design point's name (`s243_r15_poor`): the same for every replicate of a point.
    #[serde(default)]
    pub point: String,
    /// Simulated time the scenario will run to (s), settling included.
    pub end_time: f64,
}

/// One message from the runner.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// The study's scenarios, in order.
    StudyStarted {
        /// Study name.
        name: String,
        /// Output directory.
        out_dir: String,
        /// The scenarios.
        scenarios: Vec<ScenarioInfo>,
    },
    /// A scenario began (or resumed from a checkpoint at `from_time`).
    ScenarioStarted {
        /// Scenario index.
        index: usize,
        /// Simulated time it starts from (s), 0 for a fresh start.
        from_time: f64,
    },
    /// Progress of a running scenario.
    Progress {
        /// Scenario index.
        index: usize,
        /// Simulated time reached (s).
        sim_time: f64,
        /// Current phase, e.g. `fill`, `settle`, `feed`.
        phase: String,
        /// Particles in the simulation now.
        particles: usize,
        /// Recent throughput (particle-steps per wall-clock second).
        particle_steps_per_s: f64,
        /// Estimated wall-clock seconds left.
        eta_s: f64,
        /// The simulated time the scenario is now expected to end at (s): the estimate of
        /// [`ScenarioInfo::end_time`] until priming has ended, then exact.
        end_time: f64,
    },
    /// One observable sample during feeding.
    Sample {
        /// Scenario index.
        index: usize,
        /// Simulated time (s).
        time: f64,
        /// Mass flow (kg/h, seed Eq. 1).
        mass_flow_kg_h: f64,
        /// Hopper fill level (%, seed Eq. 2).
        fill_pct: f64,
        /// Feed factor (g/rev, seed Eq. 3).
        feed_factor_g_rev: f64,
    },
    /// A scenario finished; `resumed` is true when its results were already on disk.
    ScenarioFinished {
        /// Scenario index.
        index: usize,
        /// Its summary.
        summary: ScenarioSummary,
        /// True when the results were found on disk and the run was skipped.
        resumed: bool,
    },
    /// A scenario stopped with an error.
    ScenarioFailed {
        /// Scenario index.
        index: usize,
        /// The error, in words.
        message: String,
    },
    /// A scenario was cancelled from a front end (its last checkpoint is kept).
    ScenarioCancelled {
        /// Scenario index.
        index: usize,
    },
    /// Every scenario has ended; study-level outputs (summary.csv, report, plots) are written.
    StudyFinished {
        /// True when every scenario finished.
        ok: bool,
        /// Paths of the study-level files written.
        outputs: Vec<String>,
    },
    /// A line for the log.
    Log(String),
}

/// The fields of an [`Event::Progress`], borrowed, for front ends that read them together.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress<'a> {
    /// Scenario index.
    pub index: usize,
    /// Simulated time reached (s).
    pub sim_time: f64,
    /// Current phase.
    pub phase: &'a str,
    /// Particles in the simulation now.
    pub particles: usize,
    /// Recent throughput (particle-steps per wall-clock second).
    pub particle_steps_per_s: f64,
    /// Estimated wall-clock seconds left.
    pub eta_s: f64,
    /// The simulated time the scenario is now expected to end at (s).
    pub end_time: f64,
}

impl Event {
    /// The progress this event reports, if it is an [`Event::Progress`].
    pub fn progress(&self) -> Option<Progress<'_>> {
        match self {
            Event::Progress {
                index: i,
                sim_time: t,
                phase: name,
                particles: n,
                particle_steps_per_s: rate,
                eta_s: eta,
                end_time: end,
            } => Some(Progress {
                index: *i,
                sim_time: *t,
                phase: name,
                particles: *n,
                particle_steps_per_s: *rate,
                eta_s: *eta,
                end_time: *end,
            }),
            _ => None,
        }
    }
}

/// What a front end asks of one scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Command {
    /// Keep running.
    Run = 0,
    /// Stop stepping until resumed (the scenario keeps its thread and state).
    Pause = 1,
    /// Stop, keep the last checkpoint, report `ScenarioCancelled`.
    Cancel = 2,
}

/// Per-scenario command slots, shared between the runner (reads) and a front end (writes).
#[derive(Debug)]
pub struct Controls {
    slots: Vec<AtomicU8>,
}

impl Controls {
    /// `n` scenarios, all set to run.
    pub fn new(n: usize) -> Self {
        Self {
            slots: (0..n).map(|_| AtomicU8::new(Command::Run as u8)).collect(),
        }
    }
    /// Sets the command of scenario `index` (ignored when out of range).
    pub fn set(&self, index: usize, c: Command) {
        if let Some(s) = self.slots.get(index) {
            s.store(c as u8, Ordering::Relaxed);
        }
    }
    /// Cancels every scenario (a front end quitting).
    pub fn cancel_all(&self) {
        for s in &self.slots {
            s.store(Command::Cancel as u8, Ordering::Relaxed);
        }
    }
    /// The command of scenario `index`.
    pub fn get(&self, index: usize) -> Command {
        match self.slots.get(index).map(|s| s.load(Ordering::Relaxed)) {
            Some(1) => Command::Pause,
            Some(2) => Command::Cancel,
            _ => Command::Run,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn controls_round_trip() {
        let c = Controls::new(3);
        assert_eq!(c.get(1), Command::Run);
        c.set(1, Command::Pause);
        assert_eq!(c.get(1), Command::Pause);
        c.cancel_all();
        assert_eq!(c.get(0), Command::Cancel);
        assert_eq!(c.get(7), Command::Run);
    }
}
