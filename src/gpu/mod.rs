//! The Vulkan compute path, on raw `ash`.
//!
//! `context` opens the instance, device and allocator; `buffer`, `pipeline`
//! and `submit` each own one kind of Vulkan object; `types` defines the
//! data that crosses to the GPU; `shade` puts them together to shade a
//! frame. No `ash` type appears in the public API.

mod buffer;
mod context;
mod cull;
mod pipeline;
mod roofline;
mod shade;
mod shaders;
mod submit;
pub mod types;

pub use buffer::human_bytes;
pub use context::{
    Context, ContextOptions, DeviceInfo, choose_device, device_abandoned, list_devices,
    validation_from_env,
};
pub use cull::{LightGrid, TileLists, bounding_sphere};
pub use roofline::{Roofline, measure as measure_roofline};
pub use shade::{
    AUTO_CULLING_MIN_LIGHTS, BAND_BYTES_CAP, Culling, FrameStats, GpuShader, RenderOptions,
    check_light_count,
};
