//! Walls: analytic planes, cylinders and screws, and triangle meshes, each on a body that is
//! static, rotating about an axis, moving on a helix (turning about its axis while it
//! translates along it, a rheometer blade), or static with a moving surface (a belt).
//!
//! Geometry is stored in the body frame; a rotating body's frame turns by its angle about its
//! axis, and a helical body's frame also moves by its shift along the axis, so a particle is
//! brought into the body frame (a rotation and a translation) before the query. Each body
//! reports at most one contact per particle per feature set: planes and cylinders have one
//! feature, screws two (core and flight, [`screw`]), meshes deduplicate contacts at shared
//! edges and vertices ([`mesh`]).

pub mod mesh;
pub mod screw;

use crate::Aabb;
use feedtwin_contact_sdk::vec3::{self, Vec3};
pub use mesh::TriMeshWall;
pub use screw::HelicalScrew;
use std::sync::Arc;

/// Handle of a body in a simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct BodyHandle(pub u16);

/// A wall surface in its body frame.
#[derive(Debug, Clone)]
pub enum Shape {
    /// An infinite plane; particles live on the side `normal` points to.
    Plane {
        /// A point on the plane (m).
        point: Vec3,
        /// Unit normal towards the particles.
        normal: Vec3,
    },
    /// The lateral surface of a finite cylinder, from `base` along `axis` for `length`.
    Cylinder {
        /// Centre of the base circle (m).
        base: Vec3,
        /// Unit axis.
        axis: Vec3,
        /// Radius (m).
        radius: f64,
        /// Length along the axis (m).
        length: f64,
        /// True when particles are inside (a bin or barrel), false when outside (a shaft).
        inside: bool,
    },
    /// A triangle mesh.
    Mesh(Arc<TriMeshWall>),
    /// A screw, core and helical flight, with exact closest points ([`screw`]).
    Screw(Arc<HelicalScrew>),
}

/// How a body moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Motion {
    /// At rest.
    Static,
    /// Rotation about the axis through `origin` along unit `axis` at `omega` rad/s
    /// (right-handed; set it to change speed during a run).
    Rotating {
        /// A point on the axis (m).
        origin: Vec3,
        /// Unit axis.
        axis: Vec3,
        /// Angular speed (rad/s).
        omega: f64,
    },
    /// The geometry is at rest but its surface moves with `velocity` (a conveyor belt; the
    /// LIGGGHTS `shear` option).
    SurfaceVelocity {
        /// Surface velocity (m/s).
        velocity: Vec3,
    },
    /// Rotation at `omega` rad/s about the axis along unit `axis` while the axis moves along
    /// itself at `axial_speed` m/s: every point of the body moves on a helix, with surface
    /// velocity ω × r + v. `origin` is the axis point at shift zero; the body's angle and shift
    /// are ω t and v t since the speeds took effect (computed from the step count, not summed),
    /// and [`crate::Simulation::set_helical_speed`] changes them.
    Helical {
        /// A point on the axis at shift zero (m).
        origin: Vec3,
        /// Unit axis.
        axis: Vec3,
        /// Angular speed (rad/s), right-handed about `axis`.
        omega: f64,
        /// Speed of the axis along `axis` (m/s).
        axial_speed: f64,
    },
}

/// A wall body: one shape, its material and its motion.
#[derive(Debug, Clone)]
pub struct Body {
    /// Name for messages and output files.
    pub name: String,
    /// The surface.
    pub shape: Shape,
    /// Species index of the wall material.
    pub species: u16,
    /// Motion.
    pub motion: Motion,
    /// Rotation angle so far (rad), for rotating and helical bodies.
    pub angle: f64,
    /// Displacement of a helical body along its axis so far (m); zero for other motions.
    pub shift: f64,
    /// A helical body's angle and shift when its present speeds took effect, and that step.
    pub(crate) helix_base: (f64, f64, u64),
    /// Largest distance of the surface from the rotation axis (m), for the list refresh.
    pub(crate) bound_radius: f64,
    /// Extent of a rotating mesh along its axis from the axis origin (m): with
    /// `bound_radius`, the cylinder its surface sweeps.
    pub(crate) axial: (f64, f64),
    /// Box around a mesh's vertices (body frame), for [`Body::beyond`].
    pub(crate) bounds: Aabb,
    pub(crate) cos_sin: (f64, f64),
    /// For a screw turning about its own axis: its lead per radian h and the positions of
    /// its two ends along the rotation axis, whose flight then moves as a translation by h
    /// per radian away from its ends ([`Body::surface_step_near`]).
    pub(crate) screw_lead: Option<(f64, (f64, f64), f64)>,
}

