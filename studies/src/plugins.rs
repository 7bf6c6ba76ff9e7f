//! What `studies plugins` reports: the built-in laws and loaded plugins with their parameters
//! ([`builtins`], [`describe`]), and the check of a plugin through a two-sphere head-on
//! collision ([`check`]).
//!
//! The collision: two equal spheres (R = 1 mm, ρ = 1500 kg/m³, E = 5 MPa, ν = 0.3, e = 0.5,
//! μs = 0.5, k_n = 1000 N/m for linear laws) approach head-on at 0.5 m/s; their relative motion
//! along the normal is integrated with velocity Verlet at a step of 1/400 of the law's contact
//! time estimate (1 µs when it has none). A plugin that declares an effect is checked added to
//! `hertz_mindlin` (an effect alone has no repulsion). The sanity check asks for a rebound
//! within the step limit, a restitution in (0, 1] (within 0.05 of the material's for a
//! non-effect law) and a largest overlap below R/10.

use feedtwin_contact_sdk::{
    ContactBatch, ContactLaw, ContactOutput, Interaction, MaterialTable, Species,
};
use feedtwin_core::Error as PluginError;
use feedtwin_core::plugin::compose::WithEffect;
use feedtwin_core::plugin::{Plugin, PluginInfo, PluginLaw};
use std::fmt;
use std::sync::Arc;

/// Radius of the check spheres (m).
pub const CHECK_RADIUS: f64 = 1e-3;
/// Impact speed of the check (m/s).
pub const CHECK_SPEED: f64 = 0.5;
const CHECK_DENSITY: f64 = 1500.0;
const CHECK_RESTITUTION: f64 = 0.5;
const MAX_STEPS: usize = 2_000_000;

/// The material table of the check (one species).
pub fn check_materials() -> MaterialTable {
    let s = Species {
        name: "check".into(),
        youngs_modulus: 5e6,
        poisson_ratio: 0.3,
        density: CHECK_DENSITY,
    };
    let it = Interaction {
        restitution: CHECK_RESTITUTION,
        sliding_friction: 0.5,
        normal_stiffness: 1e3,
        ..Interaction::default()
    };
    MaterialTable::single(s, it).expect("check materials are valid")
}

/// A built-in law, as listed.
#[derive(Debug, Clone, PartialEq)]
pub struct BuiltinInfo {
    /// Law name.
    pub name: &'static str,
    /// History slots per contact.
    pub history_len: usize,
    /// The material-table properties it reads.
    pub reads: String,
}

/// The built-in laws with what they read from the material table (they have no plugin
/// parameters: everything comes from the species and interactions).
pub fn builtins() -> Vec<BuiltinInfo> {
    let m = check_materials();
    crate::laws::BUILTIN
        .iter()
        .map(|&name| {
            let law = crate::laws::builtin(name, &m).expect("built-in law");
            let base = if name.starts_with("linear_spring") {
                "restitution, sliding_friction, normal_stiffness, tangential_stiffness_ratio"
            } else if name.starts_with("hm_jkr") {
                "youngs_modulus, poisson_ratio, restitution, sliding_friction, surface_energy"
            } else {
                "youngs_modulus, poisson_ratio, restitution, sliding_friction"
            };
            let rolling = if name.contains('+') {
                ", rolling_friction"
            } else {
                ""
            };
            let reads = format!("{base}{rolling}");
            BuiltinInfo {
                name,
                history_len: law.history_len(),
                reads,
            }
        })
        .collect()
}

/// A loaded plugin with what its default law reports.
#[derive(Debug, Clone, PartialEq)]
pub struct Description {
    /// The path.
    pub path: String,
    /// What the plugin declares.
    pub info: PluginInfo,
    /// History slots of its law with default parameters over the check materials.
    pub history_len: usize,
    /// Its reach at R* = 1 mm (m).
    pub reach: f64,
}

/// Loads the plugin at `path` and builds its law with default parameters.
pub fn describe(path: &str) -> Result<Description, PluginError> {
    let p = Plugin::load(path)?;
    let law = p.create_law("", &check_materials())?;
    Ok(Description {
        path: path.to_string(),
        info: p.info().clone(),
        history_len: law.history_len(),
        reach: law.try_reach(CHECK_RADIUS)?,
    })
}

