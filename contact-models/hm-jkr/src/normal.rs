//! JKR adhesive elastic normal contact in the EDEM form (seed Eq. 6, 8, 9), with the contact
//! hysteresis: it forms on touching and breaks at the critical overlap δc < 0.
//!
//! F(a) = 4E*a³/(3R*) − 4√(πγE*) a^{3/2},  δ(a) = a²/R* − √(4πγa/E*),
//! a_c = [9πγR*²/(2E*) · (3/4 − 1/√2)]^{1/3},  δc = δ(a_c) = −C (R*γ²/E*²)^{1/3}
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | δ | normal overlap (negative: gap) | m |
//! | a | contact radius, on the stable branch (the larger root of δ(a)) | m |
//! | R* | effective radius | m |
//! | E* | effective Young's modulus | Pa |
//! | γ | surface energy per surface (work of adhesion 2γ) | J/m² |
//! | k | √(4πγ/E*) | √m |
//! | F | elastic + adhesive normal force, positive when repulsive | N |
//! | δc, a_c | cut-off overlap and the contact radius of Eq. 8 | m |
//! | C | [`DELTA_C_FACTOR`] = √(4πα) − α², α³ = 9π/2 (3/4 − 1/√2) | – |
//!
//! Characteristic forces (all multiples of πγR*; tested below):
//! - F at δ = 0 is −(8/3)πγR*;
//! - the minimum of F over the stable branch is −3πγR* (the classical JKR load-controlled
//!   pull-off −(3/2)πwR* with w = 2γ), reached at a³ = 9πγR*²/(4E*), where δ < 0;
//! - the seed's "pull-out force" −(3/2)πγR* (Eq. 9) is the force F(a_c) at the Eq. 8 contact
//!   radius a_c, i.e. the force associated with the cut-off δc. NOTE: a_c lies on the
//!   *unstable* branch (a_c³ = 0.606 γR*²/E* < a_t³ = (π/4) γR*²/E*, the turning point of δ(a));
//!   under displacement control the contact follows the stable branch down to δc, where the
//!   force just before the break is −1.8322πγR* (the stable root at δc is a = 1.0838 a_t),
//!   not −(3/2)πγR*. The turning point itself (δ_t = 1.00347 δc) gives −(5/3)πγR*.
//!
//! The stable root is found in closed form: with s = √a, δ(a) becomes the depressed quartic
//! s⁴ − kR* s − R*δ = 0, solved by Ferrari's method through the resolvent cubic
//! m³ + R*δ m − k²R*²/8 = 0 (one positive root, by Cardano in a cancellation-free form), then
//! s = [√(2m) + √(−2m + 2kR*/√(2m))]/2, polished by one Newton step.
//!
//! References: Johnson, Kendall & Roberts (1971), Proc. R. Soc. A 324:301-313; EDEM Theory
//! Reference Guide (Hertz-Mindlin with JKR cohesion); docs/VERIFICATION.md "JKR (EDEM form)".

use feedtwin_contact_sdk::PairConstants;
use feedtwin_contact_sdk::lanes::{self, LANES, Lanes};
use feedtwin_contact_sdk::parts::{NormalLanes, NormalPart, NormalState};
use feedtwin_hertz_mindlin::normal::hertz_contact_time;
use std::f64::consts::{FRAC_1_SQRT_2, PI};

/// History slot of the "contact formed" flag (1.0 once touched, 0.0 after the break).
pub const FORMED: usize = 0;

/// History slot of the last step's s = √a (m^½), the starting point of the Newton solve.
pub const SQRT_A: usize = 1;

/// a_c³ / (γR*²/E*) = 9π/2 · (3/4 − 1/√2) (seed Eq. 8).
pub const A_C_CUBE_FACTOR: f64 = 4.5 * PI * (0.75 - FRAC_1_SQRT_2);

