//! The results table: its columns, their sort keys and the order of its rows. Without
//! replicates a row is a finished scenario; with replicates it is a design point with at
//! least one finished replicate, its values the means over the finished ones ([`PointStats`]).

use super::{App, Requirements};
use feedtwin_studies::analysis::{MeanInterval, Verdict};
use feedtwin_studies::points::{METRICS, estimates};
use feedtwin_studies::results::ScenarioSummary;

/// A column of the results table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Column {
    /// Scenario name.
    Name,
    /// Material.
    Material,
    /// Screw speed.
    Rpm,
    /// Speed ratio.
    Ratio,
    /// Replicate.
    Replicate,
    /// Mean flow.
    Mean,
    /// Flow sd.
    Sd,
    /// Feed factor at medium fill.
    FeedFactorMedium,
    /// Feed factor at low fill.
    FeedFactorLow,
    /// Dominant frequency.
    DominantFreq,
    /// Bypass (top share).
    Bypass,
    /// Relative force difference of the corners, (left − right) / right.
    ForceDiff,
    /// Wall-clock seconds.
    Wall,
}

impl Column {
    /// All columns in table order.
    pub const ALL: [Column; 13] = [
        Column::Name,
        Column::Material,
        Column::Rpm,
        Column::Ratio,
        Column::Replicate,
        Column::Mean,
        Column::Sd,
        Column::FeedFactorMedium,
        Column::FeedFactorLow,
        Column::DominantFreq,
        Column::Bypass,
        Column::ForceDiff,
        Column::Wall,
    ];

    /// Header text: the name and the unit (empty when it has none).
    pub fn header(self) -> (&'static str, &'static str) {
        match self {
            Column::Name => ("scenario", ""),
            Column::Material => ("material", ""),
            Column::Rpm => ("screw", "rpm"),
            Column::Ratio => ("ratio", ""),
            Column::Replicate => ("rep", ""),
            Column::Mean => ("mean", "kg/h"),
            Column::Sd => ("sd", "kg/h"),
            Column::FeedFactorMedium => ("FF med", "g/rev"),
            Column::FeedFactorLow => ("FF low", "g/rev"),
            Column::DominantFreq => ("f dom", "Hz"),
            Column::Bypass => ("bypass", "top"),
            Column::ForceDiff => ("ΔF", "(L-R)/R"),
            Column::Wall => ("wall", "s"),
        }
    }

    pub(super) fn position(self) -> usize {
        Column::ALL.iter().position(|c| *c == self).unwrap_or(0)
    }

    /// The metric of [`METRICS`] the column shows, if it shows one.
    pub fn metric(self) -> Option<&'static str> {
        Some(match self {
            Column::Mean => "mean_flow_kg_h",
            Column::Sd => "sd_flow_kg_h",
            Column::FeedFactorMedium => "feed_factor_medium_g_rev",
            Column::FeedFactorLow => "feed_factor_low_g_rev",
            Column::DominantFreq => "dominant_freq_hz",
            Column::Bypass => "bypass_top_share",
            Column::ForceDiff => "force_diff_rel",
            _ => return None,
        })
    }

    /// The numeric sort key of row `i` (text columns sort by [`Column::text_key`]).
    fn number(self, app: &App, i: usize) -> f64 {
        let s = &app.scenarios[i];
        let stats = app.point_stats(i);
        match self {
            Column::Name | Column::Material => f64::NAN,
            Column::Rpm => s.info.screw_rpm,
            Column::Ratio => s.info.ratio,
            Column::Replicate if app.replicated() => stats.map_or(f64::NAN, |p| p.done as f64),
            Column::Replicate => f64::from(s.info.replicate),
            Column::Wall => stats.map_or(f64::NAN, |p| p.wall_s),
            c => {
                let m = c.metric().expect("every other column shows a metric");
                stats.map_or(f64::NAN, |p| p.get(m).mean)
            }
        }
    }

    fn text_key(self, app: &App, i: usize) -> Option<&str> {
        let s = &app.scenarios[i];
        match self {
            Column::Name => Some(app.row_name(i)),
            Column::Material => Some(&s.info.material),
            _ => None,
        }
    }
}

