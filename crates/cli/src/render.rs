//! `vkshade render` and the no-argument demo, one path for both backends:
//! the scene's G-buffer is a band source (its EXR file or its preset,
//! `GBuffer::bands_for_scene`), and the frame goes band by band through
//! the chosen renderer (the device's `GpuShader::render_bands`, or the
//! oracle's `render_oracle_bands`) to its sinks: the EXR written as the
//! bands come, the colour preview, and, for a `--preview-aov` heat map,
//! the frame gathered whole.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::heatmap;
use anyhow::{Context as _, Result};
use clap::{Args, ValueEnum};
use serde::Serialize;
use vkshade::{
    BandLayout, BandSink, CompareReport, Context, ExrBandWriter, FrameBands, GBuffer, GBufferBands,
    GpuShader, HeaderInfo, PreviewBands, RenderOptions, Rendered, Scene, Tonemap,
};

use crate::compare::{ToleranceArgs, Verdict, judge, print_report};
use crate::{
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
    /// The frame's counts and choices (bands, culling, evaluations).
    stats: vkshade::FrameStats,
    #[serde(skip_serializing_if = "Option::is_none")]
    check: Option<CheckSummary>,
}

/// Wall time of each step of a render, in milliseconds.
#[derive(Serialize, Default, Clone, Copy)]
struct Phases {
    /// Reading the scene and generating its light sets.
    scene: f64,
    /// Reading or ray-casting the G-buffer (its headers, its first pass
    /// and its bands).
    gbuffer: f64,
    /// Opening the device and making the pipeline.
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

/// The device, opened on another thread while the scene loads.
struct Opening {
    thread: Option<std::thread::JoinHandle<vkshade::Result<Arc<Context>>>>,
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
    fn get(&mut self) -> vkshade::Result<Arc<Context>> {
        if let Some(t) = self.thread.take() {
            let ctx = t.join().unwrap_or_else(|p| std::panic::resume_unwind(p))?;
            self.ctx = Some(ctx);
        }
        self.ctx
            .clone()
            .ok_or_else(|| vkshade::Error::Internal("the device was not opened".into()))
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

/// What shades the frame: a device with the scene's pipeline compiled, or
/// the CPU oracle.
enum Renderer {
    Gpu {
        ctx: Arc<Context>,
        shader: Box<GpuShader>,
    },
    Cpu,
}

impl Renderer {
    /// Takes the device `opening` opens and compiles the pipeline `scene`
    /// needs; or the oracle.
    fn new(
        backend: Backend,
        scene: &Scene,
        options: &RenderOptions,
        opening: Option<Opening>,
    ) -> vkshade::Result<Renderer> {
        let (Backend::Gpu, Some(mut opening)) = (backend, opening) else {
            return Ok(Renderer::Cpu);
        };
        let ctx = opening.get()?;
        let mut shader = GpuShader::new(&ctx)?;
        shader.prepare(scene, options)?;
        Ok(Renderer::Gpu {
            ctx,
            shader: Box::new(shader),
        })
    }

    fn device(&self) -> String {
        match self {
            Renderer::Gpu { ctx, .. } => ctx.device_info().name.clone(),
            Renderer::Cpu => "CPU oracle (f64)".into(),
        }
    }

    /// Shades the frame `source` gives into `sink`; on a device, checks
    /// that neither the frame nor the teardown drew a validation message.
    fn shade(
        self,
        scene: &Scene,
        source: &mut dyn GBufferBands,
        sink: &mut dyn BandSink,
        options: &RenderOptions,
    ) -> vkshade::Result<vkshade::FrameStats> {
        match self {
            Renderer::Cpu => vkshade::render_oracle_bands(scene, source, sink, options),
            Renderer::Gpu { ctx, mut shader } => {
                let stats = shader.render_bands(scene, source, sink, options)?;
                drop(shader);
                ctx.check_validation()?;
                Ok(stats)
            }
        }
    }
}

/// Where a frame goes: its EXR, and its preview if any.
struct WriteArgs<'a> {
    output: &'a Path,
    exr: vkshade::ExrOutput,
    /// Whether the EXR gets the AOV channels (they may be computed only
    /// for the preview).
    aov_channels: bool,
    preview: &'a PreviewArgs,
    preview_aov: Option<PreviewAov>,
}

/// Where a frame's bands go: the EXR, the colour preview, the whole frame
/// for a heat map; the time spent handing them over is the write phase's.
struct Sinks {
    exr: ExrBandWriter,
    preview: Option<PreviewBands>,
    whole: Option<FrameBands>,
    time: Duration,
}

impl BandSink for Sinks {
    fn band(&mut self, y0: u32, band: &Rendered) -> vkshade::Result<()> {
        let t = Instant::now();
        self.exr.band(y0, band)?;
        self.preview.band(y0, band)?;
        self.whole.band(y0, band)?;
        self.time += t.elapsed();
        Ok(())
    }
}

/// What a render did, for its summary.
struct Done {
    width: u32,
    height: u32,
    device: String,
    stats: vkshade::FrameStats,
    phases: Phases,
    /// Whether it shaded on a device (else the oracle).
    gpu: bool,
}

/// Renders `scene` to `to` on `backend` (the device `opening` opens):
/// every band through one renderer into the sinks, then the files
/// finished and recorded in `outputs`.
fn render_frame(
    scene: &Scene,
    backend: Backend,
    opening: Option<Opening>,
    to: &WriteArgs,
    options: &RenderOptions,
    (phases, outputs): (&mut Phases, &mut Outputs),
) -> Result<Done> {
    let t = Instant::now();
    let mut source = crate::open_gbuffer(scene)?;
    let headers_ms = ms_since(t);
    let (width, height) = source.size();
    let t = Instant::now();
    let renderer = Renderer::new(backend, scene, options, opening)?;
    phases.setup = ms_since(t);
    let device = renderer.device();
    let info = HeaderInfo {
        device: device.clone(),
        scene: scene.label.clone(),
        max_exponent: scene.max_exponent(),
    };
    let spectrum = scene.spectral.as_ref().map(|s| s.wavelengths.centres());
    let t = Instant::now();
    let exr_layout = BandLayout {
        aovs: to.aov_channels,
        spectrum: spectrum.clone(),
    };
    let exr = ExrBandWriter::create(to.output, &info, &to.exr, (width, height), &exr_layout)?;
    let color_preview = to.preview.preview.is_some() && to.preview_aov.is_none();
    let heat_map = matches!(
        to.preview_aov,
        Some(PreviewAov::Lightcount | PreviewAov::Luminance)
    );
    let mut sinks = Sinks {
        exr,
        preview: color_preview.then(|| {
            PreviewBands::new(
                (width, height),
                to.preview.exposure,
                to.preview.tonemap.into(),
            )
        }),
        whole: heat_map.then(|| {
            let layout = BandLayout {
                aovs: options.aovs,
                spectrum,
            };
            FrameBands::new(width, &layout)
        }),
        time: t.elapsed(),
    };
    let gpu = matches!(renderer, Renderer::Gpu { .. });
    let t = Instant::now();
    let stats = renderer.shade(scene, source.as_mut(), &mut sinks, options)?;
    // A stop asked for during the last band fails the command here, before
    // anything is put in place.
    crate::signals::token().check()?;
    let loop_ms = ms_since(t);
    let read_ms = source.read_time().as_secs_f64() * 1e3;
    drop(source);

    let t = Instant::now();
    let Sinks {
        exr,
        preview,
        whole,
        time: handed,
    } = sinks;
    let written = exr
        .finish()
        .with_context(|| format!("writing {}", to.output.display()))?;
    outputs.wrote(written);
    if let Some(png) = &to.preview.preview {
        let written = match (preview, whole, to.preview_aov) {
            (Some(colour), _, _) => colour.write(png),
            (_, Some(frame), Some(aov)) => heat_map_png(&frame.image, aov, png),
            _ => albedo_preview(scene, png),
        };
        outputs.wrote(written.with_context(|| format!("writing {}", png.display()))?);
    }
    let handed_ms = handed.as_secs_f64() * 1e3;
    phases.gbuffer = headers_ms + read_ms;
    phases.write = handed_ms + ms_since(t);
    phases.shade = (loop_ms - read_ms - handed_ms).max(0.0);
    Ok(Done {
        width,
        height,
        device,
        stats,
        phases: *phases,
        gpu,
    })
}

/// A `--preview-aov` heat map of the whole frame.
fn heat_map_png(
    img: &Rendered,
    aov: PreviewAov,
    png: &Path,
) -> vkshade::Result<vkshade::WrittenFile> {
    let covered = |i: usize| img.rgba[i][3] > 0.0;
    match aov {
        PreviewAov::Lightcount => {
            let aovs = img
                .aovs
                .as_ref()
                .ok_or_else(|| vkshade::Error::Internal("the AOVs were not computed".into()))?;
            heatmap::lightcount(img.width, img.height, &aovs.lightcount, covered).write_png(png)
        }
        PreviewAov::Luminance => heatmap::linear(
            img.width,
            img.height,
            &img.luminance(),
            covered,
            "luminance (rec. 709)",
        )
        .write_png(png),
        PreviewAov::Albedo => Err(vkshade::Error::Internal(
            "the albedo preview is made from the G-buffer".into(),
        )),
    }
}

/// The diffuse colour each covered pixel is shaded with, as an sRGB PNG
/// (clamped to 1, not tone-mapped: it is a reflectance; empty pixels
/// black), from the G-buffer read again band by band: it needs no
/// shading. Each band of colours goes through the preview's own encoder.
fn albedo_preview(scene: &Scene, png: &Path) -> vkshade::Result<vkshade::WrittenFile> {
    const BAND_PIXELS: u64 = 1 << 20;
    let mut source = GBuffer::bands_for_scene(scene, &crate::exr_limits())?;
    let (width, height) = source.size();
    let rows = (BAND_PIXELS / width as u64).clamp(1, height as u64) as u32;
    let mut preview = PreviewBands::new((width, height), 0.0, Tonemap::Clamp);
    for y0 in (0..height).step_by(rows as usize) {
        let n = rows.min(height - y0);
        let pixels = source.band(y0, n)?;
        let first = pixels.first_row(y0) as usize * width as usize;
        let g = pixels.gbuffer();
        let rgba = (first..first + n as usize * width as usize)
            .map(|i| {
                let [r, g, b] = if g.is_empty_pixel(i) {
                    [0.0; 3]
                } else {
                    match &g.albedo {
                        Some(a) => a[i],
                        None => scene
                            .materials
                            .get(g.material[i] as usize)
                            .map_or([0.0; 3], |m| m.diffuse.as_vec3().to_array()),
                    }
                };
                [r, g, b, 1.0]
            })
            .collect();
        let band = Rendered {
            width,
            height: n,
            rgba,
            aovs: None,
            spectrum: None,
        };
        drop(pixels);
        preview.band(y0, &band)?;
    }
    preview.write(png)
}

/// While `VKSHADE_TEST_HOLD` is set, the render holds after its first
/// light window, having said so on stderr: with `cancel`, until its
/// command is cancelled; with `stuck`, for a minute whatever happens (as
/// a dispatch that will not end would). The signal tests stop a render
/// that is surely shading this way, whatever the device's speed. Not for
/// users; undocumented.
fn test_hold(hook: Option<vkshade::ProgressHook>) -> Option<vkshade::ProgressHook> {
    let stuck = std::env::var("VKSHADE_TEST_HOLD").ok()? == "stuck";
    let held = std::sync::atomic::AtomicBool::new(false);
    Some(Arc::new(move |p: &vkshade::RenderProgress| {
        if let Some(hook) = &hook {
            hook(p);
        }
        if p.bands == 0 || held.swap(true, std::sync::atomic::Ordering::SeqCst) {
            return;
        }
        eprintln!("vkshade: test hold: shading band {} of {}", p.band, p.bands);
        let token = crate::signals::token();
        let until = Instant::now() + Duration::from_secs(60);
        while (stuck || !token.is_cancelled()) && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(10));
        }
    }))
}