/// C in δc = −C (R*γ²/E*²)^{1/3}: with α = A_C_CUBE_FACTOR^{1/3}, C = √(4πα) − α² (δ(a_c) of
/// seed Eq. 6 with Eq. 8); checked against the direct formula in the tests.
pub const DELTA_C_FACTOR: f64 = 2.544_925_779_418_466;

/// C³, so the cut-off test δ > δc becomes δ³ > −C³ R* γ²/E*² without a cube root.
const DELTA_C_FACTOR_CUBE: f64 = DELTA_C_FACTOR * DELTA_C_FACTOR * DELTA_C_FACTOR;

/// JKR normal force with hysteresis (EDEM form); two history slots, [`FORMED`] and [`SQRT_A`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Jkr;

/// The cut-off overlap δc = −C (R*γ²/E*²)^{1/3} (m, ≤ 0; 0 when γ = 0).
#[inline]
pub fn critical_overlap(e_star: f64, gamma: f64, r_eff: f64) -> f64 {
    let g = gamma / e_star;
    -DELTA_C_FACTOR * (r_eff * g * g).cbrt()
}

/// The contact radius a (m) on the stable branch for overlap `delta` (m), i.e. the larger root
/// of δ = a²/R* − √(4πγa/E*). Valid for δ above the turning point δ_t (in particular for every
/// δ > δc); equals √(R*δ) when γ = 0 (0 for δ ≤ 0 then).
#[inline]
pub fn contact_radius(e_star: f64, gamma: f64, r_eff: f64, delta: f64) -> f64 {
    let s = sqrt_contact_radius(r_eff, 4.0 * PI * gamma / e_star, delta);
    s * s
}

/// s = √a for k² = 4πγ/E* (m): Ferrari's solution of s⁴ − kR* s − R*δ = 0, larger root.
#[inline]
fn sqrt_contact_radius(r_eff: f64, k2: f64, delta: f64) -> f64 {
    let p = r_eff * delta;
    if k2 <= 0.0 {
        // γ = 0: the quartic is s⁴ = R*δ, i.e. Hertz; also keeps 0/0 out of the cubic below.
        return p.max(0.0).sqrt().sqrt();
    }
    // Resolvent cubic m³ + P m − Q = 0, Q = k²R*²/8 > 0: exactly one positive root (f(0) < 0
    // and the local minimum of f lies right of 0). Cardano: m = u + v, u³ = Q/2 + √D,
    // v = −P/(3u), D = Q²/4 + P³/27 ≥ 0 for every δ above the turning point.
    let q = 0.125 * k2 * r_eff * r_eff;
    let p3 = p * (1.0 / 3.0);
    let d = (0.25 * q * q + p3 * p3 * p3).max(0.0);
    let u = (0.5 * q + d.sqrt()).cbrt();
    let v = -p3 / u;
    // u + v cancels catastrophically for large δ (u ≈ −v). Use u + v = (u³ + v³)/(u² − uv + v²)
    // = Q/den with den = u² + v² + P/3 (as uv = −P/3), which has no cancellation; den = Q/m is
    // then also the term the quartic step needs, so it costs no further division.
    let den = u * u + v * v + p3;
    let m = q / den;
    let w2 = 2.0 * m;
    // −2m + 2kR*/√(2m) = −2m + 4√(Q/m) = −2m + 4√den.
    let rad = (4.0 * den.sqrt() - w2).max(0.0);
    let s = 0.5 * (w2.sqrt() + rad.sqrt());
    // One Newton step on g(s) = s⁴ − kR* s − P: removes the rounding of the closed form near
    // the cut-off, where the two roots are close (g' = 4s³ − kR* > 0 on the stable branch).
    let kr = k2.sqrt() * r_eff;
    let s2 = s * s;
    let g = s2 * s2 - kr * s - p;
    let dg = 4.0 * s2 * s - kr;
    if dg > 0.0 { s - g / dg } else { s }
}

