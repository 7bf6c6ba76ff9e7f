//! The single-particle benchmarks of Chung & Ooi (2011), Granular Matter 13:643-656, tests 1-8,
//! run through the engine with the Hertz–Mindlin law.
//!
//! Normal impacts (tests 1-3) against the closed-form Hertz impact (see [`super::hertz`]);
//! oblique impacts and spins (tests 4-8) against the rigid-body sliding limit: when the contact
//! slides throughout, the tangential impulse is μ times the normal impulse m(1+e)vn, so the
//! centre's tangential velocity changes by μ(1+e)vn and the spin by 5μ(1+e)vn/(2R); sliding
//! lasts to the end iff the initial contact-point slip is at least 3.5μ(1+e)vn.
//! A "rigid" wall is the sphere's material with E × 1000 (docs/VERIFICATION.md).
//!
//! Tolerances: 1 % for δmax, Fmax, tc and 0.5 % for the restitution (docs/VERIFICATION.md "Hertz
//! impact"); 2 % for the oblique tests (docs/VERIFICATION.md gives 2 % for test 4 and none for 5-8;
//! the same 2 % is used because the deviations from the rigid-body limit have the same origin
//! in all of them: the short stick phase while the Mindlin spring loads at the start of the
//! contact). The Coulomb limit acts on the repulsive elastic force alone (composed.rs): the
//! damping force integrates to zero over a contact, so in gross sliding the tangential impulse
//! is μ times the full normal impulse m(1+e)vn for every e, as the rigid-body limit assumes.
//! Where the finite deformation matters (test 5, polyethylene: δmax/R = 2.7 %) the expected
//! value accounts for the lever arm R − δ of the friction force ([`force_weighted_overlap`]),
//! and a second row compares with the rigid-body value at a tolerance widened by δmax/R.

use super::CheckRow;
use super::util::{self, ContactRecord, HertzImpact, follow_contact, hertz_impact};
use feedtwin_contact_sdk::vec3::Vec3;
use feedtwin_contact_sdk::{Interaction, Species};
use feedtwin_core::{Aabb, SphereSpec};
use std::f64::consts::FRAC_PI_2;

/// What a run leaves: the contact record and the final velocity and spin of the moving sphere.
struct Outcome {
    rec: ContactRecord,
    v: Vec3,
    omega: Vec3,
}

/// Steps per elastic contact duration: the peak is sampled within (π/500)²/8 ≈ 5e-6 relative.
const STEPS_PER_CONTACT: f64 = 500.0;

/// A sphere of `sp` (radius `r`) hitting the rigid plane z = 0 with velocity `v` (v[2] < 0) and
/// spin `omega`, with interaction `inter`.
fn on_plane(sp: &Species, inter: Interaction, r: f64, v: Vec3, omega: Vec3) -> Option<Outcome> {
    let wall = util::rigid(sp);
    let vn = -v[2];
    let m = util::sphere_mass(r, sp.density);
    let closed = hertz_impact(util::e_star(sp, &wall), r, m, vn);
    let dt = closed.tc / STEPS_PER_CONTACT;
    let table = util::table(vec![sp.clone(), wall], inter);
    let mut sim = util::build(
        table,
        "hertz_mindlin",
        Aabb::new([-20.0 * r, -20.0 * r, -r], [20.0 * r, 20.0 * r, 20.0 * r]),
        dt,
        [0.0; 3],
        0.4 * r,
    );
    util::add_floor(&mut sim, 1);
    let mut s = SphereSpec::at_rest([0.0, 0.0, r + 3.0 * vn * dt], r, sp.density, 0);
    s.velocity = v;
    s.omega = omega;
    let id = sim.add_sphere(&s).ok()?;
    let rec = follow_contact(&mut sim, 50_000, 2, util::floor_probe(id))?;
    let k = util::row(&sim, id);
    Some(Outcome {
        rec,
        v: sim.particles().v[k],
        omega: sim.particles().omega[k],
    })
}

