//! The discharge of a bin or hopper through its orifice (`[instrument] kind = "discharge"`,
//! `studies/INSTRUMENTS.md`): a bed generated from the seed or read from a CSV file settles
//! behind the closed gate until its kinetic energy is small, the gate opens, and the mass that
//! crosses a plane below the orifice is recorded against time. Observables: the fitted
//! discharge rate, the settled bulk density, Beverloo's rate and the ratio of the two, the
//! discharged fraction and whether the flow arched; or, in the critical mode, the orifice size
//! between one that arches and one that flows.
//!
//! Beverloo, Leniger & van de Velde (1961), "The flow of granular solids through orifices",
//! Chem. Eng. Sci. 15, 260–269, for a circular orifice: W = C ρ_b √g (D₀ − k d)^{5/2} with
//! C = 0.58, k = 1.5 (Nedderman, *Statics and Kinematics of Granular Materials*, 1992, §10:
//! C = 0.55–0.65, k ≈ 1.5). For a slot of length L and width W₀ the plane-flow form with the
//! empty annulus on both sides, W = C' ρ_b √g (L − k d)(W₀ − k d)^{3/2}, C' = 1.03, k = 1.5
//! (Nedderman 1992, §10). ρ_b is the bulk density of the settled bed and d the mean particle
//! diameter.

use super::bed::{self, Placement, Vessel};
use super::study::string;
use super::{Instrument, InstrumentError, Observables, Specimen};
use crate::feeder::{Fidelity, ParticleShape};
use crate::study::StudyError;
use crate::study::checks::{Ctx, KeyTable, did_you_mean};
use feedtwin_core::sink::SinkRegion;
use feedtwin_core::{Simulation, SimulationBuilder, Sink};
use feedtwin_geometry::{Dimensions, GeometryError, Role, open_gate};
use feedtwin_hoppers::bed::BedSphere;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The machines a discharge runs in.
pub const MACHINES: &[&str] = &["cylindrical-bin", "conical-hopper", "slot-bin"];

/// Numeric keys of `[discharge]` with their ranges and units.
pub const KEYS: &KeyTable = &[
    ("fill_height_mm", 1.0, 10000.0, "mm"),
    ("plane_below_mm", 0.5, 50.0, "mm"),
    ("sample_s", 1.0e-4, 1.0, "s"),
    ("settle_ke_ratio", 1.0e-12, 1.0, ""),
    ("settle_max_s", 0.01, 100.0, "s"),
    ("discharge_max_s", 0.01, 1000.0, "s"),
    ("stop_window_s", 1.0e-3, 100.0, "s"),
    ("fit_from_pct", 0.0, 100.0, "%"),
    ("fit_to_pct", 0.0, 100.0, "%"),
    ("fit_start_s", 0.0, 1000.0, "s"),
    ("fit_end_s", 0.0, 1000.0, "s"),
    ("beverloo_c", 0.01, 5.0, ""),
    ("beverloo_k", 0.0, 5.0, ""),
    ("critical_min_mm", 0.5, 2000.0, "mm"),
    ("critical_max_mm", 0.5, 2000.0, "mm"),
    ("critical_tol_mm", 0.01, 100.0, "mm"),
];

/// The other keys of `[discharge]`.
const OTHER_KEYS: &[&str] = &["machine", "bed", "placement", "find_critical", "set"];

/// Beverloo's C and k for a circular orifice (Beverloo et al. 1961).
pub const BEVERLOO_ROUND: (f64, f64) = (0.58, 1.5);
/// C' and k of the slot form (Nedderman 1992, §10).
pub const BEVERLOO_SLOT: (f64, f64) = (1.03, 1.5);

/// Where the bed comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum BedSource {
    /// Generated: fill height (m) at random loose packing, placement by the seed.
    Generated {
        /// Height the settled bed reaches about (m).
        fill_height_m: f64,
        /// Placement before settling.
        placement: Placement,
    },
    /// Read from a CSV file (x, y, z, radius in metres).
    File {
        /// The file.
        path: PathBuf,
        /// Its spheres.
        spheres: Arc<Vec<BedSphere>>,
    },
}

/// How the rate is fitted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FitRange {
    /// Between two fractions of the mass discharged by the end of the run.
    Mass {
        /// Lower fraction.
        from: f64,
        /// Upper fraction.
        to: f64,
    },
    /// Between two times after the gate opened (s).
    Time {
        /// Start (s).
        start: f64,
        /// End (s).
        end: f64,
    },
}

