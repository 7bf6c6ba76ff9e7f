//! The pair stage: every pair of the neighbour list evaluated once, in batches, with
//! Newton's third law, each contact added at once to the particles of its block and the next,
//! the rest held for the merge ([`crate::contacts`] describes the blocks).

use crate::contacts::batch::{BATCH, Compact, Gather};
use crate::neighbors::NeighborList;
use crate::particles::ParticleStore;
use feedtwin_contact_sdk::ContactLaw;
use feedtwin_contact_sdk::vec3::{self, Vec3};
use rayon::prelude::*;

/// The fewest entries per block of the pair stage: small enough that a feeder's few thousand
/// particles make several blocks for two threads to share (the quick feeder ran 20 % faster
/// on two threads with 1024 than with 4096), large enough that a block's partners stay mostly
/// within it and the next one.
pub(crate) const TASK: usize = 1024;
/// The pair stage aims at this many blocks, half in each phase: enough for a few threads to
/// balance, while a block stays wider than the partner range of sorted rows (no term was held
/// on the sheared box at 20 000 particles).
const PAIR_TASKS: usize = 16;

/// A contribution to a particle beyond the reach of the block that computed it, held until the merge.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Spill {
    /// Particle row.
    pub row: u32,
    /// Force (N).
    pub force: Vec3,
    /// Torque (N m).
    pub torque: Vec3,
}

/// Per-pair forces and in-contact flags, one per list entry, and the contributions held for
/// the merge.
#[derive(Debug, Clone, Default)]
pub struct PairBuffer {
    /// Force on i (N); j receives its opposite. Read by [`crate::Simulation::normal_force_sums`].
    pub force: Vec<Vec3>,
    /// 1 while in contact.
    pub keep: Vec<u8>,
    /// `spill[t][u]`: what block t holds for rows of block u beyond its reach, in pair order.
    pub(crate) spill: Vec<Vec<Vec<Spill>>>,
    /// `owned[t]..owned[t + 1]` are the rows of block t; the last entry is the row count.
    pub(crate) owned: Vec<u32>,
    /// The first list entry of each block; the last entry is the list length.
    first_pair: Vec<usize>,
    /// Fewest entries per block (0 = [`TASK`]).
    pub(crate) min_block: usize,
}

impl PairBuffer {
    /// Resizes to `n` slots, growing to a little above n rather than by doubling (the list
    /// length changes by a few percent between builds); every slot is marked possibly active,
    /// since after a build the slots belong to other pairs and the pair stage decides each one
    /// afresh (out-of-reach pairs then get their history cleared).
    pub fn reset(&mut self, n: usize) {
        if n > self.force.capacity() {
            let extra = n + n / 16 - self.force.len();
            self.force.reserve_exact(extra);
            self.keep.reserve_exact(extra);
        }
        self.force.resize(n, [0.0; 3]);
        self.keep.clear();
        self.keep.resize(n, 1);
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        let held: usize = self.spill.iter().flatten().map(|v| v.capacity()).sum();
        self.force.len() * (std::mem::size_of::<Vec3>() + 1)
            + held * std::mem::size_of::<Spill>()
            + 4 * self.owned.len()
    }

    /// Number of pairs in contact.
    pub fn active(&self) -> usize {
        self.keep.iter().filter(|&&k| k != 0).count()
    }

    /// Contributions held for the merge at the last pair stage.
    pub fn spilled(&self) -> usize {
        self.spill.iter().flatten().map(|v| v.len()).sum()
    }

    /// Cuts the list (row starts `starts`, `n_pairs` entries) over `n` rows into blocks of
    /// whole rows with about equal entries, and empties the held terms.
    fn prepare(&mut self, starts: &[u32], n_pairs: usize, n: usize) {
        let listed = starts.len().saturating_sub(1).min(n);
        let least = if self.min_block == 0 {
            TASK
        } else {
            self.min_block
        };
        let task_len = least.max(n_pairs.div_ceil(PAIR_TASKS));
        let blocks = n_pairs.div_ceil(task_len).max(1);
        self.owned.clear();
        self.owned.push(0);
        self.first_pair.clear();
        self.first_pair.push(0);
        for t in 1..blocks {
            let r = starts[..listed].partition_point(|&s| (s as usize) < t * task_len);
            self.owned.push(r as u32);
            self.first_pair.push(starts[r] as usize);
        }
        self.owned.push(n as u32);
        self.first_pair.push(n_pairs);
        self.spill.resize_with(blocks, Vec::new);
        for row in &mut self.spill {
            row.resize_with(blocks, Vec::new);
            row.iter_mut().for_each(Vec::clear);
        }
    }
}

