//! Building triangle meshes for walls and bodies: a growable triangle soup with quads, strips
//! between rings, extruded polygons and ear-clipped caps, plus the enclosed volume of a closed
//! oriented mesh (the sum of signed tetrahedra from the origin).
//!
//! Orientation: core contacts are two-sided, but exported normals and closed-volume sums need a
//! convention. Here a triangle (a, b, c) has normal (b − a) × (c − a). A solid's mesh (a screw)
//! has normals pointing out of the solid, towards the particles; a cavity's mesh (a hopper's
//! inside) built with [`MeshBuilder::flip`] has normals pointing into the cavity, also towards
//! the particles. [`MeshBuilder::signed_volume`] is positive for outward normals.

use crate::{GeometryError, Part, Role};
use feedtwin_core::Vec3;
use feedtwin_core::sdk::vec3;
use feedtwin_core::walls::{Shape, TriMeshWall};
use std::sync::Arc;

/// Triangles whose doubled area is below this (m²) are dropped: they arise where a strip
/// meets a point (a cone tip, a collapsed edge) and core refuses zero-area triangles.
const MIN_AREA2: f64 = 1e-16;

/// A triangle soup under construction.
#[derive(Debug, Clone, Default)]
pub struct MeshBuilder {
    /// Vertices (m).
    pub vertices: Vec<Vec3>,
    /// Triangles as vertex indices.
    pub triangles: Vec<[u32; 3]>,
}

impl MeshBuilder {
    /// An empty mesh.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a vertex and returns its index.
    pub fn vertex(&mut self, p: Vec3) -> u32 {
        self.vertices.push(p);
        (self.vertices.len() - 1) as u32
    }

    /// Adds triangle (a, b, c) unless it is degenerate.
    pub fn tri(&mut self, a: u32, b: u32, c: u32) {
        let [pa, pb, pc] = [a, b, c].map(|k| self.vertices[k as usize]);
        let n = vec3::cross(vec3::sub(pb, pa), vec3::sub(pc, pa));
        if vec3::norm(n) > MIN_AREA2 {
            self.triangles.push([a, b, c]);
        }
    }

    /// Adds quad (a, b, c, d) as two triangles, split along its shorter diagonal.
    pub fn quad(&mut self, a: u32, b: u32, c: u32, d: u32) {
        let p = |k: u32| self.vertices[k as usize];
        if vec3::norm(vec3::sub(p(a), p(c))) <= vec3::norm(vec3::sub(p(b), p(d))) {
            self.tri(a, b, c);
            self.tri(a, c, d);
        } else {
            self.tri(a, b, d);
            self.tri(b, c, d);
        }
    }

    /// Connects two rings (or open polylines) of equal length with quads: `lo[i], lo[i+1],
    /// hi[i+1], hi[i]`, so a ring counter-clockwise about a direction d with `hi` displaced
    /// along d gets normals pointing away from d's axis.
    pub fn strip(&mut self, lo: &[u32], hi: &[u32], closed: bool) {
        assert_eq!(lo.len(), hi.len(), "strip rings must have equal length");
        let n = lo.len();
        let m = if closed { n } else { n - 1 };
        for i in 0..m {
            let j = (i + 1) % n;
            self.quad(lo[i], lo[j], hi[j], hi[i]);
        }
    }

    /// Appends another mesh.
    pub fn append(&mut self, other: &MeshBuilder) {
        let off = self.vertices.len() as u32;
        self.vertices.extend_from_slice(&other.vertices);
        self.triangles
            .extend(other.triangles.iter().map(|t| t.map(|k| k + off)));
    }

    /// Reverses every triangle (normals point the other way).
    pub fn flip(mut self) -> Self {
        for t in &mut self.triangles {
            t.swap(1, 2);
        }
        self
    }

    /// The same mesh with `f` applied to every vertex.
    pub fn map(mut self, f: impl Fn(Vec3) -> Vec3) -> Self {
        for v in &mut self.vertices {
            *v = f(*v);
        }
        self
    }

