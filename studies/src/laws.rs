//! Contact laws by name, so study files and commands can name them: the built-in laws, whole
//! laws loaded from plugins, and compositions of the two, all written as one *law spec*. This
//! module is the table from a name to a law; the compositions themselves run in the engine
//! ([`feedtwin_core::plugin::compose`]).
//!
//! Composition is configuration. A law spec is a base law, an optional host rolling part and
//! any number of additive effect plugins, joined by `+`:
//!
//! ```text
//! spec    = base [ "+rolling" | "+cdt" ] [ "+limit:" basis ] { "+effect:" plugin }
//! base    = built-in name | "plugin:" plugin
//! plugin  = PATH [ "{" key = value, ... "}" ]      (the plugin's parameters, numbers only)
//! basis   = "repulsive" | "net" | "thornton"
//! ```
//!
//! - `hertz_mindlin`, `hm_jkr+cdt`, ...: the compiled-in laws of [`BUILTIN`].
//! - `plugin:PATH`: the whole law (normal, damping, tangential, its own rolling if any) from
//!   the plugin at PATH, e.g. `plugin:target/release/libfeedtwin_plugin_hertz_mindlin.so`.
//! - `plugin:PATH+rolling` / `plugin:PATH+cdt`: normal = plugin, rolling = built-in
//!   ([`ElasticPlastic`] or [`ConstantTorque`], composed by [`WithRolling`]). The plugin must
//!   report, per contact, the repulsive elastic normal force and the normal stiffness (the
//!   ABI's optional output columns), which the built-in rolling part scales with exactly as
//!   inside a compiled-in law; the rolling part's history slots follow the plugin's. With the
//!   built-in laws as plugins this is bit-identical to the compiled-in `+rolling` / `+cdt` laws.
//! - `BASE+limit:BASIS` (built-in bases only): the normal force the Coulomb and rolling
//!   limits scale with ([`LimitBasis`]): `repulsive` (the default: the JKR law's Hertz part),
//!   `net` (the net elastic force) or `thornton` (net plus twice the pull-off force,
//!   Thornton 1991), e.g. `hm_jkr+cdt+limit:thornton`. A plugin law computes its own limits.
//! - `BASE+effect:PATH` ([`WithEffect`]): the effect plugin's force and torques are added to
//!   the base law's for every contact; the contact stays active while either keeps it, its
//!   history is the base's slots then the effect's, and the reach is the larger of the two
//!   (e.g. `hertz_mindlin+effect:libfeedtwin_plugin_capillary.so{surface_tension = 0.02}`).
//!
//! Plugins are loaded once per process and never unloaded ([`feedtwin_core::plugin`]).

use feedtwin_contact_sdk::{ContactLaw, LimitBasis, MaterialTable};
use feedtwin_core::plugin::compose::{WithRolling, check_normal_columns};
use feedtwin_core::plugin::{Plugin, PluginLaw};
use feedtwin_rolling::{ConstantTorque, ElasticPlastic};
use std::sync::Arc;

// Former paths of the compositions, kept for downstream modules until they name
// `feedtwin_core::plugin::compose`.
use feedtwin_core::plugin::compose::WithEffect;

/// Keywords of the built-in laws. `+rolling` is the elastic–plastic spring-dashpot rolling
/// resistance (EPSD, holds statics), `+cdt` the constant directional torque (as LIGGGHTS `cdt`);
/// both have the rolling limit μr Fn Ri of the seed's Eq. 16.
pub const BUILTIN: &[&str] = &[
    "hertz_mindlin",
    "hertz_mindlin+rolling",
    "hertz_mindlin+cdt",
    "hm_jkr",
    "hm_jkr+rolling",
    "hm_jkr+cdt",
    "linear_spring",
    "linear_spring+rolling",
    "linear_spring+cdt",
];

/// Builds the built-in law `name` over `materials`, its limits on the default basis.
pub fn builtin(name: &str, materials: &MaterialTable) -> crate::Result<Arc<dyn ContactLaw>> {
    builtin_with(name, materials, LimitBasis::default())
}

