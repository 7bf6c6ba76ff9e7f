//! A contact law assembled from parts, evaluated in the one fixed order:
//!
//! 1. normal (elastic and adhesive force, contact state),
//! 2. damping of the normal motion,
//! 3. tangential (spring with history, damping, Coulomb limit μs F_b on a normal force F_b,
//!    without its damping part),
//! 4. rolling resistance (limit on the same F_b; it also receives the normal stiffness
//!    `k_damping` and R* for an elastic rolling spring).
//!
//! The force basis F_b of both limits is the law's [`LimitBasis`]: the repulsive elastic part
//! (the default), the net elastic force, or the net force plus twice the pull-off force
//! (Thornton 1991). They differ only for adhesive laws, where at zero net load the repulsive
//! JKR part is 12πγR*, four times the pull-off force 3πγR*.
//!
//! History layout per contact: `[normal | tangential | rolling]`, each part's slots in turn.

use crate::ContactLaw;
use crate::batch::{ContactBatch, ContactOutput};
use crate::lanes::{self, LANES};
use crate::material::{MaterialTable, PairConstants};
use crate::parts::{
    DampingPart, NormalPart, RollingInput, RollingLanes, RollingPart, TangentialInput,
    TangentialLanes, TangentialPart,
};
use crate::vec3::{self, Vec3};

/// The normal force F_b the Coulomb limit μs F_b and the rolling limit μr F_b Ri scale with.
///
/// With F the elastic normal force (adhesion included, damping excluded) and F_rep its
/// repulsive part ([`crate::parts::NormalState`]), F_c = 3πγR* the JKR pull-off force
/// (Johnson, Kendall & Roberts 1971, with γ per surface):
///
/// | basis | F_b | at zero net load | at pull-off (F = −F_c) |
/// |---|---|---|---|
/// | `Repulsive` | max(F_rep, 0) | 4 F_c | F_c |
/// | `Net` | max(F, 0) | 0 | 0 |
/// | `NetPlusTwicePullOff` | max(F + 2F_c, 0) | 2 F_c | F_c |
///
/// `Repulsive` is the EDEM-style JKR friction basis; `NetPlusTwicePullOff` is Thornton's
/// sliding criterion T = μ (P + 2P_c) (Thornton 1991, J. Phys. D 24, 1942; Thornton & Yin
/// 1991, Powder Technol. 65, 153); `Net` is the non-adhesive Coulomb law applied to the net
/// force. For laws without adhesion (γ = 0) all three are the same force.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum LimitBasis {
    /// The repulsive elastic part (the Hertz part of JKR).
    #[default]
    Repulsive,
    /// The net elastic force, clipped at zero.
    Net,
    /// The net elastic force plus twice the pull-off force 3πγR*, clipped at zero.
    NetPlusTwicePullOff,
}

impl LimitBasis {
    /// Every basis with its name in a law spec (`+limit:NAME`).
    pub const NAMES: [(&'static str, LimitBasis); 3] = [
        ("repulsive", LimitBasis::Repulsive),
        ("net", LimitBasis::Net),
        ("thornton", LimitBasis::NetPlusTwicePullOff),
    ];

    /// The basis named `name` in a law spec.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::NAMES
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, b)| *b)
    }

    /// The name of the basis in a law spec.
    pub fn name(self) -> &'static str {
        Self::NAMES
            .iter()
            .find(|(_, b)| *b == self)
            .map_or("", |(n, _)| n)
    }

    /// F_b for elastic force `f_elastic`, its repulsive part `f_repulsive` and, for the
    /// pull-off force 3πγR*, surface energy `gamma` and effective radius `r_eff`.
    #[inline(always)]
    pub fn force(self, f_elastic: f64, f_repulsive: f64, gamma: f64, r_eff: f64) -> f64 {
        match self {
            LimitBasis::Repulsive => f_repulsive,
            LimitBasis::Net => f_elastic,
            LimitBasis::NetPlusTwicePullOff => {
                f_elastic + 6.0 * std::f64::consts::PI * gamma * r_eff
            }
        }
        .max(0.0)
    }
}

/// A law made of a normal part `N`, damping `D`, tangential part `T` and rolling part `R`.
#[derive(Debug, Clone)]
pub struct Composed<N, D, T, R> {
    name: String,
    limit: LimitBasis,
    /// The normal part.
    pub normal: N,
    /// The damping part (used for the normal and the tangential springs).
    pub damping: D,
    /// The tangential part.
    pub tangential: T,
    /// The rolling part.
    pub rolling: R,
    pairs: Vec<PairConstants>,
    n_species: usize,
}

