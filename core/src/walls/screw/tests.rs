//! Tests of the exact helical screw: closest points against a brute-force search, gaps and bounds.

use super::*;
use crate::rng::SplitMix64;

/// A Brabender-like screw (20 mm tip, 10 mm core, 20 mm pitch, 2 mm flight), 100 mm long.
fn screw() -> HelicalScrew {
    test_screw([0.01, 0.02, -0.01], [0.0, 1.0, 0.0], 0.1, 0.01).unwrap()
}

/// Is body-frame point `p` inside the screw's solid (core or flight)?
fn inside(sc: &HelicalScrew, p: Vec3) -> bool {
    let d = vec3::sub(p, sc.origin);
    let s = vec3::dot(d, sc.axis);
    let (x1, x2) = (vec3::dot(d, sc.e1), vec3::dot(d, sc.e2));
    let rho = (x1 * x1 + x2 * x2).sqrt();
    if !(0.0..=sc.length).contains(&s) {
        return false;
    }
    if rho <= sc.core_radius {
        return true;
    }
    if rho > sc.radius {
        return false;
    }
    let phi = x2.atan2(x1);
    (-3..=(sc.theta_max / TAU) as i64 + 3).any(|k| {
        let th = phi + TAU * k as f64;
        (0.0..=sc.theta_max).contains(&th) && (s - (sc.s0 - sc.h * th)).abs() <= 0.5 * sc.flight
    })
}

