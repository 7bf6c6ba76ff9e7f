//! Bulk-test instruments: the rotating drum, the blade rheometer and the discharge of a bin or
//! hopper, each a machine, a procedure and its observables, run on one material at one
//! particle size. A calibration runs them over a design of material parameters and fits the
//! parameters to measured or reference observables.
//!
//! Every instrument is an [`Instrument`]: a test at fixed conditions (speeds, fill, vessel
//! size) that runs on a [`Specimen`] (a material at a particle resolution and a seed) and
//! returns named scalar observables. The same specimen and seed give the same observables on
//! any thread count.
//!
//! An instrument study file (`studies/INSTRUMENTS.md`) names one instrument kind with its
//! conditions, the particle resolution and the material ([`study`]); [`runner`] runs it for
//! every seed. A kind is one arm of [`build`], which calibration files use too.

pub mod bed;
pub(crate) mod bytes;
pub mod discharge;
mod discharge_run;
pub mod drum;
mod drum_records;
pub mod drum_regime;
pub mod drum_run;
pub mod drum_surface;
pub mod plan;
pub mod rheometer;
pub mod runner;
pub mod study;

use crate::feeder::{Fidelity, Powder};
use crate::study::checks::Ctx;
use std::collections::BTreeMap;
use std::path::Path;

/// Whether any pair of species in `t` attracts (a surface energy above zero): such a bed is
/// poured without cohesion and re-made cohesive, since particles that stick on first contact
/// jam a fill and build a loose deposit.
pub(crate) fn is_cohesive(t: &feedtwin_contact_sdk::MaterialTable) -> bool {
    (0..t.len()).any(|i| (0..t.len()).any(|j| t.interaction(i, j).surface_energy > 0.0))
}

/// `t` with every surface energy set to zero: the table a cohesive bed is poured with.
pub(crate) fn without_cohesion(t: &mut feedtwin_contact_sdk::MaterialTable) -> crate::Result<()> {
    for i in 0..t.len() {
        for j in i..t.len() {
            let without = feedtwin_contact_sdk::Interaction {
                surface_energy: 0.0,
                ..*t.interaction(i, j)
            };
            t.set(i, j, without)
                .map_err(|e| crate::Error::Conditions(e.to_string()))?;
        }
    }
    Ok(())
}

/// Named scalar observables of one test run (e.g. `flowing_angle_deg`), in name order.
pub type Observables = BTreeMap<String, f64>;

/// Reads observables written by `serde_json`, which has no NaN and writes an observable a run
/// does not give (NaN, such as a drum's flowing angle in block rotation) as `null`: `null`
/// reads back as NaN, so the record is not taken for a missing one and run again.
pub(crate) fn nan_as_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Observables, D::Error> {
    let m: BTreeMap<String, Option<f64>> = serde::Deserialize::deserialize(d)?;
    Ok(m.into_iter()
        .map(|(k, v)| (k, v.unwrap_or(f64::NAN)))
        .collect())
}

/// A material at a particle resolution, and the seed of its random bed.
#[derive(Debug, Clone, PartialEq)]
pub struct Specimen {
    /// The powder: law, density, particle–particle and particle–wall properties; its surface
    /// energies are at the 1 mm reference size and are scaled by `particles.cohesion_scale()`.
    pub powder: Powder,
    /// Particle size, shape, stiffness, time step and the cohesion rule; the durations and
    /// fill of a feeder preset are not used by an instrument.
    pub particles: Fidelity,
    /// Seed of the bed's random placement.
    pub seed: u64,
    /// Threads of the engine (the result does not depend on it).
    pub threads: usize,
}

impl Specimen {
    /// What a checkpoint of `test` on this specimen carries to be resumed: the test, powder,
    /// particles and seed as their `Debug` text, not the thread count (results do not depend
    /// on it). The feeder's `prime_min_barrels` and `prime_min_g_rev`, which no instrument
    /// reads, are left out at their default 0, as the study fingerprints leave them out, so
    /// that a checkpoint made before the keys existed resumes.
    pub(crate) fn run_key(&self, test: &dyn std::fmt::Debug) -> String {
        let mut particles = format!("{:?}", self.particles);
        if self.particles.prime_min_barrels == 0.0 {
            particles = particles.replace(", prime_min_barrels: 0.0", "");
        }
        if self.particles.prime_min_g_rev == 0.0 {
            particles = particles.replace(", prime_min_g_rev: 0.0", "");
        }
        format!("{test:?}|{:?}|{particles}|{}", self.powder, self.seed)
    }
}

