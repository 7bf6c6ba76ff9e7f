//! The engine's one error type: set-up refused (a parameter, the time step, a species, a
//! checkpoint, a mesh, a file), a guard that stopped the run at a stage boundary, and a contact
//! plugin that could not be loaded or used; each variant carries what the user needs to fix it.

use std::path::PathBuf;
use thiserror::Error;

/// What went wrong in the engine.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum Error {
    // Set-up.
    /// A parameter is outside its allowed range.
    #[error("`{key}` = {value} is out of range (allowed: {allowed})")]
    OutOfRange {
        /// Parameter name.
        key: String,
        /// Value given.
        value: f64,
        /// Allowed range, in words.
        allowed: String,
    },
    /// The time step exceeds the allowed fraction of the Rayleigh time.
    #[error(
        "time step {dt:.3e} s is {fraction:.3} of the Rayleigh time {rayleigh:.3e} s of species `{species}` \
         (radius {radius:.3e} m), above the allowed {limit:.3}; lower the time step, or raise the limit with \
         `SimulationBuilder::max_rayleigh_fraction` (study key `max_rayleigh_fraction`) if you know the contacts stay resolved"
    )]
    TimeStepTooLarge {
        /// The time step (s).
        dt: f64,
        /// The Rayleigh time (s).
        rayleigh: f64,
        /// dt / Rayleigh time.
        fraction: f64,
        /// The allowed fraction.
        limit: f64,
        /// Species name.
        species: String,
        /// Smallest radius of that species (m).
        radius: f64,
    },
    /// A species index is not in the material table.
    #[error("species index {index} is not in the material table ({count} species)")]
    UnknownSpecies {
        /// Index given.
        index: usize,
        /// Number of species.
        count: usize,
    },
    /// A particle would start outside the domain.
    #[error("particle at ({:.4}, {:.4}, {:.4}) m is outside the domain", .position[0], .position[1], .position[2])]
    StartsOutsideDomain {
        /// Its position.
        position: [f64; 3],
    },
    /// A checkpoint could not be read.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// A mesh could not be built.
    #[error("mesh: {0}")]
    Mesh(String),
    /// File I/O failed.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// What went wrong.
        message: String,
    },

    // Guards of a running step.
    /// A position or velocity became NaN or infinite.
    #[error(
        "particle id {id} has a non-finite state at t = {time:.6e} s (step {step}): position {position:?}, velocity {velocity:?}"
    )]
    NonFinite {
        /// Stable particle id.
        id: u32,
        /// Simulated time (s).
        time: f64,
        /// Step number.
        step: u64,
        /// Position (m).
        position: [f64; 3],
        /// Velocity (m/s).
        velocity: [f64; 3],
    },
    /// A particle moves more than the allowed fraction of its radius in one step.
    #[error(
        "runaway velocity: particle id {id} moves at {speed:.3e} m/s, {fraction:.2} of its radius per step \
         (limit {limit:.2}) at t = {time:.6e} s (step {step}); the time step is too large for the impact speeds, or \
         the contact stiffness/overlap exploded"
    )]
    Runaway {
        /// Stable particle id.
        id: u32,
        /// Speed (m/s).
        speed: f64,
        /// Displacement per step over radius.
        fraction: f64,
        /// Allowed fraction.
        limit: f64,
        /// Simulated time (s).
        time: f64,
        /// Step number.
        step: u64,
    },
    /// A particle left the domain without reaching a sink.
    #[error(
        "particle id {id} left the domain at ({:.4}, {:.4}, {:.4}) m, t = {time:.6e} s (step {step}); domain is \
         [{:.4}, {:.4}] x [{:.4}, {:.4}] x [{:.4}, {:.4}] m. A wall is missing or leaks, or a sink should catch it",
        .position[0], .position[1], .position[2],
        .domain_min[0], .domain_max[0], .domain_min[1], .domain_max[1], .domain_min[2], .domain_max[2]
    )]
    OutsideDomain {
        /// Stable particle id.
        id: u32,
        /// Position (m).
        position: [f64; 3],
        /// Simulated time (s).
        time: f64,
        /// Step number.
        step: u64,
        /// Domain lower corner.
        domain_min: [f64; 3],
        /// Domain upper corner.
        domain_max: [f64; 3],
    },

    // Contact plugins.
    /// No file at the path.
    #[error("plugin file `{}` does not exist", path.display())]
    FileMissing {
        /// The path given.
        path: PathBuf,
    },
    /// The file exists but the dynamic loader refused it.
    #[error("`{}` is not a loadable shared library: {message}", path.display())]
    NotALibrary {
        /// The path given.
        path: PathBuf,
        /// The loader's message.
        message: String,
    },
    /// The library does not export the entry symbol.
    #[error("`{}` does not export `{symbol}`: not a feedtwin contact plugin (or built for another ABI)", path.display())]
    SymbolMissing {
        /// The path given.
        path: PathBuf,
        /// The symbol looked for.
        symbol: &'static str,
    },
    /// The plugin was built against another ABI version.
    #[error("`{}` was built for contact-plugin ABI version {found}, this host implements version {expected}; rebuild it against this feedtwin-contact-sdk", path.display())]
    AbiMismatch {
        /// The path given.
        path: PathBuf,
        /// The host's version.
        expected: u32,
        /// The plugin's version.
        found: u32,
    },
    /// The descriptor is malformed (a required entry is null, a name is missing, a default
    /// lies outside its range, ...).
    #[error("`{}` has an invalid descriptor: {message}", path.display())]
    InvalidMetadata {
        /// The path given.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// `create` refused the parameters or the material table.
    #[error("plugin `{plugin}` refused its parameters: {message}")]
    InvalidParameters {
        /// Plugin name.
        plugin: String,
        /// The plugin's message.
        message: String,
    },
    /// An entry returned an error code.
    #[error("plugin `{plugin}` failed in `{entry}` with code {code}: {message}")]
    Runtime {
        /// Plugin name.
        plugin: String,
        /// The entry that failed.
        entry: &'static str,
        /// The status code.
        code: i32,
        /// The plugin's message.
        message: String,
    },
    /// A panic was caught inside the plugin.
    #[error("plugin `{plugin}` panicked in `{entry}`: {message}")]
    Panic {
        /// Plugin name.
        plugin: String,
        /// The entry that panicked.
        entry: &'static str,
        /// The panic message.
        message: String,
    },
}