/// Builds the built-in law `name` over `materials` with the force basis `limit` of its
/// Coulomb and rolling limits.
pub fn builtin_with(
    name: &str,
    materials: &MaterialTable,
    limit: LimitBasis,
) -> crate::Result<Arc<dyn ContactLaw>> {
    use feedtwin_hertz_mindlin as hm;
    use feedtwin_hm_jkr as jkr;
    use feedtwin_linear_spring as ls;
    Ok(match name {
        "hertz_mindlin" => Arc::new(hm::hertz_mindlin(materials).with_limit(limit)),
        "hertz_mindlin+rolling" => Arc::new(hm::hertz_mindlin_rolling(materials).with_limit(limit)),
        "hertz_mindlin+cdt" => Arc::new(hm::hertz_mindlin_cdt(materials).with_limit(limit)),
        "hm_jkr" => Arc::new(jkr::hm_jkr(materials).with_limit(limit)),
        "hm_jkr+rolling" => Arc::new(jkr::hm_jkr_rolling(materials).with_limit(limit)),
        "hm_jkr+cdt" => Arc::new(jkr::hm_jkr_cdt(materials).with_limit(limit)),
        "linear_spring" => Arc::new(ls::linear_spring(materials)?.with_limit(limit)),
        "linear_spring+rolling" => {
            Arc::new(ls::linear_spring_rolling(materials)?.with_limit(limit))
        }
        "linear_spring+cdt" => Arc::new(ls::linear_spring_cdt(materials)?.with_limit(limit)),
        other => {
            return Err(crate::Error::UnknownLaw {
                name: other.to_string(),
                known: BUILTIN.join(", "),
                nearest: feedtwin_geometry::nearest(other, BUILTIN.iter().copied())
                    .map(|n| n.to_string()),
            });
        }
    })
}

/// A plugin named in a spec: its path and parameter TOML.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PluginRef {
    /// Path of the shared library.
    pub path: String,
    /// Parameters as TOML text (one `key = value` a line; empty for the defaults).
    pub params: String,
}

impl PluginRef {
    fn parse(s: &str) -> crate::Result<Self> {
        let (path, params) = match s.find('{') {
            Some(i) if s.ends_with('}') => (&s[..i], &s[i + 1..s.len() - 1]),
            Some(_) => {
                return Err(crate::Error::LawSpec {
                    spec: s.to_string(),
                    why: "the plugin's parameters must end with `}`".into(),
                });
            }
            None => (s, ""),
        };
        if path.is_empty() {
            return Err(crate::Error::LawSpec {
                spec: s.to_string(),
                why: "a `plugin:` or `effect:` part needs a path".into(),
            });
        }
        let params = params
            .split(',')
            .map(str::trim)
            .filter(|kv| !kv.is_empty())
            .map(|kv| format!("{kv}\n"))
            .collect();
        Ok(Self {
            path: path.to_string(),
            params,
        })
    }

    /// The value of parameter `key` when the spec sets it.
    pub fn param(&self, key: &str) -> Option<f64> {
        self.params.lines().find_map(|l| {
            let (k, v) = l.split_once('=')?;
            (k.trim() == key).then(|| v.trim().parse().ok())?
        })
    }

    /// Sets parameter `key` to `value` (replacing it when set).
    pub fn set_param(&mut self, key: &str, value: f64) {
        let mut lines: Vec<String> = self
            .params
            .lines()
            .filter(|l| l.split_once('=').is_none_or(|(k, _)| k.trim() != key))
            .map(str::to_string)
            .collect();
        lines.push(format!("{key} = {value:?}"));
        self.params = lines.into_iter().map(|l| l + "\n").collect();
    }

    /// The text of this reference in a spec: `PATH` or `PATH{k = v, ...}`.
    pub fn to_spec(&self) -> String {
        let kv: Vec<&str> = self
            .params
            .lines()
            .filter(|l| !l.trim().is_empty())
            .collect();
        if kv.is_empty() {
            self.path.clone()
        } else {
            format!("{}{{{}}}", self.path, kv.join(", "))
        }
    }

