//! Views of the particle bed coloured by initial-height band (the seed's coloured layers,
//! Fig. 5 and 8): a front view (looking along −x from the outlet) and a side view (looking
//! along +y), side by side, particles drawn back to front so the nearest hide the others.

use super::{Figure, LABEL_FONT, TITLE_FONT, save, series_colour};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// What [`bed_views`] draws.
#[derive(Debug, Clone, Copy)]
pub struct BedViews<'a> {
    /// Figure title, e.g. "poor, 243 rpm, ratio 15, t = 1.5 s".
    pub title: &'a str,
    /// Particle centres (m).
    pub x: &'a [[f64; 3]],
    /// Radii (m).
    pub radius: &'a [f64],
    /// Band of each particle (0 = bottom).
    pub band: &'a [u32],
    /// Number of bands (for the legend).
    pub bands: u32,
    /// The box to show (m): (min, max).
    pub bounds: ([f64; 3], [f64; 3]),
}

impl Figure for BedViews<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> crate::Result<()> {
        let e = |r: Result<(), DrawingAreaErrorKind<DB::ErrorType>>| r.map_err(crate::Error::plot);
        let (head, body) = root.split_vertically(50);
        e(head
            .titled(self.title, ("sans-serif", TITLE_FONT))
            .map(|_| ()))?;
        let (left, right) = body.split_horizontally(body.dim_in_pixel().0 / 2);
        let (lo, hi) = self.bounds;
        // Front view: y across, z up, depth x (nearest = largest x, the outlet side).
        self.view(&left, "front (from the outlet)", 1, 0, false, lo, hi)?;
        // Side view: x across, z up, depth y (nearest = smallest y).
        self.view(&right, "side", 0, 1, true, lo, hi)?;
        Ok(())
    }
}

impl BedViews<'_> {
    #[allow(clippy::too_many_arguments)]
    fn view<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        caption: &str,
        across: usize,
        depth: usize,
        near_is_small: bool,
        lo: [f64; 3],
        hi: [f64; 3],
    ) -> crate::Result<()> {
        let mut chart = ChartBuilder::on(area)
            .caption(caption, ("sans-serif", LABEL_FONT))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(lo[across] * 1e3..hi[across] * 1e3, lo[2] * 1e3..hi[2] * 1e3)
            .map_err(crate::Error::plot)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(if across == 0 { "x (mm)" } else { "y (mm)" })
            .y_desc("z (mm)")
            .draw()
            .map_err(crate::Error::plot)?;
        let mut order: Vec<usize> = (0..self.x.len()).collect();
        // Far particles first.
        order.sort_by(|&a, &b| {
            let (da, db) = (self.x[a][depth], self.x[b][depth]);
            if near_is_small {
                db.total_cmp(&da)
            } else {
                da.total_cmp(&db)
            }
        });
        // Pixels per metre, for the circle radii.
        let w = area.dim_in_pixel().0.saturating_sub(75) as f64;
        let scale = w / ((hi[across] - lo[across]) * 1e3).max(1e-9);
        chart
            .draw_series(order.iter().map(|&i| {
                let p = self.x[i];
                let r = (self.radius[i] * 1e3 * scale).max(1.0) as i32;
                Circle::new(
                    (p[across] * 1e3, p[2] * 1e3),
                    r,
                    series_colour(self.band[i] as usize).filled(),
                )
            }))
            .map_err(crate::Error::plot)?;
        for b in 0..self.bands {
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                .map_err(crate::Error::plot)?
                .label(if b + 1 == self.bands {
                    format!("band {b} (top, tracer)")
                } else {
                    format!("band {b}")
                })
                .legend(move |(x, y)| {
                    Circle::new((x + 8, y), 6, series_colour(b as usize).filled())
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(crate::Error::plot)
    }
}

/// Writes the front and side views of the bed to `path` (`.png` or `.svg`).
pub fn bed_views(path: &Path, views: &BedViews<'_>, size: (u32, u32)) -> crate::Result<()> {
    save(views, path, size)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::test_util::{assert_png, temp_dir};

    #[test]
    fn bed_views_draw_a_layered_bed() {
        // A 10 x 10 x 4 lattice of 3 mm spheres in four bands.
        let mut x = Vec::new();
        let mut band = Vec::new();
        for k in 0..4 {
            for j in 0..10 {
                for i in 0..10 {
                    x.push([i as f64 * 3e-3, j as f64 * 3e-3, k as f64 * 3e-3]);
                    band.push(k);
                }
            }
        }
        let radius = vec![1.5e-3; x.len()];
        let dir = temp_dir("bed");
        let path = dir.join("bed.png");
        bed_views(
            &path,
            &BedViews {
                title: "lattice",
                x: &x,
                radius: &radius,
                band: &band,
                bands: 4,
                bounds: ([-3e-3; 3], [30e-3, 30e-3, 15e-3]),
            },
            (1200, 600),
        )
        .unwrap();
        assert_png(&path, (1200, 600), 15_000);
    }
}
