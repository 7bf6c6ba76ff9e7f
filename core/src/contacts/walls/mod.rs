//! Particle–wall contacts: the candidate list (features of each body near each particle, each
//! particle's row refreshed on its own, history carried by particle id, body and feature),
//! this step's geometry with mesh deduplication, and the batched force evaluation.
//!
//! # Rows and their refresh
//!
//! A row holds every feature closer than `reach + skin` to its sphere's surface when the row
//! was refreshed. A feature's gap then shrinks by at most the particle's displacement plus the
//! motion of the surface: zero for a body at rest, for a rotating body its turn times the
//! largest radius a contact near the particle can have, and for an exact screw turning about
//! its own axis, away from its ends, its turn times its lead per radian
//! (`Body::surface_step_near`). While
//! that bound stays below the skin no contact is missed; a row past it is refreshed alone (with
//! the rows past half of it, so the list is rewritten every few dozen steps, not every step).
//! The same bound, entry by entry, skips the closest-point test of features that cannot have
//! come into reach since the refresh. Results do not depend on when rows are refreshed: an
//! entry out of reach is never evaluated, and a row's entries run body by body, features
//! ascending, whenever it was refreshed.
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

use crate::contacts::batch::ForceBuffer;
use crate::particles::{IdRanges, ParticleStore};
use crate::walls::Body;
use feedtwin_contact_sdk::vec3;
use feedtwin_contact_sdk::vec3::Vec3;
use rayon::prelude::*;

pub(crate) mod stage;

/// Particle–wall candidates, per row in CSR form, with history and per-step geometry; each row
/// is refreshed on its own (module documentation), so a rotating screw refreshes the rows near
/// it at its own pace, not every list of the machine.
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
    /// Gap of each entry at the row's refresh: the distance of the sphere centre from the
    /// feature (signed for planes and cylinders; −∞ when not known, as after a restore).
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
    /// then the entries whose history the law left non-zero.
    pub(crate) live: Vec<u8>,
    /// Per row: the centre at its last refresh, the step of it, and the most the surfaces
    /// near it move per step (m).
    pub(crate) x_ref: Vec<Vec3>,
    pub(crate) ref_step: Vec<u64>,
    pub(crate) rate: Vec<f64>,
    /// The law's reach and the skin of the candidate search (m).
    pub(crate) reach: f64,
    pub(crate) skin: f64,
    /// A lower bound, at `slack_step`, of every row's room before its refresh is due, less
    /// its distance from the particle's position at the last pair-list build; and the largest
    /// row rate. While the largest displacement since that build stays below the room left,
    /// no row can be due and the rows need not be visited.
    slack: f64,
    slack_step: u64,
    max_rate: f64,
    /// For carrying history: the entries of each id at the last install.
    pub(crate) ids: IdRanges,
    /// Rows with at least one entry at the last install: the capacity the per-step geometry
    /// reserves for its row slices (a hint; zero after a restore).
    busy_rows: usize,
}

/// The columns that a build, refresh or reordering writes entry by entry.
struct Entries {
    stride: usize,
    start: Vec<u32>,
    row: Vec<u32>,
    body: Vec<u16>,
    feature: Vec<u32>,
    id: Vec<u32>,
    gap: Vec<f64>,
    history: Vec<f64>,
    live: Vec<u8>,
}

/// A candidate of one row: body, feature and gap.
type Candidate = (u16, u32, f64);

impl Entries {
    fn with_capacity(stride: usize, rows: usize, entries: usize) -> Self {
        let mut start = Vec::with_capacity(rows + 1);
        start.push(0);
        Entries {
            stride,
            start,
            row: Vec::with_capacity(entries),
            body: Vec::with_capacity(entries),
            feature: Vec::with_capacity(entries),
            id: Vec::with_capacity(entries),
            gap: Vec::with_capacity(entries),
            history: Vec::with_capacity(entries * stride),
            live: Vec::with_capacity(entries),
        }
    }

