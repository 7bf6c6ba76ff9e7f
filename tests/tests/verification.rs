//! The physics verification checks of docs/VERIFICATION.md (all but the bulk section), one test per
//! check: each runs the check from `feedtwin_studies::verify` and asserts that every row passes.

use feedtwin_studies::verify::{self, CheckRow};
use std::time::Instant;

/// Runs check `name`, prints its rows and its runtime, and fails listing the failing rows.
fn run(name: &str) {
    let check = verify::all()
        .into_iter()
        .find(|c| c.name == name)
        .unwrap_or_else(|| panic!("no check named `{name}`"));
    let t = Instant::now();
    let rows = (check.run)();
    let secs = t.elapsed().as_secs_f64();
    println!("{}", verify::header());
    for r in &rows {
        println!("{r}");
    }
    println!("{name}: {} rows in {secs:.2} s", rows.len());
    assert!(!rows.is_empty(), "{name} produced no rows");
    let failed: Vec<&CheckRow> = rows.iter().filter(|r| !r.pass()).collect();
    assert!(
        failed.is_empty(),
        "{name}: {} of {} rows fail:\n{}\n{}",
        failed.len(),
        rows.len(),
        verify::header(),
        failed
            .iter()
            .map(|r| r.to_string())
            .collect::<Vec<_>>()
            .join("\n")
    );
}

/// The names tested below, in docs/VERIFICATION.md order.
const NAMES: &[&str] = &[
    "hertz-impact",
    "chung-ooi-1",
    "chung-ooi-2",
    "chung-ooi-3",
    "chung-ooi-4",
    "chung-ooi-5",
    "chung-ooi-6",
    "chung-ooi-7",
    "chung-ooi-8",
    "jkr-law",
    "jkr-pull-off",
    "rolling-resistance",
    "incline-rest",
    "incline-rest-cdt",
    "incline-roll",
    "free-fall",
    "rest-no-chatter",
    "clump-free-rotation",
    "clump-lying",
    "energy-gas",
    "neighbour-search",
    "determinism-threads",
    "restart",
    "mass-balance",
];

#[test]
fn every_check_has_a_test() {
    let names: Vec<&str> = verify::all().iter().map(|c| c.name).collect();
    assert_eq!(names, NAMES);
}

#[test]
fn hertz_impact() {
    run("hertz-impact");
}

#[test]
fn chung_ooi_1() {
    run("chung-ooi-1");
}

#[test]
fn chung_ooi_2() {
    run("chung-ooi-2");
}

#[test]
fn chung_ooi_3() {
    run("chung-ooi-3");
}

#[test]
fn chung_ooi_4() {
    run("chung-ooi-4");
}

#[test]
fn chung_ooi_5() {
    run("chung-ooi-5");
}

#[test]
fn chung_ooi_6() {
    run("chung-ooi-6");
}

#[test]
fn chung_ooi_7() {
    run("chung-ooi-7");
}

#[test]
fn chung_ooi_8() {
    run("chung-ooi-8");
}

#[test]
fn jkr_law() {
    run("jkr-law");
}

#[test]
fn jkr_pull_off() {
    run("jkr-pull-off");
}

#[test]
fn rolling_resistance() {
    run("rolling-resistance");
}

#[test]
fn incline_rest() {
    run("incline-rest");
}

#[test]
fn incline_rest_cdt() {
    run("incline-rest-cdt");
}

#[test]
fn incline_roll() {
    run("incline-roll");
}

#[test]
fn free_fall() {
    run("free-fall");
}

#[test]
fn rest_no_chatter() {
    run("rest-no-chatter");
}

#[test]
fn clump_free_rotation() {
    run("clump-free-rotation");
}

#[test]
fn clump_lying() {
    run("clump-lying");
}

#[test]
fn energy_gas() {
    run("energy-gas");
}

#[test]
fn neighbour_search() {
    run("neighbour-search");
}

#[test]
fn determinism_threads() {
    run("determinism-threads");
}

#[test]
fn restart() {
    run("restart");
}

#[test]
fn mass_balance() {
    run("mass-balance");
}