/// The critical-orifice search: bisection between `min` (must arch) and `max` (must flow).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Critical {
    /// Smallest orifice size (mm).
    pub min_mm: f64,
    /// Largest orifice size (mm).
    pub max_mm: f64,
    /// The bracket width to stop at (mm).
    pub tol_mm: f64,
}

/// A discharge test at fixed conditions.
#[derive(Debug, Clone, PartialEq)]
pub struct DischargeTest {
    /// Machine name (one of [`MACHINES`]).
    pub machine: String,
    /// Its dimensions.
    pub dims: Dimensions,
    /// The bed.
    pub bed: BedSource,
    /// Distance of the counting plane below the orifice (m).
    pub plane_below_m: f64,
    /// Interval of the mass-time record and of the settling and stop checks (s).
    pub sample_s: f64,
    /// The bed has settled when its kinetic energy per particle is below this fraction of
    /// m g d.
    pub settle_ke_ratio: f64,
    /// Longest settling (s).
    pub settle_max_s: f64,
    /// Longest discharge after the gate opens (s).
    pub discharge_max_s: f64,
    /// The flow has stopped when no particle crossed the plane for this long (s).
    pub stop_window_s: f64,
    /// Range of the rate fit.
    pub fit: FitRange,
    /// Beverloo's C (or C' of a slot).
    pub beverloo_c: f64,
    /// Beverloo's k.
    pub beverloo_k: f64,
    /// The critical-orifice search, if asked for.
    pub critical: Option<Critical>,
}

