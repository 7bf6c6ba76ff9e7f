//! Model against measurement: the overall error of every iteration of the measure-compare-
//! diagnose loop as bars (so the fall after adding a missing effect is seen at a glance), the
//! iterations as a table, and this study's comparison per observable with where it fails.

use super::super::app::{App, Measured};
use feedtwin_studies::compare::Comparison;
use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style, Stylize};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Bar, BarChart, BarGroup, Block, Cell, Paragraph, Row, Table, Widget, Wrap};

/// Draws the view into `area`.
pub fn render(app: &App, area: Rect, buf: &mut Buffer) {
    let Some(m) = &app.measured else {
        Paragraph::new(vec![
            Line::from("No measured data set."),
            Line::from(""),
            Line::from(
                "Start with `--measured DIR` (a directory of NAME.csv + NAME.toml, see \
                 studies/MEASUREMENTS.md): when every scenario has finished, the study is \
                 compared with the measurements, the error is added to the set's history, and \
                 this view shows the error of each iteration and where the model fails.",
            ),
        ])
        .italic()
        .wrap(Wrap { trim: true })
        .block(Block::bordered().title(" Measured ".bold()))
        .render(area, buf);
        return;
    };
    let chart_h = (area.height / 3).clamp(6, 14);
    let [top, bottom] =
        Layout::vertical([Constraint::Length(chart_h), Constraint::Min(0)]).areas(area);
    bars(m, top, buf);
    let [left, right] =
        Layout::horizontal([Constraint::Percentage(40), Constraint::Percentage(60)]).areas(bottom);
    iterations(m, left, buf);
    latest(m, right, buf);
}

fn bars(m: &Measured, area: Rect, buf: &mut Buffer) {
    let block = Block::bordered().title(Line::from(vec![
        Span::raw(" Overall error per iteration, oldest left ").bold(),
        Span::raw(format!("· {} ", m.dir)),
    ]));
    if m.history.is_empty() {
        Paragraph::new("No compare yet: the first appears when this study finishes.")
            .italic()
            .block(block)
            .render(area, buf);
        return;
    }
    let inner_w = area.width.saturating_sub(2) as usize;
    // The newest iterations that fit, each bar as wide as its label (0.123).
    let fit = (inner_w / 7).max(1);
    let shown = &m.history[m.history.len().saturating_sub(fit)..];
    let max = shown
        .iter()
        .map(|e| e.overall_error)
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let last = m.history.len();
    let group: Vec<Bar> = shown
        .iter()
        .map(|e| {
            // NOTE: BarChart scales integers; thousandths keep three digits of the error.
            let v = if e.overall_error.is_finite() {
                (e.overall_error * 1000.0).round() as u64
            } else {
                0
            };
            let colour = if e.iteration == last {
                Color::Cyan
            } else {
                Color::Blue
            };
            Bar::default()
                .value(v)
                .label(Line::from(format!("{:.3}", e.overall_error)))
                .text_value(String::new())
                .style(Style::new().fg(colour))
                .value_style(Style::new().fg(Color::Black).bg(colour))
        })
        .collect();
    BarChart::default()
        .block(block)
        .data(BarGroup::default().bars(&group))
        .bar_width(5)
        .bar_gap(2)
        .max((max * 1000.0).ceil().max(1.0) as u64)
        .render(area, buf);
}

