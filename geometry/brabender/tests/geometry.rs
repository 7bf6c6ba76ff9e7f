//! The feeder's geometric targets: volumes from closed meshes, screw free volume per
//! revolution, clearances and the refusal of colliding dimensions, rotation sense and speed.

use feedtwin_brabender::{
    FACET_SAG_SHARE, Layout, Options, build, clearances, dimensions, screw_volumes, segments_for,
    volumes,
};
use feedtwin_core::walls::Shape;
use feedtwin_geometry::{GeometryError, Role};
use std::f64::consts::PI;

#[test]
fn bottom_section_and_extension_hold_the_seeds_volumes() {
    // Reference: seed, equipment section: "a bottom section of 2.5 L and a straight wall
    // extension hopper of 5 L". Tolerance 3 %.
    let l = Layout::new(&dimensions()).unwrap();
    let v = volumes(&l, 0.5 * l.w);
    println!(
        "bottom {:.4} L, extension {:.4} L, barrel {:.4} L",
        v.bottom_m3 * 1e3,
        v.extension_m3 * 1e3,
        v.barrel_m3 * 1e3
    );
    assert!((v.bottom_m3 / 2.5e-3 - 1.0).abs() < 0.03, "{}", v.bottom_m3);
    assert!(
        (v.extension_m3 / 5.0e-3 - 1.0).abs() < 0.03,
        "{}",
        v.extension_m3
    );
    let a = build(&dimensions(), &Options::default()).unwrap();
    assert!((a.full_volume_m3 - v.hopper()).abs() < 1e-12);
    // Without the extension only the bottom section remains.
    let mut d = dimensions();
    d.set("extension_height_mm", 0.0).unwrap();
    let l0 = Layout::new(&d).unwrap();
    let v0 = volumes(&l0, 0.5 * l0.w);
    assert_eq!(v0.extension_m3, 0.0);
    assert!((v0.bottom_m3 - v.bottom_m3).abs() < 1e-12);
    build(&d, &Options::default()).unwrap();
}

#[test]
fn simplified_domain_keeps_the_active_part() {
    let a = build(
        &dimensions(),
        &Options {
            simplified: true,
            ..Options::default()
        },
    )
    .unwrap();
    let wall = a.part("dividing_wall").expect("a dividing wall");
    assert_eq!(wall.role, Role::DividingWall);
    let full = build(&dimensions(), &Options::default()).unwrap();
    // Active part: |y| ≤ 70 mm of a 200 mm wide hopper; between 70/100 (the extension) and
    // all (the trough) of the volume.
    let ratio = a.full_volume_m3 / full.full_volume_m3;
    println!(
        "simplified volume {:.4} L ({ratio:.3} of full)",
        a.full_volume_m3 * 1e3
    );
    assert!(ratio > 0.7 && ratio < 0.85, "{ratio}");
    let f = a.region("factory").unwrap().aabb;
    assert!(f.max[1] <= 0.070 && f.min[1] >= -0.070);
}

fn free_volume_reference(d: &feedtwin_geometry::Dimensions) -> f64 {
    // (π/4)(D² − d_c²) p minus the flight volume; a helical band of axial thickness t between
    // radii d_c/2 and D/2 fills t/p of every axial line, so its volume per pitch is
    // t (π/4)(D² − d_c²).
    let mm = |k: &str| d.get(k) * 1e-3;
    let (dd, dc, p, t) = (
        mm("screw_diameter_mm"),
        mm("screw_core_diameter_mm"),
        mm("screw_pitch_mm"),
        mm("flight_thickness_mm"),
    );
    PI / 4.0 * (dd * dd - dc * dc) * (p - t)
}

