//! One feeder scenario, end to end: the seed's procedure (fill from the factory above the
//! agitator, settle under gravity, start screws and agitator together, feed at constant screw
//! speed until the duration ends or the hopper is empty), sampling the observables, writing
//! the results atomically and checkpointing so a killed run resumes where it stopped.
//!
//! [`run`] is a numbered list of stages, each a method of [`Run`]. All phase boundaries,
//! samples and checkpoints fall on whole step counts ([`Steps`]), so a resumed run takes
//! exactly the steps an uninterrupted one takes and gives bit-identical results.

use super::outputs::{self, Outputs};
use super::scenario::{self, Scenario, Steps};
use super::setup::{self, ScenarioSim};
use super::state::{Phase, Restored, State, read_checkpoint, write_checkpoint};
use super::summary;
use crate::events::{Command, Controls, Event};
use crate::results::{self, ScenarioSummary};
use feedtwin_geometry::Assembly;
use std::path::{Path, PathBuf};
use std::sync::mpsc::Sender;
use std::time::{Duration, Instant};

use crate::results::{SummaryFile, files};

/// How often a running scenario reports progress (s of wall time).
const PROGRESS_EVERY_S: f64 = 0.25;

/// Runs (or resumes) scenario `s` on the machine `asm`, writing into `dir` the results and
/// the PNG plots and VTK snapshots that `outputs` asks for.
pub fn run(
    s: &Scenario,
    asm: &Assembly,
    dir: &Path,
    index: usize,
    events: &Sender<Event>,
    controls: &Controls,
    outputs: Outputs,
) -> crate::Result<ScenarioSummary> {
    let mut r = Run::start(s, asm, dir, index, events, outputs)?;
    loop {
        // 1. Front-end commands, between chunks of steps: pause waits, cancel checkpoints.
        match controls.get(index) {
            Command::Run => {}
            Command::Pause => {
                std::thread::sleep(Duration::from_millis(50));
                continue;
            }
            Command::Cancel => return Err(r.cancel()),
        }
        // 2. Filling: an insertion at every insertion interval; a full hopper starts settling.
        if r.fill()? {
            continue;
        }
        // 3. The steps to the next event of the phase.
        let chunk = r.advance()?;
        // 4. The phase's event: settled, primed, or a sample while feeding; the end of feeding.
        if r.phase_event()? {
            break;
        }
        // 5. A checkpoint at whole multiples of its interval in total steps.
        r.checkpoint(chunk)?;
        // 6. Progress for the front ends.
        r.progress();
    }
    // 7. The end: last snapshot, summary, plots and results; the checkpoint goes.
    r.finish()
}

/// A scenario while it runs: its engine and state, where it writes, and its clocks.
struct Run<'a> {
    s: &'a Scenario,
    asm: &'a Assembly,
    m: ScenarioSim,
    st: State,
    n: Steps,
    index: usize,
    events: &'a Sender<Event>,
    dir: &'a Path,
    outputs: Outputs,
    checkpoint: PathBuf,
    /// What the checkpoint and the results are keyed by ([`results::engine_fingerprint`]).
    key: String,
    clock: Clock,
    /// The last chunk's steps, its particles and when it started, for the throughput.
    chunk_steps: u64,
    chunk_particles: f64,
    chunk_start: Instant,
}

/// Wall-clock bookkeeping: the run's own time (added to what a checkpoint recorded) and the
/// recent throughput for progress events.
struct Clock {
    start: Instant,
    before: f64,
    last_progress: Instant,
    steps_since: u64,
    rate_start: Instant,
}