impl Body {
    /// A static body.
    pub fn new(name: &str, shape: Shape, species: u16) -> Self {
        Self {
            name: name.to_string(),
            shape,
            species,
            motion: Motion::Static,
            angle: 0.0,
            shift: 0.0,
            helix_base: (0.0, 0.0, 0),
            bound_radius: 0.0,
            axial: (f64::NEG_INFINITY, f64::INFINITY),
            bounds: Aabb::new([f64::NEG_INFINITY; 3], [f64::INFINITY; 3]),
            cos_sin: (1.0, 0.0),
            screw_lead: None,
        }
    }

    /// The same body with a motion.
    pub fn with_motion(mut self, motion: Motion) -> Self {
        self.motion = motion;
        self
    }

    /// A hash of the body's surface and species and of the kind and axis of its motion (not
    /// its speed or angle, which a run may change): a checkpoint restores only into bodies
    /// with the same fingerprints.
    pub fn fingerprint(&self) -> u64 {
        let mut words: Vec<u64> = vec![self.species as u64];
        match &self.shape {
            Shape::Plane { point, normal } => {
                words.push(1);
                words.extend(point.iter().chain(normal).map(|c| c.to_bits()));
            }
            Shape::Cylinder {
                base,
                axis,
                radius,
                length,
                inside,
            } => {
                words.push(2);
                words.extend(base.iter().chain(axis).map(|c| c.to_bits()));
                words.extend([radius.to_bits(), length.to_bits(), *inside as u64]);
            }
            Shape::Mesh(m) => words.extend([3, m.fingerprint()]),
            Shape::Screw(sc) => {
                words.push(4);
                words.extend(sc.fingerprint_words());
            }
        }
        match self.motion {
            Motion::Static => words.push(10),
            Motion::Rotating { origin, axis, .. } => {
                words.push(11);
                words.extend(origin.iter().chain(&axis).map(|c| c.to_bits()));
            }
            Motion::SurfaceVelocity { .. } => words.push(12),
            Motion::Helical { origin, axis, .. } => {
                words.push(13);
                words.extend(origin.iter().chain(&axis).map(|c| c.to_bits()));
            }
        }
        crate::fnv1a(words.into_iter().flat_map(u64::to_le_bytes))
    }

    /// Sets the rotation angle (rad).
    pub fn set_angle(&mut self, angle: f64) {
        self.angle = angle;
        self.cos_sin = (angle.cos(), angle.sin());
    }

    /// The axis point and unit axis of a rotating or helical body now (a helical body's
    /// origin moved by its shift).
    #[inline]
    pub fn axis_now(&self) -> Option<(Vec3, Vec3)> {
        match self.motion {
            Motion::Rotating { origin, axis, .. } => Some((origin, axis)),
            Motion::Helical { origin, axis, .. } => {
                Some((vec3::axpy(origin, self.shift, axis), axis))
            }
            Motion::Static | Motion::SurfaceVelocity { .. } => None,
        }
    }

    /// Moves a helical body to its pose `steps` steps of `dt` after its speeds took effect:
    /// angle and shift are the base values plus ω t and v t with t = steps·dt, so they carry
    /// no error summed over steps.
    pub(crate) fn advance_helix(&mut self, step: u64, dt: f64) {
        if let Motion::Helical {
            omega, axial_speed, ..
        } = self.motion
        {
            let (a0, s0, k0) = self.helix_base;
            let t = step.saturating_sub(k0) as f64 * dt;
            self.set_angle(a0 + omega * t);
            self.shift = s0 + axial_speed * t;
        }
    }

