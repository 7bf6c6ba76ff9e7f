//! Rigid multi-sphere clumps (the seed's bi-spheres): mass properties from the union of the
//! member spheres, and the rigid-body integrator.
//!
//! Rotation uses the symplectic splitting of the free rigid body by Dullweber, Leimkuhler &
//! McLachlan (J. Chem. Phys. 107, 5840, 1997): the body-frame angular momentum π and the
//! orientation q are advanced by exact rotations about the principal axes in the order
//! 1(h/2) 2(h/2) 3(h) 2(h/2) 1(h/2). Each sub-rotation conserves |π| and, without torque, the
//! world angular momentum L = q π exactly, so torque-free tumbling conserves L to round-off and
//! the kinetic energy to O(h²) without drift. Torques enter as half kicks of L, as in velocity
//! Verlet.
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | M | clump mass | kg |
//! | I₁, I₂, I₃ | principal moments about the centre of mass | kg m² |
//! | q | orientation, body (principal) frame to world | – |
//! | L | angular momentum in the world frame | kg m²/s |

use crate::particles::{ParticleId, ParticleStore, SphereSpec};
use feedtwin_contact_sdk::vec3::{self, Vec3};
use nalgebra::{Matrix3, Unit, UnitQuaternion, Vector3};

/// The shape of a clump: member spheres (offset from an arbitrary reference point, radius) and
/// density.
#[derive(Debug, Clone, PartialEq)]
pub struct ClumpTemplate {
    /// Member spheres: (offset (m), radius (m)).
    pub spheres: Vec<(Vec3, f64)>,
    /// Density (kg/m³).
    pub density: f64,
}

/// Mass properties of a template, computed once.
#[derive(Debug, Clone, PartialEq)]
pub struct MassProperties {
    /// Mass (kg).
    pub mass: f64,
    /// Principal moments (kg m²).
    pub principal: Vec3,
    /// Member offsets from the centre of mass, in the principal frame (m).
    pub offsets: Vec<Vec3>,
    /// Rotation from the template frame to the principal frame.
    pub frame: UnitQuaternion<f64>,
    /// Share of the mass carried by each member (sums to 1), for gravity and the catch scale.
    pub shares: Vec<f64>,
}

impl ClumpTemplate {
    /// The centre of mass in the template's own frame, from its mass properties `p`.
    pub fn centre_of_mass(&self, p: &MassProperties) -> Vec3 {
        // offsets = frame · (s − com) ⇒ com = s₀ − frame⁻¹ · offset₀.
        let o = p.frame.inverse() * nalgebra::Vector3::from(p.offsets[0]);
        vec3::sub(self.spheres[0].0, [o.x, o.y, o.z])
    }

    /// A bi-sphere: two spheres of radius `r` whose centres are `d` apart along x.
    pub fn bisphere(r: f64, d: f64, density: f64) -> Self {
        Self {
            spheres: vec![([-0.5 * d, 0.0, 0.0], r), ([0.5 * d, 0.0, 0.0], r)],
            density,
        }
    }

