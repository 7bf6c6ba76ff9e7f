//! Hertz–Mindlin with JKR cohesion in the EDEM form (seed Eq. 6, 8, 9): the Hertz normal part is
//! replaced by [`normal::Jkr`]; damping, Mindlin friction and rolling resistance are those of
//! `feedtwin-hertz-mindlin` and `feedtwin-rolling`, acting on the repulsive (Hertz) part only.
//!
//! | part | type | force |
//! |---|---|---|
//! | normal | [`normal::Jkr`] | F(a) = 4E*a³/(3R*) − 4√(πγE*) a^{3/2} |
//! | damping | [`Restitution`] | −2√(5/6) β √(S m*) v, S = 2E*a or 8G*a |
//! | tangential | [`Mindlin`] | −8G*a ξ, \|Ft\| ≤ μs · 4E*a³/(3R*) |
//! | rolling | [`NoRolling`], [`ElasticPlastic`] or [`ConstantTorque`] | −k_r ψ − c_r ω, \|M\| ≤ μr F Ri; or −μr F Ri ω̂ |
//!
//! | constructor | name | rolling part |
//! |---|---|---|
//! | [`hm_jkr`] | `hm_jkr` | none |
//! | [`hm_jkr_rolling`] | `hm_jkr+rolling` | [`ElasticPlastic`] (EPSD, k_r = 2.25 (2E*a) μr² R*², holds statics) |
//! | [`hm_jkr_cdt`] | `hm_jkr+cdt` | [`ConstantTorque`] (CDT, as LIGGGHTS `cdt`) |
//!
//! F in the rolling limit is the repulsive part 4E*a³/(3R*), as for the Coulomb limit.
//!
//! Parameters per species pair from the [`MaterialTable`]: E (Pa), ν (–), e (–), μs (–), μr (–)
//! and the surface energy γ (J/m², per surface: the work of adhesion is 2γ).
//!
//! References: Johnson, Kendall & Roberts (1971), Proc. R. Soc. A 324:301-313; EDEM Theory
//! Reference Guide (JKR cohesion); docs/VERIFICATION.md "JKR (EDEM form)".

pub mod normal;

pub use feedtwin_contact_sdk::parts::NoRolling;
pub use feedtwin_contact_sdk::{Composed, MaterialTable};
pub use feedtwin_hertz_mindlin::damping::Restitution;
pub use feedtwin_hertz_mindlin::tangential::Mindlin;
pub use feedtwin_rolling::{ConstantTorque, ElasticPlastic};

use normal::Jkr;

/// Hertz–Mindlin with JKR cohesion and rolling part `R` (none by default).
pub type HmJkr<R = NoRolling> = Composed<Jkr, Restitution, Mindlin, R>;

/// Hertz–Mindlin with JKR cohesion, without rolling resistance, named `hm_jkr`.
pub fn hm_jkr(materials: &MaterialTable) -> HmJkr {
    Composed::new("hm_jkr", materials, Jkr, Restitution, Mindlin, NoRolling)
}

/// Hertz–Mindlin with JKR cohesion and elastic–plastic spring-dashpot rolling resistance
/// (EPSD, limit μr F Ri on the repulsive part, η_r = 0.3), named `hm_jkr+rolling`.
pub fn hm_jkr_rolling(materials: &MaterialTable) -> HmJkr<ElasticPlastic> {
    Composed::new(
        "hm_jkr+rolling",
        materials,
        Jkr,
        Restitution,
        Mindlin,
        ElasticPlastic::default(),
    )
}

