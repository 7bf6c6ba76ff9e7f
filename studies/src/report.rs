//! Study-level outputs: the summary table (`summary.csv`) and the report (`report.md`), written
//! atomically once every scenario has ended.

use crate::analysis::{
    Components, FactorEffects, Grid, OperatingWindow, PlsOptions, ResponseSurface, TERM_NAMES,
    factor_p_values, favourable_window, predict_grids,
};
use crate::plot::{ContourMap, contour_maps};
use crate::results::{SummaryFile, files};
use crate::study::Study;
use std::path::Path;

/// Columns of `summary.csv` after the factors, with their units in the names.
pub const COLUMNS: &[&str] = &[
    "mean_flow_kg_h",
    "sd_flow_kg_h",
    "feed_factor_medium_g_rev",
    "feed_factor_low_g_rev",
    "dominant_freq_hz",
    "dominant_amplitude_kg_h",
    "blade_freq_hz",
    "bypass_top_share",
    "stagnant_left",
    "stagnant_right",
    "back_front_drawdown",
    "force_left_n",
    "force_right_n",
    "force_diff_rel",
    "mass_in_kg",
    "mass_out_kg",
    "particles",
    "wall_seconds",
    "particle_steps_per_s",
    "feed_particle_steps_per_s",
    "threads",
];

fn values(s: &crate::results::ScenarioSummary) -> Vec<f64> {
    vec![
        s.mean_flow_kg_h,
        s.sd_flow_kg_h,
        s.feed_factor_medium_g_rev,
        s.feed_factor_low_g_rev,
        s.dominant_freq_hz,
        s.dominant_amplitude_kg_h,
        s.blade_freq_hz,
        s.bypass_top_share,
        s.stagnant_left,
        s.stagnant_right,
        s.back_front_drawdown,
        s.force_left_n,
        s.force_right_n,
        s.force_diff_rel,
        s.mass_in_kg,
        s.mass_out_kg,
        s.particles as f64,
        s.wall_seconds,
        s.particle_steps_per_s,
        s.feed_particle_steps_per_s,
        s.threads as f64,
    ]
}

fn io(path: &Path, e: impl std::fmt::Display) -> crate::Error {
    crate::Error::io(path, e)
}

