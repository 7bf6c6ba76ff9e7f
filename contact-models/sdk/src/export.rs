//! Exporting a Rust [`ContactLaw`] as a plugin: implement [`ContactPlugin`] and call
//! [`export_contact_plugin!`](crate::export_contact_plugin) once in a `cdylib` crate.
//!
//! The macro emits the versioned entry symbol of [`crate::abi`]; the entries themselves are the
//! generic functions of this module, each of which runs its body under `catch_unwind`, so a
//! panic or a refused parameter becomes a status code and a message in the host's buffer and
//! never unwinds across the C boundary (which would abort the process).
//!
//! The law must be `Send + Sync` in fact, not only in type: the host calls `compute` from
//! several threads at once on disjoint batches, so the state must be read-only after `create`.

// NOTE: this module turns raw pointers from the host into slices; that is the plugin side of
// the boundary, and the one place in the SDK where unsafe code is needed.
#![allow(unsafe_code)]

use crate::abi::{self, BatchC, EffectInfo, ErrorBuf, MaterialsC, OutputC, ParamInfo, status};
use crate::parts::{DampingPart, NormalPart, RollingPart, TangentialPart};
use crate::{Composed, ContactBatch, ContactLaw, ContactOutput, MaterialTable, Species};
use std::ffi::{CStr, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// A contact law that can be exported through the C ABI.
pub trait ContactPlugin: 'static {
    /// The law the plugin builds.
    type Law: ContactLaw + 'static;
    /// Law name, e.g. `c"capillary"`.
    const NAME: &'static CStr;
    /// Plugin version, e.g. `c"0.1.0"`.
    const VERSION: &'static CStr;
    /// One-line description.
    const DESCRIPTION: &'static CStr;
    /// The parameters read from the parameter TOML (defaults must lie in their ranges).
    const PARAMS: &'static [ParamInfo];
    /// The physical effect the law adds, if any.
    const EFFECT: EffectInfo = EffectInfo::NONE;

    /// Builds the law from validated parameters and the material table; `Err` is reported to
    /// the host as invalid parameters.
    fn create(params: &Params, materials: &MaterialTable) -> Result<Self::Law, String>;

    /// Writes, for every contact of `batch`, the repulsive elastic normal force (N, clipped at
    /// zero; 0 for an inactive contact) and the normal stiffness (N/m) a host rolling part
    /// needs, from `history` as it is before the step's `compute` (which it must not change).
    /// Returns false when the law cannot provide them (the default). For a [`Composed`] law,
    /// [`composed_normal_columns`] does it.
    fn normal_columns(
        law: &Self::Law,
        batch: &ContactBatch<'_>,
        history: &[f64],
        f_repulsive: &mut [f64],
        k_normal: &mut [f64],
    ) -> bool {
        let _ = (law, batch, history, f_repulsive, k_normal);
        false
    }
}

/// Parameter values after validation against the declared [`ParamInfo`] list: every declared
/// key has a value (the default when absent), in its range.
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    values: Vec<(String, f64)>,
}

impl Params {
    /// Parses `text` (a flat TOML table of numbers) against `declared`. Unknown keys, values
    /// that are not numbers, and values outside `[min, max]` are refused with a message that
    /// names the key and lists what is allowed.
    pub fn parse(text: &str, declared: &[ParamSpec]) -> Result<Self, String> {
        let table: toml::Table = text
            .parse()
            .map_err(|e| format!("parameters are not valid TOML: {e}"))?;
        for key in table.keys() {
            if !declared.iter().any(|d| d.name == key) {
                let known: Vec<&str> = declared.iter().map(|d| d.name).collect();
                return Err(format!(
                    "unknown parameter `{key}`; known: {}",
                    if known.is_empty() {
                        "none".to_string()
                    } else {
                        known.join(", ")
                    }
                ));
            }
        }
        let mut values = Vec::with_capacity(declared.len());
        for d in declared {
            let v = match table.get(d.name) {
                None => d.default,
                Some(toml::Value::Float(x)) => *x,
                Some(toml::Value::Integer(i)) => *i as f64,
                Some(other) => {
                    return Err(format!(
                        "parameter `{}` must be a number ({}), found {}",
                        d.name,
                        d.unit,
                        other.type_str()
                    ));
                }
            };
            if !(v >= d.min && v <= d.max) {
                return Err(format!(
                    "parameter `{}` = {v} is out of range [{}, {}] {}",
                    d.name, d.min, d.max, d.unit
                ));
            }
            values.push((d.name.to_string(), v));
        }
        Ok(Self { values })
    }

