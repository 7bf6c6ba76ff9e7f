//! Contact laws by name, so study files and commands can name them: the built-in laws, whole
//! laws loaded from plugins, and compositions of the two, all written as one *law spec*.
//!
//! Composition is configuration. A law spec is a base law, an optional host rolling part and
//! any number of additive effect plugins, joined by `+`:
//!
//! ```text
//! spec    = base [ "+rolling" | "+cdt" ] { "+effect:" plugin }
//! base    = built-in name | "plugin:" plugin
//! plugin  = PATH [ "{" key = value, ... "}" ]      (the plugin's parameters, numbers only)
//! ```
//!
//! - `hertz_mindlin`, `hm_jkr+cdt`, ...: the compiled-in laws of [`BUILTIN`] (unchanged).
//! - `plugin:PATH`: the whole law (normal, damping, tangential, its own rolling if any) from
//!   the plugin at PATH, e.g. `plugin:target/release/libfeedtwin_plugin_hertz_mindlin.so`.
//! - `plugin:PATH+rolling` / `plugin:PATH+cdt`: normal = plugin, rolling = built-in
//!   ([`ElasticPlastic`] or [`ConstantTorque`]). The plugin must report, per contact, the
//!   repulsive elastic normal force and the normal stiffness (the ABI's optional output
//!   columns), which the built-in rolling part scales with exactly as inside a compiled-in law;
//!   the rolling part's history slots follow the plugin's. With the built-in laws as plugins
//!   this is bit-identical to the compiled-in `+rolling` / `+cdt` laws.
//! - `BASE+effect:PATH`: the effect plugin's force and torques are added to the base law's for
//!   every contact; the contact stays active while either keeps it, its history is the base's
//!   slots then the effect's, and the reach is the larger of the two (e.g.
//!   `hertz_mindlin+effect:libfeedtwin_plugin_capillary.so{surface_tension = 0.02}`).
//!
//! Plugins are loaded once per process and never unloaded ([`feedtwin_core::plugin`]).

use feedtwin_contact_sdk::parts::{RollingInput, RollingPart};
use feedtwin_contact_sdk::vec3::{self, Vec3};
use feedtwin_contact_sdk::{ContactBatch, ContactLaw, ContactOutput, MaterialTable, PairConstants};
use feedtwin_core::plugin::{Plugin, PluginError, PluginLaw};
use feedtwin_rolling::{ConstantTorque, ElasticPlastic};
use std::sync::{Arc, OnceLock};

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

