//! State transitions of [`App::update`], and the fixtures the view tests share.

use super::keys::SLURM_NO_PAUSE;
use super::*;
use feedtwin_studies::events::ScenarioInfo;
use feedtwin_studies::results::ScenarioSummary;
use ratatui::crossterm::event::{KeyCode, KeyEventKind, KeyModifiers};

/// A study of `n` scenarios, a full factorial for n = 27: rpm 100/200/300 fastest, then
/// ratio 1/2/3, then material good/poor/fair; end time 2 s.
pub(crate) fn study(n: usize) -> Event {
    let mats = ["good", "poor", "fair"];
    Event::StudyStarted {
        name: "quick".into(),
        out_dir: "out/quick".into(),
        scenarios: (0..n)
            .map(|i| {
                let name = format!(
                    "s{}_r{}_{}",
                    100 * (1 + i % 3),
                    1 + (i / 3) % 3,
                    mats[(i / 9) % 3]
                );
                ScenarioInfo {
                    index: i,
                    point: name.clone(),
                    name,
                    material: mats[(i / 9) % 3].into(),
                    screw_rpm: 100.0 * (1 + i % 3) as f64,
                    ratio: (1 + (i / 3) % 3) as f64,
                    replicate: 0,
                    end_time: 2.0,
                }
            })
            .collect(),
    }
}

