//! Clearances between parts: the smallest gap between two mesh parts, each at its own rotation
//! angle, measured from every vertex of one to the surface of the other and back.
//!
//! The gap is signed with the normal of the nearest triangle when the nearest point is inside
//! a face: negative when a vertex lies on the material side of the other part (inside a screw,
//! beyond a wall), so intersecting parts report a negative gap. Vertex-to-surface distances miss edge-to-edge minima between two
//! coarse facets; on the builders' meshes (edges of a few millimetres, surfaces parallel where
//! parts come close) the error is far below a particle diameter.

use crate::{Part, Role};
use feedtwin_core::Vec3;
use feedtwin_core::sdk::vec3;
use feedtwin_core::walls::mesh::Feature;
use feedtwin_core::walls::{Shape, TriMeshWall, rotate};

/// The smallest gap found between two parts.
#[derive(Debug, Clone, PartialEq)]
pub struct Clearance {
    /// First part.
    pub a: String,
    /// Second part.
    pub b: String,
    /// Smallest gap (m); `f64::INFINITY` when nothing is within the search range.
    pub gap_m: f64,
}

/// World position of body-frame point `p` of `part` turned by `angle` (rad, right-handed
/// about the part's axis; static parts ignore it).
pub fn to_world(part: &Part, angle: f64, p: Vec3) -> Vec3 {
    match part.role {
        Role::Wall | Role::DividingWall | Role::Gate => p,
        _ => vec3::add(
            part.origin,
            rotate(
                vec3::sub(p, part.origin),
                part.axis,
                angle.cos(),
                angle.sin(),
            ),
        ),
    }
}

fn to_body(part: &Part, angle: f64, p: Vec3) -> Vec3 {
    to_world(part, -angle, p)
}

fn mesh(part: &Part) -> Option<&TriMeshWall> {
    match &part.shape {
        Shape::Mesh(m) => Some(m),
        _ => None,
    }
}

/// One-sided signed gap: vertices of `a` against the surface of `b`.
fn one_way(a: &Part, angle_a: f64, b: &Part, angle_b: f64, range: f64) -> f64 {
    let (Some(ma), Some(mb)) = (mesh(a), mesh(b)) else {
        return f64::INFINITY;
    };
    let mut best = f64::INFINITY;
    let mut cand = Vec::new();
    for &v in ma.vertices() {
        let q = to_body(b, angle_b, to_world(a, angle_a, v));
        cand.clear();
        mb.candidates(q, range, &mut cand);
        let mut near = (f64::INFINITY, 1.0);
        for &t in &cand {
            let Some(c) = mb.closest(t, q) else { continue };
            let d = vec3::sub(q, c.point);
            let dist = vec3::norm(d);
            if dist < near.0 {
                let tri = mb.triangles()[t as usize].map(|k| mb.vertices()[k as usize]);
                let n = vec3::cross(vec3::sub(tri[1], tri[0]), vec3::sub(tri[2], tri[0]));
                // Only a face point tells the side: beside an open mesh's border (a wall's
                // opening) the nearest point is on an edge and the face normal says nothing.
                // Gates and dividing walls are sheets touched from both sides: no behind.
                let sheet = matches!(b.role, Role::Gate | Role::DividingWall);
                let behind =
                    !sheet && matches!(c.feature, Feature::Face(_)) && vec3::dot(d, n) < 0.0;
                near = (dist, if behind { -1.0 } else { 1.0 });
            }
        }
        best = best.min(near.0 * near.1);
    }
    best
}

/// The smallest signed gap (m) between parts `a` and `b` at their angles, looking no further
/// than `range` (m).
pub fn gap(a: &Part, angle_a: f64, b: &Part, angle_b: f64, range: f64) -> f64 {
    one_way(a, angle_a, b, angle_b, range).min(one_way(b, angle_b, a, angle_a, range))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::cylinder;

    fn rod(name: &str, y: f64, role: Role) -> Part {
        // Rods of different lengths, so that no end cap lies in another's plane.
        let end = 0.1 - 10.0 * y;
        let m = cylinder([0.0, y, 0.0], [end, y, 0.0], 0.005, 64);
        Part {
            name: name.into(),
            shape: Shape::Mesh(m.into_wall(name).unwrap()),
            role,
            origin: [0.0, 0.0, 0.0],
            axis: [1.0, 0.0, 0.0],
        }
    }

    #[test]
    fn gap_between_parallel_rods_is_centre_distance_minus_radii() {
        // Two rods of radius 5 mm, axes 12 mm apart: 2 mm gap (polygon facets with 64 sides
        // lie within r(1 − cos(π/64)) = 6 µm of the circle).
        let a = rod("a", 0.0, Role::Wall);
        let b = rod("b", 0.012, Role::Wall);
        let g = gap(&a, 0.0, &b, 0.0, 0.01);
        assert!((g - 0.002).abs() < 2e-5, "{g}");
        // 9 mm apart they overlap by 1 mm.
        let c = rod("c", 0.009, Role::Wall);
        let g = gap(&a, 0.0, &c, 0.0, 0.01);
        assert!(g < 0.0 && (g + 0.001).abs() < 2e-5, "{g}");
        // Turning rod c by π about the x axis through the origin puts it at y = −9 mm, still
        // overlapping a; by π/2 it sits at z = 9 mm.
        let d = rod("d", 0.009, Role::Screw { index: 0, sense: 1 });
        let g = gap(&a, 0.0, &d, std::f64::consts::PI, 0.01);
        assert!((g + 0.001).abs() < 2e-5, "{g}");
    }
}
