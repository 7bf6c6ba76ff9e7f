//! A body on a helical path (turning about its axis while the axis moves along itself, a
//! rheometer blade) and the load the particles put on a body: its pose and surface velocity
//! against the closed form, the load against Newton's third law, and the load on one and two
//! threads.
//!
//! Material: E = 10⁷ Pa, ν = 0.3, ρ = 2500 kg/m³, spheres R = 2 mm, Hertz–Mindlin with sliding
//! friction 0.5 and no rolling friction (so a wall contact puts no couple on the wall).

use feedtwin_contact_sdk::vec3::{self, Vec3};
use feedtwin_contact_sdk::{Interaction, MaterialTable, Species};
use feedtwin_core::{
    Aabb, Body, Motion, Shape, Simulation, SimulationBuilder, SphereSpec, walls::TriMeshWall,
};
use std::sync::Arc;

const R: f64 = 0.002;
const DT: f64 = 2e-5;
const OMEGA: f64 = 25.0;
const V: f64 = -0.1;
const ORIGIN: Vec3 = [0.001, -0.002, 0.009];

fn sim(threads: usize) -> Simulation {
    let m = MaterialTable::single(
        Species {
            name: "p".into(),
            youngs_modulus: 1e7,
            poisson_ratio: 0.3,
            density: 2500.0,
        },
        Interaction {
            restitution: 0.5,
            sliding_friction: 0.5,
            ..Default::default()
        },
    )
    .unwrap();
    let law = Arc::new(feedtwin_hertz_mindlin::hertz_mindlin(&m));
    let mut s = SimulationBuilder::new(m, law, Aabb::new([-0.1; 3], [0.1; 3]), DT)
        .gravity([0.0; 3])
        .skin(0.2 * R)
        .threads(threads)
        .build()
        .unwrap();
    s.check_time_step().unwrap();
    s
}

/// A flat blade in the plane through the z axis at angle zero, 3 to 30 mm from the axis and
/// 8 mm tall, tilted 30° about its radial line so that it pushes particles both ways.
fn blade() -> Shape {
    let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    let at = |r: f64, h: f64| vec3::add(ORIGIN, [r, -h * s, h * c]);
    let v = vec![
        at(0.003, -0.004),
        at(0.03, -0.004),
        at(0.03, 0.004),
        at(0.003, 0.004),
    ];
    Shape::Mesh(Arc::new(
        TriMeshWall::new(v, vec![[0, 1, 2], [0, 2, 3]]).unwrap(),
    ))
}

fn helical() -> Motion {
    Motion::Helical {
        origin: ORIGIN,
        axis: [0.0, 0.0, 1.0],
        omega: OMEGA,
        axial_speed: V,
    }
}

/// The closed form of a point `q` of the body frame after time `t` on the helix about the
/// vertical axis through `ORIGIN`: turned by ω t about it and moved by v t along it.
fn closed_form(q: Vec3, omega: f64, v: f64, t: f64) -> Vec3 {
    let (c, s) = ((omega * t).cos(), (omega * t).sin());
    let d = vec3::sub(q, ORIGIN);
    [
        ORIGIN[0] + c * d[0] - s * d[1],
        ORIGIN[1] + s * d[0] + c * d[1],
        ORIGIN[2] + d[2] + v * t,
    ]
}

