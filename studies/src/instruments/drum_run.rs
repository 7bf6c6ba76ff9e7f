//! The drum's procedure (module docs of [`super::drum`]): the engine with the drum's walls
//! and the side walls' material, the fill at seeded random positions, the settling (a
//! cohesive powder poured without cohesion and re-made at rest in the cohesive engine), and
//! the rotation at each speed with one frame every `frame_interval_s`: each frame's solid
//! fraction, interface, fitted line and bed motion ([`super::drum_surface`],
//! [`super::drum_regime`]).

use super::Specimen;
use super::bytes::{Bytes, Reader};
use super::drum::DrumTest;
use super::drum_records::mkdir;
use super::drum_regime::{self, FrameMotion, Moving, Regime, RegimeStats};
use super::drum_surface::{self, Interface, Line, Projected};
use crate::feeder::ParticleShape;
use feedtwin_contact_sdk::{Interaction, MaterialTable, Species};
use feedtwin_core::{Aabb, BodyHandle, Factory, ParticleTemplate, Simulation, SimulationBuilder};
use feedtwin_geometry::Assembly;
use std::path::Path;

/// The engine of a drum test: the simulation, the drum's bodies, the particle count to fill.
pub(crate) struct DrumSim {
    /// The engine, walls added, no particle yet.
    pub sim: Simulation,
    /// The shell and side walls.
    pub bodies: Vec<BodyHandle>,
    /// The machine.
    pub asm: Assembly,
    /// Particles (clumps or spheres) of the fill.
    pub target: usize,
    /// What the fill inserts.
    pub template: ParticleTemplate,
}

impl DrumTest {
    /// The material table: the specimen's (powder 0, wall 1), with a side-wall species 2 when
    /// a `side_wall_*` key is given.
    fn table(&self, s: &Specimen, cohesion: bool) -> crate::Result<MaterialTable> {
        let mut t = self.cohesive_table(s)?;
        if !cohesion {
            super::without_cohesion(&mut t)?;
        }
        Ok(t)
    }

    fn cohesive_table(&self, s: &Specimen) -> crate::Result<MaterialTable> {
        let base = s.powder.table(&s.particles)?;
        if self.side_wall.is_default() {
            return Ok(base);
        }
        let sw = &self.side_wall;
        let pw = *base.interaction(0, 1);
        let side = Interaction {
            restitution: sw.restitution.unwrap_or(pw.restitution),
            sliding_friction: sw.sliding_friction.unwrap_or(pw.sliding_friction),
            rolling_friction: sw.rolling_friction.unwrap_or(pw.rolling_friction),
            surface_energy: sw
                .surface_energy_j_m2
                .map_or(pw.surface_energy, |g| g * s.particles.cohesion_scale()),
            ..pw
        };
        let sp = base.species();
        let glass = Species {
            name: "side_wall".into(),
            ..sp[1].clone()
        };
        let pp = *base.interaction(0, 0);
        MaterialTable::new(
            vec![sp[0].clone(), sp[1].clone(), glass],
            vec![pp, pw, side, pw, pw, pw, side, pw, pw],
        )
        .map_err(|e| crate::Error::Conditions(e.to_string()))
    }

