//! The blade rheometer (FT4-like): a twisted two-bladed blade moved down through a settled bed
//! on a helix, its torque T and axial force F recorded against the blade's height h, and the
//! flow energy E = ∫ (T / (R tan α) + F) dh over the traverse (Freeman 2007, Powder Technol.
//! 174, 25–33), the work the drive does on the powder: with ω = U/R and |v| = U tan|α| the
//! torque's work T dθ is T ω / |v| dh = T / (R tan|α|) dh.
//!
//! The procedure: the vessel (`feedtwin_hoppers::rheometer`, 25 mm or 50 mm, with the FT4's
//! 23.5 mm or 48 mm blade) is filled with the particle count that makes the stated bed height
//! at the loose packing fraction of the particle shape (seeded placement), and settled until
//! the mean kinetic energy per particle is below `settle_ke_ratio` × m g d; a cohesive
//! specimen is poured and settled without cohesion, re-made at rest in the cohesive engine and
//! settled again, since particles that stick on first contact jam the fill. The FT4 then
//! splits the vessel to level the bed; this instrument does not, and starts the traverse
//! with the blade's lower edge `start_clearance_mm` above the highest particle. With
//! `conditioning = true` the blade first makes one conditioning pass: down to the test's end
//! height and back up, on a +5° helix (turning the other way, so the twisted blade slices
//! rather than pushes). The test traverse then runs at `helix_angle_deg` (−5°) and
//! `tip_speed_mm_s` (100 mm/s) down to `end_height_mm` above the floor.
//!
//! T is the torque the powder puts on the blade against its rotation, F the axial force
//! against its motion (both positive when they resist), h the height of the blade's lower
//! edge above the floor. Records: `rheometer.csv` (h, T, F and the running energy, averaged
//! over each `record_mm` of travel), written atomically when the run ends.

use super::bytes::{Bytes, Reader};
use super::{Instrument, Observables, RunCost, Specimen};
use crate::study::checks::{Ctx, KeyTable};
use feedtwin_core::{BodyHandle, Factory, Motion, Simulation, SimulationBuilder};
use feedtwin_geometry::region;
use feedtwin_hoppers::rheometer as machine;
use record::Record;
use std::path::Path;

mod cost;
mod record;

/// The number keys of `[rheometer]`, with their allowed ranges and units.
pub const KEYS: &KeyTable = &[
    ("vessel_diameter_mm", 25.0, 50.0, "mm (25 or 50)"),
    ("bed_height_mm", 5.0, 100.0, "mm"),
    ("end_height_mm", 0.5, 90.0, "mm"),
    ("start_clearance_mm", 0.0, 20.0, "mm"),
    ("tip_speed_mm_s", 10.0, 1000.0, "mm/s"),
    ("helix_angle_deg", -30.0, -1.0, "deg"),
    ("settle_ke_ratio", 1e-8, 1e-1, ""),
    ("settle_max_s", 0.01, 20.0, "s"),
    ("record_mm", 0.05, 5.0, "mm"),
];

/// The conditioning pass's helix angle (deg): the FT4's +5° slicing traverse.
pub const CONDITIONING_HELIX_DEG: f64 = 5.0;

/// A blade rheometer test at fixed conditions.
#[derive(Debug, Clone, PartialEq)]
pub struct RheometerTest {
    /// Vessel inner diameter (mm): 25 (23.5 mm blade) or 50 (48 mm blade).
    pub vessel_diameter_mm: f64,
    /// Bed height the fill aims at (mm), from the count at loose packing.
    pub bed_height_mm: f64,
    /// Height of the blade's lower edge above the floor where the test traverse ends (mm).
    pub end_height_mm: f64,
    /// Gap between the highest particle and the blade's lower edge at the start (mm).
    pub start_clearance_mm: f64,
    /// Blade tip speed around the axis (mm/s).
    pub tip_speed_mm_s: f64,
    /// Helix angle of the test traverse (deg, negative downwards).
    pub helix_angle_deg: f64,
    /// One conditioning pass before the test.
    pub conditioning: bool,
    /// Settled when the mean kinetic energy per particle is below this times m g d.
    pub settle_ke_ratio: f64,
    /// Longest settle (s); a bed still moving then is refused.
    pub settle_max_s: f64,
    /// Travel per record row (mm).
    pub record_mm: f64,
}

