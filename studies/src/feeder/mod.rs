//! The seed's virtual experiment: a scenario (machine, powder, operating point, fidelity,
//! seed) is filled, settled and fed, and its observables (catch scale, mass flow, fill level,
//! feed factor, flow patterns, region forces) are written per scenario.

pub mod fidelity;
pub mod observe;
pub mod powder;
pub mod run;

pub use fidelity::{Fidelity, ParticleShape};
pub use powder::{PairProps, Powder};
pub use run::{Scenario, ScenarioError};
