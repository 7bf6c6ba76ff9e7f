//! The checks of a study file beyond its schema: every error located by file, line and
//! column, unknown keys with the nearest known one, values against their allowed ranges, and
//! the fidelity, requirements and machine of the study.

use super::schema::{FileGeometry, GeometrySpec, Requirements};
use crate::feeder::{Fidelity, ParticleShape, fidelity::PRESETS};
use std::collections::BTreeMap;

pub use crate::error::Located;

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// The line and column of `key = ...` inside table `[table]` (or anywhere when not found).
fn locate(text: &str, table: &str, key: &str) -> (usize, usize) {
    let mut in_table = table.is_empty();
    let mut fallback = (0, 0);
    for (n, raw) in text.lines().enumerate() {
        let l = raw.trim_start();
        if l.starts_with('[') {
            let name = l
                .trim_start_matches('[')
                .split(']')
                .next()
                .unwrap_or("")
                .trim();
            in_table = name == table;
            // An empty key asks for the table's own header line.
            if in_table && key.is_empty() {
                return (n + 1, raw.len() - l.len() + 1);
            }
            continue;
        }
        let k = l.split('=').next().unwrap_or("").trim();
        if k == key {
            let col = raw.len() - l.len() + 1;
            if in_table {
                return (n + 1, col);
            }
            if fallback.0 == 0 {
                fallback = (n + 1, col);
            }
        }
    }
    fallback
}

/// The text of the file at `path`, or an error at the file as a whole naming the `what` that
/// cannot be read.
pub(crate) fn read_text(path: &std::path::Path, what: &str) -> crate::Result<String> {
    std::fs::read_to_string(path).map_err(|e| {
        Located {
            file: path.display().to_string(),
            line: 0,
            column: 0,
            message: format!("cannot read the {what}: {e}"),
        }
        .into()
    })
}

/// "; did you mean `x`?" for the known name closest to `key`, or nothing.
pub(crate) fn did_you_mean<'a>(key: &str, known: impl IntoIterator<Item = &'a str>) -> String {
    feedtwin_geometry::nearest(key, known)
        .map_or(String::new(), |n| format!("; did you mean `{n}`?"))
}

/// Adds "did you mean" to serde's unknown-field messages.
fn improve(message: &str) -> String {
    let m = message.trim();
    if let Some(rest) = m.strip_prefix("unknown field `")
        && let Some((key, tail)) = rest.split_once('`')
    {
        let known: Vec<&str> = tail.split('`').skip(1).step_by(2).collect();
        if let Some(n) = feedtwin_geometry::nearest(key, known.iter().copied()) {
            return format!("{m}; did you mean `{n}`?");
        }
    }
    m.to_string()
}

/// The text being checked and its name, which every error is located in.
pub struct Ctx<'a> {
    /// The file's text.
    pub text: &'a str,
    /// The file's name as errors show it.
    pub file: &'a str,
}

/// A table of keys with their allowed ranges and units.
pub type KeyTable = [(&'static str, f64, f64, &'static str)];

impl Ctx<'_> {
    /// The text parsed into the schema type `T`, serde's errors located.
    pub fn parse<T: serde::de::DeserializeOwned>(&self) -> crate::Result<T> {
        toml::from_str(self.text).map_err(|e| {
            let (line, column) = e.span().map_or((0, 0), |s| line_col(self.text, s.start));
            Located {
                file: self.file.to_string(),
                line,
                column,
                message: improve(e.message()),
            }
            .into()
        })
    }

    /// An error at `key` of `[table]` (its header when `key` is empty).
    pub fn err(&self, table: &str, key: &str, message: String) -> crate::Error {
        self.at(table, key, message).into()
    }

    /// The place of `key` in `[table]` (its header when `key` is empty), with `message`.
    pub fn at(&self, table: &str, key: &str, message: String) -> Located {
        let (line, column) = locate(self.text, table, key);
        Located {
            file: self.file.to_string(),
            line,
            column,
            message,
        }
    }

    /// `v` of `key` in `[table]` within `lo..=hi` (in `unit`).
    pub fn range(
        &self,
        table: &str,
        key: &str,
        v: f64,
        lo: f64,
        hi: f64,
        unit: &str,
    ) -> crate::Result<()> {
        if v.is_finite() && v >= lo && v <= hi {
            Ok(())
        } else {
            Err(self.err(
                table,
                key,
                format!("[{table}] {key} = {v} is out of range (allowed: {lo} to {hi} {unit})"),
            ))
        }
    }

    /// The number `v` of key `k` in `[table]`, checked against `keys` (unknown key with the
    /// nearest of `keys` and `other`, wrong type, out of range).
    pub fn keyed_number(
        &self,
        table: &str,
        k: &str,
        v: &toml::Value,
        keys: &KeyTable,
        other: &'static str,
    ) -> crate::Result<f64> {
        let Some(&(_, lo, hi, unit)) = keys.iter().find(|e| e.0 == k) else {
            let hint = did_you_mean(k, keys.iter().map(|e| e.0).chain([other]));
            return Err(self.err(table, k, format!("unknown key `{k}` in [{table}]{hint}")));
        };
        let x = number(v).ok_or_else(|| {
            self.err(
                table,
                k,
                format!("[{table}] {k} must be a number, found {}", v.type_str()),
            )
        })?;
        self.range(table, k, x, lo, hi, unit)?;
        Ok(x)
    }
}

fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// Most replicates `[study] replicates` may ask for.
pub const MAX_REPLICATES: i64 = 100;

/// The replicate seeds of `[study]`: the listed `seeds`, or `1..=replicates`, or `[1]` when
/// neither is given; both at once, an empty list, a repeated seed or a count outside
/// 1-[`MAX_REPLICATES`] is an error.
pub(crate) fn seeds(
    ctx: &Ctx,
    seeds: Option<&[u64]>,
    replicates: Option<i64>,
) -> crate::Result<Vec<u64>> {
    match (seeds, replicates) {
        (Some(_), Some(_)) => Err(ctx.err(
            "study",
            "replicates",
            "[study] give either seeds or replicates, not both (replicates = N stands for \
             seeds = [1, ..., N])"
                .into(),
        )),
        (Some([]), None) => Err(ctx.err(
            "study",
            "seeds",
            "[study] seeds must list at least one seed".into(),
        )),
        (Some(s), None) => {
            // A repeated seed repeats a run exactly: a replicate without scatter would
            // shrink the confidence intervals and the pure error to nothing.
            if let Some(k) = (1..s.len()).find(|&k| s[..k].contains(&s[k])) {
                return Err(ctx.err(
                    "study",
                    "seeds",
                    format!(
                        "[study] seeds lists {} twice; each replicate needs its own seed",
                        s[k]
                    ),
                ));
            }
            Ok(s.to_vec())
        }
        (None, Some(n)) => {
            if !(1..=MAX_REPLICATES).contains(&n) {
                return Err(ctx.err(
                    "study",
                    "replicates",
                    format!(
                        "[study] replicates = {n} is out of range (allowed: 1 to \
                         {MAX_REPLICATES})"
                    ),
                ));
            }
            Ok((1..=n as u64).collect())
        }
        (None, None) => Ok(vec![1]),
    }
}

/// Fidelity keys a study may override, with their allowed ranges and units.
pub const FIDELITY_KEYS: &KeyTable = &[
    ("particle_diameter_m", 0.2e-3, 6.0e-3, "m"),
    ("youngs_modulus_pa", 1.0e5, 1.0e11, "Pa"),
    ("dt_s", 1.0e-8, 1.0e-3, "s"),
    ("fill_pct", 0.1, 100.0, "%"),
    ("settle_s", 0.0, 10.0, "s"),
    ("prime_max_s", 0.0, 600.0, "s"),
    ("prime_min_barrels", 0.0, 10.0, "barrel lengths"),
    ("prime_min_g_rev", 0.0, 100.0, "g/rev"),
    ("feed_s", 0.01, 3600.0, "s"),
    ("sample_s", 1.0e-4, 1.0, "s"),
    ("flow_window_s", 1.0e-3, 10.0, "s"),
    ("startup_s", 0.0, 600.0, "s"),
    ("checkpoint_s", 0.0, 3600.0, "s"),
    ("vtk_s", 0.0, 3600.0, "s"),
    ("bands", 1.0, 20.0, ""),
    ("max_particles", 1.0, 1.0e9, ""),
    ("bisphere_spacing", 0.0, 1.0, "diameters"),
    ("cohesion_exponent", 0.0, 2.0, ""),
];

/// The fidelity of `[fidelity]`: its preset with the other keys applied.
pub(crate) fn fidelity(ctx: &Ctx, over: &BTreeMap<String, toml::Value>) -> crate::Result<Fidelity> {
    let mut f = preset_of(ctx, over)?;
    apply_fidelity(ctx, &mut f, over)?;
    Ok(f)
}