    /// Appends an entry with its carried history and live flag, or none.
    fn push(&mut self, row: usize, c: Candidate, id: u32, history: Option<(&[f64], u8)>) {
        self.row.push(row as u32);
        self.body.push(c.0);
        self.feature.push(c.1);
        self.id.push(id);
        self.gap.push(c.2);
        match history {
            Some((h, live)) => {
                self.history.extend_from_slice(h);
                self.live.push(live);
            }
            None => {
                let n = self.history.len();
                self.history.resize(n + self.stride, 0.0);
                self.live.push(0);
            }
        }
    }

    /// Copies entry `e` of `old` to row `row`.
    fn copy(&mut self, old: &WallList, e: usize, row: usize) {
        let st = old.stride;
        self.push(
            row,
            (old.body[e], old.feature[e], old.gap[e]),
            old.id[e],
            Some((&old.history[e * st..(e + 1) * st], old.live[e])),
        );
    }

    /// Copies the rows `rows` of `old`, unchanged, in one piece per column.
    fn copy_rows(&mut self, old: &WallList, rows: std::ops::Range<usize>) {
        let (a, b) = (old.start[rows.start] as usize, old.start[rows.end] as usize);
        let shift = self.row.len() as i64 - a as i64;
        self.row.extend_from_slice(&old.row[a..b]);
        self.body.extend_from_slice(&old.body[a..b]);
        self.feature.extend_from_slice(&old.feature[a..b]);
        self.id.extend_from_slice(&old.id[a..b]);
        self.gap.extend_from_slice(&old.gap[a..b]);
        self.live.extend_from_slice(&old.live[a..b]);
        let st = old.stride;
        self.history.extend_from_slice(&old.history[a * st..b * st]);
        self.start.extend(
            old.start[rows.start + 1..=rows.end]
                .iter()
                .map(|&s| (s as i64 + shift) as u32),
        );
    }

    fn end_row(&mut self) {
        self.start.push(self.row.len() as u32);
    }

    /// Installs the columns into `wl`, sizes the per-step columns and indexes the rows by id.
    fn install(self, wl: &mut WallList, store: &ParticleStore) {
        let m = self.row.len();
        wl.stride = self.stride;
        wl.start = self.start;
        wl.row = self.row;
        wl.body = self.body;
        wl.feature = self.feature;
        wl.id = self.id;
        wl.gap = self.gap;
        wl.history = self.history;
        wl.live = self.live;
        wl.delta.resize(m, f64::NEG_INFINITY);
        wl.normal.resize(m, [0.0; 3]);
        wl.point.resize(m, [0.0; 3]);
        wl.out.resize(m);
        wl.busy_rows = wl.start.windows(2).filter(|w| w[1] > w[0]).count();
        wl.ids
            .fill(store.index_of.len(), &store.id[..store.len()], &wl.start);
    }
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

    /// The candidates of row `i` (body by body, features ascending), and the surface motion
    /// bound of the row (m per step).
    fn candidates_of(
        &self,
        store: &ParticleStore,
        bodies: &[Body],
        i: usize,
        dt: f64,
        tmp: &mut Vec<(u32, f64)>,
        out: &mut Vec<Candidate>,
    ) -> f64 {
        out.clear();
        let (x, r) = (store.x[i], store.radius[i]);
        let mut rate: f64 = 0.0;
        for (b, body) in bodies.iter().enumerate() {
            tmp.clear();
            body.candidates(x, r, self.reach + self.skin, tmp);
            out.extend(tmp.iter().map(|&(f, g)| (b as u16, f, g)));
            rate = rate.max(body.surface_step_near(x, r + self.reach + self.skin, dt));
        }
        rate
    }

