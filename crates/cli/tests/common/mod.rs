//! Helpers of the command line's tests: those of the library's tests
//! (`tests/common`, shared), and what runs the binary.
#![allow(dead_code)] // each test binary uses a different subset

#[path = "../../../../tests/common/mod.rs"]
mod shared;
#[allow(unused_imports)] // some test binaries use none of them
pub use shared::*;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository's root, where the examples, docs and scripts are.
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Runs the `vkshade` binary in `dir`, with validation on.
pub fn vkshade(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vkshade"))
        .args(args)
        .current_dir(dir)
        .env("VKSHADE_VALIDATION", "1")
        .output()
        .expect("run vkshade")
}

/// Runs `vkshade` in `dir` with a command line written as one string,
/// split at spaces (use [`vkshade`] for arguments with spaces).
pub fn run(dir: &Path, line: &str) -> Output {
    vkshade(dir, &line.split_whitespace().collect::<Vec<_>>())
}

/// Writes `json` as `dir/name` and returns its path.
pub fn write_scene(dir: &Path, name: &str, json: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, json).unwrap();
    path
}
