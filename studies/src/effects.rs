//! The physical effects a model may be missing or a measurement may hide: cohesion, rolling
//! resistance, particle–wall friction, particle density and effects declared by contact-law
//! plugins; their stable names, units, ranges and probe steps, and how one is set in a study
//! (by amending the study text, so a run and the file written for it are the same study).

use crate::study::{Study, parse_study};
use serde::{Deserialize, Serialize};

/// A physical effect the model may be missing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Effect {
    /// JKR surface energy γ at the 1 mm reference size (J/m²).
    Cohesion,
    /// Particle–particle rolling resistance μr.
    Rolling,
    /// Particle–wall sliding friction μs.
    WallFriction,
    /// Particle density (kg/m³): not a candidate; the generator's effect outside the list.
    Density,
    /// An effect declared by a contact-law plugin, switched on by adding
    /// `+effect:PATH{param = strength}` to every material's law.
    Plugin {
        /// Declared effect name.
        name: String,
        /// The parameter that sets its strength.
        param: String,
        /// The plugin library.
        path: String,
        /// Its unit.
        unit: String,
        /// Declared range and default of the parameter.
        min: f64,
        /// Declared default (the plugin author's typical strength).
        default: f64,
        /// Declared maximum.
        max: f64,
    },
}

impl Effect {
    /// The built-in candidates, in the order they are reported when tied.
    pub fn candidates() -> Vec<Effect> {
        vec![Effect::Cohesion, Effect::Rolling, Effect::WallFriction]
    }

    /// The effect a plugin at `path` declares; an error names the path when it cannot be
    /// loaded or declares none.
    pub fn from_plugin(path: &str) -> crate::Result<Effect> {
        let pl = feedtwin_core::plugin::Plugin::load(path).map_err(crate::Error::Plugin)?;
        let info = pl.info();
        let e = info.effect.as_ref().ok_or_else(|| crate::Error::Effect {
            path: path.into(),
            message: format!(
                "plugin `{}` declares no effect, so it cannot be a candidate (see `studies plugins check {path}`)",
                info.name
            ),
        })?;
        let p = info
            .params
            .iter()
            .find(|p| p.name == e.strength_param)
            .ok_or_else(|| crate::Error::Effect {
                path: path.into(),
                message: format!("strength parameter `{}` is not declared", e.strength_param),
            })?;
        Ok(Effect::Plugin {
            name: e.name.clone(),
            param: p.name.clone(),
            path: path.to_string(),
            unit: p.unit.clone(),
            min: p.min,
            default: p.default,
            max: p.max,
        })
    }

    /// Parses a stable name (`cohesion`, `rolling`, `wall_friction`, `density`).
    pub fn parse(name: &str) -> Option<Effect> {
        Some(match name {
            "cohesion" => Effect::Cohesion,
            "rolling" => Effect::Rolling,
            "wall_friction" => Effect::WallFriction,
            "density" => Effect::Density,
            _ => return None,
        })
    }

    /// The stable name scripts rely on.
    pub fn name(&self) -> String {
        match self {
            Effect::Cohesion => "cohesion".into(),
            Effect::Rolling => "rolling".into(),
            Effect::WallFriction => "wall_friction".into(),
            Effect::Density => "density".into(),
            Effect::Plugin { name, .. } => name.clone(),
        }
    }

