//! Restitution-based viscous damping for Hertzian springs, the EDEM form (seed Eq. 10, 12, 14).
//!
//! F_d = −c v,  c = −2 √(5/6) β √(S m*),  β = ln e / √(ln²e + π²)
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | c | damping coefficient (≥ 0 because β ≤ 0) | N s/m |
//! | S | current spring stiffness, Sn = 2E*a or St = 8G*a | N/m |
//! | m* | effective mass | kg |
//! | e | coefficient of restitution | – |
//! | β | damping ratio from e ([`PairConstants::beta`]) | – |
//! | v | normal or tangential relative velocity | m/s |
//!
//! References: Tsuji, Tanaka & Ishida (1992), Powder Technol. 71:239-250; EDEM Theory Reference
//! Guide. With the unclipped normal force the rebound restitution equals e at any speed
//! (docs/VERIFICATION.md "Conventions (decided)").

use feedtwin_contact_sdk::PairConstants;
use feedtwin_contact_sdk::lanes::{self, LANES, Lanes};
use feedtwin_contact_sdk::parts::DampingPart;

/// 2 √(5/6).
const TWO_SQRT_FIVE_SIXTHS: f64 = 1.825_741_858_350_553_8;

/// Restitution damping for Hertzian springs: c = −2√(5/6) β √(S m*).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Restitution;

impl DampingPart for Restitution {
    #[inline]
    fn coefficient(&self, p: &PairConstants, k: f64, m_eff: f64) -> f64 {
        -TWO_SQRT_FIVE_SIXTHS * p.beta * (k * m_eff).sqrt()
    }

    #[inline(always)]
    fn coefficient_lanes(&self, p: &[&PairConstants; LANES], k: Lanes, m_eff: Lanes) -> Lanes {
        lanes::splat(-TWO_SQRT_FIVE_SIXTHS) * lanes::field(p, |q| q.beta) * (k * m_eff).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use feedtwin_contact_sdk::material::beta;

    fn pair_with_e(e: f64) -> PairConstants {
        PairConstants {
            e_star: 2.5e10,
            g_star: 1e10,
            restitution: e,
            beta: beta(e),
            mu_s: 0.5,
            mu_r: 0.0,
            gamma: 0.0,
            k_n: 0.0,
            k_t: 0.0,
            gamma_over_e: 0.0,
            jkr_k2: 0.0,
            jkr_k: 0.0,
        }
    }

    #[test]
    fn elastic_restitution_gives_no_damping() {
        // e = 1: ln e = 0 so β = 0 and c = 0 exactly (seed Eq. 10).
        assert_eq!(Restitution.coefficient(&pair_with_e(1.0), 1e7, 1e-3), 0.0);
    }

    #[test]
    fn coefficient_matches_the_edem_formula() {
        // e = 0.5: β = ln 0.5 / √(ln²0.5 + π²) = −0.215_545_..., so
        // c = 2√(5/6) · 0.215_545 · √(1e7 · 1e-3) (seed Eq. 12; 1e-12 relative).
        let l = 0.5f64.ln();
        let b = l / (l * l + std::f64::consts::PI.powi(2)).sqrt();
        let c = Restitution.coefficient(&pair_with_e(0.5), 1e7, 1e-3);
        assert_relative_eq!(
            c,
            -2.0 * (5.0f64 / 6.0).sqrt() * b * 100.0,
            max_relative = 1e-12
        );
        assert!(c > 0.0);
    }
}
