//! SPIR-V compiled from `shaders/` by `build.rs`.

/// `shaders/shade.comp`: every light applied to every pixel of one band.
pub const SHADE: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/shade.spv"));

/// `shaders/cull.comp`: builds each tile's light list.
pub const CULL: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/cull.spv"));
