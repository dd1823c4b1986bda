//! Replays the fuzz targets' committed seed corpora (`fuzz/corpus/`)
//! through the same target bodies (`fuzz/targets.rs`) on every
//! `cargo test`, so a corpus entry that once crashed stays fixed.
//! Inputs that a fuzzing run found and that are worth keeping go into
//! the same folders.

#[path = "../fuzz/targets.rs"]
mod targets;

use std::path::Path;

use targets::Outcome;

/// Runs `target` on every file of `fuzz/corpus/NAME`, asserting that none
/// panics; returns how many were accepted and rejected.
fn replay(name: &str, target: fn(&[u8]) -> Outcome) -> (usize, usize) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/corpus")
        .join(name);
    let mut entries: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    let (mut accepted, mut rejected) = (0, 0);
    for path in &entries {
        let bytes = std::fs::read(path).unwrap();
        match std::panic::catch_unwind(|| target(&bytes)) {
            Ok(Outcome::Accepted) => accepted += 1,
            Ok(Outcome::Rejected) => rejected += 1,
            Ok(Outcome::Skipped) => {}
            Err(_) => panic!("{} panicked", path.display()),
        }
    }
    (accepted, rejected)
}

#[test]
fn the_scene_corpus_replays_without_a_panic() {
    let (accepted, rejected) = replay("scene", targets::scene);
    // The seeds cover both paths: valid scenes reach validation and the
    // ray caster, broken ones the parser's errors.
    assert!(accepted >= 4, "{accepted} valid seed scenes");
    assert!(rejected >= 2, "{rejected} invalid seed scenes");
}

#[test]
fn the_gbuffer_corpus_replays_without_a_panic() {
    let (accepted, rejected) = replay("gbuffer", targets::gbuffer);
    assert!(accepted >= 4, "{accepted} readable seed G-buffers");
    assert!(rejected >= 1, "{rejected} unreadable seed G-buffers");
}
