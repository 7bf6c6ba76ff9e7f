//! PNG and SVG figures of a study, drawn with plotters from plain data (slices and the
//! analysis structs), so the runner, tests and the TUI can all call them.
//!
//! Every figure is written atomically: drawn into a temporary file in the target directory and
//! renamed over the target, so a reader never sees a half-written image. The format follows
//! the extension (`.png` or `.svg`). Text uses DejaVu Sans embedded in the binary
//! (`studies/assets`), registered once per process (plotters' `ab_glyph` backend has no system
//! font lookup).

mod bed;
mod contour_map;
mod drum;
mod feed_factor;
mod lines;
mod marching_squares;
mod time_series;
mod xy;

pub use bed::{BedViews, bed_views};
pub use contour_map::{ContourMap, contour_map, contour_maps};
pub use drum::{DrumLine, DrumPlot, distinct_colour, drum_profiles, time_colour};
pub use feed_factor::{FeedFactorPlot, feed_factor};
pub use marching_squares::{Segment, contour_segments};
pub use time_series::{TimeSeriesPlot, time_series};
pub use xy::{XyPlot, xy_lines};

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};

use plotters::coord::Shift;
use plotters::prelude::*;

/// The embedded font: DejaVu Sans, Bitstream Vera licence (studies/assets/DejaVuSans-LICENSE.txt).
static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// One named data series: `y` against `x`, same length.
#[derive(Debug, Clone, Copy)]
pub struct Series<'a> {
    /// Legend entry.
    pub label: &'a str,
    /// Abscissae.
    pub x: &'a [f64],
    /// Ordinates.
    pub y: &'a [f64],
}

/// Registers the embedded font for every family plotters asks for; idempotent and cheap after
/// the first call. Called by every plot function, so callers need not.
pub fn register_fonts() {
    static DONE: OnceLock<()> = OnceLock::new();
    DONE.get_or_init(|| {
        for family in ["sans-serif", "serif", "monospace"] {
            for style in [FontStyle::Normal, FontStyle::Bold] {
                // The bytes are a valid TrueType font checked at test time; a failure here
                // would only mean text draws fail later with a plotters error.
                let _ = plotters::style::register_font(family, style, FONT);
            }
        }
    });
}

/// A figure that can draw itself on any plotters backend.
pub(crate) trait Figure {
    /// Draws on `root` (already cleared to white).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> crate::Result<()>;
}

/// A unique temporary name next to `path`, keeping the extension (the PNG encoder picks the
/// format from it).
fn temp_path(path: &Path, ext: &str) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let stem = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{stem}.{}-{n}.tmp.{ext}", std::process::id()))
}

/// Draws `figure` into `path` (`size` in pixels), atomically.
pub(crate) fn save(figure: &impl Figure, path: &Path, size: (u32, u32)) -> crate::Result<()> {
    register_fonts();
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    if ext != "png" && ext != "svg" {
        return Err(crate::Error::FigureFormat {
            path: path.to_path_buf(),
        });
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| crate::Error::Io {
            path: dir.to_path_buf(),
            message: source.to_string(),
        })?;
    }
    let tmp = temp_path(path, &ext);
    let drawn = if ext == "png" {
        draw_on(BitMapBackend::new(&tmp, size).into_drawing_area(), figure)
    } else {
        draw_on(SVGBackend::new(&tmp, size).into_drawing_area(), figure)
    };
    let result = drawn
        .map_err(|e| crate::Error::Draw {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
        .and_then(|()| {
            std::fs::rename(&tmp, path).map_err(|source| crate::Error::Io {
                path: path.to_path_buf(),
                message: source.to_string(),
            })
        });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

fn draw_on<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    figure: &impl Figure,
) -> crate::Result<()> {
    root.fill(&WHITE).map_err(crate::Error::plot)?;
    figure.draw(&root)?;
    // present() writes the file; dropping the area would too, but silently on error.
    root.present().map_err(crate::Error::plot)
}

/// Smallest and largest finite value over all slices, widened when they coincide and padded
/// by `pad` of the span on both sides.
pub(crate) fn bounds<'a>(
    values: impl IntoIterator<Item = &'a [f64]>,
    pad: f64,
) -> Option<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for s in values {
        for v in s.iter().filter(|v| v.is_finite()) {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
    }
    if lo > hi {
        return None;
    }
    if hi == lo {
        let w = if lo == 0.0 { 1.0 } else { lo.abs() * 0.05 };
        return Some((lo - w, hi + w));
    }
    let d = (hi - lo) * pad;
    Some((lo - d, hi + d))
}

/// Tick label with as many decimals as the axis span needs (span 30 -> "25", span 3 ->
/// "27.5", span 0.5 -> "1.75"), instead of plotters' fixed one decimal.
pub(crate) fn tick_label(v: f64, span: f64) -> String {
    let d = if span > 0.0 && span.is_finite() {
        (1.0 - span.log10().floor()).clamp(0.0, 6.0) as usize
    } else {
        1
    };
    format!("{v:.d$}")
}

/// Checks that each series has as many `x` as `y` and at least one point.
pub(crate) fn check_series(series: &[Series<'_>]) -> crate::Result<()> {
    for s in series {
        if s.x.len() != s.y.len() {
            return Err(crate::Error::PlotData(format!(
                "series '{}': {} x values but {} y values",
                s.label,
                s.x.len(),
                s.y.len()
            )));
        }
    }
    if series.iter().all(|s| s.x.is_empty()) {
        return Err(crate::Error::PlotData(
            "nothing to plot: every series is empty".into(),
        ));
    }
    Ok(())
}

/// Series colours: a qualitative palette readable in print (Tableau 10 order).
pub(crate) fn series_colour(i: usize) -> RGBColor {
    const C: [RGBColor; 6] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
    ];
    C[i % C.len()]
}

/// Font sizes used by every figure, in pixels at the default sizes.
pub(crate) const TITLE_FONT: u32 = 26;
pub(crate) const LABEL_FONT: u32 = 20;
pub(crate) const TICK_FONT: u32 = 16;

#[cfg(test)]
pub(crate) mod test_util {
    //! PNG checks without an image crate: signature, IHDR size, and a non-trivial file size.

    /// Width and height from the IHDR chunk, after checking the 8-byte PNG signature.
    pub fn png_size(bytes: &[u8]) -> (u32, u32) {
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
        assert_eq!(&bytes[12..16], b"IHDR", "first chunk is IHDR");
        let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
        let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
        (w, h)
    }

    /// A fresh directory under the system temp dir.
    pub fn temp_dir(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("feedtwin-plot-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// Asserts `path` is a PNG of `size` and not blank: a white 800x600 RGB PNG compresses
    /// to about 3 kB, a figure with text and lines to tens of kB.
    pub fn assert_png(path: &std::path::Path, size: (u32, u32), min_bytes: usize) {
        let bytes = std::fs::read(path).unwrap();
        assert_eq!(png_size(&bytes), size);
        assert!(
            bytes.len() > min_bytes,
            "{} bytes only: blank figure?",
            bytes.len()
        );
        // No temporary file left next to it.
        let dir = path.parent().unwrap();
        for e in std::fs::read_dir(dir).unwrap() {
            let name = e.unwrap().file_name().to_string_lossy().into_owned();
            assert!(!name.contains(".tmp."), "temporary file {name} left behind");
        }
    }
}
