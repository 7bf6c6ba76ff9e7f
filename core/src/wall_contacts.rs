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

use crate::contacts::{BATCH, Compact, ForceBuffer, Gather, TASK};
use crate::particles::ParticleStore;
use crate::walls::mesh::{Closest, Feature};
use crate::walls::{Body, Shape, TriMeshWall};
use feedtwin_contact_sdk::ContactLaw;
use feedtwin_contact_sdk::vec3;
use feedtwin_contact_sdk::vec3::Vec3;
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
    /// Gap of each entry at build time: the distance of the sphere centre from the feature
    /// (signed for planes and cylinders; −∞ when not known, as after a restore).
    pub gap: Vec<f64>,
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
    /// 1 where an entry's history may be non-zero: every entry after a build or a restore,
    /// then the entries the law kept in contact.
    pub(crate) live: Vec<u8>,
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
        let per_row: Vec<Vec<(u16, u32, f64)>> = (0..n)
            .into_par_iter()
            .map_init(Vec::new, |tmp: &mut Vec<(u32, f64)>, i| {
                let mut v = Vec::new();
                if store.alive[i] == 0 {
                    return v;
                }
                for (b, body) in bodies.iter().enumerate() {
                    tmp.clear();
                    body.candidates(store.x[i], store.radius[i], range, tmp);
                    v.extend(tmp.iter().map(|&(f, g)| (b as u16, f, g)));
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
        let mut gap = Vec::new();
        for (i, r) in per_row.iter().enumerate() {
            for &(b, f, g) in r {
                row.push(i as u32);
                body.push(b);
                feature.push(f);
                id.push(store.id[i]);
                gap.push(g);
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
            gap,
            history,
            stride,
            delta: vec![f64::NEG_INFINITY; m],
            normal: vec![[0.0; 3]; m],
            point: vec![[0.0; 3]; m],
            out,
            live: vec![1; m],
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
            gap,
            delta,
            normal,
            point,
            history,
            ..
        } = walls;
        let starts = &start[..];
        let (body, feature, gap) = (&body[..], &feature[..], &gap[..]);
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
        // The gap of an entry can have shrunk since the build by at most the particle's
        // displacement plus the body's surface motion, so an entry whose build gap less these
        // is still out of reach (with a margin far above rounding) needs no closest point.
        let motion: Vec<f64> = bodies.iter().map(Body::motion_since_build).collect();
        slices.par_iter_mut().for_each_init(
            || (Vec::new(), Vec::new()),
            |(found, keep): &mut (Vec<Closest>, Vec<bool>), (i, d, nn, pp, hh)| {
                let i = *i;
                let s = starts[i] as usize;
                let len = d.len();
                if store.alive[i] == 0 {
                    d.fill(f64::NEG_INFINITY);
                    return;
                }
                let (x, r) = (store.x[i], store.radius[i]);
                let moved = vec3::norm(vec3::sub(x, store.x_build[i]));
                // Entries of one row are grouped by body (the rebuild appends body by body).
                let mut k = 0;
                while k < len {
                    let bi = body[s + k] as usize;
                    let mut e = k;
                    while e < len && body[s + e] as usize == bi {
                        e += 1;
                    }
                    let b = &bodies[bi];
                    let far = r + reach + moved + motion[bi] + 1e-9 * r;
                    let q = b.to_body(x);
                    found.clear();
                    let mut in_reach = 0;
                    for j in k..e {
                        let c = if gap[s + j] >= far {
                            None
                        } else {
                            b.contact(feature[s + j], q, r, reach)
                        };
                        match c {
                            Some((c, cl)) => {
                                d[j] = c.delta;
                                nn[j] = c.normal;
                                pp[j] = c.point;
                                found.push(cl);
                                in_reach += 1;
                            }
                            None => {
                                d[j] = f64::NEG_INFINITY;
                                found.push(Closest {
                                    point: q,
                                    feature: Feature::Face(u32::MAX),
                                });
                            }
                        }
                    }
                    if let Shape::Mesh(m) = &b.shape {
                        let tris = &feature[s + k..s + e];
                        keep.clear();
                        keep.extend(d[k..e].iter().map(|x| x.is_finite()));
                        // NOTE: a lone contact is always kept: an edge or vertex point that
                        // another triangle undercuts has that triangle in reach too.
                        if in_reach > 1 {
                            m.deduplicate(q, r, tris, found, keep);
                            for (dk, &kp) in d[k..e].iter_mut().zip(keep.iter()) {
                                if !kp {
                                    *dk = f64::NEG_INFINITY;
                                }
                            }
                        }
                        if stride > 0 && in_reach > 0 {
                            transfer_history(m, q, r, tris, keep, &mut hh[k * stride..e * stride]);
                        }
                    }
                    k = e;
                }
            },
        );
    }
    // Forces: the entries in reach packed into batches for the law, task by task. Entries out
    // of reach (or duplicates) are not evaluated; their history is cleared as the law would
    // clear it, once (`live` marks entries whose history may be non-zero).
    let WallList {
        row,
        body,
        delta,
        normal,
        point,
        history,
        out,
        live,
        ..
    } = walls;
    let ForceBuffer {
        force,
        torque_i,
        torque_j,
        f_normal,
        keep,
    } = out;
    let (row, body, delta, normal, point) =
        (&row[..], &body[..], &delta[..], &normal[..], &point[..]);
    let task = |t: usize, (((((fo, ti), tj), fnn), kp), lv): WallTask<'_>, h: &mut [f64]| {
        let base = t * TASK;
        let mut g = Gather::new();
        let mut c = Compact::new(stride);
        let flush = |c: &mut Compact,
                     g: &Gather,
                     fo: &mut [Vec3],
                     ti: &mut [Vec3],
                     tj: &mut [Vec3],
                     fnn: &mut [f64],
                     kp: &mut [u8],
                     lv: &mut [u8],
                     h: &mut [f64]| {
            let n = c.compute(g, law, dt);
            for k in 0..n {
                let q = c.slot[k] as usize;
                let f = c.force[k];
                fo[q] = f;
                kp[q] = c.keep[k];
                lv[q] = c.keep[k];
                fnn[q] = c.f_normal[k];
                tj[q] = c.torque_j[k];
                ti[q] = if c.keep[k] == 0 {
                    c.torque_i[k]
                } else {
                    let e = base + q;
                    let rc = vec3::sub(point[e], store.x[c.row_i[k] as usize]);
                    vec3::add(c.torque_i[k], vec3::cross(rc, f))
                };
            }
            c.scatter_history(n, h);
            c.clear();
        };
        for q in 0..fo.len() {
            let e = base + q;
            let dl = delta[e];
            if !dl.is_finite() {
                kp[q] = 0;
                if lv[q] != 0 {
                    lv[q] = 0;
                    h[q * stride..(q + 1) * stride].fill(0.0);
                }
                continue;
            }
            let k = c.n.min(BATCH - 1);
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
            c.push(q, i, 0, &h[q * stride..(q + 1) * stride]);
            if c.n == BATCH {
                flush(&mut c, &g, fo, ti, tj, fnn, kp, lv, h);
            }
        }
        flush(&mut c, &g, fo, ti, tj, fnn, kp, lv, h);
    };
    let it = force
        .par_chunks_mut(TASK)
        .zip(torque_i.par_chunks_mut(TASK))
        .zip(torque_j.par_chunks_mut(TASK))
        .zip(f_normal.par_chunks_mut(TASK))
        .zip(keep.par_chunks_mut(TASK))
        .zip(live.par_chunks_mut(TASK));
    if stride > 0 {
        it.zip(history.par_chunks_mut(TASK * stride))
            .enumerate()
            .for_each(|(t, (c, h))| task(t, c, h));
    } else {
        it.enumerate().for_each(|(t, c)| task(t, c, &mut []));
    }
}

/// The output columns of one task of the wall force stage, and its `live` flags.
type WallTask<'a> = (
    (
        (
            ((&'a mut [Vec3], &'a mut [Vec3]), &'a mut [Vec3]),
            &'a mut [f64],
        ),
        &'a mut [u8],
    ),
    &'a mut [u8],
);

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
