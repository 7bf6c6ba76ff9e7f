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

use super::drum_records;
use super::drum_regime::Regime;
use super::drum_run::{RunEnd, SpeedRecord, SpeedSummary};
use super::drum_surface::SurfaceGrid;
use super::{Instrument, Observables, Specimen};
use crate::study::checks::{Ctx, KeyTable};
use feedtwin_geometry::Assembly;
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
    ("column_d", 0.1, 2.0, "particle diameters"),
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
    pub(crate) fn is_default(&self) -> bool {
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
    /// Middle fraction of the interface (by length) the flowing angle is fitted over.
    pub fit_fraction: f64,
    /// Spacing of the interface detector's grid and of the cohesive index's probes
    /// (particle diameters).
    pub column_d: f64,
    /// Boundary layer at the drum wall left out of the interface (particle diameters).
    pub wall_layer_d: f64,
    /// Side-wall material overrides.
    pub side_wall: SideWall,
}

impl Default for DrumTest {
    /// One speed of 10 rpm in the GranuDrum's 84 × 20 mm cell half full; one revolution of
    /// transient and one recorded at 20 frames per second; the fit over the middle half of
    /// the interface; the detector's grid half a diameter fine, two diameters clear of the
    /// wall.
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
            column_d: 0.5,
            wall_layer_d: 2.0,
            side_wall: SideWall::default(),
        }
    }
}

/// The name of the observable `what` at speed `rpm` (e.g. `flowing_angle_deg@10rpm`).
pub fn observable(what: &str, rpm: f64) -> String {
    format!("{what}@{rpm}rpm")
}

/// The observables measured at each speed: the surface's (NaN where the regime gives none,
/// [`Regime::surface_valid`]), the frame count, the regime's code ([`Regime::code`]) and the
/// quantities it is read from ([`super::drum_regime`]).
pub const PER_SPEED: &[&str] = &[
    "flowing_angle_deg",
    "flowing_angle_sd_deg",
    "cohesive_index_mm",
    "frames",
    "regime",
    "flowing_frames",
    "flowing_share",
    "bed_rotation",
    "airborne_share",
    "surface_turn",
];

/// `[table]` of a study file as a drum test: every key checked against [`KEYS`] (unknown key
/// with the nearest known one, type, range), located at its file, line and column.
#[allow(dead_code, reason = "the study-file framework's [drum] table calls it")]
pub fn parse(ctx: &Ctx, table: &str, keys: &toml::Table) -> crate::Result<DrumTest> {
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

impl DrumTest {
    /// Frames recorded at `rpm` (the first at the start of the record).
    pub fn frames_at(&self, rpm: f64) -> usize {
        (self.record_rev * 60.0 / rpm / self.frame_interval_s).floor() as usize
    }

    /// The drum machine at these dimensions.
    pub fn machine(&self) -> crate::Result<Assembly> {
        let mut d = feedtwin_hoppers::dimensions("drum")?;
        d.set("drum_diameter_mm", self.drum_diameter_mm)?;
        d.set("drum_length_mm", self.drum_length_mm)?;
        Ok(feedtwin_hoppers::build("drum", &d)?)
    }

    /// The interface detector of this test at the specimen's particle size.
    pub(crate) fn grid(&self, s: &Specimen) -> SurfaceGrid {
        let d = s.particles.particle_diameter_m;
        SurfaceGrid {
            radius_m: 0.5e-3 * self.drum_diameter_mm,
            width_m: 1e-3 * self.drum_length_mm,
            particle_diameter_m: d,
            spacing_m: self.column_d * d,
            wall_layer_m: self.wall_layer_d * d,
        }
    }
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

    fn cost(&self, specimen: &Specimen) -> crate::Result<super::RunCost> {
        self.run_cost(specimen)
    }

    fn probe_bed(&self, specimen: &Specimen) -> crate::Result<feedtwin_core::Simulation> {
        self.dense_bed(specimen)
    }

    fn measure(
        &self,
        specimen: &Specimen,
        out: &Path,
        progress: &mut dyn FnMut(f64),
    ) -> crate::Result<Observables> {
        let RunEnd {
            records,
            particles,
            settle_s,
            simulated_s,
            sim,
        } = self.run(specimen, out, progress)?;
        let grid = self.grid(specimen);
        let reach = grid.radius_m - grid.wall_layer_m;
        let records: Vec<(SpeedRecord, SpeedSummary)> = records
            .into_iter()
            .map(|r| {
                let sum = r.summary(grid.spacing_m, reach);
                (r, sum)
            })
            .collect();
        let mut obs = Observables::new();
        for (rec, sum) in &records {
            let ok = sum.regime.surface_valid();
            let valid = |v: f64| if ok { v } else { f64::NAN };
            let ci = sum.cohesive_index.map_or(f64::NAN, |c| c.0 * 1e3);
            let st = sum.stats;
            for (what, v) in [
                ("flowing_angle_deg", valid(sum.angle.0)),
                ("flowing_angle_sd_deg", valid(sum.angle.1)),
                ("cohesive_index_mm", valid(ci)),
                ("frames", rec.frames.len() as f64),
                ("regime", sum.regime.code()),
                ("flowing_frames", st.flowing_frames),
                ("flowing_share", st.flowing_share),
                ("bed_rotation", st.rotation),
                ("airborne_share", st.airborne_share),
                ("surface_turn", st.surface_turn),
            ] {
                obs.insert(observable(what, rec.rpm), v);
            }
        }
        obs.insert("particles".into(), particles as f64);
        obs.insert("settle_s".into(), settle_s);
        obs.insert("simulated_s".into(), simulated_s);
        drum_records::write_records(self, specimen, out, &records, &obs, &sim)?;
        progress(1.0);
        Ok(obs)
    }

    /// A speed's regime by name, and in place of a flowing angle or cohesive index its
    /// regime does not give, `n/a (<regime>)`.
    fn cell(&self, name: &str, observables: &Observables) -> Option<String> {
        let (what, at) = name.split_once('@')?;
        let regime = Regime::from_code(*observables.get(&format!("regime@{at}"))?)?;
        match what {
            "regime" => Some(regime.name().to_string()),
            "flowing_angle_deg" | "flowing_angle_sd_deg" | "cohesive_index_mm"
                if !regime.surface_valid() =>
            {
                Some(format!("n/a ({})", regime.name()))
            }
            _ => None,
        }
    }
}
#[cfg(test)]
mod tests {
    use super::*;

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
        let names = d.observable_names();
        for n in [
            "regime@10rpm",
            "flowing_angle_deg@30rpm",
            "bed_rotation@30rpm",
        ] {
            assert!(names.contains(&n.to_string()), "{n} in {names:?}");
        }
        assert_eq!(names.len(), 2 * PER_SPEED.len() + 3);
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
}
