//! The blade rheometer (FT4-like): a flat-bottomed cylindrical vessel and a two-bladed twisted
//! blade on a vertical shaft, with the helical path of the blade's test traverse.
//!
//! Sizes follow the FT4 (Freeman 2007, Powder Technol. 174, 25–33): a 25 mm vessel with a
//! 23.5 mm blade, or a 50 mm vessel with a 48 mm blade; the blade moves on a helix of angle α
//! (−5° downwards in the test, +5° upwards in conditioning) at a tip speed of 100 mm/s. The
//! blade's twist is not given there: each blade here is a helicoid sheet (a surface of
//! constant pitch, so its angle to the horizontal grows from the tip towards the hub) whose
//! angle at the tip is the dimension `blade_tip_angle_deg`, a model choice. The hub is a
//! closed cylinder as tall as the blades; the shaft above them is not modelled.
//!
//! Coordinates: metres, z up; the vessel stands on z = 0 with its axis on x = y = 0. The
//! blade part is built at angle zero with its centre (the axis point) `BLADE_START` above
//! the vessel's rim, clear of any bed; its body frame is that pose.

use crate::{need, region, revolve};
use feedtwin_core::{Aabb, Vec3};
use feedtwin_geometry::mesh::{self, MeshBuilder};
use feedtwin_geometry::{Assembly, Dimensions, GeometryError, Role, dim, region as names};
use std::f64::consts::{PI, TAU};

/// The geometry's name.
pub const NAME: &str = "rheometer";

/// Clearance of the blade's lower edge above the vessel's rim in the built pose (m).
pub const BLADE_START: f64 = 0.002;

/// The dimensions with their defaults (the FT4's 25 mm vessel).
pub fn dimensions() -> Vec<feedtwin_geometry::Dimension> {
    vec![
        dim(
            "vessel_diameter_mm",
            25.0,
            "mm",
            10.0,
            200.0,
            "inner diameter; the FT4 has 25 and 50 mm vessels (Freeman 2007)",
        ),
        dim(
            "vessel_height_mm",
            45.0,
            "mm",
            5.0,
            500.0,
            "wall height above the flat floor",
        ),
        dim(
            "blade_diameter_mm",
            23.5,
            "mm",
            5.0,
            199.0,
            "tip-to-tip diameter; 23.5 mm in the 25 mm vessel, 48 mm in the 50 mm one",
        ),
        dim(
            "blade_height_mm",
            6.0,
            "mm",
            0.5,
            100.0,
            "axial extent of each blade",
        ),
        dim(
            "blade_tip_angle_deg",
            45.0,
            "deg",
            5.0,
            85.0,
            "angle of the blade surface to the horizontal at the tip (helicoid twist)",
        ),
        dim(
            "hub_diameter_mm",
            4.0,
            "mm",
            0.5,
            100.0,
            "diameter of the hub the blades start from",
        ),
        dim(
            "segments",
            48.0,
            "-",
            12.0,
            512.0,
            "mesh segments around the vessel",
        ),
    ]
}

/// The blade's path: angular speed ω (rad/s, right-handed about +z) and axial speed v (m/s,
/// positive upwards) that move its tip (radius `tip_radius`, m) at `tip_speed` m/s around the
/// axis on a helix of angle `helix_deg` to the horizontal: ω = U / R and v = U tan α, so the
/// tip's path rises by tan α per unit length around (negative α: downwards).
pub fn blade_path(tip_radius: f64, tip_speed: f64, helix_deg: f64) -> (f64, f64) {
    (
        tip_speed / tip_radius,
        tip_speed * helix_deg.to_radians().tan(),
    )
}

