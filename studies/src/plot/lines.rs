//! The frame shared by the line figures (time series, feed factor, XY): titled axes with
//! labelled units and adaptive tick labels, coloured lines with a legend.

use plotters::coord::Shift;
use plotters::coord::cartesian::Cartesian2d;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::{LABEL_FONT, Series, TICK_FONT, TITLE_FONT, bounds, series_colour, tick_label};

/// A chart with f64 axes on some backend.
pub(crate) type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// (x range, y range).
type Ranges = ((f64, f64), (f64, f64));

/// Titles and ranges of a line chart.
pub(crate) struct Frame<'s> {
    pub title: &'s str,
    pub x_label: &'s str,
    pub y_label: &'s str,
    /// Left and right ends of the x axis (left > right draws it decreasing).
    pub x: (f64, f64),
    pub y: (f64, f64),
}

impl Frame<'_> {
    /// Ranges covering `series`, padded by `pad_x` / `pad_y` of the span, plus `headroom` of
    /// the y span on top for the legend.
    pub fn ranges(
        series: &[Series<'_>],
        pad_x: f64,
        pad_y: f64,
        headroom: f64,
    ) -> crate::Result<Ranges> {
        let x = bounds(series.iter().map(|s| s.x), pad_x)
            .ok_or_else(|| crate::Error::plot("no finite x value"))?;
        let (y0, y1) = bounds(series.iter().map(|s| s.y), pad_y)
            .ok_or_else(|| crate::Error::plot("no finite y value"))?;
        Ok((x, (y0, y1 + headroom * (y1 - y0))))
    }

    /// Draws the caption, axes and grid on `root` and returns the chart to draw into.
    pub fn draw<'a, DB: DrawingBackend>(
        &self,
        root: &'a DrawingArea<DB, Shift>,
    ) -> crate::Result<Chart<'a, DB>> {
        let (x0, x1) = self.x;
        let (y0, y1) = self.y;
        let mut chart = ChartBuilder::on(root)
            .caption(self.title, ("sans-serif", TITLE_FONT))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(crate::Error::plot)?;
        let (xs, ys) = ((x1 - x0).abs(), (y1 - y0).abs());
        chart
            .configure_mesh()
            .x_desc(self.x_label)
            .y_desc(self.y_label)
            .axis_desc_style(("sans-serif", LABEL_FONT))
            .label_style(("sans-serif", TICK_FONT))
            .light_line_style(RGBColor(235, 235, 235))
            .x_label_formatter(&|v| tick_label(*v, xs))
            .y_label_formatter(&|v| tick_label(*v, ys))
            .draw()
            .map_err(crate::Error::plot)?;
        Ok(chart)
    }
}

/// Draws each series as a line (colour by index), with dots at the data points if `points`.
pub(crate) fn draw_lines<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    series: &[Series<'_>],
    points: bool,
) -> crate::Result<()> {
    for (i, s) in series.iter().enumerate() {
        let colour = series_colour(i);
        let pts = s.x.iter().copied().zip(s.y.iter().copied());
        chart
            .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
            .map_err(crate::Error::plot)?
            .label(s.label)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2)));
        if points {
            chart
                .draw_series(pts.map(|p| Circle::new(p, 3, colour.filled())))
                .map_err(crate::Error::plot)?;
        }
    }
    Ok(())
}

/// The legend box at `position`.
pub(crate) fn draw_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    position: SeriesLabelPosition,
) -> crate::Result<()> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .label_font(("sans-serif", TICK_FONT))
        .draw()
        .map_err(crate::Error::plot)
}
