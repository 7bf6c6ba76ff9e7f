//! Calibration of a coarse-grained material against bulk tests (`studies calibrate`,
//! `studies/CALIBRATE.md`): a space-filling design over the material parameters to fit
//! ([`design`]), every test's instrument run at every design point, a Gaussian-process
//! surrogate per observable ([`surrogate`]), and the χ² valley of the surrogates against the
//! targets ([`fit`]): the best set, its uncertainty, the other sets that fit as well, and
//! whether the calibration is unique (in DEM calibration it often is not: Coetzee 2017,
//! Powder Technology 310).
//!
//! The targets are measured values with their standard errors (a CSV per test) or the same
//! instrument run on a reference material at a finer particle size, as the seed (Naranjo Gómez
//! et al. 2024) calibrated its 1 mm particles against FT4 and GranuDrum measurements.
//!
//! Every run's observables are written atomically under the output directory, keyed by what
//! made them (material, particles, seed, the instrument's table), so a rerun reuses every
//! finished run and an interrupted one resumes where it stopped. Runs go in parallel within a
//! thread budget; each run's result does not depend on the thread count, and the runs are
//! combined in design order.

pub mod design;
mod execute;
pub mod file;
pub mod fit;
pub mod measured;
pub mod on_slurm;
pub mod optimize;
pub mod plan;
pub mod report;
pub mod surrogate;

pub use execute::Log;
pub use file::{Registry, is_calibration, parse_calibration};
pub use measured::{MeasuredRow, parse_measured};