impl Default for RheometerTest {
    /// The FT4's 25 mm vessel test: −5°, 100 mm/s, a 30 mm bed, down to 5 mm above the floor.
    fn default() -> Self {
        Self {
            vessel_diameter_mm: 25.0,
            bed_height_mm: 30.0,
            end_height_mm: 5.0,
            start_clearance_mm: 2.0,
            tip_speed_mm_s: 100.0,
            helix_angle_deg: -5.0,
            conditioning: false,
            settle_ke_ratio: 1e-4,
            settle_max_s: 2.0,
            record_mm: 0.5,
        }
    }
}

/// The test of `[table]` with keys `keys`: defaults for keys not given; each number within its
/// range, `conditioning` a boolean, the vessel 25 or 50 mm, the end below the bed.
pub fn parse(ctx: &Ctx, table: &str, keys: &toml::Table) -> crate::Result<RheometerTest> {
    let mut t = RheometerTest::default();
    for (k, v) in keys {
        if k == "conditioning" {
            t.conditioning = v.as_bool().ok_or_else(|| {
                ctx.err(
                    table,
                    k,
                    format!(
                        "[{table}] conditioning must be true or false, found {}",
                        v.type_str()
                    ),
                )
            })?;
            continue;
        }
        let x = ctx.keyed_number(table, k, v, KEYS, "conditioning")?;
        match k.as_str() {
            "vessel_diameter_mm" => t.vessel_diameter_mm = x,
            "bed_height_mm" => t.bed_height_mm = x,
            "end_height_mm" => t.end_height_mm = x,
            "start_clearance_mm" => t.start_clearance_mm = x,
            "tip_speed_mm_s" => t.tip_speed_mm_s = x,
            "helix_angle_deg" => t.helix_angle_deg = x,
            "settle_ke_ratio" => t.settle_ke_ratio = x,
            "settle_max_s" => t.settle_max_s = x,
            "record_mm" => t.record_mm = x,
            _ => unreachable!("KEYS lists every number key"),
        }
    }
    if t.vessel_diameter_mm != 25.0 && t.vessel_diameter_mm != 50.0 {
        return Err(ctx.err(
            table,
            "vessel_diameter_mm",
            format!(
                "[{table}] vessel_diameter_mm = {} is not an FT4 vessel (allowed: 25 or 50 mm)",
                t.vessel_diameter_mm
            ),
        ));
    }
    if t.end_height_mm >= t.bed_height_mm {
        return Err(ctx.err(
            table,
            "end_height_mm",
            format!(
                "[{table}] end_height_mm = {} must be below bed_height_mm = {}",
                t.end_height_mm, t.bed_height_mm
            ),
        ));
    }
    Ok(t)
}

/// The solid fraction of a bed of particles of volume `particle_volume` (m³) with centre
/// heights `z` (m) above the floor of a vessel of radius `vessel_radius` (m): their volume over
/// the vessel's up to twice their mean centre height, the height of a uniform bed with that
/// mean. Every particle counts, so it scatters far less than the bed's top, which is one
/// particle. 0 for no particles.
pub fn solid_fraction(z: &[f64], particle_volume: f64, vessel_radius: f64) -> f64 {
    if z.is_empty() {
        return 0.0;
    }
    let mean = z.iter().sum::<f64>() / z.len() as f64;
    z.len() as f64 * particle_volume
        / (std::f64::consts::PI * vessel_radius * vessel_radius * 2.0 * mean)
}

/// The flow energy (J) of a traverse sampled at blade heights `h` (m) with torques `t` (N·m)
/// and axial forces `f` (N), blade tip radius `r` (m) and helix angle `alpha_deg`: the
/// trapezoidal rule for ∫ (T / (R tan|α|) + F) |dh| over the samples in their order (exact for
/// a signal linear in h, second order otherwise).
pub fn flow_energy(h: &[f64], t: &[f64], f: &[f64], r: f64, alpha_deg: f64) -> f64 {
    let k = 1.0 / (r * alpha_deg.to_radians().tan().abs());
    let g = |i: usize| t[i] * k + f[i];
    (1..h.len())
        .map(|i| 0.5 * (g(i - 1) + g(i)) * (h[i] - h[i - 1]).abs())
        .sum()
}

