//! Per-material heat maps of the mean flow and its sd over screw speed (columns) x speed ratio
//! (rows), from the finished scenarios (the mean over a point's finished replicates). Cells
//! inside the favourable window (the study's flow and sd requirements; with replicates the
//! whole confidence interval, `Requirements::judge`) are marked ✓, uncertain ones (an
//! interval across a limit) `?`; cells not finished yet show `·`.

use super::super::app::{App, Verdict};
use super::num;
use feedtwin_studies::results::ScenarioSummary;
use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style, Stylize};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Widget};

/// One cell: replicate-averaged mean and sd, how many replicates finished of how many, and
/// the cell against the window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    /// In, out, or uncertain over the finished replicates.
    pub verdict: Verdict,
    /// Mean flow (kg/h), averaged over finished replicates.
    pub mean: f64,
    /// Flow sd (kg/h), averaged over finished replicates.
    pub sd: f64,
    /// Finished replicates.
    pub done: usize,
    /// Scenarios in the cell.
    pub total: usize,
}

/// The grid of one material: rpm levels, ratio levels and `cells[ratio][rpm]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// Screw speeds (rpm), ascending.
    pub rpms: Vec<f64>,
    /// Speed ratios, ascending.
    pub ratios: Vec<f64>,
    /// `cells[ratio index][rpm index]`; `None` where the design has no scenario.
    pub cells: Vec<Vec<Option<Cell>>>,
}

fn levels(v: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut l: Vec<f64> = v.collect();
    l.sort_by(f64::total_cmp);
    l.dedup();
    l
}

/// The grid of `material` from the app's scenarios.
pub fn grid(app: &App, material: &str) -> Grid {
    let of = || app.scenarios.iter().filter(|s| s.info.material == material);
    let rpms = levels(of().map(|s| s.info.screw_rpm));
    let ratios = levels(of().map(|s| s.info.ratio));
    // Per cell its scenarios' summaries (None: not finished).
    let mut runs = vec![vec![None::<Vec<Option<&ScenarioSummary>>>; rpms.len()]; ratios.len()];
    for s in of() {
        let (Some(c), Some(r)) = (
            rpms.iter().position(|&x| x == s.info.screw_rpm),
            ratios.iter().position(|&x| x == s.info.ratio),
        ) else {
            continue;
        };
        let cell = runs[r][c].get_or_insert_with(Vec::new);
        cell.push(s.summary.as_ref());
    }
    let cells = runs
        .into_iter()
        .map(|row| {
            row.into_iter()
                .map(|cell| {
                    cell.map(|all| {
                        let done: Vec<&ScenarioSummary> = all.iter().flatten().copied().collect();
                        // METRICS begins with the mean flow and its sd.
                        let e = feedtwin_studies::points::estimates(&done);
                        let (mean, sd) = (e[0], e[1]);
                        Cell {
                            verdict: app.requirements.judge(&mean, &sd),
                            mean: mean.mean,
                            sd: sd.mean,
                            done: done.len(),
                            total: all.len(),
                        }
                    })
                })
                .collect()
        })
        .collect();
    Grid {
        rpms,
        ratios,
        cells,
    }
}

/// Draws the heat maps of the selected material into `area`.
pub fn render(app: &App, area: Rect, buf: &mut Buffer) {
    let materials = app.materials();
    let Some(&material) = materials.get(app.material.min(materials.len().saturating_sub(1))) else {
        Paragraph::new("No scenarios yet.")
            .italic()
            .block(Block::bordered().title(" Heat map "))
            .render(area, buf);
        return;
    };
    let req = app.requirements;
    let block = Block::bordered().title(Line::from(vec![
        Span::raw(" Heat map ").bold(),
        Span::raw(format!(
            "material {material} ({}/{}) · ✓ favourable: {}–{} kg/h, sd ≤ {} kg/h ",
            app.material.min(materials.len() - 1) + 1,
            materials.len(),
            req.flow_min_kg_h,
            req.flow_max_kg_h,
            req.sd_max_kg_h
        )),
    ]));
    let inner = block.inner(area);
    block.render(area, buf);
    let g = grid(app, material);
    let need_w = 10 + 7 * g.rpms.len() as u16;
    // NOTE: side by side when both fit, stacked otherwise (80 columns fit 4 rpm levels each).
    let halves = if inner.width >= 2 * need_w + 2 {
        Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)])
            .spacing(2)
            .split(inner)
    } else {
        Layout::vertical([Constraint::Percentage(50), Constraint::Percentage(50)]).split(inner)
    };
    let means = finite(&g, |c| c.mean);
    let sds = finite(&g, |c| c.sd);
    map(&g, "mean flow (kg/h)", means, false, halves[0], buf);
    map(&g, "flow sd (kg/h)", sds, true, halves[1], buf);
}