impl fmt::Display for Description {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let i = &self.info;
        writeln!(f, "{} {} ({})", i.name, i.version, self.path)?;
        writeln!(f, "  {}", i.description)?;
        writeln!(
            f,
            "  history slots: {}, reach at R* = 1 mm: {:e} m",
            self.history_len, self.reach
        )?;
        match &i.effect {
            Some(e) => writeln!(f, "  effect: {} (strength: {})", e.name, e.strength_param)?,
            None => writeln!(f, "  effect: none")?,
        }
        if i.params.is_empty() {
            writeln!(f, "  parameters: none (all from the material table)")?;
        } else {
            writeln!(
                f,
                "  {:<18} {:<6} {:>10} {:>10} {:>10}  about",
                "parameter", "unit", "default", "min", "max"
            )?;
            for p in &i.params {
                writeln!(
                    f,
                    "  {:<18} {:<6} {:>10.3e} {:>10.3e} {:>10.3e}  {}",
                    p.name, p.unit, p.default, p.min, p.max, p.doc
                )?;
            }
        }
        Ok(())
    }
}

/// What the head-on collision measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Collision {
    /// Largest overlap (m).
    pub max_overlap: f64,
    /// Duration of mechanical contact, δ ≥ 0 (s).
    pub contact_time: f64,
    /// Separation speed over impact speed, once out of the law's reach.
    pub restitution: f64,
    /// Steps integrated.
    pub steps: usize,
    /// Whether the spheres separated within the step limit.
    pub separated: bool,
}

/// The outcome of `studies plugins check`.
#[derive(Debug, Clone)]
pub struct CheckReport {
    /// The plugin.
    pub description: Description,
    /// The law the collision ran through (`hertz_mindlin+effect:NAME` for an effect).
    pub law: String,
    /// The collision.
    pub collision: Collision,
    /// Problems found; empty when the check passed.
    pub failures: Vec<String>,
}

impl CheckReport {
    /// True when every sanity check passed.
    pub fn passed(&self) -> bool {
        self.failures.is_empty()
    }
}

impl fmt::Display for CheckReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.description)?;
        let c = &self.collision;
        writeln!(
            f,
            "two-sphere head-on collision through `{}` (R = 1 mm, v = {CHECK_SPEED} m/s):",
            self.law
        )?;
        writeln!(
            f,
            "  max overlap {:.4e} m ({:.3} % of R)",
            c.max_overlap,
            100.0 * c.max_overlap / CHECK_RADIUS
        )?;
        writeln!(
            f,
            "  contact time {:.4e} s ({} steps integrated)",
            c.contact_time, c.steps
        )?;
        writeln!(f, "  restitution {:.4}", c.restitution)?;
        if self.passed() {
            writeln!(f, "sanity check: PASS")
        } else {
            writeln!(f, "sanity check: FAIL")?;
            for m in &self.failures {
                writeln!(f, "  - {m}")?;
            }
            Ok(())
        }
    }
}

/// The outputs of one law call on a batch of one contact.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct OneContact {
    /// Force on i (N).
    pub force: [[f64; 3]; 1],
    /// Torque on i (N m).
    pub torque_i: [[f64; 3]; 1],
    /// Torque on j (N m).
    pub torque_j: [[f64; 3]; 1],
    /// Signed normal force (N).
    pub f_normal: [f64; 1],
    /// Whether the law keeps the contact's history.
    pub keep: [u8; 1],
}

impl OneContact {
    /// Calls `law` on `batch` (one contact) with its `history`.
    pub fn compute(law: &dyn ContactLaw, batch: &ContactBatch, history: &mut [f64]) -> Self {
        let mut o = Self::default();
        law.compute(
            batch,
            history,
            &mut ContactOutput {
                force: &mut o.force,
                torque_i: &mut o.torque_i,
                torque_j: &mut o.torque_j,
                f_normal: &mut o.f_normal,
                keep: &mut o.keep,
            },
        );
        o
    }
}

