//! No leaks: fill the feeder with 1500 coarse soft spheres, run the screws
//! and agitator at 243 rpm for one simulated second, and check that every particle is still
//! inside the walls or was taken by the outlet, and that inserted = inside + removed exactly.
//!
//! Coarse soft particles keep it short: 3 mm spheres, E = 2 MPa, ρ = 1500 kg/m³, dt = 3·10⁻⁵ s
//! (0.15 of the Rayleigh time 2.2·10⁻⁴ s). The barrel is shortened to 40 mm so that material
//! reaches the outlet within the second (4 revolutions convey 80 mm).

use feedtwin_brabender::{Layout, Options, build, dimensions, inside_walls};
use feedtwin_contact_sdk::{Interaction, MaterialTable, Species};
use feedtwin_core::{Aabb, Factory, ParticleTemplate, SimulationBuilder};
use std::sync::Arc;

#[test]
fn a_running_feeder_loses_particles_only_through_the_outlet() {
    let mut d = dimensions();
    d.set("barrel_length_mm", 40.0).unwrap();
    let a = build(&d, &Options::default()).unwrap();
    let l = Layout::new(&d).unwrap();
    let soft = |name: &str| Species {
        name: name.into(),
        youngs_modulus: 2e6,
        poisson_ratio: 0.3,
        density: 1500.0,
    };
    let it = Interaction {
        restitution: 0.3,
        sliding_friction: 0.4,
        ..Interaction::default()
    };
    let m = MaterialTable::uniform(vec![soft("powder"), soft("wall")], it).unwrap();
    let law = Arc::new(feedtwin_hertz_mindlin::hertz_mindlin(&m));
    let radius = 1.5e-3;
    let mut sim = SimulationBuilder::new(m, law, a.domain, 3e-5)
        .skin(0.5 * radius)
        // Results do not depend on the thread count; two use both of CI's cores.
        .threads(2)
        .build()
        .unwrap();
    let (rpm, ratio) = (243.0, 15.0);
    for p in &a.parts {
        sim.add_body(p.body(1, p.omega(rpm, ratio, 0.0))).unwrap();
    }
    for s in &a.sinks {
        sim.add_sink(s.clone());
    }
    // The lowest 40 mm of the factory, to shorten the fall.
    let f = a.region("factory").unwrap().aabb;
    let region = Aabb::new(f.min, [f.max[0], f.max[1], f.min[2] + 0.04]);
    let template = ParticleTemplate::Sphere {
        radius,
        spread: 0.0,
        density: 1500.0,
    };
    let mut factory = Factory::new(region, template, 0, 7);
    factory.gap = 0.2e-3;
    let inserted = factory.insert(&mut sim, 1500, |_| 0).unwrap();
    assert_eq!(inserted, 1500, "the factory box holds 1500 spheres");
    sim.check_time_step().unwrap();
    let steps = (1.0 / sim.dt()).round() as u64;
    for _ in 0..10 {
        sim.run(steps / 10).unwrap();
        let st = sim.particles();
        for k in 0..st.len() {
            if st.alive[k] != 0 {
                assert!(
                    inside_walls(&l, 0.5 * l.w, st.x[k]),
                    "particle {} at {:?} is outside the walls at t = {}",
                    st.id[k],
                    st.x[k],
                    sim.time()
                );
            }
        }
    }
    let inside = sim.particles().alive_count();
    let removed = sim.sink_log().len();
    println!("inserted {inserted}, inside {inside}, removed {removed}");
    assert_eq!(inserted, inside + removed);
    assert!(
        removed > 0,
        "the screws delivered nothing to the outlet in 1 s"
    );
}
