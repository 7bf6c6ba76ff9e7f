//! Hertz impact in closed form, run through the engine: a head-on collision of two unequal
//! steel spheres (R 5 mm and 8 mm, 1 m/s each, so R*, m* are not trivial) measured from the
//! trajectory.
//!
//! δmax = (15 m* v² / (16 E* √R*))^{2/5}, Fmax = 4/3 E* √R* δmax^{3/2},
//! tc = 2.868 (m*² / (R* E*² v))^{1/5} (Johnson 1985, §11.4); with the EDEM damping
//! (docs/VERIFICATION.md "Conventions") the restitution equals e and tc(e)/tc(1) is that of the
//! damped Hertz oscillator m* δ̈ = −4/3 E*√R* δ^{3/2} − 2√(5/6) β √(2E*√(R*δ) m*) δ̇, which in
//! the units m* = 4/3 E*√R* = v = 1 reads δ̈ = −δ^{3/2} − 2√(5/6)(−β)√1.5 δ^{1/4} δ̇ and is
//! integrated here independently (RK4), the docs/VERIFICATION.md table being the cross-check.

use super::CheckRow;
use super::util::{self, follow_contact, hertz_impact, pair_probe};
use feedtwin_contact_sdk::material::beta;
use feedtwin_contact_sdk::vec3;
use feedtwin_core::{Aabb, SphereSpec};

const CHECK: &str = "hertz-impact";

/// The damped tc(e)/tc(1) of docs/VERIFICATION.md ("Hertz impact"), the cross-check of
/// [`reference_ratio`]: (e, ratio).
const TABLE: [(f64, f64); 9] = [
    (0.1, 1.51),
    (0.2, 1.30),
    (0.3, 1.19),
    (0.4, 1.13),
    (0.5, 1.094),
    (0.6, 1.064),
    (0.7, 1.042),
    (0.8, 1.025),
    (0.9, 1.011),
];