/// Two spheres `a`, `b` of one table with law Hertz–Mindlin; returns the outcome for `a` and
/// the final velocity of `b`.
fn two_spheres(
    table: feedtwin_contact_sdk::MaterialTable,
    a: SphereSpec,
    b: SphereSpec,
    dt: f64,
    half_width: f64,
) -> Option<(Outcome, Vec3)> {
    let r = a.radius.min(b.radius);
    let mut sim = util::build(
        table,
        "hertz_mindlin",
        Aabb::new([-half_width; 3], [half_width; 3]),
        dt,
        [0.0; 3],
        0.4 * r,
    );
    let ia = sim.add_sphere(&a).ok()?;
    let ib = sim.add_sphere(&b).ok()?;
    let rec = follow_contact(&mut sim, 50_000, 2, util::pair_probe(ia, ib))?;
    let (ka, kb) = (util::row(&sim, ia), util::row(&sim, ib));
    let st = sim.particles();
    Some((
        Outcome {
            rec,
            v: st.v[ka],
            omega: st.omega[ka],
        },
        st.v[kb],
    ))
}

/// Largest |F − 4/3 E*√R* δ^{3/2}| / Fmax over the samples in contact: 0 when loading and
/// unloading follow the same Hertz curve.
fn curve_error(rec: &ContactRecord, e_star: f64, r_eff: f64) -> f64 {
    rec.delta
        .iter()
        .zip(&rec.force)
        .filter(|(d, _)| **d > 0.0)
        .map(|(d, f)| (f - util::hertz_force(e_star, r_eff, *d)).abs() / rec.f_max)
        .fold(0.0, f64::max)
}

/// Test 1: two equal spheres R = 0.01 m at ±10 m/s, e = 1 (glass, limestone).
pub fn test1() -> Vec<CheckRow> {
    const C: &str = "chung-ooi-1";
    let mut rows = Vec::new();
    for name in ["glass", "limestone"] {
        let sp = util::material(name);
        let (r, v) = (0.01, 10.0);
        let m = util::sphere_mass(r, sp.density);
        let es = util::e_star(&sp, &sp);
        // Closed form (cross-check, docs/VERIFICATION.md: glass 2.741e-4 m, 10.70 kN, 4.034e-5 s;
        // limestone 3.683e-4 m, 7.108 kN, 5.420e-5 s).
        let closed = hertz_impact(es, 0.5 * r, 0.5 * m, 2.0 * v);
        let dt = closed.tc / STEPS_PER_CONTACT;
        let gap = 6.0 * v * dt;
        let mut a = SphereSpec::at_rest([-r - 0.5 * gap, 0.0, 0.0], r, sp.density, 0);
        a.velocity = [v, 0.0, 0.0];
        let mut b = SphereSpec::at_rest([r + 0.5 * gap, 0.0, 0.0], r, sp.density, 0);
        b.velocity = [-v, 0.0, 0.0];
        let table = util::table(vec![sp.clone()], util::interaction(1.0, 0.0, 0.0));
        let Some((out, vb)) = two_spheres(table, a, b, dt, 0.1) else {
            rows.extend(incomplete(C, name));
            continue;
        };
        rows.extend(elastic_impact_rows(
            C,
            name,
            &closed,
            &out.rec,
            (vb[0] - out.v[0]) / (2.0 * v),
        ));
        // Same curve on loading and unloading: the force at every sample is Hertz at that
        // sample's overlap (1e-6 of Fmax: rounding of the overlap from positions only).
        rows.push(CheckRow::abs(
            C,
            &format!("{name} max |F−Hertz(δ)|/Fmax"),
            0.0,
            curve_error(&out.rec, es, 0.5 * r),
            1e-6,
        ));
    }
    rows
}

/// The rows of a run of `name` that did not complete.
fn incomplete(check: &str, name: &str) -> Vec<CheckRow> {
    util::failed_rows(check, &format!("{name} run did not complete"))
}

/// The rows of an elastic (e = 1) impact: the closed-form Hertz rows, and the rebound over
/// the impact speed against 1 (0.5 %, the restitution tolerance).
fn elastic_impact_rows(
    check: &str,
    name: &str,
    closed: &HertzImpact,
    rec: &ContactRecord,
    rebound_ratio: f64,
) -> Vec<CheckRow> {
    let mut rows = Vec::from(util::impact_rows(check, name, closed, rec));
    rows.push(CheckRow::rel(
        check,
        &format!("{name} rebound/impact speed"),
        1.0,
        rebound_ratio,
        0.005,
    ));
    rows
}

