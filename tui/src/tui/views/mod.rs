//! Drawing: pure functions from `&App` to a buffer. The root widget lays out the tab bar, the
//! current view, a status line and the help line; each view lives in its own module.
//!
//! Colours are the terminal's named ANSI colours (which dark and light themes both remap to
//! readable shades) plus explicit foreground/background pairs where a cell is filled (gauges,
//! heat-map cells), so nothing depends on the terminal's own background.

pub mod detail;
pub mod heatmap;
pub mod measured;
pub mod overview;
pub mod results;
pub mod series;

use super::app::{App, State, View};
use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style, Stylize};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Tabs, Widget};

impl Widget for &App {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let [tabs, body, status, help] = Layout::vertical([
            Constraint::Length(1),
            Constraint::Min(0),
            Constraint::Length(1),
            Constraint::Length(1),
        ])
        .areas(area);
        header(self, tabs, buf);
        match self.view {
            View::Overview => overview::render(self, body, buf),
            View::Results => results::render(self, body, buf),
            View::HeatMap => heatmap::render(self, body, buf),
            View::Detail => detail::render(self, body, buf),
            View::Measured => measured::render(self, body, buf),
        }
        status_line(self, status, buf);
        help_line(self, help, buf);
    }
}

fn header(app: &App, area: Rect, buf: &mut Buffer) {
    let (done, bad, total) = app.counts();
    let mut right = vec![Span::raw(format!("{done}/{total} done")).bold()];
    if bad > 0 {
        right.push(Span::raw(format!(" · {bad} failed/cancelled")).fg(Color::Red));
    }
    let right = Line::from(right);
    let titles = View::ALL
        .iter()
        .enumerate()
        .map(|(i, v)| format!("{} {}", i + 1, v.title()));
    let [left, rest] =
        Layout::horizontal([Constraint::Min(0), Constraint::Length(right.width() as u16)])
            .areas(area);
    Tabs::new(titles)
        .select(app.view as usize)
        .highlight_style(Style::new().add_modifier(Modifier::REVERSED | Modifier::BOLD))
        .divider("│")
        .padding("", "")
        .render(left, buf);
    right.render(rest, buf);
}

fn status_line(app: &App, area: Rect, buf: &mut Buffer) {
    let line = if app.quitting {
        Line::from("Cancelling running scenarios; their checkpoints are kept. q again: leave now.")
            .fg(Color::Yellow)
            .bold()
    } else {
        let mut spans = vec![];
        if !app.study.is_empty() {
            spans.push(Span::raw(format!("{} → {}", app.study, app.out_dir)).bold());
        } else {
            spans.push(Span::raw("waiting for the runner…").italic());
        }
        // NOTE: how the study ended is the runner's last log line; only an error is added.
        if let Some(Err(_)) = &app.runner_done {
            spans.push(Span::raw("  runner error").fg(Color::Red));
        }
        if let Some(l) = app.log.back() {
            spans.push(Span::raw("  "));
            spans.push(Span::raw(l.clone()).dim());
        }
        Line::from(spans)
    };
    Paragraph::new(line).render(area, buf);
}

fn help_line(app: &App, area: Rect, buf: &mut Buffer) {
    let mut keys: Vec<(&str, &str)> = vec![("q", "quit"), ("1-5/Tab", "view")];
    // NOTE: a Slurm task cannot be paused from here (the `p` key says so); `c` ends its task.
    let (pause, cancel) = if app.on_slurm {
        (("p", "no pause on Slurm"), ("c", "cancel (scancel)"))
    } else {
        (("p", "pause/resume"), ("c", "cancel"))
    };
    match app.view {
        View::Overview => keys.extend([("↑↓", "select"), ("Enter", "detail"), pause, cancel]),
        View::Results => keys.extend([
            ("↑↓", "select"),
            ("←→", "sort by"),
            ("s", "asc/desc"),
            ("Enter", "detail"),
        ]),
        View::HeatMap => keys.extend([("←→/m", "material")]),
        View::Detail => keys.extend([("↑↓", "scenario"), pause, cancel, ("Esc", "back")]),
        View::Measured => {}
    }
    let mut spans = Vec::new();
    for (k, what) in keys {
        spans.push(Span::raw(format!(" {k} ")).reversed());
        spans.push(Span::raw(format!(" {what} ")));
    }
    Paragraph::new(Line::from(spans)).render(area, buf);
}

