//! When the data cannot tell two candidates apart, which measurement would: the operating
//! point and observable where the candidates' predictions differ most relative to the noise a
//! record there would carry, from runs of each candidate at its fitted strength at a few
//! candidate points, and the command lines that make that measurement and diagnose again.
//!
//! The candidate points are the study's first design point with one factor changed at a
//! time ([`candidate_points`]): the fill level doubled (a deeper bed covers more of the screws,
//! where the packing of the bed sets the feed; more than double costs as much more per run,
//! since the particle count follows the fill, and soon exceeds the study's `max_particles`),
//! the screw speed halved (the flights fill further) and the screw:agitator ratio halved (the
//! agitator stirs the bed above the screws twice as fast). Three points, each one run per tied
//! candidate: for the CI baseline of `examples/hidden-effect` six runs of about the baseline's
//! cost, the fill point's two twice that. A point equal to one of the design's, or whose fill
//! needs more particles than `max_particles`, is left out (and said so).
//!
//! Both candidates, at their fitted strengths, explain the present records alike; at a new
//! point P they predict records that differ. Each candidate's run at P is reduced to the
//! record a measurement there would give (the model's catch mass resampled at the measured
//! records' sampling interval, [`crate::synthesize::records`], without a noise draw), with the
//! measured records' load-cell noise, and compared with the other candidate's run by the
//! comparison the diagnosis uses ([`crate::compare::compare`]): the error of an observable is
//! the difference of the two predictions, its uncertainty the noise of such a record (the
//! load-cell noise and the flow's intermittency through the same reduction) and the model's
//! scatter, so z = |error| / uncertainty is the separation, in standard errors, that a record
//! at P would show. The comparison is made both ways (each candidate's record against the
//! other's run) and the smaller |z| of the two is kept, so the separation holds whichever
//! candidate is true. The baseline at P is not run: it cancels in the difference of the
//! candidates' predicted changes.
//!
//! A point's separation is Σ z² over its observables, the Δχ² by which a record there would
//! set the two candidates apart when the diagnosis weighs it (observables treated as
//! independent, as the diagnosis treats them), and with more than two tied candidates the
//! smallest over their pairs. Points are ranked by it; the best point's observable with the
//! largest z is named. A separation below [`super::AMBIGUOUS_CHI2`] would leave them tied
//! again: the proposal then says that none of these points separates them.

use super::{AMBIGUOUS_CHI2, with_replicates};
use crate::compare::{self, Comparison};
use crate::effects::{Effect, fmt_value};
use crate::feeder::setup::{fill_target, spheres_of};
use crate::measurements::{MassSeries, Measurement};
use crate::study::{Point, Study, file_name, parse_study, point_name};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A tied candidate at its fitted strength.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tied {
    /// Effect name.
    pub effect: String,
    /// Fitted strength (rounded to three significant figures), in `unit`.
    pub strength: f64,
    /// Unit of the strength.
    pub unit: String,
}

/// The separation a record at one operating point would give.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointSeparation {
    /// The operating point (its `fill_pct` is set when it differs from the fidelity's).
    pub point: Point,
    /// What changed from the design's first point, in words.
    pub change: String,
    /// Spheres the point's fill inserts (the run's cost follows it).
    pub particles: usize,
    /// Δχ² by which a record there sets the tied candidates apart (the smallest over their
    /// pairs).
    pub separation: f64,
    /// The observable with the largest separation (of the pair set apart least).
    pub observable: String,
    /// Its separation in standard errors.
    pub z: f64,
    /// Every observable's separation in standard errors (of that pair).
    pub observables: Vec<(String, f64)>,
    /// The study at this point alone (the model of the baseline there).
    pub study_file: String,
}

/// The measurement that would separate tied candidates (`proposal` in `--json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Proposal {
    /// The candidates the present data cannot tell apart, each at its fitted strength.
    pub candidates: Vec<Tied>,
    /// The points run, best first.
    pub points: Vec<PointSeparation>,
    /// Points considered but not run, and why.
    pub left_out: Vec<String>,
    /// Whether the best point separates them (Δχ² ≥ [`AMBIGUOUS_CHI2`]).
    pub separates: bool,
    /// The study's design with the best point added: the study of the next diagnosis.
    pub study_file: String,
    /// The command lines that make the measurement (with synthesized data) and diagnose
    /// again.
    pub commands: Vec<String>,
}

