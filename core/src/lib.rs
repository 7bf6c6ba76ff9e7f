//! feedtwin-core: the soft-sphere DEM engine.
//!
//! Particles (spheres and rigid multi-sphere clumps) live in a structure-of-arrays store with
//! stable ids ([`particles`]); a cell grid and a half Verlet list with a skin find contacts
//! ([`neighbors`]); a batched contact law from `feedtwin-contact-sdk` turns contact geometry into
//! forces written once per pair into a buffer, reduced per particle in a fixed order
//! ([`contacts`]), so results are bit-identical on any number of threads; walls are planes,
//! cylinders and triangle meshes on static or moving bodies ([`walls`]); factories insert,
//! sinks remove and log ([`factory`], [`sink`]); guards stop a run with a clear message
//! ([`guards`]); checkpoints and VTK views go to disk through [`io`]. [`Simulation::step`]
//! documents the stages.

pub mod clumps;
pub mod contacts;
pub mod error;
pub mod factory;
pub mod guards;
pub mod integrate;
pub mod io;
pub mod neighbors;
pub mod particles;
pub mod plugin;
pub mod rng;
pub mod sim;
pub mod sink;
pub mod sort;
pub mod timing;
pub mod walls;

pub use error::Error;
pub use factory::{Factory, ParticleTemplate};
pub use feedtwin_contact_sdk as sdk;
pub use feedtwin_contact_sdk::vec3::Vec3;
pub use particles::{ParticleId, ParticleStore, SphereSpec};
pub use plugin::{Plugin, PluginLaw};
pub use sim::builder::SimulationBuilder;
pub use sim::{Simulation, StepStats};
pub use sink::{Sink, SinkRecord};
pub use walls::{Body, BodyHandle, Motion, Shape};

/// The trajectory version: a number raised whenever a change to the engine alters
/// trajectories (contact geometry, summation order, integration, a law's arithmetic), so that
/// a reader can tell stored results of different engines apart. Geometry changes are caught
/// apart, by [`Body::fingerprint`]; what keys stored results and checkpoints by the code
/// itself is [`SOURCE_HASH`].
pub const TRAJECTORY_VERSION: u32 = 5;

/// FNV-1a (64 bits, 16 hex digits) of the engine's and the contact laws' Rust sources, taken
/// at build time: every `.rs` file under `core/src` and the `src` of the SDK and the built-in
/// laws (`hertz-mindlin`, `hm-jkr`, `linear-spring`, `rolling`), in path order, each as its
/// path relative to the workspace, a NUL, its bytes and a NUL. Any edit to that code, even
/// one that forgot to raise [`TRAJECTORY_VERSION`], gives another hash, so checkpoints (and the
/// stored results downstream keys by it) from other sources are refused rather than reused.
pub const SOURCE_HASH: &str = env!("FEEDTWIN_SOURCE_HASH");

/// FNV-1a of `bytes`, for fingerprints that must not change between runs or machines.
pub fn fnv1a(bytes: impl IntoIterator<Item = u8>) -> u64 {
    bytes.into_iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// An axis-aligned box (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Lower corner.
    pub min: Vec3,
    /// Upper corner.
    pub max: Vec3,
}

impl Aabb {
    /// The box from `min` to `max`.
    pub fn new(min: Vec3, max: Vec3) -> Self {
        Self { min, max }
    }
    /// True when `p` lies inside or on the boundary.
    #[inline]
    pub fn contains(&self, p: Vec3) -> bool {
        (0..3).all(|k| p[k] >= self.min[k] && p[k] <= self.max[k])
    }
    /// Edge lengths.
    pub fn extent(&self) -> Vec3 {
        feedtwin_contact_sdk::vec3::sub(self.max, self.min)
    }
    /// Volume (m³).
    pub fn volume(&self) -> f64 {
        let e = self.extent();
        e[0] * e[1] * e[2]
    }
}
