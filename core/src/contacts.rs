//! Contact forces: the pair stage (every pair of the neighbour list evaluated once, in batches,
//! into a per-pair buffer), the wall stage (every particle–wall candidate likewise), and the
//! reduction that sums each particle's contributions in a fixed order.
//!
//! Because each pair's force is computed exactly once into its own slot and every particle sums
//! its slots in a fixed order (gravity, the pairs where it is j, its own pairs, its walls),
//! results do not depend on how rayon splits the work: 1 and 2 threads give bit-identical
//! trajectories. On one thread the pair stage adds each contact to its two particles as it is
//! computed ([`direct_init`], [`direct_walls`]): the pairs where a particle is j have lower
//! indices than its own, so it receives the same terms in the same order as from [`reduce`].

use crate::neighbors::NeighborList;
use crate::particles::ParticleStore;
use crate::wall_contacts::WallList;
use feedtwin_contact_sdk::vec3::{self, Vec3};
use feedtwin_contact_sdk::{ContactBatch, ContactLaw, ContactOutput};
use rayon::prelude::*;

/// Contacts per law call: large enough to amortise the call, small enough for L1.
pub const BATCH: usize = 64;
/// Pairs per parallel task.
pub(crate) const TASK: usize = 4096;

/// Per-contact results of one stage, one slot per list entry.
#[derive(Debug, Clone, Default)]
pub struct ForceBuffer {
    /// Force on i (N).
    pub force: Vec<Vec3>,
    /// Torque on i (N m), including the moment of the force.
    pub torque_i: Vec<Vec3>,
    /// Torque on j (N m), including the moment of the opposite force.
    pub torque_j: Vec<Vec3>,
    /// Signed normal force (N).
    pub f_normal: Vec<f64>,
    /// 1 while in contact.
    pub keep: Vec<u8>,
}

impl ForceBuffer {
    /// Resizes to `n` slots.
    pub fn resize(&mut self, n: usize) {
        // NOTE: grow to a little above n rather than by doubling: this buffer is the largest
        // per-pair allocation, and the list length changes by a few percent between builds.
        if n > self.force.capacity() {
            let extra = n + n / 16 - self.force.len();
            self.force.reserve_exact(extra);
            self.torque_i.reserve_exact(extra);
            self.torque_j.reserve_exact(extra);
            self.keep.reserve_exact(extra);
            self.f_normal.reserve_exact(extra);
        }
        self.force.resize(n, [0.0; 3]);
        self.torque_i.resize(n, [0.0; 3]);
        self.torque_j.resize(n, [0.0; 3]);
        self.keep.resize(n, 0);
        self.f_normal.resize(n, 0.0);
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.force.len() * (3 * 24 + 1) + 8 * self.f_normal.len()
    }

    /// Number of slots in contact.
    pub fn active(&self) -> usize {
        self.keep.iter().filter(|&&k| k != 0).count()
    }
}

/// The result of one pair: the torque on i, the force on i (j receives −force) and the torque
/// on j, laid out so the reduction reads (torque_i, force) for the particle's own pairs and
/// (force, torque_j) for the pairs where it is j, each a contiguous 48 bytes.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PairSlot {
    /// Torque on i (N m), including the moment of the force.
    pub torque_i: Vec3,
    /// Force on i (N).
    pub force: Vec3,
    /// Torque on j (N m), including the moment of the opposite force.
    pub torque_j: Vec3,
}

/// Per-pair results, one record per list entry, and the in-contact flags.
#[derive(Debug, Clone, Default)]
pub struct PairBuffer {
    /// Results.
    pub slot: Vec<PairSlot>,
    /// 1 while in contact.
    pub keep: Vec<u8>,
}

impl PairBuffer {
    /// Resizes to `n` slots, growing to a little above n rather than by doubling (the list
    /// length changes by a few percent between builds); every slot is marked possibly active,
    /// since after a build the slots belong to other pairs and the pair stage decides each one
    /// afresh (out-of-reach pairs then get their history cleared).
    pub fn reset(&mut self, n: usize) {
        if n > self.slot.capacity() {
            let extra = n + n / 16 - self.slot.len();
            self.slot.reserve_exact(extra);
            self.keep.reserve_exact(extra);
        }
        self.slot.resize(n, PairSlot::default());
        self.keep.clear();
        self.keep.resize(n, 1);
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.slot.len() * (std::mem::size_of::<PairSlot>() + 1)
    }

