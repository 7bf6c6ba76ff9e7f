//! A generic multi-line XY plot (error histories, convergence, any curve family).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::lines::{Frame, draw_legend, draw_lines};
use super::{Figure, Series, check_series, save};

/// What [`xy_lines`] draws.
#[derive(Debug, Clone, Copy)]
pub struct XyPlot<'a> {
    /// Figure title.
    pub title: &'a str,
    /// x-axis label with its unit, e.g. "iteration (-)".
    pub x_label: &'a str,
    /// y-axis label with its unit.
    pub y_label: &'a str,
    /// The lines, one colour and legend entry each.
    pub series: &'a [Series<'a>],
    /// Mark each data point with a dot as well.
    pub points: bool,
    /// An x span drawn shaded behind the lines, with its legend label (e.g. the start-up a
    /// comparison excludes).
    pub shade: Option<(f64, f64, &'a str)>,
}

impl Figure for XyPlot<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> crate::Result<()> {
        let (x, y) = Frame::ranges(self.series, 0.02, 0.08, 0.1)?;
        let frame = Frame {
            title: self.title,
            x_label: self.x_label,
            y_label: self.y_label,
            x,
            y,
        };
        let mut chart = frame.draw(root)?;
        if let Some((a, b, label)) = self.shade {
            let grey = RGBColor(200, 200, 200).mix(0.5);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(a, y.0), (b, y.1)],
                    grey.filled(),
                )))
                .map_err(crate::Error::plot)?
                .label(label)
                .legend(move |(px, py)| {
                    Rectangle::new([(px, py - 5), (px + 20, py + 5)], grey.filled())
                });
        }
        draw_lines(&mut chart, self.series, self.points)?;
        draw_legend(&mut chart, SeriesLabelPosition::UpperRight)
    }
}

/// Writes the figure to `path` (`.png` or `.svg`) of `size` pixels (e.g. 900 x 600).
pub fn xy_lines(path: &Path, plot: &XyPlot<'_>, size: (u32, u32)) -> crate::Result<()> {
    check_series(plot.series)?;
    save(plot, path, size)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::test_util::{assert_png, temp_dir};

    #[test]
    fn writes_a_png_of_two_lines() {
        let dir = temp_dir("xy");
        let x: Vec<f64> = (1..=40).map(f64::from).collect();
        let a: Vec<f64> = x.iter().map(|x| 10.0 / x).collect();
        let b: Vec<f64> = x.iter().map(|x| 8.0 * (-x / 10.0).exp()).collect();
        let series = [
            Series {
                label: "mean flow error",
                x: &x,
                y: &a,
            },
            Series {
                label: "sd error",
                x: &x,
                y: &b,
            },
        ];
        let path = dir.join("errors.png");
        let plot = XyPlot {
            title: "calibration error history",
            x_label: "iteration (-)",
            y_label: "relative error (%)",
            series: &series,
            points: true,
            shade: None,
        };
        xy_lines(&path, &plot, (900, 600)).unwrap();
        assert_png(&path, (900, 600), 15_000);
        // A shaded span changes the image but not its size.
        let shaded = dir.join("errors_shaded.png");
        let plot = XyPlot {
            shade: Some((1.0, 5.0, "start-up (excluded)")),
            ..plot
        };
        xy_lines(&shaded, &plot, (900, 600)).unwrap();
        assert_png(&shaded, (900, 600), 15_000);
        assert_ne!(
            std::fs::read(&path).unwrap(),
            std::fs::read(&shaded).unwrap()
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
