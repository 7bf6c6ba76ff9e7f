//! The Hertz–Mindlin (no slip) contact law in the EDEM form (seed Eq. 7, 10-14), with optional
//! rolling resistance whose rolling limit is the seed's Eq. 16: elastic–plastic (EPSD) or
//! constant directional torque (CDT).
//!
//! Parts, called in the fixed order of [`Composed`]:
//!
//! | part | type | force |
//! |---|---|---|
//! | normal | [`normal::Hertz`] | Fn = 4/3 E* √R* δ^{3/2} |
//! | damping | [`damping::Restitution`] | −2√(5/6) β √(S m*) v, S = Sn or St |
//! | tangential | [`tangential::Mindlin`] | −St ξ, St = 8G*√(R*δ), \|Ft\| ≤ μs Fn |
//! | rolling | [`NoRolling`], [`ElasticPlastic`] or [`ConstantTorque`] | −k_r ψ − c_r ω, \|M\| ≤ μr Fn Ri; or −μr Fn Ri ω̂ |
//!
//! | constructor | name | rolling part |
//! |---|---|---|
//! | [`hertz_mindlin`] | `hertz_mindlin` | none |
//! | [`hertz_mindlin_rolling`] | `hertz_mindlin+rolling` | [`ElasticPlastic`] (EPSD, holds statics) |
//! | [`hertz_mindlin_cdt`] | `hertz_mindlin+cdt` | [`ConstantTorque`] (CDT, as LIGGGHTS `cdt`) |
//!
//! Parameters per species pair come from the [`MaterialTable`]: Young's modulus E (Pa), Poisson
//! ratio ν (–), restitution e (–), sliding friction μs (–), rolling friction μr (–).
//!
//! References: Mindlin & Deresiewicz (1953); Tsuji, Tanaka & Ishida (1992), Powder Technol.
//! 71:239-250; EDEM Theory Reference Guide; docs/VERIFICATION.md "Conventions (decided)".

pub mod damping;
pub mod normal;
pub mod tangential;

pub use feedtwin_contact_sdk::parts::NoRolling;
pub use feedtwin_contact_sdk::{Composed, MaterialTable};
pub use feedtwin_rolling::{ConstantTorque, ElasticPlastic};

use damping::Restitution;
use normal::Hertz;
use tangential::Mindlin;

/// Hertz–Mindlin with rolling part `R` (none by default).
pub type HertzMindlin<R = NoRolling> = Composed<Hertz, Restitution, Mindlin, R>;

/// Hertz–Mindlin without rolling resistance, named `hertz_mindlin`.
pub fn hertz_mindlin(materials: &MaterialTable) -> HertzMindlin {
    Composed::new(
        "hertz_mindlin",
        materials,
        Hertz,
        Restitution,
        Mindlin,
        NoRolling,
    )
}

/// Hertz–Mindlin with elastic–plastic spring-dashpot rolling resistance (EPSD, k_r =
/// 2.25 Sn μr² R*², limit μr Fn Ri, η_r = 0.3), named `hertz_mindlin+rolling`.
pub fn hertz_mindlin_rolling(materials: &MaterialTable) -> HertzMindlin<ElasticPlastic> {
    Composed::new(
        "hertz_mindlin+rolling",
        materials,
        Hertz,
        Restitution,
        Mindlin,
        ElasticPlastic::default(),
    )
}

