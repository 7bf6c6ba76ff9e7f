//! Triangle-mesh walls: the BVH candidate search against brute force, one contact per touching
//! region at faces, edges and vertices (flat, convex, concave and shallow concave meshes), tangential history
//! carried across triangle edges, and STL round trips.
//!
//! Material: E = 10⁷ Pa, ν = 0.3, ρ = 2500 kg/m³, sphere R = 5 mm (the wall has the same
//! material). Analytical references: Hertz, F = 4/3 E* √R δ^{3/2}, so a sphere resting under
//! gravity has δ = (3 m g / (4 E* √R))^{2/3}; a sphere against an edge or a vertex is a sphere
//! against a point (the law takes R* = R for every wall contact).

use feedtwin_contact_sdk::vec3::{self, Vec3};
use feedtwin_contact_sdk::{Interaction, MaterialTable, Species};
use feedtwin_core::walls::mesh::{self, StlFormat};
use feedtwin_core::{
    Aabb, Body, ParticleId, Shape, Simulation, SimulationBuilder, SphereSpec, walls::TriMeshWall,
};
use std::sync::Arc;

const R: f64 = 0.005;
const RHO: f64 = 2500.0;
const G: f64 = 9.81;
const DT: f64 = 2e-5;

fn table(restitution: f64, mu: f64) -> MaterialTable {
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
            ..Default::default()
        },
    )
    .unwrap()
}

fn e_star() -> f64 {
    table(0.5, 0.0).pair_constants()[0].e_star
}

fn mass() -> f64 {
    RHO * 4.0 / 3.0 * std::f64::consts::PI * R * R * R
}

fn hertz(delta: f64) -> f64 {
    4.0 / 3.0 * e_star() * R.sqrt() * delta.powf(1.5)
}

/// Static Hertz overlap under the sphere's weight.
fn delta_rest() -> f64 {
    (3.0 * mass() * G / (4.0 * e_star() * R.sqrt())).powf(2.0 / 3.0)
}

fn sim(restitution: f64, mu: f64, gravity: Vec3) -> Simulation {
    let m = table(restitution, mu);
    let law = Arc::new(feedtwin_hertz_mindlin::hertz_mindlin(&m));
    let mut s = SimulationBuilder::new(m, law, Aabb::new([-0.1, -0.1, -0.1], [0.1, 0.1, 0.1]), DT)
        .gravity(gravity)
        .skin(0.2 * R)
        .build()
        .unwrap();
    s.check_time_step().unwrap();
    s
}

fn add_sphere(s: &mut Simulation, x: Vec3, v: Vec3) -> ParticleId {
    let mut spec = SphereSpec::at_rest(x, R, RHO, 0);
    spec.velocity = v;
    s.add_sphere(&spec).unwrap()
}

/// Sum of the wall normal forces and the number of wall contacts.
fn wall_load(s: &Simulation) -> (f64, usize) {
    s.wall_contacts()
        .fold((0.0, 0), |(f, n), (_, _, fnn)| (f + fnn, n + 1))
}

/// Grid origin and spacing: an offset origin so that vertex coordinates are rounded.
const O: Vec3 = [-0.0537, -0.0461, 0.0123];
const H: f64 = 0.01;

fn grid_vertex(i: usize, j: usize) -> Vec3 {
    [O[0] + i as f64 * H, O[1] + j as f64 * H, O[2]]
}

/// A flat square of n × n cells at z = O[2], each split along its (i,j)-(i+1,j+1) diagonal:
/// 2n² triangles, every interior vertex shared by six.
fn grid(n: usize) -> TriMeshWall {
    let mut v = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            v.push(grid_vertex(i, j));
        }
    }
    let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    let mut t = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            t.push([a, b, c]);
            t.push([a, c, d]);
        }
    }
    TriMeshWall::new(v, t).unwrap()
}

fn mesh_body(m: TriMeshWall) -> Body {
    Body::new("mesh", Shape::Mesh(Arc::new(m)), 0)
}

fn floor_plane() -> Body {
    Body::new(
        "floor",
        Shape::Plane {
            point: [0.0, 0.0, O[2]],
            normal: [0.0, 0.0, 1.0],
        },
        0,
    )
}