    /// The material key of the study file it sets (None for a plugin, which sets `law`).
    pub fn key(&self) -> Option<&'static str> {
        match self {
            Effect::Cohesion => Some("surface_energy_j_m2"),
            Effect::Rolling => Some("rolling_friction"),
            Effect::WallFriction => Some("wall_sliding_friction"),
            Effect::Density => Some("density_kg_m3"),
            Effect::Plugin { .. } => None,
        }
    }

    /// Unit of the strength.
    pub fn unit(&self) -> String {
        match self {
            Effect::Cohesion => "J/m²".into(),
            Effect::Density => "kg/m³".into(),
            Effect::Plugin { unit, .. } if !unit.is_empty() => unit.clone(),
            _ => "-".into(),
        }
    }

    /// Allowed strengths (the study file's range, or the plugin's declared one).
    pub fn range(&self) -> (f64, f64) {
        if let Effect::Plugin { min, max, .. } = self {
            return (min.max(0.0), *max);
        }
        let key = self.key().unwrap_or("");
        crate::study::MATERIAL_KEYS
            .iter()
            .find(|k| k.0 == key)
            .map_or((0.0, f64::INFINITY), |k| (k.1, k.2))
    }

    /// The effect for a study at a fidelity whose surface energies are multiplied by
    /// `cohesion_scale`: a plugin strength in units of a surface energy is coarse-grained by
    /// that factor when the law is built ([`crate::laws::build_scaled`]), so its declared range
    /// holds for the scaled value and, in the study's (1 mm reference) units, shrinks by it.
    pub fn at_cohesion_scale(mut self, cohesion_scale: f64) -> Self {
        if let Effect::Plugin { unit, min, max, .. } = &mut self
            && crate::laws::is_surface_energy(unit)
            && cohesion_scale > 0.0
        {
            *min /= cohesion_scale;
            *max /= cohesion_scale;
        }
        self
    }

    /// Step from the baseline strength to the probe strength: large enough that the response
    /// stands above the run-to-run scatter of a coarse run, small enough to stay near linear.
    pub fn probe_step(&self) -> f64 {
        match self {
            Effect::Cohesion => 0.2,
            Effect::Rolling => 0.3,
            Effect::WallFriction => 0.4,
            Effect::Density => 500.0,
            // The author's default is the typical strength; a quarter of the range without one.
            Effect::Plugin {
                min, default, max, ..
            } => {
                if *default > 0.0 {
                    *default
                } else {
                    0.25 * (max - min)
                }
            }
        }
    }

    /// Strengths the generator hides (absolute, in the effect's unit): plausible values for a
    /// pharmaceutical powder whose signal in the CI case (examples/hidden-effect, 1 s of
    /// steady feeding) stands at least about three times above the scatter of two runs of the
    /// same physics (measured: wall μs 0.36 against the baseline's 0.1 gives an overall error
    /// of only 0.20 against a floor of 0.07). Rolling resistance leaves no trace over the
    /// starved screws of that case at any μr (0.29 gives 0.04, below the floor); over flooded
    /// screws (`flooded.toml` beside it) μr 0.5 lowers the feed factor by 12 %.
    pub fn hidden_range(&self) -> (f64, f64) {
        match self {
            Effect::Cohesion => (0.08, 0.2),
            Effect::Rolling => (0.3, 0.6),
            Effect::WallFriction => (0.45, 0.7),
            Effect::Density => (2000.0, 2500.0),
            Effect::Plugin { .. } => {
                let d = self.probe_step();
                (0.5 * d, 1.5 * d)
            }
        }
    }

    /// The strength in `study` (of its first material).
    pub fn strength_in(&self, study: &Study) -> f64 {
        let Some(p) = study.materials.values().next() else {
            return f64::NAN;
        };
        match self {
            Effect::Cohesion => p.particle.surface_energy_j_m2,
            Effect::Rolling => p.particle.rolling_friction,
            Effect::WallFriction => p.wall.sliding_friction,
            Effect::Density => p.density_kg_m3,
            // Absent from the law is off: strength 0.
            Effect::Plugin { path, param, .. } => crate::laws::LawSpec::parse(&p.law)
                .ok()
                .and_then(|s| {
                    s.effects
                        .iter()
                        .find(|e| &e.path == path)
                        .map(|e| e.param(param).unwrap_or(self.probe_step()))
                })
                .unwrap_or(0.0),
        }
    }

    /// The study with this effect at `strength` in every material, made by amending the study
    /// text (so a run and the file `--apply` writes are the same study).
    pub fn apply(
        &self,
        text: &str,
        file: &str,
        base: &Study,
        strength: f64,
    ) -> crate::Result<Study> {
        self.apply_with_text(text, file, base, strength)
            .map(|(study, _)| study)
    }

    /// [`Effect::apply`], with the amended text the study was parsed from (what a Slurm task
    /// parses again).
    pub fn apply_with_text(
        &self,
        text: &str,
        file: &str,
        base: &Study,
        strength: f64,
    ) -> crate::Result<(Study, String)> {
        let amended = self.amend(text, base, strength)?;
        Ok((parse_study(&amended, file)?, amended))
    }

    /// The study text with this effect at `strength` in every material of `base`.
    pub fn amend(&self, text: &str, base: &Study, strength: f64) -> crate::Result<String> {
        let mut t = text.to_string();
        if let Effect::Plugin { path, param, .. } = self {
            for (m, p) in &base.materials {
                let mut spec = crate::laws::LawSpec::parse(&p.law)?;
                match spec.effects.iter_mut().find(|e| &e.path == path) {
                    Some(e) => e.set_param(param, strength),
                    None => {
                        let mut e = crate::laws::PluginRef {
                            path: path.clone(),
                            params: String::new(),
                        };
                        e.set_param(param, strength);
                        spec.effects.push(e);
                    }
                }
                t = set_material_raw(
                    &t,
                    m,
                    "law",
                    &toml::Value::String(spec.to_spec()).to_string(),
                );
            }
            return Ok(t);
        }
        let key = self.key().expect("a built-in effect has a material key");
        for m in base.materials.keys() {
            t = set_material_key(&t, m, key, strength);
        }
        Ok(t)
    }
}

