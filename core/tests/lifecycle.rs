//! Factories, sinks, guards and output: insertion without overlap from a seed, exact mass
//! balance at a sink, the errors that stop a run, and VTK files ParaView can read.

use feedtwin_contact_sdk::{Interaction, MaterialTable, Species};
use feedtwin_core::sink::SinkRegion;
use feedtwin_core::{
    Aabb, Body, Error, Factory, ParticleTemplate, Shape, Simulation, SimulationBuilder, Sink,
    SphereSpec,
};
use std::sync::Arc;

fn material() -> MaterialTable {
    MaterialTable::single(
        Species {
            name: "powder".into(),
            youngs_modulus: 1.0e7,
            poisson_ratio: 0.3,
            density: 1500.0,
        },
        Interaction {
            restitution: 0.5,
            sliding_friction: 0.5,
            ..Default::default()
        },
    )
    .unwrap()
}

fn sim(dt: f64) -> Simulation {
    let m = material();
    let law = Arc::new(feedtwin_hertz_mindlin::hertz_mindlin(&m));
    SimulationBuilder::new(m, law, Aabb::new([0.0, 0.0, -0.05], [0.02, 0.02, 0.05]), dt)
        .skin(0.2e-3)
        .build()
        .unwrap()
}

fn spheres(s: &Simulation) -> Vec<([f64; 3], f64)> {
    let st = s.particles();
    (0..st.len())
        .filter(|&k| st.alive[k] != 0)
        .map(|k| (st.x[k], st.radius[k]))
        .collect()
}

/// A factory places every particle inside its region without any overlap, and the same seed
/// gives the same packing.
#[test]
fn factory_inserts_without_overlap_and_reproducibly() {
    let region = Aabb::new([0.0, 0.0, 0.0], [0.02, 0.02, 0.02]);
    let tpl = ParticleTemplate::Sphere {
        radius: 0.8e-3,
        spread: 0.2,
        density: 1500.0,
    };
    let mut a = sim(1e-6);
    let mut fa = Factory::new(region, tpl.clone(), 0, 42);
    let n = fa.insert(&mut a, 600, |_| 0).unwrap();
    assert_eq!(n, 600);
    let pa = spheres(&a);
    for i in 0..pa.len() {
        let (x, r) = pa[i];
        for k in 0..3 {
            assert!(x[k] - r >= region.min[k] - 1e-15 && x[k] + r <= region.max[k] + 1e-15);
        }
        for &(y, s) in &pa[i + 1..] {
            let d = ((x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) + (x[2] - y[2]).powi(2)).sqrt();
            assert!(d >= r + s, "overlap: distance {d} < {}", r + s);
        }
    }
    let mut b = sim(1e-6);
    Factory::new(region, tpl, 0, 42)
        .insert(&mut b, 600, |_| 0)
        .unwrap();
    assert_eq!(pa, spheres(&b));
}

/// Bi-sphere clumps from a factory do not overlap either.
#[test]
fn factory_inserts_clumps_without_overlap() {
    let mut s = sim(1e-6);
    let t = s.add_clump_template(feedtwin_core::clumps::ClumpTemplate::bisphere(
        0.5e-3, 0.5e-3, 1500.0,
    ));
    let region = Aabb::new([0.0, 0.0, 0.0], [0.02, 0.02, 0.02]);
    let n = Factory::new(region, ParticleTemplate::Clump { template: t }, 0, 3)
        .insert(&mut s, 300, |_| 0)
        .unwrap();
    assert_eq!(n, 300);
    assert_eq!(s.clumps().clumps.len(), 300);
    let st = s.particles();
    for i in 0..st.len() {
        for j in i + 1..st.len() {
            if st.clump[i] == st.clump[j] {
                continue;
            }
            let d = feedtwin_core::sdk::vec3::norm(feedtwin_core::sdk::vec3::sub(st.x[i], st.x[j]));
            assert!(d >= st.radius[i] + st.radius[j], "clumps overlap");
        }
    }
}