    /// Number of pairs in contact.
    pub fn active(&self) -> usize {
        self.keep.iter().filter(|&&k| k != 0).count()
    }
}

/// Columns of one batch, gathered on the stack.
pub(crate) struct Gather {
    pub(crate) delta: [f64; BATCH],
    pub(crate) normal: [Vec3; BATCH],
    pub(crate) v_rel: [Vec3; BATCH],
    pub(crate) w_rel: [Vec3; BATCH],
    pub(crate) r_eff: [f64; BATCH],
    pub(crate) m_eff: [f64; BATCH],
    pub(crate) arm_i: [f64; BATCH],
    pub(crate) arm_j: [f64; BATCH],
    pub(crate) inv_i: [f64; BATCH],
    pub(crate) inv_j: [f64; BATCH],
    pub(crate) pair: [u32; BATCH],
}

impl Gather {
    pub(crate) fn new() -> Self {
        Self {
            delta: [0.0; BATCH],
            normal: [[0.0; 3]; BATCH],
            v_rel: [[0.0; 3]; BATCH],
            w_rel: [[0.0; 3]; BATCH],
            r_eff: [0.0; BATCH],
            m_eff: [0.0; BATCH],
            arm_i: [0.0; BATCH],
            arm_j: [0.0; BATCH],
            inv_i: [0.0; BATCH],
            inv_j: [0.0; BATCH],
            pair: [0; BATCH],
        }
    }

    pub(crate) fn batch(&self, n: usize, dt: f64) -> ContactBatch<'_> {
        ContactBatch {
            delta: &self.delta[..n],
            normal: &self.normal[..n],
            v_rel: &self.v_rel[..n],
            w_rel: &self.w_rel[..n],
            r_eff: &self.r_eff[..n],
            m_eff: &self.m_eff[..n],
            arm_i: &self.arm_i[..n],
            arm_j: &self.arm_j[..n],
            inv_inertia_i: &self.inv_i[..n],
            inv_inertia_j: &self.inv_j[..n],
            pair: &self.pair[..n],
            dt,
        }
    }
}

/// The contacts of one batch that are within reach, packed: their slots in the task, their
/// history copied in, and the law's outputs before they are scattered back.
pub(crate) struct Compact {
    pub(crate) n: usize,
    stride: usize,
    pub(crate) slot: [u32; BATCH],
    pub(crate) row_i: [u32; BATCH],
    row_j: [u32; BATCH],
    history: Vec<f64>,
    pub(crate) force: [Vec3; BATCH],
    pub(crate) torque_i: [Vec3; BATCH],
    pub(crate) torque_j: [Vec3; BATCH],
    pub(crate) f_normal: [f64; BATCH],
    pub(crate) keep: [u8; BATCH],
}

impl Compact {
    pub(crate) fn new(stride: usize) -> Self {
        Self {
            n: 0,
            stride,
            slot: [0; BATCH],
            row_i: [0; BATCH],
            row_j: [0; BATCH],
            history: vec![0.0; BATCH * stride],
            force: [[0.0; 3]; BATCH],
            torque_i: [[0.0; 3]; BATCH],
            torque_j: [[0.0; 3]; BATCH],
            f_normal: [0.0; BATCH],
            keep: [0; BATCH],
        }
    }

    #[inline(always)]
    pub(crate) fn push(&mut self, slot: usize, i: usize, j: usize, h: &[f64]) {
        let k = self.n.min(BATCH - 1);
        self.slot[k] = slot as u32;
        self.row_i[k] = i as u32;
        self.row_j[k] = j as u32;
        copy_history(&mut self.history[k * self.stride..(k + 1) * self.stride], h);
        self.n += 1;
    }

