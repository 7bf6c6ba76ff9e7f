//! What a scenario carries between steps besides the engine (phase, fill progress, the catch
//! scale, samples, cost), and its checkpoint: that state and the engine's, keyed by the engine
//! and machine that made them, so a killed run resumes where it stopped.

use super::observe::{CatchScale, Sample};
use super::setup::ScenarioSim;
use crate::results::Settling;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The phases of a scenario, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub(crate) enum Phase {
    /// The factory inserts particles above the agitator.
    Fill,
    /// The bed comes to rest under gravity.
    Settle,
    /// Screws and agitator turn until the first particle leaves.
    Prime,
    /// Measured feeding.
    Feed,
}

impl Phase {
    /// The phase's name in progress events and errors.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Fill => "fill",
            Phase::Settle => "settle",
            Phase::Prime => "prime",
            Phase::Feed => "feed",
        }
    }
}

/// Everything besides the engine state that a checkpoint must restore.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct State {
    pub phase: Phase,
    /// Steps taken in the current phase.
    pub phase_steps: u64,
    pub target: usize,
    pub inserted: usize,
    pub stalled_inserts: u32,
    pub factory_rng: u64,
    pub mass_in_kg: f64,
    pub prime_out_kg: f64,
    pub feed_start_s: f64,
    pub band_edges: Vec<f64>,
    pub front0: usize,
    pub back0: usize,
    pub left_ids: Vec<u32>,
    pub right_ids: Vec<u32>,
    pub sink_seen: usize,
    pub scale: CatchScale,
    pub samples: Vec<Sample>,
    pub particle_steps: f64,
    pub wall_seconds: f64,
    pub feed_particle_steps: f64,
    pub feed_wall_seconds: f64,
    /// How settling ended (zero until it has).
    pub settling: Settling,
}

impl State {
    /// The state before filling towards `target` particles, the factory at `factory_rng`.
    pub fn new(target: usize, factory_rng: u64) -> Self {
        State {
            phase: Phase::Fill,
            phase_steps: 0,
            target,
            inserted: 0,
            stalled_inserts: 0,
            factory_rng,
            mass_in_kg: 0.0,
            prime_out_kg: 0.0,
            feed_start_s: 0.0,
            band_edges: Vec::new(),
            front0: 0,
            back0: 0,
            left_ids: Vec::new(),
            right_ids: Vec::new(),
            sink_seen: 0,
            scale: CatchScale::default(),
            samples: Vec::new(),
            particle_steps: 0.0,
            wall_seconds: 0.0,
            feed_particle_steps: 0.0,
            feed_wall_seconds: 0.0,
            settling: Settling::default(),
        }
    }
}

const CHECKPOINT_MAGIC: &[u8; 8] = b"FTWNSCN5";
/// The magic's first bytes, shared by every version of the format: a checkpoint of another
/// version is stale, not corrupt.
const CHECKPOINT_FAMILY: &[u8; 7] = b"FTWNSCN";

/// Writes the checkpoint of `m` and `st` to `path`, keyed by `key`
/// ([`crate::results::engine_fingerprint`]).
pub(crate) fn write_checkpoint(
    path: &Path,
    key: &str,
    m: &ScenarioSim,
    st: &State,
) -> crate::Result<()> {
    // bincode, not JSON: the state holds NaN samples, which JSON cannot carry.
    let state = bincode::serialize(st).map_err(|e| crate::Error::io(path, e))?;
    let sim = m.sim.checkpoint_bytes();
    let mut bytes = Vec::with_capacity(24 + key.len() + state.len() + sim.len());
    bytes.extend_from_slice(CHECKPOINT_MAGIC);
    for part in [key.as_bytes(), &state] {
        bytes.extend_from_slice(&(part.len() as u64).to_le_bytes());
        bytes.extend_from_slice(part);
    }
    bytes.extend_from_slice(&sim);
    feedtwin_core::io::atomic::write_atomic(path, &bytes).map_err(|e| crate::Error::io(path, e))
}

/// What reading a checkpoint found.
pub(crate) enum Restored {
    /// No checkpoint.
    None,
    /// A checkpoint of another engine or machine (its key), not to be resumed.
    Stale(String),
    /// The state, the engine restored into `m`.
    State(Box<State>),
}

/// Reads the checkpoint at `path` into `m` if it was made under `key`.
pub(crate) fn read_checkpoint(
    path: &Path,
    key: &str,
    m: &mut ScenarioSim,
) -> crate::Result<Restored> {
    let Ok(bytes) = std::fs::read(path) else {
        return Ok(Restored::None);
    };
    let bad = |what: &str| {
        crate::Error::io(
            path,
            format!("not a scenario checkpoint ({what}); delete it to start over"),
        )
    };
    let Some(rest) = bytes.strip_prefix(CHECKPOINT_MAGIC.as_slice()) else {
        if bytes.starts_with(CHECKPOINT_FAMILY) && bytes.len() >= 8 {
            let version = String::from_utf8_lossy(&bytes[..8]).into_owned();
            return Ok(Restored::Stale(format!("checkpoint format {version}")));
        }
        return Err(bad("bad header"));
    };
    let (stored_key, rest) = split_part(rest).ok_or_else(|| bad("truncated"))?;
    if stored_key != key.as_bytes() {
        return Ok(Restored::Stale(
            String::from_utf8_lossy(stored_key).into_owned(),
        ));
    }
    let (state, sim) = split_part(rest).ok_or_else(|| bad("truncated"))?;
    let st: State = bincode::deserialize(state).map_err(|e| bad(&e.to_string()))?;
    m.sim
        .restore_bytes(sim)
        .map_err(|e| crate::Error::io(path, e))?;
    Ok(Restored::State(Box::new(st)))
}

/// A length-prefixed part and what follows it.
fn split_part(bytes: &[u8]) -> Option<(&[u8], &[u8])> {
    let (len, rest) = bytes.split_first_chunk::<8>()?;
    let n = usize::try_from(u64::from_le_bytes(*len)).ok()?;
    (rest.len() >= n).then(|| rest.split_at(n))
}