/// Settles a sphere placed at (x, y) on `body` for 0.1 s (e = 0.3); returns its overlap, the
/// wall normal force and the number of wall contacts.
fn settle_on(body: Body, x: f64, y: f64) -> (f64, f64, usize, Vec3) {
    let mut s = sim(0.3, 0.5, [0.0, 0.0, -G]);
    s.add_body(body).unwrap();
    let id = add_sphere(&mut s, [x, y, O[2] + R - delta_rest()], [0.0; 3]);
    s.run(5000).unwrap();
    let st = s.particles();
    let p = st.x[st.row(id).unwrap()];
    let (f, n) = wall_load(&s);
    (R - (p[2] - O[2]), f, n, p)
}

/// (a) On a face, exactly on a grid edge, on a diagonal edge and on a vertex shared by six
/// triangles, a sphere settles as on the analytic plane: one contact, F = m g and δ = the Hertz
/// static overlap, both to 10⁻⁶ relative; no sideways drift (10⁻¹² m).
#[test]
fn resting_sphere_on_faces_edges_and_vertices_matches_plane() {
    let mg = mass() * G;
    let d0 = delta_rest();
    let v55 = grid_vertex(5, 5);
    let v65 = grid_vertex(6, 5);
    let v66 = grid_vertex(6, 6);
    let spots = [
        ("face", [v55[0] + 0.7 * H, v55[1] + 0.2 * H]),
        ("grid edge", [0.5 * (v55[0] + v65[0]), v55[1]]),
        (
            "diagonal edge",
            [0.5 * (v55[0] + v66[0]), 0.5 * (v55[1] + v66[1])],
        ),
        ("vertex", [v55[0], v55[1]]),
    ];
    let (dp, fp, np, _) = settle_on(floor_plane(), spots[0].1[0], spots[0].1[1]);
    assert_eq!(np, 1);
    assert!((fp - mg).abs() / mg < 1e-6, "plane: F = {fp}, m g = {mg}");
    assert!((dp - d0).abs() / d0 < 1e-6, "plane: δ = {dp}, Hertz {d0}");
    for (name, [x, y]) in spots {
        let (d, f, n, p) = settle_on(mesh_body(grid(10)), x, y);
        assert_eq!(n, 1, "{name}: {n} contacts");
        assert!((f - mg).abs() / mg < 1e-6, "{name}: F = {f}, m g = {mg}");
        assert!((d - dp).abs() / dp < 1e-6, "{name}: δ = {d}, plane {dp}");
        assert!(
            (p[0] - x).abs() < 1e-12 && (p[1] - y).abs() < 1e-12,
            "{name}: drifted to {p:?}"
        );
    }
}

/// (b) Frictionless sliding at 0.3 m/s across the triangulated floor (along the diagonals
/// through vertices, exactly along a grid line, and at a generic angle): no contact at an edge
/// or vertex pushes sideways or up, so the horizontal velocity changes by less than 10⁻⁹ of
/// itself and the vertical speed stays below 10⁻⁶ m/s (the sphere starts at the Hertz rest
/// overlap). The sphere crosses about 20 edges and 7 vertices on the diagonal path.
#[test]
fn frictionless_slide_across_edges_keeps_its_speed() {
    let speed = 0.3;
    let start = grid_vertex(1, 1);
    for (name, dir, y_off) in [
        ("diagonal", [1.0f64, 1.0], 0.0),
        ("along grid line", [1.0, 0.0], 0.0),
        ("generic", [1.0, 0.37], 0.13 * H),
    ] {
        let l = dir[0].hypot(dir[1]);
        let v0 = [speed * dir[0] / l, speed * dir[1] / l, 0.0];
        let mut s = sim(0.3, 0.0, [0.0, 0.0, -G]);
        s.add_body(mesh_body(grid(10))).unwrap();
        let id = add_sphere(
            &mut s,
            [start[0], start[1] + y_off, O[2] + R - delta_rest()],
            v0,
        );
        let mut max_vz: f64 = 0.0;
        let mut max_dvh: f64 = 0.0;
        let mut max_contacts = 0;
        // 0.22 s: about 0.066 m, inside the 0.1 m square.
        for _ in 0..11_000 {
            s.step().unwrap();
            let st = s.particles();
            let v = st.v[st.row(id).unwrap()];
            max_vz = max_vz.max(v[2].abs());
            max_dvh = max_dvh.max(vec3::norm([v[0] - v0[0], v[1] - v0[1], 0.0]));
            max_contacts = max_contacts.max(wall_load(&s).1);
        }
        assert_eq!(max_contacts, 1, "{name}: more than one contact at a time");
        assert!(max_dvh / speed < 1e-9, "{name}: |Δv_h| = {max_dvh:e} m/s");
        assert!(max_vz < 1e-6, "{name}: |v_z| up to {max_vz:e} m/s");
    }
}

