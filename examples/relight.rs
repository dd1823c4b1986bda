//! Relights a G-buffer rendered by Blender with lights placed in code.
//!
//! ```text
//! cargo run --release --example relight [GBUFFER.exr [OUT.exr]]
//! ```
//!
//! It reads the `ViewLayer` passes of `examples/blender/gbuffer.exr` (or
//! the file named), puts a ring of 24 coloured point lights and a dim sky
//! light around it, shades it on the default Vulkan device
//! (`VKSHADE_DEVICE` picks another, `VKSHADE_VALIDATION=1` turns the
//! validation layer on), checks the image against the CPU oracle, and
//! writes `relight.exr` and a tone-mapped `relight.png` beside it.

use std::f64::consts::TAU;
use std::path::PathBuf;
use std::process::ExitCode;

use vkshade::glam::DVec3;
use vkshade::{
    Camera, ColorUse, Context, ContextOptions, ExrOutput, Falloff, GBuffer, GBufferSource,
    GpuShader, HeaderInfo, Light, LightKind, Material, RenderOptions, Scene, SpecularModel,
    Tolerance, Tonemap,
};

fn main() -> ExitCode {
    match relight() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(2),
        Err(e) => {
            eprintln!("relight: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Renders, writes and compares; `Ok(false)` if the GPU and the oracle
/// disagree.
fn relight() -> vkshade::Result<bool> {
    let mut args = std::env::args_os().skip(1).map(PathBuf::from);
    let examples = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples");
    let input = args
        .next()
        .unwrap_or_else(|| examples.join("blender/gbuffer.exr"));
    let output = args.next().unwrap_or_else(|| PathBuf::from("relight.exr"));

    let gbuffer = GBuffer::read_exr(&input, Some("ViewLayer"))?;
    let scene = ring_of_lights(&gbuffer, input.clone()).validated()?;

    let context = Context::new(&ContextOptions::from_env())?;
    let mut shader = GpuShader::new(&context)?;
    let (image, stats) = shader.render(&scene, &gbuffer, &RenderOptions::default())?;
    let oracle = vkshade::render_oracle(&scene, &gbuffer, false)?;
    let report = vkshade::compare_images(&image, &oracle, &Tolerance::for_scene(&scene))?;

    let info = HeaderInfo {
        device: context.device_info().name.clone(),
        scene: "examples/relight.rs".into(),
        max_exponent: scene.max_exponent(),
    };
    image.write_exr(&output, &info, &ExrOutput::default())?;
    image.write_png(&output.with_extension("png"), 0.0, Tonemap::Aces)?;
    context.check_validation()?;

    println!(
        "{}x{} lit by {} lights on {}: {:.1} ms on the device, {} light evaluations",
        image.width,
        image.height,
        scene.lights.len(),
        context.device_info().name,
        stats.device_time_ns as f64 / 1e6,
        stats.light_evaluations
    );
    println!(
        "against the oracle: max error {:.2e}, {} of {} pixels outside the tolerance: {}",
        report.max_abs_error,
        report.failing_pixels,
        report.covered_pixels,
        if report.matches { "match" } else { "DIFFERENT" }
    );
    println!("wrote {}", output.display());
    Ok(report.matches)
}

/// The scene of the Blender example's camera and materials, lit by a ring
/// of lights whose hue goes once around the colour wheel.
fn ring_of_lights(gbuffer: &GBuffer, path: PathBuf) -> Scene {
    let materials = gbuffer.material.iter().copied().max().unwrap_or(0) as usize + 1;
    let ring = 24;
    let mut lights: Vec<Light> = (0..ring)
        .map(|k| {
            let a = TAU * k as f64 / ring as f64;
            Light {
                kind: LightKind::Point {
                    position: DVec3::new(3.5 * a.cos(), 0.35, 3.5 * a.sin()),
                },
                color: hue(a) * 0.25,
                range: Some(2.5),
                falloff: Falloff::InverseSquare,
            }
        })
        .collect();
    lights.push(Light {
        kind: LightKind::Directional {
            direction: DVec3::new(0.3, -1.0, -0.2).normalize(),
        },
        color: DVec3::new(0.08, 0.09, 0.12),
        range: None,
        falloff: Falloff::None,
    });
    Scene {
        camera: Camera::Perspective {
            position: DVec3::new(-6.0, 3.5, 5.5),
        },
        ambient: DVec3::splat(0.01),
        background: DVec3::new(0.01, 0.01, 0.015),
        specular_model: SpecularModel::Blinn,
        materials: (0..materials)
            .map(|m| Material {
                diffuse: DVec3::splat(0.75),
                exponent: 24.0 + 40.0 * m as f64,
                ks: 0.4,
                ..Material::default()
            })
            .collect(),
        lights,
        gbuffer: GBufferSource::Exr {
            path,
            layer: Some("ViewLayer".into()),
            colors: ColorUse::Auto,
        },
        label: "examples/relight.rs".into(),
        spectral: None,
    }
}

/// A saturated colour at hue angle `a` (radians), linear RGB.
fn hue(a: f64) -> DVec3 {
    let channel = |offset: f64| (0.5 + 0.5 * (a - offset).cos()).powi(3);
    DVec3::new(channel(0.0), channel(TAU / 3.0), channel(2.0 * TAU / 3.0))
}
