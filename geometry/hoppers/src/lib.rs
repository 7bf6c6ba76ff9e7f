//! Generic hoppers and calibration vessels, each from named [`Dimensions`]: a flat-bottomed
//! cylindrical bin with a central circular orifice (the classic Beverloo set-up), a conical
//! hopper with a circular orifice, a flat-bottomed box with a slot, a wedge hopper over a single
//! screw, a rotating drum, and a blade rheometer ([`rheometer`]). Orifices are closed by a
//! [`Role::Gate`] part that the scenario opens at `open_time_s`
//! ([`feedtwin_geometry::open_gate`]); [`bed`] starts a discharge from particle positions read
//! from a CSV file.
//!
//! Coordinates: metres, z up (`up = [0, 0, 1]`). Bins and hoppers stand on the plane z = 0 with
//! their orifice centred at x = y = 0 and discharge downwards; the wedge hopper's screw runs
//! along +x to an outlet beyond x = hopper length; the drum turns about +y through the origin.

pub mod bed;
mod parts;
pub mod rheometer;
mod wedge;

use feedtwin_core::sink::SinkRegion;
use feedtwin_core::walls::Shape;
use feedtwin_core::{Aabb, Sink};
use feedtwin_geometry::mesh::{self, MeshBuilder};
use feedtwin_geometry::{Assembly, Dimensions, GeometryError, Part, Role, dim, region};
use parts::{need, region};
use std::f64::consts::TAU;

/// The drum's shell part (its cylindrical wall).
pub const DRUM_SHELL: &str = "drum";
/// The drum's side wall at y = −length/2.
pub const DRUM_SIDE_BACK: &str = "side_wall_back";
/// The drum's side wall at y = +length/2.
pub const DRUM_SIDE_FRONT: &str = "side_wall_front";

/// The geometries of this crate, by name.
pub const NAMES: &[&str] = &[
    "cylindrical-bin",
    "conical-hopper",
    "slot-bin",
    "wedge-screw",
    "drum",
    rheometer::NAME,
];

fn unknown(name: &str) -> GeometryError {
    GeometryError::Inconsistent {
        geometry: name.to_string(),
        message: format!("unknown geometry `{name}`; known: {}", NAMES.join(", ")),
    }
}

const OPEN: (&str, f64, &str) = (
    "open_time_s",
    0.5,
    "when the gate under the orifice opens (s); before it the bed settles",
);
const SEGMENTS: &str = "mesh segments around circles";

