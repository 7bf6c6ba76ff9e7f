//! Rolling-resistance parts for feedtwin contact laws, used as the `R` parameter of
//! [`feedtwin_contact_sdk::Composed`]. Both reach the seed's Eq. 16, M_i = −μr F Ri ω̂, in gross
//! rolling; they differ in statics:
//!
//! - [`ElasticPlastic`] (EPSD, Ai et al. 2011 model C; LIGGGHTS `epsd`): an elastic rotational
//!   spring-dashpot k_r = 2.25 k_n μr² R*², capped at μr F Ri. It holds a static torque, so a
//!   ball on an incline with tanθ < μr comes to rest. The default of the `*_rolling` laws.
//! - [`ConstantTorque`] (CDT, Ai et al. model A): the constant directional torque μr F Ri
//!   against ω_rel, capped so it never reverses ω_rel within a step. It has no static state:
//!   on an incline with tanθ < μr a ball creeps downhill at v = 2.5 g sinθ dt. The `*_cdt` laws,
//!   mirroring LIGGGHTS `rolling_friction cdt`.
//!
//! Reference: Ai, Chen, Rotter & Ooi (2011), "Assessment of rolling resistance models in
//! discrete element simulations", Powder Technology 206:269-282.

pub mod elastic_plastic;
pub mod rolling;

pub use elastic_plastic::ElasticPlastic;
pub use rolling::ConstantTorque;

#[cfg(test)]
mod test_support {
    use feedtwin_contact_sdk::{Interaction, MaterialTable, PairConstants, Species};

    /// Glass (docs/VERIFICATION.md, Chung & Ooi materials) with μr = 0.1.
    pub(crate) fn glass_pair() -> PairConstants {
        let glass = Species::glass();
        let t = MaterialTable::single(
            glass,
            Interaction {
                rolling_friction: 0.1,
                ..Interaction::default()
            },
        )
        .unwrap();
        t.pair_constants()[0]
    }
}
