//! Set-up of a [`Simulation`]: the law, materials, domain and step, with checked options.

use crate::Aabb;
use crate::clumps::ClumpSet;
use crate::contacts::PairBuffer;
use crate::contacts::walls::WallList;
use crate::error::Error;
use crate::guards::Limits;
use crate::neighbors::NeighborList;
use crate::particles::ParticleStore;
use crate::sim::Simulation;
use crate::timing::PhaseTimes;
use feedtwin_contact_sdk::vec3::Vec3;
use feedtwin_contact_sdk::{ContactLaw, MaterialTable};
use std::sync::Arc;

/// Set-up of a [`Simulation`].
pub struct SimulationBuilder {
    materials: MaterialTable,
    law: Arc<dyn ContactLaw>,
    domain: Aabb,
    dt: f64,
    gravity: Vec3,
    skin: f64,
    threads: usize,
    sort_every: u32,
    limits: Limits,
}

impl SimulationBuilder {
    /// A builder for a run of `law` over `materials` in `domain` with time step `dt` (s).
    /// Defaults: gravity (0, 0, −9.81) m/s², skin 0.4 × the first particle's radius (set it
    /// explicitly for production), all of rayon's threads, spatial sort every 10th rebuild.
    pub fn new(materials: MaterialTable, law: Arc<dyn ContactLaw>, domain: Aabb, dt: f64) -> Self {
        Self {
            materials,
            law,
            domain,
            dt,
            gravity: [0.0, 0.0, -9.81],
            skin: 0.0,
            threads: 0,
            sort_every: 10,
            limits: Limits::default(),
        }
    }
    /// Gravity (m/s²).
    pub fn gravity(mut self, g: Vec3) -> Self {
        self.gravity = g;
        self
    }
    /// Neighbour-list skin (m).
    pub fn skin(mut self, skin: f64) -> Self {
        self.skin = skin;
        self
    }
    /// Worker threads (0 = rayon's default).
    pub fn threads(mut self, n: usize) -> Self {
        self.threads = n;
        self
    }
    /// Spatially sort every `n`-th list rebuild (0 = never).
    pub fn sort_every(mut self, n: u32) -> Self {
        self.sort_every = n;
        self
    }
    /// Largest allowed dt / Rayleigh time (default [`crate::guards::DEFAULT_MAX_RAYLEIGH_FRACTION`]).
    pub fn max_rayleigh_fraction(mut self, f: f64) -> Self {
        self.limits.max_rayleigh_fraction = f;
        self
    }
    /// Largest allowed |v| dt / R (default [`crate::guards::DEFAULT_RUNAWAY_FRACTION`]).
    pub fn runaway_fraction(mut self, f: f64) -> Self {
        self.limits.runaway_fraction = f;
        self
    }

    /// Checks the set-up and builds the simulation.
    pub fn build(self) -> Result<Simulation, Error> {
        let positive = |key: &str, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(Error::OutOfRange {
                    key: key.into(),
                    value: v,
                    allowed: "> 0".into(),
                })
            }
        };
        positive("dt", self.dt)?;
        positive("max_rayleigh_fraction", self.limits.max_rayleigh_fraction)?;
        positive("runaway_fraction", self.limits.runaway_fraction)?;
        if self.skin < 0.0 || !self.skin.is_finite() {
            return Err(Error::OutOfRange {
                key: "skin".into(),
                value: self.skin,
                allowed: ">= 0 m".into(),
            });
        }
        let ext = self.domain.extent();
        if ext.iter().any(|&e| e <= 0.0 || !e.is_finite()) {
            return Err(Error::OutOfRange {
                key: "domain".into(),
                value: ext.iter().cloned().fold(f64::INFINITY, f64::min),
                allowed: "max > min along every axis".into(),
            });
        }
        if self.law.species_count() != self.materials.len() {
            return Err(Error::OutOfRange {
                key: "law species".into(),
                value: self.law.species_count() as f64,
                allowed: format!("{} (the material table's species)", self.materials.len()),
            });
        }
        let pool = if self.threads > 0 {
            Some(Arc::new(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(self.threads)
                    .build()
                    .map_err(|e| Error::OutOfRange {
                        key: format!("threads ({e})"),
                        value: self.threads as f64,
                        allowed: ">= 1".into(),
                    })?,
            ))
        } else {
            None
        };
        Ok(Simulation {
            store: ParticleStore::default(),
            clumps: ClumpSet::default(),
            bodies: Vec::new(),
            law: self.law,
            materials: self.materials,
            list: NeighborList::default(),
            pairs: PairBuffer::default(),
            walls: WallList::default(),
            domain: self.domain,
            gravity: self.gravity,
            dt: self.dt,
            skin: self.skin,
            reach: 0.0,
            time: 0.0,
            step: 0,
            rebuilds: 0,
            sort_every: self.sort_every,
            need_rebuild: true,
            walls_stale: true,
            forces_valid: false,
            dt_checked: false,
            sinks: Vec::new(),
            sink_log: Vec::new(),
            limits: self.limits,
            t_build: 0.0,
            skin_used: 0.0,
            pool,
            templates: Vec::new(),
            hot: Vec::new(),
            timing: PhaseTimes::default(),
            loads: Vec::new(),
        })
    }
}
