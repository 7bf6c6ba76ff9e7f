//! Linear tangential spring with history, damping and Coulomb limit: the Mindlin algorithm of
//! `feedtwin-hertz-mindlin` ([`spring_with_history`]) with the constant stiffness k_t.
//!
//! ξ ← rot(ξ) + v_t dt,  Ft* = −k_t ξ − ct v_t,  ct = −2β√(k_t m*),  |Ft| ≤ μs Fn
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | ξ | accumulated tangential displacement (history, 3 slots) | m |
//! | k_t | tangential stiffness ([`PairConstants::k_t`] = ratio · k_n) | N/m |
//! | v_t | tangential relative velocity | m/s |
//! | μs Fn | Coulomb limit | N |
//!
//! Reference: Cundall & Strack (1979), Géotechnique 29:47-65.

use feedtwin_contact_sdk::PairConstants;
use feedtwin_contact_sdk::parts::{DampingPart, NormalState, TangentialInput, TangentialPart};
use feedtwin_contact_sdk::vec3::Vec3;
pub use feedtwin_hertz_mindlin::tangential::{
    SPRING_HISTORY, XI_X, XI_Y, XI_Z, spring_with_history,
};

/// Linear tangential spring of stiffness k_t with history ξ in slots [`XI_X`]..=[`XI_Z`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LinearTangential;

impl TangentialPart for LinearTangential {
    const HISTORY: usize = SPRING_HISTORY;

    #[inline]
    fn force<D: DampingPart>(
        &self,
        damping: &D,
        p: &PairConstants,
        _normal: &NormalState,
        input: &TangentialInput,
        history: &mut [f64],
    ) -> Vec3 {
        spring_with_history(damping, p, p.k_t, input, history)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::damping::LinearRestitution;
    use approx::assert_relative_eq;

    #[test]
    fn stick_and_slip_with_k_t() {
        // Stick: Ft = −k_t v_t dt (e = 1, 1e-12 relative); slip: |Ft| = f_limit (1e-14).
        let p = PairConstants {
            k_t: 2e4,
            ..crate::normal::tests::pair(1e5)
        };
        let mut inp = TangentialInput {
            normal: [0.0, 0.0, 1.0],
            v_t: [0.1, 0.0, 0.0],
            m_eff: 1e-3,
            f_limit: 1.0,
            dt: 1e-5,
        };
        let mut h = [0.0; 3];
        let ns = NormalState::default();
        let ft = LinearTangential.force(&LinearRestitution, &p, &ns, &inp, &mut h);
        assert_relative_eq!(ft[0], -2e4 * 0.1 * 1e-5, max_relative = 1e-12);
        inp.f_limit = 1e-3;
        let ft = LinearTangential.force(&LinearRestitution, &p, &ns, &inp, &mut h);
        assert_relative_eq!(ft[0], -1e-3, max_relative = 1e-14);
        assert_relative_eq!(h[0], 1e-3 / 2e4, max_relative = 1e-14);
    }
}
