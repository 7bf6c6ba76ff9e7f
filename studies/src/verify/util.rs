//! Shared set-up of the verification checks: the Chung & Ooi (2011) materials, the closed-form
//! Hertz impact, small simulations and a recorder that follows one contact through the engine.
//!
//! Effective properties (docs/VERIFICATION.md "Conventions"): 1/E* = (1−νi²)/Ei + (1−νj²)/Ej,
//! 1/R* = 1/Ri + 1/Rj, m* = (1/mi + 1/mj)⁻¹; they are recomputed here from the species so the
//! expected values do not depend on the law's own precomputation.

use crate::laws;
use feedtwin_contact_sdk::vec3::{self, Vec3};
use feedtwin_contact_sdk::{Interaction, MaterialTable, Species};
use feedtwin_core::{Aabb, Body, ParticleId, Shape, Simulation, SimulationBuilder};
use std::f64::consts::PI;

/// Standard gravity used by the gravity-driven checks (m/s²).
pub(crate) const G: f64 = 9.81;

/// A species.
pub(crate) fn species(name: &str, e: f64, nu: f64, rho: f64) -> Species {
    Species {
        name: name.into(),
        youngs_modulus: e,
        poisson_ratio: nu,
        density: rho,
    }
}

/// The materials of Chung & Ooi (2011), Granular Matter 13:643-656, as listed in docs/VERIFICATION.md.
pub(crate) fn material(name: &str) -> Species {
    let (e, nu, rho) = match name {
        "glass" => (4.8e10, 0.20, 2800.0),
        "limestone" => (2.0e10, 0.25, 2500.0),
        "al-alloy" => (7.0e10, 0.33, 2700.0),
        "mg-alloy" => (4.0e10, 0.35, 1800.0),
        "al-oxide" => (3.8e11, 0.23, 4000.0),
        "cast-iron" => (1.0e11, 0.25, 7000.0),
        "nylon" => (2.5e9, 0.40, 1000.0),
        "copper" => (1.2e11, 0.35, 8900.0),
        "steel" => (2.08e11, 0.30, 7850.0),
        "polyethylene" => (1.0e9, 0.40, 1400.0),
        other => panic!("unknown Chung & Ooi material `{other}`"),
    };
    species(name, e, nu, rho)
}

/// The "rigid" wall of docs/VERIFICATION.md: the sphere's material with E × 1000.
pub(crate) fn rigid(s: &Species) -> Species {
    Species {
        name: format!("rigid-{}", s.name),
        youngs_modulus: 1000.0 * s.youngs_modulus,
        ..s.clone()
    }
}

/// A table in which every pair of `species` interacts with `interaction`.
pub(crate) fn table(species: Vec<Species>, interaction: Interaction) -> MaterialTable {
    MaterialTable::uniform(species, interaction).expect("valid verification materials")
}

/// An interaction with restitution `e` and friction coefficients.
pub(crate) fn interaction(e: f64, mu_s: f64, mu_r: f64) -> Interaction {
    Interaction {
        restitution: e,
        sliding_friction: mu_s,
        rolling_friction: mu_r,
        ..Interaction::default()
    }
}

/// Mass of a sphere (kg).
pub(crate) fn sphere_mass(r: f64, rho: f64) -> f64 {
    rho * 4.0 / 3.0 * PI * r * r * r
}

/// E* of two species (Pa).
pub(crate) fn e_star(a: &Species, b: &Species) -> f64 {
    1.0 / ((1.0 - a.poisson_ratio.powi(2)) / a.youngs_modulus
        + (1.0 - b.poisson_ratio.powi(2)) / b.youngs_modulus)
}

/// The closed-form elastic Hertz impact (Johnson 1985, §11.4; docs/VERIFICATION.md "Hertz impact").
#[derive(Debug, Clone, Copy)]
pub(crate) struct HertzImpact {
    /// δmax = (15 m* v² / (16 E* √R*))^{2/5} (m).
    pub delta_max: f64,
    /// Fmax = 4/3 E* √R* δmax^{3/2} (N).
    pub f_max: f64,
    /// tc = 2.868 (m*² / (R* E*² v))^{1/5} (s).
    pub tc: f64,
}

/// Closed-form impact of a pair with E*, R*, m* at relative normal speed `v`.
pub(crate) fn hertz_impact(e_star: f64, r_eff: f64, m_eff: f64, v: f64) -> HertzImpact {
    let delta_max = (15.0 * m_eff * v * v / (16.0 * e_star * r_eff.sqrt())).powf(0.4);
    HertzImpact {
        delta_max,
        f_max: hertz_force(e_star, r_eff, delta_max),
        tc: 2.868 * (m_eff * m_eff / (r_eff * e_star * e_star * v)).powf(0.2),
    }
}

/// Hertz force 4/3 E* √R* δ^{3/2} (N), 0 without overlap.
pub(crate) fn hertz_force(e_star: f64, r_eff: f64, delta: f64) -> f64 {
    if delta > 0.0 {
        4.0 / 3.0 * e_star * r_eff.sqrt() * delta.powf(1.5)
    } else {
        0.0
    }
}

/// Static overlap of a sphere pressed by `load` on a plane (Hertz inverted) (m).
pub(crate) fn static_overlap(e_star: f64, r: f64, load: f64) -> f64 {
    (3.0 * load / (4.0 * e_star * r.sqrt())).powf(2.0 / 3.0)
}