use crate::feeder::{Fidelity, Powder};
use crate::instruments::{Instrument, Observables, Specimen};
use crate::study::checks::Ctx;
use execute::{Origin, Task, all_measured, execute, mean_of};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One material parameter to fit, over `min..max` (log-uniform when `log`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Parameter {
    /// A key of [`crate::study::MATERIAL_KEYS`].
    pub key: String,
    /// Lower bound.
    pub min: f64,
    /// Upper bound.
    pub max: f64,
    /// Whether the design and the surrogate work in its logarithm (for scale parameters
    /// spanning decades, such as a surface energy).
    pub log: bool,
}

impl Parameter {
    /// The value at normalised coordinate `u` (0 to 1).
    pub fn value(&self, u: f64) -> f64 {
        if self.log {
            (self.min.ln() + u * (self.max.ln() - self.min.ln())).exp()
        } else {
            self.min + u * (self.max - self.min)
        }
    }

    /// The normalised coordinate of `v`.
    pub fn unit(&self, v: f64) -> f64 {
        if self.log {
            (v.ln() - self.min.ln()) / (self.max.ln() - self.min.ln())
        } else {
            (v - self.min) / (self.max - self.min)
        }
    }
}

/// A reference material at a finer particle size.
#[derive(Debug, Clone)]
pub struct Reference {
    /// Its name (`[reference.NAME]`).
    pub name: String,
    /// Its particle resolution.
    pub fidelity: Fidelity,
    /// Its material.
    pub powder: Powder,
    /// Replicate seeds: their spread is the target's uncertainty.
    pub seeds: Vec<u64>,
}

/// What a test's observables are fitted to.
#[derive(Debug, Clone)]
pub enum Target {
    /// A measured CSV: observable, value, standard error.
    Measured {
        /// The CSV's path.
        path: String,
        /// Its rows.
        rows: Vec<MeasuredRow>,
    },
    /// The same instrument run on a reference material.
    Reference {
        /// The reference's name.
        name: String,
        /// The observables fitted.
        observables: Vec<String>,
    },
}

/// A test: an instrument at its conditions and its target.
pub struct Test {
    /// Its name (a directory name).
    pub name: String,
    /// The `[instrument.NAME]` it runs.
    pub instrument_name: String,
    /// The instrument.
    pub instrument: Box<dyn Instrument>,
    /// The instrument's table as TOML, part of every run record's key.
    pub conditions: String,
    /// The target.
    pub target: Target,
    /// Weights per observable (1 when not given).
    pub weights: BTreeMap<String, f64>,
}

impl Test {
    /// The observables this test fits.
    pub fn fitted(&self) -> Vec<String> {
        match &self.target {
            Target::Measured { rows, .. } => rows.iter().map(|r| r.0.clone()).collect(),
            Target::Reference { observables, .. } => observables.clone(),
        }
    }
}

/// A checked calibration, ready to run.
pub struct Calibration {
    /// Name.
    pub name: String,
    /// Description.
    pub description: String,
    /// Where it came from.
    pub source: String,
    /// The file's text (the material of every design point is built by the study's rule
    /// from it).
    pub text: String,
    /// Replicate seeds of every design point.
    pub seeds: Vec<u64>,
    /// The particle resolution the material is fitted at.
    pub fidelity: Fidelity,
    /// The built-in material the start is based on, if any.
    pub base: Option<String>,
    /// The `[material]` keys.
    pub material_keys: BTreeMap<String, toml::Value>,
    /// The starting material.
    pub start: Powder,
    /// The parameters, in key order.
    pub parameters: Vec<Parameter>,
    /// The tests.
    pub tests: Vec<Test>,
    /// The reference materials.
    pub references: BTreeMap<String, Reference>,
    /// Design points of the first round.
    pub points: usize,
    /// Rounds (2: a second design around the first round's best set).
    pub rounds: usize,
    /// Whether to run the instruments at the best set and compare with the targets.
    pub verify: bool,
    /// Confidence of the acceptable region.
    pub confidence: f64,
}

/// Loads the calibration file at `path` (its measured CSVs relative to its directory).
pub fn load_calibration(path: &Path, registry: &Registry<'_>) -> crate::Result<Calibration> {
    let text = crate::study::checks::read_text(path, "calibration file")?;
    let dir = path.parent().unwrap_or(Path::new("."));
    parse_calibration(&text, &path.display().to_string(), dir, registry)
}

impl Calibration {
    /// The parameter values at normalised `u`.
    pub fn values(&self, u: &[f64]) -> Vec<f64> {
        self.parameters
            .iter()
            .zip(u)
            .map(|(p, u)| p.value(*u))
            .collect()
    }

    /// The starting material with the parameters at `values` (the wall's surface energy
    /// follows the particles' unless the file or a parameter sets it, as in study files).
    pub fn powder_at(&self, values: &[f64]) -> crate::Result<Powder> {
        let mut keys = self.material_keys.clone();
        for (p, v) in self.parameters.iter().zip(values) {
            keys.insert(p.key.clone(), toml::Value::Float(*v));
        }
        let ctx = Ctx {
            text: &self.text,
            file: &self.source,
        };
        file::powder_of(&ctx, "material", self.base.as_deref(), &keys, &self.name)
    }

    /// Default output directory: `results/calibrate/<name>`.
    pub fn default_out(&self) -> PathBuf {
        PathBuf::from("results")
            .join("calibrate")
            .join(crate::study::file_name(&self.name))
    }
}

/// How to run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Output directory.
    pub out: PathBuf,
    /// Worker threads in total (0 = all cores); on Slurm, the threads of each run.
    pub jobs: usize,
    /// Run the instruments as Slurm job arrays instead of on this machine.
    pub slurm: Option<on_slurm::SlurmRun>,
}

/// One design point: where, and the mean of each test's observables over the seeds.
#[derive(Debug, Clone, serde::Serialize)]
pub struct PointResult {
    /// Normalised coordinates.
    pub u: Vec<f64>,
    /// Parameter values.
    pub values: Vec<f64>,
    /// Per test, per observable, the mean over seeds (empty when the point failed).
    pub observables: BTreeMap<String, Observables>,
    /// Why the instruments could not measure the material here (the first run that could not,
    /// by its directory), when they could not: such a point stays out of the fit and is
    /// reported, since a material the test cannot be run on (a bed that never settles) says
    /// nothing about the observables.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failed: Option<String>,
}

impl PointResult {
    /// Whether the point was measured and enters the fit.
    pub fn measured(&self) -> bool {
        self.failed.is_none()
    }
}

/// The target of one observable.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ObservableTarget {
    /// The test.
    pub test: String,
    /// The observable.
    pub observable: String,
    /// Target value.
    pub value: f64,
    /// Its standard error (measured sd, the reference's seed spread over √n, or the
    /// fit-size run-to-run scatter for a single reference seed).
    pub sigma: f64,
    /// Weight.
    pub weight: f64,
}