/// What a run costs before it runs (`studies plan`): the spheres of its bed, its time step
/// and the steps of its stages in order. A stage that ends on a criterion (a settling, a
/// discharge that stops) is counted at its limit and marked `at_most`; a pour's time
/// ([`pour_s`]) is an estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct RunCost {
    /// Spheres of the bed.
    pub spheres: usize,
    /// Time step (s).
    pub dt_s: f64,
    /// The stages in the order run.
    pub stages: Vec<Stage>,
}

/// One stage of a run's cost.
#[derive(Debug, Clone, PartialEq)]
pub struct Stage {
    /// What it is (`settle`, `test traverse`, `5 rpm`, ...).
    pub name: String,
    /// Its steps.
    pub steps: u64,
    /// True when the stage may end sooner (the steps are its limit).
    pub at_most: bool,
}

impl Stage {
    /// A stage of `steps` steps.
    pub fn new(name: impl Into<String>, steps: u64, at_most: bool) -> Self {
        Self {
            name: name.into(),
            steps,
            at_most,
        }
    }
}

impl RunCost {
    /// Steps of the whole run.
    pub fn steps(&self) -> u64 {
        self.stages.iter().map(|s| s.steps).sum()
    }

    /// Particle-steps of the whole run, every stage at the bed's full count.
    pub fn particle_steps(&self) -> f64 {
        self.spheres as f64 * self.steps() as f64
    }

    /// True when some stage may end sooner, so the run may cost less.
    pub fn at_most(&self) -> bool {
        self.stages.iter().any(|s| s.at_most)
    }
}

/// Simulated time a pour of `n` spheres of diameter `d`, placed `gap` apart in rounds
/// `round_s` apart into `region`, takes until the last is placed. The seeded placement tries
/// each sphere at random positions until one is clear, so the first round fills about 30 % of
/// the box, below the jamming limit of random sequential addition of spheres, 0.385 (Talbot,
/// Tarjus, Van Tassel & Viot 2000, Colloids Surf. A 165, 287), which only unlimited tries
/// reach. Then the placed spheres fall from rest and each round fills the slab they have freed
/// at the top of the box, g t²/2 deep after t, so the rest, n − n₁, is placed after t with
/// 0.3 A g t²/2 = (n − n₁) v (A the box's cross-section, v a sphere's volume with its gap),
/// counted in whole rounds. Collisions slow the fall, so a pour takes longer than this (1.7 × in
/// the drum's test).
pub fn pour_s(n: usize, d: f64, gap: f64, region: feedtwin_core::Aabb, round_s: f64) -> f64 {
    let e = |k: usize| region.max[k] - region.min[k];
    let per_sphere = std::f64::consts::PI / 6.0 * (d + gap).powi(3);
    let first = (0.3 * e(0) * e(1) * e(2) / per_sphere).floor().max(1.0);
    let rest = (n as f64 - first).max(0.0);
    let t = (2.0 * rest * per_sphere / (0.3 * e(0) * e(1) * 9.81)).sqrt();
    round_s * (1.0 + (t / round_s).ceil())
}

/// Spacing of a probe bed's lattice, in diameters: each sphere just touches its six
/// neighbours, so the probe's contacts are a settled bed's.
const PROBE_SPACING: f64 = 0.999;

/// A probe's dense bed: up to `n` spheres of diameter `d` on a cubic lattice of
/// [`PROBE_SPACING`] diameters in `region`, layer by layer from its floor up, where `inside`
/// holds for the centre. Each sphere touches six, about as many as a settled bed's sphere
/// (Bernal & Mason 1960 count about six close contacts in a random packing), and the lattice's
/// solid fraction, π/6 = 0.52, is near a poured bed's, so a step of it costs what a step of the
/// settled bed does.
pub(crate) fn probe_lattice(
    n: usize,
    d: f64,
    region: feedtwin_core::Aabb,
    inside: impl Fn([f64; 3]) -> bool,
) -> Vec<feedtwin_hoppers::bed::BedSphere> {
    let a = PROBE_SPACING * d;
    let count = |k: usize| ((region.max[k] - region.min[k] - d) / a).floor().max(0.0) as usize + 1;
    let (nx, ny, nz) = (count(0), count(1), count(2));
    let mut bed = Vec::with_capacity(n);
    'fill: for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let p = [
                    region.min[0] + 0.5 * d + i as f64 * a,
                    region.min[1] + 0.5 * d + j as f64 * a,
                    region.min[2] + 0.5 * d + k as f64 * a,
                ];
                if inside(p) {
                    bed.push(feedtwin_hoppers::bed::BedSphere {
                        position: p,
                        radius: 0.5 * d,
                    });
                    if bed.len() == n {
                        break 'fill;
                    }
                }
            }
        }
    }
    bed
}

