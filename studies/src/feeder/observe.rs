//! The virtual catch scale and the seed's observables (Eq. 1-3), computed from the sink log
//! and the sampled series: pure functions, so each is tested against hand-made signals.

use crate::analysis as stats;
use serde::{Deserialize, Serialize};

/// One sampled row of a scenario's time series.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Sample {
    /// Simulated time since the screws started (s).
    pub time_s: f64,
    /// Mass on the catch scale (kg): everything the outlet has taken since the start.
    pub catch_mass_kg: f64,
    /// Mass flow rate (kg/h), seed Eq. 1 over the fidelity's window.
    pub mass_flow_kg_h: f64,
    /// Hopper fill level (%), seed Eq. 2.
    pub fill_pct: f64,
    /// Feed factor (g/rev), seed Eq. 3.
    pub feed_factor_g_rev: f64,
    /// Screw angle (rad).
    pub screw_angle_rad: f64,
    /// Agitator angle (rad).
    pub agitator_angle_rad: f64,
    /// Share of the top band in the mass that left during the last window (the tracer
    /// response, seed step-response experiment); NaN when nothing left.
    pub tracer_fraction: f64,
    /// Mean compressive normal force per particle in the left corner region now (N, Eq. 15).
    pub force_left_n: f64,
    /// The same in the right corner region (N).
    pub force_right_n: f64,
}

/// The catch scale: (exit time, mass, tag) of everything the outlet took, in time order.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CatchScale {
    /// Exit times (s since the screws started).
    pub time_s: Vec<f64>,
    /// Masses (kg).
    pub mass_kg: Vec<f64>,
    /// Band tags.
    pub tag: Vec<u32>,
    cumulative: Vec<f64>,
}

impl CatchScale {
    /// Adds one removal; times must not decrease.
    pub fn push(&mut self, t: f64, m: f64, tag: u32) {
        debug_assert!(self.time_s.last().is_none_or(|&l| l <= t));
        let c = self.cumulative.last().copied().unwrap_or(0.0) + m;
        self.time_s.push(t);
        self.mass_kg.push(m);
        self.tag.push(tag);
        self.cumulative.push(c);
    }

    /// Mass on the scale at time `t` (kg): every removal at or before `t`.
    pub fn mass_at(&self, t: f64) -> f64 {
        let n = self.time_s.partition_point(|&x| x <= t);
        if n == 0 { 0.0 } else { self.cumulative[n - 1] }
    }

    /// Total mass (kg).
    pub fn total(&self) -> f64 {
        self.cumulative.last().copied().unwrap_or(0.0)
    }

    /// Seed Eq. 1: Δm / Δt over the window (t − w, t] (kg/s); the window is clipped at 0.
    pub fn flow_at(&self, t: f64, w: f64) -> f64 {
        let t0 = (t - w).max(0.0);
        if t <= t0 {
            return 0.0;
        }
        (self.mass_at(t) - self.mass_at(t0)) / (t - t0)
    }

    /// Share of band `top` in the mass that left in (t − w, t]; NaN when none left.
    pub fn band_share(&self, t: f64, w: f64, top: u32) -> f64 {
        let lo = self.time_s.partition_point(|&x| x <= t - w);
        let hi = self.time_s.partition_point(|&x| x <= t);
        let (mut all, mut band) = (0.0, 0.0);
        for k in lo..hi {
            all += self.mass_kg[k];
            if self.tag[k] == top {
                band += self.mass_kg[k];
            }
        }
        if all > 0.0 { band / all } else { f64::NAN }
    }

    /// Share of band `top` among the first `fraction` of the total mass out (bypass).
    pub fn early_band_share(&self, fraction: f64, top: u32) -> f64 {
        let limit = fraction * self.total();
        let (mut all, mut band) = (0.0, 0.0);
        for k in 0..self.time_s.len() {
            if all >= limit && all > 0.0 {
                break;
            }
            all += self.mass_kg[k];
            if self.tag[k] == top {
                band += self.mass_kg[k];
            }
        }
        if all > 0.0 { band / all } else { f64::NAN }
    }
}

/// Seed Eq. 2: net mass over the full hopper's mass (%).
pub fn fill_level_pct(net_mass_kg: f64, full_mass_kg: f64) -> f64 {
    100.0 * net_mass_kg / full_mass_kg
}

/// Seed Eq. 3: feed factor (g/rev) from a mass flow (kg/h) and a screw speed (rpm).
pub fn feed_factor_g_rev(mass_flow_kg_h: f64, screw_rpm: f64) -> f64 {
    // kg/h → g/s is × 1000 / 3600; rpm → rev/s is / 60.
    (mass_flow_kg_h * 1000.0 / 3600.0) / (screw_rpm / 60.0)
}

/// Mean and sample standard deviation; NaN where undefined (no values; sd of one value is 0).
pub fn mean_sd(x: &[f64]) -> (f64, f64) {
    let m = stats::mean(x).unwrap_or(f64::NAN);
    let sd = if x.len() == 1 {
        0.0
    } else {
        stats::sd(x).unwrap_or(f64::NAN)
    };
    (m, sd)
}