impl<'a> Run<'a> {
    /// Sets up the engine, resumes from a checkpoint this engine and machine made, and
    /// announces the start.
    fn start(
        s: &'a Scenario,
        asm: &'a Assembly,
        dir: &'a Path,
        index: usize,
        events: &'a Sender<Event>,
        outputs: Outputs,
    ) -> crate::Result<Self> {
        std::fs::create_dir_all(dir).map_err(|e| crate::Error::io(dir, e))?;
        let mut m = setup::build(s, asm)?;
        let checkpoint = dir.join(files::CHECKPOINT);
        let key = results::engine_fingerprint(asm);
        let fresh = State::new(m.target, m.factory.rng_state());
        let st = match read_checkpoint(&checkpoint, &key, &mut m)? {
            Restored::State(st) => *st,
            Restored::None => fresh,
            Restored::Stale(other) => {
                let _ = events.send(Event::Log(format!(
                    "{}: the checkpoint was made by `{other}`, not `{key}`; starting over",
                    s.name
                )));
                fresh
            }
        };
        m.factory.set_rng_state(st.factory_rng);
        let _ = events.send(Event::ScenarioStarted {
            index,
            from_time: m.sim.time(),
        });
        let now = Instant::now();
        Ok(Run {
            s,
            asm,
            dir,
            index,
            events,
            outputs,
            n: Steps::of(&s.fidelity),
            clock: Clock {
                start: now,
                before: st.wall_seconds,
                last_progress: now,
                steps_since: 0,
                rate_start: now,
            },
            m,
            st,
            checkpoint,
            key,
            chunk_steps: 0,
            chunk_particles: 0.0,
            chunk_start: now,
        })
    }

    fn wall_seconds(&self) -> f64 {
        self.clock.before + self.clock.start.elapsed().as_secs_f64()
    }

    /// Stage 1, cancel: the state checkpointed, the front ends told.
    fn cancel(&mut self) -> crate::Error {
        self.st.wall_seconds = self.wall_seconds();
        if let Err(e) = write_checkpoint(&self.checkpoint, &self.key, &self.m, &self.st) {
            return e;
        }
        let _ = self
            .events
            .send(Event::ScenarioCancelled { index: self.index });
        crate::Error::Cancelled(self.s.name.clone())
    }

    /// Stage 2: while filling, an insertion at each multiple of the insertion interval; true
    /// when the target is reached and settling begins.
    fn fill(&mut self) -> crate::Result<bool> {
        let st = &mut self.st;
        if st.phase != Phase::Fill || !st.phase_steps.is_multiple_of(self.n.insert) {
            return Ok(false);
        }
        setup::insert(self.s, &mut self.m, st)?;
        if st.inserted < st.target {
            return Ok(false);
        }
        st.mass_in_kg = setup::alive_mass(&self.m.sim);
        st.phase = Phase::Settle;
        st.phase_steps = 0;
        Ok(true)
    }

    /// Stage 3: the engine run to the phase's next event; returns the steps taken.
    fn advance(&mut self) -> crate::Result<u64> {
        let (st, n) = (&mut self.st, &self.n);
        let chunk = match st.phase {
            Phase::Fill => n.insert - st.phase_steps % n.insert,
            Phase::Settle => (n.settle - st.phase_steps).min(n.sample),
            Phase::Prime | Phase::Feed => n.sample - st.phase_steps % n.sample,
        };
        let np = self.m.sim.stats().particles as f64;
        self.chunk_steps = chunk;
        self.chunk_particles = np;
        self.chunk_start = Instant::now();
        let sim = &mut self.m.sim;
        sim.run(chunk).map_err(|e| crate::Error::Stopped {
            scenario: self.s.name.clone(),
            time: sim.time(),
            phase: st.phase.name().into(),
            message: e.to_string(),
        })?;
        st.phase_steps += chunk;
        st.particle_steps += np * chunk as f64;
        self.clock.steps_since += chunk;
        Ok(chunk)
    }

    /// Stage 4: the event the chunk led to; true when feeding has ended.
    fn phase_event(&mut self) -> crate::Result<bool> {
        match self.st.phase {
            Phase::Fill => Ok(false),
            Phase::Settle => {
                self.settled()?;
                Ok(false)
            }
            Phase::Prime => {
                self.primed()?;
                Ok(false)
            }
            Phase::Feed => self.sample(),
        }
    }

