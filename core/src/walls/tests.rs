//! Tests of the wall shapes: bounds, gaps and closest points of planes, cylinders and meshes.

use super::*;

/// A bent strip of triangles off the z axis, so that its box and swept cylinder are both
/// tight somewhere and loose elsewhere.
fn strip() -> Arc<TriMeshWall> {
    let mut v = Vec::new();
    for k in 0..8 {
        let t = 0.1 * k as f64;
        v.push([0.02 + 0.01 * t.cos(), 0.01 * t.sin(), 0.0]);
        v.push([0.02 + 0.01 * t.cos(), 0.01 * t.sin(), 0.004 + 0.002 * t]);
    }
    let t = (0..7u32)
        .flat_map(|k| {
            [
                [2 * k, 2 * k + 2, 2 * k + 1],
                [2 * k + 1, 2 * k + 2, 2 * k + 3],
            ]
        })
        .collect();
    Arc::new(TriMeshWall::new(v, t).unwrap())
}

/// Skipping far bodies in [`Body::candidates`] must not drop a triangle: the list equals
/// the mesh's own test of every triangle, for a fixed and a turned rotating mesh, at points
/// inside, near and beyond the box and the swept cylinder.
#[test]
fn skipping_far_bodies_keeps_every_candidate() {
    let domain = Aabb::new([-0.1; 3], [0.1; 3]);
    let fixed = Body::new("fixed", Shape::Mesh(strip()), 0);
    let mut turning = Body::new("turning", Shape::Mesh(strip()), 0).with_motion(Motion::Rotating {
        origin: [0.0; 3],
        axis: [0.0, 0.0, 1.0],
        omega: 3.0,
    });
    turning.set_angle(0.7);
    let (r, range) = (0.0015, 0.0005);
    let mut skipped = 0;
    for mut body in [fixed, turning] {
        body.prepare(&domain);
        let Shape::Mesh(m) = body.shape.clone() else {
            unreachable!()
        };
        for i in 0..24 {
            for j in 0..24 {
                for k in 0..6 {
                    let p = [
                        -0.04 + 0.08 * i as f64 / 23.0,
                        -0.04 + 0.08 * j as f64 / 23.0,
                        -0.004 + 0.004 * k as f64,
                    ];
                    let mut got = Vec::new();
                    body.candidates(p, r, range, &mut got);
                    let mut all = Vec::new();
                    m.candidates_brute_force(body.to_body(p), r + range, &mut all);
                    assert_eq!(got.iter().map(|c| c.0).collect::<Vec<_>>(), all, "at {p:?}");
                    skipped += body.beyond(p, r + range) as usize;
                }
            }
        }
    }
    // The test means something only if most points are skipped and some are not.
    assert!(
        skipped > 4000 && skipped < 2 * 24 * 24 * 6,
        "{skipped} skipped"
    );
}

/// A turned analytic screw body against a fine mesh of the same screw on the same motion:
/// at points around it, the nearest contact distances agree within the mesh's facet error
/// (R(1 − cos(π/1024)) = 0.05 µm on the circles, hΔρΔθ/4ρ = 0.6 µm on the flanks), the
/// body's far-body skip never drops a feature, and the two surfaces have different
/// fingerprints.
#[test]
fn a_turned_analytic_screw_matches_its_fine_mesh() {
    let domain = Aabb::new([-0.1; 3], [0.2; 3]);
    let sc = screw::test_screw([0.0, 0.015, 0.0], [0.0, 1.0, 0.0], 0.06, 0.01).unwrap();
    let (v, t) = sc.tessellate(1024, 8);
    let motion = Motion::Rotating {
        origin: [0.0, 0.015, 0.0],
        axis: [1.0, 0.0, 0.0],
        omega: 25.0,
    };
    let mut exact = Body::new("exact", Shape::Screw(Arc::new(sc)), 0).with_motion(motion);
    let mesh = Arc::new(TriMeshWall::new(v, t).unwrap());
    let mut faceted = Body::new("mesh", Shape::Mesh(mesh.clone()), 0).with_motion(motion);
    assert_ne!(exact.fingerprint(), faceted.fingerprint());
    for b in [&mut exact, &mut faceted] {
        b.prepare(&domain);
        b.set_angle(1.3);
    }
    let (r, range) = (0.0015, 0.0006);
    let nearest = |b: &Body, p: Vec3, features: &[(u32, f64)]| {
        let q = b.to_body(p);
        features
            .iter()
            .filter_map(|&(f, _)| b.contact(f, q, r, range).map(|c| r - c.0.delta))
            .fold(f64::INFINITY, f64::min)
    };
    let (mut compared, mut skipped) = (0, 0);
    for i in 0..40 {
        for j in 0..16 {
            for k in 0..16 {
                let p = [
                    -0.005 + 0.07 * i as f64 / 39.0,
                    0.015 - 0.013 + 0.026 * j as f64 / 15.0,
                    -0.013 + 0.026 * k as f64 / 15.0,
                ];
                let mut fe = Vec::new();
                exact.candidates(p, r, range, &mut fe);
                let mut all = Vec::new();
                let Shape::Screw(s) = &exact.shape else {
                    unreachable!()
                };
                s.candidates(exact.to_body(p), r + range, &mut all);
                assert_eq!(fe, all, "the skip dropped a feature at {p:?}");
                skipped += exact.beyond(p, r + range) as usize;
                let mut fm = Vec::new();
                faceted.candidates(p, r, range, &mut fm);
                let (de, dm) = (nearest(&exact, p, &fe), nearest(&faceted, p, &fm));
                // Centres inside the solid have no mesh counterpart (one-sided triangles).
                if de.is_finite() && dm.is_finite() && de > 0.0 {
                    assert!(
                        (de - dm).abs() < 1e-6,
                        "{de} against the mesh's {dm} at {p:?}"
                    );
                    compared += 1;
                } else if de > 0.0 && de.min(dm) < r + range - 2e-6 {
                    panic!("one surface in reach, the other not: {de} and {dm} at {p:?}");
                }
            }
        }
    }
    assert!(
        compared > 1000 && skipped > 0,
        "{compared} compared, {skipped} skipped"
    );
}

