//! What a scenario is (machine-independent: powder, operating point, fidelity, seed), why one
//! stops without results, and the step counts its phases, samples and checkpoints fall on.

use super::fidelity::Fidelity;
use super::powder::Powder;
use serde::{Deserialize, Serialize};

/// What a scenario is: powder, operating point, fidelity and seed (the machine is the study's).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    /// Directory-safe name.
    pub name: String,
    /// Powder.
    pub powder: Powder,
    /// Screw speed (rpm).
    pub screw_rpm: f64,
    /// Screw:agitator speed ratio.
    pub ratio: f64,
    /// Fidelity.
    pub fidelity: Fidelity,
    /// Seed of the factory.
    pub seed: u64,
    /// Worker threads inside the scenario.
    pub threads: usize,
}

/// A set-up failure of scenario `s`.
pub(crate) fn setup_error(s: &Scenario, m: impl std::fmt::Display) -> crate::Error {
    crate::Error::Setup {
        scenario: s.name.clone(),
        message: m.to_string(),
    }
}

/// Simulated interval between factory insertions during filling (s).
pub(crate) const INSERT_EVERY_S: f64 = 0.02;

/// The whole number of steps of `dt` closest to `t`, at least one.
pub(crate) fn steps_of(t: f64, dt: f64) -> u64 {
    (t / dt).round().max(1.0) as u64
}

/// The step counts of a scenario's events: every phase boundary, sample, checkpoint and
/// snapshot falls on one of them, so a resumed run takes exactly the steps an uninterrupted one
/// takes.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Steps {
    /// Between factory insertions while filling.
    pub insert: u64,
    /// Of settling.
    pub settle: u64,
    /// Of feeding, from the first exit.
    pub feed: u64,
    /// The longest priming.
    pub prime_max: u64,
    /// Between samples (and between progress checks while settling).
    pub sample: u64,
    /// Between checkpoints (`u64::MAX`: none).
    pub checkpoint: u64,
    /// Between VTK snapshots and bed views while feeding (`u64::MAX`: none).
    pub snapshot: u64,
    /// Of the start-up a summary leaves out.
    pub startup: u64,
}

impl Steps {
    /// The step counts of fidelity `f`.
    pub fn of(f: &Fidelity) -> Self {
        let dt = f.dt_s;
        let every = |t: f64| {
            if t > 0.0 { steps_of(t, dt) } else { u64::MAX }
        };
        Steps {
            insert: steps_of(INSERT_EVERY_S, dt),
            settle: steps_of(f.settle_s, dt),
            feed: steps_of(f.feed_s, dt),
            prime_max: steps_of(f.prime_max_s, dt),
            sample: steps_of(f.sample_s, dt),
            checkpoint: every(f.checkpoint_s),
            snapshot: every(f.vtk_s),
            startup: steps_of(f.startup_s, dt),
        }
    }
}

/// Axial advance of the powder front per screw revolution, over the pitch, while it fills
/// the barrel ([`expected_prime_s`]): well below 1, since the front slips on the flights and
/// fills the stagnant layer under the flight tips as it goes.
const PRIME_ADVANCE_PER_PITCH: f64 = 0.38;

/// The priming scenario `s` is expected to take in machine `asm` (s), at most its longest.
///
/// A screw feeder primes in about N = L / (0.38 p) revolutions, L the barrel length and p the
/// pitch: the line through the origin and the primings measured with engine trajectory
/// version 5 (3 mm particles, the Brabender's 20 mm pitch, gaps at moving parts of 1.1
/// particle diameters): 3.6-4.3 revolutions over the 30 mm barrel of `examples/quick.toml`
/// at 96 and 243 rpm, 13.1-13.2 over the 100 mm barrel at 243 rpm
/// (`examples/paracetamol.toml`, 3.2-3.3 s). A machine without a barrel and pitch (a vessel
/// with no screws) is taken to prime in half a second.
pub fn expected_prime_s(s: &Scenario, asm: &feedtwin_geometry::Assembly) -> f64 {
    let f = &s.fidelity;
    if f.prime_max_s <= 0.0 {
        return 0.0;
    }
    let d = &asm.dims;
    let t = match (d.try_get("barrel_length_mm"), d.try_get("screw_pitch_mm")) {
        (Some(l), Some(p)) if p > 0.0 && s.screw_rpm > 0.0 => {
            let rev = l / (PRIME_ADVANCE_PER_PITCH * p);
            rev * 60.0 / s.screw_rpm
        }
        _ => 0.5,
    };
    t.min(f.prime_max_s)
}

