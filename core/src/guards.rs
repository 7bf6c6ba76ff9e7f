//! Guards that stop a run with a clear message: the time step against the Rayleigh time,
//! particles outside the domain, and non-finite or runaway particle states.
//!
//! Rayleigh time (Li, Xu & Thornton 2005; as used by EDEM and LIGGGHTS):
//! t_R = π R √(ρ/G) / (0.1631 ν + 0.8766), with R the smallest radius of a species, ρ its
//! density, G = E/(2(1+ν)) its shear modulus. Hertzian contacts last longer than t_R at usual
//! speeds, so a step below a fraction of t_R resolves every contact in tens of steps.

use crate::Aabb;
use crate::error::Error;
use crate::particles::ParticleStore;
use feedtwin_contact_sdk::vec3::{self, Vec3};
use feedtwin_contact_sdk::{MaterialTable, Species};
use rayon::prelude::*;

/// Default upper limit of dt / t_R. EDEM's guidance is 20-40 % for dense flows; 0.3 keeps
/// Hertzian collisions resolved in about 15 or more steps at feeder speeds.
pub const DEFAULT_MAX_RAYLEIGH_FRACTION: f64 = 0.3;

/// Default upper limit of the distance a particle may move in one step, as a fraction of its
/// radius; beyond it contacts are not resolved and the state is considered runaway.
pub const DEFAULT_RUNAWAY_FRACTION: f64 = 0.25;

/// The Rayleigh time (s) of a sphere of radius `r` of species `s`.
pub fn rayleigh_time(s: &Species, r: f64) -> f64 {
    let g = s.shear_modulus();
    std::f64::consts::PI * r * (s.density / g).sqrt() / (0.1631 * s.poisson_ratio + 0.8766)
}

/// Limits the guards enforce.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Largest allowed dt / t_R.
    pub max_rayleigh_fraction: f64,
    /// Largest allowed |v| dt / R.
    pub runaway_fraction: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_rayleigh_fraction: DEFAULT_MAX_RAYLEIGH_FRACTION,
            runaway_fraction: DEFAULT_RUNAWAY_FRACTION,
        }
    }
}

/// When a guard trips: simulated time (s) and step number, for the message.
#[derive(Debug, Clone, Copy)]
pub(crate) struct At {
    pub(crate) time: f64,
    pub(crate) step: u64,
}

/// Checks `dt` against the Rayleigh time of every species present in `store`.
pub(crate) fn time_step(
    store: &ParticleStore,
    materials: &MaterialTable,
    dt: f64,
    limits: &Limits,
) -> Result<(), Error> {
    let n = materials.len();
    let mut rmin = vec![f64::INFINITY; n];
    for k in 0..store.len() {
        if store.alive[k] != 0 {
            let s = store.species[k] as usize;
            rmin[s] = rmin[s].min(store.radius[k]);
        }
    }
    for (s, &r) in rmin.iter().enumerate() {
        if !r.is_finite() {
            continue;
        }
        let sp = &materials.species()[s];
        let tr = rayleigh_time(sp, r);
        let f = dt / tr;
        if f > limits.max_rayleigh_fraction {
            return Err(Error::TimeStepTooLarge {
                dt,
                rayleigh: tr,
                fraction: f,
                limit: limits.max_rayleigh_fraction,
                species: sp.name.clone(),
                radius: r,
            });
        }
    }
    Ok(())
}

/// The first alive particle outside `d`, named as non-finite or as having left the domain.
pub(crate) fn domain(st: &ParticleStore, d: Aabb, at: At) -> Result<(), Error> {
    let bad = (0..st.len())
        .into_par_iter()
        .find_first(|&k| st.alive[k] != 0 && !d.contains(st.x[k]));
    match bad {
        None => Ok(()),
        Some(k) if !st.x[k].iter().chain(st.v[k].iter()).all(|c| c.is_finite()) => {
            Err(Error::NonFinite {
                id: st.id[k],
                time: at.time,
                step: at.step,
                position: st.x[k],
                velocity: st.v[k],
            })
        }
        Some(k) => Err(Error::OutsideDomain {
            id: st.id[k],
            position: st.x[k],
            time: at.time,
            step: at.step,
            domain_min: d.min,
            domain_max: d.max,
        }),
    }
}

/// The two largest of two pairs of the two largest values: exact, so a reduction gives the
/// same pair whatever its order.
#[inline]
fn top2(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    if a.0 >= b.0 {
        (a.0, a.1.max(b.0))
    } else {
        (b.0, b.1.max(a.0))
    }
}

/// What the position scan finds over some rows: whether one is outside the domain (or not
/// finite), and the two largest squared displacements since the last build.
pub(crate) type Scan = (bool, (f64, f64));