    /// Mass, centre of mass and inertia of the union of the spheres (overlaps counted once),
    /// by midpoint-rule integration on an `n`³ grid over the bounding box; `n` = 96 gives the
    /// moments of a bi-sphere within 0.1 % of the exact lens-corrected values.
    pub fn mass_properties(&self, n: usize) -> MassProperties {
        let lo = [0, 1, 2].map(|k| {
            self.spheres
                .iter()
                .map(|(c, r)| c[k] - r)
                .fold(f64::INFINITY, f64::min)
        });
        let hi = [0, 1, 2].map(|k| {
            self.spheres
                .iter()
                .map(|(c, r)| c[k] + r)
                .fold(f64::NEG_INFINITY, f64::max)
        });
        let h = [0, 1, 2].map(|k| (hi[k] - lo[k]) / n as f64);
        let dv = h[0] * h[1] * h[2];
        let mut m0 = 0.0;
        let mut m1 = [0.0; 3];
        let mut m2 = Matrix3::<f64>::zeros();
        let mut member_vol = vec![0.0; self.spheres.len()];
        for a in 0..n {
            let x = lo[0] + (a as f64 + 0.5) * h[0];
            for b in 0..n {
                let y = lo[1] + (b as f64 + 0.5) * h[1];
                for c in 0..n {
                    let z = lo[2] + (c as f64 + 0.5) * h[2];
                    let p = [x, y, z];
                    // The union: a point belongs to the first sphere that contains it.
                    let Some(owner) = self
                        .spheres
                        .iter()
                        .position(|(s, r)| vec3::norm2(vec3::sub(p, *s)) <= r * r)
                    else {
                        continue;
                    };
                    member_vol[owner] += dv;
                    m0 += dv;
                    m1 = vec3::axpy(m1, dv, p);
                    let v = Vector3::from(p);
                    m2 += v * v.transpose() * dv;
                }
            }
        }
        let com = vec3::scale(m1, 1.0 / m0);
        let c = Vector3::from(com);
        // Inertia about the centre of mass: I = ∫ (|r|² 1 − r rᵀ) ρ dV with r = p − c.
        let second = m2 - c * c.transpose() * m0;
        let inertia = (Matrix3::identity() * second.trace() - second) * self.density;
        let eig = nalgebra::SymmetricEigen::new(inertia);
        let mut axes = eig.eigenvectors;
        if axes.determinant() < 0.0 {
            axes.column_mut(2).neg_mut();
        }
        let rot = nalgebra::Rotation3::from_matrix_unchecked(axes);
        let frame = UnitQuaternion::from_rotation_matrix(&rot).inverse();
        let offsets = self
            .spheres
            .iter()
            .map(|(s, _)| {
                let v = frame * Vector3::from(vec3::sub(*s, com));
                [v.x, v.y, v.z]
            })
            .collect();
        let total: f64 = member_vol.iter().sum();
        MassProperties {
            mass: m0 * self.density,
            principal: [eig.eigenvalues[0], eig.eigenvalues[1], eig.eigenvalues[2]],
            offsets,
            frame,
            shares: member_vol.iter().map(|v| v / total).collect(),
        }
    }
}

/// One rigid clump.
#[derive(Debug, Clone, PartialEq)]
pub struct Clump {
    /// Member particle ids, in template order.
    pub members: Vec<ParticleId>,
    /// Member offsets from the centre of mass, principal frame (m).
    pub offsets: Vec<Vec3>,
    /// Mass (kg).
    pub mass: f64,
    /// Inverse principal moments (1/(kg m²)).
    pub inv_principal: Vec3,
    /// Centre of mass (m).
    pub x: Vec3,
    /// Velocity (m/s).
    pub v: Vec3,
    /// Orientation, principal frame to world.
    pub q: UnitQuaternion<f64>,
    /// World angular momentum (kg m²/s).
    pub l: Vec3,
    /// Force this step (N).
    pub force: Vec3,
    /// Torque about the centre of mass this step (N m).
    pub torque: Vec3,
    /// True once a sink took any member.
    pub removed: bool,
}

impl Clump {
    /// World angular velocity ω = q I⁻¹ qᵀ L.
    pub fn omega(&self) -> Vec3 {
        let pi = self.q.inverse() * Vector3::from(self.l);
        let w = self.q
            * Vector3::new(
                pi.x * self.inv_principal[0],
                pi.y * self.inv_principal[1],
                pi.z * self.inv_principal[2],
            );
        [w.x, w.y, w.z]
    }

    /// Kinetic energy (J).
    pub fn kinetic_energy(&self) -> f64 {
        let pi = self.q.inverse() * Vector3::from(self.l);
        0.5 * self.mass * vec3::norm2(self.v)
            + 0.5
                * (pi.x * pi.x * self.inv_principal[0]
                    + pi.y * pi.y * self.inv_principal[1]
                    + pi.z * pi.z * self.inv_principal[2])
    }

    /// Free rotation for `h` seconds by the DLM splitting.
    fn rotate(&mut self, h: f64) {
        let mut pi = self.q.inverse() * Vector3::from(self.l);
        let mut q = self.q;
        let steps = [(0, 0.5), (1, 0.5), (2, 1.0), (1, 0.5), (0, 0.5)];
        for (axis, frac) in steps {
            let angle = pi[axis] * self.inv_principal[axis] * h * frac;
            let e = Unit::new_unchecked(Vector3::ith(axis, 1.0));
            let r = UnitQuaternion::from_axis_angle(&e, angle);
            // The body frame turns by +angle, so the body-frame momentum turns by −angle.
            pi = r.inverse() * pi;
            q *= r;
        }
        self.q = q;
        // NOTE: L is recomputed from π so that round-off in q does not accumulate in L.
        let l = q * pi;
        self.l = [l.x, l.y, l.z];
    }
}

/// All clumps of a simulation.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ClumpSet {
    /// The clumps, by index (the `clump` column of the particle store).
    pub clumps: Vec<Clump>,
}

