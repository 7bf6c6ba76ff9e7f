//! Constant directional rolling torque (seed Eq. 16, type A), capped so it cannot reverse the
//! relative rotation within one step.
//!
//! M_i = −s μr F Ri ω̂,  M_j = +s μr F Rj ω̂,  ω̂ = w_rel / |w_rel|,
//! s = min(1, |w_rel| / (dt μr F (Ri/Ii + Rj/Ij)))
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | w_rel | ω_i − ω_j | rad/s |
//! | μr | rolling friction coefficient ([`PairConstants::mu_r`]) | – |
//! | F | repulsive normal force, ≥ 0 ([`RollingInput::f_normal`]) | N |
//! | Ri, Rj | distance from the contact point to the centre of mass of i, j | m |
//! | 1/Ii, 1/Ij | inverse moments of inertia | 1/(kg m²) |
//! | dt | time step | s |
//! | s | no-reversal scale factor | – |
//!
//! **No static state.** In gross rolling (s = 1) this is Eq. 16 exactly. Below that the cap
//! makes the part a damper on w_rel, M_i = −Ri w_rel/(dt (Ri/Ii + Rj/Ij)) (I/dt on a wall): it balances a
//! steady external torque T only with a residual w_rel = dt·T/I. A ball on an incline with
//! tanθ < μr therefore does not rest: the friction torque T = f R it needs to stay put is held
//! only while it spins at dt·f R/I, and it creeps downhill at v = 2.5 g sinθ dt (f = m g sinθ,
//! I = 2/5 m R²), ∝ dt, at any μr > tanθ. [`crate::ElasticPlastic`] (EPSD), with the same
//! limit, holds the statics with its spring.
//!
//! This is the "CDT" model of LIGGGHTS (`rolling_friction cdt`); the `*_cdt` laws use it.
//!
//! Reference: Ai, Chen, Rotter & Ooi (2011), "Assessment of rolling resistance models in
//! discrete element simulations", Powder Technology 206:269-282, model A; docs/VERIFICATION.md
//! "Conventions (decided)".

use feedtwin_contact_sdk::PairConstants;
use feedtwin_contact_sdk::lanes::{self, LANES, Mask, Vec3Lanes};
use feedtwin_contact_sdk::parts::{RollingInput, RollingLanes, RollingPart};
use feedtwin_contact_sdk::vec3::{self, Vec3};

/// Below this relative angular speed (rad/s) the direction ω̂ is meaningless and the torque is
/// zero. It only guards the normalisation: above it the cap `s` already brings w_rel to zero
/// smoothly, so the value does not change the dynamics.
pub const W_REL_EPS: f64 = 1e-15;

/// Constant directional rolling torque, μr F R against the relative rotation (seed Eq. 16,
/// type A). Keeps no history; reads neither `k_normal` nor `r_eff`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ConstantTorque;

impl RollingPart for ConstantTorque {
    const HISTORY: usize = 0;

    #[inline(always)]
    fn torque(
        &self,
        p: &PairConstants,
        input: &RollingInput,
        _history: &mut [f64],
    ) -> (Vec3, Vec3) {
        let w = input.w_rel;
        let w2 = vec3::norm2(w);
        let m = p.mu_r * input.f_normal;
        if w2 <= W_REL_EPS * W_REL_EPS || m <= 0.0 {
            return (vec3::ZERO, vec3::ZERO);
        }
        let w_norm = w2.sqrt();
        // |Δw_rel| the full torque pair would cause in one explicit step: the cap below keeps
        // the step from overshooting w_rel = 0, which would otherwise make a ball at rest on a
        // plane chatter with ±μr F R every step.
        let compliance = input.arm_i * input.inv_inertia_i + input.arm_j * input.inv_inertia_j;
        let dw_full = input.dt * m * compliance;
        // Torque per unit w_rel: either the constant magnitude m over |w_rel| (s = 1), or, when
        // the full torque would overshoot, exactly the torque that stops w_rel in this step
        // (s m / |w_rel| = 1 / (dt · compliance)). Written this way it needs one division.
        // NOTE: the cap is per contact; a particle with several rolling contacts can still
        // overshoot slightly in one step, which the next step corrects.
        let per_w = if w_norm < dw_full {
            1.0 / (input.dt * compliance)
        } else {
            m / w_norm
        };
        (
            vec3::scale(w, -input.arm_i * per_w),
            vec3::scale(w, input.arm_j * per_w),
        )
    }

