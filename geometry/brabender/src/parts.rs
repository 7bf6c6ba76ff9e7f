//! The feeder's surfaces as meshes: the figure-eight outline of trough and barrel, the hopper
//! cross-sections extruded along the screws, the helical screw flights on their cores and the
//! agitator; also the closed cavities whose volumes the fill level refers to.
//!
//! Cross-sections are polygons in the (y, z) plane, counter-clockwise, extruded along +x, so
//! ([`feedtwin_geometry::mesh::extrude`]) their lateral surfaces face out of the cavity; walls
//! are those surfaces flipped, facing the particles.

use crate::layout::Layout;
use feedtwin_core::Vec3;
use feedtwin_geometry::mesh::{self, MeshBuilder};
use std::f64::consts::{PI, TAU};

pub use mesh::outward;

/// Points of the arc of circle `i` (centre (y_i, 0), radius R_t) from angle `from` to `to`
/// (rad, measured from +y towards +z) in `n` segments, both ends included.
fn arc(l: &Layout, i: usize, from: f64, to: f64, n: usize) -> Vec<[f64; 2]> {
    (0..=n)
        .map(|k| {
            let psi = from + (to - from) * k as f64 / n as f64;
            [l.screw_y(i) + l.rt * psi.cos(), l.rt * psi.sin()]
        })
        .collect()
}

/// Segments of one circle's outer arc (between the cusps), even so that the arc's midpoint
/// (the outermost point, at z = 0) is a vertex shared by trough and barrel.
fn arc_segments(l: &Layout) -> usize {
    let span = TAU - 2.0 * l.cusp_angle();
    let n = (l.segments as f64 * span / TAU).ceil() as usize;
    n + n % 2
}

/// The barrel's figure-eight outline, counter-clockwise, starting at the lower cusp.
pub fn barrel_ring(l: &Layout) -> Vec<[f64; 2]> {
    let (c, n) = (l.cusp_angle(), arc_segments(l));
    let mut ring = arc(l, 1, c - PI, PI - c, n);
    ring.pop();
    let mut left = arc(l, 0, c, TAU - c, n);
    left.pop();
    ring.extend(left);
    ring
}

/// The lower half of the figure-eight, from the left extreme (−y) under both screws to the
/// right extreme (+y), counter-clockwise.
fn trough_arcs(l: &Layout) -> Vec<[f64; 2]> {
    let (c, n) = (l.cusp_angle(), arc_segments(l) / 2);
    let mut pts = arc(l, 0, PI, TAU - c, n);
    pts.pop();
    pts.extend(arc(l, 1, c - PI, 0.0, n));
    pts
}

/// The upper half of the figure-eight from the right extreme over both screws to the left.
fn barrel_top_arcs(l: &Layout) -> Vec<[f64; 2]> {
    let (c, n) = (l.cusp_angle(), arc_segments(l) / 2);
    let mut pts = arc(l, 1, 0.0, PI - c, n);
    pts.pop();
    pts.extend(arc(l, 0, c, PI, n));
    pts
}

/// The bottom section's cross-section: trough arcs, vertical trough walls, sloped side walls,
/// closed by the top of the section; clipped to |y| ≤ `half` (the dividing wall).
pub fn bottom_ring(l: &Layout, half: f64) -> Vec<[f64; 2]> {
    let h0 = l.trough_half_width();
    let mut ring = trough_arcs(l);
    if l.zs > 0.0 {
        ring.push([h0, l.zs]);
    }
    ring.push([0.5 * l.w, l.z_bottom]);
    ring.push([-0.5 * l.w, l.z_bottom]);
    if l.zs > 0.0 {
        ring.push([-h0, l.zs]);
    }
    let ring = mesh::clip_polygon(&ring, [1.0, 0.0], half);
    mesh::clip_polygon(&ring, [-1.0, 0.0], half)
}

/// (y, z, s) → world point at x = x0 + s (x1 − x0).
fn along_x(x0: f64, x1: f64) -> impl Fn([f64; 2], f64) -> Vec3 {
    move |p, s| [x0 + s * (x1 - x0), p[0], p[1]]
}

