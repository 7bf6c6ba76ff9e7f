//! Instrument study files (`studies/INSTRUMENTS.md`): `[instrument]` (kind, name, seeds),
//! `[fidelity]` (the particle resolution: a preset and the particle keys), `[material]` (a
//! built-in level or the median powder, with overrides) and the kind's own table of
//! conditions. Read and checked in full before anything runs, every error located by file,
//! line and column.

use super::{Instrument, KINDS, Specimen, parse_kind};
use crate::feeder::{Fidelity, Powder};
use crate::study::checks::{self, Ctx, did_you_mean};
use crate::study::{BUILTIN_MATERIALS, materials};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The `[fidelity]` keys an instrument uses: the particle size, shape, stiffness, time step,
/// cohesion rule and the particle-count guard. The feeder's durations and fill are refused.
pub const PARTICLE_KEYS: &[&str] = &[
    "preset",
    "particle_diameter_m",
    "bisphere_spacing",
    "youngs_modulus_pa",
    "dt_s",
    "cohesion_exponent",
    "max_particles",
];

/// The top-level tables of an instrument study besides the kinds' own.
const TABLES: &[&str] = &["instrument", "fidelity", "material"];

/// A checked instrument study, ready to run.
#[derive(Clone)]
pub struct InstrumentStudy {
    /// Study name.
    pub name: String,
    /// One-paragraph description.
    pub description: String,
    /// Where it came from.
    pub source: String,
    /// Replicate seeds (each a bed of its own).
    pub seeds: Vec<u64>,
    /// The material.
    pub powder: Powder,
    /// The particle resolution.
    pub particles: Fidelity,
    /// The test at its conditions.
    pub instrument: Arc<dyn Instrument>,
    /// A digest of what makes a seed's run ([`run_digest`]): a finished seed is reused only
    /// when it is the same.
    pub digest: String,
}

impl std::fmt::Debug for InstrumentStudy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("InstrumentStudy")
            .field("name", &self.name)
            .field("kind", &self.instrument.kind())
            .field("seeds", &self.seeds)
            .finish()
    }
}

impl InstrumentStudy {
    /// The specimen of seed `seed` on `threads` engine threads.
    pub fn specimen(&self, seed: u64, threads: usize) -> Specimen {
        Specimen {
            powder: self.powder.clone(),
            particles: self.particles.clone(),
            seed,
            threads,
        }
    }

    /// Default output directory: `results/<study name>`.
    pub fn default_out(&self) -> PathBuf {
        PathBuf::from("results").join(crate::study::file_name(&self.name))
    }
}

/// True when `text` is TOML with an `[instrument]` table (an instrument study; otherwise a
/// feeder study, whose parser reports what is wrong with it).
pub fn is_instrument_study(text: &str) -> bool {
    text.parse::<toml::Table>()
        .is_ok_and(|t| t.contains_key("instrument"))
}

/// Loads and checks the instrument study at `path`.
pub fn load_instrument_study(path: &Path) -> crate::Result<InstrumentStudy> {
    let text = crate::study::read_study_file(path)?;
    parse_instrument_study(&text, &path.display().to_string())
}