/// Hertz–Mindlin with constant directional rolling resistance (CDT, −μr Fn Ri ω̂ with the
/// no-reversal cap), named `hertz_mindlin+cdt`.
pub fn hertz_mindlin_cdt(materials: &MaterialTable) -> HertzMindlin<ConstantTorque> {
    Composed::new(
        "hertz_mindlin+cdt",
        materials,
        Hertz,
        Restitution,
        Mindlin,
        ConstantTorque,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use feedtwin_contact_sdk::vec3::{self, Vec3};
    use feedtwin_contact_sdk::{ContactBatch, ContactLaw, ContactOutput, Interaction, Species};

    fn glass_table(interaction: Interaction) -> MaterialTable {
        let glass = Species::glass();
        MaterialTable::single(glass, interaction).unwrap()
    }

    #[test]
    fn names_and_history_stride() {
        let t = glass_table(Interaction::default());
        let a = hertz_mindlin(&t);
        let b = hertz_mindlin_rolling(&t);
        let c = hertz_mindlin_cdt(&t);
        assert_eq!(a.name(), "hertz_mindlin");
        assert_eq!(b.name(), "hertz_mindlin+rolling");
        assert_eq!(c.name(), "hertz_mindlin+cdt");
        assert_eq!(a.history_len(), 3);
        assert_eq!(b.history_len(), 6);
        assert_eq!(c.history_len(), 3);
        assert_eq!(a.reach(1.0), 0.0);
        assert_eq!(a.species_count(), 1);
    }

    #[test]
    fn compute_on_a_two_contact_batch() {
        // Two glass spheres R = 0.01 m (R* = 5e-3 m, m* = m/2): contact 0 overlaps by 1e-5 m
        // while approaching at 0.1 m/s and sliding at 0.01 m/s; contact 1 is separated.
        // Expected (seed Eq. 7, 11-14), to 1e-12 relative (rounding only):
        //   Fn = 4/3 E* √R* δ^{3/2} + 2√(5/6)(−β)√(Sn m*)·0.1,  Ft = −St v_t dt − ct v_t
        //   (first step from empty history, far below the Coulomb limit),
        //   contact 1: zero force, keep = 0, history cleared.
        let t = glass_table(Interaction {
            restitution: 0.5,
            sliding_friction: 0.5,
            ..Interaction::default()
        });
        let law = hertz_mindlin(&t);
        let p = law.pairs()[0];
        let r = 0.01;
        let m = 2800.0 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        let (r_eff, m_eff) = (r / 2.0, m / 2.0);
        let (delta, vn, vt, dt) = (1e-5, -0.1, 0.01, 1e-7);
        let n: Vec3 = [0.0, 0.0, 1.0];
        let batch = ContactBatch {
            delta: &[delta, -1e-6],
            normal: &[n, n],
            v_rel: &[[vt, 0.0, vn], [vt, 0.0, vn]],
            w_rel: &[[0.0; 3]; 2],
            r_eff: &[r_eff; 2],
            m_eff: &[m_eff; 2],
            arm_i: &[r; 2],
            arm_j: &[r; 2],
            inv_inertia_i: &[1.0; 2],
            inv_inertia_j: &[1.0; 2],
            pair: &[0, 0],
            dt,
        };
        let mut history = vec![0.0; 2 * law.history_len()];
        history[3..6].copy_from_slice(&[1.0, 2.0, 3.0]);
        let (mut force, mut ti, mut tj) = ([[9.0; 3]; 2], [[9.0; 3]; 2], [[9.0; 3]; 2]);
        let (mut f_normal, mut keep) = ([9.0; 2], [9u8; 2]);
        law.compute(
            &batch,
            &mut history,
            &mut ContactOutput::new(&mut force, &mut ti, &mut tj, &mut f_normal, &mut keep),
        );
        let a = (r_eff * delta).sqrt();
        let sn = 2.0 * p.e_star * a;
        let st = 8.0 * p.g_star * a;
        let c = -2.0 * (5.0f64 / 6.0).sqrt() * p.beta;
        let fn_expected =
            4.0 / 3.0 * p.e_star * r_eff.sqrt() * delta.powf(1.5) - c * (sn * m_eff).sqrt() * vn;
        let ft_expected = -st * vt * dt - c * (st * m_eff).sqrt() * vt;
        assert_relative_eq!(f_normal[0], fn_expected, max_relative = 1e-12);
        assert_relative_eq!(force[0][2], fn_expected, max_relative = 1e-12);
        assert_relative_eq!(force[0][0], ft_expected, max_relative = 1e-12);
        assert_eq!(force[0][1], 0.0);
        assert_relative_eq!(history[0], vt * dt, max_relative = 1e-12);
        assert_eq!((ti[0], tj[0]), ([0.0; 3], [0.0; 3]));
        assert_eq!(keep, [1, 0]);
        assert_eq!((force[1], f_normal[1]), ([0.0; 3], 0.0));
        assert_eq!(&history[3..6], &[0.0; 3]);
        assert!(vec3::norm(force[0]) > 0.0);
    }

    /// One glass contact (R* = 5e-3 m, δ = 1e-5 m, arms 0.01 m, 1/I = 1) spinning at `w` about
    /// y, through `law.compute` from the history `h`; returns (torque on i, torque on j).
    fn spin_contact(law: &impl ContactLaw, w: f64, dt: f64, h: &mut [f64]) -> (Vec3, Vec3) {
        let batch = ContactBatch {
            delta: &[1e-5],
            normal: &[[0.0, 0.0, 1.0]],
            v_rel: &[[0.0; 3]],
            w_rel: &[[0.0, w, 0.0]],
            r_eff: &[5e-3],
            m_eff: &[1e-3],
            arm_i: &[0.01],
            arm_j: &[0.01],
            inv_inertia_i: &[1.0],
            inv_inertia_j: &[1.0],
            pair: &[0],
            dt,
        };
        let (mut force, mut ti, mut tj) = ([[0.0; 3]], [[0.0; 3]], [[0.0; 3]]);
        let (mut f_normal, mut keep) = ([0.0], [0u8]);
        law.compute(
            &batch,
            h,
            &mut ContactOutput::new(&mut force, &mut ti, &mut tj, &mut f_normal, &mut keep),
        );
        assert_eq!(keep, [1]);
        (ti[0], tj[0])
    }

    fn rolling_table() -> MaterialTable {
        glass_table(Interaction {
            restitution: 1.0,
            rolling_friction: 0.2,
            ..Interaction::default()
        })
    }

    #[test]
    fn rolling_variants_apply_the_eq16_torque_in_gross_rolling() {
        // Both rolling parts on the repulsive elastic normal force, seed Eq. 16: |M_i| = μr F Ri
        // along −ω̂ and M_j = +μr F Rj ω̂ (1e-12 relative): the spin is large, so the CDT cap
        // is inactive and the EPSD trial torque is far beyond its limit.
        let t = rolling_table();
        let (r_eff, delta, r): (f64, f64, f64) = (5e-3, 1e-5, 0.01);
        let p = hertz_mindlin(&t).pairs()[0];
        let fn_ = 4.0 / 3.0 * p.e_star * r_eff.sqrt() * delta.powf(1.5);
        let epsd = hertz_mindlin_rolling(&t);
        let cdt = hertz_mindlin_cdt(&t);
        for (ti, tj) in [
            spin_contact(&epsd, 100.0, 1e-8, &mut [0.0; 6]),
            spin_contact(&cdt, 100.0, 1e-8, &mut [0.0; 3]),
        ] {
            assert_relative_eq!(ti[1], -0.2 * fn_ * r, max_relative = 1e-12);
            assert_relative_eq!(tj[1], 0.2 * fn_ * r, max_relative = 1e-12);
        }
    }

    #[test]
    fn epsd_stiffness_uses_the_normal_stiffness_and_r_eff() {
        // Elastic regime from ψ = 0 (one step of a slow spin): M_i = −(k_r dt + c_r) w with
        // k_r = 2.25 Sn μr² R*², Sn = 2E*√(R*δ), c_r = 2 · 0.3 · √(I_eff k_r), I_eff = 1/2
        // (Ai et al. 2011 Eq. 13-15; 1e-12 relative), so the law passes k_n and R* through.
        let t = rolling_table();
        let law = hertz_mindlin_rolling(&t);
        let p = law.pairs()[0];
        let (r_eff, delta, w, dt): (f64, f64, f64, f64) = (5e-3, 1e-5, 1e-3, 1e-8);
        let sn = 2.0 * p.e_star * (r_eff * delta).sqrt();
        let k_r = 2.25 * sn * 0.04 * r_eff * r_eff;
        let c_r = 0.6 * (0.5 * k_r).sqrt();
        let mut h = [0.0; 6];
        let (ti, tj) = spin_contact(&law, w, dt, &mut h);
        assert_relative_eq!(ti[1], -(k_r * dt + c_r) * w, max_relative = 1e-12);
        assert_relative_eq!(tj[1], -ti[1], max_relative = 1e-12);
        assert_relative_eq!(h[4], w * dt, max_relative = 1e-12);
    }
}