impl<N: NormalPart, D: DampingPart, T: TangentialPart, R: RollingPart> Composed<N, D, T, R> {
    /// Assembles a law named `name` over the species pairs of `materials`.
    pub fn new(
        name: &str,
        materials: &MaterialTable,
        normal: N,
        damping: D,
        tangential: T,
        rolling: R,
    ) -> Self {
        Self {
            name: name.to_string(),
            limit: LimitBasis::default(),
            normal,
            damping,
            tangential,
            rolling,
            pairs: materials.pair_constants(),
            n_species: materials.len(),
        }
    }

    /// The same law with the force basis `limit` of its Coulomb and rolling limits.
    pub fn with_limit(mut self, limit: LimitBasis) -> Self {
        self.limit = limit;
        self
    }

    /// The force basis of the Coulomb and rolling limits.
    pub fn limit(&self) -> LimitBasis {
        self.limit
    }

    /// The precomputed constants of every species pair.
    pub fn pairs(&self) -> &[PairConstants] {
        &self.pairs
    }

    const H_N: usize = N::HISTORY;
    const H_T: usize = T::HISTORY;
    const H: usize = N::HISTORY + T::HISTORY + R::HISTORY;

    /// Evaluates one contact; returns (force on i, torque on i, torque on j, signed normal
    /// force, active).
    #[inline(always)]
    fn one(&self, b: &ContactBatch<'_>, k: usize, h: &mut [f64]) -> (Vec3, Vec3, Vec3, f64, bool) {
        let p = &self.pairs[b.pair[k] as usize];
        let (h_n, rest) = h.split_at_mut(Self::H_N);
        let (h_t, h_r) = rest.split_at_mut(Self::H_T);
        let ns = self.normal.evaluate(p, b.delta[k], b.r_eff[k], h_n);
        if !ns.active {
            h_t.fill(0.0);
            h_r.fill(0.0);
            return (vec3::ZERO, vec3::ZERO, vec3::ZERO, 0.0, false);
        }
        let n = b.normal[k];
        let v = b.v_rel[k];
        let vn = vec3::dot(v, n);
        let c_n = self.damping.coefficient(p, ns.k_damping, b.m_eff[k]);
        // NOTE: the total normal force is not clipped at zero (docs/VERIFICATION.md conventions):
        // clipping would change the restitution with impact speed.
        let f_n = ns.f_elastic - c_n * vn;
        // The Coulomb and rolling limits scale with an elastic force, without damping. The
        // damping force integrates to zero over a contact (it is f(δ) dδ/dt, so its integral
        // is ∫f(δ) dδ over a path that returns to δ = 0), hence the friction impulse in gross
        // sliding is μ times the full normal impulse m(1+e)v for every e, as rigid-body impact
        // theory assumes (Chung & Ooi 2011, tests 4, 6-8). Using the damped force clipped at
        // zero instead gives 1.034 μ times the normal impulse at e = 0.5.
        let f_limit_basis = self
            .limit
            .force(ns.f_elastic, ns.f_repulsive, p.gamma, b.r_eff[k]);
        let v_t = vec3::axpy(v, -vn, n);
        let ft = self.tangential.force(
            &self.damping,
            p,
            &ns,
            &TangentialInput {
                normal: n,
                v_t,
                m_eff: b.m_eff[k],
                f_limit: p.mu_s * f_limit_basis,
                dt: b.dt,
            },
            h_t,
        );
        let (ti, tj) =
            self.rolling
                .torque(p, &RollingInput::of(b, k, f_limit_basis, ns.k_damping), h_r);
        (vec3::axpy(ft, f_n, n), ti, tj, f_n, true)
    }

