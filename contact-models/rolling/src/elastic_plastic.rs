//! Elastic–plastic spring-dashpot rolling resistance ("EPSD", type C in Ai, Chen, Rotter & Ooi
//! 2011; LIGGGHTS `rolling_friction epsd`), whose plastic limit is exactly the seed's Eq. 16.
//!
//! Each step, with ψ the accumulated relative rotation (the history):
//!
//! ψ ← ψ + w_rel dt,  M* = −k_r ψ − c_r w_rel,
//! k_r = 2.25 k_n μr² R*²  (Ai et al. Eq. 13, after Iwashita & Oda 1998),
//! c_r = 2 η_r √(I_eff k_r),  I_eff = (1/Ii + 1/Ij)⁻¹  (Ai et al. Eq. 15),
//! if |M*| > M_max = μr F Ri (seed Eq. 16): M_i = M_max M*/|M*| and ψ = −M_i/k_r,
//! else M_i = M*;  M_j = −M_i Rj/Ri.
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | ψ | accumulated relative rotation of i w.r.t. j (3 history slots) | rad |
//! | w_rel | ω_i − ω_j | rad/s |
//! | dt | time step | s |
//! | k_n | current normal contact stiffness ([`RollingInput::k_normal`], Sn = 2E*a or k_n) | N/m |
//! | μr | rolling friction coefficient ([`PairConstants::mu_r`]) | – |
//! | R* | effective radius ([`RollingInput::r_eff`]) | m |
//! | k_r | rolling stiffness | N m/rad |
//! | η_r | rolling damping ratio ([`ElasticPlastic::eta_r`], 0.3 by default, Ai et al.) | – |
//! | 1/Ii, 1/Ij | inverse moments of inertia about the centres of mass | 1/(kg m²) |
//! | c_r | rolling viscous damping coefficient | N m s/rad |
//! | F | repulsive normal force, ≥ 0 ([`RollingInput::f_normal`]) | N |
//! | Ri, Rj | distance from the contact point to the centre of mass of i, j | m |
//! | M_i, M_j | rolling torque on i, on j | N m |
//!
//! **Statics.** While |M*| ≤ M_max the torque is a spring: a ball on an incline with
//! tanθ < μr winds ψ up until k_r ψ balances the friction torque, the dashpot removes the rocking,
//! and the ball comes to rest with w_rel → 0 exactly. The constant directional torque
//! ([`crate::ConstantTorque`]) has no such state: its magnitude is μr F R whenever w_rel ≠ 0 and
//! below that it is the no-reversal cap, a damper of coefficient I/(dt) on w_rel, which only
//! balances a steady torque T with a residual spin dt·T/I. On an incline that residual makes the
//! ball creep downhill at v = 2.5 g sinθ dt (∝ dt, at any μr > tanθ).
//!
//! **Gross rolling.** Once the spring reaches the limit the torque is M_max along −w_rel (the
//! trial torque turns to −w_rel within a step while ψ is reset to −M_i/k_r, and no damping acts
//! while rolling, as in the Coulomb slider of the tangential spring), so M_i = −μr F Ri ŵ and
//! M_j = +μr F Rj ŵ: Eq. 16 for each particle, the same as the constant directional torque.
//!
//! Notes:
//! - Ai et al. take the inertia about the contact point, I + m r², for I_eff; the centre-of-mass
//!   inertias are used here (the part does not see the masses), which gives a smaller c_r for
//!   the same η_r (by √(2/7) for a sphere on a wall).
//! - ψ is the full relative rotation, twist about the normal included, as w_rel is in Eq. 16.
//! - k_r = 0 (μr = 0 or no stiffness), F = 0 or Ri = 0 give zero torque and clear ψ.
//!
//! References: Ai, Chen, Rotter & Ooi (2011), "Assessment of rolling resistance models in
//! discrete element simulations", Powder Technology 206:269-282, model C (Eq. 13-17);
//! Iwashita & Oda (1998), J. Eng. Mech. 124:285-292; LIGGGHTS `rolling_model_epsd`;
//! docs/VERIFICATION.md "Conventions (decided)" and "Rolling, sliding, free flight".