pub fn run(args: RenderArgs) -> Result<Exit> {
    let started = Instant::now();
    let mut options = args.shade.options(args.aovs || args.preview_aov.is_some());
    if !args.json {
        options.progress = Some(crate::progress::frame_hook());
    }
    if let Some(hook) = test_hold(options.progress.clone()) {
        options.progress = Some(hook);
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
        Some(path) => Some(vkshade::ExrImage::read(path, &crate::exr_limits())?),
        None => None,
    };
    // The device opens meanwhile; a scene with millions of lights is
    // checked against its limits before they are generated (seconds and
    // gigabytes at 16M).
    let mut opening = (args.backend == Backend::Gpu).then(|| Opening::start(&args.device));
    if let Some(o) = opening.as_mut() {
        vkshade::check_scene_file_lights(&args.scene, || {
            o.get().map(|ctx| ctx.device_info().clone())
        })?;
    }
    let mut phases = Phases::default();
    let t = Instant::now();
    let scene = Scene::load(&args.scene)?;
    phases.scene = ms_since(t);
    let mut outputs = Outputs::default();
    let to = WriteArgs {
        output: &args.output,
        exr: args.exr.output(),
        aov_channels: args.aovs,
        preview: &args.preview,
        preview_aov: args.preview_aov,
    };
    let done = render_frame(
        &scene,
        args.backend,
        opening,
        &to,
        &options,
        (&mut phases, &mut outputs),
    )
    .with_context(|| format!("rendering {}", args.scene.display()))?;
    finish(args, &scene, done, started, reference, outputs)
}

