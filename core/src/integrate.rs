//! The two halves of velocity Verlet for free spheres (clumps integrate as rigid bodies in
//! [`crate::clumps`]): a half kick with drift before the force evaluation, a half kick after.
//!
//! NOTE: the halves stay two functions: one kick with a drift flag measured 2.3 % more
//! instructions per step on the sheared-box benchmark (callgrind).
//!
//! Without clumps each half also does the guard pass that follows it in the step
//! ([`first_half_scanned`]: the domain and displacement scan; [`second_half_checked`]: the
//! state guard's fast test), on the row it has just moved, so the columns are read once per
//! half. The per-row tests are the guards' own ([`guards::scan_row`], [`guards::row_bad`]) and
//! their reductions exact, so the result is the separate pass's, bit for bit.

use crate::Aabb;
use crate::guards::{self, SCAN_NONE, Scan};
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

/// [`first_half`] and, row by row after its drift, the scan of [`guards::scan_positions`]
/// against `domain`. Every alive row is scanned where it is after this half, so the scan is
/// the separate pass's when no clump moves its members after it and no sink takes a row
/// before the scan would run.
pub(crate) fn first_half_scanned(st: &mut ParticleStore, dt: f64, domain: &Aabb) -> Scan {
    let h = 0.5 * dt;
    let ParticleStore {
        x,
        x_build,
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
    x.par_iter_mut()
        .zip(v.par_iter_mut())
        .zip(omega.par_iter_mut())
        .zip(rows.zip(x_build.par_iter()))
        .with_min_len(1024)
        .map(|(((x, v), w), (row, xb))| {
            let a = *row.1.1;
            if kick(v, w, row, h) {
                *x = vec3::axpy(*x, dt, *v);
            }
            guards::scan_row(*x, *xb, a, domain)
        })
        .reduce(|| SCAN_NONE, guards::join_scans)
}

/// [`second_half`] and, row by row after its kick, the fast test of [`guards::state`] with
/// `lim2` ([`guards::speed_limit2`]): true when a row fails it. Every alive row is tested with
/// its velocity after this half, so the test is the separate pass's when no clump sets its
/// members' velocities after it.
pub(crate) fn second_half_checked(st: &mut ParticleStore, dt: f64, lim2: f64) -> bool {
    let h = 0.5 * dt;
    let ParticleStore {
        x,
        v,
        omega,
        force,
        torque,
        inv_mass,
        inv_inertia,
        radius,
        clump,
        alive,
        ..
    } = st;
    let rows = force
        .par_iter()
        .zip(torque.par_iter())
        .zip(inv_mass.par_iter().zip(inv_inertia.par_iter()))
        .zip(clump.par_iter().zip(alive.par_iter()));
    v.par_iter_mut()
        .zip(omega.par_iter_mut())
        .zip(rows.zip(x.par_iter().zip(radius.par_iter())))
        .with_min_len(1024)
        .map(|((v, w), (row, (x, &r)))| {
            let a = *row.1.1;
            kick(v, w, row, h);
            guards::row_bad(*v, *x, r, a, lim2)
        })
        .reduce(|| false, |p, q| p | q)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guards::At;
    use crate::particles::SphereSpec;
    use crate::rng::SplitMix64;

    const AT: At = At { time: 0.0, step: 0 };

    /// A store of `n` spheres with random states and forces, built at positions a little off
    /// their present ones; every 97th row taken.
    fn random_store(n: usize, seed: u64) -> ParticleStore {
        let mut rng = SplitMix64::new(seed);
        let mut st = ParticleStore::default();
        for _ in 0..n {
            let mut s = SphereSpec::at_rest(
                [0.0; 3].map(|_| rng.range(0.0, 1.0)),
                rng.range(1e-3, 2e-3),
                1500.0,
                0,
            );
            s.velocity = [0.0; 3].map(|_| rng.range(-1.0, 1.0));
            s.omega = [0.0; 3].map(|_| rng.range(-50.0, 50.0));
            st.push_sphere(&s);
        }
        for k in 0..n {
            st.force[k] = [0.0; 3].map(|_| rng.range(-1e-3, 1e-3));
            st.torque[k] = [0.0; 3].map(|_| rng.range(-1e-7, 1e-7));
            st.x_build[k] = vec3::add(st.x[k], [0.0; 3].map(|_| rng.range(-1e-4, 1e-4)));
            if k % 97 == 3 {
                st.alive[k] = 0;
            }
        }
        st
    }

    fn same_bits(a: &[Vec3], b: &[Vec3]) -> bool {
        a.iter()
            .zip(b)
            .all(|(p, q)| (0..3).all(|k| p[k].to_bits() == q[k].to_bits()))
    }

    /// The fused first half moves every row as `first_half` does and finds what
    /// `scan_positions` finds after it, bit for bit, with every particle inside the domain and
    /// with one outside (the same error, naming the same particle).
    #[test]
    fn first_half_scanned_is_first_half_then_scan() {
        let domain = Aabb::new([-0.1; 3], [1.1; 3]);
        for outside in [false, true] {
            let mut a = random_store(5000, 7);
            if outside {
                a.v[1234] = [2.0e5, 0.0, 0.0];
            }
            let mut b = a.clone();
            let dt = 1e-5;
            first_half(&mut a, dt);
            let ra = guards::scan_positions(&a, domain, AT);
            let s = first_half_scanned(&mut b, dt, &domain);
            let rb = guards::scanned(&b, domain, AT, s);
            assert!(same_bits(&a.x, &b.x) && same_bits(&a.v, &b.v));
            assert!(same_bits(&a.omega, &b.omega));
            assert_eq!(format!("{ra:?}"), format!("{rb:?}"));
            assert_eq!(ra.is_err(), outside, "{ra:?}");
            if let Ok((d1, d2)) = ra {
                assert!(d1 > 0.0 && d2 > 0.0 && d2 <= d1);
            }
        }
    }

    /// The fused second half kicks every row as `second_half` does and its fast test trips
    /// exactly when `guards::state` reports a row: not for the random store, and for the
    /// same particle when one row runs away.
    #[test]
    fn second_half_checked_is_second_half_then_state() {
        let (dt, lim) = (1e-5, 0.25);
        for runaway in [false, true] {
            let mut a = random_store(5000, 11);
            if runaway {
                a.v[4321] = [0.0, 0.0, 1.0e3];
            }
            let mut b = a.clone();
            second_half(&mut a, dt);
            let ra = guards::state(&a, dt, lim, AT);
            let bad = second_half_checked(&mut b, dt, guards::speed_limit2(dt, lim));
            let rb = if bad {
                guards::name_bad(&b, dt, lim, AT)
            } else {
                Ok(())
            };
            assert!(same_bits(&a.v, &b.v) && same_bits(&a.omega, &b.omega));
            assert_eq!(bad, runaway);
            assert_eq!(format!("{ra:?}"), format!("{rb:?}"));
            assert_eq!(ra.is_err(), runaway, "{ra:?}");
        }
    }
}
