//! The binary under test, run from the repository's root (so that the shipped relative paths,
//! `arenas/...` and `robots/...`, resolve), shared by the command-line tests
//! (`crate::support::cli`).
#![allow(dead_code)] // each module uses its own subset

use std::process::{Command, Output};

/// `cpt-arena`, with the repository's root as its working directory.
pub fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_cpt-arena"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

/// Runs `cpt-arena ARGS` to the end.
pub fn run(args: &[&str]) -> Output {
    bin().args(args).output().unwrap()
}

/// A finished command's stderr, as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}
