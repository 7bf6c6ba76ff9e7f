//! The C ABI between the engine and a contact-law plugin: `#[repr(C)]` types only, so a plugin
//! can be written in any language that can export a C symbol (`ABI.md` is the specification).
//!
//! A plugin exports one function, [`ENTRY_SYMBOL`], returning a pointer to a static
//! [`VTable`]. The host reads [`VTable::abi_version`] (the first field, whose position never
//! changes) before anything else and refuses any other version. Every entry reports a
//! [`status`] code and writes a message into the host's [`ErrorBuf`]; memory is freed on the
//! side that allocated it (`create`/`destroy`), and only pointers and lengths cross.

// NOTE: unsafe is needed here only for `unsafe impl Sync` on the static descriptors, which hold
// raw pointers to static, immutable data (names, parameter tables) and so are safe to share.
#![allow(unsafe_code)]

use crate::material::Interaction;
use std::ffi::{CStr, c_char, c_void};

/// The ABI version this SDK implements; a plugin reporting another one is refused.
pub const ABI_VERSION: u32 = 1;

/// The name of the exported entry function (versioned like the `abi_version` field).
pub const ENTRY_SYMBOL: &str = "feedtwin_contact_plugin_v1";

/// Status codes returned by every fallible entry.
pub mod status {
    /// Success.
    pub const OK: i32 = 0;
    /// `create` refused the parameters or the material table; the message says why.
    pub const INVALID_PARAMS: i32 = 1;
    /// An entry failed at run time (for example wrong column lengths); the message says why.
    pub const RUNTIME_ERROR: i32 = 2;
    /// A Rust panic was caught inside the plugin; the message is the panic's.
    pub const PANIC: i32 = 3;
}

/// One model parameter, as declared by the plugin (all strings static and nul-terminated).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct ParamInfo {
    /// Key in the parameter TOML, e.g. `liquid_volume`.
    pub name: *const c_char,
    /// SI unit, e.g. `m^3` (`-` for dimensionless).
    pub unit: *const c_char,
    /// One-line description.
    pub doc: *const c_char,
    /// Value used when the key is absent.
    pub default: f64,
    /// Smallest allowed value (inclusive).
    pub min: f64,
    /// Largest allowed value (inclusive).
    pub max: f64,
}

// SAFETY: the pointers refer to static, immutable, nul-terminated strings.
unsafe impl Sync for ParamInfo {}
// SAFETY: as above; nothing is owned or mutated through them.
unsafe impl Send for ParamInfo {}

impl ParamInfo {
    /// A parameter `name` in `unit` with `default` in `[min, max]`.
    pub const fn new(
        name: &'static CStr,
        unit: &'static CStr,
        default: f64,
        min: f64,
        max: f64,
        doc: &'static CStr,
    ) -> Self {
        Self {
            name: name.as_ptr(),
            unit: unit.as_ptr(),
            doc: doc.as_ptr(),
            default,
            min,
            max,
        }
    }
}

/// The physical effect a plugin declares itself to be (for `studies diagnose`), or none when
/// `name` is null.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct EffectInfo {
    /// Effect name, e.g. `cohesion` or `capillary`; null when the plugin is not an effect.
    pub name: *const c_char,
    /// Name of the parameter that sets the effect's strength (one of the declared parameters).
    pub strength_param: *const c_char,
}

impl EffectInfo {
    /// Not an effect.
    pub const NONE: EffectInfo = EffectInfo {
        name: std::ptr::null(),
        strength_param: std::ptr::null(),
    };
    /// The effect `name` whose strength is the parameter `strength_param`.
    pub const fn new(name: &'static CStr, strength_param: &'static CStr) -> Self {
        Self {
            name: name.as_ptr(),
            strength_param: strength_param.as_ptr(),
        }
    }
}

/// One species of the material table (see `Species` in the SDK).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct SpeciesC {
    /// UTF-8 name, not nul-terminated.
    pub name: *const u8,
    /// Length of `name` in bytes.
    pub name_len: usize,
    /// Young's modulus E (Pa).
    pub youngs_modulus: f64,
    /// Poisson ratio ν (–).
    pub poisson_ratio: f64,
    /// Density ρ (kg/m³).
    pub density: f64,
}

/// The interaction of one species pair: the SDK's [`Interaction`] itself, which is
/// `#[repr(C)]` so that it crosses the plugin boundary as it is (six `f64` in declaration
/// order).
pub type InteractionC = Interaction;

/// The material table: `n_species` species and `n_pairs = n_species²` interactions, pair
/// (i, j) at index `i * n_species + j` (the index `pair` of [`BatchC`] refers to).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct MaterialsC {
    /// The species.
    pub species: *const SpeciesC,
    /// Number of species.
    pub n_species: usize,
    /// The interactions.
    pub pairs: *const InteractionC,
    /// Number of interactions.
    pub n_pairs: usize,
}

