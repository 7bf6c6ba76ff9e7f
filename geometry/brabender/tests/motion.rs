//! Bodies turn at the asked speed and sense: tracer points on an agitator blade and
//! a screw flight, carried by the core's rotating bodies, against the closed-form rotation.

use feedtwin_brabender::{Layout, Options, build, dimensions};
use feedtwin_contact_sdk::{Interaction, MaterialTable, Species};
use feedtwin_core::{Simulation, SimulationBuilder, SphereSpec};
use std::f64::consts::TAU;
use std::sync::Arc;

fn simulation(domain: feedtwin_core::Aabb, dt: f64) -> Simulation {
    let s = Species {
        name: "steel".into(),
        youngs_modulus: 2e8,
        poisson_ratio: 0.3,
        density: 7800.0,
    };
    let m = MaterialTable::single(s, Interaction::default()).unwrap();
    let law = Arc::new(feedtwin_hertz_mindlin::hertz_mindlin(&m));
    let mut sim = SimulationBuilder::new(m, law, domain, dt)
        .gravity([0.0; 3])
        .skin(1e-3)
        .build()
        .unwrap();
    // NOTE: one free particle at rest in the empty extension sizes the neighbour grid; an
    // empty simulation has no particle size to size it by.
    let top = [0.1, 0.0, domain.max[2] - 0.05];
    sim.add_sphere(&SphereSpec::at_rest(top, 1e-3, 7800.0, 0))
        .unwrap();
    sim
}

#[test]
fn agitator_turns_counter_clockwise_from_above_and_screws_convey_to_the_outlet() {
    let (rpm, ratio, t) = (243.0, 15.0, 0.5);
    let a = build(&dimensions(), &Options::default()).unwrap();
    let l = Layout::new(&dimensions()).unwrap();
    let mut sim = simulation(a.domain, 1e-5);
    let mut handles = Vec::new();
    for p in &a.parts {
        handles.push(sim.add_body(p.body(0, p.omega(rpm, ratio, 0.0))).unwrap());
    }
    sim.run((t / sim.dt()).round() as u64).unwrap();
    let find = |n: &str| a.parts.iter().position(|p| p.name == n).unwrap();

    // Agitator: 243/15 = 16.2 rpm; the tip of the first blade (along +x at angle zero) is
    // after t at angle ω t counter-clockwise seen from above (towards +y first).
    let w = 16.2 * TAU / 60.0;
    let r = l.blade_radius(l.za);
    let ag = &sim.bodies()[handles[find("agitator")].0 as usize];
    let tip = ag.to_world([l.xa + r, 0.0, l.za]);
    let expect = [l.xa + r * (w * t).cos(), r * (w * t).sin(), l.za];
    for k in 0..3 {
        assert!((tip[k] - expect[k]).abs() < 1e-9, "{tip:?} vs {expect:?}");
    }
    assert!(
        tip[1] > 0.0,
        "counter-clockwise from above moves +x towards +y"
    );

    // Screws: 243 rpm, both right-handed about +x (co-rotating). A flight-tip point on the
    // left screw, and the flight's axial position seen at a fixed world angle, which must
    // advance towards the outlet by p per revolution.
    let ws = rpm * TAU / 60.0;
    for (name, y0) in [("screw_0", -0.5 * l.a), ("screw_1", 0.5 * l.a)] {
        let sc = &sim.bodies()[handles[find(name)].0 as usize];
        let p = sc.to_world([0.1, y0 + l.r, 0.0]);
        let expect = [0.1, y0 + l.r * (ws * t).cos(), l.r * (ws * t).sin()];
        for k in 0..3 {
            assert!(
                (p[k] - expect[k]).abs() < 1e-9,
                "{name}: {p:?} vs {expect:?}"
            );
        }
        assert_eq!(sc.angle.signum(), 1.0, "{name} turns right-handed about +x");
    }
    // Flight mid-surface at body angle θ: x = x₀ − p θ/2π (crate docs); at world angle φ the
    // body angle is φ − ω t, so the flight there has moved by +p ω t / 2π.
    let advance = l.pitch * ws * t / TAU;
    assert!(advance > 0.0);
    let x0 = l.xe - 0.5 * l.flight;
    let before = x0 - l.pitch * (TAU * 0.25) / TAU;
    let after = x0 - l.pitch * (TAU * 0.25 - ws * t) / TAU;
    assert!((after - before - advance).abs() < 1e-12);
}

#[test]
fn a_flight_pushes_a_particle_towards_the_outlet_as_mesh_and_as_exact_surface() {
    // One 2 mm sphere just in front of screw 0's flight (its +x side, on top of the screw,
    // gravity off): turning at 243 rpm the flight advances p·n = 81 mm/s along x and pushes
    // the sphere along the flank's normal, tilted from the axis by the helix angle. The exact
    // and the meshed screw must push it alike (within 15 % of the advance: the 64-segment
    // mesh's facets push it 9 % less here), and by more than half the flight's advance.
    let (rpm, t) = (243.0, 0.1);
    let l = Layout::new(&dimensions()).unwrap();
    let run = |analytic: bool| {
        let a = build(
            &dimensions(),
            &Options {
                analytic_screws: analytic,
                ..Options::default()
            },
        )
        .unwrap();
        let mut sim = simulation(a.domain, 1e-5);
        let p = a.part("screw_0").unwrap();
        sim.add_body(p.body(0, p.omega(rpm, 15.0, 0.0))).unwrap();
        // Body angle π/2 (+z), two turns and a quarter from the flight's start.
        let th = TAU * 2.25;
        let x_flank = l.xe - 0.5 * l.flight - l.pitch * th / TAU + 0.5 * l.flight;
        let rho = 0.5 * (l.rc + l.r);
        // 20 µm clear of the flank along its normal: an axial offset of (r + gap)/cos α.
        let h = l.pitch / TAU;
        let tilt = (rho * rho + h * h).sqrt() / rho;
        let x = [x_flank + (1.0e-3 + 2e-5) * tilt, l.screw_y(0), rho];
        let id = sim
            .add_sphere(&SphereSpec::at_rest(x, 1e-3, 1500.0, 0))
            .unwrap();
        sim.run((t / sim.dt()).round() as u64).unwrap();
        let s = sim.particles();
        let i = (0..s.len()).find(|&i| s.id[i] == id).unwrap();
        s.x[i][0] - x[0]
    };
    let (mesh, exact) = (run(false), run(true));
    let advance = l.pitch * rpm / 60.0 * t;
    println!(
        "pushed {exact:.5} m by the exact screw, {mesh:.5} m by the mesh; the flight advanced {advance:.5} m"
    );
    assert!(
        exact > 0.5 * advance,
        "pushed {exact} m, the flight {advance} m"
    );
    assert!(
        (exact - mesh).abs() < 0.15 * advance,
        "exact {exact} m, mesh {mesh} m"
    );
}
