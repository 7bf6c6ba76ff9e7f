//! The calibration file (`studies/CALIBRATE.md`): parsed and checked in full before any run,
//! its measured-target CSVs read through [`super::measured`], every error located by file, line
//! and column as in study files.

use super::measured::read_measured;
use super::{Calibration, Parameter, Reference, Target, Test};
use crate::feeder::{Fidelity, Powder};
use crate::instruments::Instrument;
use crate::study::checks::{Ctx, FIDELITY_KEYS, Located, did_you_mean};
use crate::study::materials::MATERIAL_KEYS;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The instrument registry: builds the instrument of `kind` from its table's keys (`table`
/// names the table for error locations, e.g. `instrument.drum_slow`).
pub type Registry<'r> =
    dyn Fn(&Ctx, &str, &toml::Table, &str) -> crate::Result<Box<dyn Instrument>> + 'r;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileCalibration {
    calibration: FileHeader,
    #[serde(default)]
    fidelity: BTreeMap<String, toml::Value>,
    #[serde(default)]
    material: BTreeMap<String, toml::Value>,
    parameters: BTreeMap<String, FileParameter>,
    instrument: BTreeMap<String, toml::Table>,
    test: Vec<FileTest>,
    #[serde(default)]
    reference: BTreeMap<String, FileReference>,
    #[serde(default)]
    design: FileDesign,
    #[serde(default)]
    surrogate: FileSurrogate,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileHeader {
    name: String,
    #[serde(default)]
    description: String,
    #[serde(default = "one_seed")]
    seeds: Vec<u64>,
}