    /// Enclosed volume (m³) of a closed mesh: Σ a · (b × c) / 6 over triangles, positive for
    /// outward normals. Meaningless for an open mesh.
    pub fn signed_volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|k| self.vertices[k as usize]);
                vec3::dot(a, vec3::cross(b, c))
            })
            .sum::<f64>()
            / 6.0
    }

    /// Number of edges used by exactly one triangle, counted with orientation: zero for a
    /// closed, consistently oriented mesh (every directed edge a→b has its partner b→a).
    pub fn open_edges(&self) -> usize {
        use std::collections::HashMap;
        let mut count: HashMap<(u32, u32), i32> = HashMap::new();
        // Vertices may be duplicated where parts meet; key them by position.
        let mut id: HashMap<[u64; 3], u32> = HashMap::new();
        let key = |p: Vec3| p.map(|c| (c * 1e9).round() as i64 as u64);
        let canon: Vec<u32> = self
            .vertices
            .iter()
            .map(|&p| {
                let n = id.len() as u32;
                *id.entry(key(p)).or_insert(n)
            })
            .collect();
        for t in &self.triangles {
            for k in 0..3 {
                let (a, b) = (canon[t[k] as usize], canon[t[(k + 1) % 3] as usize]);
                *count.entry((a, b)).or_insert(0) += 1;
                *count.entry((b, a)).or_insert(0) -= 1;
            }
        }
        count
            .values()
            .filter(|&&c| c > 0)
            .map(|&c| c as usize)
            .sum()
    }

    /// A part whose surface is this mesh, about the z axis through the origin (the axis
    /// matters only for driven parts).
    pub fn into_part(self, name: &str, role: Role) -> Result<Part, GeometryError> {
        Ok(Part {
            name: name.into(),
            shape: Shape::Mesh(self.into_wall(name)?),
            role,
            origin: [0.0; 3],
            axis: [0.0, 0.0, 1.0],
        })
    }

    /// The core wall mesh.
    pub fn into_wall(self, part: &str) -> Result<Arc<TriMeshWall>, GeometryError> {
        TriMeshWall::new(self.vertices, self.triangles)
            .map(Arc::new)
            .map_err(|e| GeometryError::Inconsistent {
                geometry: part.to_string(),
                message: format!("mesh of `{part}`: {e}"),
            })
    }
}

/// Makes a closed solid's normals point outwards (they point to the particles).
pub fn outward(m: MeshBuilder) -> MeshBuilder {
    if m.signed_volume() < 0.0 { m.flip() } else { m }
}

/// A screw along x: its axis at (y, z) = (`axis_y`, `axis_z`), from `x_start` to `x_end`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScrewSpec {
    /// Axis position y (m).
    pub axis_y: f64,
    /// Axis position z (m).
    pub axis_z: f64,
    /// Start of the core (m).
    pub x_start: f64,
    /// End of the core (m); the flight ends half a thickness before it.
    pub x_end: f64,
    /// Outer (flight tip) radius R (m).
    pub radius: f64,
    /// Core radius r_c (m).
    pub core_radius: f64,
    /// Pitch p (m).
    pub pitch: f64,
    /// Axial flight thickness t (m).
    pub flight: f64,
    /// Segments per turn (a multiple of 4 keeps core and flight vertices at the same angles).
    pub segments: usize,
}

/// A screw at angle zero: a closed core cylinder and a closed helical flight of rectangular
/// axial section (radii r_c to R, axial thickness t) on it, outward normals.
///
/// At body angle θ (from +y towards +z about +x) the flight's mid-surface is at
/// x = x₀ − p θ / 2π, x₀ = x_end − t/2: a left-handed helix, so that turning right-handed
/// about +x moves the flights, and the material between them, towards +x. Per pitch the flight
/// holds t · π(R² − r_c²) (a band of axial thickness t fills t/p of every axial line).
pub fn helical_screw(s: &ScrewSpec) -> MeshBuilder {
    let (y0, z0, n) = (s.axis_y, s.axis_z, s.segments);
    let mut m = outward(cylinder(
        [s.x_start, y0, z0],
        [s.x_end, y0, z0],
        s.core_radius,
        n,
    ));
    let (t, p) = (s.flight, s.pitch);
    let x0 = s.x_end - 0.5 * t;
    let x_last = s.x_start + 0.5 * t;
    let theta_max = std::f64::consts::TAU * (x0 - x_last) / p;
    let steps = (theta_max / std::f64::consts::TAU * n as f64).ceil() as usize;
    let rm = 0.5 * (s.core_radius + s.radius);
    // Axial section (radius, axial offset): a rectangle with a midpoint on each radial side,
    // so that the twisted flank quads are split once radially.
    let section = [
        (s.core_radius, -0.5 * t),
        (rm, -0.5 * t),
        (s.radius, -0.5 * t),
        (s.radius, 0.5 * t),
        (rm, 0.5 * t),
        (s.core_radius, 0.5 * t),
    ];
    let mut f = MeshBuilder::new();
    let mut rings: Vec<Vec<u32>> = Vec::with_capacity(steps + 1);
    for k in 0..=steps {
        let th = theta_max * k as f64 / steps as f64;
        let xc = x0 - p * th / std::f64::consts::TAU;
        let ring = section
            .iter()
            .map(|&(rho, ds)| f.vertex([xc + ds, y0 + rho * th.cos(), z0 + rho * th.sin()]))
            .collect();
        rings.push(ring);
    }
    for k in 0..steps {
        let (a, b) = (rings[k].clone(), rings[k + 1].clone());
        f.strip(&a, &b, true);
    }
    let strip_tris = f.triangles.len();
    for ring in [&rings[0], &rings[steps]] {
        // The end faces are planar rectangles with a midpoint on each radial side; a fan from
        // one midpoint covers them without a zero-area triangle (which would leave a crack).
        for j in 2..ring.len() {
            f.tri(ring[1], ring[j], ring[(j + 1) % ring.len()]);
        }
    }
    fix_end_orientation(&mut f, strip_tris);
    m.append(&outward(f));
    m
}