fn finite(g: &Grid, f: fn(&Cell) -> f64) -> (f64, f64) {
    let mut r = (f64::INFINITY, f64::NEG_INFINITY);
    for c in g.cells.iter().flatten().flatten().filter(|c| c.done > 0) {
        r = (r.0.min(f(c)), r.1.max(f(c)));
    }
    r
}

fn map(g: &Grid, title: &str, (lo, hi): (f64, f64), sd: bool, area: Rect, buf: &mut Buffer) {
    if area.height < 3 || g.rpms.is_empty() {
        return;
    }
    let label_w = 10u16;
    let cell_w = ((area.width.saturating_sub(label_w)) / g.rpms.len() as u16).clamp(5, 12);
    // title, column labels, then the rows (taller cells when there is room), then a legend
    let rows_h = area.height.saturating_sub(3);
    let cell_h = (rows_h / g.ratios.len().max(1) as u16).clamp(1, 3);
    Line::from(vec![
        Span::raw(title).bold(),
        Span::raw(format!("  range {}…{}", num(lo, 2), num(hi, 2))).dim(),
    ])
    .render(Rect { height: 1, ..area }, buf);
    let y0 = area.y + 1;
    Span::raw("ratio\\rpm").dim().render(
        Rect {
            y: y0,
            width: label_w.min(area.width),
            height: 1,
            ..area
        },
        buf,
    );
    for (c, rpm) in g.rpms.iter().enumerate() {
        let x = area.x + label_w + c as u16 * cell_w;
        if x + cell_w > area.right() {
            break;
        }
        Line::from(num(*rpm, 0)).centered().bold().render(
            Rect {
                x,
                y: y0,
                width: cell_w,
                height: 1,
            },
            buf,
        );
    }
    for (r, ratio) in g.ratios.iter().enumerate() {
        let y = y0 + 1 + r as u16 * cell_h;
        if y + cell_h > area.bottom() {
            break;
        }
        Span::raw(format!("{:>8} ", num(*ratio, 2))).bold().render(
            Rect {
                y: y + cell_h / 2,
                width: label_w,
                height: 1,
                ..area
            },
            buf,
        );
        for (c, cell) in g.cells[r].iter().enumerate() {
            let x = area.x + label_w + c as u16 * cell_w;
            if x + cell_w > area.right() {
                break;
            }
            let rect = Rect {
                x,
                y,
                width: cell_w.saturating_sub(1),
                height: cell_h,
            };
            draw_cell(cell.as_ref(), (lo, hi), sd, rect, buf);
        }
    }
    let legend_y = y0 + 1 + g.ratios.len() as u16 * cell_h;
    if legend_y < area.bottom() {
        let scale: Vec<Span> = (0..8)
            .map(|k| Span::styled(" ", Style::new().bg(ramp(k as f64 / 7.0, sd))))
            .collect();
        let mut l = vec![Span::raw(num(lo, 1) + " ").dim()];
        l.extend(scale);
        l.push(Span::raw(" ".to_string() + &num(hi, 1)).dim());
        l.push(Span::raw("   ? = uncertain · = not finished").dim());
        Line::from(l).render(
            Rect {
                y: legend_y,
                height: 1,
                ..area
            },
            buf,
        );
    }
}