/// The separation of one pair of candidates at one point, per observable: `ab` is the error
/// vector (name, error, uncertainty) of the comparison of b's run against a's record, `ba`
/// the reverse. Each observable's z is the smaller of |error| / uncertainty of the two; an
/// observable missing from either, or without a finite z, is left out.
pub fn pair_separation(ab: &[(String, f64, f64)], ba: &[(String, f64, f64)]) -> Vec<(String, f64)> {
    let z = |e: f64, u: f64| (u > 0.0).then(|| (e / u).abs()).filter(|z| z.is_finite());
    ab.iter()
        .filter_map(|(name, e, u)| {
            let (_, e2, u2) = ba.iter().find(|x| &x.0 == name)?;
            Some((name.clone(), z(*e, *u)?.min(z(*e2, *u2)?)))
        })
        .collect()
}

/// Δχ² of a pair's separations (Σ z²), and the observable with the largest z.
pub fn chi2_of(z: &[(String, f64)]) -> (f64, Option<(String, f64)>) {
    let chi2 = z.iter().map(|x| x.1 * x.1).sum();
    let best = z
        .iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(n, z)| (n.clone(), *z));
    (chi2, best)
}

/// A point's separation from the separations of every pair of tied candidates there: the
/// pair set apart least decides (a record that tells the first candidate from the second but
/// not from the third leaves the diagnosis tied). Returns (Δχ², that pair's separations).
pub fn point_score(pairs: &[Vec<(String, f64)>]) -> (f64, Vec<(String, f64)>) {
    pairs
        .iter()
        .map(|p| (chi2_of(p).0, p.clone()))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap_or((0.0, Vec::new()))
}

/// Ranks points by separation, best first (ties in the order given).
pub fn rank(points: &mut [PointSeparation]) {
    points.sort_by(|a, b| b.separation.total_cmp(&a.separation));
}

/// The operating points a proposal considers: the study's first design point with its fill
/// level doubled, its screw speed halved and its ratio halved (each within the study file's
/// range, see the module doc), with what changed in words; a point equal to one of the
/// design's is left out.
pub fn candidate_points(base: &Study) -> Vec<(Point, String)> {
    let Some(a) = base.points.first() else {
        return Vec::new();
    };
    let fill_of = |p: &Point| p.fill_pct.unwrap_or(base.fidelity.fill_pct);
    let f0 = fill_of(a);
    let fill = super::round_sig(2.0 * f0).clamp(0.1, 100.0);
    let rpm = (0.5 * a.screw_rpm).round().max(1.0);
    let ratio = super::round_sig(0.5 * a.ratio).max(0.5);
    let all = [
        (
            Point {
                fill_pct: Some(fill),
                ..a.clone()
            },
            format!("fill level {f0} -> {fill} %"),
        ),
        (
            Point {
                screw_rpm: rpm,
                ..a.clone()
            },
            format!("screw speed {} -> {rpm} rpm", a.screw_rpm),
        ),
        (
            Point { ratio, ..a.clone() },
            format!("screw:agitator ratio {} -> {ratio}", a.ratio),
        ),
    ];
    let same = |p: &Point, q: &Point| {
        p.screw_rpm == q.screw_rpm
            && p.ratio == q.ratio
            && p.material == q.material
            && fill_of(p) == fill_of(q)
    };
    all.into_iter()
        .filter(|(p, _)| !base.points.iter().any(|q| same(p, q)))
        .collect()
}

/// `text` with its `[design]` table replaced by explicit `points` (every other line kept).
pub fn with_points(text: &str, points: &[Point]) -> String {
    let inline = |p: &Point| {
        format!(
            "{{ screw_rpm = {}, ratio = {}, material = {}{} }}",
            fmt_value(p.screw_rpm),
            fmt_value(p.ratio),
            toml::Value::String(p.material.clone()),
            p.fill_pct
                .map_or(String::new(), |f| format!(", fill_pct = {}", fmt_value(f)))
        )
    };
    let design = format!(
        "[design]\nkind = \"points\"\npoints = [\n{}]",
        points
            .iter()
            .map(|p| format!("    {},\n", inline(p)))
            .collect::<String>()
    );
    let lines: Vec<&str> = text.lines().collect();
    let is_design = |l: &str| {
        let t = l.trim();
        t.strip_prefix("[design]")
            .is_some_and(|rest| rest.trim().is_empty() || rest.trim_start().starts_with('#'))
    };
    let Some(h) = lines.iter().position(|l| is_design(l)) else {
        return format!("{}\n\n{design}\n", text.trim_end());
    };
    let end = (h + 1..lines.len())
        .find(|&k| lines[k].trim_start().starts_with('['))
        .unwrap_or(lines.len());
    let mut out: Vec<String> = lines[..h].iter().map(|s| s.to_string()).collect();
    out.push(design);
    if end < lines.len() {
        out.push(String::new());
    }
    out.extend(lines[end..].iter().map(|s| s.to_string()));
    let mut t = out.join("\n");
    t.push('\n');
    t
}