/// Reads `[table]` (the conditions) and `[table.set]` (the machine's dimensions).
pub fn parse(ctx: &Ctx, table: &str, keys: &toml::Table) -> Result<DischargeTest, StudyError> {
    let mut num = std::collections::BTreeMap::new();
    let mut machine = "cylindrical-bin".to_string();
    let mut bed_path = None;
    let mut placement = None;
    let mut find_critical = false;
    let mut set = None;
    for (k, v) in keys {
        match k.as_str() {
            "machine" => machine = string(ctx, table, k, v)?,
            "bed" => bed_path = Some(string(ctx, table, k, v)?),
            "placement" => placement = Some(string(ctx, table, k, v)?),
            "find_critical" => {
                find_critical = v.as_bool().ok_or_else(|| {
                    ctx.err(table, k, format!("[{table}] {k} must be true or false"))
                })?
            }
            "set" => {
                set =
                    Some(v.as_table().ok_or_else(|| {
                        ctx.err(table, k, format!("[{table}] set must be a table"))
                    })?)
            }
            k if KEYS.iter().any(|e| e.0 == k) => {
                num.insert(k.to_string(), ctx.keyed_number(table, k, v, KEYS, "set")?);
            }
            other => {
                let hint = did_you_mean(other, KEYS.iter().map(|e| e.0).chain(OTHER_KEYS.to_vec()));
                return Err(ctx.err(
                    table,
                    other,
                    format!("unknown key `{other}` in [{table}]{hint}"),
                ));
            }
        }
    }
    let get = |k: &str, default: f64| num.get(k).copied().unwrap_or(default);
    if !MACHINES.contains(&machine.as_str()) {
        let hint = did_you_mean(&machine, MACHINES.iter().copied());
        return Err(ctx.err(
            table,
            "machine",
            format!(
                "[{table}] machine = \"{machine}\" is not a discharge machine (allowed: {}){hint}",
                MACHINES.join(", ")
            ),
        ));
    }
    let set_table = format!("{table}.set");
    let mut dims = feedtwin_hoppers::dimensions(&machine).expect("a listed machine");
    for (k, v) in set.into_iter().flatten() {
        let x = v
            .as_float()
            .or(v.as_integer().map(|i| i as f64))
            .ok_or_else(|| {
                ctx.err(
                    &set_table,
                    k,
                    format!("[{set_table}] {k} must be a number, found {}", v.type_str()),
                )
            })?;
        dims.set(k, x)
            .map_err(|e| ctx.err(&set_table, k, format!("[{set_table}] {e}")))?;
    }
    feedtwin_hoppers::build(&machine, &dims)
        .map_err(|e| ctx.err(&set_table, "", format!("[{set_table}] {e}")))?;
    let bed = match bed_path {
        Some(p) => {
            for k in ["fill_height_mm", "placement"] {
                if keys.contains_key(k) {
                    return Err(ctx.err(
                        table,
                        k,
                        format!(
                            "[{table}] {k} is for a generated bed; this one is read from `bed`"
                        ),
                    ));
                }
            }
            let dir = Path::new(ctx.file).parent().unwrap_or(Path::new(""));
            let path = dir.join(&p);
            let spheres = feedtwin_hoppers::bed::read(&path).map_err(|e| match e {
                GeometryError::Csv {
                    path,
                    line,
                    column,
                    message,
                } => StudyError {
                    file: path,
                    line,
                    column,
                    message: format!("bed of [{table}]: {message}"),
                },
                e => ctx.err(table, "bed", format!("[{table}] bed = \"{p}\": {e}")),
            })?;
            if spheres.is_empty() {
                return Err(ctx.err(
                    table,
                    "bed",
                    format!("[{table}] bed = \"{p}\" has no sphere"),
                ));
            }
            BedSource::File {
                path,
                spheres: Arc::new(spheres),
            }
        }
        None => {
            BedSource::Generated {
                fill_height_m: 1e-3 * get("fill_height_mm", 60.0),
                placement: match placement.as_deref() {
                    None | Some("lattice") => Placement::Lattice,
                    Some("random") => Placement::Random,
                    Some(o) => {
                        return Err(ctx.err(
                        table,
                        "placement",
                        format!("[{table}] placement = \"{o}\" is not known (allowed: lattice, random)"),
                    ));
                    }
                },
            }
        }
    };
    let order = |lo: &str, hi: &str| -> Result<(), StudyError> {
        if let (Some(a), Some(b)) = (num.get(lo), num.get(hi))
            && b <= a
        {
            return Err(ctx.err(
                table,
                hi,
                format!("[{table}] {hi} = {b} must be above {lo} = {a}"),
            ));
        }
        Ok(())
    };
    let fit = match (num.get("fit_start_s"), num.get("fit_end_s")) {
        (None, None) => {
            let (from, to) = (get("fit_from_pct", 20.0), get("fit_to_pct", 80.0));
            if to <= from {
                return Err(ctx.err(
                    table,
                    "fit_to_pct",
                    format!("[{table}] fit_to_pct = {to} must be above fit_from_pct = {from}"),
                ));
            }
            FitRange::Mass {
                from: 0.01 * from,
                to: 0.01 * to,
            }
        }
        (Some(&start), Some(&end)) => {
            order("fit_start_s", "fit_end_s")?;
            for k in ["fit_from_pct", "fit_to_pct"] {
                if num.contains_key(k) {
                    return Err(ctx.err(
                        table,
                        k,
                        format!("[{table}] give either fit_start_s and fit_end_s or {k}, not both"),
                    ));
                }
            }
            FitRange::Time { start, end }
        }
        (s, _) => {
            let missing = if s.is_some() {
                "fit_end_s"
            } else {
                "fit_start_s"
            };
            return Err(ctx.err(
                table,
                if s.is_some() {
                    "fit_start_s"
                } else {
                    "fit_end_s"
                },
                format!("[{table}] a time window needs {missing} too"),
            ));
        }
    };
    let critical = if find_critical {
        let (Some(&min_mm), Some(&max_mm)) =
            (num.get("critical_min_mm"), num.get("critical_max_mm"))
        else {
            return Err(ctx.err(
                table,
                "find_critical",
                format!("[{table}] find_critical = true needs critical_min_mm and critical_max_mm"),
            ));
        };
        order("critical_min_mm", "critical_max_mm")?;
        Some(Critical {
            min_mm,
            max_mm,
            tol_mm: get("critical_tol_mm", 1.0),
        })
    } else {
        None
    };
    let sample_s = get("sample_s", 0.005);
    let stop_window_s = get("stop_window_s", 0.2);
    if stop_window_s < sample_s {
        return Err(ctx.err(
            table,
            "stop_window_s",
            format!(
                "[{table}] stop_window_s = {stop_window_s} must be at least sample_s = {sample_s}"
            ),
        ));
    }
    let (c, k) = if machine == "slot-bin" {
        BEVERLOO_SLOT
    } else {
        BEVERLOO_ROUND
    };
    Ok(DischargeTest {
        machine,
        dims,
        bed,
        plane_below_m: 1e-3 * get("plane_below_mm", 10.0),
        sample_s,
        settle_ke_ratio: get("settle_ke_ratio", 1e-4),
        settle_max_s: get("settle_max_s", 3.0),
        discharge_max_s: get("discharge_max_s", 10.0),
        stop_window_s,
        fit,
        beverloo_c: get("beverloo_c", c),
        beverloo_k: get("beverloo_k", k),
        critical,
    })
}

