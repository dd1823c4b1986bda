//! From the scene model to the GPU's layout, in one place: the lights'
//! records and runs (`lights`), a frame's materials, a band's pixels and
//! per-pixel colours, and the push constants (`frame`), and a spectral
//! frame's spectra and constants (`spectral`). Each fills the `#[repr(C)]`
//! types of `types.rs`, whose layout the shader shares; nothing here
//! touches Vulkan.

pub mod frame;
pub mod lights;
pub mod spectral;
