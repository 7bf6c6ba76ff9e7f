//! The two halves of velocity Verlet for free spheres (clumps integrate as rigid bodies in
//! [`crate::clumps`]): a half kick with drift before the force evaluation, a half kick after.
//!
//! NOTE: the halves stay two functions: one kick with a drift flag measured 2.3 % more
//! instructions per step on the sheared-box benchmark (callgrind).

use crate::particles::{NO_CLUMP, ParticleStore};
use feedtwin_contact_sdk::vec3::{self, Vec3};
use rayon::prelude::*;

/// What a half kick reads of one row: force, torque, inverse mass and inertia, clump, alive.
type KickRow<'a> = (
    ((&'a Vec3, &'a Vec3), (&'a f64, &'a f64)),
    (&'a u32, &'a u8),
);

/// The columns a half kick writes (position, velocity, angular velocity) and, zipped row by
/// row, those it reads.
fn columns(
    st: &mut ParticleStore,
) -> (
    &mut [Vec3],
    &mut [Vec3],
    &mut [Vec3],
    impl IndexedParallelIterator<Item = KickRow<'_>>,
) {
    let ParticleStore {
        x,
        v,
        omega,
        force,
        torque,
        inv_mass,
        inv_inertia,
        clump,
        alive,
        ..
    } = st;
    let rows = force
        .par_iter()
        .zip(torque.par_iter())
        .zip(inv_mass.par_iter().zip(inv_inertia.par_iter()))
        .zip(clump.par_iter().zip(alive.par_iter()));
    (x, v, omega, rows)
}

/// Half a kick of `h` seconds to a free, alive row; false for a clump member or a taken row.
#[inline(always)]
fn kick(v: &mut Vec3, w: &mut Vec3, row: KickRow<'_>, h: f64) -> bool {
    let (((f, t), (&im, &ii)), (&c, &a)) = row;
    if a == 0 || c != NO_CLUMP {
        return false;
    }
    *v = vec3::axpy(*v, h * im, *f);
    *w = vec3::axpy(*w, h * ii, *t);
    true
}

/// The first half: half kick with last step's forces, then drift by `dt`.
pub(crate) fn first_half(st: &mut ParticleStore, dt: f64) {
    let h = 0.5 * dt;
    let (x, v, omega, rows) = columns(st);
    x.par_iter_mut()
        .zip(v.par_iter_mut())
        .zip(omega.par_iter_mut())
        .zip(rows)
        .with_min_len(1024)
        .for_each(|(((x, v), w), row)| {
            if kick(v, w, row, h) {
                *x = vec3::axpy(*x, dt, *v);
            }
        });
}

/// The second half: half kick with this step's forces.
pub(crate) fn second_half(st: &mut ParticleStore, dt: f64) {
    let h = 0.5 * dt;
    let (_, v, omega, rows) = columns(st);
    v.par_iter_mut()
        .zip(omega.par_iter_mut())
        .zip(rows)
        .with_min_len(1024)
        .for_each(|((v, w), row)| {
            kick(v, w, row, h);
        });
}
