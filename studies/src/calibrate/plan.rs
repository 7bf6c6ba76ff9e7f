//! The cost of a calibration before it runs (`studies plan CAL.toml`, and the first lines of
//! `studies calibrate`): per batch (the reference runs, each design round, the verification)
//! its runs, those already done, their particle-steps and its wall time on this machine, the
//! runs side by side as the calibration puts them; then the total, batch after batch.
//!
//! A run's cost is its instrument's ([`crate::instruments::Instrument::cost`]: its bed, its
//! stages, a settling at its limit). Its throughput comes from a probe of its bed on a dense
//! lattice ([`crate::instruments::Instrument::probe_bed`]), one per test, particle size and
//! split of the threads, timed when `probe` is asked and otherwise unknown. The second
//! round's points and the verification's material follow from the runs before them: they are
//! costed at the starting material, and a run of theirs counts as done when its directory
//! holds a record and every batch before it is done (otherwise its point may move).

use super::execute::{Task, record_key, stored};
use super::{Calibration, RunOptions, design, point_tasks, reference_tasks, verify_tasks};
use crate::instruments::plan::{PROBE_STEPS, time_probe};
use std::collections::BTreeMap;

/// One batch's cost.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchPlan {
    /// `reference`, `round 1`, `round 2` or `verification`.
    pub name: String,
    /// Its runs, and those already done.
    pub runs: usize,
    /// Runs already done.
    pub done: usize,
    /// Particle-steps of the runs to do.
    pub particle_steps: f64,
    /// Wall seconds of the batch on this machine (NaN without a throughput).
    pub wall_s: f64,
    /// True when a stage of its runs may end sooner (the wall time is at most this).
    pub at_most: bool,
}

/// A calibration's cost.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationPlan {
    /// Per batch, in the order run.
    pub batches: Vec<BatchPlan>,
    /// The calibration's wall seconds, batch after batch.
    pub total_wall_s: f64,
    /// Where the throughputs come from, in words.
    pub source: String,
}

/// Plans `cal` as `studies calibrate` with `opts` would run it; `probe` times the probes
/// (`log` hears of each), otherwise the wall times are unknown (NaN).
pub fn plan(
    cal: &Calibration,
    opts: &RunOptions,
    probe: bool,
    log: &mut dyn FnMut(&str),
) -> crate::Result<CalibrationPlan> {
    let jobs = crate::runner::total_threads(opts.jobs);
    let u1 = design::maximin_lhs(cal.points, cal.parameters.len(), cal.seeds[0]);
    let mut batches: Vec<(&str, Vec<Task<'_>>, bool)> = vec![
        ("reference", reference_tasks(cal, opts), true),
        ("round 1", point_tasks(cal, opts, &u1, 0)?, true),
    ];
    if cal.rounds >= 2 {
        // Placeholders at the first round's points, in the second round's directories.
        let n2 = super::second_round_points(cal);
        let u: Vec<Vec<f64>> = (0..n2).map(|k| u1[k % u1.len()].clone()).collect();
        batches.push(("round 2", point_tasks(cal, opts, &u, cal.points)?, false));
    }
    if cal.verify {
        let start: Vec<f64> = vec![f64::NAN; cal.parameters.len()];
        batches.push((
            "verification",
            verify_tasks(cal, opts, &cal.start, &start),
            false,
        ));
    }
    let mut rates: BTreeMap<String, f64> = BTreeMap::new();
    let mut notes: Vec<String> = Vec::new();
    let mut out = Vec::new();
    let mut before_done = true;
    for (name, tasks, keyed) in &batches {
        let todo: Vec<&Task<'_>> = tasks
            .iter()
            .filter(|t| {
                if *keyed {
                    stored(&t.dir, &record_key(t.conditions, &t.specimen)).is_none()
                } else {
                    !(before_done && t.dir.join("observables.json").is_file())
                }
            })
            .collect();
        before_done &= todo.is_empty();
        let concurrent = jobs.min(todo.len()).max(1);
        let threads = (jobs / concurrent).max(1);
        let (mut walls, mut steps, mut at_most) = (Vec::new(), 0.0, false);
        for t in &todo {
            let cost = t.instrument.cost(&t.specimen)?;
            steps += cost.particle_steps();
            at_most |= cost.at_most();
            let f = &t.specimen.particles;
            let key = format!(
                "{} at {} mm, {concurrent} at once on {threads} thread{}",
                t.test,
                f.particle_diameter_m * 1e3,
                if threads == 1 { "" } else { "s" }
            );
            let rate = match rates.get(&key) {
                Some(r) => *r,
                None if !probe => f64::NAN,
                None => {
                    log(&format!("probing {key}: {PROBE_STEPS} steps of its bed"));
                    let mut sp = t.specimen.clone();
                    sp.threads = threads;
                    let r = match time_probe(t.instrument, &sp, concurrent) {
                        Ok(p) => {
                            notes.push(format!(
                                "{key}: {:.2e} particle-steps/s ({} spheres)",
                                1.0 / p.s_per_particle_step,
                                p.particles
                            ));
                            p.s_per_particle_step
                        }
                        Err(e) => {
                            notes.push(format!("{key}: no probe ({e})"));
                            f64::NAN
                        }
                    };
                    rates.insert(key, r);
                    r
                }
            };
            walls.push(rate * cost.particle_steps());
        }
        out.push(BatchPlan {
            name: name.to_string(),
            runs: tasks.len(),
            done: tasks.len() - todo.len(),
            particle_steps: steps,
            wall_s: crate::plan::pool_wall(&walls, concurrent),
            at_most,
        });
    }
    let total_wall_s = out.iter().map(|b| b.wall_s).sum();
    let source = if notes.is_empty() {
        if probe {
            "nothing to run".to_string()
        } else {
            "nothing yet: `studies plan` times probes".to_string()
        }
    } else {
        format!("probes of {}", notes.join("; "))
    };
    Ok(CalibrationPlan {
        batches: out,
        total_wall_s,
        source,
    })
}

/// The plan as text: a line per batch and the total.
pub fn table(p: &CalibrationPlan) -> String {
    let mut t = format!(
        "{:<14} {:>6} {:>6} {:>14} {:>16}\n",
        "batch", "runs", "done", "part.-steps", "wall"
    );
    for b in p.batches.iter().filter(|b| b.runs > 0) {
        let wall = if b.runs == b.done {
            "done".to_string()
        } else if b.wall_s.is_nan() {
            "?".to_string()
        } else {
            format!(
                "{}{}",
                if b.at_most { "≤ " } else { "" },
                crate::plan::duration(b.wall_s)
            )
        };
        t.push_str(&format!(
            "{:<14} {:>6} {:>6} {:>14.3e} {:>16}\n",
            b.name, b.runs, b.done, b.particle_steps, wall
        ));
    }
    let bound = p.batches.iter().any(|b| b.at_most && b.runs > b.done);
    t.push_str(&format!(
        "total: {}{} on this machine; from {}\n",
        if bound && !p.total_wall_s.is_nan() {
            "at most "
        } else {
            ""
        },
        crate::plan::duration(p.total_wall_s),
        p.source
    ));
    t
}
