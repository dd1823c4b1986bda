//! `vkshade render` and the no-argument demo.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result};
use clap::Args;
use serde::Serialize;
use vkshade::gbuffer::GBuffer;
use vkshade::gpu::{Context, GpuShader, RenderOptions};
use vkshade::image::{self, HeaderInfo, Rendered, Tonemap};
use vkshade::scene::Scene;

use super::{Backend, DeviceArgs, EXIT_OK, Exit, Outputs, PreviewArgs};

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// The scene file (SCENE.md).
    pub scene: PathBuf,
    /// The EXR to write.
    #[arg(short, long, value_name = "OUT.exr")]
    pub output: PathBuf,
    /// Where to shade: Vulkan compute, or the f64 CPU oracle.
    #[arg(long, value_enum, default_value_t = Backend::Gpu)]
    pub backend: Backend,
    #[command(flatten)]
    pub preview: PreviewArgs,
    /// Also write ambient.RGB, diffuse.RGB, specular.RGB and lightcount.Y.
    #[arg(long)]
    pub aovs: bool,
    /// Write R, G, B, A as HALF instead of FLOAT.
    #[arg(long)]
    pub half: bool,
    #[command(flatten)]
    pub device: DeviceArgs,
    /// Print a JSON summary on stdout instead of text.
    #[arg(long)]
    pub json: bool,
    /// Shade at most this many rows per dispatch (the default fits the
    /// device's storage-buffer limit).
    #[arg(long, value_name = "ROWS")]
    pub band_rows: Option<u32>,
    /// Apply every light to every pixel instead of culling lights that
    /// have a range per tile (the result is the same; culling is faster).
    #[arg(long)]
    pub no_culling: bool,
    /// Fail if one dispatch takes longer than this.
    #[arg(long, default_value_t = 600.0, value_name = "SECONDS")]
    pub timeout: f64,
}

/// What `--json` prints.
#[derive(Serialize)]
struct Summary {
    output: PathBuf,
    preview: Option<PathBuf>,
    width: u32,
    height: u32,
    lights: usize,
    backend: &'static str,
    device: String,
    device_time_ms: Option<f64>,
    wall_time_ms: f64,
}

/// A finished render.
struct Frame {
    image: Rendered,
    device: String,
    device_time: Option<Duration>,
}

fn shade(
    scene: &Scene,
    g: &GBuffer,
    backend: Backend,
    device: &DeviceArgs,
    options: &RenderOptions,
) -> Result<Frame> {
    match backend {
        Backend::Cpu => Ok(Frame {
            image: vkshade::oracle::render(scene, g, options.aovs),
            device: "CPU oracle (f64)".into(),
            device_time: None,
        }),
        Backend::Gpu => {
            let ctx = Context::new(&device.options())?;
            let mut shader = GpuShader::new(&ctx)?;
            let (image, stats) = shader.render(scene, g, options)?;
            // Teardown can be validated too: check once everything is gone.
            drop(shader);
            ctx.check_validation()?;
            Ok(Frame {
                image,
                device: ctx.device_info().name.clone(),
                device_time: Some(Duration::from_nanos(stats.device_time_ns)),
            })
        }
    }
}

fn write(
    frame: &Frame,
    scene: &Scene,
    output: &Path,
    half: bool,
    preview: &PreviewArgs,
    outputs: &mut Outputs,
) -> Result<()> {
    let info = HeaderInfo {
        device: frame.device.clone(),
        scene: scene.label.clone(),
        max_exponent: scene.max_exponent(),
    };
    image::write_exr(&frame.image, &info, half, output)?;
    outputs.wrote(output);
    if let Some(png) = &preview.preview {
        image::write_preview(&frame.image, preview.exposure, preview.tonemap, png)?;
        outputs.wrote(png);
    }
    Ok(())
}

pub fn run(args: RenderArgs) -> Result<Exit> {
    let started = Instant::now();
    if !(args.timeout > 0.0 && args.timeout.is_finite()) {
        anyhow::bail!(
            "--timeout must be a positive number of seconds, got {}",
            args.timeout
        );
    }
    let scene = Scene::load(&args.scene)?;
    let g = GBuffer::for_scene(&scene)?;
    let options = RenderOptions {
        aovs: args.aovs,
        band_rows: args.band_rows,
        timeout: Duration::from_secs_f64(args.timeout),
        culling: !args.no_culling,
        max_list_entries: None,
    };
    let frame = shade(&scene, &g, args.backend, &args.device, &options)?;
    let mut outputs = Outputs::default();
    write(
        &frame,
        &scene,
        &args.output,
        args.half,
        &args.preview,
        &mut outputs,
    )
    .with_context(|| format!("writing {}", args.output.display()))?;
    outputs.keep();

    let summary = Summary {
        output: args.output.clone(),
        preview: args.preview.preview.clone(),
        width: g.width,
        height: g.height,
        lights: scene.lights.len(),
        backend: match args.backend {
            Backend::Gpu => "gpu",
            Backend::Cpu => "cpu",
        },
        device: frame.device.clone(),
        device_time_ms: frame.device_time.map(|d| d.as_secs_f64() * 1e3),
        wall_time_ms: started.elapsed().as_secs_f64() * 1e3,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print_summary(&summary);
    }
    Ok(Exit(EXIT_OK))
}

fn print_summary(s: &Summary) {
    println!("wrote {}", s.output.display());
    if let Some(p) = &s.preview {
        println!("wrote {}", p.display());
    }
    println!("device: {}", s.device);
    println!("size: {}x{}, lights: {}", s.width, s.height, s.lights);
    match s.device_time_ms {
        Some(d) => println!(
            "time: {d:.1} ms on the device, {:.1} ms in all",
            s.wall_time_ms
        ),
        None => println!("time: {:.1} ms", s.wall_time_ms),
    }
}

/// `vkshade` with no arguments: the built-in demo, on the default device.
pub fn demo() -> Result<Exit> {
    let started = Instant::now();
    let scene = Scene::demo()?;
    let g = GBuffer::for_scene(&scene)?;
    let device = DeviceArgs::default();
    let frame = shade(&scene, &g, Backend::Gpu, &device, &RenderOptions::default())?;
    let (exr, png) = (
        PathBuf::from("vkshade-demo.exr"),
        PathBuf::from("vkshade-demo.png"),
    );
    let preview = PreviewArgs {
        preview: Some(png.clone()),
        exposure: 0.0,
        tonemap: Tonemap::Aces,
    };
    let mut outputs = Outputs::default();
    write(&frame, &scene, &exr, false, &preview, &mut outputs)?;
    outputs.keep();
    let absolute = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    print_summary(&Summary {
        output: absolute(&exr),
        preview: Some(absolute(&png)),
        width: g.width,
        height: g.height,
        lights: scene.lights.len(),
        backend: "gpu",
        device: frame.device,
        device_time_ms: frame.device_time.map(|d| d.as_secs_f64() * 1e3),
        wall_time_ms: started.elapsed().as_secs_f64() * 1e3,
    });
    Ok(Exit(EXIT_OK))
}