    /// Settling ends when the bed's kinetic energy falls below [`setup::SETTLED_KE_PER_MGD`]
    /// (checked at every sampling interval) or, with a warning, at the longest settle
    /// `settle_s`; then the screws and agitator start from the bed as it is.
    fn settled(&mut self) -> crate::Result<()> {
        let f = &self.s.fidelity;
        let ke = setup::kinetic_energy_per_mgd(&self.m.sim, f.particle_diameter_m);
        let settled = ke < setup::SETTLED_KE_PER_MGD;
        if !settled && self.st.phase_steps < self.n.settle {
            return Ok(());
        }
        if !settled {
            let _ = self.events.send(Event::Log(format!(
                "{}: the bed did not settle within settle_s = {} s (kinetic energy {ke:.3} M g d, \
                 criterion {} M g d); feeding starts from it as it is",
                self.s.name,
                f.settle_s,
                setup::SETTLED_KE_PER_MGD
            )));
        }
        self.st.settling = results::Settling {
            settle_s: self.st.phase_steps as f64 * f.dt_s,
            ke_per_mgd: ke,
            settled,
            prime_s: 0.0,
        };
        setup::start_feed(self.s, self.asm, &mut self.m, &mut self.st);
        self.snapshot(files::SETTLED, 0.0)?;
        if f.prime_max_s > 0.0 {
            self.st.phase = Phase::Prime;
        } else {
            self.snapshot(files::FEED_START, 0.0)?;
        }
        Ok(())
    }

    /// Priming ends when the outlet delivers a particle once the flights have advanced the
    /// fidelity's `prime_min_barrels` barrel lengths ([`scenario::earliest_prime_s`]; with 0,
    /// at the first exit) and, with `prime_min_g_rev`, once the last revolution's exits weigh
    /// that much ([`scenario::flowing`]): the catch scale is tared there, as in the
    /// experiments (tare, fill, prime, then measure).
    fn primed(&mut self) -> crate::Result<()> {
        let earliest = scenario::steps_of(
            scenario::earliest_prime_s(self.s, self.asm),
            self.s.fidelity.dt_s,
        );
        let rev_s = if self.s.screw_rpm > 0.0 {
            60.0 / self.s.screw_rpm
        } else {
            f64::INFINITY
        };
        let (st, f) = (&mut self.st, &self.s.fidelity);
        let log = self.m.sim.sink_log();
        let arrived = st.phase_steps >= earliest
            && log.len() > st.sink_seen
            && scenario::flowing(log, self.m.sim.time(), rev_s, f.prime_min_g_rev);
        // Exits so far are weighed with the priming: strays ahead of the conveyed front, or
        // the front's own first revolution, which ends it.
        st.prime_out_kg += log[st.sink_seen..].iter().map(|r| r.mass).sum::<f64>();
        st.sink_seen = log.len();
        if !arrived && st.phase_steps < self.n.prime_max {
            return Ok(());
        }
        if !arrived {
            let _ = self.events.send(Event::Log(format!(
                "{}: the outlet delivered no conveyed powder within prime_max_s = {} s \
                 ({:.2} g before it); measuring from here",
                self.s.name,
                f.prime_max_s,
                st.prime_out_kg * 1e3
            )));
        }
        st.settling.prime_s = st.phase_steps as f64 * f.dt_s;
        st.feed_start_s = self.m.sim.time();
        st.phase = Phase::Feed;
        st.phase_steps = 0;
        self.snapshot(files::FEED_START, 0.0)
    }

