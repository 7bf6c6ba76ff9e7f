//! Hertz normal contact between elastic spheres (seed Eq. 7, 11).
//!
//! Fn = 4/3 E* √R* δ^{3/2} = 4/3 E* a δ,  a = √(R* δ),  Sn = 2 E* a,
//! tc = 2.868 (m*² / (R* E*² v))^{1/5}
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | δ | normal overlap (> 0 in contact) | m |
//! | R* | effective radius | m |
//! | E* | effective Young's modulus | Pa |
//! | a | contact radius | m |
//! | Sn | normal contact stiffness (used by the damping) | N/m |
//! | m* | effective mass | kg |
//! | v | relative impact speed | m/s |
//! | tc | contact duration of an elastic impact | s |
//!
//! References: Hertz (1882); Johnson, "Contact Mechanics" (1985), §4.2 and §11.4 (impact
//! duration); EDEM Theory Reference Guide.

use feedtwin_contact_sdk::PairConstants;
use feedtwin_contact_sdk::lanes::{self, LANES, Lanes};
use feedtwin_contact_sdk::parts::{NormalLanes, NormalPart, NormalState};

/// Hertz elastic normal force; active only while the surfaces overlap (δ > 0). No history.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Hertz;

/// 2.868 in tc = 2.868 (m*²/(R* E*² v))^{1/5} (Johnson 1985, Eq. 11.24 with 4/3 E* √R*).
pub const HERTZ_TIME_FACTOR: f64 = 2.868;

/// The Hertz state at overlap `delta` > 0.
#[inline(always)]
fn hertz_state(p: &PairConstants, delta: f64, r_eff: f64) -> NormalState {
    let a = (r_eff * delta).sqrt();
    // √R* δ^{3/2} = a δ: one square root instead of a powf.
    let f = 4.0 / 3.0 * p.e_star * a * delta;
    NormalState {
        active: true,
        f_elastic: f,
        f_repulsive: f,
        k_damping: 2.0 * p.e_star * a,
        contact_radius: a,
    }
}

impl NormalPart for Hertz {
    #[inline]
    fn evaluate(
        &self,
        p: &PairConstants,
        delta: f64,
        r_eff: f64,
        _history: &mut [f64],
    ) -> NormalState {
        if delta <= 0.0 {
            return NormalState::default();
        }
        hertz_state(p, delta, r_eff)
    }

    /// The scalar evaluation lane by lane, the gap's early return as a selection.
    #[inline(always)]
    fn evaluate_lanes(
        &self,
        p: &[&PairConstants; LANES],
        delta: Lanes,
        r_eff: Lanes,
        _history: &mut [f64],
        _stride: usize,
        _base: usize,
    ) -> NormalLanes {
        let on = !delta.simd_le(lanes::ZERO);
        let e = lanes::field(p, |q| q.e_star);
        // `hertz_state`, lane by lane.
        let a = (r_eff * delta).sqrt();
        let f = lanes::splat(4.0 / 3.0) * e * a * delta;
        let z = lanes::ZERO;
        let f = lanes::select(on, f, z);
        NormalLanes {
            active: on,
            f_elastic: f,
            f_repulsive: f,
            k_damping: lanes::select(on, lanes::splat(2.0) * e * a, z),
            contact_radius: lanes::select(on, a, z),
        }
    }

    fn contact_time(&self, p: &PairConstants, r_eff: f64, m_eff: f64, speed: f64) -> Option<f64> {
        hertz_contact_time(p.e_star, r_eff, m_eff, speed)
    }
}

/// Duration of an elastic Hertz impact, tc = 2.868 (m*²/(R* E*² v))^{1/5} (s); `None` when the
/// speed, radius or modulus is not positive (no finite estimate).
pub fn hertz_contact_time(e_star: f64, r_eff: f64, m_eff: f64, speed: f64) -> Option<f64> {
    if speed > 0.0 && r_eff > 0.0 && e_star > 0.0 && m_eff > 0.0 {
        let t = HERTZ_TIME_FACTOR * (m_eff * m_eff / (r_eff * e_star * e_star * speed)).powf(0.2);
        t.is_finite().then_some(t)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use feedtwin_contact_sdk::{Interaction, MaterialTable, Species};

    fn pair(e: f64, nu: f64) -> PairConstants {
        let s = Species {
            name: "s".into(),
            youngs_modulus: e,
            poisson_ratio: nu,
            density: 2800.0,
        };
        MaterialTable::single(s, Interaction::default())
            .unwrap()
            .pair_constants()[0]
    }

    #[test]
    fn force_and_stiffness_at_a_given_overlap() {
        // Glass–glass: E* = E / (2(1 − ν²)) = 2.5e10 Pa; R* = 5e-3 m, δ = 1e-4 m:
        // Fn = 4/3 · 2.5e10 · √5e-3 · 1e-6 = 2357.0226 N, Sn = 2 · 2.5e10 · √(5e-7)
        // = 3.5355339e7 N/m (seed Eq. 7, 11; 1e-12 relative).
        let p = pair(4.8e10, 0.2);
        assert_relative_eq!(p.e_star, 2.5e10, max_relative = 1e-12);
        let s = Hertz.evaluate(&p, 1e-4, 5e-3, &mut []);
        let f = 4.0 / 3.0 * 2.5e10 * 5e-3f64.sqrt() * 1e-6;
        assert!(s.active);
        assert_relative_eq!(s.f_elastic, f, max_relative = 1e-12);
        assert_relative_eq!(s.f_elastic, 2_357.022_603_955_158, max_relative = 1e-9);
        assert_eq!(s.f_repulsive, s.f_elastic);
        assert_relative_eq!(
            s.k_damping,
            2.0 * 2.5e10 * 5e-7f64.sqrt(),
            max_relative = 1e-12
        );
        assert_relative_eq!(s.contact_radius, 5e-7f64.sqrt(), max_relative = 1e-12);
    }

    #[test]
    fn inactive_without_overlap() {
        let p = pair(4.8e10, 0.2);
        assert!(!Hertz.evaluate(&p, 0.0, 5e-3, &mut []).active);
        assert!(!Hertz.evaluate(&p, -1e-6, 5e-3, &mut []).active);
    }

    #[test]
    fn contact_time_matches_chung_ooi_test_1() {
        // docs/VERIFICATION.md, Chung & Ooi test 1: two glass spheres R = 0.01 m at ±10 m/s
        // (relative speed 20 m/s): tc = 4.034e-5 s; limestone 5.420e-5 s (table to 4 digits,
        // so 0.1 %).
        let m = |rho: f64| rho * 4.0 / 3.0 * std::f64::consts::PI * 1e-6;
        let tc = Hertz
            .contact_time(&pair(4.8e10, 0.2), 5e-3, m(2800.0) / 2.0, 20.0)
            .unwrap();
        assert_relative_eq!(tc, 4.034e-5, max_relative = 1e-3);
        let tc = Hertz
            .contact_time(&pair(2.0e10, 0.25), 5e-3, m(2500.0) / 2.0, 20.0)
            .unwrap();
        assert_relative_eq!(tc, 5.420e-5, max_relative = 1e-3);
        assert_eq!(
            Hertz.contact_time(&pair(4.8e10, 0.2), 5e-3, 1e-3, 0.0),
            None
        );
    }
}
