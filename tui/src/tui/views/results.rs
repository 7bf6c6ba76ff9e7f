//! The results table: one row per finished scenario, filling in as they finish, sorted by the
//! chosen column (marked ▲/▼ in the header). With replicates a row is a design point: its
//! values are the means over its finished replicates, the mean flow and sd with the
//! half-width of their 95 % confidence interval, and `rep` counts the finished replicates.
//! Rows inside the favourable window are marked ✓, uncertain ones (an interval across a
//! limit) ?.

use super::super::app::{App, Column, Verdict};
use super::num;
use feedtwin_studies::points::pm;
use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Rect};
use ratatui::style::{Color, Modifier, Style, Stylize};
use ratatui::text::{Line, Span, Text};
use ratatui::widgets::{Block, Cell, Paragraph, Row, StatefulWidget, Table, TableState, Widget};

/// Draws the results table into `area`.
pub fn render(app: &App, area: Rect, buf: &mut Buffer) {
    let rows = app.result_rows();
    let req = app.requirements;
    let counts = if app.replicated() {
        let points = (0..app.scenarios.len())
            .filter(|&i| app.point_members(i)[0] == i)
            .count();
        format!(
            "({} of {points} points, mean ± 95 % CI over replicates) · ✓ in, ? uncertain",
            rows.len()
        )
    } else {
        format!("({} of {}) · ✓", rows.len(), app.scenarios.len())
    };
    let block = Block::bordered().title(Line::from(vec![
        Span::raw(" Results ").bold(),
        Span::raw(format!(
            "{counts} = {}–{} kg/h, sd ≤ {} ",
            req.flow_min_kg_h, req.flow_max_kg_h, req.sd_max_kg_h
        )),
    ]));
    if rows.is_empty() {
        Paragraph::new("No scenario has finished yet.")
            .italic()
            .block(block)
            .render(area, buf);
        return;
    }
    let cols = visible_columns(app, area.width.saturating_sub(2));
    let header = Row::new(cols.iter().map(|&c| {
        let (name, unit) = c.header();
        let mut label = name.to_string();
        let mut style = Style::new().add_modifier(Modifier::BOLD);
        if c == app.sort.column {
            label.push(if app.sort.ascending { '▲' } else { '▼' });
            style = style.add_modifier(Modifier::REVERSED);
        }
        let lines = vec![Line::from(label), Line::from(unit).dim()];
        let lines = if matches!(c, Column::Name | Column::Material) {
            lines
        } else {
            lines.into_iter().map(Line::right_aligned).collect()
        };
        Cell::from(Text::from(lines)).style(style)
    }))
    .height(2);
    let body = rows.iter().map(|&i| Row::new(cells(i, app, &cols)));
    let widths = cols.iter().map(|&c| Constraint::Length(width(c, app)));
    let selected = rows.iter().position(|&i| i == app.selected);
    let mut state = TableState::default().with_selected(selected);
    StatefulWidget::render(
        Table::new(body, widths)
            .header(header)
            .block(block)
            .column_spacing(1)
            .row_highlight_style(Style::new().add_modifier(Modifier::REVERSED)),
        area,
        buf,
        &mut state,
    );
}

/// The columns that fit in `avail` cells: the name always, then a run of the others that
/// starts as early as it can while still showing the sort column (a narrow terminal scrolls
/// the table sideways as ←→ move the sort column).
fn visible_columns(app: &App, avail: u16) -> Vec<Column> {
    let w = |c: Column| width(c, app) + 1;
    let rest = &Column::ALL[1..];
    let sort_at = rest.iter().position(|&c| c == app.sort.column);
    let budget = avail.saturating_sub(w(Column::Name));
    let mut start = 0;
    if let Some(p) = sort_at {
        while start < p && rest[start..=p].iter().map(|&c| w(c)).sum::<u16>() > budget {
            start += 1;
        }
    }
    let mut cols = vec![Column::Name];
    let mut used = 0;
    for &c in &rest[start..] {
        used += w(c);
        if used > budget {
            break;
        }
        cols.push(c);
    }
    cols
}

/// The width of a column: its header (plus the sort marker) or its widest value.
fn width(c: Column, app: &App) -> u16 {
    let (name, unit) = c.header();
    let head = (name.chars().count() + 1).max(unit.chars().count());
    let data = match c {
        Column::Name => (0..app.scenarios.len())
            .map(|i| app.row_name(i).chars().count() + 2)
            .max()
            .unwrap_or(8),
        Column::Material => app
            .scenarios
            .iter()
            .map(|s| s.info.material.chars().count())
            .max()
            .unwrap_or(4),
        // `27.00 ± 0.35`
        Column::Mean | Column::Sd if app.replicated() => 12,
        _ => 5,
    };
    head.max(data) as u16
}