#[test]
fn screw_free_volume_per_revolution_matches_the_annulus_minus_flight() {
    // Tolerance 2 %; the mesh's facets make it smaller by about
    // 1 − sin(2π/n)·n/2π = 0.16 % at 64 segments.
    let mut other = dimensions();
    other
        .apply([
            ("screw_diameter_mm", 30.0),
            ("screw_core_diameter_mm", 12.0),
            ("screw_pitch_mm", 25.0),
            ("flight_thickness_mm", 3.0),
            ("screw_centre_distance_mm", 23.0),
        ])
        .unwrap();
    for d in [dimensions(), other] {
        let v = screw_volumes(&Layout::new(&d).unwrap());
        let reference = free_volume_reference(&d);
        println!(
            "free {:.4} cm³/rev, reference {:.4} cm³/rev, swept {:.4}, flight {:.4}",
            v.free_m3 * 1e6,
            reference * 1e6,
            v.swept_m3 * 1e6,
            v.flight_m3 * 1e6
        );
        assert!((v.free_m3 / reference - 1.0).abs() < 0.02);
        build(&d, &Options::default()).unwrap();
    }
}

#[test]
fn screw_meshes_stay_within_the_triangle_budget() {
    // Target: about 30 000 triangles per screw at most with the default 64 segments per turn.
    let a = build(&dimensions(), &Options::default()).unwrap();
    for p in &a.parts {
        if let Shape::Mesh(m) = &p.shape {
            println!("{}: {} triangles", p.name, m.triangles().len());
            if matches!(p.role, Role::Screw { .. }) {
                assert!(m.triangles().len() <= 30_000);
            }
        }
    }
}

#[test]
fn the_mesh_follows_the_particle_size() {
    // The sag of a chord over 2π/n of a circle of radius R is R (1 − cos(π/n)): the rule takes
    // the fewest segments (a multiple of 4) that keep it within 2 % of the particle diameter.
    let sag = |n: f64, r: f64| r * (1.0 - (PI / n).cos());
    for (screw, d, expect) in [(0.02, 3e-3, 32.0), (0.02, 1e-3, 52.0), (0.02, 2e-3, 36.0)] {
        let n = segments_for(screw, d);
        assert_eq!(n, expect, "{screw} m screw, {d} m particles");
        assert!(sag(n, 0.5 * screw) <= FACET_SAG_SHARE * d);
        assert!(sag(n - 4.0, 0.5 * screw) > FACET_SAG_SHARE * d);
    }
    // Within the key's range at the extremes.
    assert_eq!(segments_for(0.02, 0.05), 16.0);
    assert_eq!(segments_for(0.02, 1e-6), 256.0);
    // Half the segments, about half the screw triangles.
    let tris = |n: f64| {
        let mut d = dimensions();
        d.set("screw_segments", n).unwrap();
        let a = build(&d, &Options::default()).unwrap();
        a.parts
            .iter()
            .find(|p| matches!(p.role, Role::Screw { .. }))
            .map(|p| match &p.shape {
                Shape::Mesh(m) => m.triangles().len(),
                _ => 0,
            })
            .unwrap()
    };
    let (fine, coarse) = (tris(64.0), tris(32.0));
    assert!(
        (coarse as f64 / fine as f64 - 0.5).abs() < 0.05,
        "{fine} → {coarse}"
    );
}

