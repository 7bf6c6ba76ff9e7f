//! Redraw benchmark: a frame should take under 16 ms with 27 scenarios and 10⁴-point series.
//! Ignored by default because it only prints figures (timings are never asserted); run it with
//! `cargo test --release -p feedtwin-tui redraw_benchmark -- --ignored --nocapture`.

use super::app::tests::{key, study, summary};
use super::app::{App, Msg, Requirements};
use feedtwin_studies::events::Event;
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::crossterm::event::KeyCode;
use std::time::Instant;

/// 27 scenarios, all with 10⁴ samples: 18 running, 9 finished (so every view has data).
fn loaded_app() -> App {
    let mut app = App::new(Requirements::default());
    app.update(Msg::Sim(study(27)));
    for i in 0..27 {
        app.update(Msg::Sim(Event::ScenarioStarted {
            index: i,
            from_time: 0.0,
        }));
        app.update(Msg::Sim(Event::Progress {
            index: i,
            sim_time: 1.0,
            phase: "feed".into(),
            particles: 10_000,
            particle_steps_per_s: 1e6,
            eta_s: 60.0,
            end_time: 2.0,
        }));
        for k in 0..10_000 {
            let t = k as f64 * 1e-3;
            app.update(Msg::Sim(Event::Sample {
                index: i,
                time: t,
                mass_flow_kg_h: 27.0 + (t * 31.0 + i as f64).sin() + 0.3 * (t * 170.0).cos(),
                fill_pct: 95.0 - 0.008 * k as f64,
                feed_factor_g_rev: 1.1 + 0.003 * (95.0 - 0.008 * k as f64),
            }));
        }
        if i % 3 == 0 {
            app.update(Msg::Sim(Event::ScenarioFinished {
                index: i,
                summary: summary(24.0 + i as f64 * 0.3, 0.5 + 0.1 * i as f64),
                resumed: false,
            }));
        }
    }
    app
}

#[test]
#[ignore = "benchmark: prints figures, run with --ignored --nocapture"]
fn redraw_benchmark() {
    let mut app = loaded_app();
    for (w, h) in [(80u16, 24u16), (200, 60)] {
        for view in ['1', '2', '3', '4', '5'] {
            app.update(key(KeyCode::Char(view)));
            let mut term = Terminal::new(TestBackend::new(w, h)).unwrap();
            let mut times = Vec::new();
            for frame in 0..60 {
                // NOTE: a fresh sample each frame, as in a live run, so nothing is reused.
                app.update(Msg::Sim(Event::Sample {
                    index: 1,
                    time: 10.0 + frame as f64 * 1e-3,
                    mass_flow_kg_h: 27.0,
                    fill_pct: 10.0,
                    feed_factor_g_rev: 1.2,
                }));
                let t = Instant::now();
                term.draw(|f| f.render_widget(&app, f.area())).unwrap();
                times.push(t.elapsed().as_secs_f64() * 1e3);
            }
            times.sort_by(f64::total_cmp);
            let text: String = term
                .backend()
                .buffer()
                .content()
                .iter()
                .map(|c| c.symbol())
                .collect();
            assert!(text.contains("quit"), "the frame was drawn");
            println!(
                "redraw {w}x{h} view {view}: median {:.3} ms, max {:.3} ms a frame (27 scenarios x 10^4 samples)",
                times[times.len() / 2],
                times[times.len() - 1]
            );
        }
    }
}
