//! The Vulkan compute path, on raw `ash`.
//!
//! One Vulkan concern a file: `instance` (loader, instance, validation
//! messenger), `adapter` (the physical devices and the choice among them),
//! `context` (logical device, queue, allocator), `buffer`, `pipeline` and
//! `submit` (one kind of Vulkan object each), `bindings` (each pipeline's
//! bindings, declared once). The frame on top of them: `options` (what a
//! caller asks for and the stats it gets back), `types` (the data that
//! crosses to the GPU, its layout checked against the shaders), `pack`
//! (the scene in that layout), `limits` (what a frame needs of the
//! device's limits), `cull` (the tile lists, built on the host), `plan`
//! (what a frame shades, decided once), `frame` (the buffers it shades
//! with), `band` (one band's steps) and `shade` (`GpuShader`, a frame band
//! by band). No `ash` type appears in the public API.

mod adapter;
mod band;
mod bindings;
mod buffer;
mod context;
mod cull;
mod frame;
mod instance;
mod limits;
mod options;
mod pack;
mod pipeline;
mod plan;
mod roofline;
mod shade;
mod shaders;
#[cfg(test)]
mod spirv;
mod submit;
mod types;

pub use adapter::{DeviceInfo, DeviceType, choose_device, list_devices};
pub use context::{Context, ContextOptions, device_abandoned};
pub use instance::{MessageHook, Severity};
pub use limits::check_scene_file_lights;
pub use options::{CullMethod, Culling, FrameStats, ProgressHook, RenderOptions, RenderProgress};
pub use roofline::{Roofline, measure_roofline};
pub use shade::GpuShader;