    /// Evaluates the packed contacts with `g` as input; returns how many there are. The
    /// caller scatters the outputs, then calls [`Compact::scatter_history`] and
    /// [`Compact::clear`].
    pub(crate) fn compute(&mut self, g: &Gather, law: &dyn ContactLaw, dt: f64) -> usize {
        let n = self.n.min(BATCH);
        if n == 0 {
            return 0;
        }
        let mut out = ContactOutput {
            force: &mut self.force[..n],
            torque_i: &mut self.torque_i[..n],
            torque_j: &mut self.torque_j[..n],
            f_normal: &mut self.f_normal[..n],
            keep: &mut self.keep[..n],
        };
        law.compute(
            &g.batch(n, dt),
            &mut self.history[..n * self.stride],
            &mut out,
        );
        n
    }

    /// Copies the packed history back to slots `slot[k]` of `h`.
    #[inline(always)]
    pub(crate) fn scatter_history(&self, n: usize, h: &mut [f64]) {
        let st = self.stride;
        for k in 0..n {
            let q = self.slot[k] as usize;
            copy_history(
                &mut h[q * st..(q + 1) * st],
                &self.history[k * st..(k + 1) * st],
            );
        }
    }

    pub(crate) fn clear(&mut self) {
        self.n = 0;
    }

    /// Evaluates the packed pairs and scatters forces (with the moments of the force about
    /// each centre added to the torques), flags and history to their slots.
    fn flush(
        &mut self,
        g: &Gather,
        law: &dyn ContactLaw,
        dt: f64,
        slots: &mut [PairSlot],
        kp: &mut [u8],
        h: &mut [f64],
        direct: &mut Option<(&mut [Vec3], &mut [Vec3])>,
    ) {
        let n = self.compute(g, law, dt);
        for k in 0..n {
            let q = self.slot[k] as usize;
            let f = self.force[k];
            let nxf = vec3::cross(g.normal[k], f);
            slots[q] = PairSlot {
                torque_i: vec3::axpy(self.torque_i[k], -g.arm_i[k], nxf),
                force: f,
                torque_j: vec3::axpy(self.torque_j[k], -g.arm_j[k], nxf),
            };
            kp[q] = self.keep[k];
            if let Some((force, torque)) = direct.as_mut() {
                // In pair order, so each particle receives the same sums in the same order as
                // from `reduce` (module documentation).
                if self.keep[k] != 0 {
                    let r = slots[q];
                    let (i, j) = (self.row_i[k] as usize, self.row_j[k] as usize);
                    force[j] = vec3::sub(force[j], r.force);
                    torque[j] = vec3::add(torque[j], r.torque_j);
                    force[i] = vec3::add(force[i], r.force);
                    torque[i] = vec3::add(torque[i], r.torque_i);
                }
            }
        }
        self.scatter_history(n, h);
        self.clear();
    }
}

/// Copies a contact's few history slots without a call to `memcpy`, which a runtime length
/// would otherwise produce for every contact.
#[inline(always)]
fn copy_history(dst: &mut [f64], src: &[f64]) {
    match (dst.len(), src.len()) {
        (3, 3) => dst[..3].copy_from_slice(&src[..3]),
        (4, 4) => dst[..4].copy_from_slice(&src[..4]),
        (1, 1) => dst[0] = src[0],
        _ => dst.copy_from_slice(src),
    }
}

/// Packs centre and radius of every row, the only data the reach test of each listed pair
/// reads, into one 32-byte record.
pub fn pack_hot(store: &ParticleStore, hot: &mut Vec<[f64; 4]>) {
    hot.resize(store.len(), [0.0; 4]);
    hot.par_iter_mut()
        .zip(store.x.par_iter().zip(store.radius.par_iter()))
        .for_each(|(h, (x, &r))| {
            *h = [x[0], x[1], x[2], r];
        });
}

/// The slices of one parallel task of the pair stage: results, flags, history.
type TaskSlices<'a> = ((&'a mut [PairSlot], &'a mut [u8]), &'a mut [f64]);