fn one_seed() -> Vec<u64> {
    vec![1]
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileParameter {
    min: f64,
    max: f64,
    #[serde(default)]
    log: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileTest {
    #[serde(default)]
    name: Option<String>,
    instrument: String,
    #[serde(default)]
    measured: Option<String>,
    #[serde(default)]
    reference: Option<String>,
    #[serde(default)]
    observables: Vec<String>,
    #[serde(default)]
    weight: BTreeMap<String, f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileReference {
    #[serde(default)]
    seeds: Option<Vec<u64>>,
    #[serde(default)]
    fidelity: BTreeMap<String, toml::Value>,
    #[serde(default)]
    material: BTreeMap<String, toml::Value>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileDesign {
    #[serde(default)]
    points: Option<i64>,
    #[serde(default = "one_round")]
    rounds: i64,
    #[serde(default = "yes")]
    verify: bool,
}

fn one_round() -> i64 {
    1
}

fn yes() -> bool {
    true
}

impl Default for FileDesign {
    fn default() -> Self {
        Self {
            points: None,
            rounds: 1,
            verify: true,
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileSurrogate {
    #[serde(default = "one_sigma")]
    confidence: f64,
}

/// The probability of ±1 σ of a normal distribution: the conventional "1 σ" region.
fn one_sigma() -> f64 {
    0.682_689_492
}

impl Default for FileSurrogate {
    fn default() -> Self {
        Self {
            confidence: one_sigma(),
        }
    }
}

/// An error at `key` of the `index`-th `[[test]]` (0-based), or at its header when `key` is
/// empty or not written there.
fn test_err(ctx: &Ctx, index: usize, key: &str, message: String) -> crate::Error {
    let mut seen = None;
    let mut at = (0, 0);
    for (n, raw) in ctx.text.lines().enumerate() {
        let l = raw.trim_start();
        let col = raw.len() - l.len() + 1;
        if l.starts_with('[') {
            let is_test = l.starts_with("[[") && l.trim_start_matches('[').starts_with("test]");
            if is_test {
                seen = Some(seen.map_or(0, |s: usize| s + 1));
                if seen == Some(index) {
                    at = (n + 1, col);
                    if key.is_empty() {
                        break;
                    }
                }
            } else if seen == Some(index) {
                break;
            }
            continue;
        }
        if seen == Some(index) && l.split('=').next().unwrap_or("").trim() == key {
            at = (n + 1, col);
            break;
        }
    }
    Located {
        file: ctx.file.to_string(),
        line: at.0,
        column: at.1,
        message,
    }
    .into()
}

/// Checks the keys of a `[fidelity]`-like table at `table` before the study's rule applies
/// them (the rule reports its own errors at `[fidelity]`).
fn fidelity_at(
    ctx: &Ctx,
    table: &str,
    keys: &BTreeMap<String, toml::Value>,
) -> crate::Result<Fidelity> {
    for (k, v) in keys {
        if k == "preset" {
            let Some(name) = v.as_str() else {
                return Err(ctx.err(
                    table,
                    "preset",
                    format!("[{table}] preset must be a string, found {}", v.type_str()),
                ));
            };
            if Fidelity::preset(name).is_none() {
                return Err(ctx.err(
                    table,
                    "preset",
                    format!("[{table}] {}", crate::study::checks::unknown_preset(name)),
                ));
            }
            continue;
        }
        ctx.keyed_number(table, k, v, FIDELITY_KEYS, "preset")?;
    }
    crate::study::checks::fidelity(ctx, keys).map_err(|e| {
        e.relocated(|e| {
            // Only the joint rule (sample_s against dt_s) can remain; it belongs to this table.
            let at = ctx.at(table, "sample_s", String::new());
            e.message = e.message.replace("[fidelity]", &format!("[{table}]"));
            (e.line, e.column) = (at.line, at.column);
        })
    })
}

/// A material table read: its built-in base, its other keys, and the powder they make.
type MaterialOf = (Option<String>, BTreeMap<String, toml::Value>, Powder);

/// The keys of a `[material]`-like table at `table` checked, then the powder they make.
fn material_at(
    ctx: &Ctx,
    table: &str,
    keys: &BTreeMap<String, toml::Value>,
    name: &str,
) -> crate::Result<MaterialOf> {
    let mut base = None;
    let mut rest = BTreeMap::new();
    for (k, v) in keys {
        match k.as_str() {
            "base" => {
                let b = v.as_str().unwrap_or("");
                if !crate::study::BUILTIN_MATERIALS.iter().any(|m| m.0 == b) {
                    let hint = did_you_mean(b, crate::study::BUILTIN_MATERIALS.iter().map(|m| m.0));
                    return Err(ctx.err(
                        table,
                        "base",
                        format!(
                            "[{table}] base = {v} is not a built-in material (allowed: free, intermediate, poor){hint}"
                        ),
                    ));
                }
                base = Some(b.to_string());
            }
            "law" => {
                rest.insert(k.clone(), v.clone());
            }
            _ => {
                ctx.keyed_number(table, k, v, MATERIAL_KEYS, "law")?;
                rest.insert(k.clone(), v.clone());
            }
        }
    }
    let powder = powder_of(ctx, table, base.as_deref(), &rest, name)?;
    Ok((base, rest, powder))
}

/// The powder of a built-in `base` (or the median powder) with `keys` applied, named `name`.
pub(crate) fn powder_of(
    ctx: &Ctx,
    table: &str,
    base: Option<&str>,
    keys: &BTreeMap<String, toml::Value>,
    name: &str,
) -> crate::Result<Powder> {
    // A name that is no built-in level starts from the median powder.
    let level = base.unwrap_or("median powder");
    let mut p = crate::study::materials::material(ctx, level, Some(keys)).map_err(|e| {
        e.relocated(|e| {
            // The numeric keys were checked at this table; what remains is the law's.
            let at = ctx.at(table, "law", String::new());
            e.message = e
                .message
                .replace(&format!("[materials.{level}]"), &format!("[{table}]"));
            (e.line, e.column) = (at.line, at.column);
        })
    })?;
    p.name = name.to_string();
    Ok(p)
}

/// True when `text` is TOML with a `[calibration]` table (a calibration file; a study file
/// has none).
pub fn is_calibration(text: &str) -> bool {
    text.parse::<toml::Table>()
        .is_ok_and(|t| t.get("calibration").is_some_and(toml::Value::is_table))
}

/// Parses and checks calibration text; `file` names it in errors, `dir` is where its measured
/// CSVs are looked up, `registry` builds the instruments.
pub fn parse_calibration(
    text: &str,
    file: &str,
    dir: &Path,
    registry: &Registry<'_>,
) -> crate::Result<Calibration> {
    let ctx = Ctx { text, file };
    let raw: FileCalibration = ctx.parse()?;
    if raw.calibration.seeds.is_empty() {
        return Err(ctx.err(
            "calibration",
            "seeds",
            "[calibration] seeds must list at least one seed".into(),
        ));
    }
    let name = raw.calibration.name.clone();
    let fidelity = fidelity_at(&ctx, "fidelity", &raw.fidelity)?;
    let (base, material_keys, start) = material_at(&ctx, "material", &raw.material, &name)?;
    // Parameters.
    let mut parameters = Vec::new();
    for (key, p) in &raw.parameters {
        let table = format!("parameters.{key}");
        let Some(&(_, lo, hi, unit)) = MATERIAL_KEYS.iter().find(|e| e.0 == key) else {
            let hint = did_you_mean(key, MATERIAL_KEYS.iter().map(|e| e.0));
            return Err(ctx.err(
                &table,
                "",
                format!("[{table}]: `{key}` is not a material key{hint}"),
            ));
        };
        ctx.range(&table, "min", p.min, lo, hi, unit)?;
        ctx.range(&table, "max", p.max, lo, hi, unit)?;
        if p.min >= p.max {
            return Err(ctx.err(
                &table,
                "max",
                format!(
                    "[{table}] max = {} must be greater than min = {}",
                    p.max, p.min
                ),
            ));
        }
        if p.log && p.min <= 0.0 {
            return Err(ctx.err(
                &table,
                "min",
                format!("[{table}] min = {} must be positive with log = true", p.min),
            ));
        }
        parameters.push(Parameter {
            key: key.clone(),
            min: p.min,
            max: p.max,
            log: p.log,
        });
    }
    if parameters.is_empty() {
        return Err(ctx.err(
            "calibration",
            "",
            "a calibration needs at least one [parameters.KEY] table (KEY a material key)".into(),
        ));
    }
    // Design and surrogate options.
    let p = parameters.len() as i64;
    let points = raw.design.points.unwrap_or(10 * p.max(2));
    if !(p + 2..=10_000).contains(&points) {
        return Err(ctx.err(
            "design",
            "points",
            format!(
                "[design] points = {points} is out of range (allowed: {} to 10000 for {p} parameters)",
                p + 2
            ),
        ));
    }
    if !(1..=2).contains(&raw.design.rounds) {
        return Err(ctx.err(
            "design",
            "rounds",
            format!(
                "[design] rounds = {} is out of range (allowed: 1 to 2)",
                raw.design.rounds
            ),
        ));
    }
    ctx.range(
        "surrogate",
        "confidence",
        raw.surrogate.confidence,
        0.5,
        0.999,
        "",
    )?;
    // Instruments.
    let mut instruments: BTreeMap<String, (Box<dyn Instrument>, String)> = BTreeMap::new();
    for (iname, keys) in &raw.instrument {
        let table = format!("instrument.{iname}");
        let kind = match keys.get("kind") {
            Some(toml::Value::String(s)) => s.clone(),
            Some(v) => {
                return Err(ctx.err(
                    &table,
                    "kind",
                    format!("[{table}] kind must be a string, found {}", v.type_str()),
                ));
            }
            None => {
                return Err(ctx.err(
                    &table,
                    "",
                    format!("[{table}] needs kind = \"drum\", \"rheometer\", \"discharge\", …"),
                ));
            }
        };
        let mut rest = keys.clone();
        rest.remove("kind");
        let inst = registry(&ctx, &kind, &rest, &table)?;
        instruments.insert(
            iname.clone(),
            (inst, toml::to_string(keys).unwrap_or_default()),
        );
    }
    // References.
    let mut references = BTreeMap::new();
    for (rname, r) in &raw.reference {
        let table = format!("reference.{rname}");
        let seeds = r
            .seeds
            .clone()
            .unwrap_or_else(|| raw.calibration.seeds.clone());
        if seeds.is_empty() {
            return Err(ctx.err(
                &table,
                "seeds",
                format!("[{table}] seeds must list at least one seed"),
            ));
        }
        let fidelity = fidelity_at(&ctx, &format!("{table}.fidelity"), &r.fidelity)?;
        // The reference material starts from the calibration's and overrides it.
        let mut keys: BTreeMap<String, toml::Value> = raw.material.clone();
        keys.extend(r.material.clone());
        // Its own keys first, so an error is located at its own table.
        material_at(&ctx, &format!("{table}.material"), &r.material, rname)?;
        let (_, _, powder) = material_at(&ctx, &format!("{table}.material"), &keys, rname)?;
        references.insert(
            rname.clone(),
            Reference {
                name: rname.clone(),
                fidelity,
                powder,
                seeds,
            },
        );
    }
    // Tests.
    if raw.test.is_empty() {
        return Err(ctx.err(
            "calibration",
            "",
            "a calibration needs at least one [[test]]".into(),
        ));
    }
    let mut tests: Vec<Test> = Vec::new();
    let mut used_refs = std::collections::BTreeSet::new();
    let mut owned: BTreeMap<String, (Box<dyn Instrument>, String)> = instruments;
    for (i, t) in raw.test.iter().enumerate() {
        let Some((instrument, conditions)) = owned.remove(&t.instrument) else {
            let known: Vec<&str> = raw.instrument.keys().map(String::as_str).collect();
            let used = tests.iter().any(|x| x.instrument_name == t.instrument);
            let message = if used {
                format!(
                    "[[test]] instrument = \"{}\" is already used by another test; give each test its own [instrument.NAME]",
                    t.instrument
                )
            } else {
                format!(
                    "[[test]] instrument = \"{}\" has no [instrument.{}] table{}",
                    t.instrument,
                    t.instrument,
                    did_you_mean(&t.instrument, known.iter().copied())
                )
            };
            return Err(test_err(&ctx, i, "instrument", message));
        };
        let name = t.name.clone().unwrap_or_else(|| t.instrument.clone());
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(test_err(
                &ctx,
                i,
                "name",
                format!(
                    "[[test]] name = \"{name}\" must be letters, digits, - and _ (it names a directory)"
                ),
            ));
        }
        if tests.iter().any(|x| x.name == name) {
            return Err(test_err(
                &ctx,
                i,
                "name",
                format!("[[test]] name = \"{name}\" is used twice"),
            ));
        }
        let names = instrument.observable_names();
        let check_obs = |key: &str, o: &str| -> crate::Result<()> {
            if names.iter().any(|n| n == o) {
                Ok(())
            } else {
                Err(test_err(
                    &ctx,
                    i,
                    key,
                    format!(
                        "[[test]] `{o}` is not an observable of instrument `{}` (allowed: {}){}",
                        t.instrument,
                        names.join(", "),
                        did_you_mean(o, names.iter().map(String::as_str))
                    ),
                ))
            }
        };
        for o in &t.observables {
            check_obs("observables", o)?;
        }
        for (o, w) in &t.weight {
            check_obs("weight", o)?;
            if !(w.is_finite() && *w > 0.0 && *w <= 1e6) {
                return Err(test_err(
                    &ctx,
                    i,
                    "weight",
                    format!(
                        "[[test]] weight of `{o}` = {w} is out of range (allowed: above 0 to 1e6)"
                    ),
                ));
            }
        }
        let target = match (&t.measured, &t.reference) {
            (Some(_), Some(_)) | (None, None) => {
                return Err(test_err(
                    &ctx,
                    i,
                    if t.measured.is_some() { "reference" } else { "" },
                    "[[test]] needs exactly one target: measured = \"FILE.csv\" or reference = \"NAME\"".into(),
                ));
            }
            (Some(csv), None) => {
                if !t.observables.is_empty() {
                    return Err(test_err(
                        &ctx,
                        i,
                        "observables",
                        "[[test]] observables is for a reference target; a measured CSV lists its own".into(),
                    ));
                }
                let path = dir.join(csv);
                let rows = read_measured(&path, &names)?;
                Target::Measured {
                    path: path.display().to_string(),
                    rows,
                }
            }
            (None, Some(r)) => {
                if !references.contains_key(r) {
                    return Err(test_err(
                        &ctx,
                        i,
                        "reference",
                        format!(
                            "[[test]] reference = \"{r}\" has no [reference.{r}] table{}",
                            did_you_mean(r, references.keys().map(String::as_str))
                        ),
                    ));
                }
                used_refs.insert(r.clone());
                let observables = if t.observables.is_empty() {
                    names.clone()
                } else {
                    t.observables.clone()
                };
                Target::Reference {
                    name: r.clone(),
                    observables,
                }
            }
        };
        tests.push(Test {
            name,
            instrument_name: t.instrument.clone(),
            instrument,
            conditions,
            target,
            weights: t.weight.clone(),
        });
    }
    if let Some(spare) = owned.keys().next() {
        return Err(ctx.err(
            &format!("instrument.{spare}"),
            "",
            format!("[instrument.{spare}] is not used by any [[test]]"),
        ));
    }
    if let Some(spare) = references.keys().find(|r| !used_refs.contains(*r)) {
        return Err(ctx.err(
            &format!("reference.{spare}"),
            "",
            format!("[reference.{spare}] is not used by any [[test]]"),
        ));
    }
    Ok(Calibration {
        name,
        description: raw.calibration.description,
        source: file.to_string(),
        text: text.to_string(),
        seeds: raw.calibration.seeds,
        fidelity,
        base,
        material_keys,
        start,
        parameters,
        tests,
        references,
        points: points as usize,
        rounds: raw.design.rounds as usize,
        verify: raw.design.verify,
        confidence: raw.surrogate.confidence,
    })
}
