//! The bodies of the fuzz targets, shared with `tests/fuzz_corpus.rs`,
//! which replays the committed corpora through them on every
//! `cargo test`: the same entry points the commands use
//! (`Scene::parse`, `ExrBands::from_bytes`
//! and `GBuffer::check`), with only the limits a fuzzer needs to stay
//! fast (few generated lights, small images).

use std::path::Path;

use vkshade::{GBuffer, GBufferSource, Scene};

/// What a target made of its input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Accepted all the way.
    Accepted,
    /// Refused with an error (the expected fate of most inputs).
    Rejected,
    /// Past a fuzzing limit, not tried.
    Skipped,
}

/// Generated lights a scene may ask for before it is skipped: millions
/// are legal but take seconds (a slow input, not a finding).
const MAX_LIGHTS: u64 = 100_000;

/// Procedural G-buffers up to this many pixels are ray-cast too.
const MAX_PROCEDURAL_PIXELS: u64 = 64 * 64;

/// Scene text: parse, validate, and for a small procedural G-buffer,
/// ray-cast and check it.
pub fn scene(data: &[u8]) -> Outcome {
    let Ok(text) = std::str::from_utf8(data) else {
        return Outcome::Rejected;
    };
    // The lights its sets would generate, read before validation does.
    let Ok(json) = serde_json::from_str::<serde_json::Value>(text) else {
        return Outcome::Rejected;
    };
    let lights = json["light_sets"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|s| s["count"].as_u64())
        .fold(0u64, u64::saturating_add);
    if lights > MAX_LIGHTS {
        return Outcome::Skipped;
    }
    let Ok(scene) = Scene::parse(text, "fuzz.json", Path::new(".")) else {
        return Outcome::Rejected;
    };
    if let GBufferSource::Procedural(p) = &scene.gbuffer {
        if p.width as u64 * p.height as u64 <= MAX_PROCEDURAL_PIXELS
            && GBuffer::for_scene(&scene).is_err()
        {
            return Outcome::Rejected;
        }
    }
    Outcome::Accepted
}

/// The largest G-buffer the fuzzer reads, so that a header claiming a
/// big (but legal) image fails fast instead of allocating gigabytes.
const MAX_FUZZ_PIXELS: u64 = 1 << 20;

/// EXR bytes: read as a G-buffer, then checked against four materials.
pub fn gbuffer(data: &[u8]) -> Outcome {
    let limits = vkshade::ExrLimits::with_max_pixels(MAX_FUZZ_PIXELS);
    let read = vkshade::ExrBands::from_bytes(data.to_vec(), "fuzz.exr", None, &limits)
        .and_then(|file| file.read_all());
    match read {
        Ok(g) => match g.check("fuzz.exr", 4) {
            Ok(()) => Outcome::Accepted,
            Err(_) => Outcome::Rejected,
        },
        Err(_) => Outcome::Rejected,
    }
}