/// A row's values: the estimates over the finished replicates of its design point (the one
/// scenario without replicates).
#[derive(Debug, Clone, PartialEq)]
pub struct PointStats {
    /// Per metric of [`METRICS`].
    pub metrics: Vec<MeanInterval>,
    /// Finished replicates.
    pub done: usize,
    /// Replicates of the point.
    pub total: usize,
    /// Mean wall-clock seconds of the finished replicates.
    pub wall_s: f64,
}

impl PointStats {
    /// The estimate of metric `name` of [`METRICS`].
    pub fn get(&self, name: &str) -> MeanInterval {
        let k = METRICS.iter().position(|m| *m == name).unwrap_or(0);
        self.metrics[k]
    }

    /// The row against the favourable window: in, out, or (with replicates) uncertain.
    pub fn verdict(&self, r: &Requirements) -> Verdict {
        r.judge(&self.get("mean_flow_kg_h"), &self.get("sd_flow_kg_h"))
    }
}

/// Sort order of the results table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sort {
    /// The column sorted by.
    pub column: Column,
    /// Ascending when true.
    pub ascending: bool,
}

impl App {
    /// True when some design point has more than one replicate.
    pub fn replicated(&self) -> bool {
        self.scenarios.iter().any(|s| s.info.replicate > 0)
    }

    /// The scenarios of the design point of scenario `i`, in study order (`i` alone without
    /// replicates).
    pub fn point_members(&self, i: usize) -> Vec<usize> {
        let key = &self.scenarios[i].info.point;
        if key.is_empty() || !self.replicated() {
            return vec![i];
        }
        (0..self.scenarios.len())
            .filter(|&j| self.scenarios[j].info.point == *key)
            .collect()
    }

    /// The values of row `i`: over the finished replicates of its point; `None` when none has
    /// finished.
    pub fn point_stats(&self, i: usize) -> Option<PointStats> {
        let members = self.point_members(i);
        let done: Vec<&ScenarioSummary> = members
            .iter()
            .filter_map(|&j| self.scenarios[j].summary.as_ref())
            .collect();
        if done.is_empty() {
            return None;
        }
        Some(PointStats {
            metrics: estimates(&done),
            done: done.len(),
            total: members.len(),
            wall_s: done.iter().map(|s| s.wall_seconds).sum::<f64>() / done.len() as f64,
        })
    }

    /// The name row `i` shows: the scenario's, or its design point's with replicates.
    pub fn row_name(&self, i: usize) -> &str {
        let info = &self.scenarios[i].info;
        if self.replicated() && !info.point.is_empty() {
            &info.point
        } else {
            &info.name
        }
    }

    /// The rows of the results table in its order, each by a scenario index: the finished
    /// scenarios, or with replicates the first scenario of every design point with a finished
    /// replicate.
    pub fn result_rows(&self) -> Vec<usize> {
        let rows: Vec<usize> = (0..self.scenarios.len())
            .filter(|&i| {
                let members = self.point_members(i);
                members[0] == i && members.iter().any(|&j| self.scenarios[j].summary.is_some())
            })
            .collect();
        let Sort { column, ascending } = self.sort;
        let mut keyed: Vec<(usize, f64)> =
            rows.iter().map(|&i| (i, column.number(self, i))).collect();
        keyed.sort_by(|&(a, x), &(b, y)| {
            let ord = match (column.text_key(self, a), column.text_key(self, b)) {
                (Some(p), Some(q)) => p.cmp(q),
                _ => {
                    // NOTE: NaN (e.g. a fill level never reached) sorts last in both directions.
                    match (x.is_nan(), y.is_nan()) {
                        (true, true) => std::cmp::Ordering::Equal,
                        (true, false) => return std::cmp::Ordering::Greater,
                        (false, true) => return std::cmp::Ordering::Less,
                        _ => x.total_cmp(&y),
                    }
                }
            };
            let ord = if ascending { ord } else { ord.reverse() };
            ord.then(a.cmp(&b))
        });
        keyed.into_iter().map(|(i, _)| i).collect()
    }
}
