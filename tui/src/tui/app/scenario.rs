//! One scenario as the UI knows it: where it is in its life, its live samples with their
//! running statistics, and the favourable window its results are judged against
//! ([`Requirements::judge`], on its design point's replicates).

use feedtwin_studies::events::ScenarioInfo;
use feedtwin_studies::results::ScenarioSummary;

/// Where a scenario is in its life.
#[derive(Debug, Clone, PartialEq)]
pub enum State {
    /// Not started yet.
    Queued,
    /// Stepping.
    Running,
    /// Paused from the UI (the runner keeps its thread and state).
    Paused,
    /// Finished with results.
    Done,
    /// Stopped with an error.
    Failed(String),
    /// Cancelled (its last checkpoint is kept).
    Cancelled,
}

impl State {
    /// Short label for tables.
    pub fn label(&self) -> &'static str {
        match self {
            State::Queued => "queued",
            State::Running => "running",
            State::Paused => "paused",
            State::Done => "done",
            State::Failed(_) => "failed",
            State::Cancelled => "cancelled",
        }
    }

    /// True once the scenario will not change any more.
    pub fn is_final(&self) -> bool {
        matches!(self, State::Done | State::Failed(_) | State::Cancelled)
    }
}

/// The samples of one scenario, with the running mean and sd of the mass flow (Welford), so a
/// frame never rescans 10⁴ points to print two numbers.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    /// Simulated time (s).
    pub time: Vec<f64>,
    /// Mass flow (kg/h).
    pub flow: Vec<f64>,
    /// Fill level (%).
    pub fill: Vec<f64>,
    /// Feed factor (g/rev).
    pub feed_factor: Vec<f64>,
    mean: f64,
    m2: f64,
}

impl Series {
    /// Appends one sample.
    pub fn push(&mut self, time: f64, flow: f64, fill: f64, feed_factor: f64) {
        self.time.push(time);
        self.flow.push(flow);
        self.fill.push(fill);
        self.feed_factor.push(feed_factor);
        let n = self.flow.len() as f64;
        let d = flow - self.mean;
        self.mean += d / n;
        self.m2 += d * (flow - self.mean);
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.flow.len()
    }

    /// True without samples.
    pub fn is_empty(&self) -> bool {
        self.flow.is_empty()
    }

    /// Mean mass flow so far (kg/h); `None` without samples.
    pub fn mean(&self) -> Option<f64> {
        (!self.is_empty()).then_some(self.mean)
    }

    /// Sample standard deviation of the mass flow so far (kg/h); `None` below two samples.
    pub fn sd(&self) -> Option<f64> {
        let n = self.len();
        (n >= 2).then(|| (self.m2 / (n - 1) as f64).sqrt())
    }
}

/// One scenario as the UI knows it.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// What the runner announced.
    pub info: ScenarioInfo,
    /// Its state.
    pub state: State,
    /// Simulated time reached (s).
    pub sim_time: f64,
    /// Simulated time it (re)started from (s).
    pub from_time: f64,
    /// Current phase (`fill`, `settle`, `feed`, ...).
    pub phase: String,
    /// Particles in the simulation.
    pub particles: usize,
    /// Recent throughput (particle-steps per wall-clock second).
    pub particle_steps_per_s: f64,
    /// Estimated wall-clock seconds left.
    pub eta_s: f64,
    /// Live samples.
    pub series: Series,
    /// Results, once finished.
    pub summary: Option<ScenarioSummary>,
    /// True when the results were found on disk (resumed study).
    pub resumed: bool,
    /// A cancel was sent and not yet confirmed by the runner.
    pub cancel_requested: bool,
}

impl Scenario {
    pub(super) fn new(info: ScenarioInfo) -> Self {
        Self {
            info,
            state: State::Queued,
            sim_time: 0.0,
            from_time: 0.0,
            phase: String::new(),
            particles: 0,
            particle_steps_per_s: 0.0,
            eta_s: f64::NAN,
            series: Series::default(),
            summary: None,
            resumed: false,
            cancel_requested: false,
        }
    }

    /// Fraction of simulated time done, in [0, 1].
    pub fn progress(&self) -> f64 {
        if self.state == State::Done {
            return 1.0;
        }
        if self.info.end_time > 0.0 {
            (self.sim_time / self.info.end_time).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }

    /// Running or paused: it holds a simulation thread.
    pub fn is_active(&self) -> bool {
        matches!(self.state, State::Running | State::Paused)
    }
}

/// The favourable operating window: the study's own requirements (defaults 25-30 kg/h,
/// sd ≤ 2 kg/h).
pub use feedtwin_studies::study::Requirements;