/// After n steps the body's angle and shift are ω n dt and v n dt to rounding (1e-13 of the
/// value: they are computed from the step count, so they carry no summed drift), a body point
/// is where the closed form puts it (1e-12 m), and the surface velocity at a world point p is
/// ω ẑ × (p − o(t)) + v ẑ (1e-12 m/s); after the speeds change at step n, the pose goes on from
/// where it was with the new speeds.
#[test]
fn a_helical_body_follows_its_closed_form_path() {
    let mut s = sim(1);
    let h = s
        .add_body(Body::new("blade", blade(), 0).with_motion(helical()))
        .unwrap();
    let q = [0.02, 0.003, 0.011];
    let n = 7000u64;
    s.run(n).unwrap();
    let t = n as f64 * DT;
    let b = &s.bodies()[h.0 as usize];
    assert!(
        (b.angle - OMEGA * t).abs() <= 1e-13 * OMEGA * t,
        "{}",
        b.angle
    );
    assert!(
        (b.shift - V * t).abs() <= 1e-13 * (V * t).abs(),
        "{}",
        b.shift
    );
    let want = closed_form(q, OMEGA, V, t);
    assert!(vec3::norm(vec3::sub(b.to_world(q), want)) < 1e-12);
    assert!(vec3::norm(vec3::sub(b.to_body(want), q)) < 1e-12);
    let p = [0.015, -0.01, -0.02];
    let o = [ORIGIN[0], ORIGIN[1], ORIGIN[2] + V * t];
    let d = vec3::sub(p, o);
    let sv = [-OMEGA * d[1], OMEGA * d[0], V];
    assert!(vec3::norm(vec3::sub(b.surface_velocity(p), sv)) < 1e-12);
    assert_eq!(b.angular_velocity(), [0.0, 0.0, OMEGA]);
    // New speeds from step n: the point moves on from the closed-form pose at n.
    s.set_helical_speed(h, -10.0, 0.05);
    s.run(1000).unwrap();
    let t2 = 1000.0 * DT;
    let mid = closed_form(q, OMEGA, V, t);
    let want2 = closed_form(mid, -10.0, 0.05, t2);
    let b = &s.bodies()[h.0 as usize];
    assert!(vec3::norm(vec3::sub(b.to_world(q), want2)) < 1e-12);
}

/// Spheres far enough apart not to touch each other, a blade descending through them: at each
/// step without particle–particle contact the body's load is minus the sum of the forces on
/// the particles (only the blade touches them; no gravity), and its torque about the moving
/// axis point is minus the sum of (x − o) × F + τ over the particles (no rolling friction, so
/// the only couples are the contact forces' own), to 1e-12 of the largest force and torque
/// seen. The loads of every step are returned.
fn loads_checked(threads: usize) -> Vec<(Vec3, Vec3)> {
    let mut s = sim(threads);
    let h = s
        .add_body(Body::new("blade", blade(), 0).with_motion(helical()))
        .unwrap();
    // Spheres on a coarse spiral below the blade, 3R apart and more.
    for k in 0..24 {
        let a = 0.9 * k as f64;
        let r = 0.008 + 0.0008 * k as f64;
        let z = -0.0015 * k as f64;
        let x = [ORIGIN[0] + r * a.cos(), ORIGIN[1] + r * a.sin(), z];
        s.add_sphere(&SphereSpec::at_rest(x, R, 2500.0, 0)).unwrap();
    }
    let mut loads = Vec::new();
    let (mut checked, mut fmax, mut tmax) = (0, 0.0f64, 0.0f64);
    let mut worst: (f64, f64) = (0.0, 0.0);
    for _ in 0..6000 {
        s.step().unwrap();
        let load = s.body_load(h);
        loads.push(load);
        let st = s.stats();
        if st.wall_contacts == 0 || st.contacts > 0 {
            continue;
        }
        let (o, _) = s.bodies()[h.0 as usize].axis_now().unwrap();
        let p = s.particles();
        let (mut f, mut t) = ([0.0; 3], [0.0; 3]);
        for i in 0..p.len() {
            f = vec3::add(f, p.force[i]);
            t = vec3::add(
                t,
                vec3::add(vec3::cross(vec3::sub(p.x[i], o), p.force[i]), p.torque[i]),
            );
        }
        fmax = fmax.max(vec3::norm(f));
        tmax = tmax.max(vec3::norm(t));
        worst.0 = worst.0.max(vec3::norm(vec3::add(f, load.0)));
        worst.1 = worst.1.max(vec3::norm(vec3::add(t, load.1)));
        checked += 1;
    }
    assert!(
        checked >= 20 && fmax > 1e-3,
        "{checked} steps, largest force {fmax} N"
    );
    assert!(
        worst.0 <= 1e-12 * fmax,
        "force off by {} of {fmax}",
        worst.0
    );
    assert!(
        worst.1 <= 1e-12 * tmax,
        "torque off by {} of {tmax}",
        worst.1
    );
    loads
}

#[test]
fn the_body_load_is_the_reaction_of_the_wall_forces_on_any_thread_count() {
    let one = loads_checked(1);
    let two = loads_checked(2);
    assert_eq!(one, two);
}
