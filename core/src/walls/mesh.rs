//! Triangle-mesh walls: a triangle mesh with edge and vertex topology, the candidate triangles
//! near a sphere, the closest point on a triangle with the feature it lies on, the reduction of
//! one particle's per-triangle contacts to one contact per touching surface region, and STL
//! reading and writing.
//!
//! # Candidate search
//!
//! The triangles' axis-aligned boxes are held in a bounding-volume hierarchy from parry
//! ([`parry3d_f64::partitioning::Bvh`], binned SAH build). A query intersects the box of the
//! sphere grown by the search range with the hierarchy and keeps the triangles whose exact
//! closest point (Ericson 2005, §5.1.5) is within range, sorted by triangle index so that what
//! follows does not depend on the tree's layout. The list is rebuilt with the skin, so the
//! query runs once per particle per list build, not per step.
//!
//! # One contact per touching region
//!
//! Each candidate triangle reports its own closest point, so a sphere over a shared edge or
//! vertex sees the same point several times, and a sphere over a face near an edge also sees
//! the neighbour's edge point (a spurious, weaker second contact). The physical contacts are
//! the local minima of the distance from the sphere centre q to the mesh surface. Because the
//! distance to one triangle is convex, a closest point c of triangle t on feature f (face, edge
//! or vertex) is a local minimum over the mesh exactly when c is also the closest point of every
//! other triangle incident to f, i.e. no incident triangle is closer to q. So
//! [`TriMeshWall::deduplicate`]:
//!
//! 1. keeps every face point (an interior point has only its own triangle around it);
//! 2. keeps an edge or vertex point only if every triangle incident to that edge or vertex has
//!    its own closest point there, within a tolerance (otherwise that triangle holds a closer
//!    point and this one is not a local minimum). Points are compared, not distances: along a
//!    flat neighbour the distance changes only quadratically with the offset, so a distance
//!    tolerance would merge points that are far apart;
//! 3. of the survivors, keeps the first (by triangle index) of those that lie on the same
//!    edge or vertex or whose points coincide within the tolerance (one point reported by
//!    several triangles, possibly classified differently by rounding);
//! 4. of survivors whose normals (q minus the point) differ by less than [`SMOOTH_JOIN_DEG`],
//!    keeps the deepest: such faces are facets of one curved surface, whose contact is one (two
//!    would double the force on a sphere pressed into a concave facet join, and launch it).
//!
//! A concave corner keeps one contact per face, a convex edge or vertex one contact, a flat
//! or finely tessellated curved mesh one contact wherever the sphere is. The tolerance is 10⁻⁹ of the sphere radius (or
//! 10⁻¹² of the mesh size if larger): far above rounding, far below any contact's size.
//!
//! # STL
//!
//! [`read_stl`] reads ASCII and binary STL (binary: an 80-byte header, a little-endian u32
//! triangle count, then 50 bytes per triangle: normal and three vertices as f32, a u16
//! attribute) and merges vertices closer than a tolerance, since STL stores every triangle's
//! corners separately and the topology above needs shared vertices. [`write_stl`] writes
//! either form.

use crate::Error;
use feedtwin_contact_sdk::vec3::{self, Vec3};
use parry3d_f64::bounding_volume::Aabb as PAabb;
use parry3d_f64::math::Vector as PVec;
use parry3d_f64::partitioning::{Bvh, BvhBuildStrategy};
use std::collections::HashMap;
use std::path::Path;

/// The feature of a triangle mesh a closest point lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Feature {
    /// Inside triangle t.
    Face(u32),
    /// On mesh edge e (edge ids are shared by the triangles on both sides).
    Edge(u32),
    /// On mesh vertex v.
    Vertex(u32),
}

/// A closest point on one triangle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Closest {
    /// The point (body frame, m).
    pub point: Vec3,
    /// The feature it lies on.
    pub feature: Feature,
}

/// A triangle's corners, its two edge vectors from the first and its vertex and edge ids:
/// the closest-point test reads one record instead of gathering three vertices by index
/// (the edge vectors are the same differences it would compute, so results are the same).
#[derive(Debug, Clone, Copy)]
struct TriRecord {
    a: Vec3,
    b: Vec3,
    c: Vec3,
    ab: Vec3,
    ac: Vec3,
    verts: [u32; 3],
    edges: [u32; 3],
}

