//! The TOML schema of a study file (`studies/STUDY.md`) as serde types: what each table may
//! hold, with its defaults. Unknown keys and wrong types are refused here; ranges and names
//! are [`super::checks`]'.

use serde::Deserialize;
use std::collections::BTreeMap;

pub use crate::analysis::Requirements;
pub use crate::feeder::Outputs;
pub use crate::machines::GeometrySpec;

/// A study file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileStudy {
    pub study: FileHeader,
    pub design: FileDesign,
    #[serde(default)]
    pub geometry: FileGeometry,
    #[serde(default)]
    pub fidelity: BTreeMap<String, toml::Value>,
    #[serde(default)]
    pub materials: BTreeMap<String, BTreeMap<String, toml::Value>>,
    #[serde(default)]
    pub requirements: Requirements,
    #[serde(default)]
    pub outputs: Outputs,
}

/// `[study]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileHeader {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// The replicate seeds as listed; `None` when not given.
    #[serde(default)]
    pub seeds: Option<Vec<u64>>,
    /// The short form of `seeds = [1, ..., N]`.
    #[serde(default)]
    pub replicates: Option<i64>,
}

/// `[design]`: factor levels of a full-factorial design, or explicit points.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileDesign {
    pub kind: String,
    #[serde(default)]
    pub screw_rpm: Vec<f64>,
    #[serde(default)]
    pub ratio: Vec<f64>,
    #[serde(default)]
    pub material: Vec<String>,
    #[serde(default)]
    pub fill_pct: Vec<f64>,
    #[serde(default)]
    pub points: Vec<Point>,
}

/// One operating point of a design.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Point {
    /// Screw speed (rpm).
    pub screw_rpm: f64,
    /// Screw:agitator speed ratio.
    pub ratio: f64,
    /// Material name (a `[materials.NAME]` table or a built-in level).
    pub material: String,
    /// Initial fill level (% of the full hopper), when the design varies it; otherwise the
    /// fidelity's `fill_pct` holds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fill_pct: Option<f64>,
}

/// `[geometry]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileGeometry {
    #[serde(default = "default_geometry")]
    pub name: String,
    #[serde(default)]
    pub simplified: bool,
    #[serde(default = "default_screws")]
    pub screws: String,
    #[serde(default)]
    pub set: BTreeMap<String, f64>,
}

impl Default for FileGeometry {
    fn default() -> Self {
        Self {
            name: default_geometry(),
            simplified: false,
            screws: default_screws(),
            set: BTreeMap::new(),
        }
    }
}

fn default_screws() -> String {
    "analytic".into()
}

fn default_geometry() -> String {
    "brabender".into()
}
