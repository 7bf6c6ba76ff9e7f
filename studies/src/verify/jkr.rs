//! JKR adhesion in the EDEM form (law `hm_jkr`): the force curve of the law, and a quasi-static
//! approach–pull-off cycle of two spheres driven through the engine.
//!
//! F(a) = 4E*a³/(3R*) − 4√(πγE*) a^{3/2}, δ(a) = a²/R* − √(4πγa/E*) (seed Eq. 6), cut-off at
//! δc = δ(a_c), a_c = [9πγR*²/(2E*) · (3/4 − 1/√2)]^{1/3} (Eq. 8). Expected values:
//! F(δ = 0) = −(8/3)πγR*; min over the stable branch −3πγR* (at a³ = 9πγR*²/(4E*)); zero force
//! beyond δc; γ = 0 gives Hertz; a cycle dissipates −∫_{δc}^{0} F dδ (the area between the
//! loading branch, F = 0 in the gap, and the unloading branch).
//!
//! The force at the break is not Eq. 9's −(3/2)πγR*: that is F(a_c) on the analytic curve,
//! but a_c lies on the unstable branch (below the turning point a_t = (kR*/4)^{2/3},
//! k = √(4πγ/E*)). Under displacement control the contact follows the stable branch down to
//! δc, where the force just before the break is F at the stable root of δ(a) = δc,
//! −1.832πγR*; that is what these checks expect (computed here by bisection of Eq. 6), as
//! contact-models/hm-jkr/src/normal.rs and docs/VERIFICATION.md document.

use super::CheckRow;
use super::util;
use feedtwin_contact_sdk::vec3::{self, Vec3};
use feedtwin_contact_sdk::{ContactBatch, ContactLaw, Interaction};
use feedtwin_core::{Aabb, SphereSpec};
use std::f64::consts::PI;

/// Sphere radius (m) of both spheres: R* = R/2.
const R: f64 = 1e-3;
/// Surface energy (J/m²).
const GAMMA: f64 = 0.1;

/// A cohesive-powder material (the benchmark material of docs/BENCH_CASE.md) with surface energy γ,
/// e = 1 so that the measured force is the elastic–adhesive curve alone (with damping the force
/// would carry −c v_n as well), and no friction (the motion is purely normal).
fn table(gamma: f64) -> feedtwin_contact_sdk::MaterialTable {
    util::table(
        vec![util::species("powder", 5.0e6, 0.3, 1500.0)],
        Interaction {
            restitution: 1.0,
            sliding_friction: 0.0,
            surface_energy: gamma,
            ..Interaction::default()
        },
    )
}

/// The analytic curve (Eq. 6, 8) of one pair, computed independently of the law.
struct Curve {
    e_star: f64,
    r_eff: f64,
    gamma: f64,
}