/// A triangle mesh with edge and vertex topology and a bounding-volume hierarchy.
#[derive(Debug, Clone)]
pub struct TriMeshWall {
    vertices: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    /// The two vertices of each edge.
    edge_verts: Vec<[u32; 2]>,
    /// `vt_start[v]..vt_start[v + 1]` index the triangles around vertex v in `vt_tris`.
    vt_start: Vec<u32>,
    vt_tris: Vec<u32>,
    /// Per triangle, what [`TriMeshWall::closest`] reads, in one record.
    recs: Vec<TriRecord>,
    /// Hierarchy over the triangles' boxes; leaf data is the triangle index.
    bvh: Bvh,
    /// 10⁻¹² of the bounding-box diagonal: the floor of the deduplication tolerance.
    scale_tol: f64,
    /// [`TriMeshWall::fingerprint`].
    fingerprint: u64,
}

impl TriMeshWall {
    /// Builds a mesh from vertices (m) and triangles (vertex indices). Orientation does not
    /// matter to contacts (the normal points from the surface to the sphere centre), but
    /// counter-clockwise seen from the particle side keeps exported normals outward.
    pub fn new(vertices: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> Result<Self, Error> {
        if let Some(v) = vertices
            .iter()
            .position(|p| p.iter().any(|c| !c.is_finite()))
        {
            return Err(Error::Mesh(format!("vertex {v} is not finite")));
        }
        let nv = vertices.len() as u32;
        for (t, tri) in triangles.iter().enumerate() {
            if tri.iter().any(|&v| v >= nv) {
                return Err(Error::Mesh(format!(
                    "triangle {t} refers to a vertex beyond the {nv} given"
                )));
            }
            if triangle_area2(&vertices, tri) == 0.0 {
                return Err(Error::Mesh(format!(
                    "triangle {t} is degenerate (zero area)"
                )));
            }
        }
        let mut map = HashMap::new();
        let mut tri_edges = Vec::with_capacity(triangles.len());
        let mut edge_verts: Vec<[u32; 2]> = Vec::new();
        for tri in &triangles {
            let mut ids = [0u32; 3];
            for (k, id) in ids.iter_mut().enumerate() {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                let key = (a.min(b), a.max(b));
                *id = *map.entry(key).or_insert_with(|| {
                    edge_verts.push([key.0, key.1]);
                    edge_verts.len() as u32 - 1
                });
            }
            tri_edges.push(ids);
        }
        // Vertex → triangles in CSR form (counting sort keeps each list in triangle order).
        let mut vt_start = vec![0u32; vertices.len() + 1];
        for tri in &triangles {
            for &v in tri {
                vt_start[v as usize + 1] += 1;
            }
        }
        for v in 0..vertices.len() {
            vt_start[v + 1] += vt_start[v];
        }
        let mut fill = vt_start.clone();
        let mut vt_tris = vec![0u32; 3 * triangles.len()];
        for (t, tri) in triangles.iter().enumerate() {
            for &v in tri {
                vt_tris[fill[v as usize] as usize] = t as u32;
                fill[v as usize] += 1;
            }
        }
        let boxes: Vec<PAabb> = triangles
            .iter()
            .map(|t| {
                let p = t.map(|v| vertices[v as usize]);
                let lo = [0, 1, 2].map(|k| p[0][k].min(p[1][k]).min(p[2][k]));
                let hi = [0, 1, 2].map(|k| p[0][k].max(p[1][k]).max(p[2][k]));
                PAabb::new(PVec::from_array(lo), PVec::from_array(hi))
            })
            .collect();
        let bvh = Bvh::from_leaves(BvhBuildStrategy::Binned, &boxes);
        let (lo, hi) = vertices.iter().fold(
            ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
            |(lo, hi), p| {
                (
                    [0, 1, 2].map(|k| lo[k].min(p[k])),
                    [0, 1, 2].map(|k| hi[k].max(p[k])),
                )
            },
        );
        let scale_tol = if triangles.is_empty() {
            0.0
        } else {
            1e-12 * vec3::norm(vec3::sub(hi, lo))
        };
        let recs = triangles
            .iter()
            .zip(&tri_edges)
            .map(|(t, &edges)| {
                let [a, b, c] = t.map(|v| vertices[v as usize]);
                TriRecord {
                    a,
                    b,
                    c,
                    ab: vec3::sub(b, a),
                    ac: vec3::sub(c, a),
                    verts: *t,
                    edges,
                }
            })
            .collect();
        let fingerprint = crate::fnv1a(
            vertices
                .iter()
                .flatten()
                .flat_map(|c| c.to_le_bytes())
                .chain(triangles.iter().flatten().flat_map(|v| v.to_le_bytes())),
        );
        Ok(Self {
            fingerprint,
            vertices,
            triangles,
            recs,
            edge_verts,
            vt_start,
            vt_tris,
            bvh,
            scale_tol,
        })
    }

    /// The same mesh with every coordinate multiplied by `factor` (e.g. 10⁻³ for an STL file
    /// in millimetres).
    pub fn scaled(&self, factor: f64) -> Result<Self, Error> {
        Self::new(
            self.vertices
                .iter()
                .map(|&p| vec3::scale(p, factor))
                .collect(),
            self.triangles.clone(),
        )
    }

    /// A hash of the vertices and triangles: equal meshes have equal fingerprints.
    pub fn fingerprint(&self) -> u64 {
        self.fingerprint
    }

    /// Vertices (body frame, m).
    pub fn vertices(&self) -> &[Vec3] {
        &self.vertices
    }

    /// Triangles.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Number of distinct edges.
    pub fn edge_count(&self) -> usize {
        self.edge_verts.len()
    }

    /// The triangles around vertex `v`.
    fn tris_of_vertex(&self, v: u32) -> &[u32] {
        &self.vt_tris[self.vt_start[v as usize] as usize..self.vt_start[v as usize + 1] as usize]
    }

    /// Largest distance of a vertex from the axis through `origin` along unit `axis` (m).
    pub fn bound_radius(&self, origin: Vec3, axis: Vec3) -> f64 {
        self.vertices
            .iter()
            .map(|&p| {
                let d = vec3::sub(p, origin);
                vec3::norm(vec3::axpy(d, -vec3::dot(d, axis), axis))
            })
            .fold(0.0, f64::max)
    }

    /// Smallest and largest coordinate of a vertex along unit `axis` from `origin` (m).
    pub fn axial_range(&self, origin: Vec3, axis: Vec3) -> (f64, f64) {
        self.vertices
            .iter()
            .map(|&p| vec3::dot(vec3::sub(p, origin), axis))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), h| {
                (lo.min(h), hi.max(h))
            })
    }

    /// The distance from `q` to triangle `t`, if below `radius`.
    #[inline]
    fn within(&self, t: u32, q: Vec3, radius: f64) -> Option<f64> {
        let c = self.closest(t, q)?;
        let d2 = vec3::norm2(vec3::sub(q, c.point));
        (d2 < radius * radius).then(|| d2.sqrt())
    }

    /// Appends, in increasing order, the triangles closer than `radius` to body-frame point
    /// `q`: a box query on the hierarchy, then the exact distance.
    pub fn candidates(&self, q: Vec3, radius: f64, out: &mut Vec<u32>) {
        let first = out.len();
        self.for_each_within(q, radius, |t, _| out.push(t));
        // The traversal order follows the tree; sorting makes the list (and which duplicate
        // survives deduplication) depend on the mesh alone.
        out[first..].sort_unstable();
    }

    /// [`TriMeshWall::candidates`] with each triangle's distance from `q`.
    pub fn candidates_with_distance(&self, q: Vec3, radius: f64, out: &mut Vec<(u32, f64)>) {
        let first = out.len();
        self.for_each_within(q, radius, |t, d| out.push((t, d)));
        out[first..].sort_unstable_by_key(|c| c.0);
    }

    fn for_each_within(&self, q: Vec3, radius: f64, mut f: impl FnMut(u32, f64)) {
        let c = PVec::from_array(q);
        let query = PAabb::new(c - PVec::splat(radius), c + PVec::splat(radius));
        for t in self.bvh.intersect_aabb(&query) {
            if let Some(d) = self.within(t, q, radius) {
                f(t, d);
            }
        }
    }

    /// The same as [`TriMeshWall::candidates`] by testing every triangle (for tests and
    /// benchmarks of the hierarchy).
    pub fn candidates_brute_force(&self, q: Vec3, radius: f64, out: &mut Vec<u32>) {
        for t in 0..self.triangles.len() as u32 {
            if self.within(t, q, radius).is_some() {
                out.push(t);
            }
        }
    }
    /// The closest point of triangle `tri` to `q`, with its feature (Ericson, Real-Time
    /// Collision Detection, 2005, §5.1.5, by Voronoi regions).
    #[inline]
    pub fn closest(&self, tri: u32, q: Vec3) -> Option<Closest> {
        let rec = self.recs.get(tri as usize)?;
        let (t, e) = (&rec.verts, rec.edges);
        let (a, b, c, ab, ac) = (rec.a, rec.b, rec.c, rec.ab, rec.ac);
        let ap = vec3::sub(q, a);
        let d1 = vec3::dot(ab, ap);
        let d2 = vec3::dot(ac, ap);
        if d1 <= 0.0 && d2 <= 0.0 {
            return Some(Closest {
                point: a,
                feature: Feature::Vertex(t[0]),
            });
        }
        let bp = vec3::sub(q, b);
        let d3 = vec3::dot(ab, bp);
        let d4 = vec3::dot(ac, bp);
        if d3 >= 0.0 && d4 <= d3 {
            return Some(Closest {
                point: b,
                feature: Feature::Vertex(t[1]),
            });
        }
        let vc = d1 * d4 - d3 * d2;
        if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
            let v = d1 / (d1 - d3);
            return Some(Closest {
                point: vec3::axpy(a, v, ab),
                feature: Feature::Edge(e[0]),
            });
        }
        let cp = vec3::sub(q, c);
        let d5 = vec3::dot(ab, cp);
        let d6 = vec3::dot(ac, cp);
        if d6 >= 0.0 && d5 <= d6 {
            return Some(Closest {
                point: c,
                feature: Feature::Vertex(t[2]),
            });
        }
        let vb = d5 * d2 - d1 * d6;
        if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
            let w = d2 / (d2 - d6);
            return Some(Closest {
                point: vec3::axpy(a, w, ac),
                feature: Feature::Edge(e[2]),
            });
        }
        let va = d3 * d6 - d5 * d4;
        if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
            let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
            return Some(Closest {
                point: vec3::axpy(b, w, vec3::sub(c, b)),
                feature: Feature::Edge(e[1]),
            });
        }
        let denom = 1.0 / (va + vb + vc);
        let v = vb * denom;
        let w = vc * denom;
        Some(Closest {
            point: vec3::add(a, vec3::add(vec3::scale(ab, v), vec3::scale(ac, w))),
            feature: Feature::Face(tri),
        })
    }

    /// The length tolerance of [`TriMeshWall::deduplicate`] for a sphere of radius `radius`.
    pub fn tolerance(&self, radius: f64) -> f64 {
        (1e-9 * radius).max(self.scale_tol)
    }

    /// Clears `keep[k]` for the contacts of one sphere (centre `q` in the body frame, radius
    /// `radius`) that are not local minima of the distance to the mesh or that duplicate an
    /// earlier one (module documentation); `tris[k]` is the triangle of contact k and
    /// `found[k]` its closest point to `q`, and contacts with `keep[k]` false on entry are
    /// ignored (their `found[k]` is not read).
    pub fn deduplicate(
        &self,
        q: Vec3,
        radius: f64,
        tris: &[u32],
        found: &[Closest],
        keep: &mut [bool],
    ) {
        let tol = self.tolerance(radius);
        // 1-2: edge and vertex points must be the closest point of every incident triangle.
        for k in 0..tris.len() {
            if !keep[k] {
                continue;
            }
            let c = found[k];
            // Compared by points, not distances: the distance changes only quadratically as
            // the closest point moves along a flat neighbour, so a distance tolerance would let
            // a point 10⁻⁷ m away count as the same contact.
            let closer = |t: u32| {
                t != tris[k]
                    && self
                        .closest(t, q)
                        .is_some_and(|ct| vec3::norm(vec3::sub(ct.point, c.point)) > tol)
            };
            let local_min = match c.feature {
                Feature::Face(_) => true,
                Feature::Edge(e) => {
                    let [a, b] = self.edge_verts[e as usize];
                    !self
                        .tris_of_vertex(a)
                        .iter()
                        .any(|&t| self.triangles[t as usize].contains(&b) && closer(t))
                }
                Feature::Vertex(v) => !self.tris_of_vertex(v).iter().any(|&t| closer(t)),
            };
            keep[k] &= local_min;
        }
        // 3: one contact per point.
        for k in 0..tris.len() {
            if !keep[k] {
                continue;
            }
            let ck = found[k];
            let dup = (0..k).any(|m| {
                keep[m] && {
                    let cm = found[m];
                    let same_feature =
                        cm.feature == ck.feature && !matches!(ck.feature, Feature::Face(_));
                    same_feature || vec3::norm(vec3::sub(cm.point, ck.point)) <= tol
                }
            });
            if dup {
                keep[k] = false;
            }
        }
        // 4: one contact per smooth region, the deepest (first by index on a tie).
        let cos_join = SMOOTH_JOIN_DEG.to_radians().cos();
        let d = |k: usize| vec3::sub(q, found[k].point);
        for k in 0..tris.len() {
            if !keep[k] {
                continue;
            }
            let (dk, lk) = (d(k), vec3::norm(d(k)));
            keep[k] = !(0..tris.len()).any(|m| {
                m != k && keep[m] && {
                    let (dm, lm) = (d(m), vec3::norm(d(m)));
                    vec3::dot(dk, dm) > cos_join * lk * lm && (lm < lk || (lm == lk && m < k))
                }
            });
        }
    }
}