    /// The value of the declared parameter `name`.
    ///
    /// # Panics
    /// When `name` was not declared (a programming error in the plugin, caught at the boundary).
    pub fn get(&self, name: &str) -> f64 {
        self.values
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| *v)
            .unwrap_or_else(|| panic!("parameter `{name}` is not declared"))
    }
}

/// A declared parameter with Rust strings, as read back from [`ParamInfo`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamSpec {
    /// Key.
    pub name: &'static str,
    /// Unit.
    pub unit: &'static str,
    /// Description.
    pub doc: &'static str,
    /// Default value.
    pub default: f64,
    /// Minimum.
    pub min: f64,
    /// Maximum.
    pub max: f64,
}

impl ParamSpec {
    /// Reads a static [`ParamInfo`] made with [`ParamInfo::new`].
    ///
    /// # Safety
    /// The three string pointers must point to static, nul-terminated UTF-8 text.
    pub unsafe fn from_static(p: &ParamInfo) -> Self {
        // SAFETY: the caller guarantees static, nul-terminated strings.
        let s = |c| unsafe { static_str(c) };
        Self {
            name: s(p.name),
            unit: s(p.unit),
            doc: s(p.doc),
            default: p.default,
            min: p.min,
            max: p.max,
        }
    }
}

/// The parameters of `P` as Rust strings.
pub fn param_specs<P: ContactPlugin>() -> Vec<ParamSpec> {
    // SAFETY: `ParamInfo::new` only accepts `&'static CStr`, so every pointer is static text.
    P::PARAMS
        .iter()
        .map(|p| unsafe { ParamSpec::from_static(p) })
        .collect()
}

/// The effect `P` declares, as (effect name, strength parameter).
pub fn effect_of<P: ContactPlugin>() -> Option<(&'static str, &'static str)> {
    let e = P::EFFECT;
    if e.name.is_null() {
        return None;
    }
    // SAFETY: the descriptor's strings are static, nul-terminated text (the ABI contract that
    // `EffectInfo::new` enforces with `&'static CStr`).
    Some(unsafe { (static_str(e.name), static_str(e.strength_param)) })
}

/// # Safety
/// `p` must be null or point to static, nul-terminated text.
unsafe fn static_str(p: *const std::ffi::c_char) -> &'static str {
    if p.is_null() {
        return "";
    }
    // SAFETY: guaranteed by the caller.
    unsafe { CStr::from_ptr(p) }.to_str().unwrap_or("")
}

/// Why an entry failed, before it becomes a status code.
enum Failure {
    Params(String),
    Runtime(String),
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "panic with a non-text payload".to_string()
    }
}

/// Copies `msg` into the host's buffer, truncated at a character boundary.
///
/// # Safety
/// `err` must be null or point to a valid [`ErrorBuf`] whose `ptr` has `cap` writable bytes.
unsafe fn write_error(err: *mut ErrorBuf, msg: &str) {
    if err.is_null() {
        return;
    }
    // SAFETY: guaranteed by the caller.
    let e = unsafe { &mut *err };
    if e.ptr.is_null() {
        return;
    }
    let mut n = msg.len().min(e.cap);
    while !msg.is_char_boundary(n) {
        n -= 1;
    }
    // SAFETY: `n <= cap` bytes are written into the host's buffer; the regions cannot overlap
    // (the message is the plugin's own string).
    unsafe { std::ptr::copy_nonoverlapping(msg.as_ptr(), e.ptr, n) };
    e.len = n;
}

