//! The linear spring-dashpot contact law (Cundall & Strack 1979) with an incremental tangential
//! spring, Coulomb limit and optional rolling resistance: elastic–plastic (EPSD) or constant
//! directional torque (CDT), both with the rolling limit μr Fn Ri of the seed's Eq. 16.
//!
//! | part | type | force |
//! |---|---|---|
//! | normal | [`normal::Linear`] | Fn = k_n δ |
//! | damping | [`damping::LinearRestitution`] | −2β √(k m*) v, k = k_n or k_t |
//! | tangential | [`tangential::LinearTangential`] | −k_t ξ, \|Ft\| ≤ μs Fn |
//! | rolling | [`NoRolling`], [`ElasticPlastic`] or [`ConstantTorque`] | −k_r ψ − c_r ω, \|M\| ≤ μr Fn Ri; or −μr Fn Ri ω̂ |
//!
//! | constructor | name | rolling part |
//! |---|---|---|
//! | [`linear_spring`] | `linear_spring` | none |
//! | [`linear_spring_rolling`] | `linear_spring+rolling` | [`ElasticPlastic`] (EPSD, k_r = 2.25 k_n μr² R*², holds statics) |
//! | [`linear_spring_cdt`] | `linear_spring+cdt` | [`ConstantTorque`] (CDT, as LIGGGHTS `cdt`) |
//!
//! Parameters per species pair from the [`MaterialTable`]: the normal stiffness k_n
//! (`normal_stiffness`, N/m, **must be > 0**: the constructors refuse a table with a pair at
//! k_n = 0, the default of [`feedtwin_contact_sdk::Interaction`]), the tangential stiffness
//! k_t = ratio · k_n (`tangential_stiffness_ratio`, –), restitution e (–), μs (–), μr (–).
//! Young's modulus and Poisson ratio are not used.
//!
//! References: Cundall & Strack (1979), Géotechnique 29:47-65; Schäfer, Dippel & Wolf (1996),
//! J. Phys. I France 6:5-20 (restitution of the linear spring-dashpot).

pub mod damping;
pub mod normal;
pub mod tangential;

pub use feedtwin_contact_sdk::parts::NoRolling;
pub use feedtwin_contact_sdk::{Composed, MaterialError, MaterialTable};
pub use feedtwin_rolling::{ConstantTorque, ElasticPlastic};

use damping::LinearRestitution;
use normal::Linear;
use tangential::LinearTangential;

/// The linear spring-dashpot law with rolling part `R` (none by default).
pub type LinearSpring<R = NoRolling> = Composed<Linear, LinearRestitution, LinearTangential, R>;

/// The linear law without rolling resistance, named `linear_spring`.
///
/// Fails with [`MaterialError::OutOfRange`] (key `normal_stiffness`) if a species pair has
/// k_n ≤ 0.
pub fn linear_spring(materials: &MaterialTable) -> Result<LinearSpring, MaterialError> {
    check_stiffness(materials)?;
    Ok(Composed::new(
        "linear_spring",
        materials,
        Linear,
        LinearRestitution,
        LinearTangential,
        NoRolling,
    ))
}

/// The linear law with elastic–plastic spring-dashpot rolling resistance (EPSD, k_r =
/// 2.25 k_n μr² R*², limit μr Fn Ri, η_r = 0.3), named `linear_spring+rolling`.
///
/// Fails with [`MaterialError::OutOfRange`] (key `normal_stiffness`) if a species pair has
/// k_n ≤ 0.
pub fn linear_spring_rolling(
    materials: &MaterialTable,
) -> Result<LinearSpring<ElasticPlastic>, MaterialError> {
    check_stiffness(materials)?;
    Ok(Composed::new(
        "linear_spring+rolling",
        materials,
        Linear,
        LinearRestitution,
        LinearTangential,
        ElasticPlastic::default(),
    ))
}

/// The linear law with constant directional rolling resistance (CDT), named
/// `linear_spring+cdt`.
///
/// Fails with [`MaterialError::OutOfRange`] (key `normal_stiffness`) if a species pair has
/// k_n ≤ 0.
pub fn linear_spring_cdt(
    materials: &MaterialTable,
) -> Result<LinearSpring<ConstantTorque>, MaterialError> {
    check_stiffness(materials)?;
    Ok(Composed::new(
        "linear_spring+cdt",
        materials,
        Linear,
        LinearRestitution,
        LinearTangential,
        ConstantTorque,
    ))
}