/// Test 2: a sphere R = 0.10 m on a rigid plane at 0.2 m/s, e = 1 (Al and Mg alloy).
pub fn test2() -> Vec<CheckRow> {
    const C: &str = "chung-ooi-2";
    let mut rows = Vec::new();
    for name in ["al-alloy", "mg-alloy"] {
        let sp = util::material(name);
        let (r, v) = (0.1, 0.2);
        let m = util::sphere_mass(r, sp.density);
        // Cross-check: Al 4.931e-5 m, 11.47 kN, 7.257e-4 s; Mg 5.212e-5 m, 7.233 kN, 7.671e-4 s.
        let closed = hertz_impact(util::e_star(&sp, &util::rigid(&sp)), r, m, v);
        let run = on_plane(
            &sp,
            util::interaction(1.0, 0.0, 0.0),
            r,
            [0.0, 0.0, -v],
            [0.0; 3],
        );
        rows.extend(match run {
            Some(out) => elastic_impact_rows(C, name, &closed, &out.rec, out.v[2] / v),
            None => incomplete(C, name),
        });
    }
    rows
}

/// Test 3: Al oxide R = 2.5 mm on a rigid plane at 3.9 m/s, e = 0.2 … 1.0.
pub fn test3() -> Vec<CheckRow> {
    const C: &str = "chung-ooi-3";
    let sp = util::material("al-oxide");
    let (r, v) = (2.5e-3, 3.9);
    let m = util::sphere_mass(r, sp.density);
    // Cross-check: 8.089e-6 m, 615.4 N, 6.105e-6 s.
    let closed = hertz_impact(util::e_star(&sp, &util::rigid(&sp)), r, m, v);
    let mut rows = Vec::new();
    for e in [0.2, 0.4, 0.6, 0.8, 1.0] {
        let Some(out) = on_plane(
            &sp,
            util::interaction(e, 0.0, 0.0),
            r,
            [0.0, 0.0, -v],
            [0.0; 3],
        ) else {
            rows.extend(incomplete(C, &format!("e={e}")));
            continue;
        };
        rows.push(CheckRow::rel(
            C,
            &format!("e={e} rebound e"),
            e,
            out.v[2] / v,
            0.005,
        ));
        if e == 1.0 {
            rows.extend(util::impact_rows(C, "e=1", &closed, &out.rec));
        }
    }
    rows
}

/// Test 4: Al oxide R = 2.5 mm at 3.9 m/s and incidence θ (from the normal), μ = 0.092,
/// e = 0.98, in the gross-sliding regime tanθ ≥ 3.5μ(1+e) (θ ≥ 32.5°).
pub fn test4() -> Vec<CheckRow> {
    const C: &str = "chung-ooi-4";
    let sp = util::material("al-oxide");
    let (r, speed, mu, e) = (2.5e-3, 3.9, 0.092, 0.98);
    let mut rows = Vec::new();
    // Cross-check (docs/VERIFICATION.md): 45°: 0.8178, 502.3 rad/s; 60°: 0.8948, 355.2; 80°: 0.9679, 123.4.
    for deg in [45.0f64, 60.0, 80.0] {
        let th = deg.to_radians();
        let (vt, vn) = (speed * th.sin(), speed * th.cos());
        debug_assert!(
            th.tan() >= 3.5 * mu * (1.0 + e),
            "sample in the sliding regime"
        );
        let Some(out) = on_plane(
            &sp,
            util::interaction(e, mu, 0.0),
            r,
            [vt, 0.0, -vn],
            [0.0; 3],
        ) else {
            rows.extend(incomplete(C, &format!("{deg}°")));
            continue;
        };
        let et = 1.0 - mu * (1.0 + e) / th.tan();
        let w = 5.0 * mu * (1.0 + e) * vn / (2.0 * r);
        rows.push(CheckRow::rel(
            C,
            &format!("{deg}° e_t = vt'/vt"),
            et,
            out.v[0] / vt,
            0.02,
        ));
        rows.push(CheckRow::rel(
            C,
            &format!("{deg}° ω' (rad/s)"),
            w,
            out.omega[1],
            0.02,
        ));
    }
    rows
}

