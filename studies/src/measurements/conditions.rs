//! The operating conditions of a measured run: the TOML file beside its CSV, its keys and
//! their ranges, parsed and checked with every error located in the file.

use super::at;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What kind of balance produced the net mass.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ScaleKind {
    /// A catch scale under the outlet: the net mass rises as powder is fed.
    Catch,
    /// A loss-in-weight feeder on load cells: the net mass falls as powder is fed.
    LossInWeight,
}

/// The operating conditions of one measured run (the TOML beside the CSV).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Conditions {
    /// Screw speed (rpm).
    pub screw_rpm: f64,
    /// Screw:agitator speed ratio (given, or screw rpm / agitator rpm).
    pub ratio: f64,
    /// Material name, as in the study's design.
    pub material: String,
    /// Hopper fill level at the start of the record (% of the full hopper, seed Eq. 2).
    pub initial_fill_pct: f64,
    /// Powder mass of the full hopper (kg), to turn delivered mass into fill level.
    pub hopper_capacity_kg: f64,
    /// The balance.
    pub scale: ScaleKind,
    /// Standard deviation of the load-cell noise (kg); estimated from the data when absent.
    pub noise_sd_kg: Option<f64>,
    /// Start-up at the head of the record (s from its first sample) left out of every
    /// observable, because the feeder was not yet at steady flow; the comparison's default
    /// (0.1 s) when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub startup_s: Option<f64>,
    /// Blades of the feeder's agitator; absent, the compared model's count, or the Brabender's
    /// default ([`default_agitator_blades`]) without a model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub agitator_blades: Option<u32>,
    /// Free text.
    pub notes: String,
}

impl Conditions {
    /// Agitator revolutions per second.
    pub fn agitator_rev_s(&self) -> f64 {
        self.screw_rpm / self.ratio / 60.0
    }

    /// Blades of the agitator: the given count, or [`default_agitator_blades`].
    pub fn blades(&self) -> f64 {
        self.agitator_blades
            .map_or_else(default_agitator_blades, f64::from)
    }

    /// Agitator blade-passing frequency (Hz): blades × agitator rev/s.
    pub fn blade_freq_hz(&self) -> f64 {
        self.blades() * self.agitator_rev_s()
    }
}

/// The Brabender's default blade count (its `agitator_blades` dimension).
pub fn default_agitator_blades() -> f64 {
    feedtwin_brabender::dimensions().get("agitator_blades")
}

/// The TOML keys of a conditions file, with allowed ranges and units.
pub const CONDITION_KEYS: &[(&str, f64, f64, &str)] = &[
    ("screw_rpm", 1.0, 600.0, "rpm"),
    ("ratio", 0.5, 200.0, ""),
    ("agitator_rpm", 0.01, 600.0, "rpm"),
    ("initial_fill_pct", 0.01, 100.0, "%"),
    ("hopper_capacity_kg", 1e-6, 1e4, "kg"),
    ("noise_sd_kg", 0.0, 10.0, "kg"),
    ("startup_s", 0.0, 3600.0, "s"),
    ("agitator_blades", 1.0, 12.0, ""),
];

/// Line and column of `key =` in a TOML text (1, 1 when not found).
fn locate(text: &str, key: &str) -> (usize, usize) {
    for (n, raw) in text.lines().enumerate() {
        let l = raw.trim_start();
        if l.split('=').next().is_some_and(|k| k.trim() == key) && l.contains('=') {
            return (n + 1, raw.len() - l.len() + 1);
        }
    }
    (1, 1)
}

