//! The one error type of the studies: every way a study, a calibration, a comparison, a
//! diagnosis, a bench or a figure can fail, by the kind of failure a user meets (bad input at a
//! place in a file, a file that cannot be read or written, a run that failed or was cancelled,
//! a contact law or machine that cannot be made, data too poor for an analysis, a figure that
//! cannot be drawn). Each variant carries what the user needs to fix it.

use feedtwin_contact_sdk::MaterialError;
use std::path::{Path, PathBuf};

/// What went wrong.
#[derive(Debug, PartialEq, thiserror::Error)]
pub enum Error {
    // Input.
    /// A value is wrong at a place in an input file (a study, calibration or measurement
    /// file): file, line, column, the key and what is allowed.
    #[error("{0}")]
    Input(Located),

    // Files.
    /// A file or directory could not be read, written or made.
    #[error("{}: {message}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// A results or record file that cannot be read back.
    #[error("{}:{line}: {message}", path.display())]
    Malformed {
        /// The file.
        path: PathBuf,
        /// Line (1-based; 0 for the whole file).
        line: usize,
        /// What is wrong.
        message: String,
    },

    // Runs.
    /// A scenario could not be set up (geometry, materials, guards).
    #[error("scenario `{scenario}`: {message}")]
    Setup {
        /// Scenario name.
        scenario: String,
        /// What failed.
        message: String,
    },
    /// A run cannot be made from its inputs (the material, the conditions, the machine): what
    /// and why.
    #[error("{0}")]
    Conditions(String),
    /// The engine refused an instrument's set-up or a step.
    #[error("engine: {0}")]
    Engine(#[from] feedtwin_core::Error),
    /// The engine stopped a scenario.
    #[error("scenario `{scenario}` stopped at t = {time:.4} s in phase {phase}: {message}")]
    Stopped {
        /// Scenario name.
        scenario: String,
        /// Simulated time (s).
        time: f64,
        /// Phase.
        phase: String,
        /// The engine's message.
        message: String,
    },
    /// A front end cancelled a scenario; its last checkpoint is kept.
    #[error("scenario `{0}` cancelled")]
    Cancelled(String),
    /// A run in a directory failed.
    #[error("{}: {source}", dir.display())]
    Run {
        /// The run's directory.
        dir: PathBuf,
        /// The cause.
        source: Box<Error>,
    },
    /// A scenario index beyond the study's scenarios (a scheduler's task index).
    #[error("scenario index {index} is out of range: the study has {count} scenarios (0-{last})", last = count.saturating_sub(1))]
    Index {
        /// The index asked for.
        index: usize,
        /// How many scenarios the study has.
        count: usize,
    },
    /// A scheduler command failed or said something that could not be read.
    #[error("`{command}`: {message}")]
    Scheduler {
        /// The command line.
        command: String,
        /// What went wrong (its stderr, or why its output is not understood).
        message: String,
    },
    /// Scenarios of several runs failed or did not finish; one line per study directory.
    #[error("sensitivity runs failed: {}", .0.join("; "))]
    RunsFailed(Vec<String>),
    /// A run whose results are needed did not finish.
    #[error("the hidden-effect run in {} did not finish", .0.display())]
    NotFinished(PathBuf),

    // Contact laws and plugins.
    /// The name is neither a built-in law nor a plugin spec.
    #[error(
        "unknown contact law `{name}`; known: {known}, plugin:PATH[+rolling|+cdt], and any of \
         them followed by +effect:PATH{hint}",
        hint = nearest.as_ref().map_or(String::new(), |n| format!("; did you mean `{n}`?"))
    )]
    UnknownLaw {
        /// The name given.
        name: String,
        /// The built-in laws, comma-separated.
        known: String,
        /// The known name closest to it.
        nearest: Option<String>,
    },
    /// A law spec that does not follow the grammar.
    #[error("law spec `{spec}`: {why}")]
    LawSpec {
        /// The whole spec.
        spec: String,
        /// What is wrong.
        why: String,
    },
    /// The material table does not suit a built-in law.
    #[error("{0}")]
    Material(#[from] MaterialError),
    /// A plugin could not be loaded or used.
    #[error("{0}")]
    Plugin(feedtwin_core::Error),
    /// A plugin refused parameters that were coarse-grained (a value in range at 1 mm can
    /// leave the plugin's range once scaled).
    #[error(
        "{error} (surface-energy parameters are multiplied by {scale:.4} for the particle size: \
         the cohesion coarse-graining rule of [fidelity])"
    )]
    PluginScaled {
        /// The plugin's error.
        error: feedtwin_core::Error,
        /// The factor surface energies were multiplied by.
        scale: f64,
    },
    /// A plugin cannot serve as an effect (it declares none, or not its strength parameter).
    #[error("{path}: {message}")]
    Effect {
        /// The plugin library.
        path: String,
        /// What is missing.
        message: String,
    },

    /// A name that is none of the known ones (a bench variant, a table, a kind).
    #[error("unknown {what} `{name}`; known: {known}")]
    Unknown {
        /// What the name names.
        what: &'static str,
        /// The name given.
        name: String,
        /// The known names, comma-separated.
        known: String,
    },

    // Machines.
    /// No machine builder has that name.
    #[error("unknown geometry `{name}` (allowed: {feeders}; instrument vessels: {vessels})")]
    UnknownMachine {
        /// The name given.
        name: String,
        /// The feeders, comma-separated.
        feeders: String,
        /// The instruments' vessels, comma-separated.
        vessels: String,
    },
    /// The machine is an instrument's vessel, not a feeder.
    #[error(
        "`{name}` is an instrument's vessel, not a feeder (feeders: {feeders}); run it as an \
         instrument study (`[instrument] kind = \"{kind}\"`, studies/INSTRUMENTS.md)"
    )]
    NotAFeeder {
        /// The name given.
        name: String,
        /// The feeders, comma-separated.
        feeders: String,
        /// The instrument kind that runs it.
        kind: &'static str,
    },
    /// A machine builder refused the dimensions or the options.
    #[error("{message}")]
    Geometry {
        /// The dimension key at fault, when there is one.
        key: Option<String>,
        /// The builder's message.
        message: String,
    },

    // Comparison with measurements.
    /// No finished scenario matches a measured condition.
    #[error(
        "{}: no finished scenario in {} has screw_rpm = {screw_rpm}, ratio = {ratio}, material = {material}",
        csv.display(),
        results.display()
    )]
    NoScenario {
        /// The measured record.
        csv: PathBuf,
        /// The results directory.
        results: PathBuf,
        /// Its screw speed.
        screw_rpm: f64,
        /// Its ratio.
        ratio: f64,
        /// Its material.
        material: String,
    },
    /// The model record covers too few measured samples.
    #[error(
        "{}: the model record in {} overlaps the measured times in fewer than 8 samples",
        csv.display(),
        dir.display()
    )]
    TooShort {
        /// The measured record.
        csv: PathBuf,
        /// The scenario directory.
        dir: PathBuf,
    },

    // Numerical analysis.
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
    /// A calibration fit could not be made (too few points, no variation).
    #[error("fit: {0}")]
    Fit(String),

    // Figures.
    /// The data cannot be drawn (empty, mismatched lengths, no finite value), or plotters
    /// refused to draw (the message is its own).
    #[error("{0}")]
    PlotData(String),
    /// Drawing a figure into its file failed.
    #[error("drawing {}: {message}", path.display())]
    Draw {
        /// The file.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// A figure's extension is neither png nor svg.
    #[error("{}: unknown figure format (expected .png or .svg)", path.display())]
    FigureFormat {
        /// The file.
        path: PathBuf,
    },
}