/// Whether the outlet is delivering conveyed powder at time `now` (s): the exits of the last
/// screw revolution (`rev_s`) weigh at least `min_g_rev` grams. A stray sphere ahead of the
/// front weighs a few hundredths of a gram (3 mm paracetamol 0.018 g) where a primed
/// Brabender delivers about a gram per revolution, so a threshold between them tells the
/// front from the dribble; `min_g_rev` = 0 takes any exit. `log` is in time order.
pub fn flowing(log: &[feedtwin_core::SinkRecord], now: f64, rev_s: f64, min_g_rev: f64) -> bool {
    if min_g_rev <= 0.0 {
        return true;
    }
    let grams: f64 = log
        .iter()
        .rev()
        .take_while(|r| r.time > now - rev_s)
        .map(|r| r.mass)
        .sum::<f64>()
        * 1e3;
    grams >= min_g_rev
}

/// The time the flights take to advance the barrel's length `prime_min_barrels` times at one
/// pitch per revolution, in scenario `s` in machine `asm` (s): with 1, the earliest the screws
/// can deliver powder they carried through the barrel (the plug-flow bound; a front that slips
/// on the flights is slower), so an exit before it is a sphere that rolled or was thrown
/// through the gaps between the flights and the barrel, and priming does not end on it. At
/// most the longest priming; 0 without priming, with `prime_min_barrels` = 0 or for a
/// machine without a barrel and pitch.
pub fn earliest_prime_s(s: &Scenario, asm: &feedtwin_geometry::Assembly) -> f64 {
    let f = &s.fidelity;
    if f.prime_max_s <= 0.0 || f.prime_min_barrels <= 0.0 {
        return 0.0;
    }
    let d = &asm.dims;
    match (d.try_get("barrel_length_mm"), d.try_get("screw_pitch_mm")) {
        (Some(l), Some(p)) if p > 0.0 && s.screw_rpm > 0.0 => {
            (f.prime_min_barrels * l / p * 60.0 / s.screw_rpm).min(f.prime_max_s)
        }
        _ => 0.0,
    }
}

/// The simulated time scenario `s` is expected to end at in machine `asm` (s), for progress
/// gauges: filling takes about a fall through the hopper (0.3 s), settling its longest, and
/// priming what [`expected_prime_s`] expects.
pub fn expected_end_time(s: &Scenario, asm: &feedtwin_geometry::Assembly) -> f64 {
    let f = &s.fidelity;
    0.3 + f.settle_s + expected_prime_s(s, asm) + f.feed_s
}

#[cfg(test)]
mod tests {
    use super::flowing;
    use feedtwin_core::SinkRecord;

    fn exit(time: f64, grams: f64) -> SinkRecord {
        SinkRecord {
            id: 0,
            mass: grams * 1e-3,
            time,
            tag: 0,
            sink: 0,
        }
    }

    /// The priming's front test weighs only the last revolution: two 0.018 g strays (3 mm
    /// paracetamol spheres) a revolution apart are not a front at 0.1 g/rev, six spheres
    /// inside one revolution are, and they stop being one when that revolution has passed.
    #[test]
    fn a_front_is_the_last_revolutions_mass_not_any_exit() {
        let rev = 60.0 / 243.0;
        let strays = [exit(1.0, 0.018), exit(1.3, 0.018)];
        assert!(flowing(&strays, 1.3, rev, 0.0), "0 takes any exit");
        assert!(!flowing(&strays, 1.3, rev, 0.1));
        let mut front = strays.to_vec();
        front.extend((0..6).map(|i| exit(1.5 + 0.02 * i as f64, 0.018)));
        assert!(flowing(&front, 1.6, rev, 0.1));
        // Five of the six are inside one revolution of 1.6 s: 0.09 g.
        assert!(!flowing(&front, 1.5 + rev + 0.001, rev, 0.1));
        assert!(!flowing(&front, 1.6 + rev, rev, 0.1));
        assert!(!flowing(&[], 1.0, rev, 0.1));
    }
}