/// Two helicoid blades 180° apart from radius `r_hub` to `r_tip`, `hb` tall, pitch `pitch`
/// (m per turn), about the vertical axis through `c`, `nr` × `nz` quads each.
fn blades(
    c: Vec3,
    r_hub: f64,
    r_tip: f64,
    hb: f64,
    pitch: f64,
    nr: usize,
    nz: usize,
) -> MeshBuilder {
    let mut m = MeshBuilder::new();
    for k in 0..2 {
        let phi0 = PI * k as f64;
        let rows: Vec<Vec<u32>> = (0..=nz)
            .map(|j| {
                let z = hb * (j as f64 / nz as f64 - 0.5);
                let phi = phi0 + TAU * z / pitch;
                (0..=nr)
                    .map(|i| {
                        let r = r_hub + (r_tip - r_hub) * i as f64 / nr as f64;
                        m.vertex([c[0] + r * phi.cos(), c[1] + r * phi.sin(), c[2] + z])
                    })
                    .collect()
            })
            .collect();
        for w in rows.windows(2) {
            m.strip(&w[0], &w[1], false);
        }
    }
    m
}

/// Builds the vessel and the blade from `d`.
pub fn build(d: &Dimensions) -> Result<Assembly, GeometryError> {
    let mm = |k: &str| 1e-3 * d.get(k);
    let rv = 0.5 * mm("vessel_diameter_mm");
    let hv = mm("vessel_height_mm");
    let rt = 0.5 * mm("blade_diameter_mm");
    let hb = mm("blade_height_mm");
    let rh = 0.5 * mm("hub_diameter_mm");
    let n = d.get("segments").round() as usize;
    need(
        NAME,
        rt < rv,
        "blade_diameter_mm must be below vessel_diameter_mm",
    )?;
    need(
        NAME,
        rh < rt,
        "hub_diameter_mm must be below blade_diameter_mm",
    )?;
    // A helicoid of pitch P has angle β(r) to the horizontal with tan β = P / (2π r).
    let pitch = TAU * rt * d.get("blade_tip_angle_deg").to_radians().tan();
    let centre = [0.0, 0.0, hv + BLADE_START + 0.5 * hb];
    let nr = ((rt - rh) / 0.001).ceil().max(4.0) as usize;
    let nz = (hb / 0.001).ceil().max(2.0) as usize;
    let mut blade = blades(centre, rh, rt, hb, pitch, nr, nz);
    blade.append(&mesh::outward(mesh::cylinder(
        [0.0, 0.0, centre[2] - 0.5 * hb],
        [0.0, 0.0, centre[2] + 0.5 * hb],
        rh,
        16,
    )));
    let mut blade = blade.into_part("blade", Role::Rotor { sense: 1 })?;
    blade.origin = centre;
    blade.axis = [0.0, 0.0, 1.0];
    let vessel = revolve(&[[0.0, 0.0], [rv, 0.0], [rv, hv]], n)
        .flip()
        .into_part("vessel", Role::Wall)?;
    let top = centre[2] + 0.5 * hb + 0.005;
    // A box whose corners stay inside the vessel.
    let f = 0.65 * rv;
    Ok(Assembly {
        name: NAME.into(),
        dims: d.clone(),
        domain: Aabb::new(
            [-rv - 0.005, -rv - 0.005, -0.005],
            [rv + 0.005, rv + 0.005, top],
        ),
        parts: vec![vessel, blade],
        regions: vec![
            region(names::FACTORY, [-f, -f, 0.1 * hv], [f, f, hv]),
            region(names::HOPPER, [-rv, -rv, 0.0], [rv, rv, hv]),
        ],
        sinks: Vec::new(),
        full_volume_m3: revolve(&[[0.0, 0.0], [rv, 0.0], [rv, hv], [0.0, hv]], n).signed_volume(),
        up: [0.0, 0.0, 1.0],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use feedtwin_core::Shape;
    use feedtwin_core::sdk::vec3;

    /// The default build: the vessel's volume is π R² H to the 48-gon's facet error (0.3 %),
    /// the blade reaches the tip radius (11.75 mm) and the hub radius and no farther, spans its
    /// height, sits above the rim, and each blade's surface at the tip is inclined at the tip
    /// angle: between two vertices on the tip edge a height step dz goes with an arc R dφ of
    /// dz / tan 45° (1e-9).
    #[test]
    fn the_default_rheometer_has_its_ft4_sizes() {
        let d = Dimensions::new(NAME, dimensions());
        let a = build(&d).unwrap();
        let (rv, hv) = (0.0125, 0.045);
        let v = PI * rv * rv * hv;
        assert!(
            (a.full_volume_m3 / v - 1.0).abs() < 0.003,
            "{}",
            a.full_volume_m3
        );
        let blade = a.part("blade").unwrap();
        assert_eq!(blade.role, Role::Rotor { sense: 1 });
        let Shape::Mesh(m) = &blade.shape else {
            panic!("blade is not a mesh")
        };
        let c = blade.origin;
        let rho = |p: &Vec3| (p[0] * p[0] + p[1] * p[1]).sqrt();
        let rmax = m.vertices().iter().map(rho).fold(0.0, f64::max);
        assert!((rmax - 0.01175).abs() < 1e-12, "{rmax}");
        let zs: Vec<f64> = m.vertices().iter().map(|p| p[2] - c[2]).collect();
        let (lo, hi) = zs
            .iter()
            .fold((0.0f64, 0.0f64), |(l, h), &z| (l.min(z), h.max(z)));
        assert!(
            (lo + 0.003).abs() < 1e-12 && (hi - 0.003).abs() < 1e-12,
            "{lo} {hi}"
        );
        assert!(c[2] - 0.003 >= hv + BLADE_START - 1e-12);
        let tip: Vec<&Vec3> = m
            .vertices()
            .iter()
            .filter(|p| (rho(p) - 0.01175).abs() < 1e-12 && p[1] >= 0.0 && p[0] > 0.0)
            .collect();
        assert!(tip.len() >= 2);
        let (p, q) = (tip[0], tip[1]);
        let dphi = (q[1].atan2(q[0]) - p[1].atan2(p[0])).abs();
        let dz = (q[2] - p[2]).abs();
        assert!((dz / (0.01175 * dphi) - 1.0).abs() < 1e-9, "{dz} {dphi}");
        assert!(a.domain.contains(vec3::add(c, [0.0, 0.0, 0.0])));
    }

    /// The 50 mm vessel takes the 48 mm blade; a blade wider than the vessel or a dimension
    /// outside its range is refused with the key named.
    #[test]
    fn the_50_mm_vessel_builds_and_bad_sizes_are_refused() {
        let mut d = Dimensions::new(NAME, dimensions());
        d.set("vessel_diameter_mm", 50.0).unwrap();
        d.set("blade_diameter_mm", 48.0).unwrap();
        build(&d).unwrap();
        d.set("blade_diameter_mm", 52.0).unwrap();
        let e = build(&d).unwrap_err().to_string();
        assert!(e.contains("blade_diameter_mm must be below"), "{e}");
        let e = d.set("blade_tip_angle_deg", 90.0).unwrap_err().to_string();
        assert!(e.contains("blade_tip_angle_deg"), "{e}");
    }

    /// ω = U/R and v = U tan α: for the 23.5 mm blade at 100 mm/s and −5°, ω = 8.511 rad/s and
    /// v = −8.749 mm/s, and the tip's path angle atan(v / ωR) is −5° (1e-12).
    #[test]
    fn the_blade_path_has_the_ft4_tip_speed_and_helix_angle() {
        let (w, v) = blade_path(0.01175, 0.1, -5.0);
        assert!((w - 0.1 / 0.01175).abs() < 1e-12);
        assert!((v + 0.1 * 5f64.to_radians().tan()).abs() < 1e-15);
        assert!(((v / (w * 0.01175)).atan().to_degrees() + 5.0).abs() < 1e-12);
        assert!(v < 0.0);
    }
}