/// One step from rest without gravity or damping (e = 1, μ = 0); returns the wall force on the
/// sphere, its position after the step and the number of contacts.
fn press(body: Body, x: Vec3) -> (Vec3, Vec3, usize) {
    let mut s = sim(1.0, 0.0, [0.0; 3]);
    s.add_body(body).unwrap();
    let id = add_sphere(&mut s, x, [0.0; 3]);
    s.step().unwrap();
    let st = s.particles();
    let k = st.row(id).unwrap();
    (st.force[k], st.x[k], wall_load(&s).1)
}

/// Asserts that `f` is the Hertz force of a sphere at `x` against the point `c`, directed from
/// `c` to `x`, to 10⁻⁹ relative.
fn assert_point_force(name: &str, f: Vec3, x: Vec3, c: Vec3) {
    let d = vec3::sub(x, c);
    let dist = vec3::norm(d);
    let expect = vec3::scale(d, hertz(R - dist) / dist);
    let err = vec3::norm(vec3::sub(f, expect)) / vec3::norm(expect);
    assert!(
        err < 1e-9,
        "{name}: force {f:?}, expected {expect:?} ({err:e})"
    );
}

/// (c) A roof of two triangles (slopes 30°) pressed at its ridge from a direction inside the
/// edge's normal cone (12° off vertical, between the face normals at ±30°), and a pyramid
/// (45° faces) pressed at its apex from 12.6° off vertical: exactly one contact each, whose force
/// is that of a sphere against the ridge point or the apex at that distance (δ = 10⁻⁵ m).
#[test]
fn convex_edge_and_vertex_give_one_point_contact() {
    let l = 0.05;
    let a = 30f64.to_radians();
    let roof = TriMeshWall::new(
        vec![
            [0.0, -l, 0.0],
            [0.0, l, 0.0],
            [-l * a.cos(), 0.0, -l * a.sin()],
            [l * a.cos(), 0.0, -l * a.sin()],
        ],
        vec![[0, 1, 2], [0, 3, 1]],
    )
    .unwrap();
    let b = 0.4 * a;
    let ridge = [0.0, 0.01, 0.0];
    let x = vec3::axpy(ridge, R - 1e-5, [b.sin(), 0.0, b.cos()]);
    let (f, x1, n) = press(mesh_body(roof), x);
    assert_eq!(n, 1, "roof: {n} contacts");
    assert_point_force("roof", f, x1, [0.0, x1[1], 0.0]);

    let apex = [0.0, 0.0, 0.0];
    let pyramid = TriMeshWall::new(
        vec![apex, [l, -l, -l], [l, l, -l], [-l, l, -l], [-l, -l, -l]],
        vec![[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]],
    )
    .unwrap();
    let dir = [0.2, 0.1, 1.0];
    let x = vec3::scale(dir, (R - 1e-5) / vec3::norm(dir));
    let (f, x1, n) = press(mesh_body(pyramid), x);
    assert_eq!(n, 1, "pyramid: {n} contacts");
    assert_point_force("pyramid", f, x1, apex);
}

/// (d) A concave corner: a floor and a wall at right angles in one mesh (two triangles each,
/// sharing the corner edge). A sphere touching both with δ = 10⁻⁵ m (wall) and 2·10⁻⁵ m (floor)
/// gets two contacts, with Hertz forces along +x and +z (10⁻⁹ relative).
#[test]
fn concave_corner_gives_two_contacts() {
    let l = 0.05;
    let m = TriMeshWall::new(
        vec![
            [0.0, -l, 0.0],
            [0.0, l, 0.0],
            [l, l, 0.0],
            [l, -l, 0.0],
            [0.0, l, l],
            [0.0, -l, l],
        ],
        vec![[0, 3, 2], [0, 2, 1], [0, 1, 4], [0, 4, 5]],
    )
    .unwrap();
    let x = [R - 1e-5, 0.003, R - 2e-5];
    let (f, x1, n) = press(mesh_body(m), x);
    assert_eq!(n, 2, "{n} contacts");
    let expect = [hertz(R - x1[0]), 0.0, hertz(R - x1[2])];
    let err = vec3::norm(vec3::sub(f, expect)) / vec3::norm(expect);
    assert!(err < 1e-9, "force {f:?}, expected {expect:?} ({err:e})");
}

