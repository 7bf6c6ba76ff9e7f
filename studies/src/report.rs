//! Study-level outputs: the summary table (`summary.csv`, one row per scenario), the design
//! points (`points.csv`, [`crate::points`]) and the report (`report.md`), written atomically
//! once every scenario has ended. The response surfaces are fitted to the design points'
//! replicate means; the factor p-values and the lack-of-fit test use every run.

use crate::analysis::{
    Components, FactorEffects, Grid, LackOfFit, NoTest, OperatingWindow, PlsOptions,
    ResponseSurface, TERM_NAMES, factor_p_values, favourable_window, predict_grids,
    quadratic_lack_of_fit,
};
use crate::plot::{ContourMap, contour_maps};
use crate::results::{SummaryFile, files};
use crate::study::Study;
use std::path::Path;

/// Columns of `summary.csv` after the observables ([`crate::points::METRICS`]): the run's
/// mass balance and cost.
const COSTS: [&str; 7] = [
    "mass_in_kg",
    "mass_out_kg",
    "particles",
    "wall_seconds",
    "particle_steps_per_s",
    "feed_particle_steps_per_s",
    "threads",
];

/// Columns of `summary.csv` after the factors, with their units in the names.
pub fn columns() -> impl Iterator<Item = &'static str> {
    crate::points::METRICS.into_iter().chain(COSTS)
}

/// The values of [`columns`] in one scenario's summary.
fn values(s: &crate::results::ScenarioSummary) -> Vec<f64> {
    let mut v = crate::points::metric_values(s).to_vec();
    v.extend([
        s.mass_in_kg,
        s.mass_out_kg,
        s.particles as f64,
        s.wall_seconds,
        s.particle_steps_per_s,
        s.feed_particle_steps_per_s,
        s.threads as f64,
    ]);
    v
}

fn io(path: &Path, e: impl std::fmt::Display) -> crate::Error {
    crate::Error::io(path, e)
}