fn draw_cell(cell: Option<&Cell>, (lo, hi): (f64, f64), sd: bool, rect: Rect, buf: &mut Buffer) {
    let Some(cell) = cell.filter(|c| c.done > 0) else {
        let text = if cell.is_some() { "·" } else { "" };
        Paragraph::new(Line::from(text).centered()).dim().render(
            Rect {
                y: rect.y + rect.height / 2,
                height: 1,
                ..rect
            },
            buf,
        );
        return;
    };
    let v = if sd { cell.sd } else { cell.mean };
    let t = if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
    let bg = ramp(t, sd);
    let style = Style::new().bg(bg).fg(text_on(bg));
    buf.set_style(rect, style);
    let ok = cell.verdict == Verdict::In;
    let mut text = num(v, 1);
    match cell.verdict {
        Verdict::In => text = format!("✓{text}"),
        Verdict::Uncertain => text = format!("?{text}"),
        Verdict::Out => {}
    }
    if cell.done < cell.total {
        // NOTE: some replicates still running: the value may move, say so.
        text.push('*');
    }
    let mut s = style;
    if ok {
        s = s.add_modifier(Modifier::BOLD | Modifier::UNDERLINED);
    }
    Line::from(Span::styled(text, s)).centered().render(
        Rect {
            y: rect.y + rect.height / 2,
            height: 1,
            ..rect
        },
        buf,
    );
}

/// A colour ramp for t in [0, 1]: viridis-like for the mean (dark blue, teal, green, yellow),
/// white to dark red for the sd (low sd is good, so it stays pale).
pub fn ramp(t: f64, sd: bool) -> Color {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.5
    };
    let stops: &[(f64, f64, f64)] = if sd {
        &[
            (255.0, 245.0, 220.0),
            (245.0, 160.0, 80.0),
            (170.0, 20.0, 30.0),
        ]
    } else {
        &[
            (68.0, 1.0, 84.0),
            (49.0, 104.0, 142.0),
            (53.0, 183.0, 121.0),
            (253.0, 231.0, 37.0),
        ]
    };
    let x = t * (stops.len() - 1) as f64;
    let i = (x.floor() as usize).min(stops.len() - 2);
    let f = x - i as f64;
    let (a, b) = (stops[i], stops[i + 1]);
    let lerp = |p: f64, q: f64| (p + (q - p) * f).round() as u8;
    Color::Rgb(lerp(a.0, b.0), lerp(a.1, b.1), lerp(a.2, b.2))
}

/// Black or white text, whichever reads better on `bg`.
fn text_on(bg: Color) -> Color {
    match bg {
        Color::Rgb(r, g, b) => {
            let y = 0.299 * f64::from(r) + 0.587 * f64::from(g) + 0.114 * f64::from(b);
            if y > 140.0 {
                Color::Black
            } else {
                Color::White
            }
        }
        _ => Color::Reset,
    }
}

#[cfg(test)]
mod tests {
    use super::super::super::app::tests::{key, study, summary};
    use super::super::super::app::{App, Msg, Requirements};
    use super::super::tests::{draw, find, find_all, lines, text};
    use super::*;
    use feedtwin_studies::events::Event;
    use ratatui::crossterm::event::KeyCode;

    fn app_with_results() -> App {
        let mut app = App::new(Requirements::default());
        app.update(Msg::Sim(study(27)));
        // material good: indices 0..9, rpm 100/200/300 x ratio 1/2/3
        for (i, (m, sd)) in [(20.0, 1.0), (27.5, 1.5), (35.0, 0.8), (26.0, 2.5)]
            .into_iter()
            .enumerate()
        {
            app.update(Msg::Sim(Event::ScenarioFinished {
                index: i,
                summary: summary(m, sd),
                resumed: false,
            }));
        }
        app.update(key(KeyCode::Char('3')));
        app
    }

    #[test]
    fn grid_averages_replicates_and_marks_missing() {
        let mut app = app_with_results();
        // a replicate of scenario 1 in the same cell
        let mut info = app.scenarios[1].info.clone();
        info.index = 27;
        info.replicate = 1;
        let mut s = app.scenarios[1].clone();
        s.info = info;
        s.summary = Some(summary(28.5, 0.5));
        app.scenarios.push(s);
        let g = grid(&app, "good");
        assert_eq!(g.rpms, vec![100.0, 200.0, 300.0]);
        assert_eq!(g.ratios, vec![1.0, 2.0, 3.0]);
        let c = g.cells[0][1].unwrap();
        assert_eq!((c.mean, c.sd, c.done, c.total), (28.0, 1.0, 2, 2));
        // 27.5 and 28.5: 28 ± 6.35, across the 30 kg/h limit.
        assert_eq!(c.verdict, Verdict::Uncertain);
        let c = g.cells[2][2].unwrap();
        assert_eq!((c.done, c.total), (0, 1));
    }