    /// Rebuilds every row: the candidates within `reach + skin` of each alive sphere's
    /// surface, carrying history by (particle id, body, feature).
    #[allow(clippy::too_many_arguments)]
    pub fn rebuild(
        &mut self,
        store: &ParticleStore,
        bodies: &[Body],
        reach: f64,
        skin: f64,
        stride: usize,
        step: u64,
        dt: f64,
    ) {
        let n = store.len();
        self.reach = reach;
        self.skin = skin;
        let this = &*self;
        let per_row: Vec<(Vec<Candidate>, f64)> = (0..n)
            .into_par_iter()
            .map_init(Vec::new, |tmp, i| {
                let mut v = Vec::new();
                if store.alive[i] == 0 {
                    return (v, 0.0);
                }
                let rate = this.candidates_of(store, bodies, i, dt, tmp, &mut v);
                (v, rate)
            })
            .collect();
        let carry = stride > 0 && self.stride == stride && !self.row.is_empty();
        let mut e = Entries::with_capacity(stride, n, self.row.len());
        for (i, (cands, _)) in per_row.iter().enumerate() {
            let pid = store.id[i] as usize;
            let old = if carry && pid < self.ids.start.len() {
                self.ids.start[pid] as usize..self.ids.end[pid] as usize
            } else {
                0..0
            };
            for &c in cands {
                let o = old
                    .clone()
                    .find(|&o| self.body[o] == c.0 && self.feature[o] == c.1);
                let h = o.map(|o| (&self.history[o * stride..(o + 1) * stride], 1));
                e.push(i, c, store.id[i], h);
            }
            e.end_row();
        }
        e.install(self, store);
        // History carried by id may come from an entry out of contact now.
        self.live.fill(1);
        self.x_ref = store.x.clone();
        self.ref_step = vec![step; n];
        self.rate = per_row.iter().map(|p| p.1).collect();
        self.reset_slack(store, step);
    }

    /// The bound of row `i` at `step`: how far its gaps can have shrunk since its refresh.
    #[inline]
    fn drift(&self, x: Vec3, i: usize, step: u64) -> f64 {
        vec3::norm(vec3::sub(x, self.x_ref[i])) + self.rate[i] * (step - self.ref_step[i]) as f64
    }

    /// Whether row `i`, now at `x`, must be refreshed at `step`: its bound has passed the skin
    /// (less a margin far above rounding, so the bound stays on the safe side).
    #[inline]
    pub(crate) fn row_due(&self, x: Vec3, i: usize, step: u64) -> bool {
        let left = self.skin * (1.0 - 1e-9) - self.rate[i] * (step - self.ref_step[i]) as f64;
        left < 0.0 || vec3::norm2(vec3::sub(x, self.x_ref[i])) > left * left
    }

    /// Recomputes the bound of [`WallList::may_be_due`] for `store`'s build positions, at
    /// `step`.
    pub(crate) fn reset_slack(&mut self, store: &ParticleStore, step: u64) {
        self.slack_step = step;
        if self.x_ref.len() != store.len() {
            self.slack = f64::NEG_INFINITY;
            self.max_rate = 0.0;
            return;
        }
        let this = &*self;
        let limit = self.skin * (1.0 - 1e-9);
        let (slack, max_rate) = (0..store.len())
            .into_par_iter()
            .with_min_len(1024)
            .filter(|&i| store.alive[i] != 0)
            .map(|i| {
                let r = this.rate[i];
                let used = vec3::norm(vec3::sub(store.x_build[i], this.x_ref[i]))
                    + r * (step - this.ref_step[i]) as f64;
                (limit - used, r)
            })
            .reduce(|| (f64::INFINITY, 0.0), |a, b| (a.0.min(b.0), a.1.max(b.1)));
        self.slack = slack;
        self.max_rate = max_rate;
    }

