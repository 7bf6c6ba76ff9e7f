//! Contact laws composed at run time around plugins, beside the host that loads them:
//!
//! - [`WithRolling`]: a whole plugin law (normal, damping, tangential) with a built-in rolling
//!   part. The plugin reports, per contact, the repulsive elastic normal force and the normal
//!   stiffness (the ABI's optional output columns), which the rolling part scales with exactly
//!   as inside a compiled-in [`feedtwin_contact_sdk::Composed`] law, so with a built-in law as
//!   plugin the result is bit-identical to the compiled-in `+rolling` / `+cdt` law. History per
//!   contact: the plugin's slots, then the rolling part's.
//! - [`WithEffect`]: a base law with an additive effect plugin: the effect's force and torques
//!   are added to the base's for every contact; the contact stays active while either keeps
//!   it, its history is the base's slots then the effect's, and the reach is the larger one.
//!
//! Both evaluate their batch in runs of at most `CHUNK` contacts, each part's history repacked
//! into a dense block for its call and back.

use crate::Error;
use crate::plugin::PluginLaw;
use feedtwin_contact_sdk::parts::{RollingInput, RollingPart};
use feedtwin_contact_sdk::vec3::{self, Vec3};
use feedtwin_contact_sdk::{ContactBatch, ContactLaw, ContactOutput, MaterialTable, PairConstants};
use std::sync::{Arc, OnceLock};

/// Asks the plugin for its normal columns on an empty batch, so a plugin that cannot provide
/// them is refused when the law is built rather than at the first contact.
pub fn check_normal_columns(law: &PluginLaw) -> Result<(), Error> {
    let b = ContactBatch {
        delta: &[],
        normal: &[],
        v_rel: &[],
        w_rel: &[],
        r_eff: &[],
        m_eff: &[],
        arm_i: &[],
        arm_j: &[],
        inv_inertia_i: &[],
        inv_inertia_j: &[],
        pair: &[],
        dt: 0.0,
    };
    let mut out = ContactOutput {
        force: &mut [],
        torque_i: &mut [],
        torque_j: &mut [],
        f_normal: &mut [],
        keep: &mut [],
    };
    law.compute_with_normal_columns(&b, &mut [], &mut out, &mut [], &mut [])
}

/// Contacts per inner call of a composition (the engine's batch size).
const CHUNK: usize = 64;

/// The contacts `lo..hi` of a batch.
fn sub<'a>(b: &ContactBatch<'a>, lo: usize, hi: usize) -> ContactBatch<'a> {
    ContactBatch {
        delta: &b.delta[lo..hi],
        normal: &b.normal[lo..hi],
        v_rel: &b.v_rel[lo..hi],
        w_rel: &b.w_rel[lo..hi],
        r_eff: &b.r_eff[lo..hi],
        m_eff: &b.m_eff[lo..hi],
        arm_i: &b.arm_i[lo..hi],
        arm_j: &b.arm_j[lo..hi],
        inv_inertia_i: &b.inv_inertia_i[lo..hi],
        inv_inertia_j: &b.inv_inertia_j[lo..hi],
        pair: &b.pair[lo..hi],
        dt: b.dt,
    }
}

/// Calls `f` on consecutive runs of at most [`CHUNK`] contacts of `b`, with their history
/// (stride `stride`) and outputs, so compositions can keep per-run scratch on the stack.
fn chunked(
    b: &ContactBatch<'_>,
    history: &mut [f64],
    stride: usize,
    out: &mut ContactOutput<'_>,
    mut f: impl FnMut(&ContactBatch<'_>, &mut [f64], &mut ContactOutput<'_>),
) {
    for lo in (0..b.len()).step_by(CHUNK) {
        let hi = (lo + CHUNK).min(b.len());
        let mut o = ContactOutput {
            force: &mut out.force[lo..hi],
            torque_i: &mut out.torque_i[lo..hi],
            torque_j: &mut out.torque_j[lo..hi],
            f_normal: &mut out.f_normal[lo..hi],
            keep: &mut out.keep[lo..hi],
        };
        f(
            &sub(b, lo, hi),
            &mut history[lo * stride..hi * stride],
            &mut o,
        );
    }
}

/// Copies the first `w` slots of each of `n` records of stride `stride` from `src` (offset
/// `off` in each record) into the packed `dst`, or back when `back`.
fn repack(
    src: &mut [f64],
    dst: &mut [f64],
    n: usize,
    stride: usize,
    off: usize,
    w: usize,
    back: bool,
) {
    for k in 0..n {
        let s = &mut src[k * stride + off..k * stride + off + w];
        let d = &mut dst[k * w..(k + 1) * w];
        if back {
            s.copy_from_slice(d);
        } else {
            d.copy_from_slice(s);
        }
    }
}

/// A plugin law (normal, damping, tangential) with a built-in rolling part `R`.
pub struct WithRolling<R> {
    inner: Arc<PluginLaw>,
    rolling: R,
    pairs: Vec<PairConstants>,
    name: String,
    error: OnceLock<Error>,
}

impl<R: RollingPart> WithRolling<R> {
    /// Composes `inner` with `rolling` (named `inner` + `suffix`).
    pub fn new(inner: Arc<PluginLaw>, rolling: R, suffix: &str, materials: &MaterialTable) -> Self {
        Self {
            name: format!("{}{suffix}", inner.name()),
            inner,
            rolling,
            pairs: materials.pair_constants(),
            error: OnceLock::new(),
        }
    }