/// The run of `test` on `powder` at `particles` and `seed` in `dir`, on one thread (the
/// executor sets the threads).
fn task<'a>(
    test: &'a Test,
    dir: PathBuf,
    powder: &Powder,
    particles: &Fidelity,
    seed: u64,
    origin: Origin,
) -> Task<'a> {
    Task {
        dir,
        instrument: test.instrument.as_ref(),
        conditions: &test.conditions,
        specimen: Specimen {
            powder: powder.clone(),
            particles: particles.clone(),
            seed,
            threads: 1,
        },
        test: &test.name,
        origin,
    }
}

/// The runs of the design points `points` (normalised), in point directories from `first`
/// on: per point, per test, per seed.
fn point_tasks<'a>(
    cal: &'a Calibration,
    opts: &RunOptions,
    points: &[Vec<f64>],
    first: usize,
) -> crate::Result<Vec<Task<'a>>> {
    let mut tasks = Vec::new();
    let mut powders = Vec::new();
    for u in points {
        powders.push(cal.powder_at(&cal.values(u))?);
    }
    for (k, (powder, u)) in powders.iter().zip(points).enumerate() {
        for test in &cal.tests {
            for &seed in &cal.seeds {
                let dir = opts
                    .out
                    .join("points")
                    .join(format!("{:03}", first + k))
                    .join(&test.name)
                    .join(format!("seed-{seed}"));
                let origin = Origin::point(&cal.values(u));
                tasks.push(task(test, dir, powder, &cal.fidelity, seed, origin));
            }
        }
    }
    Ok(tasks)
}

/// Runs the specimens of `points` (normalised) as point directories from `first` on.
fn run_points(
    cal: &Calibration,
    opts: &RunOptions,
    points: &[Vec<f64>],
    first: usize,
    what: &str,
    log: &Log<'_>,
) -> crate::Result<Vec<PointResult>> {
    let tasks = point_tasks(cal, opts, points, first)?;
    let obs = execute(&tasks, opts, &what.replace(' ', "-"), what, log)?;
    let per_point = cal.tests.len() * cal.seeds.len();
    Ok(points
        .iter()
        .enumerate()
        .map(|(k, u)| {
            let at = k * per_point..(k + 1) * per_point;
            let failed = tasks[at.clone()]
                .iter()
                .zip(&obs[at])
                .find_map(|(t, r)| r.as_ref().err().map(|why| (t, why)))
                .map(|(t, why)| format!("{}: {why}", t.dir.display()));
            if let Some(f) = &failed {
                log(&format!(
                    "{what}: design point {:03} left out: {f}",
                    first + k
                ));
            }
            let mut observables = BTreeMap::new();
            if failed.is_none() {
                for (ti, test) in cal.tests.iter().enumerate() {
                    let runs: Vec<&Observables> = (0..cal.seeds.len())
                        .filter_map(|s| obs[k * per_point + ti * cal.seeds.len() + s].as_ref().ok())
                        .collect();
                    observables.insert(test.name.clone(), mean_of(&runs).0);
                }
            }
            PointResult {
                u: u.clone(),
                values: cal.values(u),
                observables,
                failed,
            }
        })
        .collect())
}

/// The fit of one round: the surrogates, the targets and the valley.
pub struct RoundFit {
    /// Per fitted observable (in target order), its surrogate.
    pub surrogates: Vec<surrogate::Gp>,
    /// The targets.
    pub targets: Vec<ObservableTarget>,
    /// The valley.
    pub valley: fit::Valley,
}

/// The reference runs: per test with a reference target, per observable, (mean, sd, n).
type ReferenceStats = BTreeMap<String, BTreeMap<String, (f64, f64, usize)>>;