/// Normals closer than this (degrees) are one contact (rule 4 of the module docs): it merges the
/// facets of circles of 16 or more segments a turn and keeps the hopper's 33° corners as two.
pub const SMOOTH_JOIN_DEG: f64 = 25.0;

/// Twice the area of triangle `t` of `v` (m²).
fn triangle_area2(v: &[Vec3], t: &[u32; 3]) -> f64 {
    let a = v[t[0] as usize];
    vec3::norm(vec3::cross(
        vec3::sub(v[t[1] as usize], a),
        vec3::sub(v[t[2] as usize], a),
    ))
}

/// STL encodings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StlFormat {
    /// `solid … facet normal … vertex … endsolid` text.
    Ascii,
    /// 80-byte header, u32 count, 50 bytes per triangle (f32 coordinates).
    Binary,
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Reads an ASCII or binary STL file into a mesh, merging vertices closer than 10⁻⁷ of the
/// bounding-box diagonal (binary STL holds f32 coordinates, about 6·10⁻⁸ relative).
/// Coordinates are taken as metres; see [`TriMeshWall::scaled`].
pub fn read_stl(path: impl AsRef<Path>) -> Result<TriMeshWall, Error> {
    read_stl_with_tolerance(path, None)
}

/// [`read_stl`] with an explicit vertex-merge tolerance (m); `None` uses 10⁻⁷ of the
/// bounding-box diagonal. Triangles that the merge collapses (slivers thinner than the
/// tolerance) are dropped.
pub fn read_stl_with_tolerance(
    path: impl AsRef<Path>,
    tolerance: Option<f64>,
) -> Result<TriMeshWall, Error> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| io_err(path, e))?;
    let soup = parse_stl(&bytes).map_err(|m| io_err(path, m))?;
    if soup.is_empty() {
        return Err(io_err(path, "no triangles"));
    }
    let (lo, hi) = soup.iter().flatten().fold(
        ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
        |(lo, hi), p| {
            (
                [0, 1, 2].map(|k| lo[k].min(p[k])),
                [0, 1, 2].map(|k| hi[k].max(p[k])),
            )
        },
    );
    let tol = tolerance.unwrap_or(1e-7 * vec3::norm(vec3::sub(hi, lo)));
    let (vertices, triangles) = merge_vertices(&soup, tol);
    let triangles: Vec<[u32; 3]> = triangles
        .into_iter()
        .filter(|t| t[0] != t[1] && t[1] != t[2] && t[2] != t[0])
        .filter(|t| triangle_area2(&vertices, t) > 0.0)
        .collect();
    if triangles.is_empty() {
        return Err(io_err(path, "every triangle is degenerate"));
    }
    TriMeshWall::new(vertices, triangles)
}

