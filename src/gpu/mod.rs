//! The Vulkan compute path, on raw `ash`.
//!
//! One Vulkan concern a file: `instance` (loader, instance, validation
//! messenger), `adapter` (the physical devices and the choice among them),
//! `context` (logical device, queue, allocator), `buffer`, `pipeline` and
//! `submit` (one kind of Vulkan object each), `bindings` (each pipeline's
//! bindings, declared once). `types` defines the data that crosses to the
//! GPU and packs it; `cull` builds the tile lists on the host; `plan`
//! decides what a frame shades, `frame` holds the buffers it shades with,
//! and `shade` shades it band by band. No `ash` type appears in the public
//! API.

mod adapter;
mod bindings;
mod buffer;
mod context;
mod cull;
mod frame;
mod instance;
mod pipeline;
mod plan;
mod roofline;
mod shade;
mod shaders;
#[cfg(test)]
mod spirv;
mod submit;
mod types;

pub use adapter::{DeviceInfo, choose_device, list_devices};
pub use buffer::human_bytes;
pub use context::{Context, ContextOptions, device_abandoned};
pub use instance::{MessageHook, Severity};
pub use plan::AUTO_CULLING_MIN_LIGHTS;
pub use roofline::{Roofline, measure as measure_roofline};
pub use shade::{
    Culling, FrameStats, GpuShader, ProgressHook, RenderOptions, RenderProgress, check_light_count,
};