/// The blade's torque against its rotation and axial force against its motion now (N·m, N).
fn resisting(sim: &Simulation, blade: BodyHandle) -> (f64, f64) {
    let (force, torque) = sim.body_load(blade);
    let Motion::Helical {
        omega, axial_speed, ..
    } = sim.bodies()[blade.0 as usize].motion
    else {
        return (0.0, 0.0);
    };
    (
        -torque[2] * omega.signum(),
        -force[2] * axial_speed.signum(),
    )
}

/// The engine with the vessel and blade, the blade's handle, its tip radius and the blade's
/// lower edge height in its built pose (m).
struct Rig {
    sim: Simulation,
    blade: BodyHandle,
    tip_radius: f64,
    edge0: f64,
    particles: usize,
    /// The factory region of the machine (the fill is placed in a box inside it).
    fill_box: feedtwin_core::Aabb,
    /// Height of the vessel's rim (m).
    rim: f64,
    /// Particles the blade threw out over the rim (removed).
    spilled: usize,
}

impl RheometerTest {
    fn dims(&self) -> crate::Result<feedtwin_geometry::Dimensions> {
        let mut d = feedtwin_hoppers::dimensions(machine::NAME)?;
        let blade = if self.vessel_diameter_mm == 25.0 {
            23.5
        } else {
            48.0
        };
        let h = (2.5 * self.bed_height_mm).max(self.bed_height_mm + 15.0);
        d.set("vessel_diameter_mm", self.vessel_diameter_mm)?;
        d.set("blade_diameter_mm", blade)?;
        d.set("vessel_height_mm", h)?;
        d.set("blade_height_mm", 0.25 * blade)?;
        Ok(d)
    }

    /// The engine with the vessel and the blade in its built pose and no particles; without
    /// `cohesion` every surface energy of the specimen's table is zero.
    fn engine(&self, sp: &Specimen, cohesion: bool) -> crate::Result<Rig> {
        let f = &sp.particles;
        let asm = feedtwin_hoppers::build(machine::NAME, &self.dims()?)?;
        let mut table = sp.powder.table(f)?;
        if !cohesion {
            super::without_cohesion(&mut table)?;
        }
        let law = sp.powder.law(&table, f)?;
        let r = 0.5 * f.particle_diameter_m;
        let mut sim = SimulationBuilder::new(table, law, asm.domain, f.dt_s)
            .skin(0.4 * r)
            .threads(sp.threads.max(1))
            .build()?;
        let mut blade = None;
        let mut edge0 = 0.0;
        for part in &asm.parts {
            if part.name == "blade" {
                edge0 = part.origin[2] - 0.5e-3 * asm.dims.get("blade_height_mm");
                let b = feedtwin_core::Body::new(&part.name, part.shape.clone(), 1).with_motion(
                    Motion::Helical {
                        origin: part.origin,
                        axis: part.axis,
                        omega: 0.0,
                        axial_speed: 0.0,
                    },
                );
                blade = Some(sim.add_body(b)?);
            } else {
                sim.add_body(part.body(1, 0.0))?;
            }
        }
        let blade =
            blade.ok_or_else(|| crate::Error::Conditions("the rheometer has no blade".into()))?;
        Ok(Rig {
            sim,
            blade,
            tip_radius: 0.5e-3 * asm.dims.get("blade_diameter_mm"),
            edge0,
            particles: 0,
            rim: 1e-3 * asm.dims.get("vessel_height_mm"),
            spilled: 0,
            fill_box: asm
                .region(region::FACTORY)
                .ok_or_else(|| {
                    crate::Error::Conditions("the rheometer has no factory region".into())
                })?
                .aabb,
        })
    }

