//! What a comparison writes: `comparison.json` and one overlay plot per condition.

use super::{Comparison, resample, windowed_flow};
use crate::measurements::{MassSeries, Measurement};
use crate::results::read_model_series;
use std::path::{Path, PathBuf};

/// Writes `comparison.json` and one overlay PNG per condition (mass flow against time,
/// measured and model) into `out`; returns the files written.
pub fn write_outputs(
    cmp: &Comparison,
    measured: &[Measurement],
    out: &Path,
) -> crate::Result<Vec<PathBuf>> {
    let fail = |path: &Path, e: &dyn std::fmt::Display| crate::Error::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    std::fs::create_dir_all(out).map_err(|e| fail(out, &e))?;
    let mut files = Vec::new();
    let json = out.join("comparison.json");
    let text = serde_json::to_string_pretty(cmp).map_err(|e| fail(&json, &e))?;
    feedtwin_core::io::atomic::write_atomic(&json, text.as_bytes()).map_err(|e| fail(&json, &e))?;
    files.push(json);
    for (c, m) in cmp.conditions.iter().zip(measured) {
        let Ok(series) = read_model_series(&Path::new(&cmp.results_dir).join(&c.scenario)) else {
            continue;
        };
        let model = resample(&series, &m.series.time_s);
        let lag = |s: &MassSeries| {
            let n = s.time_s.len().max(2);
            let step = (s.time_s[n - 1] - s.time_s[0]) / (n - 1) as f64;
            ((c.measured.flow_window_s / step).round() as usize).max(2)
        };
        let (tm, qm) = windowed_flow(&m.series.time_s, &m.series.delivered_kg, lag(&m.series));
        let (tq, qq) = windowed_flow(&model.time_s, &model.delivered_kg, lag(&model));
        let series = [
            crate::plot::Series {
                label: "measured",
                x: &tm,
                y: &qm,
            },
            crate::plot::Series {
                label: "model",
                x: &tq,
                y: &qq,
            },
        ];
        let path = out.join(format!("overlay_{}.png", c.name));
        let title = format!(
            "{}: mass flow, measured and model (error {:.3})",
            c.name, c.error
        );
        crate::plot::xy_lines(
            &path,
            &crate::plot::XyPlot {
                title: &title,
                x_label: "time (s)",
                y_label: "mass flow (kg/h)",
                series: &series,
                points: false,
                shade: Some((
                    c.measured.startup_span_s.0,
                    c.measured.startup_span_s.1,
                    "start-up (not compared)",
                )),
            },
            (900, 600),
        )
        .map_err(|e| fail(&path, &e))?;
        files.push(path);
    }
    Ok(files)
}