/// Whether a contact at overlap `delta` with "formed" flag `formed` does not interact: a gap
/// carries force only on a contact formed by touching, and only down to δc. The cubes are
/// compared (δ ≤ δc ⇔ δ³ ≤ δc³), which avoids a cube root per contact.
#[inline(always)]
fn broken(p: &PairConstants, delta: f64, r_eff: f64, formed: f64) -> bool {
    if delta < 0.0 {
        let g = p.gamma_over_e;
        let delta_c3 = -DELTA_C_FACTOR_CUBE * r_eff * g * g;
        formed == 0.0 || delta * delta * delta <= delta_c3
    } else {
        false
    }
}

/// The state of a contact at overlap `delta` with s = √a.
#[inline(always)]
fn state_at(p: &PairConstants, delta: f64, s: f64) -> NormalState {
    let k = p.jkr_k;
    let a = s * s;
    // a³/R* = a (δ + k s) from δ = a²/R* − k s: no division by R*.
    let f_repulsive = 4.0 / 3.0 * p.e_star * a * (delta + k * s);
    // 4√(πγE*) a^{3/2} = 2E* k s³.
    let f_adhesive = 2.0 * p.e_star * k * a * s;
    NormalState {
        active: true,
        f_elastic: f_repulsive - f_adhesive,
        f_repulsive,
        k_damping: 2.0 * p.e_star * a,
        contact_radius: a,
    }
}

/// s = √a from last step's value by Newton's method on g(s) = s⁴ − kR* s − R*δ, which converges
/// quadratically from a nearby root (the overlap changes little in one step); `None` when it
/// has no start or does not settle in three steps, then the closed form is used. Newton costs a
/// division per step against the closed form's cube root, four square roots and two divisions.
#[inline]
fn sqrt_contact_radius_from(s0: f64, kr: f64, p: f64) -> Option<f64> {
    if s0 <= 0.0 {
        return None;
    }
    let mut s = s0;
    for _ in 0..3 {
        let s2 = s * s;
        let g = s2 * s2 - kr * s - p;
        let dg = 4.0 * s2 * s - kr;
        if dg <= 0.0 {
            // Left of the turning point: not the stable branch.
            return None;
        }
        let ds = g / dg;
        s -= ds;
        // Quadratic convergence: the error left after this step is about
        // g''/(2g') ds² = 6s²/g' · ds², so stop once that is below round-off.
        if 6.0 * s2 * ds * ds <= 1e-15 * dg * s {
            return Some(s);
        }
    }
    None
}

impl NormalPart for Jkr {
    const HISTORY: usize = 2;

    /// max over pairs of |δc| at R* = `r_eff_max` (|δc| grows with R*).
    fn reach(&self, pairs: &[PairConstants], r_eff_max: f64) -> f64 {
        pairs
            .iter()
            .map(|p| -critical_overlap(p.e_star, p.gamma, r_eff_max))
            .fold(0.0, f64::max)
    }

    // NOTE: always inlined into the composed law's loop: left to itself the compiler kept it
    // a call, about a tenth of variant b's instructions on the sheared box.
    #[inline(always)]
    fn evaluate(
        &self,
        p: &PairConstants,
        delta: f64,
        r_eff: f64,
        state: &mut [f64],
    ) -> NormalState {
        if broken(p, delta, r_eff, state[FORMED]) {
            state[FORMED] = 0.0;
            state[SQRT_A] = 0.0;
            return NormalState::default();
        }
        state[FORMED] = if delta < 0.0 { state[FORMED] } else { 1.0 };
        // NOTE: k and k² come precomputed per pair, so the kernel does no division or
        // square root by material properties.
        let s = match sqrt_contact_radius_from(state[SQRT_A], p.jkr_k * r_eff, r_eff * delta) {
            Some(s) => s,
            None => sqrt_contact_radius(r_eff, p.jkr_k2, delta),
        };
        state[SQRT_A] = s;
        state_at(p, delta, s)
    }

