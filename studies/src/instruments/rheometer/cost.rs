//! What a rheometer run costs before it runs, and the bed a plan's probe times
//! (`studies plan`, [`crate::instruments::plan`]).

use super::{CONDITIONING_HELIX_DEG, POUR_GAP, POUR_ROUND_S, RheometerTest, machine};
use crate::instruments::{RunCost, Specimen, Stage};
use feedtwin_core::Simulation;
use feedtwin_geometry::region;

impl RheometerTest {
    /// What a run on `sp` costs ([`crate::instruments::Instrument::cost`]).
    pub(super) fn run_cost(&self, sp: &Specimen) -> crate::Result<RunCost> {
        let f = &sp.particles;
        let n = self.bed_count(f)?;
        let asm = feedtwin_hoppers::build(machine::NAME, &self.dims()?)?;
        let fill_box = asm
            .region(region::FACTORY)
            .ok_or_else(|| crate::Error::Conditions("the rheometer has no factory region".into()))?
            .aabb;
        let r = 0.5 * f.particle_diameter_m;
        let b = self.pour_box(fill_box, r);
        let rounds =
            crate::instruments::pour_s(n, 2.0 * r, POUR_GAP * r, b, POUR_ROUND_S) / POUR_ROUND_S;
        let pour = rounds.round() as u64 * (POUR_ROUND_S / f.dt_s).ceil() as u64;
        let settle = (self.settle_max_s / f.dt_s).ceil() as u64;
        let cohesive = crate::instruments::is_cohesive(&sp.powder.table(f)?);
        let mut stages = Vec::new();
        if cohesive {
            stages.push(Stage::new("pour, without cohesion", pour, false));
            stages.push(Stage::new("settle, without cohesion", settle, true));
        } else {
            stages.push(Stage::new("pour", pour, false));
        }
        stages.push(Stage::new("settle", settle, true));
        // The blade starts its clearance above the bed's top, which the pour's count puts at
        // the bed's height.
        let tip = 0.5e-3 * asm.dims.get("blade_diameter_mm");
        let depth = 1e-3 * (self.bed_height_mm + self.start_clearance_mm - self.end_height_mm);
        let travel = |alpha: f64| {
            let (_, v) = machine::blade_path(tip, 1e-3 * self.tip_speed_mm_s, alpha.abs());
            (depth / (v * f.dt_s)).round() as u64
        };
        if self.conditioning {
            let there_and_back = 2 * travel(CONDITIONING_HELIX_DEG);
            stages.push(Stage::new("conditioning", there_and_back, false));
            stages.push(Stage::new("settle after conditioning", settle, true));
        }
        stages.push(Stage::new(
            "test traverse",
            travel(self.helix_angle_deg),
            false,
        ));
        Ok(RunCost {
            spheres: n,
            dt_s: f.dt_s,
            stages,
        })
    }

    /// The rig with the bed on the probe's lattice ([`crate::instruments::Instrument::probe_bed`]).
    pub(super) fn dense_bed(&self, sp: &Specimen) -> crate::Result<Simulation> {
        let f = &sp.particles;
        let n = self.bed_count(f)?;
        let mut rig = self.engine(sp, true)?;
        let d = f.particle_diameter_m;
        let bed =
            crate::instruments::probe_lattice(n, d, self.pour_box(rig.fill_box, 0.5 * d), |_| true);
        feedtwin_hoppers::bed::place(&mut rig.sim, &bed, sp.powder.density_kg_m3, 0)?;
        rig.sim.check_time_step()?;
        Ok(rig.sim)
    }
}
