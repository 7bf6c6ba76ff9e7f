//! Measured feeder data: a CSV of catch-scale or loss-in-weight net mass against time (with an
//! optional tracer fraction) and the operating conditions in a TOML file of the same stem
//! beside it, loaded and checked (units, sorted time, gaps, negative flow, missing columns),
//! every error naming file, line and column. The format is documented in
//! `studies/MEASUREMENTS.md`.
//!
//! Both measured data and model results become a [`MassSeries`] (time, mass delivered so far,
//! optional tracer), so `compare` and `diagnose` reduce them with the same functions.

mod conditions;

pub use conditions::{
    CONDITION_KEYS, Conditions, ScaleKind, default_agitator_blades, parse_conditions,
};

use std::path::{Path, PathBuf};

/// Time, mass delivered since the first sample and optional tracer fraction, evenly or
/// unevenly sampled but sorted.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MassSeries {
    /// Time (s).
    pub time_s: Vec<f64>,
    /// Mass delivered since the record started (kg), rising.
    pub delivered_kg: Vec<f64>,
    /// Share of the tracer in the powder leaving (0-1), if recorded.
    pub tracer: Option<Vec<f64>>,
}

/// One measured run.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    /// Name (the file stem).
    pub name: String,
    /// The CSV it came from.
    pub csv: PathBuf,
    /// Operating conditions.
    pub conditions: Conditions,
    /// The data, as mass delivered.
    pub series: MassSeries,
    /// Load-cell noise sd used by the comparison (kg): given or estimated.
    pub noise_sd_kg: f64,
}

/// Time columns accepted, with their factor to seconds.
pub const TIME_COLUMNS: &[(&str, f64)] = &[("time_s", 1.0), ("time_ms", 1e-3), ("time_min", 60.0)];
/// Mass columns accepted, with their factor to kilograms.
pub const MASS_COLUMNS: &[(&str, f64)] = &[("net_mass_kg", 1.0), ("net_mass_g", 1e-3)];
/// The optional tracer column (a fraction, 0-1).
pub const TRACER_COLUMN: &str = "tracer_fraction";
/// A step longer than this many times the median step is a gap.
pub const GAP_FACTOR: f64 = 2.5;
/// A fall of the delivered mass below its running maximum by more than this many noise
/// standard deviations is negative flow (powder cannot go back into the feeder).
pub const NEGATIVE_FLOW_SIGMAS: f64 = 6.0;

/// An error at `line`, `column` of `file`.
pub(crate) fn at(file: &Path, line: usize, column: usize, message: String) -> crate::Error {
    crate::Located {
        file: file.display().to_string(),
        line,
        column,
        message,
    }
    .into()
}

