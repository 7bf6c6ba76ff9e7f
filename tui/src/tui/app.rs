//! The terminal UI's state and its one way of changing: [`App::update`] takes a [`Msg`] (a key,
//! a resize, a runner event) and returns at most one [`Effect`] for the event loop to carry out
//! (a scenario command, quitting). Nothing here draws or touches the terminal, so every state
//! transition is unit-tested without one.

use feedtwin_studies::compare::Comparison;
use feedtwin_studies::events::{Command, Event, ScenarioInfo, ScenarioSummary};
use feedtwin_studies::history::Entry;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};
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
pub enum Effect {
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
    fn new(info: ScenarioInfo) -> Self {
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

/// True when a (mean, sd) pair lies in the window of `r`.
pub fn favourable(r: &Requirements, mean: f64, sd: f64) -> bool {
    mean >= r.flow_min_kg_h && mean <= r.flow_max_kg_h && sd <= r.sd_max_kg_h
}

/// A column of the results table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Column {
    /// Scenario name.
    Name,
    /// Material.
    Material,
    /// Screw speed.
    Rpm,
    /// Speed ratio.
    Ratio,
    /// Replicate.
    Replicate,
    /// Mean flow.
    Mean,
    /// Flow sd.
    Sd,
    /// Feed factor at medium fill.
    FeedFactorMedium,
    /// Feed factor at low fill.
    FeedFactorLow,
    /// Dominant frequency.
    DominantFreq,
    /// Bypass (top share).
    Bypass,
    /// Relative force difference left/right.
    ForceDiff,
    /// Wall-clock seconds.
    Wall,
}

impl Column {
    /// All columns in table order.
    pub const ALL: [Column; 13] = [
        Column::Name,
        Column::Material,
        Column::Rpm,
        Column::Ratio,
        Column::Replicate,
        Column::Mean,
        Column::Sd,
        Column::FeedFactorMedium,
        Column::FeedFactorLow,
        Column::DominantFreq,
        Column::Bypass,
        Column::ForceDiff,
        Column::Wall,
    ];

    /// Header text: the name and the unit (empty when it has none).
    pub fn header(self) -> (&'static str, &'static str) {
        match self {
            Column::Name => ("scenario", ""),
            Column::Material => ("material", ""),
            Column::Rpm => ("screw", "rpm"),
            Column::Ratio => ("ratio", ""),
            Column::Replicate => ("rep", ""),
            Column::Mean => ("mean", "kg/h"),
            Column::Sd => ("sd", "kg/h"),
            Column::FeedFactorMedium => ("FF med", "g/rev"),
            Column::FeedFactorLow => ("FF low", "g/rev"),
            Column::DominantFreq => ("f dom", "Hz"),
            Column::Bypass => ("bypass", "top"),
            Column::ForceDiff => ("ΔF", "(L-R)/avg"),
            Column::Wall => ("wall", "s"),
        }
    }

    fn position(self) -> usize {
        Column::ALL.iter().position(|c| *c == self).unwrap_or(0)
    }

    /// The numeric sort key (text columns sort by [`Column::text_key`]).
    fn number(self, s: &Scenario) -> f64 {
        let r = s.summary.as_ref();
        let g = |f: fn(&ScenarioSummary) -> f64| r.map_or(f64::NAN, f);
        match self {
            Column::Name | Column::Material => f64::NAN,
            Column::Rpm => s.info.screw_rpm,
            Column::Ratio => s.info.ratio,
            Column::Replicate => f64::from(s.info.replicate),
            Column::Mean => g(|r| r.mean_flow_kg_h),
            Column::Sd => g(|r| r.sd_flow_kg_h),
            Column::FeedFactorMedium => g(|r| r.feed_factor_medium_g_rev),
            Column::FeedFactorLow => g(|r| r.feed_factor_low_g_rev),
            Column::DominantFreq => g(|r| r.dominant_freq_hz),
            Column::Bypass => g(|r| r.bypass_top_share),
            Column::ForceDiff => g(|r| r.force_diff_rel),
            Column::Wall => g(|r| r.wall_seconds),
        }
    }

