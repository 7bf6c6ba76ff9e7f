//! The history of compares against one measured data set: every `studies compare` appends its
//! overall error, so each iteration of the measure-compare-diagnose loop shows as a table, a
//! sparkline-style text line and a PNG plot where the error falls.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One compare.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// Iteration (1-based).
    pub iteration: usize,
    /// What was compared (the results directory).
    pub label: String,
    /// Its overall error.
    pub overall_error: f64,
}

/// The history file of a measured data set: `DIR/history.json`.
pub fn path(measured_dir: &Path) -> PathBuf {
    measured_dir.join("history.json")
}

/// Reads the history (empty when there is none).
pub fn read(file: &Path) -> Vec<Entry> {
    std::fs::read_to_string(file)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default()
}

/// Appends a compare, or replaces the entry of the same label (a repeated compare of the same
/// results is the same iteration), and writes the history atomically.
pub fn record(file: &Path, label: &str, overall_error: f64) -> crate::Result<Vec<Entry>> {
    let mut h = read(file);
    match h.iter_mut().find(|e| e.label == label) {
        Some(e) => e.overall_error = overall_error,
        None => h.push(Entry {
            iteration: h.len() + 1,
            label: label.into(),
            overall_error,
        }),
    }
    let text = serde_json::to_string_pretty(&h).map_err(|e| crate::Error::io(file, e))?;
    feedtwin_core::io::atomic::write_atomic(file, text.as_bytes())
        .map_err(|e| crate::Error::io(file, e))?;
    Ok(h)
}

/// Eight-level block sparkline of the errors, scaled to the largest.
pub fn sparkline(h: &[Entry]) -> String {
    const BARS: [char; 8] = ['▁', '▂', '▃', '▄', '▅', '▆', '▇', '█'];
    let max = h.iter().map(|e| e.overall_error).fold(0.0, f64::max);
    h.iter()
        .map(|e| {
            if max > 0.0 && e.overall_error.is_finite() {
                BARS[((e.overall_error / max) * 7.0).round().clamp(0.0, 7.0) as usize]
            } else {
                BARS[0]
            }
        })
        .collect()
}

/// The history as a table with the change against the first iteration.
pub fn table(h: &[Entry]) -> String {
    let mut s = format!(
        "{:<9} {:>13} {:>8}  results\n",
        "iteration", "overall_error", "change"
    );
    let first = h.first().map_or(f64::NAN, |e| e.overall_error);
    for e in h {
        s.push_str(&format!(
            "{:<9} {:>13.4} {:>+7.0}%  {}\n",
            e.iteration,
            e.overall_error,
            100.0 * (e.overall_error / first - 1.0),
            e.label
        ));
    }
    s.push_str(&format!("error: {}\n", sparkline(h)));
    s
}

/// The history as a PNG line plot.
pub fn plot(h: &[Entry], png: &Path) -> crate::Result<()> {
    let x: Vec<f64> = h.iter().map(|e| e.iteration as f64).collect();
    let y: Vec<f64> = h.iter().map(|e| e.overall_error).collect();
    let series = [crate::plot::Series {
        label: "overall error",
        x: &x,
        y: &y,
    }];
    crate::plot::xy_lines(
        png,
        &crate::plot::XyPlot {
            title: "model against measurement: error per iteration",
            x_label: "iteration (-)",
            y_label: "overall error (-)",
            series: &series,
            points: true,
            shade: None,
        },
        (900, 600),
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn history_keeps_iterations_and_shows_the_fall() {
        let dir = std::env::temp_dir().join(format!("ft-history-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = path(&dir);
        let _ = std::fs::remove_file(&f);
        record(&f, "baseline", 0.4).unwrap();
        record(&f, "amended", 0.05).unwrap();
        let h = record(&f, "amended", 0.04).unwrap();
        assert_eq!(h.len(), 2);
        assert_eq!(h[1].iteration, 2);
        // 0.04 / 0.4 × 7 = 0.7 rounds to the second of the eight levels.
        assert_eq!(sparkline(&h), "█▂");
        let t = table(&h);
        assert!(t.contains("-90%"), "{t}");
        plot(&h, &dir.join("history.png")).unwrap();
        assert!(std::fs::metadata(dir.join("history.png")).unwrap().len() > 1000);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
