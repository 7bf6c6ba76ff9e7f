//! The blade rheometer (FT4-like): a twisted two-bladed blade moved down through a settled bed
//! on a helix, its torque T and axial force F recorded against the blade's height h, and the
//! flow energy E = ∫ (T / (R tan α) + F) dh over the traverse (Freeman 2007, Powder Technol.
//! 174, 25–33), the work the drive does on the powder: with ω = U/R and |v| = U tan|α| the
//! torque's work T dθ is T ω / |v| dh = T / (R tan|α|) dh.
//!
//! The procedure: the vessel (`feedtwin_hoppers::rheometer`, 25 mm or 50 mm, with the FT4's
//! 23.5 mm or 48 mm blade) is filled with the particle count that makes the stated bed height
//! at the loose packing fraction of the particle shape (seeded placement), and settled until
//! the mean kinetic energy per particle is below `settle_ke_ratio` × m g d. The FT4 then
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

use super::{Instrument, InstrumentError, Observables, Specimen};
use crate::study::StudyError;
use crate::study::checks::{Ctx, KeyTable};
use feedtwin_core::{BodyHandle, Factory, Motion, Simulation, SimulationBuilder};
use feedtwin_geometry::region;
use feedtwin_hoppers::rheometer as machine;
use std::fmt::Write as _;
use std::path::Path;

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
pub fn parse(ctx: &Ctx, table: &str, keys: &toml::Table) -> Result<RheometerTest, StudyError> {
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
}