/// The reference runs: per test with a reference target, per reference seed.
fn reference_tasks<'a>(cal: &'a Calibration, opts: &RunOptions) -> Vec<Task<'a>> {
    let mut tasks = Vec::new();
    for test in &cal.tests {
        if let Target::Reference { name, .. } = &test.target {
            let r = &cal.references[name];
            for &seed in &r.seeds {
                let dir = opts
                    .out
                    .join("reference")
                    .join(name)
                    .join(&test.name)
                    .join(format!("seed-{seed}"));
                let origin = Origin::Reference(name.clone());
                tasks.push(task(test, dir, &r.powder, &r.fidelity, seed, origin));
            }
        }
    }
    tasks
}

fn run_references(
    cal: &Calibration,
    opts: &RunOptions,
    log: &Log<'_>,
) -> crate::Result<ReferenceStats> {
    let tasks = reference_tasks(cal, opts);
    let mut stats = ReferenceStats::new();
    if tasks.is_empty() {
        return Ok(stats);
    }
    let obs = all_measured(
        &tasks,
        execute(&tasks, opts, "reference", "reference", log)?,
        "reference runs",
    )?;
    let mut at = 0;
    for test in &cal.tests {
        if let Target::Reference { name, .. } = &test.target {
            let n = cal.references[name].seeds.len();
            let runs: Vec<&Observables> = obs[at..at + n].iter().collect();
            at += n;
            let (m, s) = mean_of(&runs);
            stats.insert(
                test.name.clone(),
                m.iter().map(|(k, v)| (k.clone(), (*v, s[k], n))).collect(),
            );
        }
    }
    Ok(stats)
}

/// Fits the surrogates to the measured `points` and searches χ² against the targets.
fn fit_round(
    cal: &Calibration,
    points: &[PointResult],
    refs: &ReferenceStats,
) -> crate::Result<RoundFit> {
    let points: Vec<&PointResult> = points.iter().filter(|p| p.measured()).collect();
    let least = cal.parameters.len() + 2;
    if points.len() < least {
        return Err(crate::Error::Fit(format!(
            "only {} design points could be measured, and a surrogate of {} parameters needs \
             at least {least}; the others are reported above (raise the instrument's limits, \
             such as settle_max_s, or narrow the parameter ranges)",
            points.len(),
            cal.parameters.len()
        )));
    }
    let x: Vec<Vec<f64>> = points.iter().map(|p| p.u.clone()).collect();
    let mut surrogates = Vec::new();
    let mut targets = Vec::new();
    for test in &cal.tests {
        for obs in test.fitted() {
            let y: Vec<f64> = points
                .iter()
                .map(|p| {
                    p.observables[&test.name]
                        .get(&obs)
                        .copied()
                        .unwrap_or(f64::NAN)
                })
                .collect();
            let gp = surrogate::Gp::fit(&x, &y).ok_or_else(|| {
                crate::Error::Fit(format!(
                    "{}/{obs}: the design's values cannot be fitted (missing or not finite)",
                    test.name
                ))
            })?;
            let (value, sigma) = match &test.target {
                Target::Measured { rows, .. } => {
                    let r = rows.iter().find(|r| r.0 == obs).expect("a fitted row");
                    (r.1, r.2)
                }
                Target::Reference { .. } => {
                    let (m, s, n) = refs[&test.name].get(&obs).copied().ok_or_else(|| {
                        crate::Error::Fit(format!(
                            "{}: the reference runs did not return `{obs}`",
                            test.name
                        ))
                    })?;
                    // With replicates the target's standard error is their spread over
                    // √n; a single reference run scatters like one run at the fit size, and
                    // the surrogate, fitted to means over the calibration's seeds, learns
                    // that scatter divided by their number.
                    let sigma = if n > 1 && s > 0.0 {
                        s / (n as f64).sqrt()
                    } else {
                        (gp.noise_variance() * cal.seeds.len() as f64)
                            .sqrt()
                            .max(1e-9 * m.abs().max(1e-300))
                    };
                    (m, sigma)
                }
            };
            targets.push(ObservableTarget {
                test: test.name.clone(),
                observable: obs.clone(),
                value,
                sigma,
                weight: test.weights.get(&obs).copied().unwrap_or(1.0),
            });
            surrogates.push(gp);
        }
    }
    let terms: Vec<fit::Term<'_>> = surrogates
        .iter()
        .zip(&targets)
        .map(|(g, t)| fit::Term {
            model: g,
            target: t.value,
            target_var: t.sigma * t.sigma,
            surrogate_var: g.unexplained_variance(),
            weight: t.weight,
        })
        .collect();
    let valley = fit::search(&terms, cal.parameters.len(), cal.confidence);
    Ok(RoundFit {
        surrogates,
        targets,
        valley,
    })
}

