//! Mindlin (no-slip) tangential spring with history, viscous damping and the Coulomb limit
//! (seed Eq. 13-14; Mindlin & Deresiewicz 1953 in the "no slip" simplification used by EDEM).
//!
//! ξ ← rot(ξ) + v_t dt,  Ft* = −St ξ − ct v_t,  St = 8 G* a,  ct = damping(St, m*);
//! if |Ft*| > μs Fn: Ft = μs Fn Ft*/|Ft*| and ξ = −Ft/St, else Ft = Ft*.
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | ξ | accumulated tangential displacement (the history) | m |
//! | rot(ξ) | ξ projected on the current tangent plane, rescaled to keep \|ξ\| | m |
//! | v_t | tangential relative velocity of i w.r.t. j at the contact point | m/s |
//! | dt | time step | s |
//! | St | tangential stiffness (8G*a for Mindlin, k_t for linear laws) | N/m |
//! | G* | effective shear modulus | Pa |
//! | a | contact radius | m |
//! | ct | tangential damping coefficient | N s/m |
//! | μs Fn | Coulomb limit on the repulsive elastic normal force (no damping part) | N |
//!
//! References: Mindlin & Deresiewicz (1953), J. Appl. Mech. 20:327-344; Tsuji, Tanaka & Ishida
//! (1992); EDEM Theory Reference Guide; LIGGGHTS `tangential_history` (history rotation).

use feedtwin_contact_sdk::PairConstants;
use feedtwin_contact_sdk::lanes::{self, LANES, Lanes, Vec3Lanes};
use feedtwin_contact_sdk::parts::{
    DampingPart, NormalLanes, NormalState, TangentialInput, TangentialLanes, TangentialPart,
};
use feedtwin_contact_sdk::vec3::{self, Vec3};

/// History slot of ξ_x (m); ξ_y and ξ_z follow.
pub const XI_X: usize = 0;
/// History slot of ξ_y (m).
pub const XI_Y: usize = 1;
/// History slot of ξ_z (m).
pub const XI_Z: usize = 2;
/// History slots of a spring with history.
pub const SPRING_HISTORY: usize = 3;

/// Mindlin tangential spring, St = 8 G* a, with history ξ in slots [`XI_X`]..=[`XI_Z`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Mindlin;

impl TangentialPart for Mindlin {
    const HISTORY: usize = SPRING_HISTORY;

    #[inline(always)]
    fn force<D: DampingPart>(
        &self,
        damping: &D,
        p: &PairConstants,
        state: &NormalState,
        input: &TangentialInput,
        xi: &mut [f64],
    ) -> Vec3 {
        let st = 8.0 * p.g_star * state.contact_radius;
        spring_with_history(damping, p, st, input, xi)
    }

    #[inline(always)]
    fn force_lanes<D: DampingPart>(
        &self,
        damping: &D,
        p: &[&PairConstants; LANES],
        state: &NormalLanes,
        input: &TangentialLanes,
        history: &mut [f64],
        stride: usize,
        base: usize,
    ) -> Vec3Lanes {
        let st = lanes::splat(8.0) * lanes::field(p, |q| q.g_star) * state.contact_radius;
        spring_with_history_lanes(damping, p, st, input, history, stride, base)
    }
}

