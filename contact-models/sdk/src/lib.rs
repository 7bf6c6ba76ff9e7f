//! The contact-law interface of feedtwin: the one crate a contact model depends on.
//!
//! A contact law is evaluated in batches: the engine gathers the geometry of many contacts into
//! columns ([`ContactBatch`]), the law turns them into forces and torques ([`ContactOutput`]) and
//! updates each contact's history slots. Laws are composed from parts ([`parts`]) called in one
//! fixed order: normal, damping, tangential, rolling ([`Composed`]).
//!
//! Sign conventions used throughout:
//! - `delta` is the normal overlap, positive when the surfaces interpenetrate (m);
//! - `normal` is the unit vector pointing from body j to body i;
//! - `v_rel` is the velocity of i relative to j at the contact point (m/s);
//! - `force` is the force on i; j receives its opposite;
//! - `f_normal` is the signed normal force magnitude, positive when compressive (Eq. 15).

pub mod abi;
pub mod batch;
pub mod composed;
pub mod export;
pub mod lanes;
pub mod material;
pub mod parts;
pub mod vec3;

pub use batch::{ContactBatch, ContactOutput};
pub use composed::{Composed, LimitBasis};
pub use export::{ContactPlugin, ParamSpec, Params};
pub use material::{Interaction, MaterialError, MaterialTable, PairConstants, Species};

/// A contact law evaluated over batches of contacts.
///
/// Implementations must be `Send + Sync`: the engine calls [`ContactLaw::compute`] from several
/// threads at once on disjoint batches, so any state the law keeps must be read-only after
/// construction.
pub trait ContactLaw: Send + Sync {
    /// A short name, e.g. `hertz_mindlin`.
    fn name(&self) -> &str;
    /// Number of `f64` history slots each contact carries (the stride of `history`).
    fn history_len(&self) -> usize;
    /// The largest distance beyond touching (m) at which the law can still act, for a pair whose
    /// effective radius is at most `r_eff_max`. Zero for purely repulsive laws; JKR returns the
    /// magnitude of its critical (pull-off) overlap.
    fn reach(&self, r_eff_max: f64) -> f64;
    /// Number of species the law's pair table was built for.
    fn species_count(&self) -> usize;
    /// Evaluates every contact of `batch`, writing `out` and updating `history`
    /// (`history.len() == batch.len() * history_len()`).
    ///
    /// A contact whose surfaces do not interact (for example `delta < 0` for Hertz) gets zero
    /// force, `keep = 0` and its history cleared.
    fn compute(&self, batch: &ContactBatch<'_>, history: &mut [f64], out: &mut ContactOutput<'_>);
    /// The smallest contact duration (s) the law expects for the given pair, radius, mass and
    /// impact speed; used by the engine's time-step guard. `None` when the law has no estimate.
    fn contact_time(&self, pair: u32, r_eff: f64, m_eff: f64, speed: f64) -> Option<f64> {
        let _ = (pair, r_eff, m_eff, speed);
        None
    }
}
