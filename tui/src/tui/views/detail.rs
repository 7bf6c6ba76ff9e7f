//! The detail view of the selected scenario: mass flow against time, feed factor against fill
//! level (both downsampled to the chart's resolution), the flow-pattern metrics and the
//! region forces of its summary (or the live figures while it runs).

use super::super::app::{App, Requirements, Scenario, State};
use super::{duration, num, rate, series, state_color};
use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Style, Stylize};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Axis, Block, Chart, Dataset, GraphType, Paragraph, Widget, Wrap};

/// Draws the detail view into `area`.
pub fn render(app: &App, area: Rect, buf: &mut Buffer) {
    let Some(s) = app.selected_scenario() else {
        Paragraph::new("No scenario selected.")
            .italic()
            .block(Block::bordered().title(" Detail "))
            .render(area, buf);
        return;
    };
    // The metrics need 8 lines; the charts take whatever the terminal has beyond that.
    let [head, charts, metrics] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Min(6),
        Constraint::Length(10),
    ])
    .areas(area);
    heading(s, head, buf);
    let [flow, ff] =
        Layout::horizontal([Constraint::Percentage(55), Constraint::Percentage(45)]).areas(charts);
    flow_chart(s, app.requirements, flow, buf);
    feed_factor_chart(s, ff, buf);
    let [pattern, forces] =
        Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(metrics);
    pattern_metrics(s, pattern, buf);
    force_metrics(s, forces, buf);
}

fn heading(s: &Scenario, area: Rect, buf: &mut Buffer) {
    let i = &s.info;
    let mut spans = vec![
        Span::raw(format!(" {} ", i.name)).bold().reversed(),
        Span::raw(" "),
        Span::styled(
            s.state.label(),
            Style::new().fg(state_color(&s.state)).bold(),
        ),
        Span::raw(format!(
            "  {} · {} rpm · ratio {} · rep {} · t {}/{} s",
            i.material,
            num(i.screw_rpm, 0),
            num(i.ratio, 2),
            i.replicate,
            num(s.sim_time, 2),
            num(i.end_time, 2)
        )),
    ];
    if s.is_active() {
        spans.push(Span::raw(format!("  ETA {}", duration(s.eta_s))));
    }
    Line::from(spans).render(area, buf);
}

/// Three axis labels (ends and middle) with enough decimals to tell them apart.
fn axis_labels(lo: f64, hi: f64, prec: usize) -> Vec<Line<'static>> {
    let step = 0.5 * (hi - lo);
    let need = if step > 0.0 {
        (-step.log10()).ceil().max(0.0) as usize
    } else {
        0
    };
    let prec = prec.max(need).min(4);
    vec![
        Line::from(num(lo, prec)),
        Line::from(num(0.5 * (lo + hi), prec)),
        Line::from(num(hi, prec)),
    ]
}