/// The incremental tangential spring with history, damping and Coulomb limit, for any
/// stiffness `st` (N/m); returns the tangential force on i (N) and updates ξ in
/// `history[XI_X..=XI_Z]`. Shared by the Hertzian (St = 8G*a) and linear (k_t) laws.
///
/// Robust at the edges: `st = 0` stores no displacement (a spring without stiffness carries
/// nothing, and ξ would otherwise grow without bound), `f_limit = 0` gives zero force.
#[inline(always)]
pub fn spring_with_history<D: DampingPart>(
    damping: &D,
    p: &PairConstants,
    st: f64,
    input: &TangentialInput,
    history: &mut [f64],
) -> Vec3 {
    let n = input.normal;
    let mut xi: Vec3 = [history[XI_X], history[XI_Y], history[XI_Z]];
    // The contact frame turns with the particles; a spring left partly along the new normal
    // would feed tangential force into the normal direction. Project it back onto the tangent
    // plane and keep its length, so turning alone neither creates nor destroys elastic energy.
    let xi_n = vec3::dot(xi, n);
    if xi_n != 0.0 {
        let len2 = vec3::norm2(xi);
        let proj = vec3::axpy(xi, -xi_n, n);
        let proj2 = vec3::norm2(proj);
        // NOTE: a spring (almost) along the normal has no meaningful tangent direction; drop it
        // rather than blow it up by the rescale.
        xi = if proj2 > 1e-12 * len2 {
            vec3::scale(proj, (len2 / proj2).sqrt())
        } else {
            vec3::ZERO
        };
    }
    xi = vec3::axpy(xi, input.dt, input.v_t);
    let ct = damping.coefficient(p, st, input.m_eff);
    let trial = vec3::add(vec3::scale(xi, -st), vec3::scale(input.v_t, -ct));
    let trial2 = vec3::norm2(trial);
    let ft = if trial2 > input.f_limit * input.f_limit {
        // Sliding: the force is the Coulomb limit along the trial direction, and the spring is
        // reset to carry all of it (no damping while sliding), so that on reversal the contact
        // sticks again from the limit instead of from an ever-growing stretch.
        // trial2 > f_limit² ≥ 0 here, so the division is safe.
        let ft = vec3::scale(trial, input.f_limit / trial2.sqrt());
        xi = if st > 0.0 {
            vec3::scale(ft, -1.0 / st)
        } else {
            vec3::ZERO
        };
        ft
    } else {
        if st <= 0.0 {
            xi = vec3::ZERO;
        }
        trial
    };
    history[XI_X] = xi[0];
    history[XI_Y] = xi[1];
    history[XI_Z] = xi[2];
    ft
}

