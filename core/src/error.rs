//! Errors of the engine: set-up errors ([`CoreError`]) and the guards that stop a run
//! ([`StepError`]), each carrying what the user needs to fix it.

use thiserror::Error;

/// A simulation could not be set up.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CoreError {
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
    OutsideDomain {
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
}

/// A guard stopped the run at a stage boundary.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum StepError {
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
    /// The set-up was refused when the run started (for example the time-step guard).
    #[error("{0}")]
    Setup(String),
}
