//! Physics verification: every analytical check of VERIFICATION.md (except the bulk section),
//! each a function returning rows of (quantity, expected, got, tolerance), run by
//! `studies verify` and, one by one, by the verification tests.

use std::fmt;

/// One compared quantity.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckRow {
    /// The check it belongs to, e.g. `chung-ooi-1`.
    pub check: String,
    /// What is compared, e.g. `glass δmax (m)`.
    pub quantity: String,
    /// The analytical or reference value.
    pub expected: f64,
    /// What the simulation gave.
    pub got: f64,
    /// Allowed error: relative when `absolute` is false.
    pub tolerance: f64,
    /// True when `tolerance` is an absolute bound on |got − expected|.
    pub absolute: bool,
}

impl CheckRow {
    /// A row with a relative tolerance.
    pub fn rel(check: &str, quantity: &str, expected: f64, got: f64, tolerance: f64) -> Self {
        Self { check: check.into(), quantity: quantity.into(), expected, got, tolerance, absolute: false }
    }
    /// A row with an absolute tolerance.
    pub fn abs(check: &str, quantity: &str, expected: f64, got: f64, tolerance: f64) -> Self {
        Self { check: check.into(), quantity: quantity.into(), expected, got, tolerance, absolute: true }
    }
    /// The error the tolerance applies to.
    pub fn error(&self) -> f64 {
        let d = (self.got - self.expected).abs();
        if self.absolute { d } else { d / self.expected.abs().max(f64::MIN_POSITIVE) }
    }
    /// Whether the row passes (NaN fails).
    pub fn pass(&self) -> bool {
        self.error() <= self.tolerance
    }
}

impl fmt::Display for CheckRow {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{:<22} {:<44} {:>12.5e} {:>12.5e} {:>10.3e} {:>9.2e}{} {}",
            self.check,
            self.quantity,
            self.expected,
            self.got,
            self.error(),
            self.tolerance,
            if self.absolute { "a" } else { " " },
            if self.pass() { "pass" } else { "FAIL" }
        )
    }
}

/// The header line matching [`CheckRow`]'s display.
pub fn header() -> String {
    format!(
        "{:<22} {:<44} {:>12} {:>12} {:>10} {:>10} {}",
        "check", "quantity", "expected", "got", "error", "tolerance", "pass"
    )
}

/// A named check.
pub struct Check {
    /// Name, e.g. `chung-ooi-1`.
    pub name: &'static str,
    /// What it verifies, in one line.
    pub about: &'static str,
    /// Runs it.
    pub run: fn() -> Vec<CheckRow>,
}

/// Every check, in the order of VERIFICATION.md.
pub fn all() -> Vec<Check> {
    Vec::new()
}