/// Brute force: the flight is the union of its axial sections, rectangles in the
/// half-planes at angle θ; the nearest point of one is the clamped projection of q onto
/// its plane. The least distance over 200 000 angles across `span` around `centre`.
fn brute_distance(sc: &HelicalScrew, q: Vec3, centre: f64, span: f64) -> f64 {
    let n = 200_000;
    let d = vec3::sub(q, sc.origin);
    let s = vec3::dot(d, sc.axis);
    (0..=n)
        .map(|i| {
            let th = (centre - span + 2.0 * span * i as f64 / n as f64).clamp(0.0, sc.theta_max);
            let (sn, c) = th.sin_cos();
            let dir = vec3::add(vec3::scale(sc.e1, c), vec3::scale(sc.e2, sn));
            let sm = sc.s0 - sc.h * th;
            let sp = s.clamp(sm - 0.5 * sc.flight, sm + 0.5 * sc.flight);
            let rp = vec3::dot(d, dir).clamp(sc.core_radius, sc.radius);
            let p = vec3::axpy(vec3::axpy(sc.origin, sp, sc.axis), rp, dir);
            vec3::norm(vec3::sub(q, p))
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn the_flight_point_is_the_nearest_of_the_surface() {
    // Random points near the flight (tip, flanks, ends, the core side) against the brute
    // force: equal within 1 nm (the scan's step is 12 µrad, 0.15 µm at the tip, and the
    // distance is flat to second order about its minimum).
    let sc = screw();
    let mut rng = SplitMix64::new(7);
    let mut checked = 0;
    for _ in 0..60 {
        let th = rng.range(-0.3, sc.theta_max + 0.3);
        let rho = rng.range(0.0055, 0.0125);
        let s = sc.s0 - sc.h * th.clamp(0.0, sc.theta_max) + rng.range(-0.004, 0.004);
        let (sn, c) = th.sin_cos();
        let q = vec3::add(
            vec3::axpy(sc.origin, s, sc.axis),
            vec3::add(vec3::scale(sc.e1, rho * c), vec3::scale(sc.e2, rho * sn)),
        );
        if inside(&sc, q) {
            continue;
        }
        let out = 0.004;
        let brute = brute_distance(&sc, q, th.clamp(0.0, sc.theta_max), 1.2);
        match sc.nearest(FLIGHT, q, out) {
            Some((d, n, p)) => {
                assert!(d <= brute + 1e-12, "{d} above the brute {brute} at {q:?}");
                assert!(brute - d < 1e-9, "{d} below the brute {brute} at {q:?}");
                // The point is on the flight's boundary and the normal points to q.
                assert!((vec3::norm(vec3::sub(q, p)) - d).abs() < 1e-12);
                assert!((vec3::dot(n, vec3::sub(q, p)) - d).abs() < 1e-12);
                checked += 1;
            }
            None => assert!(brute > out - 1e-9, "missed at {brute} < {out}: {q:?}"),
        }
    }
    assert!(checked > 20, "only {checked} points in reach");
}

#[test]
fn a_point_above_a_flank_is_at_the_helicoid_normal_distance() {
    // Far from edges, the flank x = s_m(θ) + t/2 is a helicoid whose unit normal is
    // (ρ ê_s + h ê_θ)/√(ρ² + h²): a point a axially above it at radius ρ is a ρ/√(ρ² + h²)
    // from it, to second order in a.
    let sc = screw();
    let (rho, th, a) = (0.0075, 20.0, 1e-4);
    let s = sc.s0 - sc.h * th + 0.5 * sc.flight + a;
    let (sn, c) = th.sin_cos();
    let q = vec3::add(
        vec3::axpy(sc.origin, s, sc.axis),
        vec3::add(vec3::scale(sc.e1, rho * c), vec3::scale(sc.e2, rho * sn)),
    );
    let (d, n, _) = sc.nearest(FLIGHT, q, 0.002).unwrap();
    let exact = a * rho / (rho * rho + sc.h * sc.h).sqrt();
    assert!((d - exact).abs() < 1e-9, "{d} against {exact}");
    let cos = rho / (rho * rho + sc.h * sc.h).sqrt();
    assert!(
        (vec3::dot(n, sc.axis) - cos).abs() < 1e-3,
        "{} against {cos}",
        vec3::dot(n, sc.axis)
    );
}

#[test]
fn the_core_and_its_caps_and_points_inside() {
    let sc = screw();
    let o = sc.origin;
    // Beside the core between flights: radial distance.
    let th = 10.0f64;
    let s = sc.s0 - sc.h * th + 0.5 * sc.pitch;
    let q = vec3::add(vec3::axpy(o, s, sc.axis), vec3::scale(sc.e1, 0.006));
    let (d, n, _) = sc.nearest(CORE, q, 0.002).unwrap();
    assert!((d - 0.001).abs() < 1e-12 && (vec3::dot(n, sc.e1) - 1.0).abs() < 1e-12);
    // Beyond the start cap, on the axis: axial distance, normal −axis.
    let q = vec3::axpy(o, -0.0005, sc.axis);
    let (d, n, _) = sc.nearest(CORE, q, 0.002).unwrap();
    assert!((d - 0.0005).abs() < 1e-12 && (vec3::dot(n, sc.axis) + 1.0).abs() < 1e-12);
    // Inside the core near its surface: negative gap, outward normal.
    let q = vec3::add(vec3::axpy(o, s, sc.axis), vec3::scale(sc.e2, 0.0049));
    let (d, n, _) = sc.nearest(CORE, q, 0.002).unwrap();
    assert!((d + 0.0001).abs() < 1e-12 && (vec3::dot(n, sc.e2) - 1.0).abs() < 1e-12);
    // Inside the flight, nearer its upper flank than its tip.
    let s = sc.s0 - sc.h * th + 0.25 * sc.flight;
    let (sn, c) = th.sin_cos();
    let q = vec3::add(
        vec3::axpy(o, s, sc.axis),
        vec3::add(
            vec3::scale(sc.e1, 0.008 * c),
            vec3::scale(sc.e2, 0.008 * sn),
        ),
    );
    let (d, n, _) = sc.nearest(FLIGHT, q, 0.002).unwrap();
    let tilt = (0.008f64.powi(2) + sc.h * sc.h).sqrt();
    assert!((d + 0.25 * sc.flight * 0.008 / tilt).abs() < 1e-12, "{d}");
    assert!(vec3::dot(n, sc.axis) > 0.0);
    // Out of reach: nothing.
    let q = vec3::add(vec3::axpy(o, 0.05, sc.axis), vec3::scale(sc.e1, 0.02));
    assert!(sc.nearest(FLIGHT, q, 0.002).is_none() && sc.nearest(CORE, q, 0.002).is_none());
}

#[test]
fn the_series_sine_and_cosine_agree_with_the_library() {
    for i in -1000..=1000 {
        let x = 1.2 * i as f64 / 1000.0;
        let (s, c) = sin_cos(x);
        assert!(
            (s - x.sin()).abs() <= 2e-16 && (c - x.cos()).abs() <= 2e-16,
            "{x}"
        );
    }
}

#[test]
fn bad_dimensions_are_refused_with_their_name() {
    let e = test_screw([0.0; 3], [0.0, 1.0, 0.0], 0.1, 0.004)
        .unwrap_err()
        .to_string();
    assert!(e.contains("screw radius"), "{e}");
    let e = test_screw([0.0; 3], [1.0, 0.0, 0.0], 0.1, 0.01)
        .unwrap_err()
        .to_string();
    assert!(e.contains("e1"), "{e}");
}