/// Cuts `s` into consecutive pieces at `bounds` (ascending, relative to `bounds[0]`), times
/// `scale` elements per bound unit.
pub(crate) fn split_at_bounds<'a, T>(
    mut s: &'a mut [T],
    bounds: &[usize],
    scale: usize,
) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(bounds.len().saturating_sub(1));
    for w in bounds.windows(2) {
        let (a, rest) = std::mem::take(&mut s).split_at_mut((w[1] - w[0]) * scale);
        out.push(a);
        s = rest;
    }
    out
}

/// Where one block adds its contacts: the force and torque rows it writes (its own and the
/// next block's, from row `r0`), and the buffers for rows beyond.
struct Accum<'a> {
    r0: usize,
    force: &'a mut [Vec3],
    torque: &'a mut [Vec3],
    spill: &'a mut [Vec<Spill>],
    owned: &'a [u32],
    /// The owner of the last held term.
    last: usize,
}

impl Accum<'_> {
    /// Adds a contact to its particles, j first: −`f` and `tj` to j, `f` and `ti` to i. Row i
    /// is always the block's own (blocks hold whole rows); j may lie beyond the next block.
    #[inline(always)]
    fn add_pair(&mut self, i: usize, j: usize, f: Vec3, ti: Vec3, tj: Vec3) {
        let k = j.wrapping_sub(self.r0);
        if k < self.force.len() {
            self.force[k] = vec3::sub(self.force[k], f);
            self.torque[k] = vec3::add(self.torque[k], tj);
        } else {
            // x + (−f) rounds exactly as x − f, so a held term sums as a direct one would.
            self.hold(j, vec3::scale(f, -1.0), tj);
        }
        let k = i - self.r0;
        self.force[k] = vec3::add(self.force[k], f);
        self.torque[k] = vec3::add(self.torque[k], ti);
    }

    /// Keeps a term for the block that owns `row`. Consecutive terms mostly go to the same
    /// owner (the next rows in the sorted order), so the last owner is tried first.
    #[inline(never)]
    fn hold(&mut self, row: usize, f: Vec3, t: Vec3) {
        let (lo, hi) = (self.owned[self.last], self.owned[self.last + 1]);
        if !(lo as usize <= row && row < hi as usize) {
            self.last = self.owned.partition_point(|&s| s as usize <= row) - 1;
        }
        self.spill[self.last].push(Spill {
            row: row as u32,
            force: f,
            torque: t,
        });
    }
}

/// Evaluates the packed pairs of `c`, stores each force and flag in its slot, adds the contacts
/// (with the moments of the force about each centre in the torques) to their two particles
/// through `acc`, j first, in pair order, and scatters the history back.
fn flush(
    c: &mut Compact,
    g: &Gather,
    law: &dyn ContactLaw,
    dt: f64,
    fo: &mut [Vec3],
    kp: &mut [u8],
    h: &mut [f64],
    acc: &mut Accum<'_>,
) {
    let n = c.compute(g, law, dt);
    for k in 0..n {
        let (_, f) = c.store_force(k, fo, kp);
        if c.keep[k] != 0 {
            let nxf = vec3::cross(g.normal[k], f);
            let (i, j) = (c.row_i[k] as usize, c.row_j[k] as usize);
            acc.add_pair(
                i,
                j,
                f,
                vec3::axpy(c.torque_i[k], -g.arm_i[k], nxf),
                vec3::axpy(c.torque_j[k], -g.arm_j[k], nxf),
            );
        }
    }
    c.scatter_history(n, h);
    c.clear();
}

/// Spacing (m) of the places where [`prepare`] puts taken particles for the pair stage: far
/// beyond any domain and any contact's reach.
const TAKEN_AT: f64 = 1.0e6;

/// Packs centre and radius of every row, the only data the reach test of each listed pair
/// reads, into one 32-byte record; and starts every particle's force from its weight (zero for
/// removed rows) and its torque from zero, as the sum of [`pair_stage`] and [`crate::contacts::merge`] begins.
pub fn prepare(store: &mut ParticleStore, hot: &mut Vec<[f64; 4]>, gravity: Vec3) {
    hot.resize(store.len(), [0.0; 4]);
    let ParticleStore {
        x,
        radius,
        force,
        torque,
        mass,
        own_mass,
        clump,
        alive,
        ..
    } = store;
    hot.par_iter_mut()
        .enumerate()
        .zip(x.par_iter().zip(radius.par_iter()))
        .zip(force.par_iter_mut().zip(torque.par_iter_mut()))
        .zip(mass.par_iter().zip(own_mass.par_iter()))
        .zip(clump.par_iter().zip(alive.par_iter()))
        .with_min_len(1024)
        .for_each(|(((((k, h), (x, &r)), (f, t)), (&m, &om)), (&c, &a))| {
            // A particle a sink took stays in the list until the next rebuild; the pair stage
            // sees it far out of everyone's reach (each at its own place, so two taken ones do
            // not meet either), which is what compacting it away would give.
            *h = if a == 0 {
                [TAKEN_AT * (k + 1) as f64, 0.0, 0.0, r]
            } else {
                [x[0], x[1], x[2], r]
            };
            let m = if c == crate::particles::NO_CLUMP {
                m
            } else {
                om
            };
            *f = if a == 0 {
                [0.0; 3]
            } else {
                vec3::scale(gravity, m)
            };
            *t = [0.0; 3];
        });
}