/// A value that is wrong at a place in an input file: the payload of [`Error::Input`].
#[derive(Debug, Clone, PartialEq)]
pub struct Located {
    /// File name.
    pub file: String,
    /// Line (1-based; 0 when not known).
    pub line: usize,
    /// Column (1-based).
    pub column: usize,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl std::fmt::Display for Located {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}:{}:{}: {}",
            self.file, self.line, self.column, self.message
        )
    }
}

/// The result of the studies' operations.
pub type Result<T> = std::result::Result<T, Error>;

impl From<Located> for Error {
    fn from(l: Located) -> Self {
        Error::Input(l)
    }
}

impl From<feedtwin_geometry::GeometryError> for Error {
    fn from(e: feedtwin_geometry::GeometryError) -> Self {
        use feedtwin_geometry::GeometryError as G;
        let key = match &e {
            G::UnknownKey { key, .. } | G::OutOfRange { key, .. } => Some(key.clone()),
            _ => None,
        };
        Error::Geometry {
            key,
            message: e.to_string(),
        }
    }
}

impl Error {
    /// A file error at `path`.
    pub fn io(path: &Path, e: impl std::fmt::Display) -> Self {
        Error::Io {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    }

    /// This error with its place changed by `f`, when it is an input error.
    pub(crate) fn relocated(mut self, f: impl FnOnce(&mut Located)) -> Self {
        if let Error::Input(l) = &mut self {
            f(l);
        }
        self
    }

    /// The located input error, when this is one.
    pub fn located(&self) -> Option<&Located> {
        match self {
            Error::Input(l) => Some(l),
            _ => None,
        }
    }

    /// A plotters error (or any message) met while drawing.
    pub(crate) fn plot(e: impl std::fmt::Display) -> Self {
        Error::PlotData(e.to_string())
    }

    /// `Ok` when `found == expected`, else [`Error::ShapeMismatch`] for `what`.
    pub(crate) fn check_len(what: &'static str, expected: usize, found: usize) -> Result<()> {
        if found == expected {
            Ok(())
        } else {
            Err(Error::ShapeMismatch {
                what,
                expected,
                found,
            })
        }
    }

    /// `Ok` when `found >= needed`, else [`Error::TooFewPoints`] for `what`.
    pub(crate) fn check_points(what: &'static str, needed: usize, found: usize) -> Result<()> {
        if found >= needed {
            Ok(())
        } else {
            Err(Error::TooFewPoints {
                what,
                needed,
                found,
            })
        }
    }
}