/// A bulk test at fixed conditions.
pub trait Instrument: Send + Sync {
    /// The kind as written in a study file (`drum`, `rheometer`, `discharge`).
    fn kind(&self) -> &'static str;
    /// The names of the observables [`Instrument::measure`] returns.
    fn observable_names(&self) -> Vec<String>;
    /// Runs the test on `specimen`, writing its records under `out` atomically, and returns
    /// its observables. `progress` receives the completed fraction (0 to 1).
    fn measure(
        &self,
        specimen: &Specimen,
        out: &Path,
        progress: &mut dyn FnMut(f64),
    ) -> crate::Result<Observables>;
    /// What a run on `specimen` costs before it runs ([`RunCost`]); the bed's size is
    /// checked as the run checks it.
    fn cost(&self, specimen: &Specimen) -> crate::Result<RunCost>;
    /// The engine of a run on `specimen`, cohesive as the test runs, with its walls and its
    /// bed's spheres (as many as fit) on a dense lattice ([`probe_lattice`]) inside the
    /// vessel: what a plan's probe times a few hundred steps of.
    fn probe_bed(&self, specimen: &Specimen) -> crate::Result<feedtwin_core::Simulation>;
    /// Why this instrument cannot run particles of `particles` (e.g. a shape its bed builder
    /// does not make), or nothing; a study file reports it at its `[fidelity]` table.
    fn check_particles(&self, particles: &Fidelity) -> crate::Result<()> {
        let _ = particles;
        Ok(())
    }
    /// The text of observable `name` in a table of results where its number alone would
    /// mislead (the name of a regime for its code; why a value is not reported where it is
    /// NaN), or `None` to print the number.
    fn cell(&self, name: &str, observables: &Observables) -> Option<String> {
        let _ = (name, observables);
        None
    }
}

/// The instrument kinds a study or calibration file may name, each with its own conditions.
pub const KINDS: &[&str] = &["discharge", "drum", "rheometer"];

/// The instrument of kind `kind` with conditions `keys` (the keys of `[table]`, where errors
/// are located); an unknown kind is refused at `[table] kind` with the known ones. This is
/// the registry a calibration file's `[instrument.NAME]` tables are read with.
pub fn build(
    ctx: &Ctx,
    kind: &str,
    keys: &toml::Table,
    table: &str,
) -> crate::Result<Box<dyn Instrument>> {
    Ok(match kind {
        "discharge" => Box::new(discharge::parse(ctx, table, keys)?),
        "drum" => Box::new(drum::parse(ctx, table, keys)?),
        "rheometer" => Box::new(rheometer::parse(ctx, table, keys)?),
        other => return Err(unknown_kind(ctx, other, table)),
    })
}

/// An unknown kind, refused at `[table] kind` with the known ones.
fn unknown_kind(ctx: &Ctx, kind: &str, table: &str) -> crate::Error {
    let hint = crate::study::checks::did_you_mean(kind, KINDS.iter().copied());
    ctx.err(
        table,
        "kind",
        format!(
            "[{table}] kind = \"{kind}\" is not a known instrument (known: {}){hint}",
            KINDS.join(", ")
        ),
    )
}

/// The instrument of kind `kind` of a study file, its conditions read from the file's
/// `[kind]` table of `doc` (an empty table when absent); an unknown kind is refused at
/// `[instrument] kind` with the known ones.
pub(crate) fn parse_kind(
    ctx: &Ctx,
    kind: &str,
    doc: &toml::Table,
) -> crate::Result<Box<dyn Instrument>> {
    if !KINDS.contains(&kind) {
        return Err(unknown_kind(ctx, kind, "instrument"));
    }
    let empty = toml::Table::new();
    let keys = match doc.get(kind) {
        None => &empty,
        Some(toml::Value::Table(t)) => t,
        Some(v) => {
            return Err(ctx.err(
                "",
                kind,
                format!("`{kind}` must be a table, found {}", v.type_str()),
            ));
        }
    };
    build(ctx, kind, keys, kind)
}

/// What the instruments' tests share.
#[cfg(test)]
pub(crate) mod test_support {
    use super::{Instrument, Observables, Specimen};
    use std::path::Path;