/// A zero normal stiffness would make every contact pass through (and the damping zero), which
/// is never what a study meant; the table validates k_n ≥ 0 only, because Hertzian laws ignore
/// it.
fn check_stiffness(materials: &MaterialTable) -> Result<(), MaterialError> {
    // The table already rejects non-finite values, so `<=` is a complete check.
    let species = materials.species();
    for (i, si) in species.iter().enumerate() {
        for (j, sj) in species.iter().enumerate() {
            let k_n = materials.interaction(i, j).normal_stiffness;
            if k_n <= 0.0 {
                return Err(MaterialError::OutOfRange {
                    what: format!("{}–{}", si.name, sj.name),
                    key: "normal_stiffness",
                    value: k_n,
                    allowed: "> 0 N/m (required by linear_spring)",
                });
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use feedtwin_contact_sdk::{ContactBatch, ContactLaw, ContactOutput, Interaction, Species};

    fn table(k_n: f64, e: f64) -> MaterialTable {
        let glass = Species::glass();
        MaterialTable::single(
            glass,
            Interaction {
                restitution: e,
                normal_stiffness: k_n,
                ..Interaction::default()
            },
        )
        .unwrap()
    }

    #[test]
    fn zero_normal_stiffness_is_refused() {
        let err = linear_spring(&table(0.0, 0.5)).unwrap_err();
        assert!(matches!(
            err,
            MaterialError::OutOfRange {
                key: "normal_stiffness",
                ..
            }
        ));
        assert!(linear_spring_rolling(&table(0.0, 0.5)).is_err());
        assert!(linear_spring_cdt(&table(0.0, 0.5)).is_err());
        let law = linear_spring_rolling(&table(1e5, 0.5)).unwrap();
        assert_eq!(law.name(), "linear_spring+rolling");
        assert_eq!(
            linear_spring_cdt(&table(1e5, 0.5)).unwrap().name(),
            "linear_spring+cdt"
        );
        assert_eq!(
            linear_spring(&table(1e5, 0.5)).unwrap().name(),
            "linear_spring"
        );
    }

    /// Head-on impact of one contact at speed v0, integrated with velocity Verlet through
    /// `ContactLaw::compute`; returns (rebound speed, contact duration).
    fn impact(law: &impl ContactLaw, m_eff: f64, v0: f64, dt: f64) -> (f64, f64) {
        let (mut delta, mut v) = (0.0, -v0);
        let mut history = vec![0.0; law.history_len()];
        let mut t = 0.0;
        let force = |delta: f64, v: f64, h: &mut [f64]| {
            let (mut f, mut ti, mut tj) = ([[0.0; 3]], [[0.0; 3]], [[0.0; 3]]);
            let (mut f_n, mut keep) = ([0.0], [0u8]);
            let batch = ContactBatch {
                delta: &[delta],
                normal: &[[0.0, 0.0, 1.0]],
                v_rel: &[[0.0, 0.0, v]],
                w_rel: &[[0.0; 3]],
                r_eff: &[0.005],
                m_eff: &[m_eff],
                pair: &[0],
                arm_i: &[0.01],
                arm_j: &[0.01],
                inv_inertia_i: &[1.0],
                inv_inertia_j: &[1.0],
                dt,
            };
            law.compute(
                &batch,
                h,
                &mut ContactOutput::new(&mut f, &mut ti, &mut tj, &mut f_n, &mut keep),
            );
            f[0][2]
        };
        // Start just inside the contact so the first evaluation is active.
        delta += 1e-300;
        let mut a = force(delta, v, &mut history) / m_eff;
        while delta > 0.0 {
            // Velocity Verlet with the velocity-dependent force lagged by half a step is
            // second-order enough at dt = tc/10⁴ for a 1e-4 check.
            let v_half = v + 0.5 * dt * a;
            delta -= v_half * dt;
            a = force(delta, v_half, &mut history) / m_eff;
            v = v_half + 0.5 * dt * a;
            t += dt;
        }
        (v, t)
    }

    #[test]
    fn rebound_speed_is_restitution_times_impact_speed() {
        // Linear spring-dashpot with c = −2β√(k_n m*): rebound/impact speed = e exactly and
        // tc = π/√(k_n/m* (1 − β²)) (Schäfer et al. 1996, Eq. 13-15); numerically to 1e-3 at
        // dt = tc/10⁴ (the end of contact is resolved to one step).
        for e in [0.3, 0.7, 1.0] {
            let law = linear_spring(&table(1e5, e)).unwrap();
            let m_eff = 1e-3;
            let b = law.pairs()[0].beta;
            let tc = std::f64::consts::PI / (1e5 / m_eff * (1.0 - b * b)).sqrt();
            let (v, t) = impact(&law, m_eff, 0.5, tc * 1e-4);
            assert_relative_eq!(v / 0.5, e, max_relative = 1e-3);
            assert_relative_eq!(t, tc, max_relative = 1e-3);
        }
    }
}