    /// [`Self::one`] for contacts `k0..k0 + 4` of `b` side by side, their history records in
    /// `h` (four strides); writes the outputs of those contacts. Each lane computes what
    /// [`Self::one`] computes, in the same order, and an inactive lane ends as it does there:
    /// zero outputs and its tangential and rolling records cleared.
    #[inline(always)]
    fn four(&self, b: &ContactBatch<'_>, k0: usize, h: &mut [f64], out: &mut ContactOutput<'_>) {
        let pair = &b.pair[k0..k0 + LANES];
        let p: [&PairConstants; LANES] = [0, 1, 2, 3].map(|l| &self.pairs[pair[l] as usize]);
        let delta = lanes::gather(b.delta, k0);
        let r_eff = lanes::gather(b.r_eff, k0);
        let m_eff = lanes::gather(b.m_eff, k0);
        let ns = self.normal.evaluate_lanes(&p, delta, r_eff, h, Self::H, 0);
        let n = lanes::gather3(b.normal, k0);
        let v = lanes::gather3(b.v_rel, k0);
        let vn = lanes::dot(&v, &n);
        let c_n = self.damping.coefficient_lanes(&p, ns.k_damping, m_eff);
        let f_n = ns.f_elastic - c_n * vn;
        let basis = {
            let (fe, fr, r) = (
                ns.f_elastic.to_array(),
                ns.f_repulsive.to_array(),
                r_eff.to_array(),
            );
            lanes::lanes(|l| self.limit.force(fe[l], fr[l], p[l].gamma, r[l]))
        };
        let v_t = lanes::axpy(&v, -vn, &n);
        let input = TangentialLanes {
            normal: n,
            v_t,
            m_eff,
            f_limit: lanes::field(&p, |q| q.mu_s) * basis,
            dt: b.dt,
        };
        let ft = self
            .tangential
            .force_lanes(&self.damping, &p, &ns, &input, h, Self::H, Self::H_N);
        let rolling = RollingLanes::of(b, k0, basis, ns.k_damping);
        let (ti, tj) =
            self.rolling
                .torque_lanes(&p, ns.active, &rolling, h, Self::H, Self::H_N + Self::H_T);
        let f = lanes::split3(&lanes::axpy(&ft, f_n, &n));
        let (ti, tj) = (lanes::split3(&ti), lanes::split3(&tj));
        let f_n = f_n.to_array();
        for l in 0..LANES {
            let k = k0 + l;
            if lanes::on(ns.active, l) {
                out.force[k] = f[l];
                out.torque_i[k] = ti[l];
                out.torque_j[k] = tj[l];
                out.f_normal[k] = f_n[l];
                out.keep[k] = 1;
            } else {
                out.force[k] = vec3::ZERO;
                out.torque_i[k] = vec3::ZERO;
                out.torque_j[k] = vec3::ZERO;
                out.f_normal[k] = 0.0;
                out.keep[k] = 0;
                h[l * Self::H + Self::H_N..(l + 1) * Self::H].fill(0.0);
            }
        }
    }
}

impl<N: NormalPart, D: DampingPart, T: TangentialPart, R: RollingPart> ContactLaw
    for Composed<N, D, T, R>
{
    fn name(&self) -> &str {
        &self.name
    }

    fn history_len(&self) -> usize {
        Self::H
    }

    fn reach(&self, r_eff_max: f64) -> f64 {
        self.normal.reach(&self.pairs, r_eff_max)
    }

    fn species_count(&self) -> usize {
        self.n_species
    }

    fn compute(&self, b: &ContactBatch<'_>, history: &mut [f64], out: &mut ContactOutput<'_>) {
        let stride = Self::H;
        let n = b.len();
        debug_assert_eq!(history.len(), n * stride);
        // NOTE: every column re-sliced to exactly n entries, so that with k < n the compiler
        // drops the bounds checks of the per-contact loads and stores (a measurable share of
        // a contact's instructions).
        let b = ContactBatch {
            delta: &b.delta[..n],
            normal: &b.normal[..n],
            v_rel: &b.v_rel[..n],
            w_rel: &b.w_rel[..n],
            r_eff: &b.r_eff[..n],
            m_eff: &b.m_eff[..n],
            arm_i: &b.arm_i[..n],
            arm_j: &b.arm_j[..n],
            inv_inertia_i: &b.inv_inertia_i[..n],
            inv_inertia_j: &b.inv_inertia_j[..n],
            pair: &b.pair[..n],
            dt: b.dt,
        };
        let force = &mut out.force[..n];
        let torque_i = &mut out.torque_i[..n];
        let torque_j = &mut out.torque_j[..n];
        let f_normal = &mut out.f_normal[..n];
        let keep = &mut out.keep[..n];
        let history = &mut history[..n * stride];
        // Four at a time while four are left, then one by one: the same results either way.
        let full = n / LANES * LANES;
        {
            let mut out = ContactOutput {
                force: &mut *force,
                torque_i: &mut *torque_i,
                torque_j: &mut *torque_j,
                f_normal: &mut *f_normal,
                keep: &mut *keep,
            };
            for k0 in (0..full).step_by(LANES) {
                self.four(
                    &b,
                    k0,
                    &mut history[k0 * stride..(k0 + LANES) * stride],
                    &mut out,
                );
            }
        }
        for k in full..n {
            let h = &mut history[k * stride..(k + 1) * stride];
            let (f, ti, tj, fn_, active) = self.one(&b, k, h);
            force[k] = f;
            torque_i[k] = ti;
            torque_j[k] = tj;
            f_normal[k] = fn_;
            keep[k] = active as u8;
        }
    }

    fn contact_time(&self, pair: u32, r_eff: f64, m_eff: f64, speed: f64) -> Option<f64> {
        self.normal
            .contact_time(&self.pairs[pair as usize], r_eff, m_eff, speed)
    }
}