/// Runs `f`, turning a failure or a panic into a status code and a message in `err`.
///
/// # Safety
/// As [`write_error`].
unsafe fn guarded(err: *mut ErrorBuf, f: impl FnOnce() -> Result<(), Failure>) -> i32 {
    let (code, msg) = match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => return status::OK,
        Ok(Err(Failure::Params(m))) => (status::INVALID_PARAMS, m),
        Ok(Err(Failure::Runtime(m))) => (status::RUNTIME_ERROR, m),
        Err(payload) => (status::PANIC, panic_message(payload.as_ref())),
    };
    // NOTE: formatting the message cannot panic in practice, but a panic here must not unwind
    // either, so it is guarded too (and the code still returned).
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: guaranteed by the caller.
        unsafe { write_error(err, &msg) }
    }));
    code
}

/// A slice of `n` entries at `p` (empty when `n == 0`, whatever `p` is).
///
/// # Safety
/// When `n > 0`, `p` must address `n` initialised entries valid for the call.
unsafe fn cols<'a, T>(p: *const T, n: usize) -> Result<&'a [T], Failure> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(Failure::Runtime("null column pointer".into()));
    }
    // SAFETY: guaranteed by the caller.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// As [`cols`], writable.
///
/// # Safety
/// When `n > 0`, `p` must address `n` entries writable for the call and not aliased.
unsafe fn cols_mut<'a, T>(p: *mut T, n: usize) -> Result<&'a mut [T], Failure> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(Failure::Runtime("null column pointer".into()));
    }
    // SAFETY: guaranteed by the caller.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// Rebuilds the material table the host passed.
///
/// # Safety
/// `m` must point to a valid [`MaterialsC`] whose arrays hold the stated counts.
unsafe fn materials_from(m: *const MaterialsC) -> Result<MaterialTable, Failure> {
    if m.is_null() {
        return Err(Failure::Params("no material table".into()));
    }
    // SAFETY: guaranteed by the caller.
    let m = unsafe { &*m };
    // SAFETY: guaranteed by the caller.
    let species = unsafe { cols(m.species, m.n_species)? };
    // SAFETY: guaranteed by the caller.
    let pairs = unsafe { cols(m.pairs, m.n_pairs)? };
    let species = species
        .iter()
        .map(|s| {
            // SAFETY: the name is `name_len` bytes of the host's table.
            let name = unsafe { cols(s.name, s.name_len) }?;
            Ok(Species {
                name: String::from_utf8_lossy(name).into_owned(),
                youngs_modulus: s.youngs_modulus,
                poisson_ratio: s.poisson_ratio,
                density: s.density,
            })
        })
        .collect::<Result<Vec<_>, Failure>>()?;
    let pairs = pairs.to_vec();
    MaterialTable::new(species, pairs).map_err(|e| Failure::Params(e.to_string()))
}

/// The `create` entry of `P`.
///
/// # Safety
/// The pointers must satisfy [`abi::CreateFn`]'s contract (see ABI.md).
pub unsafe extern "C" fn create<P: ContactPlugin>(
    params: *const u8,
    params_len: usize,
    materials: *const MaterialsC,
    state_out: *mut *mut c_void,
    err: *mut ErrorBuf,
) -> i32 {
    // SAFETY: the host passes a valid error buffer (ABI.md).
    unsafe {
        guarded(err, || {
            if state_out.is_null() {
                return Err(Failure::Runtime("null state_out".into()));
            }
            let text = cols(params, params_len)?;
            let text = std::str::from_utf8(text)
                .map_err(|e| Failure::Params(format!("parameters are not UTF-8: {e}")))?;
            let params = Params::parse(text, &param_specs::<P>()).map_err(Failure::Params)?;
            let table = materials_from(materials)?;
            let law = P::create(&params, &table).map_err(Failure::Params)?;
            *state_out = Box::into_raw(Box::new(law)) as *mut c_void;
            Ok(())
        })
    }
}

/// The `destroy` entry of `P`.
///
/// # Safety
/// `state` must be null or a pointer returned by `create::<P>` not yet destroyed.
pub unsafe extern "C" fn destroy<P: ContactPlugin>(state: *mut c_void) {
    if state.is_null() {
        return;
    }
    // NOTE: a panic in the law's Drop must not unwind into the host; it is swallowed.
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: `state` came from `Box::into_raw` in `create::<P>` (caller's contract).
        drop(unsafe { Box::from_raw(state as *mut P::Law) })
    }));
}

