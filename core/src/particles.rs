//! The particle store: one column per property (structure of arrays), with a stable id column
//! because spatial sorting reorders the rows.
//!
//! Every row is a sphere. A sphere that belongs to a rigid clump carries the clump's index in
//! `clump`; its mass and inertia columns then hold the clump's (the contact law's effective mass
//! is the rigid body's, as in EDEM's multi-sphere particles).

use feedtwin_contact_sdk::vec3::Vec3;

/// Stable particle identifier: assigned at insertion, never reused, unchanged by sorting.
pub type ParticleId = u32;

/// Marks a sphere that belongs to no clump.
pub const NO_CLUMP: u32 = u32::MAX;
/// Marks an id that is no longer in the store.
pub const NO_INDEX: u32 = u32::MAX;

/// What to insert: one sphere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphereSpec {
    /// Centre (m).
    pub position: Vec3,
    /// Velocity (m/s).
    pub velocity: Vec3,
    /// Angular velocity (rad/s).
    pub omega: Vec3,
    /// Radius (m).
    pub radius: f64,
    /// Density (kg/m³).
    pub density: f64,
    /// Species index in the material table.
    pub species: u16,
    /// A free per-particle tag (e.g. the initial height band), written to VTK.
    pub tag: u32,
}

impl SphereSpec {
    /// A sphere at rest.
    pub fn at_rest(position: Vec3, radius: f64, density: f64, species: u16) -> Self {
        Self {
            position,
            velocity: [0.0; 3],
            omega: [0.0; 3],
            radius,
            density,
            species,
            tag: 0,
        }
    }
}

/// The particle columns.
#[derive(Debug, Clone, Default)]
pub struct ParticleStore {
    /// Stable id per row.
    pub id: Vec<ParticleId>,
    /// Centre position (m).
    pub x: Vec<Vec3>,
    /// Velocity of the centre (m/s).
    pub v: Vec<Vec3>,
    /// Angular velocity (rad/s).
    pub omega: Vec<Vec3>,
    /// Force accumulated this step (N).
    pub force: Vec<Vec3>,
    /// Torque accumulated this step (N m).
    pub torque: Vec<Vec3>,
    /// Radius (m).
    pub radius: Vec<f64>,
    /// Mass of the rigid body the sphere belongs to (kg).
    pub mass: Vec<f64>,
    /// 1 / mass.
    pub inv_mass: Vec<f64>,
    /// 1 / moment of inertia about the centre (sphere) or the largest principal 1/I (clump).
    pub inv_inertia: Vec<f64>,
    /// Mass of this sphere alone (kg): the catch scale weighs spheres.
    pub own_mass: Vec<f64>,
    /// Species index.
    pub species: Vec<u16>,
    /// Per-particle tag.
    pub tag: Vec<u32>,
    /// Clump index, or [`NO_CLUMP`].
    pub clump: Vec<u32>,
    /// Position at the last neighbour-list build (m).
    pub x_build: Vec<Vec3>,
    /// Position when inserted (m), for displacement metrics.
    pub x_initial: Vec<Vec3>,
    /// 1 while the particle is in the domain, 0 once a sink has taken it (until compaction).
    pub alive: Vec<u8>,
    /// Row of each id ([`NO_INDEX`] once removed).
    pub index_of: Vec<u32>,
}

impl ParticleStore {
    /// Number of rows (including spheres removed since the last compaction).
    #[inline]
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when the store is empty.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Number of spheres still in the domain.
    pub fn alive_count(&self) -> usize {
        self.alive.iter().filter(|&&a| a != 0).count()
    }

    /// Reserves room for `n` more spheres in every column (avoids the growth copies of a large
    /// insertion).
    pub fn reserve(&mut self, n: usize) {
        self.id.reserve_exact(n);
        for c in [
            &mut self.x,
            &mut self.v,
            &mut self.omega,
            &mut self.force,
            &mut self.torque,
            &mut self.x_build,
            &mut self.x_initial,
        ] {
            c.reserve_exact(n);
        }
        for c in [
            &mut self.radius,
            &mut self.mass,
            &mut self.inv_mass,
            &mut self.inv_inertia,
            &mut self.own_mass,
        ] {
            c.reserve_exact(n);
        }
        self.species.reserve_exact(n);
        self.tag.reserve_exact(n);
        self.clump.reserve_exact(n);
        self.alive.reserve_exact(n);
        self.index_of.reserve_exact(n);
    }