#[test]
fn a_screw_turning_about_its_axis_moves_no_faster_than_its_bound() {
    // The bound of the list refresh: the distance of a point from each feature of a turning
    // exact screw changes per step by at most `surface_step_near`, h per radian turned away
    // from the ends (the flight moves as a translation along the axis), the tip speed near
    // them. Checked by turning the screw on a grid of points through and around it.
    let domain = Aabb::new([-0.1; 3], [0.2; 3]);
    let sc = screw::test_screw([0.0, 0.015, 0.0], [0.0, 1.0, 0.0], 0.06, 0.01).unwrap();
    let h = 0.02 / std::f64::consts::TAU;
    let (omega, dt) = (25.0, 2e-3);
    let motion = Motion::Rotating {
        origin: [0.0, 0.015, 0.0],
        axis: [1.0, 0.0, 0.0],
        omega,
    };
    let mut b = Body::new("screw", Shape::Screw(Arc::new(sc)), 0).with_motion(motion);
    b.prepare(&domain);
    assert_eq!(b.screw_lead.map(|l| l.0), Some(h));
    let within = 0.003;
    let dist = |b: &Body, f: u32, p: Vec3| {
        let Shape::Screw(sc) = &b.shape else {
            unreachable!()
        };
        sc.nearest(f, b.to_body(p), 0.02).map(|c| c.0)
    };
    let (mut lead, mut tip) = (0, 0);
    for i in 0..60 {
        for j in 0..9 {
            for k in 0..9 {
                let p = [
                    -0.004 + 0.068 * i as f64 / 59.0,
                    0.015 - 0.012 + 0.024 * j as f64 / 8.0,
                    -0.012 + 0.024 * k as f64 / 8.0,
                ];
                let bound = b.surface_step_near(p, within, dt);
                if bound == omega * dt * h * (1.0 + 1e-9) {
                    lead += 1;
                } else if bound > 0.0 {
                    tip += 1;
                }
                for a in [0.3, 1.1, 2.9] {
                    let mut turned = b.clone();
                    turned.set_angle(a);
                    let mut next = turned.clone();
                    next.set_angle(a + omega * dt);
                    for f in [screw::CORE, screw::FLIGHT] {
                        // Outside the solid, where the distance is the Euclidean one
                        // the bound is about (inside, an entry is in contact anyway).
                        if let (Some(d0), Some(d1)) = (dist(&turned, f, p), dist(&next, f, p))
                            && d0.min(d1) < within
                            && d0.min(d1) > 0.0
                        {
                            assert!(
                                (d1 - d0).abs() <= bound + 1e-15,
                                "feature {f} at {p:?}, angle {a}: moved {} past {bound}",
                                (d1 - d0).abs()
                            );
                        }
                    }
                }
            }
        }
    }
    assert!(
        lead > 500 && tip > 100,
        "{lead} points at the lead bound, {tip} at the tip's"
    );
}