/// Evaluates every pair of `list` into `buf` (sized to the list).
pub fn pair_stage(
    store: &ParticleStore,
    hot: &[[f64; 4]],
    list: &mut NeighborList,
    law: &dyn ContactLaw,
    n_species: usize,
    reach: f64,
    dt: f64,
    buf: &mut PairBuffer,
    mut direct: Option<(&mut [Vec3], &mut [Vec3])>,
) {
    let stride = list.stride;
    let js = &list.j;
    let starts = &list.start;
    let hist = &mut list.history;
    let PairBuffer { slot, keep } = buf;
    // NOTE: the particle columns re-sliced to one length, so one test of j against it
    // removes the bounds checks of every column access below.
    let np = hot.len();
    let (xv, xw) = (&store.v[..np], &store.omega[..np]);
    let (xm, xinv, xsp) = (
        &store.mass[..np],
        &store.inv_inertia[..np],
        &store.species[..np],
    );
    let task = |t: usize,
                ((fo, kp), h): TaskSlices<'_>,
                mut direct: Option<(&mut [Vec3], &mut [Vec3])>| {
        let base = t * TASK;
        let mut g = Gather::new();
        let mut c = Compact::new(stride);
        let n_task = fo.len();
        // Row of the task's first pair (the last row starting at or before it); then row by
        // row, so what belongs to i is loaded once per row.
        let end = base + n_task;
        let mut i = starts
            .partition_point(|&st| st as usize <= base)
            .saturating_sub(1);
        let mut p = base;
        while p < end && i < np {
            let row_end = (starts[i + 1] as usize).min(end);
            let hi = hot[i];
            let (vi0, wi, mi, inv_i, si) =
                (xv[i], xw[i], xm[i], xinv[i], xsp[i] as usize * n_species);
            let ri = hi[3];
            for (q, &j) in (p - base..row_end - base).zip(&js[p..row_end]) {
                let j = j as usize;
                if j >= np {
                    continue;
                }
                // NOTE: no alive test: removing a particle forces a rebuild that compacts it
                // away before the next force evaluation, so the list never holds one.
                debug_assert!(store.alive[i] != 0 && store.alive[j] != 0);
                let hj = hot[j];
                let d = [hi[0] - hj[0], hi[1] - hj[1], hi[2] - hj[2]];
                let rj = hj[3];
                let sum = ri + rj;
                let d2 = vec3::norm2(d);
                let lim = sum + reach;
                if d2 >= lim * lim || d2 == 0.0 {
                    // Out of reach: the law is not called; a contact that just ended loses
                    // its history here, as the law would have cleared it.
                    if kp[q] != 0 {
                        kp[q] = 0;
                        h[q * stride..(q + 1) * stride].fill(0.0);
                    }
                    continue;
                }
                // c.n < BATCH always (flushed when full); the min lets the compiler see it.
                let k = c.n.min(BATCH - 1);
                let dist = d2.sqrt();
                let delta = sum - dist;
                let nrm = vec3::scale(d, 1.0 / dist);
                let ai = ri - 0.5 * delta;
                let aj = rj - 0.5 * delta;
                let wj = xw[j];
                // Velocity of each surface at the contact point: v + ω × r, with r = −a_i n
                // on i and +a_j n on j.
                let vi = vec3::axpy(vi0, -ai, vec3::cross(wi, nrm));
                let vj = vec3::axpy(xv[j], aj, vec3::cross(wj, nrm));
                g.delta[k] = delta;
                g.normal[k] = nrm;
                g.v_rel[k] = vec3::sub(vi, vj);
                g.w_rel[k] = vec3::sub(wi, wj);
                g.r_eff[k] = ri * rj / sum;
                let mj = xm[j];
                g.m_eff[k] = mi * mj / (mi + mj);
                g.arm_i[k] = ai;
                g.arm_j[k] = aj;
                g.inv_i[k] = inv_i;
                g.inv_j[k] = xinv[j];
                g.pair[k] = (si + xsp[j] as usize) as u32;
                c.push(q, i, j, &h[q * stride..(q + 1) * stride]);
                if c.n == BATCH {
                    c.flush(&g, law, dt, fo, kp, h, &mut direct);
                }
            }
            p = row_end;
            i += 1;
        }
        c.flush(&g, law, dt, fo, kp, h, &mut direct);
    };
    if let Some((force, torque)) = direct.take() {
        // One thread: tasks in order, each contact added to its two particles at once.
        let hs: Box<dyn Iterator<Item = &mut [f64]>> = if stride > 0 {
            Box::new(hist.chunks_mut(TASK * stride))
        } else {
            Box::new(std::iter::repeat_with(|| &mut [][..]))
        };
        for (t, c) in slot
            .chunks_mut(TASK)
            .zip(keep.chunks_mut(TASK))
            .zip(hs)
            .enumerate()
        {
            task(t, c, Some((&mut *force, &mut *torque)));
        }
        return;
    }
    let it = slot.par_chunks_mut(TASK).zip(keep.par_chunks_mut(TASK));
    if stride > 0 {
        it.zip(hist.par_chunks_mut(TASK * stride))
            .enumerate()
            .for_each(|(t, c)| task(t, c, None));
    } else {
        // A law without history still gets a (empty) history slice per task.
        it.enumerate()
            .for_each(|(t, c)| task(t, (c, &mut [][..]), None));
    }
}

