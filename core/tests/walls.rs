//! Analytic and moving walls: a sphere resting on a plane of any orientation and against the
//! inside of a cylinder (F = m g, Hertz static overlap), a sphere carried by a rotating disc
//! mesh (v → ω × r), and a rotating blade that reaches a resting sphere only because the list
//! rebuild criterion accounts for wall motion.
//!
//! Material: E = 10⁷ Pa, ν = 0.3, ρ = 2500 kg/m³, sphere R = 5 mm, the walls of the same
//! material. The law takes R* = R for every wall contact (walls are locally flat to it), so the
//! static overlap under a load F is δ = (3 F / (4 E* √R))^{2/3} for planes and cylinders alike.

use feedtwin_contact_sdk::vec3::{self, Vec3};
use feedtwin_contact_sdk::{ContactLaw, Interaction, MaterialTable, Species};
use feedtwin_core::{
    Aabb, Body, Motion, ParticleId, Shape, Simulation, SimulationBuilder, SphereSpec,
    walls::TriMeshWall,
};
use std::sync::Arc;

const R: f64 = 0.005;
const RHO: f64 = 2500.0;
const G: f64 = 9.81;
const DT: f64 = 2e-5;

fn table(restitution: f64, mu: f64, mu_r: f64) -> MaterialTable {
    MaterialTable::single(
        Species {
            name: "p".into(),
            youngs_modulus: 1e7,
            poisson_ratio: 0.3,
            density: RHO,
        },
        Interaction {
            restitution,
            sliding_friction: mu,
            rolling_friction: mu_r,
            ..Default::default()
        },
    )
    .unwrap()
}

fn mass() -> f64 {
    RHO * 4.0 / 3.0 * std::f64::consts::PI * R * R * R
}

/// Static Hertz overlap under the sphere's weight.
fn delta_rest() -> f64 {
    let e_star = table(0.5, 0.0, 0.0).pair_constants()[0].e_star;
    (3.0 * mass() * G / (4.0 * e_star * R.sqrt())).powf(2.0 / 3.0)
}

fn build(m: MaterialTable, law: Arc<dyn ContactLaw>, gravity: Vec3) -> Simulation {
    let mut s = SimulationBuilder::new(m, law, Aabb::new([-0.1; 3], [0.1; 3]), DT)
        .gravity(gravity)
        .skin(0.2 * R)
        .build()
        .unwrap();
    s.check_time_step().unwrap();
    s
}

fn sim(restitution: f64, mu: f64, gravity: Vec3) -> Simulation {
    let m = table(restitution, mu, 0.0);
    let law = Arc::new(feedtwin_hertz_mindlin::hertz_mindlin(&m));
    build(m, law, gravity)
}

fn add_sphere(s: &mut Simulation, x: Vec3) -> ParticleId {
    s.add_sphere(&SphereSpec::at_rest(x, R, RHO, 0)).unwrap()
}

fn position(s: &Simulation, id: ParticleId) -> Vec3 {
    let st = s.particles();
    st.x[st.row(id).unwrap()]
}

fn velocity(s: &Simulation, id: ParticleId) -> Vec3 {
    let st = s.particles();
    st.v[st.row(id).unwrap()]
}

/// Sum of the wall normal forces and the number of wall contacts.
fn wall_load(s: &Simulation) -> (f64, usize) {
    s.wall_contacts()
        .fold((0.0, 0), |(f, n), (_, _, fnn)| (f + fnn, n + 1))
}

