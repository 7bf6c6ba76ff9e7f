//! The host side of contact-law plugins: loads a `cdylib` that exports the C ABI of
//! `feedtwin_contact_sdk::abi` and wraps it as a [`PluginLaw`], a [`ContactLaw`] the engine
//! calls exactly like a built-in one (one call per batch of contacts).
//!
//! Lifetimes: a loaded library is kept in a process-wide registry and never unloaded, because
//! glibc may keep or crash on unloading a DSO that registered thread-local destructors; loading
//! the same path twice returns the same [`Plugin`]. Every function pointer is used only through
//! a [`Plugin`], whose `Library` field is declared last (dropped after everything else), and a
//! [`PluginLaw`] destroys its plugin state in `Drop` while holding the plugin alive.
//!
//! Contract the compiler cannot check: a plugin's state must be read-only (or internally
//! synchronised) after `create`, because `compute` is called from several threads at once.

// NOTE: loading a library and calling through its C function pointers is inherently unsafe;
// this module is the one place in core that does it, and every unsafe block states why it
// holds. The rest of core keeps unsafe code denied.
#![allow(unsafe_code)]

use feedtwin_contact_sdk::abi::{
    self, BatchC, ErrorBuf, MaterialsC, OutputC, SpeciesC, VTable, status,
};
use feedtwin_contact_sdk::{ContactBatch, ContactLaw, ContactOutput, MaterialTable, ParamSpec};
use std::collections::HashMap;
use std::ffi::{CStr, c_char, c_void};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

use crate::Error;

pub mod compose;
// Former path of the plugin error, kept for downstream crates until they use `crate::Error`.

/// The physical effect a plugin declares itself to be.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Effect {
    /// Effect name, e.g. `capillary`.
    pub name: String,
    /// The parameter that sets its strength.
    pub strength_param: String,
}

/// A declared parameter, copied out of the plugin.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// Key in the parameter TOML.
    pub name: String,
    /// SI unit.
    pub unit: String,
    /// Description.
    pub doc: String,
    /// Default.
    pub default: f64,
    /// Minimum.
    pub min: f64,
    /// Maximum.
    pub max: f64,
}

impl From<ParamSpec> for Param {
    fn from(p: ParamSpec) -> Self {
        Self {
            name: p.name.into(),
            unit: p.unit.into(),
            doc: p.doc.into(),
            default: p.default,
            min: p.min,
            max: p.max,
        }
    }
}

/// What a plugin declares about itself.
#[derive(Debug, Clone, PartialEq)]
pub struct PluginInfo {
    /// Law name.
    pub name: String,
    /// Plugin version.
    pub version: String,
    /// Description.
    pub description: String,
    /// Parameters.
    pub params: Vec<Param>,
    /// Declared effect.
    pub effect: Option<Effect>,
}

impl PluginInfo {
    /// The parameter TOML that sets every parameter to its default.
    pub fn default_params_toml(&self) -> String {
        self.params
            .iter()
            .map(|p| format!("{} = {:e}\n", p.name, p.default))
            .collect()
    }
}

/// The entries of a plugin, all checked non-null at load (except `contact_time`).
#[derive(Clone, Copy)]
struct Entries {
    create: abi::CreateFn,
    destroy: abi::DestroyFn,
    history_len: abi::HistoryLenFn,
    compute: abi::ComputeFn,
    reach: abi::ReachFn,
    contact_time: Option<abi::ContactTimeFn>,
}

/// A loaded plugin library. Never unloaded (see the module doc).
pub struct Plugin {
    path: PathBuf,
    info: PluginInfo,
    entries: Entries,
    // NOTE: last field, so it is dropped after everything that points into it.
    _library: libloading::Library,
}

impl std::fmt::Debug for Plugin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Plugin")
            .field("path", &self.path)
            .field("info", &self.info)
            .finish_non_exhaustive()
    }
}

/// Size of the message buffer handed to plugins.
const ERR_CAP: usize = 1024;

/// A host-owned message buffer handed to a plugin entry.
struct Msg<'a> {
    // NOTE: `&mut`, from which the plugin's write pointer is derived, and read only after the
    // call.
    buf: &'a mut [u8],
    c: ErrorBuf,
}

impl<'a> Msg<'a> {
    fn on(buf: &'a mut [u8]) -> Self {
        let c = ErrorBuf {
            ptr: buf.as_mut_ptr(),
            cap: buf.len(),
            len: 0,
        };
        Self { buf, c }
    }
    fn text(&self) -> String {
        String::from_utf8_lossy(&self.buf[..self.c.len.min(self.buf.len())]).into_owned()
    }
}