fn apply_fidelity(
    ctx: &Ctx,
    f: &mut Fidelity,
    over: &BTreeMap<String, toml::Value>,
) -> crate::Result<()> {
    for (k, v) in over {
        if k == "preset" {
            continue;
        }
        let x = ctx.keyed_number("fidelity", k, v, FIDELITY_KEYS, "preset")?;
        match k.as_str() {
            "particle_diameter_m" => f.particle_diameter_m = x,
            "youngs_modulus_pa" => f.youngs_modulus_pa = x,
            "dt_s" => f.dt_s = x,
            "fill_pct" => f.fill_pct = x,
            "settle_s" => f.settle_s = x,
            "prime_max_s" => f.prime_max_s = x,
            "prime_min_barrels" => f.prime_min_barrels = x,
            "prime_min_g_rev" => f.prime_min_g_rev = x,
            "feed_s" => f.feed_s = x,
            "sample_s" => f.sample_s = x,
            "flow_window_s" => f.flow_window_s = x,
            "startup_s" => f.startup_s = x,
            "checkpoint_s" => f.checkpoint_s = x,
            "vtk_s" => f.vtk_s = x,
            "bands" => f.bands = x as u32,
            "max_particles" => f.max_particles = x as usize,
            "cohesion_exponent" => f.cohesion_exponent = x,
            "bisphere_spacing" => {
                f.shape = if x > 0.0 {
                    ParticleShape::Bisphere { spacing: x }
                } else {
                    ParticleShape::Sphere
                }
            }
            _ => unreachable!("every key of FIDELITY_KEYS is handled"),
        }
        f.name = format!("{}+custom", f.name.trim_end_matches("+custom"));
    }
    if f.sample_s < 10.0 * f.dt_s {
        return Err(ctx.err(
            "fidelity",
            "sample_s",
            format!(
                "[fidelity] sample_s = {} must be at least 10 × dt_s = {}",
                f.sample_s,
                10.0 * f.dt_s
            ),
        ));
    }
    Ok(())
}

/// The message for a preset name that is not one.
pub(crate) fn unknown_preset(name: &str) -> String {
    format!(
        "unknown fidelity preset `{name}` (allowed: {})",
        PRESETS.join(", ")
    )
}

fn preset_of(ctx: &Ctx, over: &BTreeMap<String, toml::Value>) -> crate::Result<Fidelity> {
    let name = match over.get("preset") {
        None => "quick".to_string(),
        Some(toml::Value::String(s)) => s.clone(),
        Some(v) => {
            return Err(ctx.err(
                "fidelity",
                "preset",
                format!("[fidelity] preset must be a string, found {}", v.type_str()),
            ));
        }
    };
    Fidelity::preset(&name).ok_or_else(|| ctx.err("fidelity", "preset", unknown_preset(&name)))
}

/// `[requirements]`: a non-empty flow window and a non-negative deviation.
pub(crate) fn requirements(ctx: &Ctx, r: &Requirements) -> crate::Result<()> {
    let t = "requirements";
    ctx.range(t, "flow_min_kg_h", r.flow_min_kg_h, 0.0, 1.0e4, "kg/h")?;
    ctx.range(
        t,
        "flow_max_kg_h",
        r.flow_max_kg_h,
        r.flow_min_kg_h,
        1.0e4,
        "kg/h",
    )?;
    ctx.range(t, "sd_max_kg_h", r.sd_max_kg_h, 0.0, 1.0e4, "kg/h")
}

/// `[geometry]` as a machine that builds: a known name, screws kind and dimension overrides.
pub(crate) fn geometry(ctx: &Ctx, g: &FileGeometry) -> crate::Result<GeometrySpec> {
    let analytic_screws = match g.screws.as_str() {
        "mesh" => false,
        "analytic" => true,
        other => {
            return Err(ctx.err(
                "geometry",
                "screws",
                format!("[geometry] screws = \"{other}\" is not known (allowed: mesh, analytic)"),
            ));
        }
    };
    let spec = GeometrySpec {
        name: g.name.clone(),
        simplified: g.simplified,
        analytic_screws,
        set: g.set.iter().map(|(k, v)| (k.clone(), *v)).collect(),
    };
    crate::machines::check(&spec).map_err(|e| {
        let key = match &e {
            crate::Error::Geometry { key: Some(k), .. } => k.clone(),
            _ => "name".to_string(),
        };
        let table = if key == "name" {
            "geometry"
        } else {
            "geometry.set"
        };
        ctx.err(table, &key, format!("[{table}] {e}"))
    })?;
    Ok(spec)
}