    /// Runs `t` on `sp` into `dir`, stopped (by a panic in its progress callback) at the first
    /// progress report inside `stop`, checks that the stopped run left its checkpoint
    /// `checkpoint` in `dir`, then runs it again; returns the resumed run's observables and
    /// the earliest progress it reported (a run that resumed reports none of its preparation).
    pub fn stop_and_resume(
        t: &dyn Instrument,
        sp: &Specimen,
        dir: &Path,
        stop: (f64, f64),
        checkpoint: &str,
    ) -> (Observables, f64) {
        let stopped = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            t.measure(sp, dir, &mut |p| {
                if p > stop.0 && p < stop.1 {
                    panic!("stopped at {p}");
                }
            })
        }));
        assert!(stopped.is_err(), "the run was not stopped");
        assert!(dir.join(checkpoint).exists(), "no checkpoint was left");
        let mut earliest = f64::INFINITY;
        let resumed = t
            .measure(sp, dir, &mut |p| earliest = earliest.min(p))
            .unwrap();
        assert!(
            !dir.join(checkpoint).exists(),
            "the finished run left its checkpoint"
        );
        (resumed, earliest)
    }
}

#[cfg(test)]
mod tests {
    use super::Specimen;
    use crate::feeder::{Fidelity, Powder};

    /// A run's key names its particles and seed but not the threads, and leaves the feeder's
    /// `prime_min_barrels` out only at its default, so that a checkpoint made before the key
    /// existed matches and one made with the key set does not match one without.
    #[test]
    fn a_run_key_leaves_out_the_threads_and_the_priming_wait_at_its_default() {
        let sp = |threads, barrels| {
            let mut particles = Fidelity::preset("quick").unwrap();
            particles.prime_min_barrels = barrels;
            Specimen {
                powder: Powder::median("free", 0.0),
                particles,
                seed: 3,
                threads,
            }
        };
        let test = "T";
        let base = sp(1, 0.0).run_key(&test);
        assert_eq!(base, sp(2, 0.0).run_key(&test));
        assert!(!base.contains("prime_min_barrels"), "{base}");
        assert!(!base.contains("prime_min_g_rev"), "{base}");
        assert!(
            base.contains("prime_max_s") && base.contains("feed_s"),
            "{base}"
        );
        assert!(base.ends_with("|3"), "{base}");
        let set = sp(1, 1.0).run_key(&test);
        assert!(set.contains("prime_min_barrels: 1.0"), "{set}");
        assert_ne!(base, set);
    }

    /// The probe's lattice: spheres one spacing apart (each touching its neighbours, none
    /// overlapping by more than 0.1 % of a diameter), bottom layer first, all inside, no more
    /// than asked; a pour's rounds at 30 % of the box per round.
    #[test]
    fn the_probe_lattice_is_dense_and_the_pour_counts_its_rounds() {
        let d = 1e-3;
        let region = feedtwin_core::Aabb::new([0.0; 3], [10e-3, 10e-3, 50e-3]);
        let bed = super::probe_lattice(500, d, region, |p| p[0] < 8e-3);
        assert_eq!(bed.len(), 500);
        let layer = bed.iter().filter(|b| b.position[2] < d).count();
        // 10 per row across y, 8 rows with x < 8 mm: 80 per layer (the last row starts at 7.49 mm).
        assert_eq!(layer, 80);
        assert!(bed.windows(2).all(|w| w[0].position[2] <= w[1].position[2]));
        let mut closest = f64::INFINITY;
        for (i, a) in bed.iter().enumerate() {
            assert!(a.position[0] < 8e-3);
            for b in &bed[i + 1..] {
                let r: f64 = (0..3)
                    .map(|k| (a.position[k] - b.position[k]).powi(2))
                    .sum();
                closest = closest.min(r.sqrt());
            }
        }
        assert!((closest / d - 0.999).abs() < 1e-9, "{closest}");
        // A 1 cm³ box takes 0.3 / (π/6 (1.1 mm)³) = 430 spheres of 1 mm in its first round;
        // 1000 more are in once the first have fallen t = √(2 · 1000 v / (0.3 A g)) = 68.8 ms,
        // at the round after: 0.08 s in 0.01 s rounds (970 more: 67.8 ms, the same round).
        let cube = feedtwin_core::Aabb::new([0.0; 3], [0.01; 3]);
        assert_eq!(super::pour_s(430, d, 0.1e-3, cube, 0.01), 0.01);
        assert!((super::pour_s(1430, d, 0.1e-3, cube, 0.01) - 0.08).abs() < 1e-12);
        assert!((super::pour_s(1400, d, 0.1e-3, cube, 0.01) - 0.08).abs() < 1e-12);
    }
}
