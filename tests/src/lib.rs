//! Cross-crate tests of feedtwin; the tests live in tests/. This library holds what several
//! of them share.

use std::path::PathBuf;

/// The shared library of the crate `name` (underscored) next to the running test binary: the
/// plugins are dev-dependencies of this crate, so cargo builds their cdylibs into
/// `target/<profile>/deps` (`docs/STACK.md`, pitfall 5).
pub fn plugin_library(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test binary path");
    let dir = exe.parent().expect("deps directory");
    let p = dir.join(format!(
        "{}{name}{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    ));
    assert!(p.is_file(), "{} was not built", p.display());
    p
}