use feedtwin_contact_sdk::PairConstants;
use feedtwin_contact_sdk::parts::{RollingInput, RollingPart};
use feedtwin_contact_sdk::vec3::{self, Vec3};

/// History slot of ψ_x (rad); ψ_y and ψ_z follow.
pub const PSI_X: usize = 0;
/// History slot of ψ_y (rad).
pub const PSI_Y: usize = 1;
/// History slot of ψ_z (rad).
pub const PSI_Z: usize = 2;

/// The rolling damping ratio η_r Ai et al. (2011) recommend (–).
pub const DEFAULT_ETA_R: f64 = 0.3;

/// Elastic–plastic spring-dashpot rolling resistance (EPSD, Ai et al. 2011 model C) with plastic
/// limit μr F Ri (seed Eq. 16); history ψ in slots [`PSI_X`]..=[`PSI_Z`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElasticPlastic {
    /// Rolling damping ratio η_r ≥ 0 (–): c_r = 2 η_r √(I_eff k_r).
    pub eta_r: f64,
}

impl ElasticPlastic {
    /// The part with damping ratio `eta_r` (–).
    pub const fn new(eta_r: f64) -> Self {
        Self { eta_r }
    }
}

impl Default for ElasticPlastic {
    /// η_r = [`DEFAULT_ETA_R`] = 0.3 (Ai et al. 2011).
    fn default() -> Self {
        Self::new(DEFAULT_ETA_R)
    }
}

impl RollingPart for ElasticPlastic {
    const HISTORY: usize = 3;

