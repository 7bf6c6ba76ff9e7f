//! Triangle-mesh walls: candidate triangles near a sphere, the closest point on a triangle with
//! the feature it lies on (face, edge or vertex), and the removal of duplicate contacts where
//! triangles share an edge or a vertex.

use crate::CoreError;
use feedtwin_contact_sdk::vec3::{self, Vec3};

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

/// A triangle mesh with edge topology.
#[derive(Debug, Clone)]
pub struct TriMeshWall {
    vertices: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    /// Edge id of each triangle edge (v0v1, v1v2, v2v0).
    tri_edges: Vec<[u32; 3]>,
    /// The (up to two) triangles on each edge.
    edge_tris: Vec<[u32; 2]>,
    /// Axis-aligned bounds of each triangle.
    tri_min: Vec<Vec3>,
    tri_max: Vec<Vec3>,
}

impl TriMeshWall {
    /// Builds a mesh from vertices (m) and triangles (vertex indices, counter-clockwise seen
    /// from the particle side).
    pub fn new(vertices: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> Result<Self, CoreError> {
        let nv = vertices.len() as u32;
        for (t, tri) in triangles.iter().enumerate() {
            if tri.iter().any(|&v| v >= nv) {
                return Err(CoreError::Mesh(format!(
                    "triangle {t} refers to a vertex beyond the {nv} given"
                )));
            }
            let a = vertices[tri[0] as usize];
            let n = vec3::cross(
                vec3::sub(vertices[tri[1] as usize], a),
                vec3::sub(vertices[tri[2] as usize], a),
            );
            if vec3::norm(n) == 0.0 {
                return Err(CoreError::Mesh(format!(
                    "triangle {t} is degenerate (zero area)"
                )));
            }
        }
        let mut map = std::collections::HashMap::new();
        let mut tri_edges = Vec::with_capacity(triangles.len());
        let mut edge_tris: Vec<[u32; 2]> = Vec::new();
        for (t, tri) in triangles.iter().enumerate() {
            let mut ids = [0u32; 3];
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                let key = (a.min(b), a.max(b));
                let id = *map.entry(key).or_insert_with(|| {
                    edge_tris.push([u32::MAX; 2]);
                    edge_tris.len() as u32 - 1
                });
                let slot = &mut edge_tris[id as usize];
                if slot[0] == u32::MAX {
                    slot[0] = t as u32;
                } else {
                    slot[1] = t as u32;
                }
                ids[k] = id;
            }
            tri_edges.push(ids);
        }
        let (tri_min, tri_max) = triangles
            .iter()
            .map(|t| {
                let p = t.map(|v| vertices[v as usize]);
                (
                    [0, 1, 2].map(|k| p[0][k].min(p[1][k]).min(p[2][k])),
                    [0, 1, 2].map(|k| p[0][k].max(p[1][k]).max(p[2][k])),
                )
            })
            .unzip();
        Ok(Self {
            vertices,
            triangles,
            tri_edges,
            edge_tris,
            tri_min,
            tri_max,
        })
    }

    /// Vertices (body frame, m).
    pub fn vertices(&self) -> &[Vec3] {
        &self.vertices
    }

    /// Triangles.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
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

    /// Appends the triangles closer than `radius` to body-frame point `q`.
    pub fn candidates(&self, q: Vec3, radius: f64, out: &mut Vec<u32>) {
        for t in 0..self.triangles.len() {
            let (lo, hi) = (self.tri_min[t], self.tri_max[t]);
            if (0..3).any(|k| q[k] < lo[k] - radius || q[k] > hi[k] + radius) {
                continue;
            }
            if let Some(c) = self.closest(t as u32, q) {
                if vec3::norm2(vec3::sub(q, c.point)) < radius * radius {
                    out.push(t as u32);
                }
            }
        }
    }

    /// The closest point of triangle `tri` to `q`, with its feature (Ericson, Real-Time
    /// Collision Detection, 2005, §5.1.5, by Voronoi regions).
    pub fn closest(&self, tri: u32, q: Vec3) -> Option<Closest> {
        let t = self.triangles.get(tri as usize)?;
        let e = self.tri_edges[tri as usize];
        let (a, b, c) = (
            self.vertices[t[0] as usize],
            self.vertices[t[1] as usize],
            self.vertices[t[2] as usize],
        );
        let ab = vec3::sub(b, a);
        let ac = vec3::sub(c, a);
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

    /// Whether triangle `t` has edge `e`.
    fn tri_has_edge(&self, t: u32, e: u32) -> bool {
        self.tri_edges[t as usize].contains(&e)
    }

    /// Whether triangle `t` has vertex `v`.
    fn tri_has_vertex(&self, t: u32, v: u32) -> bool {
        self.triangles[t as usize].contains(&v)
    }

    /// Clears `keep[k]` for the contacts of one particle that duplicate another: an edge
    /// contact is dropped when a face contact exists on a triangle sharing that edge, or when
    /// the same edge was already kept; a vertex contact when a face or an edge contact touches
    /// that vertex, or the vertex was already kept. `features[k]` is the feature of contact k.
    pub fn deduplicate(&self, features: &[Feature], keep: &mut [bool]) {
        let n = features.len();
        for k in 0..n {
            if !keep[k] {
                continue;
            }
            match features[k] {
                Feature::Face(_) => {}
                Feature::Edge(e) => {
                    for m in 0..n {
                        if m == k || !keep[m] {
                            continue;
                        }
                        let dup = match features[m] {
                            Feature::Face(t) => self.tri_has_edge(t, e),
                            Feature::Edge(e2) => e2 == e && m < k,
                            Feature::Vertex(_) => false,
                        };
                        if dup {
                            keep[k] = false;
                            break;
                        }
                    }
                }
                Feature::Vertex(v) => {
                    for m in 0..n {
                        if m == k || !keep[m] {
                            continue;
                        }
                        let dup = match features[m] {
                            Feature::Face(t) => self.tri_has_vertex(t, v),
                            Feature::Edge(e) => {
                                let t = self.edge_tris[e as usize][0];
                                let tri = self.triangles[t as usize];
                                let ids = self.tri_edges[t as usize];
                                let k3 = ids.iter().position(|&x| x == e).unwrap_or(0);
                                tri[k3] == v || tri[(k3 + 1) % 3] == v
                            }
                            Feature::Vertex(v2) => v2 == v && m < k,
                        };
                        if dup {
                            keep[k] = false;
                            break;
                        }
                    }
                }
            }
        }
    }
}
