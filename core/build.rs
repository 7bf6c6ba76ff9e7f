//! Hashes the engine's and the contact laws' Rust sources into `FEEDTWIN_SOURCE_HASH`
//! (`feedtwin_core::SOURCE_HASH` says what it keys): FNV-1a over every `.rs` file of the
//! directories below, in path order, each as its workspace-relative path, a NUL, its bytes
//! and a NUL.

use std::path::{Path, PathBuf};

/// The source directories, relative to the workspace root.
const DIRS: &[&str] = &[
    "core/src",
    "contact-models/sdk/src",
    "contact-models/hertz-mindlin/src",
    "contact-models/hm-jkr/src",
    "contact-models/linear-spring/src",
    "contact-models/rolling/src",
];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("set by cargo"));
    let root = manifest
        .parent()
        .expect("core sits in the workspace")
        .to_path_buf();
    let mut files = Vec::new();
    for d in DIRS {
        let dir = root.join(d);
        println!("cargo:rerun-if-changed={}", dir.display());
        rust_files(&dir, &mut files);
    }
    let mut named: Vec<(String, PathBuf)> = files
        .into_iter()
        .map(|p| {
            let rel = p.strip_prefix(&root).expect("under the root");
            let name = rel
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect::<Vec<_>>()
                .join("/");
            (name, p)
        })
        .collect();
    named.sort();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut feed = |bytes: &[u8]| {
        for &b in bytes {
            h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
        }
    };
    for (name, path) in &named {
        let bytes = std::fs::read(path).expect("a listed source file is readable");
        feed(name.as_bytes());
        feed(&[0]);
        feed(&bytes);
        feed(&[0]);
    }
    println!("cargo:rustc-env=FEEDTWIN_SOURCE_HASH={h:016x}");
}
