//! The discharge of a bin or hopper through its orifice (`[instrument] kind = "discharge"`,
//! `studies/INSTRUMENTS.md`): a bed generated from the seed or read from a CSV file settles
//! behind the closed gate until its kinetic energy is small, the gate opens, and the mass that
//! crosses a plane below the orifice is recorded against time. Observables: the fitted
//! discharge rate, the settled bulk density, Beverloo's rate and the ratio of the two, the
//! discharged fraction and whether the flow arched or blocked; or, in the critical mode, the
//! orifice size between one that blocks and one that flows.
//!
//! Beverloo, Leniger & van de Velde (1961), "The flow of granular solids through orifices",
//! Chem. Eng. Sci. 15, 260–269, for a circular orifice: W = C ρ_b √g (D₀ − k d)^{5/2} with
//! C = 0.58, k = 1.5 (Nedderman, *Statics and Kinematics of Granular Materials*, 1992, §10:
//! C = 0.55–0.65, k ≈ 1.5). For a slot of length L and width W₀ the plane-flow form with the
//! empty annulus on both sides, W = C' ρ_b √g (L − k d)(W₀ − k d)^{3/2}, C' = 1.03, k = 1.5
//! (Nedderman 1992, §10). ρ_b is the bulk density of the settled bed and d the mean particle
//! diameter.

use super::bed::Placement;
use super::study::string;
use super::{Instrument, Observables, Specimen};
use crate::feeder::{Fidelity, ParticleShape};
use crate::study::Located;
use crate::study::checks::{Ctx, KeyTable, did_you_mean};
use feedtwin_geometry::{Dimensions, GeometryError};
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
/// A stopped flow blocked the orifice when the column over the opening (two orifice sizes
/// high) holds at least this share of the settled bed's solid fraction: a blocked bed stands
/// in it at about its own packing, a finished discharge leaves at most a few spheres stuck
/// to the edge.
pub const BLOCKED_FILL: f64 = 0.5;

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

/// The critical-orifice search: bisection between `min` (must block) and `max` (must flow).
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
pub fn parse(ctx: &Ctx, table: &str, keys: &toml::Table) -> crate::Result<DischargeTest> {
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
                } => Located {
                    file: path,
                    line,
                    column,
                    message: format!("bed of [{table}]: {message}"),
                }
                .into(),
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
    let order = |lo: &str, hi: &str| -> crate::Result<()> {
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

impl Instrument for DischargeTest {
    fn kind(&self) -> &'static str {
        "discharge"
    }

    fn observable_names(&self) -> Vec<String> {
        let names: &[&str] = if self.critical.is_some() {
            &[
                "critical_blocked_mm",
                "critical_flowed_mm",
                "critical_orifice_mm",
                "critical_probes",
            ]
        } else {
            &[
                "arched",
                "beverloo_rate_g_s",
                "blocked",
                "bulk_density_kg_m3",
                "column_fill",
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

    fn cost(&self, specimen: &Specimen) -> crate::Result<super::RunCost> {
        self.check_particles(&specimen.particles)?;
        DischargeTest::cost(self, specimen)
    }

    fn probe_bed(&self, specimen: &Specimen) -> crate::Result<feedtwin_core::Simulation> {
        self.check_particles(&specimen.particles)?;
        DischargeTest::probe_bed(self, specimen)
    }

    fn measure(
        &self,
        specimen: &Specimen,
        out: &Path,
        progress: &mut dyn FnMut(f64),
    ) -> crate::Result<Observables> {
        self.check_particles(&specimen.particles)?;
        match self.critical {
            Some(cr) => self.critical(cr, specimen, out, progress),
            None => Ok(self
                .run_once(&self.dims, specimen, out, progress)?
                .observables),
        }
    }

    fn check_particles(&self, particles: &Fidelity) -> crate::Result<()> {
        match particles.shape {
            ParticleShape::Sphere => Ok(()),
            ParticleShape::Bisphere { .. } => Err(crate::Error::Conditions(
                "a discharge bed is of spheres; set bisphere_spacing = 0 (or a preset of spheres)"
                    .into(),
            )),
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