    #[test]
    fn a_cell_whose_interval_crosses_a_limit_is_uncertain() {
        use super::super::super::app::tests::replicated_study;
        let mut app = App::new(Requirements::default());
        app.update(Msg::Sim(replicated_study(2, 2)));
        // Point 0: 26 and 28 (27 ± 12.7, across both limits); point 1: 27.0 twice (in).
        for (index, q) in [(0, 26.0), (2, 28.0), (1, 27.0), (3, 27.0)] {
            app.update(Msg::Sim(Event::ScenarioFinished {
                index,
                summary: summary(q, 1.0),
                resumed: false,
            }));
        }
        let g = grid(&app, "good");
        let c = g.cells[0][0].unwrap();
        assert_eq!(
            (c.mean, c.done, c.total, c.verdict),
            (27.0, 2, 2, Verdict::Uncertain)
        );
        assert_eq!(g.cells[0][1].unwrap().verdict, Verdict::In);
        app.update(key(KeyCode::Char('3')));
        let t = text(&draw(&app, 80, 24));
        assert!(t.contains("?27.0") && t.contains("✓27.0"), "{t}");
    }

    #[test]
    fn draws_both_maps_with_window_marked() {
        let app = app_with_results();
        let b = draw(&app, 80, 24);
        let t = text(&b);
        assert!(t.contains("material good (1/3)"), "{t}");
        assert!(
            t.contains("mean flow (kg/h)") && t.contains("flow sd (kg/h)"),
            "{t}"
        );
        // 27.5 ± 1.5 is the only favourable cell: marked in both maps
        assert_eq!(t.matches("✓27.5").count(), 1, "{t}");
        assert_eq!(t.matches("✓1.5").count(), 1, "{t}");
        assert!(
            t.contains("20.0") && t.contains("35.0") && t.contains("26.0"),
            "{t}"
        );
        assert!(!t.contains("✓26.0"), "sd 2.5 is outside the window");
        // unfinished cells show a dot
        assert!(t.contains('·'));
        // the cell is coloured: the lowest mean gets the ramp's low end
        let cell = find_all(&b, "20.0")
            .into_iter()
            .find(|&(x, y)| b[(x, y)].bg != Color::Reset)
            .expect("a coloured 20.0 cell");
        assert_eq!(b[cell].bg, ramp(0.0, false));
        assert_eq!(b[cell].fg, Color::White);
        let (x, y) = find(&b, "✓27.5").unwrap();
        assert!(b[(x, y)].modifier.contains(Modifier::UNDERLINED));
        // rpm labels across, ratio labels down
        assert!(
            lines(&b)
                .iter()
                .any(|l| l.contains("100") && l.contains("300"))
        );
    }

    #[test]
    fn switching_material_and_custom_requirements() {
        let mut app = app_with_results();
        app.requirements = Requirements {
            flow_min_kg_h: 19.0,
            flow_max_kg_h: 21.0,
            sd_max_kg_h: 1.0,
        };
        let t = text(&draw(&app, 80, 24));
        assert!(t.contains("✓20.0") && !t.contains("✓27.5"), "{t}");
        assert!(t.contains("19–21 kg/h, sd ≤ 1 kg/h"), "{t}");
        app.update(key(KeyCode::Right));
        let t = text(&draw(&app, 80, 24));
        assert!(
            t.contains("material poor (2/3)") && !t.contains("20.0"),
            "{t}"
        );
    }

    #[test]
    fn ramp_ends_and_contrast() {
        assert_eq!(ramp(0.0, false), Color::Rgb(68, 1, 84));
        assert_eq!(ramp(1.0, false), Color::Rgb(253, 231, 37));
        assert_eq!(text_on(ramp(1.0, false)), Color::Black);
        assert_eq!(text_on(ramp(0.0, true)), Color::Black);
        assert_eq!(text_on(ramp(1.0, true)), Color::White);
    }
}
