//! Design points of a study: the replicates of each point (its scenarios, which differ only in
//! the seed) gathered into the mean, sample sd and confidence interval of the mean of every
//! observable a scenario's summary holds ([`MeanInterval`]), written as `points.csv` and as the
//! per-point table of `report.md`, and each point judged against the favourable window
//! ([`Requirements::judge`]).

use crate::analysis::{CONFIDENCE, MeanInterval, Requirements, Verdict};
use crate::results::{ScenarioSummary, SummaryFile, files};
use crate::study::{Study, point_name};
use std::path::{Path, PathBuf};

/// The observables gathered per design point, as named in `summary.csv`.
pub const METRICS: [&str; 18] = [
    "mean_flow_kg_h",
    "sd_flow_kg_h",
    "late_flow_kg_h",
    "flow_rise",
    "feed_factor_medium_g_rev",
    "feed_factor_low_g_rev",
    "dominant_freq_hz",
    "dominant_amplitude_kg_h",
    "blade_freq_hz",
    "bypass_top_share",
    "stagnant_left",
    "stagnant_right",
    "back_front_drawdown",
    "back_drawdown",
    "front_drawdown",
    "force_left_n",
    "force_right_n",
    "force_diff_rel",
];

/// The values of [`METRICS`] in one scenario's summary.
pub fn metric_values(s: &ScenarioSummary) -> [f64; 18] {
    [
        s.mean_flow_kg_h,
        s.sd_flow_kg_h,
        s.late_flow_kg_h,
        s.flow_rise,
        s.feed_factor_medium_g_rev,
        s.feed_factor_low_g_rev,
        s.dominant_freq_hz,
        s.dominant_amplitude_kg_h,
        s.blade_freq_hz,
        s.bypass_top_share,
        s.stagnant_left,
        s.stagnant_right,
        s.back_front_drawdown,
        s.back_drawdown,
        s.front_drawdown,
        s.force_left_n,
        s.force_right_n,
        s.force_diff_rel(),
    ]
}

/// The estimate of every metric of [`METRICS`] over the replicates' summaries, in that order.
pub fn estimates(replicates: &[&ScenarioSummary]) -> Vec<MeanInterval> {
    let values: Vec<[f64; 18]> = replicates.iter().map(|s| metric_values(s)).collect();
    (0..METRICS.len())
        .map(|k| MeanInterval::of(&values.iter().map(|v| v[k]).collect::<Vec<_>>()))
        .collect()
}

/// One design point's replicates.
#[derive(Debug, Clone, PartialEq)]
pub struct PointSummary {
    /// The point's name: its scenarios' names without `_rep<k>`.
    pub name: String,
    /// Its response-surface group ([`Study::group_of`]).
    pub group: String,
    /// Material.
    pub material: String,
    /// Screw speed (rpm).
    pub screw_rpm: f64,
    /// Screw:agitator ratio.
    pub ratio: f64,
    /// Initial fill level (%).
    pub fill_pct: f64,
    /// Replicates the study asks for.
    pub replicates: usize,
    /// The seeds of the finished replicates, in the study's order.
    pub seeds: Vec<u64>,
    /// Per metric of [`METRICS`], its estimate over the finished replicates.
    pub metrics: Vec<MeanInterval>,
}

impl PointSummary {
    /// Its name, material, screw speed, ratio, fill level and seeds (space-separated), as
    /// text, in the order of `points.csv` and the report's table.
    fn factors(&self) -> [String; 6] {
        let seeds: Vec<String> = self.seeds.iter().map(u64::to_string).collect();
        [
            self.name.clone(),
            self.material.clone(),
            self.screw_rpm.to_string(),
            self.ratio.to_string(),
            self.fill_pct.to_string(),
            seeds.join(" "),
        ]
    }

    /// The estimate of metric `name` of [`METRICS`].
    pub fn metric(&self, name: &str) -> MeanInterval {
        let k = METRICS
            .iter()
            .position(|m| *m == name)
            .unwrap_or_else(|| panic!("`{name}` is one of METRICS"));
        self.metrics[k]
    }

