//! The results table: its columns, their sort keys and the order of its rows.

use super::{App, Scenario};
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
    /// Relative force difference left/right.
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
            Column::ForceDiff => ("ΔF", "(L-R)/avg"),
            Column::Wall => ("wall", "s"),
        }
    }

    pub(super) fn position(self) -> usize {
        Column::ALL.iter().position(|c| *c == self).unwrap_or(0)
    }

    /// The numeric sort key (text columns sort by [`Column::text_key`]).
    fn number(self, s: &Scenario) -> f64 {
        let r = s.summary.as_ref();
        let g = |f: fn(&ScenarioSummary) -> f64| r.map_or(f64::NAN, f);
        match self {
            Column::Name | Column::Material => f64::NAN,
            Column::Rpm => s.info.screw_rpm,
            Column::Ratio => s.info.ratio,
            Column::Replicate => f64::from(s.info.replicate),
            Column::Mean => g(|r| r.mean_flow_kg_h),
            Column::Sd => g(|r| r.sd_flow_kg_h),
            Column::FeedFactorMedium => g(|r| r.feed_factor_medium_g_rev),
            Column::FeedFactorLow => g(|r| r.feed_factor_low_g_rev),
            Column::DominantFreq => g(|r| r.dominant_freq_hz),
            Column::Bypass => g(|r| r.bypass_top_share),
            Column::ForceDiff => g(|r| r.force_diff_rel),
            Column::Wall => g(|r| r.wall_seconds),
        }
    }

    fn text_key(self, s: &Scenario) -> Option<&str> {
        match self {
            Column::Name => Some(&s.info.name),
            Column::Material => Some(&s.info.material),
            _ => None,
        }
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
    /// Indices of the finished scenarios in the results table's order.
    pub fn result_rows(&self) -> Vec<usize> {
        let mut rows: Vec<usize> = (0..self.scenarios.len())
            .filter(|&i| self.scenarios[i].summary.is_some())
            .collect();
        let Sort { column, ascending } = self.sort;
        rows.sort_by(|&a, &b| {
            let (sa, sb) = (&self.scenarios[a], &self.scenarios[b]);
            let ord = match (column.text_key(sa), column.text_key(sb)) {
                (Some(x), Some(y)) => x.cmp(y),
                _ => {
                    let (x, y) = (column.number(sa), column.number(sb));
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
        rows
    }
}
