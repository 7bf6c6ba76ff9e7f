//! The overview: one row a scenario (state, progress gauge over simulated time, ETA,
//! throughput) and, below, mass-flow sparklines for the running scenarios with the mean and sd
//! so far (recently finished ones fill free slots, so the panel never goes blank at the end).

use super::super::app::{App, Scenario, State};
use super::{duration, num, rate, series, state_color};
use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style, Stylize};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Gauge, Paragraph, Sparkline, Widget};

/// Rows a sparkline slot takes (title line + bars).
const SLOT_ROWS: u16 = 3;

/// Draws the overview into `area`.
pub fn render(app: &App, area: Rect, buf: &mut Buffer) {
    if app.scenarios.is_empty() {
        Paragraph::new("Waiting for the runner to announce the study…")
            .italic()
            .block(Block::bordered().title(" Scenarios "))
            .render(area, buf);
        return;
    }
    let shown = sparkline_scenarios(app);
    // NOTE: the sparklines get one slot per shown scenario, but the list keeps at least 6 rows
    // (3 scenarios); when the list needs fewer rows than it could have, the sparklines take
    // the rest and draw taller bars.
    let want = if shown.is_empty() {
        0
    } else {
        2 + SLOT_ROWS * shown.len() as u16
    };
    let list_need = app.scenarios.len() as u16 + 3;
    let spark_h = want.min(area.height.saturating_sub(6));
    let spark_h = spark_h.max(area.height.saturating_sub(list_need));
    // too little room for even one slot: give it all to the list
    let spark_h = if want == 0 || spark_h < 2 + SLOT_ROWS {
        0
    } else {
        spark_h
    };
    let [list, sparks] =
        Layout::vertical([Constraint::Min(0), Constraint::Length(spark_h)]).areas(area);
    scenario_list(app, list, buf);
    if spark_h > 0 {
        sparklines(app, &shown, sparks, buf);
    }
}

/// The column widths of a scenario row: name, state, gauge, time, ETA, rate.
/// Below 76 columns the rate is dropped, below 66 the ETA too (zero-width rectangles), so the
/// gauge and the times stay readable.
fn row_columns(area: Rect, name_w: u16) -> [Rect; 6] {
    let rate_w = if area.width >= 76 { 8 } else { 0 };
    let eta_w = if area.width >= 66 { 6 } else { 0 };
    Layout::horizontal([
        Constraint::Length(name_w),
        Constraint::Length(13),
        Constraint::Min(8),
        Constraint::Length(11),
        Constraint::Length(eta_w),
        Constraint::Length(rate_w),
    ])
    .spacing(1)
    .areas(area)
}

fn scenario_list(app: &App, area: Rect, buf: &mut Buffer) {
    let block = Block::bordered().title(Line::from(vec![
        Span::raw(" Scenarios ").bold(),
        Span::raw(format!("({}) ", app.scenarios.len())),
    ]));
    let inner = block.inner(area);
    block.render(area, buf);
    if inner.height < 2 {
        return;
    }
    let longest = app
        .scenarios
        .iter()
        .map(|s| s.info.name.chars().count())
        .max()
        .unwrap_or(8);
    let name_w = (longest as u16 + 2).clamp(10, 28).min(inner.width / 3);
    let header_area = Rect { height: 1, ..inner };
    let [n, st, g, t, e, r] = row_columns(header_area, name_w);
    let hs = Style::new().add_modifier(Modifier::BOLD | Modifier::UNDERLINED);
    for (rect, label) in [
        (n, "  scenario"),
        (st, "state"),
        (g, "progress"),
        (t, "sim t / end"),
        (e, "ETA"),
        (r, "p-step/s"),
    ] {
        Span::styled(label, hs).render(rect, buf);
    }
    let rows = (inner.height - 1) as usize;
    // NOTE: scroll so the selection stays in view; computed from the selection alone, so
    // drawing needs no mutable scroll state.
    let offset = app.selected.saturating_sub(rows.saturating_sub(1));
    for (k, (i, s)) in app
        .scenarios
        .iter()
        .enumerate()
        .skip(offset)
        .take(rows)
        .enumerate()
    {
        let row = Rect {
            y: inner.y + 1 + k as u16,
            height: 1,
            ..inner
        };
        scenario_row(s, i == app.selected, row, name_w, buf);
    }
}