/// ⟨δ⟩_F/δmax over an undamped Hertz impact: the force-weighted mean overlap
/// ∫δ Fn dt / ∫Fn dt in units of δmax.
///
/// With Fn ∝ δ^{3/2}, energy conservation v(δ) = vn √(1 − x^{5/2}) (x = δ/δmax) and dt = dδ/v
/// on the way in and out, the ratio is ∫x^{5/2}(1 − x^{5/2})^{−1/2}dx / ∫x^{3/2}(1 − x^{5/2})^{−1/2}dx;
/// the substitutions x^{5/2} = 1 − s², s = sin φ turn it into ∫₀^{π/2} cos^{9/5}φ dφ (the
/// denominator is 4/5 exactly, and the numerator (4/5)∫₀¹(1 − s²)^{2/5} ds), a smooth integrand
/// integrated here by Simpson's rule with 2000 intervals (error ≪ 1e-9). Closed form:
/// (√π/2) Γ(7/5)/Γ(19/10) = 0.817576.
pub fn force_weighted_overlap() -> f64 {
    let n = 2000;
    let h = FRAC_PI_2 / n as f64;
    let f = |k: usize| (k as f64 * h).cos().max(0.0).powf(1.8);
    let inner: f64 = (1..n)
        .map(|k| if k % 2 == 1 { 4.0 * f(k) } else { 2.0 * f(k) })
        .sum();
    h / 3.0 * (f(0) + inner + f(n))
}

/// Test 5: R = 1e-5 m, vn = 5 m/s, normalised incidence ψ = vt/(μ vn) ≥ 7 (sliding), e = 1,
/// μ = 0.3 (steel, polyethylene): normalised recoil Ψ2 = v_c'/(μ vn) = ψ − 7 with v_c' the
/// rebound contact-point velocity, and Rω'/(μ vn) = 5, in the rigid-body limit.
///
/// Finite deformation: the law's lever arm is the distance from the centre to the contact point
/// on the wall, R − δ(t), so the spin gain is the friction impulse μ∫Fn dt = 2μ m vn times the
/// force-weighted arm: Rω'/(μ vn) = 5 ⟨(R − δ)/R⟩_F = 5 (1 − 0.8176 δmax/R)
/// ([`force_weighted_overlap`], δmax of the closed-form elastic impact), and
/// Ψ2 = ψ − 2 − Rω'/(μ vn) (the centre loses 2μ vn either way; after the contact the contact point
/// is back at R). Polyethylene at 5 m/s reaches δmax/R = 2.7 % (5 · 0.8176 · 0.027 = 0.109 below
/// 5), steel 0.65 %. The rows with the finite-deformation value use 0.1 %: what is left is the
/// time step (tc/500) and the stick phase at the onset of the contact, which at ψ ≥ 9 does not
/// show (the row Jt/(μJn), at the 2 % of the oblique tests, is 1 to rounding). The rigid-body
/// rows take the 2 % plus the bound of the finite-deformation deviation, δmax/R relative on
/// Rω' (since ⟨δ⟩_F ≤ δmax) and 5 δmax/R absolute on Ψ2, i.e. 5 (δmax/R)/(ψ − 7) relative.
pub fn test5() -> Vec<CheckRow> {
    const C: &str = "chung-ooi-5";
    let (r, vn, mu) = (1e-5, 5.0, 0.3);
    let mut rows = Vec::new();
    let mean_delta = force_weighted_overlap();
    for name in ["steel", "polyethylene"] {
        let sp = util::material(name);
        let m = util::sphere_mass(r, sp.density);
        let d_max = hertz_impact(util::e_star(&sp, &util::rigid(&sp)), r, m, vn).delta_max / r;
        let spin = 5.0 * (1.0 - mean_delta * d_max);
        // ψ from 9 up: clear of the onset at 7, where the stick phase matters most.
        for psi in [9.0f64, 11.0, 14.0] {
            let vt = psi * mu * vn;
            let Some(out) = on_plane(
                &sp,
                util::interaction(1.0, mu, 0.0),
                r,
                [vt, 0.0, -vn],
                [0.0; 3],
            ) else {
                rows.extend(incomplete(C, &format!("{name} ψ={psi}")));
                continue;
            };
            // Contact point at −R ẑ: v_c = v_x + (ω × (−R ẑ))_x = v_x − R ω_y.
            let vc = out.v[0] - r * out.omega[1];
            let psi2 = vc / (mu * vn);
            let w = r * out.omega[1] / (mu * vn);
            // Diagnostic: the tangential impulse over μ times the normal impulse (1 in the
            // sliding limit); it separates an impulse error from a lever-arm error in ω'.
            rows.push(CheckRow::rel(
                C,
                &format!("{name} ψ={psi} Jt/(μJn)"),
                1.0,
                (vt - out.v[0]) / (mu * (out.v[2] + vn)),
                0.02,
            ));
            rows.push(CheckRow::rel(
                C,
                &format!("{name} ψ={psi} Ψ2 = ψ−2−5⟨1−δ/R⟩F"),
                psi - 2.0 - spin,
                psi2,
                1e-3,
            ));
            rows.push(CheckRow::rel(
                C,
                &format!("{name} ψ={psi} Ψ2 rigid ψ−7"),
                psi - 7.0,
                psi2,
                0.02 + 5.0 * d_max / (psi - 7.0),
            ));
            rows.push(CheckRow::rel(
                C,
                &format!("{name} ψ={psi} Rω'/(μvn) = 5⟨1−δ/R⟩F"),
                spin,
                w,
                1e-3,
            ));
            rows.push(CheckRow::rel(
                C,
                &format!("{name} ψ={psi} Rω'/(μvn) rigid 5"),
                5.0,
                w,
                0.02 + d_max,
            ));
        }
    }
    rows
}

