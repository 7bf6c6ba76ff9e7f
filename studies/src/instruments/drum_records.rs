//! The drum's records under the output directory, each written atomically: every frame's
//! interface (`drum_interfaces.csv`), the regime and surface per speed (`drum_regimes.csv`),
//! the observables (`drum_observables.csv`), the walls (`drum_walls.vtk`), and the figures:
//! per speed its interfaces in time order with the mean fitted line (`drum_<rpm>rpm.png`),
//! and every speed's last interface with its mean line (`drum_speeds.png`).

use super::drum::DrumTest;
use super::drum_run::{SpeedRecord, SpeedSummary};
use super::drum_surface::{Interface, Line};
use super::{Observables, Specimen};
use crate::plot::{DrumLine, DrumPlot, distinct_colour, drum_profiles, time_colour};
use feedtwin_core::Simulation;
use std::fmt::Write as _;
use std::path::Path;

/// Creates `dir` and its parents.
pub(crate) fn mkdir(dir: &Path) -> crate::Result<()> {
    std::fs::create_dir_all(dir).map_err(|source| crate::Error::Io {
        path: dir.to_path_buf(),
        message: source.to_string(),
    })
}

fn write(path: &Path, text: &str) -> crate::Result<()> {
    feedtwin_core::io::atomic::write_atomic(path, text.as_bytes()).map_err(|e| crate::Error::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// A number for a CSV cell, empty when not finite.
fn cell(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.4}")
    } else {
        String::new()
    }
}

/// The CSVs, the figures and the walls' VTK of a run.
pub(crate) fn write_records(
    t: &DrumTest,
    s: &Specimen,
    out: &Path,
    records: &[(SpeedRecord, SpeedSummary)],
    obs: &Observables,
    sim: &Simulation,
) -> crate::Result<()> {
    mkdir(out)?;
    let mut csv = String::from(
        "rpm,frame,time_s,flowing_angle_deg,flowing_share,bed_rotation,airborne_share,\
         point,x_mm,z_mm\n",
    );
    for (rec, _) in records {
        for (j, f) in rec.frames.iter().enumerate() {
            let m = rec.motions[j];
            let a = rec.fits[j].map_or(f64::NAN, |l| l.angle_deg());
            let head = format!(
                "{},{j},{:.5},{},{},{},{}",
                rec.rpm,
                rec.times[j],
                cell(a),
                cell(m.flowing_share),
                cell(m.rotation),
                cell(m.airborne_share)
            );
            if f.points.is_empty() {
                let _ = writeln!(csv, "{head},,,");
            }
            for (k, p) in f.points.iter().enumerate() {
                let _ = writeln!(csv, "{head},{k},{:.4},{:.4}", p.0 * 1e3, p.1 * 1e3);
            }
        }
    }
    write(&out.join("drum_interfaces.csv"), &csv)?;
    let mut reg = String::from(
        "rpm,regime,flowing_frames,flowing_share,bed_rotation,airborne_share,surface_turn,\
         surface_angle_deg,surface_angle_sd_deg,cohesive_index_mm,reported\n",
    );
    for (rec, sum) in records {
        let st = sum.stats;
        let ci = sum.cohesive_index.map_or(f64::NAN, |c| c.0 * 1e3);
        let reported = match sum.regime.why_not() {
            None => "flowing angle and cohesive index".to_string(),
            Some(why) => format!("\"not reported: {why}\""),
        };
        let _ = writeln!(
            reg,
            "{},{},{},{},{},{},{},{},{},{},{reported}",
            rec.rpm,
            sum.regime.name(),
            cell(st.flowing_frames),
            cell(st.flowing_share),
            cell(st.rotation),
            cell(st.airborne_share),
            cell(st.surface_turn),
            cell(sum.angle.0),
            cell(sum.angle.1),
            cell(ci)
        );
    }
    write(&out.join("drum_regimes.csv"), &reg)?;
    let mut o = String::from("observable,value\n");
    for (k, v) in obs {
        let _ = writeln!(o, "{k},{v}");
    }
    write(&out.join("drum_observables.csv"), &o)?;
    feedtwin_core::io::vtk::write_walls(sim, &out.join("drum_walls.vtk"))?;
    let r = 0.5e-3 * t.drum_diameter_mm;
    for (rec, sum) in records {
        speed_figure(
            t,
            s,
            r,
            rec,
            sum,
            &out.join(format!("drum_{}rpm.png", rec.rpm)),
        )?;
    }
    speeds_figure(s, r, records, &out.join("drum_speeds.png"))
}