/// Writes `summary.csv` and `report.md` for the finished scenarios (`None` = not finished);
/// returns the paths written.
pub fn write_study(
    study: &Study,
    out: &Path,
    results: &[Option<SummaryFile>],
) -> crate::Result<Vec<String>> {
    let mut csv = String::from("scenario,material,screw_rpm,ratio,fill_pct,seed");
    for c in COLUMNS {
        csv.push(',');
        csv.push_str(c);
    }
    csv.push('\n');
    for r in results.iter().flatten() {
        let s = &r.scenario;
        csv.push_str(&format!(
            "{},{},{},{},{},{}",
            s.name, s.powder.name, s.screw_rpm, s.ratio, s.fidelity.fill_pct, s.seed
        ));
        for v in values(&r.summary) {
            csv.push_str(&format!(",{v}"));
        }
        csv.push('\n');
    }
    let p_csv = out.join(files::SUMMARY_CSV);
    feedtwin_core::io::atomic::write_atomic(&p_csv, csv.as_bytes()).map_err(|e| io(&p_csv, e))?;

    let done = results.iter().flatten().count();
    let mut md = format!(
        "# {}\n\n{}\n\nSource: `{}`. Fidelity `{}`: {:.1} mm particles, dt {:.1e} s, fill {} %, \
         {} s of feeding. {done} of {} scenarios finished.\n\n",
        study.name,
        study.description,
        study.source,
        study.fidelity.name,
        study.fidelity.particle_diameter_m * 1e3,
        study.fidelity.dt_s,
        study.fidelity.fill_pct,
        study.fidelity.feed_s,
        results.len()
    );
    md.push_str("| scenario | material | screw rpm | ratio | fill % | mean kg/h | sd kg/h | FF medium g/rev | FF low g/rev | f dom Hz | f blade Hz | L/R force diff |\n");
    md.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in results.iter().flatten() {
        let (s, m) = (&r.scenario, &r.summary);
        md.push_str(&format!(
            "| {} | {} | {} | {} | {} | {:.2} | {:.2} | {:.3} | {:.3} | {:.2} | {:.2} | {:+.1} % |\n",
            s.name,
            s.powder.name,
            s.screw_rpm,
            s.ratio,
            s.fidelity.fill_pct,
            m.mean_flow_kg_h,
            m.sd_flow_kg_h,
            m.feed_factor_medium_g_rev,
            m.feed_factor_low_g_rev,
            m.dominant_freq_hz,
            m.blade_freq_hz,
            100.0 * m.force_diff_rel
        ));
    }
    let mut outputs = Vec::new();
    md.push_str("\n## Response surfaces and operating windows\n\n");
    md.push_str(&format!(
        "PLS (NIPALS) of mean and sd of mass flow on screw speed and ratio with interaction and \
         quadratic terms, per material; the window asks {}-{} kg/h with sd at most {} kg/h.\n\n",
        study.requirements.flow_min_kg_h,
        study.requirements.flow_max_kg_h,
        study.requirements.sd_max_kg_h
    ));
    for label in study.groups() {
        let rows: Vec<&SummaryFile> = results
            .iter()
            .flatten()
            .filter(|r| study.group_of(&r.scenario) == label)
            .collect();
        match analyse(study, &rows) {
            Ok(a) => {
                md.push_str(&a.markdown(&label));
                if study.outputs.plots {
                    let png = files::contour_png(&label);
                    a.plot(&label, &out.join(&png))?;
                    md.push_str(&format!("![{label}: mean and sd of mass flow]({png})\n\n"));
                    outputs.push(out.join(&png).display().to_string());
                }
                let p = out.join(files::analysis_json(&label));
                let json = serde_json::to_string_pretty(&a.json(&label)).map_err(|e| io(&p, e))?;
                feedtwin_core::io::atomic::write_atomic(&p, json.as_bytes())
                    .map_err(|e| io(&p, e))?;
                outputs.push(p.display().to_string());
            }
            Err(e) => md.push_str(&format!("### {label}\n\nNo response surface: {e}\n\n")),
        }
    }
    let p_md = out.join(files::REPORT);
    feedtwin_core::io::atomic::write_atomic(&p_md, md.as_bytes()).map_err(|e| io(&p_md, e))?;
    outputs.insert(0, p_md.display().to_string());
    outputs.insert(0, p_csv.display().to_string());
    Ok(outputs)
}

/// The analysis of one material's scenarios.
pub struct MaterialAnalysis {
    /// Design points (screw rpm, ratio) and their mean and sd (kg/h).
    pub points: Vec<(f64, f64, f64, f64)>,
    /// The fitted surface (responses: mean, sd).
    pub surface: ResponseSurface,
    /// Factor p-values for mean and sd, when the design leaves residual degrees of freedom.
    pub effects: [Option<FactorEffects>; 2],
    /// Predicted grids of mean and sd.
    pub grids: [Grid; 2],
    /// The favourable window.
    pub window: OperatingWindow,
}