fn scenario_row(s: &Scenario, selected: bool, row: Rect, name_w: u16, buf: &mut Buffer) {
    let [n, st, g, t, e, r] = row_columns(row, name_w);
    let color = state_color(&s.state);
    let marker = if selected { "▶ " } else { "  " };
    let name_style = if selected {
        Style::new().add_modifier(Modifier::REVERSED | Modifier::BOLD)
    } else {
        Style::new()
    };
    Span::styled(format!("{marker}{}", s.info.name), name_style).render(n, buf);
    let label = if s.cancel_requested {
        "cancel…"
    } else {
        s.state.label()
    };
    // the phase (fill, settle, feed) beside the state while it runs; "on disk" for results
    // found from an earlier run
    let detail = match s.state {
        State::Running | State::Paused => s.phase.as_str(),
        State::Done if s.resumed => "on disk",
        _ => "",
    };
    Line::from(vec![
        Span::styled(label, Style::new().fg(color)),
        Span::raw(" "),
        Span::raw(detail).dim(),
    ])
    .render(st, buf);
    let label = format!("{:.0}%", 100.0 * s.progress());
    Gauge::default()
        .ratio(s.progress())
        .use_unicode(true)
        .label(label)
        .gauge_style(Style::new().fg(color))
        .render(g, buf);
    Span::raw(format!(
        "{:>5}/{:<5}",
        num(s.sim_time, 2),
        num(s.info.end_time, 2)
    ))
    .render(t, buf);
    // NOTE: a paused scenario's ETA would be stale; a blank says it is not moving.
    let eta = if s.state == State::Running {
        duration(s.eta_s)
    } else {
        String::new()
    };
    Span::raw(format!("{eta:>6}")).render(e, buf);
    let steps = if s.is_active() {
        rate(s.particle_steps_per_s)
    } else if let Some(sum) = &s.summary {
        rate(sum.particle_steps_per_s)
    } else {
        String::new()
    };
    Span::raw(format!("{steps:>8}")).render(r, buf);
}

/// The scenarios with a sparkline: the active ones, then the most recently finished ones with
/// samples, at most as many slots as scenarios are active (at least two).
pub fn sparkline_scenarios(app: &App) -> Vec<usize> {
    let active: Vec<usize> = (0..app.scenarios.len())
        .filter(|&i| app.scenarios[i].is_active())
        .collect();
    let slots = active.len().max(2);
    let mut out = active;
    // NOTE: "most recent" is approximated by the highest index, the runner's start order.
    for i in (0..app.scenarios.len()).rev() {
        if out.len() >= slots {
            break;
        }
        let s = &app.scenarios[i];
        if s.state.is_final() && !s.series.is_empty() {
            out.push(i);
        }
    }
    out
}

fn sparklines(app: &App, shown: &[usize], area: Rect, buf: &mut Buffer) {
    let block = Block::bordered().title(Line::from(vec![
        Span::raw(" Mass flow ").bold(),
        Span::raw("(kg/h, whole run so far) "),
    ]));
    let inner = block.inner(area);
    block.render(area, buf);
    let fit = (inner.height / SLOT_ROWS) as usize;
    // spare rows make every slot taller (bars of more levels), up to 8 rows a slot
    let slot_h = (inner.height / shown.len().clamp(1, fit.max(1)) as u16).clamp(SLOT_ROWS, 8);
    // NOTE: keep the selected scenario's sparkline in view when there are more than fit.
    let skip = shown
        .iter()
        .position(|&i| i == app.selected)
        .map_or(0, |p| p.saturating_sub(fit.saturating_sub(1)));
    for (k, &i) in shown.iter().skip(skip).take(fit).enumerate() {
        let slot = Rect {
            y: inner.y + k as u16 * slot_h,
            height: slot_h,
            ..inner
        };
        sparkline_slot(&app.scenarios[i], i == app.selected, slot, buf);
    }
}

