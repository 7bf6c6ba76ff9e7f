//! Neighbour search: a uniform cell grid and a half Verlet list with a skin.
//!
//! The list holds every pair (i, j), i < j by row, whose surfaces are closer than
//! `reach + skin`, where `reach` is the contact law's interaction range beyond touching. A
//! pair's gap shrinks by at most the sum of its two particles' displacements, so the list is
//! rebuilt when the two largest displacements since the last build sum to more than the skin,
//! which guarantees no contact is missed between builds (walls keep their own rows,
//! [`crate::wall_contacts`]). Per-pair history is carried from the old list to the new one by
//! stable ids, so it survives rebuilds and spatial sorting.

use crate::Aabb;
use crate::particles::{IdRanges, NO_CLUMP, ParticleStore};
use feedtwin_contact_sdk::vec3::{self, Vec3};
use rayon::prelude::*;

/// A uniform grid of cubic cells over the domain, with particles bucketed by cell. Only the
/// block of cells around the alive particles is stored: a bed fills a small part of a
/// machine's domain, and a grid over all of it would cost more per build than the particles.
#[derive(Debug, Clone, Default)]
pub struct CellGrid {
    origin: Vec3,
    inv_cell: f64,
    /// Cells of the whole domain along each axis.
    domain_dims: [usize; 3],
    /// The stored block: its first cell and its size, in domain cells.
    offset: [usize; 3],
    dims: [usize; 3],
    /// `start[c]..start[c + 1]` indexes `rows` for cell c.
    start: Vec<u32>,
    /// Rows sorted by cell (stable within a cell).
    rows: Vec<u32>,
}

impl CellGrid {
    /// Buckets the alive rows of `store` into cells of size at least `cell` over `domain`.
    pub fn build(store: &ParticleStore, domain: &Aabb, cell: f64) -> Self {
        let ext = domain.extent();
        let dims = [0, 1, 2].map(|k| ((ext[k] / cell).floor() as usize).clamp(1, 1 << 10));
        let cell_size = (0..3)
            .map(|k| ext[k] / dims[k] as f64)
            .fold(f64::INFINITY, f64::min);
        let mut g = CellGrid {
            origin: domain.min,
            inv_cell: 1.0 / cell_size.max(cell),
            domain_dims: dims,
            offset: [0; 3],
            dims,
            start: Vec::new(),
            rows: Vec::new(),
        };
        // NOTE: with cells no smaller than `cell`, dims may have to shrink so every cell is at
        // least `cell` wide in each direction.
        for k in 0..3 {
            g.domain_dims[k] = ((ext[k] * g.inv_cell).floor() as usize).max(1);
        }
        // The block spans the domain cells of the alive particles; cells are numbered within
        // it in the same (z, y, x) order as over the whole domain, so sorting by cell gives
        // the same order either way.
        let (lo, hi) = store
            .x
            .par_iter()
            .zip(store.alive.par_iter())
            .filter(|&(_, &a)| a != 0)
            .map(|(&p, _)| {
                let c = g.domain_coord(p);
                (c, c)
            })
            .reduce(
                || ([usize::MAX; 3], [0; 3]),
                |a, b| {
                    (
                        [0, 1, 2].map(|k| a.0[k].min(b.0[k])),
                        [0, 1, 2].map(|k| a.1[k].max(b.1[k])),
                    )
                },
            );
        if lo[0] <= hi[0] {
            g.offset = lo;
            g.dims = [0, 1, 2].map(|k| hi[k] - lo[k] + 1);
        } else {
            g.dims = [1; 3];
        }
        let ncell = g.dims[0] * g.dims[1] * g.dims[2];
        let cells: Vec<u32> = store.x.par_iter().map(|&p| g.cell_of(p) as u32).collect();
        let mut count = vec![0u32; ncell + 1];
        for (r, &c) in cells.iter().enumerate() {
            if store.alive[r] != 0 {
                count[c as usize + 1] += 1;
            }
        }
        for c in 0..ncell {
            count[c + 1] += count[c];
        }
        let mut fill = count.clone();
        let mut rows = vec![0u32; count[ncell] as usize];
        for (r, &c) in cells.iter().enumerate() {
            if store.alive[r] != 0 {
                rows[fill[c as usize] as usize] = r as u32;
                fill[c as usize] += 1;
            }
        }
        g.start = count;
        g.rows = rows;
        g
    }

    /// The cell of `p` over the whole domain.
    #[inline]
    fn domain_coord(&self, p: Vec3) -> [usize; 3] {
        [0, 1, 2].map(|k| {
            let c = ((p[k] - self.origin[k]) * self.inv_cell).floor();
            (c.max(0.0) as usize).min(self.domain_dims[k] - 1)
        })
    }

    /// The cell of `p` in the stored block (clamped to it).
    #[inline]
    fn coord(&self, p: Vec3) -> [usize; 3] {
        let c = self.domain_coord(p);
        [0, 1, 2].map(|k| c[k].saturating_sub(self.offset[k]).min(self.dims[k] - 1))
    }

    #[inline]
    fn cell_of(&self, p: Vec3) -> usize {
        let c = self.coord(p);
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// Rows sorted by cell index: a space-filling-friendly order for spatial sorting.
    pub fn rows_by_cell(&self) -> &[u32] {
        &self.rows
    }

    /// Calls `f` for every alive row in the 27 cells around `p`, in a fixed order.
    #[inline]
    pub fn for_each_near(&self, p: Vec3, mut f: impl FnMut(u32)) {
        let c = self.coord(p);
        let lo = c.map(|v| v.saturating_sub(1));
        let hi = [0, 1, 2].map(|k| (c[k] + 1).min(self.dims[k] - 1));
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                let base = (z * self.dims[1] + y) * self.dims[0];
                let a = self.start[base + lo[0]] as usize;
                let b = self.start[base + hi[0] + 1] as usize;
                for &r in &self.rows[a..b] {
                    f(r);
                }
            }
        }
    }
}