/// (e) A shallow concave join, as between two facets of a 32-segment trough (11.25°): a floor
/// (x < 0) and a face rising from x = 0. A sphere pressed into both, over the join (its centre
/// projects into the interior of both faces: a face point on each), touches one curved surface:
/// exactly one contact, the deeper face's, with the Hertz force along that face's normal
/// (10⁻⁹ relative). Two contacts would nearly double the force there, and a sphere crossing
/// into that sliver would feel the wall's push jump.
#[test]
fn shallow_concave_join_gives_one_contact() {
    let (l, a) = (0.05, 11.25f64.to_radians());
    let (c, s) = (a.cos(), a.sin());
    let m = TriMeshWall::new(
        vec![
            [-l, -l, 0.0],
            [0.0, -l, 0.0],
            [0.0, l, 0.0],
            [-l, l, 0.0],
            [l * c, -l, l * s],
            [l * c, l, l * s],
        ],
        vec![[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]],
    )
    .unwrap();
    let normal_b = [-s, 0.0, c];
    let x = [-2e-4, 0.003, R - 1e-4];
    // Both faces overlap the sphere and hold its projection: the join's sliver.
    assert!(x[0] < 0.0 && x[0] * c + x[2] * s > 0.0);
    assert!(vec3::dot(x, normal_b) < R);
    let (f, x1, n) = press(mesh_body(m), x);
    assert_eq!(n, 1, "{n} contacts");
    let dist_b = vec3::dot(x1, normal_b);
    assert!(dist_b < x1[2], "the rising face is the deeper");
    let expect = vec3::scale(normal_b, hertz(R - dist_b));
    let err = vec3::norm(vec3::sub(f, expect)) / vec3::norm(expect);
    assert!(err < 1e-9, "force {f:?}, expected {expect:?} ({err:e})");
}

/// Tangential history across an edge: a sphere resting on the floor (μ = 50, so it sticks) is
/// dragged at 0.01 m/s without rotation across the edge between two triangles. The Mindlin
/// spring grows steadily (F_t ≈ 8 G* a u t); when the contact moves to the next triangle, halfway
/// along, its history moves with it, so |F_t| never drops (by more than 10⁻³ relative per step)
/// and ends between 0.7 and 1 times the spring estimate.
#[test]
fn tangential_force_is_continuous_across_an_edge() {
    let mut s = sim(0.3, 50.0, [0.0, 0.0, -G]);
    s.add_body(mesh_body(grid(10))).unwrap();
    let edge_x = grid_vertex(6, 5)[0];
    let y = grid_vertex(6, 5)[1] + 0.3 * H;
    let x0 = edge_x - 5.5e-5;
    let id = add_sphere(&mut s, [x0, y, O[2] + R - delta_rest()], [0.0; 3]);
    let u = 0.01;
    let mut prev: f64 = 0.0;
    let mut crossed = false;
    let mut ft = 0.0;
    for step in 0..600 {
        let k = s.particles().row(id).unwrap();
        let vz = s.particles().v[k][2];
        s.set_velocity(id, [u, 0.0, vz], [0.0; 3]);
        s.step().unwrap();
        let st = s.particles();
        let k = st.row(id).unwrap();
        ft = st.force[k][0].abs();
        assert!(
            ft >= prev * (1.0 - 1e-3),
            "step {step}: |F_t| fell from {prev} to {ft} at x - edge = {:e}",
            st.x[k][0] - edge_x
        );
        assert_eq!(wall_load(&s).1, 1);
        prev = ft;
        crossed |= st.x[k][0] > edge_x + 2e-5;
    }
    assert!(crossed, "the sphere should have crossed the edge");
    let st = s.particles();
    let travel = st.x[st.row(id).unwrap()][0] - x0;
    let pc = table(0.3, 50.0).pair_constants()[0];
    let a = (R * delta_rest()).sqrt();
    let estimate = 8.0 * pc.g_star * a * travel;
    // The estimate takes the slip speed as u; the contact torque spins the sphere up within
    // each step (it is reset to zero only before the step), which lowers the slip speed at the
    // contact by up to a third. A spring reset at the edge (halfway) would give at most 0.5.
    assert!(
        ft < estimate && ft > 0.7 * estimate,
        "|F_t| = {ft}, spring estimate {estimate}"
    );
}

