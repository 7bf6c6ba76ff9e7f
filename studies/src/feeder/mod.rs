//! The seed's virtual experiment: a scenario (machine, powder, operating point, fidelity,
//! seed) is filled, settled and fed, and its observables (catch scale, mass flow, fill level,
//! feed factor, flow patterns, region forces) are written per scenario.
//!
//! [`scenario`] says what a scenario is, [`setup`] builds it on its machine and brings it to
//! the start of feeding, [`state`] is what it carries between steps and checkpoints,
//! [`run()`] steps it through its stages, [`summary`] measures it and [`outputs`] writes its
//! snapshots and plots; the results files themselves are [`crate::results`].

pub mod conveying;
pub mod fidelity;
pub mod observe;
pub mod outputs;
pub mod powder;
pub mod run;
pub mod scenario;
pub mod setup;
mod state;
pub mod summary;

pub use fidelity::{Fidelity, ParticleShape};
pub use outputs::Outputs;
pub use powder::{PairProps, Powder};
pub use run::run;
pub use scenario::{Scenario, expected_end_time};
pub use setup::{Probe, past_startup, primed, probe, simulation};
pub use summary::blade_freq_hz;
