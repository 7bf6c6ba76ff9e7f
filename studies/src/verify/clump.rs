//! Rigid bi-sphere clumps: torque-free rotation conserves angular momentum and kinetic energy,
//! and a bi-sphere dropped on a plane comes to rest lying down (docs/VERIFICATION.md "Clump").
//!
//! Free rigid body: without torque L is constant and so is T = ½ Σ πk²/Ik (Euler's equations);
//! the engine's splitting integrator (Dullweber, Leimkuhler & McLachlan 1997) keeps L to
//! round-off and T to O(h²) without drift. At rest on a plane the two members of a symmetric
//! bi-sphere each carry mg/2 (by symmetry), so both sit at the height R − δ of a sphere under
//! that load: δ = (3(mg/2)/(4E*√R))^{2/3}.

use super::CheckRow;
use super::util::{self, G};
use feedtwin_contact_sdk::vec3::{self, Vec3};
use feedtwin_core::clumps::ClumpTemplate;
use feedtwin_core::{Aabb, Simulation};

/// Member radius (m).
const R: f64 = 1e-3;

/// A soft DEM material (E 1e7 Pa, ρ 2500 kg/m³).
fn material() -> feedtwin_contact_sdk::Species {
    util::species("clump", 1.0e7, 0.3, 2500.0)
}

/// Registers a bi-sphere of member distance `d` along unit `axis` (in the world: the clump is
/// inserted with the identity orientation) and inserts it at `x` with spin `omega`.
fn add_bisphere(sim: &mut Simulation, d: f64, axis: Vec3, x: Vec3, omega: Vec3) -> Option<usize> {
    let t = ClumpTemplate {
        spheres: vec![
            (vec3::scale(axis, -0.5 * d), R),
            (vec3::scale(axis, 0.5 * d), R),
        ],
        density: material().density,
    };
    let k = sim.add_clump_template(t);
    // NOTE: the identity rotation, built from the template's own principal-frame rotation (the
    // studies crate does not depend on nalgebra to name it).
    let f = sim.clump_template(k).1.frame;
    let identity = f.inverse() * f;
    sim.add_clump(k, x, identity, [0.0; 3], omega, 0, 0).ok()
}

/// Torque-free tumbling of a bi-sphere (d = R, spin (30, 20, 10) rad/s: neither along nor normal
/// to the symmetry axis x, so ω precesses by ~3 rad about L) for 10⁴ steps of 1e-5 s; the largest relative deviation of |ΔL| and of
/// T over all steps (1e-6, docs/VERIFICATION.md).
pub fn clump_free_rotation() -> Vec<CheckRow> {
    const C: &str = "clump-free-rotation";
    let table = util::table(vec![material()], util::interaction(0.5, 0.5, 0.0));
    let mut sim = util::build(
        table,
        "hertz_mindlin",
        Aabb::new([-0.01; 3], [0.01; 3]),
        1e-5,
        [0.0; 3],
        0.4 * R,
    );
    let Some(c) = add_bisphere(&mut sim, R, [1.0, 0.0, 0.0], [0.0; 3], [30.0, 20.0, 10.0]) else {
        return util::failed_rows(C, "set-up failed");
    };
    let l0 = sim.clumps().clumps[c].l;
    let t0 = sim.clumps().clumps[c].kinetic_energy();
    let (mut dl, mut dt_) = (0.0f64, 0.0f64);
    for _ in 0..10_000 {
        if sim.step().is_err() {
            return util::failed_rows(C, "step failed");
        }
        let cl = &sim.clumps().clumps[c];
        dl = dl.max(vec3::norm(vec3::sub(cl.l, l0)) / vec3::norm(l0));
        dt_ = dt_.max((cl.kinetic_energy() - t0).abs() / t0);
    }
    // The spin axis must really precess (else the check would be trivial): the world ω changes.
    let w = sim.clumps().clumps[c].omega();
    let turned = vec3::norm(vec3::sub(w, [30.0, 20.0, 10.0])) / vec3::norm([30.0, 20.0, 10.0]);
    vec![
        CheckRow::abs(C, "max |L(t) − L(0)|/|L(0)|", 0.0, dl, 1e-6),
        CheckRow::abs(C, "max |T(t) − T(0)|/T(0)", 0.0, dt_, 1e-6),
        CheckRow::abs(
            C,
            "ω precesses: |Δω|/|ω| > 0.1 (1 = yes)",
            1.0,
            (turned > 0.1) as u8 as f64,
            0.0,
        ),
        // The engine's total counts the clump once (its members are not free spheres).
        CheckRow::rel(
            C,
            "engine kinetic energy = clump T",
            sim.clumps().clumps[c].kinetic_energy(),
            sim.kinetic_energy(),
            1e-12,
        ),
    ]
}

/// A bi-sphere (d = 1.2 R) dropped from 1 mm with its axis 30° from the horizontal, e 0.3,
/// μs 0.5, μr 0.05, settles for 0.5 s: both member centres at the height of a sphere loaded by
/// mg/2 (0.01 R: a small fraction of the radius, far below the 0.6 R height difference of the
/// initial tilt), and no motion left (kinetic energy below 1e-6 m g R).
pub fn clump_lying() -> Vec<CheckRow> {
    const C: &str = "clump-lying";
    let sp = material();
    let d = 1.2 * R;
    let table = util::table(vec![sp.clone()], util::interaction(0.3, 0.5, 0.05));
    let mut sim = util::build(
        table,
        "hertz_mindlin+rolling",
        Aabb::new([-0.01, -0.01, -0.001], [0.01, 0.01, 0.01]),
        5e-6,
        [0.0, 0.0, -G],
        0.4 * R,
    );
    util::add_floor(&mut sim, 0);
    let th = 30f64.to_radians();
    let axis = [th.cos(), 0.0, th.sin()];
    let z0 = R + 0.5 * d * th.sin() + 1e-3;
    let Some(c) = add_bisphere(&mut sim, d, axis, [0.0, 0.0, z0], [0.0; 3]) else {
        return util::failed_rows(C, "set-up failed");
    };
    if sim.run(100_000).is_err() {
        return util::failed_rows(C, "run failed");
    }
    let cl = &sim.clumps().clumps[c];
    let st = sim.particles();
    let z: Vec<f64> = cl
        .members
        .iter()
        .map(|&id| st.x[util::row(&sim, id)][2])
        .collect();
    let delta = util::static_overlap(util::e_star(&sp, &sp), R, 0.5 * cl.mass * G);
    vec![
        CheckRow::abs(C, "member 1 height / R", (R - delta) / R, z[0] / R, 0.01),
        CheckRow::abs(C, "member 2 height / R", (R - delta) / R, z[1] / R, 0.01),
        CheckRow::abs(C, "|z1 − z2| / R", 0.0, (z[0] - z[1]).abs() / R, 0.01),
        CheckRow::abs(
            C,
            "kinetic energy / (m g R)",
            0.0,
            cl.kinetic_energy() / (cl.mass * G * R),
            1e-6,
        ),
    ]
}
