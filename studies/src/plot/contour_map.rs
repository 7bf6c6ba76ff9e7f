//! Contour maps of a response over the operating conditions (the seed's Fig. 10-12): a
//! heat map of the gridded predictions with a colour bar, contour lines by marching squares,
//! the favourable operating window shaded pink with its outline, and the DEM design points.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::colors::colormaps::{ColorMap, ViridisRGB};

use super::lines::draw_legend;
use super::{Figure, LABEL_FONT, TICK_FONT, TITLE_FONT, contour_segments, save, tick_label};
use crate::analysis::Grid;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// One panel: a response on its grid (x screw speed, y ratio in the studies).
#[derive(Debug, Clone, Copy)]
pub struct ContourMap<'a> {
    /// Panel title, e.g. "free-flowing: mean mass flow".
    pub title: &'a str,
    /// The predictions.
    pub grid: &'a Grid,
    /// Colour-bar label with unit, e.g. "mean mass flow (kg/h)".
    pub value_label: &'a str,
    /// x-axis label with unit, e.g. "screw speed (rpm)".
    pub x_label: &'a str,
    /// y-axis label, e.g. "screw:agitator ratio (-)".
    pub y_label: &'a str,
    /// About how many contour lines (rounded to a 1-2-2.5-5 step).
    pub levels: usize,
    /// Favourable window, same layout as `grid.z` (see `analysis::OperatingWindow::mask`).
    pub window: Option<&'a [bool]>,
    /// Design points (x, y) to mark, e.g. the 9 DEM scenarios.
    pub design: &'a [(f64, f64)],
}

/// The pink of the seed's favourable window.
const WINDOW_PINK: RGBColor = RGBColor(255, 64, 160);

/// Contour levels on a 1-2-2.5-5 step inside (lo, hi), about `n` of them.
fn nice_levels(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if hi <= lo || n == 0 {
        return Vec::new();
    }
    let raw = (hi - lo) / n as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let mut v = (lo / step).floor() * step + step;
    let mut out = Vec::new();
    while v < hi {
        // Snap to the step so labels print as 25 rather than 24.999999999999996.
        out.push((v / step).round() * step);
        v += step;
    }
    out
}

/// Decimal places that show a level step.
fn decimals(levels: &[f64]) -> usize {
    let step = match levels {
        [a, b, ..] => b - a,
        _ => return 1,
    };
    (0..4)
        .find(|d| {
            ((step * 10f64.powi(*d as i32)).round() - step * 10f64.powi(*d as i32)).abs() < 1e-6
        })
        .unwrap_or(3)
}

/// Cell edges around each node: midpoints between nodes, the ends at the first/last node.
fn cell_edges(axis: &[f64]) -> Vec<(f64, f64)> {
    let n = axis.len();
    (0..n)
        .map(|i| {
            let lo = if i == 0 {
                axis[0]
            } else {
                0.5 * (axis[i - 1] + axis[i])
            };
            let hi = if i + 1 == n {
                axis[n - 1]
            } else {
                0.5 * (axis[i] + axis[i + 1])
            };
            (lo, hi)
        })
        .collect()
}