fn flow_chart(s: &Scenario, req: Requirements, area: Rect, buf: &mut Buffer) {
    let v = &s.series;
    // NOTE: the mean and sd go in the bottom border, not a chart legend: ratatui hides a
    // legend that needs more than a quarter of the chart's width, as at 80 columns.
    let block = Block::bordered()
        .title(Line::from(" Mass flow (kg/h) vs time (s) ").bold())
        .title_bottom(
            Line::from(format!(
                " mean {} ± {} · {} samples ",
                v.mean().map_or("–".into(), |m| num(m, 2)),
                v.sd().map_or("–".into(), |m| num(m, 2)),
                v.len()
            ))
            .right_aligned(),
        );
    if v.is_empty() {
        Paragraph::new("No samples yet.")
            .italic()
            .block(block)
            .render(area, buf);
        return;
    }
    let (t0, t1) = (v.time[0], *v.time.last().unwrap_or(&v.time[0]));
    let (t0, t1) = if t1 > t0 { (t0, t1) } else { (t0, t0 + 1.0) };
    // NOTE: braille gives two dots a column; one min and one max point per dot column.
    let bins = 2 * area.width.saturating_sub(10).max(1) as usize;
    let pts = series::envelope(&v.time, &v.flow, t0, t1, bins);
    let (ylo, yhi) = series::padded(series::finite_range(pts.iter().map(|p| p.1)));
    let mean = v.mean().unwrap_or(f64::NAN);
    let mean_line = [(t0, mean), (t1, mean)];
    let lo_line = [(t0, req.flow_min_kg_h), (t1, req.flow_min_kg_h)];
    let hi_line = [(t0, req.flow_max_kg_h), (t1, req.flow_max_kg_h)];
    let mut sets = vec![
        Dataset::default()
            .marker(Marker::Braille)
            .graph_type(GraphType::Line)
            .style(Style::new().fg(Color::Green))
            .data(&pts),
        Dataset::default()
            .marker(Marker::Braille)
            .graph_type(GraphType::Line)
            .style(Style::new().fg(Color::Cyan))
            .data(&mean_line),
    ];
    // NOTE: the window's edges only when they fall inside the plotted range; otherwise they
    // would squash the signal.
    for (edge, line) in [(req.flow_min_kg_h, &lo_line), (req.flow_max_kg_h, &hi_line)] {
        if (ylo..=yhi).contains(&edge) {
            sets.push(
                Dataset::default()
                    .marker(Marker::Dot)
                    .graph_type(GraphType::Line)
                    .style(Style::new().fg(Color::Yellow))
                    .data(line),
            );
        }
    }
    Chart::new(sets)
        .block(block)
        .x_axis(
            Axis::default()
                .bounds([t0, t1])
                .labels(axis_labels(t0, t1, 2))
                .style(Style::new().dim()),
        )
        .y_axis(
            Axis::default()
                .bounds([ylo, yhi])
                .labels(axis_labels(ylo, yhi, 1))
                .style(Style::new().dim()),
        )
        .render(area, buf);
}

fn feed_factor_chart(s: &Scenario, area: Rect, buf: &mut Buffer) {
    let v = &s.series;
    let block = Block::bordered().title(Line::from(" Feed factor (g/rev) vs fill (%) ").bold());
    let (flo, fhi) = series::padded(series::finite_range(v.fill.iter().copied()));
    let bins = 2 * area.width.saturating_sub(10).max(1) as usize;
    let pts = series::envelope(&v.fill, &v.feed_factor, flo, fhi, bins);
    if pts.is_empty() {
        Paragraph::new("No feed-factor samples yet.")
            .italic()
            .block(block)
            .render(area, buf);
        return;
    }
    let (ylo, yhi) = series::padded(series::finite_range(pts.iter().map(|p| p.1)));
    Chart::new(vec![
        Dataset::default()
            .marker(Marker::Braille)
            .graph_type(GraphType::Scatter)
            .style(Style::new().fg(Color::Magenta))
            .data(&pts),
    ])
    .block(block)
    .x_axis(
        Axis::default()
            .bounds([flo, fhi])
            .labels(axis_labels(flo, fhi, 0))
            .style(Style::new().dim()),
    )
    .y_axis(
        Axis::default()
            .bounds([ylo, yhi])
            .labels(axis_labels(ylo, yhi, 2))
            .style(Style::new().dim()),
    )
    .render(area, buf);
}

fn kv(k: &str, v: String) -> Line<'static> {
    Line::from(vec![Span::raw(format!("{k:<17}")).dim(), Span::raw(v)])
}