/// The slices of one block of the pair stage: forces, flags, history, and where its contacts
/// are added.
type TaskSlices<'a> = (&'a mut [Vec3], &'a mut [u8], &'a mut [f64], Accum<'a>);

/// Evaluates every pair of `list` into `buf` (sized to the list) and adds each contact to the
/// `force` and `torque` columns (started by [`prepare`]) of its two particles when its block
/// reaches them, holding the rest for [`crate::contacts::merge`]. `store`'s own force and torque columns are not read.
#[allow(clippy::too_many_arguments)]
pub fn pair_stage(
    store: &ParticleStore,
    hot: &[[f64; 4]],
    list: &mut NeighborList,
    law: &dyn ContactLaw,
    n_species: usize,
    reach: f64,
    dt: f64,
    buf: &mut PairBuffer,
    force: &mut [Vec3],
    torque: &mut [Vec3],
) {
    let stride = list.stride;
    let js = &list.j;
    let starts = &list.start;
    let hist = &mut list.history;
    buf.prepare(starts, js.len(), force.len());
    let PairBuffer {
        force: pf,
        keep,
        spill,
        owned,
        first_pair,
        ..
    } = buf;
    // NOTE: the particle columns re-sliced to one length, so one test of j against it
    // removes the bounds checks of every column access below.
    let np = hot.len();
    let (xv, xw) = (&store.v[..np], &store.omega[..np]);
    let (xm, xinv, xsp) = (
        &store.mass[..np],
        &store.inv_inertia[..np],
        &store.species[..np],
    );
    let blocks = spill.len();
    let rows: Vec<usize> = owned.iter().map(|&r| r as usize).collect();
    let owned = &owned[..];
    // Per block: its entries' forces, flags and history, and its held terms.
    let mut per_block: Vec<_> = split_at_bounds(pf, first_pair, 1)
        .into_iter()
        .zip(split_at_bounds(keep, first_pair, 1))
        .zip(split_at_bounds(hist, first_pair, stride))
        .zip(spill.iter_mut())
        .map(Some)
        .collect();
    let listed = starts.len().saturating_sub(1);
    let task = |b: usize, (fo, kp, h, mut acc): TaskSlices<'_>| {
        let base = first_pair[b];
        let mut g = Gather::new();
        let mut c = Compact::new(stride);
        // Row by row, so what belongs to i is loaded once per row.
        for i in rows[b]..rows[b + 1].min(listed) {
            let (p, row_end) = (starts[i] as usize, starts[i + 1] as usize);
            let hi = hot[i];
            let (vi0, wi, mi, inv_i, si) =
                (xv[i], xw[i], xm[i], xinv[i], xsp[i] as usize * n_species);
            let ri = hi[3];
            for (q, &j) in (p - base..row_end - base).zip(&js[p..row_end]) {
                let j = j as usize;
                if j >= np {
                    continue;
                }
                // NOTE: no alive test: `prepare` puts a taken particle out of reach.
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
                    flush(&mut c, &g, law, dt, fo, kp, h, &mut acc);
                }
            }
        }
        flush(&mut c, &g, law, dt, fo, kp, h, &mut acc);
    };
    // Even blocks, then odd ones: a block writes its own rows and the next block's (where
    // most of its partners are, the rows being spatially sorted), so the blocks of one phase
    // never write the same row. The order of every particle's terms is thus fixed by the
    // blocks, whatever runs where.
    for parity in 0..2 {
        let ids: Vec<usize> = (parity..blocks).step_by(2).collect();
        let mut bounds: Vec<usize> = ids.iter().map(|&b| rows[b]).collect();
        bounds.push(rows[blocks]);
        let from = bounds[0];
        let jobs: Vec<(usize, TaskSlices<'_>)> = ids
            .iter()
            .zip(split_at_bounds(&mut force[from..], &bounds, 1))
            .zip(split_at_bounds(&mut torque[from..], &bounds, 1))
            .map(|((&b, f), tq)| {
                let (((fo, kp), h), sp) = per_block[b].take().expect("each block runs once");
                let acc = Accum {
                    r0: rows[b],
                    force: f,
                    torque: tq,
                    spill: sp,
                    owned,
                    last: 0,
                };
                (b, (fo, kp, h, acc))
            })
            .collect();
        jobs.into_par_iter()
            .with_max_len(1)
            .for_each(|(b, sl)| task(b, sl));
    }
}