/// A sphere on a plane with normal (1, 2, 3)/√14 through (0.01, −0.02, 0.005), gravity along
/// −normal, settled for 0.1 s (e = 0.3): one contact, F = m g and δ = the Hertz static overlap
/// (10⁻⁶ relative), no drift along the plane (10⁻¹² m).
#[test]
fn sphere_rests_on_an_oblique_plane() {
    let n = vec3::scale([1.0, 2.0, 3.0], 1.0 / 14f64.sqrt());
    let p0 = [0.01, -0.02, 0.005];
    let mut s = sim(0.3, 0.5, vec3::scale(n, -G));
    s.add_body(Body::new(
        "plane",
        Shape::Plane {
            point: p0,
            normal: n,
        },
        0,
    ))
    .unwrap();
    let start = vec3::axpy(p0, R - delta_rest(), n);
    let id = add_sphere(&mut s, start);
    s.run(5000).unwrap();
    let mg = mass() * G;
    let (f, c) = wall_load(&s);
    assert_eq!(c, 1);
    assert!((f - mg).abs() / mg < 1e-6, "F = {f}, m g = {mg}");
    let x = position(&s, id);
    let gap = vec3::dot(vec3::sub(x, p0), n);
    let d0 = delta_rest();
    assert!(
        ((R - gap) - d0).abs() / d0 < 1e-6,
        "δ = {}, Hertz {d0}",
        R - gap
    );
    let slide = vec3::sub(
        vec3::sub(x, start),
        vec3::scale(n, vec3::dot(vec3::sub(x, start), n)),
    );
    assert!(vec3::norm(slide) < 1e-12, "slid by {slide:?}");
}

/// A sphere inside a vertical cylinder (radius 30 mm) under sideways gravity (−x), settled for
/// 0.1 s: one contact, F = m g (10⁻⁶ relative), centre at x = −(30 mm − R + δ) with δ the Hertz
/// static overlap (10⁻⁶ relative on δ), y and z unchanged (10⁻¹² m).
#[test]
fn sphere_rests_against_the_inside_of_a_cylinder() {
    let rc = 0.03;
    let mut s = sim(0.3, 0.5, [-G, 0.0, 0.0]);
    s.add_body(Body::new(
        "barrel",
        Shape::Cylinder {
            base: [0.0, 0.0, -0.05],
            axis: [0.0, 0.0, 1.0],
            radius: rc,
            length: 0.1,
            inside: true,
        },
        0,
    ))
    .unwrap();
    let d0 = delta_rest();
    let id = add_sphere(&mut s, [-(rc - R + d0), 0.0, 0.01]);
    s.run(5000).unwrap();
    let mg = mass() * G;
    let (f, c) = wall_load(&s);
    assert_eq!(c, 1);
    assert!((f - mg).abs() / mg < 1e-6, "F = {f}, m g = {mg}");
    let x = position(&s, id);
    let delta = R - (rc + x[0]);
    assert!((delta - d0).abs() / d0 < 1e-6, "δ = {delta}, Hertz {d0}");
    assert!(x[1].abs() < 1e-12 && (x[2] - 0.01).abs() < 1e-12, "{x:?}");
}

/// A flat disc of radius `rd` in z = 0: a fan of `seg` triangles around the centre and `rings`
/// − 1 rings of quads, each split in two.
fn disc(rd: f64, rings: usize, seg: usize) -> TriMeshWall {
    let mut v = vec![[0.0, 0.0, 0.0]];
    for k in 1..=rings {
        let r = rd * k as f64 / rings as f64;
        for j in 0..seg {
            let a = 2.0 * std::f64::consts::PI * j as f64 / seg as f64;
            v.push([r * a.cos(), r * a.sin(), 0.0]);
        }
    }
    let id = |k: usize, j: usize| (1 + (k - 1) * seg + j % seg) as u32;
    let mut t = Vec::new();
    for j in 0..seg {
        t.push([0, id(1, j), id(1, j + 1)]);
    }
    for k in 1..rings {
        for j in 0..seg {
            t.push([id(k, j), id(k + 1, j), id(k + 1, j + 1)]);
            t.push([id(k, j), id(k + 1, j + 1), id(k, j + 1)]);
        }
    }
    TriMeshWall::new(v, t).unwrap()
}