/// A particle a sink takes leaves the others moving exactly as if it had never been there, and
/// it forces no rebuild of the neighbour list: its row stays listed, frozen where it was taken,
/// until a rebuild the particles' own motion calls for compacts it away.
#[test]
fn a_taken_particle_touches_nothing_and_forces_no_rebuild() {
    let (r, skin) = (0.8e-3, 0.2e-3);
    let sphere = |x: f64, y: f64, vx: f64| SphereSpec {
        position: [x, y, 0.0],
        velocity: [vx, 0.0, 0.0],
        omega: [0.0; 3],
        radius: r,
        density: 1500.0,
        species: 0,
        tag: 0,
    };
    // `a` moves at 0.3 m/s towards `b`, listed half a skin away; `b` and `c` (which overlaps
    // `b`) move on at 0.6 m/s and enter the outlet in the first step. Had the frozen `b` stayed
    // touchable, `a` would reach it after about 330 of the 600 steps.
    let (xa, xb) = (0.008, 0.008 + 2.0 * r + 0.5 * skin);
    let run = |with_taken: bool| {
        let mut s = sim(1e-6);
        s.add_sink(Sink {
            name: "outlet".into(),
            region: SinkRegion::Box(Aabb::new([xb + 1e-7, 0.0, -0.05], [0.02, 0.02, 0.05])),
        });
        let a = s.add_sphere(&sphere(xa, 0.005, 0.3)).unwrap();
        if with_taken {
            s.add_sphere(&sphere(xb, 0.005, 0.6)).unwrap();
            s.add_sphere(&sphere(xb, 0.005 + 1.9 * r, 0.6)).unwrap();
        }
        s.run(1).unwrap();
        let (taken, built) = (s.sink_log().len(), s.stats().rebuilds);
        s.run(600).unwrap();
        let st = s.particles();
        let k = st.row(a).unwrap();
        let rebuilt = s.stats().rebuilds - built;
        (st.x[k], st.v[k], taken, rebuilt, st.len())
    };
    let (x1, v1, ..) = run(false);
    let (x2, v2, taken, rebuilt, rows) = run(true);
    assert_eq!(
        taken, 2,
        "both should have entered the outlet in the first step"
    );
    assert_eq!(rebuilt, 0, "a sink forced a rebuild");
    assert_eq!(rows, 3, "the taken rows wait for the next rebuild");
    assert!(
        x2[0] > xb - 2.0 * r,
        "`a` should have passed where it would touch `b`"
    );
    // Bit for bit: `a` feels its weight alone, as when it was alone.
    assert_eq!((x1, v1), (x2, v2));
}

/// Particles falling through an outlet are logged with their mass: inserted = inside + removed,
/// exactly (docs/VERIFICATION.md, mass balance), and the log is in time order.
#[test]
fn sink_mass_balance_is_exact() {
    let mut s = sim(2e-6);
    s.add_sink(Sink {
        name: "outlet".into(),
        region: SinkRegion::Below {
            axis: 2,
            value: -0.01,
        },
    });
    let region = Aabb::new([0.0, 0.0, 0.0], [0.02, 0.02, 0.02]);
    let n = Factory::new(
        region,
        ParticleTemplate::Sphere {
            radius: 0.8e-3,
            spread: 0.2,
            density: 1500.0,
        },
        0,
        1,
    )
    .insert(&mut s, 200, |_| 0)
    .unwrap();
    let st = s.particles();
    let m_in: f64 = (0..st.len()).map(|k| st.own_mass[k]).sum();
    s.run(40_000).unwrap();
    let st = s.particles();
    let inside: f64 = (0..st.len())
        .filter(|&k| st.alive[k] != 0)
        .map(|k| st.own_mass[k])
        .sum();
    let out: f64 = s.sink_log().iter().map(|r| r.mass).sum();
    assert!(
        s.sink_log().len() > n / 2,
        "most particles should have left: {}",
        s.sink_log().len()
    );
    assert_eq!(s.sink_log().len() + st.alive_count(), n);
    assert!(
        (m_in - inside - out).abs() <= 1e-15 * m_in,
        "mass balance: {m_in} vs {inside} + {out}"
    );
    assert!(s.sink_log().windows(2).all(|w| w[0].time <= w[1].time));
}