/// β = −v_c'/v_c, the ratio of the contact-point slip after and before, for a sphere with
/// radius `r` whose contact point is at −R ẑ.
fn slip_ratio(r: f64, v0: Vec3, w0: Vec3, v: Vec3, w: Vec3) -> f64 {
    -(v[0] - r * w[1]) / (v0[0] - r * w0[1])
}

/// Test 6: sphere R = 0.1 m on a rigid plane, vn = 0.2 m/s, spin ω0 (Al alloy, nylon; e 0.5,
/// μ 0.4); sliding for Rω0 ≥ 3.5μ(1+e)vn (ω0 ≥ 4.2 rad/s), where β = 3.5μ(1+e)vn/(Rω0) − 1.
///
/// With e = 0.5 the unclipped normal force (docs/VERIFICATION.md conventions) turns attractive near
/// the end of the contact; the Coulomb limit acts on the repulsive elastic force only (no
/// damping part, composed.rs), whose impulse equals the total normal impulse m(1+e)vn because
/// the damping impulse integrates to zero over the contact, so Jt = μJn exactly in gross sliding
/// and the rows pass (as do tests 7 and 8). The earlier basis, the damped force clipped at zero,
/// gave Jt = μ∫max(Fn, 0)dt = 1.0335 μJn (3.4 % high); the row Jt/(μJn) shows the ratio directly.
pub fn test6() -> Vec<CheckRow> {
    const C: &str = "chung-ooi-6";
    let (r, vn, e, mu) = (0.1, 0.2, 0.5, 0.4);
    let mut rows = Vec::new();
    for name in ["al-alloy", "nylon"] {
        let sp = util::material(name);
        for w0 in [6.0f64, 10.0, 21.0] {
            let (v0, om0) = ([0.0, 0.0, -vn], [0.0, w0, 0.0]);
            let Some(out) = on_plane(&sp, util::interaction(e, mu, 0.0), r, v0, om0) else {
                rows.extend(incomplete(C, &format!("{name} ω0={w0}")));
                continue;
            };
            let expected = 3.5 * mu * (1.0 + e) * vn / (r * w0) - 1.0;
            // Diagnostic: tangential over μ times normal impulse, 1 in the sliding limit.
            rows.push(CheckRow::rel(
                C,
                &format!("{name} ω0={w0} Jt/(μJn)"),
                1.0,
                out.v[0] / (mu * (out.v[2] + vn)),
                0.02,
            ));
            rows.push(CheckRow::rel(
                C,
                &format!("{name} ω0={w0} β"),
                expected,
                slip_ratio(r, v0, om0, out.v, out.omega),
                0.02,
            ));
        }
    }
    rows
}