impl RheometerTest {
    fn dims(&self) -> Result<feedtwin_geometry::Dimensions, InstrumentError> {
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

    fn rig(&self, sp: &Specimen) -> Result<Rig, InstrumentError> {
        let f = &sp.particles;
        let asm = feedtwin_hoppers::build(machine::NAME, &self.dims()?)?;
        let table = sp.powder.table(f).map_err(InstrumentError::Setup)?;
        let law = sp.powder.law(&table, f).map_err(InstrumentError::Setup)?;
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
            blade.ok_or_else(|| InstrumentError::Setup("the rheometer has no blade".into()))?;
        let rho = sp.powder.density_kg_m3;
        let template = f.particle_template(&mut sim, rho);
        let rv = 0.5e-3 * self.vessel_diameter_mm;
        let bed = 1e-3 * self.bed_height_mm;
        let n = (std::f64::consts::PI * rv * rv * bed * f.solid_fraction() / f.particle_volume_m3())
            .round() as usize;
        if n == 0 || n > f.max_particles {
            return Err(InstrumentError::Setup(format!(
                "a {} mm bed in the {} mm vessel takes {n} particles of {} mm; allowed 1 to \
                 max_particles = {}",
                self.bed_height_mm,
                self.vessel_diameter_mm,
                f.particle_diameter_m * 1e3,
                f.max_particles
            )));
        }
        let mut region = asm
            .region(region::FACTORY)
            .ok_or_else(|| InstrumentError::Setup("the rheometer has no factory region".into()))?
            .aabb;
        // Placed from the floor up to well below the rim and dropped from rest, so no particle
        // bounces out over the rim.
        // The box lies inside the vessel with the particles' radius to spare at its corners.
        let half = (rv - 1.05 * r) / std::f64::consts::SQRT_2;
        region.min = [-half, -half, r];
        region.max = [half, half, 0.7 * region.max[2]];
        let mut factory = Factory::new(region, template, 0, sp.seed);
        factory.gap = 0.05 * r;
        sim.check_time_step()?;
        let chunk = (0.01 / f.dt_s).ceil() as u64;
        let (mut made, mut stalls) = (0, 0);
        while made < n {
            let got = factory.insert(&mut sim, n - made, |_| 0)?;
            made += got;
            stalls = if got == 0 { stalls + 1 } else { 0 };
            if stalls > 200 {
                return Err(InstrumentError::Setup(format!(
                    "the vessel took {made} of {n} particles; lower bed_height_mm"
                )));
            }
            sim.check_time_step()?;
            sim.run(chunk)?;
        }
        Ok(Rig {
            sim,
            blade,
            tip_radius: 0.5e-3 * asm.dims.get("blade_diameter_mm"),
            edge0,
            particles: n,
        })
    }

    /// Settles the bed on the kinetic-energy criterion.
    fn settle(&self, rig: &mut Rig, sp: &Specimen) -> Result<(), InstrumentError> {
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
                return Err(InstrumentError::Setup(format!(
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

    /// The blade's lower edge height now (m).
    fn edge(rig: &Rig) -> f64 {
        rig.edge0 + rig.sim.bodies()[rig.blade.0 as usize].shift
    }

    /// Moves the blade at helix angle `alpha_deg` (its sign: turning sense relative to the
    /// blade's twist) from its edge height now to `to` (m), calling `each` after every step.
    fn traverse(
        &self,
        rig: &mut Rig,
        alpha_deg: f64,
        to: f64,
        each: &mut dyn FnMut(&Rig),
    ) -> Result<(), InstrumentError> {
        let u = 1e-3 * self.tip_speed_mm_s;
        let (w, v) = machine::blade_path(rig.tip_radius, u, alpha_deg.abs());
        let down = to < Self::edge(rig);
        // The blade's helicoids rise with +φ, so a path that rises with +φ (a positive helix
        // angle: down turning backwards, or up turning forwards) slices along them, and a
        // negative one (down turning forwards) pushes the powder ahead of them.
        let omega = if (alpha_deg < 0.0) == down { w } else { -w };
        let axial = if down { -v } else { v };
        rig.sim.set_helical_speed(rig.blade, omega, axial);
        let dt = rig.sim.dt();
        let steps = ((to - Self::edge(rig)).abs() / (v * dt)).round() as u64;
        for _ in 0..steps {
            rig.sim.step()?;
            each(rig);
        }
        rig.sim.set_helical_speed(rig.blade, 0.0, 0.0);
        Ok(())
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
        ]
        .map(String::from)
        .to_vec()
    }

    fn measure(
        &self,
        specimen: &Specimen,
        out: &Path,
        progress: &mut dyn FnMut(f64),
    ) -> Result<Observables, InstrumentError> {
        let mut rig = self.rig(specimen)?;
        progress(0.2);
        self.settle(&mut rig, specimen)?;
        progress(0.3);
        let end = 1e-3 * self.end_height_mm;
        let clear = 1e-3 * self.start_clearance_mm;
        if self.conditioning {
            let at = Self::bed_top(&rig.sim) + clear;
            Self::place(&mut rig, at);
            let top = Self::edge(&rig);
            self.traverse(&mut rig, CONDITIONING_HELIX_DEG, end, &mut |_| {})?;
            self.traverse(&mut rig, CONDITIONING_HELIX_DEG, top, &mut |_| {})?;
            self.settle(&mut rig, specimen)?;
        }
        progress(0.5);
        let top = Self::bed_top(&rig.sim);
        Self::place(&mut rig, top + clear);
        if Self::edge(&rig) <= end {
            return Err(InstrumentError::Setup(format!(
                "the bed's top ({:.2} mm) is below end_height_mm = {}",
                top * 1e3,
                self.end_height_mm
            )));
        }
        let (mut h, mut t, mut f) = (Vec::new(), Vec::new(), Vec::new());
        h.push(Self::edge(&rig));
        let (t0, f0) = resisting(&rig.sim, rig.blade);
        t.push(t0);
        f.push(f0);
        self.traverse(&mut rig, self.helix_angle_deg, end, &mut |rig| {
            h.push(Self::edge(rig));
            let (tk, fk) = resisting(&rig.sim, rig.blade);
            t.push(tk);
            f.push(fk);
        })?;
        progress(0.95);
        let e = flow_energy(&h, &t, &f, rig.tip_radius, self.helix_angle_deg);
        let n = t.len() as f64;
        // Records: means over each `record_mm` of travel, with the energy so far.
        let mut csv = String::from("height_mm,torque_nm,axial_force_n,energy_mj\n");
        let bin = 1e-3 * self.record_mm;
        let (mut k0, mut acc) = (0, 0.0);
        for k in 1..h.len() {
            if (h[k0] - h[k] >= bin - 1e-12) || k + 1 == h.len() {
                let part = flow_energy(
                    &h[k0..=k],
                    &t[k0..=k],
                    &f[k0..=k],
                    rig.tip_radius,
                    self.helix_angle_deg,
                );
                acc += part;
                let m = (k - k0 + 1) as f64;
                let mean = |x: &[f64]| x.iter().sum::<f64>() / m;
                let _ = writeln!(
                    csv,
                    "{:.6},{:.9e},{:.9e},{:.9e}",
                    0.5e3 * (h[k0] + h[k]),
                    mean(&t[k0..=k]),
                    mean(&f[k0..=k]),
                    acc * 1e3
                );
                k0 = k;
            }
        }
        std::fs::create_dir_all(out).map_err(|source| InstrumentError::Io {
            path: out.to_path_buf(),
            source,
        })?;
        feedtwin_core::io::atomic::write_atomic(&out.join("rheometer.csv"), csv.as_bytes())?;
        progress(1.0);
        Ok(Observables::from([
            ("flow_energy_mj".into(), e * 1e3),
            ("mean_torque_nm".into(), t.iter().sum::<f64>() / n),
            ("mean_axial_force_n".into(), f.iter().sum::<f64>() / n),
            ("bed_top_mm".into(), top * 1e3),
        ]))
    }
}

#[cfg(test)]
mod tests;
