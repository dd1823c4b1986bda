//! vkshade shades G-buffers (world positions, normals, material IDs) lit by
//! many lights on Vulkan compute, and checks the result against a CPU
//! reference renderer in double precision (the *oracle*). The model is
//! ambient + Lambert diffuse + Phong or Blinn-Phong specular under point,
//! parallel and spot lights, as `docs/model.md` states it exactly.
//!
//! A program does four things with it:
//!
//! * **a scene**: [`Scene::load`] reads and validates a scene file
//!   (`docs/scene-format.md`), [`Scene::parse`] does the same for JSON text,
//!   and [`Scene::validated`] checks a scene built in code by the same rules;
//! * **a G-buffer**: [`GBuffer::for_scene`] loads the one a scene names (an
//!   EXR file or a procedural preset), [`GBuffer::read_exr`] reads one, and
//!   [`GBuffer::from_arrays`] takes arrays a program already has;
//! * **a render**: [`GpuShader::render`] on a Vulkan device opened with
//!   [`Context::new`], or [`render_oracle`] on the CPU, each giving a
//!   [`Rendered`] image in memory;
//! * **the image**: [`Rendered::write_exr`], [`Rendered::write_png`], and
//!   [`compare_images`] under the precision rule that relates the two
//!   renderers.
//!
//! ```
//! use std::path::Path;
//! use vkshade::{Context, ContextOptions, GBuffer, GpuShader, RenderOptions, Scene, Tolerance};
//!
//! # fn main() -> vkshade::Result<()> {
//! let scene = Scene::parse(
//!     r#"{
//!       "camera": { "position": [0, 2.6, 7.8] },
//!       "materials": [ { "diffuse": [0.8, 0.3, 0.2] }, {} ],
//!       "lights": [ { "type": "point", "position": [1, 3, 2], "color": [4, 4, 4],
//!                     "falloff": "inverse_square" } ],
//!       "gbuffer": { "procedural": { "preset": "demo", "width": 160, "height": 90 } }
//!     }"#,
//!     "example.json",
//!     Path::new("."),
//! )?;
//! let gbuffer = GBuffer::for_scene(&scene)?;
//! // VKSHADE_DEVICE and VKSHADE_VALIDATION=1 work here as for the command line.
//! let context = Context::new(&ContextOptions::from_env())?;
//! let mut shader = GpuShader::new(&context)?;
//! let (image, stats) = shader.render(&scene, &gbuffer, &RenderOptions::default())?;
//! let oracle = vkshade::render_oracle(&scene, &gbuffer, false)?;
//! let report = vkshade::compare_images(&image, &oracle, &Tolerance::for_scene(&scene))?;
//! assert!(report.matches, "{report:?}");
//! assert_eq!(stats.light_evaluations, image.covered_pixels() as u64);
//! context.check_validation()?;
//! # Ok(())
//! # }
//! ```
//!
//! Everything here is safe to call with any input: a bad scene, G-buffer
//! or image is an [`Error`] that names the place, never a panic.

#![warn(missing_docs)]
#![warn(unsafe_op_in_unsafe_fn)]
// Without the command line, the parts only it uses are unused; the default
// build (with `cli`) is the one that must have no dead code.
#![cfg_attr(not(feature = "cli"), allow(dead_code, unused_imports))]

mod bench_scenes;
mod cancel;
#[cfg(feature = "cli")]
mod cli;
mod error;
mod exr;
mod gbuffer;
mod gpu;
mod image;
mod inputs;
mod oracle;
mod output;
mod scene;
#[cfg(feature = "cli")]
mod selftest;
pub mod spectral;

/// The vector types scenes are made of (`glam::DVec3`), for programs that
/// do not depend on `glam` themselves.
pub use glam;

/// The benchmark scenes `vkshade bench` and `benches/shading.rs` share:
/// public for that crate-external bench, not part of the library's API.
#[doc(hidden)]
pub use bench_scenes::{BenchCase, BenchKind};
pub use cancel::CancelToken;
pub use error::{Error, Result};
pub use exr::{ExrLimits, MAX_PIXELS};
pub use gbuffer::GBuffer;
pub use gbuffer::{
    BLENDER_DEFAULT_LAYER, BandPixels, ExrBands, ExrLayers as GBufferLayers, GBufferBands,
    Layout as GBufferLayout, PassProgress, WriteOptions as GBufferOutput,
};
pub use gpu::check_scene_file_lights;
pub use gpu::{
    AUTO_CULLING_MIN_LIGHTS, Context, ContextOptions, CullMethod, Culling, DeviceInfo, DeviceType,
    FrameStats, GpuShader, MessageHook, ProgressHook, RenderOptions, RenderProgress, Severity,
    auto_culls_on_device, choose_device, list_devices,
};
pub use image::{
    Aovs, BandLayout, BandSink, CompareReport, ExrBandWriter, ExrImage, ExrOutput, FrameBands,
    HeaderInfo, OutputCompression, PreviewBands, Rendered, SampleType, SpectralImage, Tolerance,
    Tonemap, compare_images,
};
pub use oracle::{render as render_oracle, render_bands as render_oracle_bands};
pub use output::{WrittenFile, remove_stale_temporaries, remove_temporaries, write_atomic};
pub use scene::format::Preset;
pub use scene::{
    Camera, ColorUse, Falloff, GBufferSource, Light, LightKind, Material, Procedural, Scene,
    SpectralMaterial, SpectralScene, SpecularModel,
};

/// The `vkshade` command line, for `src/main.rs`: not part of the library.
#[cfg(feature = "cli")]
#[doc(hidden)]
pub fn cli_main() -> std::process::ExitCode {
    cli::main()
}

/// The README's code, compiled and run as doctests: its `## As a library`
/// program must work as it stands.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
