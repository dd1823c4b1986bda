//! vkshade: many-light shading of G-buffers on Vulkan compute, checked
//! against a CPU oracle.
//!
//! The pieces, in the order data flows: [`scene`] reads and validates a
//! scene file; [`gbuffer`] loads or ray-casts its G-buffer; [`gpu`] shades
//! it on a Vulkan device and [`oracle`] shades it on the CPU in f64;
//! [`image`] writes EXR and PNG files and compares two images under the
//! precision rule of SHADING.md.

#![warn(unsafe_op_in_unsafe_fn)]

pub mod batch;
pub mod bench_scenes;
pub mod cancel;
pub mod error;
mod exr;
pub mod gbuffer;
pub mod gpu;
pub mod image;
pub mod oracle;
pub mod output;
pub mod scene;

pub use error::{Error, Result};
pub use exr::{MAX_PIXELS, max_pixels, set_max_pixels};
