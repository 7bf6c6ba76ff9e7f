//! The batch machinery both contact stages share: the gathered geometry of up to [`BATCH`]
//! contacts, the packed in-reach contacts with their history, and the per-entry result
//! columns.

use feedtwin_contact_sdk::vec3::Vec3;
use feedtwin_contact_sdk::{ContactBatch, ContactLaw, ContactOutput};

/// Contacts per law call: large enough to amortise the call, small enough for L1.
pub const BATCH: usize = 64;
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

/// The geometry of up to [`BATCH`] contacts, column by column, as the law reads it.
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
    pub(crate) row_j: [u32; BATCH],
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

    /// Stores packed contact `k`'s force and flag in its slot of `fo` and `kp`; returns the
    /// slot and the force.
    #[inline(always)]
    pub(crate) fn store_force(&self, k: usize, fo: &mut [Vec3], kp: &mut [u8]) -> (usize, Vec3) {
        let q = self.slot[k] as usize;
        let f = self.force[k];
        fo[q] = f;
        kp[q] = self.keep[k];
        (q, f)
    }

    pub(crate) fn clear(&mut self) {
        self.n = 0;
    }
}

/// Copies a contact's few history slots without a call to `memcpy`, which a runtime length
/// would otherwise produce for every contact.
#[inline(always)]
fn copy_history(dst: &mut [f64], src: &[f64]) {
    // NOTE: one `copy_from_slice` per length is merged by the optimiser into a single
    // `memcpy` of runtime length (seen in profiles as 5 % of a step in `memmove`), and so is
    // a loop. Scalar moves, in blocks of four and then one by one, stay inline moves for the
    // lengths of the built-in laws (3 to 8); a longer history (a plugin's) is copied whole.
    let n = dst.len();
    if n > 8 || src.len() != n {
        dst.copy_from_slice(src);
        return;
    }
    let mut o = 0;
    if n >= 4 {
        dst[0] = src[0];
        dst[1] = src[1];
        dst[2] = src[2];
        dst[3] = src[3];
        o = 4;
    }
    if n == 8 {
        dst[4] = src[4];
        dst[5] = src[5];
        dst[6] = src[6];
        dst[7] = src[7];
        return;
    }
    match n - o {
        1 => dst[o] = src[o],
        2 => {
            dst[o] = src[o];
            dst[o + 1] = src[o + 1];
        }
        3 => {
            dst[o] = src[o];
            dst[o + 1] = src[o + 1];
            dst[o + 2] = src[o + 2];
        }
        _ => {}
    }
}