/// The closed cavity of the bottom section (outward normals), |y| ≤ `half`.
pub fn bottom_cavity(l: &Layout, half: f64) -> MeshBuilder {
    mesh::prism(&bottom_ring(l, half), along_x(0.0, l.lh))
}

/// The closed cavity of the extension (outward normals), |y| ≤ `half`; empty without one.
pub fn extension_cavity(l: &Layout, half: f64) -> MeshBuilder {
    if l.z_top <= l.z_bottom {
        return MeshBuilder::new();
    }
    let rect = [
        [-half, l.z_bottom],
        [half, l.z_bottom],
        [half, l.z_top],
        [-half, l.z_top],
    ];
    mesh::prism(&rect, along_x(0.0, l.lh))
}

/// The trough: the lower figure-eight under the hopper and its vertical side walls.
pub fn trough(l: &Layout) -> MeshBuilder {
    let h0 = l.trough_half_width();
    let mut line = Vec::new();
    if l.zs > 0.0 {
        line.push([-h0, l.zs]);
    }
    line.extend(trough_arcs(l));
    if l.zs > 0.0 {
        line.push([h0, l.zs]);
    }
    mesh::extrude(&line, false, along_x(0.0, l.lh)).flip()
}

/// The barrel: the closed figure-eight tube from the hopper's front wall to the outlet.
pub fn barrel(l: &Layout) -> MeshBuilder {
    mesh::extrude(&barrel_ring(l), true, along_x(l.lh, l.xe)).flip()
}

/// The hopper walls: sloped side walls, extension side walls, the back wall and the front
/// wall with the barrel's opening.
pub fn hopper(l: &Layout) -> MeshBuilder {
    let h0 = l.trough_half_width();
    let (hw, zb, zt) = (0.5 * l.w, l.z_bottom, l.z_top);
    let x = along_x(0.0, l.lh);
    let mut m = MeshBuilder::new();
    m.append(&mesh::extrude(&[[h0, l.zs], [hw, zb]], false, &x).flip());
    m.append(&mesh::extrude(&[[-hw, zb], [-h0, l.zs]], false, &x).flip());
    // Back wall (x = 0) faces +x, into the hopper; the front wall (x = L) faces −x.
    let full = bottom_ring(l, hw);
    m.append(&mesh::cap(&full, |p| [0.0, p[0], p[1]]));
    let mut outline = vec![[h0, 0.0]];
    if l.zs > 0.0 {
        outline.push([h0, l.zs]);
    }
    outline.push([hw, zb]);
    outline.push([-hw, zb]);
    if l.zs > 0.0 {
        outline.push([-h0, l.zs]);
    }
    let top = barrel_top_arcs(l);
    // From (−h0, 0) over screw 0 and screw 1 back towards (h0, 0), excluding (h0, 0) itself.
    outline.extend(top.iter().rev().take(top.len() - 1));
    m.append(&mesh::cap(&outline, |p| [l.lh, p[0], p[1]]).flip());
    if zt > zb {
        m.append(&mesh::extrude(&[[hw, zb], [hw, zt]], false, &x).flip());
        m.append(&mesh::extrude(&[[-hw, zt], [-hw, zb]], false, &x).flip());
        let rect = [[-hw, zb], [hw, zb], [hw, zt], [-hw, zt]];
        m.append(&mesh::cap(&rect, |p| [0.0, p[0], p[1]]));
        m.append(&mesh::cap(&rect, |p| [l.lh, p[0], p[1]]).flip());
    }
    m
}

/// The dividing walls of the simplified domain: vertical planes at y = ±`half` from the sloped
/// walls up to the hopper top, facing the active part.
pub fn dividing_wall(l: &Layout) -> MeshBuilder {
    let h0 = l.trough_half_width();
    let z0 = if l.yd >= 0.5 * l.w {
        l.z_bottom
    } else {
        l.zs + (l.yd - h0) * (l.z_bottom - l.zs) / (0.5 * l.w - h0)
    };
    let x = along_x(0.0, l.lh);
    let mut m = mesh::extrude(&[[l.yd, z0], [l.yd, l.z_top]], false, &x).flip();
    m.append(&mesh::extrude(&[[-l.yd, l.z_top], [-l.yd, z0]], false, &x).flip());
    m
}