/// Parses and checks instrument-study text; `file` names it in errors and is the directory
/// relative file names of the study (a bed CSV) are read from.
pub fn parse_instrument_study(text: &str, file: &str) -> crate::Result<InstrumentStudy> {
    let ctx = Ctx { text, file };
    // 1. The TOML itself.
    let doc: toml::Table = ctx.parse()?;
    // 2. The tables: the common ones and the kinds'.
    for (k, v) in &doc {
        if !TABLES.contains(&k.as_str()) && !KINDS.contains(&k.as_str()) {
            let hint = did_you_mean(k, TABLES.iter().chain(KINDS).copied());
            let (t, key) = if v.is_table() {
                (k.as_str(), "")
            } else {
                ("", k.as_str())
            };
            return Err(ctx.err(
                t,
                key,
                format!(
                    "unknown table `{k}` in an instrument study (allowed: {}, {}){hint}",
                    TABLES.join(", "),
                    KINDS.join(", ")
                ),
            ));
        }
    }
    // 3. [instrument].
    let head = sub_table(&ctx, &doc, "instrument")?;
    let mut name = None;
    let mut kind = None;
    let mut description = String::new();
    let mut seeds = vec![1];
    for (k, v) in head {
        match k.as_str() {
            "kind" => kind = Some(string(&ctx, "instrument", k, v)?),
            "name" => name = Some(string(&ctx, "instrument", k, v)?),
            "description" => description = string(&ctx, "instrument", k, v)?,
            "seeds" => seeds = seed_list(&ctx, v)?,
            other => {
                let hint = did_you_mean(other, ["kind", "name", "description", "seeds"]);
                return Err(ctx.err(
                    "instrument",
                    other,
                    format!("unknown key `{other}` in [instrument]{hint}"),
                ));
            }
        }
    }
    let need = |v: Option<String>, key: &str| {
        v.ok_or_else(|| {
            ctx.err(
                "instrument",
                "",
                format!("[instrument] needs `{key}` (a string)"),
            )
        })
    };
    let kind = need(kind, "kind")?;
    let name = need(name, "name")?;
    if !KINDS.contains(&kind.as_str()) {
        // The unknown kind's error, with the known ones.
        parse_kind(&ctx, &kind, &doc)?;
    }
    for k in KINDS {
        if *k != kind && doc.contains_key(*k) {
            return Err(ctx.err(
                k,
                "",
                format!("[{k}] is the table of kind `{k}`, but [instrument] kind = \"{kind}\""),
            ));
        }
    }
    // 4. The particle resolution.
    let over: BTreeMap<String, toml::Value> = sub_table(&ctx, &doc, "fidelity")?
        .iter()
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    if let Some(k) = over.keys().find(|k| !PARTICLE_KEYS.contains(&k.as_str())) {
        let hint = if checks::FIDELITY_KEYS.iter().any(|e| e.0 == k) {
            String::new()
        } else {
            did_you_mean(k, PARTICLE_KEYS.iter().copied())
        };
        return Err(ctx.err(
            "fidelity",
            k,
            format!(
                "[fidelity] {k} means nothing to an instrument (it uses: {}){hint}",
                PARTICLE_KEYS.join(", ")
            ),
        ));
    }
    let particles = checks::fidelity(&ctx, &over)?;
    // 5. The material.
    let powder = material(&ctx, sub_table(&ctx, &doc, "material")?)?;
    // 6. The instrument at its conditions.
    let instrument: Arc<dyn Instrument> = Arc::from(parse_kind(&ctx, &kind, &doc)?);
    if let Err(m) = instrument.check_particles(&particles) {
        let key = if over.contains_key("bisphere_spacing") {
            "bisphere_spacing"
        } else {
            ""
        };
        return Err(ctx.err("fidelity", key, format!("[fidelity] {m}")));
    }
    Ok(InstrumentStudy {
        name,
        description,
        source: file.to_string(),
        seeds,
        powder,
        particles,
        instrument,
        digest: run_digest(&doc),
    })
}

/// A digest of what makes each seed's run: the file's tables without the study's name,
/// description and seed list (and without its comments and layout), so that a seed added to
/// `seeds`, or the study renamed, reuses the seeds run before.
fn run_digest(doc: &toml::Table) -> String {
    let mut d = doc.clone();
    if let Some(toml::Value::Table(i)) = d.get_mut("instrument") {
        for k in ["seeds", "name", "description"] {
            i.remove(k);
        }
    }
    let text = toml::to_string(&d).unwrap_or_default();
    format!("{:016x}", feedtwin_core::fnv1a(text.bytes()))
}

