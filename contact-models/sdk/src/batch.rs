//! The columns a contact law reads ([`ContactBatch`]) and writes ([`ContactOutput`]).

use crate::vec3::Vec3;

/// Geometry and kinematics of a batch of contacts, one entry per contact in every column.
///
/// | column | meaning | unit |
/// |---|---|---|
/// | `delta` | normal overlap, > 0 when interpenetrating | m |
/// | `normal` | unit normal from j to i | – |
/// | `v_rel` | velocity of i relative to j at the contact point | m/s |
/// | `w_rel` | angular velocity of i minus that of j | rad/s |
/// | `r_eff` | effective radius R* = (1/Ri + 1/Rj)⁻¹ (a wall has 1/R = 0) | m |
/// | `m_eff` | effective mass m* = (1/mi + 1/mj)⁻¹ (a wall has 1/m = 0) | kg |
/// | `arm_i`, `arm_j` | distance from the contact point to the centre of mass of i, j | m |
/// | `inv_inertia_i`, `inv_inertia_j` | 1/I of i and j about their centres (0 for walls) | 1/(kg m²) |
/// | `pair` | index of the species pair in the law's table: `si * n + sj` | – |
#[derive(Debug, Clone, Copy)]
pub struct ContactBatch<'a> {
    /// Normal overlap (m).
    pub delta: &'a [f64],
    /// Unit normal from j to i.
    pub normal: &'a [Vec3],
    /// Relative velocity of i with respect to j at the contact point (m/s).
    pub v_rel: &'a [Vec3],
    /// ω_i − ω_j (rad/s).
    pub w_rel: &'a [Vec3],
    /// Effective radius (m).
    pub r_eff: &'a [f64],
    /// Effective mass (kg).
    pub m_eff: &'a [f64],
    /// Distance from the contact point to the centre of mass of i (m).
    pub arm_i: &'a [f64],
    /// Distance from the contact point to the centre of mass of j (m); 0 for a wall.
    pub arm_j: &'a [f64],
    /// Inverse moment of inertia of i (1/(kg m²)).
    pub inv_inertia_i: &'a [f64],
    /// Inverse moment of inertia of j (1/(kg m²)); 0 for a wall.
    pub inv_inertia_j: &'a [f64],
    /// Species-pair index into the law's pair table.
    pub pair: &'a [u32],
    /// Time step (s).
    pub dt: f64,
}

impl ContactBatch<'_> {
    /// Number of contacts in the batch.
    #[inline]
    pub fn len(&self) -> usize {
        self.delta.len()
    }
    /// True when the batch holds no contact.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.delta.is_empty()
    }
}

/// What a law writes for each contact of a batch.
#[derive(Debug)]
pub struct ContactOutput<'a> {
    /// Force on i (N); j receives the opposite.
    pub force: &'a mut [Vec3],
    /// Torque on i from the law's own moments (rolling resistance), excluding the moment of
    /// `force` about i's centre, which the engine adds (N m).
    pub torque_i: &'a mut [Vec3],
    /// Torque on j from the law's own moments, excluding the moment of `-force` (N m).
    pub torque_j: &'a mut [Vec3],
    /// Signed normal force magnitude, positive when compressive (N).
    pub f_normal: &'a mut [f64],
    /// 1 while the contact is active (its history must be kept), 0 once it has ended.
    pub keep: &'a mut [u8],
}

impl<'a> ContactOutput<'a> {
    /// The output over the given columns (all of one length).
    pub fn new(
        force: &'a mut [Vec3],
        torque_i: &'a mut [Vec3],
        torque_j: &'a mut [Vec3],
        f_normal: &'a mut [f64],
        keep: &'a mut [u8],
    ) -> Self {
        Self {
            force,
            torque_i,
            torque_j,
            f_normal,
            keep,
        }
    }
}
