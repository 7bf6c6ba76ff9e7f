//! The favourable operating window of the seed's case study: where the predicted mean flow is
//! within the requirements and its standard deviation at most the allowed deviation.
//!
//! The window is read off the grid nodes, so its edges are exact to one grid step; it is
//! reported as ratio ranges at each grid speed. When no node qualifies, the nodes with the
//! smallest violation (kg/h by which the requirements are missed, summed over the three
//! limits) are given instead, one per speed, best first.
//!
//! A design point is judged on its replicates ([`Requirements::judge`]): "in" when the whole
//! confidence interval of its mean flow lies inside the flow limits and the upper end of its
//! sd's interval is within the allowed sd; "out" when the flow interval lies wholly outside
//! the limits or the lower end of the sd's interval is above the allowed sd; "uncertain"
//! otherwise. With one replicate there is no interval and the run's values decide in or out.

use super::{Grid, MeanInterval};

/// Flow requirements of the favourable window (a study's `[requirements]`; all kg/h); the
/// seed's case and the default: 25-30 kg/h, sd at most 2 kg/h.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Requirements {
    /// Lowest acceptable mean mass flow (kg/h).
    pub flow_min_kg_h: f64,
    /// Highest acceptable mean mass flow (kg/h).
    pub flow_max_kg_h: f64,
    /// Largest acceptable standard deviation of the mass flow (kg/h).
    pub sd_max_kg_h: f64,
}

impl Default for Requirements {
    fn default() -> Self {
        Self {
            flow_min_kg_h: 25.0,
            flow_max_kg_h: 30.0,
            sd_max_kg_h: 2.0,
        }
    }
}

impl Requirements {
    /// By how much (kg/h) a point with this mean and sd misses the requirements; 0 inside.
    pub fn violation(&self, mean: f64, sd: f64) -> f64 {
        (self.flow_min_kg_h - mean).max(0.0)
            + (mean - self.flow_max_kg_h).max(0.0)
            + (sd - self.sd_max_kg_h).max(0.0)
    }
}

/// Where a design point stands against the requirements.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Inside the window (with replicates: the whole interval).
    In,
    /// Outside it (with replicates: the interval wholly outside).
    Out,
    /// The interval straddles a limit: more replicates would tell.
    Uncertain,
}

impl Verdict {
    /// `in`, `out` or `uncertain`.
    pub fn label(self) -> &'static str {
        match self {
            Verdict::In => "in",
            Verdict::Out => "out",
            Verdict::Uncertain => "uncertain",
        }
    }
}

impl Requirements {
    /// The verdict on a design point from the estimates of its mean flow and its flow sd
    /// (module doc). Without an interval (one replicate) the point's values decide as
    /// [`Requirements::violation`] does; an undefined mean or sd is out, as a NaN prediction
    /// is.
    pub fn judge(&self, mean: &MeanInterval, sd: &MeanInterval) -> Verdict {
        if !(mean.mean.is_finite() && sd.mean.is_finite()) {
            return Verdict::Out;
        }
        if !(mean.has_interval() && sd.has_interval()) {
            return if self.violation(mean.mean, sd.mean) == 0.0 {
                Verdict::In
            } else {
                Verdict::Out
            };
        }
        let (lo, hi) = (self.flow_min_kg_h, self.flow_max_kg_h);
        if mean.lo() >= lo && mean.hi() <= hi && sd.hi() <= self.sd_max_kg_h {
            Verdict::In
        } else if mean.hi() < lo || mean.lo() > hi || sd.lo() > self.sd_max_kg_h {
            Verdict::Out
        } else {
            Verdict::Uncertain
        }
    }
}

/// A grid node with its predictions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowPoint {
    /// Screw speed, rpm.
    pub speed: f64,
    /// Screw:agitator ratio.
    pub ratio: f64,
    /// Predicted mean mass flow, kg/h.
    pub mean: f64,
    /// Predicted sd of mass flow, kg/h.
    pub sd: f64,
    /// Violation of the requirements, kg/h (0 inside the window).
    pub violation: f64,
}

/// The favourable window on a grid.
#[derive(Debug, Clone, PartialEq)]
pub struct OperatingWindow {
    /// The requirements it was computed for.
    pub requirements: Requirements,
    /// Per node, same layout as [`Grid::z`]: true inside the window.
    pub mask: Vec<bool>,
    /// For every grid speed (ascending), the ratio ranges `(lo, hi)` inside the window (empty
    /// where none).
    pub ranges: Vec<(f64, Vec<(f64, f64)>)>,
    /// Only when the window is empty: the least-violating node per speed, best first.
    pub nearest: Vec<WindowPoint>,
}

/// Nearest points `describe` lists when the window is empty; the rest stay in `nearest`.
const NEAREST_SHOWN: usize = 5;

impl OperatingWindow {
    /// True when no grid node meets the requirements.
    pub fn is_empty(&self) -> bool {
        !self.mask.iter().any(|m| *m)
    }

