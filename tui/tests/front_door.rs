//! The front door through the built binary, from a directory that holds no study: a shipped
//! example's name stands for the example (and stderr says so), an unknown name is refused with
//! the list of shipped examples, and `studies init` writes an example out without replacing a
//! file unless told to. (`tui_e2e` runs a shipped example by name to the end.)

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("feedtwin-door-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn studies(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_studies"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("run studies")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The repository's copy of an example.
fn example(file: &str) -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../examples")
        .join(file);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

const SHIPPED: [&str; 4] = [
    "quick.toml",
    "full-factorial.toml",
    "paracetamol.toml",
    "tiny.toml",
];

#[test]
fn a_shipped_example_name_is_read_from_the_binary_anywhere() {
    let d = scratch("name");
    // The study is read and checked before the measured set, and a missing measured set stops
    // the run before anything is simulated: what reaches that error has read the study.
    for (cmd, arg) in [
        ("run", "full-factorial.toml"),
        ("run", "examples/paracetamol.toml"),
        ("tui", "quick"),
    ] {
        let o = studies(&d, &[cmd, arg, "--measured", "no-such-set"]);
        let err = stderr(&o);
        assert!(!o.status.success(), "{cmd} {arg}: {err}");
        assert!(
            err.contains(&format!(
                "{arg}: not a file here; using the example shipped with studies"
            )),
            "{cmd} {arg}: {err}"
        );
        assert!(err.contains("no-such-set"), "{cmd} {arg}: {err}");
    }
    let o = studies(
        &d,
        &[
            "synthesize",
            "--study",
            "tiny.toml",
            "--hidden",
            "no_such_effect=1",
            "--out",
            "x",
        ],
    );
    let err = stderr(&o);
    assert!(
        err.contains("tiny.toml: not a file here; using the example shipped with studies")
            && err.contains("unknown effect `no_such_effect`"),
        "{err}"
    );
    assert!(
        !d.join("results").exists() && !d.join("x").exists(),
        "nothing ran"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_unknown_name_or_a_missing_file_elsewhere_is_refused_with_the_shipped_list() {
    let d = scratch("unknown");
    for arg in ["full-factorail.toml", "my-studies/quick.toml"] {
        let o = studies(&d, &["run", arg]);
        let err = stderr(&o);
        assert!(!o.status.success(), "{arg}: {err}");
        assert!(
            err.contains(&format!(
                "{arg}: not a file here, and not an example shipped with studies"
            )),
            "{arg}: {err}"
        );
        for f in SHIPPED {
            assert!(err.contains(f), "{f} listed: {err}");
        }
        assert!(!err.contains("using the example"), "{err}");
    }
    assert!(!d.join("results").exists(), "nothing ran");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_file_here_wins_over_the_example_of_its_name() {
    let d = scratch("file");
    std::fs::write(d.join("quick.toml"), "[study]\nname = 'mine'\n").unwrap();
    let o = studies(&d, &["run", "quick.toml"]);
    let err = stderr(&o);
    assert!(!o.status.success(), "an incomplete study file: {err}");
    assert!(err.contains("quick.toml:"), "the file's own error: {err}");
    assert!(!err.contains("using the example"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn init_writes_an_example_and_replaces_a_file_only_with_force() {
    let d = scratch("init");
    let o = studies(&d, &["init"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let quick = d.join("quick.toml");
    assert_eq!(
        std::fs::read_to_string(&quick).unwrap(),
        example("quick.toml")
    );
    assert!(
        stderr(&o).contains("studies run quick.toml"),
        "{}",
        stderr(&o)
    );

    std::fs::write(&quick, "# edited\n").unwrap();
    let o = studies(&d, &["init"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("quick.toml exists; not replaced (--force replaces it)"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read_to_string(&quick).unwrap(), "# edited\n");
    let o = studies(&d, &["init", "--force"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(&quick).unwrap(),
        example("quick.toml")
    );

    let o = studies(&d, &["init", "full-factorial", "--out", "mine.toml"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(d.join("mine.toml")).unwrap(),
        example("full-factorial.toml")
    );
    let o = studies(&d, &["init", "tiny.toml"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(d.join("tiny.toml")).unwrap(),
        example("tiny.toml")
    );

    let o = studies(&d, &["init", "nosuch"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("no example `nosuch`"), "{}", stderr(&o));
    for f in SHIPPED {
        assert!(stderr(&o).contains(f), "{f} listed: {}", stderr(&o));
    }
    assert!(!d.join("nosuch.toml").exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// `studies plan` on a shipped instrument study: the stages of one seed's run with their
/// limits, each seed's wall time from a probe it keeps, and nothing run; on a calibration
/// file, its batches with their runs; `--fidelity` is a feeder option and is refused.
#[test]
fn an_instrument_study_or_a_calibration_is_planned_before_it_runs() {
    let d = scratch("plan-instrument");
    let o = studies(&d, &["plan", "discharge.toml", "--out", "p", "--jobs", "1"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.contains("one seed's run: "), "{out}");
    assert!(out.contains("settle") && out.contains("≤ "), "{out}");
    assert!(out.contains("seed 1") && out.contains("seed 2"), "{out}");
    assert!(
        out.contains("total: at most") && out.contains("from a probe of"),
        "{out}"
    );
    assert!(d.join("p").join("plan_probe.json").is_file());
    assert!(!d.join("p").join("seed_1").exists(), "nothing ran");
    // A calibration file: its batches, with the runs each makes.
    let cal =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/scale/calibrate-poor-3mm.toml");
    let o = studies(
        &d,
        &["plan", cal.to_str().unwrap(), "--out", "c", "--jobs", "2"],
    );
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", stderr(&o));
    let row = |name: &str| {
        out.lines()
            .find(|l| l.starts_with(name))
            .unwrap_or_else(|| panic!("no {name} in {out}"))
            .split_whitespace()
            .map(String::from)
            .collect::<Vec<_>>()
    };
    // 6 design points × two seeds, and the two seeds of the verification.
    assert_eq!(
        row("round")[2..4],
        ["12".to_string(), "0".to_string()],
        "{out}"
    );
    assert_eq!(
        row("verification")[1..3],
        ["2".to_string(), "0".to_string()],
        "{out}"
    );
    assert!(out.contains("total: at most"), "{out}");
    assert!(!d.join("c").join("points").exists(), "nothing ran");
    let o = studies(&d, &["plan", "discharge.toml", "--fidelity", "quick"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("--fidelity is for feeder studies"),
        "{}",
        stderr(&o)
    );
    let _ = std::fs::remove_dir_all(&d);
}
