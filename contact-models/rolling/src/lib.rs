//! Rolling-resistance parts for feedtwin contact laws.
//!
//! One part so far: [`ConstantTorque`], the constant directional torque of the seed's Eq. 16
//! (type A in Ai et al. 2011), capped so that it never reverses the relative rotation within a
//! step. Laws use it as the `R` parameter of [`feedtwin_contact_sdk::Composed`].

pub mod rolling;

pub use rolling::ConstantTorque;