/// Writes `summary.csv`, `points.csv` and `report.md` for the finished scenarios (`None` = not
/// finished); returns the paths written.
pub fn write_study(
    study: &Study,
    out: &Path,
    results: &[Option<SummaryFile>],
) -> crate::Result<Vec<String>> {
    let mut csv = String::from("scenario,material,screw_rpm,ratio,fill_pct,seed");
    for c in columns() {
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
    let points = crate::points::summarize(study, results);
    let p_points = crate::points::write_csv(out, &points)?;

    let done = results.iter().flatten().count();
    let mut md = format!(
        "# {}\n\n{}\n\nSource: `{}`. Fidelity `{}`: {:.1} mm particles, dt {:.1e} s, fill {} %, \
         {} s of feeding, {} replicate{} per point. {done} of {} scenarios finished.\n\n",
        study.name,
        study.description,
        study.source,
        study.fidelity.name,
        study.fidelity.particle_diameter_m * 1e3,
        study.fidelity.dt_s,
        study.fidelity.fill_pct,
        study.fidelity.feed_s,
        study.replicates(),
        if study.replicates() == 1 { "" } else { "s" },
        results.len()
    );
    md.push_str(&crate::points::markdown(&points, &study.requirements));
    md.push_str("## Scenarios\n\n");
    md.push_str("| scenario | seed | material | screw rpm | ratio | fill % | mean kg/h | sd kg/h | FF medium g/rev | FF low g/rev | f dom Hz | f blade Hz | L/R force diff |\n");
    md.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in results.iter().flatten() {
        let (s, m) = (&r.scenario, &r.summary);
        md.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {:.2} | {:.2} | {:.3} | {:.3} | {:.2} | {:.2} | {:+.1} % |\n",
            s.name,
            s.seed,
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
            100.0 * m.force_diff_rel()
        ));
    }
    let mut outputs = Vec::new();
    md.push_str("\n## Response surfaces and operating windows\n\n");
    md.push_str(&format!(
        "PLS (NIPALS) of mean and sd of mass flow on screw speed and ratio with interaction and \
         quadratic terms, per material, fitted to the design points' replicate means; the \
         factor p-values (OLS on the same terms) and the lack-of-fit test of the quadratic \
         model (Montgomery, Design and Analysis of Experiments, ch. 10) use every run. The \
         window asks {}-{} kg/h with sd at most {} kg/h.\n\n",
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
    outputs.insert(0, p_points.display().to_string());
    outputs.insert(0, p_csv.display().to_string());
    Ok(outputs)
}

/// The analysis of one material's scenarios.
pub struct MaterialAnalysis {
    /// Design points (screw rpm, ratio) and the means over their replicates of the mean and
    /// sd of mass flow (kg/h), in ascending (rpm, ratio).
    pub points: Vec<(f64, f64, f64, f64)>,
    /// Replicates behind each of `points`.
    pub replicates: Vec<usize>,
    /// The lack-of-fit test of the quadratic model for mean and sd, or why there is none.
    pub lack_of_fit: [Result<LackOfFit, NoTest>; 2],
    /// The fitted surface (responses: mean, sd).
    pub surface: ResponseSurface,
    /// Factor p-values for mean and sd, when the design leaves residual degrees of freedom.
    pub effects: [Option<FactorEffects>; 2],
    /// Predicted grids of mean and sd.
    pub grids: [Grid; 2],
    /// The favourable window.
    pub window: OperatingWindow,
}

/// Fits the response surfaces of one material's scenarios and finds its window: the surfaces
/// on the replicate means of the design points, the factor p-values and the lack-of-fit test
/// on every run.
pub fn analyse(study: &Study, rows: &[&SummaryFile]) -> crate::Result<MaterialAnalysis> {
    let runs: Vec<(f64, f64, f64, f64)> = rows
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
    let mut distinct: Vec<(f64, f64)> = runs.iter().map(|p| (p.0, p.1)).collect();
    distinct.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    distinct.dedup();
    if distinct.len() < 3 {
        return Err(crate::Error::TooFewPoints {
            what: "a response surface over the distinct operating points that finished",
            needed: 3,
            found: distinct.len(),
        });
    }
    // Sums in the rows' order, which is the study's: the means do not depend on the threads.
    let mut pts: Vec<(f64, f64, f64, f64)> =
        distinct.iter().map(|d| (d.0, d.1, 0.0, 0.0)).collect();
    let mut replicates = vec![0usize; pts.len()];
    for r in &runs {
        let k = distinct
            .iter()
            .position(|d| *d == (r.0, r.1))
            .expect("every run is a point");
        pts[k].2 += r.2;
        pts[k].3 += r.3;
        replicates[k] += 1;
    }
    for (p, &n) in pts.iter_mut().zip(&replicates) {
        p.2 /= n as f64;
        p.3 /= n as f64;
    }
    let col = |v: &[(f64, f64, f64, f64)], k: usize| -> Vec<f64> {
        v.iter().map(|p| [p.0, p.1, p.2, p.3][k]).collect()
    };
    let (speed, ratio, mean, sd) = (col(&pts, 0), col(&pts, 1), col(&pts, 2), col(&pts, 3));
    let surface = ResponseSurface::fit(
        &speed,
        &ratio,
        &[&mean, &sd],
        Components::default(),
        &PlsOptions::default(),
    )?;
    let (run_speed, run_ratio) = (col(&runs, 0), col(&runs, 1));
    let (run_mean, run_sd) = (col(&runs, 2), col(&runs, 3));
    let effects = [
        factor_p_values(&run_speed, &run_ratio, &run_mean).ok(),
        factor_p_values(&run_speed, &run_ratio, &run_sd).ok(),
    ];
    let lack_of_fit = [
        quadratic_lack_of_fit(&run_speed, &run_ratio, &run_mean),
        quadratic_lack_of_fit(&run_speed, &run_ratio, &run_sd),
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
        replicates,
        lack_of_fit,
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
        for (j, name) in ["mean", "sd"].iter().enumerate() {
            match &self.lack_of_fit[j] {
                Ok(t) => md.push_str(&format!(
                    "- lack of fit of the quadratic model for the {name}: F({}, {}) = {:.3}, \
                     p = {:.3}{}; pure error sd {:.3} kg/h ({} dof)\n",
                    t.dof_lack_of_fit,
                    t.dof_pure_error,
                    t.f,
                    t.p_value,
                    if t.p_value < 0.05 {
                        " (the model misses a systematic part of the response)"
                    } else {
                        ""
                    },
                    t.pure_error_sd(),
                    t.dof_pure_error
                )),
                Err(e) => md.push_str(&format!(
                    "- lack of fit for the {name}: not computed, {e}\n"
                )),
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
        let lof = |j: usize| match &self.lack_of_fit[j] {
            Ok(t) => serde_json::json!({
                "f": t.f, "p_value": t.p_value,
                "dof_lack_of_fit": t.dof_lack_of_fit, "dof_pure_error": t.dof_pure_error,
                "ss_lack_of_fit": t.ss_lack_of_fit, "ss_pure_error": t.ss_pure_error,
            }),
            Err(e) => serde_json::json!({ "not_computed": e.to_string() }),
        };
        serde_json::json!({
            "material": material,
            "points": self.points.iter().zip(&self.replicates).map(|(p, n)| serde_json::json!({
                "screw_rpm": p.0, "ratio": p.1, "mean_flow_kg_h": p.2, "sd_flow_kg_h": p.3,
                "replicates": n
            })).collect::<Vec<_>>(),
            "mean_lack_of_fit": lof(0),
            "sd_lack_of_fit": lof(1),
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
        replicated_rows(1, |rpm, ratio, _| f(rpm, ratio))
    }

    /// The free-powder scenarios of the seed's design with `n` replicates, mean flow
    /// `f(rpm, ratio, replicate)` and sd a tenth of it.
    fn replicated_rows(n: usize, f: impl Fn(f64, f64, usize) -> f64) -> (Study, Vec<SummaryFile>) {
        let text = include_str!("../../examples/full-factorial.toml")
            .replace("seeds = [1]", &format!("replicates = {n}"));
        let study = crate::study::parse_study(&text, "full-factorial.toml").unwrap();
        let rows = study
            .scenarios(1)
            .into_iter()
            .filter(|s| s.powder.name == "free")
            .map(|s| {
                let q = f(s.screw_rpm, s.ratio, s.seed as usize - 1);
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
    fn replicates_are_averaged_for_the_surface_and_give_a_lack_of_fit_test() {
        // A plane in the factors with replicate offsets +0.5, 0, -0.5: the point means lie on
        // the plane, which the quadratic model holds, so there is no lack of fit; pure error
        // 9 × 0.5 / 18 dof, sd 0.5.
        let plane = |rpm: f64, ratio: f64| 0.1 * rpm + 0.2 * ratio;
        let (study, r) =
            replicated_rows(3, |rpm, ratio, k| plane(rpm, ratio) + [0.5, 0.0, -0.5][k]);
        let a = analyse(&study, &r.iter().collect::<Vec<_>>()).unwrap();
        assert_eq!(a.points.len(), 9);
        assert_eq!(a.replicates, vec![3; 9]);
        for p in &a.points {
            assert!((p.2 - plane(p.0, p.1)).abs() < 1e-12, "{p:?}");
        }
        let t = a.lack_of_fit[0].as_ref().unwrap();
        assert_eq!((t.dof_lack_of_fit, t.dof_pure_error), (3, 18));
        assert!((t.pure_error_sd() - 0.5).abs() < 1e-9, "{t:?}");
        assert!(t.ss_lack_of_fit < 1e-9 && t.p_value > 0.99, "{t:?}");
        let md = a.markdown("free");
        assert!(
            md.contains("lack of fit of the quadratic model for the mean: F(3, 18)"),
            "{md}"
        );
        assert!(!md.contains("misses a systematic part"), "{md}");
        // One replicate: the test is not computed, and the report says why.
        let (study, r) = rows(plane);
        let a = analyse(&study, &r.iter().collect::<Vec<_>>()).unwrap();
        assert!(
            a.markdown("free")
                .contains("lack of fit for the mean: not computed, no replicates")
        );
    }

    #[test]
    fn the_study_files_hold_the_points_and_the_scenarios_seeds() {
        let (mut study, r) = replicated_rows(2, |rpm, ratio, k| 0.1 * rpm + ratio + k as f64);
        study.outputs.plots = false;
        let dir = std::env::temp_dir().join(format!("feedtwin-report-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut results: Vec<Option<SummaryFile>> = vec![None; study.scenarios(1).len()];
        let names: Vec<String> = study.scenarios(1).into_iter().map(|s| s.name).collect();
        for f in r {
            let i = names.iter().position(|n| *n == f.scenario.name).unwrap();
            results[i] = Some(f);
        }
        let written = write_study(&study, &dir, &results).unwrap();
        assert!(
            written.iter().any(|w| w.ends_with("points.csv")),
            "{written:?}"
        );
        let points = std::fs::read_to_string(dir.join("points.csv")).unwrap();
        // Nine free points of two replicates (the other materials did not finish).
        assert_eq!(points.lines().count(), 10, "{points}");
        assert!(points.contains("s96_r3_free,free,96,3,"), "{points}");
        let summary = std::fs::read_to_string(dir.join("summary.csv")).unwrap();
        assert!(summary.lines().next().unwrap().contains(",seed,"));
        assert!(
            summary.contains("s96_r3_free_rep1,free,96,3,10,2,"),
            "{summary}"
        );
        let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
        // 9.6 + 3 + {0, 1}: mean 13.1, half-width t_{0.975,1} × 0.5 = 6.353.
        assert!(md.contains("| 13.10 ± 6.35 |"), "{md}");
        assert!(md.contains("2 replicates per point"), "{md}");
        let _ = std::fs::remove_dir_all(&dir);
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