impl Curve {
    fn powder(gamma: f64) -> Self {
        let s = util::species("powder", 5.0e6, 0.3, 1500.0);
        Self {
            e_star: util::e_star(&s, &s),
            r_eff: 0.5 * R,
            gamma,
        }
    }
    fn k(&self) -> f64 {
        (4.0 * PI * self.gamma / self.e_star).sqrt()
    }
    fn force(&self, a: f64) -> f64 {
        4.0 * self.e_star * a.powi(3) / (3.0 * self.r_eff)
            - 4.0 * (PI * self.gamma * self.e_star).sqrt() * a.powf(1.5)
    }
    fn delta(&self, a: f64) -> f64 {
        a * a / self.r_eff - self.k() * a.sqrt()
    }
    fn ddelta(&self, a: f64) -> f64 {
        2.0 * a / self.r_eff - 0.5 * self.k() / a.sqrt()
    }
    /// δc from a_c of Eq. 8.
    fn delta_c(&self) -> f64 {
        let a_c = (4.5 * PI * self.gamma * self.r_eff.powi(2) / self.e_star
            * (0.75 - std::f64::consts::FRAC_1_SQRT_2))
            .cbrt();
        self.delta(a_c)
    }
    /// The stable root of δ(a) = δ (above the turning point a_t) by bisection.
    fn stable_a(&self, delta: f64) -> f64 {
        let a_t = (self.k() * self.r_eff / 4.0).powf(2.0 / 3.0);
        let (mut lo, mut hi) = (a_t, a_t);
        while self.delta(hi) < delta {
            hi *= 2.0;
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if self.delta(mid) > delta {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        0.5 * (lo + hi)
    }
    /// −∫_{δc}^{0} F dδ = −∫ F(a) δ'(a) da from the stable root at δc to a(0) = (kR*)^{2/3},
    /// by composite Simpson with 4000 intervals (smooth integrand: δ' > 0 on the stable branch).
    fn cycle_loss(&self) -> f64 {
        let (a0, a1) = (
            self.stable_a(self.delta_c()),
            (self.k() * self.r_eff).powf(2.0 / 3.0),
        );
        let n = 4000;
        let h = (a1 - a0) / n as f64;
        let f = |a: f64| self.force(a) * self.ddelta(a);
        let mut s = f(a0) + f(a1);
        for i in 1..n {
            s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(a0 + i as f64 * h);
        }
        -s * h / 3.0
    }
}

/// One evaluation of `law` for a normal contact at rest with overlap δ (signed normal force,
/// kept); `history` carries the contact state between calls.
fn eval(law: &dyn ContactLaw, delta: f64, history: &mut [f64]) -> (f64, bool) {
    let m = util::sphere_mass(R, 1500.0);
    let batch = ContactBatch {
        delta: &[delta],
        normal: &[[0.0, 0.0, 1.0]],
        v_rel: &[[0.0; 3]],
        w_rel: &[[0.0; 3]],
        r_eff: &[0.5 * R],
        m_eff: &[0.5 * m],
        arm_i: &[R],
        arm_j: &[R],
        inv_inertia_i: &[1.0 / (0.4 * m * R * R)],
        inv_inertia_j: &[1.0 / (0.4 * m * R * R)],
        pair: &[0],
        dt: 1e-6,
    };
    let out = crate::plugins::OneContact::compute(law, &batch, history);
    (out.f_normal[0], out.keep[0] != 0)
}

/// The force curve of law `hm_jkr`, evaluated directly (0.5 % where docs/VERIFICATION.md gives it;
/// the other rows are exact up to rounding).
pub fn jkr_law() -> Vec<CheckRow> {
    const C: &str = "jkr-law";
    let t = table(GAMMA);
    let law = crate::laws::builtin("hm_jkr", &t).expect("hm_jkr");
    let cv = Curve::powder(GAMMA);
    let scale = PI * GAMMA * cv.r_eff;
    let dc = cv.delta_c();
    let mut h = vec![0.0; law.history_len()];
    let mut rows = Vec::new();
    // Approaching through the gap (never touched): no force.
    let (f_gap, keep_gap) = eval(&*law, 0.5 * dc, &mut h);
    rows.push(CheckRow::abs(
        C,
        "F in the gap before touching (N)",
        0.0,
        f_gap,
        0.0,
    ));
    rows.push(CheckRow::abs(
        C,
        "contact kept in the gap before touching",
        0.0,
        keep_gap as u8 as f64,
        0.0,
    ));
    // Touching: F(0) = −(8/3)πγR* (0.5 %).
    let (f0, _) = eval(&*law, 0.0, &mut h);
    rows.push(CheckRow::rel(
        C,
        "F(δ=0) (N)",
        -8.0 / 3.0 * scale,
        f0,
        0.005,
    ));
    // Unloading from δ = 0 down to just above δc, 2·10⁴ samples: the minimum is −3πγR* (0.5 %),
    // quadratic near the minimum, so the sampling costs far less than that.
    let n = 20_000;
    let mut f_min = f64::INFINITY;
    for i in 0..=n {
        let d = dc * (1.0 - 1e-9) * i as f64 / n as f64;
        f_min = f_min.min(eval(&*law, d, &mut h).0);
    }
    rows.push(CheckRow::rel(
        C,
        "min F on the stable branch (N)",
        -3.0 * scale,
        f_min,
        0.005,
    ));
    // Just above δc the force is the stable-branch value −1.832πγR* (not Eq. 9's −1.5πγR*).
    let (f_c, keep_c) = eval(&*law, dc * (1.0 - 1e-9), &mut h);
    let expected_c = cv.force(cv.stable_a(dc));
    debug_assert!((expected_c / scale + 1.8322).abs() < 1e-3);
    rows.push(CheckRow::rel(
        C,
        "F just above δc (N) [−1.832πγR*]",
        expected_c,
        f_c,
        0.005,
    ));
    rows.push(CheckRow::abs(
        C,
        "contact kept just above δc",
        1.0,
        keep_c as u8 as f64,
        0.0,
    ));
    // Beyond δc: broken, no force, and it stays broken back inside the gap.
    let (f_b, keep_b) = eval(&*law, dc * (1.0 + 1e-6), &mut h);
    rows.push(CheckRow::abs(C, "F just beyond δc (N)", 0.0, f_b, 0.0));
    rows.push(CheckRow::abs(
        C,
        "contact kept just beyond δc",
        0.0,
        keep_b as u8 as f64,
        0.0,
    ));
    let (f_back, _) = eval(&*law, 0.5 * dc, &mut h);
    rows.push(CheckRow::abs(
        C,
        "F back in the gap after the break (N)",
        0.0,
        f_back,
        0.0,
    ));
    // γ = 0: Hertz, 4/3 E*√R* δ^{3/2}, at 40 overlaps over six decades (1e-9 relative:
    // rounding of the closed-form root only).
    let t0 = table(0.0);
    let law0 = crate::laws::builtin("hm_jkr", &t0).expect("hm_jkr");
    let mut h0 = vec![0.0; law0.history_len()];
    let mut worst: f64 = 0.0;
    for i in 0..40 {
        let d = 1e-10 * 10f64.powf(6.0 * i as f64 / 39.0);
        let hz = util::hertz_force(cv.e_star, cv.r_eff, d);
        worst = worst.max((eval(&*law0, d, &mut h0).0 - hz).abs() / hz);
    }
    rows.push(CheckRow::abs(
        C,
        "γ=0: max |F−Hertz|/Hertz",
        0.0,
        worst,
        1e-9,
    ));
    rows
}

/// Sets the velocities so that the next step moves sphere `a` by exactly `va` dt and `b` by
/// `vb` dt: velocity Verlet first adds dt/2 · F/m to v, which is subtracted in advance.
fn drive(sim: &mut feedtwin_core::Simulation, ids: [u32; 2], vels: [Vec3; 2]) {
    let h = 0.5 * sim.dt();
    for (id, v) in ids.into_iter().zip(vels) {
        let k = util::row(sim, id);
        let st = sim.particles();
        let v = vec3::axpy(v, -h * st.inv_mass[k], st.force[k]);
        sim.set_velocity(id, v, [0.0; 3]);
    }
}

/// A quasi-static cycle of two spheres through the engine: from a gap of |δc|/2 in to
/// δ = 3|δc| and out to 1.5 δc, at 2·10⁻⁴ |δc| per step, position-controlled (see [`drive`]).
/// Tolerance 1 % (docs/VERIFICATION.md "quasi-static pull-off … within 1 %").
pub fn jkr_pull_off() -> Vec<CheckRow> {
    const C: &str = "jkr-pull-off";
    let cv = Curve::powder(GAMMA);
    let scale = PI * GAMMA * cv.r_eff;
    let dc = cv.delta_c();
    let dt = 1e-6;
    let step = 2e-4 * dc.abs();
    let u = step / dt;
    let mut sim = util::build(
        table(GAMMA),
        "hm_jkr",
        Aabb::new([-0.01; 3], [0.01; 3]),
        dt,
        [0.0; 3],
        0.4 * R,
    );
    let Ok(a) = sim.add_sphere(&SphereSpec::at_rest([0.0; 3], R, 1500.0, 0)) else {
        return util::failed_rows(C, "set-up failed");
    };
    let Ok(b) = sim.add_sphere(&SphereSpec::at_rest(
        [2.0 * R - 0.5 * dc, 0.0, 0.0],
        R,
        1500.0,
        0,
    )) else {
        return util::failed_rows(C, "set-up failed");
    };
    let probe = util::pair_probe(a, b);
    let n_in = ((3.0 * dc.abs() - 0.5 * dc.abs()) / step).round() as usize + 1;
    let n_out = ((3.0 * dc.abs() + 1.5 * dc.abs()) / step).round() as usize;
    let mut samples: Vec<(f64, f64, bool)> = Vec::with_capacity(n_in + n_out + 1);
    // NOTE: the force of the first sample comes from the priming step, so sample after steps.
    for i in 0..n_in + n_out {
        let dir = if i < n_in { -1.0 } else { 1.0 };
        drive(&mut sim, [a, b], [[0.0; 3], [dir * u, 0.0, 0.0]]);
        if sim.step().is_err() {
            return util::failed_rows(C, "step failed");
        }
        let (d, f) = probe(&sim);
        samples.push((d, f, i < n_in));
    }
    // The gap before touching: no force.
    let f_gap = samples
        .iter()
        .filter(|s| s.2 && s.0 < 0.0)
        .map(|s| s.1.abs())
        .fold(0.0, f64::max);
    let f_min = samples.iter().map(|s| s.1).fold(f64::INFINITY, f64::min);
    // The break: the last unloading sample with a force, and the first without.
    let last = samples.iter().rposition(|s| !s.2 && s.1 != 0.0);
    let Some(last) = last.filter(|&l| l + 1 < samples.len()) else {
        return util::failed_rows(C, "the contact did not break");
    };
    let (d_last, f_last) = (samples[last].0, samples[last].1);
    let d_break = 0.5 * (samples[last].0 + samples[last + 1].0);
    let f_after = samples[last + 1..]
        .iter()
        .map(|s| s.1.abs())
        .fold(0.0, f64::max);
    // Work of the driver over the cycle, ∮ F dδ by the trapezoid rule.
    let w: f64 = samples
        .windows(2)
        .map(|p| 0.5 * (p[0].1 + p[1].1) * (p[1].0 - p[0].0))
        .sum();
    vec![
        CheckRow::abs(C, "max |F| in the gap before touching (N)", 0.0, f_gap, 0.0),
        CheckRow::rel(C, "min F (N) [−3πγR*]", -3.0 * scale, f_min, 0.01),
        CheckRow::rel(
            C,
            "F before the break (N) [stable branch at δc]",
            cv.force(cv.stable_a(d_last)),
            f_last,
            0.01,
        ),
        CheckRow::rel(
            C,
            "F before the break (N) [−1.832πγR*]",
            cv.force(cv.stable_a(dc)),
            f_last,
            0.01,
        ),
        CheckRow::rel(C, "overlap at the break (m) [δc, Eq. 8]", dc, d_break, 0.01),
        CheckRow::abs(C, "max |F| after the break (N)", 0.0, f_after, 0.0),
        CheckRow::rel(C, "energy lost in the cycle (J)", cv.cycle_loss(), w, 0.01),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curve_constants() {
        // F(a(0)) = −(8/3)πγR*, F at the stable root of δc = −1.8322πγR*, F(a_c) = −1.5πγR*
        // (the Eq. 9 value), all to 1e-4.
        let cv = Curve::powder(GAMMA);
        let s = PI * GAMMA * cv.r_eff;
        let a0 = (cv.k() * cv.r_eff).powf(2.0 / 3.0);
        assert!((cv.force(a0) / s + 8.0 / 3.0).abs() < 1e-4);
        assert!((cv.force(cv.stable_a(cv.delta_c())) / s + 1.8322).abs() < 1e-4);
        let a_c = (4.5 * PI * GAMMA * cv.r_eff.powi(2) / cv.e_star * (0.75 - 0.5f64.sqrt())).cbrt();
        assert!((cv.force(a_c) / s + 1.5).abs() < 1e-4);
        assert!(cv.cycle_loss() > 0.0);
    }
}