/// Beverloo et al. (1961) for a circular orifice of diameter `d0` (m): W = C ρ_b √g
/// (D₀ − k d)^{5/2} (kg/s); zero when D₀ ≤ k d.
pub fn beverloo_round(c: f64, k: f64, rho_b: f64, g: f64, d0: f64, d: f64) -> f64 {
    c * rho_b * g.sqrt() * (d0 - k * d).max(0.0).powf(2.5)
}

/// The slot form (Nedderman 1992, §10): W = C' ρ_b √g (L − k d)(W₀ − k d)^{3/2} (kg/s).
pub fn beverloo_slot(c: f64, k: f64, rho_b: f64, g: f64, length: f64, width: f64, d: f64) -> f64 {
    c * rho_b * g.sqrt() * (length - k * d).max(0.0) * (width - k * d).max(0.0).powf(1.5)
}

/// The cumulative mass (kg) of `crossings` (time after the gate opened, mass) at every
/// multiple of `sample_s` from 0 to `end_s`: a crossing at time t counts from the first
/// sample at or after t.
pub fn mass_series(crossings: &[(f64, f64)], sample_s: f64, end_s: f64) -> Vec<(f64, f64)> {
    let mut sorted: Vec<(f64, f64)> = crossings.to_vec();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = (end_s / sample_s + 1e-9).floor() as usize;
    let mut out = Vec::with_capacity(n + 1);
    let (mut k, mut m) = (0, 0.0);
    for i in 0..=n {
        let t = i as f64 * sample_s;
        while k < sorted.len() && sorted[k].0 <= t + 1e-12 {
            m += sorted[k].1;
            k += 1;
        }
        out.push((t, m));
    }
    out
}

/// The least-squares slope of mass against time over the samples of `series` inside `range`
/// (mass fractions of the last sample's mass, or a time window), with the first and last time
/// used; none with fewer than three samples in range.
pub fn fit_rate(series: &[(f64, f64)], range: FitRange) -> Option<(f64, f64, f64)> {
    let total = series.last().map_or(0.0, |s| s.1);
    let pts: Vec<(f64, f64)> = series
        .iter()
        .copied()
        .filter(|&(t, m)| match range {
            FitRange::Mass { from, to } => m >= from * total && m <= to * total,
            FitRange::Time { start, end } => t >= start && t <= end,
        })
        .collect();
    if pts.len() < 3 {
        return None;
    }
    let n = pts.len() as f64;
    let (st, sm) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    let (tm, mm) = (st / n, sm / n);
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for &(t, m) in &pts {
        sxy += (t - tm) * (m - mm);
        sxx += (t - tm) * (t - tm);
    }
    (sxx > 0.0).then(|| (sxy / sxx, pts[0].0, pts[pts.len() - 1].0))
}

/// What one discharge run gives besides its records.
#[derive(Debug, Clone, PartialEq)]
struct Outcome {
    observables: Observables,
    arched: bool,
}

