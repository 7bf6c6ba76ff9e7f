//! Study files as the command line names them. A path that is a file is read from disk; a bare
//! name that is not a file here (`full-factorial.toml`, `tiny`, or `examples/tiny.toml` outside
//! the repository) is the example of that name shipped in the binary, and stderr says so; any
//! other name is an error that lists the shipped examples. `studies init` writes a shipped
//! example out as a file to start from.
//!
//! The shipped examples name no file of their own (no plugin library, no measured set), so they
//! mean the same from any directory; their outputs go to `results/<study name>` below the
//! directory `studies` runs in, as a study read from disk does.

use anyhow::{Context, Result, bail};
use feedtwin_studies::study::{Study, parse_study};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The examples shipped in the binary: `examples/*.toml` of the repository, by file name.
pub const EXAMPLES: &[(&str, &str)] = &[
    ("quick.toml", include_str!("../../examples/quick.toml")),
    (
        "full-factorial.toml",
        include_str!("../../examples/full-factorial.toml"),
    ),
    (
        "paracetamol.toml",
        include_str!("../../examples/paracetamol.toml"),
    ),
    ("tiny.toml", include_str!("../../examples/tiny.toml")),
    (
        "discharge.toml",
        include_str!("../../examples/discharge.toml"),
    ),
    ("drum.toml", include_str!("../../examples/drum.toml")),
    (
        "drum-cohesive.toml",
        include_str!("../../examples/drum-cohesive.toml"),
    ),
    (
        "lactose-flow.toml",
        include_str!("../../examples/lactose-flow.toml"),
    ),
];

/// The example `studies init` writes without a name.
pub const DEFAULT_EXAMPLE: &str = "quick";

/// The shipped example called `name` (with or without `.toml`): its file name and text.
pub fn example(name: &str) -> Option<(&'static str, &'static str)> {
    let file = if name.ends_with(".toml") {
        name.to_string()
    } else {
        format!("{name}.toml")
    };
    EXAMPLES.iter().copied().find(|(n, _)| *n == file)
}

/// The shipped examples' file names, for messages.
fn shipped() -> String {
    EXAMPLES
        .iter()
        .map(|(n, _)| *n)
        .collect::<Vec<_>>()
        .join(", ")
}

/// The example a missing `arg` stands for: a bare name, or a name in a folder called
/// `examples` (the repository's own paths, used from elsewhere). A missing file in any other
/// folder is the user's own and stands for nothing.
fn example_for(arg: &Path) -> Option<(&'static str, &'static str)> {
    let parent = arg.parent().unwrap_or(Path::new(""));
    let bare = parent.as_os_str().is_empty();
    let in_examples = parent.file_name().is_some_and(|n| n == "examples");
    if !(bare || in_examples) {
        return None;
    }
    example(arg.file_name()?.to_str()?)
}

/// The text of the study `arg` names and the name its errors carry: the file, or the shipped
/// example of that name when `arg` is not a file here (said on stderr).
pub fn read(arg: &Path) -> Result<(String, String)> {
    if arg.is_file() {
        let text = std::fs::read_to_string(arg)
            .with_context(|| format!("cannot read the study file {}", arg.display()))?;
        return Ok((text, arg.display().to_string()));
    }
    if arg.exists() {
        bail!("{}: not a study file (a directory?)", arg.display());
    }
    let Some((name, text)) = example_for(arg) else {
        bail!(
            "{}: not a file here, and not an example shipped with studies (shipped: {}; \
             `studies init NAME` writes one here to start from)",
            arg.display(),
            shipped()
        );
    };
    eprintln!(
        "{}: not a file here; using the example shipped with studies",
        arg.display()
    );
    Ok((text.to_string(), format!("{name} (shipped with studies)")))
}

/// The study `arg` names, loaded and checked (see [`read`]).
pub fn load(arg: &Path) -> Result<Study> {
    Ok(load_with_text(arg)?.0)
}

/// The study `arg` names, loaded and checked, with its text (what a Slurm task rereads).
pub fn load_with_text(arg: &Path) -> Result<(Study, String)> {
    let (text, file) = read(arg)?;
    if feedtwin_studies::instruments::study::is_instrument_study(&text) {
        bail!("{file}: an instrument study; run it with `studies run {file}`");
    }
    let study = parse_study(&text, &file)?;
    Ok((study, text))
}

/// `studies init`: writes the shipped example `name` (default [`DEFAULT_EXAMPLE`]) to `out`
/// (default: its file name here), refusing to replace an existing file unless `force`.
/// Returns the path written.
pub fn init(name: Option<&str>, out: Option<&Path>, force: bool) -> Result<PathBuf> {
    let name = name.unwrap_or(DEFAULT_EXAMPLE);
    let Some((file, text)) = example(name) else {
        bail!(
            "no example `{name}` is shipped with studies (shipped: {})",
            shipped()
        );
    };
    let out = out.map_or_else(|| PathBuf::from(file), Path::to_path_buf);
    if force {
        std::fs::write(&out, text).with_context(|| format!("cannot write {}", out.display()))?;
    } else {
        // create_new: the check and the write are one step, so a file that appears between
        // them is not replaced either.
        let mut f = match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&out)
        {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => bail!(
                "{} exists; not replaced (--force replaces it)",
                out.display()
            ),
            Err(e) => return Err(e).with_context(|| format!("cannot write {}", out.display())),
        };
        f.write_all(text.as_bytes())
            .with_context(|| format!("cannot write {}", out.display()))?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_example_is_a_valid_study_named_after_its_file() {
        use feedtwin_studies::instruments::study::{is_instrument_study, parse_instrument_study};
        for (file, text) in EXAMPLES {
            let name = if is_instrument_study(text) {
                let s =
                    parse_instrument_study(text, file).unwrap_or_else(|e| panic!("{file}: {e}"));
                s.name
            } else {
                let s = parse_study(text, file).unwrap_or_else(|e| panic!("{file}: {e}"));
                s.name
            };
            assert_eq!(format!("{name}.toml"), *file);
        }
    }

    #[test]
    fn names_with_and_without_toml_and_under_examples_resolve() {
        assert_eq!(example("tiny").map(|e| e.0), Some("tiny.toml"));
        assert_eq!(example("tiny.toml").map(|e| e.0), Some("tiny.toml"));
        assert_eq!(example("nosuch"), None);
        let of = |p: &str| example_for(Path::new(p)).map(|e| e.0);
        assert_eq!(of("full-factorial.toml"), Some("full-factorial.toml"));
        assert_eq!(
            of("examples/full-factorial.toml"),
            Some("full-factorial.toml")
        );
        assert_eq!(of("../repo/examples/quick"), Some("quick.toml"));
        assert_eq!(of("my-studies/quick.toml"), None);
    }
}