/// A batch of `n` contacts: each pointer addresses `n` entries (the columns of
/// `ContactBatch`). Pointers may be dangling when `n == 0`.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct BatchC {
    /// Number of contacts.
    pub n: usize,
    /// Normal overlap δ (m).
    pub delta: *const f64,
    /// Unit normal from j to i.
    pub normal: *const [f64; 3],
    /// Velocity of i relative to j at the contact point (m/s).
    pub v_rel: *const [f64; 3],
    /// ω_i − ω_j (rad/s).
    pub w_rel: *const [f64; 3],
    /// Effective radius R* (m).
    pub r_eff: *const f64,
    /// Effective mass m* (kg).
    pub m_eff: *const f64,
    /// Contact point to centre of i (m).
    pub arm_i: *const f64,
    /// Contact point to centre of j (m).
    pub arm_j: *const f64,
    /// 1/I of i (1/(kg m²)).
    pub inv_inertia_i: *const f64,
    /// 1/I of j (1/(kg m²)).
    pub inv_inertia_j: *const f64,
    /// Species-pair index.
    pub pair: *const u32,
    /// Time step (s).
    pub dt: f64,
}

/// Where a batch's results go: each pointer addresses `n` writable entries (the columns of
/// `ContactOutput`), except the two optional columns, which may be null.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct OutputC {
    /// Force on i (N).
    pub force: *mut [f64; 3],
    /// Law torque on i (N m).
    pub torque_i: *mut [f64; 3],
    /// Law torque on j (N m).
    pub torque_j: *mut [f64; 3],
    /// Signed normal force, positive when compressive (N).
    pub f_normal: *mut f64,
    /// 1 while the contact is active, else 0.
    pub keep: *mut u8,
    /// Optional (null when not wanted): the repulsive elastic normal force the Coulomb and
    /// rolling limits scale with (N), for composition with a host rolling part. A plugin that
    /// cannot provide it returns `RUNTIME_ERROR` when it is requested.
    pub f_repulsive: *mut f64,
    /// Optional, as `f_repulsive`: the normal contact stiffness (N/m).
    pub k_normal: *mut f64,
}

/// A host-owned buffer for an error message: the plugin writes at most `cap` UTF-8 bytes at
/// `ptr` and sets `len`.
#[repr(C)]
#[derive(Debug)]
pub struct ErrorBuf {
    /// Start of the buffer.
    pub ptr: *mut u8,
    /// Capacity in bytes.
    pub cap: usize,
    /// Bytes written.
    pub len: usize,
}

/// `create(params, params_len, materials, state_out, err)`: parses the parameter TOML text
/// (UTF-8, `params_len` bytes), builds the law for the material table and writes an opaque
/// state pointer.
pub type CreateFn = unsafe extern "C" fn(
    params: *const u8,
    params_len: usize,
    materials: *const MaterialsC,
    state_out: *mut *mut c_void,
    err: *mut ErrorBuf,
) -> i32;
/// `destroy(state)`: frees a state made by `create` (in the plugin's own allocator).
pub type DestroyFn = unsafe extern "C" fn(state: *mut c_void);
/// `history_len(state)`: f64 history slots per contact.
pub type HistoryLenFn = unsafe extern "C" fn(state: *const c_void) -> usize;
/// `compute(state, batch, history, history_len, out, err)`: evaluates a batch;
/// `history_len == batch.n * history_len(state)`.
pub type ComputeFn = unsafe extern "C" fn(
    state: *const c_void,
    batch: *const BatchC,
    history: *mut f64,
    history_len: usize,
    out: *const OutputC,
    err: *mut ErrorBuf,
) -> i32;
/// `reach(state, r_eff_max, out, err)`: writes the reach beyond touching (m).
pub type ReachFn = unsafe extern "C" fn(
    state: *const c_void,
    r_eff_max: f64,
    out: *mut f64,
    err: *mut ErrorBuf,
) -> i32;
/// `contact_time(state, pair, r_eff, m_eff, speed, out, err)`: writes the contact duration
/// estimate (s), NaN when the law has none.
pub type ContactTimeFn = unsafe extern "C" fn(
    state: *const c_void,
    pair: u32,
    r_eff: f64,
    m_eff: f64,
    speed: f64,
    out: *mut f64,
    err: *mut ErrorBuf,
) -> i32;
/// The entry symbol's type.
pub type EntryFn = unsafe extern "C" fn() -> *const VTable;

/// The static descriptor a plugin returns from [`ENTRY_SYMBOL`].
///
/// Entries are `Option`s so a C plugin that leaves one null is detected by the host rather
/// than called; all of them are required in ABI version 1 except `contact_time`.
#[repr(C)]
#[derive(Debug)]
pub struct VTable {
    /// Must equal [`ABI_VERSION`]; read before any other field.
    pub abi_version: u32,
    /// Law name, e.g. `capillary` (static, nul-terminated).
    pub name: *const c_char,
    /// Plugin version, e.g. `0.1.0`.
    pub version: *const c_char,
    /// One-line description.
    pub description: *const c_char,
    /// The declared parameters.
    pub params: *const ParamInfo,
    /// Number of `params`.
    pub n_params: usize,
    /// The declared effect, if any.
    pub effect: EffectInfo,
    /// See [`CreateFn`].
    pub create: Option<CreateFn>,
    /// See [`DestroyFn`].
    pub destroy: Option<DestroyFn>,
    /// See [`HistoryLenFn`].
    pub history_len: Option<HistoryLenFn>,
    /// See [`ComputeFn`].
    pub compute: Option<ComputeFn>,
    /// See [`ReachFn`].
    pub reach: Option<ReachFn>,
    /// See [`ContactTimeFn`] (optional).
    pub contact_time: Option<ContactTimeFn>,
}

// SAFETY: a VTable is immutable static data: pointers to static strings and tables, and
// function pointers.
unsafe impl Sync for VTable {}
// SAFETY: as above.
unsafe impl Send for VTable {}
