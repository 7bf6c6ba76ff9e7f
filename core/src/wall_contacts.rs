//! Particle–wall contacts: the candidate list (features of each body near each particle,
//! rebuilt with the neighbour list, history carried by particle id, body and feature), this
//! step's geometry with mesh deduplication, and the batched force evaluation.
//!
//! # History on meshes
//!
//! History is keyed by (particle id, body, triangle), but one physical contact moves from
//! triangle to triangle: a sphere sliding across an edge of a flat mesh is a face contact of
//! triangle A, then (after deduplication keeps one of the coincident points) of triangle B.
//! Without care B starts with an empty spring and the tangential force drops to zero at every
//! edge. So, per particle and mesh body, after deduplication and before the force stage:
//!
//! - an entry is a *destination* if it is in contact now and its history is all zero;
//! - an entry is a *source* if it is not in contact now and its history is not all zero. The
//!   law zeroes the tangential and rolling history of every entry out of contact, so a non-zero
//!   history before this step's force stage means the entry was in contact last step;
//! - each destination, in entry (triangle) order, takes the whole history of the unused source
//!   whose triangle's closest point to the sphere centre is nearest to the destination's
//!   contact point, if that distance is below the sphere radius (a contact that moved, not a
//!   different one that broke elsewhere as this one formed); the source is then zeroed.
//!
//! The rule needs no extra state, so it survives list rebuilds and checkpoints unchanged. A
//! frictionless law has no history and nothing to move.

use crate::contacts::{BATCH, ForceBuffer, Gather};
use crate::particles::ParticleStore;
use crate::walls::{Body, Shape, TriMeshWall};
use feedtwin_contact_sdk::vec3;
use feedtwin_contact_sdk::vec3::Vec3;
use feedtwin_contact_sdk::{ContactLaw, ContactOutput};
use rayon::prelude::*;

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
    let stride = walls.stride;
    // Geometry, per row so mesh contacts of one particle can be deduplicated together (and
    // their history moved between triangles).
    {
        let WallList {
            start,
            row,
            body,
            feature,
            delta,
            normal,
            point,
            history,
            ..
        } = walls;
        let starts = &start[..];
        let (body, feature) = (&body[..], &feature[..]);
        type RowSlices<'a> = (
            usize,
            &'a mut [f64],
            &'a mut [Vec3],
            &'a mut [Vec3],
            &'a mut [f64],
        );
        let mut slices: Vec<RowSlices<'_>> = Vec::new();
        let (mut d_rest, mut n_rest, mut p_rest, mut h_rest) = (
            &mut delta[..],
            &mut normal[..],
            &mut point[..],
            &mut history[..],
        );
        // Visit only the rows that have entries (a few thousand of the particles), walking the
        // entries' row column: a per-step serial loop over every row would cost as much.
        let mut e = 0;
        while e < row.len() {
            let i = row[e] as usize;
            let len = (starts[i + 1] - starts[i]) as usize;
            e += len.max(1);
            let (d, dr) = d_rest.split_at_mut(len);
            let (nn, nr) = n_rest.split_at_mut(len);
            let (pp, pr) = p_rest.split_at_mut(len);
            let (hh, hr) = h_rest.split_at_mut(len * stride);
            d_rest = dr;
            n_rest = nr;
            p_rest = pr;
            h_rest = hr;
            slices.push((i, d, nn, pp, hh));
        }
        slices.par_iter_mut().for_each(|(i, d, nn, pp, hh)| {
            let i = *i;
            let s = starts[i] as usize;
            let len = d.len();
            let alive = store.alive[i] != 0;
            let (x, r) = (store.x[i], store.radius[i]);
            let mut any_mesh = false;
            for k in 0..len {
                let b = &bodies[body[s + k] as usize];
                match alive
                    .then(|| b.contact(feature[s + k], x, r, reach))
                    .flatten()
                {
                    Some((c, _)) => {
                        d[k] = c.delta;
                        nn[k] = c.normal;
                        pp[k] = c.point;
                        any_mesh |= matches!(b.shape, Shape::Mesh(_));
                    }
                    None => d[k] = f64::NEG_INFINITY,
                }
            }
            if !any_mesh {
                return;
            }
            // Entries of one row are grouped by body (the rebuild appends body by body).
            let mut k = 0;
            while k < len {
                let b = body[s + k];
                let mut e = k;
                while e < len && body[s + e] == b {
                    e += 1;
                }
                if let Shape::Mesh(m) = &bodies[b as usize].shape {
                    let q = bodies[b as usize].to_body(x);
                    let tris = &feature[s + k..s + e];
                    let mut keep: Vec<bool> = d[k..e].iter().map(|x| x.is_finite()).collect();
                    m.deduplicate(q, r, tris, &mut keep);
                    for (dk, &kp) in d[k..e].iter_mut().zip(&keep) {
                        if !kp {
                            *dk = f64::NEG_INFINITY;
                        }
                    }
                    if stride > 0 {
                        transfer_history(m, q, r, tris, &keep, &mut hh[k * stride..e * stride]);
                    }
                }
                k = e;
            }
        });
    }
    // Forces, in batches over entries.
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

/// Moves history onto mesh entries that took over a contact from another triangle of the same
/// body (module documentation, "History on meshes"). `tris`, `keep` and `h` (stride
/// `h.len() / tris.len()`) are one particle's entries of one mesh body; `q` is its centre in
/// the body frame and `r` its radius.
fn transfer_history(m: &TriMeshWall, q: Vec3, r: f64, tris: &[u32], keep: &[bool], h: &mut [f64]) {
    let n = tris.len();
    let stride = h.len() / n;
    let zero = |h: &[f64], j: usize| h[j * stride..(j + 1) * stride].iter().all(|&x| x == 0.0);
    let mut sources: Vec<(usize, Vec3)> = (0..n)
        .filter(|&j| !keep[j] && !zero(h, j))
        .filter_map(|j| m.closest(tris[j], q).map(|c| (j, c.point)))
        .collect();
    if sources.is_empty() {
        return;
    }
    for dst in 0..n {
        if !keep[dst] || !zero(h, dst) {
            continue;
        }
        let Some(cd) = m.closest(tris[dst], q) else {
            continue;
        };
        let best = sources
            .iter()
            .enumerate()
            .map(|(k, &(_, p))| (k, vec3::norm(vec3::sub(p, cd.point))))
            .filter(|&(_, dist)| dist < r)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((k, _)) = best {
            let (src, _) = sources.remove(k);
            h.copy_within(src * stride..(src + 1) * stride, dst * stride);
            h[src * stride..(src + 1) * stride].fill(0.0);
            if sources.is_empty() {
                return;
            }
        }
    }
}