    /// The point against the favourable window, on its mean flow and flow sd.
    pub fn verdict(&self, r: &Requirements) -> Verdict {
        r.judge(&self.metric("mean_flow_kg_h"), &self.metric("sd_flow_kg_h"))
    }
}

/// The design points of `study` with at least one finished replicate, in the order of the
/// design; `results` are the scenarios' results in the study's order (`None` = not finished).
/// Points with equal factors are one point.
pub fn summarize(study: &Study, results: &[Option<SummaryFile>]) -> Vec<PointSummary> {
    let scenarios = study.scenarios(1);
    let np = study.points.len().max(1);
    let mut order: Vec<String> = Vec::new();
    let mut runs: Vec<Vec<&SummaryFile>> = Vec::new();
    let mut first: Vec<usize> = Vec::new();
    for (i, r) in results.iter().enumerate().take(scenarios.len()) {
        let name = point_name(&study.points[i % np]);
        let k = match order.iter().position(|n| *n == name) {
            Some(k) => k,
            None => {
                order.push(name);
                runs.push(Vec::new());
                first.push(i);
                order.len() - 1
            }
        };
        if let Some(r) = r {
            runs[k].push(r);
        }
    }
    order
        .into_iter()
        .zip(runs)
        .zip(first)
        .filter(|((_, r), _)| !r.is_empty())
        .map(|((name, r), i)| {
            let s = &scenarios[i];
            let summaries: Vec<&ScenarioSummary> = r.iter().map(|f| &f.summary).collect();
            PointSummary {
                name,
                group: study.group_of(s),
                material: s.powder.name.clone(),
                screw_rpm: s.screw_rpm,
                ratio: s.ratio,
                fill_pct: s.fidelity.fill_pct,
                replicates: study.replicates(),
                seeds: r.iter().map(|f| f.scenario.seed).collect(),
                metrics: estimates(&summaries),
            }
        })
        .collect()
}