/// The dimensions of geometry `name` with their defaults.
pub fn dimensions(name: &str) -> Result<Dimensions, GeometryError> {
    let open = dim(OPEN.0, OPEN.1, "s", 0.0, 1e4, OPEN.2);
    let seg = dim("segments", 64.0, "-", 12.0, 512.0, SEGMENTS);
    let bin_diameter = |about| dim("bin_diameter_mm", 100.0, "mm", 5.0, 5000.0, about);
    let orifice = |about| dim("orifice_diameter_mm", 20.0, "mm", 1.0, 2000.0, about);
    let items = match name {
        "cylindrical-bin" => vec![
            bin_diameter(
                "inner diameter; Beverloo et al. (1961) used bins several orifice diameters wide",
            ),
            dim(
                "bin_height_mm",
                200.0,
                "mm",
                5.0,
                10000.0,
                "wall height above the flat floor",
            ),
            orifice("central circular orifice"),
            open,
            seg,
        ],
        "conical-hopper" => vec![
            bin_diameter("diameter of the cylindrical part"),
            dim(
                "cylinder_height_mm",
                150.0,
                "mm",
                0.0,
                10000.0,
                "height of the cylindrical part above the cone",
            ),
            dim(
                "half_angle_deg",
                30.0,
                "deg",
                1.0,
                89.0,
                "cone half-angle from the vertical",
            ),
            orifice("circular orifice at the apex"),
            open,
            seg,
        ],
        "slot-bin" => vec![
            dim(
                "bin_length_mm",
                120.0,
                "mm",
                5.0,
                5000.0,
                "inner length along x",
            ),
            dim(
                "bin_width_mm",
                60.0,
                "mm",
                5.0,
                5000.0,
                "inner width along y",
            ),
            dim("bin_height_mm", 150.0, "mm", 5.0, 10000.0, "wall height"),
            dim(
                "slot_length_mm",
                60.0,
                "mm",
                1.0,
                5000.0,
                "slot length along x, centred",
            ),
            dim(
                "slot_width_mm",
                10.0,
                "mm",
                1.0,
                5000.0,
                "slot width along y, centred",
            ),
            open,
        ],
        "wedge-screw" => vec![
            dim(
                "screw_diameter_mm",
                20.0,
                "mm",
                5.0,
                200.0,
                "screw outer diameter",
            ),
            dim(
                "screw_core_diameter_mm",
                10.0,
                "mm",
                2.0,
                190.0,
                "screw core diameter",
            ),
            dim("screw_pitch_mm", 20.0, "mm", 2.0, 400.0, "flight pitch"),
            dim(
                "flight_thickness_mm",
                2.0,
                "mm",
                0.2,
                50.0,
                "axial flight thickness",
            ),
            dim(
                "barrel_clearance_mm",
                1.0,
                "mm",
                0.1,
                20.0,
                "gap between flight tips and trough",
            ),
            dim(
                "hopper_length_mm",
                120.0,
                "mm",
                10.0,
                5000.0,
                "wedge length along the screw",
            ),
            dim(
                "hopper_top_width_mm",
                120.0,
                "mm",
                10.0,
                5000.0,
                "wedge width at the top",
            ),
            dim(
                "hopper_height_mm",
                100.0,
                "mm",
                5.0,
                5000.0,
                "height of the sloped walls above the screw axis",
            ),
            dim(
                "barrel_length_mm",
                60.0,
                "mm",
                5.0,
                5000.0,
                "tube from the hopper's front wall to the outlet, closed by the gate",
            ),
            dim(
                OPEN.0,
                0.0,
                "s",
                0.0,
                1e4,
                "when the gate at the barrel end opens (s)",
            ),
            seg,
        ],
        "drum" => vec![
            dim(
                "drum_diameter_mm",
                84.0,
                "mm",
                5.0,
                5000.0,
                "inner diameter; the GranuDrum's is 84 mm (Lumay et al. 2012)",
            ),
            dim(
                "drum_length_mm",
                20.0,
                "mm",
                1.0,
                5000.0,
                "inner width between the side walls along the axis (y); the GranuDrum's \
                 cell is 20 mm wide (Lumay et al. 2012)",
            ),
        ],
        rheometer::NAME => rheometer::dimensions(),
        other => return Err(unknown(other)),
    };
    Ok(Dimensions::new(name, items))
}

/// Builds geometry `name` from `dims`.
pub fn build(name: &str, dims: &Dimensions) -> Result<Assembly, GeometryError> {
    match name {
        "cylindrical-bin" => {
            let r = 0.5e-3 * dims.get("bin_diameter_mm");
            let r0 = 0.5e-3 * dims.get("orifice_diameter_mm");
            let h = 1e-3 * dims.get("bin_height_mm");
            need(
                name,
                r0 < r,
                "orifice_diameter_mm must be below bin_diameter_mm",
            )?;
            let profile = [[0.0, 0.0], [r, 0.0], [r, h], [0.0, h]];
            round_bin(name, dims, r, r0, &[[r0, 0.0], [r, 0.0], [r, h]], &profile)
        }
        "conical-hopper" => {
            let r = 0.5e-3 * dims.get("bin_diameter_mm");
            let r0 = 0.5e-3 * dims.get("orifice_diameter_mm");
            need(
                name,
                r0 < r,
                "orifice_diameter_mm must be below bin_diameter_mm",
            )?;
            let zc = (r - r0) / dims.get("half_angle_deg").to_radians().tan();
            let h = zc + 1e-3 * dims.get("cylinder_height_mm");
            let profile = [[0.0, 0.0], [r0, 0.0], [r, zc], [r, h], [0.0, h]];
            round_bin(name, dims, r, r0, &[[r0, 0.0], [r, zc], [r, h]], &profile)
        }
        "slot-bin" => slot_bin(dims),
        "wedge-screw" => wedge::wedge_screw(dims),
        "drum" => drum(dims),
        rheometer::NAME => rheometer::build(dims),
        other => Err(unknown(other)),
    }
}