impl DischargeTest {
    /// The orifice's dimension key of the machine.
    fn orifice_key(&self) -> &'static str {
        if self.machine == "slot-bin" {
            "slot_width_mm"
        } else {
            "orifice_diameter_mm"
        }
    }

    /// One discharge with dimensions `dims`, records under `out`.
    fn run_once(
        &self,
        dims: &Dimensions,
        s: &Specimen,
        out: &Path,
        progress: &mut dyn FnMut(f64),
    ) -> Result<Outcome, InstrumentError> {
        let f = &s.particles;
        let setup = |m: String| InstrumentError::Setup(m);
        let asm = feedtwin_hoppers::build(&self.machine, dims)?;
        let vessel = Vessel::of(&self.machine, dims).expect("a discharge machine");
        let table = s.powder.table(f).map_err(setup)?;
        let law = s.powder.law(&table, f).map_err(setup)?;
        let spheres: Vec<BedSphere> = match &self.bed {
            BedSource::File { spheres, .. } => spheres.to_vec(),
            BedSource::Generated {
                fill_height_m,
                placement,
            } => {
                let r = 0.5 * f.particle_diameter_m;
                let n = bed::fill_count(&vessel, *fill_height_m, r);
                if n > f.max_particles {
                    return Err(setup(format!(
                        "a fill of {:.1} mm needs {n} spheres, above max_particles = {}",
                        fill_height_m * 1e3,
                        f.max_particles
                    )));
                }
                bed::generate(&vessel, *placement, n, r, s.seed).map_err(setup)?
            }
        };
        if spheres.len() > f.max_particles {
            return Err(setup(format!(
                "the bed has {} spheres, above max_particles = {}",
                spheres.len(),
                f.max_particles
            )));
        }
        let r_max = spheres.iter().fold(0.0f64, |m, b| m.max(b.radius));
        let d = 2.0 * spheres.iter().map(|b| b.radius).sum::<f64>() / spheres.len() as f64;
        if self.plane_below_m <= r_max {
            return Err(setup(format!(
                "plane_below_mm = {} must exceed the largest particle radius {:.2} mm",
                self.plane_below_m * 1e3,
                r_max * 1e3
            )));
        }
        let mut sim = SimulationBuilder::new(table, law, asm.domain, f.dt_s)
            .skin(0.4 * r_max)
            .threads(s.threads.max(1))
            .build()?;
        let mut gates = Vec::new();
        for part in &asm.parts {
            let h = sim.add_body(part.body(1, 0.0))?;
            if part.role == Role::Gate {
                gates.push(h);
            }
        }
        // The counting plane: every centre below it is taken and logged with its time.
        sim.add_sink(Sink {
            name: "plane".into(),
            region: SinkRegion::Below {
                axis: 2,
                value: -self.plane_below_m,
            },
        });
        feedtwin_hoppers::bed::place(&mut sim, &spheres, s.powder.density_kg_m3, 0)?;
        sim.check_time_step()?;
        let g = {
            let g = sim.gravity();
            (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt()
        };
        let chunk = ((self.sample_s / f.dt_s).round() as u64).max(1);
        let open_at = dims.try_get("open_time_s").unwrap_or(0.0);
        let t_settle_end = settle(self, &mut sim, chunk, g, d, open_at, progress)?;
        // The settled bed: its bulk density in the central volume, and its record.
        let rho_b = bulk_density(&sim, &vessel, d, s.powder.density_kg_m3)
            .ok_or_else(|| setup("the settled bed is too shallow to measure its bulk density (under 5 particle diameters in the central volume)".into()))?;
        let live = |sim: &Simulation| -> Vec<BedSphere> {
            let p = sim.particles();
            alive_by_id(sim)
                .into_iter()
                .map(|i| BedSphere {
                    position: p.x[i],
                    radius: p.radius[i],
                })
                .collect()
        };
        write(out, "settled_bed.csv", bed::to_csv(&live(&sim)).as_bytes())?;
        let bed_mass = alive_mass(&sim);
        let n0 = sim.particles().alive_count();
        // The discharge.
        let t_open = sim.time();
        let seen0 = sim.sink_log().len();
        for &h in &gates {
            open_gate(&mut sim, h);
        }
        let mut last_cross = t_open;
        let mut stopped = false;
        loop {
            sim.run(chunk)?;
            let t = sim.time() - t_open;
            if let Some(rec) = sim.sink_log()[seen0..].last() {
                last_cross = rec.time;
            }
            progress(0.3 + 0.7 * (t / self.discharge_max_s).min(1.0));
            if sim.particles().alive_count() == 0 {
                break;
            }
            if t >= self.stop_window_s && sim.time() - last_cross >= self.stop_window_s {
                stopped = true;
                break;
            }
            if t >= self.discharge_max_s - 1e-12 {
                break;
            }
        }
        let end = sim.time() - t_open;
        // In time and then id order, so sums do not depend on the order of removal within a step.
        let mut log: Vec<_> = sim.sink_log()[seen0..].to_vec();
        log.sort_by(|a, b| a.time.total_cmp(&b.time).then(a.id.cmp(&b.id)));
        let crossings: Vec<(f64, f64)> = log.iter().map(|r| (r.time - t_open, r.mass)).collect();
        let series = mass_series(&crossings, self.sample_s, end);
        let mut csv = String::from("time_s,discharged_g\n");
        for (t, m) in &series {
            csv.push_str(&format!("{t:.6},{:.6}\n", m * 1e3));
        }
        write(out, "discharge.csv", csv.as_bytes())?;
        let discharged: f64 = crossings.iter().map(|c| c.1).sum();
        let (rate, fit_t0, fit_t1) = fit_rate(&series, self.fit).unwrap_or_else(|| {
            // Too few samples in range (a flow that stopped at once): the mean rate up to the
            // last crossing, or zero.
            let t1 = last_cross - t_open;
            if discharged > 0.0 && t1 > 0.0 {
                (discharged / t1, 0.0, t1)
            } else {
                (0.0, 0.0, 0.0)
            }
        });
        let p = sim.particles();
        let arched = stopped
            && (0..p.len()).any(|i| p.alive[i] != 0 && vessel.over_orifice(p.x[i], p.radius[i]));
        let (c, k) = (self.beverloo_c, self.beverloo_k);
        let w_b = match vessel {
            Vessel::Round { r0, .. } => beverloo_round(c, k, rho_b, g, 2.0 * r0, d),
            Vessel::Slot { sl, sw, .. } => beverloo_slot(c, k, rho_b, g, 2.0 * sl, 2.0 * sw, d),
        };
        let mut o = Observables::new();
        o.insert("discharge_rate_g_s".into(), rate * 1e3);
        o.insert("bulk_density_kg_m3".into(), rho_b);
        o.insert("beverloo_rate_g_s".into(), w_b * 1e3);
        o.insert(
            "rate_to_beverloo".into(),
            if w_b > 0.0 { rate / w_b } else { 0.0 },
        );
        o.insert("discharged_fraction".into(), discharged / bed_mass);
        o.insert("arched".into(), f64::from(u8::from(arched)));
        o.insert("fit_start_s".into(), fit_t0);
        o.insert("fit_end_s".into(), fit_t1);
        o.insert("discharge_time_s".into(), end);
        o.insert("settle_time_s".into(), t_settle_end);
        o.insert("particles".into(), n0 as f64);
        progress(1.0);
        Ok(Outcome {
            observables: o,
            arched,
        })
    }

    /// The critical-orifice search; each probe's records and observables in its own folder,
    /// reused when a rerun finds them.
    fn critical(
        &self,
        cr: Critical,
        s: &Specimen,
        out: &Path,
        progress: &mut dyn FnMut(f64),
    ) -> Result<Observables, InstrumentError> {
        let key = self.orifice_key();
        let steps = ((cr.max_mm - cr.min_mm) / cr.tol_mm).log2().ceil().max(0.0) + 2.0;
        let mut done = 0.0;
        let mut probe = |mm: f64, done: &mut f64| -> Result<bool, InstrumentError> {
            let dir = out.join(format!("probe_{mm:.3}mm"));
            let marker = dir.join("probe.json");
            let arched = if let Some(a) = std::fs::read_to_string(&marker)
                .ok()
                .and_then(|t| serde_json::from_str::<Observables>(&t).ok())
                .and_then(|o| o.get("arched").copied())
            {
                a > 0.5
            } else {
                let mut dims = self.dims.clone();
                dims.set(key, mm)?;
                let base = *done;
                let o = self.run_once(&dims, s, &dir, &mut |x| progress((base + x) / steps))?;
                let text = serde_json::to_string_pretty(&o.observables).expect("numbers");
                write(&dir, "probe.json", text.as_bytes())?;
                o.arched
            };
            *done += 1.0;
            Ok(arched)
        };
        let (mut lo, mut hi) = (cr.min_mm, cr.max_mm);
        if !probe(lo, &mut done)? {
            return Err(InstrumentError::Setup(format!(
                "the smallest orifice {lo} mm (critical_min_mm) flows: lower it"
            )));
        }
        if probe(hi, &mut done)? {
            return Err(InstrumentError::Setup(format!(
                "the largest orifice {hi} mm (critical_max_mm) arches: raise it"
            )));
        }
        let mut probes = 2.0;
        while hi - lo > cr.tol_mm {
            let mid = 0.5 * (lo + hi);
            if probe(mid, &mut done)? {
                lo = mid;
            } else {
                hi = mid;
            }
            probes += 1.0;
        }
        let mut o = Observables::new();
        o.insert("critical_orifice_mm".into(), 0.5 * (lo + hi));
        o.insert("critical_arched_mm".into(), lo);
        o.insert("critical_flowed_mm".into(), hi);
        o.insert("critical_probes".into(), probes);
        Ok(o)
    }
}

