//! The parts a contact law is composed of, one trait per family, called in the fixed order
//! normal → damping → tangential → rolling by [`crate::Composed`].
//!
//! Concrete parts live in the model crates (`normal::Hertz` in `feedtwin-hertz-mindlin`,
//! `normal::Jkr` in `feedtwin-hm-jkr`, `rolling::ConstantTorque` and `rolling::ElasticPlastic`
//! in `feedtwin-rolling`, ...);
//! this module only fixes what each part receives and returns.

use crate::batch::ContactBatch;
use crate::lanes::{self, LANES, Lanes, Mask, Vec3Lanes};
use crate::material::PairConstants;
use crate::vec3::Vec3;

/// What the normal part reports about one contact.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct NormalState {
    /// Whether the surfaces interact (contact formed and not yet broken).
    pub active: bool,
    /// Elastic (and adhesive) normal force, positive when repulsive (N).
    pub f_elastic: f64,
    /// Repulsive part of `f_elastic` (the Hertz part for JKR), the default basis of the
    /// Coulomb and rolling limits ([`crate::LimitBasis`]) (N).
    pub f_repulsive: f64,
    /// Stiffness used by the damping part: Sn = 2E*a for Hertzian laws, k_n for linear (N/m).
    pub k_damping: f64,
    /// Contact radius a (m), the basis of the Mindlin tangential stiffness St = 8G*a.
    pub contact_radius: f64,
}

/// [`NormalState`] of four contacts ([`crate::lanes`]); an inactive lane's fields are zero.
#[derive(Debug, Clone, Copy, Default)]
pub struct NormalLanes {
    /// Whether each contact is active.
    pub active: Mask,
    /// Elastic (and adhesive) normal force (N).
    pub f_elastic: Lanes,
    /// Repulsive part of `f_elastic` (N).
    pub f_repulsive: Lanes,
    /// Stiffness used by the damping part (N/m).
    pub k_damping: Lanes,
    /// Contact radius (m).
    pub contact_radius: Lanes,
}

impl NormalLanes {
    /// Lane `l` as one contact's state.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> NormalState {
        NormalState {
            active: lanes::on(self.active, l),
            f_elastic: self.f_elastic.as_array()[l],
            f_repulsive: self.f_repulsive.as_array()[l],
            k_damping: self.k_damping.as_array()[l],
            contact_radius: self.contact_radius.as_array()[l],
        }
    }

    /// Four states as lanes.
    #[inline(always)]
    pub fn of(s: &[NormalState; LANES]) -> Self {
        Self {
            active: lanes::mask(|l| s[l].active),
            f_elastic: lanes::lanes(|l| s[l].f_elastic),
            f_repulsive: lanes::lanes(|l| s[l].f_repulsive),
            k_damping: lanes::lanes(|l| s[l].k_damping),
            contact_radius: lanes::lanes(|l| s[l].contact_radius),
        }
    }
}

/// The normal elastic (and adhesive) force.
pub trait NormalPart: Send + Sync {
    /// History slots this part uses; none, the default, for a part without memory.
    const HISTORY: usize = 0;
    /// Reach beyond touching (m) for any pair of `pairs` with R* ≤ `r_eff_max`; zero, the
    /// default, for a purely repulsive part.
    #[inline]
    fn reach(&self, pairs: &[PairConstants], r_eff_max: f64) -> f64 {
        let _ = (pairs, r_eff_max);
        0.0
    }
    /// Evaluates the normal part for overlap `delta` (m) and effective radius `r_eff` (m).
    fn evaluate(
        &self,
        p: &PairConstants,
        delta: f64,
        r_eff: f64,
        history: &mut [f64],
    ) -> NormalState;
    /// [`NormalPart::evaluate`] for four contacts, lane `l`'s history slots at
    /// `history[l * stride + base..]`; bit for bit the scalar results. The default evaluates
    /// lane by lane; a part overrides it with a lane-wise form ([`crate::lanes`]).
    #[inline(always)]
    fn evaluate_lanes(
        &self,
        p: &[&PairConstants; LANES],
        delta: Lanes,
        r_eff: Lanes,
        history: &mut [f64],
        stride: usize,
        base: usize,
    ) -> NormalLanes {
        let (delta, r_eff) = (delta.to_array(), r_eff.to_array());
        NormalLanes::of(&std::array::from_fn(|l| {
            let h = lanes::record(history, stride, base, l, Self::HISTORY);
            self.evaluate(p[l], delta[l], r_eff[l], h)
        }))
    }
    /// Contact duration estimate (s) for the time-step guard, if known.
    fn contact_time(&self, p: &PairConstants, r_eff: f64, m_eff: f64, speed: f64) -> Option<f64>;
}