/// The scan of no row.
pub(crate) const SCAN_NONE: Scan = (false, (0.0, 0.0));

/// The scan of one row at `x` (built at `xb`; `a` its alive flag).
#[inline(always)]
pub(crate) fn scan_row(x: Vec3, xb: Vec3, a: u8, d: &Aabb) -> Scan {
    if a == 0 {
        return SCAN_NONE;
    }
    (!d.contains(x), (vec3::norm2(vec3::sub(x, xb)), 0.0))
}

/// Joins the scans of two sets of rows.
#[inline]
pub(crate) fn join_scans(a: Scan, b: Scan) -> Scan {
    (a.0 | b.0, top2(a.1, b.1))
}

/// One pass over the particles: the first one outside the domain (an error) and the two
/// largest displacements since the last build (m).
pub(crate) fn scan_positions(st: &ParticleStore, d: Aabb, at: At) -> Result<(f64, f64), Error> {
    let s =
        st.x.par_iter()
            .zip(st.x_build.par_iter().zip(st.alive.par_iter()))
            .with_min_len(2048)
            .map(|(&x, (&xb, &a))| scan_row(x, xb, a, &d))
            .reduce(|| SCAN_NONE, join_scans);
    scanned(st, d, at, s)
}

/// The result of [`scan_positions`] from the scan `s` of every row.
pub(crate) fn scanned(st: &ParticleStore, d: Aabb, at: At, s: Scan) -> Result<(f64, f64), Error> {
    let (outside, (m1, m2)) = s;
    if outside {
        // NOTE: NaN fails `contains` too; `domain` names the cause.
        domain(st, d, at)?;
    }
    Ok((m1.sqrt(), m2.sqrt()))
}

/// The first alive particle with a non-finite state or moving more than `lim` of its radius
/// in one step `dt`.
pub(crate) fn state(st: &ParticleStore, dt: f64, lim: f64, at: At) -> Result<(), Error> {
    let lim2 = speed_limit2(dt, lim);
    let any_bad =
        st.v.par_iter()
            .zip(st.x.par_iter())
            .zip(st.radius.par_iter().zip(st.alive.par_iter()))
            .with_min_len(2048)
            .any(|((&v, &x), (&r, &a))| row_bad(v, x, r, a, lim2));
    if !any_bad {
        return Ok(());
    }
    name_bad(st, dt, lim, at)
}

/// The bound of [`row_bad`] on |v|² / R² for a step `dt` and a limit `lim` of |v| dt / R.
#[inline]
pub(crate) fn speed_limit2(dt: f64, lim: f64) -> f64 {
    lim * lim / (dt * dt)
}

/// The fast test of [`state`] for one row: alive and not finite, or faster than `lim2`
/// ([`speed_limit2`]) allows; `!(a <= b)` is also true for NaN.
#[inline(always)]
pub(crate) fn row_bad(v: Vec3, x: Vec3, r: f64, a: u8, lim2: f64) -> bool {
    a != 0 && !(vec3::norm2(v) <= lim2 * r * r && (x[0] + x[1] + x[2]).is_finite())
}

/// The error of [`state`] once its fast test has found a row: the first such row, named.
pub(crate) fn name_bad(st: &ParticleStore, dt: f64, lim: f64, at: At) -> Result<(), Error> {
    let bad = (0..st.len()).into_par_iter().find_first(|&k| {
        if st.alive[k] == 0 {
            return false;
        }
        let (x, v) = (st.x[k], st.v[k]);
        let finite = x.iter().chain(v.iter()).all(|c| c.is_finite());
        !finite || vec3::norm(v) * dt > lim * st.radius[k]
    });
    let Some(k) = bad else { return Ok(()) };
    let (x, v) = (st.x[k], st.v[k]);
    if !x.iter().chain(v.iter()).all(|c| c.is_finite()) {
        return Err(Error::NonFinite {
            id: st.id[k],
            time: at.time,
            step: at.step,
            position: x,
            velocity: v,
        });
    }
    let speed = vec3::norm(v);
    Err(Error::Runaway {
        id: st.id[k],
        speed,
        fraction: speed * dt / st.radius[k],
        limit: lim,
        time: at.time,
        step: at.step,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// docs/BENCH_CASE.md: R = 1 mm, ρ = 1500, E = 5e6, ν = 0.3 gives t_R = 9.5e-5 s.
    #[test]
    fn rayleigh_time_of_the_benchmark_material() {
        let s = Species {
            name: "bench".into(),
            youngs_modulus: 5.0e6,
            poisson_ratio: 0.3,
            density: 1500.0,
        };
        let t = rayleigh_time(&s, 1.0e-3);
        assert!((t - 9.5e-5).abs() / 9.5e-5 < 0.01, "t_R = {t}");
    }
}