/// A number for a CSV cell: empty when undefined.
fn cell(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

/// The text of `points.csv`: per point its factors, `n` (finished replicates), their seeds
/// (space-separated), then per metric `<metric>_mean`, `<metric>_sd`, `<metric>_lo` and
/// `<metric>_hi` (the [`CONFIDENCE`] interval of the mean), empty where undefined.
pub fn csv(points: &[PointSummary]) -> String {
    let mut t = String::from("point,material,screw_rpm,ratio,fill_pct,n,seeds");
    for m in METRICS {
        for end in ["mean", "sd", "lo", "hi"] {
            t.push_str(&format!(",{m}_{end}"));
        }
    }
    t.push('\n');
    for p in points {
        let [name, material, rpm, ratio, fill, seeds] = p.factors();
        t.push_str(&format!(
            "{name},{material},{rpm},{ratio},{fill},{},{seeds}",
            p.seeds.len()
        ));
        for e in &p.metrics {
            for v in [e.mean, e.sd, e.lo(), e.hi()] {
                t.push(',');
                t.push_str(&cell(v));
            }
        }
        t.push('\n');
    }
    t
}

/// Writes `points.csv` into `out` atomically; returns its path.
pub fn write_csv(out: &Path, points: &[PointSummary]) -> crate::Result<PathBuf> {
    let path = out.join(files::POINTS_CSV);
    feedtwin_core::io::atomic::write_atomic(&path, csv(points).as_bytes())
        .map_err(|e| crate::Error::io(&path, e))?;
    Ok(path)
}

/// `mean ± half-width` to `prec` decimals (scaled by `scale`), the mean alone when there is
/// no interval, `–` when there is no mean.
pub fn pm(e: &MeanInterval, prec: usize, scale: f64) -> String {
    if !e.mean.is_finite() {
        "–".into()
    } else if e.has_interval() {
        format!(
            "{:.prec$} ± {:.prec$}",
            e.mean * scale,
            e.half_width * scale
        )
    } else {
        format!("{:.prec$}", e.mean * scale)
    }
}

/// The per-point table of `report.md`, with each point's verdict against `r`.
pub fn markdown(points: &[PointSummary], r: &Requirements) -> String {
    let replicated = points.iter().any(|p| p.seeds.len() > 1);
    let mut md = String::from("## Design points\n\n");
    if replicated {
        md.push_str(&format!(
            "Mean over the replicates ± the half-width of the {:.0} % confidence interval of \
             the mean (Student's t with n − 1 degrees of freedom; `points.csv` has the sd \
             and the interval of every observable). A point is **in** the window when the \
             whole interval of its mean flow lies in {}-{} kg/h and its sd's interval ends \
             at most at {} kg/h, **out** when the flow interval lies wholly outside or the \
             sd's starts above the limit, and **uncertain** otherwise.\n\n",
            100.0 * CONFIDENCE,
            r.flow_min_kg_h,
            r.flow_max_kg_h,
            r.sd_max_kg_h
        ));
    } else {
        md.push_str(
            "One replicate per point: no confidence interval (`replicates = N` in [study] \
             gives one); the run's values decide whether a point is in the window.\n\n",
        );
    }
    md.push_str("| point | material | screw rpm | ratio | fill % | n | seeds | mean kg/h | sd kg/h | FF medium g/rev | FF low g/rev | f dom Hz | L/R force diff % | window |\n");
    md.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for p in points {
        let [name, material, rpm, ratio, fill, seeds] = p.factors();
        md.push_str(&format!(
            "| {name} | {material} | {rpm} | {ratio} | {fill} | {}/{} | {seeds} | {} | {} | {} | {} | {} | {} | {} |\n",
            p.seeds.len(),
            p.replicates,
            pm(&p.metric("mean_flow_kg_h"), 2, 1.0),
            pm(&p.metric("sd_flow_kg_h"), 2, 1.0),
            pm(&p.metric("feed_factor_medium_g_rev"), 3, 1.0),
            pm(&p.metric("feed_factor_low_g_rev"), 3, 1.0),
            pm(&p.metric("dominant_freq_hz"), 2, 1.0),
            pm(&p.metric("force_diff_rel"), 1, 100.0),
            p.verdict(r).label()
        ));
    }
    md.push('\n');
    md
}

/// What `studies run` prints when the last replicate of a point has ended: the mean flow
/// with its interval and the range of the replicates' mean flows.
pub fn spread(flows: &[f64]) -> String {
    let e = MeanInterval::of(flows);
    let lo = flows.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = flows.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let ci = if e.has_interval() {
        format!(
            " ± {:.2} kg/h ({:.0} % CI)",
            e.half_width,
            100.0 * CONFIDENCE
        )
    } else {
        " kg/h (no interval)".to_string()
    };
    format!(
        "mean flow {:.2}{ci} over {} replicate{}, replicates {lo:.2}-{hi:.2} kg/h",
        e.mean,
        flows.len(),
        if flows.len() == 1 { "" } else { "s" }
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::feeder::Scenario;

    fn file(s: Scenario, mean: f64, sd: f64, ff_low: f64) -> SummaryFile {
        SummaryFile {
            summary: ScenarioSummary {
                mean_flow_kg_h: mean,
                sd_flow_kg_h: sd,
                feed_factor_low_g_rev: ff_low,
                ..Default::default()
            },
            scenario: s,
            balance: Default::default(),
            settling: Default::default(),
            engine: String::new(),
        }
    }

    /// The quick study's four points with three replicates; point 0 gets the mean flows
    /// 9, 10, 14 (hand-computed below), the others 20 ± 0.
    fn replicated() -> (Study, Vec<Option<SummaryFile>>) {
        let text = crate::study::DEFAULT_STUDY.replace("seeds = [1]", "replicates = 3");
        let study = crate::study::parse_study(&text, "quick.toml").unwrap();
        let flows = [9.0, 10.0, 14.0];
        let results = study
            .scenarios(1)
            .into_iter()
            .enumerate()
            .map(|(i, s)| {
                let (point, rep) = (i % 4, i / 4);
                let q = if point == 0 { flows[rep] } else { 20.0 };
                // One replicate of point 1 never reaches the low fill level.
                let low = if point == 1 && rep == 2 {
                    f64::NAN
                } else {
                    1.0
                };
                Some(file(s, q, 1.0 + rep as f64, low))
            })
            .collect();
        (study, results)
    }

    #[test]
    fn replicates_are_gathered_per_design_point() {
        let (study, mut results) = replicated();
        let points = summarize(&study, &results);
        assert_eq!(points.len(), 4);
        let p = &points[0];
        assert_eq!(p.name, "s96_r3_poor");
        assert_eq!(
            (p.screw_rpm, p.ratio, p.seeds.clone()),
            (96.0, 3.0, vec![1, 2, 3])
        );
        // 9, 10, 14: mean 11, s² = 14 / 2 = 7, half-width t_{0.975,2} √(7/3).
        let q = p.metric("mean_flow_kg_h");
        assert_eq!((q.n, q.mean), (3, 11.0));
        assert!((q.sd - 7f64.sqrt()).abs() < 1e-12);
        assert!((q.half_width - 4.302_652_73 * (7.0f64 / 3.0).sqrt()).abs() < 1e-6);
        // sd 1, 2, 3: mean 2, sd 1.
        let s = p.metric("sd_flow_kg_h");
        assert_eq!((s.mean, s.sd), (2.0, 1.0));
        // A metric one replicate lacks is undefined at that point only.
        assert!(points[1].metric("feed_factor_low_g_rev").mean.is_nan());
        assert_eq!(points[2].metric("feed_factor_low_g_rev").mean, 1.0);
        // The CSV: a header of 7 + 14 × 4 columns, empty cells where undefined.
        let text = csv(&points);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 5);
        let head: Vec<&str> = lines[0].split(',').collect();
        assert_eq!(head.len(), 7 + 4 * METRICS.len());
        assert_eq!(
            head[7..11],
            [
                "mean_flow_kg_h_mean",
                "mean_flow_kg_h_sd",
                "mean_flow_kg_h_lo",
                "mean_flow_kg_h_hi"
            ]
        );
        let row: Vec<&str> = lines[1].split(',').collect();
        assert_eq!(
            row[..8],
            ["s96_r3_poor", "poor", "96", "3", "4", "3", "1 2 3", "11"]
        );
        let lo: f64 = row[9].parse().unwrap();
        assert!((lo - (11.0 - q.half_width)).abs() < 1e-12);
        let ff_low = 7 + 4 * METRICS
            .iter()
            .position(|m| *m == "feed_factor_low_g_rev")
            .unwrap();
        let row1: Vec<&str> = lines[2].split(',').collect();
        assert_eq!(row1[ff_low..ff_low + 4], ["", "", "", ""]);
        // A missing replicate leaves n = 2 and its seed out.
        results[4] = None;
        let p = &summarize(&study, &results)[0];
        assert_eq!(
            (p.seeds.clone(), p.metric("mean_flow_kg_h").n),
            (vec![1, 3], 2)
        );
    }

    #[test]
    fn one_replicate_writes_no_interval() {
        let study = crate::study::default_study();
        let results: Vec<Option<SummaryFile>> = study
            .scenarios(1)
            .into_iter()
            .map(|s| Some(file(s, 27.0, 1.0, 1.0)))
            .collect();
        let points = summarize(&study, &results);
        let text = csv(&points);
        let row: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
        // mean 27, then empty sd, lo and hi: never a zero-width interval.
        assert_eq!(row[7..11], ["27", "", "", ""]);
        let md = markdown(&points, &Requirements::default());
        assert!(md.contains("| 27.00 | 1.00 |"), "{md}");
        assert!(md.contains("no confidence interval"), "{md}");
        assert!(md.contains("| in |"), "{md}");
    }

    #[test]
    fn the_report_table_and_the_run_line_show_the_interval() {
        let (study, results) = replicated();
        let points = summarize(&study, &results);
        let md = markdown(&points, &Requirements::default());
        assert!(
            md.contains("| s96_r3_poor | poor | 96 | 3 | 4 | 3/3 | 1 2 3 | 11.00 ± 6.57 |"),
            "{md}"
        );
        // 20 ± 0 kg/h is wholly below 25-30: out.
        assert!(md.contains("| out |"), "{md}");
        let line = spread(&[9.0, 10.0, 14.0]);
        assert_eq!(
            line,
            "mean flow 11.00 ± 6.57 kg/h (95 % CI) over 3 replicates, replicates 9.00-14.00 kg/h"
        );
        assert!(spread(&[9.0]).contains("(no interval)"));
    }
}