    /// The bed's particle count: the vessel's cross-section times the bed's height at the
    /// particles' loose solid fraction, refused outside 1 to `max_particles`.
    fn bed_count(&self, f: &crate::feeder::Fidelity) -> crate::Result<usize> {
        let rv = 0.5e-3 * self.vessel_diameter_mm;
        let bed = 1e-3 * self.bed_height_mm;
        let n = (std::f64::consts::PI * rv * rv * bed * f.solid_fraction() / f.particle_volume_m3())
            .round() as usize;
        if n == 0 || n > f.max_particles {
            return Err(crate::Error::Conditions(format!(
                "a {} mm bed in the {} mm vessel takes {n} particles of {} mm; allowed 1 to \
                 max_particles = {}",
                self.bed_height_mm,
                self.vessel_diameter_mm,
                f.particle_diameter_m * 1e3,
                f.max_particles
            )));
        }
        Ok(n)
    }

    /// The box the pour places particles of radius `r` in, inside the machine's factory
    /// region `fill_box`: from the floor up to well below the rim, so that particles dropped
    /// from rest do not bounce out, and inside the vessel with the radius to spare at its
    /// corners.
    fn pour_box(&self, fill_box: feedtwin_core::Aabb, r: f64) -> feedtwin_core::Aabb {
        let rv = 0.5e-3 * self.vessel_diameter_mm;
        let half = (rv - 1.05 * r) / std::f64::consts::SQRT_2;
        feedtwin_core::Aabb::new([-half, -half, r], [half, half, 0.7 * fill_box.max[2]])
    }

    /// The pour's placement of particles of `sp` in the rig.
    fn pour_factory(&self, rig: &mut Rig, sp: &Specimen) -> Factory {
        let f = &sp.particles;
        let r = 0.5 * f.particle_diameter_m;
        let template = f.particle_template(&mut rig.sim, sp.powder.density_kg_m3);
        let mut factory = Factory::new(self.pour_box(rig.fill_box, r), template, 0, sp.seed);
        factory.gap = POUR_GAP * r;
        factory
    }

    /// Fills the rig's vessel with the bed's particle count, placed at random by the seed and
    /// dropped from rest.
    fn fill(&self, rig: &mut Rig, sp: &Specimen) -> crate::Result<()> {
        let f = &sp.particles;
        let n = self.bed_count(f)?;
        let mut factory = self.pour_factory(rig, sp);
        let sim = &mut rig.sim;
        sim.check_time_step()?;
        let chunk = (POUR_ROUND_S / f.dt_s).ceil() as u64;
        let (mut made, mut stalls) = (0, 0);
        while made < n {
            let got = factory.insert(sim, n - made, |_| 0)?;
            made += got;
            stalls = if got == 0 { stalls + 1 } else { 0 };
            if stalls > 200 {
                return Err(crate::Error::Conditions(format!(
                    "the vessel took {made} of {n} particles; lower bed_height_mm"
                )));
            }
            sim.check_time_step()?;
            sim.run(chunk)?;
        }
        rig.particles = n;
        Ok(())
    }

    /// Settles the bed on the kinetic-energy criterion.
    fn settle(&self, rig: &mut Rig, sp: &Specimen) -> crate::Result<()> {
        let f = &sp.particles;
        let m = f.particle_volume_m3() * sp.powder.density_kg_m3;
        let limit = self.settle_ke_ratio * m * 9.81 * f.particle_diameter_m;
        let chunk = (0.005 / f.dt_s).ceil() as u64;
        let max = (self.settle_max_s / f.dt_s).ceil() as u64;
        let mut done = 0;
        loop {
            rig.sim.run(chunk)?;
            done += chunk;
            let per = rig.sim.kinetic_energy() / rig.particles as f64;
            if per < limit {
                return Ok(());
            }
            if done >= max {
                return Err(crate::Error::Conditions(format!(
                    "the bed still moves after settle_max_s = {} s (kinetic energy {per:.3e} J \
                     per particle, criterion {limit:.3e} J); raise settle_max_s or settle_ke_ratio",
                    self.settle_max_s
                )));
            }
        }
    }