/// `points` design points of [`study`]'s layout, each `reps` times: scenario i is replicate
/// i / points of point i % points, named `<point>_rep<k>`.
pub(crate) fn replicated_study(points: usize, reps: usize) -> Event {
    let Event::StudyStarted {
        name,
        out_dir,
        scenarios,
    } = study(points)
    else {
        unreachable!("study() starts a study")
    };
    Event::StudyStarted {
        name,
        out_dir,
        scenarios: (0..points * reps)
            .map(|i| {
                let mut info = scenarios[i % points].clone();
                info.index = i;
                info.replicate = (i / points) as u32;
                info.name = format!("{}_rep{}", info.point, info.replicate);
                info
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
        back_drawdown: 0.44,
        front_drawdown: 0.4,
        late_flow_kg_h: 27.5,
        flow_rise: 0.04,
        force_left_n: 0.02,
        force_right_n: 0.018,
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
        Some(Action::Control {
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
        Some(Action::Control {
            index: 0,
            cmd: Command::Run
        })
    );
    assert_eq!(app.scenarios[0].state, State::Running);
    assert_eq!(
        app.update(key(KeyCode::Char('c'))),
        Some(Action::Control {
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
fn a_slurm_scenario_refuses_pause_and_cancels_its_task() {
    let mut app = started(2).on_slurm();
    app.update(Msg::Sim(Event::ScenarioStarted {
        index: 0,
        from_time: 0.0,
    }));
    for k in ['p', ' '] {
        assert_eq!(app.update(key(KeyCode::Char(k))), None, "{k}: no command");
        assert_eq!(app.scenarios[0].state, State::Running, "{k}: still running");
        assert_eq!(app.log.back().map(String::as_str), Some(SLURM_NO_PAUSE));
    }
    // a queued one is refused the same way, and is not marked paused when it starts
    app.selected = 1;
    assert_eq!(app.update(key(KeyCode::Char('p'))), None);
    app.update(Msg::Sim(Event::ScenarioStarted {
        index: 1,
        from_time: 0.0,
    }));
    assert_eq!(app.scenarios[1].state, State::Running);
    assert_eq!(
        app.update(key(KeyCode::Char('c'))),
        Some(Action::Control {
            index: 1,
            cmd: Command::Cancel
        })
    );
    assert!(app.scenarios[1].cancel_requested);
    // a finished one says nothing
    app.update(Msg::Sim(Event::ScenarioCancelled { index: 1 }));
    let lines = app.log.len();
    assert_eq!(app.update(key(KeyCode::Char('p'))), None);
    assert_eq!(app.log.len(), lines);
}

#[test]
fn quit_cancels_then_exits_when_runner_returns() {
    let mut app = started(2);
    app.update(Msg::Sim(Event::ScenarioStarted {
        index: 0,
        from_time: 0.0,
    }));
    assert_eq!(app.update(key(KeyCode::Char('q'))), Some(Action::CancelAll));
    assert!(app.quitting);
    assert_eq!(app.update(Msg::RunnerDone(Ok(false))), Some(Action::Exit));
    assert_eq!(app.scenarios[0].state, State::Cancelled);
}

#[test]
fn second_quit_or_ctrl_c_exits_at_once() {
    let mut app = started(1);
    let ctrl_c = Msg::Key(KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL));
    assert_eq!(app.update(ctrl_c.clone()), Some(Action::CancelAll));
    assert_eq!(app.update(ctrl_c), Some(Action::Exit));
}

#[test]
fn quit_after_runner_done_exits_and_errors_are_logged() {
    let mut app = started(1);
    assert_eq!(app.update(Msg::RunnerDone(Err("disk full".into()))), None);
    assert!(app.log.back().unwrap().contains("disk full"));
    assert!(!app.runner_busy());
    assert_eq!(app.update(key(KeyCode::Char('q'))), Some(Action::Exit));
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
fn replicates_make_one_row_per_design_point() {
    // Two points, three replicates: scenarios 0, 2, 4 are point s100_r1_good, 1, 3, 5 s200_r1_good.
    let mut app = App::new(Requirements::default());
    app.update(Msg::Sim(replicated_study(2, 3)));
    assert!(app.replicated());
    assert_eq!(app.point_members(4), vec![0, 2, 4]);
    assert_eq!(app.result_rows(), Vec::<usize>::new());
    // A late replicate alone makes its point a row, under its first scenario.
    finish(&mut app, 4, 26.0, 1.0);
    assert_eq!(app.result_rows(), vec![0]);
    assert_eq!(app.row_name(0), "s100_r1_good");
    finish(&mut app, 0, 27.0, 1.0);
    finish(&mut app, 2, 28.0, 1.0);
    // 26, 27, 28: mean 27, sd 1, half-width t_{0.975,2} / √3 = 2.484.
    let p = app.point_stats(0).unwrap();
    let m = p.get("mean_flow_kg_h");
    assert_eq!((p.done, p.total, m.mean, m.sd), (3, 3, 27.0, 1.0));
    assert!((m.half_width - 4.302_652_73 / 3f64.sqrt()).abs() < 1e-6);
    // 24.5-29.5 crosses the lower limit 25: uncertain.
    assert_eq!(p.verdict(&app.requirements), Verdict::Uncertain);
    // The second point: 27.4 ± 0.25 with sd 1 in every replicate: in.
    for (i, q) in [(1, 27.3), (3, 27.4), (5, 27.5)] {
        finish(&mut app, i, q, 1.0);
    }
    assert_eq!(
        app.point_stats(1).unwrap().verdict(&app.requirements),
        Verdict::In
    );
    // Rows sort by the points' means.
    app.update(key(KeyCode::Char('2')));
    while app.sort.column != Column::Mean {
        app.update(key(KeyCode::Right));
    }
    assert_eq!(app.result_rows(), vec![0, 1]);
    app.update(key(KeyCode::Char('s')));
    assert_eq!(app.result_rows(), vec![1, 0]);
    // Without replicates every finished scenario is a row, judged on its own values.
    let mut one = started(2);
    finish(&mut one, 1, 27.0, 1.0);
    assert!(!one.replicated());
    assert_eq!(one.result_rows(), vec![1]);
    assert_eq!(
        one.point_stats(1).unwrap().verdict(&one.requirements),
        Verdict::In
    );
    finish(&mut one, 0, 27.0, 2.1);
    assert_eq!(
        one.point_stats(0).unwrap().verdict(&one.requirements),
        Verdict::Out
    );
}