    #[inline(always)]
    fn torque(&self, p: &PairConstants, input: &RollingInput, history: &mut [f64]) -> (Vec3, Vec3) {
        let arm_i = input.arm_i;
        let m_max = p.mu_r * input.f_normal * arm_i;
        let k_r = 2.25 * input.k_normal * p.mu_r * p.mu_r * input.r_eff * input.r_eff;
        // NOTE: written as a positive test so that NaN also fails it; every degenerate case (no
        // friction, no load, no stiffness, no arm) carries no torque and must not keep a
        // stretch that would act later.
        let live = m_max > 0.0 && k_r > 0.0;
        if !live {
            history[PSI_X..=PSI_Z].fill(0.0);
            return (vec3::ZERO, vec3::ZERO);
        }
        let w = input.w_rel;
        let psi = vec3::axpy(
            [history[PSI_X], history[PSI_Y], history[PSI_Z]],
            input.dt,
            w,
        );
        // One division gives both I_eff = 1/s and 1/Ri: q = 1/(s Ri), I_eff = q Ri, 1/Ri = q s.
        let s = input.inv_inertia_i + input.inv_inertia_j;
        let (c_r, inv_arm_i) = if s > 0.0 {
            let q = 1.0 / (s * arm_i);
            (2.0 * self.eta_r * (q * arm_i * k_r).sqrt(), q * s)
        } else {
            // Neither body can turn: the dashpot would be infinite and never act.
            (0.0, 1.0 / arm_i)
        };
        let trial = vec3::add(vec3::scale(psi, -k_r), vec3::scale(w, -c_r));
        let trial2 = vec3::norm2(trial);
        let (m_i, psi) = if trial2 > m_max * m_max {
            // Rolling: the torque is the Eq. 16 limit along the trial direction and the spring
            // is reset to carry all of it, ψ = −M_i/k_r = −trial m_max/(|trial| k_r); one
            // division serves both (trial2 > m_max² > 0 and k_r > 0 here).
            let r = m_max / (trial2.sqrt() * k_r);
            (vec3::scale(trial, r * k_r), vec3::scale(trial, -r))
        } else {
            (trial, psi)
        };
        history[PSI_X] = psi[0];
        history[PSI_Y] = psi[1];
        history[PSI_Z] = psi[2];
        (m_i, vec3::scale(m_i, -input.arm_j * inv_arm_i))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::glass_pair;
    use approx::assert_relative_eq;

    const R: f64 = 0.01;

    /// A glass sphere R = 0.01 m on a wall (arm_j = 0, 1/Ij = 0), F = 2 N, k_n = 1e6 N/m,
    /// R* = R.
    fn input(w_rel: Vec3, dt: f64) -> RollingInput {
        let m = 2800.0 * 4.0 / 3.0 * std::f64::consts::PI * R * R * R;
        RollingInput {
            normal: [0.0, 0.0, 1.0],
            w_rel,
            f_normal: 2.0,
            k_normal: 1e6,
            r_eff: R,
            arm_i: R,
            arm_j: 0.0,
            inv_inertia_i: 1.0 / (0.4 * m * R * R),
            inv_inertia_j: 0.0,
            dt,
        }
    }

    fn k_r(p: &PairConstants, inp: &RollingInput) -> f64 {
        2.25 * inp.k_normal * p.mu_r * p.mu_r * inp.r_eff * inp.r_eff
    }

    #[test]
    fn elastic_regime_is_the_spring_minus_k_r_psi() {
        // Without damping (η_r = 0) and far below the limit, M_i = −k_r ψ with ψ = ψ0 + w dt
        // (Ai et al. Eq. 13-14), k_r = 2.25 · 1e6 · 0.01 · 1e-4 = 2.25 N m/rad; exact up to
        // rounding (1e-14 relative). ψ is stored back unchanged.
        let p = glass_pair();
        let inp = input([2.0, -1.0, 0.5], 1e-6);
        let mut h = [1e-5, 2e-5, -1e-5];
        let psi: Vec3 = vec3::axpy(h, inp.dt, inp.w_rel);
        let (ti, tj) = ElasticPlastic::new(0.0).torque(&p, &inp, &mut h);
        let kr = k_r(&p, &inp);
        assert_relative_eq!(kr, 2.25, max_relative = 1e-14);
        assert!(kr * vec3::norm(psi) < 0.1 * 2.0 * R);
        for c in 0..3 {
            assert_relative_eq!(ti[c], -kr * psi[c], max_relative = 1e-14);
            assert_relative_eq!(h[c], psi[c], max_relative = 1e-14);
        }
        assert_eq!(tj, [0.0; 3]);
    }

    #[test]
    fn elastic_regime_damping_is_2_eta_sqrt_i_k_r() {
        // From ψ = 0 the trial torque is −k_r w dt − c_r w with c_r = 2 η_r √(I k_r) (Ai et
        // al. Eq. 15, I = the sphere's inertia here, the wall's is infinite); 1e-14 relative.
        let p = glass_pair();
        let inp = input([0.0, 1e-3, 0.0], 1e-6);
        let (ti, _) = ElasticPlastic::default().torque(&p, &inp, &mut [0.0; 3]);
        let kr = k_r(&p, &inp);
        let c_r = 2.0 * 0.3 * (kr / inp.inv_inertia_i).sqrt();
        assert_relative_eq!(ti[1], -(kr * inp.dt + c_r) * 1e-3, max_relative = 1e-14);
    }

    #[test]
    fn plastic_limit_is_exactly_mu_r_f_r() {
        // A stretch far beyond the limit: |M_i| = μr F Ri = 0.1 · 2 N · 0.01 m = 2e-3 N m (seed
        // Eq. 16, 1e-14 relative) along the trial direction, and the spring is reset to carry it,
        // ψ = −M_i/k_r. Rolling on: the next step from that ψ with the same w is at the limit
        // again, along −ŵ.
        let p = glass_pair();
        let w = [3.0, -4.0, 0.0];
        let inp = input(w, 1e-5);
        let mut h = [0.0, 0.0, 0.0];
        let part = ElasticPlastic::default();
        let kr = k_r(&p, &inp);
        for _ in 0..3 {
            let (ti, tj) = part.torque(&p, &inp, &mut h);
            assert_relative_eq!(vec3::norm(ti), 0.1 * 2.0 * R, max_relative = 1e-14);
            assert_relative_eq!(
                vec3::dot(ti, w) / vec3::norm(w),
                -vec3::norm(ti),
                max_relative = 1e-12
            );
            for c in 0..3 {
                assert_relative_eq!(h[c], -ti[c] / kr, max_relative = 1e-14);
            }
            assert_eq!(tj, [0.0; 3]);
        }
    }

    #[test]
    fn torque_on_j_is_minus_rj_over_ri_times_torque_on_i() {
        // M_j = −M_i Rj/Ri in both regimes: with Rj = 2 Ri at the limit it is +μr F Rj ŵ
        // (Eq. 16 for j), and in the elastic regime the same ratio (1e-14 relative).
        let p = glass_pair();
        let mut inp = input([0.0, 5.0, 0.0], 1e-5);
        inp.arm_j = 2.0 * inp.arm_i;
        inp.inv_inertia_j = inp.inv_inertia_i;
        let part = ElasticPlastic::default();
        let (ti, tj) = part.torque(&p, &inp, &mut [0.0; 3]);
        assert_relative_eq!(ti[1], -0.1 * 2.0 * R, max_relative = 1e-14);
        assert_relative_eq!(tj[1], 0.1 * 2.0 * 2.0 * R, max_relative = 1e-14);
        inp.w_rel = [1e-6, 0.0, 0.0];
        let (ti, tj) = part.torque(&p, &inp, &mut [0.0; 3]);
        assert!(vec3::norm(ti) < 0.1 * 2.0 * R);
        assert_relative_eq!(tj[0], -2.0 * ti[0], max_relative = 1e-14);
    }

    #[test]
    fn degenerate_inputs_give_zero_torque_and_clear_the_history() {
        // F = 0, μr = 0, k_n = 0, R* = 0, Ri = 0: zero torque, ψ cleared, no NaN.
        let base = glass_pair();
        let part = ElasticPlastic::default();
        let cases: [fn(&mut PairConstants, &mut RollingInput); 5] = [
            |_, i| i.f_normal = 0.0,
            |p, _| p.mu_r = 0.0,
            |_, i| i.k_normal = 0.0,
            |_, i| i.r_eff = 0.0,
            |_, i| i.arm_i = 0.0,
        ];
        for set in cases {
            let (mut p, mut inp) = (base, input([1.0, 2.0, 3.0], 1e-5));
            set(&mut p, &mut inp);
            let mut h = [1.0, -2.0, 3.0];
            let (ti, tj) = part.torque(&p, &inp, &mut h);
            assert_eq!((ti, tj, h), ([0.0; 3], [0.0; 3], [0.0; 3]));
        }
    }

    #[test]
    fn bodies_that_cannot_turn_and_zero_spin_stay_finite() {
        // 1/Ii = 1/Ij = 0: no dashpot (c_r = 0), the spring alone, finite. Zero spin from
        // ψ = 0 gives exactly zero torque (a ball at rest stays at rest).
        let p = glass_pair();
        let mut inp = input([0.0, 1e-3, 0.0], 1e-5);
        inp.inv_inertia_i = 0.0;
        let (ti, tj) = ElasticPlastic::default().torque(&p, &inp, &mut [0.0; 3]);
        assert_relative_eq!(ti[1], -k_r(&p, &inp) * 1e-8, max_relative = 1e-14);
        assert!(tj.iter().all(|x| x.is_finite()));
        let mut h = [0.0; 3];
        let (ti, tj) = ElasticPlastic::default().torque(&p, &input([0.0; 3], 1e-5), &mut h);
        assert_eq!((ti, tj, h), ([0.0; 3], [0.0; 3], [0.0; 3]));
    }
}