    /// The height of the highest particle's top above the floor (m).
    fn bed_top(sim: &Simulation) -> f64 {
        let p = sim.particles();
        (0..p.len())
            .filter(|&i| p.alive[i] != 0)
            .map(|i| p.x[i][2] + p.radius[i])
            .fold(0.0, f64::max)
    }

    /// The settled bed's solid fraction ([`solid_fraction`]) of the particles alive in `sim`.
    fn bed_solid_fraction(sim: &Simulation, particle_volume: f64, vessel_radius: f64) -> f64 {
        let p = sim.particles();
        let z: Vec<f64> = (0..p.len())
            .filter(|&i| p.alive[i] != 0)
            .map(|i| p.x[i][2])
            .collect();
        solid_fraction(&z, particle_volume, vessel_radius)
    }

    /// The blade's lower edge height now (m).
    fn edge(rig: &Rig) -> f64 {
        rig.edge0 + rig.sim.bodies()[rig.blade.0 as usize].shift
    }

    /// The blade's turning speed (rad/s), axial speed (m/s) and step count of a traverse at
    /// helix angle `alpha_deg` (its sign: turning sense relative to the blade's twist) from its
    /// edge height now to `to` (m).
    fn path(&self, rig: &Rig, alpha_deg: f64, to: f64) -> (f64, f64, u64) {
        let u = 1e-3 * self.tip_speed_mm_s;
        let (w, v) = machine::blade_path(rig.tip_radius, u, alpha_deg.abs());
        let down = to < Self::edge(rig);
        // The blade's helicoids rise with +φ, so a path that rises with +φ (a positive helix
        // angle: down turning backwards, or up turning forwards) slices along them, and a
        // negative one (down turning forwards) pushes the powder ahead of them.
        let omega = if (alpha_deg < 0.0) == down { w } else { -w };
        let axial = if down { -v } else { v };
        let steps = ((to - Self::edge(rig)).abs() / (v * rig.sim.dt())).round() as u64;
        (omega, axial, steps)
    }

    /// Moves the blade at helix angle `alpha_deg` from its edge height now to `to` (m).
    fn traverse(&self, rig: &mut Rig, alpha_deg: f64, to: f64) -> crate::Result<()> {
        let (omega, axial, steps) = self.path(rig, alpha_deg, to);
        rig.sim.set_helical_speed(rig.blade, omega, axial);
        for k in 0..steps {
            rig.sim.step()?;
            if k % 10 == 9 {
                Self::spill(rig);
            }
        }
        rig.sim.set_helical_speed(rig.blade, 0.0, 0.0);
        Ok(())
    }

    /// Removes the particles the blade threw a diameter above the rim: they have left the
    /// vessel, as they would spill from an FT4's, and are removed before they can leave the
    /// engine's domain.
    fn spill(rig: &mut Rig) {
        let out_at = rig.rim
            + 2.0
                * rig
                    .sim
                    .particles()
                    .radius
                    .iter()
                    .fold(0.0, |a: f64, &r| a.max(r));
        rig.spilled += rig.sim.remove_where(|x| x[2] > out_at);
    }

    /// Places the blade (not in contact, above the bed) with its lower edge at `at` (m).
    fn place(rig: &mut Rig, at: f64) {
        let shift = at - rig.edge0;
        rig.sim.body_mut(rig.blade).shift = shift;
        rig.sim.set_helical_speed(rig.blade, 0.0, 0.0);
    }
}