/// Parses a measured CSV; `file` names it in errors. Returns the series as mass delivered.
pub fn parse_csv(
    text: &str,
    file: &Path,
    scale: ScaleKind,
) -> crate::Result<(MassSeries, Vec<usize>)> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((hline, header)) = lines.next() else {
        return Err(at(file, 1, 1, "empty file: no header row".into()));
    };
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    let find = |choices: &[(&str, f64)]| {
        cols.iter().enumerate().find_map(|(i, c)| {
            choices
                .iter()
                .find(|(n, _)| n == c)
                .map(|&(_, factor)| (i, factor))
        })
    };
    let names =
        |choices: &[(&str, f64)]| choices.iter().map(|c| c.0).collect::<Vec<_>>().join(" or ");
    let Some((ti, tf)) = find(TIME_COLUMNS) else {
        return Err(at(
            file,
            hline + 1,
            1,
            format!(
                "missing a time column (expected {}; found {})",
                names(TIME_COLUMNS),
                cols.join(", ")
            ),
        ));
    };
    let Some((mi, mf)) = find(MASS_COLUMNS) else {
        // A mass column in another unit is named, so the user sees what to rename.
        let hint = cols
            .iter()
            .find(|c| c.starts_with("net_mass") || c.starts_with("mass"))
            .map_or(String::new(), |c| {
                format!("; `{c}` has no accepted unit suffix")
            });
        return Err(at(
            file,
            hline + 1,
            1,
            format!(
                "missing a net mass column (expected {}; found {}){hint}",
                names(MASS_COLUMNS),
                cols.join(", ")
            ),
        ));
    };
    let xi = cols.iter().position(|c| *c == TRACER_COLUMN);
    let mut s = MassSeries {
        tracer: xi.map(|_| Vec::new()),
        ..Default::default()
    };
    let mut line_of = Vec::new();
    let mut raw_mass = Vec::new();
    for (n, l) in lines {
        let f: Vec<&str> = l.split(',').map(str::trim).collect();
        if f.len() != cols.len() {
            return Err(at(
                file,
                n + 1,
                f.len().min(cols.len()) + 1,
                format!("{} fields where the header has {}", f.len(), cols.len()),
            ));
        }
        let cell = |i: usize| -> crate::Result<f64> {
            f[i].parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    at(
                        file,
                        n + 1,
                        i + 1,
                        format!("`{}` in column {} is not a number", f[i], cols[i]),
                    )
                })
        };
        let t = cell(ti)? * tf;
        if let Some(&prev) = s.time_s.last()
            && t <= prev
        {
            return Err(at(
                file,
                n + 1,
                ti + 1,
                format!(
                    "time is not increasing: {t} s after {prev} s (sort the rows by time; no duplicates)"
                ),
            ));
        }
        s.time_s.push(t);
        raw_mass.push(cell(mi)? * mf);
        if let (Some(xi), Some(tr)) = (xi, s.tracer.as_mut()) {
            let v = cell(xi)?;
            if !(-0.05..=1.05).contains(&v) {
                return Err(at(
                    file,
                    n + 1,
                    xi + 1,
                    format!("tracer_fraction = {v} is not a fraction (0 to 1)"),
                ));
            }
            tr.push(v.clamp(0.0, 1.0));
        }
        line_of.push(n + 1);
    }
    if s.time_s.len() < 8 {
        return Err(at(
            file,
            hline + 1,
            1,
            format!(
                "{} data rows; at least 8 are needed for a flow and its variability",
                s.time_s.len()
            ),
        ));
    }
    let m0 = raw_mass[0];
    s.delivered_kg = raw_mass
        .iter()
        .map(|m| match scale {
            ScaleKind::Catch => m - m0,
            ScaleKind::LossInWeight => m0 - m,
        })
        .collect();
    // Gaps: a step much longer than the typical one hides part of the signal.
    let mut steps: Vec<f64> = s.time_s.windows(2).map(|w| w[1] - w[0]).collect();
    let steps_in_order = steps.clone();
    steps.sort_by(f64::total_cmp);
    let median = steps[steps.len() / 2];
    for (k, &d) in steps_in_order.iter().enumerate() {
        if d > GAP_FACTOR * median {
            return Err(at(
                file,
                line_of[k + 1],
                ti + 1,
                format!(
                    "gap in the record: {d:.3} s between samples where the typical step is {median:.3} s (more than {GAP_FACTOR}×)"
                ),
            ));
        }
    }
    Ok((s, line_of))
}

/// Robust estimate of white load-cell noise from the data: the second difference of white
/// noise has variance 6σ², and the median absolute deviation ignores the flow's own steps
/// (σ ≈ MAD / 0.6745 for Gaussian noise; Hampel 1974).
pub fn estimate_noise_sd(delivered: &[f64]) -> f64 {
    let mut d2: Vec<f64> = delivered
        .windows(3)
        .map(|w| (w[2] - 2.0 * w[1] + w[0]).abs())
        .collect();
    if d2.is_empty() {
        return 0.0;
    }
    d2.sort_by(f64::total_cmp);
    d2[d2.len() / 2] / 0.6745 / 6f64.sqrt()
}

