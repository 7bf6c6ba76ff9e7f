//! The rotating drum (GranuDrum-like; Lumay et al. 2012, Powder Technol. 224, 19–27): a
//! horizontal cylinder half filled with the powder, turned at a list of speeds, its free
//! surface recorded and reduced to the flowing angle and the cohesive index at each speed.
//!
//! **The machine** is the `drum` of `feedtwin-hoppers`: an exact cylindrical shell, 84 mm
//! inner diameter by default (the GranuDrum's), between two flat side walls 20 mm apart (its
//! glass-windowed cell), all turning together about +y. The side walls are walls with their
//! own material: the powder's particle–wall properties unless a `side_wall_*` key is given.
//! They are not periodic ends: side walls are what the instrument has (their friction
//! holds the surface up and is part of the measured angle), and a periodic slice would need
//! periodic boundaries the engine does not have.
//!
//! **The procedure**: the drum is filled to `fill_fraction` of its volume at the specimen's
//! loose solid fraction (particles inserted at seeded random positions in the drum's central
//! box, in rounds while the earlier ones fall), settled until the mean kinetic energy per
//! particle is below `settle_ke` × m g d (a cohesive powder is poured and settled without
//! cohesion, then re-made at rest in the cohesive engine and settled again), then turned at
//! each speed of `rpm` in order: a transient of `transient_rev` revolutions, then one frame
//! every `frame_interval_s` for `record_rev` revolutions. Each frame's interface, flowing
//! angle and the speed's cohesive index are those of [`super::drum_surface`].
//!
//! **Records** under the output directory, each written atomically: `drum_interfaces.csv`
//! (every frame's interface), `drum_observables.csv`, per speed a VTK snapshot of the
//! particles at its last frame (`drum_<rpm>rpm.vtk`) and a figure of its interfaces with the
//! mean fitted line (`drum_<rpm>rpm.png`), and the walls (`drum_walls.vtk`).

use super::drum_surface::{self, Interface, Projected, SurfaceGrid};
use super::{Instrument, InstrumentError, Observables, Specimen};
use crate::feeder::ParticleShape;
use crate::study::checks::{Ctx, KeyTable, StudyError};
use feedtwin_contact_sdk::{Interaction, MaterialTable, Species};
use feedtwin_core::{Aabb, BodyHandle, Factory, ParticleTemplate, Simulation, SimulationBuilder};
use feedtwin_geometry::Assembly;
use std::fmt::Write as _;
use std::path::Path;

/// The keys of a `[drum]` table with their allowed ranges and units (`rpm` is a number or a
/// list of numbers in its range).
pub const KEYS: &KeyTable = &[
    ("rpm", 2.0, 60.0, "rpm"),
    ("drum_diameter_mm", 20.0, 500.0, "mm"),
    ("drum_length_mm", 2.0, 200.0, "mm"),
    ("fill_fraction", 0.1, 0.8, "of the drum volume"),
    ("settle_ke", 1e-8, 1.0, "m g d per particle"),
    ("settle_max_s", 0.05, 30.0, "s"),
    ("transient_rev", 0.0, 20.0, "revolutions"),
    ("record_rev", 0.05, 50.0, "revolutions"),
    ("frame_interval_s", 1e-3, 10.0, "s"),
    ("fit_fraction", 0.1, 0.9, "of the diameter"),
    ("column_d", 0.5, 5.0, "particle diameters"),
    ("wall_layer_d", 0.0, 10.0, "particle diameters"),
    ("side_wall_restitution", 0.01, 1.0, ""),
    ("side_wall_sliding_friction", 0.0, 2.0, ""),
    ("side_wall_rolling_friction", 0.0, 1.0, ""),
    ("side_wall_surface_energy_j_m2", 0.0, 10.0, "J/m² at 1 mm"),
];

/// Side-wall properties given in `[drum]`; a `None` takes the powder's particle–wall value.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SideWall {
    /// Coefficient of restitution.
    pub restitution: Option<f64>,
    /// Sliding friction.
    pub sliding_friction: Option<f64>,
    /// Rolling friction.
    pub rolling_friction: Option<f64>,
    /// JKR surface energy at the 1 mm reference size (J/m²).
    pub surface_energy_j_m2: Option<f64>,
}

impl SideWall {
    fn is_default(&self) -> bool {
        *self == SideWall::default()
    }
}

