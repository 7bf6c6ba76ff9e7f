//! Physics verification: every analytical check of docs/VERIFICATION.md (except the bulk section),
//! each a function returning rows of (quantity, expected, got, tolerance), run by
//! `studies verify` and, one by one, by the verification tests.

use std::fmt;

pub mod chung_ooi;
pub mod clump;
pub mod engine;
pub mod hertz;
pub mod jkr;
pub mod rolling;
mod util;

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
        Self {
            absolute: false,
            ..Self::abs(check, quantity, expected, got, tolerance)
        }
    }
    /// A row with an absolute tolerance.
    pub fn abs(check: &str, quantity: &str, expected: f64, got: f64, tolerance: f64) -> Self {
        Self {
            check: check.into(),
            quantity: quantity.into(),
            expected,
            got,
            tolerance,
            absolute: true,
        }
    }
    /// The error the tolerance applies to.
    pub fn error(&self) -> f64 {
        let d = (self.got - self.expected).abs();
        if self.absolute {
            d
        } else {
            d / self.expected.abs().max(f64::MIN_POSITIVE)
        }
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

/// Every check, in the order of docs/VERIFICATION.md.
pub fn all() -> Vec<Check> {
    vec![
        Check {
            name: "hertz-impact",
            about: "closed-form Hertz impact: δmax, Fmax, tc (1 %), e (0.5 %), damped tc(e)/tc(1) (1 %)",
            run: hertz::hertz_impact_check,
        },
        Check {
            name: "chung-ooi-1",
            about: "two equal spheres ±10 m/s, e = 1 (glass, limestone): δmax, Fmax, tc, rebound, one curve",
            run: chung_ooi::test1,
        },
        Check {
            name: "chung-ooi-2",
            about: "sphere R 0.1 m on a rigid plane at 0.2 m/s, e = 1 (Al, Mg alloy): δmax, Fmax, tc",
            run: chung_ooi::test2,
        },
        Check {
            name: "chung-ooi-3",
            about: "Al oxide R 2.5 mm on a rigid plane at 3.9 m/s: rebound e = input e; elastic δmax, Fmax, tc",
            run: chung_ooi::test3,
        },
        Check {
            name: "chung-ooi-4",
            about: "oblique impact 45-80°, Al oxide, μ 0.092, e 0.98: e_t and ω' in gross sliding (2 %)",
            run: chung_ooi::test4,
        },
        Check {
            name: "chung-ooi-5",
            about: "R 1e-5 m, vn 5 m/s, ψ = vt/(μvn) ≥ 7 (steel, PE): recoil Ψ2 and Rω'/(μvn) with the lever arm R − δ (2 %), and their rigid-body values ψ − 7, 5 (2 % + δmax/R)",
            run: chung_ooi::test5,
        },
        Check {
            name: "chung-ooi-6",
            about: "spinning sphere on a rigid plane (Al alloy, nylon): Jt = μJn and β = 3.5μ(1+e)vn/(Rω0) − 1 (2 %)",
            run: chung_ooi::test6,
        },
        Check {
            name: "chung-ooi-7",
            about: "two spinning spheres ±0.2 m/s (Al alloy, copper): ω', vt' on the rigid-body sliding limit",
            run: chung_ooi::test7,
        },
        Check {
            name: "chung-ooi-8",
            about: "spinning R 0.1 m sphere on a fixed R 0.5 m sphere (Al alloy, nylon): β_sl (2 %)",
            run: chung_ooi::test8,
        },
        Check {
            name: "jkr-law",
            about: "hm_jkr curve: F(0) = −(8/3)πγR*, min −3πγR*, −1.832πγR* just above δc (docs/VERIFICATION.md's −(3/2)πγR* is F(a_c), unstable branch), 0 beyond, γ=0 is Hertz",
            run: jkr::jkr_law,
        },
        Check {
            name: "jkr-pull-off",
            about: "quasi-static approach and pull-off of two spheres: min F, force and overlap at the break (stable branch, not Eq. 9's −(3/2)πγR*), cycle loss (1 %)",
            run: jkr::jkr_pull_off,
        },
        Check {
            name: "rolling-resistance",
            about: "ball rolling with μr 0.1 from 0.1 m/s: deceleration (5/7)μr g, stopping distance and time (2 %)",
            run: rolling::rolling_resistance,
        },
        Check {
            name: "incline-rest",
            about: "ball on an incline with μr 0.1 (EPSD): comes to rest for tanθ = 0.05 ≤ μr, rolls at (5/7)g(sinθ − μr cosθ) for tanθ = 0.2",
            run: rolling::incline_rest,
        },
        Check {
            name: "incline-rest-cdt",
            about: "the constant directional torque (CDT) on tanθ = 0.05 < μr creeps at 2.5 g sinθ dt (1−δ/R)², ∝ dt (2 %)",
            run: rolling::incline_rest_cdt,
        },
        Check {
            name: "incline-roll",
            about: "ball on an incline, μr 0, μs 0.2: rolls without slip iff tanθ ≤ 3.5μs, else slides (2 %)",
            run: rolling::incline_roll,
        },
        Check {
            name: "free-fall",
            about: "free fall against ½gt² (1e-9 relative)",
            run: rolling::free_fall,
        },
        Check {
            name: "rest-no-chatter",
            about: "ball at rest on a plane with rolling resistance (EPSD, CDT) stays at rest, |ω| ≤ 1e-6 rad/s",
            run: rolling::rest_no_chatter,
        },
        Check {
            name: "clump-free-rotation",
            about: "torque-free tumbling bi-sphere, 10⁴ steps: L and kinetic energy conserved to 1e-6",
            run: clump::clump_free_rotation,
        },
        Check {
            name: "clump-lying",
            about: "bi-sphere dropped tilted on a plane comes to rest lying down (member heights within 0.01 R)",
            run: clump::clump_lying,
        },
        Check {
            name: "energy-gas",
            about: "elastic frictionless gas of 1000 spheres in a box, 10⁴ steps: kinetic + Hertz energy drift < 0.1 %",
            run: engine::energy_gas,
        },
        Check {
            name: "neighbour-search",
            about: "contact set from the neighbour list equals brute force over a settling bed",
            run: engine::neighbour_search,
        },
        Check {
            name: "determinism-threads",
            about: "1 and 2 threads give bit-identical positions and spins after 10⁴ steps",
            run: engine::determinism,
        },
        Check {
            name: "restart",
            about: "checkpoint at step 9000 and resume: bit-identical to the uninterrupted run",
            run: engine::restart,
        },
        Check {
            name: "mass-balance",
            about: "feeder run with spheres, clumps and a sink: inserted = inside + removed",
            run: engine::mass_balance,
        },
    ]
}