/// Builds a simulation of built-in law `law` with gravity `g`, skin `skin` and one thread
/// (these runs hold a handful of particles: a single worker avoids rayon's hand-off cost).
pub(crate) fn build(
    materials: MaterialTable,
    law: &str,
    domain: Aabb,
    dt: f64,
    gravity: Vec3,
    skin: f64,
) -> Simulation {
    let law = laws::builtin(law, &materials).expect("built-in law");
    SimulationBuilder::new(materials, law, domain, dt)
        .gravity(gravity)
        .skin(skin)
        .threads(1)
        .build()
        .expect("valid verification set-up")
}

/// Adds the plane z = 0 with normal +z of species `species`.
pub(crate) fn add_floor(sim: &mut Simulation, species: u16) {
    sim.add_body(Body::new(
        "floor",
        Shape::Plane {
            point: [0.0; 3],
            normal: [0.0, 0.0, 1.0],
        },
        species,
    ))
    .expect("floor");
}

/// Row of `id` (the particle must still exist).
pub(crate) fn row(sim: &Simulation, id: ParticleId) -> usize {
    sim.particles().row(id).expect("particle in the store")
}

/// One contact followed through the engine, sampled once per step.
#[derive(Debug, Clone, Default)]
pub(crate) struct ContactRecord {
    /// Overlap of each sample (m).
    pub delta: Vec<f64>,
    /// Normal force of each sample, positive when repulsive (N).
    pub force: Vec<f64>,
    /// Largest overlap (m).
    pub delta_max: f64,
    /// Largest normal force (N).
    pub f_max: f64,
    /// Contact duration from the linearly interpolated zero crossings of δ (s).
    pub tc: f64,
}

/// Steps `sim` until the overlap reported by `probe` (δ, normal force) has become positive and
/// negative again, then `after` more steps; `None` if that does not happen within `max_steps`.
/// The step errors of the engine also give `None` (the check then fails on NaN rows).
pub(crate) fn follow_contact(
    sim: &mut Simulation,
    max_steps: u64,
    after: u64,
    probe: impl Fn(&Simulation) -> (f64, f64),
) -> Option<ContactRecord> {
    let dt = sim.dt();
    let mut rec = ContactRecord::default();
    let (d0, f0) = probe(sim);
    rec.delta.push(d0);
    rec.force.push(f0);
    let mut t_start = None;
    let mut t_end = None;
    let mut extra = 0;
    for n in 1..=max_steps {
        sim.step().ok()?;
        let (d, f) = probe(sim);
        let prev = *rec.delta.last().unwrap();
        rec.delta.push(d);
        rec.force.push(f);
        // NOTE: sampling at dt = tc/500 would cost 0.2 % in tc; the overlap is linear in time
        // at both crossings (δ ≈ ±v t), so interpolating the crossings removes that error.
        let t_prev = (n - 1) as f64 * dt;
        if t_start.is_none() && prev <= 0.0 && d > 0.0 {
            t_start = Some(t_prev + dt * (-prev) / (d - prev));
        } else if t_start.is_some() && t_end.is_none() && prev > 0.0 && d <= 0.0 {
            t_end = Some(t_prev + dt * prev / (prev - d));
        }
        if t_end.is_some() {
            extra += 1;
            if extra > after {
                break;
            }
        }
    }
    let (ts, te) = (t_start?, t_end?);
    rec.tc = te - ts;
    rec.delta_max = rec.delta.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    rec.f_max = rec.force.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    Some(rec)
}

/// Probe of a sphere against the floor z = 0: (R − z, F_z).
pub(crate) fn floor_probe(id: ParticleId) -> impl Fn(&Simulation) -> (f64, f64) {
    move |sim: &Simulation| {
        let st = sim.particles();
        let k = st.row(id).expect("sphere");
        (st.radius[k] - st.x[k][2], st.force[k][2])
    }
}

/// Probe of a sphere pair: (Ra + Rb − |xb − xa|, force on b along the line from a to b).
pub(crate) fn pair_probe(a: ParticleId, b: ParticleId) -> impl Fn(&Simulation) -> (f64, f64) {
    move |sim: &Simulation| {
        let st = sim.particles();
        let (ka, kb) = (st.row(a).expect("sphere a"), st.row(b).expect("sphere b"));
        let d = vec3::sub(st.x[kb], st.x[ka]);
        let dist = vec3::norm(d);
        let n = vec3::scale(d, 1.0 / dist);
        (
            st.radius[ka] + st.radius[kb] - dist,
            vec3::dot(st.force[kb], n),
        )
    }
}

/// A NaN row: a set-up that did not run to completion fails visibly instead of panicking.
pub(crate) fn failed_rows(check: &str, what: &str) -> Vec<super::CheckRow> {
    vec![super::CheckRow::abs(check, what, 0.0, f64::NAN, 0.0)]
}

/// The three rows comparing a simulated impact with the closed-form Hertz values: δmax, Fmax
/// and tc within 1 % (docs/VERIFICATION.md, "Hertz impact").
pub(crate) fn impact_rows(
    check: &str,
    name: &str,
    closed: &HertzImpact,
    rec: &ContactRecord,
) -> [super::CheckRow; 3] {
    [
        super::CheckRow::rel(
            check,
            &format!("{name} δmax (m)"),
            closed.delta_max,
            rec.delta_max,
            0.01,
        ),
        super::CheckRow::rel(
            check,
            &format!("{name} Fmax (N)"),
            closed.f_max,
            rec.f_max,
            0.01,
        ),
        super::CheckRow::rel(check, &format!("{name} tc (s)"), closed.tc, rec.tc, 0.01),
    ]
}