fn iterations(m: &Measured, area: Rect, buf: &mut Buffer) {
    let first = m.history.first().map_or(f64::NAN, |e| e.overall_error);
    let label_w = usize::from(area.width.saturating_sub(2 + 3 + 8 + 7 + 3)).max(8);
    let header = Row::new(["#", "error", "change", "results"])
        .style(Style::new().add_modifier(Modifier::BOLD));
    let rows = m.history.iter().map(|e| {
        let change = 100.0 * (e.overall_error / first - 1.0);
        let colour = if change < -0.5 {
            Color::Green
        } else if change > 0.5 {
            Color::Red
        } else {
            Color::Reset
        };
        Row::new([
            Cell::from(e.iteration.to_string()),
            Cell::from(Line::from(format!("{:.4}", e.overall_error)).right_aligned()),
            Cell::from(
                Line::from(if change.is_finite() {
                    format!("{change:+.0} %")
                } else {
                    "-".into()
                })
                .right_aligned(),
            )
            .style(Style::new().fg(colour)),
            Cell::from(tail(&e.label, label_w)),
        ])
    });
    Table::new(
        rows,
        [
            Constraint::Length(3),
            Constraint::Length(8),
            Constraint::Length(7),
            Constraint::Min(10),
        ],
    )
    .header(header)
    .block(Block::bordered().title(" Iterations ".bold()))
    .render(area, buf);
}

fn latest(m: &Measured, area: Rect, buf: &mut Buffer) {
    let block = Block::bordered().title(" This study against the measurements ".bold());
    let Some(c) = &m.latest else {
        Paragraph::new(m.status.clone())
            .italic()
            .wrap(Wrap { trim: true })
            .block(block)
            .render(area, buf);
        return;
    };
    let inner = block.inner(area);
    block.render(area, buf);
    let words = where_lines(c);
    let words_h = (words.len() as u16 + 1).min(inner.height / 2);
    let [table, text] =
        Layout::vertical([Constraint::Min(0), Constraint::Length(words_h)]).areas(inner);
    observable_table(c, table, buf);
    Paragraph::new(words)
        .wrap(Wrap { trim: true })
        .render(text, buf);
}

fn observable_table(c: &Comparison, area: Rect, buf: &mut Buffer) {
    let header = Row::new(["observable", "measured", "model", "error", "±"])
        .style(Style::new().add_modifier(Modifier::BOLD));
    let several = c.conditions.len() > 1;
    let rows = c.conditions.iter().flat_map(|cc| {
        cc.errors.iter().map(move |e| {
            let name = if several {
                format!("{}/{}", cc.name, e.observable)
            } else {
                e.observable.clone()
            };
            let style = if e.significant {
                Style::new().fg(Color::Red).add_modifier(Modifier::BOLD)
            } else {
                Style::new()
            };
            Row::new([
                Cell::from(name),
                Cell::from(Line::from(format!("{:.3} {}", e.measured, e.unit)).right_aligned()),
                Cell::from(Line::from(format!("{:.3}", e.model)).right_aligned()),
                Cell::from(
                    Line::from(format!(
                        "{:+.3}{}",
                        e.error,
                        if e.significant { "*" } else { " " }
                    ))
                    .right_aligned(),
                )
                .style(style),
                Cell::from(Line::from(format!("{:.3}", e.uncertainty)).right_aligned()),
            ])
        })
    });
    Table::new(
        rows,
        [
            Constraint::Min(14),
            Constraint::Length(14),
            Constraint::Length(9),
            Constraint::Length(8),
            Constraint::Length(7),
        ],
    )
    .header(header)
    .render(area, buf);
}

fn where_lines(c: &Comparison) -> Vec<Line<'static>> {
    let mut v = vec![Line::from(vec![
        Span::raw(format!("overall error {:.4}", c.overall_error)).bold(),
        Span::raw(format!(" (rms z {:.2}) · where it fails:", c.rms_z)),
    ])];
    v.extend(
        c.where_it_fails
            .iter()
            .map(|w| Line::from(format!("- {w}")).fg(Color::Yellow)),
    );
    v
}