/// A rotating-drum test at fixed conditions (module docs; defaults in [`Default`]).
#[derive(Debug, Clone, PartialEq)]
pub struct DrumTest {
    /// Speeds, in the order run (rpm).
    pub rpm: Vec<f64>,
    /// Inner diameter (mm).
    pub drum_diameter_mm: f64,
    /// Inner width between the side walls (mm).
    pub drum_length_mm: f64,
    /// Fill, as a fraction of the drum volume at the loose solid fraction.
    pub fill_fraction: f64,
    /// Settled when the mean kinetic energy per particle is below this × m g d.
    pub settle_ke: f64,
    /// Longest settling (s); a bed still moving then is refused.
    pub settle_max_s: f64,
    /// Revolutions turned at each speed before recording.
    pub transient_rev: f64,
    /// Revolutions recorded at each speed.
    pub record_rev: f64,
    /// Time between frames (s).
    pub frame_interval_s: f64,
    /// Middle fraction of the diameter the flowing angle is fitted over.
    pub fit_fraction: f64,
    /// Column width of the interface detector (particle diameters).
    pub column_d: f64,
    /// Boundary layer at the drum wall left out of the interface (particle diameters).
    pub wall_layer_d: f64,
    /// Side-wall material overrides.
    pub side_wall: SideWall,
}

impl Default for DrumTest {
    /// One speed of 10 rpm in the GranuDrum's 84 × 20 mm cell half full; one revolution of
    /// transient and one recorded at 20 frames per second; the fit over the middle half of
    /// the diameter; columns one diameter wide, two diameters clear of the wall.
    fn default() -> Self {
        Self {
            rpm: vec![10.0],
            drum_diameter_mm: 84.0,
            drum_length_mm: 20.0,
            fill_fraction: 0.5,
            settle_ke: 1e-4,
            settle_max_s: 3.0,
            transient_rev: 1.0,
            record_rev: 1.0,
            frame_interval_s: 0.05,
            fit_fraction: 0.5,
            column_d: 1.0,
            wall_layer_d: 2.0,
            side_wall: SideWall::default(),
        }
    }
}

/// The name of the observable `what` at speed `rpm` (e.g. `flowing_angle_deg@10rpm`).
pub fn observable(what: &str, rpm: f64) -> String {
    format!("{what}@{rpm}rpm")
}

/// The observables measured at each speed.
pub const PER_SPEED: &[&str] = &[
    "flowing_angle_deg",
    "flowing_angle_sd_deg",
    "cohesive_index_mm",
    "frames",
];

