//! Contact forces: the pair stage (every pair of the neighbour list evaluated once, in batches,
//! into a per-pair buffer), the wall stage (every particle–wall candidate likewise), and the
//! reduction that sums each particle's contributions in a fixed order.
//!
//! Because each pair's force is computed exactly once into its own slot and every particle sums
//! its slots in list order, results do not depend on how rayon splits the work: 1 and 2 threads
//! give bit-identical trajectories.

use crate::neighbors::NeighborList;
use crate::particles::ParticleStore;
use crate::walls::{Body, Shape, mesh::Feature};
use feedtwin_contact_sdk::vec3::{self, Vec3};
use feedtwin_contact_sdk::{ContactBatch, ContactLaw, ContactOutput};
use rayon::prelude::*;

/// Contacts per law call: large enough to amortise the call, small enough for L1.
pub const BATCH: usize = 64;
/// Pairs per parallel task.
const TASK: usize = 4096;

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
        self.force.resize(n, [0.0; 3]);
        self.torque_i.resize(n, [0.0; 3]);
        self.torque_j.resize(n, [0.0; 3]);
        self.f_normal.resize(n, 0.0);
        self.keep.resize(n, 0);
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.force.len() * (3 * 24 + 8 + 1)
    }

    /// Number of slots in contact.
    pub fn active(&self) -> usize {
        self.keep.iter().filter(|&&k| k != 0).count()
    }
}

/// Columns of one batch, gathered on the stack.
struct Gather {
    delta: [f64; BATCH],
    normal: [Vec3; BATCH],
    v_rel: [Vec3; BATCH],
    w_rel: [Vec3; BATCH],
    r_eff: [f64; BATCH],
    m_eff: [f64; BATCH],
    arm_i: [f64; BATCH],
    arm_j: [f64; BATCH],
    inv_i: [f64; BATCH],
    inv_j: [f64; BATCH],
    pair: [u32; BATCH],
}

