//! The rotating drum's cross-section: interfaces and fitted lines inside the drum wall, on
//! axes of equal scale (a millimetre is as long across as up, so the drum is round), each
//! line in a colour of its own given by the caller (a time order by [`time_colour`], or
//! distinct colours by [`distinct_colour`]).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::lines::{Frame, draw_legend};
use super::{Figure, save};

/// One line of a drum figure (mm).
#[derive(Debug, Clone, Copy)]
pub struct DrumLine<'a> {
    /// Legend entry; empty for none.
    pub label: &'a str,
    /// Abscissae (mm).
    pub x: &'a [f64],
    /// Heights (mm).
    pub z: &'a [f64],
    /// Its colour.
    pub colour: (u8, u8, u8),
    /// Stroke width (px).
    pub width: u32,
}

/// What [`drum_profiles`] draws.
#[derive(Debug, Clone, Copy)]
pub struct DrumPlot<'a> {
    /// Figure title.
    pub title: &'a str,
    /// Drum inner radius (mm), drawn as a grey circle about the origin.
    pub radius_mm: f64,
    /// The lines, in drawing order.
    pub lines: &'a [DrumLine<'a>],
}

/// The colour of the fraction `t` (0 to 1) along a sequence: viridis (van der Walt & Smith,
/// matplotlib 2015), linear between five of its stops, dark purple to yellow.
pub fn time_colour(t: f64) -> (u8, u8, u8) {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let s = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let k = (s.floor() as usize).min(STOPS.len() - 2);
    let f = s - k as f64;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let mix = |p: f64, q: f64| (p + f * (q - p)).round() as u8;
    (mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Colour `i` of `n` that differ from each other: the ten of the Tableau 10 palette, then
/// hues evenly around the colour wheel when there are more.
pub fn distinct_colour(i: usize, n: usize) -> (u8, u8, u8) {
    const TAB10: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
    if n <= TAB10.len() {
        return TAB10[i % TAB10.len()];
    }
    let c = HSLColor(i as f64 / n as f64, 0.7, 0.45).to_rgba();
    (c.0, c.1, c.2)
}

impl DrumPlot<'_> {
    fn frame(&self, y_over_x: f64) -> Frame<'_> {
        let a = 1.08 * self.radius_mm;
        Frame {
            title: self.title,
            x_label: "x (mm)",
            y_label: "z (mm)",
            x: (-a, a),
            y: (-a * y_over_x, a * y_over_x),
        }
    }
}

impl Figure for DrumPlot<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> crate::Result<()> {
        // The plotting area's shape, from the same frame drawn into memory: the y range is
        // the x range scaled by its height over its width, so both axes have one scale.
        let (w, h) = root.dim_in_pixel();
        let mut buf = vec![0u8; 3 * w as usize * h as usize];
        let (pw, ph) = {
            let probe = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            let chart = self.frame(1.0).draw(&probe)?;
            chart.plotting_area().dim_in_pixel()
        };
        let mut chart = self
            .frame(f64::from(ph) / f64::from(pw.max(1)))
            .draw(root)?;
        let r = self.radius_mm;
        let wall = (0..=180).map(|k| {
            let a = std::f64::consts::TAU * f64::from(k) / 180.0;
            (r * a.cos(), r * a.sin())
        });
        let grey = RGBColor(120, 120, 120);
        chart
            .draw_series(LineSeries::new(wall, grey.stroke_width(2)))
            .map_err(crate::Error::plot)?
            .label("drum wall")
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], grey.stroke_width(2)));
        for l in self.lines {
            let c = RGBColor(l.colour.0, l.colour.1, l.colour.2);
            let style = c.stroke_width(l.width);
            let pts = l.x.iter().copied().zip(l.z.iter().copied());
            let drawn = chart
                .draw_series(LineSeries::new(pts, style))
                .map_err(crate::Error::plot)?;
            if !l.label.is_empty() {
                drawn
                    .label(l.label)
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style));
            }
        }
        draw_legend(&mut chart, SeriesLabelPosition::UpperRight)
    }
}

/// Writes the figure to `path` (`.png` or `.svg`) of `size` pixels.
pub fn drum_profiles(path: &Path, plot: &DrumPlot<'_>, size: (u32, u32)) -> crate::Result<()> {
    if plot.radius_mm.is_nan() || plot.radius_mm <= 0.0 {
        return Err(crate::Error::PlotData(
            "a drum figure needs a positive radius".into(),
        ));
    }
    if let Some(l) = plot.lines.iter().find(|l| l.x.len() != l.z.len()) {
        return Err(crate::Error::PlotData(format!(
            "line `{}`: {} x against {} z values",
            l.label,
            l.x.len(),
            l.z.len()
        )));
    }
    save(plot, path, size)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::test_util::{assert_png, temp_dir};

    /// The figure is written; the colours of a sequence run from viridis' first stop to its
    /// last, and ten distinct colours (and twelve hues) hold no repeat.
    #[test]
    fn writes_a_round_drum_with_distinct_colours() {
        let dir = temp_dir("drum");
        let x = [-30.0, 0.0, 30.0];
        let z = [15.0, 0.0, -15.0];
        let lines = [DrumLine {
            label: "frame 0",
            x: &x,
            z: &z,
            colour: time_colour(0.0),
            width: 2,
        }];
        let path = dir.join("drum.png");
        let plot = DrumPlot {
            title: "drum",
            radius_mm: 42.0,
            lines: &lines,
        };
        drum_profiles(&path, &plot, (800, 760)).unwrap();
        assert_png(&path, (800, 760), 10_000);
        assert_eq!(time_colour(0.0), (68, 1, 84));
        assert_eq!(time_colour(1.0), (253, 231, 37));
        for n in [10, 12] {
            let c: Vec<_> = (0..n).map(|i| distinct_colour(i, n)).collect();
            for i in 0..n {
                assert!(!c[i + 1..].contains(&c[i]), "{n}: {c:?}");
            }
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