/// Parses a conditions TOML (`[conditions]` table); `file` names it in errors.
pub fn parse_conditions(text: &str, file: &Path) -> crate::Result<Conditions> {
    let value: toml::Table = toml::from_str(text).map_err(|e| {
        let (line, column) = e.span().map_or((1, 1), |s| {
            let before = &text[..s.start.min(text.len())];
            (
                before.matches('\n').count() + 1,
                before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1,
            )
        });
        at(file, line, column, e.message().trim().to_string())
    })?;
    let Some(toml::Value::Table(c)) = value.get("conditions") else {
        return Err(at(file, 1, 1, "missing the [conditions] table".into()));
    };
    let err = |key: &str, m: String| {
        let (l, c) = locate(text, key);
        at(file, l, c, m)
    };
    let num = |key: &str| -> crate::Result<Option<f64>> {
        let Some(v) = c.get(key) else { return Ok(None) };
        let x = match v {
            toml::Value::Float(f) => *f,
            toml::Value::Integer(i) => *i as f64,
            other => {
                return Err(err(
                    key,
                    format!("{key} must be a number, found {}", other.type_str()),
                ));
            }
        };
        let &(_, lo, hi, unit) = CONDITION_KEYS
            .iter()
            .find(|k| k.0 == key)
            .expect("keys come from CONDITION_KEYS");
        if !(x.is_finite() && x >= lo && x <= hi) {
            return Err(err(
                key,
                format!("{key} = {x} is out of range (allowed: {lo} to {hi} {unit})"),
            ));
        }
        Ok(Some(x))
    };
    let known: Vec<&str> = CONDITION_KEYS
        .iter()
        .map(|k| k.0)
        .chain(["material", "scale", "notes"])
        .collect();
    for k in c.keys() {
        if !known.contains(&k.as_str()) {
            return Err(err(
                k,
                format!(
                    "unknown key `{k}` in [conditions] (known: {})",
                    known.join(", ")
                ),
            ));
        }
    }
    let screw_rpm = num("screw_rpm")?
        .ok_or_else(|| err("screw_rpm", "[conditions] needs screw_rpm (rpm)".into()))?;
    let ratio = match (num("ratio")?, num("agitator_rpm")?) {
        (Some(r), None) => r,
        (None, Some(a)) => screw_rpm / a,
        (Some(_), Some(_)) => {
            return Err(err(
                "agitator_rpm",
                "give either ratio or agitator_rpm, not both".into(),
            ));
        }
        (None, None) => {
            return Err(err(
                "screw_rpm",
                "[conditions] needs ratio or agitator_rpm".into(),
            ));
        }
    };
    let initial_fill_pct = num("initial_fill_pct")?.ok_or_else(|| {
        err(
            "initial_fill_pct",
            "[conditions] needs initial_fill_pct (%)".into(),
        )
    })?;
    let hopper_capacity_kg = num("hopper_capacity_kg")?.ok_or_else(|| {
        err(
            "hopper_capacity_kg",
            "[conditions] needs hopper_capacity_kg (kg)".into(),
        )
    })?;
    let noise_sd_kg = num("noise_sd_kg")?;
    let startup_s = num("startup_s")?;
    let agitator_blades = match num("agitator_blades")? {
        Some(b) if b.fract() != 0.0 => {
            return Err(err(
                "agitator_blades",
                format!("agitator_blades = {b} must be a whole number"),
            ));
        }
        b => b.map(|b| b as u32),
    };
    let string = |key: &str| match c.get(key) {
        None => Ok(None),
        Some(toml::Value::String(s)) => Ok(Some(s.clone())),
        Some(v) => Err(err(
            key,
            format!("{key} must be a string, found {}", v.type_str()),
        )),
    };
    let material =
        string("material")?.ok_or_else(|| err("material", "[conditions] needs material".into()))?;
    let scale = match string("scale")?.as_deref() {
        None | Some("catch") => ScaleKind::Catch,
        Some("loss-in-weight") => ScaleKind::LossInWeight,
        Some(other) => {
            return Err(err(
                "scale",
                format!("scale = \"{other}\" is not known (allowed: catch, loss-in-weight)"),
            ));
        }
    };
    Ok(Conditions {
        screw_rpm,
        ratio,
        material,
        initial_fill_pct,
        hopper_capacity_kg,
        scale,
        noise_sd_kg,
        startup_s,
        agitator_blades,
        notes: string("notes")?.unwrap_or_default(),
    })
}