/// The colour of a scenario's state.
pub fn state_color(s: &State) -> Color {
    match s {
        State::Queued => Color::Gray,
        State::Running => Color::Green,
        State::Paused => Color::Yellow,
        State::Done => Color::Cyan,
        State::Failed(_) => Color::Red,
        State::Cancelled => Color::Magenta,
    }
}

/// A number with `prec` decimals, or `–` when it is not finite.
pub fn num(v: f64, prec: usize) -> String {
    if v.is_finite() {
        format!("{v:.prec$}")
    } else {
        "–".into()
    }
}

/// Wall-clock seconds as `12s`, `3m05s` or `1h02m`; `–` when unknown.
pub fn duration(s: f64) -> String {
    if !s.is_finite() || s < 0.0 {
        return "–".into();
    }
    let t = s.round() as u64;
    match t {
        0..60 => format!("{t}s"),
        60..3600 => format!("{}m{:02}s", t / 60, t % 60),
        _ => format!("{}h{:02}m", t / 3600, (t % 3600) / 60),
    }
}

/// A rate with an SI suffix: `950`, `12.3k`, `1.25M`.
pub fn rate(v: f64) -> String {
    if !v.is_finite() || v <= 0.0 {
        "–".into()
    } else if v >= 1e9 {
        format!("{:.2}G", v / 1e9)
    } else if v >= 1e6 {
        format!("{:.2}M", v / 1e6)
    } else if v >= 1e3 {
        format!("{:.1}k", v / 1e3)
    } else {
        format!("{v:.0}")
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::super::app::tests::{key, study, summary};
    use super::super::app::{App, Msg, Requirements};
    use feedtwin_studies::events::Event;
    use ratatui::Terminal;
    use ratatui::backend::TestBackend;
    use ratatui::buffer::Buffer;
    use ratatui::crossterm::event::KeyCode;

    /// Draws the app into a `w` x `h` test terminal and returns the buffer.
    pub(crate) fn draw(app: &App, w: u16, h: u16) -> Buffer {
        let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
        t.draw(|f| f.render_widget(app, f.area())).unwrap();
        t.backend().buffer().clone()
    }

    /// The buffer's rows as strings.
    pub(crate) fn lines(b: &Buffer) -> Vec<String> {
        (0..b.area.height)
            .map(|y| (0..b.area.width).map(|x| b[(x, y)].symbol()).collect())
            .collect()
    }

    /// The whole buffer as one string (rows joined by newlines).
    pub(crate) fn text(b: &Buffer) -> String {
        lines(b).join("\n")
    }

    /// Positions of the cells where `needle` starts, row by row.
    pub(crate) fn find_all(b: &Buffer, needle: &str) -> Vec<(u16, u16)> {
        let mut out = Vec::new();
        for (y, l) in lines(b).iter().enumerate() {
            for (byte, _) in l.match_indices(needle) {
                out.push((l[..byte].chars().count() as u16, y as u16));
            }
        }
        out
    }

    /// Position of the first cell where `needle` starts.
    pub(crate) fn find(b: &Buffer, needle: &str) -> Option<(u16, u16)> {
        find_all(b, needle).into_iter().next()
    }

    /// A study of `n` scenarios with scenario 0 running with `samples` samples, scenario 1
    /// finished (mean 27, sd 1.2) and the rest queued.
    pub(crate) fn busy_app(n: usize, samples: usize) -> App {
        let mut app = App::new(Requirements::default());
        app.update(Msg::Sim(study(n)));
        app.update(Msg::Sim(Event::ScenarioStarted {
            index: 0,
            from_time: 0.0,
        }));
        app.update(Msg::Sim(Event::Progress {
            index: 0,
            sim_time: 0.5,
            phase: "feed".into(),
            particles: 4200,
            particle_steps_per_s: 1.5e6,
            eta_s: 75.0,
            end_time: 2.0,
        }));
        for i in 0..samples {
            let t = i as f64 * 1e-3;
            app.update(Msg::Sim(Event::Sample {
                index: 0,
                time: t,
                mass_flow_kg_h: 27.0 + 2.0 * (t * 40.0).sin(),
                fill_pct: 90.0 - 80.0 * i as f64 / samples.max(1) as f64,
                feed_factor_g_rev: 1.2 + 0.004 * (90.0 - 80.0 * i as f64 / samples.max(1) as f64),
            }));
        }
        if n > 1 {
            app.update(Msg::Sim(Event::ScenarioFinished {
                index: 1,
                summary: summary(27.0, 1.2),
                resumed: false,
            }));
        }
        app
    }

    #[test]
    fn header_tabs_counts_status_and_help() {
        let mut app = busy_app(3, 10);
        app.update(Msg::Sim(Event::Log("wrote checkpoint".into())));
        let b = draw(&app, 80, 24);
        let l = lines(&b);
        assert!(
            l[0].starts_with("1 Scenarios│2 Results│3 Heat map│4 Detail"),
            "{}",
            l[0]
        );
        assert!(l[0].trim_end().ends_with("1/3 done"), "{}", l[0]);
        assert!(l[22].contains("quick → out/quick"), "{}", l[22]);
        assert!(l[22].contains("wrote checkpoint"), "{}", l[22]);
        assert!(l[23].contains(" q  quit"), "{}", l[23]);
        assert!(l[23].contains("pause/resume"), "{}", l[23]);
        // the selected tab is drawn reversed
        let (x, y) = find(&b, "1 Scenarios").unwrap();
        assert!(
            b[(x, y)]
                .modifier
                .contains(ratatui::style::Modifier::REVERSED)
        );
        app.update(key(KeyCode::Char('2')));
        let b = draw(&app, 80, 24);
        let help = &lines(&b)[23];
        assert!(
            help.contains("sort by") && help.trim_end().ends_with("detail"),
            "{help}"
        );
        app.update(key(KeyCode::Char('q')));
        let b = draw(&app, 80, 24);
        assert!(lines(&b)[22].contains("Cancelling running scenarios"));
    }

    #[test]
    fn the_help_on_slurm_names_no_pause_and_a_task_cancel() {
        let mut app = busy_app(3, 10).on_slurm();
        for view in ['1', '4'] {
            app.update(key(KeyCode::Char(view)));
            let help = lines(&draw(&app, 110, 24))[23].clone();
            assert!(
                help.contains(" p  no pause on Slurm") && help.contains(" c  cancel (scancel)"),
                "{view}: {help}"
            );
            assert!(!help.contains("pause/resume"), "{view}: {help}");
        }
        app.update(key(KeyCode::Char('p')));
        let status = lines(&draw(&app, 110, 24))[22].clone();
        assert!(
            status.contains("cannot pause a Slurm scenario from the TUI; c cancels it"),
            "{status}"
        );
    }

    #[test]
    fn formatting() {
        assert_eq!(super::num(f64::NAN, 2), "–");
        assert_eq!(super::num(1.234, 1), "1.2");
        assert_eq!(super::duration(5.4), "5s");
        assert_eq!(super::duration(185.0), "3m05s");
        assert_eq!(super::duration(3720.0), "1h02m");
        assert_eq!(super::duration(f64::NAN), "–");
        assert_eq!(super::rate(1.25e6), "1.25M");
        assert_eq!(super::rate(12_300.0), "12.3k");
        assert_eq!(super::rate(0.0), "–");
    }

    #[test]
    fn every_view_fits_small_and_large_terminals() {
        let mut app = busy_app(27, 2000);
        for view in ['1', '2', '3', '4', '5'] {
            app.update(key(KeyCode::Char(view)));
            for (w, h) in [(80, 24), (200, 60), (40, 10)] {
                let b = draw(&app, w, h);
                let l = lines(&b);
                assert!(
                    l[h as usize - 1].contains("quit"),
                    "help at {w}x{h} in {view}"
                );
            }
        }
    }
}