    /// The engine with the drum's walls, before any particle; without `cohesion` every
    /// surface energy of the table is zero (the bed is prepared so).
    pub(crate) fn build(&self, s: &Specimen, cohesion: bool) -> crate::Result<DrumSim> {
        let f = &s.particles;
        let d = f.particle_diameter_m;
        let asm = self.machine()?;
        let (r, l) = (0.5e-3 * self.drum_diameter_mm, 1e-3 * self.drum_length_mm);
        let extent = match f.shape {
            ParticleShape::Sphere => d,
            ParticleShape::Bisphere { spacing } => d * (1.0 + spacing),
        };
        if l < 2.0 * extent || 2.0 * r < 10.0 * extent {
            return Err(crate::Error::Conditions(format!(
                "particles of {:.2} mm need a drum at least 10 particles across and 2 wide; \
                 this one is {} × {} mm",
                extent * 1e3,
                self.drum_diameter_mm,
                self.drum_length_mm
            )));
        }
        let table = self.table(s, cohesion)?;
        let custom_side = table.len() > 2;
        let law = s
            .powder
            .law(&table, f)
            .map_err(|e| crate::Error::Conditions(format!("law `{}`: {e}", s.powder.law)))?;
        let mut sim = SimulationBuilder::new(table, law, asm.domain, f.dt_s)
            .skin(0.2 * d)
            .threads(s.threads.max(1))
            .build()?;
        let mut bodies = Vec::new();
        for part in &asm.parts {
            let side = part.name != feedtwin_hoppers::DRUM_SHELL;
            let species = if side && custom_side { 2 } else { 1 };
            bodies.push(sim.add_body(part.body(species, 0.0))?);
        }
        let rho = s.powder.density_kg_m3;
        let template = f.particle_template(&mut sim, rho);
        let target = (self.fill_fraction * asm.full_volume_m3 * f.solid_fraction()
            / f.particle_volume_m3())
        .round() as usize;
        let spheres = match f.shape {
            ParticleShape::Sphere => target,
            ParticleShape::Bisphere { .. } => 2 * target,
        };
        if spheres > f.max_particles {
            return Err(crate::Error::Conditions(format!(
                "the fill needs {spheres} spheres, above max_particles = {}",
                f.max_particles
            )));
        }
        sim.reserve(spheres);
        Ok(DrumSim {
            sim,
            bodies,
            asm,
            target,
            template,
        })
    }
}

/// The steps of `t` seconds at time step `dt`, at least one.
fn steps(t: f64, dt: f64) -> u64 {
    ((t / dt).round() as u64).max(1)
}

/// Simulated time of one fill round: inserted particles fall clear of the insertion box.
const FILL_ROUND_S: f64 = 0.02;
/// Fill rounds in a row that insert nothing before the fill is refused.
const MAX_STALLS: u32 = 50;
/// Interval of the settling criterion's checks (s).
const SETTLE_CHECK_S: f64 = 0.01;

/// The pour's box in the drum (radius `r`, width `l`): the largest box centred in the
/// cross-section leaves a margin to the shell for the particles' radius; the side walls bound
/// it along the axis. And the gap between placed particles.
fn pour_box(r: f64, l: f64) -> (Aabb, f64) {
    let h = 0.7 * r;
    (
        Aabb::new([-h, -0.5 * l, -h], [h, 0.5 * l, h]),
        0.02 * l.min(r),
    )
}

/// The pour's placement of the drum's particles, by the seed.
fn pour_factory(m: &DrumSim, seed: u64) -> Factory {
    let (r, l) = (
        0.5e-3 * m.asm.dims.get("drum_diameter_mm"),
        1e-3 * m.asm.dims.get("drum_length_mm"),
    );
    let (region, gap) = pour_box(r, l);
    let mut factory = Factory::new(region, m.template.clone(), 0, seed);
    factory.gap = gap;
    factory
}

/// Fills the drum to its target at seeded random positions, in rounds.
fn fill(m: &mut DrumSim, seed: u64) -> crate::Result<()> {
    let mut factory = pour_factory(m, seed);
    let dt = m.sim.dt();
    m.sim.check_time_step()?;
    let mut inserted = 0;
    let mut stalls = 0;
    while inserted < m.target {
        let got = factory.insert(&mut m.sim, m.target - inserted, |_| 0)?;
        inserted += got;
        stalls = if got == 0 { stalls + 1 } else { 0 };
        if stalls > MAX_STALLS {
            return Err(crate::Error::Conditions(format!(
                "the drum took {inserted} of {} particles; lower fill_fraction",
                m.target
            )));
        }
        m.sim.run(steps(FILL_ROUND_S, dt))?;
    }
    Ok(())
}

/// Runs until the mean kinetic energy per particle is below `limit` J; returns the time
/// taken (s).
fn settle(sim: &mut Simulation, n: usize, limit: f64, max_s: f64) -> crate::Result<f64> {
    let t0 = sim.time();
    let chunk = steps(SETTLE_CHECK_S, sim.dt());
    loop {
        sim.run(chunk)?;
        let ke = sim.kinetic_energy() / n as f64;
        if ke < limit && sim.time() - t0 >= 5.0 * SETTLE_CHECK_S {
            return Ok(sim.time() - t0);
        }
        if sim.time() - t0 > max_s {
            return Err(crate::Error::Conditions(format!(
                "the bed did not settle in settle_max_s = {max_s} s: mean kinetic energy \
                 {ke:.3e} J per particle, the criterion {limit:.3e} J"
            )));
        }
    }
}