    /// The scalar torque lane by lane, its early return as a selection.
    #[inline(always)]
    fn torque_lanes(
        &self,
        p: &[&PairConstants; LANES],
        _active: Mask,
        input: &RollingLanes,
        _history: &mut [f64],
        _stride: usize,
        _base: usize,
    ) -> (Vec3Lanes, Vec3Lanes) {
        let w = &input.w_rel;
        let w2 = lanes::norm2(w);
        let m = lanes::field(p, |q| q.mu_r) * input.f_normal;
        let none = w2.simd_le(lanes::splat(W_REL_EPS * W_REL_EPS)) | m.simd_le(lanes::ZERO);
        let w_norm = w2.sqrt();
        let compliance = input.arm_i * input.inv_inertia_i + input.arm_j * input.inv_inertia_j;
        let dt = lanes::splat(input.dt);
        let dw_full = dt * m * compliance;
        let per_w = lanes::select(
            w_norm.simd_lt(dw_full),
            lanes::splat(1.0) / (dt * compliance),
            m / w_norm,
        );
        (
            lanes::select3(none, lanes::ZERO3, lanes::scale(w, -input.arm_i * per_w)),
            lanes::select3(none, lanes::ZERO3, lanes::scale(w, input.arm_j * per_w)),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::glass_pair;
    use approx::assert_relative_eq;

    /// A sphere R = 0.01 m of glass on a wall (arm_j = 0, 1/Ij = 0).
    fn input(w_rel: Vec3, dt: f64) -> RollingInput {
        let r = 0.01;
        let m = 2800.0 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        RollingInput {
            normal: [0.0, 0.0, 1.0],
            w_rel,
            f_normal: 2.0,
            k_normal: 1e6,
            r_eff: r,
            arm_i: r,
            arm_j: 0.0,
            inv_inertia_i: 1.0 / (0.4 * m * r * r),
            inv_inertia_j: 0.0,
            dt,
        }
    }

    #[test]
    fn torque_is_mu_r_f_r_against_the_relative_rotation() {
        // Seed Eq. 16: |M_i| = μr F Ri = 0.1 · 2 N · 0.01 m = 2e-3 N m, along −ω̂;
        // exact up to rounding (1e-14 relative).
        let p = glass_pair();
        let w = [3.0, -4.0, 0.0];
        let (ti, tj) = ConstantTorque.torque(&p, &input(w, 1e-7), &mut []);
        assert_relative_eq!(vec3::norm(ti), 0.1 * 2.0 * 0.01, max_relative = 1e-14);
        assert_relative_eq!(
            vec3::dot(ti, w) / vec3::norm(w),
            -vec3::norm(ti),
            max_relative = 1e-14
        );
        assert_eq!(tj, [0.0; 3]);
    }

    #[test]
    fn torque_on_j_uses_arm_j_and_opposes_torque_on_i() {
        // Seed Eq. 16 on j: M_j = +μr F Rj ω̂; with Rj = 2 Ri it is −2 M_i (1e-14 relative).
        let p = glass_pair();
        let mut inp = input([0.0, 5.0, 0.0], 1e-7);
        inp.arm_j = 2.0 * inp.arm_i;
        inp.inv_inertia_j = inp.inv_inertia_i;
        let (ti, tj) = ConstantTorque.torque(&p, &inp, &mut []);
        assert_relative_eq!(tj[1], -2.0 * ti[1], max_relative = 1e-14);
        assert_relative_eq!(ti[1], -0.1 * 2.0 * 0.01, max_relative = 1e-14);
    }

    #[test]
    fn cap_stops_the_rotation_without_reversing_it() {
        // A slow spin, far below what the full torque removes in one step: the capped torque
        // must bring ω_i exactly to 0 after one explicit step (ω += M/I dt), not to −ω.
        // Expected 0 to 1e-12 of the initial spin (rounding only).
        let p = glass_pair();
        let w = [1e-3, 0.0, 2e-3];
        let dt = 1e-4;
        let inp = input(w, dt);
        let (ti, _) = ConstantTorque.torque(&p, &inp, &mut []);
        assert!(vec3::norm(ti) < 0.1 * 2.0 * 0.01);
        let w_after = vec3::axpy(w, inp.inv_inertia_i * dt, ti);
        assert!(vec3::norm(w_after) < 1e-12 * vec3::norm(w));
    }

    #[test]
    fn ball_at_rest_stays_at_rest() {
        // Zero spin gives zero torque (no chatter), and so does a spin below W_REL_EPS.
        let p = glass_pair();
        for w in [[0.0; 3], [1e-17, 0.0, 0.0]] {
            let (ti, tj) = ConstantTorque.torque(&p, &input(w, 1e-5), &mut []);
            assert_eq!((ti, tj), ([0.0; 3], [0.0; 3]));
        }
    }

    #[test]
    fn no_torque_without_normal_force_or_friction() {
        let mut p = glass_pair();
        let mut inp = input([1.0, 0.0, 0.0], 1e-5);
        inp.f_normal = 0.0;
        assert_eq!(ConstantTorque.torque(&p, &inp, &mut []).0, [0.0; 3]);
        inp.f_normal = 1.0;
        p.mu_r = 0.0;
        assert_eq!(ConstantTorque.torque(&p, &inp, &mut []).0, [0.0; 3]);
    }
}