fn sparkline_slot(s: &Scenario, selected: bool, area: Rect, buf: &mut Buffer) {
    let [title, bars] = Layout::vertical([Constraint::Length(1), Constraint::Min(1)]).areas(area);
    let color = state_color(&s.state);
    let v = &s.series;
    let bucketed = series::bucket_means(&v.flow, bars.width as usize);
    let range = series::finite_range(bucketed.iter().copied());
    let mut spans = vec![
        Span::styled(
            format!("{} ", s.info.name),
            if selected {
                Style::new().add_modifier(Modifier::REVERSED | Modifier::BOLD)
            } else {
                Style::new().bold()
            },
        ),
        Span::styled(format!("{} ", s.state.label()), Style::new().fg(color)),
        Span::raw(format!(
            "mean {} sd {}",
            v.mean().map_or("–".into(), |m| num(m, 2)),
            v.sd().map_or("–".into(), |m| num(m, 2)),
        )),
    ];
    if let Some(last) = v.flow.last() {
        spans.push(Span::raw(format!("  now {}", num(*last, 2))).dim());
    }
    if let Some((lo, hi)) = range {
        spans.push(Span::raw(format!("  [{}…{}]", num(lo, 1), num(hi, 1))).dim());
    }
    Line::from(spans).render(title, buf);
    if v.is_empty() {
        Span::raw("  no samples yet (filling)")
            .italic()
            .render(bars, buf);
        return;
    }
    // NOTE: bars start at the lowest value shown, not at zero: a flow of 27 ± 1 kg/h would be
    // a flat block from zero. The lowest value keeps the lowest bar level (one eighth of a
    // row), so a constant flow (zero before the powder reaches the outlet) is a visible flat
    // line rather than nothing.
    let (lo, hi) = range.unwrap_or((0.0, 1.0));
    let span = (hi - lo).max(1e-9);
    let base = 100u64.div_ceil(8 * u64::from(bars.height.max(1)));
    let data: Vec<u64> = bucketed
        .iter()
        .map(|x| {
            if x.is_finite() {
                base + ((x - lo) / span * (100 - base) as f64).round() as u64
            } else {
                0
            }
        })
        .collect();
    Sparkline::default()
        .data(data)
        .max(100)
        .style(Style::new().fg(if s.is_active() { Color::Green } else { color }))
        .render(bars, buf);
}

#[cfg(test)]
mod tests {
    use super::super::super::app::{Msg, State};
    use super::super::tests::{busy_app, draw, find, lines, text};
    use super::*;
    use feedtwin_studies::events::Event;
    use ratatui::style::Color;

    #[test]
    fn rows_show_state_gauge_time_eta_and_rate() {
        let app = busy_app(3, 100);
        let b = draw(&app, 80, 24);
        let l = lines(&b);
        let row0 = l.iter().find(|l| l.contains("▶ s100_r1_good")).unwrap();
        assert!(row0.contains("running feed"), "{row0}");
        assert!(row0.contains("25%"), "{row0}");
        assert!(row0.contains(" 0.50/2.00"), "{row0}");
        assert!(row0.contains("1m15s"), "{row0}");
        assert!(row0.contains("1.50M"), "{row0}");
        let row1 = l.iter().find(|l| l.contains("  s200_r1_good")).unwrap();
        assert!(row1.contains("done") && row1.contains("100%"), "{row1}");
        let row2 = l.iter().find(|l| l.contains("  s300_r1_good")).unwrap();
        assert!(row2.contains("queued") && row2.contains("0%"), "{row2}");
        // the running gauge is filled a quarter of its width in the state colour
        let (x, y) = find(&b, "▶ s100_r1_good").unwrap();
        let cells: Vec<_> = (x..80).map(|x| &b[(x, y)]).collect();
        let green_full = cells
            .iter()
            .filter(|c| c.symbol() == "█" && c.fg == Color::Green)
            .count();
        assert!(green_full >= 2, "gauge cells filled: {green_full}");
        let (sx, sy) = find(&b, "running").unwrap();
        assert_eq!(b[(sx, sy)].fg, Color::Green);
    }