/// Test 7: two equal spheres R = 0.1 m at ±0.2 m/s (Al alloy, copper; e 0.5, μ 0.4), both with
/// spin ω about z. NOTE: "equal and opposite spin" (docs/VERIFICATION.md) is read as spins that move
/// the two contact surfaces in opposite directions, i.e. the same angular velocity vector; with
/// opposite vectors the surfaces roll on each other without slip and nothing happens. The
/// relative slip is 2Rω, sliding lasts iff Rω ≥ 3.5μ(1+e)v, and then (rigid-body limit, sphere
/// a at −x): v_y' = −μ(1+e)v and ω' = ω − 5μ(1+e)v/(2R).
pub fn test7() -> Vec<CheckRow> {
    const C: &str = "chung-ooi-7";
    let (r, v, e, mu) = (0.1, 0.2, 0.5, 0.4);
    let mut rows = Vec::new();
    for name in ["al-alloy", "copper"] {
        let sp = util::material(name);
        let m = util::sphere_mass(r, sp.density);
        let closed = hertz_impact(util::e_star(&sp, &sp), 0.5 * r, 0.5 * m, 2.0 * v);
        let dt = closed.tc / STEPS_PER_CONTACT;
        for w in [6.0f64, 10.0, 21.0] {
            let gap = 6.0 * v * dt;
            let mut a = SphereSpec::at_rest([-r - 0.5 * gap, 0.0, 0.0], r, sp.density, 0);
            a.velocity = [v, 0.0, 0.0];
            a.omega = [0.0, 0.0, w];
            let mut b = SphereSpec::at_rest([r + 0.5 * gap, 0.0, 0.0], r, sp.density, 0);
            b.velocity = [-v, 0.0, 0.0];
            b.omega = [0.0, 0.0, w];
            let table = util::table(vec![sp.clone()], util::interaction(e, mu, 0.0));
            let Some((out, _)) = two_spheres(table, a, b, dt, 1.0) else {
                rows.extend(incomplete(C, &format!("{name} ω={w}")));
                continue;
            };
            let w_exp = w - 2.5 * mu * (1.0 + e) * v / r;
            let vy_exp = -mu * (1.0 + e) * v;
            rows.push(CheckRow::rel(
                C,
                &format!("{name} ω={w} ω' (rad/s)"),
                w_exp,
                out.omega[2],
                0.02,
            ));
            rows.push(CheckRow::rel(
                C,
                &format!("{name} ω={w} vt' (m/s)"),
                vy_exp,
                out.v[1],
                0.02,
            ));
        }
    }
    rows
}