/// The surface of revolution about the z axis of a profile of (r, z) points, `n` segments;
/// points with r = 0 become one vertex. Normals point outwards for a profile running
/// counter-clockwise in the (r, z) half-plane (up the outside).
pub fn revolve(profile: &[[f64; 2]], n: usize) -> MeshBuilder {
    let mut m = MeshBuilder::new();
    let rings: Vec<Vec<u32>> = profile
        .iter()
        .map(|&[r, z]| {
            if r <= 0.0 {
                vec![m.vertex([0.0, 0.0, z]); n]
            } else {
                (0..n)
                    .map(|k| {
                        let t = TAU * k as f64 / n as f64;
                        m.vertex([r * t.cos(), r * t.sin(), z])
                    })
                    .collect()
            }
        })
        .collect();
    for w in rings.windows(2) {
        m.strip(&w[0], &w[1], true);
    }
    m
}

/// A gate disc of radius `r0` in the plane z = 0 (both sides touch particles).
fn disc(r0: f64, n: usize) -> MeshBuilder {
    let ring: Vec<[f64; 2]> = (0..n)
        .map(|k| {
            let t = TAU * k as f64 / n as f64;
            [r0 * t.cos(), r0 * t.sin()]
        })
        .collect();
    mesh::cap(&ring, |p| [p[0], p[1], 0.0])
}

/// A bin of revolution standing on z = 0 with a gated orifice of radius `r0`: `walls` is the
/// wall profile (r, z) from the orifice edge up, ending in a vertical segment at radius `r`
/// (part `bin_side`, an exact cylinder; the rest is the mesh part `bin`), `cavity` the closed
/// profile of the inside.
fn round_bin(
    name: &str,
    dims: &Dimensions,
    r: f64,
    r0: f64,
    walls: &[[f64; 2]],
    cavity: &[[f64; 2]],
) -> Result<Assembly, GeometryError> {
    let n = dims.get("segments").round() as usize;
    let h = cavity.iter().fold(0.0f64, |m, p| m.max(p[1]));
    let drop = 0.05f64.max(4.0 * r0);
    // The vertical part of the wall at the bin's radius is the exact cylinder: a polygon would
    // put its facet joins where the bed presses hardest, and the measured rates should not
    // depend on how finely a circle is cut.
    let k = walls.len() - 1;
    let [z0, z1] = [walls[k - 1][1], walls[k][1]];
    let side = Part {
        name: "bin_side".into(),
        shape: Shape::Cylinder {
            base: [0.0, 0.0, z0],
            axis: [0.0, 0.0, 1.0],
            radius: r,
            length: z1 - z0,
            inside: true,
        },
        role: Role::Wall,
        origin: [0.0; 3],
        axis: [0.0, 0.0, 1.0],
    };
    let parts = vec![
        revolve(&walls[..k], n)
            .flip()
            .into_part("bin", Role::Wall)?,
        side,
        disc(r0, n).into_part("gate", Role::Gate)?,
    ];
    let f = 0.65 * r;
    let z_lo = cavity
        .iter()
        .filter(|p| p[0] >= r - 1e-12)
        .fold(h, |m, p| m.min(p[1]));
    Ok(Assembly {
        name: name.into(),
        dims: dims.clone(),
        domain: Aabb::new(
            [-r - 0.01, -r - 0.01, -drop - 0.02],
            [r + 0.01, r + 0.01, h + 0.02],
        ),
        parts,
        regions: vec![
            region(
                region::FACTORY,
                [-f, -f, z_lo + 0.1 * (h - z_lo)],
                [f, f, h - 0.005],
            ),
            region(region::OUTLET, [-r, -r, -drop - 0.01], [r, r, -drop]),
            region(region::HOPPER, [-r, -r, 0.0], [r, r, h]),
        ],
        sinks: vec![outlet_below(-drop)],
        full_volume_m3: revolve(cavity, n).signed_volume(),
        up: [0.0, 0.0, 1.0],
    })
}

/// A rectangle in the plane z = `z` over [x0, x1] × [y0, y1], normal +z.
fn rect_z(x0: f64, x1: f64, y0: f64, y1: f64, z: f64) -> MeshBuilder {
    mesh::cap(&[[x0, y0], [x1, y0], [x1, y1], [x0, y1]], |p| {
        [p[0], p[1], z]
    })
}