impl Instrument for RheometerTest {
    fn kind(&self) -> &'static str {
        "rheometer"
    }

    fn observable_names(&self) -> Vec<String> {
        [
            "flow_energy_mj",
            "mean_torque_nm",
            "mean_axial_force_n",
            "bed_top_mm",
            "bed_solid_fraction",
            "spilled_particles",
        ]
        .map(String::from)
        .to_vec()
    }

    fn cost(&self, sp: &Specimen) -> crate::Result<RunCost> {
        self.run_cost(sp)
    }

    fn probe_bed(&self, sp: &Specimen) -> crate::Result<Simulation> {
        self.dense_bed(sp)
    }

    fn measure(
        &self,
        specimen: &Specimen,
        out: &Path,
        progress: &mut dyn FnMut(f64),
    ) -> crate::Result<Observables> {
        std::fs::create_dir_all(out).map_err(|source| crate::Error::Io {
            path: out.to_path_buf(),
            message: source.to_string(),
        })?;
        let ckpt = out.join(CHECKPOINT);
        let key = specimen.run_key(self);
        let (mut rig, mut at) = match self.resume(specimen, &ckpt, &key) {
            Some(resumed) => resumed,
            None => self.prepare(specimen, progress)?,
        };
        progress(0.5);
        let (omega, axial, _) = self.path(&rig, self.helix_angle_deg, at.end_m);
        let steps = at.steps;
        // A checkpoint every millimetre of travel (and one before the first step).
        let every = ((1e-3 / axial.abs()) / rig.sim.dt()).round().max(1.0) as u64;
        if at.steps_done == 0 {
            // Setting the blade's speed re-bases its helix and forces a neighbour rebuild: it
            // is done once, before the first checkpoint, and a resumed run takes the motion
            // from its checkpoint, so that it continues bit for bit.
            rig.sim.set_helical_speed(rig.blade, omega, axial);
            write_checkpoint(&ckpt, &key, &rig, &at)?;
        }
        while at.steps_done < steps {
            rig.sim.step()?;
            at.steps_done += 1;
            if at.steps_done % 10 == 0 {
                Self::spill(&mut rig);
            }
            let (tk, fk) = resisting(&rig.sim, rig.blade);
            at.record.push(Self::edge(&rig), tk, fk);
            if at.steps_done % every == 0 && at.steps_done < steps {
                write_checkpoint(&ckpt, &key, &rig, &at)?;
                progress(0.5 + 0.45 * at.steps_done as f64 / steps as f64);
            }
        }
        rig.sim.set_helical_speed(rig.blade, 0.0, 0.0);
        progress(0.95);
        let csv = at.record.finish();
        feedtwin_core::io::atomic::write_atomic(&out.join("rheometer.csv"), csv.as_bytes())?;
        let (mean_t, mean_f) = at.record.means();
        let obs = Observables::from([
            ("flow_energy_mj".into(), at.record.energy() * 1e3),
            ("mean_torque_nm".into(), mean_t),
            ("mean_axial_force_n".into(), mean_f),
            ("bed_top_mm".into(), at.top_m * 1e3),
            ("bed_solid_fraction".into(), at.solid_fraction),
            ("spilled_particles".into(), rig.spilled as f64),
        ]);
        // The run's observables are complete: its checkpoint is no longer needed.
        let _ = std::fs::remove_file(&ckpt);
        progress(1.0);
        Ok(obs)
    }
}

/// A run's checkpoint in its output directory: the traverse state and the engine's.
const CHECKPOINT: &str = "checkpoint.bin";

/// Simulated time between the pour's placement rounds (s).
const POUR_ROUND_S: f64 = 0.01;
/// The pour's gap between placed particles' surfaces, in radii.
const POUR_GAP: f64 = 0.05;

/// Where a run stands in its test traverse.
#[derive(Debug)]
struct Progress {
    /// The highest particle's top when the traverse started (m).
    top_m: f64,
    /// The height of the blade's lower edge where the traverse ends (m).
    end_m: f64,
    /// The settled bed's solid fraction ([`solid_fraction`]).
    solid_fraction: f64,
    /// Steps of the whole traverse, and those done.
    steps: u64,
    steps_done: u64,
    /// The record so far.
    record: Record,
}

/// Writes the checkpoint atomically, in one file so that a traverse state never goes with
/// another state's engine: the run's key, the particle count and the traverse state as
/// little-endian bits, then the engine's checkpoint.
fn write_checkpoint(path: &Path, key: &str, rig: &Rig, at: &Progress) -> crate::Result<()> {
    let mut w = Bytes::default();
    w.str(key);
    w.u64(rig.particles as u64);
    w.u64(rig.spilled as u64);
    w.f64(at.top_m);
    w.f64(at.end_m);
    w.f64(at.solid_fraction);
    w.u64(at.steps);
    w.u64(at.steps_done);
    at.record.write(&mut w);
    w.0.extend_from_slice(&rig.sim.checkpoint_bytes());
    Ok(feedtwin_core::io::atomic::write_atomic(path, &w.0)?)
}