fn pattern_metrics(s: &Scenario, area: Rect, buf: &mut Buffer) {
    let block = Block::bordered().title(Line::from(" Flow ").bold());
    let v = &s.series;
    let mut lines = vec![];
    if let State::Failed(m) = &s.state {
        // the whole message, wrapped: it usually names the file to fix or delete
        lines.push(Line::from(format!("failed: {m}")).fg(Color::Red));
    }
    match &s.summary {
        Some(r) => {
            lines.push(kv(
                "mean ± sd kg/h",
                format!("{} ± {}", num(r.mean_flow_kg_h, 2), num(r.sd_flow_kg_h, 2)),
            ));
            lines.push(kv(
                "FF med/low g/rev",
                format!(
                    "{} / {}",
                    num(r.feed_factor_medium_g_rev, 3),
                    num(r.feed_factor_low_g_rev, 3)
                ),
            ));
            lines.push(kv(
                "f dom/blade Hz",
                format!(
                    "{} / {}",
                    num(r.dominant_freq_hz, 2),
                    num(r.blade_freq_hz, 2)
                ),
            ));
            lines.push(kv(
                "late kg/h, rise",
                format!(
                    "{} / {}",
                    num(r.late_flow_kg_h, 2),
                    if r.flow_rise.is_finite() {
                        format!("{:+.0} %", 100.0 * r.flow_rise)
                    } else {
                        "–".into()
                    }
                ),
            ));
            lines.push(kv("amplitude kg/h", num(r.dominant_amplitude_kg_h, 2)));
            lines.push(kv("bypass top share", num(r.bypass_top_share, 3)));
            lines.push(kv(
                "stagnant L/R",
                format!("{} / {}", num(r.stagnant_left, 3), num(r.stagnant_right, 3)),
            ));
            lines.push(kv(
                "drawdown bk/fr",
                format!("{} / {}", num(r.back_drawdown, 3), num(r.front_drawdown, 3)),
            ));
        }
        None => {
            lines.push(kv(
                "mean ± sd so far",
                format!(
                    "{} ± {} kg/h",
                    v.mean().map_or("–".into(), |m| num(m, 2)),
                    v.sd().map_or("–".into(), |m| num(m, 2))
                ),
            ));
            lines.push(kv("phase", s.phase.clone()));
            lines.push(kv("particles", s.particles.to_string()));
            lines.push(kv("particle-steps/s", rate(s.particle_steps_per_s)));
            lines.push(
                Line::from("flow-pattern metrics when it finishes")
                    .italic()
                    .dim(),
            );
        }
    }
    Paragraph::new(lines)
        .wrap(Wrap { trim: true })
        .block(block)
        .render(area, buf);
}

fn force_metrics(s: &Scenario, area: Rect, buf: &mut Buffer) {
    let block = Block::bordered().title(Line::from(" Region forces, mass ").bold());
    let inner = block.inner(area);
    block.render(area, buf);
    let Some(r) = &s.summary else {
        Paragraph::new("when it finishes")
            .italic()
            .dim()
            .render(inner, buf);
        return;
    };
    let fmax = r.force_left_n.abs().max(r.force_right_n.abs());
    let bar_w = inner.width.saturating_sub(18) as f64;
    let bar = |f: f64| {
        let n = if fmax > 0.0 && f.is_finite() {
            (f.abs() / fmax * bar_w).round() as usize
        } else {
            0
        };
        "█".repeat(n)
    };
    let lines = vec![
        Line::from(vec![
            Span::raw(format!("left  {:>9} N ", num(r.force_left_n, 4))).dim(),
            Span::raw(bar(r.force_left_n)).fg(Color::Blue),
        ]),
        Line::from(vec![
            Span::raw(format!("right {:>9} N ", num(r.force_right_n, 4))).dim(),
            Span::raw(bar(r.force_right_n)).fg(Color::Magenta),
        ]),
        kv("(L−R)/R", signed_pct(r.force_diff_rel())),
        kv(
            "mass in/out kg",
            format!("{} / {}", num(r.mass_in_kg, 3), num(r.mass_out_kg, 3)),
        ),
        kv("particles", r.particles.to_string()),
        kv("wall time", duration(r.wall_seconds)),
        kv("particle-steps/s", rate(r.particle_steps_per_s)),
    ];
    Paragraph::new(lines).render(inner, buf);
}

/// A fraction as a signed percentage, `+11.0 %`.
fn signed_pct(f: f64) -> String {
    if f.is_finite() {
        format!("{:+.1} %", 100.0 * f)
    } else {
        "–".into()
    }
}

#[cfg(test)]
mod tests {
    use super::super::super::app::Msg;
    use super::super::super::app::tests::key;
    use super::super::tests::{busy_app, draw, find, find_all, lines, text};
    use feedtwin_studies::events::Event;
    use ratatui::crossterm::event::KeyCode;
    use ratatui::style::Color;

