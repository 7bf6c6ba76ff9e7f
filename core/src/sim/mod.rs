//! The simulation: its state, its bodies and sinks, and [`Simulation::step`], the numbered
//! list of stages each step runs; set-up is [`builder::SimulationBuilder`], and inserting,
//! removing and re-tagging particles is in `population`.

use crate::clumps::{ClumpSet, ClumpTemplate, MassProperties};
use crate::contacts::walls::WallList;
use crate::contacts::walls::stage::{wall_forces, wall_geometry};
use crate::contacts::{self, PairBuffer};
use crate::error::Error;
use crate::guards::{self, At, Limits};
use crate::integrate::{first_half, first_half_scanned, second_half, second_half_checked};
use crate::neighbors::{CellGrid, NeighborList};
use crate::particles::ParticleStore;
use crate::sink::{self, Sink, SinkRecord};
use crate::timing::{Phase, PhaseTimes};
use crate::walls::{Body, BodyHandle, Motion};
use crate::{Aabb, sort};
use feedtwin_contact_sdk::vec3::{self, Vec3};
use feedtwin_contact_sdk::{ContactLaw, MaterialTable};
use std::sync::Arc;

pub mod builder;
mod population;

/// The wall rows' skin as a share of the pair skin. A wall row tracks its own particle's
/// motion and the surfaces' near it, so it can be thinner than the pair skin (which covers two
/// moving particles): fewer entries to test each step against more row refreshes; on the
/// feeder benchmark 0.3 to 0.5 took the fewest instructions per step.
const WALL_SKIN: f64 = 0.4;

/// Figures of the run so far.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepStats {
    /// Steps taken.
    pub steps: u64,
    /// Neighbour-list builds.
    pub rebuilds: u64,
    /// Pairs in the list.
    pub pairs: usize,
    /// Pairs in contact.
    pub contacts: usize,
    /// Particle–wall entries in contact.
    pub wall_contacts: usize,
    /// Contact terms the last pair stage held for a particle beyond its block's reach (two per
    /// contact at most): the merge's work.
    pub held_terms: usize,
    /// Alive spheres.
    pub particles: usize,
    /// Bytes held by the particle store, lists and buffers.
    pub bytes: usize,
}

/// A DEM simulation.
pub struct Simulation {
    pub(crate) store: ParticleStore,
    pub(crate) clumps: ClumpSet,
    pub(crate) bodies: Vec<Body>,
    law: Arc<dyn ContactLaw>,
    materials: MaterialTable,
    pub(crate) list: NeighborList,
    pairs: PairBuffer,
    pub(crate) walls: WallList,
    domain: Aabb,
    gravity: Vec3,
    dt: f64,
    skin: f64,
    reach: f64,
    pub(crate) time: f64,
    pub(crate) step: u64,
    pub(crate) rebuilds: u64,
    sort_every: u32,
    pub(crate) need_rebuild: bool,
    /// Every wall row must be rebuilt at the next build (particles inserted, bodies changed).
    pub(crate) walls_stale: bool,
    pub(crate) forces_valid: bool,
    dt_checked: bool,
    sinks: Vec<Sink>,
    pub(crate) sink_log: Vec<SinkRecord>,
    limits: Limits,
    pub(crate) t_build: f64,
    /// The skin of the last build (m).
    pub(crate) skin_used: f64,
    pool: Option<Arc<rayon::ThreadPool>>,
    templates: Vec<(ClumpTemplate, MassProperties)>,
    /// Centre and radius per row, packed for the pair stage.
    hot: Vec<[f64; 4]>,
    /// Wall-clock time per stage, when switched on.
    timing: PhaseTimes,
    /// Per body, the force and torque the particles exert on it in the last force evaluation.
    loads: Vec<(Vec3, Vec3)>,
}

