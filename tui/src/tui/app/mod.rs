//! The terminal UI's state and its one way of changing: [`App::update`] takes a [`Msg`] (a key,
//! a resize, a runner event) and returns at most one [`Action`] for the event loop to carry out
//! (a scenario command, quitting). Nothing here draws or touches the terminal, so every state
//! transition is unit-tested without one.
//!
//! The state is split by what it is about: [`scenario`] (one scenario's life and samples),
//! [`table`] (the results table's columns and order), [`measured`] (the measured set compared
//! with), `events` (how runner events change the scenarios) and `keys` (what each key does in
//! each view).

mod events;
mod keys;
pub mod measured;
pub mod scenario;
pub mod table;
#[cfg(test)]
pub(crate) mod tests;

pub use feedtwin_studies::analysis::Verdict;
pub use measured::Measured;
pub use scenario::{Requirements, Scenario, Series, State};
pub use table::{Column, Sort};

use feedtwin_studies::compare::Comparison;
use feedtwin_studies::events::{Command, Event};
use feedtwin_studies::history::Entry;
use ratatui::crossterm::event::KeyEvent;
use std::collections::VecDeque;

/// Lines of runner log kept (older ones are dropped).
const LOG_LINES: usize = 200;

/// One message for [`App::update`]: input and simulation events share this enum and one channel.
#[derive(Debug, Clone, PartialEq)]
pub enum Msg {
    /// A key press.
    Key(KeyEvent),
    /// The terminal was resized (columns, rows).
    Resize(u16, u16),
    /// An event from the study runner.
    Sim(Event),
    /// `run_study` returned: `Ok(all finished)` or the error in words.
    RunnerDone(Result<bool, String>),
    /// The finished study was compared with the measured set: the comparison and the updated
    /// history, or the error in words.
    Compared(Result<(Comparison, Vec<Entry>), String>),
}

/// What the event loop must do after an update.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// Send a command to one scenario through the runner's controls.
    Control {
        /// Scenario index.
        index: usize,
        /// The command.
        cmd: Command,
    },
    /// Cancel every scenario (quitting while the runner works; checkpoints are kept).
    CancelAll,
    /// Leave the UI and restore the terminal.
    Exit,
}

/// The five screens.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum View {
    /// Scenario list with gauges and live sparklines.
    Overview,
    /// Results table of the finished scenarios.
    Results,
    /// Per-material heat maps of mean and sd over screw speed x ratio.
    HeatMap,
    /// One scenario in detail.
    Detail,
    /// Model against the measured set: the error per iteration and the latest comparison.
    Measured,
}

impl View {
    /// All views in tab order.
    pub const ALL: [View; 5] = [
        View::Overview,
        View::Results,
        View::HeatMap,
        View::Detail,
        View::Measured,
    ];

    /// Tab title.
    pub fn title(self) -> &'static str {
        match self {
            View::Overview => "Scenarios",
            View::Results => "Results",
            View::HeatMap => "Heat map",
            View::Detail => "Detail",
            View::Measured => "Measured",
        }
    }

    fn position(self) -> usize {
        View::ALL.iter().position(|v| *v == self).unwrap_or(0)
    }
}

/// All UI state.
#[derive(Debug, Clone, PartialEq)]
pub struct App {
    /// Study name (empty until the runner announces it).
    pub study: String,
    /// Output directory.
    pub out_dir: String,
    /// The scenarios, by index.
    pub scenarios: Vec<Scenario>,
    /// The screen shown.
    pub view: View,
    /// Index of the selected scenario.
    pub selected: usize,
    /// Results-table sort.
    pub sort: Sort,
    /// Material shown in the heat map (index into [`App::materials`]).
    pub material: usize,
    /// The favourable window.
    pub requirements: Requirements,
    /// Runner log (newest last).
    pub log: VecDeque<String>,
    /// Set by `StudyFinished`: (ok, outputs).
    pub finished: Option<(bool, Vec<String>)>,
    /// Set when `run_study` returned.
    pub runner_done: Option<Result<bool, String>>,
    /// The user asked to quit and running scenarios are being cancelled.
    pub quitting: bool,
    /// Terminal size (columns, rows), as last reported.
    pub size: (u16, u16),
    /// The measured set, when one was given.
    pub measured: Option<Measured>,
    /// The scenarios run as Slurm array tasks: they cannot be paused, cancelling ends their
    /// task.
    pub on_slurm: bool,
}

impl App {
    /// An empty UI waiting for the runner, with the given favourable window.
    pub fn new(requirements: Requirements) -> Self {
        Self {
            study: String::new(),
            out_dir: String::new(),
            scenarios: Vec::new(),
            view: View::Overview,
            selected: 0,
            sort: Sort {
                column: Column::Name,
                ascending: true,
            },
            material: 0,
            requirements,
            log: VecDeque::new(),
            finished: None,
            runner_done: None,
            quitting: false,
            size: (0, 0),
            measured: None,
            on_slurm: false,
        }
    }

    /// The same UI comparing the finished study with a measured set.
    pub fn with_measured(mut self, m: Measured) -> Self {
        self.measured = Some(m);
        self
    }

    /// The same UI for scenarios running as Slurm array tasks.
    pub fn on_slurm(mut self) -> Self {
        self.on_slurm = true;
        self
    }

    /// Materials in order of first appearance.
    pub fn materials(&self) -> Vec<&str> {
        let mut m: Vec<&str> = Vec::new();
        for s in &self.scenarios {
            if !m.contains(&s.info.material.as_str()) {
                m.push(&s.info.material);
            }
        }
        m
    }

    /// The selected scenario, if any.
    pub fn selected_scenario(&self) -> Option<&Scenario> {
        self.scenarios.get(self.selected)
    }

    /// Counts of (done, failed or cancelled, total).
    pub fn counts(&self) -> (usize, usize, usize) {
        let done = self
            .scenarios
            .iter()
            .filter(|s| s.state == State::Done)
            .count();
        let bad = self
            .scenarios
            .iter()
            .filter(|s| matches!(s.state, State::Failed(_) | State::Cancelled))
            .count();
        (done, bad, self.scenarios.len())
    }

    /// True while `run_study` has not returned.
    pub fn runner_busy(&self) -> bool {
        self.runner_done.is_none()
    }

    /// Applies one message; returns what the event loop must do, if anything.
    pub fn update(&mut self, msg: Msg) -> Option<Action> {
        match msg {
            Msg::Key(k) => self.key(k),
            Msg::Resize(w, h) => {
                self.size = (w, h);
                None
            }
            Msg::Sim(e) => {
                self.event(e);
                None
            }
            Msg::RunnerDone(r) => self.runner_done(r),
            Msg::Compared(r) => {
                self.compared(r);
                None
            }
        }
    }

    fn push_log(&mut self, line: String) {
        if self.log.len() == LOG_LINES {
            self.log.pop_front();
        }
        self.log.push_back(line);
    }
}