/// Fits the response surfaces of one material's scenarios and finds its window.
pub fn analyse(study: &Study, rows: &[&SummaryFile]) -> crate::Result<MaterialAnalysis> {
    let pts: Vec<(f64, f64, f64, f64)> = rows
        .iter()
        .map(|r| {
            (
                r.scenario.screw_rpm,
                r.scenario.ratio,
                r.summary.mean_flow_kg_h,
                r.summary.sd_flow_kg_h,
            )
        })
        .filter(|p| p.2.is_finite() && p.3.is_finite())
        .collect();
    let mut distinct: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.1)).collect();
    distinct.sort_by(|a, b| a.partial_cmp(b).expect("finite factors"));
    distinct.dedup();
    if distinct.len() < 3 {
        return Err(crate::Error::TooFewPoints {
            what: "a response surface over the distinct operating points that finished",
            needed: 3,
            found: distinct.len(),
        });
    }
    let col = |k: usize| -> Vec<f64> { pts.iter().map(|p| [p.0, p.1, p.2, p.3][k]).collect() };
    let (speed, ratio, mean, sd) = (col(0), col(1), col(2), col(3));
    let surface = ResponseSurface::fit(
        &speed,
        &ratio,
        &[&mean, &sd],
        Components::default(),
        &PlsOptions::default(),
    )?;
    let effects = [
        factor_p_values(&speed, &ratio, &mean).ok(),
        factor_p_values(&speed, &ratio, &sd).ok(),
    ];
    let lo_hi = |v: &[f64]| {
        let lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        (lo, hi)
    };
    let g = predict_grids(&surface, lo_hi(&speed), lo_hi(&ratio), 61, 65);
    let grids = [g[0].clone(), g[1].clone()];
    let window = favourable_window(&grids[0], &grids[1], &study.requirements)?;
    Ok(MaterialAnalysis {
        points: pts,
        surface,
        effects,
        grids,
        window,
    })
}

impl MaterialAnalysis {
    fn markdown(&self, material: &str) -> String {
        let mut md = format!("### {material}\n\n");
        for (j, name) in ["mean", "sd"].iter().enumerate() {
            let c = self.surface.coefficients(j);
            let terms: Vec<String> = TERM_NAMES
                .iter()
                .zip(c)
                .map(|(t, v)| format!("{v:+.4e}·{t}"))
                .collect();
            md.push_str(&format!(
                "- {name} (kg/h) = {:.4} {}",
                self.surface.intercept(j),
                terms.join(" ")
            ));
            match &self.effects[j] {
                Some(e) => md.push_str(&format!(
                    "; p(screw speed) = {:.3}, p(ratio) = {:.3}\n",
                    e.speed_p, e.ratio_p
                )),
                None => md.push_str("; p-values need more points than the 6 terms\n"),
            }
        }
        // Q² ≤ 0: leaving a point out, the surface predicts it no better than the mean of
        // the others, so the contours and the window are noise (a flat or erratic response).
        if let Some(&best) = self.surface.q2().iter().max_by(|a, b| a.total_cmp(b))
            && best <= 0.0
        {
            md.push_str(&format!(
                "- **no predictive surface**: the best leave-one-out Q² is {best:.2} (≤ 0), so \
                 the surface predicts a left-out scenario no better than their mean; read the \
                 contours and the window below as noise\n"
            ));
        }
        md.push_str(&format!(
            "- components: {}; leave-one-out Q² by component: {}\n\n```\n{}```\n\n",
            self.surface.pls().n_components(),
            self.surface
                .q2()
                .iter()
                .map(|q| format!("{q:.3}"))
                .collect::<Vec<_>>()
                .join(", "),
            self.window.describe()
        ));
        md
    }

    /// Mean and sd contour maps side by side, the window shaded, the design points marked.
    fn plot(&self, material: &str, path: &Path) -> crate::Result<()> {
        let design: Vec<(f64, f64)> = self.points.iter().map(|p| (p.0, p.1)).collect();
        let t_mean = format!("{material}: mean mass flow");
        let t_sd = format!("{material}: sd of mass flow");
        let maps = [
            ContourMap {
                title: &t_mean,
                grid: &self.grids[0],
                value_label: "mean mass flow (kg/h)",
                x_label: "screw speed (rpm)",
                y_label: "screw:agitator ratio (-)",
                levels: 8,
                window: Some(&self.window.mask),
                design: &design,
            },
            ContourMap {
                title: &t_sd,
                grid: &self.grids[1],
                value_label: "sd of mass flow (kg/h)",
                x_label: "screw speed (rpm)",
                y_label: "screw:agitator ratio (-)",
                levels: 8,
                window: Some(&self.window.mask),
                design: &design,
            },
        ];
        contour_maps(path, &maps, (1600, 650)).map_err(|e| io(path, e))
    }

