//! The wedge hopper over a single screw: a trough whose lower half-circle wraps the screw,
//! sloped side walls up to the hopper's top, a front wall with the tube's opening, the barrel
//! tube from the hopper to the outlet, the screw along +x, and a gate closing the tube's end.

use crate::parts::{need, region};
use feedtwin_core::sink::SinkRegion;
use feedtwin_core::{Aabb, Sink};
use feedtwin_geometry::mesh;
use feedtwin_geometry::{Assembly, Dimensions, GeometryError, Role, region};
use std::f64::consts::TAU;

pub(super) fn wedge_screw(d: &Dimensions) -> Result<Assembly, GeometryError> {
    let name = "wedge-screw";
    let mm = |k: &str| 1e-3 * d.get(k);
    let n = d.get("segments").round() as usize / 4 * 4;
    let (r, rc) = (
        0.5 * mm("screw_diameter_mm"),
        0.5 * mm("screw_core_diameter_mm"),
    );
    let rt = r + mm("barrel_clearance_mm");
    let (lh, hw, h) = (
        mm("hopper_length_mm"),
        0.5 * mm("hopper_top_width_mm"),
        mm("hopper_height_mm"),
    );
    let xe = lh + mm("barrel_length_mm");
    need(
        name,
        rc < r,
        "screw_core_diameter_mm must be below screw_diameter_mm",
    )?;
    need(
        name,
        hw > rt,
        "hopper_top_width_mm must exceed the trough width",
    )?;
    need(
        name,
        mm("flight_thickness_mm") < mm("screw_pitch_mm"),
        "flight_thickness_mm must be below screw_pitch_mm",
    )?;
    let half = n / 2;
    // Cross-section (y, z), counter-clockwise: the lower half-circle of the trough from −y to
    // +y, the sloped walls, the top.
    let lower: Vec<[f64; 2]> = (0..=half)
        .map(|k| {
            let t = std::f64::consts::PI * (1.0 + k as f64 / half as f64);
            [rt * t.cos(), rt * t.sin()]
        })
        .collect();
    let mut ring = lower.clone();
    ring.push([hw, h]);
    ring.push([-hw, h]);
    let along = |x0: f64, x1: f64| move |p: [f64; 2], s: f64| [x0 + s * (x1 - x0), p[0], p[1]];
    let mut line = lower.clone();
    line.insert(0, [-hw, h]);
    line.push([hw, h]);
    let mut walls = mesh::extrude(&line, false, along(0.0, lh)).flip();
    walls.append(&mesh::cap(&ring, |p| [0.0, p[0], p[1]]));
    // Front wall: the section minus the tube's opening (the upper half-circle).
    let mut front = vec![[rt, 0.0], [hw, h], [-hw, h], [-rt, 0.0]];
    front.extend((1..half).map(|k| {
        let t = std::f64::consts::PI * (1.0 - k as f64 / half as f64);
        [rt * t.cos(), rt * t.sin()]
    }));
    walls.append(&mesh::cap(&front, |p| [lh, p[0], p[1]]).flip());
    let circle: Vec<[f64; 2]> = (0..n)
        .map(|k| {
            let t = TAU * k as f64 / n as f64;
            [rt * t.cos(), rt * t.sin()]
        })
        .collect();
    walls.append(&mesh::extrude(&circle, true, along(lh, xe)).flip());
    let gate = mesh::cap(&circle, |p| [xe, p[0], p[1]]);
    let screw = mesh::helical_screw(&mesh::ScrewSpec {
        axis_y: 0.0,
        axis_z: 0.0,
        x_start: 1e-3,
        x_end: xe - 1e-3,
        radius: r,
        core_radius: rc,
        pitch: mm("screw_pitch_mm"),
        flight: mm("flight_thickness_mm"),
        segments: n,
    });
    let mut screw_part = screw.into_part("screw_0", Role::Screw { index: 0, sense: 1 })?;
    screw_part.axis = [1.0, 0.0, 0.0];
    let outlet = Aabb::new(
        [xe, -rt - 0.02, -rt - 0.06],
        [xe + 0.03, rt + 0.02, rt + 0.01],
    );
    let cavity = mesh::prism(&ring, along(0.0, lh));
    let z_lo = 0.3 * h;
    let fy = rt + (hw - rt) * z_lo / h - 0.005;
    Ok(Assembly {
        name: name.into(),
        dims: d.clone(),
        domain: Aabb::new(
            [-0.01, -hw - 0.01, outlet.min[2] - 0.01],
            [xe + 0.04, hw + 0.01, h + 0.02],
        ),
        parts: vec![
            walls.into_part("hopper", Role::Wall)?,
            screw_part,
            gate.into_part("gate", Role::Gate)?,
        ],
        regions: vec![
            region(
                region::FACTORY,
                [0.005, -fy, z_lo],
                [lh - 0.005, fy, h - 0.005],
            ),
            region(region::OUTLET, outlet.min, outlet.max),
            region(region::FRONT, [0.5 * lh, -hw, -rt], [lh, hw, h]),
            region(region::BACK, [0.0, -hw, -rt], [0.5 * lh, hw, h]),
            region(region::HOPPER, [0.0, -hw, -rt], [lh, hw, h]),
        ],
        sinks: vec![Sink {
            name: region::OUTLET.into(),
            region: SinkRegion::Box(outlet),
        }],
        full_volume_m3: cavity.signed_volume(),
        up: [0.0, 0.0, 1.0],
    })
}