/// [`spring_with_history`] for four contacts side by side (`sdk::lanes`): every lane computes
/// both sides of each branch and keeps the one the scalar code takes, so its force and ξ are
/// the scalar ones bit for bit; lane `l`'s ξ is at `history[l * stride + base..]`.
#[inline(always)]
pub fn spring_with_history_lanes<D: DampingPart>(
    damping: &D,
    p: &[&PairConstants; LANES],
    st: Lanes,
    input: &TangentialLanes,
    history: &mut [f64],
    stride: usize,
    base: usize,
) -> Vec3Lanes {
    let n = &input.normal;
    let xi: Vec3Lanes = [
        lanes::slot(history, stride, base, XI_X),
        lanes::slot(history, stride, base, XI_Y),
        lanes::slot(history, stride, base, XI_Z),
    ];
    let xi_n = lanes::dot(&xi, n);
    let len2 = lanes::norm2(&xi);
    let proj = lanes::axpy(&xi, -xi_n, n);
    let proj2 = lanes::norm2(&proj);
    let turned = lanes::select3(
        proj2.simd_gt(lanes::splat(1e-12) * len2),
        lanes::scale(&proj, (len2 / proj2).sqrt()),
        lanes::ZERO3,
    );
    let xi = lanes::select3(xi_n.simd_ne(lanes::ZERO), turned, xi);
    let xi = lanes::axpy(&xi, lanes::splat(input.dt), &input.v_t);
    let ct = damping.coefficient_lanes(p, st, input.m_eff);
    let trial = lanes::add(&lanes::scale(&xi, -st), &lanes::scale(&input.v_t, -ct));
    let trial2 = lanes::norm2(&trial);
    let f_limit = input.f_limit;
    let slide = trial2.simd_gt(f_limit * f_limit);
    let capped = lanes::scale(&trial, f_limit / trial2.sqrt());
    let xi_slide = lanes::select3(
        st.simd_gt(lanes::ZERO),
        lanes::scale(&capped, lanes::splat(-1.0) / st),
        lanes::ZERO3,
    );
    let xi_stick = lanes::select3(st.simd_le(lanes::ZERO), lanes::ZERO3, xi);
    let xi = lanes::select3(slide, xi_slide, xi_stick);
    for (c, x) in xi.into_iter().enumerate() {
        lanes::set_slot(history, stride, base, XI_X + c, x);
    }
    lanes::select3(slide, capped, trial)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::damping::Restitution;
    use crate::normal::Hertz;
    use approx::assert_relative_eq;
    use feedtwin_contact_sdk::parts::NormalPart;
    use feedtwin_contact_sdk::{Interaction, MaterialTable, Species};

    /// Glass–glass (docs/VERIFICATION.md materials), e = 1 so ct = 0, μs = 0.3.
    fn glass() -> PairConstants {
        let s = Species::glass();
        let i = Interaction {
            restitution: 1.0,
            sliding_friction: 0.3,
            ..Interaction::default()
        };
        MaterialTable::single(s, i).unwrap().pair_constants()[0]
    }

    fn input(v_t: Vec3, f_limit: f64) -> TangentialInput {
        TangentialInput {
            normal: [0.0, 0.0, 1.0],
            v_t,
            m_eff: 5e-3,
            f_limit,
            dt: 1e-7,
        }
    }

    #[test]
    fn stick_is_the_spring_force() {
        // Small displacement from empty history, e = 1 (ct = 0): Ft = −St v_t dt with
        // St = 8 G* √(R* δ) (seed Eq. 13); 1e-12 relative.
        let p = glass();
        let ns = Hertz.evaluate(&p, 1e-5, 5e-3, &mut []);
        let st = 8.0 * p.g_star * (5e-3f64 * 1e-5).sqrt();
        let mut h = [0.0; 3];
        let v = [0.02, -0.01, 0.0];
        let ft = Mindlin.force(&Restitution, &p, &ns, &input(v, 1e9), &mut h);
        for c in 0..3 {
            assert_relative_eq!(ft[c], -st * v[c] * 1e-7, max_relative = 1e-12);
            assert_relative_eq!(h[c], v[c] * 1e-7, max_relative = 1e-12);
        }
    }

    #[test]
    fn slip_is_capped_at_exactly_mu_fn() {
        // Large displacement: |Ft| = f_limit = μs Fn (seed Eq. 14) to 1e-14 relative, along
        // −v_t, and the spring holds ξ = −Ft/St.
        let p = glass();
        let ns = Hertz.evaluate(&p, 1e-5, 5e-3, &mut []);
        let f_limit = p.mu_s * ns.f_repulsive;
        let st = 8.0 * p.g_star * ns.contact_radius;
        let mut h = [0.0; 3];
        let v = [100.0, 0.0, 0.0];
        let ft = Mindlin.force(&Restitution, &p, &ns, &input(v, f_limit), &mut h);
        assert_relative_eq!(vec3::norm(ft), 0.3 * ns.f_elastic, max_relative = 1e-14);
        assert!(ft[0] < 0.0 && ft[1] == 0.0 && ft[2] == 0.0);
        assert_relative_eq!(h[0], -ft[0] / st, max_relative = 1e-14);
    }

    #[test]
    fn history_rotation_keeps_magnitude_and_is_tangent() {
        // ξ stored in the old tangent plane, normal turned by 30°: after the step (v_t = 0) ξ
        // is ⟂ n (to 1e-15 of |ξ|) and |ξ| unchanged (1e-14 relative).
        let p = glass();
        let ns = Hertz.evaluate(&p, 1e-5, 5e-3, &mut []);
        let mut h = [1e-7, 2e-7, 0.0];
        let len = vec3::norm(h);
        let th = 30f64.to_radians();
        let n = [th.sin(), 0.0, th.cos()];
        let mut inp = input([0.0; 3], 1e9);
        inp.normal = n;
        let ft = Mindlin.force(&Restitution, &p, &ns, &inp, &mut h);
        assert!(vec3::dot(h, n).abs() < 1e-15 * len);
        assert_relative_eq!(vec3::norm(h), len, max_relative = 1e-14);
        assert!(vec3::dot(ft, n).abs() < 1e-15 * vec3::norm(ft));
    }

    #[test]
    fn zero_stiffness_and_zero_limit_give_no_nan() {
        // St = 0 (a = 0) and f_limit = 0 (no normal force): finite zero force, empty spring.
        let p = glass();
        let v = [1.0, 0.0, 0.0];
        for (st, f_limit) in [(0.0, 1.0), (0.0, 0.0), (1e6, 0.0)] {
            let mut h = [1e-6, 0.0, 0.0];
            let ft = spring_with_history(&Restitution, &p, st, &input(v, f_limit), &mut h);
            assert_eq!(ft, [0.0; 3], "st {st}, f_limit {f_limit}");
            assert_eq!(h, [0.0; 3], "st {st}, f_limit {f_limit}");
        }
    }

    #[test]
    fn damping_adds_during_stick() {
        // e = 0.5: Ft = −St v_t dt − ct v_t with ct = −2√(5/6) β √(St m*) (seed Eq. 14);
        // 1e-12 relative.
        let mut p = glass();
        p.beta = feedtwin_contact_sdk::material::beta(0.5);
        let st = 1e6;
        let v = [0.0, 0.01, 0.0];
        let mut h = [0.0; 3];
        let ft = spring_with_history(&Restitution, &p, st, &input(v, 1e9), &mut h);
        let ct = -2.0 * (5.0f64 / 6.0).sqrt() * p.beta * (st * 5e-3f64).sqrt();
        assert_relative_eq!(ft[1], -st * 0.01 * 1e-7 - ct * 0.01, max_relative = 1e-12);
    }
}