/// Splits STL bytes into triangles (corner coordinates).
fn parse_stl(bytes: &[u8]) -> Result<Vec<[Vec3; 3]>, String> {
    // Binary files may also begin with "solid", so the size decides first.
    if bytes.len() >= 84 {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        if n.checked_mul(50).and_then(|b| b.checked_add(84)) == Some(bytes.len()) {
            let f = |o: usize| {
                f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]) as f64
            };
            return Ok((0..n)
                .map(|t| {
                    let o = 84 + 50 * t + 12;
                    [0, 1, 2].map(|c| [0, 1, 2].map(|k| f(o + 12 * c + 4 * k)))
                })
                .collect());
        }
    }
    let text = std::str::from_utf8(bytes).map_err(|_| {
        "neither binary STL (size does not match the triangle count) nor ASCII text".to_string()
    })?;
    if !text.trim_start().starts_with("solid") {
        return Err("ASCII STL must start with `solid`".into());
    }
    let mut corners = Vec::new();
    let mut tokens = text.split_ascii_whitespace();
    while let Some(tok) = tokens.next() {
        if tok.eq_ignore_ascii_case("vertex") {
            let mut p = [0.0; 3];
            for c in &mut p {
                let s = tokens.next().ok_or("truncated `vertex` line")?;
                *c = s
                    .parse::<f64>()
                    .map_err(|e| format!("bad coordinate `{s}`: {e}"))?;
            }
            corners.push(p);
        }
    }
    if corners.len() % 3 != 0 {
        return Err(format!(
            "{} vertices, not a multiple of three",
            corners.len()
        ));
    }
    Ok(corners.chunks(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// Merges corners closer than `tol` (first come, first kept) with a hash grid of cell `tol`.
fn merge_vertices(soup: &[[Vec3; 3]], tol: f64) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut vertices: Vec<Vec3> = Vec::new();
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    let cell = if tol > 0.0 { tol } else { f64::MIN_POSITIVE };
    let key = |p: Vec3| p.map(|c| (c / cell).floor() as i64);
    let mut index = |p: Vec3| -> u32 {
        let k = key(p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(list) = grid.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                        for &v in list {
                            if vec3::norm(vec3::sub(vertices[v as usize], p)) <= tol {
                                return v;
                            }
                        }
                    }
                }
            }
        }
        vertices.push(p);
        let v = vertices.len() as u32 - 1;
        grid.entry(k).or_default().push(v);
        v
    };
    let triangles = soup.iter().map(|t| t.map(&mut index)).collect();
    (vertices, triangles)
}