/// Integrates the head-on collision of two check spheres through `law`; `err` returns the
/// first error a plugin recorded (checked after every step).
pub fn head_on(
    law: &dyn ContactLaw,
    err: &dyn Fn() -> Option<PluginError>,
) -> Result<Collision, PluginError> {
    let r = CHECK_RADIUS;
    let m = CHECK_DENSITY * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    let (r_eff, m_eff) = (0.5 * r, 0.5 * m);
    let tc = law
        .contact_time(0, r_eff, m_eff, CHECK_SPEED)
        .unwrap_or(2.5e-4);
    let dt = tc / 400.0;
    let reach = law.reach(r_eff);
    let inertia_inv = 1.0 / (0.4 * m * r * r);
    let mut history = vec![0.0; law.history_len()];
    let force = |delta: f64, v: f64, h: &mut [f64]| -> Result<(f64, u8), PluginError> {
        let out = OneContact::compute(
            law,
            &ContactBatch {
                delta: &[delta],
                normal: &[[0.0, 0.0, 1.0]],
                v_rel: &[[0.0, 0.0, v]],
                w_rel: &[[0.0; 3]],
                r_eff: &[r_eff],
                m_eff: &[m_eff],
                arm_i: &[r],
                arm_j: &[r],
                inv_inertia_i: &[inertia_inv],
                inv_inertia_j: &[inertia_inv],
                pair: &[0],
                dt,
            },
            h,
        );
        match err() {
            Some(e) => Err(e),
            None => Ok((out.force[0][2], out.keep[0])),
        }
    };
    // Start just before touching, approaching (v is the normal relative velocity of i).
    let mut delta = -2.0 * CHECK_SPEED * dt;
    let mut v = -CHECK_SPEED;
    let (mut a, _) = force(delta, v, &mut history)?;
    a /= m_eff;
    let (mut max_overlap, mut t_contact, mut steps) = (0.0f64, 0.0, 0);
    let mut separated = false;
    while steps < MAX_STEPS {
        let v_half = v + 0.5 * dt * a;
        delta -= v_half * dt;
        let (f, keep) = force(delta, v_half, &mut history)?;
        a = f / m_eff;
        v = v_half + 0.5 * dt * a;
        steps += 1;
        max_overlap = max_overlap.max(delta);
        if delta >= 0.0 {
            t_contact += dt;
        }
        if delta < -reach && keep == 0 && v > 0.0 {
            separated = true;
            break;
        }
        if delta < -reach - 10.0 * r {
            // Flying apart while the law still reports the contact as kept.
            separated = true;
            break;
        }
    }
    Ok(Collision {
        max_overlap,
        contact_time: t_contact,
        restitution: v / CHECK_SPEED,
        steps,
        separated,
    })
}

/// Loads the plugin at `path`, builds its law with `params` (TOML; empty for the defaults)
/// and runs the sanity check.
pub fn check(path: &str, params: &str) -> Result<CheckReport, PluginError> {
    let description = describe(path)?;
    let materials = check_materials();
    let plugin = Plugin::load(path)?;
    let pl: Arc<PluginLaw> = Arc::new(plugin.create_law(params, &materials)?);
    let is_effect = description.info.effect.is_some();
    let pl2 = pl.clone();
    let err = move || pl2.error().cloned();
    let collision = if is_effect {
        let base = crate::laws::builtin("hertz_mindlin", &materials).expect("built-in law");
        let law = WithEffect::new(base, pl.clone());
        let c = head_on(&law, &err)?;
        (law.name().to_string(), c)
    } else {
        (pl.name().to_string(), head_on(pl.as_ref(), &err)?)
    };
    let (law, c) = collision;
    let mut failures = Vec::new();
    if !c.separated {
        failures.push(format!(
            "the spheres did not separate within {MAX_STEPS} steps"
        ));
    }
    if !(c.restitution > 0.0 && c.restitution <= 1.0 + 1e-9) {
        failures.push(format!("restitution {} is outside (0, 1]", c.restitution));
    } else if !is_effect && (c.restitution - CHECK_RESTITUTION).abs() > 0.05 {
        failures.push(format!(
            "restitution {:.4} differs from the material's {CHECK_RESTITUTION} by more than 0.05",
            c.restitution
        ));
    }
    if !(c.max_overlap > 0.0 && c.max_overlap < 0.1 * CHECK_RADIUS) {
        failures.push(format!(
            "largest overlap {:e} m is not in (0, R/10)",
            c.max_overlap
        ));
    }
    Ok(CheckReport {
        description,
        law,
        collision: c,
        failures,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_compiled_in_hertz_mindlin_passes_the_collision_check() {
        // e = 0.5 in the material; the EDEM damping reproduces it for Hertz (1 % here at 400
        // steps per contact).
        let law = crate::laws::builtin("hertz_mindlin", &check_materials()).unwrap();
        let c = head_on(law.as_ref(), &|| None).unwrap();
        assert!(c.separated);
        assert!((c.restitution - 0.5).abs() < 0.01, "e = {}", c.restitution);
        assert!(c.max_overlap > 0.0 && c.max_overlap < 0.1 * CHECK_RADIUS);
        assert!(c.contact_time > 0.0);
        assert_eq!(builtins().len(), crate::laws::BUILTIN.len());
        assert_eq!(builtins()[1].history_len, 6);
    }
}