impl Gather {
    fn new() -> Self {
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

    #[inline(always)]
    fn skip(&mut self, k: usize) {
        self.delta[k] = f64::NEG_INFINITY;
        self.normal[k] = [0.0, 0.0, 1.0];
        self.v_rel[k] = [0.0; 3];
        self.w_rel[k] = [0.0; 3];
        self.r_eff[k] = 1.0;
        self.m_eff[k] = 1.0;
        self.arm_i[k] = 0.0;
        self.arm_j[k] = 0.0;
        self.inv_i[k] = 0.0;
        self.inv_j[k] = 0.0;
        self.pair[k] = 0;
    }

    fn batch(&self, n: usize, dt: f64) -> ContactBatch<'_> {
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

/// Row i of each pair, expanded from the CSR offsets once per list build.
pub fn pair_rows(list: &NeighborList) -> Vec<u32> {
    let mut rows = Vec::with_capacity(list.len());
    for i in 0..list.start.len().saturating_sub(1) {
        let n = (list.start[i + 1] - list.start[i]) as usize;
        rows.extend(std::iter::repeat_n(i as u32, n));
    }
    rows
}

/// Evaluates every pair of `list` into `buf` (sized to the list).
pub fn pair_stage(
    store: &ParticleStore,
    list: &mut NeighborList,
    rows: &[u32],
    law: &dyn ContactLaw,
    n_species: usize,
    reach: f64,
    dt: f64,
    buf: &mut ForceBuffer,
) {
    let stride = list.stride;
    let js = &list.j;
    let hist = &mut list.history;
    let ForceBuffer {
        force,
        torque_i,
        torque_j,
        f_normal,
        keep,
    } = buf;
    let task = |t: usize,
                (((((fo, ti), tj), fnn), kp), h): (
        (
            (((&mut [Vec3], &mut [Vec3]), &mut [Vec3]), &mut [f64]),
            &mut [u8],
        ),
        &mut [f64],
    )| {
        let base = t * TASK;
        let mut g = Gather::new();
        let n_task = fo.len();
        let mut s = 0;
        while s < n_task {
            let n = BATCH.min(n_task - s);
            for k in 0..n {
                let p = base + s + k;
                let i = rows[p] as usize;
                let j = js[p] as usize;
                if store.alive[i] == 0 || store.alive[j] == 0 {
                    g.skip(k);
                    continue;
                }
                let d = vec3::sub(store.x[i], store.x[j]);
                let ri = store.radius[i];
                let rj = store.radius[j];
                let sum = ri + rj;
                let d2 = vec3::norm2(d);
                let lim = sum + reach;
                if d2 >= lim * lim || d2 == 0.0 {
                    g.skip(k);
                    continue;
                }
                let dist = d2.sqrt();
                let delta = sum - dist;
                let nrm = vec3::scale(d, 1.0 / dist);
                let ai = ri - 0.5 * delta;
                let aj = rj - 0.5 * delta;
                let wi = store.omega[i];
                let wj = store.omega[j];
                // Velocity of each surface at the contact point: v + ω × r, with r = −a_i n on i
                // and +a_j n on j.
                let vi = vec3::axpy(store.v[i], -ai, vec3::cross(wi, nrm));
                let vj = vec3::axpy(store.v[j], aj, vec3::cross(wj, nrm));
                g.delta[k] = delta;
                g.normal[k] = nrm;
                g.v_rel[k] = vec3::sub(vi, vj);
                g.w_rel[k] = vec3::sub(wi, wj);
                g.r_eff[k] = ri * rj / sum;
                let (mi, mj) = (store.mass[i], store.mass[j]);
                g.m_eff[k] = mi * mj / (mi + mj);
                g.arm_i[k] = ai;
                g.arm_j[k] = aj;
                g.inv_i[k] = store.inv_inertia[i];
                g.inv_j[k] = store.inv_inertia[j];
                g.pair[k] =
                    (store.species[i] as usize * n_species + store.species[j] as usize) as u32;
            }
            let r = s..s + n;
            let mut out = ContactOutput {
                force: &mut fo[r.clone()],
                torque_i: &mut ti[r.clone()],
                torque_j: &mut tj[r.clone()],
                f_normal: &mut fnn[r.clone()],
                keep: &mut kp[r.clone()],
            };
            law.compute(
                &g.batch(n, dt),
                &mut h[s * stride..(s + n) * stride],
                &mut out,
            );
            for k in 0..n {
                if kp[s + k] == 0 {
                    continue;
                }
                let nxf = vec3::cross(g.normal[k], fo[s + k]);
                ti[s + k] = vec3::axpy(ti[s + k], -g.arm_i[k], nxf);
                tj[s + k] = vec3::axpy(tj[s + k], -g.arm_j[k], nxf);
            }
            s += n;
        }
    };
    let it = force
        .par_chunks_mut(TASK)
        .zip(torque_i.par_chunks_mut(TASK))
        .zip(torque_j.par_chunks_mut(TASK))
        .zip(f_normal.par_chunks_mut(TASK))
        .zip(keep.par_chunks_mut(TASK));
    if stride > 0 {
        it.zip(hist.par_chunks_mut(TASK * stride))
            .enumerate()
            .for_each(|(t, c)| task(t, c));
    } else {
        // A law without history still gets a (empty) history slice per task.
        it.enumerate().for_each(|(t, c)| task(t, (c, &mut [][..])));
    }
}

/// Particle–wall candidates, per row in CSR form, with history and per-step geometry.
#[derive(Debug, Clone, Default)]
pub struct WallList {
    /// `start[i]..start[i + 1]` are the wall entries of row i.
    pub start: Vec<u32>,
    /// Row of each entry.
    pub row: Vec<u32>,
    /// Body index of each entry.
    pub body: Vec<u16>,
    /// Feature (triangle for meshes, 0 otherwise).
    pub feature: Vec<u32>,
    /// Stable particle id of each entry at build time.
    pub id: Vec<u32>,
    /// History slots.
    pub history: Vec<f64>,
    /// History stride.
    pub stride: usize,
    /// This step's overlap (−∞ when not in contact or a duplicate).
    pub delta: Vec<f64>,
    /// This step's normal (wall to particle).
    pub normal: Vec<Vec3>,
    /// This step's contact point.
    pub point: Vec<Vec3>,
    /// Results.
    pub out: ForceBuffer,
    id_start: Vec<u32>,
    id_end: Vec<u32>,
}

impl WallList {
    /// Number of entries.
    pub fn len(&self) -> usize {
        self.row.len()
    }

    /// True when there is no entry.
    pub fn is_empty(&self) -> bool {
        self.row.is_empty()
    }

    /// Rebuilds the candidates within `range` of each alive sphere's surface, carrying history
    /// by (particle id, body, feature).
    pub fn rebuild(&mut self, store: &ParticleStore, bodies: &[Body], range: f64, stride: usize) {
        let n = store.len();
        let per_row: Vec<Vec<(u16, u32)>> = (0..n)
            .into_par_iter()
            .map_init(Vec::new, |tmp: &mut Vec<u32>, i| {
                let mut v = Vec::new();
                if store.alive[i] == 0 {
                    return v;
                }
                for (b, body) in bodies.iter().enumerate() {
                    tmp.clear();
                    body.candidates(store.x[i], store.radius[i], range, tmp);
                    v.extend(tmp.iter().map(|&f| (b as u16, f)));
                }
                v
            })
            .collect();
        let mut start = Vec::with_capacity(n + 1);
        start.push(0u32);
        let mut row = Vec::new();
        let mut body = Vec::new();
        let mut feature = Vec::new();
        let mut id = Vec::new();
        for (i, r) in per_row.iter().enumerate() {
            for &(b, f) in r {
                row.push(i as u32);
                body.push(b);
                feature.push(f);
                id.push(store.id[i]);
            }
            start.push(row.len() as u32);
        }
        let m = row.len();
        let mut history = vec![0.0; m * stride];
        if stride > 0 && self.stride == stride && !self.row.is_empty() {
            let old = &*self;
            history
                .par_chunks_mut(stride)
                .enumerate()
                .for_each(|(e, h)| {
                    let pid = id[e] as usize;
                    if pid < old.id_start.len() {
                        for o in old.id_start[pid] as usize..old.id_end[pid] as usize {
                            if old.body[o] == body[e] && old.feature[o] == feature[e] {
                                h.copy_from_slice(&old.history[o * stride..(o + 1) * stride]);
                                break;
                            }
                        }
                    }
                });
        }
        let nid = store.index_of.len();
        let mut id_start = vec![0u32; nid];
        let mut id_end = vec![0u32; nid];
        for i in 0..n {
            id_start[store.id[i] as usize] = start[i];
            id_end[store.id[i] as usize] = start[i + 1];
        }
        let mut out = ForceBuffer::default();
        out.resize(m);
        *self = WallList {
            start,
            row,
            body,
            feature,
            id,
            history,
            stride,
            delta: vec![f64::NEG_INFINITY; m],
            normal: vec![[0.0; 3]; m],
            point: vec![[0.0; 3]; m],
            out,
            id_start,
            id_end,
        };
    }

    /// The id-indexed entry ranges used to carry history (for checkpoints).
    pub(crate) fn id_ranges(&self) -> (&[u32], &[u32]) {
        (&self.id_start, &self.id_end)
    }

    /// Restores the id-indexed ranges (from a checkpoint).
    pub(crate) fn set_id_ranges(&mut self, a: Vec<u32>, b: Vec<u32>) {
        self.id_start = a;
        self.id_end = b;
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.row.len() * (4 + 2 + 4 + 4 + 8 + 48)
            + self.out.bytes()
            + 8 * self.history.len()
            + 4 * self.start.len()
    }
}

/// Computes this step's wall geometry and forces for every entry of `walls`.
pub fn wall_stage(
    store: &ParticleStore,
    bodies: &[Body],
    walls: &mut WallList,
    law: &dyn ContactLaw,
    n_species: usize,
    reach: f64,
    dt: f64,
) {
    if walls.is_empty() {
        return;
    }
    // Geometry, per row so mesh contacts of one particle can be deduplicated together.
    {
        let WallList {
            start,
            body,
            feature,
            delta,
            normal,
            point,
            ..
        } = walls;
        let starts = &start[..];
        let mut slices: Vec<(usize, &mut [f64], &mut [Vec3], &mut [Vec3])> = Vec::new();
        let (mut d_rest, mut n_rest, mut p_rest) =
            (&mut delta[..], &mut normal[..], &mut point[..]);
        for i in 0..starts.len() - 1 {
            let len = (starts[i + 1] - starts[i]) as usize;
            if len == 0 {
                continue;
            }
            let (d, dr) = d_rest.split_at_mut(len);
            let (nn, nr) = n_rest.split_at_mut(len);
            let (pp, pr) = p_rest.split_at_mut(len);
            d_rest = dr;
            n_rest = nr;
            p_rest = pr;
            slices.push((i, d, nn, pp));
        }
        slices.par_iter_mut().for_each(|(i, d, nn, pp)| {
            let i = *i;
            let s = starts[i] as usize;
            let len = d.len();
            let mut feats: Vec<Feature> = Vec::new();
            let mut any_mesh = false;
            for k in 0..len {
                let b = &bodies[body[s + k] as usize];
                match (store.alive[i] != 0)
                    .then(|| b.contact(feature[s + k], store.x[i], store.radius[i], reach))
                    .flatten()
                {
                    Some((c, f)) => {
                        d[k] = c.delta;
                        nn[k] = c.normal;
                        pp[k] = c.point;
                        feats.push(f);
                        any_mesh |= matches!(b.shape, Shape::Mesh(_));
                    }
                    None => {
                        d[k] = f64::NEG_INFINITY;
                        feats.push(Feature::Face(u32::MAX));
                    }
                }
            }
            if any_mesh {
                let mut keep: Vec<bool> = d.iter().map(|x| x.is_finite()).collect();
                let mut k = 0;
                while k < len {
                    let b = body[s + k];
                    let mut e = k;
                    while e < len && body[s + e] == b {
                        e += 1;
                    }
                    if let Shape::Mesh(m) = &bodies[b as usize].shape {
                        m.deduplicate(&feats[k..e], &mut keep[k..e]);
                    }
                    k = e;
                }
                for k in 0..len {
                    if !keep[k] {
                        d[k] = f64::NEG_INFINITY;
                    }
                }
            }
        });
    }
    // Forces, in batches over entries.
    let stride = walls.stride;
    let WallList {
        row,
        body,
        delta,
        normal,
        point,
        history,
        out,
        ..
    } = walls;
    let ForceBuffer {
        force,
        torque_i,
        torque_j,
        f_normal,
        keep,
    } = out;
    let m = row.len();
    let nchunks = m.div_ceil(BATCH);
    let mut chunks: Vec<_> = force
        .chunks_mut(BATCH)
        .zip(torque_i.chunks_mut(BATCH))
        .zip(torque_j.chunks_mut(BATCH))
        .zip(f_normal.chunks_mut(BATCH))
        .zip(keep.chunks_mut(BATCH))
        .zip(
            history
                .chunks_mut((BATCH * stride).max(1))
                .chain(std::iter::repeat_with(|| &mut [][..])),
        )
        .take(nchunks)
        .collect();
    chunks
        .par_iter_mut()
        .enumerate()
        .for_each(|(c, (((((fo, ti), tj), fnn), kp), h))| {
            let base = c * BATCH;
            let n = fo.len();
            let mut g = Gather::new();
            for k in 0..n {
                let e = base + k;
                let dl = delta[e];
                if !dl.is_finite() {
                    g.skip(k);
                    continue;
                }
                let i = row[e] as usize;
                let b = &bodies[body[e] as usize];
                let xi = store.x[i];
                let rc = vec3::sub(point[e], xi);
                let vi = vec3::add(store.v[i], vec3::cross(store.omega[i], rc));
                g.delta[k] = dl;
                g.normal[k] = normal[e];
                g.v_rel[k] = vec3::sub(vi, b.surface_velocity(point[e]));
                g.w_rel[k] = vec3::sub(store.omega[i], b.angular_velocity());
                g.r_eff[k] = store.radius[i];
                g.m_eff[k] = store.mass[i];
                g.arm_i[k] = vec3::norm(rc);
                g.arm_j[k] = 0.0;
                g.inv_i[k] = store.inv_inertia[i];
                g.inv_j[k] = 0.0;
                g.pair[k] = (store.species[i] as usize * n_species + b.species as usize) as u32;
            }
            let mut o = ContactOutput {
                force: fo,
                torque_i: ti,
                torque_j: tj,
                f_normal: fnn,
                keep: kp,
            };
            law.compute(&g.batch(n, dt), &mut h[..n * stride], &mut o);
            for k in 0..n {
                if o.keep[k] == 0 {
                    continue;
                }
                let e = base + k;
                let rc = vec3::sub(point[e], store.x[row[e] as usize]);
                o.torque_i[k] = vec3::add(o.torque_i[k], vec3::cross(rc, o.force[k]));
            }
        });
}

/// Sums every contribution into each particle's force, torque and normal-force sum, in list
/// order, and adds gravity.
pub fn reduce(
    store: &mut ParticleStore,
    list: &NeighborList,
    pairs: &ForceBuffer,
    walls: &WallList,
    gravity: Vec3,
) {
    let ParticleStore {
        force,
        torque,
        f_normal_sum,
        mass,
        own_mass,
        clump,
        alive,
        ..
    } = store;
    force
        .par_iter_mut()
        .zip(torque.par_iter_mut())
        .zip(f_normal_sum.par_iter_mut())
        .enumerate()
        .for_each(|(i, ((f, t), fs))| {
            if alive[i] == 0 {
                *f = [0.0; 3];
                *t = [0.0; 3];
                *fs = 0.0;
                return;
            }
            let m = if clump[i] == crate::particles::NO_CLUMP {
                mass[i]
            } else {
                own_mass[i]
            };
            let mut ff = vec3::scale(gravity, m);
            let mut tt = [0.0; 3];
            let mut sum = 0.0;
            for p in list.start[i] as usize..list.start[i + 1] as usize {
                ff = vec3::add(ff, pairs.force[p]);
                tt = vec3::add(tt, pairs.torque_i[p]);
                sum += pairs.f_normal[p];
            }
            for q in list.t_start[i] as usize..list.t_start[i + 1] as usize {
                let p = list.t_pair[q] as usize;
                ff = vec3::sub(ff, pairs.force[p]);
                tt = vec3::add(tt, pairs.torque_j[p]);
                sum += pairs.f_normal[p];
            }
            if !walls.start.is_empty() {
                for e in walls.start[i] as usize..walls.start[i + 1] as usize {
                    ff = vec3::add(ff, walls.out.force[e]);
                    tt = vec3::add(tt, walls.out.torque_i[e]);
                    sum += walls.out.f_normal[e];
                }
            }
            *f = ff;
            *t = tt;
            *fs = sum;
        });
}