    fn json(&self, material: &str) -> serde_json::Value {
        let coef = |j: usize| {
            serde_json::json!({
                "intercept": self.surface.intercept(j),
                "terms": TERM_NAMES,
                "coefficients": self.surface.coefficients(j),
            })
        };
        let eff = |j: usize| {
            self.effects[j]
                .as_ref()
                .map(|e| serde_json::json!({"screw_speed_p": e.speed_p, "ratio_p": e.ratio_p}))
        };
        serde_json::json!({
            "material": material,
            "points": self.points.iter().map(|p| serde_json::json!({
                "screw_rpm": p.0, "ratio": p.1, "mean_flow_kg_h": p.2, "sd_flow_kg_h": p.3
            })).collect::<Vec<_>>(),
            "components": self.surface.pls().n_components(),
            "mean": coef(0),
            "sd": coef(1),
            "mean_effects": eff(0),
            "sd_effects": eff(1),
            "window": {
                "empty": self.window.is_empty(),
                "ranges": self.window.ranges.iter().filter(|(_, r)| !r.is_empty())
                    .map(|(s, r)| serde_json::json!({"screw_rpm": s, "ratio_ranges": r}))
                    .collect::<Vec<_>>(),
                "nearest": self.window.nearest.iter().map(|p| serde_json::json!({
                    "screw_rpm": p.speed, "ratio": p.ratio, "mean_flow_kg_h": p.mean,
                    "sd_flow_kg_h": p.sd, "violation_kg_h": p.violation
                })).collect::<Vec<_>>(),
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::results::ScenarioSummary;

    /// The nine free-powder scenarios of the seed's design with mean flow `f(rpm, ratio)`.
    fn rows(f: impl Fn(f64, f64) -> f64) -> (Study, Vec<SummaryFile>) {
        let study = crate::study::parse_study(
            include_str!("../../examples/full-factorial.toml"),
            "full-factorial.toml",
        )
        .unwrap();
        let rows = study
            .scenarios(1)
            .into_iter()
            .filter(|s| s.powder.name == "free")
            .map(|s| {
                let q = f(s.screw_rpm, s.ratio);
                SummaryFile {
                    summary: ScenarioSummary {
                        mean_flow_kg_h: q,
                        sd_flow_kg_h: 0.1 * q,
                        ..Default::default()
                    },
                    scenario: s,
                    balance: Default::default(),
                    settling: Default::default(),
                    engine: String::new(),
                }
            })
            .collect();
        (study, rows)
    }

    #[test]
    fn a_surface_that_predicts_nothing_is_called_noise() {
        // A smooth response: predictive, no warning.
        let (study, r) = rows(|rpm, ratio| 0.2 * rpm - 0.05 * ratio);
        let a = analyse(&study, &r.iter().collect::<Vec<_>>()).unwrap();
        assert!(
            a.surface.q2().iter().any(|&q| q > 0.9),
            "{:?}",
            a.surface.q2()
        );
        assert!(!a.markdown("free").contains("no predictive surface"));
        // Scatter with no relation to the factors: leave-one-out Q² ≤ 0 and the warning.
        let mut rng = crate::synthesize::Rng::new(3);
        let noise: Vec<f64> = (0..9).map(|_| 1.0 + rng.uniform()).collect();
        let (study, r) = rows(|rpm, ratio| {
            let i = [96.0, 170.0, 243.0].iter().position(|&x| x == rpm).unwrap();
            let j = [3.0, 15.0, 35.0].iter().position(|&x| x == ratio).unwrap();
            noise[3 * i + j]
        });
        let a = analyse(&study, &r.iter().collect::<Vec<_>>()).unwrap();
        assert!(
            a.surface.q2().iter().all(|&q| q <= 0.0),
            "{:?}",
            a.surface.q2()
        );
        assert!(a.markdown("free").contains("no predictive surface"));
    }
}