fn slot_bin(d: &Dimensions) -> Result<Assembly, GeometryError> {
    let name = "slot-bin";
    let mm = |k: &str| 1e-3 * d.get(k);
    let (l, w, h) = (
        0.5 * mm("bin_length_mm"),
        0.5 * mm("bin_width_mm"),
        mm("bin_height_mm"),
    );
    let (sl, sw) = (0.5 * mm("slot_length_mm"), 0.5 * mm("slot_width_mm"));
    need(
        name,
        sl < l && sw < w,
        "the slot must be smaller than the floor",
    )?;
    // Side walls: the floor outline extruded up (outward normals), flipped to face inside.
    let outline = [[-l, -w], [l, -w], [l, w], [-l, w]];
    let mut walls = mesh::extrude(&outline, true, |p, s| [p[0], p[1], s * h]).flip();
    // The floor around the slot: four rectangles, facing up.
    walls.append(&rect_z(-l, l, -w, -sw, 0.0));
    walls.append(&rect_z(-l, l, sw, w, 0.0));
    walls.append(&rect_z(-l, -sl, -sw, sw, 0.0));
    walls.append(&rect_z(sl, l, -sw, sw, 0.0));
    let drop = 0.05f64.max(4.0 * sw);
    let cavity = mesh::prism(&outline, |p, s| [p[0], p[1], s * h]);
    Ok(Assembly {
        name: name.into(),
        dims: d.clone(),
        domain: Aabb::new(
            [-l - 0.01, -w - 0.01, -drop - 0.02],
            [l + 0.01, w + 0.01, h + 0.02],
        ),
        parts: vec![
            walls.into_part("bin", Role::Wall)?,
            rect_z(-sl, sl, -sw, sw, 0.0).into_part("gate", Role::Gate)?,
        ],
        regions: vec![
            region(
                region::FACTORY,
                [-0.9 * l, -0.9 * w, 0.1 * h],
                [0.9 * l, 0.9 * w, h - 0.005],
            ),
            region(region::OUTLET, [-l, -w, -drop - 0.01], [l, w, -drop]),
            region(region::HOPPER, [-l, -w, 0.0], [l, w, h]),
        ],
        sinks: vec![outlet_below(-drop)],
        full_volume_m3: cavity.signed_volume(),
        up: [0.0, 0.0, 1.0],
    })
}

/// The drum: its shell, the exact inner surface of a cylinder of the drum's diameter about +y
/// (`drum`), and two flat side walls closing it at y = ±length/2 (`side_wall_back` at −y,
/// `side_wall_front` at +y), the glass windows of the GranuDrum's cell. All three are rotors
/// about +y through the origin with sense +1, so the side walls turn with the drum as the
/// windows of the real cell do; they are separate parts so an instrument can give them their
/// own material. The side walls are planes: the shell keeps every particle within the drum's
/// radius, so only the disc of the plane inside the shell is ever touched.
fn drum(d: &Dimensions) -> Result<Assembly, GeometryError> {
    let name = "drum";
    let r = 0.5e-3 * d.get("drum_diameter_mm");
    let l = 1e-3 * d.get("drum_length_mm");
    let axis = [0.0, 1.0, 0.0];
    let rotor = |part: &str, shape: Shape| Part {
        name: part.into(),
        shape,
        role: Role::Rotor { sense: 1 },
        origin: [0.0; 3],
        axis,
    };
    let shell = Shape::Cylinder {
        base: [0.0, -0.5 * l, 0.0],
        axis,
        radius: r,
        length: l,
        inside: true,
    };
    let side = |y: f64, ny: f64| Shape::Plane {
        point: [0.0, y, 0.0],
        normal: [0.0, ny, 0.0],
    };
    let f = 0.6 * r;
    let y = 0.5 * l - 0.002f64.min(0.2 * l);
    Ok(Assembly {
        name: name.into(),
        dims: d.clone(),
        domain: Aabb::new(
            [-r - 0.01, -0.5 * l - 0.01, -r - 0.01],
            [r + 0.01, 0.5 * l + 0.01, r + 0.01],
        ),
        parts: vec![
            rotor(DRUM_SHELL, shell),
            rotor(DRUM_SIDE_BACK, side(-0.5 * l, 1.0)),
            rotor(DRUM_SIDE_FRONT, side(0.5 * l, -1.0)),
        ],
        regions: vec![
            region(region::FACTORY, [-f, -y, -f], [f, y, f]),
            region(region::HOPPER, [-r, -0.5 * l, -r], [r, 0.5 * l, r]),
        ],
        sinks: Vec::new(),
        full_volume_m3: std::f64::consts::PI * r * r * l,
        up: [0.0, 0.0, 1.0],
    })
}