/// Refuses powder flowing back: the delivered mass must not fall below its running maximum by
/// more than [`NEGATIVE_FLOW_SIGMAS`] noise standard deviations.
fn check_negative_flow(
    s: &MassSeries,
    lines: &[usize],
    mass_col: usize,
    noise: f64,
    file: &Path,
) -> crate::Result<()> {
    let tol = NEGATIVE_FLOW_SIGMAS * noise + 1e-9;
    let mut max = f64::NEG_INFINITY;
    let mut at_max = 0;
    for (k, &m) in s.delivered_kg.iter().enumerate() {
        if m > max {
            max = m;
            at_max = k;
        }
        if max - m > tol {
            return Err(at(
                file,
                lines[k],
                mass_col,
                format!(
                    "negative flow: the delivered mass falls by {:.4} kg from t = {} s to t = {} s, more than {NEGATIVE_FLOW_SIGMAS} × the load-cell noise ({noise:.2e} kg); check the scale kind (catch or loss-in-weight) and refills",
                    max - m,
                    s.time_s[at_max],
                    s.time_s[k]
                ),
            ));
        }
    }
    Ok(())
}

/// Loads one measured run: `csv` and the `.toml` of the same stem beside it.
pub fn load(csv: &Path) -> crate::Result<Measurement> {
    let toml_path = csv.with_extension("toml");
    let read = |p: &Path| {
        std::fs::read_to_string(p).map_err(|e| crate::Error::Io {
            path: p.to_path_buf(),
            message: format!("cannot read: {e}"),
        })
    };
    let conditions = parse_conditions(&read(&toml_path)?, &toml_path)?;
    let text = read(csv)?;
    let (series, lines) = parse_csv(&text, csv, conditions.scale)?;
    let noise = conditions
        .noise_sd_kg
        .unwrap_or_else(|| estimate_noise_sd(&series.delivered_kg));
    let header: Vec<&str> = text
        .lines()
        .find(|l| !l.trim().is_empty() && !l.trim_start().starts_with('#'))
        .unwrap_or("")
        .split(',')
        .map(str::trim)
        .collect();
    let mass_col = header
        .iter()
        .position(|c| MASS_COLUMNS.iter().any(|m| m.0 == *c))
        .map_or(1, |i| i + 1);
    check_negative_flow(&series, &lines, mass_col, noise, csv)?;
    Ok(Measurement {
        name: csv
            .file_stem()
            .map_or_else(String::new, |s| s.to_string_lossy().into_owned()),
        csv: csv.to_path_buf(),
        conditions,
        series,
        noise_sd_kg: noise,
    })
}

/// Loads every `*.csv` of `dir` (each with its `.toml`), sorted by name.
pub fn load_dir(dir: &Path) -> crate::Result<Vec<Measurement>> {
    let rd = std::fs::read_dir(dir).map_err(|e| crate::Error::Io {
        path: dir.to_path_buf(),
        message: format!("cannot read the measured-data directory: {e}"),
    })?;
    let mut csvs: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .collect();
    csvs.sort();
    if csvs.is_empty() {
        return Err(crate::Error::Io {
            path: dir.to_path_buf(),
            message: "no measured data: expected NAME.csv files, each with NAME.toml beside it (studies/MEASUREMENTS.md)".into(),
        });
    }
    csvs.iter().map(|p| load(p)).collect()
}