#[test]
fn clearances_are_reported_and_colliding_sets_refused() {
    let a = build(&dimensions(), &Options::default()).unwrap();
    let c = clearances(&a);
    for x in &c {
        println!("{} – {}: {:.3} mm", x.a, x.b, x.gap_m * 1e3);
    }
    let get = |a: &str, b: &str| {
        c.iter()
            .find(|x| (x.a == a && x.b == b) || (x.a == b && x.b == a))
            .unwrap()
            .gap_m
    };
    // References (default dimensions): flight tip to the other core a − R − r_c = 1 mm; tip
    // to barrel = barrel clearance 1 mm (facets: within 0.02 mm); blades over the screw tips
    // 3 mm; blades to the sloped walls 2 mm horizontally, i.e. 2 mm × cos(slope) measured
    // normal to the wall, slope atan(81/122) from vertical → 1.67 mm.
    assert!((get("screw_0", "screw_1") - 1.0e-3).abs() < 0.03e-3);
    assert!((get("screw_0", "barrel") - 1.0e-3).abs() < 0.03e-3);
    assert!((get("screw_1", "trough") - 1.0e-3).abs() < 0.03e-3);
    assert!((get("agitator", "screw_0") - 3.0e-3).abs() < 0.05e-3);
    let slope = (81.0f64 / 122.0).atan();
    assert!((get("agitator", "hopper") - 2.0e-3 * slope.cos()).abs() < 0.05e-3);
    // Screws 14 mm apart: each tip cuts 1 mm into the other core.
    let mut d = dimensions();
    d.set("screw_centre_distance_mm", 14.0).unwrap();
    match build(&d, &Options::default()) {
        Err(GeometryError::Collision { a, b, gap_mm, .. }) => {
            assert_eq!((a.as_str(), b.as_str()), ("screw_0", "screw_1"));
            assert!((gap_mm + 1.0).abs() < 0.05, "{gap_mm}");
        }
        other => panic!("expected a collision, got {other:?}"),
    }
    // A larger required clearance refuses the default set, naming the tightest pair.
    let e = build(
        &dimensions(),
        &Options {
            min_clearance_m: 1.5e-3,
            ..Options::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("below the required 1.500 mm"), "{e}");
}

#[test]
fn analytic_screws_are_the_meshed_screws_without_facets() {
    // The same feeder with exact screws and with 256-segment meshes: at points around screw 1
    // the nearest surface distances agree within the mesh's error (chord sag
    // R(1 − cos(π/256)) = 0.75 µm; a flank quad split once radially is off the helicoid by up
    // to hΔρΔθ/4ρ ≈ 10 µm at the core), so core, flight, pitch, phase and handedness match.
    let mut d = dimensions();
    d.set("screw_segments", 256.0).unwrap();
    let meshed = build(&d, &Options::default()).unwrap();
    let exact = build(
        &d,
        &Options {
            analytic_screws: true,
            ..Options::default()
        },
    )
    .unwrap();
    let part = |a: &feedtwin_geometry::Assembly| a.part("screw_1").unwrap().shape.clone();
    let (Shape::Mesh(m), Shape::Screw(sc)) = (part(&meshed), part(&exact)) else {
        panic!("screw_1 should be a mesh in one and analytic in the other");
    };
    let axis = meshed.part("screw_1").unwrap().origin;
    let out = 0.003;
    let (mut compared, mut cand) = (0, Vec::new());
    for i in 0..60 {
        for j in 0..12 {
            let x = 0.02 + 0.06 * i as f64 / 59.0;
            let th = std::f64::consts::TAU * j as f64 / 12.0 + 0.1 * i as f64;
            for rho in [0.0058, 0.0075, 0.0104, 0.0118] {
                let q = [x, axis[1] + rho * th.cos(), axis[2] + rho * th.sin()];
                let de = [0, 1]
                    .iter()
                    .filter_map(|&f| sc.nearest(f, q, out).map(|c| c.0))
                    .fold(f64::INFINITY, f64::min);
                cand.clear();
                m.candidates(q, out, &mut cand);
                let dm = cand
                    .iter()
                    .filter_map(|&t| m.closest(t, q))
                    .map(|c| {
                        feedtwin_core::sdk::vec3::norm(feedtwin_core::sdk::vec3::sub(q, c.point))
                    })
                    .fold(f64::INFINITY, f64::min);
                if de > 0.0 && de < out - 2e-5 {
                    assert!(
                        (de - dm).abs() < 1.5e-5,
                        "{de} against the mesh's {dm} at {q:?}"
                    );
                    compared += 1;
                }
            }
        }
    }
    assert!(compared > 1000, "{compared} compared");
    // The clearances are those of the meshed screws.
    let c = |a: &feedtwin_geometry::Assembly| {
        clearances(a)
            .into_iter()
            .filter(|c| c.a.starts_with("screw") || c.b.starts_with("screw"))
            .map(|c| c.gap_m)
            .fold(f64::INFINITY, f64::min)
    };
    assert_eq!(c(&meshed), c(&exact));
}
