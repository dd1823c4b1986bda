//! `vkshade render` and the no-argument demo.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::gbuffer::GBuffer;
use crate::gpu::{Context, GpuShader, RenderOptions};
use crate::image::{self, CompareReport, HeaderInfo, Rendered, Tonemap, heatmap};
use crate::scene::Scene;
use anyhow::{Context as _, Result};
use clap::{Args, ValueEnum};
use serde::Serialize;

use super::compare::{ToleranceArgs, Verdict, judge, print_report};
use super::{
    Backend, DeviceArgs, EXIT_DIFFERENT, EXIT_OK, EXIT_USAGE, Exit, ExrArgs, Outputs, PreviewArgs,
    ShadeArgs,
};

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// The scene file (docs/scene-format.md).
    pub scene: PathBuf,
    /// The EXR to write.
    #[arg(short, long, value_name = "OUT.exr")]
    pub output: PathBuf,
    /// Where to shade: Vulkan compute, or the f64 CPU oracle.
    #[arg(long, value_enum, default_value_t = Backend::Gpu)]
    pub backend: Backend,
    #[command(flatten)]
    pub preview: PreviewArgs,
    /// Make the --preview PNG a heat map of this AOV, with a colour scale,
    /// instead of the tone-mapped colour (the AOV is computed for it even
    /// without --aovs).
    #[arg(long, value_enum, value_name = "AOV", requires = "preview")]
    pub preview_aov: Option<PreviewAov>,
    /// Also write ambient.RGB, diffuse.RGB, specular.RGB, lightcount.Y and
    /// luminance.Y.
    #[arg(long)]
    pub aovs: bool,
    #[command(flatten)]
    pub exr: ExrArgs,
    #[command(flatten)]
    pub device: DeviceArgs,
    /// Print a JSON summary on stdout instead of text.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub shade: ShadeArgs,
    /// After writing, compare the output with this reference exactly as
    /// `vkshade compare OUT REF` does: the report goes to stderr, and the
    /// exit code is compare's (2: different, 3: sizes or channels differ).
    /// The output is kept either way, for a CI job to keep as an artifact.
    #[arg(long, value_name = "REF.exr")]
    pub check: Option<PathBuf>,
    /// Tolerances of --check.
    #[command(flatten)]
    pub tolerance: ToleranceArgs,
}

/// The AOVs `--preview-aov` can show.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PreviewAov {
    /// Lights per pixel (docs/model.md's `lightcount`), linear from 0 to the
    /// largest count; empty pixels black.
    Lightcount,
    /// The diffuse colour each pixel is shaded with: the G-buffer's own
    /// (albedo, Blender's DiffCol) or its material's, as sRGB; empty pixels
    /// black.
    Albedo,
    /// The Rec. 709 luminance of the shaded colour, linear from 0 to the
    /// largest; empty pixels black.
    Luminance,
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
    /// Where the wall time went.
    phases_ms: Phases,
    /// The GPU frame's counts and choices (culling, evaluations).
    #[serde(skip_serializing_if = "Option::is_none")]
    stats: Option<crate::gpu::FrameStats>,
    #[serde(skip_serializing_if = "Option::is_none")]
    check: Option<CheckSummary>,
}

/// Wall time of each step of a render, in milliseconds.
#[derive(Serialize, Default, Clone, Copy)]
struct Phases {
    /// Reading the scene and generating its light sets.
    scene: f64,
    /// Reading or ray-casting the G-buffer.
    gbuffer: f64,
    /// Opening the device and making the pipeline, at the same time as
    /// the G-buffer is read (the two overlap in the wall time).
    setup: f64,
    /// Shading, with everything on the host it takes (packing, culling,
    /// reading back).
    shade: f64,
    /// Writing the EXR and the preview.
    write: f64,
}

fn ms_since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// What `--check` found, in `--json`'s summary.
#[derive(Serialize)]
struct CheckSummary {
    reference: PathBuf,
    /// `match`, `different` or `incomparable`.
    result: &'static str,
    /// Why the images could not be compared.
    #[serde(skip_serializing_if = "Option::is_none")]
    message: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    report: Option<CompareReport>,
}

/// A finished render.
struct Frame {
    image: Rendered,
    device: String,
    device_time: Option<Duration>,
    stats: Option<crate::gpu::FrameStats>,
    /// Wall time shading.
    shade_ms: f64,
}