impl Simulation {
    /// The particle columns.
    pub fn particles(&self) -> &ParticleStore {
        &self.store
    }
    /// The clumps.
    pub fn clumps(&self) -> &ClumpSet {
        &self.clumps
    }
    /// The wall bodies.
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }
    /// A body by handle, to change its shape, motion or angle; the lists are rebuilt before
    /// the next force evaluation, since any of these can move the surface.
    pub fn body_mut(&mut self, h: BodyHandle) -> &mut Body {
        self.need_rebuild = true;
        self.walls_stale = true;
        &mut self.bodies[h.0 as usize]
    }
    /// The material table.
    pub fn materials(&self) -> &MaterialTable {
        &self.materials
    }
    /// The contact law.
    pub fn law(&self) -> &dyn ContactLaw {
        &*self.law
    }
    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.time
    }
    /// Steps taken.
    pub fn step_count(&self) -> u64 {
        self.step
    }
    /// Time step (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// The domain.
    pub fn domain(&self) -> &Aabb {
        &self.domain
    }
    /// Gravity (m/s²).
    pub fn gravity(&self) -> Vec3 {
        self.gravity
    }
    /// Everything sinks have taken, in order of removal.
    pub fn sink_log(&self) -> &[SinkRecord] {
        &self.sink_log
    }

    /// Adds a wall body.
    pub fn add_body(&mut self, mut body: Body) -> Result<BodyHandle, Error> {
        if body.species as usize >= self.materials.len() {
            return Err(Error::UnknownSpecies {
                index: body.species as usize,
                count: self.materials.len(),
            });
        }
        body.prepare(&self.domain);
        let a = body.angle;
        body.set_angle(a);
        body.helix_base = (a, body.shift, self.step);
        self.bodies.push(body);
        self.loads.push(([0.0; 3], [0.0; 3]));
        self.need_rebuild = true;
        self.walls_stale = true;
        self.forces_valid = false;
        Ok(BodyHandle(self.bodies.len() as u16 - 1))
    }

    /// Sets the angular speed of a rotating body (rad/s).
    pub fn set_body_speed(&mut self, h: BodyHandle, omega: f64) {
        if let Motion::Rotating { omega: w, .. } = &mut self.bodies[h.0 as usize].motion {
            *w = omega;
            // The wall rows' motion bounds assume the speed of their refresh.
            self.need_rebuild = true;
            self.walls_stale = true;
        }
    }

    /// Sets the angular and axial speeds of a helical body (rad/s, m/s) from now on; its pose
    /// then advances from the present one as ω t and v t.
    pub fn set_helical_speed(&mut self, h: BodyHandle, omega: f64, axial_speed: f64) {
        let step = self.step;
        let b = &mut self.bodies[h.0 as usize];
        if let Motion::Helical {
            omega: w,
            axial_speed: v,
            ..
        } = &mut b.motion
        {
            (*w, *v) = (omega, axial_speed);
            b.helix_base = (b.angle, b.shift, step);
            self.need_rebuild = true;
            self.walls_stale = true;
        }
    }

    /// The force and torque (N, N·m) the particles exerted on body `h` in the last force
    /// evaluation: minus the sum of its wall contacts' forces on the particles, and the sum of
    /// (contact point − axis point) × that reaction plus the contacts' couples on the wall,
    /// about the body's axis point now (a helical body's moved origin; the world origin for a
    /// body without an axis). Summed in wall-list order, so it does not depend on the thread
    /// count.
    pub fn body_load(&self, h: BodyHandle) -> (Vec3, Vec3) {
        self.loads[h.0 as usize]
    }

    /// Sums [`Simulation::body_load`] for every body, one pass over the wall entries in list
    /// order.
    fn sum_body_loads(&mut self) {
        for l in &mut self.loads {
            *l = ([0.0; 3], [0.0; 3]);
        }
        if self.loads.is_empty() {
            return;
        }
        let origins: Vec<Vec3> = self
            .bodies
            .iter()
            .map(|b| b.axis_now().map_or([0.0; 3], |(o, _)| o))
            .collect();
        let w = &self.walls;
        for e in 0..w.len() {
            if w.out.keep[e] == 0 || self.store.alive[w.row[e] as usize] == 0 {
                continue;
            }
            let b = w.body[e] as usize;
            let f = vec3::neg(w.out.force[e]);
            let arm = vec3::sub(w.point[e], origins[b]);
            let (lf, lt) = &mut self.loads[b];
            *lf = vec3::add(*lf, f);
            *lt = vec3::add(*lt, vec3::add(vec3::cross(arm, f), w.out.torque_j[e]));
        }
    }

    /// Adds a sink; returns its index.
    pub fn add_sink(&mut self, sink: Sink) -> usize {
        self.sinks.push(sink);
        self.sinks.len() - 1
    }

    /// Checks the time step against the Rayleigh time of every species present.
    pub fn check_time_step(&mut self) -> Result<(), Error> {
        guards::time_step(&self.store, &self.materials, self.dt, &self.limits)?;
        self.dt_checked = true;
        Ok(())
    }

    /// The time and step the guards name.
    fn at(&self) -> At {
        At {
            time: self.time,
            step: self.step,
        }
    }

    fn max_radius(&self) -> f64 {
        (0..self.store.len())
            .filter(|&k| self.store.alive[k] != 0)
            .map(|k| self.store.radius[k])
            .fold(0.0, f64::max)
    }

    fn effective_skin(&self) -> f64 {
        if self.skin > 0.0 {
            self.skin
        } else {
            0.4 * self.max_radius()
        }
    }

    fn with_pool<R: Send>(&mut self, f: impl FnOnce(&mut Self) -> R + Send) -> R {
        match self.pool.clone() {
            Some(p) => p.install(|| f(self)),
            None => f(self),
        }
    }

    /// Advances `n` steps; stops at the first guard that trips.
    pub fn run(&mut self, n: u64) -> Result<(), Error> {
        self.with_pool(|s| {
            for _ in 0..n {
                s.step_inner()?;
            }
            Ok(())
        })
    }

    /// Advances one step. The stages, in order:
    ///
    /// 1. first half of velocity Verlet: half kick with last step's forces, drift, free
    ///    rotation of clumps;
    /// 2. bodies advance their angles (helical bodies their angle and shift, from the step
    ///    count); time advances;
    /// 3. sinks take the particles that entered them (logged; out of every contact from now
    ///    on, compacted away at the next rebuild, which they do not force);
    /// 4. guards: particles outside the domain; rebuild the neighbour list (with spatial
    ///    sorting from time to time) if the two largest displacements sum to more than the
    ///    skin; refresh the wall rows whose own bound has passed the wall skin;
    /// 5. contact forces, from each particle's weight: pair stage in blocks of whole rows
    ///    (even blocks, then odd), wall stage, the merge of held terms and wall terms in a
    ///    fixed order ([`crate::contacts`]), clump totals;
    /// 6. second half kick;
    /// 7. guards: non-finite and runaway states.
    ///
    /// Without clumps the scan of stage 4 runs inside stage 1 and the fast test of stage 7
    /// inside stage 6, row by row, with the same tests and exact reductions, so the step is
    /// the same bit for bit (the scan is redone in its place when a sink has taken a row).
    pub fn step(&mut self) -> Result<(), Error> {
        self.with_pool(|s| s.step_inner())
    }

    /// Makes sure forces for the current state exist (the first half kick needs them).
    fn prime(&mut self) -> Result<(), Error> {
        if !self.dt_checked {
            // NOTE: callers check the time step before stepping (studies and tests do); step()
            // re-checks so a forgotten call cannot run an unresolved step.
            self.check_time_step()?;
        }
        if !self.forces_valid {
            self.timing.start();
            guards::domain(&self.store, self.domain, self.at())?;
            self.rebuild();
            self.timing.lap(Phase::Rebuild);
            self.walls
                .refresh_due(&self.store, &self.bodies, self.step, self.dt);
            self.timing.lap(Phase::WallRefresh);
            self.compute_forces();
            self.forces_valid = true;
        }
        Ok(())
    }

    fn step_inner(&mut self) -> Result<(), Error> {
        self.prime()?;
        let dt = self.dt;
        self.timing.start();
        // 1. half kick + drift; without clumps, with the scan of stage 4 done on the way.
        let fused = self.clumps.clumps.is_empty();
        let scan = if fused {
            Some(first_half_scanned(&mut self.store, dt, &self.domain))
        } else {
            first_half(&mut self.store, dt);
            self.clumps.first_half(&mut self.store, dt);
            None
        };
        // 2. bodies and time.
        for b in &mut self.bodies {
            match b.motion {
                Motion::Rotating { omega, .. } => {
                    let a = b.angle + omega * dt;
                    b.set_angle(a);
                }
                Motion::Helical { .. } => b.advance_helix(self.step + 1, dt),
                Motion::Static | Motion::SurfaceVelocity { .. } => {}
            }
        }
        self.step += 1;
        self.time = self.step as f64 * dt;
        self.timing.lap(Phase::FirstHalf);
        // 3. sinks.
        let taken = sink::apply(
            &self.sinks,
            &mut self.store,
            &mut self.clumps,
            self.time,
            &mut self.sink_log,
        );
        self.timing.lap(Phase::Sinks);
        // 4. domain and rebuild. The scan of the first half skips no row a sink has taken
        // since, so it stands only when none was taken.
        let (mut d1, d2) = match scan {
            Some(s) if taken == 0 => guards::scanned(&self.store, self.domain, self.at(), s)?,
            _ => guards::scan_positions(&self.store, self.domain, self.at())?,
        };
        self.timing.lap(Phase::Scan);
        // A pair's gap shrinks by at most the two particles' displacements, so the list holds
        // while the two largest sum to less than the skin; walls refresh their own rows.
        if self.need_rebuild || d1 + d2 > self.skin_used {
            self.rebuild();
            d1 = 0.0;
        }
        self.timing.lap(Phase::Rebuild);
        if self.walls.may_be_due(d1, self.step) {
            self.walls
                .refresh_due(&self.store, &self.bodies, self.step, self.dt);
        }
        self.timing.lap(Phase::WallRefresh);
        // 5. forces.
        self.compute_forces();
        // 6. second half kick; without clumps, with the fast test of stage 7 on the way.
        let lim = self.limits.runaway_fraction;
        let bad = if fused {
            Some(second_half_checked(
                &mut self.store,
                dt,
                guards::speed_limit2(dt, lim),
            ))
        } else {
            second_half(&mut self.store, dt);
            self.clumps.second_half(&mut self.store, dt);
            None
        };
        self.timing.lap(Phase::SecondHalf);
        // 7. guards.
        let r = match bad {
            Some(false) => Ok(()),
            Some(true) => guards::name_bad(&self.store, dt, lim, self.at()),
            None => guards::state(&self.store, dt, lim, self.at()),
        };
        self.timing.lap(Phase::Guards);
        r
    }

    /// Wall-clock time per stage since timing was switched on.
    pub fn phase_times(&self) -> &PhaseTimes {
        &self.timing
    }
    /// Sets the fewest list entries per block of the pair stage (default 1024). The blocks fix
    /// the order in which each particle's contact terms are summed, so a different size
    /// gives the same forces to rounding, not bit for bit; tests use small blocks to make a
    /// small bed run many blocks and hold terms across them.
    #[doc(hidden)]
    pub fn set_pair_block(&mut self, entries: usize) {
        self.pairs.min_block = entries;
    }
    /// Switches the per-stage clock on or off, and zeroes it.
    pub fn time_phases(&mut self, on: bool) {
        self.timing.set(on);
        self.timing.clear();
    }

    /// Rebuilds the neighbour list now (sorting if due), and the wall list if stale (the
    /// wall rows otherwise follow the sort and refresh on their own).
    pub(crate) fn rebuild(&mut self) {
        let skin = self.effective_skin();
        self.skin_used = skin;
        let rmax = self.max_radius();
        self.reach = self.law.reach(rmax);
        let range = self.reach + skin;
        let cell = 2.0 * rmax + range;
        let mut grid = CellGrid::build(&self.store, &self.domain, cell.max(1e-12));
        let any_dead = self.store.alive.contains(&0);
        let sort_due = self.sort_every > 0 && self.rebuilds.is_multiple_of(self.sort_every as u64);
        if any_dead || sort_due {
            let order = sort::by_cells(&mut self.store, &grid);
            if !self.walls_stale {
                self.walls.permute(&order, &self.store);
            }
            grid = CellGrid::build(&self.store, &self.domain, cell.max(1e-12));
        }
        let stride = self.law.history_len();
        self.list.rebuild(&self.store, &grid, range, stride);
        self.pairs.reset(self.list.len());
        if self.walls_stale {
            for b in &mut self.bodies {
                b.prepare(&self.domain);
            }
            self.walls.rebuild(
                &self.store,
                &self.bodies,
                self.reach,
                WALL_SKIN * skin,
                stride,
                self.step,
                self.dt,
            );
            self.walls_stale = false;
        }
        self.store.x_build.copy_from_slice(&self.store.x);
        self.walls.reset_slack(&self.store, self.step);
        self.t_build = self.time;
        self.rebuilds += 1;
        self.need_rebuild = false;
    }

    fn compute_forces(&mut self) {
        let ns = self.materials.len();
        contacts::prepare(&mut self.store, &mut self.hot, self.gravity);
        self.timing.lap(Phase::Pack);
        let mut force = std::mem::take(&mut self.store.force);
        let mut torque = std::mem::take(&mut self.store.torque);
        contacts::pair_stage(
            &self.store,
            &self.hot,
            &mut self.list,
            &*self.law,
            ns,
            self.reach,
            self.dt,
            &mut self.pairs,
            &mut force,
            &mut torque,
        );
        self.store.force = force;
        self.store.torque = torque;
        self.timing.lap(Phase::Pairs);
        wall_geometry(
            &self.store,
            &self.bodies,
            &mut self.walls,
            self.reach,
            self.dt,
            self.step,
        );
        self.timing.lap(Phase::WallGeometry);
        wall_forces(
            &self.store,
            &self.bodies,
            &mut self.walls,
            &*self.law,
            ns,
            self.dt,
        );
        self.timing.lap(Phase::Walls);
        contacts::merge(&mut self.store, &self.pairs, &self.walls);
        self.sum_body_loads();
        self.timing.lap(Phase::Merge);
        self.clumps.gather(&self.store);
        self.timing.lap(Phase::Clumps);
    }

    /// Figures of the run so far.
    pub fn stats(&self) -> StepStats {
        let st = &self.store;
        let store_bytes =
            st.len() * (4 + 4 + 4 + 7 * 24 + 5 * 8 + 2 + 1 + 32) + 4 * st.index_of.len();
        StepStats {
            steps: self.step,
            rebuilds: self.rebuilds,
            pairs: self.list.len(),
            contacts: self.pairs.active(),
            wall_contacts: self.walls.out.active(),
            held_terms: self.pairs.spilled(),
            particles: st.alive_count(),
            bytes: store_bytes + self.list.bytes() + self.pairs.bytes() + self.walls.bytes(),
        }
    }

    /// Kinetic energy of all particles and clumps (J).
    pub fn kinetic_energy(&self) -> f64 {
        self.store.kinetic_energy_free() + self.clumps.kinetic_energy()
    }

    /// Seed Eq. 15: the sum of the signed normal contact forces on each row (N, compressive
    /// positive), over its particle pairs and walls in this step. A pair's normal force is
    /// F·n, exact because the tangential force is perpendicular to n.
    pub fn normal_force_sums(&self) -> Vec<f64> {
        let st = &self.store;
        let mut out = vec![0.0; st.len()];
        for i in 0..st.len() {
            for p in self.list.start[i] as usize..self.list.start[i + 1] as usize {
                if self.pairs.keep.get(p).copied().unwrap_or(0) == 0 {
                    continue;
                }
                let j = self.list.j[p] as usize;
                let d = vec3::sub(st.x[i], st.x[j]);
                let f = vec3::dot(self.pairs.force[p], d) / vec3::norm(d);
                out[i] += f;
                out[j] += f;
            }
        }
        for (row, _, f) in self.wall_contacts() {
            out[row] += f;
        }
        out
    }

    /// Recomputes what a checkpoint does not store (the pair buffer, the reach).
    /// Completes a restore; `skins` are the pair and wall skins the restored lists were built
    /// with (they cover only those until the next rebuild takes this simulation's own).
    pub(crate) fn after_restore(&mut self, skins: (f64, f64)) {
        self.pairs.reset(self.list.len());
        self.reach = self.law.reach(self.max_radius());
        (self.skin_used, self.walls.skin) = skins;
        self.walls.reach = self.reach;
        self.walls.reset_slack(&self.store, self.step);
        // The bodies' cached bounds are configuration, not state.
        let domain = self.domain;
        for b in &mut self.bodies {
            b.prepare(&domain);
        }
        self.dt_checked = false;
    }

    /// The pairs (rows i < j) whose surface gap is below `range`, found from the current
    /// neighbour list (for testing the list against a brute-force search; `range` must not
    /// exceed the skin).
    pub fn neighbor_pairs_now(&self, range: f64) -> Vec<(u32, u32)> {
        let st = &self.store;
        let mut out = Vec::new();
        for i in 0..st.len() {
            if st.alive[i] == 0 {
                continue;
            }
            for p in self.list.start[i] as usize..self.list.start[i + 1] as usize {
                let j = self.list.j[p] as usize;
                let cut = st.radius[i] + st.radius[j] + range;
                if st.alive[j] != 0 && vec3::norm2(vec3::sub(st.x[i], st.x[j])) < cut * cut {
                    out.push((i as u32, j as u32));
                }
            }
        }
        out
    }

    /// The history stride of the law (slots per contact).
    pub fn history_len(&self) -> usize {
        self.law.history_len()
    }

    /// Signed normal force (N) of every wall entry and its row, this step (for sensors).
    pub fn wall_contacts(&self) -> impl Iterator<Item = (usize, u16, f64)> + '_ {
        (0..self.walls.len())
            .filter(|&e| self.walls.out.keep[e] != 0)
            .map(|e| {
                (
                    self.walls.row[e] as usize,
                    self.walls.body[e],
                    self.walls.out.f_normal[e],
                )
            })
    }
}