fn registry() -> &'static Mutex<HashMap<PathBuf, Arc<Plugin>>> {
    static REG: OnceLock<Mutex<HashMap<PathBuf, Arc<Plugin>>>> = OnceLock::new();
    REG.get_or_init(|| Mutex::new(HashMap::new()))
}

/// Reads a nul-terminated string of the descriptor.
///
/// # Safety
/// `p` must be null or point to nul-terminated text that lives as long as the library.
unsafe fn text(p: *const c_char) -> Option<String> {
    if p.is_null() {
        return None;
    }
    // SAFETY: guaranteed by the caller.
    Some(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
}

impl Plugin {
    /// Loads the plugin at `path` once per process (a second call returns the same plugin),
    /// checking the ABI version before reading anything else of the descriptor.
    pub fn load(path: impl AsRef<Path>) -> Result<Arc<Plugin>, Error> {
        let path = path.as_ref();
        if !path.is_file() {
            return Err(Error::FileMissing { path: path.into() });
        }
        let key = path.canonicalize().unwrap_or_else(|_| path.into());
        let mut reg = registry().lock().unwrap_or_else(|e| e.into_inner());
        if let Some(p) = reg.get(&key) {
            return Ok(p.clone());
        }
        let p = Arc::new(Self::open(path)?);
        reg.insert(key, p.clone());
        Ok(p)
    }

    fn open(path: &Path) -> Result<Plugin, Error> {
        // SAFETY: loading runs the library's initialisers. A feedtwin plugin has none beyond
        // Rust's std set-up; loading an arbitrary library is the user's explicit choice of path.
        let library =
            unsafe { libloading::Library::new(path) }.map_err(|e| Error::NotALibrary {
                path: path.into(),
                message: e.to_string(),
            })?;
        // SAFETY: the symbol is declared with the entry's C signature (ABI.md); the fn pointer
        // is copied out and used only while `library` lives (it is stored beside it).
        let entry: abi::EntryFn = unsafe {
            *library
                .get::<abi::EntryFn>(abi::ENTRY_SYMBOL.as_bytes())
                .map_err(|_| Error::SymbolMissing {
                    path: path.into(),
                    symbol: abi::ENTRY_SYMBOL,
                })?
        };
        let invalid = |message: String| Error::InvalidMetadata {
            path: path.into(),
            message,
        };
        // SAFETY: the entry takes no arguments and returns a pointer to static data.
        let vt: *const VTable = unsafe { entry() };
        if vt.is_null() {
            return Err(invalid("the entry returned a null descriptor".into()));
        }
        // SAFETY: `abi_version` is the first field in every ABI version, so it can be read
        // before knowing the rest of the layout.
        let found = unsafe { std::ptr::read(vt as *const u32) };
        if found != abi::ABI_VERSION {
            return Err(Error::AbiMismatch {
                path: path.into(),
                expected: abi::ABI_VERSION,
                found,
            });
        }
        // SAFETY: the version matches, so the descriptor has this ABI's layout; it is static
        // data of the library, which outlives this borrow.
        let vt = unsafe { &*vt };
        let missing = |what: &str| invalid(format!("required entry `{what}` is null"));
        let entries = Entries {
            create: vt.create.ok_or_else(|| missing("create"))?,
            destroy: vt.destroy.ok_or_else(|| missing("destroy"))?,
            history_len: vt.history_len.ok_or_else(|| missing("history_len"))?,
            compute: vt.compute.ok_or_else(|| missing("compute"))?,
            reach: vt.reach.ok_or_else(|| missing("reach"))?,
            contact_time: vt.contact_time,
        };
        // SAFETY: the descriptor's strings are static, nul-terminated text (ABI.md).
        let name = unsafe { text(vt.name) }
            .filter(|n| !n.is_empty())
            .ok_or_else(|| invalid("the name is null or empty".into()))?;
        let params = if vt.n_params == 0 {
            Vec::new()
        } else if vt.params.is_null() {
            return Err(invalid(format!(
                "{} parameters but a null table",
                vt.n_params
            )));
        } else {
            // SAFETY: `params` addresses `n_params` static entries (ABI.md).
            let raw = unsafe { std::slice::from_raw_parts(vt.params, vt.n_params) };
            raw.iter()
                // SAFETY: the strings are nul-terminated text of the library, which is never
                // unloaded; they are copied into owned strings at once.
                .map(|p| Param::from(unsafe { ParamSpec::from_static(p) }))
                .collect()
        };
        // SAFETY: as for the name.
        let effect = unsafe { text(vt.effect.name) }.map(|e| Effect {
            name: e,
            // SAFETY: as for the name.
            strength_param: unsafe { text(vt.effect.strength_param) }.unwrap_or_default(),
        });
        let info = PluginInfo {
            name,
            // SAFETY: as for the name.
            version: unsafe { text(vt.version) }.unwrap_or_default(),
            // SAFETY: as for the name.
            description: unsafe { text(vt.description) }.unwrap_or_default(),
            params,
            effect,
        };
        validate_info(&info).map_err(invalid)?;
        Ok(Plugin {
            path: path.into(),
            info,
            entries,
            _library: library,
        })
    }

    /// What the plugin declares.
    pub fn info(&self) -> &PluginInfo {
        &self.info
    }

    /// The path it was loaded from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Builds the plugin's law from `params_toml` (a flat TOML table; empty for the defaults)
    /// over `materials`.
    pub fn create_law(
        self: &Arc<Self>,
        params_toml: &str,
        materials: &MaterialTable,
    ) -> Result<PluginLaw, Error> {
        let species: Vec<SpeciesC> = materials
            .species()
            .iter()
            .map(|s| SpeciesC {
                name: s.name.as_ptr(),
                name_len: s.name.len(),
                youngs_modulus: s.youngs_modulus,
                poisson_ratio: s.poisson_ratio,
                density: s.density,
            })
            .collect();
        let n = materials.len();
        let mut pairs = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                pairs.push(*materials.interaction(i, j));
            }
        }
        let table = MaterialsC {
            species: species.as_ptr(),
            n_species: species.len(),
            pairs: pairs.as_ptr(),
            n_pairs: pairs.len(),
        };
        let mut buf = [0u8; ERR_CAP];
        let mut msg = Msg::on(&mut buf);
        let mut state: *mut c_void = std::ptr::null_mut();
        // SAFETY: every pointer addresses host data alive for the call; the plugin copies what
        // it keeps (ABI.md, `create`).
        let code = unsafe {
            (self.entries.create)(
                params_toml.as_ptr(),
                params_toml.len(),
                &table,
                &mut state,
                &mut msg.c,
            )
        };
        if code != status::OK {
            return Err(if code == status::INVALID_PARAMS {
                Error::InvalidParameters {
                    plugin: self.info.name.clone(),
                    message: msg.text(),
                }
            } else {
                self.failure("create", code, &msg)
            });
        }
        if state.is_null() {
            return Err(self.failure("create", status::RUNTIME_ERROR, &msg));
        }
        // SAFETY: `state` is live (just created).
        let history_len = unsafe { (self.entries.history_len)(state) };
        let law = PluginLaw {
            state,
            history_len,
            species: n,
            name: self.info.name.clone(),
            error: OnceLock::new(),
            plugin: self.clone(),
        };
        if history_len > 1 << 16 {
            return Err(self.failure("history_len", status::RUNTIME_ERROR, &msg));
        }
        Ok(law)
    }

    fn failure(&self, entry: &'static str, code: i32, msg: &Msg) -> Error {
        let message = msg.text();
        if code == status::PANIC {
            Error::Panic {
                plugin: self.info.name.clone(),
                entry,
                message,
            }
        } else {
            Error::Runtime {
                plugin: self.info.name.clone(),
                entry,
                code,
                message,
            }
        }
    }
}