/// `[name]` of `doc`, or an empty table.
fn sub_table<'a>(ctx: &Ctx, doc: &'a toml::Table, name: &str) -> crate::Result<&'a toml::Table> {
    static EMPTY: std::sync::OnceLock<toml::Table> = std::sync::OnceLock::new();
    match doc.get(name) {
        None => Ok(EMPTY.get_or_init(toml::Table::new)),
        Some(toml::Value::Table(t)) => Ok(t),
        Some(v) => Err(ctx.err(
            "",
            name,
            format!("`{name}` must be a table, found {}", v.type_str()),
        )),
    }
}

/// The string value of `key` in `[table]`.
pub(crate) fn string(ctx: &Ctx, table: &str, key: &str, v: &toml::Value) -> crate::Result<String> {
    v.as_str().map(str::to_string).ok_or_else(|| {
        ctx.err(
            table,
            key,
            format!("[{table}] {key} must be a string, found {}", v.type_str()),
        )
    })
}

fn seed_list(ctx: &Ctx, v: &toml::Value) -> crate::Result<Vec<u64>> {
    let bad = |m: &str| ctx.err("instrument", "seeds", format!("[instrument] seeds {m}"));
    let arr = v
        .as_array()
        .ok_or_else(|| bad("must be a list of non-negative integers"))?;
    if arr.is_empty() {
        return Err(bad("must list at least one seed"));
    }
    let mut out = Vec::new();
    for s in arr {
        match s.as_integer() {
            Some(i) if i >= 0 => {
                if out.contains(&(i as u64)) {
                    return Err(bad(&format!("lists {i} twice")));
                }
                out.push(i as u64)
            }
            _ => return Err(bad(&format!("must be non-negative integers, found {s}"))),
        }
    }
    Ok(out)
}

/// `[material]`: `base` (a built-in level; the median powder without it), then any material
/// key and `law`, as in a feeder study's `[materials.NAME]`.
fn material(ctx: &Ctx, t: &toml::Table) -> crate::Result<Powder> {
    let mut keys: BTreeMap<String, toml::Value> =
        t.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
    let (name, gamma) = match keys.remove("base") {
        None => ("median".to_string(), 0.001),
        Some(v) => {
            let b = string(ctx, "material", "base", &v)?;
            let Some(&(n, g)) = BUILTIN_MATERIALS.iter().find(|m| m.0 == b) else {
                let hint = did_you_mean(&b, BUILTIN_MATERIALS.iter().map(|m| m.0));
                return Err(ctx.err(
                    "material",
                    "base",
                    format!(
                        "[material] base = \"{b}\" is not a built-in level (allowed: {}){hint}",
                        BUILTIN_MATERIALS
                            .iter()
                            .map(|m| m.0)
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ));
            };
            (n.to_string(), g)
        }
    };
    let mut p = Powder::median(&name, gamma);
    materials::apply(ctx, "material", &mut p, &keys)?;
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    const DRUM: &str = r#"
[instrument]
kind = "drum"
name = "d"
seeds = [1]

[fidelity]
preset = "quick"

[material]
base = "poor"
surface_energy_j_m2 = 0.5

[drum]
rpm = [60]
"#;

    /// A seed added, the study renamed or a comment changed keeps the digest, so the seeds run
    /// before are reused; a changed material value or condition changes it.
    #[test]
    fn the_digest_is_what_makes_a_seed_run() {
        let d = |t: &str| parse_instrument_study(t, "t.toml").unwrap().digest;
        let base = d(DRUM);
        let more = DRUM
            .replace("seeds = [1]", "seeds = [1, 2, 3]")
            .replace("name = \"d\"", "name = \"e\"\ndescription = \"x\"")
            .replace("[drum]", "# the speed\n[drum]");
        assert_eq!(d(&more), base);
        assert_ne!(d(&DRUM.replace("= 0.5", "= 0.25")), base);
        assert_ne!(d(&DRUM.replace("[60]", "[30]")), base);
    }
}