/// Contact duration and restitution of the dimensionless damped Hertz oscillator (see the module
/// doc) by RK4 with h = 1e-4 (tc ≈ 3.2 in these units, so 3·10⁴ steps; the step error is far
/// below 1e-6, and the crossing is interpolated linearly).
pub fn reference_oscillator(e: f64) -> (f64, f64) {
    let c = -2.0 * (5.0f64 / 6.0).sqrt() * beta(e) * 1.5f64.sqrt();
    let acc = |x: f64, v: f64| {
        if x > 0.0 {
            -x.powf(1.5) - c * x.powf(0.25) * v
        } else {
            0.0
        }
    };
    let h = 1e-4;
    let (mut x, mut v, mut t) = (0.0f64, 1.0f64, 0.0f64);
    loop {
        let (k1x, k1v) = (v, acc(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
        let xn = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let vn = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if t > 0.0 && xn <= 0.0 {
            let f = x / (x - xn);
            return (t + f * h, -(v + f * (vn - v)));
        }
        (x, v, t) = (xn, vn, t + h);
    }
}

/// tc(e)/tc(1) of the damped Hertz oscillator.
pub fn reference_ratio(e: f64) -> f64 {
    reference_oscillator(e).0 / reference_oscillator(1.0).0
}

/// Runs one head-on impact with restitution `e`; returns (δmax, Fmax, tc, restitution).
fn impact(e: f64) -> Option<(f64, f64, f64, f64)> {
    let steel = util::material("steel");
    let rho = steel.density;
    let (ra, rb) = (0.005, 0.008);
    let (va, vb) = (1.0, -1.0);
    let m_eff = 1.0 / (1.0 / util::sphere_mass(ra, rho) + 1.0 / util::sphere_mass(rb, rho));
    let r_eff = ra * rb / (ra + rb);
    let closed = hertz_impact(util::e_star(&steel, &steel), r_eff, m_eff, va - vb);
    // dt = tc/500: the peak is sampled within (π/500)²/8 ≈ 5e-6 relative, far inside 1 %.
    let dt = closed.tc / 500.0;
    let gap = 3.0 * (va - vb) * dt;
    let table = util::table(vec![steel], util::interaction(e, 0.0, 0.0));
    let mut sim = util::build(
        table,
        "hertz_mindlin",
        Aabb::new([-0.05; 3], [0.05; 3]),
        dt,
        [0.0; 3],
        0.4 * ra,
    );
    let mut a = SphereSpec::at_rest([-ra - 0.5 * gap, 0.0, 0.0], ra, rho, 0);
    a.velocity = [va, 0.0, 0.0];
    let mut b = SphereSpec::at_rest([rb + 0.5 * gap, 0.0, 0.0], rb, rho, 0);
    b.velocity = [vb, 0.0, 0.0];
    let ia = sim.add_sphere(&a).ok()?;
    let ib = sim.add_sphere(&b).ok()?;
    let rec = follow_contact(&mut sim, 5000, 2, pair_probe(ia, ib))?;
    let st = sim.particles();
    let rel = vec3::sub(st.v[util::row(&sim, ib)], st.v[util::row(&sim, ia)]);
    Some((rec.delta_max, rec.f_max, rec.tc, rel[0] / (va - vb)))
}

/// The rows of the Hertz impact check.
pub fn hertz_impact_check() -> Vec<CheckRow> {
    let steel = util::material("steel");
    let (ra, rb) = (0.005f64, 0.008f64);
    let m_eff = 1.0
        / (1.0 / util::sphere_mass(ra, steel.density) + 1.0 / util::sphere_mass(rb, steel.density));
    let closed = hertz_impact(
        util::e_star(&steel, &steel),
        ra * rb / (ra + rb),
        m_eff,
        2.0,
    );
    let Some((d, f, tc1, e1)) = impact(1.0) else {
        return util::failed_rows(CHECK, "elastic impact did not complete");
    };
    // Tolerances: docs/VERIFICATION.md "Hertz impact" (1 % for δmax, Fmax, tc; 0.5 % for e).
    let mut rows = vec![
        CheckRow::rel(CHECK, "e=1 δmax (m)", closed.delta_max, d, 0.01),
        CheckRow::rel(CHECK, "e=1 Fmax (N)", closed.f_max, f, 0.01),
        CheckRow::rel(CHECK, "e=1 tc (s)", closed.tc, tc1, 0.01),
        CheckRow::rel(CHECK, "e=1 restitution", 1.0, e1, 0.005),
    ];
    for (e, table_ratio) in TABLE {
        let expected = reference_ratio(e);
        // The independent oscillator must reproduce the docs/VERIFICATION.md table (rounded there to
        // 2-4 digits, so within 0.5 %) before it can serve as the expected value.
        debug_assert!((expected - table_ratio).abs() / table_ratio < 5e-3);
        match impact(e) {
            Some((_, _, tc, got_e)) => {
                rows.push(CheckRow::rel(
                    CHECK,
                    &format!("e={e} restitution"),
                    e,
                    got_e,
                    0.005,
                ));
                rows.push(CheckRow::rel(
                    CHECK,
                    &format!("e={e} tc(e)/tc(1)"),
                    expected,
                    tc / tc1,
                    0.01,
                ));
            }
            None => rows.extend(util::failed_rows(
                CHECK,
                &format!("e={e} impact did not complete"),
            )),
        }
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_oscillator_matches_the_table() {
        // The RK4 reference against docs/VERIFICATION.md's table (0.5 %: the table has 2-4 digits)
        // and its restitution against e (1e-5: the EDEM β reproduces e for Hertz).
        for (e, r) in TABLE {
            assert!((reference_ratio(e) - r).abs() / r < 5e-3, "e = {e}");
            assert!((reference_oscillator(e).1 - e).abs() < 1e-5, "e = {e}");
        }
        // tc(1) = 2.868 (in these units (m*²/(R*E*²v))^{1/5} = (16/9)^{1/5}) to 0.1 %.
        let tc = 2.868 * (16.0f64 / 9.0).powf(0.2);
        assert!((reference_oscillator(1.0).0 - tc).abs() / tc < 1e-3);
    }
}