    /// The scalar evaluation lane by lane, its Newton iterations side by side: a lane stops
    /// where the scalar loop returns (converged, or off the stable branch), and the lanes the
    /// loop leaves without a root take the closed form one by one, as the scalar code does.
    #[inline(always)]
    fn evaluate_lanes(
        &self,
        p: &[&PairConstants; LANES],
        delta: Lanes,
        r_eff: Lanes,
        h: &mut [f64],
        stride: usize,
        base: usize,
    ) -> NormalLanes {
        let formed = lanes::slot(h, stride, base, FORMED);
        let s0 = lanes::slot(h, stride, base, SQRT_A);
        // `broken`, lane by lane.
        let g = lanes::field(p, |q| q.gamma_over_e);
        let delta_c3 = lanes::splat(-DELTA_C_FACTOR_CUBE) * r_eff * g * g;
        let gap = delta.simd_lt(lanes::ZERO);
        let off = gap & (formed.simd_eq(lanes::ZERO) | (delta * delta * delta).simd_le(delta_c3));
        let k = lanes::field(p, |q| q.jkr_k);
        let kr = k * r_eff;
        let rd = r_eff * delta;
        // The loop of `sqrt_contact_radius_from`: `run` while it iterates, `found` once it
        // returns a root; a lane that returns `None` has neither.
        let mut s = s0;
        let mut run = !off & !s0.simd_le(lanes::ZERO);
        let mut found = lanes::ZERO;
        for _ in 0..3 {
            let s2 = s * s;
            let gs = s2 * s2 - kr * s - rd;
            let dg = lanes::splat(4.0) * s2 * s - kr;
            let step = run & !dg.simd_le(lanes::ZERO);
            let ds = gs / dg;
            let next = s - ds;
            let conv = (lanes::splat(6.0) * s2 * ds * ds).simd_le(lanes::splat(1e-15) * dg * next);
            s = lanes::select(step, next, s);
            found |= step & conv;
            run = step & !conv;
            if !run.any() {
                break;
            }
        }
        let closed = !off & !found;
        if closed.any() {
            let (mut sa, r, d) = (s.to_array(), r_eff.to_array(), delta.to_array());
            for l in 0..LANES {
                if lanes::on(closed, l) {
                    sa[l] = sqrt_contact_radius(r[l], p[l].jkr_k2, d[l]);
                }
            }
            s = Lanes::new(sa);
        }
        let on = !off;
        let e = lanes::field(p, |q| q.e_star);
        // `state_at`, lane by lane.
        let a = s * s;
        let f_repulsive = lanes::splat(4.0 / 3.0) * e * a * (delta + k * s);
        let f_adhesive = lanes::splat(2.0) * e * k * a * s;
        let z = lanes::ZERO;
        let flag = lanes::select(off, z, lanes::select(gap, formed, lanes::splat(1.0)));
        lanes::set_slot(h, stride, base, FORMED, flag);
        lanes::set_slot(h, stride, base, SQRT_A, lanes::select(on, s, z));
        NormalLanes {
            active: on,
            f_elastic: lanes::select(on, f_repulsive - f_adhesive, z),
            f_repulsive: lanes::select(on, f_repulsive, z),
            k_damping: lanes::select(on, lanes::splat(2.0) * e * a, z),
            contact_radius: lanes::select(on, a, z),
        }
    }