/// Fill-level bands (%) in which the feed factor is averaged: "medium" is the seed's initial
/// (about half-full) level and "low" the level near emptying, as fractions of the initial fill
/// so a shallow quick bed has both: medium = 60-100 % of the initial level, low = 10-40 %.
pub fn fill_bands(initial_fill_pct: f64) -> [(f64, f64); 2] {
    [
        (0.6 * initial_fill_pct, 1.0 * initial_fill_pct),
        (0.1 * initial_fill_pct, 0.4 * initial_fill_pct),
    ]
}

/// Mean feed factor of the samples after `startup_s` whose fill level lies in `band`;
/// NaN when none does.
pub fn feed_factor_in_band(samples: &[Sample], startup_s: f64, band: (f64, f64)) -> f64 {
    let v: Vec<f64> = samples
        .iter()
        .filter(|s| s.time_s >= startup_s && s.fill_pct >= band.0 && s.fill_pct <= band.1)
        .map(|s| s.feed_factor_g_rev)
        .collect();
    mean_sd(&v).0
}

/// The mass flow (kg/h) over the first and the second half of the record after `startup_s`,
/// from the catch scale's mass at its first, middle and last samples: a record whose second
/// half feeds much more than its first is still in its start-up (the barrel filling), and its
/// mean is not the steady flow. NaN where the record has fewer than three samples.
pub fn half_flows(samples: &[Sample], startup_s: f64) -> (f64, f64) {
    let after: Vec<&Sample> = samples.iter().filter(|s| s.time_s >= startup_s).collect();
    if after.len() < 3 {
        return (f64::NAN, f64::NAN);
    }
    let (a, b) = (after[0], after[after.len() - 1]);
    let mid = 0.5 * (a.time_s + b.time_s);
    let c = after
        .iter()
        .min_by(|x, y| (x.time_s - mid).abs().total_cmp(&(y.time_s - mid).abs()))
        .expect("three samples");
    let rate = |p: &Sample, q: &Sample| {
        (q.catch_mass_kg - p.catch_mass_kg) / (q.time_s - p.time_s) * 3600.0
    };
    (rate(a, c), rate(c, b))
}

/// The rise of the flow over a record, (second half − first half) / their mean
/// ([`half_flows`]); NaN when neither half feeds.
pub fn flow_rise(first: f64, second: f64) -> f64 {
    let mean = 0.5 * (first + second);
    if mean > 0.0 {
        (second - first) / mean
    } else {
        f64::NAN
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scale filling at 10 kg/h then at 30 kg/h: the halves' flows are those rates and the
    /// rise is (30 − 10) / 20 = 1; a steady record has none.
    #[test]
    fn the_halves_of_a_ramping_record_feed_at_their_own_rates() {
        let samples: Vec<Sample> = (0..=20)
            .map(|k| {
                let t = 0.05 * k as f64;
                let m = if t <= 0.5 {
                    10.0 * t
                } else {
                    5.0 + 30.0 * (t - 0.5)
                } / 3600.0;
                Sample {
                    time_s: t,
                    catch_mass_kg: m,
                    ..Default::default()
                }
            })
            .collect();
        let (a, b) = half_flows(&samples, 0.0);
        assert!(
            (a - 10.0).abs() < 1e-9 && (b - 30.0).abs() < 1e-9,
            "{a} {b}"
        );
        assert!((flow_rise(a, b) - 1.0).abs() < 1e-9);
        assert!(flow_rise(0.0, 0.0).is_nan());
        assert!(half_flows(&samples[..2], 0.0).0.is_nan());
    }

    #[test]
    fn constant_stream_gives_its_rate_and_feed_factor() {
        // 1 g every 10 ms = 0.1 kg/s = 360 kg/h.
        let mut c = CatchScale::default();
        for k in 1..=200 {
            c.push(k as f64 * 0.01, 1e-3, u32::from(k > 100));
        }
        assert!((c.total() - 0.2).abs() < 1e-12);
        assert!((c.flow_at(1.5, 0.5) - 0.1).abs() < 1e-9);
        // At 120 rpm (2 rev/s), 100 g/s is 50 g/rev.
        assert!((feed_factor_g_rev(360.0, 120.0) - 50.0).abs() < 1e-12);
        // The second half is all band 1; the first 10 % all band 0.
        assert!((c.band_share(2.0, 0.5, 1) - 1.0).abs() < 1e-12);
        assert_eq!(c.early_band_share(0.1, 1), 0.0);
        assert!(c.band_share(5.0, 0.5, 1).is_nan());
    }

    #[test]
    fn fill_level_and_bands() {
        assert!((fill_level_pct(0.5, 2.0) - 25.0).abs() < 1e-12);
        let [m, l] = fill_bands(50.0);
        assert_eq!(m, (30.0, 50.0));
        assert_eq!(l, (5.0, 20.0));
        let s = |t, f, ff| Sample {
            time_s: t,
            fill_pct: f,
            feed_factor_g_rev: ff,
            ..Default::default()
        };
        let samples = [
            s(0.1, 49.0, 9.0),
            s(1.0, 45.0, 1.0),
            s(2.0, 40.0, 3.0),
            s(3.0, 10.0, 0.5),
        ];
        assert_eq!(feed_factor_in_band(&samples, 0.5, m), 2.0);
        assert_eq!(feed_factor_in_band(&samples, 0.5, l), 0.5);
        assert!(feed_factor_in_band(&samples, 0.5, (0.0, 1.0)).is_nan());
    }
}
