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
//! Bad input (a scene, G-buffer, image or option) is an [`Error`] that
//! names the place, never a panic; the fuzz targets and
//! `tests/bad_inputs.rs` hold the library to that.
//!
//! The `vkshade` command line (the `vkshade-cli` package in
//! `crates/cli`) is a client of this API alone.

#![warn(missing_docs)]
#![warn(unsafe_op_in_unsafe_fn)]

mod cancel;
mod error;
mod exr;
mod gbuffer;
mod gpu;
mod image;
mod inputs;
mod interface;
mod oracle;
mod output;
mod scene;
pub mod selftest;
pub mod spectral;

/// The vector types scenes are made of (`glam::DVec3`), for programs that
/// do not depend on `glam` themselves.
pub use glam;

pub use cancel::CancelToken;
pub use error::{Error, Result, human_bytes, signal_name};
pub use exr::{ExrLimits, MAX_PIXELS};
pub use gbuffer::{
    BLENDER_DEFAULT_LAYER, BandPixels, ExrBands, ExrLayers, GBuffer, GBufferBandWriter,
    GBufferBands, GBufferLayout, GBufferOutput, PassProgress, ProceduralBands,
};
pub use gpu::{
    Context, ContextOptions, CullMethod, Culling, DeviceInfo, DeviceType, FrameStats, GpuShader,
    MessageHook, ProgressHook, RenderOptions, RenderProgress, Roofline, Severity,
    check_scene_file_lights, choose_device, device_abandoned, list_devices, measure_roofline,
};
pub use image::{
    Aovs, BandLayout, BandSink, CompareReport, Comparison, ExrBandWriter, ExrImage, ExrOutput,
    FrameBands, HeaderInfo, Incomparable, OutputCompression, PreviewBands, Rendered, SampleType,
    SpectralImage, Tolerance, Tonemap, compare_exr, compare_images, difference, pixel_errors,
};
pub use oracle::{render_oracle, render_oracle_bands};
pub use output::{WrittenFile, remove_stale_temporaries, remove_temporaries, write_atomic};
pub use scene::format::Preset;
pub use scene::parse_json;
pub use scene::{
    Camera, ColorUse, DiffuseModel, Falloff, Fresnel, GBufferSource, Light, LightKind, Material,
    Principled, Procedural, Scene, SpectralMaterial, SpectralScene, SpecularModel,
};

/// What this build of vkshade is: its release, the git commit it was
/// built from (`unknown` outside a checkout) and which glslang compiled
/// its shaders (the system's static libraries, or a build from source).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct BuildInfo {
    /// The crate's version.
    pub version: &'static str,
    /// `git rev-parse --short=12 HEAD` at build time.
    pub commit: &'static str,
    /// The shader compiler build.rs linked, in words.
    pub glslang: &'static str,
}

/// This build ([`BuildInfo`]).
pub const BUILD: BuildInfo = BuildInfo {
    version: env!("CARGO_PKG_VERSION"),
    commit: env!("VKSHADE_GIT_COMMIT"),
    glslang: env!("VKSHADE_GLSLANG"),
};

/// The README's code, compiled and run as doctests: its `## As a library`
/// program must work as it stands.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