    /// Loads the plugin and builds its law over `materials`, with every parameter in units of
    /// a surface energy (N/m, J/m²) multiplied by `cohesion_scale` (see [`build_scaled`]).
    pub fn load(
        &self,
        materials: &MaterialTable,
        cohesion_scale: f64,
    ) -> Result<Arc<PluginLaw>, feedtwin_core::Error> {
        let plugin = Plugin::load(&self.path)?;
        let mut r = self.clone();
        if cohesion_scale != 1.0 {
            for p in plugin
                .info()
                .params
                .iter()
                .filter(|p| is_surface_energy(&p.unit))
            {
                let v = self.param(&p.name).unwrap_or(p.default);
                r.set_param(&p.name, v * cohesion_scale);
            }
        }
        Ok(Arc::new(plugin.create_law(&r.params, materials)?))
    }
}

/// True for the units of a surface energy or tension (force per length), the dimension the
/// cohesion coarse-graining rule applies to.
pub fn is_surface_energy(unit: &str) -> bool {
    let u: String = unit.chars().filter(|c| !c.is_whitespace()).collect();
    matches!(
        u.as_str(),
        "N/m" | "J/m2" | "J/m^2" | "J/m²" | "Nm^-1" | "Jm^-2" | "N·m^-1" | "J·m^-2"
    )
}

/// The base of a spec.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Base {
    /// A compiled-in law of [`BUILTIN`] (with its own `+rolling` / `+cdt`).
    Builtin(String),
    /// A whole law from a plugin.
    Plugin(PluginRef),
}

/// A host rolling part composed with a plugin base.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rolling {
    /// [`ElasticPlastic`] (`+rolling`).
    ElasticPlastic,
    /// [`ConstantTorque`] (`+cdt`).
    ConstantTorque,
}

/// A parsed law spec (see the module doc).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LawSpec {
    /// The base law.
    pub base: Base,
    /// A host rolling part (only with a plugin base; a built-in names its own).
    pub rolling: Option<Rolling>,
    /// The force basis of the limits when the spec names one (built-in bases only).
    pub limit: Option<LimitBasis>,
    /// Additive effect plugins, in order.
    pub effects: Vec<PluginRef>,
}

impl LawSpec {
    /// Parses a spec. A `+` that does not start `rolling`, `cdt` or `effect:` belongs to the
    /// path before it (so paths may contain `+`).
    pub fn parse(spec: &str) -> crate::Result<Self> {
        let mut parts: Vec<String> = Vec::new();
        for tok in spec.split('+') {
            let keyword = tok == "rolling"
                || tok == "cdt"
                || tok.starts_with("effect:")
                || tok.starts_with("limit:");
            match parts.last_mut() {
                Some(last) if !keyword => {
                    last.push('+');
                    last.push_str(tok);
                }
                _ => parts.push(tok.to_string()),
            }
        }
        let mut it = parts.into_iter();
        let head = it.next().unwrap_or_default();
        let mut rest: Vec<String> = it.collect();
        let base = if let Some(p) = head.strip_prefix("plugin:") {
            Base::Plugin(PluginRef::parse(p)?)
        } else {
            // A built-in keeps its own rolling suffix: `hm_jkr+cdt` is one name.
            let mut name = head;
            if let Some(r) = rest.first().filter(|r| *r == "rolling" || *r == "cdt") {
                name = format!("{name}+{r}");
                rest.remove(0);
            }
            Base::Builtin(name)
        };
        let mut rolling = None;
        let mut limit = None;
        let mut effects = Vec::new();
        for (k, r) in rest.iter().enumerate() {
            match r.as_str() {
                l if l.starts_with("limit:") && effects.is_empty() && limit.is_none() => {
                    let err = |why: &str| crate::Error::LawSpec {
                        spec: spec.to_string(),
                        why: format!(
                            "`+limit:{}` {why} (bases: repulsive, net, thornton; for built-in \
                             laws only)",
                            &l[6..]
                        ),
                    };
                    if matches!(base, Base::Plugin(_)) {
                        return Err(err("is given to a plugin law"));
                    }
                    limit = Some(LimitBasis::from_name(&l[6..]).ok_or(err("is unknown"))?);
                }
                "rolling" | "cdt" if k == 0 && matches!(base, Base::Plugin(_)) => {
                    rolling = Some(if r == "rolling" {
                        Rolling::ElasticPlastic
                    } else {
                        Rolling::ConstantTorque
                    })
                }
                e if e.starts_with("effect:") => effects.push(PluginRef::parse(&e[7..])?),
                other => {
                    return Err(crate::Error::LawSpec {
                        spec: spec.to_string(),
                        why: format!(
                            "`+{other}` is not allowed here (a rolling part comes right after \
                             the base, effects after it)"
                        ),
                    });
                }
            }
        }
        Ok(Self {
            base,
            rolling,
            limit,
            effects,
        })
    }
}