/// Runs `sim` in chunks until its kinetic energy per particle is at most `ratio` × m̄ g d and
/// its time has reached `open_at`; returns the time. A bed that does not settle within
/// `settle_max_s` is refused.
fn settle(
    t: &DischargeTest,
    sim: &mut Simulation,
    chunk: u64,
    g: f64,
    d: f64,
    open_at: f64,
    progress: &mut dyn FnMut(f64),
) -> Result<f64, InstrumentError> {
    loop {
        sim.run(chunk)?;
        let n = sim.particles().alive_count();
        if n == 0 {
            return Err(InstrumentError::Setup(
                "every particle left the vessel while the gate was closed".into(),
            ));
        }
        let m = alive_mass(sim) / n as f64;
        let ratio = sim.kinetic_energy() / (n as f64 * m * g * d);
        progress(0.3 * (sim.time() / t.settle_max_s).min(1.0));
        if ratio <= t.settle_ke_ratio && sim.time() >= open_at {
            return Ok(sim.time());
        }
        if sim.time() >= t.settle_max_s {
            return Err(InstrumentError::Setup(format!(
                "the bed did not settle within settle_max_s = {} s (kinetic energy per particle \
                 {ratio:.2e} m g d, settled below settle_ke_ratio = {:.2e})",
                t.settle_max_s, t.settle_ke_ratio
            )));
        }
    }
}