/// Checks what the descriptor declares: parameter names unique and non-empty, finite
/// `min <= default <= max`, and an effect's strength parameter among the parameters.
pub fn validate_info(info: &PluginInfo) -> Result<(), String> {
    for (k, p) in info.params.iter().enumerate() {
        if p.name.is_empty() {
            return Err(format!("parameter {k} has no name"));
        }
        if info.params[..k].iter().any(|q| q.name == p.name) {
            return Err(format!("parameter `{}` is declared twice", p.name));
        }
        if !(p.min <= p.default && p.default <= p.max) || p.default.is_nan() {
            return Err(format!(
                "parameter `{}`: default {} is outside [{}, {}]",
                p.name, p.default, p.min, p.max
            ));
        }
    }
    if let Some(e) = &info.effect
        && !info.params.iter().any(|p| p.name == e.strength_param)
    {
        return Err(format!(
            "effect `{}` names strength parameter `{}`, which is not declared",
            e.name, e.strength_param
        ));
    }
    Ok(())
}

/// A law built by a plugin, usable wherever a [`ContactLaw`] is.
///
/// [`ContactLaw::compute`] cannot return an error, so when the plugin reports one the first
/// error is kept ([`PluginLaw::error`]) and the batch's forces are set to NaN, which the
/// engine's non-finite guard stops at the next stage boundary. [`PluginLaw::try_compute`]
/// returns the error directly.
pub struct PluginLaw {
    state: *mut c_void,
    history_len: usize,
    species: usize,
    name: String,
    error: OnceLock<Error>,
    // NOTE: after `state` so the plugin (and its library) outlive the state in every order of
    // drop; `Drop` destroys the state first anyway.
    plugin: Arc<Plugin>,
}