    fn text_key(self, s: &Scenario) -> Option<&str> {
        match self {
            Column::Name => Some(&s.info.name),
            Column::Material => Some(&s.info.material),
            _ => None,
        }
    }
}

/// The measured data set the study is compared with (`--measured DIR`).
#[derive(Debug, Clone, PartialEq)]
pub struct Measured {
    /// Its directory.
    pub dir: String,
    /// Every compare against it so far, oldest first (its `history.json`).
    pub history: Vec<Entry>,
    /// This session's comparison, once the study has finished.
    pub latest: Option<Comparison>,
    /// What the comparison is doing, in words.
    pub status: String,
}

impl Measured {
    /// A measured set with its history so far, to be compared when the study finishes.
    pub fn new(dir: String, history: Vec<Entry>) -> Self {
        Self {
            dir,
            history,
            latest: None,
            status: "compared with this study when every scenario has finished".into(),
        }
    }
}

/// Sort order of the results table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sort {
    /// The column sorted by.
    pub column: Column,
    /// Ascending when true.
    pub ascending: bool,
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
        }
    }

    /// The same UI comparing the finished study with a measured set.
    pub fn with_measured(mut self, m: Measured) -> Self {
        self.measured = Some(m);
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

    /// Indices of the finished scenarios in the results table's order.
    pub fn result_rows(&self) -> Vec<usize> {
        let mut rows: Vec<usize> = (0..self.scenarios.len())
            .filter(|&i| self.scenarios[i].summary.is_some())
            .collect();
        let Sort { column, ascending } = self.sort;
        rows.sort_by(|&a, &b| {
            let (sa, sb) = (&self.scenarios[a], &self.scenarios[b]);
            let ord = match (column.text_key(sa), column.text_key(sb)) {
                (Some(x), Some(y)) => x.cmp(y),
                _ => {
                    let (x, y) = (column.number(sa), column.number(sb));
                    // NOTE: NaN (e.g. a fill level never reached) sorts last in both directions.
                    match (x.is_nan(), y.is_nan()) {
                        (true, true) => std::cmp::Ordering::Equal,
                        (true, false) => return std::cmp::Ordering::Greater,
                        (false, true) => return std::cmp::Ordering::Less,
                        _ => x.total_cmp(&y),
                    }
                }
            };
            let ord = if ascending { ord } else { ord.reverse() };
            ord.then(a.cmp(&b))
        });
        rows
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
    pub fn update(&mut self, msg: Msg) -> Option<Effect> {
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
            Msg::RunnerDone(r) => {
                if let Err(e) = &r {
                    self.push_log(format!("runner error: {e}"));
                }
                self.runner_done = Some(r);
                // NOTE: the runner may stop without a final event per scenario (an error);
                // nothing is running any more, so say so rather than show stale gauges.
                for s in &mut self.scenarios {
                    if s.is_active() {
                        s.state = State::Cancelled;
                    }
                }
                self.quitting.then_some(Effect::Exit)
            }
            Msg::Compared(r) => {
                let line = match &r {
                    Ok((c, h)) => format!(
                        "compared with the measurements: overall error {:.4} (iteration {})",
                        c.overall_error,
                        h.len()
                    ),
                    Err(e) => format!("compare failed: {e}"),
                };
                if let Some(m) = &mut self.measured {
                    m.status = line.clone();
                    if let Ok((c, h)) = r {
                        m.latest = Some(c);
                        m.history = h;
                    }
                }
                self.push_log(line);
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

    fn event(&mut self, e: Event) {
        match e {
            Event::StudyStarted {
                name,
                out_dir,
                scenarios,
            } => {
                self.study = name;
                self.out_dir = out_dir;
                self.scenarios = scenarios.into_iter().map(Scenario::new).collect();
                self.selected = self.selected.min(self.scenarios.len().saturating_sub(1));
                self.material = 0;
            }
            Event::ScenarioStarted { index, from_time } => {
                if let Some(s) = self.scenarios.get_mut(index) {
                    s.state = if s.state == State::Paused {
                        State::Paused
                    } else {
                        State::Running
                    };
                    s.from_time = from_time;
                    s.sim_time = from_time;
                    // NOTE: a resumed scenario starts a fresh series; the samples before its
                    // checkpoint are in its files, not in this session.
                    s.series = Series::default();
                }
            }
            Event::Progress {
                index,
                sim_time,
                phase,
                particles,
                particle_steps_per_s,
                eta_s,
                end_time,
            } => {
                if let Some(s) = self.scenarios.get_mut(index) {
                    if s.state == State::Queued {
                        s.state = State::Running;
                    }
                    if end_time.is_finite() && end_time > 0.0 {
                        s.info.end_time = end_time;
                    }
                    s.sim_time = sim_time;
                    s.phase = phase;
                    s.particles = particles;
                    s.particle_steps_per_s = particle_steps_per_s;
                    s.eta_s = eta_s;
                }
            }
            Event::Sample {
                index,
                time,
                mass_flow_kg_h,
                fill_pct,
                feed_factor_g_rev,
            } => {
                if let Some(s) = self.scenarios.get_mut(index) {
                    s.series
                        .push(time, mass_flow_kg_h, fill_pct, feed_factor_g_rev);
                }
            }
            Event::ScenarioFinished {
                index,
                summary,
                resumed,
            } => {
                if let Some(s) = self.scenarios.get_mut(index) {
                    s.state = State::Done;
                    s.sim_time = s.info.end_time;
                    s.eta_s = 0.0;
                    s.summary = Some(summary);
                    s.resumed = resumed;
                    s.cancel_requested = false;
                }
            }
            Event::ScenarioFailed { index, message } => {
                if let Some(s) = self.scenarios.get_mut(index) {
                    let line = format!("{} failed: {message}", s.info.name);
                    s.state = State::Failed(message);
                    s.cancel_requested = false;
                    self.push_log(line);
                }
            }
            Event::ScenarioCancelled { index } => {
                if let Some(s) = self.scenarios.get_mut(index) {
                    s.state = State::Cancelled;
                    s.cancel_requested = false;
                }
            }
            Event::StudyFinished { ok, outputs } => {
                self.push_log(format!(
                    "{}; wrote {}",
                    if ok {
                        "every scenario finished"
                    } else {
                        "some scenarios did not finish"
                    },
                    outputs
                        .iter()
                        .map(|o| o.rsplit(['/', '\\']).next().unwrap_or(o))
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
                self.finished = Some((ok, outputs));
            }
            Event::Log(line) => self.push_log(line),
        }
    }

    fn key(&mut self, k: KeyEvent) -> Option<Effect> {
        // NOTE: Windows terminals also report releases; act on presses (and repeats) only.
        if k.kind == KeyEventKind::Release {
            return None;
        }
        let ctrl_c = k.modifiers.contains(KeyModifiers::CONTROL)
            && matches!(k.code, KeyCode::Char('c') | KeyCode::Char('C'));
        if ctrl_c || k.code == KeyCode::Char('q') {
            return self.quit();
        }
        match k.code {
            KeyCode::Tab => self.view = View::ALL[(self.view.position() + 1) % View::ALL.len()],
            KeyCode::BackTab => {
                self.view =
                    View::ALL[(self.view.position() + View::ALL.len() - 1) % View::ALL.len()]
            }
            KeyCode::Char(c @ '1'..='5') => {
                self.view = View::ALL[usize::from(c as u8 - b'1')];
            }
            KeyCode::Enter => self.view = View::Detail,
            KeyCode::Esc => self.view = View::Overview,
            KeyCode::Up | KeyCode::Char('k') => self.step_selection(-1),
            KeyCode::Down | KeyCode::Char('j') => self.step_selection(1),
            KeyCode::Home | KeyCode::Char('g') => self.step_selection(isize::MIN),
            KeyCode::End | KeyCode::Char('G') => self.step_selection(isize::MAX),
            KeyCode::Left | KeyCode::Char('h') => self.step_horizontal(-1),
            KeyCode::Right | KeyCode::Char('l') => self.step_horizontal(1),
            KeyCode::Char('s') if self.view == View::Results => {
                self.sort.ascending = !self.sort.ascending
            }
            KeyCode::Char('m') => self.step_material(1),
            KeyCode::Char('p') | KeyCode::Char(' ') => return self.toggle_pause(),
            KeyCode::Char('c') => return self.cancel_selected(),
            _ => {}
        }
        None
    }

    fn quit(&mut self) -> Option<Effect> {
        if !self.runner_busy() || self.quitting {
            // NOTE: a second q while cancelling leaves at once; checkpoints already written
            // stay, the scenario in flight loses at most its last interval.
            return Some(Effect::Exit);
        }
        self.quitting = true;
        self.push_log("quitting: cancelling running scenarios (checkpoints are kept)".into());
        Some(Effect::CancelAll)
    }

    fn toggle_pause(&mut self) -> Option<Effect> {
        let s = self.scenarios.get_mut(self.selected)?;
        let cmd = match s.state {
            State::Running => {
                s.state = State::Paused;
                Command::Pause
            }
            State::Paused => {
                s.state = State::Running;
                Command::Run
            }
            _ => return None,
        };
        Some(Effect::Control {
            index: self.selected,
            cmd,
        })
    }

    fn cancel_selected(&mut self) -> Option<Effect> {
        let s = self.scenarios.get_mut(self.selected)?;
        if s.state.is_final() || s.cancel_requested {
            return None;
        }
        s.cancel_requested = true;
        Some(Effect::Control {
            index: self.selected,
            cmd: Command::Cancel,
        })
    }

    /// Moves the selection by `d` rows (saturating); in the results view it walks the table's
    /// sorted rows, elsewhere the scenarios in study order.
    fn step_selection(&mut self, d: isize) {
        if self.scenarios.is_empty() {
            return;
        }
        let order: Vec<usize> = if self.view == View::Results {
            self.result_rows()
        } else {
            (0..self.scenarios.len()).collect()
        };
        if order.is_empty() {
            return;
        }
        let at = order.iter().position(|&i| i == self.selected);
        let next = match at {
            // NOTE: the selected scenario is not in the table yet: start at its top.
            None => 0,
            Some(p) => p.saturating_add_signed(d).min(order.len() - 1),
        };
        self.selected = order[next];
    }

    fn step_horizontal(&mut self, d: isize) {
        match self.view {
            View::Results => {
                let n = Column::ALL.len();
                let p = (self.sort.column.position() as isize + d).rem_euclid(n as isize);
                self.sort.column = Column::ALL[p as usize];
            }
            View::HeatMap => self.step_material(d),
            _ => {}
        }
    }

    fn step_material(&mut self, d: isize) {
        let n = self.materials().len();
        if n > 0 {
            self.material = (self.material as isize + d).rem_euclid(n as isize) as usize;
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A study of `n` scenarios, a full factorial for n = 27: rpm 100/200/300 fastest, then
    /// ratio 1/2/3, then material good/poor/fair; end time 2 s.
    pub(crate) fn study(n: usize) -> Event {
        let mats = ["good", "poor", "fair"];
        Event::StudyStarted {
            name: "quick".into(),
            out_dir: "out/quick".into(),
            scenarios: (0..n)
                .map(|i| ScenarioInfo {
                    index: i,
                    name: format!(
                        "s{}_r{}_{}",
                        100 * (1 + i % 3),
                        1 + (i / 3) % 3,
                        mats[(i / 9) % 3]
                    ),
                    material: mats[(i / 9) % 3].into(),
                    screw_rpm: 100.0 * (1 + i % 3) as f64,
                    ratio: (1 + (i / 3) % 3) as f64,
                    replicate: 0,
                    end_time: 2.0,
                })
                .collect(),
        }
    }

    pub(crate) fn summary(mean: f64, sd: f64) -> ScenarioSummary {
        ScenarioSummary {
            mean_flow_kg_h: mean,
            sd_flow_kg_h: sd,
            feed_factor_medium_g_rev: 1.5,
            feed_factor_low_g_rev: f64::NAN,
            dominant_freq_hz: 3.0,
            dominant_amplitude_kg_h: 0.4,
            blade_freq_hz: 6.0,
            bypass_top_share: 0.12,
            stagnant_left: 0.3,
            stagnant_right: 0.2,
            back_front_drawdown: 1.1,
            force_left_n: 0.02,
            force_right_n: 0.018,
            force_diff_rel: 0.11,
            mass_in_kg: 1.0,
            mass_out_kg: 0.8,
            particles: 5000,
            wall_seconds: 12.0,
            particle_steps_per_s: 1.0e6,
            feed_particle_steps_per_s: 1.1e6,
            threads: 1,
        }
    }

    pub(crate) fn key(c: KeyCode) -> Msg {
        Msg::Key(KeyEvent::new(c, KeyModifiers::NONE))
    }

    fn finish(app: &mut App, index: usize, mean: f64, sd: f64) {
        app.update(Msg::Sim(Event::ScenarioFinished {
            index,
            summary: summary(mean, sd),
            resumed: false,
        }));
    }

    fn started(n: usize) -> App {
        let mut app = App::new(Requirements::default());
        assert_eq!(app.update(Msg::Sim(study(n))), None);
        app
    }

    #[test]
    fn study_started_lists_queued_scenarios() {
        let app = started(27);
        assert_eq!(app.study, "quick");
        assert_eq!(app.out_dir, "out/quick");
        assert_eq!(app.scenarios.len(), 27);
        assert!(app.scenarios.iter().all(|s| s.state == State::Queued));
        assert_eq!(app.materials(), vec!["good", "poor", "fair"]);
        assert_eq!(app.counts(), (0, 0, 27));
    }

    #[test]
    fn scenario_life_queued_running_done() {
        let mut app = started(2);
        app.update(Msg::Sim(Event::ScenarioStarted {
            index: 1,
            from_time: 0.5,
        }));
        assert_eq!(app.scenarios[1].state, State::Running);
        assert_eq!(app.scenarios[1].sim_time, 0.5);
        app.update(Msg::Sim(Event::Progress {
            index: 1,
            sim_time: 1.0,
            phase: "feed".into(),
            particles: 1234,
            particle_steps_per_s: 2.0e6,
            eta_s: 30.0,
            end_time: 2.0,
        }));
        let s = &app.scenarios[1];
        assert_eq!(
            (s.sim_time, s.phase.as_str(), s.particles),
            (1.0, "feed", 1234)
        );
        assert_eq!(s.progress(), 0.5);
        assert_eq!(s.eta_s, 30.0);
        // Priming took longer than estimated: the runner moves the end, the gauge follows.
        app.update(Msg::Sim(Event::Progress {
            index: 1,
            sim_time: 1.5,
            phase: "feed".into(),
            particles: 1234,
            particle_steps_per_s: 2.0e6,
            eta_s: 45.0,
            end_time: 3.0,
        }));
        assert_eq!(app.scenarios[1].info.end_time, 3.0);
        assert_eq!(app.scenarios[1].progress(), 0.5);
        finish(&mut app, 1, 27.0, 1.0);
        let s = &app.scenarios[1];
        assert_eq!(s.state, State::Done);
        assert_eq!(s.progress(), 1.0);
        assert_eq!(s.summary.as_ref().unwrap().mean_flow_kg_h, 27.0);
        assert_eq!(app.counts(), (1, 0, 2));
    }

    #[test]
    fn progress_starts_a_queued_scenario() {
        let mut app = started(1);
        app.update(Msg::Sim(Event::Progress {
            index: 0,
            sim_time: 0.1,
            phase: "fill".into(),
            particles: 1,
            particle_steps_per_s: 1.0,
            eta_s: 1.0,
            end_time: 2.0,
        }));
        assert_eq!(app.scenarios[0].state, State::Running);
    }

    #[test]
    fn samples_keep_running_mean_and_sd() {
        let mut app = started(1);
        for (i, f) in [24.0, 26.0, 28.0, 30.0].into_iter().enumerate() {
            app.update(Msg::Sim(Event::Sample {
                index: 0,
                time: i as f64,
                mass_flow_kg_h: f,
                fill_pct: 80.0 - i as f64,
                feed_factor_g_rev: 1.0,
            }));
        }
        let s = &app.scenarios[0].series;
        assert_eq!(s.len(), 4);
        assert!((s.mean().unwrap() - 27.0).abs() < 1e-12);
        // sample sd of 24, 26, 28, 30 is sqrt(20/3)
        assert!((s.sd().unwrap() - (20.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(s.fill, vec![80.0, 79.0, 78.0, 77.0]);
    }

    #[test]
    fn failed_and_cancelled_are_final_and_logged() {
        let mut app = started(3);
        app.update(Msg::Sim(Event::ScenarioFailed {
            index: 0,
            message: "NaN".into(),
        }));
        app.update(Msg::Sim(Event::ScenarioCancelled { index: 1 }));
        assert_eq!(app.scenarios[0].state, State::Failed("NaN".into()));
        assert_eq!(app.scenarios[1].state, State::Cancelled);
        assert!(app.log.back().unwrap().contains("failed: NaN"));
        assert_eq!(app.counts(), (0, 2, 3));
        // events about scenarios that do not exist are ignored
        app.update(Msg::Sim(Event::ScenarioCancelled { index: 99 }));
        assert_eq!(app.counts(), (0, 2, 3));
    }

    #[test]
    fn log_and_study_finished() {
        let mut app = started(1);
        app.update(Msg::Sim(Event::Log("hello".into())));
        assert_eq!(app.log.back().map(String::as_str), Some("hello"));
        for i in 0..LOG_LINES + 5 {
            app.update(Msg::Sim(Event::Log(format!("l{i}"))));
        }
        assert_eq!(app.log.len(), LOG_LINES);
        app.update(Msg::Sim(Event::StudyFinished {
            ok: true,
            outputs: vec!["summary.csv".into()],
        }));
        assert_eq!(app.finished, Some((true, vec!["summary.csv".into()])));
        assert_eq!(
            app.log.back().map(String::as_str),
            Some("every scenario finished; wrote summary.csv")
        );
    }

    #[test]
    fn resize_is_recorded() {
        let mut app = started(1);
        assert_eq!(app.update(Msg::Resize(120, 40)), None);
        assert_eq!(app.size, (120, 40));
    }

    #[test]
    fn pause_resume_cancel_send_controls() {
        let mut app = started(2);
        // a queued scenario cannot be paused, but can be cancelled
        assert_eq!(app.update(key(KeyCode::Char('p'))), None);
        app.update(Msg::Sim(Event::ScenarioStarted {
            index: 0,
            from_time: 0.0,
        }));
        assert_eq!(
            app.update(key(KeyCode::Char('p'))),
            Some(Effect::Control {
                index: 0,
                cmd: Command::Pause
            })
        );
        assert_eq!(app.scenarios[0].state, State::Paused);
        // progress events still arriving do not unpause it
        app.update(Msg::Sim(Event::Progress {
            index: 0,
            sim_time: 0.2,
            phase: "feed".into(),
            particles: 1,
            particle_steps_per_s: 1.0,
            eta_s: 1.0,
            end_time: 2.0,
        }));
        assert_eq!(app.scenarios[0].state, State::Paused);
        assert_eq!(
            app.update(key(KeyCode::Char(' '))),
            Some(Effect::Control {
                index: 0,
                cmd: Command::Run
            })
        );
        assert_eq!(app.scenarios[0].state, State::Running);
        assert_eq!(
            app.update(key(KeyCode::Char('c'))),
            Some(Effect::Control {
                index: 0,
                cmd: Command::Cancel
            })
        );
        assert!(app.scenarios[0].cancel_requested);
        // asked once is enough
        assert_eq!(app.update(key(KeyCode::Char('c'))), None);
        app.update(Msg::Sim(Event::ScenarioCancelled { index: 0 }));
        assert_eq!(app.update(key(KeyCode::Char('c'))), None);
        assert_eq!(app.update(key(KeyCode::Char('p'))), None);
    }

    #[test]
    fn quit_cancels_then_exits_when_runner_returns() {
        let mut app = started(2);
        app.update(Msg::Sim(Event::ScenarioStarted {
            index: 0,
            from_time: 0.0,
        }));
        assert_eq!(app.update(key(KeyCode::Char('q'))), Some(Effect::CancelAll));
        assert!(app.quitting);
        assert_eq!(app.update(Msg::RunnerDone(Ok(false))), Some(Effect::Exit));
        assert_eq!(app.scenarios[0].state, State::Cancelled);
    }

    #[test]
    fn second_quit_or_ctrl_c_exits_at_once() {
        let mut app = started(1);
        let ctrl_c = Msg::Key(KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL));
        assert_eq!(app.update(ctrl_c.clone()), Some(Effect::CancelAll));
        assert_eq!(app.update(ctrl_c), Some(Effect::Exit));
    }

    #[test]
    fn quit_after_runner_done_exits_and_errors_are_logged() {
        let mut app = started(1);
        assert_eq!(app.update(Msg::RunnerDone(Err("disk full".into()))), None);
        assert!(app.log.back().unwrap().contains("disk full"));
        assert!(!app.runner_busy());
        assert_eq!(app.update(key(KeyCode::Char('q'))), Some(Effect::Exit));
    }

    #[test]
    fn key_releases_are_ignored() {
        let mut app = started(1);
        let mut k = KeyEvent::new(KeyCode::Char('q'), KeyModifiers::NONE);
        k.kind = KeyEventKind::Release;
        assert_eq!(app.update(Msg::Key(k)), None);
        assert!(!app.quitting);
    }

    #[test]
    fn views_cycle_with_tab_numbers_enter_esc() {
        let mut app = started(1);
        app.update(key(KeyCode::Tab));
        assert_eq!(app.view, View::Results);
        app.update(key(KeyCode::BackTab));
        app.update(key(KeyCode::BackTab));
        assert_eq!(app.view, View::Measured);
        app.update(key(KeyCode::BackTab));
        assert_eq!(app.view, View::Detail);
        app.update(key(KeyCode::Char('5')));
        assert_eq!(app.view, View::Measured);
        app.update(key(KeyCode::Char('3')));
        assert_eq!(app.view, View::HeatMap);
        app.update(key(KeyCode::Esc));
        assert_eq!(app.view, View::Overview);
        app.update(key(KeyCode::Enter));
        assert_eq!(app.view, View::Detail);
    }

    #[test]
    fn selection_saturates_in_study_order() {
        let mut app = started(3);
        app.update(key(KeyCode::Up));
        assert_eq!(app.selected, 0);
        app.update(key(KeyCode::Down));
        app.update(key(KeyCode::Char('j')));
        app.update(key(KeyCode::Down));
        assert_eq!(app.selected, 2);
        app.update(key(KeyCode::Char('g')));
        assert_eq!(app.selected, 0);
        app.update(key(KeyCode::End));
        assert_eq!(app.selected, 2);
    }

    #[test]
    fn results_sort_by_column_and_direction() {
        let mut app = started(4);
        finish(&mut app, 0, 29.0, 1.0);
        finish(&mut app, 2, 25.0, 3.0);
        finish(&mut app, 3, 27.0, f64::NAN);
        // by name ascending: s100_r1_good, s100_r2_good, s300_r1_good
        assert_eq!(app.result_rows(), vec![0, 3, 2]);
        app.update(key(KeyCode::Char('2')));
        // move the sort column to the mean
        while app.sort.column != Column::Mean {
            app.update(key(KeyCode::Right));
        }
        assert_eq!(app.result_rows(), vec![2, 3, 0]);
        app.update(key(KeyCode::Char('s')));
        assert!(!app.sort.ascending);
        assert_eq!(app.result_rows(), vec![0, 3, 2]);
        // sd: the NaN sorts last in both directions
        app.update(key(KeyCode::Right));
        assert_eq!(app.sort.column, Column::Sd);
        assert_eq!(app.result_rows(), vec![2, 0, 3]);
        app.update(key(KeyCode::Char('s')));
        assert_eq!(app.result_rows(), vec![0, 2, 3]);
        // left from the first column wraps to the last
        while app.sort.column != Column::Name {
            app.update(key(KeyCode::Left));
        }
        app.update(key(KeyCode::Left));
        assert_eq!(app.sort.column, Column::Wall);
    }

    #[test]
    fn results_selection_walks_sorted_rows() {
        let mut app = started(4);
        finish(&mut app, 0, 29.0, 1.0);
        finish(&mut app, 2, 25.0, 3.0);
        app.selected = 1; // not finished
        app.update(key(KeyCode::Char('2')));
        while app.sort.column != Column::Mean {
            app.update(key(KeyCode::Right));
        }
        app.update(key(KeyCode::Down));
        assert_eq!(app.selected, 2, "jumps to the table's top row");
        app.update(key(KeyCode::Down));
        assert_eq!(app.selected, 0);
        app.update(key(KeyCode::Down));
        assert_eq!(app.selected, 0);
    }

    #[test]
    fn material_cycles_in_heat_map() {
        let mut app = started(27);
        app.update(key(KeyCode::Char('3')));
        app.update(key(KeyCode::Right));
        assert_eq!(app.material, 1);
        app.update(key(KeyCode::Right));
        app.update(key(KeyCode::Right));
        assert_eq!(app.material, 0);
        app.update(key(KeyCode::Char('m')));
        assert_eq!(app.material, 1);
        app.update(key(KeyCode::Left));
        app.update(key(KeyCode::Left));
        assert_eq!(app.material, 2);
    }

    #[test]
    fn favourable_window() {
        let r = Requirements::default();
        assert!(favourable(&r, 25.0, 2.0));
        assert!(favourable(&r, 30.0, 0.0));
        assert!(!favourable(&r, 24.9, 1.0));
        assert!(!favourable(&r, 27.0, 2.1));
        assert!(!favourable(&r, f64::NAN, 1.0));
    }
}
