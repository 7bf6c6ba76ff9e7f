//! The outputs of a calibration: `calibration.json`, `report.md`, a figure per observable of
//! target against model over the design points, and the material table a study can use
//! ([`apply`]). Every file is written atomically.

use super::{Calibration, Outcome};
use crate::plot::{Figure, bounds, save, series_colour, tick_label};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One parameter's best value and the acceptable region's projection on it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Estimate {
    /// Material key.
    pub key: String,
    /// Best value.
    pub best: f64,
    /// Lower end of the region's projection.
    pub low: f64,
    /// Upper end.
    pub high: f64,
    /// best − low.
    pub minus: f64,
    /// high − best.
    pub plus: f64,
}

/// The estimates of every parameter.
pub fn estimates(cal: &Calibration, out: &Outcome) -> Vec<Estimate> {
    let v = &out.fit.valley;
    cal.parameters
        .iter()
        .enumerate()
        .map(|(j, p)| {
            let best = p.value(v.best.u[j]);
            let low = p.value(v.extent[j].0);
            let high = p.value(v.extent[j].1);
            Estimate {
                key: p.key.clone(),
                best,
                low,
                high,
                minus: best - low,
                plus: high - best,
            }
        })
        .collect()
}

/// The verification's test of the best set: the runs there against the targets.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Verification {
    /// χ² of the verification runs' means against the targets, each term's variance the
    /// target's σ² plus the runs' scatter about a seed mean (the surrogate's learned noise).
    pub chi2: f64,
    /// Degrees of freedom: fitted observables beyond the parameters, at least one.
    pub dof: usize,
    /// The 95 % quantile of χ² with `dof` degrees of freedom: what a model that fits the
    /// targets at the best set stays below 19 times in 20.
    pub limit: f64,
    /// Whether the runs confirm the fit (`chi2` ≤ `limit`).
    pub confirmed: bool,
}

/// The verification's test, when the calibration ran one. A surrogate can find a valley the
/// model does not have (one fitted to scattered runs, or two tests the material cannot meet at
/// once): the runs at the best set are the check that does not depend on it.
pub fn verification(cal: &Calibration, out: &Outcome) -> Option<Verification> {
    let v = out.verification.as_ref()?;
    let mut chi2 = 0.0;
    for (t, g) in out.fit.targets.iter().zip(&out.fit.surrogates) {
        let got = v.get(&t.test)?.get(&t.observable).copied()?;
        chi2 += t.weight * (got - t.value).powi(2) / (t.sigma * t.sigma + g.noise_variance());
    }
    let dof = out
        .fit
        .targets
        .len()
        .saturating_sub(cal.parameters.len())
        .max(1);
    let limit = super::fit::delta_chi2(dof, 0.95);
    Some(Verification {
        chi2,
        dof,
        limit,
        confirmed: chi2 <= limit,
    })
}

/// `x` to four significant digits (a surface energy of 0.001 and a density of 1540 alike).
fn sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let d = (3 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.d$}")
}

