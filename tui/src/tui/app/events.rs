//! How the runner's events change the scenarios: their states, progress, samples and results,
//! and the log.

use super::{Action, App, Scenario, Series, State};
use feedtwin_studies::events::Event;

impl App {
    pub(super) fn event(&mut self, e: Event) {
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

    /// `run_study` returned; the runner may stop without a final event per scenario (an
    /// error), so nothing is shown as running any more.
    pub(super) fn runner_done(&mut self, r: Result<bool, String>) -> Option<Action> {
        if let Err(e) = &r {
            self.push_log(format!("runner error: {e}"));
        }
        self.runner_done = Some(r);
        for s in &mut self.scenarios {
            if s.is_active() {
                s.state = State::Cancelled;
            }
        }
        self.quitting.then_some(Action::Exit)
    }
}