/// Test 8: sphere R1 = 0.1 m falling at 0.2 m/s with spin ω0 on a fixed sphere R2 = 0.5 m of
/// the same material (Al alloy, nylon; e 0.5, μ 0.4 as in tests 6-7): β_sl = 3.5μ(1+e)vn/(R1ω0)
/// − 1 in the sliding regime. The fixed sphere is given 10⁹ times the density (m1/m2 ≈ 8e-12,
/// so it neither moves nor turns measurably).
pub fn test8() -> Vec<CheckRow> {
    const C: &str = "chung-ooi-8";
    let (r1, r2, vn, e, mu) = (0.1, 0.5, 0.2, 0.5, 0.4);
    let mut rows = Vec::new();
    for name in ["al-alloy", "nylon"] {
        let sp = util::material(name);
        let m = util::sphere_mass(r1, sp.density);
        let closed = hertz_impact(util::e_star(&sp, &sp), r1 * r2 / (r1 + r2), m, vn);
        let dt = closed.tc / STEPS_PER_CONTACT;
        for w0 in [6.0f64, 10.0, 21.0] {
            let fixed = SphereSpec::at_rest([0.0; 3], r2, 1e9 * sp.density, 0);
            let mut a = SphereSpec::at_rest([0.0, 0.0, r1 + r2 + 3.0 * vn * dt], r1, sp.density, 0);
            a.velocity = [0.0, 0.0, -vn];
            a.omega = [0.0, w0, 0.0];
            let table = util::table(vec![sp.clone()], util::interaction(e, mu, 0.0));
            let Some((out, _)) = two_spheres(table, a, fixed, dt, 1.0) else {
                rows.extend(incomplete(C, &format!("{name} ω0={w0}")));
                continue;
            };
            let expected = 3.5 * mu * (1.0 + e) * vn / (r1 * w0) - 1.0;
            rows.push(CheckRow::rel(
                C,
                &format!("{name} ω0={w0} β_sl"),
                expected,
                slip_ratio(r1, a.velocity, a.omega, out.v, out.omega),
                0.02,
            ));
        }
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() / b.abs() < tol
    }

    #[test]
    fn force_weighted_overlap_matches_closed_form_and_time_integration() {
        // (√π/2) Γ(7/5)/Γ(19/10) = 0.817576440090196 (1e-9), and independently an RK4 run of the
        // undamped Hertz impact δ̈ = −δ^{3/2} (units m* = 4/3 E*√R* = vn = 1, h = 1e-4) with
        // ∫δ·δ^{3/2}dt / (δmax ∫δ^{3/2}dt) accumulated by the trapezoidal rule (1e-6).
        let q = force_weighted_overlap();
        assert!((q - 0.817_576_440_090_196).abs() < 1e-9, "{q}");
        let h = 1e-4;
        let acc = |x: f64| if x > 0.0 { -x.powf(1.5) } else { 0.0 };
        let (mut x, mut v, mut x_max) = (0.0f64, 1.0f64, 0.0f64);
        let (mut num, mut den) = (0.0, 0.0);
        loop {
            let (k1x, k1v) = (v, acc(x));
            let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x));
            let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x));
            let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x));
            let xn = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            let xc = xn.max(0.0);
            let (f0, f1) = (x.powf(1.5), xc.powf(1.5));
            num += 0.5 * h * (x * f0 + xc * f1);
            den += 0.5 * h * (f0 + f1);
            x_max = x_max.max(xc);
            x = xn;
            if x <= 0.0 {
                break;
            }
        }
        let q_t = num / (den * x_max);
        assert!((q_t - q).abs() < 1e-6, "{q_t} vs {q}");
    }

    #[test]
    fn closed_forms_reproduce_the_verification_tables() {
        // The formulas used as expected values against docs/VERIFICATION.md's numbers (given to 4
        // digits, and the rigid wall is E × 1000, not infinite: 0.2 %).
        let g = util::material("glass");
        let m = util::sphere_mass(0.01, g.density);
        let c = hertz_impact(util::e_star(&g, &g), 0.005, 0.5 * m, 20.0);
        assert!(
            close(c.delta_max, 2.741e-4, 2e-3)
                && close(c.f_max, 10.70e3, 2e-3)
                && close(c.tc, 4.034e-5, 2e-3)
        );
        let a = util::material("al-alloy");
        let m = util::sphere_mass(0.1, a.density);
        let c = hertz_impact(util::e_star(&a, &util::rigid(&a)), 0.1, m, 0.2);
        assert!(
            close(c.delta_max, 4.931e-5, 2e-3)
                && close(c.f_max, 11.47e3, 2e-3)
                && close(c.tc, 7.257e-4, 2e-3)
        );
        let o = util::material("al-oxide");
        let m = util::sphere_mass(2.5e-3, o.density);
        let c = hertz_impact(util::e_star(&o, &util::rigid(&o)), 2.5e-3, m, 3.9);
        assert!(
            close(c.delta_max, 8.089e-6, 2e-3)
                && close(c.f_max, 615.4, 2e-3)
                && close(c.tc, 6.105e-6, 2e-3)
        );
        // Test 4 at 45°: e_t 0.8178, ω' 502.3 rad/s.
        let vn = 3.9 * 45f64.to_radians().cos();
        assert!(close(1.0 - 0.092 * 1.98, 0.8178, 1e-3));
        assert!(close(5.0 * 0.092 * 1.98 * vn / (2.0 * 2.5e-3), 502.3, 1e-3));
    }
}