/// Spheres the largest fill of `study` inserts, or why it cannot run (more than its
/// `max_particles`).
fn particles(study: &Study) -> crate::Result<Result<usize, String>> {
    let asm = crate::machines::build(&study.geometry, study.fidelity.particle_diameter_m)?;
    let mut most = 0;
    for s in study.scenarios(1) {
        let f = &s.fidelity;
        let n = spheres_of(f, fill_target(f, &asm, s.powder.density_kg_m3));
        if n > f.max_particles {
            return Ok(Err(format!(
                "its fill {} % needs {n} spheres, above max_particles = {}",
                f.fill_pct, f.max_particles
            )));
        }
        most = most.max(n);
    }
    Ok(Ok(most))
}

/// The record a measurement of the finished run `dir` of `study` would give, as the measured
/// records were taken: sampled every `sample_s`, with load-cell noise `noise_sd_kg` stated
/// (not drawn).
fn expected_records(
    study: &Study,
    dir: &Path,
    sample_s: f64,
    noise_sd_kg: f64,
) -> crate::Result<Vec<Measurement>> {
    let art = crate::synthesize::Artefacts {
        sample_s,
        noise_sd_kg: 0.0,
        drift_kg: 0.0,
    };
    Ok(crate::synthesize::records(study, dir, &art, 0)?
        .into_iter()
        .map(|(name, mut conditions, t, m)| {
            conditions.noise_sd_kg = Some(noise_sd_kg);
            let m0 = m.first().copied().unwrap_or(0.0);
            Measurement {
                csv: dir.join(&name),
                name,
                conditions,
                series: MassSeries {
                    time_s: t,
                    delivered_kg: m.iter().map(|x| x - m0).collect(),
                    tracer: None,
                },
                noise_sd_kg,
            }
        })
        .collect())
}

/// The median of `v` (NaN when empty).
fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

/// Writes `text` to `path` (atomically, creating its directory).
fn write(path: &Path, text: &str) -> crate::Result<()> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(|e| crate::Error::io(d, &e))?;
    }
    feedtwin_core::io::atomic::write_atomic(path, text.as_bytes())
        .map_err(|e| crate::Error::io(path, &e))
}

/// What [`propose`] needs of the diagnosis.
pub(super) struct Setting<'a> {
    /// The measured records.
    pub measured: &'a [Measurement],
    /// The baseline study's text.
    pub text: &'a str,
    /// The parsed baseline.
    pub base: &'a Study,
    /// The diagnosis' options.
    pub opts: &'a super::DiagnoseOptions,
}

