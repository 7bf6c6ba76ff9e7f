//! The one error type of the analysis: what was wrong with the data handed to it.

/// Why an analysis could not be done; each variant carries what the caller needs to fix it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnalysisError {
    /// Fewer observations than the method needs.
    #[error("{what} needs at least {needed} points, got {found}")]
    TooFewPoints {
        /// The method that was asked for.
        what: &'static str,
        /// The smallest number of points it works with.
        needed: usize,
        /// The number of points given.
        found: usize,
    },
    /// Two inputs that must have the same length (or row count) do not.
    #[error("{what}: expected {expected} values, found {found}")]
    ShapeMismatch {
        /// Which input was the wrong size.
        what: &'static str,
        /// The size it should have had.
        expected: usize,
        /// The size it had.
        found: usize,
    },
    /// More PLS components were asked for than the data support (rank bound min(n, p)).
    #[error("{requested} PLS components requested, at most {max} possible")]
    TooManyComponents {
        /// Components asked for.
        requested: usize,
        /// The rank bound.
        max: usize,
    },
    /// A value was NaN or infinite.
    #[error("{what} contains a non-finite value")]
    NonFinite {
        /// Which input.
        what: &'static str,
    },
    /// The design matrix is rank deficient, so a least-squares fit is not unique.
    #[error("the design matrix is rank deficient (rank {rank} of {columns} columns)")]
    RankDeficient {
        /// Numerical rank found.
        rank: usize,
        /// Columns of the design matrix.
        columns: usize,
    },
}

impl AnalysisError {
    /// `Ok` when `found == expected`, else [`AnalysisError::ShapeMismatch`] for `what`.
    pub(crate) fn check_len(
        what: &'static str,
        expected: usize,
        found: usize,
    ) -> Result<(), AnalysisError> {
        if found == expected {
            Ok(())
        } else {
            Err(AnalysisError::ShapeMismatch {
                what,
                expected,
                found,
            })
        }
    }

    /// `Ok` when `found >= needed`, else [`AnalysisError::TooFewPoints`] for `what`.
    pub(crate) fn check_points(
        what: &'static str,
        needed: usize,
        found: usize,
    ) -> Result<(), AnalysisError> {
        if found >= needed {
            Ok(())
        } else {
            Err(AnalysisError::TooFewPoints {
                what,
                needed,
                found,
            })
        }
    }
}