/// The `history_len` entry of `P`.
///
/// # Safety
/// `state` must be a live pointer returned by `create::<P>`.
pub unsafe extern "C" fn history_len<P: ContactPlugin>(state: *const c_void) -> usize {
    catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: caller's contract.
        unsafe { &*(state as *const P::Law) }.history_len()
    }))
    // NOTE: an impossible stride makes the host's column-length check refuse every batch.
    .unwrap_or(usize::MAX)
}

/// The `compute` entry of `P`.
///
/// # Safety
/// The pointers must satisfy [`abi::ComputeFn`]'s contract (see ABI.md).
pub unsafe extern "C" fn compute<P: ContactPlugin>(
    law_state: *const c_void,
    batch: *const BatchC,
    history: *mut f64,
    history_len: usize,
    out: *const OutputC,
    err: *mut ErrorBuf,
) -> i32 {
    // SAFETY: the host passes a valid error buffer (ABI.md).
    unsafe {
        guarded(err, || {
            if law_state.is_null() || batch.is_null() || out.is_null() {
                return Err(Failure::Runtime("null state, batch or output".into()));
            }
            let law = &*(law_state as *const P::Law);
            let b = &*batch;
            let o = &*out;
            let n = b.n;
            let stride = law.history_len();
            if n.checked_mul(stride) != Some(history_len) {
                return Err(Failure::Runtime(format!(
                    "history has {history_len} slots, expected {n} contacts × {stride}"
                )));
            }
            let cb = ContactBatch {
                delta: cols(b.delta, n)?,
                normal: cols(b.normal, n)?,
                v_rel: cols(b.v_rel, n)?,
                w_rel: cols(b.w_rel, n)?,
                r_eff: cols(b.r_eff, n)?,
                m_eff: cols(b.m_eff, n)?,
                arm_i: cols(b.arm_i, n)?,
                arm_j: cols(b.arm_j, n)?,
                inv_inertia_i: cols(b.inv_inertia_i, n)?,
                inv_inertia_j: cols(b.inv_inertia_j, n)?,
                pair: cols(b.pair, n)?,
                dt: b.dt,
            };
            let h = cols_mut(history, history_len)?;
            let mut co = ContactOutput {
                force: cols_mut(o.force, n)?,
                torque_i: cols_mut(o.torque_i, n)?,
                torque_j: cols_mut(o.torque_j, n)?,
                f_normal: cols_mut(o.f_normal, n)?,
                keep: cols_mut(o.keep, n)?,
            };
            // NOTE: the optional columns are computed first, from the history before this
            // step, so they equal what `compute` uses internally (an iterative normal part
            // seeded from its history would otherwise differ in the last bits).
            if !o.f_repulsive.is_null() || !o.k_normal.is_null() {
                if o.f_repulsive.is_null() || o.k_normal.is_null() {
                    return Err(Failure::Runtime(
                        "both optional columns must be given together".into(),
                    ));
                }
                let f_rep = cols_mut(o.f_repulsive, n)?;
                let k_n = cols_mut(o.k_normal, n)?;
                if !P::normal_columns(law, &cb, h, f_rep, k_n) {
                    return Err(Failure::Runtime(format!(
                        "`{}` does not report its normal force parts, so it cannot be \
                         composed with a host rolling part",
                        P::NAME.to_string_lossy()
                    )));
                }
            }
            law.compute(&cb, h, &mut co);
            Ok(())
        })
    }
}

/// Runs `f` on the law behind `state` and writes its value to `out`, guarded as every entry.
///
/// # Safety
/// `state` must be live or null; `out` writable or null; `err` as in ABI.md.
unsafe fn law_value<P: ContactPlugin>(
    state: *const c_void,
    out: *mut f64,
    err: *mut ErrorBuf,
    f: impl FnOnce(&P::Law) -> Result<f64, Failure>,
) -> i32 {
    // SAFETY: caller's contract.
    unsafe {
        guarded(err, || {
            if state.is_null() || out.is_null() {
                return Err(Failure::Runtime("null state or output".into()));
            }
            *out = f(&*(state as *const P::Law))?;
            Ok(())
        })
    }
}

