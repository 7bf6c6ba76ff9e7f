//! Study files: the TOML schema of `studies/STUDY.md`, loaded and checked in full (unknown keys
//! with the nearest known one, wrong types, values out of range, missing files, each named by
//! file, line and column) before any simulation starts, and expanded into scenarios.

use crate::feeder::{Fidelity, Powder, Scenario, fidelity::PRESETS};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The embedded default study (`examples/quick.toml`), run by `studies run` without a file.
pub const DEFAULT_STUDY: &str = include_str!("../../examples/quick.toml");

/// A study-file error, located in its file.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("{file}:{line}:{column}: {message}")]
pub struct StudyError {
    /// File name.
    pub file: String,
    /// Line (1-based; 0 when not known).
    pub line: usize,
    /// Column (1-based).
    pub column: usize,
    /// What is wrong and what is allowed.
    pub message: String,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileStudy {
    study: FileHeader,
    design: FileDesign,
    #[serde(default)]
    geometry: FileGeometry,
    #[serde(default)]
    fidelity: BTreeMap<String, toml::Value>,
    #[serde(default)]
    materials: BTreeMap<String, BTreeMap<String, toml::Value>>,
    #[serde(default)]
    requirements: Requirements,
    #[serde(default)]
    outputs: Outputs,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileHeader {
    name: String,
    #[serde(default)]
    description: String,
    #[serde(default = "default_seeds")]
    seeds: Vec<u64>,
}

fn default_seeds() -> Vec<u64> {
    vec![1]
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileDesign {
    kind: String,
    #[serde(default)]
    screw_rpm: Vec<f64>,
    #[serde(default)]
    ratio: Vec<f64>,
    #[serde(default)]
    material: Vec<String>,
    #[serde(default)]
    fill_pct: Vec<f64>,
    #[serde(default)]
    points: Vec<Point>,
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

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileGeometry {
    #[serde(default = "default_geometry")]
    name: String,
    #[serde(default)]
    simplified: bool,
    #[serde(default = "default_screws")]
    screws: String,
    #[serde(default)]
    set: BTreeMap<String, f64>,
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

/// Requirements of the favourable operating window (seed case study: 25-30 kg/h, sd ≤ 2 kg/h).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Requirements {
    /// Lowest acceptable mean mass flow (kg/h).
    pub flow_min_kg_h: f64,
    /// Highest acceptable mean mass flow (kg/h).
    pub flow_max_kg_h: f64,
    /// Largest acceptable standard deviation of the mass flow (kg/h).
    pub sd_max_kg_h: f64,
}

impl Default for Requirements {
    fn default() -> Self {
        Self {
            flow_min_kg_h: 25.0,
            flow_max_kg_h: 30.0,
            sd_max_kg_h: 2.0,
        }
    }
}

/// What to write besides the always-written CSV and JSON results.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Outputs {
    /// PNG plots per scenario and per study.
    #[serde(default = "yes")]
    pub plots: bool,
    /// VTK snapshots of particles and walls.
    #[serde(default = "yes")]
    pub vtk: bool,
}

fn yes() -> bool {
    true
}

impl Default for Outputs {
    fn default() -> Self {
        Self {
            plots: true,
            vtk: true,
        }
    }
}

/// The machine of a study.
#[derive(Debug, Clone, PartialEq, serde::Serialize, Deserialize)]
pub struct GeometrySpec {
    /// Builder name (`brabender`, ...).
    pub name: String,
    /// The simplified (partial) domain with a dividing wall.
    pub simplified: bool,
    /// Screws as exact helical surfaces (`screws = "analytic"`) instead of triangle meshes.
    #[serde(default)]
    pub analytic_screws: bool,
    /// Dimension overrides, key → value in the key's unit.
    pub set: Vec<(String, f64)>,
}

/// A checked study, ready to run.
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    /// Study name.
    pub name: String,
    /// One-paragraph description.
    pub description: String,
    /// Where it came from (file path, or `<embedded quick study>`).
    pub source: String,
    /// Machine.
    pub geometry: GeometrySpec,
    /// Fidelity (preset plus overrides).
    pub fidelity: Fidelity,
    /// Materials by name.
    pub materials: BTreeMap<String, Powder>,
    /// Design points in order.
    pub points: Vec<Point>,
    /// Replicate seeds.
    pub seeds: Vec<u64>,
    /// Window requirements.
    pub requirements: Requirements,
    /// Outputs.
    pub outputs: Outputs,
    /// Fidelity override keys given in the file (reapplied when the preset changes).
    fidelity_overrides: BTreeMap<String, toml::Value>,
}

/// The built-in material levels of the seed's design (Table 5): free, intermediate and poor
/// flowing (ffc about 7, 3 and 1) through the JKR surface energy at the 1 mm reference size.
pub const BUILTIN_MATERIALS: &[(&str, f64)] =
    &[("free", 0.001), ("intermediate", 0.08), ("poor", 0.25)];

/// Loads and checks the study file at `path`.
pub fn load_study(path: &Path) -> Result<Study, StudyError> {
    let text = std::fs::read_to_string(path).map_err(|e| StudyError {
        file: path.display().to_string(),
        line: 0,
        column: 0,
        message: format!("cannot read the study file: {e}"),
    })?;
    parse_study(&text, &path.display().to_string())
}

/// The embedded quick study.
pub fn default_study() -> Study {
    parse_study(DEFAULT_STUDY, "<embedded quick study>").expect("the embedded study is valid")
}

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

fn nearest<'a>(key: &str, known: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    known
        .into_iter()
        .map(|k| (feedtwin_geometry::edit_distance(k, key), k))
        .min()
        .filter(|(d, k)| *d <= (k.len().max(key.len()) / 3).max(2))
        .map(|(_, k)| k)
}

/// Adds "did you mean" to serde's unknown-field messages.
fn improve(message: &str) -> String {
    let m = message.trim();
    if let Some(rest) = m.strip_prefix("unknown field `")
        && let Some((key, tail)) = rest.split_once('`')
    {
        let known: Vec<&str> = tail.split('`').skip(1).step_by(2).collect();
        if let Some(n) = nearest(key, known.iter().copied()) {
            return format!("{m}; did you mean `{n}`?");
        }
    }
    m.to_string()
}

struct Ctx<'a> {
    text: &'a str,
    file: &'a str,
}