impl ClumpSet {
    /// Inserts a clump of `template` (with `props` precomputed) at `pose`: centre of mass `x`
    /// and orientation `q` (template frame to world), moving at `motion`: velocity `v` and
    /// angular velocity `omega`.
    pub fn insert(
        &mut self,
        store: &mut ParticleStore,
        props: &MassProperties,
        template: &ClumpTemplate,
        pose: (Vec3, UnitQuaternion<f64>),
        motion: (Vec3, Vec3),
        species: u16,
        tag: u32,
    ) -> usize {
        let ((x, q), (v, omega)) = (pose, motion);
        let qp = q * props.frame.inverse();
        let inv_principal = props.principal.map(|m| 1.0 / m);
        let idx = self.clumps.len();
        let mut members = Vec::with_capacity(props.offsets.len());
        let inv_i_max = inv_principal.iter().cloned().fold(0.0, f64::max);
        for (k, off) in props.offsets.iter().enumerate() {
            let w = qp * Vector3::from(*off);
            let r = [w.x, w.y, w.z];
            let spec = SphereSpec {
                position: vec3::add(x, r),
                velocity: vec3::add(v, vec3::cross(omega, r)),
                omega,
                radius: template.spheres[k].1,
                density: template.density,
                species,
                tag,
            };
            members.push(store.push_row(
                &spec,
                props.mass,
                props.mass * props.shares[k],
                inv_i_max,
                idx as u32,
            ));
        }
        let wb = qp.inverse() * Vector3::from(omega);
        let l = qp
            * Vector3::new(
                wb.x * props.principal[0],
                wb.y * props.principal[1],
                wb.z * props.principal[2],
            );
        self.clumps.push(Clump {
            members,
            offsets: props.offsets.clone(),
            mass: props.mass,
            inv_principal,
            x,
            v,
            q: qp,
            l: [l.x, l.y, l.z],
            force: [0.0; 3],
            torque: [0.0; 3],
            removed: false,
        });
        idx
    }

    /// Sums member forces and torques (about the centre of mass) into each clump.
    pub fn gather(&mut self, store: &ParticleStore) {
        for c in self.clumps.iter_mut().filter(|c| !c.removed) {
            let mut f = [0.0; 3];
            let mut t = [0.0; 3];
            for &id in &c.members {
                let Some(r) = store.row(id) else { continue };
                f = vec3::add(f, store.force[r]);
                t = vec3::add(t, store.torque[r]);
                t = vec3::add(t, vec3::cross(vec3::sub(store.x[r], c.x), store.force[r]));
            }
            c.force = f;
            c.torque = t;
        }
    }

    /// First half of velocity Verlet: half kick, drift and free rotation, then member poses.
    pub fn first_half(&mut self, store: &mut ParticleStore, dt: f64) {
        for c in self.clumps.iter_mut().filter(|c| !c.removed) {
            c.v = vec3::axpy(c.v, 0.5 * dt / c.mass, c.force);
            c.l = vec3::axpy(c.l, 0.5 * dt, c.torque);
            c.x = vec3::axpy(c.x, dt, c.v);
            c.rotate(dt);
        }
        self.update_members(store);
    }

    /// Second half kick, then member velocities.
    pub fn second_half(&mut self, store: &mut ParticleStore, dt: f64) {
        for c in self.clumps.iter_mut().filter(|c| !c.removed) {
            c.v = vec3::axpy(c.v, 0.5 * dt / c.mass, c.force);
            c.l = vec3::axpy(c.l, 0.5 * dt, c.torque);
        }
        self.update_members(store);
    }

    /// Sets member positions, velocities and angular velocities from the clump state.
    pub fn update_members(&self, store: &mut ParticleStore) {
        for c in self.clumps.iter().filter(|c| !c.removed) {
            let w = c.omega();
            for (k, &id) in c.members.iter().enumerate() {
                let Some(r) = store.row(id) else { continue };
                let o = c.q * Vector3::from(c.offsets[k]);
                let o = [o.x, o.y, o.z];
                store.x[r] = vec3::add(c.x, o);
                store.v[r] = vec3::add(c.v, vec3::cross(w, o));
                store.omega[r] = w;
            }
        }
    }

    /// Total kinetic energy of the clumps (J).
    pub fn kinetic_energy(&self) -> f64 {
        self.clumps
            .iter()
            .filter(|c| !c.removed)
            .map(Clump::kinetic_energy)
            .sum()
    }
}