/// `[table]` of a study file as a drum test: every key checked against [`KEYS`] (unknown key
/// with the nearest known one, type, range), located at its file, line and column.
#[allow(dead_code, reason = "the study-file framework's [drum] table calls it")]
pub fn parse(ctx: &Ctx, table: &str, keys: &toml::Table) -> Result<DrumTest, StudyError> {
    let mut t = DrumTest::default();
    for (k, v) in keys {
        if k == "rpm" {
            let items: Vec<&toml::Value> = match v {
                toml::Value::Array(a) => a.iter().collect(),
                one => vec![one],
            };
            if items.is_empty() {
                return Err(ctx.err(table, k, format!("[{table}] rpm must list a speed")));
            }
            t.rpm.clear();
            for it in items {
                let x = ctx.keyed_number(table, k, it, KEYS, "")?;
                if t.rpm.contains(&x) {
                    return Err(ctx.err(table, k, format!("[{table}] rpm lists {x} twice")));
                }
                t.rpm.push(x);
            }
            continue;
        }
        let x = ctx.keyed_number(table, k, v, KEYS, "rpm")?;
        let sw = &mut t.side_wall;
        match k.as_str() {
            "drum_diameter_mm" => t.drum_diameter_mm = x,
            "drum_length_mm" => t.drum_length_mm = x,
            "fill_fraction" => t.fill_fraction = x,
            "settle_ke" => t.settle_ke = x,
            "settle_max_s" => t.settle_max_s = x,
            "transient_rev" => t.transient_rev = x,
            "record_rev" => t.record_rev = x,
            "frame_interval_s" => t.frame_interval_s = x,
            "fit_fraction" => t.fit_fraction = x,
            "column_d" => t.column_d = x,
            "wall_layer_d" => t.wall_layer_d = x,
            "side_wall_restitution" => sw.restitution = Some(x),
            "side_wall_sliding_friction" => sw.sliding_friction = Some(x),
            "side_wall_rolling_friction" => sw.rolling_friction = Some(x),
            "side_wall_surface_energy_j_m2" => sw.surface_energy_j_m2 = Some(x),
            _ => unreachable!("every key of KEYS is handled"),
        }
    }
    for &rpm in &t.rpm {
        if t.frames_at(rpm) < 2 {
            let key = if keys.contains_key("frame_interval_s") {
                "frame_interval_s"
            } else {
                "record_rev"
            };
            return Err(ctx.err(
                table,
                key,
                format!(
                    "[{table}] record_rev = {} at {rpm} rpm lasts {:.3} s, less than two frames \
                     of frame_interval_s = {} s; record longer or sample more often",
                    t.record_rev,
                    t.record_rev * 60.0 / rpm,
                    t.frame_interval_s
                ),
            ));
        }
    }
    Ok(t)
}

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
    /// Frames recorded at `rpm` (the first at the start of the record).
    pub fn frames_at(&self, rpm: f64) -> usize {
        (self.record_rev * 60.0 / rpm / self.frame_interval_s).floor() as usize
    }

    /// The drum machine at these dimensions.
    pub fn machine(&self) -> Result<Assembly, InstrumentError> {
        let mut d = feedtwin_hoppers::dimensions("drum")?;
        d.set("drum_diameter_mm", self.drum_diameter_mm)?;
        d.set("drum_length_mm", self.drum_length_mm)?;
        Ok(feedtwin_hoppers::build("drum", &d)?)
    }

    /// The material table: the specimen's (powder 0, wall 1), with a side-wall species 2 when
    /// a `side_wall_*` key is given.
    fn table(&self, s: &Specimen, cohesion: bool) -> Result<MaterialTable, InstrumentError> {
        let mut t = self.cohesive_table(s)?;
        if !cohesion {
            for i in 0..t.len() {
                for j in i..t.len() {
                    let without = Interaction {
                        surface_energy: 0.0,
                        ..*t.interaction(i, j)
                    };
                    t.set(i, j, without)
                        .map_err(|e| InstrumentError::Setup(e.to_string()))?;
                }
            }
        }
        Ok(t)
    }

    fn cohesive_table(&self, s: &Specimen) -> Result<MaterialTable, InstrumentError> {
        let base = s
            .powder
            .table(&s.particles)
            .map_err(InstrumentError::Setup)?;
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
        .map_err(|e| InstrumentError::Setup(e.to_string()))
    }

    /// The engine with the drum's walls, before any particle; without `cohesion` every
    /// surface energy of the table is zero (the bed is prepared so).
    pub(crate) fn build(&self, s: &Specimen, cohesion: bool) -> Result<DrumSim, InstrumentError> {
        let f = &s.particles;
        let d = f.particle_diameter_m;
        let asm = self.machine()?;
        let (r, l) = (0.5e-3 * self.drum_diameter_mm, 1e-3 * self.drum_length_mm);
        let extent = match f.shape {
            ParticleShape::Sphere => d,
            ParticleShape::Bisphere { spacing } => d * (1.0 + spacing),
        };
        if l < 2.0 * extent || 2.0 * r < 10.0 * extent {
            return Err(InstrumentError::Setup(format!(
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
            .map_err(|e| InstrumentError::Setup(format!("law `{}`: {e}", s.powder.law)))?;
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
            return Err(InstrumentError::Setup(format!(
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

    fn grid(&self, s: &Specimen) -> SurfaceGrid {
        let d = s.particles.particle_diameter_m;
        SurfaceGrid {
            radius_m: 0.5e-3 * self.drum_diameter_mm,
            width_m: 1e-3 * self.drum_length_mm,
            particle_diameter_m: d,
            column_m: self.column_d * d,
            wall_layer_m: self.wall_layer_d * d,
        }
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

/// Fills the drum to its target at seeded random positions, in rounds.
fn fill(m: &mut DrumSim, seed: u64) -> Result<(), InstrumentError> {
    let (r, l) = (
        0.5e-3 * m.asm.dims.get("drum_diameter_mm"),
        1e-3 * m.asm.dims.get("drum_length_mm"),
    );
    // The largest box centred in the cross-section leaves a margin to the shell for the
    // particles' radius; the side walls bound it along the axis.
    let h = 0.7 * r;
    let region = Aabb::new([-h, -0.5 * l, -h], [h, 0.5 * l, h]);
    let mut factory = Factory::new(region, m.template.clone(), 0, seed);
    factory.gap = 0.02 * l.min(r);
    let dt = m.sim.dt();
    m.sim.check_time_step()?;
    let mut inserted = 0;
    let mut stalls = 0;
    while inserted < m.target {
        let got = factory.insert(&mut m.sim, m.target - inserted, |_| 0)?;
        inserted += got;
        stalls = if got == 0 { stalls + 1 } else { 0 };
        if stalls > MAX_STALLS {
            return Err(InstrumentError::Setup(format!(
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
fn settle(sim: &mut Simulation, n: usize, limit: f64, max_s: f64) -> Result<f64, InstrumentError> {
    let t0 = sim.time();
    let chunk = steps(SETTLE_CHECK_S, sim.dt());
    loop {
        sim.run(chunk)?;
        let ke = sim.kinetic_energy() / n as f64;
        if ke < limit && sim.time() - t0 >= 5.0 * SETTLE_CHECK_S {
            return Ok(sim.time() - t0);
        }
        if sim.time() - t0 > max_s {
            return Err(InstrumentError::Setup(format!(
                "the bed did not settle in settle_max_s = {max_s} s: mean kinetic energy \
                 {ke:.3e} J per particle, the criterion {limit:.3e} J"
            )));
        }
    }
}

/// The particles of `from` (its free spheres and its clumps, in id order) at rest in `to`,
/// whose clump templates are registered in the same order.
fn transfer(from: &Simulation, to: &mut Simulation) -> Result<(), InstrumentError> {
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

/// The alive spheres of density `rho` projected on the x–z plane, in particle-id order (so
/// every sum over them is taken in the same order on any thread count); a sphere's volume is
/// its mass share over the density, which for a clump's sphere leaves out the lens it shares.
pub(crate) fn project(sim: &Simulation, rho: f64) -> Vec<Projected> {
    let p = sim.particles();
    let mut rows: Vec<usize> = (0..p.len()).filter(|&i| p.alive[i] != 0).collect();
    rows.sort_by_key(|&i| p.id[i]);
    rows.iter()
        .map(|&i| (p.x[i][0], p.x[i][2], p.own_mass[i] / rho))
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
    /// Each frame's flowing angle (degrees; NaN where it could not be fitted).
    pub angles: Vec<f64>,
}

impl SpeedRecord {
    /// Mean and sample sd over frames of the flowing angle (frames without a fit left out).
    pub fn angle(&self) -> (f64, f64) {
        let ok: Vec<f64> = self
            .angles
            .iter()
            .copied()
            .filter(|a| a.is_finite())
            .collect();
        drum_surface::mean_sd(&ok)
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

impl Instrument for DrumTest {
    fn kind(&self) -> &'static str {
        "drum"
    }

    fn observable_names(&self) -> Vec<String> {
        let mut v: Vec<String> = self
            .rpm
            .iter()
            .flat_map(|&rpm| PER_SPEED.iter().map(move |w| observable(w, rpm)))
            .collect();
        v.push("particles".into());
        v.push("settle_s".into());
        v.push("simulated_s".into());
        v.sort();
        v
    }

    fn measure(
        &self,
        specimen: &Specimen,
        out: &Path,
        progress: &mut dyn FnMut(f64),
    ) -> Result<Observables, InstrumentError> {
        let RunEnd {
            records,
            particles,
            settle_s,
            simulated_s,
            sim,
        } = self.run(specimen, out, progress)?;
        let mut obs = Observables::new();
        for rec in &records {
            let (mean, sd) = rec.angle();
            let ci = drum_surface::cohesive_index(&rec.frames).map_or(f64::NAN, |c| c.0);
            obs.insert(observable("flowing_angle_deg", rec.rpm), mean);
            obs.insert(observable("flowing_angle_sd_deg", rec.rpm), sd);
            obs.insert(observable("cohesive_index_mm", rec.rpm), ci * 1e3);
            obs.insert(observable("frames", rec.rpm), rec.frames.len() as f64);
        }
        obs.insert("particles".into(), particles as f64);
        obs.insert("settle_s".into(), settle_s);
        obs.insert("simulated_s".into(), simulated_s);
        write_records(self, specimen, out, &records, &obs, &sim)?;
        progress(1.0);
        Ok(obs)
    }
}

impl DrumTest {
    /// The procedure (module docs). Writes a VTK snapshot at each speed's last frame under
    /// `out`.
    pub fn run(
        &self,
        s: &Specimen,
        out: &Path,
        progress: &mut dyn FnMut(f64),
    ) -> Result<RunEnd, InstrumentError> {
        let mut m = self.build(s, true)?;
        let dt = m.sim.dt();
        let rev_s = |rpm: f64| 60.0 / rpm;
        let total: f64 = self
            .rpm
            .iter()
            .map(|&w| (self.transient_rev + self.record_rev) * rev_s(w))
            .sum();
        let f = &s.particles;
        let mass = f.particle_volume_m3() * s.powder.density_kg_m3;
        let limit = self.settle_ke * mass * 9.81 * f.particle_diameter_m;
        let t = m.sim.materials();
        let cohesive =
            (0..t.len()).any(|i| (0..t.len()).any(|j| t.interaction(i, j).surface_energy > 0.0));
        let mut settle_s = 0.0;
        let mut prep_s = 0.0;
        if cohesive {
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
        progress(0.1);
        let grid = self.grid(s);
        let mut done = 0.0;
        let mut records = Vec::new();
        mkdir(out)?;
        for &rpm in &self.rpm {
            let omega = rpm * std::f64::consts::TAU / 60.0;
            for &h in &m.bodies {
                m.sim.set_body_speed(h, omega);
            }
            m.sim.run(steps(self.transient_rev * rev_s(rpm), dt))?;
            done += self.transient_rev * rev_s(rpm);
            progress(0.1 + 0.9 * done / total);
            let n = self.frames_at(rpm);
            let every = steps(self.frame_interval_s, dt);
            let t0 = m.sim.time();
            let mut rec = SpeedRecord {
                rpm,
                times: Vec::with_capacity(n),
                frames: Vec::with_capacity(n),
                angles: Vec::with_capacity(n),
            };
            for j in 0..n {
                if j > 0 {
                    m.sim.run(every)?;
                }
                let iface = grid.interface(&project(&m.sim, s.powder.density_kg_m3));
                let a = drum_surface::frame_angle_deg(&iface, grid.radius_m, self.fit_fraction);
                rec.times.push(m.sim.time() - t0);
                rec.angles.push(a.unwrap_or(f64::NAN));
                rec.frames.push(iface);
            }
            done += self.record_rev * rev_s(rpm);
            progress(0.1 + 0.9 * done / total);
            let vtk = out.join(format!("drum_{rpm}rpm.vtk"));
            feedtwin_core::io::vtk::write_particles(&m.sim, &vtk)?;
            records.push(rec);
        }
        Ok(RunEnd {
            records,
            particles: m.target,
            settle_s,
            simulated_s: prep_s + m.sim.time(),
            sim: m.sim,
        })
    }
}

fn mkdir(dir: &Path) -> Result<(), InstrumentError> {
    std::fs::create_dir_all(dir).map_err(|source| InstrumentError::Io {
        path: dir.to_path_buf(),
        source,
    })
}

fn write(path: &Path, text: &str) -> Result<(), InstrumentError> {
    feedtwin_core::io::atomic::write_atomic(path, text.as_bytes()).map_err(|e| {
        InstrumentError::Io {
            path: path.to_path_buf(),
            source: std::io::Error::other(e.to_string()),
        }
    })
}

/// The interfaces CSV, the observables CSV, a figure per speed and the walls' VTK.
fn write_records(
    t: &DrumTest,
    s: &Specimen,
    out: &Path,
    records: &[SpeedRecord],
    obs: &Observables,
    sim: &Simulation,
) -> Result<(), InstrumentError> {
    mkdir(out)?;
    let mut csv = String::from("rpm,frame,time_s,flowing_angle_deg,x_mm,z_mm\n");
    for rec in records {
        for (j, f) in rec.frames.iter().enumerate() {
            for (x, h) in f.x.iter().zip(&f.h) {
                let z = h.map_or(String::new(), |h| format!("{:.4}", h * 1e3));
                let _ = writeln!(
                    csv,
                    "{},{j},{:.5},{:.4},{:.4},{z}",
                    rec.rpm,
                    rec.times[j],
                    rec.angles[j],
                    x * 1e3
                );
            }
        }
    }
    write(&out.join("drum_interfaces.csv"), &csv)?;
    let mut o = String::from("observable,value\n");
    for (k, v) in obs {
        let _ = writeln!(o, "{k},{v}");
    }
    write(&out.join("drum_observables.csv"), &o)?;
    feedtwin_core::io::vtk::write_walls(sim, &out.join("drum_walls.vtk"))?;
    let r = 0.5e-3 * t.drum_diameter_mm;
    for rec in records {
        figure(t, s, r, rec, &out.join(format!("drum_{}rpm.png", rec.rpm)))?;
    }
    Ok(())
}

/// Up to six of the speed's interfaces, the fit over the middle of the drum at the mean angle
/// through the mean height there, and the drum wall (mm).
fn figure(
    t: &DrumTest,
    s: &Specimen,
    r: f64,
    rec: &SpeedRecord,
    path: &Path,
) -> Result<(), InstrumentError> {
    use crate::plot::{Series, XyPlot, xy_lines};
    let n = rec.frames.len();
    let pick: Vec<usize> = (0..n.min(6)).map(|k| k * n / n.min(6)).collect();
    let mut lines: Vec<(String, Vec<f64>, Vec<f64>)> = Vec::new();
    for &j in &pick {
        let f = &rec.frames[j];
        let (x, z): (Vec<f64>, Vec<f64>) =
            f.x.iter()
                .zip(&f.h)
                .filter_map(|(&x, h)| h.map(|h| (x * 1e3, h * 1e3)))
                .unzip();
        if x.len() >= 2 {
            lines.push((format!("frame {j}, t = {:.2} s", rec.times[j]), x, z));
        }
    }
    let (mean, _) = rec.angle();
    let fits: Vec<(f64, f64)> = rec
        .frames
        .iter()
        .filter_map(|f| drum_surface::fitted_line(f, r, t.fit_fraction))
        .collect();
    if !fits.is_empty() && mean.is_finite() {
        let a = fits.iter().map(|f| f.0).sum::<f64>() / fits.len() as f64;
        let half = t.fit_fraction * r;
        let slope = -mean.to_radians().tan();
        lines.push((
            format!(
                "fit over the middle {:.0} %: {mean:.1}°",
                t.fit_fraction * 100.0
            ),
            vec![-half * 1e3, half * 1e3],
            vec![(a - slope * half) * 1e3, (a + slope * half) * 1e3],
        ));
    }
    let (cx, cz): (Vec<f64>, Vec<f64>) = (0..=96)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 96.0;
            (r * a.cos() * 1e3, r * a.sin() * 1e3)
        })
        .unzip();
    lines.push(("drum wall".into(), cx, cz));
    let series: Vec<Series> = lines
        .iter()
        .map(|(l, x, y)| Series { label: l, x, y })
        .collect();
    let title = format!(
        "{} at {} rpm, {:.1} mm particles",
        s.powder.name,
        rec.rpm,
        s.particles.particle_diameter_m * 1e3
    );
    xy_lines(
        path,
        &XyPlot {
            title: &title,
            x_label: "x (mm)",
            y_label: "z (mm)",
            series: &series,
            points: false,
            shade: None,
        },
        (800, 800),
    )
    .map_err(|e| InstrumentError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e.to_string()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::feeder::{Fidelity, Powder};

    fn ctx(text: &str) -> (Ctx<'_>, toml::Table) {
        let all: toml::Table = text.parse().unwrap();
        let drum = all["drum"].as_table().unwrap().clone();
        (
            Ctx {
                text,
                file: "drum.toml",
            },
            drum,
        )
    }

    #[test]
    fn a_drum_table_parses_with_defaults_and_located_errors() {
        let text = "[drum]\nrpm = [10, 30]\nrecord_rev = 2\nside_wall_sliding_friction = 0.2\n";
        let (c, t) = ctx(text);
        let d = parse(&c, "drum", &t).unwrap();
        assert_eq!(d.rpm, [10.0, 30.0]);
        assert_eq!(d.record_rev, 2.0);
        assert_eq!(d.side_wall.sliding_friction, Some(0.2));
        assert_eq!(d.drum_diameter_mm, 84.0);
        assert_eq!(
            d.observable_names()[..2],
            ["cohesive_index_mm@10rpm", "cohesive_index_mm@30rpm"]
        );
        let bad = |text: &str| {
            let (c, t) = ctx(text);
            parse(&c, "drum", &t).unwrap_err().to_string()
        };
        let e = bad("[drum]\nfill_fraction = 0.5\nrpm = [10, 90]\n");
        assert_eq!(
            e,
            "drum.toml:3:1: [drum] rpm = 90 is out of range (allowed: 2 to 60 rpm)"
        );
        let e = bad("[drum]\ntransient_revs = 1\n");
        assert!(
            e.starts_with("drum.toml:2:1: unknown key `transient_revs`"),
            "{e}"
        );
        assert!(e.contains("did you mean `transient_rev`?"), "{e}");
        let e = bad("[drum]\nrpm = \"fast\"\n");
        assert!(e.contains("rpm must be a number, found string"), "{e}");
        let e = bad("[drum]\nrpm = [10, 10]\n");
        assert!(e.contains("lists 10 twice"), "{e}");
        let e = bad("[drum]\nrpm = 2\nrecord_rev = 0.05\nframe_interval_s = 1\n");
        assert!(
            e.starts_with("drum.toml:4:1:") && e.contains("two frames"),
            "{e}"
        );
    }

    /// 4 mm spheres (the `quick` stiffness, the time step at the same share of the Rayleigh
    /// time as its 3 mm) of the median powder with rolling friction `rolling` and surface
    /// energy `gamma` between particles (J/m² at 1 mm); the walls (sliding friction 0.4,
    /// rolling friction 0.05) do not adhere.
    fn specimen(name: &str, rolling: f64, gamma: f64, threads: usize) -> Specimen {
        let mut particles = Fidelity::preset("quick").unwrap();
        particles.particle_diameter_m = 4e-3;
        particles.dt_s = 3.3e-5;
        let mut powder = Powder::median(name, gamma);
        powder.particle.rolling_friction = rolling;
        powder.wall.surface_energy_j_m2 = 0.0;
        Specimen {
            powder,
            particles,
            seed: 5,
            threads,
        }
    }

    /// The drum's bodies turn as a rigid drum: at ω about +y the shell's surface at the
    /// bottom of the rim, (0, 0, −R), moves at ω R towards −x (ω ŷ × (−R ẑ) = −ω R x̂), the
    /// side walls' surface at (R/2, ±L/2, 0) at ω R/2 downwards, and after n steps every
    /// body has turned by ω n dt.
    #[test]
    fn the_drum_turns_at_its_speed() {
        let t = DrumTest::default();
        let s = specimen("free", 0.1, 0.0, 1);
        let mut m = t.build(&s, true).unwrap();
        assert_eq!(m.bodies.len(), 3);
        let omega = 30.0 * std::f64::consts::TAU / 60.0;
        for &h in &m.bodies {
            m.sim.set_body_speed(h, omega);
        }
        let (r, l) = (0.042, 0.02);
        let close = |a: [f64; 3], b: [f64; 3]| (0..3).all(|k| (a[k] - b[k]).abs() < 1e-12);
        let b = m.sim.bodies();
        let shell = &b[m.bodies[0].0 as usize];
        assert!(close(
            shell.surface_velocity([0.0, 0.0, -r]),
            [-omega * r, 0.0, 0.0]
        ));
        for (k, y) in [(1, -0.5 * l), (2, 0.5 * l)] {
            let side = &b[m.bodies[k].0 as usize];
            assert!(close(
                side.surface_velocity([0.5 * r, y, 0.0]),
                [0.0, 0.0, -0.5 * omega * r]
            ));
        }
        let n = 200;
        m.sim.run(n).unwrap();
        let turned = omega * n as f64 * m.sim.dt();
        for &h in &m.bodies {
            let a = m.sim.bodies()[h.0 as usize].angle;
            assert!((a - turned).abs() < 1e-12 * turned, "{a} vs {turned}");
        }
        // A specimen whose particles cannot fit across the drum's width is refused.
        let narrow = DrumTest {
            drum_length_mm: 6.0,
            ..DrumTest::default()
        };
        assert!(narrow.build(&s, true).is_err());
    }

    /// 30 rpm, a quarter revolution of transient, half a revolution recorded at 20 frames
    /// per second: 20 frames.
    fn quick_test() -> DrumTest {
        DrumTest {
            rpm: vec![30.0],
            transient_rev: 0.25,
            record_rev: 0.5,
            frame_interval_s: 0.05,
            ..DrumTest::default()
        }
    }

    fn out_dir(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("feedtwin-drum-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    /// Runs `t` on each specimen on its own thread; returns the observables in order.
    fn run_all(t: &DrumTest, specimens: &[Specimen]) -> Vec<Observables> {
        std::thread::scope(|sc| {
            let handles: Vec<_> = specimens
                .iter()
                .map(|s| {
                    sc.spawn(move || {
                        let dir = out_dir(&format!("{}-{}", s.powder.name, s.threads));
                        let clock = std::time::Instant::now();
                        let o = t.measure(s, &dir, &mut |_| {}).unwrap();
                        println!(
                            "{} on {} thread(s): {:.1} s wall, {o:?}",
                            s.powder.name,
                            s.threads,
                            clock.elapsed().as_secs_f64()
                        );
                        for f in [
                            "drum_interfaces.csv",
                            "drum_observables.csv",
                            "drum_walls.vtk",
                        ] {
                            assert!(dir.join(f).is_file(), "{f}");
                        }
                        o
                    })
                })
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        })
    }

    fn angle(o: &Observables) -> (f64, f64) {
        (
            o["flowing_angle_deg@30rpm"],
            o["flowing_angle_sd_deg@30rpm"],
        )
    }

    /// A real drum run at 30 rpm in the 84 × 20 mm cell half full of 4 mm spheres (959 of
    /// them), a cohesionless powder (sliding friction 0.5, rolling friction 0.02) against the
    /// same with a surface energy of 0.005 J/m² at 1 mm between particles (0.08 J/m² at 4 mm
    /// by the Bond rule, a granular Bond number F_pull-off / m g of 0.75). Cohesion raises the
    /// flowing angle of a drum and the fluctuations of its surface, the cohesive index
    /// (Lumay et al. 2012): the cohesive angle must exceed the cohesionless one by more than
    /// the larger frame-to-frame deviation, and its cohesive index must be the larger.
    /// Measured (2026-12-20): 42.7 ± 2.2° and cohesive index 1.79 mm without cohesion,
    /// 48.6 ± 5.0° and 3.96 mm with it.
    #[test]
    fn flowing_angle_and_cohesive_index_rise_with_cohesion() {
        let t = quick_test();
        let o = run_all(
            &t,
            &[
                specimen("free", 0.02, 0.0, 1),
                specimen("cohesive", 0.02, COHESIVE_GAMMA, 1),
            ],
        );
        let ((a0, s0), (a1, s1)) = (angle(&o[0]), angle(&o[1]));
        assert_eq!(o[0]["frames@30rpm"], 20.0);
        assert_eq!(o[0]["particles"], 959.0);
        assert!(a1 - a0 > s0.max(s1), "{a1} ± {s1} vs {a0} ± {s0}");
        let ci = |o: &Observables| o["cohesive_index_mm@30rpm"];
        assert!(ci(&o[1]) > ci(&o[0]), "{} vs {}", ci(&o[1]), ci(&o[0]));
    }

    /// The same specimen and seed give the same observables on one and two threads, through
    /// the cohesionless preparation, the transfer and the rotation (a short record of a
    /// cohesive powder: 4 frames).
    #[test]
    fn the_drum_gives_the_same_result_on_any_thread_count() {
        let t = DrumTest {
            transient_rev: 0.05,
            record_rev: 0.1,
            ..quick_test()
        };
        let o = run_all(
            &t,
            &[
                specimen("cohesive", 0.02, COHESIVE_GAMMA, 1),
                specimen("cohesive", 0.02, COHESIVE_GAMMA, 2),
            ],
        );
        assert_eq!(o[0]["frames@30rpm"], 4.0);
        assert_eq!(o[0], o[1]);
    }

    /// Rolling resistance raises the flowing angle of a rolling bed (Zhou et al. 2002,
    /// Powder Technol. 125, 45, for heaps; Yang et al. 2003, Powder Technol. 130, 138, in DEM
    /// drums): the cohesionless powder of
    /// [`flowing_angle_and_cohesive_index_rise_with_cohesion`] at rolling friction 0.02, 0.1
    /// and 0.3; the means must rise in that order and 0.3 exceed 0.02 by more than the larger
    /// frame-to-frame deviation.
    #[test]
    #[ignore = "3 runs in parallel, about 2 min on 2 loaded cores; 2026-12-20: 42.7 ± 2.2°, 48.3 ± 2.7°, \
                50.0 ± 4.6° at rolling friction 0.02, 0.1, 0.3"]
    fn flowing_angle_rises_with_rolling_friction() {
        let t = quick_test();
        let o = run_all(
            &t,
            &[0.02, 0.1, 0.3].map(|mr| specimen(&format!("rolling{mr}"), mr, 0.0, 1)),
        );
        let a: Vec<(f64, f64)> = o.iter().map(angle).collect();
        assert!(a[0].0 < a[1].0 && a[1].0 < a[2].0, "{a:?}");
        assert!(a[2].0 - a[0].0 > a[0].1.max(a[2].1), "{a:?}");
    }

    const COHESIVE_GAMMA: f64 = 0.005;
}
