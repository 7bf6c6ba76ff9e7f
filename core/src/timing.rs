//! Wall-clock time per stage of the step, for finding the serial or unbalanced stage of a
//! parallel run (`studies bench --phases`); off by default, and timing never changes results.

use std::time::Instant;

/// The stages of [`crate::Simulation::step`] that are timed apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Half kick and drift of spheres and clumps; without clumps also the domain test and
    /// displacements of [`Phase::Scan`], done in the same pass.
    FirstHalf,
    /// Sinks.
    Sinks,
    /// Domain test and largest displacements, when not done in the first half (with clumps,
    /// or when a sink took a row this step).
    Scan,
    /// Neighbour-list rebuild (with sorting).
    Rebuild,
    /// Wall-row refreshes.
    WallRefresh,
    /// Packing centres and radii.
    Pack,
    /// Pair contacts through the law.
    Pairs,
    /// Wall contact geometry: closest points, deduplication, history moved on meshes.
    WallGeometry,
    /// Wall contacts through the law.
    Walls,
    /// The merge of contributions held for other tasks, and the wall terms.
    Merge,
    /// Clump totals.
    Clumps,
    /// Second half kick; without clumps also the fast test of [`Phase::Guards`].
    SecondHalf,
    /// Non-finite and runaway guards (without clumps only naming the row the second half
    /// found).
    Guards,
}

impl Phase {
    /// Every phase, in step order.
    pub const ALL: [Phase; 13] = [
        Phase::FirstHalf,
        Phase::Sinks,
        Phase::Scan,
        Phase::Rebuild,
        Phase::WallRefresh,
        Phase::Pack,
        Phase::Pairs,
        Phase::WallGeometry,
        Phase::Walls,
        Phase::Merge,
        Phase::Clumps,
        Phase::SecondHalf,
        Phase::Guards,
    ];
    /// Short name for tables.
    pub fn name(self) -> &'static str {
        match self {
            Phase::FirstHalf => "first_half",
            Phase::Sinks => "sinks",
            Phase::Scan => "scan",
            Phase::Rebuild => "rebuild",
            Phase::WallRefresh => "wall_refresh",
            Phase::Pack => "pack",
            Phase::Pairs => "pairs",
            Phase::WallGeometry => "wall_geometry",
            Phase::Walls => "walls",
            Phase::Merge => "merge",
            Phase::Clumps => "clumps",
            Phase::SecondHalf => "second_half",
            Phase::Guards => "guards",
        }
    }
}

/// Seconds spent per phase since timing was switched on.
#[derive(Debug, Clone, Default)]
pub struct PhaseTimes {
    secs: [f64; Phase::ALL.len()],
    on: bool,
    mark: Option<Instant>,
}

impl PhaseTimes {
    /// Timing on or off (off costs one branch per phase).
    pub fn set(&mut self, on: bool) {
        self.on = on;
        self.mark = None;
    }
    /// Starts the clock of a step.
    #[inline]
    pub(crate) fn start(&mut self) {
        if self.on {
            self.mark = Some(Instant::now());
        }
    }
    /// Charges the time since the last mark to `p`.
    #[inline]
    pub(crate) fn lap(&mut self, p: Phase) {
        if let Some(m) = self.mark {
            let now = Instant::now();
            self.secs[p as usize] += (now - m).as_secs_f64();
            self.mark = Some(now);
        }
    }
    /// Seconds charged to `p`.
    pub fn seconds(&self, p: Phase) -> f64 {
        self.secs[p as usize]
    }
    /// Seconds over all phases.
    pub fn total(&self) -> f64 {
        self.secs.iter().sum()
    }
    /// Zeroes the figures (timing stays as it was).
    pub fn clear(&mut self) {
        self.secs = [0.0; Phase::ALL.len()];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn laps_are_charged_only_when_on() {
        let mut t = PhaseTimes::default();
        t.start();
        std::thread::sleep(std::time::Duration::from_millis(2));
        t.lap(Phase::Pairs);
        assert_eq!(t.total(), 0.0, "off: nothing is charged");
        t.set(true);
        t.start();
        std::thread::sleep(std::time::Duration::from_millis(2));
        t.lap(Phase::Pairs);
        t.lap(Phase::Walls);
        assert!(t.seconds(Phase::Pairs) >= 0.002);
        assert!(t.seconds(Phase::Walls) < t.seconds(Phase::Pairs));
        assert_eq!(t.total(), t.seconds(Phase::Pairs) + t.seconds(Phase::Walls));
        t.clear();
        assert_eq!(t.total(), 0.0);
    }
}
