//! What a scenario writes besides its results: VTK snapshots of particles and walls, bed
//! views at the same moments, and its time-series plots, each as [`Outputs`] asks.

use super::observe::Sample;
use super::scenario::Scenario;
use crate::results::files;
use feedtwin_core::Simulation;
use feedtwin_geometry::Assembly;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What to write besides the always-written CSV and JSON results (a study's `[outputs]`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Outputs {
    /// PNG plots per scenario and per study.
    #[serde(default = "yes")]
    pub plots: bool,
    /// VTK snapshots of particles and walls.
    #[serde(default = "yes")]
    pub vtk: bool,
}

fn yes() -> bool {
    true
}

impl Default for Outputs {
    fn default() -> Self {
        Self {
            plots: true,
            vtk: true,
        }
    }
}

/// The snapshot `stem` of scenario `s` in `dir`, `t` s after the screws started: VTK files of
/// the particles and walls and a bed view, as `outputs` asks.
pub(crate) fn snapshot(
    s: &Scenario,
    asm: &Assembly,
    sim: &Simulation,
    dir: &Path,
    outputs: Outputs,
    stem: &str,
    t: f64,
) -> crate::Result<()> {
    if outputs.vtk {
        write_vtk(sim, &dir.join(files::VTK_DIR), stem)?;
    }
    if outputs.plots {
        bed_png(s, asm, sim, &dir.join(files::bed_png(stem)), t)?;
    }
    Ok(())
}

fn write_vtk(sim: &Simulation, dir: &Path, stem: &str) -> crate::Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| crate::Error::io(dir, e))?;
    let p = dir.join(files::particles_vtk(stem));
    feedtwin_core::io::vtk::write_particles(sim, &p).map_err(|e| crate::Error::io(&p, e))?;
    let w = dir.join(files::walls_vtk(stem));
    feedtwin_core::io::vtk::write_walls(sim, &w).map_err(|e| crate::Error::io(&w, e))
}

/// Front and side views of the bed coloured by band, at `t` s after the screws started.
fn bed_png(
    s: &Scenario,
    asm: &Assembly,
    sim: &Simulation,
    path: &Path,
    t: f64,
) -> crate::Result<()> {
    let p = sim.particles();
    let rows: Vec<usize> = (0..p.len()).filter(|&i| p.alive[i] != 0).collect();
    let x: Vec<[f64; 3]> = rows.iter().map(|&i| p.x[i]).collect();
    let radius: Vec<f64> = rows.iter().map(|&i| p.radius[i]).collect();
    let band: Vec<u32> = rows.iter().map(|&i| p.tag[i]).collect();
    // The machine's lower part, where the bed is: up to twice the bed's top.
    let top = x.iter().map(|v| v[2]).fold(asm.domain.min[2], f64::max);
    let (lo, mut hi) = (asm.domain.min, asm.domain.max);
    hi[2] = (top + 0.5 * (top - lo[2])).min(hi[2]);
    let title = format!(
        "{}, {} rpm, ratio {}: t = {t:.2} s",
        s.powder.name, s.screw_rpm, s.ratio
    );
    crate::plot::bed_views(
        path,
        &crate::plot::BedViews {
            title: &title,
            x: &x,
            radius: &radius,
            band: &band,
            bands: s.fidelity.bands,
            bounds: (lo, hi),
        },
        (1400, 650),
    )
    .map_err(|e| crate::Error::io(path, e))
}

/// Times (s) at which an agitator blade passes a fixed direction: the angle crosses a multiple
/// of 2π / blades.
fn blade_passages(samples: &[Sample], blades: f64) -> Vec<f64> {
    let step = std::f64::consts::TAU / blades;
    let mut out = Vec::new();
    for w in samples.windows(2) {
        let (a, b) = (
            w[0].agitator_angle_rad.abs() / step,
            w[1].agitator_angle_rad.abs() / step,
        );
        if a.is_finite() && b.is_finite() && b.floor() > a.floor() {
            // Linear interpolation inside the sample interval.
            let frac = (b.floor() - a) / (b - a);
            out.push(w[0].time_s + frac * (w[1].time_s - w[0].time_s));
        }
    }
    out
}

/// The mass flow against time, with the passages of the machine's agitator blades, and the
/// feed factor against the fill level.
pub(crate) fn scenario_plots(
    s: &Scenario,
    asm: &Assembly,
    dir: &Path,
    samples: &[Sample],
) -> crate::Result<()> {
    let t: Vec<f64> = samples.iter().map(|x| x.time_s).collect();
    let flow: Vec<f64> = samples.iter().map(|x| x.mass_flow_kg_h).collect();
    let title = format!("{}, {} rpm, ratio {}", s.powder.name, s.screw_rpm, s.ratio);
    let markers = crate::machines::agitator_blades(asm)
        .map_or_else(Vec::new, |b| blade_passages(samples, f64::from(b)));
    let p = dir.join(files::MASS_FLOW_PNG);
    crate::plot::time_series(
        &p,
        &crate::plot::TimeSeriesPlot {
            title: &title,
            flow: crate::plot::Series {
                label: "mass flow (Eq. 1)",
                x: &t,
                y: &flow,
            },
            overlay: None,
            markers: &markers,
            marker_label: "agitator blade passage",
        },
        (1200, 600),
    )
    .map_err(|e| crate::Error::io(&p, e))?;
    let fill: Vec<f64> = samples.iter().map(|x| x.fill_pct).collect();
    let ff: Vec<f64> = samples.iter().map(|x| x.feed_factor_g_rev).collect();
    let p = dir.join(files::FEED_FACTOR_PNG);
    crate::plot::feed_factor(
        &p,
        &crate::plot::FeedFactorPlot {
            title: &title,
            series: &[crate::plot::Series {
                label: "feed factor (Eq. 3)",
                x: &fill,
                y: &ff,
            }],
        },
        (1000, 600),
    )
    .map_err(|e| crate::Error::io(&p, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blade_passages_follow_the_blade_count() {
        // The agitator turns once a second, sampled every 0.01 s for a little over a turn.
        let samples: Vec<Sample> = (0..=105)
            .map(|k| Sample {
                time_s: 0.01 * k as f64,
                agitator_angle_rad: std::f64::consts::TAU * 0.01 * k as f64,
                ..Default::default()
            })
            .collect();
        assert_eq!(blade_passages(&samples, 4.0).len(), 4);
        assert_eq!(blade_passages(&samples, 6.0).len(), 6);
    }
}