// SAFETY: the state is only read by the plugin after `create` (the documented plugin
// contract, as for `ContactLaw: Send + Sync`); destroy runs once, in Drop.
unsafe impl Send for PluginLaw {}
// SAFETY: as above.
unsafe impl Sync for PluginLaw {}

impl std::fmt::Debug for PluginLaw {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PluginLaw")
            .field("name", &self.name)
            .field("history_len", &self.history_len)
            .field("plugin", &self.plugin.path)
            .finish_non_exhaustive()
    }
}

impl Drop for PluginLaw {
    fn drop(&mut self) {
        // SAFETY: `state` came from this plugin's `create` and is destroyed exactly once.
        unsafe { (self.plugin.entries.destroy)(self.state) }
    }
}

impl PluginLaw {
    /// The plugin that built this law.
    pub fn plugin(&self) -> &Arc<Plugin> {
        &self.plugin
    }

    /// The first error the plugin reported from [`ContactLaw::compute`], if any.
    pub fn error(&self) -> Option<&Error> {
        self.error.get()
    }

    /// Evaluates a batch like [`ContactLaw::compute`], returning the plugin's error.
    pub fn try_compute(
        &self,
        b: &ContactBatch<'_>,
        history: &mut [f64],
        out: &mut ContactOutput<'_>,
    ) -> Result<(), Error> {
        self.call_compute(b, history, out, None)
    }

    /// As [`PluginLaw::try_compute`], also asking the plugin for the repulsive elastic normal
    /// force and the normal stiffness of every contact (for a host rolling part).
    pub fn compute_with_normal_columns(
        &self,
        b: &ContactBatch<'_>,
        history: &mut [f64],
        out: &mut ContactOutput<'_>,
        f_repulsive: &mut [f64],
        k_normal: &mut [f64],
    ) -> Result<(), Error> {
        self.call_compute(b, history, out, Some((f_repulsive, k_normal)))
    }