/// The device, opened on another thread while the scene loads.
struct Opening {
    thread: Option<std::thread::JoinHandle<crate::Result<Arc<Context>>>>,
    ctx: Option<Arc<Context>>,
}

impl Opening {
    fn start(device: &DeviceArgs) -> Opening {
        let options = device.options();
        Opening {
            thread: Some(std::thread::spawn(move || Context::new(&options))),
            ctx: None,
        }
    }

    /// The opened device; waits for it.
    fn get(&mut self) -> crate::Result<Arc<Context>> {
        self.wait()?;
        Ok(self.ctx.clone().expect("opened by wait"))
    }

    fn wait(&mut self) -> crate::Result<()> {
        if let Some(t) = self.thread.take() {
            let ctx = t.join().unwrap_or_else(|p| std::panic::resume_unwind(p))?;
            self.ctx = Some(ctx);
        }
        Ok(())
    }
}

impl Drop for Opening {
    fn drop(&mut self) {
        // A command that fails before it needs the device still waits for
        // it: the process must not exit while the driver is being loaded
        // on another thread.
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The renderer, ready to shade a frame of its scene: the CPU oracle, or
/// a device with its shading pipeline compiled.
enum Renderer {
    Cpu,
    Gpu {
        ctx: Arc<Context>,
        shader: Box<GpuShader>,
        /// Wall time opening the device and compiling the pipeline.
        setup_ms: f64,
    },
}

/// Opens the device (or takes the one `opening` opens) and compiles the
/// pipeline `scene` needs: a GPU frame's setup, whole or band by band.
fn open_gpu(
    scene: &Scene,
    device: &DeviceArgs,
    options: &RenderOptions,
    opening: Option<Opening>,
) -> crate::Result<(Arc<Context>, GpuShader)> {
    let ctx = match opening {
        Some(mut o) => o.get()?,
        None => Context::new(&device.options())?,
    };
    let mut shader = GpuShader::new(&ctx)?;
    shader.prepare(scene, options)?;
    Ok((ctx, shader))
}

impl Renderer {
    /// Opens the device (or takes the one `opening` opens) and compiles
    /// the pipeline `scene` needs.
    fn new(
        scene: &Scene,
        backend: Backend,
        device: &DeviceArgs,
        options: &RenderOptions,
        opening: Option<Opening>,
    ) -> crate::Result<Renderer> {
        if backend == Backend::Cpu {
            return Ok(Renderer::Cpu);
        }
        let started = Instant::now();
        let (ctx, shader) = open_gpu(scene, device, options, opening)?;
        Ok(Renderer::Gpu {
            ctx,
            shader: Box::new(shader),
            setup_ms: ms_since(started),
        })
    }

    fn setup_ms(&self) -> f64 {
        match self {
            Renderer::Cpu => 0.0,
            Renderer::Gpu { setup_ms, .. } => *setup_ms,
        }
    }

    fn shade(self, scene: &Scene, g: &GBuffer, options: &RenderOptions) -> crate::Result<Frame> {
        let started = Instant::now();
        match self {
            Renderer::Cpu => {
                let image = crate::oracle::render(scene, g, options.aovs)?;
                Ok(Frame {
                    image,
                    device: "CPU oracle (f64)".into(),
                    device_time: None,
                    stats: None,
                    shade_ms: ms_since(started),
                })
            }
            Renderer::Gpu {
                ctx, mut shader, ..
            } => {
                let (image, stats) = shader.render(scene, g, options)?;
                let shade_ms = ms_since(started);
                // Teardown can be validated too: check once everything is
                // gone.
                drop(shader);
                ctx.check_validation()?;
                Ok(Frame {
                    image,
                    device: ctx.device_info().name.clone(),
                    device_time: Some(Duration::from_nanos(stats.device_time_ns)),
                    stats: Some(stats),
                    shade_ms,
                })
            }
        }
    }
}

/// Reads (or ray-casts) `scene`'s G-buffer on a thread of its own while
/// the device opens and the pipeline compiles: the serial steps of
/// setting up overlap the read. (Reading the EXR while the light sets are
/// generated was measured too: both use every core, and the two together
/// took longer than one after the other.) Each phase's own wall time goes
/// to `phases`. A bad G-buffer is reported before a device that failed
/// (that one as rendering the scene at `path`).
fn gbuffer_and_set_up(
    (path, scene): (&Path, &Scene),
    backend: Backend,
    device: &DeviceArgs,
    options: &RenderOptions,
    opening: Option<Opening>,
    phases: &mut Phases,
) -> Result<(GBuffer, Renderer)> {
    let (g, renderer) = std::thread::scope(|scope| {
        let reading = scope.spawn(|| {
            let started = Instant::now();
            GBuffer::for_scene(scene).map(|g| (g, ms_since(started)))
        });
        let renderer = Renderer::new(scene, backend, device, options, opening);
        let g = reading
            .join()
            .unwrap_or_else(|p| std::panic::resume_unwind(p));
        (g, renderer)
    });
    let (g, gbuffer_ms) = g?;
    phases.gbuffer = gbuffer_ms;
    let renderer = renderer.with_context(|| format!("rendering {}", path.display()))?;
    phases.setup = renderer.setup_ms();
    Ok((g, renderer))
}

/// Counts the lights a scene file asks for (explicit and generated) and,
/// past what every device holds, waits for the device and checks them and
/// their spectra against its limits, before any light set is generated.
fn check_light_count_early(scene: &Path, opening: &mut Opening) -> Result<()> {
    crate::gpu::check_scene_file_lights(scene, || {
        opening.get().map(|ctx| ctx.device_info().clone())
    })?;
    Ok(())
}

/// The diffuse colour each covered pixel is shaded with, as an sRGB PNG
/// (clamped to 1, not tone-mapped: it is a reflectance).
fn albedo_preview(scene: &Scene, g: &GBuffer, png: &Path) -> crate::Result<()> {
    let bytes: Vec<u8> = (0..g.pixel_count())
        .flat_map(|i| {
            let rgb = if g.is_empty_pixel(i) {
                [0.0; 3]
            } else {
                match &g.albedo {
                    Some(a) => a[i],
                    None => scene.materials[g.material[i] as usize]
                        .diffuse
                        .as_vec3()
                        .to_array(),
                }
            };
            rgb.map(|v| (image::srgb_encode(v.clamp(0.0, 1.0)) * 255.0 + 0.5) as u8)
        })
        .collect();
    let buffer = ::image::RgbImage::from_raw(g.width, g.height, bytes)
        .ok_or_else(|| crate::Error::Internal("an albedo preview of the wrong size".into()))?;
    image::write_rgb_png(png, &buffer)
}

/// How a frame is written.
struct WriteArgs<'a> {
    output: &'a Path,
    exr: crate::image::ExrOutput,
    /// Whether the EXR gets the AOV channels (they may have been computed
    /// only for the preview).
    aov_channels: bool,
    preview: &'a PreviewArgs,
    preview_aov: Option<PreviewAov>,
    /// The G-buffer and its scene, for the albedo preview.
    gbuffer: &'a GBuffer,
}

fn write(frame: &mut Frame, scene: &Scene, to: &WriteArgs, outputs: &mut Outputs) -> Result<()> {
    let info = HeaderInfo {
        device: frame.device.clone(),
        scene: scene.label.clone(),
        max_exponent: scene.max_exponent(),
    };
    let preview_only = if to.aov_channels {
        None
    } else {
        frame.image.aovs.take()
    };
    let img = &frame.image;
    let preview = |png: &Path| -> crate::Result<()> {
        match to.preview_aov {
            None => image::write_preview(img, to.preview.exposure, to.preview.tonemap, png),
            Some(PreviewAov::Lightcount) => {
                let aovs =
                    img.aovs.as_ref().or(preview_only.as_ref()).ok_or_else(|| {
                        crate::Error::Internal("the AOVs were not computed".into())
                    })?;
                heatmap::lightcount(img.width, img.height, &aovs.lightcount, |i| {
                    img.rgba[i][3] > 0.0
                })
                .write_png(png)
            }
            Some(PreviewAov::Luminance) => heatmap::linear(
                img.width,
                img.height,
                &img.luminance(),
                |i| img.rgba[i][3] > 0.0,
                "luminance (rec. 709)",
            )
            .write_png(png),
            Some(PreviewAov::Albedo) => albedo_preview(scene, to.gbuffer, png),
        }
    };
    // The EXR and the preview are encoded at the same time: both are
    // compression, and one alone leaves a core idle part of the time.
    let (exr, png) = std::thread::scope(|scope| {
        let png = to
            .preview
            .preview
            .as_deref()
            .map(|path| scope.spawn(move || preview(path)));
        let exr = image::write_exr_with(img, &info, &to.exr, to.output);
        let png = png.map(|t| t.join().unwrap_or_else(|p| std::panic::resume_unwind(p)));
        (exr, png)
    });
    // Whatever was written is recorded before an error returns, so that
    // a failed render removes it.
    if exr.is_ok() {
        outputs.wrote(to.output);
    }
    if let (Some(Ok(())), Some(path)) = (&png, &to.preview.preview) {
        outputs.wrote(path);
    }
    exr?;
    png.transpose()?;
    Ok(())
}

/// Progress on stderr for a frame that takes longer than a second: a bar
/// with the bands and light windows done, the time elapsed and an
/// estimate of what is left on a terminal, a line at most once a second
/// otherwise.
fn progress_display() -> crate::gpu::ProgressHook {
    use std::io::IsTerminal;
    const STEPS: u64 = 1000;
    let started = Instant::now();
    let terminal = std::io::stderr().is_terminal();
    let state: std::sync::Mutex<(Option<indicatif::ProgressBar>, Option<Instant>)> =
        std::sync::Mutex::new((None, None));
    Arc::new(move |p: &crate::gpu::RenderProgress| {
        let elapsed = started.elapsed();
        let Ok(mut state) = state.lock() else {
            return;
        };
        let (bar, last_line) = &mut *state;
        if elapsed < Duration::from_secs(1) && bar.is_none() && last_line.is_none() {
            return; // a short frame shows nothing
        }
        let windows = if p.windows > 1 {
            format!(", light window {} of {}", p.window, p.windows)
        } else {
            String::new()
        };
        let reading = p.bands == 0;
        let read = format!(
            "first pass over the G-buffer, {:.0}% read",
            p.first_pass.unwrap_or(0.0) * 100.0
        );
        if terminal {
            let bar = bar.get_or_insert_with(|| {
                let bar = indicatif::ProgressBar::new(STEPS);
                if let Ok(style) = indicatif::ProgressStyle::with_template(
                    "{bar:40} {msg}  {elapsed} elapsed  ETA {eta}",
                ) {
                    bar.set_style(style);
                }
                bar
            });
            bar.set_message(if reading {
                read
            } else {
                format!("band {} of {}{windows}", p.band, p.bands)
            });
            bar.set_position((p.fraction() * STEPS as f64).round() as u64);
            if p.is_done() {
                bar.finish_and_clear();
            }
        } else if p.is_done() || last_line.is_none_or(|t| t.elapsed() >= Duration::from_secs(1)) {
            let fraction = p.fraction().max(1e-6);
            let left = elapsed.as_secs_f64() * (1.0 - fraction) / fraction;
            let what = if reading {
                read
            } else {
                format!("band {} of {}{windows} shaded", p.band, p.bands)
            };
            eprintln!(
                "vkshade: {what}, {:.1} s elapsed, about {left:.1} s left",
                elapsed.as_secs_f64()
            );
            *last_line = Some(Instant::now());
        }
    })
}

pub fn run(args: RenderArgs) -> Result<Exit> {
    let started = Instant::now();
    let mut options = args.shade.options(args.aovs || args.preview_aov.is_some());
    if !args.json {
        options.progress = Some(progress_display());
    }
    let given = &args.tolerance;
    if args.check.is_none()
        && (given.rtol.is_some() || given.atol.is_some() || given.fail_percent.is_some())
    {
        eprintln!("vkshade: --rtol, --atol and --fail-percent go with --check REF.exr");
        return Ok(Exit(EXIT_USAGE));
    }
    // The reference is read first, so that a missing one fails before any
    // work and leaves nothing behind.
    let reference = match &args.check {
        Some(path) => Some(image::ExrImage::read(path, &super::exr_limits())?),
        None => None,
    };
    // The device opens meanwhile; a scene with millions of lights is
    // checked against its limits before they are generated (seconds and
    // gigabytes at 16M).
    let mut opening = (args.backend == Backend::Gpu).then(|| Opening::start(&args.device));
    if let Some(o) = opening.as_mut() {
        check_light_count_early(&args.scene, o)?;
    }
    let mut phases = Phases::default();
    let t = Instant::now();
    let scene = Scene::load(&args.scene)?;
    phases.scene = ms_since(t);
    super::note_view_layer(&scene);
    if streams(&args) {
        return run_streamed(args, scene, options, opening, phases, started, reference);
    }
    let (g, renderer) = gbuffer_and_set_up(
        (&args.scene, &scene),
        args.backend,
        &args.device,
        &options,
        opening,
        &mut phases,
    )?;
    let mut frame = renderer
        .shade(&scene, &g, &options)
        .with_context(|| format!("rendering {}", args.scene.display()))?;
    phases.shade = frame.shade_ms;
    let mut outputs = Outputs::default();
    let to = WriteArgs {
        output: &args.output,
        exr: args.exr.output(),
        aov_channels: args.aovs,
        preview: &args.preview,
        preview_aov: args.preview_aov,
        gbuffer: &g,
    };
    let t = Instant::now();
    write(&mut frame, &scene, &to, &mut outputs)
        .with_context(|| format!("writing {}", args.output.display()))?;
    phases.write = ms_since(t);
    let done = Done {
        width: g.width,
        height: g.height,
        device: frame.device.clone(),
        device_time: frame.device_time,
        stats: frame.stats,
        phases,
    };
    finish(args, &scene, done, started, reference, outputs)
}

/// What a render did, for its summary.
struct Done {
    width: u32,
    height: u32,
    device: String,
    device_time: Option<Duration>,
    stats: Option<crate::gpu::FrameStats>,
    phases: Phases,
}

/// Whether a render goes band by band to its EXR (docs/batch.md): a GPU
/// render with at most the colour preview, from its G-buffer file read a
/// band at a time or from a procedural G-buffer in memory. The oracle and
/// the AOV previews take the whole frame.
fn streams(args: &RenderArgs) -> bool {
    args.backend == Backend::Gpu && args.preview_aov.is_none()
}

/// Where a streamed render's bands go: the EXR, and the preview's colour;
/// the time spent handing them over is the write phase's.
struct Sinks {
    exr: crate::image::ExrBandWriter,
    preview: Option<crate::image::PreviewBands>,
    time: Duration,
}

impl crate::image::BandSink for Sinks {
    fn band(&mut self, y0: u32, band: &Rendered) -> crate::Result<()> {
        let t = Instant::now();
        self.exr.band(y0, band)?;
        self.preview.band(y0, band)?;
        self.time += t.elapsed();
        Ok(())
    }
}

/// `render` band by band: the G-buffer read from its file a band at a
/// time, each band shaded and written as it comes.
fn run_streamed(
    args: RenderArgs,
    scene: Scene,
    options: RenderOptions,
    opening: Option<Opening>,
    mut phases: Phases,
    started: Instant,
    reference: Option<image::ExrImage>,
) -> Result<Exit> {
    let t = Instant::now();
    let mut source = GBuffer::bands_for_scene(&scene, &super::exr_limits())?;
    let headers_ms = ms_since(t);
    let (width, height) = source.size();
    let t = Instant::now();
    let (ctx, mut shader) = open_gpu(&scene, &args.device, &options, opening)?;
    phases.setup = ms_since(t);
    let info = HeaderInfo {
        device: ctx.device_info().name.clone(),
        scene: scene.label.clone(),
        max_exponent: scene.max_exponent(),
    };
    let layout = crate::image::BandLayout {
        aovs: options.aovs,
        spectrum: scene.spectral.as_ref().map(|s| s.bands.centres()),
    };
    let mut outputs = Outputs::default();
    let t = Instant::now();
    let exr = crate::image::ExrBandWriter::create(
        &args.output,
        &info,
        &args.exr.output(),
        (width, height),
        &layout,
    )?;
    let preview = args.preview.preview.as_ref().map(|_| {
        crate::image::PreviewBands::new(
            (width, height),
            args.preview.exposure,
            args.preview.tonemap,
        )
    });
    let mut sinks = Sinks {
        exr,
        preview,
        time: t.elapsed(),
    };
    let t = Instant::now();
    let stats = shader
        .render_bands(&scene, source.as_mut(), &mut sinks, &options)
        .with_context(|| format!("rendering {}", args.scene.display()))?;
    let loop_ms = ms_since(t);
    drop(shader);
    ctx.check_validation()?;
    let t = Instant::now();
    let Sinks {
        exr,
        preview,
        time: handed,
    } = sinks;
    exr.finish()
        .with_context(|| format!("writing {}", args.output.display()))?;
    outputs.wrote(&args.output);
    if let (Some(p), Some(path)) = (preview, &args.preview.preview) {
        p.write(path)
            .with_context(|| format!("writing {}", path.display()))?;
        outputs.wrote(path);
    }
    let read_ms = source.read_time().as_secs_f64() * 1e3;
    let handed_ms = handed.as_secs_f64() * 1e3;
    phases.gbuffer = headers_ms + read_ms;
    phases.write = handed_ms + ms_since(t);
    phases.shade = (loop_ms - read_ms - handed_ms).max(0.0);
    let done = Done {
        width,
        height,
        device: info.device.clone(),
        device_time: Some(Duration::from_nanos(stats.device_time_ns)),
        stats: Some(stats),
        phases,
    };
    finish(args, &scene, done, started, reference, outputs)
}

/// The `--check` comparison, if asked for, and the summary.
fn finish(
    args: RenderArgs,
    scene: &Scene,
    done: Done,
    started: Instant,
    reference: Option<image::ExrImage>,
    outputs: Outputs,
) -> Result<Exit> {
    let tolerance = args.tolerance.tolerance();
    let verdict = match (&args.check, &reference) {
        (Some(ref_path), Some(reference)) => {
            let written = image::ExrImage::read(&args.output, &super::exr_limits())?;
            Some(judge(
                &written,
                &args.output,
                reference,
                ref_path,
                tolerance,
            ))
        }
        _ => None,
    };
    outputs.keep();

    let summary = Summary {
        output: args.output.clone(),
        preview: args.preview.preview.clone(),
        width: done.width,
        height: done.height,
        lights: scene.lights.len(),
        backend: match args.backend {
            Backend::Gpu => "gpu",
            Backend::Cpu => "cpu",
        },
        device: done.device.clone(),
        device_time_ms: done.device_time.map(|d| d.as_secs_f64() * 1e3),
        wall_time_ms: started.elapsed().as_secs_f64() * 1e3,
        phases_ms: done.phases,
        stats: done.stats,
        check: None,
    };
    let Some((verdict, ref_path)) = verdict.zip(args.check) else {
        print(&summary, args.json)?;
        return Ok(Exit(EXIT_OK));
    };

    let mut err = std::io::stderr().lock();
    writeln!(err, "check against {}:", ref_path.display())?;
    match &verdict {
        Verdict::Compared(c) => print_report(&c.report, &mut err)?,
        Verdict::Incomparable(why) => writeln!(err, "vkshade: {why}")?,
    }
    drop(err);
    let exit = verdict.exit();
    let summary = Summary {
        check: Some(CheckSummary {
            reference: ref_path,
            result: match exit.0 {
                EXIT_OK => "match",
                EXIT_DIFFERENT => "different",
                _ => "incomparable",
            },
            message: match &verdict {
                Verdict::Incomparable(why) => Some(why.clone()),
                Verdict::Compared(_) => None,
            },
            report: verdict.report().cloned(),
        }),
        ..summary
    };
    print(&summary, args.json)?;
    Ok(exit)
}

fn print(summary: &Summary, json: bool) -> Result<()> {
    if json {
        println!("{}", serde_json::to_string_pretty(summary)?);
    } else {
        print_summary(summary);
    }
    Ok(())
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
    let options = RenderOptions::default();
    let g = GBuffer::for_scene(&scene)?;
    let renderer = Renderer::new(&scene, Backend::Gpu, &DeviceArgs::default(), &options, None)?;
    let mut frame = renderer.shade(&scene, &g, &options)?;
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
    let to = WriteArgs {
        output: &exr,
        exr: crate::image::ExrOutput::default(),
        aov_channels: false,
        preview: &preview,
        preview_aov: None,
        gbuffer: &g,
    };
    write(&mut frame, &scene, &to, &mut outputs)?;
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
        phases_ms: Phases::default(),
        stats: frame.stats,
        check: None,
    });
    Ok(Exit(EXIT_OK))
}