/// Writes a measured run (`NAME.csv` + `NAME.toml`) into `dir`; used by the generator.
pub fn write(
    dir: &Path,
    name: &str,
    conditions: &Conditions,
    time_s: &[f64],
    net_mass_kg: &[f64],
    tracer: Option<&[f64]>,
) -> crate::Result<()> {
    let io = |path: &Path, e: &dyn std::fmt::Display| crate::Error::io(path, e);
    std::fs::create_dir_all(dir).map_err(|e| io(dir, &e))?;
    let mut csv = String::from("time_s,net_mass_kg");
    if tracer.is_some() {
        csv.push_str(",tracer_fraction");
    }
    csv.push('\n');
    for k in 0..time_s.len() {
        csv.push_str(&format!("{:.4},{:.7}", time_s[k], net_mass_kg[k]));
        if let Some(tr) = tracer {
            csv.push_str(&format!(",{:.4}", tr[k]));
        }
        csv.push('\n');
    }
    let scale = match conditions.scale {
        ScaleKind::Catch => "catch",
        ScaleKind::LossInWeight => "loss-in-weight",
    };
    let mut t = format!(
        "[conditions]\nscrew_rpm = {}\nratio = {}\nmaterial = \"{}\"\ninitial_fill_pct = {}\nhopper_capacity_kg = {}\nscale = \"{scale}\"\n",
        conditions.screw_rpm,
        conditions.ratio,
        conditions.material,
        conditions.initial_fill_pct,
        conditions.hopper_capacity_kg
    );
    if let Some(n) = conditions.noise_sd_kg {
        t.push_str(&format!("noise_sd_kg = {n:e}\n"));
    }
    if let Some(s) = conditions.startup_s {
        t.push_str(&format!("startup_s = {s}\n"));
    }
    if let Some(b) = conditions.agitator_blades {
        t.push_str(&format!("agitator_blades = {b}\n"));
    }
    if !conditions.notes.is_empty() {
        t.push_str(&format!("notes = {:?}\n", conditions.notes));
    }
    for (path, bytes) in [
        (dir.join(format!("{name}.csv")), csv.as_bytes()),
        (dir.join(format!("{name}.toml")), t.as_bytes()),
    ] {
        feedtwin_core::io::atomic::write_atomic(&path, bytes).map_err(|e| io(&path, &e))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const COND: &str = "[conditions]\nscrew_rpm = 243\nratio = 10\nmaterial = \"base\"\ninitial_fill_pct = 1.0\nhopper_capacity_kg = 0.5\n";

    fn csv(rows: &[(f64, f64)]) -> String {
        let mut s = String::from("time_s,net_mass_g\n");
        for (t, m) in rows {
            s.push_str(&format!("{t},{m}\n"));
        }
        s
    }

    fn ramp(n: usize) -> Vec<(f64, f64)> {
        (0..n).map(|k| (0.1 * k as f64, 2.0 * k as f64)).collect()
    }

    #[test]
    fn grams_and_milliseconds_convert_and_loss_in_weight_flips() {
        let p = Path::new("m.csv");
        let (s, _) = parse_csv(&csv(&ramp(10)), p, ScaleKind::Catch).unwrap();
        // 2 g per 0.1 s.
        assert!((s.delivered_kg[9] - 0.018).abs() < 1e-12);
        let text = "time_ms,net_mass_kg\n".to_string()
            + &(0..10)
                .map(|k| format!("{},{}\n", 100 * k, 1.0 - 0.002 * k as f64))
                .collect::<String>();
        let (s, _) = parse_csv(&text, p, ScaleKind::LossInWeight).unwrap();
        assert!((s.time_s[9] - 0.9).abs() < 1e-12);
        assert!((s.delivered_kg[9] - 0.018).abs() < 1e-12);
        let c = parse_conditions(COND, Path::new("m.toml")).unwrap();
        assert_eq!(c.scale, ScaleKind::Catch);
        assert!((c.blade_freq_hz() - 6.0 * 24.3 / 60.0).abs() < 1e-12);
        // A feeder with four blades says so; a fraction of a blade is refused.
        let four = parse_conditions(&format!("{COND}agitator_blades = 4\n"), Path::new("m.toml"));
        let four = four.unwrap();
        assert_eq!(four.agitator_blades, Some(4));
        assert!((four.blade_freq_hz() - 4.0 * 24.3 / 60.0).abs() < 1e-12);
        let half = parse_conditions(
            &format!("{COND}agitator_blades = 4.5\n"),
            Path::new("m.toml"),
        );
        assert!(half.unwrap_err().to_string().contains("whole number"));
        let c = parse_conditions(
            &COND.replace("ratio = 10", "agitator_rpm = 24.3"),
            Path::new("m.toml"),
        )
        .unwrap();
        assert!((c.ratio - 10.0).abs() < 1e-12);
    }

    fn bad_csv(text: &str) -> String {
        parse_csv(text, Path::new("m.csv"), ScaleKind::Catch)
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn unsorted_time_gaps_and_missing_columns_name_file_line_and_column() {
        let mut r = ramp(10);
        r.swap(4, 5);
        let e = bad_csv(&csv(&r));
        // Header is line 1, so sample 5 (0-based) is line 7; time is field 1.
        assert!(e.starts_with("m.csv:7:1: time is not increasing"), "{e}");
        let mut r = ramp(10);
        for x in r.iter_mut().skip(6) {
            x.0 += 1.0;
        }
        let e = bad_csv(&csv(&r));
        assert!(e.starts_with("m.csv:8:1: gap in the record"), "{e}");
        let e = bad_csv("t,net_mass_g\n0,1\n");
        assert!(e.contains("missing a time column (expected time_s"), "{e}");
        let e = bad_csv("time_s,net_mass_lb\n0,1\n");
        assert!(
            e.contains("`net_mass_lb` has no accepted unit suffix"),
            "{e}"
        );
        let e = bad_csv("time_s,net_mass_g\n0,1\n0.1,x\n");
        assert!(e.starts_with("m.csv:3:2: `x` in column net_mass_g"), "{e}");
    }

    #[test]
    fn negative_flow_is_refused_with_its_line() {
        let dir = std::env::temp_dir().join(format!("ft-meas-neg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut r = ramp(12);
        r[8].1 = 3.0;
        std::fs::write(dir.join("a.csv"), csv(&r)).unwrap();
        std::fs::write(dir.join("a.toml"), format!("{COND}noise_sd_kg = 1e-5\n")).unwrap();
        let e = load_dir(&dir).unwrap_err().to_string();
        assert!(e.contains("a.csv:10:2: negative flow"), "{e}");
        // Within the noise it is accepted.
        r[8].1 = 15.99;
        std::fs::write(dir.join("a.csv"), csv(&r)).unwrap();
        let m = load_dir(&dir).unwrap();
        assert_eq!(m.len(), 1);
        assert_eq!(m[0].name, "a");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn conditions_errors_name_the_key() {
        let p = Path::new("m.toml");
        let e = parse_conditions(&COND.replace("screw_rpm = 243", "screw_rpm = 0"), p)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("m.toml:2:1: screw_rpm = 0 is out of range"),
            "{e}"
        );
        let e = parse_conditions(&format!("{COND}speed = 3\n"), p)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("m.toml:7:1: unknown key `speed`"), "{e}");
        let e = parse_conditions(&COND.replace("ratio = 10\n", ""), p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("needs ratio or agitator_rpm"), "{e}");
    }

    #[test]
    fn noise_estimate_recovers_white_noise_on_a_ramp() {
        // A deterministic pseudo-random sequence (LCG) of sd 1e-4 on a steep ramp.
        let mut state = 12345u64;
        let mut gauss = || {
            let mut s = 0.0;
            for _ in 0..12 {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                s += (state >> 11) as f64 / (1u64 << 53) as f64;
            }
            s - 6.0
        };
        let m: Vec<f64> = (0..2000)
            .map(|k| 0.01 * k as f64 + 1e-4 * gauss())
            .collect();
        let sd = estimate_noise_sd(&m);
        assert!((sd / 1e-4 - 1.0).abs() < 0.1, "{sd}");
    }
}