/// The last `n` characters of `s` (paths are told apart by their end).
fn tail(s: &str, n: usize) -> String {
    let count = s.chars().count();
    if count <= n {
        s.into()
    } else {
        format!("…{}", s.chars().skip(count - n + 1).collect::<String>())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use feedtwin_studies::history::Entry;
    use ratatui::Terminal;
    use ratatui::backend::TestBackend;

    fn screen(app: &App, w: u16, h: u16) -> String {
        let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
        t.draw(|f| f.render_widget(app, f.area())).unwrap();
        let b = t.backend().buffer().clone();
        (0..h)
            .map(|y| {
                (0..w)
                    .map(|x| b[(x, y)].symbol().to_string())
                    .collect::<String>()
                    + "\n"
            })
            .collect()
    }

    fn entry(i: usize, e: f64, label: &str) -> Entry {
        Entry {
            iteration: i,
            label: label.into(),
            overall_error: e,
        }
    }

    #[test]
    fn without_a_measured_set_the_view_says_how_to_give_one() {
        let mut app = App::new(Default::default());
        app.view = crate::tui::app::View::Measured;
        let s = screen(&app, 100, 24);
        assert!(s.contains("No measured data set"), "{s}");
        assert!(s.contains("--measured DIR"), "{s}");
    }

    #[test]
    fn the_history_shows_each_iteration_and_the_fall() {
        let h = vec![
            entry(1, 1.6388, "results/diagnose/baseline"),
            entry(2, 0.1248, "results/amended"),
        ];
        let mut app = App::new(Default::default())
            .with_measured(Measured::new("examples/hidden-effect/measured".into(), h));
        app.view = crate::tui::app::View::Measured;
        let s = screen(&app, 110, 30);
        // (0.1248 / 1.6388 − 1) × 100 = −92.4 %.
        assert!(s.contains("-92 %"), "{s}");
        assert!(s.contains("results/amended"), "{s}");
        assert!(
            s.contains("compared with this study when every scenario"),
            "{s}"
        );
        // The tall bar is the first iteration: its column holds more bar cells.
        let labels: Vec<char> = s
            .lines()
            .find(|l| l.contains("1.639") && l.contains("0.125"))
            .unwrap()
            .chars()
            .collect();
        let col = |label: &str| {
            let l: Vec<char> = label.chars().collect();
            labels
                .windows(l.len())
                .position(|w| w == l.as_slice())
                .unwrap()
        };
        let (c1, c2) = (col("1.639"), col("0.125"));
        let filled = |c: usize| {
            s.lines()
                .filter(|l| l.chars().nth(c).is_some_and(|ch| "█▇▆▅▄▃▂▁".contains(ch)))
                .count()
        };
        assert!(filled(c1) > filled(c2), "{s}");
    }

    #[test]
    fn a_finished_compare_fills_the_view_and_a_failed_one_says_why() {
        use crate::tui::app::Msg;
        let mut app = App::new(Default::default())
            .with_measured(Measured::new("m".into(), vec![entry(1, 0.4, "base")]));
        app.view = crate::tui::app::View::Measured;
        let cmp = Comparison {
            overall_error: 0.0312,
            rms_error: 0.0312,
            rms_z: 0.7,
            conditions: Vec::new(),
            where_it_fails: vec!["nowhere beyond the uncertainties".into()],
            measured_dir: "m".into(),
            results_dir: "r".into(),
        };
        let h = vec![entry(1, 0.4, "base"), entry(2, 0.0312, "r")];
        assert_eq!(
            app.update(Msg::Compared(Ok((cmp.clone(), h.clone())))),
            None
        );
        let m = app.measured.as_ref().unwrap();
        assert_eq!(m.latest.as_ref(), Some(&cmp));
        assert_eq!(m.history, h);
        let s = screen(&app, 110, 30);
        assert!(s.contains("overall error 0.0312"), "{s}");
        assert!(s.contains("- nowhere beyond the uncertainties"), "{s}");
        assert!(s.contains("-92 %"), "{s}");
        app.update(Msg::Compared(Err("m/a.csv: no finished scenario".into())));
        let m = app.measured.as_ref().unwrap();
        assert_eq!(m.history, h, "a failed compare keeps the history");
        assert!(m.status.starts_with("compare failed: m/a.csv"));
        assert!(app.log.back().unwrap().contains("no finished scenario"));
    }
}
