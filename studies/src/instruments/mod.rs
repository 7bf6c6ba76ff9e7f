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
    /// on it). The feeder's `prime_min_barrels`, which no instrument reads, is left out at its
    /// default 0, as the study fingerprints leave it out, so that a checkpoint made before the
    /// key existed resumes.
    pub(crate) fn run_key(&self, test: &dyn std::fmt::Debug) -> String {
        let mut particles = format!("{:?}", self.particles);
        if self.particles.prime_min_barrels == 0.0 {
            particles = particles.replace(", prime_min_barrels: 0.0", "");
        }
        format!("{test:?}|{:?}|{particles}|{}", self.powder, self.seed)
    }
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
        assert!(
            base.contains("prime_max_s") && base.contains("feed_s"),
            "{base}"
        );
        assert!(base.ends_with("|3"), "{base}");
        let set = sp(1, 1.0).run_key(&test);
        assert!(set.contains("prime_min_barrels: 1.0"), "{set}");
        assert_ne!(base, set);
    }
}
