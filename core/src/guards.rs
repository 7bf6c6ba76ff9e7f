//! Guards that stop a run with a clear message: the time step against the Rayleigh time, and
//! non-finite or runaway particle states.
//!
//! Rayleigh time (Li, Xu & Thornton 2005; as used by EDEM and LIGGGHTS):
//! t_R = π R √(ρ/G) / (0.1631 ν + 0.8766), with R the smallest radius of a species, ρ its
//! density, G = E/(2(1+ν)) its shear modulus. Hertzian contacts last longer than t_R at usual
//! speeds, so a step below a fraction of t_R resolves every contact in tens of steps.

use feedtwin_contact_sdk::Species;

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

#[cfg(test)]
mod tests {
    use super::*;

    /// BENCH_CASE.md: R = 1 mm, ρ = 1500, E = 5e6, ν = 0.3 gives t_R = 9.5e-5 s.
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