/// The particles of `from` (its free spheres and its clumps, in id order) at rest in `to`,
/// whose clump templates are registered in the same order.
pub(crate) fn transfer(from: &Simulation, to: &mut Simulation) -> crate::Result<()> {
    let p = from.particles();
    let mut rows: Vec<usize> = (0..p.len())
        .filter(|&i| p.alive[i] != 0 && p.clump[i] == feedtwin_core::particles::NO_CLUMP)
        .collect();
    rows.sort_by_key(|&i| p.id[i]);
    for i in rows {
        let rho = p.own_mass[i] / (4.0 / 3.0 * std::f64::consts::PI * p.radius[i].powi(3));
        to.add_sphere(&feedtwin_core::SphereSpec::at_rest(
            p.x[i],
            p.radius[i],
            rho,
            p.species[i],
        ))?;
    }
    for c in from.clumps().clumps.iter().filter(|c| !c.removed) {
        let frame = from.clump_template(0).1.frame;
        to.add_clump(0, c.x, c.q * frame, [0.0; 3], [0.0; 3], 0, 0)?;
    }
    Ok(())
}

/// The alive spheres in particle-id order (so every sum over them is taken in the same order
/// on any thread count).
fn alive_by_id(sim: &Simulation) -> Vec<usize> {
    let p = sim.particles();
    let mut rows: Vec<usize> = (0..p.len()).filter(|&i| p.alive[i] != 0).collect();
    rows.sort_by_key(|&i| p.id[i]);
    rows
}

/// The alive spheres of density `rho` projected on the x–z plane, in particle-id order; a
/// sphere's volume is its mass share over the density, which for a clump's sphere leaves out
/// the lens it shares.
pub(crate) fn project(sim: &Simulation, rho: f64) -> Vec<Projected> {
    let p = sim.particles();
    alive_by_id(sim)
        .iter()
        .map(|&i| (p.x[i][0], p.x[i][2], p.own_mass[i] / rho))
        .collect()
}

/// The alive spheres with their velocities and masses in the x–z plane, in particle-id order.
fn moving(sim: &Simulation) -> Vec<Moving> {
    let p = sim.particles();
    alive_by_id(sim)
        .iter()
        .map(|&i| Moving {
            x: p.x[i][0],
            z: p.x[i][2],
            vx: p.v[i][0],
            vz: p.v[i][2],
            mass: p.own_mass[i],
        })
        .collect()
}

/// What one speed's record gives.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedRecord {
    /// The speed (rpm).
    pub rpm: f64,
    /// Frame times (s, from the start of the record).
    pub times: Vec<f64>,
    /// Each frame's interface.
    pub frames: Vec<Interface>,
    /// Each frame's line fitted over the middle of its interface (`None` where there is none).
    pub fits: Vec<Option<Line>>,
    /// Each frame's bed motion.
    pub motions: Vec<FrameMotion>,
}

/// A speed's regime and surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedSummary {
    /// The regime.
    pub regime: Regime,
    /// What it was read from.
    pub stats: RegimeStats,
    /// Mean and sample sd over frames of the fitted surface angle (degrees; frames without a
    /// fit left out), whatever the regime.
    pub angle: (f64, f64),
    /// The mean of the frames' fitted lines, the cohesive index's reference.
    pub mean_line: Option<Line>,
    /// The cohesive index (m) and the probes it averages, whatever the regime.
    pub cohesive_index: Option<(f64, usize)>,
}

impl SpeedRecord {
    /// Each frame's flowing angle (degrees; NaN where none was fitted).
    pub fn angles(&self) -> Vec<f64> {
        self.fits
            .iter()
            .map(|f| f.map_or(f64::NAN, |l| l.angle_deg()))
            .collect()
    }