/// Sets `key = value` in `[materials.NAME]` of a study text, keeping every other line (and
/// comments); adds the key or the table when missing.
pub fn set_material_key(text: &str, material: &str, key: &str, value: f64) -> String {
    set_material_raw(text, material, key, &fmt_value(value))
}

/// Sets `key = VALUE` (VALUE as TOML text) in `[materials.NAME]`, as [`set_material_key`].
pub fn set_material_raw(text: &str, material: &str, key: &str, value: &str) -> String {
    let header = format!("[materials.{material}]");
    let line = format!("{key} = {value}");
    let lines: Vec<&str> = text.lines().collect();
    let Some(h) = lines.iter().position(|l| l.trim() == header) else {
        let mut t = text.trim_end().to_string();
        t.push_str(&format!("\n\n{header}\n{line}\n"));
        return t;
    };
    let end = (h + 1..lines.len())
        .find(|&k| lines[k].trim_start().starts_with('['))
        .unwrap_or(lines.len());
    let mut out: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    match (h + 1..end).find(|&k| lines[k].split('=').next().is_some_and(|x| x.trim() == key)) {
        Some(k) => out[k] = line,
        None => out.insert(h + 1, line),
    }
    let mut t = out.join("\n");
    t.push('\n');
    t
}

/// A strength written so a reread gives the same f64.
pub(crate) fn fmt_value(v: f64) -> String {
    let s = format!("{v}");
    if s.contains('.') || s.contains('e') {
        s
    } else {
        format!("{s}.0")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plugin_surface_energy_range_shrinks_by_the_cohesion_scale() {
        let e = |unit: &str| Effect::Plugin {
            name: "x".into(),
            param: "g".into(),
            path: "/p.so".into(),
            unit: unit.into(),
            min: 0.0,
            default: 0.07,
            max: 0.9,
        };
        assert_eq!(e("N/m").at_cohesion_scale(9.0).range(), (0.0, 0.1));
        assert_eq!(e("m").at_cohesion_scale(9.0).range(), (0.0, 0.9));
        assert_eq!(Effect::Rolling.at_cohesion_scale(9.0), Effect::Rolling);
    }

    #[test]
    fn amending_a_study_keeps_comments_and_adds_missing_keys() {
        let t = "# c\n[materials.m]\nrolling_friction = 0.0 # keep?\n\n[fidelity]\npreset = \"quick\"\n";
        let a = set_material_key(t, "m", "rolling_friction", 0.25);
        assert!(
            a.contains("[materials.m]\nrolling_friction = 0.25\n"),
            "{a}"
        );
        assert!(a.starts_with("# c\n"));
        let b = set_material_key(t, "m", "surface_energy_j_m2", 1.0);
        assert!(
            b.contains("[materials.m]\nsurface_energy_j_m2 = 1.0\nrolling_friction"),
            "{b}"
        );
        let c = set_material_key(t, "poor", "rolling_friction", 0.2);
        assert!(
            c.ends_with("[materials.poor]\nrolling_friction = 0.2\n"),
            "{c}"
        );
        let study = include_str!("../../examples/hidden-effect/baseline.toml");
        let base = parse_study(study, "baseline.toml").unwrap();
        let s = Effect::WallFriction
            .apply(study, "baseline.toml", &base, 0.45)
            .unwrap();
        assert_eq!(Effect::WallFriction.strength_in(&s), 0.45);
        let s = Effect::Cohesion
            .apply(study, "baseline.toml", &base, 0.15)
            .unwrap();
        assert_eq!(s.materials["lactose"].wall.surface_energy_j_m2, 0.075);
    }
}