/// Viscous damping: returns the coefficient c ≥ 0 (N s/m) of a force −c v for a spring of
/// stiffness `k` (N/m) between effective mass `m_eff`.
pub trait DampingPart: Send + Sync {
    /// The damping coefficient.
    fn coefficient(&self, p: &PairConstants, k: f64, m_eff: f64) -> f64;
    /// The coefficient of four contacts, lane by lane.
    #[inline(always)]
    fn coefficient_lanes(&self, p: &[&PairConstants; LANES], k: Lanes, m_eff: Lanes) -> Lanes {
        let (k, m_eff) = (k.to_array(), m_eff.to_array());
        lanes::lanes(|l| self.coefficient(p[l], k[l], m_eff[l]))
    }
}

/// Inputs of the tangential part for one contact.
#[derive(Debug, Clone, Copy)]
pub struct TangentialInput {
    /// Unit normal from j to i.
    pub normal: Vec3,
    /// Tangential relative velocity of i w.r.t. j at the contact point (m/s).
    pub v_t: Vec3,
    /// Effective mass (kg).
    pub m_eff: f64,
    /// Limit of the tangential force magnitude, μs times the law's limit force basis
    /// ([`crate::LimitBasis`]) (N).
    pub f_limit: f64,
    /// Time step (s).
    pub dt: f64,
}

/// [`TangentialInput`] of four contacts.
#[derive(Debug, Clone, Copy)]
pub struct TangentialLanes {
    /// Unit normal from j to i.
    pub normal: Vec3Lanes,
    /// Tangential relative velocity (m/s).
    pub v_t: Vec3Lanes,
    /// Effective mass (kg).
    pub m_eff: Lanes,
    /// Limit of the tangential force magnitude (N).
    pub f_limit: Lanes,
    /// Time step (s).
    pub dt: f64,
}

impl TangentialLanes {
    /// Lane `l` as one contact's input.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> TangentialInput {
        TangentialInput {
            normal: lanes::split3(&self.normal)[l],
            v_t: lanes::split3(&self.v_t)[l],
            m_eff: self.m_eff.as_array()[l],
            f_limit: self.f_limit.as_array()[l],
            dt: self.dt,
        }
    }
}

/// The tangential (friction) force, with history.
pub trait TangentialPart: Send + Sync {
    /// History slots this part uses.
    const HISTORY: usize;
    /// Tangential force on i (N), updating `history`.
    fn force<D: DampingPart>(
        &self,
        damping: &D,
        p: &PairConstants,
        normal: &NormalState,
        input: &TangentialInput,
        history: &mut [f64],
    ) -> Vec3;
    /// [`TangentialPart::force`] for four contacts, lane `l`'s slots at
    /// `history[l * stride + base..]`. The value and history of an inactive lane are
    /// unspecified (the caller clears them); active lanes are bit for bit the scalar results.
    /// The default evaluates the active lanes one by one.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn force_lanes<D: DampingPart>(
        &self,
        damping: &D,
        p: &[&PairConstants; LANES],
        normal: &NormalLanes,
        input: &TangentialLanes,
        history: &mut [f64],
        stride: usize,
        base: usize,
    ) -> Vec3Lanes {
        let mut out = [[0.0; 3]; LANES];
        for (l, o) in out.iter_mut().enumerate() {
            if lanes::on(normal.active, l) {
                let h = lanes::record(history, stride, base, l, Self::HISTORY);
                *o = self.force(damping, p[l], &normal.lane(l), &input.lane(l), h);
            }
        }
        std::array::from_fn(|c| lanes::lanes(|l| out[l][c]))
    }
}

/// [`RollingInput`] of four contacts.
#[derive(Debug, Clone, Copy)]
pub struct RollingLanes {
    /// Unit normal from j to i.
    pub normal: Vec3Lanes,
    /// ω_i − ω_j (rad/s).
    pub w_rel: Vec3Lanes,
    /// Normal force the resistance scales with (N, ≥ 0).
    pub f_normal: Lanes,
    /// Current normal contact stiffness (N/m).
    pub k_normal: Lanes,
    /// Effective radius (m).
    pub r_eff: Lanes,
    /// Distance from the contact point to i's centre of mass (m).
    pub arm_i: Lanes,
    /// Distance from the contact point to j's centre of mass (m).
    pub arm_j: Lanes,
    /// 1/I of i (1/(kg m²)).
    pub inv_inertia_i: Lanes,
    /// 1/I of j (1/(kg m²)).
    pub inv_inertia_j: Lanes,
    /// Time step (s).
    pub dt: f64,
}