/// Builds the built-in law `name` over `materials`.
pub fn builtin(name: &str, materials: &MaterialTable) -> Result<Arc<dyn ContactLaw>, String> {
    Ok(match name {
        "hertz_mindlin" => Arc::new(feedtwin_hertz_mindlin::hertz_mindlin(materials)),
        "hertz_mindlin+rolling" => {
            Arc::new(feedtwin_hertz_mindlin::hertz_mindlin_rolling(materials))
        }
        "hertz_mindlin+cdt" => Arc::new(feedtwin_hertz_mindlin::hertz_mindlin_cdt(materials)),
        "hm_jkr" => Arc::new(feedtwin_hm_jkr::hm_jkr(materials)),
        "hm_jkr+rolling" => Arc::new(feedtwin_hm_jkr::hm_jkr_rolling(materials)),
        "hm_jkr+cdt" => Arc::new(feedtwin_hm_jkr::hm_jkr_cdt(materials)),
        "linear_spring" => {
            Arc::new(feedtwin_linear_spring::linear_spring(materials).map_err(|e| e.to_string())?)
        }
        "linear_spring+rolling" => Arc::new(
            feedtwin_linear_spring::linear_spring_rolling(materials).map_err(|e| e.to_string())?,
        ),
        "linear_spring+cdt" => Arc::new(
            feedtwin_linear_spring::linear_spring_cdt(materials).map_err(|e| e.to_string())?,
        ),
        other => {
            return Err(format!(
                "unknown contact law `{other}`; known: {}, plugin:PATH[+rolling|+cdt], \
                 and any of them followed by +effect:PATH",
                BUILTIN.join(", ")
            ));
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
    fn parse(s: &str) -> Result<Self, String> {
        let (path, params) = match s.find('{') {
            Some(i) if s.ends_with('}') => (&s[..i], &s[i + 1..s.len() - 1]),
            Some(_) => return Err(format!("plugin `{s}`: parameters must end with `}}`")),
            None => (s, ""),
        };
        if path.is_empty() {
            return Err("`plugin:` needs a path".into());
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
    ) -> Result<Arc<PluginLaw>, PluginError> {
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
    /// Additive effect plugins, in order.
    pub effects: Vec<PluginRef>,
}

impl LawSpec {
    /// Parses a spec. A `+` that does not start `rolling`, `cdt` or `effect:` belongs to the
    /// path before it (so paths may contain `+`).
    pub fn parse(spec: &str) -> Result<Self, String> {
        let mut parts: Vec<String> = Vec::new();
        for tok in spec.split('+') {
            let keyword = tok == "rolling" || tok == "cdt" || tok.starts_with("effect:");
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
        let mut effects = Vec::new();
        for (k, r) in rest.iter().enumerate() {
            match r.as_str() {
                "rolling" | "cdt" if k == 0 && matches!(base, Base::Plugin(_)) => {
                    rolling = Some(if r == "rolling" {
                        Rolling::ElasticPlastic
                    } else {
                        Rolling::ConstantTorque
                    })
                }
                e if e.starts_with("effect:") => effects.push(PluginRef::parse(&e[7..])?),
                other => {
                    return Err(format!(
                        "law spec `{spec}`: `+{other}` is not allowed here (a rolling part \
                         comes right after the base, effects after it)"
                    ));
                }
            }
        }
        Ok(Self {
            base,
            rolling,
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
        for e in &self.effects {
            t.push_str("+effect:");
            t.push_str(&e.to_spec());
        }
        t
    }
}

/// Builds the law a spec names over `materials` (see the module doc).
pub fn build(spec: &str, materials: &MaterialTable) -> Result<Arc<dyn ContactLaw>, String> {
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
) -> Result<Arc<dyn ContactLaw>, String> {
    let s = LawSpec::parse(spec)?;
    let mut law: Arc<dyn ContactLaw> = match &s.base {
        Base::Builtin(name) => builtin(name, materials)?,
        Base::Plugin(p) => {
            let pl = p
                .load(materials, cohesion_scale)
                .map_err(|e| scaled_err(e, cohesion_scale))?;
            match s.rolling {
                None => pl,
                Some(r) => {
                    check_normal_columns(&pl).map_err(|e| e.to_string())?;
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

/// A plugin error, saying when parameters were coarse-grained (a value in range at 1 mm can
/// leave the plugin's range once scaled).
fn scaled_err(e: PluginError, cohesion_scale: f64) -> String {
    if cohesion_scale == 1.0 {
        e.to_string()
    } else {
        format!(
            "{e} (surface-energy parameters are multiplied by {cohesion_scale:.4} for the \
             particle size: the cohesion coarse-graining rule of [fidelity])"
        )
    }
}

/// Asks the plugin for its normal columns on an empty batch, so a plugin that cannot provide
/// them is refused when the law is built rather than at the first contact.
fn check_normal_columns(law: &PluginLaw) -> Result<(), PluginError> {
    let b = ContactBatch {
        delta: &[],
        normal: &[],
        v_rel: &[],
        w_rel: &[],
        r_eff: &[],
        m_eff: &[],
        arm_i: &[],
        arm_j: &[],
        inv_inertia_i: &[],
        inv_inertia_j: &[],
        pair: &[],
        dt: 0.0,
    };
    let mut out = ContactOutput {
        force: &mut [],
        torque_i: &mut [],
        torque_j: &mut [],
        f_normal: &mut [],
        keep: &mut [],
    };
    law.compute_with_normal_columns(&b, &mut [], &mut out, &mut [], &mut [])
}

/// Contacts per inner call of a composition (the engine's batch size).
const CHUNK: usize = 64;

/// The contacts `lo..hi` of a batch.
fn sub<'a>(b: &ContactBatch<'a>, lo: usize, hi: usize) -> ContactBatch<'a> {
    ContactBatch {
        delta: &b.delta[lo..hi],
        normal: &b.normal[lo..hi],
        v_rel: &b.v_rel[lo..hi],
        w_rel: &b.w_rel[lo..hi],
        r_eff: &b.r_eff[lo..hi],
        m_eff: &b.m_eff[lo..hi],
        arm_i: &b.arm_i[lo..hi],
        arm_j: &b.arm_j[lo..hi],
        inv_inertia_i: &b.inv_inertia_i[lo..hi],
        inv_inertia_j: &b.inv_inertia_j[lo..hi],
        pair: &b.pair[lo..hi],
        dt: b.dt,
    }
}

/// Calls `f` on consecutive runs of at most [`CHUNK`] contacts of `b`, with their history
/// (stride `stride`) and outputs, so compositions can keep per-run scratch on the stack.
fn chunked(
    b: &ContactBatch<'_>,
    history: &mut [f64],
    stride: usize,
    out: &mut ContactOutput<'_>,
    mut f: impl FnMut(&ContactBatch<'_>, &mut [f64], &mut ContactOutput<'_>),
) {
    for lo in (0..b.len()).step_by(CHUNK) {
        let hi = (lo + CHUNK).min(b.len());
        let mut o = ContactOutput {
            force: &mut out.force[lo..hi],
            torque_i: &mut out.torque_i[lo..hi],
            torque_j: &mut out.torque_j[lo..hi],
            f_normal: &mut out.f_normal[lo..hi],
            keep: &mut out.keep[lo..hi],
        };
        f(
            &sub(b, lo, hi),
            &mut history[lo * stride..hi * stride],
            &mut o,
        );
    }
}

/// Copies the first `w` slots of each of `n` records of stride `stride` from `src` (offset
/// `off` in each record) into the packed `dst`, or back when `back`.
fn repack(
    src: &mut [f64],
    dst: &mut [f64],
    n: usize,
    stride: usize,
    off: usize,
    w: usize,
    back: bool,
) {
    for k in 0..n {
        let s = &mut src[k * stride + off..k * stride + off + w];
        let d = &mut dst[k * w..(k + 1) * w];
        if back {
            s.copy_from_slice(d);
        } else {
            d.copy_from_slice(s);
        }
    }
}

/// A plugin law (normal, damping, tangential) with a built-in rolling part `R`.
pub struct WithRolling<R> {
    inner: Arc<PluginLaw>,
    rolling: R,
    pairs: Vec<PairConstants>,
    name: String,
    error: OnceLock<PluginError>,
}

impl<R: RollingPart> WithRolling<R> {
    /// Composes `inner` with `rolling` (named `inner` + `suffix`).
    pub fn new(inner: Arc<PluginLaw>, rolling: R, suffix: &str, materials: &MaterialTable) -> Self {
        Self {
            name: format!("{}{suffix}", inner.name()),
            inner,
            rolling,
            pairs: materials.pair_constants(),
            error: OnceLock::new(),
        }
    }

    /// The first error the plugin reported, if any.
    pub fn error(&self) -> Option<&PluginError> {
        self.error.get().or_else(|| self.inner.error())
    }

    fn chunk(&self, b: &ContactBatch<'_>, history: &mut [f64], out: &mut ContactOutput<'_>) {
        let n = b.len();
        let hi = self.inner.history_len();
        let stride = hi + R::HISTORY;
        let mut f_rep = [0.0; CHUNK];
        let mut k_n = [0.0; CHUNK];
        let mut h_inner = vec![0.0; n * hi];
        repack(history, &mut h_inner, n, stride, 0, hi, false);
        let r = self.inner.compute_with_normal_columns(
            b,
            &mut h_inner,
            out,
            &mut f_rep[..n],
            &mut k_n[..n],
        );
        if let Err(e) = r {
            let _ = self.error.set(e);
            out.force[..n].fill([f64::NAN; 3]);
            return;
        }
        repack(history, &mut h_inner, n, stride, 0, hi, true);
        for k in 0..n {
            let h_r = &mut history[k * stride + hi..(k + 1) * stride];
            if out.keep[k] == 0 {
                h_r.fill(0.0);
                continue;
            }
            let (ti, tj) = self.rolling.torque(
                &self.pairs[b.pair[k] as usize],
                &RollingInput {
                    normal: b.normal[k],
                    w_rel: b.w_rel[k],
                    f_normal: f_rep[k],
                    k_normal: k_n[k],
                    r_eff: b.r_eff[k],
                    arm_i: b.arm_i[k],
                    arm_j: b.arm_j[k],
                    inv_inertia_i: b.inv_inertia_i[k],
                    inv_inertia_j: b.inv_inertia_j[k],
                    dt: b.dt,
                },
                h_r,
            );
            out.torque_i[k] = vec3::add(out.torque_i[k], ti);
            out.torque_j[k] = vec3::add(out.torque_j[k], tj);
        }
    }
}

impl<R: RollingPart> ContactLaw for WithRolling<R> {
    fn name(&self) -> &str {
        &self.name
    }
    fn history_len(&self) -> usize {
        self.inner.history_len() + R::HISTORY
    }
    fn reach(&self, r_eff_max: f64) -> f64 {
        self.inner.reach(r_eff_max)
    }
    fn species_count(&self) -> usize {
        self.inner.species_count()
    }
    fn compute(&self, b: &ContactBatch<'_>, history: &mut [f64], out: &mut ContactOutput<'_>) {
        chunked(b, history, self.history_len(), out, |b, h, o| {
            self.chunk(b, h, o)
        });
    }
    fn contact_time(&self, pair: u32, r_eff: f64, m_eff: f64, speed: f64) -> Option<f64> {
        self.inner.contact_time(pair, r_eff, m_eff, speed)
    }
}

/// A base law with an additive effect plugin (see the module doc).
pub struct WithEffect {
    base: Arc<dyn ContactLaw>,
    effect: Arc<PluginLaw>,
    name: String,
}

impl WithEffect {
    /// Adds `effect` to `base`.
    pub fn new(base: Arc<dyn ContactLaw>, effect: Arc<PluginLaw>) -> Self {
        Self {
            name: format!("{}+effect:{}", base.name(), effect.name()),
            base,
            effect,
        }
    }

    /// The effect's law.
    pub fn effect(&self) -> &Arc<PluginLaw> {
        &self.effect
    }

    fn chunk(&self, b: &ContactBatch<'_>, history: &mut [f64], out: &mut ContactOutput<'_>) {
        let n = b.len();
        let (hb, he) = (self.base.history_len(), self.effect.history_len());
        let stride = hb + he;
        let mut h_b = vec![0.0; n * hb];
        let mut h_e = vec![0.0; n * he];
        repack(history, &mut h_b, n, stride, 0, hb, false);
        repack(history, &mut h_e, n, stride, hb, he, false);
        self.base.compute(b, &mut h_b, out);
        let mut force: [Vec3; CHUNK] = [vec3::ZERO; CHUNK];
        let mut ti: [Vec3; CHUNK] = [vec3::ZERO; CHUNK];
        let mut tj: [Vec3; CHUNK] = [vec3::ZERO; CHUNK];
        let mut f_n = [0.0; CHUNK];
        let mut keep = [0u8; CHUNK];
        self.effect.compute(
            b,
            &mut h_e,
            &mut ContactOutput {
                force: &mut force[..n],
                torque_i: &mut ti[..n],
                torque_j: &mut tj[..n],
                f_normal: &mut f_n[..n],
                keep: &mut keep[..n],
            },
        );
        for k in 0..n {
            out.force[k] = vec3::add(out.force[k], force[k]);
            out.torque_i[k] = vec3::add(out.torque_i[k], ti[k]);
            out.torque_j[k] = vec3::add(out.torque_j[k], tj[k]);
            out.f_normal[k] += f_n[k];
            out.keep[k] |= keep[k];
        }
        repack(history, &mut h_b, n, stride, 0, hb, true);
        repack(history, &mut h_e, n, stride, hb, he, true);
    }
}

impl ContactLaw for WithEffect {
    fn name(&self) -> &str {
        &self.name
    }
    fn history_len(&self) -> usize {
        self.base.history_len() + self.effect.history_len()
    }
    fn reach(&self, r_eff_max: f64) -> f64 {
        self.base.reach(r_eff_max).max(self.effect.reach(r_eff_max))
    }
    fn species_count(&self) -> usize {
        self.base.species_count()
    }
    fn compute(&self, b: &ContactBatch<'_>, history: &mut [f64], out: &mut ContactOutput<'_>) {
        chunked(b, history, self.history_len(), out, |b, h, o| {
            self.chunk(b, h, o)
        });
    }
    fn contact_time(&self, pair: u32, r_eff: f64, m_eff: f64, speed: f64) -> Option<f64> {
        self.base.contact_time(pair, r_eff, m_eff, speed)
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
        assert!(e.contains("`+cdt` is not allowed here"), "{e}");
        let e = build("hertz", &crate::plugins::check_materials())
            .err()
            .unwrap();
        assert!(e.contains("unknown contact law `hertz`"), "{e}");
        let e = build("plugin:/no/such.so", &crate::plugins::check_materials())
            .err()
            .unwrap();
        assert!(e.contains("does not exist"), "{e}");
    }

    #[test]
    fn a_spec_prints_back_to_itself_and_its_effect_parameters_can_be_set() {
        for text in [
            "hm_jkr+cdt",
            "plugin:/a/lib+x.so+rolling+effect:/b/c.so{v = 1e-12, g = 2}",
            "hertz_mindlin+effect:/c.so",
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