impl LawSpec {
    /// The spec as text; [`LawSpec::parse`] of it gives `self` back.
    pub fn to_spec(&self) -> String {
        let mut t = match &self.base {
            Base::Builtin(name) => name.clone(),
            Base::Plugin(p) => format!("plugin:{}", p.to_spec()),
        };
        match self.rolling {
            Some(Rolling::ElasticPlastic) => t.push_str("+rolling"),
            Some(Rolling::ConstantTorque) => t.push_str("+cdt"),
            None => {}
        }
        if let Some(l) = self.limit {
            t.push_str("+limit:");
            t.push_str(l.name());
        }
        for e in &self.effects {
            t.push_str("+effect:");
            t.push_str(&e.to_spec());
        }
        t
    }
}

/// Builds the law a spec names over `materials` (see the module doc).
pub fn build(spec: &str, materials: &MaterialTable) -> crate::Result<Arc<dyn ContactLaw>> {
    build_scaled(spec, materials, 1.0)
}

/// [`build`] for coarse particles: every plugin parameter declared in units of a surface
/// energy or tension (N/m, J/m²) is multiplied by `cohesion_scale`, the factor the built-in
/// JKR surface energy gets (`Fidelity::cohesion_scale`), so a plugin's cohesion is
/// coarse-grained by the same rule as the built-in one and a study names both at the 1 mm
/// reference size. Other parameters are taken as given, at the simulated size.
pub fn build_scaled(
    spec: &str,
    materials: &MaterialTable,
    cohesion_scale: f64,
) -> crate::Result<Arc<dyn ContactLaw>> {
    let s = LawSpec::parse(spec)?;
    let mut law: Arc<dyn ContactLaw> = match &s.base {
        Base::Builtin(name) => builtin_with(name, materials, s.limit.unwrap_or_default())?,
        Base::Plugin(p) => {
            let pl = p
                .load(materials, cohesion_scale)
                .map_err(|e| scaled_err(e, cohesion_scale))?;
            match s.rolling {
                None => pl,
                Some(r) => {
                    check_normal_columns(&pl).map_err(crate::Error::Plugin)?;
                    match r {
                        Rolling::ElasticPlastic => Arc::new(WithRolling::new(
                            pl,
                            ElasticPlastic::default(),
                            "+rolling",
                            materials,
                        )),
                        Rolling::ConstantTorque => {
                            Arc::new(WithRolling::new(pl, ConstantTorque, "+cdt", materials))
                        }
                    }
                }
            }
        }
    };
    for e in &s.effects {
        let effect = e
            .load(materials, cohesion_scale)
            .map_err(|e| scaled_err(e, cohesion_scale))?;
        law = Arc::new(WithEffect::new(law, effect));
    }
    Ok(law)
}