/// The outlet sink: every centre below height `z` (m).
fn outlet_below(z: f64) -> Sink {
    Sink {
        name: region::OUTLET.into(),
        region: SinkRegion::Below { axis: 2, value: z },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_geometry_builds_with_its_defaults_and_knows_its_volume() {
        // References: π R² H for the flat bin; frustum π h (R² + R r₀ + r₀²)/3 plus cylinder for
        // the cone; L W H for the slot bin; π R² L for the drum. Tolerance 0.5 % (64-gon
        // facets: 1 − sin(2π/64)·64/2π = 0.16 %).
        let pi = std::f64::consts::PI;
        let (r, r0) = (0.05f64, 0.01f64);
        let zc = (r - r0) / 30f64.to_radians().tan();
        let expect = [
            ("cylindrical-bin", pi * r * r * 0.2),
            (
                "conical-hopper",
                pi * zc * (r * r + r * r0 + r0 * r0) / 3.0 + pi * r * r * 0.15,
            ),
            ("slot-bin", 0.12 * 0.06 * 0.15),
            ("drum", pi * 0.042 * 0.042 * 0.02),
        ];
        for name in NAMES {
            let a = build(name, &dimensions(name).unwrap()).unwrap();
            assert!(a.region(region::FACTORY).is_some(), "{name}");
            if let Some((_, v)) = expect.iter().find(|(n, _)| n == name) {
                assert!(
                    (a.full_volume_m3 / v - 1.0).abs() < 0.005,
                    "{name}: {}",
                    a.full_volume_m3
                );
            }
            let gates = a.parts.iter().filter(|p| p.role == Role::Gate).count();
            let gated = !matches!(*name, "drum" | rheometer::NAME);
            assert_eq!(gates, usize::from(gated), "{name}");
        }
        let e = dimensions("silo").unwrap_err();
        assert!(e.to_string().contains("known: cylindrical-bin"), "{e}");
    }

    /// The drum is a shell and two side walls, all turning about +y through the origin: the
    /// shell's inner radius is the drum radius and the side walls face each other one drum
    /// length apart; its volume is π R² L exactly (the shell is an exact cylinder).
    #[test]
    fn the_drum_is_a_shell_between_two_side_walls_turning_about_y() {
        let mut d = dimensions("drum").unwrap();
        assert_eq!(d.get("drum_diameter_mm"), 84.0);
        assert_eq!(d.get("drum_length_mm"), 20.0);
        d.set("drum_length_mm", 30.0).unwrap();
        let a = build("drum", &d).unwrap();
        let names: Vec<&str> = a.parts.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, [DRUM_SHELL, DRUM_SIDE_BACK, DRUM_SIDE_FRONT]);
        let (r, l) = (0.042, 0.03);
        for p in &a.parts {
            assert_eq!(p.role, Role::Rotor { sense: 1 }, "{}", p.name);
            assert_eq!(p.axis, [0.0, 1.0, 0.0], "{}", p.name);
            assert_eq!(p.origin, [0.0; 3], "{}", p.name);
        }
        match &a.part(DRUM_SHELL).unwrap().shape {
            Shape::Cylinder {
                base,
                axis,
                radius,
                length,
                inside,
            } => {
                assert_eq!((*base, *axis), ([0.0, -0.5 * l, 0.0], [0.0, 1.0, 0.0]));
                assert!((radius - r).abs() < 1e-15 && (length - l).abs() < 1e-15 && *inside);
            }
            other => panic!("shell: {other:?}"),
        }
        // Each side wall's normal points into the cell, towards the other wall.
        for (part, y, ny) in [
            (DRUM_SIDE_BACK, -0.5 * l, 1.0),
            (DRUM_SIDE_FRONT, 0.5 * l, -1.0),
        ] {
            match &a.part(part).unwrap().shape {
                Shape::Plane { point, normal } => {
                    assert!((point[1] - y).abs() < 1e-15, "{part}");
                    assert_eq!(*normal, [0.0, ny, 0.0], "{part}");
                }
                other => panic!("{part}: {other:?}"),
            }
        }
        assert!((a.full_volume_m3 / (std::f64::consts::PI * r * r * l) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn revolved_cavity_is_closed_and_outward() {
        let m = revolve(
            &[
                [0.0, 0.0],
                [0.01, 0.0],
                [0.05, 0.07],
                [0.05, 0.2],
                [0.0, 0.2],
            ],
            48,
        );
        assert_eq!(m.open_edges(), 0);
        assert!(m.signed_volume() > 0.0);
    }
}