/// A finished calibration.
pub struct Outcome {
    /// Every design point, in run order.
    pub points: Vec<PointResult>,
    /// The last round's fit.
    pub fit: RoundFit,
    /// The verification runs at the best set: per test, the mean observables.
    pub verification: Option<BTreeMap<String, Observables>>,
    /// The best material.
    pub best_powder: Powder,
    /// The files written.
    pub files: Vec<PathBuf>,
}

impl Outcome {
    /// The design points that were measured (those the fit uses), in run order.
    pub fn measured(&self) -> impl Iterator<Item = &PointResult> {
        self.points.iter().filter(|p| p.measured())
    }
}

/// The verification runs of the material `powder` at parameter values `values`: per test,
/// per seed.
fn verify_tasks<'a>(
    cal: &'a Calibration,
    opts: &RunOptions,
    powder: &Powder,
    values: &[f64],
) -> Vec<Task<'a>> {
    let mut tasks = Vec::new();
    for test in &cal.tests {
        for &seed in &cal.seeds {
            let dir = opts
                .out
                .join("verify")
                .join(&test.name)
                .join(format!("seed-{seed}"));
            let origin = Origin::point(values);
            tasks.push(task(test, dir, powder, &cal.fidelity, seed, origin));
        }
    }
    tasks
}

/// The second round's design size: half the first's, at least the parameters + 2.
fn second_round_points(cal: &Calibration) -> usize {
    cal.points.div_ceil(2).max(cal.parameters.len() + 2)
}

/// Runs the calibration: references, design rounds, fit, verification and outputs.
pub fn run(cal: &Calibration, opts: &RunOptions, log: &Log<'_>) -> crate::Result<Outcome> {
    let p = cal.parameters.len();
    let refs = run_references(cal, opts, log)?;
    let design_seed = cal.seeds[0];
    let u1 = design::maximin_lhs(cal.points, p, design_seed);
    let mut points = run_points(cal, opts, &u1, 0, "round 1", log)?;
    let mut fit = fit_round(cal, &points, &refs)?;
    if cal.rounds >= 2 {
        // A second design in a box around the best set: twice the first valley's extent,
        // at least a fifth of every range.
        let v = &fit.valley;
        let (lo, hi): (Vec<f64>, Vec<f64>) = (0..p)
            .map(|j| {
                let half = (v.extent[j].1 - v.extent[j].0).max(0.1);
                let c = v.best.u[j];
                ((c - half).max(0.0), (c + half).min(1.0))
            })
            .unzip();
        let n2 = second_round_points(cal);
        let u2 = design::maximin_lhs_in(n2, &lo, &hi, design_seed.wrapping_add(1));
        let more = run_points(cal, opts, &u2, points.len(), "round 2", log)?;
        points.extend(more);
        fit = fit_round(cal, &points, &refs)?;
    }
    let best_values = cal.values(&fit.valley.best.u);
    let best_powder = cal.powder_at(&best_values)?;
    let verification = if cal.verify {
        let tasks = verify_tasks(cal, opts, &best_powder, &best_values);
        let obs = all_measured(
            &tasks,
            execute(&tasks, opts, "verify", "verification at the best set", log)?,
            "verification runs at the best set",
        )?;
        let n = cal.seeds.len();
        Some(
            cal.tests
                .iter()
                .enumerate()
                .map(|(i, t)| {
                    let runs: Vec<&Observables> = obs[i * n..(i + 1) * n].iter().collect();
                    (t.name.clone(), mean_of(&runs).0)
                })
                .collect(),
        )
    } else {
        None
    };
    let mut outcome = Outcome {
        points,
        fit,
        verification,
        best_powder,
        files: Vec::new(),
    };
    outcome.files = report::write_outputs(cal, &outcome, &opts.out)?;
    Ok(outcome)
}

#[cfg(test)]
mod tests;
