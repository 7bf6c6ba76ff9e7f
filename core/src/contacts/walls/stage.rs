//! The wall stage of a step: each entry's geometry (with mesh deduplication and history moved
//! between the triangles of one contact, see [`crate::contacts::walls`]) and the batched force
//! evaluation.

use crate::contacts::batch::{BATCH, Compact, ForceBuffer, Gather};
use crate::contacts::walls::WallList;
use crate::particles::ParticleStore;
use crate::walls::mesh::{Closest, Feature};
use crate::walls::{Body, Shape, TriMeshWall};
use feedtwin_contact_sdk::ContactLaw;
use feedtwin_contact_sdk::vec3;
use feedtwin_contact_sdk::vec3::Vec3;
use rayon::prelude::*;

/// Entries per task of the wall force stage. A few thousand particles touch the walls, so the
/// tasks are small to share them among threads; each entry's force depends on it alone, so
/// the size does not change results.
const WALL_TASK: usize = 512;

/// This step's overlap, normal and contact point of every wall entry, deduplicated per
/// particle and mesh, with history moved between the triangles of a contact.
pub(crate) fn wall_geometry(
    store: &ParticleStore,
    bodies: &[Body],
    walls: &mut WallList,
    reach: f64,
    dt: f64,
    step: u64,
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
            x_ref,
            ref_step,
            live,
            skin,
            busy_rows,
            ..
        } = walls;
        let (x_ref, ref_step, live) = (&x_ref[..], &ref_step[..], &live[..]);
        let within = |r: f64| r + reach + *skin;
        let starts = &start[..];
        let (body, feature, gap) = (&body[..], &feature[..], &gap[..]);
        type RowSlices<'a> = (
            usize,
            &'a mut [f64],
            &'a mut [Vec3],
            &'a mut [Vec3],
            &'a mut [f64],
        );
        let mut slices: Vec<RowSlices<'_>> = Vec::with_capacity(*busy_rows);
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
        // An entry's gap can have shrunk since its row's refresh by at most the row's bound, so
        // an entry whose gap then, less the bound, is still out of reach (with a margin far
        // above rounding) needs no closest point.
        slices.par_iter_mut().with_min_len(64).for_each_init(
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
                let (moved, steps) = (vec3::norm(vec3::sub(x, x_ref[i])), step - ref_step[i]);
                // Entries of one row are grouped by body (the rebuild appends body by body).
                let mut k = 0;
                while k < len {
                    let bi = body[s + k] as usize;
                    let mut e = k;
                    while e < len && body[s + e] as usize == bi {
                        e += 1;
                    }
                    let b = &bodies[bi];
                    // The row's bound with this body's own surface motion (at most the row's).
                    let drift = moved + b.surface_step_near(x_ref[i], within(r), dt) * steps as f64;
                    let far = r + reach + drift + 1e-9 * r;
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
                            let lv = &live[s + k..s + e];
                            transfer_history(
                                m,
                                q,
                                r,
                                tris,
                                keep,
                                lv,
                                &mut hh[k * stride..e * stride],
                            );
                        }
                    }
                    k = e;
                }
            },
        );
    }
}

/// The law's forces and torques for the wall entries in reach, from [`wall_geometry`].
pub(crate) fn wall_forces(
    store: &ParticleStore,
    bodies: &[Body],
    walls: &mut WallList,
    law: &dyn ContactLaw,
    n_species: usize,
    dt: f64,
) {
    if walls.is_empty() {
        return;
    }
    let stride = walls.stride;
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
        let base = t * WALL_TASK;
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
                let (q, f) = c.store_force(k, fo, kp);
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
            // A law may keep history out of contact; `live` follows the history itself.
            for k in 0..n {
                let q = c.slot[k] as usize;
                lv[q] = (c.keep[k] != 0
                    || h[q * stride..(q + 1) * stride].iter().any(|&x| x != 0.0))
                    as u8;
            }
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
        .par_chunks_mut(WALL_TASK)
        .zip(torque_i.par_chunks_mut(WALL_TASK))
        .zip(torque_j.par_chunks_mut(WALL_TASK))
        .zip(f_normal.par_chunks_mut(WALL_TASK))
        .zip(keep.par_chunks_mut(WALL_TASK))
        .zip(live.par_chunks_mut(WALL_TASK));
    if stride > 0 {
        it.zip(history.par_chunks_mut(WALL_TASK * stride))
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
fn transfer_history(
    m: &TriMeshWall,
    q: Vec3,
    r: f64,
    tris: &[u32],
    keep: &[bool],
    live: &[u8],
    h: &mut [f64],
) {
    let n = tris.len();
    let stride = h.len() / n;
    let zero = |h: &[f64], j: usize| h[j * stride..(j + 1) * stride].iter().all(|&x| x == 0.0);
    let mut sources: Vec<(usize, Vec3)> = (0..n)
        .filter(|&j| !keep[j] && live[j] != 0 && !zero(h, j))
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