    /// A short human-readable account: the ranges per speed, or the nearest points.
    pub fn describe(&self) -> String {
        let r = &self.requirements;
        let mut s = format!(
            "favourable window for mean flow {}-{} kg/h and sd <= {} kg/h:\n",
            r.flow_min_kg_h, r.flow_max_kg_h, r.sd_max_kg_h
        );
        if self.is_empty() {
            s.push_str("  no operating point meets the requirements; nearest points:\n");
            for p in self.nearest.iter().take(NEAREST_SHOWN) {
                s.push_str(&format!(
                    "  {:.0} rpm, ratio {:.1}: mean {:.2} kg/h, sd {:.2} kg/h (misses by {:.2} kg/h)\n",
                    p.speed, p.ratio, p.mean, p.sd, p.violation
                ));
            }
            if self.nearest.len() > NEAREST_SHOWN {
                s.push_str(&format!(
                    "  ({} more screw speeds, one point each, in the analysis JSON)\n",
                    self.nearest.len() - NEAREST_SHOWN
                ));
            }
            return s;
        }
        for (speed, ranges) in self.ranges.iter().filter(|(_, r)| !r.is_empty()) {
            let list: Vec<String> = ranges
                .iter()
                .map(|(lo, hi)| format!("{lo:.1}-{hi:.1}"))
                .collect();
            s.push_str(&format!("  {speed:.0} rpm: ratio {}\n", list.join(", ")));
        }
        s
    }
}