/// Bulk density (kg/m³) of the bed in the vessel's central volume ([`Vessel::central`]):
/// the volume of the spheres whose centres lie in it over its volume, times the particle
/// density; none when it is under five diameters tall.
fn bulk_density(sim: &Simulation, v: &Vessel, d: f64, density: f64) -> Option<f64> {
    let (inside, area, z0) = v.central(d);
    let p = sim.particles();
    let rows: Vec<usize> = alive_by_id(sim)
        .into_iter()
        .filter(|&i| inside(p.x[i]))
        .collect();
    let top = rows.iter().map(|&i| p.x[i][2]).fold(f64::MIN, f64::max);
    let z1 = top - 3.0 * d;
    if z1 - z0 < 5.0 * d {
        return None;
    }
    let solid: f64 = rows
        .iter()
        .filter(|&&i| p.x[i][2] > z0 && p.x[i][2] < z1)
        .map(|&i| 4.0 / 3.0 * std::f64::consts::PI * p.radius[i].powi(3))
        .sum();
    Some(density * solid / (area * (z1 - z0)))
}

/// The alive rows in particle-id order: sums over them do not depend on the store's row
/// order, which may differ with the thread count.
fn alive_by_id(sim: &Simulation) -> Vec<usize> {
    let p = sim.particles();
    let mut rows: Vec<usize> = (0..p.len()).filter(|&i| p.alive[i] != 0).collect();
    rows.sort_by_key(|&i| p.id[i]);
    rows
}