/// Writes a triangle soup (e.g. [`crate::walls::tessellate`]'s) as STL, with facet normals
/// from the vertex order (counter-clockwise).
pub fn write_stl(
    path: impl AsRef<Path>,
    vertices: &[Vec3],
    triangles: &[[u32; 3]],
    format: StlFormat,
) -> Result<(), Error> {
    let path = path.as_ref();
    let nv = vertices.len();
    if let Some(t) = triangles
        .iter()
        .position(|t| t.iter().any(|&v| v as usize >= nv))
    {
        return Err(Error::Mesh(format!(
            "triangle {t} refers to a vertex beyond the {nv} given"
        )));
    }
    let normal = |t: &[u32; 3]| {
        let a = vertices[t[0] as usize];
        let n = vec3::cross(
            vec3::sub(vertices[t[1] as usize], a),
            vec3::sub(vertices[t[2] as usize], a),
        );
        let l = vec3::norm(n);
        if l > 0.0 {
            vec3::scale(n, 1.0 / l)
        } else {
            [0.0; 3]
        }
    };
    let bytes = match format {
        StlFormat::Binary => {
            let count = u32::try_from(triangles.len())
                .map_err(|_| Error::Mesh("more than 2³² triangles".into()))?;
            let mut b = Vec::with_capacity(84 + 50 * triangles.len());
            let mut header = [b' '; 80];
            let tag = b"feedtwin binary STL";
            header[..tag.len()].copy_from_slice(tag);
            b.extend_from_slice(&header);
            b.extend_from_slice(&count.to_le_bytes());
            for t in triangles {
                let n = normal(t);
                for p in std::iter::once(n).chain(t.iter().map(|&v| vertices[v as usize])) {
                    for c in p {
                        b.extend_from_slice(&(c as f32).to_le_bytes());
                    }
                }
                b.extend_from_slice(&0u16.to_le_bytes());
            }
            b
        }
        StlFormat::Ascii => {
            use std::fmt::Write as _;
            let mut s = String::from("solid feedtwin\n");
            for t in triangles {
                let n = normal(t);
                // `{:e}` prints the shortest representation that reads back to the same f64.
                let _ = writeln!(s, "  facet normal {:e} {:e} {:e}", n[0], n[1], n[2]);
                s.push_str("    outer loop\n");
                for &v in t {
                    let p = vertices[v as usize];
                    let _ = writeln!(s, "      vertex {:e} {:e} {:e}", p[0], p[1], p[2]);
                }
                s.push_str("    endloop\n  endfacet\n");
            }
            s.push_str("endsolid feedtwin\n");
            s.into_bytes()
        }
    };
    std::fs::write(path, bytes).map_err(|e| io_err(path, e))
}