/// The `reach` entry of `P`.
///
/// # Safety
/// `state` must be live; `out` writable; `err` as in ABI.md.
pub unsafe extern "C" fn reach<P: ContactPlugin>(
    state: *const c_void,
    r_eff_max: f64,
    out: *mut f64,
    err: *mut ErrorBuf,
) -> i32 {
    // SAFETY: caller's contract.
    unsafe { law_value::<P>(state, out, err, |law| Ok(law.reach(r_eff_max))) }
}

/// The `contact_time` entry of `P` (NaN when the law has no estimate).
///
/// # Safety
/// `law_state` must be live; `duration` writable; `err` as in ABI.md.
pub unsafe extern "C" fn contact_time<P: ContactPlugin>(
    law_state: *const c_void,
    pair: u32,
    r_eff: f64,
    m_eff: f64,
    speed: f64,
    duration: *mut f64,
    err: *mut ErrorBuf,
) -> i32 {
    // SAFETY: caller's contract.
    unsafe {
        law_value::<P>(law_state, duration, err, |law| {
            if pair as usize >= law.species_count() * law.species_count() {
                return Err(Failure::Runtime(format!("pair index {pair} out of range")));
            }
            Ok(law
                .contact_time(pair, r_eff, m_eff, speed)
                .unwrap_or(f64::NAN))
        })
    }
}

/// [`ContactPlugin::normal_columns`] for a [`Composed`] law: evaluates its normal part on a
/// copy of each contact's normal history slots.
pub fn composed_normal_columns<N: NormalPart, D: DampingPart, T: TangentialPart, R: RollingPart>(
    law: &Composed<N, D, T, R>,
    batch: &ContactBatch<'_>,
    history: &[f64],
    f_repulsive: &mut [f64],
    k_normal: &mut [f64],
) -> bool {
    const MAX: usize = 16;
    if N::HISTORY > MAX {
        return false;
    }
    let stride = law.history_len();
    let mut scratch = [0.0; MAX];
    for k in 0..batch.len() {
        let h = &mut scratch[..N::HISTORY];
        h.copy_from_slice(&history[k * stride..k * stride + N::HISTORY]);
        let p = &law.pairs()[batch.pair[k] as usize];
        let ns = law.normal.evaluate(p, batch.delta[k], batch.r_eff[k], h);
        // Same basis as `Composed` gives its rolling part.
        f_repulsive[k] = if ns.active {
            ns.f_repulsive.max(0.0)
        } else {
            0.0
        };
        k_normal[k] = ns.k_damping;
    }
    true
}

/// The descriptor of `P`; [`export_contact_plugin!`](crate::export_contact_plugin) places it
/// in a static.
pub const fn vtable<P: ContactPlugin>() -> abi::VTable {
    abi::VTable {
        abi_version: abi::ABI_VERSION,
        name: P::NAME.as_ptr(),
        version: P::VERSION.as_ptr(),
        description: P::DESCRIPTION.as_ptr(),
        params: P::PARAMS.as_ptr(),
        n_params: P::PARAMS.len(),
        effect: P::EFFECT,
        create: Some(create::<P>),
        destroy: Some(destroy::<P>),
        history_len: Some(history_len::<P>),
        compute: Some(compute::<P>),
        reach: Some(reach::<P>),
        contact_time: Some(contact_time::<P>),
    }
}

/// Exports the [`ContactPlugin`] type `$plugin` from a `cdylib` crate as the entry symbol
/// `feedtwin_contact_plugin_v1` (ABI version [`abi::ABI_VERSION`]). Call it once per crate.
///
/// ```text
/// feedtwin_contact_sdk::export_contact_plugin!(MyPlugin);
/// ```
#[macro_export]
macro_rules! export_contact_plugin {
    ($plugin:ty) => {
        /// The plugin's entry point: returns its static descriptor (feedtwin contact ABI v1).
        #[unsafe(no_mangle)]
        pub extern "C" fn feedtwin_contact_plugin_v1() -> *const $crate::abi::VTable {
            static VTABLE: $crate::abi::VTable = $crate::export::vtable::<$plugin>();
            &VTABLE
        }
    };
}