    /// The regime, the surface angle and the cohesive index, with probes `spacing` (m) apart
    /// inside the radius `reach` (m).
    pub fn summary(&self, spacing: f64, reach: f64) -> SpeedSummary {
        let omega = self.rpm * std::f64::consts::TAU / 60.0;
        let angles = self.angles();
        let (regime, stats) = drum_regime::classify(&self.motions, &self.times, &angles, omega);
        let ok: Vec<f64> = angles.iter().copied().filter(|a| a.is_finite()).collect();
        let lines: Vec<Line> = self.fits.iter().flatten().copied().collect();
        let mean_line = drum_surface::mean_line(&lines);
        let cohesive_index =
            mean_line.and_then(|l| drum_surface::cohesive_index(&self.frames, &l, spacing, reach));
        SpeedSummary {
            regime,
            stats,
            angle: drum_surface::mean_sd(&ok),
            mean_line,
            cohesive_index,
        }
    }
}

/// The end of a drum run.
pub struct RunEnd {
    /// Each speed's record, in the order run.
    pub records: Vec<SpeedRecord>,
    /// Particles (clumps or spheres) in the drum.
    pub particles: usize,
    /// Time spent settling (s), both settlings of a cohesive powder.
    pub settle_s: f64,
    /// Simulated time of the whole run, the cohesionless preparation included (s).
    pub simulated_s: f64,
    /// The engine at the end.
    pub sim: Simulation,
}
/// A run's checkpoint in its output directory: where the run stands and the engine's state.
pub(crate) const CHECKPOINT: &str = "checkpoint.bin";

/// Where a drum run stands once its bed is settled: the speeds done, the one under way and
/// its record so far.
#[derive(Debug, Clone, PartialEq)]
struct Stand {
    /// Time spent settling (s), both settlings of a cohesive powder.
    settle_s: f64,
    /// Simulated time of the cohesionless preparation (s).
    prep_s: f64,
    /// The records of the speeds done.
    records: Vec<SpeedRecord>,
    /// Whether the speed under way (the next after `records`) is set on the drum, and its
    /// steps of transient done.
    started: bool,
    transient_done: u64,
    /// Its record so far, and the engine time at the record's start.
    record: SpeedRecord,
    t0: f64,
}

fn write_line(w: &mut Bytes, l: &Option<Line>) {
    match l {
        None => w.u64(0),
        Some(l) => {
            w.u64(1);
            for x in [l.centre.0, l.centre.1, l.dir.0, l.dir.1] {
                w.f64(x);
            }
        }
    }
}

fn read_line(r: &mut Reader) -> Option<Option<Line>> {
    Some(match r.u64()? {
        0 => None,
        1 => Some(Line {
            centre: (r.f64()?, r.f64()?),
            dir: (r.f64()?, r.f64()?),
        }),
        _ => return None,
    })
}

impl SpeedRecord {
    fn empty(rpm: f64, n: usize) -> Self {
        SpeedRecord {
            rpm,
            times: Vec::with_capacity(n),
            frames: Vec::with_capacity(n),
            fits: Vec::with_capacity(n),
            motions: Vec::with_capacity(n),
        }
    }

    fn write(&self, w: &mut Bytes) {
        w.f64(self.rpm);
        w.u64(self.times.len() as u64);
        for j in 0..self.times.len() {
            w.f64(self.times[j]);
            w.u64(self.frames[j].points.len() as u64);
            for &(x, z) in &self.frames[j].points {
                w.f64(x);
                w.f64(z);
            }
            write_line(w, &self.fits[j]);
            let m = &self.motions[j];
            for x in [m.flowing_share, m.rotation, m.airborne_share] {
                w.f64(x);
            }
        }
    }

    fn read(r: &mut Reader) -> Option<Self> {
        let rpm = r.f64()?;
        let n = r.count(8 * 6)?;
        let mut rec = SpeedRecord::empty(rpm, n);
        for _ in 0..n {
            rec.times.push(r.f64()?);
            let k = r.count(16)?;
            let points = (0..k)
                .map(|_| Some((r.f64()?, r.f64()?)))
                .collect::<Option<Vec<_>>>()?;
            rec.frames.push(Interface { points });
            rec.fits.push(read_line(r)?);
            rec.motions.push(FrameMotion {
                flowing_share: r.f64()?,
                rotation: r.f64()?,
                airborne_share: r.f64()?,
            });
        }
        Some(rec)
    }
}