fn cells<'a>(i: usize, app: &'a App, cols: &[Column]) -> Vec<Cell<'a>> {
    let s = &app.scenarios[i];
    let p = app
        .point_stats(i)
        .expect("result rows have a finished replicate");
    let mark = match p.verdict(&app.requirements) {
        Verdict::In => Span::raw("✓ ").fg(Color::Green),
        Verdict::Uncertain => Span::raw("? ").fg(Color::Yellow),
        Verdict::Out => Span::raw("  "),
    };
    let right = |v: String| Cell::from(Line::from(v).right_aligned());
    let value = |c: Column, prec: usize| {
        let e = p.get(c.metric().expect("a metric column"));
        if app.replicated() && matches!(c, Column::Mean | Column::Sd) {
            pm(&e, prec, 1.0)
        } else {
            num(e.mean, prec)
        }
    };
    cols.iter()
        .map(|&c| match c {
            Column::Name => Cell::from(Line::from(vec![mark.clone(), Span::raw(app.row_name(i))])),
            Column::Material => Cell::from(s.info.material.as_str()),
            Column::Rpm => right(num(s.info.screw_rpm, 0)),
            Column::Ratio => right(num(s.info.ratio, 2)),
            Column::Replicate if app.replicated() => right(format!("{}/{}", p.done, p.total)),
            Column::Replicate => right(s.info.replicate.to_string()),
            Column::Mean | Column::Sd => right(value(c, 2)),
            Column::FeedFactorMedium | Column::FeedFactorLow | Column::Bypass => right(value(c, 3)),
            Column::DominantFreq => right(value(c, 2)),
            Column::ForceDiff => right(value(c, 3)),
            Column::Wall => right(num(p.wall_s, 1)),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::super::super::app::tests::{key, summary};
    use super::super::super::app::{Column, Msg};
    use super::super::tests::{busy_app, draw, find, lines, text};
    use feedtwin_studies::events::Event;
    use ratatui::crossterm::event::KeyCode;
    use ratatui::style::{Color, Modifier};

    #[test]
    fn rows_fill_in_and_sort() {
        let mut app = busy_app(4, 10);
        app.update(key(KeyCode::Char('2')));
        let b = draw(&app, 120, 24);
        let t = text(&b);
        assert!(t.contains("(1 of 4)"), "{t}");
        assert!(t.contains("scenario▲"), "{t}");
        let row = lines(&b)
            .into_iter()
            .find(|l| l.contains("s200_r1_good"))
            .unwrap();
        assert!(row.contains("✓ s200_r1_good"), "{row}");
        assert!(row.contains("27.00") && row.contains("1.20"), "{row}");
        // a second result with a higher mean, then sort by mean descending
        app.update(Msg::Sim(Event::ScenarioFinished {
            index: 3,
            summary: summary(33.0, 0.5),
            resumed: false,
        }));
        while app.sort.column != Column::Mean {
            app.update(key(KeyCode::Right));
        }
        app.update(key(KeyCode::Char('s')));
        let b = draw(&app, 120, 24);
        let (_, y33) = find(&b, "33.00").unwrap();
        let (_, y27) = find(&b, "27.00").unwrap();
        assert!(y33 < y27, "descending by mean");
        let (hx, hy) = find(&b, "mean▼").unwrap();
        assert!(b[(hx, hy)].modifier.contains(Modifier::REVERSED));
        // out of the window: no check mark
        let row = &lines(&b)[y33 as usize];
        assert!(!row.contains('✓'), "{row}");
        let (cx, cy) = find(&b, "✓ s200").unwrap();
        assert_eq!(b[(cx, cy)].fg, Color::Green);
    }

    #[test]
    fn replicated_points_show_their_mean_and_interval() {
        use super::super::super::app::tests::replicated_study;
        use super::super::super::app::{App, Requirements};
        let mut app = App::new(Requirements::default());
        app.update(Msg::Sim(replicated_study(2, 3)));
        // Point s100_r1_good: 26, 27, 28 (27.00 ± 2.48, across the 25 kg/h limit); point
        // s200_r1_good: one of three replicates so far.
        for (index, q) in [(0, 26.0), (2, 27.0), (4, 28.0), (1, 27.0)] {
            app.update(Msg::Sim(Event::ScenarioFinished {
                index,
                summary: summary(q, 1.0),
                resumed: false,
            }));
        }
        app.update(key(KeyCode::Char('2')));
        let b = draw(&app, 140, 24);
        let t = text(&b);
        assert!(
            t.contains("(2 of 2 points, mean ± 95 % CI over replicates)"),
            "{t}"
        );
        let row = lines(&b)
            .into_iter()
            .find(|l| l.contains("s100_r1_good"))
            .unwrap();
        assert!(
            row.contains("? s100_r1_good") && !row.contains("_rep"),
            "{row}"
        );
        assert!(row.contains("27.00 ± 2.48") && row.contains("3/3"), "{row}");
        // sd 1.0 in each replicate: a zero-width interval.
        assert!(row.contains("1.00 ± 0.00"), "{row}");
        let (x, y) = find(&b, "? s100").unwrap();
        assert_eq!(b[(x, y)].fg, Color::Yellow);
        // One replicate: its value without an interval, judged on its own.
        let row = lines(&b)
            .into_iter()
            .find(|l| l.contains("s200_r1_good"))
            .unwrap();
        assert!(
            row.contains("✓ s200_r1_good") && row.contains("1/3"),
            "{row}"
        );
        assert!(row.contains("27.00") && !row.contains("27.00 ±"), "{row}");
    }

    #[test]
    fn narrow_terminal_scrolls_to_the_sort_column() {
        let mut app = busy_app(4, 10);
        app.update(key(KeyCode::Char('2')));
        let t = text(&draw(&app, 80, 24));
        assert!(t.contains("material") && !t.contains("wall"), "{t}");
        while app.sort.column != Column::Wall {
            app.update(key(KeyCode::Left));
        }
        let t = text(&draw(&app, 80, 24));
        assert!(t.contains("wall▲") && t.contains("scenario"), "{t}");
        assert!(!t.contains("material"), "{t}");
    }

    #[test]
    fn selected_row_is_highlighted_and_empty_table_says_so() {
        let mut app = busy_app(4, 10);
        app.update(key(KeyCode::Char('2')));
        app.selected = 1;
        let b = draw(&app, 120, 24);
        let (x, y) = find(&b, "s200_r1_good").unwrap();
        assert!(b[(x, y)].modifier.contains(Modifier::REVERSED));
        let app = busy_app(1, 10);
        let mut app = app;
        app.update(key(KeyCode::Char('2')));
        assert!(text(&draw(&app, 80, 24)).contains("No scenario has finished yet."));
    }
}