/// Tiny deterministic generator for sample points.
fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

/// A wavy 70 × 70 grid (9800 triangles) over [0, 0.7]², so that boxes overlap in z.
fn wavy(n: usize) -> TriMeshWall {
    let h = 0.7 / n as f64;
    let mut v = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (i as f64 * h, j as f64 * h);
            v.push([x, y, 0.02 * (20.0 * x).sin() * (17.0 * y).cos()]);
        }
    }
    let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    let mut t = Vec::new();
    for j in 0..n {
        for i in 0..n {
            t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    TriMeshWall::new(v, t).unwrap()
}

/// The BVH query returns exactly the triangles the brute-force search finds (same order), for
/// 2000 random points near and away from a wavy surface, with search radii 1-30 mm.
#[test]
fn bvh_candidates_match_brute_force() {
    let m = wavy(70);
    let mut st = 7;
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let mut total = 0;
    for _ in 0..2000 {
        let q = [
            lcg(&mut st) * 0.8 - 0.05,
            lcg(&mut st) * 0.8 - 0.05,
            lcg(&mut st) * 0.1 - 0.05,
        ];
        let r = 0.001 + 0.029 * lcg(&mut st);
        a.clear();
        b.clear();
        m.candidates(q, r, &mut a);
        m.candidates_brute_force(q, r, &mut b);
        assert_eq!(a, b, "at {q:?}, r = {r}");
        total += a.len();
    }
    assert!(total > 1000, "the sample should find candidates: {total}");
}

/// Cost of one candidate query on a 9800-triangle mesh, hierarchy against brute force (run
/// with `--ignored --nocapture`; timings are printed, never asserted).
#[test]
#[ignore]
fn candidate_query_cost() {
    let m = wavy(70);
    let mut st = 11;
    let pts: Vec<Vec3> = (0..20_000)
        .map(|_| {
            let x = lcg(&mut st) * 0.7;
            let y = lcg(&mut st) * 0.7;
            [x, y, 0.02 * (20.0 * x).sin() * (17.0 * y).cos() + 0.004]
        })
        .collect();
    let r = 0.005 + 0.002;
    let boxes: Vec<(Vec3, Vec3)> = m
        .triangles()
        .iter()
        .map(|t| {
            let p = t.map(|v| m.vertices()[v as usize]);
            (
                [0, 1, 2].map(|k| p[0][k].min(p[1][k]).min(p[2][k])),
                [0, 1, 2].map(|k| p[0][k].max(p[1][k]).max(p[2][k])),
            )
        })
        .collect();
    let mut out = Vec::new();
    for round in 0..3 {
        let t = std::time::Instant::now();
        let mut n = 0;
        for &q in &pts {
            out.clear();
            m.candidates(q, r, &mut out);
            n += out.len();
        }
        let bvh = t.elapsed().as_secs_f64() / pts.len() as f64;
        let t = std::time::Instant::now();
        for &q in &pts[..500] {
            out.clear();
            m.candidates_brute_force(q, r, &mut out);
        }
        let brute = t.elapsed().as_secs_f64() / 500.0;
        // The loop this replaced: every triangle's box, then the exact test.
        let t = std::time::Instant::now();
        for &q in &pts[..500] {
            out.clear();
            for (k, (lo, hi)) in boxes.iter().enumerate() {
                if (0..3).any(|c| q[c] < lo[c] - r || q[c] > hi[c] + r) {
                    continue;
                }
                let c = m.closest(k as u32, q).unwrap();
                if vec3::norm2(vec3::sub(q, c.point)) < r * r {
                    out.push(k as u32);
                }
            }
        }
        let boxed = t.elapsed().as_secs_f64() / 500.0;
        println!(
            "round {round}: BVH {:.2} µs/query ({:.1} candidates), box loop {:.1} µs/query, \
             exact test of every triangle {:.1} µs/query",
            bvh * 1e6,
            n as f64 / pts.len() as f64,
            boxed * 1e6,
            brute * 1e6
        );
    }
}

/// Corner coordinates of every triangle.
fn soup(m: &TriMeshWall) -> Vec<[Vec3; 3]> {
    m.triangles()
        .iter()
        .map(|t| t.map(|v| m.vertices()[v as usize]))
        .collect()
}

/// STL round trips: ASCII reproduces every coordinate exactly, binary to f32 precision
/// (10⁻⁷ relative); both merge the corners back to the original 121 vertices and 320 edges, so
/// the topology used for deduplication is intact. A binary file whose header starts with
/// "solid" is still read as binary, and corners 10⁻¹² m apart are merged.
#[test]
fn stl_round_trip() {
    let m = grid(10);
    let dir = std::env::temp_dir().join(format!("feedtwin-stl-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (format, tol) in [(StlFormat::Ascii, 0.0), (StlFormat::Binary, 1e-7)] {
        let p = dir.join(format!("grid-{format:?}.stl"));
        mesh::write_stl(&p, m.vertices(), m.triangles(), format).unwrap();
        let back = mesh::read_stl(&p).unwrap();
        assert_eq!(back.vertices().len(), 121, "{format:?}");
        assert_eq!(back.triangles().len(), 200, "{format:?}");
        assert_eq!(back.edge_count(), m.edge_count(), "{format:?}");
        for (a, b) in soup(&m).iter().zip(soup(&back).iter()) {
            for c in 0..3 {
                for k in 0..3 {
                    let scale = a[c][k].abs().max(1e-3);
                    assert!(
                        (a[c][k] - b[c][k]).abs() <= tol * scale,
                        "{format:?}: {} vs {}",
                        a[c][k],
                        b[c][k]
                    );
                }
            }
        }
    }
    // A binary file that starts with "solid" (some exporters do this).
    let p = dir.join("solid-header.stl");
    mesh::write_stl(&p, m.vertices(), m.triangles(), StlFormat::Binary).unwrap();
    let mut bytes = std::fs::read(&p).unwrap();
    bytes[..5].copy_from_slice(b"solid");
    std::fs::write(&p, &bytes).unwrap();
    assert_eq!(mesh::read_stl(&p).unwrap().triangles().len(), 200);
    // Nearly coincident corners are merged.
    let p = dir.join("near.stl");
    let v = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [1.0 + 1e-12, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0 - 1e-12, 0.0],
    ];
    mesh::write_stl(&p, &v, &[[0, 1, 2], [3, 4, 5]], StlFormat::Ascii).unwrap();
    let back = mesh::read_stl(&p).unwrap();
    assert_eq!(back.vertices().len(), 4);
    assert_eq!(back.edge_count(), 5);
    // A body's surface in the world frame: a rotated grid comes back rotated.
    let p = dir.join("body.stl");
    let mut body = mesh_body(grid(2));
    body.motion = feedtwin_core::Motion::Rotating {
        origin: [0.0; 3],
        axis: [0.0, 0.0, 1.0],
        omega: 1.0,
    };
    body.set_angle(std::f64::consts::FRAC_PI_2);
    let domain = Aabb::new([-0.1; 3], [0.1; 3]);
    feedtwin_core::walls::write_body_stl(&body, &domain, &p, StlFormat::Ascii).unwrap();
    let back = mesh::read_stl(&p).unwrap();
    assert_eq!(back.triangles().len(), 8);
    let v0 = back.vertices()[back.triangles()[0][0] as usize];
    let g0 = grid_vertex(0, 0);
    assert!(
        (v0[0] + g0[1]).abs() < 1e-15 && (v0[1] - g0[0]).abs() < 1e-15,
        "{v0:?}"
    );
    // Garbage is an error, not a panic.
    let p = dir.join("bad.stl");
    std::fs::write(&p, b"not an stl file").unwrap();
    assert!(mesh::read_stl(&p).is_err());
    std::fs::remove_dir_all(&dir).ok();
}