    /// False when no row can be due at `step` with every particle within `moved` of its
    /// position at the last pair-list build (m); true when rows must be checked.
    #[inline]
    pub(crate) fn may_be_due(&self, moved: f64, step: u64) -> bool {
        let left = self.slack - self.max_rate * (step - self.slack_step) as f64;
        // NOTE: the relative margin covers the rounding of the displacement and the bound.
        moved * (1.0 + 1e-9) >= left
    }

    /// Refreshes the rows whose bound has passed the skin (module documentation); returns
    /// how many.
    pub(crate) fn refresh_due(
        &mut self,
        store: &ParticleStore,
        bodies: &[Body],
        step: u64,
        dt: f64,
    ) -> usize {
        let n = store.len();
        if self.x_ref.len() != n {
            return 0;
        }
        let this = &*self;
        let any_due = (0..n)
            .into_par_iter()
            .with_min_len(1024)
            .any(|i| store.alive[i] != 0 && this.row_due(store.x[i], i, step));
        if !any_due {
            return 0;
        }
        // Rows past a share of the skin are refreshed with those that must be, so that the
        // list is rewritten every few dozen steps rather than every step.
        let early = 0.5 * self.skin;
        let due: Vec<u32> = (0..n)
            .into_par_iter()
            .with_min_len(1024)
            .filter(|&i| store.alive[i] != 0 && this.drift(store.x[i], i, step) > early)
            .map(|i| i as u32)
            .collect();
        let fresh: Vec<(Vec<Candidate>, f64)> = due
            .par_iter()
            .map_init(Vec::new, |tmp, &i| {
                let mut v = Vec::new();
                let rate = this.candidates_of(store, bodies, i as usize, dt, tmp, &mut v);
                (v, rate)
            })
            .collect();
        let st = self.stride;
        let mut e = Entries::with_capacity(st, n, self.row.len() + self.row.len() / 16);
        let mut next = 0;
        for (k, &i) in due.iter().enumerate() {
            let i = i as usize;
            e.copy_rows(self, next..i);
            // Both lists run body by body with features ascending: carry by merging.
            let old = self.start[i] as usize..self.start[i + 1] as usize;
            let mut o = old.start;
            for &c in &fresh[k].0 {
                while o < old.end && (self.body[o], self.feature[o]) < (c.0, c.1) {
                    o += 1;
                }
                let h = (o < old.end && (self.body[o], self.feature[o]) == (c.0, c.1))
                    .then(|| (&self.history[o * st..(o + 1) * st], self.live[o]));
                e.push(i, c, store.id[i], h);
            }
            e.end_row();
            next = i + 1;
        }
        e.copy_rows(self, next..n);
        e.install(self, store);
        for (k, &i) in due.iter().enumerate() {
            let i = i as usize;
            self.x_ref[i] = store.x[i];
            self.ref_step[i] = step;
            self.rate[i] = fresh[k].1;
        }
        self.reset_slack(store, step);
        due.len()
    }

    /// Follows a reordering of the particle rows: new row k was old row `order[k]` (rows
    /// left out are dropped); `store` is already reordered.
    pub(crate) fn permute(&mut self, order: &[u32], store: &ParticleStore) {
        if self.x_ref.is_empty() {
            return;
        }
        let mut e = Entries::with_capacity(self.stride, order.len(), self.row.len());
        for (k, &old) in order.iter().enumerate() {
            let old = old as usize;
            for o in self.start[old] as usize..self.start[old + 1] as usize {
                e.copy(self, o, k);
            }
            e.end_row();
        }
        e.install(self, store);
        self.rate = order.iter().map(|&o| self.rate[o as usize]).collect();
        self.x_ref = order.iter().map(|&o| self.x_ref[o as usize]).collect();
        self.ref_step = order.iter().map(|&o| self.ref_step[o as usize]).collect();
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.row.len() * (4 + 2 + 4 + 4 + 8 + 8 + 48 + 1)
            + self.out.bytes()
            + 8 * self.history.len()
            + 4 * self.start.len()
            + self.x_ref.len() * (24 + 8 + 8)
    }
}