/// Exports a [`Composed`] law built by `create` (a `fn(&MaterialTable) -> Result<Law, String>`)
/// as a plugin without parameters (everything comes from the material table), reporting its
/// normal columns so it composes with a host rolling part. Defines a `Plugin` type and calls
/// [`export_contact_plugin!`](crate::export_contact_plugin).
///
/// ```text
/// feedtwin_contact_sdk::export_composed_plugin!(HertzMindlin, c"hertz_mindlin", c"0.1.0",
///     c"Hertz-Mindlin", |m| Ok(hertz_mindlin(m)));
/// ```
#[macro_export]
macro_rules! export_composed_plugin {
    ($law:ty, $name:expr, $version:expr, $description:expr, $create:expr) => {
        /// The exported plugin.
        pub struct Plugin;

        impl $crate::ContactPlugin for Plugin {
            type Law = $law;
            const NAME: &'static ::std::ffi::CStr = $name;
            const VERSION: &'static ::std::ffi::CStr = $version;
            const DESCRIPTION: &'static ::std::ffi::CStr = $description;
            const PARAMS: &'static [$crate::abi::ParamInfo] = &[];

            fn create(
                _: &$crate::Params,
                materials: &$crate::MaterialTable,
            ) -> ::std::result::Result<$law, ::std::string::String> {
                let create: fn(&$crate::MaterialTable) -> Result<$law, String> = $create;
                create(materials)
            }

            fn normal_columns(
                law: &$law,
                batch: &$crate::ContactBatch<'_>,
                history: &[f64],
                f_repulsive: &mut [f64],
                k_normal: &mut [f64],
            ) -> bool {
                $crate::export::composed_normal_columns(law, batch, history, f_repulsive, k_normal)
            }
        }

        $crate::export_contact_plugin!(Plugin);
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    const DECLARED: &[ParamSpec] = &[ParamSpec {
        name: "k",
        unit: "N/m",
        doc: "stiffness",
        default: 2.0,
        min: 1.0,
        max: 10.0,
    }];

    #[test]
    fn params_take_defaults_integers_and_refuse_bad_values() {
        assert_eq!(Params::parse("", DECLARED).unwrap().get("k"), 2.0);
        assert_eq!(Params::parse("k = 3", DECLARED).unwrap().get("k"), 3.0);
        assert_eq!(Params::parse("k = 4.5e0", DECLARED).unwrap().get("k"), 4.5);
        let e = Params::parse("k = \"x\"", DECLARED).unwrap_err();
        assert_eq!(e, "parameter `k` must be a number (N/m), found string");
        let e = Params::parse("k = 11", DECLARED).unwrap_err();
        assert_eq!(e, "parameter `k` = 11 is out of range [1, 10] N/m");
        let e = Params::parse("k = ", DECLARED).unwrap_err();
        assert!(e.starts_with("parameters are not valid TOML"), "{e}");
        let e = Params::parse("q = 1", &[]).unwrap_err();
        assert_eq!(e, "unknown parameter `q`; known: none");
    }

    #[test]
    fn a_panic_becomes_a_status_and_a_truncated_message() {
        let mut buf = [0u8; 8];
        let mut err = ErrorBuf {
            ptr: buf.as_mut_ptr(),
            cap: buf.len(),
            len: 0,
        };
        // SAFETY: `err` addresses the 8-byte buffer above.
        let code = unsafe { guarded(&mut err, || panic!("é-long panic message")) };
        assert_eq!(code, status::PANIC);
        let n = err.len;
        assert_eq!(std::str::from_utf8(&buf[..n]).unwrap(), "é-long ");
        // SAFETY: as above.
        let code = unsafe { guarded(&mut err, || Err(Failure::Params("bad".into()))) };
        assert_eq!(
            (code, &buf[..err.len]),
            (status::INVALID_PARAMS, &b"bad"[..])
        );
    }
}