/// The strips are consistently oriented among themselves; the two end fans were emitted with
/// the same winding, so one of them disagrees with the strips. Flip the fan whose edges run
/// the same way as the strip edges they share.
fn fix_end_orientation(f: &mut MeshBuilder, strip_tris: usize) {
    use std::collections::HashSet;
    let strip: HashSet<(u32, u32)> = f.triangles[..strip_tris]
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .collect();
    for t in f.triangles[strip_tris..].iter_mut() {
        let same = [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])]
            .iter()
            .any(|e| strip.contains(e));
        if same {
            t.swap(1, 2);
        }
    }
}

/// Signed area of a polygon in the plane (positive counter-clockwise).
pub fn polygon_area(poly: &[[f64; 2]]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            a[0] * b[1] - a[1] * b[0]
        })
        .sum::<f64>()
        / 2.0
}

/// Clips a polygon to the half-plane `n · p ≤ c` (Sutherland–Hodgman, one edge).
pub fn clip_polygon(poly: &[[f64; 2]], n: [f64; 2], c: f64) -> Vec<[f64; 2]> {
    let f = |p: [f64; 2]| n[0] * p[0] + n[1] * p[1] - c;
    let mut out = Vec::new();
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        let (fa, fb) = (f(a), f(b));
        if fa <= 0.0 {
            out.push(a);
        }
        if (fa < 0.0 && fb > 0.0) || (fa > 0.0 && fb < 0.0) {
            let s = fa / (fa - fb);
            out.push([a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]);
        }
    }
    out
}

/// Triangulates a simple counter-clockwise polygon by ear clipping; returns index triples into
/// `poly`, each counter-clockwise. Collinear vertices are allowed.
pub fn triangulate(poly: &[[f64; 2]]) -> Vec<[u32; 3]> {
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let scale = poly
        .iter()
        .fold(0.0f64, |m, p| m.max(p[0].abs()).max(p[1].abs()));
    let eps = 1e-14 * scale * scale;
    let mut idx: Vec<usize> = (0..poly.len()).collect();
    let mut out = Vec::new();
    let mut guard = 0;
    while idx.len() > 3 && guard < 10 * poly.len() * poly.len() {
        guard += 1;
        let n = idx.len();
        let mut clipped = false;
        for i in 0..n {
            let (ia, ib, ic) = (idx[(i + n - 1) % n], idx[i], idx[(i + 1) % n]);
            let (a, b, c) = (poly[ia], poly[ib], poly[ic]);
            let turn = cross(a, b, c);
            if turn.abs() <= eps {
                // A collinear vertex adds nothing; drop it.
                idx.remove(i);
                clipped = true;
                break;
            }
            if turn < 0.0 {
                continue;
            }
            let inside = idx.iter().any(|&k| {
                k != ia
                    && k != ib
                    && k != ic
                    && cross(a, b, poly[k]) >= -eps
                    && cross(b, c, poly[k]) >= -eps
                    && cross(c, a, poly[k]) >= -eps
            });
            if !inside {
                out.push([ia as u32, ib as u32, ic as u32]);
                idx.remove(i);
                clipped = true;
                break;
            }
        }
        if !clipped {
            break;
        }
    }
    if idx.len() == 3 && cross(poly[idx[0]], poly[idx[1]], poly[idx[2]]) > eps {
        out.push([idx[0] as u32, idx[1] as u32, idx[2] as u32]);
    }
    out
}