/// A time step above the allowed fraction of the Rayleigh time is refused with a message that
/// names the fraction and the override.
#[test]
fn time_step_guard_names_the_limit_and_the_override() {
    let mut s = sim(1e-4);
    s.add_sphere(&SphereSpec::at_rest([0.01, 0.01, 0.0], 0.5e-3, 1500.0, 0))
        .unwrap();
    let e = s.check_time_step().unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, Error::TimeStepTooLarge { .. }));
    assert!(
        msg.contains("max_rayleigh_fraction") && msg.contains("Rayleigh time"),
        "{msg}"
    );
    assert!(matches!(s.step(), Err(Error::TimeStepTooLarge { .. })));
}

/// A particle that leaves the domain stops the run and is named.
#[test]
fn leaving_the_domain_stops_the_run() {
    let mut s = sim(1e-6);
    let mut p = SphereSpec::at_rest([0.01, 0.01, 0.0], 0.5e-3, 1500.0, 0);
    p.velocity = [0.0, 0.0, -50.0];
    let id = s.add_sphere(&p).unwrap();
    let err = s.run(2000).unwrap_err();
    match err {
        Error::OutsideDomain { id: got, .. } => assert_eq!(got, id),
        e => panic!("unexpected {e}"),
    }
}

/// A particle moving more than the allowed fraction of its radius per step is runaway.
#[test]
fn runaway_velocity_stops_the_run() {
    let mut s = sim(1e-6);
    let mut p = SphereSpec::at_rest([0.01, 0.01, 0.0], 0.5e-3, 1500.0, 0);
    p.velocity = [0.0, 0.0, 1.0e3];
    s.add_sphere(&p).unwrap();
    assert!(matches!(s.step(), Err(Error::Runaway { .. })));
}

/// A NaN velocity is reported as non-finite, with the particle id.
#[test]
fn non_finite_state_stops_the_run() {
    let mut s = sim(1e-6);
    let id = s
        .add_sphere(&SphereSpec::at_rest([0.01, 0.01, 0.0], 0.5e-3, 1500.0, 0))
        .unwrap();
    s.step().unwrap();
    s.set_velocity(id, [f64::NAN, 0.0, 0.0], [0.0; 3]);
    match s.step() {
        Err(Error::NonFinite { id: got, .. }) => assert_eq!(got, id),
        r => panic!("unexpected {r:?}"),
    }
}

/// VTK files have the legacy header, as many points as particles and every attribute array.
#[test]
fn vtk_particles_and_walls_are_well_formed() {
    let mut s = sim(1e-6);
    s.add_body(Body::new(
        "floor",
        Shape::Plane {
            point: [0.0; 3],
            normal: [0.0, 0.0, 1.0],
        },
        0,
    ))
    .unwrap();
    for k in 0..5 {
        s.add_sphere(&SphereSpec::at_rest(
            [0.002 + 0.003 * k as f64, 0.01, 0.01],
            0.5e-3,
            1500.0,
            0,
        ))
        .unwrap();
    }
    s.step().unwrap();
    let dir = std::env::temp_dir().join(format!("feedtwin-vtk-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("particles.vtk");
    feedtwin_core::io::vtk::write_particles(&s, &p).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.starts_with("# vtk DataFile Version 3.0"));
    assert!(text.contains("POINTS 5 double"));
    for a in [
        "SCALARS id int",
        "SCALARS radius double",
        "SCALARS species int",
        "SCALARS tag int",
        "VECTORS velocity double",
    ] {
        assert!(text.contains(a), "missing {a}");
    }
    let w = dir.join("walls.vtk");
    feedtwin_core::io::vtk::write_walls(&s, &w).unwrap();
    let text = std::fs::read_to_string(&w).unwrap();
    assert!(text.contains("POLYGONS 2 8"));
    std::fs::remove_dir_all(&dir).ok();
}
