//! feedtwin-studies: what the `studies` binary runs, without any terminal code: the physics
//! verification checks ([`verify`]) and the benchmark cases ([`bench`]). Every operation fails
//! with the one [`Error`] of the crate.

pub mod analysis;
pub mod bench;
pub mod calibrate;
pub mod compare;
pub mod diagnose;
pub mod effects;
mod error;
pub mod events;
pub mod feeder;
pub mod history;
pub mod instruments;
pub mod laws;
pub mod machines;
pub mod measurements;
pub mod plan;
pub mod plot;
pub mod plugins;
pub mod points;
pub mod report;
pub mod results;
pub mod runner;
pub mod slurm;
pub mod study;
pub mod synthesize;
pub mod verify;

pub use error::{Error, Located, Result};
