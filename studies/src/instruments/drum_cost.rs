//! What a drum run costs before it runs, and the bed a plan's probe times (`studies plan`,
//! [`crate::instruments::plan`]).

use super::{DrumTest, FILL_ROUND_S, pour_box, steps};
use crate::feeder::ParticleShape;
use crate::instruments::{RunCost, Specimen, Stage};
use feedtwin_core::{Aabb, Simulation};

impl DrumTest {
    /// What a run on `s` costs ([`crate::instruments::Instrument::cost`]).
    pub(crate) fn run_cost(&self, s: &Specimen) -> crate::Result<RunCost> {
        let m = self.build(s, true)?;
        let f = &s.particles;
        let dt = f.dt_s;
        let extent = match f.shape {
            ParticleShape::Sphere => f.particle_diameter_m,
            ParticleShape::Bisphere { spacing } => f.particle_diameter_m * (1.0 + spacing),
        };
        let (b, gap) = pour_box(0.5e-3 * self.drum_diameter_mm, 1e-3 * self.drum_length_mm);
        let rounds =
            crate::instruments::pour_s(m.target, extent, gap, b, FILL_ROUND_S) / FILL_ROUND_S;
        let pour = rounds.round() as u64 * steps(FILL_ROUND_S, dt);
        let settle = steps(self.settle_max_s, dt);
        let mut stages = Vec::new();
        if crate::instruments::is_cohesive(m.sim.materials()) {
            stages.push(Stage::new("pour, without cohesion", pour, false));
            stages.push(Stage::new("settle, without cohesion", settle, true));
        } else {
            stages.push(Stage::new("pour", pour, false));
        }
        stages.push(Stage::new("settle", settle, true));
        let every = steps(self.frame_interval_s, dt);
        for &rpm in &self.rpm {
            let transient = steps(self.transient_rev * 60.0 / rpm, dt);
            let record = self.frames_at(rpm).saturating_sub(1) as u64 * every;
            stages.push(Stage::new(format!("{rpm} rpm"), transient + record, false));
        }
        let spheres = match f.shape {
            ParticleShape::Sphere => m.target,
            ParticleShape::Bisphere { .. } => 2 * m.target,
        };
        Ok(RunCost {
            spheres,
            dt_s: dt,
            stages,
        })
    }

    /// The drum with a run's bed on the probe's lattice, of spheres whatever the run's shape
    /// ([`crate::instruments::Instrument::probe_bed`]).
    pub(crate) fn dense_bed(&self, s: &Specimen) -> crate::Result<Simulation> {
        let mut m = self.build(s, true)?;
        let d = s.particles.particle_diameter_m;
        let (r, l) = (0.5e-3 * self.drum_diameter_mm, 1e-3 * self.drum_length_mm);
        let region = Aabb::new([-r, -0.5 * l, -r], [r, 0.5 * l, r]);
        let clear = (r - 0.6 * d).powi(2);
        let bed = crate::instruments::probe_lattice(m.target, d, region, |p| {
            p[0] * p[0] + p[2] * p[2] <= clear
        });
        feedtwin_hoppers::bed::place(&mut m.sim, &bed, s.powder.density_kg_m3, 0)?;
        m.sim.check_time_step()?;
        Ok(m.sim)
    }
}