    #[test]
    fn running_scenario_shows_charts_and_live_figures() {
        let mut app = busy_app(3, 10_000);
        app.update(key(KeyCode::Enter));
        let b = draw(&app, 100, 30);
        let t = text(&b);
        assert!(t.contains(" s100_r1_good  running"), "{t}");
        assert!(t.contains("Mass flow (kg/h) vs time (s)"), "{t}");
        assert!(t.contains("Feed factor (g/rev) vs fill (%)"));
        assert!(t.contains("flow-pattern metrics when it finishes"), "{t}");
        // braille dots of the flow envelope in green, the feed-factor scatter in magenta
        let (fx, fy) = find(&b, "Mass flow").unwrap();
        let (gx, _) = find(&b, "Feed factor").unwrap();
        let green = (fy + 1..fy + 14)
            .flat_map(|y| (fx..gx).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let c = &b[(x, y)];
                c.fg == Color::Green
                    && ('\u{2801}'..='\u{28ff}').contains(&c.symbol().chars().next().unwrap())
            })
            .count();
        assert!(green > 20, "flow curve cells: {green}");
        let magenta = lines(&b)
            .iter()
            .enumerate()
            .flat_map(|(y, l)| {
                l.chars()
                    .enumerate()
                    .map(move |(x, _)| (x as u16, y as u16))
            })
            .filter(|&(x, y)| b[(x, y)].fg == Color::Magenta)
            .count();
        assert!(magenta > 5, "scatter cells: {magenta}");
        // mean and sd so far in the chart's bottom border
        let v = &app.scenarios[0].series;
        let (m, sd) = (v.mean().unwrap(), v.sd().unwrap());
        assert!(
            t.contains(&format!("mean {m:.2} ± {sd:.2} · 10000 samples")),
            "{t}"
        );
    }

    #[test]
    fn failed_scenario_shows_the_whole_message() {
        let mut app = busy_app(3, 10);
        let msg = "/results/quick/s300_r1_good/checkpoint.bin: not a scenario checkpoint; delete it to start over";
        app.update(Msg::Sim(Event::ScenarioFailed {
            index: 2,
            message: msg.into(),
        }));
        app.selected = 2;
        app.update(key(KeyCode::Char('4')));
        let b = draw(&app, 80, 24);
        let t = text(&b);
        assert!(t.contains(" s300_r1_good  failed"), "{t}");
        // the status line cuts the log line at 80 columns; the Flow panel wraps it whole
        assert!(
            t.contains("delete it to start over"),
            "wrapped, not cut: {t}"
        );
        // red in the Flow panel (the status line repeats it from the log, uncoloured)
        assert!(
            find_all(&b, "failed:")
                .iter()
                .any(|&p| b[p].fg == Color::Red),
            "{t}"
        );
    }

    #[test]
    fn finished_scenario_shows_metrics_and_forces() {
        let mut app = busy_app(3, 10);
        app.update(key(KeyCode::Down));
        app.update(key(KeyCode::Char('4')));
        let b = draw(&app, 80, 24);
        let t = text(&b);
        assert!(t.contains(" s200_r1_good  done"), "{t}");
        assert!(t.contains("27.00 ± 1.20"), "{t}");
        assert!(t.contains("f dom/blade Hz   3.00 / 6.00"), "{t}");
        assert!(t.contains("bypass top share 0.120"), "{t}");
        assert!(t.contains("late kg/h, rise  27.50 / +4 %"), "{t}");
        assert!(t.contains("drawdown bk/fr   0.440 / 0.400"), "{t}");
        assert!(t.contains("left     0.0200 N █"), "{t}");
        assert!(t.contains("right    0.0180 N █"), "{t}");
        assert!(t.contains("(L−R)/R          +11.1 %"), "{t}");
        assert!(t.contains("mass in/out kg   1.000 / 0.800"), "{t}");
        assert!(t.contains("particle-steps/s 1.00M"), "{t}");
        // no samples were sent for this scenario
        assert!(t.contains("No samples yet."), "{t}");
        // the longer bar belongs to the larger force
        let l = lines(&b);
        let bars = |k: &str| {
            l.iter()
                .find(|x| x.contains(k))
                .map(|x| x.matches('█').count())
                .unwrap()
        };
        assert!(bars("left ") > bars("right "));
    }
}