/// The `--check` comparison, if asked for, and the summary.
fn finish(
    args: RenderArgs,
    scene: &Scene,
    done: Done,
    started: Instant,
    reference: Option<vkshade::ExrImage>,
    outputs: Outputs,
) -> Result<Exit> {
    let tolerance = args.tolerance.tolerance();
    let verdict = match (&args.check, &reference) {
        (Some(ref_path), Some(reference)) => {
            let written = vkshade::ExrImage::read(&args.output, &crate::exr_limits())?;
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

    let summary = summary(
        &args.output,
        args.preview.preview.clone(),
        scene,
        &done,
        started,
    );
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

fn summary(
    output: &Path,
    preview: Option<PathBuf>,
    scene: &Scene,
    done: &Done,
    started: Instant,
) -> Summary {
    Summary {
        output: output.to_path_buf(),
        preview,
        width: done.width,
        height: done.height,
        lights: scene.lights.len(),
        backend: if done.gpu { "gpu" } else { "cpu" },
        device: done.device.clone(),
        device_time_ms: done.gpu.then_some(done.stats.device_time_ns as f64 * 1e-6),
        wall_time_ms: started.elapsed().as_secs_f64() * 1e3,
        phases_ms: done.phases,
        stats: done.stats,
        check: None,
    }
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
    let options = RenderOptions {
        cancel: Some(crate::signals::token()),
        ..RenderOptions::default()
    };
    let (exr, png) = (
        PathBuf::from("vkshade-demo.exr"),
        PathBuf::from("vkshade-demo.png"),
    );
    let preview = PreviewArgs {
        preview: Some(png.clone()),
        exposure: 0.0,
        tonemap: crate::TonemapArg::Aces,
    };
    let to = WriteArgs {
        output: &exr,
        exr: vkshade::ExrOutput::default(),
        aov_channels: false,
        preview: &preview,
        preview_aov: None,
    };
    let mut outputs = Outputs::default();
    let mut phases = Phases::default();
    let opening = Some(Opening::start(&DeviceArgs::default()));
    let done = render_frame(
        &scene,
        Backend::Gpu,
        opening,
        &to,
        &options,
        (&mut phases, &mut outputs),
    )?;
    outputs.keep();
    let absolute = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    print_summary(&summary(
        &absolute(&exr),
        Some(absolute(&png)),
        &scene,
        &done,
        started,
    ));
    Ok(Exit(EXIT_OK))
}