fn write_file(path: &Path, bytes: &[u8]) -> crate::Result<()> {
    feedtwin_core::io::atomic::write_atomic(path, bytes).map_err(|e| crate::Error::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

fn sets_json(cal: &Calibration, sets: &[super::fit::Set]) -> Vec<serde_json::Value> {
    sets.iter()
        .map(|s| {
            let values: serde_json::Map<String, serde_json::Value> = cal
                .parameters
                .iter()
                .zip(cal.values(&s.u))
                .map(|(p, v)| (p.key.clone(), v.into()))
                .collect();
            serde_json::json!({ "values": values, "chi2": s.chi2 })
        })
        .collect()
}

/// Per fitted observable: target, σ, weight, the surrogate at the best set and its sd, the
/// verification run's value, and the surrogate's leave-one-out RMS error.
fn observable_rows(out: &Outcome) -> Vec<serde_json::Value> {
    let best = &out.fit.valley.best.u;
    out.fit
        .targets
        .iter()
        .zip(&out.fit.surrogates)
        .map(|(t, g)| {
            let (m, s2) = g.predict(best);
            let verified = out
                .verification
                .as_ref()
                .and_then(|v| v.get(&t.test))
                .and_then(|o| o.get(&t.observable))
                .copied();
            let ys: Vec<f64> = out
                .measured()
                .map(|p| p.observables[&t.test][&t.observable])
                .collect();
            let loo = g.leave_one_out();
            let rms = (loo
                .iter()
                .zip(&ys)
                .map(|(l, y)| (l.0 - y).powi(2))
                .sum::<f64>()
                / ys.len() as f64)
                .sqrt();
            serde_json::json!({
                "test": t.test,
                "observable": t.observable,
                "target": t.value,
                "sigma": t.sigma,
                "weight": t.weight,
                "surrogate_at_best": m,
                "surrogate_sd_at_best": s2.sqrt(),
                "model_at_best": verified,
                "surrogate_loo_rms": rms,
                "surrogate_error_sd": g.unexplained_variance().sqrt(),
                "run_scatter_sd": g.noise_variance().sqrt(),
            })
        })
        .collect()
}

/// Writes calibration.json, report.md and the figures into `dir`; returns the files.
pub fn write_outputs(cal: &Calibration, out: &Outcome, dir: &Path) -> crate::Result<Vec<PathBuf>> {
    let v = &out.fit.valley;
    let est = estimates(cal, out);
    let rows = observable_rows(out);
    let json = serde_json::json!({
        "name": cal.name,
        "source": cal.source,
        "fidelity": {
            "name": cal.fidelity.name,
            "particle_diameter_m": cal.fidelity.particle_diameter_m,
            "cohesion_exponent": cal.fidelity.cohesion_exponent,
        },
        "parameters": cal.parameters,
        "confidence": cal.confidence,
        "delta_chi2": v.delta,
        "best": {
            "values": est.iter().map(|e| (e.key.clone(), e.best.into())).collect::<serde_json::Map<String, serde_json::Value>>(),
            "chi2": v.best.chi2,
        },
        "uncertainty": est,
        "unique": v.unique,
        "uniqueness": v.reason,
        "pieces": v.pieces,
        "local_minima": sets_json(cal, &v.minima),
        "acceptable_sets": sets_json(cal, &v.ends),
        "observables": rows,
        "verification": verification(cal, out),
        "points": out.points,
        "material": out.best_powder,
    });
    let mut files = Vec::new();
    let path = dir.join("calibration.json");
    write_file(
        &path,
        serde_json::to_string_pretty(&json)
            .map_err(|e| crate::Error::Fit(e.to_string()))?
            .as_bytes(),
    )?;
    files.push(path);
    let path = dir.join("report.md");
    write_file(&path, markdown(cal, out, &est, &rows).as_bytes())?;
    files.push(path);
    for (i, t) in out.fit.targets.iter().enumerate() {
        let path = dir
            .join("plots")
            .join(format!("{}__{}.png", t.test, t.observable));
        figure(out, i).map(|f| save(&f, &path, (900, 600)))??;
        files.push(path);
    }
    Ok(files)
}

fn markdown(
    cal: &Calibration,
    out: &Outcome,
    est: &[Estimate],
    rows: &[serde_json::Value],
) -> String {
    let v = &out.fit.valley;
    let mut s = String::new();
    let _ = writeln!(s, "# Calibration `{}`\n", cal.name);
    if !cal.description.is_empty() {
        let _ = writeln!(s, "{}\n", cal.description);
    }
    let _ = writeln!(
        s,
        "From `{}`: {} design points ({} round{}), {} seed{} each, at particle diameter {} m \
         (fidelity `{}`, cohesion rule γ ∝ (d / 1 mm)^{}).\n",
        cal.source,
        match out.points.len() - out.measured().count() {
            0 => out.points.len().to_string(),
            f => format!("{} ({f} of them could not be measured)", out.points.len()),
        },
        cal.rounds,
        if cal.rounds == 1 { "" } else { "s" },
        cal.seeds.len(),
        if cal.seeds.len() == 1 { "" } else { "s" },
        cal.fidelity.particle_diameter_m,
        cal.fidelity.name,
        cal.fidelity.cohesion_exponent
    );
    let _ = writeln!(
        s,
        "## Best set\n\nχ²_min = {:.3}; the acceptable region is χ² ≤ χ²_min + {:.2} ({:.1} % joint \
         confidence for {} parameters); the ranges are its projection on each parameter.\n",
        v.best.chi2,
        v.delta,
        100.0 * cal.confidence,
        cal.parameters.len()
    );
    let _ = writeln!(
        s,
        "| parameter | best | − | + | range |\n|---|---|---|---|---|"
    );
    for e in est {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} to {} |",
            e.key,
            sig(e.best),
            sig(e.minus),
            sig(e.plus),
            sig(e.low),
            sig(e.high)
        );
    }
    let _ = writeln!(
        s,
        "\n**{}**: {}.\n",
        if v.unique { "Unique" } else { "Not unique" },
        v.reason
    );
    if v.minima.len() > 1 || !v.ends.is_empty() {
        let _ = writeln!(s, "## Other sets that fit as well\n");
        let head: Vec<&str> = cal.parameters.iter().map(|p| p.key.as_str()).collect();
        let _ = writeln!(
            s,
            "| kind | {} | χ² |\n|---|{}---|",
            head.join(" | "),
            "---|".repeat(head.len())
        );
        for (kind, sets) in [("local minimum", &v.minima), ("end of the region", &v.ends)] {
            for set in sets.iter() {
                let vals: Vec<String> = cal.values(&set.u).iter().map(|x| sig(*x)).collect();
                let _ = writeln!(s, "| {kind} | {} | {:.3} |", vals.join(" | "), set.chi2);
            }
        }
        s.push('\n');
    }
    if let Some(c) = verification(cal, out) {
        let _ = writeln!(
            s,
            "## Verification\n\nThe runs at the best set give χ² = {:.2} against the targets \
             ({} degree{} of freedom, the 95 % limit {:.2}; each term over the target's σ² and \
             the runs' scatter). {}\n",
            c.chi2,
            c.dof,
            if c.dof == 1 { "" } else { "s" },
            c.limit,
            if c.confirmed {
                "They confirm the fit."
            } else {
                "**They do not confirm the fit:** the model at the best set misses the targets \
                 by more than their uncertainty and its runs' scatter allow, so the best set and \
                 its ranges above are the surrogate's, not the model's. The tests may ask for \
                 what no material in the box gives at once, or the surrogate may have too few \
                 design points for the runs' scatter; compare the design points' own values \
                 with the targets (`calibration.json`, `points`)."
            }
        );
    }
    let failed: Vec<&super::PointResult> = out.points.iter().filter(|p| !p.measured()).collect();
    if !failed.is_empty() {
        let head: Vec<&str> = cal.parameters.iter().map(|p| p.key.as_str()).collect();
        let _ = writeln!(
            s,
            "## Design points that could not be measured\n\n{} of {} design points are left out \
             of the fit: an instrument could not be run on the material there, and the \
             surrogates there extrapolate from the measured points. {}Raise the instrument's \
             limits (such as `settle_max_s`) to measure that part of the box, or narrow the \
             ranges.\n\n| {} | why |\n|{}---|",
            failed.len(),
            out.points.len(),
            if nearest_is_failed(out) {
                "**The best set is nearer to one of them than to any measured point: it is \
                 not backed by runs.** "
            } else {
                ""
            },
            head.join(" | "),
            "---|".repeat(head.len())
        );
        for p in failed {
            let vals: Vec<String> = p.values.iter().map(|x| sig(*x)).collect();
            let why = p.failed.as_deref().unwrap_or("").replace('|', "/");
            let _ = writeln!(s, "| {} | {why} |", vals.join(" | "));
        }
        s.push('\n');
    }
    let _ = writeln!(
        s,
        "## Target against model\n\n| test | observable | target | σ | surrogate at best | model at best | surrogate LOO RMS | surrogate error |\n|---|---|---|---|---|---|---|---|"
    );
    let mut overconfident = Vec::new();
    for r in rows {
        let f = |k: &str| r[k].as_f64().map_or("–".to_string(), |x| format!("{x:.4}"));
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} ± {} | {} | {} | {} |",
            r["test"].as_str().unwrap_or(""),
            r["observable"].as_str().unwrap_or(""),
            f("target"),
            f("sigma"),
            f("surrogate_at_best"),
            f("surrogate_sd_at_best"),
            f("model_at_best"),
            f("surrogate_loo_rms"),
            f("surrogate_error_sd"),
        );
        let (e, sigma) = (r["surrogate_error_sd"].as_f64(), r["sigma"].as_f64());
        if let (Some(e), Some(sigma)) = (e, sigma)
            && e > sigma
        {
            overconfident.push(format!(
                "{}/{} (error {}, σ {})",
                r["test"].as_str().unwrap_or(""),
                r["observable"].as_str().unwrap_or(""),
                sig(e),
                sig(sigma)
            ));
        }
    }
    if !overconfident.is_empty() {
        let _ = writeln!(
            s,
            "\n**The surrogate, not the target, limits:** {}. Its leave-one-out predictions miss \
             held-out runs by more than the target's σ (the runs' scatter taken for signal, or \
             too few design points), so its term in χ² is weighted by σ² plus that error², and \
             the region above is wider than the target alone would make it. More design points, \
             or more seeds per point, would narrow it.",
            overconfident.join("; ")
        );
    }
    let _ = writeln!(
        s,
        "\nFigures: `plots/TEST__OBSERVABLE.png` (each design point's model value against its \
         distance from the best set, the surrogate's leave-one-out prediction, the target band \
         and the verification run)."
    );
    s
}

