//! The discharge's procedure (module docs of [`super::discharge`]): one run in a vessel at
//! given dimensions (the bed generated or read, settled behind the closed gate, the gate
//! opened, the crossings of the plane below the orifice recorded and fitted), and the
//! bisection of the orifice size between one that blocks and one that flows.

use super::bed::{self, Vessel};
use super::discharge::*;
use super::{Observables, Specimen};
use feedtwin_core::sink::SinkRegion;
use feedtwin_core::{Simulation, SimulationBuilder, Sink};
use feedtwin_geometry::{Dimensions, Role, open_gate};
use feedtwin_hoppers::bed::BedSphere;
use std::path::Path;
/// What one discharge run gives besides its records.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Outcome {
    pub(super) observables: Observables,
    pub(super) arched: bool,
    pub(super) blocked: bool,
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
    pub(super) fn run_once(
        &self,
        dims: &Dimensions,
        s: &Specimen,
        out: &Path,
        progress: &mut dyn FnMut(f64),
    ) -> crate::Result<Outcome> {
        let f = &s.particles;
        let setup = |m: String| crate::Error::Conditions(m);
        let asm = feedtwin_hoppers::build(&self.machine, dims)?;
        let vessel = Vessel::of(&self.machine, dims).expect("a discharge machine");
        let table = s.powder.table(f)?;
        let law = s.powder.law(&table, f)?;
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
                bed::generate(&vessel, *placement, n, r, s.seed)?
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
        // A fold from +0, so that nothing discharged reads 0 rather than the empty sum's −0.
        let discharged = crossings.iter().fold(0.0, |a, c| a + c.1);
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
        // The column over the opening up to two orifice sizes: a finished discharge leaves it
        // empty (the stagnant zones lie beside the opening), a blocked orifice leaves the bed
        // standing in it, also where no sphere is clear of the edge (an orifice narrower than
        // two diameters, or spheres bridging it on the edges).
        let size = vessel.orifice_size();
        let held = (0..p.len())
            .filter(|&i| {
                p.alive[i] != 0
                    && vessel.over_opening(p.x[i])
                    && (0.0..=2.0 * size).contains(&p.x[i][2])
            })
            .fold(0.0, |a, i| {
                a + 4.0 / 3.0 * std::f64::consts::PI * p.radius[i].powi(3)
            });
        let column_fill = held / (vessel.opening_area() * 2.0 * size);
        let solid = rho_b / s.powder.density_kg_m3;
        let blocked = stopped && (arched || column_fill >= BLOCKED_FILL * solid);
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
        o.insert("blocked".into(), f64::from(u8::from(blocked)));
        o.insert("column_fill".into(), column_fill);
        o.insert("fit_start_s".into(), fit_t0);
        o.insert("fit_end_s".into(), fit_t1);
        o.insert("discharge_time_s".into(), end);
        o.insert("settle_time_s".into(), t_settle_end);
        o.insert("particles".into(), n0 as f64);
        progress(1.0);
        Ok(Outcome {
            observables: o,
            arched,
            blocked,
        })
    }

    /// The critical-orifice search; each probe's records and observables in its own folder,
    /// reused when a rerun finds them.
    pub(super) fn critical(
        &self,
        cr: Critical,
        s: &Specimen,
        out: &Path,
        progress: &mut dyn FnMut(f64),
    ) -> crate::Result<Observables> {
        let key = self.orifice_key();
        let steps = ((cr.max_mm - cr.min_mm) / cr.tol_mm).log2().ceil().max(0.0) + 2.0;
        let mut done = 0.0;
        let mut probe = |mm: f64, done: &mut f64| -> crate::Result<bool> {
            let dir = out.join(format!("probe_{mm:.3}mm"));
            let marker = dir.join("probe.json");
            let blocked = if let Some(a) = std::fs::read_to_string(&marker)
                .ok()
                .and_then(|t| serde_json::from_str::<Observables>(&t).ok())
                .and_then(|o| o.get("blocked").copied())
            {
                a > 0.5
            } else {
                let mut dims = self.dims.clone();
                dims.set(key, mm)?;
                let base = *done;
                let o = self.run_once(&dims, s, &dir, &mut |x| progress((base + x) / steps))?;
                let text = serde_json::to_string_pretty(&o.observables).expect("numbers");
                write(&dir, "probe.json", text.as_bytes())?;
                o.blocked
            };
            *done += 1.0;
            Ok(blocked)
        };
        let (mut lo, mut hi) = (cr.min_mm, cr.max_mm);
        if !probe(lo, &mut done)? {
            return Err(crate::Error::Conditions(format!(
                "the smallest orifice {lo} mm (critical_min_mm) does not block: lower it"
            )));
        }
        if probe(hi, &mut done)? {
            return Err(crate::Error::Conditions(format!(
                "the largest orifice {hi} mm (critical_max_mm) blocks: raise it"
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
        o.insert("critical_blocked_mm".into(), lo);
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
) -> crate::Result<f64> {
    loop {
        sim.run(chunk)?;
        let n = sim.particles().alive_count();
        if n == 0 {
            return Err(crate::Error::Conditions(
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
            return Err(crate::Error::Conditions(format!(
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

fn write(dir: &Path, name: &str, bytes: &[u8]) -> crate::Result<()> {
    let path = dir.join(name);
    feedtwin_core::io::atomic::write_atomic(&path, bytes).map_err(|e| crate::Error::Io {
        message: e.to_string(),
        path,
    })
}