/// Hertz–Mindlin with JKR cohesion and constant directional rolling resistance (CDT), named
/// `hm_jkr+cdt`.
pub fn hm_jkr_cdt(materials: &MaterialTable) -> HmJkr<ConstantTorque> {
    Composed::new(
        "hm_jkr+cdt",
        materials,
        Jkr,
        Restitution,
        Mindlin,
        ConstantTorque,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use feedtwin_contact_sdk::parts::NormalPart;
    use feedtwin_contact_sdk::{ContactBatch, ContactLaw, ContactOutput, Interaction, Species};

    #[test]
    fn compute_on_a_two_contact_batch_in_a_gap() {
        // Two glass contacts (docs/VERIFICATION.md materials, γ = 0.5 J/m², e = 1, μs = 0.5) at the
        // same gap δ = δc/2 < 0, sliding at 1 m/s: contact 0 was formed earlier (flag set),
        // contact 1 never touched. Expected: contact 0 keeps, attracts with the stable-branch
        // JKR force F(a(δ)) (Eq. 6, 1e-12 relative) and gets friction capped at μs times the
        // repulsive part 4E*a³/(3R*); contact 1 gets nothing and keep = 0.
        let glass = Species::glass();
        let t = MaterialTable::single(
            glass,
            Interaction {
                restitution: 1.0,
                sliding_friction: 0.5,
                surface_energy: 0.5,
                ..Interaction::default()
            },
        )
        .unwrap();
        let law = hm_jkr(&t);
        assert_eq!(law.name(), "hm_jkr");
        assert_eq!(hm_jkr_rolling(&t).name(), "hm_jkr+rolling");
        assert_eq!(hm_jkr_cdt(&t).name(), "hm_jkr+cdt");
        assert_eq!(law.history_len(), 5);
        assert_eq!(hm_jkr_rolling(&t).history_len(), 8);
        assert_eq!(hm_jkr_cdt(&t).history_len(), 5);
        let p = law.pairs()[0];
        let r_eff = 5e-3;
        let dc = normal::critical_overlap(p.e_star, p.gamma, r_eff);
        assert_relative_eq!(law.reach(r_eff), -dc, max_relative = 1e-15);
        let delta = 0.5 * dc;
        let n = [0.0, 0.0, 1.0];
        let batch = ContactBatch {
            delta: &[delta; 2],
            normal: &[n; 2],
            v_rel: &[[1.0, 0.0, 0.0]; 2],
            w_rel: &[[0.0; 3]; 2],
            r_eff: &[r_eff; 2],
            m_eff: &[1e-2; 2],
            arm_i: &[0.01; 2],
            arm_j: &[0.01; 2],
            inv_inertia_i: &[1.0; 2],
            inv_inertia_j: &[1.0; 2],
            pair: &[0, 0],
            dt: 1e-3,
        };
        // Stride 5: [formed, √a, ξx, ξy, ξz] per contact; the first contact formed earlier.
        let mut history = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let (mut force, mut ti, mut tj) = ([[0.0; 3]; 2], [[0.0; 3]; 2], [[0.0; 3]; 2]);
        let (mut f_normal, mut keep) = ([0.0; 2], [9u8; 2]);
        law.compute(
            &batch,
            &mut history,
            &mut ContactOutput::new(&mut force, &mut ti, &mut tj, &mut f_normal, &mut keep),
        );
        let a = normal::contact_radius(p.e_star, p.gamma, r_eff, delta);
        let f = 4.0 * p.e_star * a.powi(3) / (3.0 * r_eff)
            - 4.0 * (std::f64::consts::PI * p.gamma * p.e_star).sqrt() * a.powf(1.5);
        assert_eq!(keep, [1, 0]);
        assert!(f < 0.0);
        assert_relative_eq!(f_normal[0], f, max_relative = 1e-12);
        assert_relative_eq!(force[0][2], f, max_relative = 1e-12);
        let f_rep = normal::Jkr
            .evaluate(&p, delta, r_eff, &mut [1.0, 0.0])
            .f_repulsive;
        assert_relative_eq!(force[0][0], -0.5 * f_rep, max_relative = 1e-12);
        assert_eq!(history[0], 1.0);
        assert_eq!((force[1], f_normal[1]), ([0.0; 3], 0.0));
        assert_eq!(&history[5..], &[0.0; 5]);
    }
    /// |Ft| in gross sliding of one contact at overlap `delta` under `law`.
    fn sliding_force(law: &HmJkr, r_eff: f64, delta: f64) -> f64 {
        let batch = ContactBatch {
            delta: &[delta],
            normal: &[[0.0, 0.0, 1.0]],
            v_rel: &[[100.0, 0.0, 0.0]],
            w_rel: &[[0.0; 3]],
            r_eff: &[r_eff],
            m_eff: &[1e-2],
            arm_i: &[r_eff],
            arm_j: &[r_eff],
            inv_inertia_i: &[1.0],
            inv_inertia_j: &[1.0],
            pair: &[0],
            dt: 1e-3,
        };
        let mut history = [1.0, 0.0, 0.0, 0.0, 0.0];
        let (mut force, mut ti, mut tj) = ([[0.0; 3]; 1], [[0.0; 3]; 1], [[0.0; 3]; 1]);
        let (mut f_normal, mut keep) = ([0.0; 1], [0u8; 1]);
        law.compute(
            &batch,
            &mut history,
            &mut ContactOutput::new(&mut force, &mut ti, &mut tj, &mut f_normal, &mut keep),
        );
        assert_eq!(keep, [1]);
        force[0][0].hypot(force[0][1])
    }

    /// The Coulomb limit of each force basis against the closed-form JKR forces (module docs
    /// of `normal`, Johnson, Kendall & Roberts 1971): at zero net load, a³ = 9πγR*²/E*, the
    /// repulsive Hertz part is 12πγR* = 4 F_c; at the load-controlled pull-off,
    /// a³ = 9πγR*²/(4E*), the net force is −F_c and the Hertz part F_c, with F_c = 3πγR*.
    /// Tolerance 1e-9 relative: the contact radius is solved to round-off.
    #[test]
    fn the_coulomb_limit_follows_the_force_basis() {
        use feedtwin_contact_sdk::LimitBasis;
        use std::f64::consts::PI;
        let t = MaterialTable::single(
            Species::glass(),
            Interaction {
                sliding_friction: 0.5,
                surface_energy: 0.5,
                ..Interaction::default()
            },
        )
        .unwrap();
        let p = hm_jkr(&t).pairs()[0];
        let r_eff = 5e-3;
        let f_c = 3.0 * PI * p.gamma * r_eff;
        // δ(a) = a²/R* − √(4πγa/E*) at the two contact radii.
        let delta = |a3: f64| {
            let a = a3.cbrt();
            a * a / r_eff - (4.0 * PI * p.gamma * a / p.e_star).sqrt()
        };
        let zero_load = delta(9.0 * PI * p.gamma * r_eff * r_eff / p.e_star);
        let pull_off = delta(2.25 * PI * p.gamma * r_eff * r_eff / p.e_star);
        let mu = 0.5;
        for (basis, at_zero, at_pull_off) in [
            (LimitBasis::Repulsive, 4.0 * f_c, f_c),
            (LimitBasis::Net, 0.0, 0.0),
            (LimitBasis::NetPlusTwicePullOff, 2.0 * f_c, f_c),
        ] {
            let law = hm_jkr(&t).with_limit(basis);
            assert_eq!(law.limit(), basis);
            assert_eq!(LimitBasis::from_name(basis.name()), Some(basis));
            for (d, want) in [(zero_load, at_zero), (pull_off, at_pull_off)] {
                let got = sliding_force(&law, r_eff, d);
                assert!(
                    (got - mu * want).abs() <= 1e-9 * mu * f_c,
                    "{basis:?} at δ = {d:e}: {got} vs {}",
                    mu * want
                );
            }
        }
    }
}

#[cfg(test)]
mod lanes_tests;