/// A planar polygon (counter-clockwise in its (u, v) coordinates) placed in space by
/// `place(u, v)`, triangulated; normals follow u × v of the placement.
pub fn cap(poly: &[[f64; 2]], place: impl Fn([f64; 2]) -> Vec3) -> MeshBuilder {
    let mut m = MeshBuilder::new();
    for &p in poly {
        m.vertex(place(p));
    }
    for t in triangulate(poly) {
        m.tri(t[0], t[1], t[2]);
    }
    m
}

/// The polygon `poly` (counter-clockwise in (u, v)) extruded as a closed prism from `place(u,
/// v, 0)` to `place(u, v, 1)`; normals point out of the prism when (u, v, w) is right-handed.
pub fn prism(poly: &[[f64; 2]], place: impl Fn([f64; 2], f64) -> Vec3) -> MeshBuilder {
    let mut m = cap(poly, |p| place(p, 0.0)).flip();
    m.append(&cap(poly, |p| place(p, 1.0)));
    m.append(&extrude(poly, true, place));
    m
}

/// The lateral surface of `line` (counter-clockwise in (u, v); a ring if `closed`) swept from
/// w = 0 to w = 1; normals point to the right of the direction of travel, i.e. out of a
/// counter-clockwise ring.
pub fn extrude(
    line: &[[f64; 2]],
    closed: bool,
    place: impl Fn([f64; 2], f64) -> Vec3,
) -> MeshBuilder {
    let mut m = MeshBuilder::new();
    let lo: Vec<u32> = line.iter().map(|&p| m.vertex(place(p, 0.0))).collect();
    let hi: Vec<u32> = line.iter().map(|&p| m.vertex(place(p, 1.0))).collect();
    // lo[i], lo[i+1], hi[i+1]: (e) × (w) points right of e for right-handed (u, v, w).
    m.strip(&lo, &hi, closed);
    m
}

/// A closed cylinder of `radius` about the axis from `a` to `b`, `n` sides, outward normals.
pub fn cylinder(a: Vec3, b: Vec3, radius: f64, n: usize) -> MeshBuilder {
    let axis = vec3::sub(b, a);
    let len = vec3::norm(axis);
    let w = vec3::scale(axis, 1.0 / len);
    let helper = if w[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let u = vec3::scale(
        vec3::cross(w, helper),
        1.0 / vec3::norm(vec3::cross(w, helper)),
    );
    let v = vec3::cross(w, u);
    let ring: Vec<[f64; 2]> = (0..n)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / n as f64;
            [radius * t.cos(), radius * t.sin()]
        })
        .collect();
    prism(&ring, |p, s| {
        vec3::add(
            vec3::axpy(a, s * len, w),
            vec3::add(vec3::scale(u, p[0]), vec3::scale(v, p[1])),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cylinder_volume_is_the_polygon_prism_volume() {
        // Reference: a regular n-gon of circumradius r has area (n/2) r² sin(2π/n).
        let (r, h, n) = (0.01, 0.05, 40);
        let m = cylinder([0.0; 3], [0.0, 0.0, h], r, n);
        let exact = 0.5 * n as f64 * r * r * (std::f64::consts::TAU / n as f64).sin() * h;
        assert!((m.signed_volume() - exact).abs() < 1e-12 * exact.max(1.0));
        assert_eq!(m.open_edges(), 0);
        assert!((m.clone().flip().signed_volume() + exact).abs() < 1e-15);
    }

    #[test]
    fn ear_clipping_covers_a_non_convex_polygon() {
        // An L shape of area 3 (three unit squares), with a collinear vertex on one edge.
        let poly = [
            [0.0, 0.0],
            [1.0, 0.0],
            [2.0, 0.0],
            [2.0, 1.0],
            [1.0, 1.0],
            [1.0, 2.0],
            [0.0, 2.0],
        ];
        let tris = triangulate(&poly);
        let area: f64 = tris
            .iter()
            .map(|t| polygon_area(&t.map(|k| poly[k as usize])))
            .sum();
        assert!((area - 3.0).abs() < 1e-12, "{area}");
        assert!(
            tris.iter()
                .all(|t| polygon_area(&t.map(|k| poly[k as usize])) > 0.0)
        );
        // Clipping to x ≤ 1 keeps the 1 × 2 column.
        let c = clip_polygon(&poly, [1.0, 0.0], 1.0);
        assert!((polygon_area(&c) - 2.0).abs() < 1e-12);
    }
}