/// The window of `mean` and `sd` grids (same axes) for `requirements`.
pub fn favourable_window(
    mean: &Grid,
    sd: &Grid,
    requirements: &Requirements,
) -> crate::Result<OperatingWindow> {
    let (nx, ny) = (mean.x.len(), mean.y.len());
    if mean.z.len() != nx * ny {
        return Err(crate::Error::ShapeMismatch {
            what: "mean grid values",
            expected: nx * ny,
            found: mean.z.len(),
        });
    }
    if sd.x != mean.x || sd.y != mean.y || sd.z.len() != mean.z.len() {
        return Err(crate::Error::ShapeMismatch {
            what: "sd grid (axes must equal the mean grid's)",
            expected: mean.z.len(),
            found: sd.z.len(),
        });
    }
    let violation: Vec<f64> = mean
        .z
        .iter()
        .zip(&sd.z)
        .map(|(m, s)| requirements.violation(*m, *s))
        .collect();
    // NaN predictions never qualify (the comparison is false).
    let mask: Vec<bool> = violation.iter().map(|v| *v == 0.0).collect();
    let mut ranges = Vec::with_capacity(nx);
    for i in 0..nx {
        let mut runs = Vec::new();
        let mut start: Option<usize> = None;
        for j in 0..ny {
            let inside = mask[j * nx + i];
            match (inside, start) {
                (true, None) => start = Some(j),
                (false, Some(s)) => {
                    runs.push((mean.y[s], mean.y[j - 1]));
                    start = None;
                }
                _ => {}
            }
        }
        if let Some(s) = start {
            runs.push((mean.y[s], mean.y[ny - 1]));
        }
        ranges.push((mean.x[i], runs));
    }
    let mut nearest = Vec::new();
    if !mask.iter().any(|m| *m) {
        for i in 0..nx {
            let best = (0..ny)
                .filter(|j| violation[j * nx + i].is_finite())
                .min_by(|a, b| violation[a * nx + i].total_cmp(&violation[b * nx + i]));
            if let Some(j) = best {
                let k = j * nx + i;
                nearest.push(WindowPoint {
                    speed: mean.x[i],
                    ratio: mean.y[j],
                    mean: mean.z[k],
                    sd: sd.z[k],
                    violation: violation[k],
                });
            }
        }
        nearest.sort_by(|a, b| a.violation.total_cmp(&b.violation));
    }
    Ok(OperatingWindow {
        requirements: *requirements,
        mask,
        ranges,
        nearest,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::linspace;

    const SEED_CASE: Requirements = Requirements {
        flow_min_kg_h: 25.0,
        flow_max_kg_h: 30.0,
        sd_max_kg_h: 2.0,
    };

    /// mean = 0.12 * speed (kg/h), sd = 0.05 * ratio (kg/h): window is speed 208.3-250 and
    /// ratio <= 40, computed by hand from the two linear fields.
    fn linear_fields() -> (Grid, Grid) {
        let speeds = linspace(100.0, 260.0, 17); // 10 rpm steps
        let ratios = linspace(0.0, 60.0, 13); // 5 steps
        let mean = Grid::from_fn(speeds.clone(), ratios.clone(), |s, _| 0.12 * s);
        let sd = Grid::from_fn(speeds, ratios, |_, r| 0.05 * r);
        (mean, sd)
    }

    #[test]
    fn window_of_linear_fields() {
        let (mean, sd) = linear_fields();
        let w = favourable_window(&mean, &sd, &SEED_CASE).unwrap();
        assert!(!w.is_empty());
        assert!(w.nearest.is_empty());
        for (speed, runs) in &w.ranges {
            // 25 <= 0.12 s <= 30  <=>  208.33 <= s <= 250: nodes 210..250.
            if (210.0..=250.0).contains(speed) {
                assert_eq!(runs, &vec![(0.0, 40.0)], "speed {speed}");
            } else {
                assert!(runs.is_empty(), "speed {speed}");
            }
        }
        assert_eq!(w.mask.iter().filter(|m| **m).count(), 5 * 9);
        assert!(w.describe().contains("210 rpm: ratio 0.0-40.0"));
    }

    #[test]
    fn split_ranges_at_one_speed() {
        // sd dips below the limit twice along the ratio axis: two runs.
        let mean = Grid::from_fn(vec![200.0], linspace(0.0, 10.0, 11), |_, _| 27.0);
        let sd = Grid::from_fn(vec![200.0], linspace(0.0, 10.0, 11), |_, r| {
            if (2.0..=3.0).contains(&r) || r >= 7.0 {
                1.0
            } else {
                3.0
            }
        });
        let w = favourable_window(&mean, &sd, &SEED_CASE).unwrap();
        assert_eq!(w.ranges, vec![(200.0, vec![(2.0, 3.0), (7.0, 10.0)])]);
    }

    #[test]
    fn empty_window_gives_nearest_points() {
        // Mean at most 0.12 * 200 = 24 kg/h: the requirement 25-30 is missed everywhere; the
        // best node is 200 rpm with ratio <= 40 (violation 1 kg/h, by hand), then 190 rpm.
        let speeds = linspace(100.0, 200.0, 11);
        let ratios = linspace(0.0, 60.0, 13);
        let mean = Grid::from_fn(speeds.clone(), ratios.clone(), |s, _| 0.12 * s);
        let sd = Grid::from_fn(speeds, ratios, |_, r| 0.05 * r);
        let w = favourable_window(&mean, &sd, &SEED_CASE).unwrap();
        assert!(w.is_empty());
        assert!(w.ranges.iter().all(|(_, r)| r.is_empty()));
        assert_eq!(w.nearest.len(), 11);
        let best = w.nearest[0];
        assert_eq!(best.speed, 200.0);
        assert!((best.violation - 1.0).abs() < 1e-12);
        assert!(best.ratio <= 40.0);
        assert_eq!(w.nearest[1].speed, 190.0);
        assert!((w.nearest[1].violation - 2.2).abs() < 1e-12);
        // The text lists the best few and says how many it left out.
        let text = w.describe();
        assert_eq!(text.matches(" rpm, ratio ").count(), NEAREST_SHOWN);
        assert!(text.contains("(6 more screw speeds"), "{text}");
        assert!(text.contains("no operating point meets the requirements"));
    }

    /// An estimate with the given mean and half-width (NaN: one replicate).
    fn est(mean: f64, half_width: f64) -> MeanInterval {
        MeanInterval {
            n: if half_width.is_nan() { 1 } else { 3 },
            mean,
            sd: half_width,
            half_width,
        }
    }

    #[test]
    fn points_are_judged_on_their_intervals() {
        let r = SEED_CASE;
        let judge = |m: f64, hm: f64, s: f64, hs: f64| r.judge(&est(m, hm), &est(s, hs));
        // 25-30 kg/h, sd ≤ 2. Inside with room: 26-28, sd 0.5-1.5.
        assert_eq!(judge(27.0, 1.0, 1.0, 0.5), Verdict::In);
        // The flow interval on the limits themselves still counts as inside.
        assert_eq!(judge(27.5, 2.5, 1.0, 1.0), Verdict::In);
        // The flow interval straddles the lower limit (24-26), or the sd's the upper (1.5-2.5).
        assert_eq!(judge(25.0, 1.0, 1.0, 0.5), Verdict::Uncertain);
        assert_eq!(judge(27.0, 1.0, 2.0, 0.5), Verdict::Uncertain);
        // Wholly outside: flow 31-33, flow 20-24, or sd 2.1-2.9.
        assert_eq!(judge(32.0, 1.0, 1.0, 0.5), Verdict::Out);
        assert_eq!(judge(22.0, 2.0, 1.0, 0.5), Verdict::Out);
        assert_eq!(judge(27.0, 1.0, 2.5, 0.4), Verdict::Out);
        // A flow interval wider than the window itself (23-32) is never in.
        assert_eq!(judge(27.5, 4.5, 1.0, 0.5), Verdict::Uncertain);
        // One replicate: the run's values decide, as before.
        assert_eq!(judge(25.0, f64::NAN, 2.0, f64::NAN), Verdict::In);
        assert_eq!(judge(24.9, f64::NAN, 1.0, f64::NAN), Verdict::Out);
        assert_eq!(judge(27.0, f64::NAN, 2.1, f64::NAN), Verdict::Out);
        // Nothing measured: out.
        assert_eq!(judge(f64::NAN, f64::NAN, 1.0, 0.5), Verdict::Out);
        assert_eq!(Verdict::Uncertain.label(), "uncertain");
    }

    #[test]
    fn mismatched_grids_are_refused() {
        let (mean, _) = linear_fields();
        let sd = Grid::from_fn(vec![1.0], vec![1.0], |_, _| 0.0);
        assert!(matches!(
            favourable_window(&mean, &sd, &SEED_CASE),
            Err(crate::Error::ShapeMismatch { .. })
        ));
    }
}