fn draw_panel<DB: DrawingBackend>(
    map: &ContourMap<'_>,
    area: &DrawingArea<DB, Shift>,
) -> crate::Result<()> {
    let g = map.grid;
    let (zmin, zmax) = g
        .range()
        .ok_or_else(|| crate::Error::plot("the grid has no finite value"))?;
    let (zmin, zmax) = if zmax > zmin {
        (zmin, zmax)
    } else {
        (zmin - 0.5, zmax + 0.5)
    };
    let area = area
        .margin(8, 0, 0, 0)
        .titled(map.title, ("sans-serif", TITLE_FONT))
        .map_err(crate::Error::plot)?;
    let (w, _) = area.dim_in_pixel();
    let bar_width = 120.min(w / 3);
    let (main, bar) = area.split_horizontally(w - bar_width);
    let (x0, x1) = (g.x[0], g.x[g.x.len() - 1]);
    let (y0, y1) = (g.y[0], g.y[g.y.len() - 1]);
    let mut chart = ChartBuilder::on(&main)
        .margin(10)
        .margin_right(16)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(crate::Error::plot)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_label_formatter(&|v| tick_label(*v, x1 - x0))
        .y_label_formatter(&|v| tick_label(*v, y1 - y0))
        .x_desc(map.x_label)
        .y_desc(map.y_label)
        .axis_desc_style(("sans-serif", LABEL_FONT))
        .label_style(("sans-serif", TICK_FONT))
        .draw()
        .map_err(crate::Error::plot)?;
    let (xe, ye) = (cell_edges(&g.x), cell_edges(&g.y));
    let nx = g.x.len();
    chart
        .draw_series(
            g.z.iter()
                .enumerate()
                .filter(|(_, v)| v.is_finite())
                .map(|(k, v)| {
                    let (i, j) = (k % nx, k / nx);
                    let c = ViridisRGB.get_color_normalized(*v, zmin, zmax);
                    Rectangle::new([(xe[i].0, ye[j].0), (xe[i].1, ye[j].1)], c.filled())
                }),
        )
        .map_err(crate::Error::plot)?;
    if let Some(mask) = map.window {
        if mask.len() != g.z.len() {
            return Err(crate::Error::plot(format!(
                "window mask has {} cells, grid {}",
                mask.len(),
                g.z.len()
            )));
        }
        let s = chart
            .draw_series(mask.iter().enumerate().filter(|(_, m)| **m).map(|(k, _)| {
                let (i, j) = (k % nx, k / nx);
                Rectangle::new(
                    [(xe[i].0, ye[j].0), (xe[i].1, ye[j].1)],
                    WINDOW_PINK.mix(0.45).filled(),
                )
            }))
            .map_err(crate::Error::plot)?;
        if mask.iter().any(|m| *m) {
            s.label("favourable window").legend(|(x, y)| {
                Rectangle::new(
                    [(x, y - 6), (x + 20, y + 6)],
                    WINDOW_PINK.mix(0.45).filled(),
                )
            });
        }
        // Outline: the 0.5 contour of the 0/1 indicator runs halfway between nodes, on the
        // cell edges of the shading.
        let indicator = Grid {
            x: g.x.clone(),
            y: g.y.clone(),
            z: mask.iter().map(|m| f64::from(u8::from(*m))).collect(),
        };
        for [a, b] in contour_segments(&indicator, 0.5) {
            chart
                .draw_series(LineSeries::new([a, b], WINDOW_PINK.stroke_width(3)))
                .map_err(crate::Error::plot)?;
        }
    }
    let levels = nice_levels(zmin, zmax, map.levels);
    let dec = decimals(&levels);
    let mut labelled = false;
    for level in &levels {
        let segs = contour_segments(g, *level);
        for [a, b] in &segs {
            let s = chart
                .draw_series(LineSeries::new([*a, *b], BLACK.mix(0.8).stroke_width(1)))
                .map_err(crate::Error::plot)?;
            if !labelled {
                s.label("contour").legend(|(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], BLACK.stroke_width(1))
                });
                labelled = true;
            }
        }
        // Label each level once, at the segment nearest the middle of its list (an interior
        // point of the line, away from the frame in most fields).
        if let Some([a, b]) = segs.get(segs.len() / 2) {
            let p = (0.5 * (a.0 + b.0), 0.5 * (a.1 + b.1));
            let text = format!("{level:.dec$}");
            chart
                .draw_series(std::iter::once(Text::new(
                    text,
                    p,
                    ("sans-serif", TICK_FONT).into_font().color(&BLACK),
                )))
                .map_err(crate::Error::plot)?;
        }
    }
    if !map.design.is_empty() {
        chart
            .draw_series(
                map.design
                    .iter()
                    .map(|p| Circle::new(*p, 6, WHITE.filled())),
            )
            .map_err(crate::Error::plot)?;
        chart
            .draw_series(
                map.design
                    .iter()
                    .map(|p| Circle::new(*p, 4, BLACK.filled())),
            )
            .map_err(crate::Error::plot)?
            .label("DEM scenario")
            .legend(|(x, y)| Circle::new((x + 10, y), 4, BLACK.filled()));
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    // Colour bar, aligned with the plot frame (same top margin and bottom label area).
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(10)
        .margin_bottom(60)
        .margin_left(4)
        .right_y_label_area_size(bar_width - 58)
        .build_cartesian_2d(0.0..1.0, zmin..zmax)
        .map_err(crate::Error::plot)?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_label_formatter(&|v| tick_label(*v, zmax - zmin))
        .label_style(("sans-serif", TICK_FONT))
        .draw()
        .map_err(crate::Error::plot)?;
    let steps = 200;
    cb.draw_series((0..steps).map(|k| {
        let a = zmin + (zmax - zmin) * k as f64 / steps as f64;
        let b = zmin + (zmax - zmin) * (k + 1) as f64 / steps as f64;
        let c = ViridisRGB.get_color_normalized(0.5 * (a + b), zmin, zmax);
        Rectangle::new([(0.0, a), (1.0, b)], c.filled())
    }))
    .map_err(crate::Error::plot)?;
    // The bar's label, reading bottom to top along its right edge (plotters would put an
    // axis description on the left, over the neighbouring panel).
    let (bw, bh) = bar.dim_in_pixel();
    let style = ("sans-serif", LABEL_FONT)
        .into_font()
        .transform(FontTransform::Rotate270)
        .color(&BLACK)
        .pos(Pos::new(HPos::Center, VPos::Center));
    bar.draw(&Text::new(
        map.value_label,
        (bw as i32 - 14, (bh as i32 - 50) / 2),
        style,
    ))
    .map_err(crate::Error::plot)?;
    cb.draw_series(
        levels
            .iter()
            .map(|l| PathElement::new([(0.0, *l), (1.0, *l)], BLACK.mix(0.8).stroke_width(1))),
    )
    .map_err(crate::Error::plot)?;
    Ok(())
}

