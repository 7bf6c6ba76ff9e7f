//! The parts a contact law is composed of, one trait per family, called in the fixed order
//! normal → damping → tangential → rolling by [`crate::Composed`].
//!
//! Concrete parts live in the model crates (`normal::Hertz` in `feedtwin-hertz-mindlin`,
//! `normal::Jkr` in `feedtwin-hm-jkr`, `rolling::ConstantTorque` and `rolling::ElasticPlastic`
//! in `feedtwin-rolling`, ...);
//! this module only fixes what each part receives and returns.

use crate::batch::ContactBatch;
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
    /// Contact duration estimate (s) for the time-step guard, if known.
    fn contact_time(&self, p: &PairConstants, r_eff: f64, m_eff: f64, speed: f64) -> Option<f64>;
}

/// Viscous damping: returns the coefficient c ≥ 0 (N s/m) of a force −c v for a spring of
/// stiffness `k` (N/m) between effective mass `m_eff`.
pub trait DampingPart: Send + Sync {
    /// The damping coefficient.
    fn coefficient(&self, p: &PairConstants, k: f64, m_eff: f64) -> f64;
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
