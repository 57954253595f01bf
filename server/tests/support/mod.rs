//! Helpers shared by the CLI tests (each test file includes this module
//! with `mod support;`).

use std::path::PathBuf;
use std::process::Command;

/// The `hydrotune` binary cargo built for these tests.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hydrotune"))
}

/// A scenario file in the repository's `examples/`.
pub fn example(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../examples")
        .join(name)
}