impl Stand {
    fn write(&self, w: &mut Bytes) {
        w.f64(self.settle_s);
        w.f64(self.prep_s);
        w.u64(self.records.len() as u64);
        for r in &self.records {
            r.write(w);
        }
        w.u64(u64::from(self.started));
        w.u64(self.transient_done);
        self.record.write(w);
        w.f64(self.t0);
    }

    fn read(r: &mut Reader) -> Option<Self> {
        let settle_s = r.f64()?;
        let prep_s = r.f64()?;
        let n = r.count(16)?;
        let records = (0..n)
            .map(|_| SpeedRecord::read(r))
            .collect::<Option<Vec<_>>>()?;
        Some(Stand {
            settle_s,
            prep_s,
            records,
            started: match r.u64()? {
                0 => false,
                1 => true,
                _ => return None,
            },
            transient_done: r.u64()?,
            record: SpeedRecord::read(r)?,
            t0: r.f64()?,
        })
    }
}

/// Writes the checkpoint atomically, in one file so that a run's stand never goes with
/// another state's engine: the run's key, the stand, then the engine's checkpoint.
fn write_checkpoint(path: &Path, key: &str, sim: &Simulation, at: &Stand) -> crate::Result<()> {
    let mut w = Bytes::default();
    w.str(key);
    at.write(&mut w);
    w.0.extend_from_slice(&sim.checkpoint_bytes());
    Ok(feedtwin_core::io::atomic::write_atomic(path, &w.0)?)
}

impl DrumTest {
    /// The key a checkpoint of this test on `s` carries ([`Specimen::run_key`]).
    fn key(&self, s: &Specimen) -> String {
        s.run_key(self)
    }

    /// The engine and stand of a checkpoint made by this test on this specimen, or `None`
    /// (no checkpoint, another run's, or one the engine refuses): the run starts over.
    fn resume(&self, s: &Specimen, path: &Path) -> Option<(DrumSim, Stand)> {
        let bytes = std::fs::read(path).ok()?;
        let mut r = Reader::new(&bytes);
        if r.str()? != self.key(s) {
            return None;
        }
        let at = Stand::read(&mut r)?;
        if at.records.len() >= self.rpm.len() {
            return None;
        }
        let mut m = self.build(s, true).ok()?;
        m.sim.restore_bytes(&bytes[r.at..]).ok()?;
        Some((m, at))
    }

    /// Fills and settles the bed: the state the first speed starts from.
    fn prepare(
        &self,
        s: &Specimen,
        limit: f64,
        progress: &mut dyn FnMut(f64),
    ) -> crate::Result<(DrumSim, Stand)> {
        let mut m = self.build(s, true)?;
        let mut settle_s = 0.0;
        let mut prep_s = 0.0;
        if super::is_cohesive(m.sim.materials()) {
            // Particles that stick on first contact would build a loose deposit that fills
            // the drum: the bed is poured and settled without cohesion, then re-made at rest
            // in the cohesive engine, where it settles again.
            let mut prep = self.build(s, false)?;
            fill(&mut prep, s.seed)?;
            settle_s += settle(&mut prep.sim, prep.target, limit, self.settle_max_s)?;
            transfer(&prep.sim, &mut m.sim)?;
            prep_s = prep.sim.time();
        } else {
            fill(&mut m, s.seed)?;
        }
        progress(0.05);
        m.sim.check_time_step()?;
        settle_s += settle(&mut m.sim, m.target, limit, self.settle_max_s)?;
        let first = self.rpm[0];
        let at = Stand {
            settle_s,
            prep_s,
            records: Vec::new(),
            started: false,
            transient_done: 0,
            record: SpeedRecord::empty(first, 0),
            t0: 0.0,
        };
        Ok((m, at))
    }