/// Whether the design point nearest to the best set (in normalised coordinates) is one that
/// could not be measured.
fn nearest_is_failed(out: &Outcome) -> bool {
    let best = &out.fit.valley.best.u;
    let dist = |p: &super::PointResult| {
        p.u.iter()
            .zip(best)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
    };
    out.points
        .iter()
        .min_by(|a, b| dist(a).total_cmp(&dist(b)))
        .is_some_and(|p| !p.measured())
}

/// The figure of target against model for fitted observable `i`.
struct TargetFigure {
    title: String,
    y_label: String,
    x: Vec<f64>,
    model: Vec<f64>,
    loo: Vec<f64>,
    target: (f64, f64),
    verified: Option<f64>,
    surrogate: (f64, f64),
}

fn figure(out: &Outcome, i: usize) -> crate::Result<TargetFigure> {
    let t = &out.fit.targets[i];
    let g = &out.fit.surrogates[i];
    let best = &out.fit.valley.best.u;
    let x = out
        .measured()
        .map(|p| {
            p.u.iter()
                .zip(best)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .collect();
    let model = out
        .measured()
        .map(|p| p.observables[&t.test][&t.observable])
        .collect();
    let (m, s2) = g.predict(best);
    Ok(TargetFigure {
        title: format!("{}: {}", t.test, t.observable),
        y_label: t.observable.clone(),
        x,
        model,
        loo: g.leave_one_out().iter().map(|l| l.0).collect(),
        target: (t.value, t.sigma),
        verified: out
            .verification
            .as_ref()
            .and_then(|v| v.get(&t.test))
            .and_then(|o| o.get(&t.observable))
            .copied(),
        surrogate: (m, s2.sqrt()),
    })
}

impl Figure for TargetFigure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> crate::Result<()> {
        let band = [self.target.0 - self.target.1, self.target.0 + self.target.1];
        let extra = [self.verified.unwrap_or(f64::NAN), self.surrogate.0];
        let (x0, x1) =
            bounds([self.x.as_slice(), &[0.0]], 0.03).ok_or_else(|| crate::Error::plot("no x"))?;
        let (y0, y1) = bounds([self.model.as_slice(), &self.loo, &band, &extra], 0.08)
            .ok_or_else(|| crate::Error::plot("no y"))?;
        // Headroom above the data for the legend.
        let y1 = y1 + 0.4 * (y1 - y0);
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", crate::plot::TITLE_FONT))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(crate::Error::plot)?;
        let (xs, ys) = (x1 - x0, y1 - y0);
        chart
            .configure_mesh()
            .x_desc("distance from the best set (normalised parameters)")
            .y_desc(&self.y_label)
            .axis_desc_style(("sans-serif", crate::plot::LABEL_FONT))
            .label_style(("sans-serif", crate::plot::TICK_FONT))
            .light_line_style(RGBColor(235, 235, 235))
            .x_label_formatter(&|v| tick_label(*v, xs))
            .y_label_formatter(&|v| tick_label(*v, ys))
            .draw()
            .map_err(crate::Error::plot)?;
        let grey = RGBColor(150, 150, 150);
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x0, band[0]), (x1, band[1])],
                grey.mix(0.3).filled(),
            )))
            .map_err(crate::Error::plot)?
            .label("target ± σ")
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 5), (x + 20, y + 5)], grey.mix(0.3).filled())
            });
        chart
            .draw_series(LineSeries::new(
                [(x0, self.target.0), (x1, self.target.0)],
                BLACK.stroke_width(2),
            ))
            .map_err(crate::Error::plot)?;
        let c0 = series_colour(0);
        chart
            .draw_series(
                self.x
                    .iter()
                    .zip(&self.model)
                    .map(|(x, y)| Circle::new((*x, *y), 4, c0.filled())),
            )
            .map_err(crate::Error::plot)?
            .label("model at the design points")
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, c0.filled()));
        let c1 = series_colour(1);
        chart
            .draw_series(
                self.x
                    .iter()
                    .zip(&self.loo)
                    .map(|(x, y)| Circle::new((*x, *y), 6, c1.stroke_width(2))),
            )
            .map_err(crate::Error::plot)?
            .label("surrogate, leave-one-out")
            .legend(move |(x, y)| Circle::new((x + 10, y), 6, c1.stroke_width(2)));
        let c2 = series_colour(2);
        let (m, s) = self.surrogate;
        chart
            .draw_series([PathElement::new(
                [(0.0, m - s), (0.0, m + s)],
                c2.stroke_width(2),
            )])
            .map_err(crate::Error::plot)?;
        chart
            .draw_series(std::iter::once(TriangleMarker::new(
                (0.0, m),
                9,
                c2.filled(),
            )))
            .map_err(crate::Error::plot)?
            .label("surrogate at the best set ± sd")
            .legend(move |(x, y)| TriangleMarker::new((x + 10, y), 7, c2.filled()));
        if let Some(v) = self.verified {
            let c3 = series_colour(3);
            chart
                .draw_series(std::iter::once(Cross::new((0.0, v), 9, c3.stroke_width(3))))
                .map_err(crate::Error::plot)?
                .label("model at the best set (verification)")
                .legend(move |(x, y)| Cross::new((x + 10, y), 7, c3.stroke_width(3)));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .label_font(("sans-serif", crate::plot::TICK_FONT))
            .draw()
            .map_err(crate::Error::plot)
    }
}

