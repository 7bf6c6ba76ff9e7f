//! Discharges through gated orifices: the gate holds the bed until it opens, then the flow
//! through the conical hopper's orifice follows Beverloo's correlation.
//!
//! Beverloo, Leniger & van de Velde (1961), "The flow of granular solids through orifices",
//! Chem. Eng. Sci. 15, 260–269: W = C ρ_b √g (D₀ − k d)^{5/2}, with C = 0.58 and k = 1.5
//! (their fit; Nedderman, Statics and Kinematics of Granular Materials, 1992, §10 gives
//! C = 0.55–0.65, k ≈ 1.5), ρ_b the bulk density of the bed, d the particle diameter. It holds
//! for flat-bottomed bins and for hoppers flatter than the stagnant zone that forms over a
//! flat floor, so the hopper here has a shallow cone (60° from the vertical). Tolerance ±15 %.
//! A run on 3 mm spheres (E = 5 MPa, μ = 0.5, e = 0.5), 72 mm bin, gave W/W_B =
//! 0.858, 0.929, 0.930 for D₀ = 6, 7, 8 d (ρ_b ≈ 870–890 kg/m³ measured in the settled bed).

use feedtwin_contact_sdk::{Interaction, MaterialTable, Species};
use feedtwin_core::{Simulation, SimulationBuilder, SphereSpec};
use feedtwin_geometry::{Assembly, Role, open_gate};
use std::sync::Arc;

const RADIUS: f64 = 1.5e-3;
const DENSITY: f64 = 1500.0;

/// A conical hopper of diameter `bin` (m) with orifice `d0` (m), filled to `fill` (m) above
/// the orifice plane with a jittered lattice of spheres, gate closed.
fn filled_hopper(bin: f64, d0: f64, fill: f64) -> (Simulation, Assembly, Vec<usize>) {
    let mut dims = feedtwin_hoppers::dimensions("conical-hopper").unwrap();
    dims.apply([
        ("bin_diameter_mm", bin * 1e3),
        ("orifice_diameter_mm", d0 * 1e3),
        ("half_angle_deg", 60.0),
        ("cylinder_height_mm", fill * 1e3 + 20.0),
    ])
    .unwrap();
    let a = feedtwin_hoppers::build("conical-hopper", &dims).unwrap();
    let sp = |n: &str| Species {
        name: n.into(),
        youngs_modulus: 5e6,
        poisson_ratio: 0.3,
        density: DENSITY,
    };
    let it = Interaction {
        restitution: 0.5,
        sliding_friction: 0.5,
        ..Interaction::default()
    };
    let m = MaterialTable::uniform(vec![sp("beads"), sp("wall")], it).unwrap();
    let law = Arc::new(feedtwin_hertz_mindlin::hertz_mindlin(&m));
    let mut sim = SimulationBuilder::new(m, law, a.domain, 3e-5)
        .skin(0.5 * RADIUS)
        .build()
        .unwrap();
    let mut gates = Vec::new();
    for p in &a.parts {
        let h = sim.add_body(p.body(1, 0.0)).unwrap();
        if p.role == Role::Gate {
            gates.push(h.0 as usize);
        }
    }
    for s in &a.sinks {
        sim.add_sink(s.clone());
    }
    let (r, r0) = (0.5 * bin, 0.5 * d0);
    let cone = |rho: f64| ((rho - r0) / 60f64.to_radians().tan()).max(0.0);
    let step = 2.2 * RADIUS;
    let mut seed = 1u64;
    let mut jitter = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.2 * RADIUS
    };
    let n = (r / step) as i64 + 1;
    let mut z = 2.0 * RADIUS;
    while z < fill {
        for i in -n..=n {
            for j in -n..=n {
                let (x, y) = (i as f64 * step + jitter(), j as f64 * step + jitter());
                let rho = (x * x + y * y).sqrt();
                if rho < r - 1.5 * RADIUS && z > cone(rho) + 2.0 * RADIUS {
                    sim.add_sphere(&SphereSpec::at_rest([x, y, z], RADIUS, DENSITY, 0))
                        .unwrap();
                }
            }
        }
        z += step;
    }
    sim.check_time_step().unwrap();
    (sim, a, gates)
}

fn run_for(sim: &mut Simulation, seconds: f64) {
    sim.run((seconds / sim.dt()).round() as u64).unwrap();
}

#[test]
fn the_gate_holds_the_bed_until_it_opens() {
    let (mut sim, _a, gates) = filled_hopper(0.04, 0.016, 0.02);
    let n = sim.particles().alive_count();
    run_for(&mut sim, 0.1);
    assert_eq!(sim.sink_log().len(), 0, "nothing passes a closed gate");
    open_gate(&mut sim, feedtwin_core::BodyHandle(gates[0] as u16));
    run_for(&mut sim, 0.15);
    let out = sim.sink_log().len();
    assert!(out > 0, "the open orifice lets particles through");
    assert_eq!(sim.particles().alive_count() + out, n);
}

#[test]
#[ignore = "about eight minutes in release on two busy cores; run with --ignored"]
fn conical_hopper_discharge_follows_beverloo() {
    let d = 2.0 * RADIUS;
    let (c, k, g) = (0.58, 1.5, 9.81f64);
    for d0 in [6.0 * d, 7.0 * d, 8.0 * d] {
        let (mut sim, _assembly, gates) = filled_hopper(0.072, d0, 0.09);
        run_for(&mut sim, 0.3);
        // Bulk density of the settled bed: particle mass in a central cylinder of radius
        // 0.6 R between the cone and 10 mm below the bed top, over that cylinder's volume.
        let r_m = 0.6 * 0.036;
        let z0 = (0.036 - 0.5 * d0) / 60f64.to_radians().tan() + 3.0 * d;
        let st = sim.particles();
        let top = (0..st.len()).map(|k| st.x[k][2]).fold(0.0f64, f64::max);
        let z1 = top - 0.01;
        let mass: f64 = (0..st.len())
            .filter(|&k| {
                let x = st.x[k];
                x[0].hypot(x[1]) < r_m && x[2] > z0 && x[2] < z1
            })
            .map(|k| DENSITY * 4.0 / 3.0 * std::f64::consts::PI * st.radius[k].powi(3))
            .sum();
        let rho_b = mass / (std::f64::consts::PI * r_m * r_m * (z1 - z0));
        let t_open = sim.time();
        open_gate(&mut sim, feedtwin_core::BodyHandle(gates[0] as u16));
        run_for(&mut sim, 0.1);
        let m0: f64 = sim.sink_log().iter().map(|s| s.mass).sum();
        run_for(&mut sim, 0.25);
        let m1: f64 = sim.sink_log().iter().map(|s| s.mass).sum();
        let w = (m1 - m0) / 0.25;
        let beverloo = c * rho_b * g.sqrt() * (d0 - k * d).powf(2.5);
        println!(
            "D0 = {:.1} mm ({:.0} d): rho_b = {rho_b:.0} kg/m³, W = {:.2} g/s, Beverloo {:.2} g/s, ratio {:.3} (opened at {t_open:.2} s, {} of {} out)",
            d0 * 1e3,
            d0 / d,
            w * 1e3,
            beverloo * 1e3,
            w / beverloo,
            sim.sink_log().len(),
            sim.sink_log().len() + sim.particles().alive_count()
        );
        assert!(
            (w / beverloo - 1.0).abs() < 0.15,
            "D0 = {d0}: {w} vs {beverloo}"
        );
    }
}
