//! What a simulation holds: inserting spheres and clumps (each checked against the species
//! table, its size and density, and the domain), removing and re-tagging particles, and
//! setting a particle's velocity. Every change that alters the population marks the neighbour
//! list, the wall contacts and the forces as stale.

use super::Simulation;
use crate::clumps::{ClumpTemplate, MassProperties};
use crate::error::Error;
use crate::particles::{NO_CLUMP, ParticleId, SphereSpec};
use feedtwin_contact_sdk::vec3::{self, Vec3};
use nalgebra::UnitQuaternion;

impl Simulation {
    /// Reserves room for `n` more spheres.
    pub fn reserve(&mut self, n: usize) {
        self.store.reserve(n);
    }

    /// Inserts a sphere; returns its id.
    pub fn add_sphere(&mut self, s: &SphereSpec) -> Result<ParticleId, Error> {
        self.check_insert(s.position, s.radius, s.density, s.species)?;
        let id = self.store.push_sphere(s);
        self.inserted();
        Ok(id)
    }

    /// Registers a clump template (mass properties computed once); returns its index.
    pub fn add_clump_template(&mut self, t: ClumpTemplate) -> usize {
        let props = t.mass_properties(96);
        self.templates.push((t, props));
        self.templates.len() - 1
    }

    /// Mass properties of a registered template.
    pub fn clump_template(&self, k: usize) -> &(ClumpTemplate, MassProperties) {
        &self.templates[k]
    }

    /// Inserts a clump of template `k` with its centre of mass at `x` and orientation `q`
    /// (template frame to world); returns the clump index.
    pub fn add_clump(
        &mut self,
        k: usize,
        x: Vec3,
        q: UnitQuaternion<f64>,
        v: Vec3,
        omega: Vec3,
        species: u16,
        tag: u32,
    ) -> Result<usize, Error> {
        let (t, p) = &self.templates[k];
        let com = t.centre_of_mass(p);
        for (off, r) in &t.spheres {
            let w = q * nalgebra::Vector3::from(vec3::sub(*off, com));
            self.check_insert(vec3::add(x, [w.x, w.y, w.z]), *r, t.density, species)?;
        }
        let c = self
            .clumps
            .insert(&mut self.store, p, t, (x, q), (v, omega), species, tag);
        self.inserted();
        Ok(c)
    }

    fn check_insert(&self, p: Vec3, r: f64, rho: f64, species: u16) -> Result<(), Error> {
        if species as usize >= self.materials.len() {
            return Err(Error::UnknownSpecies {
                index: species as usize,
                count: self.materials.len(),
            });
        }
        for (key, v) in [("radius", r), ("density", rho)] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(Error::OutOfRange {
                    key: key.into(),
                    value: v,
                    allowed: "> 0".into(),
                });
            }
        }
        if !self.domain.contains(p) {
            return Err(Error::StartsOutsideDomain { position: p });
        }
        Ok(())
    }

    fn inserted(&mut self) {
        self.need_rebuild = true;
        self.walls_stale = true;
        self.forces_valid = false;
        self.dt_checked = false;
    }

    /// Sets the velocity of particle `id` (free spheres only) and invalidates nothing else.
    pub fn set_velocity(&mut self, id: ParticleId, v: Vec3, omega: Vec3) {
        if let Some(r) = self.store.row(id) {
            self.store.v[r] = v;
            self.store.omega[r] = omega;
        }
    }

    /// Re-tags every live particle with `f(centre)`, where a clump's members all take the tag of
    /// the clump's centre of mass (so a bi-sphere never straddles two bands), and makes the
    /// current positions the reference for displacement metrics (`x_initial`).
    pub fn retag(&mut self, f: impl Fn(Vec3) -> u32) {
        let st = &mut self.store;
        for i in 0..st.len() {
            if st.alive[i] == 0 {
                continue;
            }
            let c = st.clump[i];
            let centre = if c == NO_CLUMP {
                st.x[i]
            } else {
                self.clumps.clumps[c as usize].x
            };
            st.tag[i] = f(centre);
            st.x_initial[i] = st.x[i];
        }
    }

    /// Removes every particle for which `f(position)` is true (e.g. to trim a settled bed);
    /// they are not logged by any sink.
    pub fn remove_where(&mut self, f: impl Fn(Vec3) -> bool) -> usize {
        let mut n = 0;
        for k in 0..self.store.len() {
            if self.store.alive[k] != 0 && self.store.clump[k] == NO_CLUMP && f(self.store.x[k]) {
                self.store.alive[k] = 0;
                n += 1;
            }
        }
        if n > 0 {
            self.need_rebuild = true;
            self.forces_valid = false;
        }
        n
    }
}