    /// The Hertz estimate: adhesion only lengthens the contact, so it is a safe lower bound
    /// for the time-step guard.
    fn contact_time(&self, p: &PairConstants, r_eff: f64, m_eff: f64, speed: f64) -> Option<f64> {
        hertz_contact_time(p.e_star, r_eff, m_eff, speed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use feedtwin_contact_sdk::{Interaction, MaterialTable, Species};
    use feedtwin_hertz_mindlin::normal::Hertz;

    const R_EFF: f64 = 5e-3;

    /// Glass–glass (docs/VERIFICATION.md materials, E* = 2.5e10 Pa) with surface energy γ.
    fn glass(gamma: f64) -> PairConstants {
        let s = Species::glass();
        let i = Interaction {
            surface_energy: gamma,
            ..Interaction::default()
        };
        MaterialTable::single(s, i).unwrap().pair_constants()[0]
    }

    /// δ(a) of seed Eq. 6.
    fn delta_of_a(p: &PairConstants, a: f64) -> f64 {
        a * a / R_EFF - (4.0 * PI * p.gamma * a / p.e_star).sqrt()
    }

    /// F(a) of seed Eq. 6.
    fn force_of_a(p: &PairConstants, a: f64) -> f64 {
        4.0 * p.e_star * a.powi(3) / (3.0 * R_EFF)
            - 4.0 * (PI * p.gamma * p.e_star).sqrt() * a.powf(1.5)
    }

    /// Evaluates a formed contact (flag set) at δ.
    fn formed(p: &PairConstants, delta: f64) -> NormalState {
        let mut h = [1.0, 0.0];
        Jkr.evaluate(p, delta, R_EFF, &mut h)
    }

    #[test]
    fn delta_c_factor_matches_eq_8() {
        // δc = δ(a_c) with a_c from seed Eq. 8 directly; 1e-12 relative.
        let p = glass(0.5);
        let a_c = (A_C_CUBE_FACTOR * p.gamma * R_EFF * R_EFF / p.e_star).cbrt();
        let direct = delta_of_a(&p, a_c);
        assert!(direct < 0.0);
        assert_relative_eq!(
            critical_overlap(p.e_star, p.gamma, R_EFF),
            direct,
            max_relative = 1e-12
        );
        // A_C_CUBE_FACTOR is the literal of Eq. 8.
        let lit: f64 = 9.0 * PI / 2.0 * (0.75 - 1.0 / 2f64.sqrt());
        assert_relative_eq!(A_C_CUBE_FACTOR, lit, max_relative = 1e-13);
    }

    #[test]
    fn contact_radius_inverts_delta_of_a_on_the_stable_branch() {
        // a(δ(a)) = a to 1e-10 relative, from just above the turning point a_t = (kR*/4)^{2/3}
        // (the boundary of the unstable branch) to 10⁴ a_t (δ ≈ 10⁸ |δc|). At a_t itself the
        // root is double and no method can beat √ε ≈ 1e-8, so the closest point is
        // a_t (1 + 1e-5), where rounding in δ(a) alone costs ~ 2e-11.
        for gamma in [1e-3, 0.5, 50.0] {
            let p = glass(gamma);
            let k = (4.0 * PI * gamma / p.e_star).sqrt();
            let a_t = (k * R_EFF / 4.0).powf(2.0 / 3.0);
            let mut a_values: Vec<f64> = (1..=5).map(|x| a_t * (1.0 + 10f64.powi(-x))).collect();
            a_values.extend((1..=80).map(|i| a_t * 10f64.powf(0.05 * i as f64)));
            for a in a_values {
                let got = contact_radius(p.e_star, gamma, R_EFF, delta_of_a(&p, a));
                assert_relative_eq!(got, a, max_relative = 1e-10);
            }
        }
    }

    #[test]
    fn force_at_touching_is_minus_eight_thirds_pi_gamma_r() {
        // docs/VERIFICATION.md "JKR": F(δ = 0) = −(8/3)πγR* (0.5 %; analytically exact).
        let p = glass(0.5);
        let s = formed(&p, 0.0);
        assert!(s.active);
        assert_relative_eq!(
            s.f_elastic,
            -8.0 / 3.0 * PI * 0.5 * R_EFF,
            max_relative = 5e-3
        );
    }

    #[test]
    fn stable_branch_minimum_is_minus_three_pi_gamma_r() {
        // docs/VERIFICATION.md "JKR": min over δc < δ ≤ 0 of F = −3πγR* (0.5 %), by a scan of
        // 10⁴ overlaps.
        let p = glass(0.5);
        let dc = critical_overlap(p.e_star, p.gamma, R_EFF);
        let n = 10_000;
        let f_min = (1..=n)
            .map(|i| formed(&p, dc * (1.0 - i as f64 / n as f64)).f_elastic)
            .fold(f64::INFINITY, f64::min);
        assert_relative_eq!(f_min, -3.0 * PI * 0.5 * R_EFF, max_relative = 5e-3);
    }

    #[test]
    fn pull_out_force_of_eq_9_is_the_force_at_a_c() {
        // Seed Eq. 9: −(3/2)πγR* is F(a_c), the force at the Eq. 8 contact radius (0.5 %;
        // analytically exact). a_c lies on the unstable branch, below the turning point a_t, so
        // the law — on the stable branch — carries −1.8322πγR* just above δc (0.5 %; the stable
        // root of δ(a) = δc, computed independently by bisection of Eq. 6 to 1e-3 π γ R*).
        let gamma = 0.5;
        let p = glass(gamma);
        let scale = PI * gamma * R_EFF;
        let a_c = (A_C_CUBE_FACTOR * gamma * R_EFF * R_EFF / p.e_star).cbrt();
        assert_relative_eq!(force_of_a(&p, a_c), -1.5 * scale, max_relative = 5e-3);
        let k = (4.0 * PI * gamma / p.e_star).sqrt();
        let a_t = (k * R_EFF / 4.0).powf(2.0 / 3.0);
        assert!(a_c < a_t);
        let dc = critical_overlap(p.e_star, gamma, R_EFF);
        let s = formed(&p, dc * (1.0 - 1e-9));
        assert!(s.active);
        let (mut lo, mut hi) = (a_t, 10.0 * a_t);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if delta_of_a(&p, mid) > dc {
                hi = mid
            } else {
                lo = mid
            }
        }
        assert_relative_eq!(s.f_elastic, force_of_a(&p, lo), max_relative = 1e-6);
        assert_relative_eq!(s.f_elastic, -1.8322 * scale, max_relative = 5e-3);
    }

    #[test]
    fn zero_force_beyond_the_cut_off_and_no_reforming_in_the_gap() {
        // Beyond δc the contact breaks (flag cleared, no force); back inside (δc, 0) it stays
        // broken until δ ≥ 0 again (docs/VERIFICATION.md conventions).
        let p = glass(0.5);
        let dc = critical_overlap(p.e_star, p.gamma, R_EFF);
        let mut h = [1.0, 0.0];
        assert!(Jkr.evaluate(&p, 0.5 * dc, R_EFF, &mut h).active);
        let s = Jkr.evaluate(&p, dc * (1.0 + 1e-9), R_EFF, &mut h);
        assert_eq!(s, NormalState::default());
        assert_eq!(h[FORMED], 0.0);
        assert!(!Jkr.evaluate(&p, 0.5 * dc, R_EFF, &mut h).active);
        assert!(Jkr.evaluate(&p, 0.0, R_EFF, &mut h).active);
        assert_eq!(h[FORMED], 1.0);
    }

    #[test]
    fn hysteresis_no_force_in_a_gap_before_forming() {
        // Approaching from a gap: no force before touching; after touching the same gap
        // attracts (F < 0, the stable-branch value).
        let p = glass(0.5);
        let dc = critical_overlap(p.e_star, p.gamma, R_EFF);
        let mut h = [0.0, 0.0];
        assert_eq!(
            Jkr.evaluate(&p, 0.3 * dc, R_EFF, &mut h),
            NormalState::default()
        );
        assert_eq!(h[FORMED], 0.0);
        assert!(Jkr.evaluate(&p, 1e-12, R_EFF, &mut h).active);
        let s = Jkr.evaluate(&p, 0.3 * dc, R_EFF, &mut h);
        assert!(s.active && s.f_elastic < 0.0);
        assert!(s.f_repulsive > 0.0);
        assert_relative_eq!(
            s.f_repulsive,
            4.0 * p.e_star * s.contact_radius.powi(3) / (3.0 * R_EFF),
            max_relative = 1e-12
        );
        assert_relative_eq!(
            s.k_damping,
            2.0 * p.e_star * s.contact_radius,
            max_relative = 1e-15
        );
    }

    #[test]
    fn without_surface_energy_it_is_hertz() {
        // γ = 0: force, stiffness and radius equal Hertz (seed Eq. 7) to 1e-12 relative, and
        // any gap breaks the contact (δc = 0).
        let p = glass(0.0);
        for i in 0..50 {
            let delta = 1e-9 * 1.4f64.powi(i);
            let j = formed(&p, delta);
            let h = Hertz.evaluate(&p, delta, R_EFF, &mut []);
            assert_relative_eq!(j.f_elastic, h.f_elastic, max_relative = 1e-12);
            assert_relative_eq!(j.f_repulsive, h.f_repulsive, max_relative = 1e-12);
            assert_relative_eq!(j.k_damping, h.k_damping, max_relative = 1e-12);
            assert_relative_eq!(j.contact_radius, h.contact_radius, max_relative = 1e-12);
        }
        assert!(!formed(&p, -1e-12).active);
        assert_eq!(Jkr.reach(&[p], 1.0), 0.0);
    }

    #[test]
    fn small_surface_energy_tends_to_hertz() {
        // γ → 0 continuously (the closed form, not the γ = 0 branch): at γ = 1e-9 J/m² and
        // δ = 1e-6 m the adhesive correction is ~1e-6 relative.
        let p = glass(1e-9);
        let j = formed(&p, 1e-6);
        let h = Hertz.evaluate(&p, 1e-6, R_EFF, &mut []);
        assert_relative_eq!(j.f_elastic, h.f_elastic, max_relative = 1e-5);
    }

    #[test]
    fn reach_is_the_largest_cut_off_gap() {
        // reach = max |δc| over the pairs at R* = r_eff_max; 1e-15 relative.
        let (p1, p2) = (glass(0.1), glass(2.0));
        let r = 0.02;
        assert_relative_eq!(
            Jkr.reach(&[p1, p2], r),
            -critical_overlap(p2.e_star, 2.0, r),
            max_relative = 1e-15
        );
    }

    /// The Newton solve from last step's √a gives the closed-form root to round-off (the
    /// closed form itself is checked against δ(a) above), for small and large steps in δ, and
    /// declines a start left of the turning point.
    #[test]
    fn warm_started_newton_matches_the_closed_form() {
        let (e_star, gamma, r) = (1.0e8, 0.05, 5.0e-4);
        let k2 = 4.0 * PI * gamma / e_star;
        let kr = k2.sqrt() * r;
        for &delta in &[-1.0e-7, 0.0, 1.0e-7, 1.0e-6, 1.0e-5] {
            let exact = sqrt_contact_radius(r, k2, delta);
            // Near the cut-off (δ = −1e-7 is 80 % of the way to δc here) g' is small and a
            // start 1e-3 off may need more than three steps; it then declines.
            let starts: &[f64] = if delta < 0.0 {
                &[1e-6, 1e-5, -1e-5]
            } else {
                &[1e-6, 1e-4, -1e-4, 1e-3]
            };
            for &rel in starts {
                let s = sqrt_contact_radius_from(exact * (1.0 + rel), kr, r * delta)
                    .unwrap_or_else(|| panic!("no convergence at δ {delta}, start {rel:+}"));
                assert!(
                    (s - exact).abs() <= 1e-14 * exact,
                    "δ {delta}, start {rel:+}: {s} vs {exact}"
                );
            }
            // From far away it may decline (then the closed form is used), but never returns
            // a wrong root.
            if let Some(s) = sqrt_contact_radius_from(exact * 1.2, kr, r * delta) {
                assert!((s - exact).abs() <= 1e-14 * exact);
            }
        }
        assert_eq!(sqrt_contact_radius_from(0.0, kr, 0.0), None);
        // s below the minimum of g (4s³ < kR*) is on the wrong side of the turning point.
        let s_bad = 0.5 * (kr / 4.0).cbrt();
        assert_eq!(sqrt_contact_radius_from(s_bad, kr, 0.0), None);
    }
}