    /// One sample while feeding, sent to the front ends, with a snapshot at the times `vtk_s`
    /// chooses; true when the feeding time is over or the hopper is empty.
    fn sample(&mut self) -> crate::Result<bool> {
        summary::record(self.s, self.asm, &mut self.m, &mut self.st);
        let st = &mut self.st;
        st.feed_particle_steps += self.chunk_particles * self.chunk_steps as f64;
        st.feed_wall_seconds += self.chunk_start.elapsed().as_secs_f64();
        let last = st.samples.last().copied().unwrap_or_default();
        let _ = self.events.send(Event::Sample {
            index: self.index,
            time: last.time_s,
            mass_flow_kg_h: last.mass_flow_kg_h,
            fill_pct: last.fill_pct,
            feed_factor_g_rev: last.feed_factor_g_rev,
        });
        if st.phase_steps.is_multiple_of(self.n.snapshot) {
            let t = self.m.sim.time() - st.feed_start_s;
            self.snapshot(&files::snapshot_stem(t), t)?;
        }
        let st = &self.st;
        let net = st.mass_in_kg - st.prime_out_kg - st.scale.total();
        Ok(st.phase_steps >= self.n.feed || net <= 0.005 * st.mass_in_kg)
    }

    fn snapshot(&self, stem: &str, t: f64) -> crate::Result<()> {
        outputs::snapshot(
            self.s,
            self.asm,
            &self.m.sim,
            self.dir,
            self.outputs,
            stem,
            t,
        )
    }

    /// Stage 5: a checkpoint when the chunk crossed a multiple of the interval.
    fn checkpoint(&mut self, chunk: u64) -> crate::Result<()> {
        if self.m.sim.step_count() % self.n.checkpoint < chunk {
            self.st.factory_rng = self.m.factory.rng_state();
            self.st.wall_seconds = self.wall_seconds();
            write_checkpoint(&self.checkpoint, &self.key, &self.m, &self.st)?;
        }
        Ok(())
    }

    /// Stage 6: a progress event, at most every [`PROGRESS_EVERY_S`].
    fn progress(&mut self) {
        if self.clock.last_progress.elapsed().as_secs_f64() <= PROGRESS_EVERY_S {
            return;
        }
        // The wall time of every run of this scenario, the earlier ones before a resume
        // included, against the simulated time they made: a resumed run starts at t > 0.
        let elapsed = self.wall_seconds();
        let c = &mut self.clock;
        let np = self.chunk_particles;
        let rate = np * c.steps_since as f64 / c.rate_start.elapsed().as_secs_f64().max(1e-9);
        c.steps_since = 0;
        c.rate_start = Instant::now();
        let (f, st) = (&self.s.fidelity, &self.st);
        let t = self.m.sim.time();
        // Priming lasts until the first exit, which the estimate can only guess; once feeding
        // has begun the end is known.
        let estimate = super::scenario::expected_end_time(self.s, self.asm);
        let end = match st.phase {
            Phase::Feed => st.feed_start_s + f.feed_s,
            Phase::Prime => estimate.max(t + f.feed_s),
            _ => estimate,
        };
        let eta = if t > 0.0 {
            elapsed / t * (end - t).max(0.0)
        } else {
            f64::NAN
        };
        let _ = self.events.send(Event::Progress {
            index: self.index,
            sim_time: t,
            phase: st.phase.name().into(),
            particles: np as usize,
            particle_steps_per_s: rate,
            eta_s: eta,
            end_time: end,
        });
        c.last_progress = Instant::now();
    }

    /// Stage 7: the last snapshot, the summary and plots, the results written (summary
    /// last), the checkpoint removed.
    fn finish(mut self) -> crate::Result<ScenarioSummary> {
        self.st.wall_seconds = self.wall_seconds();
        let t_end = self.m.sim.time() - self.st.feed_start_s;
        self.snapshot(files::END, t_end)?;
        let summary = summary::summarize(self.s, self.asm, &self.m, &self.st);
        if self.outputs.plots {
            outputs::scenario_plots(self.s, self.asm, self.dir, &self.st.samples)?;
        }
        let file = SummaryFile {
            scenario: self.s.clone(),
            summary: summary.clone(),
            balance: summary::balance(&self.m, &self.st),
            settling: self.st.settling,
            engine: self.key,
        };
        results::write_scenario(self.dir, &self.st.samples, &self.st.scale, &file)
            .map_err(|(path, e)| crate::Error::io(&path, e))?;
        let _ = std::fs::remove_file(&self.checkpoint);
        Ok(summary)
    }
}
