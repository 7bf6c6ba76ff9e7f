//! Factories: insert particles at random positions in a box without overlapping each other or
//! the particles already there, from a seeded generator (reproducible, checkpointable).

use crate::Aabb;
use crate::clumps::ClumpTemplate;
use crate::error::Error;
use crate::particles::SphereSpec;
use crate::rng::SplitMix64;
use crate::sim::Simulation;
use feedtwin_contact_sdk::vec3::{self, Vec3};
use nalgebra::{Quaternion, UnitQuaternion};

/// What a factory makes.
#[derive(Debug, Clone, PartialEq)]
pub enum ParticleTemplate {
    /// Spheres with radius uniform in `radius · [1 − spread, 1 + spread]`.
    Sphere {
        /// Mean radius (m).
        radius: f64,
        /// Relative half-width of the radius distribution (0 = monodisperse).
        spread: f64,
        /// Density (kg/m³).
        density: f64,
    },
    /// Rigid clumps of a template registered with [`Simulation::add_clump_template`].
    Clump {
        /// Template index.
        template: usize,
    },
}

/// Inserts particles in a region.
#[derive(Debug, Clone, PartialEq)]
pub struct Factory {
    /// Where centres may go (m).
    pub region: Aabb,
    /// What to make.
    pub template: ParticleTemplate,
    /// Species index.
    pub species: u16,
    /// Initial velocity (m/s).
    pub velocity: Vec3,
    /// Smallest gap kept between new and existing surfaces (m).
    pub gap: f64,
    /// Tries per particle before giving up on the batch.
    pub attempts: u32,
    rng: SplitMix64,
}

impl Factory {
    /// A factory with seed `seed`.
    pub fn new(region: Aabb, template: ParticleTemplate, species: u16, seed: u64) -> Self {
        Self {
            region,
            template,
            species,
            velocity: [0.0; 3],
            gap: 0.0,
            attempts: 200,
            rng: SplitMix64::new(seed),
        }
    }

    /// The generator state, for checkpoints.
    pub fn rng_state(&self) -> u64 {
        self.rng.state()
    }

    /// Restores the generator state.
    pub fn set_rng_state(&mut self, s: u64) {
        self.rng = SplitMix64::new(s);
    }

    /// Inserts up to `count` particles, each tagged by `tag(position)`; returns how many fit.
    /// Stops early when `attempts` successive tries fail (the region is full).
    pub fn insert(
        &mut self,
        sim: &mut Simulation,
        count: usize,
        tag: impl Fn(Vec3) -> u32,
    ) -> Result<usize, Error> {
        // Existing spheres near the region, and the new ones, in a coarse hash grid.
        let (shape, rmax) = self.shape(sim);
        let cell = 2.0 * rmax + self.gap;
        let lo = vec3::sub(self.region.min, [cell; 3]);
        let mut grid: std::collections::HashMap<[i64; 3], Vec<(Vec3, f64)>> =
            std::collections::HashMap::new();
        let key = |p: Vec3| [0, 1, 2].map(|k| ((p[k] - lo[k]) / cell).floor() as i64);
        let st = sim.particles();
        let inflated = Aabb::new(lo, vec3::add(self.region.max, [cell; 3]));
        for k in 0..st.len() {
            if st.alive[k] != 0 && inflated.contains(st.x[k]) {
                grid.entry(key(st.x[k]))
                    .or_default()
                    .push((st.x[k], st.radius[k]));
            }
        }
        let mut made = 0;
        'outer: while made < count {
            for _ in 0..self.attempts {
                let c = [0, 1, 2].map(|k| self.rng.range(self.region.min[k], self.region.max[k]));
                let q = self.random_rotation();
                let spheres: Vec<(Vec3, f64)> = match &self.template {
                    ParticleTemplate::Sphere { radius, spread, .. } => {
                        vec![(
                            c,
                            radius * (1.0 + spread * (2.0 * self.rng.uniform() - 1.0)),
                        )]
                    }
                    ParticleTemplate::Clump { .. } => shape
                        .iter()
                        .map(|(o, r)| {
                            let w = q * nalgebra::Vector3::from(*o);
                            (vec3::add(c, [w.x, w.y, w.z]), *r)
                        })
                        .collect(),
                };
                if !spheres.iter().all(|(p, r)| {
                    (0..3).all(|k| p[k] - r >= self.region.min[k] && p[k] + r <= self.region.max[k])
                }) {
                    continue;
                }
                let free = spheres.iter().all(|&(p, r)| {
                    let kk = key(p);
                    for dz in -1..=1 {
                        for dy in -1..=1 {
                            for dx in -1..=1 {
                                if let Some(v) = grid.get(&[kk[0] + dx, kk[1] + dy, kk[2] + dz]) {
                                    for &(x, rr) in v {
                                        let m = r + rr + self.gap;
                                        if vec3::norm2(vec3::sub(p, x)) < m * m {
                                            return false;
                                        }
                                    }
                                }
                            }
                        }
                    }
                    true
                });
                if !free {
                    continue;
                }
                match &self.template {
                    ParticleTemplate::Sphere { density, .. } => {
                        let (p, r) = spheres[0];
                        let mut s = SphereSpec::at_rest(p, r, *density, self.species);
                        s.velocity = self.velocity;
                        s.tag = tag(p);
                        sim.add_sphere(&s)?;
                    }
                    ParticleTemplate::Clump { template } => {
                        // Clump templates are centred on their centre of mass by the offsets.
                        sim.add_clump(
                            *template,
                            c,
                            q,
                            self.velocity,
                            [0.0; 3],
                            self.species,
                            tag(c),
                        )?;
                    }
                }
                for (p, r) in spheres {
                    grid.entry(key(p)).or_default().push((p, r));
                }
                made += 1;
                continue 'outer;
            }
            break;
        }
        Ok(made)
    }

    /// Member offsets (template frame, about the centre of mass) and the largest radius.
    fn shape(&self, sim: &Simulation) -> (Vec<(Vec3, f64)>, f64) {
        match &self.template {
            ParticleTemplate::Sphere { radius, spread, .. } => {
                (vec![([0.0; 3], *radius)], radius * (1.0 + spread))
            }
            ParticleTemplate::Clump { template } => {
                let (t, p): &(ClumpTemplate, _) = sim.clump_template(*template);
                // Offsets relative to the centre of mass, in the template frame.
                let com = t.centre_of_mass(p);
                let v: Vec<(Vec3, f64)> = t
                    .spheres
                    .iter()
                    .map(|(o, r)| (vec3::sub(*o, com), *r))
                    .collect();
                let ext = v
                    .iter()
                    .map(|(o, r)| vec3::norm(*o) + r)
                    .fold(0.0, f64::max);
                (v, ext)
            }
        }
    }

    /// A uniformly distributed rotation (Shoemake 1992).
    fn random_rotation(&mut self) -> UnitQuaternion<f64> {
        let (u1, u2, u3) = (self.rng.uniform(), self.rng.uniform(), self.rng.uniform());
        let tau = 2.0 * std::f64::consts::PI;
        let a = (1.0 - u1).sqrt();
        let b = u1.sqrt();
        UnitQuaternion::from_quaternion(Quaternion::new(
            a * (tau * u2).sin(),
            a * (tau * u2).cos(),
            b * (tau * u3).sin(),
            b * (tau * u3).cos(),
        ))
    }
}