/// The force and torque columns before the direct (one-thread) pair stage: gravity on alive
/// particles, zero torque, in the state `reduce` starts each particle from.
pub fn direct_init(store: &mut ParticleStore, gravity: Vec3) {
    let ParticleStore {
        force,
        torque,
        mass,
        own_mass,
        clump,
        alive,
        ..
    } = store;
    for i in 0..force.len() {
        let m = if clump[i] == crate::particles::NO_CLUMP {
            mass[i]
        } else {
            own_mass[i]
        };
        force[i] = if alive[i] == 0 {
            [0.0; 3]
        } else {
            vec3::scale(gravity, m)
        };
        torque[i] = [0.0; 3];
    }
}

/// Adds the wall contributions after the direct pair stage, in the order `reduce` adds them.
pub fn direct_walls(store: &mut ParticleStore, walls: &WallList) {
    for e in 0..walls.len() {
        let i = walls.row[e] as usize;
        if store.alive[i] != 0 && walls.out.keep[e] != 0 {
            store.force[i] = vec3::add(store.force[i], walls.out.force[e]);
            store.torque[i] = vec3::add(store.torque[i], walls.out.torque_i[e]);
        }
    }
}

/// Sums every contribution into each particle's force and torque, in list order, and adds
/// gravity.
pub fn reduce(
    store: &mut ParticleStore,
    list: &NeighborList,
    pairs: &PairBuffer,
    walls: &WallList,
    gravity: Vec3,
) {
    const CHUNK: usize = 512;
    let ParticleStore {
        force,
        torque,
        mass,
        own_mass,
        clump,
        alive,
        ..
    } = store;
    let (mass, own_mass, clump, alive) = (&mass[..], &own_mass[..], &clump[..], &alive[..]);
    force
        .par_chunks_mut(CHUNK)
        .zip(torque.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(c, (fc, tc))| {
            let i0 = c * CHUNK;
            for (k, (f, t)) in fc.iter_mut().zip(tc.iter_mut()).enumerate() {
                let i = i0 + k;
                if alive[i] == 0 {
                    *f = [0.0; 3];
                    *t = [0.0; 3];
                    continue;
                }
                let m = if clump[i] == crate::particles::NO_CLUMP {
                    mass[i]
                } else {
                    own_mass[i]
                };
                let mut ff = vec3::scale(gravity, m);
                let mut tt = [0.0; 3];
                for &p in &list.t_pair[list.t_start[i] as usize..list.t_start[i + 1] as usize] {
                    let p = p as usize;
                    if pairs.keep[p] != 0 {
                        let r = &pairs.slot[p];
                        ff = vec3::sub(ff, r.force);
                        tt = vec3::add(tt, r.torque_j);
                    }
                }
                for p in list.start[i] as usize..list.start[i + 1] as usize {
                    if pairs.keep[p] != 0 {
                        let r = &pairs.slot[p];
                        ff = vec3::add(ff, r.force);
                        tt = vec3::add(tt, r.torque_i);
                    }
                }
                if !walls.start.is_empty() {
                    for e in walls.start[i] as usize..walls.start[i + 1] as usize {
                        if walls.out.keep[e] != 0 {
                            ff = vec3::add(ff, walls.out.force[e]);
                            tt = vec3::add(tt, walls.out.torque_i[e]);
                        }
                    }
                }
                *f = ff;
                *t = tt;
            }
        });
}
