//! The measured-target CSV of a calibration test (`observable,value,sd`, `#` comments): read
//! and checked row by row, every error located by line and column.

use crate::study::checks::{Located, did_you_mean, read_text};
use std::path::Path;

/// One row of a measured CSV: observable, value, standard error.
pub type MeasuredRow = (String, f64, f64);

/// Reads a measured-target CSV (`observable,value,sd`, `#` comments), checking every
/// observable against `names`; errors are located by line and column.
pub fn read_measured(path: &Path, names: &[String]) -> crate::Result<Vec<MeasuredRow>> {
    let text = read_text(path, "measured CSV")?;
    parse_measured(&text, &path.display().to_string(), names)
}

/// [`read_measured`] on text.
pub fn parse_measured(text: &str, file: &str, names: &[String]) -> crate::Result<Vec<MeasuredRow>> {
    let err = |line: usize, column: usize, message: String| -> crate::Error {
        Located {
            file: file.to_string(),
            line,
            column,
            message,
        }
        .into()
    };
    let mut rows: Vec<MeasuredRow> = Vec::new();
    let mut header = false;
    for (n, raw) in text.lines().enumerate() {
        let line = n + 1;
        if raw.trim().is_empty() || raw.trim_start().starts_with('#') {
            continue;
        }
        // Fields with their 1-based starting columns.
        let mut fields = Vec::new();
        let mut start = 0;
        for part in raw.split(',') {
            let lead = part.len() - part.trim_start().len();
            fields.push((part.trim(), raw[..start + lead].chars().count() + 1));
            start += part.len() + 1;
        }
        if !header {
            let names_row: Vec<&str> = fields.iter().map(|f| f.0).collect();
            if names_row != ["observable", "value", "sd"] {
                return Err(err(
                    line,
                    1,
                    format!(
                        "the header must be `observable,value,sd`, found `{}`",
                        raw.trim()
                    ),
                ));
            }
            header = true;
            continue;
        }
        if fields.len() != 3 {
            let col = fields.get(3).map_or(raw.chars().count() + 1, |f| f.1);
            return Err(err(
                line,
                col,
                format!(
                    "expected 3 fields (observable,value,sd), found {}",
                    fields.len()
                ),
            ));
        }
        let (obs, oc) = fields[0];
        if !names.iter().any(|x| x == obs) {
            return Err(err(
                line,
                oc,
                format!(
                    "`{obs}` is not an observable of this test's instrument (allowed: {}){}",
                    names.join(", "),
                    did_you_mean(obs, names.iter().map(String::as_str))
                ),
            ));
        }
        if rows.iter().any(|r| r.0 == obs) {
            return Err(err(line, oc, format!("`{obs}` is given twice")));
        }
        let num = |(s, c): (&str, usize), what: &str| -> crate::Result<f64> {
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| err(line, c, format!("{what} `{s}` is not a finite number")))
        };
        let value = num(fields[1], "value")?;
        let sd = num(fields[2], "sd")?;
        if sd <= 0.0 {
            return Err(err(
                line,
                fields[2].1,
                format!("sd = {sd} must be positive (the standard error of the measured value)"),
            ));
        }
        rows.push((obs.to_string(), value, sd));
    }
    if rows.is_empty() {
        return Err(err(
            0,
            0,
            "no measured rows (expected a header `observable,value,sd` and one row per observable)"
                .into(),
        ));
    }
    Ok(rows)
}