/// A sphere placed at rest on a disc mesh (radius 60 mm, 168 triangles) that turns about z at
/// Ω = 2 rad/s, 30 mm from the axis, μs = 0.5. Rolling resistance is needed: a sphere that
/// rolls freely on a turntable does not co-rotate but circles at 2/7 Ω about a moving centre
/// (classic result), so the law is Hertz–Mindlin with elastic–plastic rolling (Eq. 16 limit), μr = 0.2, well
/// above the Ω² r / g = 0.012 needed to hold the spin. After 1 s the sphere moves with the
/// disc: |v − Ω × r| < 1 % of |Ω × r|, still 30 ± 0.5 mm from the axis, and the angle it
/// turned lags the disc by less than 0.1 rad (the initial slip).
#[test]
fn rotating_disc_carries_a_sphere_around() {
    let omega = 2.0;
    let m = table(0.3, 0.5, 0.2);
    let law = Arc::new(feedtwin_hertz_mindlin::hertz_mindlin_rolling(&m));
    let mut s = build(m, law, [0.0, 0.0, -G]);
    let h = s
        .add_body(
            Body::new("disc", Shape::Mesh(Arc::new(disc(0.06, 4, 24))), 0).with_motion(
                Motion::Rotating {
                    origin: [0.0; 3],
                    axis: [0.0, 0.0, 1.0],
                    omega,
                },
            ),
        )
        .unwrap();
    let r0 = 0.03;
    let id = add_sphere(&mut s, [r0, 0.0, R - delta_rest()]);
    s.run(50_000).unwrap();
    let x = position(&s, id);
    let v = velocity(&s, id);
    let expect = [-omega * x[1], omega * x[0], 0.0];
    let err = vec3::norm(vec3::sub(v, expect)) / vec3::norm(expect);
    assert!(err < 0.01, "v = {v:?}, Ω × r = {expect:?} ({err})");
    let rho = x[0].hypot(x[1]);
    assert!((rho - r0).abs() < 5e-4, "radius {rho}");
    let lag = s.bodies()[h.0 as usize].angle - x[1].atan2(x[0]);
    assert!((0.0..0.1).contains(&lag), "lag {lag} rad");
    assert_eq!(wall_load(&s).1, 1);
}

/// A vertical blade mesh (two triangles, 5-60 mm from the axis, 20 mm high) turns about z at
/// 5 rad/s from −0.6 rad towards a sphere resting on a floor plane at angle 0, 30 mm out. The
/// sphere does not move until hit, so only the wall-motion term of the rebuild criterion
/// (bound radius × |ω| × time since the build against half the skin) brings the blade's
/// triangles into its candidate list. After 0.2 s (blade at +0.4 rad) the sphere must be ahead
/// of the blade, never deeper than 10 % of R into it, and moving at least half the blade speed.
#[test]
fn rotating_blade_reaches_a_resting_sphere() {
    let omega = 5.0;
    let mut s = sim(0.3, 0.3, [0.0, 0.0, -G]);
    s.add_body(Body::new(
        "floor",
        Shape::Plane {
            point: [0.0; 3],
            normal: [0.0, 0.0, 1.0],
        },
        0,
    ))
    .unwrap();
    let blade = TriMeshWall::new(
        vec![
            [0.005, 0.0, 0.0],
            [0.06, 0.0, 0.0],
            [0.06, 0.0, 0.02],
            [0.005, 0.0, 0.02],
        ],
        vec![[0, 1, 2], [0, 2, 3]],
    )
    .unwrap();
    let mut b = Body::new("blade", Shape::Mesh(Arc::new(blade)), 0).with_motion(Motion::Rotating {
        origin: [0.0; 3],
        axis: [0.0, 0.0, 1.0],
        omega,
    });
    b.set_angle(-0.6);
    let hb = s.add_body(b).unwrap();
    let id = add_sphere(&mut s, [0.03, 0.0, R - delta_rest()]);
    let mut min_gap = f64::INFINITY;
    for _ in 0..10_000 {
        s.step().unwrap();
        let a = s.bodies()[hb.0 as usize].angle;
        let x = position(&s, id);
        // Signed distance from the blade's plane, positive ahead of it.
        let gap = -a.sin() * x[0] + a.cos() * x[1];
        min_gap = min_gap.min(gap);
    }
    let a = s.bodies()[hb.0 as usize].angle;
    let x = position(&s, id);
    let v = velocity(&s, id);
    assert!(
        x[1].atan2(x[0]) > a,
        "sphere at {x:?} is behind the blade at {a} rad"
    );
    assert!(
        min_gap > 0.9 * R,
        "the sphere went {} m into the blade",
        R - min_gap
    );
    let speed = vec3::norm(v);
    assert!(speed > 0.5 * omega * 0.03, "speed {speed} m/s");
    assert!(s.stats().rebuilds > 10, "{:?}", s.stats());
}