/// A figure line before it borrows: label, (x, z) in mm, colour, stroke width.
type Owned = (String, (Vec<f64>, Vec<f64>), (u8, u8, u8), u32);

/// An interface in mm.
fn mm(f: &Interface) -> (Vec<f64>, Vec<f64>) {
    f.points.iter().map(|p| (p.0 * 1e3, p.1 * 1e3)).unzip()
}

/// The segment of `line` inside the drum of radius `r` (mm), or none.
fn chord(line: &Line, r: f64) -> Option<(Vec<f64>, Vec<f64>)> {
    let (c, u) = (line.centre, line.dir);
    let cu = c.0 * u.0 + c.1 * u.1;
    let disc = cu * cu - (c.0 * c.0 + c.1 * c.1 - r * r);
    (disc > 0.0).then(|| {
        [-cu - disc.sqrt(), -cu + disc.sqrt()]
            .iter()
            .map(|s| ((c.0 + s * u.0) * 1e3, (c.1 + s * u.1) * 1e3))
            .unzip()
    })
}

/// What a speed's label says of its surface: the flowing angle, or why there is none.
fn surface_label(sum: &SpeedSummary) -> String {
    if sum.regime.surface_valid() {
        format!(
            "{}: flowing angle {:.1} ± {:.1}°",
            sum.regime.name(),
            sum.angle.0,
            sum.angle.1
        )
    } else {
        format!("{}: no flowing angle", sum.regime.name())
    }
}

/// Up to eight of the speed's interfaces coloured in time order, and the mean fitted line
/// (black) across the drum.
fn speed_figure(
    t: &DrumTest,
    s: &Specimen,
    r: f64,
    rec: &SpeedRecord,
    sum: &SpeedSummary,
    path: &Path,
) -> crate::Result<()> {
    let n = rec.frames.len();
    let shown = n.min(8);
    let mut data: Vec<Owned> = (0..shown)
        .map(|k| {
            let j = k * n / shown;
            let tint = time_colour(k as f64 / (shown.max(2) - 1) as f64);
            let label = format!("t = {:.2} s", rec.times[j]);
            (label, mm(&rec.frames[j]), tint, 2)
        })
        .collect();
    if let Some(line) = sum.mean_line.filter(|_| sum.regime.surface_valid())
        && let Some(xz) = chord(&line, r)
    {
        let label = format!(
            "mean fit over the middle {:.0} %: {:.1}°",
            t.fit_fraction * 100.0,
            sum.angle.0
        );
        data.push((label, xz, (0, 0, 0), 3));
    }
    let lines: Vec<DrumLine> = data
        .iter()
        .map(|(label, (x, z), colour, width)| DrumLine {
            label,
            x,
            z,
            colour: *colour,
            width: *width,
        })
        .collect();
    let title = format!(
        "{} at {} rpm, {:.1} mm particles: {}",
        s.powder.name,
        rec.rpm,
        s.particles.particle_diameter_m * 1e3,
        surface_label(sum)
    );
    let plot = DrumPlot {
        title: &title,
        radius_mm: r * 1e3,
        lines: &lines,
    };
    drum_profiles(path, &plot, (900, 860))
}

/// Every speed's last interface and, where the regime has one, its mean fitted line (thin),
/// a colour per speed.
fn speeds_figure(
    s: &Specimen,
    r: f64,
    records: &[(SpeedRecord, SpeedSummary)],
    path: &Path,
) -> crate::Result<()> {
    let n = records.len();
    let mut data: Vec<Owned> = Vec::new();
    for (k, (rec, sum)) in records.iter().enumerate() {
        let colour = distinct_colour(k, n);
        if let Some(last) = rec.frames.last() {
            let label = format!("{} rpm, {}", rec.rpm, surface_label(sum));
            data.push((label, mm(last), colour, 3));
        }
        if let Some(line) = sum.mean_line.filter(|_| sum.regime.surface_valid())
            && let Some(xz) = chord(&line, r)
        {
            data.push((String::new(), xz, colour, 1));
        }
    }
    let lines: Vec<DrumLine> = data
        .iter()
        .map(|(label, (x, z), colour, width)| DrumLine {
            label,
            x,
            z,
            colour: *colour,
            width: *width,
        })
        .collect();
    let title = format!(
        "{}, {:.1} mm particles: last frame per speed",
        s.powder.name,
        s.particles.particle_diameter_m * 1e3
    );
    let plot = DrumPlot {
        title: &title,
        radius_mm: r * 1e3,
        lines: &lines,
    };
    drum_profiles(path, &plot, (900, 860))
}