impl RollingLanes {
    /// The input of contacts `k0..k0 + 4` of `b`, with the normal forces `f_normal` and
    /// stiffnesses `k_normal`.
    #[inline(always)]
    pub fn of(b: &ContactBatch<'_>, k0: usize, f_normal: Lanes, k_normal: Lanes) -> Self {
        Self {
            normal: lanes::gather3(b.normal, k0),
            w_rel: lanes::gather3(b.w_rel, k0),
            f_normal,
            k_normal,
            r_eff: lanes::gather(b.r_eff, k0),
            arm_i: lanes::gather(b.arm_i, k0),
            arm_j: lanes::gather(b.arm_j, k0),
            inv_inertia_i: lanes::gather(b.inv_inertia_i, k0),
            inv_inertia_j: lanes::gather(b.inv_inertia_j, k0),
            dt: b.dt,
        }
    }

    /// Lane `l` as one contact's input.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> RollingInput {
        RollingInput {
            normal: lanes::split3(&self.normal)[l],
            w_rel: lanes::split3(&self.w_rel)[l],
            f_normal: self.f_normal.as_array()[l],
            k_normal: self.k_normal.as_array()[l],
            r_eff: self.r_eff.as_array()[l],
            arm_i: self.arm_i.as_array()[l],
            arm_j: self.arm_j.as_array()[l],
            inv_inertia_i: self.inv_inertia_i.as_array()[l],
            inv_inertia_j: self.inv_inertia_j.as_array()[l],
            dt: self.dt,
        }
    }
}

/// Inputs of the rolling part for one contact.
#[derive(Debug, Clone, Copy)]
pub struct RollingInput {
    /// Unit normal from j to i.
    pub normal: Vec3,
    /// ω_i − ω_j (rad/s).
    pub w_rel: Vec3,
    /// Normal force the resistance scales with (N, ≥ 0): the law's limit force basis
    /// ([`crate::LimitBasis`]; by default [`NormalState::f_repulsive`], clipped at zero).
    pub f_normal: f64,
    /// Current normal contact stiffness ([`NormalState::k_damping`]: Sn = 2E*a for Hertzian
    /// laws, k_n for linear ones) (N/m); the basis of an elastic rolling stiffness.
    pub k_normal: f64,
    /// Effective radius R* = (1/Ri + 1/Rj)⁻¹ of the pair (m).
    pub r_eff: f64,
    /// Distance from the contact point to i's centre of mass (m).
    pub arm_i: f64,
    /// Distance from the contact point to j's centre of mass (m).
    pub arm_j: f64,
    /// 1/I of i (1/(kg m²)).
    pub inv_inertia_i: f64,
    /// 1/I of j (1/(kg m²)).
    pub inv_inertia_j: f64,
    /// Time step (s).
    pub dt: f64,
}

impl RollingInput {
    /// The input for contact `k` of `b`, with the normal force `f_normal` the resistance scales
    /// with and the normal stiffness `k_normal`.
    #[inline(always)]
    pub fn of(b: &ContactBatch<'_>, k: usize, f_normal: f64, k_normal: f64) -> Self {
        Self {
            normal: b.normal[k],
            w_rel: b.w_rel[k],
            f_normal,
            k_normal,
            r_eff: b.r_eff[k],
            arm_i: b.arm_i[k],
            arm_j: b.arm_j[k],
            inv_inertia_i: b.inv_inertia_i[k],
            inv_inertia_j: b.inv_inertia_j[k],
            dt: b.dt,
        }
    }
}

/// Rolling resistance: torques on i and j (N m).
pub trait RollingPart: Send + Sync {
    /// History slots this part uses.
    const HISTORY: usize;
    /// The torques on i and on j.
    fn torque(&self, p: &PairConstants, input: &RollingInput, history: &mut [f64]) -> (Vec3, Vec3);
    /// [`RollingPart::torque`] for four contacts, as [`TangentialPart::force_lanes`]: only the
    /// lanes `active` marks are specified. The default evaluates those one by one.
    #[inline(always)]
    fn torque_lanes(
        &self,
        p: &[&PairConstants; LANES],
        active: Mask,
        input: &RollingLanes,
        history: &mut [f64],
        stride: usize,
        base: usize,
    ) -> (Vec3Lanes, Vec3Lanes) {
        let (mut ti, mut tj) = ([[0.0; 3]; LANES], [[0.0; 3]; LANES]);
        for l in 0..LANES {
            if lanes::on(active, l) {
                let h = lanes::record(history, stride, base, l, Self::HISTORY);
                (ti[l], tj[l]) = self.torque(p[l], &input.lane(l), h);
            }
        }
        (
            std::array::from_fn(|c| lanes::lanes(|l| ti[l][c])),
            std::array::from_fn(|c| lanes::lanes(|l| tj[l][c])),
        )
    }
}

/// No rolling resistance.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoRolling;

impl RollingPart for NoRolling {
    const HISTORY: usize = 0;
    #[inline(always)]
    fn torque(&self, _: &PairConstants, _: &RollingInput, _: &mut [f64]) -> (Vec3, Vec3) {
        ([0.0; 3], [0.0; 3])
    }
}