    /// Prepares cached bounds; `domain` bounds unbounded shapes.
    pub(crate) fn prepare(&mut self, domain: &Aabb) {
        // A helical body sweeps what it would sweep rotating, along its axis, which the bounds
        // below measure from the moving origin (`axis_now`).
        let motion = match self.motion {
            Motion::Helical {
                origin,
                axis,
                omega,
                ..
            } => Motion::Rotating {
                origin,
                axis,
                omega,
            },
            m => m,
        };
        let helical = matches!(self.motion, Motion::Helical { .. });
        self.bound_radius = match (&self.shape, motion) {
            (_, Motion::Static | Motion::SurfaceVelocity { .. }) => 0.0,
            (Shape::Mesh(m), Motion::Rotating { origin, axis, .. }) => m.bound_radius(origin, axis),
            (Shape::Screw(sc), Motion::Rotating { origin, axis, .. }) => sc.swept(origin, axis).0,
            (Shape::Cylinder { base, axis: ca, .. }, Motion::Rotating { origin, axis, .. }) => {
                // A cylinder turning about its own axis does not move.
                let off = vec3::sub(*base, origin);
                let on_axis = vec3::norm(vec3::cross(off, axis)) < 1e-12
                    && vec3::norm(vec3::cross(*ca, axis)) < 1e-12;
                if on_axis {
                    0.0
                } else {
                    vec3::norm(domain.extent())
                }
            }
            (Shape::Plane { .. }, Motion::Rotating { .. }) => vec3::norm(domain.extent()),
            (_, Motion::Helical { .. }) => unreachable!("mapped to Rotating above"),
        };
        self.screw_lead = match (&self.shape, motion) {
            (Shape::Screw(sc), Motion::Rotating { origin, axis, .. }) if !helical => {
                sc.own_axis_lead(origin, axis)
            }
            _ => None,
        };
        self.axial = match (&self.shape, motion) {
            (Shape::Mesh(m), Motion::Rotating { origin, axis, .. }) => m.axial_range(origin, axis),
            (Shape::Screw(sc), Motion::Rotating { origin, axis, .. }) => sc.swept(origin, axis).1,
            _ => (f64::NEG_INFINITY, f64::INFINITY),
        };
        self.bounds = match &self.shape {
            Shape::Mesh(m) if !m.vertices().is_empty() => m.vertices().iter().fold(
                Aabb::new([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
                |b, p| {
                    Aabb::new(
                        [0, 1, 2].map(|k| b.min[k].min(p[k])),
                        [0, 1, 2].map(|k| b.max[k].max(p[k])),
                    )
                },
            ),
            Shape::Screw(sc) => {
                let (lo, hi) = sc.bounds();
                Aabb::new(lo, hi)
            }
            _ => Aabb::new([f64::NEG_INFINITY; 3], [f64::INFINITY; 3]),
        };
    }

    /// The most the surface of this body that a sphere centred near `p` can touch moves in
    /// one step of `dt` (m), while the centre stays within `within` of `p` plus the surface
    /// (the sphere radius, the law's reach and the skin). Zero for a body at rest, and for a
    /// rotating mesh whose swept cylinder is farther than `within` from `p`; otherwise the
    /// speed at the largest radius such a contact can have. An exact screw turning about its
    /// own axis is the exception: its core does not move, and its flight, turned by α, is the
    /// flight moved along the axis by hα (h = pitch/2π), so away from its two ends the
    /// distance of a point from either feature changes by at most h per radian turned, a
    /// third of the tip speed on the Brabender's screws.
    ///
    /// A helical body's surface also moves by |v| dt along its axis, and its swept cylinder
    /// moves with it, so its bound is the turn at the largest radius a contact near `p` can have
    /// plus |v| dt, whatever the distance (the radius from the axis does not change as it moves).
    pub(crate) fn surface_step_near(&self, p: Vec3, within: f64, dt: f64) -> f64 {
        if let Motion::Helical {
            origin,
            axis,
            omega,
            axial_speed,
        } = self.motion
        {
            let margin = 1.0 + 1e-9;
            let turn = omega.abs() * dt * margin;
            let d = vec3::sub(p, origin);
            let rho = vec3::norm(vec3::axpy(d, -vec3::dot(d, axis), axis));
            return turn * self.bound_radius.min(rho + within) + axial_speed.abs() * dt * margin;
        }
        let Motion::Rotating {
            origin,
            axis,
            omega,
        } = self.motion
        else {
            return 0.0;
        };
        // NOTE: the relative margin covers the rounding of the angle summed step by step.
        let turn = omega.abs() * dt * (1.0 + 1e-9);
        if !matches!(self.shape, Shape::Mesh(_) | Shape::Screw(_)) {
            return turn * self.bound_radius;
        }
        let (gap2, rho) = self.swept_gap2(p, origin, axis);
        if gap2 >= within * within {
            return 0.0;
        }
        if let Some((h, (lo, hi), t)) = self.screw_lead {
            // NOTE: the margin keeps every flight point within reach of a centre that moves up
            // to `within` from `p` clear of the end faces, which lie within t of the ends.
            let s = vec3::dot(vec3::sub(p, origin), axis);
            let margin = 2.0 * within + t;
            if s - lo > margin && hi - s > margin {
                return turn * h;
            }
        }
        turn * self.bound_radius.min(rho + within)
    }

    /// The squared distance of `p` from the cylinder a rotating mesh or screw sweeps (about the axis
    /// through `origin` along `axis`), and the distance of `p` from that axis.
    #[inline]
    fn swept_gap2(&self, p: Vec3, origin: Vec3, axis: Vec3) -> (f64, f64) {
        let d = vec3::sub(p, origin);
        let h = vec3::dot(d, axis);
        let rho = vec3::norm(vec3::axpy(d, -h, axis));
        let dr = (rho - self.bound_radius).max(0.0);
        let dh = (self.axial.0 - h).max(h - self.axial.1).max(0.0);
        (dr * dr + dh * dh, rho)
    }

    /// True when no point of this mesh body can be within `range` of world point `p`: `p` is
    /// that far from the box around a fixed mesh or from the cylinder a rotating one sweeps
    /// (with a margin far above rounding). Spares a list refresh the query of every body far
    /// from the particle.
    #[inline]
    fn beyond(&self, p: Vec3, range: f64) -> bool {
        let gap2 = match self.axis_now() {
            Some((origin, axis)) => self.swept_gap2(p, origin, axis).0,
            None => (0..3)
                .map(|k| {
                    let g = (self.bounds.min[k] - p[k])
                        .max(p[k] - self.bounds.max[k])
                        .max(0.0);
                    g * g
                })
                .sum(),
        };
        gap2 > range * range * (1.0 + 1e-9)
    }

    /// Rotates a body-frame vector into the world frame.
    #[inline]
    pub(crate) fn to_world_dir(&self, d: Vec3) -> Vec3 {
        match self.motion {
            Motion::Rotating { axis, .. } | Motion::Helical { axis, .. } => {
                rotate(d, axis, self.cos_sin.0, self.cos_sin.1)
            }
            _ => d,
        }
    }

    /// Maps a world point into the body frame.
    #[inline]
    pub fn to_body(&self, p: Vec3) -> Vec3 {
        match self.motion {
            Motion::Rotating { origin, axis, .. } => vec3::add(
                origin,
                rotate(vec3::sub(p, origin), axis, self.cos_sin.0, -self.cos_sin.1),
            ),
            Motion::Helical { origin, axis, .. } => {
                let o = vec3::axpy(origin, self.shift, axis);
                vec3::add(
                    origin,
                    rotate(vec3::sub(p, o), axis, self.cos_sin.0, -self.cos_sin.1),
                )
            }
            _ => p,
        }
    }

    /// Maps a body-frame point into the world frame.
    #[inline]
    pub fn to_world(&self, p: Vec3) -> Vec3 {
        match self.motion {
            Motion::Rotating { origin, axis, .. } => vec3::add(
                origin,
                rotate(vec3::sub(p, origin), axis, self.cos_sin.0, self.cos_sin.1),
            ),
            Motion::Helical { origin, axis, .. } => vec3::add(
                vec3::axpy(origin, self.shift, axis),
                rotate(vec3::sub(p, origin), axis, self.cos_sin.0, self.cos_sin.1),
            ),
            _ => p,
        }
    }

    /// Velocity of the surface at world point `p` (m/s).
    #[inline]
    pub fn surface_velocity(&self, p: Vec3) -> Vec3 {
        match self.motion {
            Motion::Static => [0.0; 3],
            Motion::Rotating {
                origin,
                axis,
                omega,
            } => vec3::scale(vec3::cross(axis, vec3::sub(p, origin)), omega),
            Motion::SurfaceVelocity { velocity } => velocity,
            Motion::Helical {
                origin,
                axis,
                omega,
                axial_speed,
            } => {
                let o = vec3::axpy(origin, self.shift, axis);
                vec3::add(
                    vec3::scale(vec3::cross(axis, vec3::sub(p, o)), omega),
                    vec3::scale(axis, axial_speed),
                )
            }
        }
    }

    /// Angular velocity of the body (rad/s).
    #[inline]
    pub fn angular_velocity(&self) -> Vec3 {
        match self.motion {
            Motion::Rotating { axis, omega, .. } | Motion::Helical { axis, omega, .. } => {
                vec3::scale(axis, omega)
            }
            _ => [0.0; 3],
        }
    }

    /// Appends to `out` the features of this body within `range` of the surface of a sphere at
    /// world point `p` with radius `r`, each with its gap: the distance of the sphere centre
    /// from the feature (signed for planes and cylinders).
    pub(crate) fn candidates(&self, p: Vec3, r: f64, range: f64, out: &mut Vec<(u32, f64)>) {
        let q = self.to_body(p);
        match &self.shape {
            Shape::Plane { point, normal } => {
                let g = vec3::dot(vec3::sub(q, *point), *normal);
                if g < r + range {
                    out.push((0, g));
                }
            }
            Shape::Cylinder { .. } => {
                if let Some((gap, _, _)) = cylinder_gap(&self.shape, q)
                    && gap < r + range
                {
                    out.push((0, gap));
                }
            }
            Shape::Mesh(m) => {
                if !self.beyond(p, r + range) {
                    m.candidates_with_distance(q, r + range, out)
                }
            }
            Shape::Screw(sc) => {
                if !self.beyond(p, r + range) {
                    sc.candidates(q, r + range, out)
                }
            }
        }
    }
}

/// Rodrigues' rotation of `v` about unit `k` by the angle with cosine `c` and sine `s`.
#[inline]
pub fn rotate(v: Vec3, k: Vec3, c: f64, s: f64) -> Vec3 {
    let kxv = vec3::cross(k, v);
    let kv = vec3::dot(k, v);
    [
        v[0] * c + kxv[0] * s + k[0] * kv * (1.0 - c),
        v[1] * c + kxv[1] * s + k[1] * kv * (1.0 - c),
        v[2] * c + kxv[2] * s + k[2] * kv * (1.0 - c),
    ]
}

/// Distance from body-frame point `q` to a cylinder's lateral surface, with the unit normal
/// pointing to the particle side and the closest surface point; `None` beyond its ends.
#[inline]
pub(crate) fn cylinder_gap(shape: &Shape, q: Vec3) -> Option<(f64, Vec3, Vec3)> {
    let Shape::Cylinder {
        base,
        axis,
        radius,
        length,
        inside,
    } = shape
    else {
        return None;
    };
    let d = vec3::sub(q, *base);
    let h = vec3::dot(d, *axis);
    if h < 0.0 || h > *length {
        return None;
    }
    let radial = vec3::axpy(d, -h, *axis);
    let rho = vec3::norm(radial);
    if rho < 1e-300 {
        return None;
    }
    let e = vec3::scale(radial, 1.0 / rho);
    let surface = vec3::axpy(vec3::axpy(*base, h, *axis), *radius, e);
    if *inside {
        Some((radius - rho, vec3::neg(e), surface))
    } else {
        Some((rho - radius, e, surface))
    }
}

/// One particle–wall contact in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallContact {
    /// Overlap (m), > 0 when interpenetrating.
    pub delta: f64,
    /// Unit normal from the wall to the particle.
    pub normal: Vec3,
    /// Contact point on the wall surface (m).
    pub point: Vec3,
}

impl Body {
    /// The contact of feature `feature` with a sphere at body-frame point `q` (see
    /// [`Body::to_body`]), radius `r`, if its gap is below `range` (the law's reach), with the
    /// closest point in the body frame. Mesh contacts still need deduplication.
    #[inline]
    pub(crate) fn contact(
        &self,
        feature: u32,
        q: Vec3,
        r: f64,
        range: f64,
    ) -> Option<(WallContact, mesh::Closest)> {
        let (gap, n_body, pt_body, feat) = match &self.shape {
            Shape::Plane { point, normal } => {
                let g = vec3::dot(vec3::sub(q, *point), *normal);
                (
                    g,
                    *normal,
                    vec3::axpy(q, -g, *normal),
                    mesh::Feature::Face(0),
                )
            }
            Shape::Cylinder { .. } => {
                let (g, n, s) = cylinder_gap(&self.shape, q)?;
                (g, n, s, mesh::Feature::Face(0))
            }
            Shape::Mesh(m) => {
                let c = m.closest(feature, q)?;
                let d = vec3::sub(q, c.point);
                let d2 = vec3::norm2(d);
                // Most features tested are near but out of reach: refuse them before the
                // square root and the rotations, with a margin far above rounding so that the
                // exact test below decides every case near the boundary.
                let out = r + range;
                if d2 > out * out * (1.0 + 1e-9) {
                    return None;
                }
                let dist = d2.sqrt();
                if dist < 1e-300 {
                    return None;
                }
                (dist, vec3::scale(d, 1.0 / dist), c.point, c.feature)
            }
            Shape::Screw(sc) => {
                let (g, n, pt) = sc.nearest(feature, q, r + range)?;
                (g, n, pt, mesh::Feature::Face(feature))
            }
        };
        if gap - r >= range {
            return None;
        }
        Some((
            WallContact {
                delta: r - gap,
                normal: self.to_world_dir(n_body),
                point: self.to_world(pt_body),
            },
            mesh::Closest {
                point: pt_body,
                feature: feat,
            },
        ))
    }
}

/// VTK/STL export needs a triangle soup of every shape: planes and cylinders are tessellated
/// within `domain`.
pub fn tessellate(body: &Body, domain: &Aabb) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let (v, t) = match &body.shape {
        Shape::Mesh(m) => (m.vertices().to_vec(), m.triangles().to_vec()),
        Shape::Screw(sc) => sc.tessellate(64, 2),
        Shape::Plane { point, normal } => {
            // A square of the domain's diagonal size, centred at the projection of the domain
            // centre.
            let c = vec3::scale(vec3::add(domain.min, domain.max), 0.5);
            let g = vec3::dot(vec3::sub(c, *point), *normal);
            let centre = vec3::axpy(c, -g, *normal);
            let a = if normal[0].abs() < 0.9 {
                [1.0, 0.0, 0.0]
            } else {
                [0.0, 1.0, 0.0]
            };
            let u = vec3::scale(
                vec3::cross(*normal, a),
                1.0 / vec3::norm(vec3::cross(*normal, a)),
            );
            let w = vec3::cross(*normal, u);
            let h = 0.5 * vec3::norm(domain.extent());
            let v = vec![
                vec3::add(centre, vec3::add(vec3::scale(u, -h), vec3::scale(w, -h))),
                vec3::add(centre, vec3::add(vec3::scale(u, h), vec3::scale(w, -h))),
                vec3::add(centre, vec3::add(vec3::scale(u, h), vec3::scale(w, h))),
                vec3::add(centre, vec3::add(vec3::scale(u, -h), vec3::scale(w, h))),
            ];
            (v, vec![[0, 1, 2], [0, 2, 3]])
        }
        Shape::Cylinder {
            base,
            axis,
            radius,
            length,
            ..
        } => {
            let a = if axis[0].abs() < 0.9 {
                [1.0, 0.0, 0.0]
            } else {
                [0.0, 1.0, 0.0]
            };
            let u = vec3::scale(
                vec3::cross(*axis, a),
                1.0 / vec3::norm(vec3::cross(*axis, a)),
            );
            let w = vec3::cross(*axis, u);
            let n = 48;
            let mut v = Vec::with_capacity(2 * n);
            for k in 0..n {
                let t = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                let e = vec3::add(
                    vec3::scale(u, radius * t.cos()),
                    vec3::scale(w, radius * t.sin()),
                );
                v.push(vec3::add(*base, e));
                v.push(vec3::add(vec3::axpy(*base, *length, *axis), e));
            }
            let mut t = Vec::with_capacity(2 * n);
            for k in 0..n as u32 {
                let k2 = (k + 1) % n as u32;
                t.push([2 * k, 2 * k2, 2 * k2 + 1]);
                t.push([2 * k, 2 * k2 + 1, 2 * k + 1]);
            }
            (v, t)
        }
    };
    (v.into_iter().map(|p| body.to_world(p)).collect(), t)
}

/// Writes a body's surface as STL, in the world frame at its current angle (planes and
/// cylinders tessellated within `domain`, as by [`tessellate`]).
pub fn write_body_stl(
    body: &Body,
    domain: &Aabb,
    path: impl AsRef<std::path::Path>,
    format: mesh::StlFormat,
) -> Result<(), crate::Error> {
    let (v, t) = tessellate(body, domain);
    mesh::write_stl(path, &v, &t, format)
}

#[cfg(test)]
mod tests;