/// The half Verlet list with per-pair history.
#[derive(Debug, Clone, Default)]
pub struct NeighborList {
    /// `start[i]..start[i + 1]` are the pairs of row i.
    pub start: Vec<u32>,
    /// Partner row j (> i) of each pair.
    pub j: Vec<u32>,
    /// History slots, `stride` per pair.
    pub history: Vec<f64>,
    /// History slots per pair.
    pub stride: usize,
    /// Stable id of each pair's j at build time.
    pub j_id: Vec<u32>,
    /// For carrying history: the pairs of each id as i at build time.
    pub(crate) ids: IdRanges,
}

impl NeighborList {
    /// Number of pairs.
    pub fn len(&self) -> usize {
        self.j.len()
    }

    /// True when there is no pair.
    pub fn is_empty(&self) -> bool {
        self.j.is_empty()
    }

    /// Rebuilds the list for `store` over `grid`: pairs whose gap is below `range`.
    pub fn rebuild(&mut self, store: &ParticleStore, grid: &CellGrid, range: f64, stride: usize) {
        let n = store.len();
        let pairs_of = |i: usize, out: &mut Vec<u32>| {
            out.clear();
            if store.alive[i] == 0 {
                return;
            }
            let xi = store.x[i];
            let ri = store.radius[i];
            let ci = store.clump[i];
            grid.for_each_near(xi, |r| {
                let j = r as usize;
                if j <= i || (ci != NO_CLUMP && store.clump[j] == ci) {
                    return;
                }
                let cut = ri + store.radius[j] + range;
                if vec3::norm2(vec3::sub(xi, store.x[j])) < cut * cut {
                    out.push(r);
                }
            });
            // NOTE: ascending partner rows make the j accesses of the force loop monotone
            // within a row, which helps the hardware prefetcher after spatial sorting.
            out.sort_unstable();
        };
        // Rows in blocks, each block's partners and counts in two flat vectors: a few dozen
        // allocations per build instead of one per row.
        const BLOCK: usize = 512;
        let blocks: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(BLOCK))
            .into_par_iter()
            .map(|b| {
                let mut js = Vec::new();
                let mut counts = Vec::with_capacity(BLOCK);
                let mut buf = Vec::new();
                for i in b * BLOCK..((b + 1) * BLOCK).min(n) {
                    pairs_of(i, &mut buf);
                    counts.push(buf.len() as u32);
                    js.extend_from_slice(&buf);
                }
                (js, counts)
            })
            .collect();
        let mut start = Vec::with_capacity(n + 1);
        start.push(0u32);
        let mut total = 0u32;
        for (_, counts) in &blocks {
            for &c in counts {
                total += c;
                start.push(total);
            }
        }
        let mut j = Vec::with_capacity(total as usize);
        for (js, _) in &blocks {
            j.extend_from_slice(js);
        }
        drop(blocks);
        let i_id: Vec<u32> = (0..n)
            .flat_map(|i| std::iter::repeat_n(store.id[i], (start[i + 1] - start[i]) as usize))
            .collect();
        let j_id: Vec<u32> = j.iter().map(|&r| store.id[r as usize]).collect();

        // Carry history by (id, id): look in the old rows of i's id, then of j's id.
        let mut history = vec![0.0; j.len() * stride];
        if stride > 0 && !self.j.is_empty() && self.stride == stride {
            let old = &*self;
            history
                .par_chunks_mut(stride)
                .zip(i_id.par_iter().zip(j_id.par_iter()))
                .for_each(|(h, (&a, &b))| {
                    if let Some(p) = old.find(a, b).or_else(|| old.find(b, a)) {
                        h.copy_from_slice(&old.history[p * stride..(p + 1) * stride]);
                    }
                });
        }

        // Id-indexed ranges for the next carry-over.
        let mut ids = IdRanges::default();
        ids.fill(store.index_of.len(), &store.id[..n], &start);

        *self = NeighborList {
            start,
            j,
            history,
            stride,
            j_id,
            ids,
        };
    }

    /// Index of the pair (a, b) stored with a as i, if present.
    fn find(&self, a: u32, b: u32) -> Option<usize> {
        let a = a as usize;
        if a >= self.ids.start.len() {
            return None;
        }
        (self.ids.start[a] as usize..self.ids.end[a] as usize).find(|&p| self.j_id[p] == b)
    }

    /// Bytes held by the list (for memory reports).
    pub fn bytes(&self) -> usize {
        4 * (self.start.len() + self.j.len() * 2) + 8 * self.history.len() + self.ids.bytes()
    }
}

/// Brute-force list of touching-or-near pairs (i < j by row), for tests.
pub fn brute_force_pairs(store: &ParticleStore, range: f64) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    for i in 0..store.len() {
        for j in i + 1..store.len() {
            if store.alive[i] == 0 || store.alive[j] == 0 {
                continue;
            }
            if store.clump[i] != NO_CLUMP && store.clump[i] == store.clump[j] {
                continue;
            }
            let cut = store.radius[i] + store.radius[j] + range;
            if vec3::norm2(vec3::sub(store.x[i], store.x[j])) < cut * cut {
                out.push((i as u32, j as u32));
            }
        }
    }
    out
}