    #[test]
    fn sparkline_with_mean_and_sd_so_far() {
        let app = busy_app(3, 500);
        let b = draw(&app, 80, 24);
        let t = text(&b);
        assert!(t.contains("Mass flow"), "{t}");
        let m = app.scenarios[0].series.mean().unwrap();
        let sd = app.scenarios[0].series.sd().unwrap();
        assert!(t.contains(&format!("mean {m:.2} sd {sd:.2}")), "{t}");
        // bars of several heights from the sine, in green for a running scenario
        let (_, y) = find(&b, &format!("mean {m:.2}")).unwrap();
        let bar_rows: String = lines(&b)[y as usize + 1..y as usize + 8].concat();
        let levels: std::collections::BTreeSet<char> = bar_rows
            .chars()
            .filter(|c| "▁▂▃▄▅▆▇█".contains(*c))
            .collect();
        assert!(levels.len() >= 4, "{bar_rows}");
        assert_eq!(b[(2, y + 2)].fg, Color::Green);
    }

    #[test]
    fn selection_scrolls_into_view_and_is_marked() {
        let mut app = busy_app(27, 10);
        app.selected = 20;
        let b = draw(&app, 80, 24);
        let t = text(&b);
        assert!(
            t.contains(&format!("▶ {}", app.scenarios[20].info.name)),
            "{t}"
        );
        // the list scrolled: its first row is no longer scenario 0
        let first_row = &lines(&b)[3];
        assert!(!first_row.contains("s100_r1_good"), "{first_row}");
    }

    #[test]
    fn narrow_terminal_drops_rate_then_eta() {
        let app = busy_app(3, 10);
        let row = |w| {
            let b = draw(&app, w, 24);
            lines(&b)
                .into_iter()
                .find(|l| l.contains("▶ s100_r1_good"))
                .unwrap()
        };
        let r = row(80);
        assert!(r.contains("1.50M") && r.contains("1m15s"), "{r}");
        let r = row(70);
        assert!(!r.contains("1.50M") && r.contains("1m15s"), "{r}");
        let r = row(60);
        assert!(!r.contains("1m15s") && r.contains("0.50/2.00"), "{r}");
    }

    #[test]
    fn waiting_and_no_samples_messages() {
        let app = super::super::super::app::App::new(Default::default());
        assert!(text(&draw(&app, 80, 24)).contains("Waiting for the runner"));
        let mut app = busy_app(3, 0);
        app.update(Msg::Sim(Event::ScenarioStarted {
            index: 2,
            from_time: 0.0,
        }));
        assert_eq!(app.scenarios[2].state, State::Running);
        assert!(text(&draw(&app, 80, 30)).contains("no samples yet"));
    }

    #[test]
    fn constant_flow_is_a_flat_line() {
        let mut app = busy_app(1, 0);
        for i in 0..30 {
            app.update(Msg::Sim(Event::Sample {
                index: 0,
                time: i as f64 * 0.01,
                mass_flow_kg_h: 0.0,
                fill_pct: 2.0,
                feed_factor_g_rev: 0.0,
            }));
        }
        let b = draw(&app, 80, 24);
        let (_, y) = find(&b, "mean 0.00 sd 0.00").unwrap();
        let l = lines(&b);
        let rows = &l[y as usize + 1..y as usize + 9];
        assert!(
            rows.iter().any(|r| r.matches('▁').count() == 30),
            "{}",
            rows.join("\n")
        );
        // the single shown scenario gets taller bars when the list leaves room
        assert!(
            rows.iter()
                .filter(|r| r.trim_matches(['│', ' ']).is_empty())
                .count()
                >= 4
        );
    }

    #[test]
    fn finished_scenarios_fill_free_sparkline_slots() {
        let mut app = busy_app(3, 50);
        app.update(Msg::Sim(Event::ScenarioFinished {
            index: 0,
            summary: Default::default(),
            resumed: false,
        }));
        assert_eq!(sparkline_scenarios(&app), vec![0]);
        let t = text(&draw(&app, 80, 24));
        assert!(t.contains("s100_r1_good done mean"), "{t}");
    }
}