/// Screw `i` at angle zero: a core cylinder from the screw start to the outlet plane and a
/// helical flight of rectangular axial section (radii r_c to R, axial thickness t) on it
/// ([`mesh::helical_screw`]: left-handed, conveying towards +x when turning right-handed
/// about +x).
///
/// Both screws carry the same helix; at their closest approach (θ = 0 on screw 0, θ = π on
/// screw 1) the flights are then half a pitch apart, which is how two co-rotating screws of
/// equal pitch intermesh, and rotation keeps that offset.
pub fn screw(l: &Layout, i: usize) -> MeshBuilder {
    mesh::helical_screw(&mesh::ScrewSpec {
        axis_y: l.screw_y(i),
        axis_z: 0.0,
        x_start: l.xs,
        x_end: l.xe,
        radius: l.r,
        core_radius: l.rc,
        pitch: l.pitch,
        flight: l.flight,
        segments: l.segments,
    })
}

/// Screw `i` as an exact surface: the same core and flight as [`screw`] without facets.
pub fn analytic_screw(
    l: &Layout,
    i: usize,
) -> Result<feedtwin_core::walls::HelicalScrew, feedtwin_geometry::GeometryError> {
    feedtwin_core::walls::HelicalScrew::new(
        [l.xs, l.screw_y(i), 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        l.xe - l.xs,
        l.rc,
        l.r,
        l.pitch,
        l.flight,
    )
    .map_err(|e| feedtwin_geometry::GeometryError::Inconsistent {
        geometry: crate::NAME.into(),
        message: format!("screw_{i}: {e}"),
    })
}

/// The agitator at angle zero: a vertical shaft on the axis (x_a, 0) from the blades' lower
/// edge to their top, and `blades` plates in planes through the axis, the first along +x.
/// Each blade's outer edge follows the hopper's cross-section (vertical beside the trough,
/// then along the sloped walls) at the wall gap, so that it sweeps close to the walls when it
/// points across (±y); its lower edge clears the screw tips by the agitator–screw gap.
pub fn agitator(l: &Layout) -> MeshBuilder {
    let mut m = outward(mesh::cylinder(
        [l.xa, 0.0, l.za],
        [l.xa, 0.0, l.za_top],
        l.shaft_r,
        32,
    ));
    // Blade outline in (r, z), counter-clockwise; the inner edge is buried in the shaft.
    let r_in = 0.5 * l.shaft_r;
    let mut poly = vec![[r_in, l.za]];
    let mut zs = vec![l.za];
    for z in [l.zs, l.z_bottom] {
        if z > l.za && z < l.za_top {
            zs.push(z);
        }
    }
    // Where the front/back wall limit takes over, the outline has a kink too.
    let cap = l.xa - l.wall_gap;
    let h0 = l.trough_half_width();
    if l.z_bottom > l.zs {
        let z_cap = l.zs + (cap + l.wall_gap - h0) * (l.z_bottom - l.zs) / (0.5 * l.w - h0);
        if z_cap > l.za && z_cap < l.za_top && z_cap > l.zs && z_cap < l.z_bottom {
            zs.push(z_cap);
        }
    }
    zs.push(l.za_top);
    zs.sort_by(f64::total_cmp);
    for &z in &zs {
        poly.push([l.blade_radius(z), z]);
    }
    poly.push([r_in, l.za_top]);
    for b in 0..l.blades {
        let phi = TAU * b as f64 / l.blades as f64;
        let (er, et) = ([phi.cos(), phi.sin(), 0.0], [-phi.sin(), phi.cos(), 0.0]);
        let (xa, bt) = (l.xa, l.blade_t);
        let blade = mesh::prism(&poly, |p, s| {
            let w = (s - 0.5) * bt;
            [
                xa + p[0] * er[0] + w * et[0],
                p[0] * er[1] + w * et[1],
                p[1],
            ]
        });
        m.append(&outward(blade));
    }
    m
}

/// Point-in-polygon by crossings (the polygon may be non-convex).
pub fn in_polygon(poly: &[[f64; 2]], q: [f64; 2]) -> bool {
    let mut inside = false;
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + n - 1) % n]);
        if (a[1] > q[1]) != (b[1] > q[1]) {
            let x = a[0] + (q[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            if q[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}