/// The `[materials.NAME]` table of the best set (every material key at its fitted or start
/// value, and the law), with comments naming the calibration, the particle size and the
/// cohesion rule it holds for.
pub fn material_table(cal: &Calibration, out: &Outcome) -> String {
    let p = &out.best_powder;
    let f = &cal.fidelity;
    let v = &out.fit.valley;
    let name = crate::study::file_name(&cal.name);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Material `{name}` calibrated by `studies calibrate {}` (calibration `{}`),",
        cal.source, cal.name
    );
    let _ = writeln!(
        s,
        "# fitted: {}; χ²_min = {:.3}, {}.",
        estimates(cal, out)
            .iter()
            .map(|e| {
                format!(
                    "{} = {} (−{}/+{})",
                    e.key,
                    sig(e.best),
                    sig(e.minus),
                    sig(e.plus)
                )
            })
            .collect::<Vec<_>>()
            .join(", "),
        v.best.chi2,
        if v.unique {
            "unique"
        } else {
            "NOT unique (see its report.md)"
        }
    );
    if let Some(c) = verification(cal, out).filter(|c| !c.confirmed) {
        let _ = writeln!(
            s,
            "# NOT confirmed: the runs at this set give χ² = {:.2} against the targets, above the \
             95 % limit {:.2} (see its report.md).",
            c.chi2, c.limit
        );
    }
    let _ = writeln!(
        s,
        "# Valid at particle_diameter_m = {} (fidelity `{}`) with the cohesion rule γ × (d / 1 mm)^{}:",
        f.particle_diameter_m, f.name, f.cohesion_exponent
    );
    let _ = writeln!(
        s,
        "# a study using it should have [fidelity] particle_diameter_m = {} and cohesion_exponent = {}.",
        f.particle_diameter_m, f.cohesion_exponent
    );
    let _ = writeln!(s, "[materials.{name}]");
    let _ = writeln!(s, "law = {:?}", p.law);
    let keys: [(&str, f64); 11] = [
        ("surface_energy_j_m2", p.particle.surface_energy_j_m2),
        ("sliding_friction", p.particle.sliding_friction),
        ("rolling_friction", p.particle.rolling_friction),
        ("restitution", p.particle.restitution),
        ("wall_surface_energy_j_m2", p.wall.surface_energy_j_m2),
        ("wall_sliding_friction", p.wall.sliding_friction),
        ("wall_rolling_friction", p.wall.rolling_friction),
        ("wall_restitution", p.wall.restitution),
        ("density_kg_m3", p.density_kg_m3),
        ("poisson_ratio", p.poisson_ratio),
        ("wall_youngs_modulus_pa", p.wall_youngs_modulus_pa),
    ];
    debug_assert_eq!(keys.len(), crate::study::MATERIAL_KEYS.len());
    for (k, x) in keys {
        let _ = writeln!(s, "{k} = {}", toml::Value::Float(x));
    }
    s
}

/// Writes [`material_table`] to `path` atomically.
pub fn apply(cal: &Calibration, out: &Outcome, path: &Path) -> crate::Result<()> {
    write_file(path, material_table(cal, out).as_bytes())
}