impl Ctx<'_> {
    fn err(&self, table: &str, key: &str, message: String) -> StudyError {
        let (line, column) = locate(self.text, table, key);
        StudyError {
            file: self.file.to_string(),
            line,
            column,
            message,
        }
    }

    fn range(
        &self,
        table: &str,
        key: &str,
        v: f64,
        lo: f64,
        hi: f64,
        unit: &str,
    ) -> Result<(), StudyError> {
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
}

/// A table of keys with their allowed ranges and units.
type KeyTable = [(&'static str, f64, f64, &'static str)];

impl Ctx<'_> {
    /// The number `v` of key `k` in `[table]`, checked against `keys` (unknown key with the
    /// nearest of `keys` and `other`, wrong type, out of range).
    fn keyed_number(
        &self,
        table: &str,
        k: &str,
        v: &toml::Value,
        keys: &KeyTable,
        other: &'static str,
    ) -> Result<f64, StudyError> {
        let Some(&(_, lo, hi, unit)) = keys.iter().find(|e| e.0 == k) else {
            let known = keys.iter().map(|e| e.0).chain([other]);
            let hint =
                nearest(k, known).map_or(String::new(), |n| format!("; did you mean `{n}`?"));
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

/// Fidelity keys a study may override, with their allowed ranges and units.
pub const FIDELITY_KEYS: &KeyTable = &[
    ("particle_diameter_m", 0.2e-3, 6.0e-3, "m"),
    ("youngs_modulus_pa", 1.0e5, 1.0e11, "Pa"),
    ("dt_s", 1.0e-8, 1.0e-3, "s"),
    ("fill_pct", 0.1, 100.0, "%"),
    ("settle_s", 0.0, 10.0, "s"),
    ("prime_max_s", 0.0, 600.0, "s"),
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

/// Material keys with ranges and units (particle–particle, then `wall_` particle–wall).
pub const MATERIAL_KEYS: &KeyTable = &[
    ("surface_energy_j_m2", 0.0, 10.0, "J/m²"),
    ("sliding_friction", 0.0, 2.0, ""),
    ("rolling_friction", 0.0, 1.0, ""),
    ("restitution", 0.01, 1.0, ""),
    ("wall_surface_energy_j_m2", 0.0, 10.0, "J/m²"),
    ("wall_sliding_friction", 0.0, 2.0, ""),
    ("wall_rolling_friction", 0.0, 1.0, ""),
    ("wall_restitution", 0.01, 1.0, ""),
    ("density_kg_m3", 100.0, 20000.0, "kg/m³"),
    ("poisson_ratio", 0.0, 0.49, ""),
    ("wall_youngs_modulus_pa", 0.0, 1.0e12, "Pa"),
];

fn apply_fidelity(
    ctx: &Ctx,
    f: &mut Fidelity,
    over: &BTreeMap<String, toml::Value>,
) -> Result<(), StudyError> {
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
                    crate::feeder::ParticleShape::Bisphere { spacing: x }
                } else {
                    crate::feeder::ParticleShape::Sphere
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

fn preset_of(ctx: &Ctx, over: &BTreeMap<String, toml::Value>) -> Result<Fidelity, StudyError> {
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
    Fidelity::preset(&name).ok_or_else(|| {
        ctx.err(
            "fidelity",
            "preset",
            format!(
                "unknown fidelity preset `{name}` (allowed: {})",
                PRESETS.join(", ")
            ),
        )
    })
}

fn material(
    ctx: &Ctx,
    name: &str,
    keys: Option<&BTreeMap<String, toml::Value>>,
) -> Result<Powder, StudyError> {
    let table = format!("materials.{name}");
    let base = BUILTIN_MATERIALS
        .iter()
        .find(|m| m.0 == name)
        .map_or(0.001, |m| m.1);
    let mut p = Powder::median(name, base);
    let Some(keys) = keys else {
        if BUILTIN_MATERIALS.iter().any(|m| m.0 == name) {
            return Ok(p);
        }
        let known = BUILTIN_MATERIALS.iter().map(|m| m.0);
        let hint = nearest(name, known).map_or(String::new(), |n| format!("; did you mean `{n}`?"));
        return Err(ctx.err("design", "material", format!(
            "material `{name}` has no [materials.{name}] table and is not a built-in level (free, intermediate, poor){hint}"
        )));
    };
    let mut wall_gamma_set = false;
    for (k, v) in keys {
        if k == "law" {
            let toml::Value::String(s) = v else {
                return Err(ctx.err(&table, k, format!("[{table}] law must be a string")));
            };
            if !crate::laws::BUILTIN.contains(&s.as_str())
                && !s.contains("plugin:")
                && !s.contains("+effect:")
            {
                return Err(ctx.err(
                    &table,
                    k,
                    format!(
                        "[{table}] law = \"{s}\" is not a known contact law (allowed: {}, plugin:PATH[+rolling|+cdt], and any of them followed by +effect:PATH{{param = value}})",
                        crate::laws::BUILTIN.join(", ")
                    ),
                ));
            }
            p.law = s.clone();
            continue;
        }
        let x = ctx.keyed_number(&table, k, v, MATERIAL_KEYS, "law")?;
        match k.as_str() {
            "surface_energy_j_m2" => p.particle.surface_energy_j_m2 = x,
            "sliding_friction" => p.particle.sliding_friction = x,
            "rolling_friction" => p.particle.rolling_friction = x,
            "restitution" => p.particle.restitution = x,
            "wall_surface_energy_j_m2" => {
                p.wall.surface_energy_j_m2 = x;
                wall_gamma_set = true;
            }
            "wall_sliding_friction" => p.wall.sliding_friction = x,
            "wall_rolling_friction" => p.wall.rolling_friction = x,
            "wall_restitution" => p.wall.restitution = x,
            "density_kg_m3" => p.density_kg_m3 = x,
            "poisson_ratio" => p.poisson_ratio = x,
            "wall_youngs_modulus_pa" => p.wall_youngs_modulus_pa = x,
            _ => unreachable!("every key of MATERIAL_KEYS is handled"),
        }
    }
    if !wall_gamma_set {
        p.wall.surface_energy_j_m2 = 0.5 * p.particle.surface_energy_j_m2;
    }
    if !crate::laws::BUILTIN.contains(&p.law.as_str()) {
        // A spec with plugins is built once here, so a missing library, an unknown parameter
        // or an ABI mismatch is reported with the file and key before any simulation.
        let f = crate::feeder::fidelity::Fidelity::preset("quick").expect("the quick preset");
        if let Err(e) = p.table(&f).and_then(|t| p.law(&t, &f).map(|_| ())) {
            return Err(ctx.err(&table, "law", format!("[{table}] law = \"{}\": {e}", p.law)));
        }
    }
    Ok(p)
}

/// Parses and checks study text; `file` names it in errors.
pub fn parse_study(text: &str, file: &str) -> Result<Study, StudyError> {
    let ctx = Ctx { text, file };
    let raw: FileStudy = toml::from_str(text).map_err(|e| {
        let (line, column) = e.span().map_or((0, 0), |s| line_col(text, s.start));
        StudyError {
            file: file.to_string(),
            line,
            column,
            message: improve(e.message()),
        }
    })?;
    if raw.study.seeds.is_empty() {
        return Err(ctx.err(
            "study",
            "seeds",
            "[study] seeds must list at least one seed".into(),
        ));
    }
    let points = match raw.design.kind.as_str() {
        "full-factorial" => {
            for (k, v) in [
                ("screw_rpm", raw.design.screw_rpm.len()),
                ("ratio", raw.design.ratio.len()),
                ("material", raw.design.material.len()),
            ] {
                if v == 0 {
                    return Err(ctx.err(
                        "design",
                        k,
                        format!(
                            "[design] {k} needs at least one level for a full-factorial design"
                        ),
                    ));
                }
            }
            // Without a fill factor every point takes the fidelity's fill level.
            let fills: Vec<Option<f64>> = if raw.design.fill_pct.is_empty() {
                vec![None]
            } else {
                raw.design.fill_pct.iter().map(|&f| Some(f)).collect()
            };
            let mut pts = Vec::new();
            for m in &raw.design.material {
                for &fill_pct in &fills {
                    for &s in &raw.design.screw_rpm {
                        for &r in &raw.design.ratio {
                            pts.push(Point {
                                screw_rpm: s,
                                ratio: r,
                                material: m.clone(),
                                fill_pct,
                            });
                        }
                    }
                }
            }
            pts
        }
        "points" => {
            if raw.design.points.is_empty() {
                return Err(ctx.err(
                    "design",
                    "points",
                    "[design] kind = \"points\" needs a non-empty points list".into(),
                ));
            }
            if !raw.design.fill_pct.is_empty() {
                return Err(ctx.err(
                    "design",
                    "fill_pct",
                    "[design] fill_pct is a full-factorial level list; with kind = \"points\" give fill_pct in each point".into(),
                ));
            }
            raw.design.points.clone()
        }
        other => {
            return Err(ctx.err(
                "design",
                "kind",
                format!(
                    "[design] kind = \"{other}\" is not known (allowed: full-factorial, points)"
                ),
            ));
        }
    };
    for p in &points {
        ctx.range("design", "screw_rpm", p.screw_rpm, 1.0, 600.0, "rpm")?;
        ctx.range("design", "ratio", p.ratio, 0.5, 200.0, "")?;
        if let Some(f) = p.fill_pct {
            ctx.range("design", "fill_pct", f, 0.1, 100.0, "%")?;
        }
    }
    let mut materials = BTreeMap::new();
    for p in &points {
        if !materials.contains_key(&p.material) {
            let m = material(&ctx, &p.material, raw.materials.get(&p.material))?;
            materials.insert(p.material.clone(), m);
        }
    }
    for name in raw.materials.keys() {
        if !materials.contains_key(name) {
            return Err(ctx.err(
                &format!("materials.{name}"),
                "",
                format!(
                    "[materials.{name}] is not used by the design (design materials: {})",
                    materials.keys().cloned().collect::<Vec<_>>().join(", ")
                ),
            ));
        }
    }
    let mut fidelity = preset_of(&ctx, &raw.fidelity)?;
    apply_fidelity(&ctx, &mut fidelity, &raw.fidelity)?;
    let r = raw.requirements;
    ctx.range(
        "requirements",
        "flow_min_kg_h",
        r.flow_min_kg_h,
        0.0,
        1.0e4,
        "kg/h",
    )?;
    ctx.range(
        "requirements",
        "flow_max_kg_h",
        r.flow_max_kg_h,
        r.flow_min_kg_h,
        1.0e4,
        "kg/h",
    )?;
    ctx.range(
        "requirements",
        "sd_max_kg_h",
        r.sd_max_kg_h,
        0.0,
        1.0e4,
        "kg/h",
    )?;
    let analytic_screws = match raw.geometry.screws.as_str() {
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
    let geometry = GeometrySpec {
        name: raw.geometry.name.clone(),
        simplified: raw.geometry.simplified,
        analytic_screws,
        set: raw
            .geometry
            .set
            .iter()
            .map(|(k, v)| (k.clone(), *v))
            .collect(),
    };
    crate::machines::check(&geometry).map_err(|e| {
        let key = match &e {
            crate::machines::MachineError::Geometry { key: Some(k), .. } => k.clone(),
            _ => "name".to_string(),
        };
        let table = if key == "name" {
            "geometry"
        } else {
            "geometry.set"
        };
        ctx.err(table, &key, format!("[{table}] {e}"))
    })?;
    Ok(Study {
        name: raw.study.name,
        description: raw.study.description,
        source: file.to_string(),
        geometry,
        fidelity,
        materials,
        points,
        seeds: raw.study.seeds,
        requirements: raw.requirements,
        outputs: raw.outputs,
        fidelity_overrides: raw.fidelity,
    })
}

impl Study {
    /// Switches to preset `name` (the `--fidelity` option); the file's other fidelity keys are
    /// dropped, because they were chosen for the file's own preset.
    pub fn with_fidelity(mut self, name: &str) -> Result<Self, StudyError> {
        self.fidelity = Fidelity::preset(name).ok_or_else(|| StudyError {
            file: "--fidelity".into(),
            line: 0,
            column: 0,
            message: format!(
                "unknown fidelity preset `{name}` (allowed: {})",
                PRESETS.join(", ")
            ),
        })?;
        self.fidelity_overrides.clear();
        Ok(self)
    }

    /// The study's scenarios, in order: every design point for every seed; `threads` is the
    /// thread count each scenario gets.
    pub fn scenarios(&self, threads: usize) -> Vec<Scenario> {
        let mut out = Vec::new();
        for (rep, &seed) in self.seeds.iter().enumerate() {
            for p in &self.points {
                let mut fidelity = self.fidelity.clone();
                if let Some(f) = p.fill_pct {
                    fidelity.fill_pct = f;
                }
                out.push(Scenario {
                    name: scenario_name(p, rep),
                    powder: self.materials[&p.material].clone(),
                    screw_rpm: p.screw_rpm,
                    ratio: p.ratio,
                    fidelity,
                    seed,
                    threads,
                });
            }
        }
        out
    }

    /// The response-surface group of a scenario: its material, or `<material>_f<fill>` when the
    /// design varies that material's fill level (the surfaces are over screw speed and ratio,
    /// so the fill must be fixed within a group).
    pub fn group_of(&self, s: &Scenario) -> String {
        if self.fills_of(&s.powder.name).len() < 2 {
            s.powder.name.clone()
        } else {
            format!("{}_f{}", s.powder.name, num_label(s.fidelity.fill_pct))
        }
    }

    /// The groups of `group_of`, materials in name order, fill levels ascending.
    pub fn groups(&self) -> Vec<String> {
        let mut out = Vec::new();
        for m in self.materials.keys() {
            let fills = self.fills_of(m);
            if fills.len() < 2 {
                out.push(m.clone());
            } else {
                out.extend(fills.iter().map(|&f| format!("{m}_f{}", num_label(f))));
            }
        }
        out
    }

    fn fills_of(&self, material: &str) -> Vec<f64> {
        let mut fills: Vec<f64> = self
            .points
            .iter()
            .filter(|p| p.material == material)
            .map(|p| p.fill_pct.unwrap_or(self.fidelity.fill_pct))
            .collect();
        fills.sort_by(f64::total_cmp);
        fills.dedup();
        fills
    }

    /// Default output directory: `results/<study name>`.
    pub fn default_out(&self) -> PathBuf {
        PathBuf::from("results").join(sanitize(&self.name))
    }
}

/// `s243_r15_poor_rep0`, or `s243_r15_poor_f3_rep0` when the design sets the fill level.
pub fn scenario_name(p: &Point, rep: usize) -> String {
    let fill = p
        .fill_pct
        .map_or(String::new(), |f| format!("_f{}", num_label(f)));
    format!(
        "s{}_r{}_{}{fill}_rep{rep}",
        num_label(p.screw_rpm),
        num_label(p.ratio),
        sanitize(&p.material)
    )
}

/// A number as a name part: `243`, `0p6`.
fn num_label(x: f64) -> String {
    if x.fract() == 0.0 {
        format!("{x:.0}")
    } else {
        format!("{x}").replace('.', "p")
    }
}

fn sanitize(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
[study]
name = "t"
seeds = [1, 2]

[design]
kind = "full-factorial"
screw_rpm = [96, 243]
ratio = [15]
material = ["poor", "mine"]

[materials.mine]
surface_energy_j_m2 = 0.05
wall_sliding_friction = 0.3

[fidelity]
preset = "quick"
feed_s = 0.5
"#;

    #[test]
    fn a_good_file_expands_into_its_scenarios() {
        let s = parse_study(GOOD, "good.toml").unwrap();
        // 2 speeds × 1 ratio × 2 materials × 2 seeds.
        let sc = s.scenarios(1);
        assert_eq!(sc.len(), 8);
        assert_eq!(sc[0].name, "s96_r15_poor_rep0");
        assert_eq!(sc[7].name, "s243_r15_mine_rep1");
        assert_eq!(s.materials["mine"].particle.surface_energy_j_m2, 0.05);
        // The wall surface energy follows the particles' when not given.
        assert_eq!(s.materials["mine"].wall.surface_energy_j_m2, 0.025);
        assert_eq!(s.materials["mine"].wall.sliding_friction, 0.3);
        assert_eq!(s.fidelity.feed_s, 0.5);
        assert_eq!(s.fidelity.name, "quick+custom");
        // --fidelity replaces the preset and drops the overrides.
        let q = s.with_fidelity("standard").unwrap();
        assert_eq!(q.fidelity, Fidelity::preset("standard").unwrap());
    }

    #[test]
    fn a_fill_factor_multiplies_the_design_and_sets_each_scenarios_fill() {
        let text = GOOD.replace("ratio = [15]", "ratio = [15]\nfill_pct = [0.6, 3]");
        let s = parse_study(&text, "fill.toml").unwrap();
        let sc = s.scenarios(1);
        // 2 speeds × 1 ratio × 2 fills × 2 materials × 2 seeds.
        assert_eq!(sc.len(), 16);
        assert_eq!(sc[0].name, "s96_r15_poor_f0p6_rep0");
        assert_eq!(sc[0].fidelity.fill_pct, 0.6);
        assert_eq!(sc[2].name, "s96_r15_poor_f3_rep0");
        assert_eq!(sc[2].fidelity.fill_pct, 3.0);
        // Everything else of the fidelity is the study's.
        assert_eq!(sc[2].fidelity.feed_s, 0.5);
        // Response surfaces are per material and fill.
        assert_eq!(s.groups(), ["mine_f0p6", "mine_f3", "poor_f0p6", "poor_f3"]);
        assert_eq!(s.group_of(&sc[2]), "poor_f3");
        // Without the factor the names, fill and groups are as before.
        let plain = parse_study(GOOD, "good.toml").unwrap();
        assert_eq!(plain.groups(), ["mine", "poor"]);
        assert_eq!(
            plain.scenarios(1)[0].fidelity.fill_pct,
            plain.fidelity.fill_pct
        );
    }

    #[test]
    fn explicit_points_may_set_their_own_fill() {
        let text = GOOD.replace(
            "kind = \"full-factorial\"\nscrew_rpm = [96, 243]\nratio = [15]\nmaterial = [\"poor\", \"mine\"]",
            "kind = \"points\"\npoints = [{ screw_rpm = 243, ratio = 10, material = \"mine\", fill_pct = 3 }, { screw_rpm = 243, ratio = 10, material = \"mine\" }]",
        );
        let s = parse_study(&text, "pts.toml").unwrap();
        let sc = s.scenarios(1);
        assert_eq!(sc[0].name, "s243_r10_mine_f3_rep0");
        assert_eq!(sc[0].fidelity.fill_pct, 3.0);
        assert_eq!(sc[1].name, "s243_r10_mine_rep0");
        assert_eq!(sc[1].fidelity.fill_pct, s.fidelity.fill_pct);
        let bad = text.replace("fill_pct = 3", "fill_pct = 300");
        let e = parse_study(&bad, "pts.toml").unwrap_err();
        assert!(e.message.contains("fill_pct = 300 is out of range"), "{e}");
        let mixed = text.replace("kind = \"points\"", "kind = \"points\"\nfill_pct = [1]");
        let e = parse_study(&mixed, "pts.toml").unwrap_err();
        assert!(e.message.contains("give fill_pct in each point"), "{e}");
    }

    fn err(text: &str) -> StudyError {
        parse_study(text, "bad.toml").unwrap_err()
    }

    #[test]
    fn an_unused_material_table_is_named_at_its_header() {
        let text = format!("{GOOD}\n[materials.spare]\nsurface_energy_j_m2 = 0.1\n");
        let header = text.lines().position(|l| l == "[materials.spare]").unwrap() + 1;
        let e = err(&text);
        assert_eq!((e.line, e.column), (header, 1), "{e}");
        assert!(
            e.message
                .contains("[materials.spare] is not used by the design"),
            "{e}"
        );
    }

    #[test]
    fn unknown_keys_name_the_nearest_known_one_with_line_and_column() {
        let e = err(&GOOD.replace("seeds = [1, 2]", "seed = [1, 2]"));
        assert_eq!((e.file.as_str(), e.line), ("bad.toml", 4), "{e}");
        assert!(e.message.contains("unknown field `seed`"), "{e}");
        assert!(e.message.contains("did you mean `seeds`"), "{e}");
        let e = err(&GOOD.replace("feed_s = 0.5", "feed_sec = 0.5"));
        assert_eq!(e.line, 18, "{e}");
        assert!(e.message.contains("did you mean `feed_s`"), "{e}");
        let e = err(&GOOD.replace("wall_sliding_friction", "wall_slidng_friction"));
        assert_eq!(e.line, 14, "{e}");
        assert!(
            e.message.contains("did you mean `wall_sliding_friction`"),
            "{e}"
        );
    }

    #[test]
    fn wrong_types_and_ranges_are_refused_with_the_allowed_values() {
        let e = err(&GOOD.replace("feed_s = 0.5", "feed_s = \"long\""));
        assert!(e.message.contains("must be a number, found string"), "{e}");
        assert_eq!(e.line, 18);
        let e = err(&GOOD.replace("surface_energy_j_m2 = 0.05", "surface_energy_j_m2 = -1"));
        assert!(e.message.contains("allowed: 0 to 10 J/m²"), "{e}");
        assert_eq!(e.line, 13);
        let e = err(&GOOD.replace("ratio = [15]", "ratio = [0]"));
        assert!(e.message.contains("ratio = 0 is out of range"), "{e}");
        let e = err(&GOOD.replace("preset = \"quick\"", "preset = \"fast\""));
        assert!(e.message.contains("allowed: quick, standard, paper"), "{e}");
        let e = err(&GOOD.replace("\"mine\"]", "\"mien\"]"));
        assert!(
            e.message.contains("[materials.mine] is not used") || e.message.contains("mien"),
            "{e}"
        );
        let e = err(&GOOD.replace("ratio = [15]", "ratio = 15"));
        assert!(e.message.contains("invalid type"), "{e}");
        assert_eq!(e.line, 9);
        let e = load_study(Path::new("/nonexistent/study.toml")).unwrap_err();
        assert!(e.to_string().starts_with("/nonexistent/study.toml"), "{e}");
        let e = err(&format!("{GOOD}\n[geometry]\nscrews = \"smooth\"\n"));
        assert!(
            e.message.contains("screws = \"smooth\"")
                && e.message.contains("allowed: mesh, analytic"),
            "{e}"
        );
        let s = parse_study(
            &format!("{GOOD}\n[geometry]\nscrews = \"mesh\"\n"),
            "a.toml",
        )
        .unwrap();
        assert!(!s.geometry.analytic_screws);
        assert!(
            parse_study(GOOD, "a.toml")
                .unwrap()
                .geometry
                .analytic_screws,
            "exact screws are the default"
        );
    }

    #[test]
    fn the_example_studies_parse() {
        let q = default_study();
        assert_eq!(q.fidelity.name, "quick");
        let ff = parse_study(
            include_str!("../../examples/full-factorial.toml"),
            "full-factorial.toml",
        )
        .unwrap();
        assert_eq!(ff.scenarios(1).len(), 27);
        assert_eq!(ff.materials.len(), 3);
        let two = parse_study(
            include_str!("../../examples/hidden-effect/two-fills.toml"),
            "two-fills.toml",
        )
        .unwrap();
        let fills: Vec<f64> = two
            .scenarios(1)
            .iter()
            .map(|s| s.fidelity.fill_pct)
            .collect();
        assert_eq!(fills, [0.6, 3.0]);
    }
}