/// A plugin error, saying when parameters were coarse-grained.
fn scaled_err(error: feedtwin_core::Error, cohesion_scale: f64) -> crate::Error {
    if cohesion_scale == 1.0 {
        crate::Error::Plugin(error)
    } else {
        crate::Error::PluginScaled {
            error,
            scale: cohesion_scale,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn surface_energy_units_are_recognised_and_others_not() {
        for u in ["N/m", "J/m²", "J/m^2", "J/m2", " N / m "] {
            assert!(is_surface_energy(u), "{u}");
        }
        for u in ["m", "m³", "rad", "N", "Pa", "J", "N/m²", ""] {
            assert!(!is_surface_energy(u), "{u}");
        }
    }

    #[test]
    fn specs_parse_into_base_rolling_and_effects() {
        let s = LawSpec::parse("hm_jkr+cdt").unwrap();
        assert_eq!(s.base, Base::Builtin("hm_jkr+cdt".into()));
        assert_eq!((s.rolling, s.effects.len()), (None, 0));
        let s =
            LawSpec::parse("plugin:/a/lib+x.so+rolling+effect:/b/c.so{v = 1e-12, g = 2}").unwrap();
        assert_eq!(
            s.base,
            Base::Plugin(PluginRef {
                path: "/a/lib+x.so".into(),
                params: String::new()
            })
        );
        assert_eq!(s.rolling, Some(Rolling::ElasticPlastic));
        assert_eq!(s.effects[0].path, "/b/c.so");
        assert_eq!(s.effects[0].params, "v = 1e-12\ng = 2\n");
        let e = LawSpec::parse("plugin:/a.so+effect:/b.so+cdt").unwrap_err();
        assert!(
            matches!(&e, crate::Error::LawSpec { why, .. } if why.starts_with("`+cdt`")),
            "{e:?}"
        );
        assert!(e.to_string().contains("`+cdt` is not allowed here"), "{e}");
        let e = build("hertz", &crate::plugins::check_materials())
            .err()
            .unwrap();
        assert!(
            matches!(&e, crate::Error::UnknownLaw { name, .. } if name == "hertz"),
            "{e:?}"
        );
        assert!(e.to_string().contains("unknown contact law `hertz`"), "{e}");
        let e = build("plugin:/no/such.so", &crate::plugins::check_materials())
            .err()
            .unwrap();
        assert!(
            matches!(
                e,
                crate::Error::Plugin(feedtwin_core::Error::FileMissing { .. })
            ),
            "{e:?}"
        );
        assert!(e.to_string().contains("does not exist"), "{e}");
    }

    #[test]
    fn a_limit_basis_is_read_for_built_in_laws_only() {
        for (name, basis) in LimitBasis::NAMES {
            let s = LawSpec::parse(&format!("hm_jkr+cdt+limit:{name}")).unwrap();
            assert_eq!(s.base, Base::Builtin("hm_jkr+cdt".into()));
            assert_eq!(s.limit, Some(basis));
        }
        assert_eq!(LawSpec::parse("hm_jkr").unwrap().limit, None);
        let e = LawSpec::parse("hm_jkr+limit:coulomb").unwrap_err();
        assert!(
            e.to_string()
                .contains("`+limit:coulomb` is unknown (bases: repulsive, net, thornton"),
            "{e}"
        );
        let e = LawSpec::parse("plugin:/a.so+limit:net").unwrap_err();
        assert!(e.to_string().contains("is given to a plugin law"), "{e}");
        let e = LawSpec::parse("hm_jkr+effect:/b.so+limit:net").unwrap_err();
        assert!(matches!(e, crate::Error::LawSpec { .. }), "{e:?}");
        let e = LawSpec::parse("hm_jkr+limit:net+limit:net").unwrap_err();
        assert!(matches!(e, crate::Error::LawSpec { .. }), "{e:?}");
        let m = crate::plugins::check_materials();
        assert_eq!(
            build("hm_jkr+cdt+limit:net", &m).unwrap().name(),
            "hm_jkr+cdt"
        );
    }

    #[test]
    fn a_spec_prints_back_to_itself_and_its_effect_parameters_can_be_set() {
        for text in [
            "hm_jkr+cdt",
            "plugin:/a/lib+x.so+rolling+effect:/b/c.so{v = 1e-12, g = 2}",
            "hertz_mindlin+effect:/c.so",
            "hm_jkr+cdt+limit:thornton+effect:/c.so",
        ] {
            let s = LawSpec::parse(text).unwrap();
            assert_eq!(s.to_spec(), text);
            assert_eq!(LawSpec::parse(&s.to_spec()).unwrap(), s);
        }
        let mut s = LawSpec::parse("hertz_mindlin+effect:/c.so{v = 1e-12, g = 2}").unwrap();
        assert_eq!(s.effects[0].param("g"), Some(2.0));
        assert_eq!(s.effects[0].param("h"), None);
        s.effects[0].set_param("g", 0.025);
        s.effects[0].set_param("h", 3.0);
        assert_eq!(s.effects[0].param("g"), Some(0.025));
        assert_eq!(s.effects[0].param("v"), Some(1e-12));
        assert_eq!(
            s.to_spec(),
            "hertz_mindlin+effect:/c.so{v = 1e-12, g = 0.025, h = 3.0}"
        );
    }
}
