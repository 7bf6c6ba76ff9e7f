//! Linear normal spring (Cundall & Strack 1979).
//!
//! Fn = k_n δ (δ > 0),  tc = π √(m*/k_n) (undamped half period)
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | δ | normal overlap | m |
//! | k_n | normal stiffness ([`PairConstants::k_n`], > 0) | N/m |
//! | m* | effective mass | kg |
//! | tc | contact duration without damping | s |
//!
//! Reference: Cundall & Strack (1979), Géotechnique 29:47-65.

use feedtwin_contact_sdk::PairConstants;
use feedtwin_contact_sdk::parts::{NormalPart, NormalState};

/// Linear elastic normal force, active while δ > 0; no history.
///
/// The contact radius it reports is 0 (a linear spring has no contact area); the linear
/// tangential part does not use it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Linear;

impl NormalPart for Linear {
    #[inline]
    fn evaluate(&self, p: &PairConstants, delta: f64, _: f64, _: &mut [f64]) -> NormalState {
        if delta <= 0.0 {
            return NormalState::default();
        }
        let f = p.k_n * delta;
        NormalState {
            active: true,
            f_elastic: f,
            f_repulsive: f,
            k_damping: p.k_n,
            contact_radius: 0.0,
        }
    }

    /// The undamped half period π√(m*/k_n): damping only lengthens the contact (by
    /// 1/√(1 − β²)), so this is the safe bound for the time-step guard. Independent of speed.
    fn contact_time(&self, p: &PairConstants, _r_eff: f64, m_eff: f64, _speed: f64) -> Option<f64> {
        (p.k_n > 0.0 && m_eff > 0.0 && m_eff.is_finite())
            .then(|| std::f64::consts::PI * (m_eff / p.k_n).sqrt())
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// A frictional (μs = 0.5), elastic (e = 1) linear pair of stiffnesses `k_n` and
    /// 2/7 `k_n`, without cohesion.
    pub(crate) fn pair(k_n: f64) -> PairConstants {
        PairConstants {
            e_star: 1.0,
            g_star: 1.0,
            restitution: 1.0,
            beta: 0.0,
            mu_s: 0.5,
            mu_r: 0.0,
            gamma: 0.0,
            k_n,
            k_t: 2.0 / 7.0 * k_n,
            gamma_over_e: 0.0,
            jkr_k2: 0.0,
            jkr_k: 0.0,
        }
    }

    #[test]
    fn force_is_k_n_delta() {
        // Fn = k_n δ = 1e5 · 2e-4 = 20 N (1e-15 relative), damping stiffness k_n.
        let s = Linear.evaluate(&pair(1e5), 2e-4, 1.0, &mut []);
        assert!(s.active);
        assert_relative_eq!(s.f_elastic, 20.0, max_relative = 1e-15);
        assert_eq!(s.k_damping, 1e5);
        assert!(!Linear.evaluate(&pair(1e5), 0.0, 1.0, &mut []).active);
    }

    #[test]
    fn contact_time_is_the_half_period() {
        // tc = π √(m*/k_n) = π √(1e-3/1e5) = 3.14159e-4 s (1e-15 relative).
        let t = Linear.contact_time(&pair(1e5), 1.0, 1e-3, 1.0).unwrap();
        assert_relative_eq!(t, std::f64::consts::PI * 1e-4, max_relative = 1e-15);
        assert_eq!(Linear.contact_time(&pair(0.0), 1.0, 1e-3, 1.0), None);
    }
}
