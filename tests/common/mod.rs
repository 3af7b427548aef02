//! Helpers shared by the integration tests.
#![allow(dead_code)]

use capfilm::scene::{Resolved, Scene};
use std::path::PathBuf;
use std::process::{Command, Output};

/// A scene from TOML text plus `--set` overrides, resolved.
pub fn resolved(text: &str, sets: &[&str]) -> Resolved {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scene::from_toml_with_sets(text, "test", &sets)
        .and_then(|s| s.resolve())
        .unwrap_or_else(|e| panic!("test scene invalid: {e}"))
}

/// The capfilm binary built by cargo for integration tests.
pub fn capfilm() -> Command {
    Command::new(env!("CARGO_BIN_EXE_capfilm"))
}

/// Run capfilm with arguments.
pub fn run(args: &[&str]) -> Output {
    capfilm().args(args).output().expect("spawn capfilm")
}

/// A fresh temporary directory.
pub fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("tempdir")
}

pub fn path(d: &tempfile::TempDir, name: &str) -> PathBuf {
    d.path().join(name)
}
