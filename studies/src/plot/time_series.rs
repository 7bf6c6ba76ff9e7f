//! Mass flow against time for one scenario, with vertical markers at given times (agitator
//! blade passages, as in the seed's Fig. 9) and an optional second series (e.g. the measured
//! catch-scale flow).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::lines::{Frame, draw_legend, draw_lines};
use super::{Figure, Series, check_series, save};

/// What [`time_series`] draws.
#[derive(Debug, Clone, Copy)]
pub struct TimeSeriesPlot<'a> {
    /// Figure title, e.g. "free-flowing, 243 rpm, ratio 15".
    pub title: &'a str,
    /// Mass flow (kg/h) against time (s).
    pub flow: Series<'a>,
    /// A second series on the same axes, e.g. the measurement.
    pub overlay: Option<Series<'a>>,
    /// Times (s) of the vertical markers.
    pub markers: &'a [f64],
    /// Legend entry of the markers, e.g. "agitator blade passage".
    pub marker_label: &'a str,
}

impl Figure for TimeSeriesPlot<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> crate::Result<()> {
        let all: Vec<Series> = std::iter::once(self.flow).chain(self.overlay).collect();
        // Headroom for the legend, so it does not hide the signal.
        let (x, (y0, y1)) = Frame::ranges(&all, 0.0, 0.08, 0.25)?;
        let y0 = if y0 < 0.0 && all.iter().flat_map(|s| s.y).all(|v| *v >= 0.0) {
            0.0 // a flow is never negative: do not pad below zero.
        } else {
            y0
        };
        let frame = Frame {
            title: self.title,
            x_label: "time (s)",
            y_label: "mass flow (kg/h)",
            x,
            y: (y0, y1),
        };
        let mut chart = frame.draw(root)?;
        let grey = RGBColor(150, 150, 150);
        let mut first = true;
        for &t in self.markers.iter().filter(|t| (x.0..=x.1).contains(*t)) {
            let s = chart
                .draw_series(LineSeries::new([(t, y0), (t, y1)], grey.stroke_width(1)))
                .map_err(crate::Error::plot)?;
            if first && !self.marker_label.is_empty() {
                s.label(self.marker_label).legend(move |(x, y)| {
                    PathElement::new([(x + 10, y - 8), (x + 10, y + 8)], grey.stroke_width(1))
                });
                first = false;
            }
        }
        draw_lines(&mut chart, &all, false)?;
        draw_legend(&mut chart, SeriesLabelPosition::UpperRight)
    }
}

/// Writes the figure to `path` (`.png` or `.svg`) of `size` pixels (e.g. 1000 x 500).
pub fn time_series(path: &Path, plot: &TimeSeriesPlot<'_>, size: (u32, u32)) -> crate::Result<()> {
    let all: Vec<Series> = std::iter::once(plot.flow).chain(plot.overlay).collect();
    check_series(&all)?;
    save(plot, path, size)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::test_util::{assert_png, temp_dir};

    #[test]
    fn writes_a_png_with_markers_and_overlay() {
        let dir = temp_dir("time-series");
        let t: Vec<f64> = (0..600).map(|k| k as f64 * 0.05).collect();
        let flow: Vec<f64> = t
            .iter()
            .map(|t| 27.0 + 1.5 * (2.0 * std::f64::consts::PI * 0.8 * t).sin())
            .collect();
        let tm: Vec<f64> = (0..30).map(|k| k as f64).collect();
        let meas: Vec<f64> = tm.iter().map(|t| 26.5 + 0.02 * t).collect();
        let markers: Vec<f64> = (0..24).map(|k| 0.625 + k as f64 * 1.25).collect();
        let path = dir.join("flow.png");
        let plot = TimeSeriesPlot {
            title: "free-flowing powder, 243 rpm, ratio 15",
            flow: Series {
                label: "DEM",
                x: &t,
                y: &flow,
            },
            overlay: Some(Series {
                label: "catch scale",
                x: &tm,
                y: &meas,
            }),
            markers: &markers,
            marker_label: "agitator blade passage",
        };
        time_series(&path, &plot, (1000, 500)).unwrap();
        assert_png(&path, (1000, 500), 15_000);
        time_series(&dir.join("flow.svg"), &plot, (1000, 500)).unwrap();
        let svg = std::fs::read_to_string(dir.join("flow.svg")).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("mass flow (kg/h)"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn mismatched_series_and_bad_extension_are_refused() {
        let dir = temp_dir("time-series-bad");
        let plot = TimeSeriesPlot {
            title: "x",
            flow: Series {
                label: "DEM",
                x: &[0.0, 1.0],
                y: &[1.0],
            },
            overlay: None,
            markers: &[],
            marker_label: "",
        };
        assert!(matches!(
            time_series(&dir.join("a.png"), &plot, (400, 300)),
            Err(crate::Error::PlotData(_))
        ));
        let ok = TimeSeriesPlot {
            flow: Series {
                label: "DEM",
                x: &[0.0, 1.0],
                y: &[1.0, 2.0],
            },
            ..plot
        };
        assert!(matches!(
            time_series(&dir.join("a.jpg"), &ok, (400, 300)),
            Err(crate::Error::FigureFormat { .. })
        ));
        // Refused before anything is written: the directory stays empty.
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