    /// The procedure (module docs). Writes a VTK snapshot at each speed's last frame under
    /// `out`, and a checkpoint there after the settling and every `frame_interval_s` of
    /// rotation, from which a stopped run resumes bit for bit; the finished run removes it.
    pub fn run(
        &self,
        s: &Specimen,
        out: &Path,
        progress: &mut dyn FnMut(f64),
    ) -> crate::Result<RunEnd> {
        mkdir(out)?;
        let f = &s.particles;
        let mass = f.particle_volume_m3() * s.powder.density_kg_m3;
        let limit = self.settle_ke * mass * 9.81 * f.particle_diameter_m;
        let ckpt = out.join(CHECKPOINT);
        let key = self.key(s);
        let (mut m, mut at) = match self.resume(s, &ckpt) {
            Some(resumed) => resumed,
            None => {
                let prepared = self.prepare(s, limit, progress)?;
                write_checkpoint(&ckpt, &key, &prepared.0.sim, &prepared.1)?;
                prepared
            }
        };
        progress(0.1);
        let dt = m.sim.dt();
        let rev_s = |rpm: f64| 60.0 / rpm;
        let total: f64 = self
            .rpm
            .iter()
            .map(|&w| (self.transient_rev + self.record_rev) * rev_s(w))
            .sum();
        let grid = self.grid(s);
        let u_star = drum_regime::FLOW_SPEED * (9.81 * f.particle_diameter_m).sqrt();
        let every = steps(self.frame_interval_s, dt);
        for k in at.records.len()..self.rpm.len() {
            let rpm = self.rpm[k];
            let omega = rpm * std::f64::consts::TAU / 60.0;
            let transient = steps(self.transient_rev * rev_s(rpm), dt);
            let n = self.frames_at(rpm);
            let before: f64 = self.rpm[..k]
                .iter()
                .map(|&w| (self.transient_rev + self.record_rev) * rev_s(w))
                .sum();
            if !at.started {
                // Setting the drum's speed forces a neighbour rebuild: it is done once, before
                // the speed's first checkpoint, and a resumed run takes the motion from its
                // checkpoint, so that it continues bit for bit.
                for &h in &m.bodies {
                    m.sim.set_body_speed(h, omega);
                }
                at.record = SpeedRecord::empty(rpm, n);
                at.started = true;
                write_checkpoint(&ckpt, &key, &m.sim, &at)?;
            }
            while at.transient_done < transient {
                let chunk = every.min(transient - at.transient_done);
                m.sim.run(chunk)?;
                at.transient_done += chunk;
                if at.transient_done == transient {
                    at.t0 = m.sim.time();
                }
                write_checkpoint(&ckpt, &key, &m.sim, &at)?;
                let t = before + at.transient_done as f64 * dt;
                progress(0.1 + 0.9 * t / total);
            }
            if transient == 0 && at.record.times.is_empty() {
                at.t0 = m.sim.time();
            }
            for j in at.record.times.len()..n {
                if j > 0 {
                    m.sim.run(every)?;
                }
                let field = grid.field(&project(&m.sim, s.powder.density_kg_m3));
                let iface = grid.interface(&field);
                let dilute = |x: f64, z: f64| field.at(x, z) < 0.25 * field.bulk;
                let motion = drum_regime::frame_motion(&moving(&m.sim), omega, u_star, dilute);
                let rec = &mut at.record;
                rec.times.push(m.sim.time() - at.t0);
                rec.fits.push(drum_surface::fit(&iface, self.fit_fraction));
                rec.motions.push(motion);
                rec.frames.push(iface);
                if j + 1 < n {
                    write_checkpoint(&ckpt, &key, &m.sim, &at)?;
                }
                let t = before
                    + self.transient_rev * rev_s(rpm)
                    + (j + 1) as f64 / n as f64 * self.record_rev * rev_s(rpm);
                progress(0.1 + 0.9 * t / total);
            }
            let vtk = out.join(format!("drum_{rpm}rpm.vtk"));
            feedtwin_core::io::vtk::write_particles(&m.sim, &vtk)?;
            let next = self.rpm.get(k + 1).copied().unwrap_or(rpm);
            let done = std::mem::replace(&mut at.record, SpeedRecord::empty(next, 0));
            at.records.push(done);
            at.started = false;
            at.transient_done = 0;
            if k + 1 < self.rpm.len() {
                write_checkpoint(&ckpt, &key, &m.sim, &at)?;
            }
        }
        // The run's records are complete: its checkpoint is no longer needed.
        let _ = std::fs::remove_file(&ckpt);
        Ok(RunEnd {
            records: at.records,
            particles: m.target,
            settle_s: at.settle_s,
            simulated_s: at.prep_s + m.sim.time(),
            sim: m.sim,
        })
    }
}

#[path = "drum_cost.rs"]
mod cost;

#[cfg(test)]
#[path = "drum_run_tests.rs"]
mod tests;