    /// Appends a free sphere; returns its id.
    pub fn push_sphere(&mut self, s: &SphereSpec) -> ParticleId {
        let m = s.density * 4.0 / 3.0 * std::f64::consts::PI * s.radius.powi(3);
        let inertia = 0.4 * m * s.radius * s.radius;
        self.push_row(s, m, m, 1.0 / inertia, NO_CLUMP)
    }

    /// Appends a row with explicit body mass, inverse inertia and clump.
    pub(crate) fn push_row(
        &mut self,
        s: &SphereSpec,
        body_mass: f64,
        own_mass: f64,
        inv_inertia: f64,
        clump: u32,
    ) -> ParticleId {
        let id = self.index_of.len() as ParticleId;
        self.index_of.push(self.x.len() as u32);
        self.id.push(id);
        self.x.push(s.position);
        self.v.push(s.velocity);
        self.omega.push(s.omega);
        self.force.push([0.0; 3]);
        self.torque.push([0.0; 3]);
        self.radius.push(s.radius);
        self.mass.push(body_mass);
        self.inv_mass.push(1.0 / body_mass);
        self.inv_inertia.push(inv_inertia);
        self.own_mass.push(own_mass);
        self.species.push(s.species);
        self.tag.push(s.tag);
        self.clump.push(clump);
        self.x_build.push(s.position);
        self.x_initial.push(s.position);
        self.alive.push(1);
        id
    }

    /// Reorders every column by `order` (new row k takes old row `order[k]`) and refreshes
    /// `index_of`.
    pub(crate) fn permute(&mut self, order: &[u32]) {
        fn apply<T: Copy>(v: &mut Vec<T>, order: &[u32]) {
            let old = std::mem::take(v);
            *v = order.iter().map(|&k| old[k as usize]).collect();
        }
        apply(&mut self.id, order);
        apply(&mut self.x, order);
        apply(&mut self.v, order);
        apply(&mut self.omega, order);
        apply(&mut self.force, order);
        apply(&mut self.torque, order);
        apply(&mut self.radius, order);
        apply(&mut self.mass, order);
        apply(&mut self.inv_mass, order);
        apply(&mut self.inv_inertia, order);
        apply(&mut self.own_mass, order);
        apply(&mut self.species, order);
        apply(&mut self.tag, order);
        apply(&mut self.clump, order);
        apply(&mut self.x_build, order);
        apply(&mut self.x_initial, order);
        apply(&mut self.alive, order);
        for v in self.index_of.iter_mut() {
            *v = NO_INDEX;
        }
        for (row, &id) in self.id.iter().enumerate() {
            self.index_of[id as usize] = row as u32;
        }
    }

    /// Row of particle `id`, if it is still in the store.
    pub fn row(&self, id: ParticleId) -> Option<usize> {
        match self.index_of.get(id as usize) {
            Some(&r) if r != NO_INDEX => Some(r as usize),
            _ => None,
        }
    }

    /// Total kinetic energy of free spheres, translational plus rotational (J); clumps are
    /// counted by [`crate::clumps::ClumpSet::kinetic_energy`].
    pub fn kinetic_energy_free(&self) -> f64 {
        let mut e = 0.0;
        for k in 0..self.len() {
            if self.alive[k] == 0 || self.clump[k] != NO_CLUMP {
                continue;
            }
            let v = self.v[k];
            let w = self.omega[k];
            e += 0.5 * self.mass[k] * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            e += 0.5 / self.inv_inertia[k] * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
        }
        e
    }
}

/// Per stable particle id, the range of a list's entries that were its own at the list's
/// build: where history is looked up when the list is built again, and what a checkpoint
/// stores to do the same after a restore.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct IdRanges {
    /// First entry of each id.
    pub start: Vec<u32>,
    /// One past the last entry of each id.
    pub end: Vec<u32>,
}

impl IdRanges {
    /// Fills the ranges for `nid` ids from the rows whose ids are `ids`, row i owning the
    /// entries `starts[i]..starts[i + 1]`.
    pub fn fill(&mut self, nid: usize, ids: &[u32], starts: &[u32]) {
        self.start.clear();
        self.start.resize(nid, 0);
        self.end.clear();
        self.end.resize(nid, 0);
        for (i, &id) in ids.iter().enumerate() {
            self.start[id as usize] = starts[i];
            self.end[id as usize] = starts[i + 1];
        }
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        4 * (self.start.len() + self.end.len())
    }
}