fn alive_mass(sim: &Simulation) -> f64 {
    let p = sim.particles();
    alive_by_id(sim).into_iter().map(|i| p.own_mass[i]).sum()
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> Result<(), InstrumentError> {
    let path = dir.join(name);
    feedtwin_core::io::atomic::write_atomic(&path, bytes).map_err(|e| InstrumentError::Io {
        source: std::io::Error::other(e.to_string()),
        path,
    })
}

impl Instrument for DischargeTest {
    fn kind(&self) -> &'static str {
        "discharge"
    }

    fn observable_names(&self) -> Vec<String> {
        let names: &[&str] = if self.critical.is_some() {
            &[
                "critical_arched_mm",
                "critical_flowed_mm",
                "critical_orifice_mm",
                "critical_probes",
            ]
        } else {
            &[
                "arched",
                "beverloo_rate_g_s",
                "bulk_density_kg_m3",
                "discharge_rate_g_s",
                "discharge_time_s",
                "discharged_fraction",
                "fit_end_s",
                "fit_start_s",
                "particles",
                "rate_to_beverloo",
                "settle_time_s",
            ]
        };
        names.iter().map(|s| s.to_string()).collect()
    }

    fn measure(
        &self,
        specimen: &Specimen,
        out: &Path,
        progress: &mut dyn FnMut(f64),
    ) -> Result<Observables, InstrumentError> {
        if let Err(m) = self.check_particles(&specimen.particles) {
            return Err(InstrumentError::Setup(m));
        }
        match self.critical {
            Some(cr) => self.critical(cr, specimen, out, progress),
            None => Ok(self
                .run_once(&self.dims, specimen, out, progress)?
                .observables),
        }
    }

    fn check_particles(&self, particles: &Fidelity) -> Result<(), String> {
        match particles.shape {
            ParticleShape::Sphere => Ok(()),
            ParticleShape::Bisphere { .. } => Err(
                "a discharge bed is of spheres; set bisphere_spacing = 0 (or a preset of spheres)"
                    .into(),
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beverloo_values() {
        // Circular, by hand: 0.58 × 900 × √9.81 × (0.02 − 1.5 × 0.002)^2.5
        // = 0.58 × 900 × 3.1321 × 3.768e-5 = 0.06161 kg/s.
        let w = beverloo_round(0.58, 1.5, 900.0, 9.81, 0.02, 0.002);
        let by_hand = 0.58 * 900.0 * 9.81f64.sqrt() * 0.017f64.powf(2.5);
        assert!((w - by_hand).abs() < 1e-15);
        assert!((w - 0.061_61).abs() < 1e-4, "{w}");
        // D₀ ≤ k d: no flow.
        assert_eq!(beverloo_round(0.58, 1.5, 900.0, 9.81, 0.003, 0.002), 0.0);
        // W ∝ (D₀ − k d)^{5/2}: doubling D₀ − k d multiplies W by 2^{5/2}.
        let w2 = beverloo_round(0.58, 1.5, 900.0, 9.81, 0.037, 0.002);
        assert!((w2 / w - 2f64.powf(2.5)).abs() < 1e-12);
        // Slot, by hand: 1.03 × 900 × √9.81 × (0.06 − 0.003)(0.01 − 0.003)^1.5
        // = 2903.5 × 0.057 × 5.857e-4 = 0.09693 kg/s.
        let s = beverloo_slot(1.03, 1.5, 900.0, 9.81, 0.06, 0.01, 0.002);
        let by_hand = 1.03 * 900.0 * 9.81f64.sqrt() * 0.057 * 0.007f64.powf(1.5);
        assert!((s - by_hand).abs() < 1e-15);
        assert!((s - 0.096_93).abs() < 1e-4, "{s}");
    }

    #[test]
    fn the_mass_series_counts_each_crossing_from_its_sample_on() {
        let crossings = [
            (0.011, 1.0),
            (0.0, 0.5),
            (0.02, 2.0),
            (0.031, 4.0),
            (0.05, 8.0),
        ];
        let s = mass_series(&crossings, 0.01, 0.04);
        let masses: Vec<f64> = s.iter().map(|p| p.1).collect();
        // t = 0: the crossing at 0; 0.01: still 0.5; 0.02: + 1 + 2; 0.03: same; 0.04: + 4; the
        // crossing at 0.05 is after the end.
        assert_eq!(masses, [0.5, 0.5, 3.5, 3.5, 7.5]);
        assert_eq!(s.len(), 5);
        assert!((s[4].0 - 0.04).abs() < 1e-12);
    }

    #[test]
    fn the_rate_fit_recovers_a_known_slope() {
        // 0 until 0.1 s (the gate's opening transient), then 40 g/s with a ±0.2 g ripple up to
        // 40 g, then no flow: the fit over 20-80 % of the final mass sees only the ramp.
        let series: Vec<(f64, f64)> = (0..=300)
            .map(|i| {
                let t = i as f64 * 0.005;
                let ramp = (40.0 * (t - 0.1)).clamp(0.0, 40.0);
                let ripple = if i % 2 == 0 { 0.2 } else { -0.2 };
                (
                    t,
                    if ramp > 0.0 && ramp < 40.0 {
                        ramp + ripple
                    } else {
                        ramp
                    },
                )
            })
            .collect();
        let (w, t0, t1) = fit_rate(&series, FitRange::Mass { from: 0.2, to: 0.8 }).unwrap();
        // The ripple moves the slope by 0.05 g/s (by hand, least squares over 121 samples).
        assert!((w - 40.0).abs() < 0.1, "{w}");
        assert!(
            t0 > 0.29 && t0 < 0.31 && t1 > 0.89 && t1 < 0.91,
            "{t0} {t1}"
        );
        let (w, t0, t1) = fit_rate(
            &series,
            FitRange::Time {
                start: 0.4975,
                end: 0.7025,
            },
        )
        .unwrap();
        // 41 samples, the ripple's halves balanced: the slope itself.
        assert!((w - 40.0).abs() < 1e-6, "{w}");
        assert!((t0 - 0.5).abs() < 1e-9 && (t1 - 0.7).abs() < 1e-9);
        // Fewer than three samples in range: no fit.
        assert!(fit_rate(&series[..2], FitRange::Mass { from: 0.0, to: 1.0 }).is_none());
    }
}
