//! SPIR-V compiled from `shaders/` by `build.rs`.

/// `shaders/shade.comp`: one band of the frame.
pub const SHADE: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/shade.spv"));

/// `shaders/roofline_fma.comp`: FMA throughput.
pub const ROOFLINE_FMA: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/roofline_fma.spv"));

/// `shaders/roofline_bandwidth.comp`: memory bandwidth.
pub const ROOFLINE_BANDWIDTH: &[u8] =
    include_bytes!(concat!(env!("OUT_DIR"), "/roofline_bandwidth.spv"));

/// `shaders/cull.comp`: one band's tile lists, on the device.
pub const CULL: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/cull.spv"));