/// Runs each tied candidate (effect at its fitted strength) at each candidate point and
/// ranks the points by how far a record there would set them apart (module doc); writes the
/// point studies and the next diagnosis' study into `WORK/proposal/`.
pub(super) fn propose(s: &Setting, tied: &[(Effect, f64)]) -> crate::Result<Proposal> {
    let dir = s.opts.work_dir.join("proposal");
    let mut left_out = Vec::new();
    // Per point: (point, change, particles, study file, runs of each candidate).
    let mut planned = Vec::new();
    let mut runs: Vec<super::Run> = Vec::new();
    for (p, change) in candidate_points(s.base) {
        let name = point_name(&p);
        let text = with_points(s.text, std::slice::from_ref(&p));
        let file = dir.join(format!("{name}.toml"));
        let file_s = file.display().to_string();
        let st = parse_study(&text, &file_s)?;
        let n = match particles(&st)? {
            Ok(n) => n,
            Err(why) => {
                left_out.push(format!("{change}: {why}"));
                continue;
            }
        };
        write(&file, &text)?;
        let mut at = Vec::new();
        for (e, t) in tied {
            let (run, amended) = e.apply_with_text(&text, &file_s, &st, *t)?;
            let d = dir
                .join(&name)
                .join(format!("{}_{}", e.name(), fmt_value(*t)));
            at.push(runs.len());
            runs.push(super::Run {
                study: with_replicates(run, s.opts.replicates),
                text: amended,
                file: file_s.clone(),
                dir: d,
            });
        }
        planned.push((p, change, n, file_s, at));
    }
    super::run_round(&runs, s.opts, "propose")?;
    let sample_s = median(
        s.measured
            .iter()
            .flat_map(|m| m.series.time_s.windows(2).map(|w| w[1] - w[0]))
            .collect(),
    );
    let noise = median(s.measured.iter().map(|m| m.noise_sd_kg).collect());
    let mut points = Vec::new();
    for (p, change, particles, study_file, at) in planned {
        let records: Vec<Vec<Measurement>> = at
            .iter()
            .map(|&k| expected_records(&runs[k].study, &runs[k].dir, sample_s, noise))
            .collect::<crate::Result<_>>()?;
        let vs = |a: usize, b: usize| -> crate::Result<Comparison> {
            compare::compare(&records[a], &runs[at[b]].dir, &s.opts.compare)
        };
        let mut pairs = Vec::new();
        for a in 0..at.len() {
            for b in a + 1..at.len() {
                pairs.push(pair_separation(
                    &vs(a, b)?.error_vector(),
                    &vs(b, a)?.error_vector(),
                ));
            }
        }
        let (separation, z) = point_score(&pairs);
        let (observable, zmax) = chi2_of(&z).1.unwrap_or_default();
        points.push(PointSeparation {
            point: p,
            change,
            particles,
            separation,
            observable,
            z: zmax,
            observables: z,
            study_file,
        });
    }
    rank(&mut points);
    let separates = points
        .first()
        .is_some_and(|b| b.separation >= AMBIGUOUS_CHI2);
    let mut study_file = String::new();
    let mut commands = Vec::new();
    if let Some(b) = points.first() {
        let mut all = s.base.points.clone();
        all.push(b.point.clone());
        let next = dir.join(format!(
            "{}+{}.toml",
            file_name(&s.base.name),
            point_name(&b.point)
        ));
        write(&next, &with_points(s.text, &all))?;
        study_file = next.display().to_string();
        let measured_dir = s
            .measured
            .first()
            .and_then(|m| m.csv.parent())
            .map_or_else(|| PathBuf::from("MEASURED"), Path::to_path_buf);
        let both = PathBuf::from(format!(
            "{}-{}",
            measured_dir.display(),
            point_name(&b.point)
        ));
        commands = vec![
            format!(
                "studies synthesize --study {} --hidden EFFECT=STRENGTH --out {}",
                b.study_file,
                both.display()
            ),
            format!(
                "cp {m}/*.csv {m}/*.toml {}/",
                both.display(),
                m = measured_dir.display()
            ),
            format!(
                "studies diagnose --measured {} --study {study_file}",
                both.display()
            ),
        ];
    }
    Ok(Proposal {
        candidates: tied
            .iter()
            .map(|(e, t)| Tied {
                effect: e.name(),
                strength: *t,
                unit: e.unit(),
            })
            .collect(),
        points,
        left_out,
        separates,
        study_file,
        commands,
    })
}

/// The proposal as text: the points ranked, and what to do.
pub fn proposal_table(p: &Proposal) -> String {
    let names: Vec<String> = p
        .candidates
        .iter()
        .map(|c| format!("{} {} {}", c.effect, c.strength, c.unit))
        .collect();
    let mut s = format!(
        "proposal: where a record would tell {} apart (Δχ² it adds between them; z of its most telling observable)\n",
        names.join(" / ")
    );
    for (i, q) in p.points.iter().enumerate() {
        s.push_str(&format!(
            "  {} {:<34} Δχ² {:>7.2}  {} z {:.2}  ({} spheres)\n",
            i + 1,
            q.change,
            q.separation,
            q.observable,
            q.z,
            q.particles
        ));
    }
    for l in &p.left_out {
        s.push_str(&format!("  not run: {l}\n"));
    }
    if let Some(b) = p.points.first() {
        if p.separates {
            s.push_str(&format!(
                "measure at {} ({} rpm, ratio {}{}), a record like the present ones; with synthesized data:\n",
                b.change,
                b.point.screw_rpm,
                b.point.ratio,
                b.point
                    .fill_pct
                    .map_or(String::new(), |f| format!(", fill {f} %"))
            ));
            for c in &p.commands {
                s.push_str(&format!("  {c}\n"));
            }
        } else {
            s.push_str(&format!(
                "none of these points separates them (best Δχ² {:.2} < {AMBIGUOUS_CHI2}): longer records or replicates would\n",
                b.separation
            ));
        }
    }
    s
}