impl RheometerTest {
    /// The rig and traverse state of a checkpoint made by this test on this specimen, or
    /// `None` (no checkpoint, another run's, or one the engine refuses): the run starts over.
    fn resume(&self, sp: &Specimen, path: &Path, key: &str) -> Option<(Rig, Progress)> {
        let bytes = std::fs::read(path).ok()?;
        let mut r = Reader::new(&bytes);
        if r.str()? != key {
            return None;
        }
        let particles = usize::try_from(r.u64()?).ok()?;
        let spilled = usize::try_from(r.u64()?).ok()?;
        let at = Progress {
            top_m: r.f64()?,
            end_m: r.f64()?,
            solid_fraction: r.f64()?,
            steps: r.u64()?,
            steps_done: r.u64()?,
            record: Record::read(&mut r)?,
        };
        let mut rig = self.engine(sp, true).ok()?;
        // The particle templates are registered as the fill registers them.
        let _ = sp
            .particles
            .particle_template(&mut rig.sim, sp.powder.density_kg_m3);
        rig.sim.restore_bytes(&bytes[r.at..]).ok()?;
        rig.particles = particles;
        rig.spilled = spilled;
        Some((rig, at))
    }

    /// Fills and settles the bed, runs the conditioning pass if asked, and places the blade
    /// above the bed: the state the test traverse starts from.
    fn prepare(
        &self,
        specimen: &Specimen,
        progress: &mut dyn FnMut(f64),
    ) -> crate::Result<(Rig, Progress)> {
        let mut rig = self.engine(specimen, true)?;
        if super::is_cohesive(rig.sim.materials()) {
            // Particles that stick on first contact jam the fill box and build a loose
            // deposit: the bed is poured and settled without cohesion, then re-made at rest in
            // the cohesive engine (as in the drum), where it settles again.
            let mut prep = self.engine(specimen, false)?;
            self.fill(&mut prep, specimen)?;
            self.settle(&mut prep, specimen)?;
            super::drum_run::transfer(&prep.sim, &mut rig.sim)?;
            rig.particles = prep.particles;
            rig.sim.check_time_step()?;
        } else {
            self.fill(&mut rig, specimen)?;
        }
        progress(0.2);
        self.settle(&mut rig, specimen)?;
        progress(0.3);
        let end = 1e-3 * self.end_height_mm;
        let clear = 1e-3 * self.start_clearance_mm;
        if self.conditioning {
            let at = Self::bed_top(&rig.sim) + clear;
            Self::place(&mut rig, at);
            let top = Self::edge(&rig);
            self.traverse(&mut rig, CONDITIONING_HELIX_DEG, end)?;
            self.traverse(&mut rig, CONDITIONING_HELIX_DEG, top)?;
            self.settle(&mut rig, specimen)?;
        }
        let top = Self::bed_top(&rig.sim);
        let phi = Self::bed_solid_fraction(
            &rig.sim,
            specimen.particles.particle_volume_m3(),
            0.5e-3 * self.vessel_diameter_mm,
        );
        Self::place(&mut rig, top + clear);
        if Self::edge(&rig) <= end {
            return Err(crate::Error::Conditions(format!(
                "the bed's top ({:.2} mm) is below end_height_mm = {}",
                top * 1e3,
                self.end_height_mm
            )));
        }
        let mut record = Record::new(rig.tip_radius, self.helix_angle_deg, self.record_mm);
        let (t0, f0) = resisting(&rig.sim, rig.blade);
        record.push(Self::edge(&rig), t0, f0);
        let (_, _, steps) = self.path(&rig, self.helix_angle_deg, end);
        Ok((
            rig,
            Progress {
                top_m: top,
                end_m: end,
                solid_fraction: phi,
                steps,
                steps_done: 0,
                record,
            },
        ))
    }
}

#[cfg(test)]
mod tests;