/// Several panels side by side (e.g. mean and sd of one material).
struct Panels<'a>(&'a [ContourMap<'a>]);

impl Figure for Panels<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> crate::Result<()> {
        let areas = root.split_evenly((1, self.0.len()));
        for (map, area) in self.0.iter().zip(&areas) {
            draw_panel(map, area)?;
        }
        Ok(())
    }
}

fn check(map: &ContourMap<'_>) -> crate::Result<()> {
    let g = map.grid;
    if g.x.len() < 2 || g.y.len() < 2 || g.z.len() != g.x.len() * g.y.len() {
        return Err(crate::Error::PlotData(format!(
            "{}: grid of {} x {} nodes with {} values",
            map.title,
            g.x.len(),
            g.y.len(),
            g.z.len()
        )));
    }
    Ok(())
}

/// Writes one contour map to `path` (`.png` or `.svg`) of `size` pixels (e.g. 900 x 700).
pub fn contour_map(path: &Path, map: &ContourMap<'_>, size: (u32, u32)) -> crate::Result<()> {
    contour_maps(path, std::slice::from_ref(map), size)
}

/// Writes the maps side by side in one figure (e.g. 1800 x 700 for mean and sd).
pub fn contour_maps(path: &Path, maps: &[ContourMap<'_>], size: (u32, u32)) -> crate::Result<()> {
    if maps.is_empty() {
        return Err(crate::Error::PlotData("no contour map to draw".into()));
    }
    maps.iter().try_for_each(check)?;
    save(&Panels(maps), path, size)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::{
        Components, PlsOptions, Requirements, ResponseSurface, favourable_window, predict_grids,
    };
    use crate::plot::test_util::{assert_png, temp_dir};

    #[test]
    fn nice_levels_are_round() {
        assert_eq!(
            nice_levels(10.3, 29.4, 8),
            vec![12.5, 15.0, 17.5, 20.0, 22.5, 25.0, 27.5]
        );
        assert_eq!(decimals(&[12.5, 15.0]), 1);
        assert_eq!(decimals(&[0.2, 0.4]), 1);
        assert_eq!(decimals(&[10.0, 20.0]), 0);
    }

    #[test]
    fn writes_mean_and_sd_maps_with_the_window() {
        // The 3x3 design of the seed with made-up flows (the sklearn reference data).
        let speed = [96.0, 96.0, 96.0, 170.0, 170.0, 170.0, 243.0, 243.0, 243.0];
        let ratio = [3.0, 15.0, 35.0, 3.0, 15.0, 35.0, 3.0, 15.0, 35.0];
        let mean = [
            11.82, 11.45, 10.93, 20.71, 20.12, 19.04, 29.38, 28.61, 26.95,
        ];
        let sd = [0.61, 0.74, 1.12, 0.83, 1.05, 1.68, 1.02, 1.41, 2.37];
        let responses: [&[f64]; 2] = [&mean, &sd];
        let opts = PlsOptions::default();
        let s =
            ResponseSurface::fit(&speed, &ratio, &responses, Components::default(), &opts).unwrap();
        let grids = predict_grids(&s, (96.0, 243.0), (3.0, 35.0), 60, 60);
        let req = Requirements {
            flow_min_kg_h: 25.0,
            flow_max_kg_h: 30.0,
            sd_max_kg_h: 2.0,
        };
        let w = favourable_window(&grids[0], &grids[1], &req).unwrap();
        assert!(!w.is_empty());
        let design: Vec<(f64, f64)> = speed.iter().copied().zip(ratio).collect();
        let panel = |title, grid, label| ContourMap {
            title,
            grid,
            value_label: label,
            x_label: "screw speed (rpm)",
            y_label: "screw:agitator ratio (-)",
            levels: 8,
            window: Some(&w.mask),
            design: &design,
        };
        let maps = [
            panel("mean mass flow", &grids[0], "mean mass flow (kg/h)"),
            panel("sd of mass flow", &grids[1], "sd of mass flow (kg/h)"),
        ];
        let dir = temp_dir("contour");
        let path = dir.join("free.png");
        contour_maps(&path, &maps, (1800, 700)).unwrap();
        assert_png(&path, (1800, 700), 40_000);
        let one = dir.join("free-mean.png");
        contour_map(&one, &maps[0], (900, 700)).unwrap();
        assert_png(&one, (900, 700), 25_000);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