    /// The first error the plugin reported, if any.
    pub fn error(&self) -> Option<&Error> {
        self.error.get().or_else(|| self.inner.error())
    }

    fn chunk(&self, b: &ContactBatch<'_>, history: &mut [f64], out: &mut ContactOutput<'_>) {
        let n = b.len();
        let hi = self.inner.history_len();
        let stride = hi + R::HISTORY;
        let mut f_rep = [0.0; CHUNK];
        let mut k_n = [0.0; CHUNK];
        let mut h_inner = vec![0.0; n * hi];
        repack(history, &mut h_inner, n, stride, 0, hi, false);
        let r = self.inner.compute_with_normal_columns(
            b,
            &mut h_inner,
            out,
            &mut f_rep[..n],
            &mut k_n[..n],
        );
        if let Err(e) = r {
            let _ = self.error.set(e);
            out.force[..n].fill([f64::NAN; 3]);
            return;
        }
        repack(history, &mut h_inner, n, stride, 0, hi, true);
        for k in 0..n {
            let h_r = &mut history[k * stride + hi..(k + 1) * stride];
            if out.keep[k] == 0 {
                h_r.fill(0.0);
                continue;
            }
            let (ti, tj) = self.rolling.torque(
                &self.pairs[b.pair[k] as usize],
                &RollingInput::of(b, k, f_rep[k], k_n[k]),
                h_r,
            );
            out.torque_i[k] = vec3::add(out.torque_i[k], ti);
            out.torque_j[k] = vec3::add(out.torque_j[k], tj);
        }
    }
}

impl<R: RollingPart> ContactLaw for WithRolling<R> {
    fn name(&self) -> &str {
        &self.name
    }
    fn history_len(&self) -> usize {
        self.inner.history_len() + R::HISTORY
    }
    fn reach(&self, r_eff_max: f64) -> f64 {
        self.inner.reach(r_eff_max)
    }
    fn species_count(&self) -> usize {
        self.inner.species_count()
    }
    fn compute(&self, b: &ContactBatch<'_>, history: &mut [f64], out: &mut ContactOutput<'_>) {
        chunked(b, history, self.history_len(), out, |b, h, o| {
            self.chunk(b, h, o)
        });
    }
    fn contact_time(&self, pair: u32, r_eff: f64, m_eff: f64, speed: f64) -> Option<f64> {
        self.inner.contact_time(pair, r_eff, m_eff, speed)
    }
}

/// A base law with an additive effect plugin (see the module doc).
pub struct WithEffect {
    base: Arc<dyn ContactLaw>,
    effect: Arc<PluginLaw>,
    name: String,
}

impl WithEffect {
    /// Adds `effect` to `base`.
    pub fn new(base: Arc<dyn ContactLaw>, effect: Arc<PluginLaw>) -> Self {
        Self {
            name: format!("{}+effect:{}", base.name(), effect.name()),
            base,
            effect,
        }
    }

    /// The effect's law.
    pub fn effect(&self) -> &Arc<PluginLaw> {
        &self.effect
    }

    fn chunk(&self, b: &ContactBatch<'_>, history: &mut [f64], out: &mut ContactOutput<'_>) {
        let n = b.len();
        let (hb, he) = (self.base.history_len(), self.effect.history_len());
        let stride = hb + he;
        let mut h_b = vec![0.0; n * hb];
        let mut h_e = vec![0.0; n * he];
        repack(history, &mut h_b, n, stride, 0, hb, false);
        repack(history, &mut h_e, n, stride, hb, he, false);
        self.base.compute(b, &mut h_b, out);
        let mut force: [Vec3; CHUNK] = [vec3::ZERO; CHUNK];
        let mut ti: [Vec3; CHUNK] = [vec3::ZERO; CHUNK];
        let mut tj: [Vec3; CHUNK] = [vec3::ZERO; CHUNK];
        let mut f_n = [0.0; CHUNK];
        let mut keep = [0u8; CHUNK];
        self.effect.compute(
            b,
            &mut h_e,
            &mut ContactOutput {
                force: &mut force[..n],
                torque_i: &mut ti[..n],
                torque_j: &mut tj[..n],
                f_normal: &mut f_n[..n],
                keep: &mut keep[..n],
            },
        );
        for k in 0..n {
            out.force[k] = vec3::add(out.force[k], force[k]);
            out.torque_i[k] = vec3::add(out.torque_i[k], ti[k]);
            out.torque_j[k] = vec3::add(out.torque_j[k], tj[k]);
            out.f_normal[k] += f_n[k];
            out.keep[k] |= keep[k];
        }
        repack(history, &mut h_b, n, stride, 0, hb, true);
        repack(history, &mut h_e, n, stride, hb, he, true);
    }
}

impl ContactLaw for WithEffect {
    fn name(&self) -> &str {
        &self.name
    }
    fn history_len(&self) -> usize {
        self.base.history_len() + self.effect.history_len()
    }
    fn reach(&self, r_eff_max: f64) -> f64 {
        self.base.reach(r_eff_max).max(self.effect.reach(r_eff_max))
    }
    fn species_count(&self) -> usize {
        self.base.species_count()
    }
    fn compute(&self, b: &ContactBatch<'_>, history: &mut [f64], out: &mut ContactOutput<'_>) {
        chunked(b, history, self.history_len(), out, |b, h, o| {
            self.chunk(b, h, o)
        });
    }
    fn contact_time(&self, pair: u32, r_eff: f64, m_eff: f64, speed: f64) -> Option<f64> {
        self.base.contact_time(pair, r_eff, m_eff, speed)
    }
}
