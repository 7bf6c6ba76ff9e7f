//! Feed factor against fill level (the seed's feed-factor curves): one line per scenario or
//! source, the x axis running from full to empty (fill level decreasing to the right), as a
//! feeder empties over time.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::lines::{Frame, draw_legend, draw_lines};
use super::{Figure, Series, check_series, save};

/// What [`feed_factor`] draws: `x` fill level in %, `y` feed factor in g/rev.
#[derive(Debug, Clone, Copy)]
pub struct FeedFactorPlot<'a> {
    /// Figure title.
    pub title: &'a str,
    /// One series per scenario or source (x: fill level %, y: feed factor g/rev).
    pub series: &'a [Series<'a>],
}

impl Figure for FeedFactorPlot<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> crate::Result<()> {
        let ((x0, x1), y) = Frame::ranges(self.series, 0.02, 0.1, 0.0)?;
        let frame = Frame {
            title: self.title,
            x_label: "fill level (%), decreasing →",
            y_label: "feed factor (g/rev)",
            // NOTE: reversed x axis (high to low): emptying reads left to right.
            x: (x1, x0),
            y,
        };
        let mut chart = frame.draw(root)?;
        draw_lines(&mut chart, self.series, true)?;
        draw_legend(&mut chart, SeriesLabelPosition::UpperRight)
    }
}

/// Writes the figure to `path` (`.png` or `.svg`) of `size` pixels (e.g. 900 x 600).
pub fn feed_factor(path: &Path, plot: &FeedFactorPlot<'_>, size: (u32, u32)) -> crate::Result<()> {
    check_series(plot.series)?;
    save(plot, path, size)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::test_util::{assert_png, temp_dir};

    #[test]
    fn writes_a_png_of_two_scenarios() {
        let dir = temp_dir("feed-factor");
        let level: Vec<f64> = (0..20).map(|k| 95.0 - 4.5 * k as f64).collect();
        let a: Vec<f64> = level.iter().map(|l| 1.6 + 0.004 * l).collect();
        let b: Vec<f64> = level.iter().map(|l| 1.4 + 0.006 * l).collect();
        let series = [
            Series {
                label: "ratio 15",
                x: &level,
                y: &a,
            },
            Series {
                label: "ratio 25",
                x: &level,
                y: &b,
            },
        ];
        let path = dir.join("ff.png");
        let plot = FeedFactorPlot {
            title: "feed factor, 243 rpm",
            series: &series,
        };
        feed_factor(&path, &plot, (900, 600)).unwrap();
        assert_png(&path, (900, 600), 15_000);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