    fn call_compute(
        &self,
        b: &ContactBatch<'_>,
        history: &mut [f64],
        out: &mut ContactOutput<'_>,
        extra: Option<(&mut [f64], &mut [f64])>,
    ) -> Result<(), Error> {
        let n = b.len();
        let runtime = |message: String| Error::Runtime {
            plugin: self.name.clone(),
            entry: "compute",
            code: status::RUNTIME_ERROR,
            message,
        };
        // NOTE: the lengths are checked on the host side because the plugin trusts `n`.
        let cols_ok = [
            b.normal.len(),
            b.v_rel.len(),
            b.w_rel.len(),
            b.r_eff.len(),
            b.m_eff.len(),
            b.arm_i.len(),
            b.arm_j.len(),
            b.inv_inertia_i.len(),
            b.inv_inertia_j.len(),
            b.pair.len(),
            out.force.len(),
            out.torque_i.len(),
            out.torque_j.len(),
            out.f_normal.len(),
            out.keep.len(),
        ]
        .iter()
        .all(|&l| l >= n);
        if !cols_ok || history.len() < n * self.history_len {
            return Err(runtime(format!(
                "a column of the batch is shorter than its {n} contacts"
            )));
        }
        let (f_rep, k_n) = match extra {
            Some((f, k)) if f.len() >= n && k.len() >= n => (f.as_mut_ptr(), k.as_mut_ptr()),
            Some(_) => return Err(runtime("normal columns shorter than the batch".into())),
            None => (std::ptr::null_mut(), std::ptr::null_mut()),
        };
        let bc = BatchC {
            n,
            delta: b.delta.as_ptr(),
            normal: b.normal.as_ptr(),
            v_rel: b.v_rel.as_ptr(),
            w_rel: b.w_rel.as_ptr(),
            r_eff: b.r_eff.as_ptr(),
            m_eff: b.m_eff.as_ptr(),
            arm_i: b.arm_i.as_ptr(),
            arm_j: b.arm_j.as_ptr(),
            inv_inertia_i: b.inv_inertia_i.as_ptr(),
            inv_inertia_j: b.inv_inertia_j.as_ptr(),
            pair: b.pair.as_ptr(),
            dt: b.dt,
        };
        let oc = OutputC {
            force: out.force.as_mut_ptr(),
            torque_i: out.torque_i.as_mut_ptr(),
            torque_j: out.torque_j.as_mut_ptr(),
            f_normal: out.f_normal.as_mut_ptr(),
            keep: out.keep.as_mut_ptr(),
            f_repulsive: f_rep,
            k_normal: k_n,
        };
        // NOTE: a stack buffer: the hot path allocates nothing (the plugin writes into it
        // only when it fails).
        let mut buf = [0u8; ERR_CAP];
        let mut msg = Msg::on(&mut buf);
        // SAFETY: every column holds at least `n` entries (checked above), the history
        // `n * history_len` slots, and all live for the call; `state` is live.
        let code = unsafe {
            (self.plugin.entries.compute)(
                self.state,
                &bc,
                history.as_mut_ptr(),
                n * self.history_len,
                &oc,
                &mut msg.c,
            )
        };
        if code == status::OK {
            Ok(())
        } else {
            Err(self.plugin.failure("compute", code, &msg))
        }
    }

    fn scalar(
        &self,
        entry: &'static str,
        f: impl FnOnce(*mut f64, *mut ErrorBuf) -> i32,
    ) -> Result<f64, Error> {
        let mut buf = [0u8; ERR_CAP];
        let mut msg = Msg::on(&mut buf);
        let mut out = f64::NAN;
        let code = f(&mut out, &mut msg.c);
        if code == status::OK {
            Ok(out)
        } else {
            Err(self.plugin.failure(entry, code, &msg))
        }
    }

    /// [`ContactLaw::reach`] with the plugin's error.
    pub fn try_reach(&self, r_eff_max: f64) -> Result<f64, Error> {
        self.scalar("reach", |out, err| {
            // SAFETY: `state` is live; `out` and `err` are valid for the call.
            unsafe { (self.plugin.entries.reach)(self.state, r_eff_max, out, err) }
        })
    }

    fn record(&self, e: Error) {
        let _ = self.error.set(e);
    }
}

impl ContactLaw for PluginLaw {
    fn name(&self) -> &str {
        &self.name
    }

    fn history_len(&self) -> usize {
        self.history_len
    }

    fn reach(&self, r_eff_max: f64) -> f64 {
        match self.try_reach(r_eff_max) {
            Ok(r) if r.is_finite() && r >= 0.0 => r,
            Ok(r) => {
                self.record(Error::Runtime {
                    plugin: self.name.clone(),
                    entry: "reach",
                    code: status::RUNTIME_ERROR,
                    message: format!("reach {r} is not a finite distance >= 0"),
                });
                0.0
            }
            Err(e) => {
                self.record(e);
                0.0
            }
        }
    }

    fn species_count(&self) -> usize {
        self.species
    }

    fn compute(&self, b: &ContactBatch<'_>, history: &mut [f64], out: &mut ContactOutput<'_>) {
        if let Err(e) = self.call_compute(b, history, out, None) {
            self.record(e);
            // Marked in contact so that every stage applies the NaN and the step guard stops
            // the run.
            for (f, k) in out.force.iter_mut().zip(out.keep.iter_mut()).take(b.len()) {
                *f = [f64::NAN; 3];
                *k = 1;
            }
        }
    }

    fn contact_time(&self, pair: u32, r_eff: f64, m_eff: f64, speed: f64) -> Option<f64> {
        let f = self.plugin.entries.contact_time?;
        match self.scalar("contact_time", |out, err| {
            // SAFETY: `state` is live; `out` and `err` are valid for the call.
            unsafe { f(self.state, pair, r_eff, m_eff, speed, out, err) }
        }) {
            Ok(t) if t.is_finite() && t > 0.0 => Some(t),
            Ok(_) => None,
            Err(e) => {
                self.record(e);
                None
            }
        }
    }
}
