//! Restitution-based viscous damping for a linear spring, chosen so that an isolated contact
//! rebounds with exactly the coefficient of restitution e.
//!
//! F_d = −c v,  c = −2β √(k m*),  β = ln e / √(ln²e + π²)  ⇔  e = exp(−πζ/√(1 − ζ²)), ζ = −β
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | c | damping coefficient (≥ 0) | N s/m |
//! | k | spring stiffness, k_n or k_t | N/m |
//! | m* | effective mass | kg |
//! | β | [`PairConstants::beta`] (≤ 0), minus the damping ratio ζ | – |
//! | e | coefficient of restitution | – |
//!
//! Reference: Schäfer, Dippel & Wolf (1996), J. Phys. I France 6:5-20, Eq. 13-15.

use feedtwin_contact_sdk::PairConstants;
use feedtwin_contact_sdk::parts::DampingPart;

/// Linear restitution damping c = −2β√(k m*).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LinearRestitution;

impl DampingPart for LinearRestitution {
    #[inline]
    fn coefficient(&self, p: &PairConstants, k: f64, m_eff: f64) -> f64 {
        -2.0 * p.beta * (k * m_eff).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use feedtwin_contact_sdk::material::beta;

    fn pair(e: f64) -> PairConstants {
        PairConstants {
            e_star: 1.0,
            g_star: 1.0,
            restitution: e,
            beta: beta(e),
            mu_s: 0.5,
            mu_r: 0.0,
            gamma: 0.0,
            k_n: 1e5,
            k_t: 1e4,
            gamma_over_e: 0.0,
            jkr_k2: 0.0,
            jkr_k: 0.0,
        }
    }

    #[test]
    fn damping_ratio_reproduces_the_restitution() {
        // ζ = c/(2√(k m*)) and e = exp(−πζ/√(1 − ζ²)) (damped oscillator half period;
        // Schäfer et al. 1996, Eq. 15); 1e-12 relative.
        for e in [0.1, 0.5, 0.9, 0.99] {
            let (k, m) = (1e5, 2e-3);
            let c = LinearRestitution.coefficient(&pair(e), k, m);
            let zeta = c / (2.0 * (k * m).sqrt());
            let e_back = (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
            assert_relative_eq!(e_back, e, max_relative = 1e-12);
        }
        assert_eq!(LinearRestitution.coefficient(&pair(1.0), 1e5, 1e-3), 0.0);
    }
}
