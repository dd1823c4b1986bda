//! `vkshade batch`: many frames on one device, pipeline and set of buffers.
//!
//! Three stages run at once on three threads, joined by bounded channels:
//! a loader (scene parse, G-buffer read or ray-cast, validation), the main
//! thread shading on the device, and a writer (EXR encode and atomic
//! write, and all reporting). Each channel holds one frame, so at most five
//! frames are in flight (one being loaded, one queued, one shading, one
//! queued, one being written); and the loader waits while the frames
//! loaded and not yet written hold more than [`PIXELS_IN_FLIGHT`] pixels,
//! so huge frames go one at a time. Host memory stays bounded whatever
//! the batch's length and its frames' sizes. A frame that fails in any stage is reported by the
//! writer, in frame order, and the others go on; the exit code is 1 if any
//! failed.

use std::io::IsTerminal as _;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::time::{Duration, Instant};

use crate::batch::GBufferCache;
use crate::batch::{FrameEntry, InFlight, Resident, Shard, load_manifest, resident};
use crate::gbuffer::GBuffer;
use crate::gpu::{Context, GpuShader, RenderOptions};
use crate::image::{self, ExrOutput, HeaderInfo, Rendered};
use crate::scene::Scene;
use anyhow::{Context as _, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use super::{DeviceArgs, EXIT_FAILED, EXIT_OK, Exit, ExrArgs, ShadeArgs};

/// Frames each channel between two stages holds.
const QUEUED_FRAMES: usize = 1;
/// Pixels of loaded, unwritten frames beyond which the loader waits
/// (under 3 GiB of host memory at 45 bytes a pixel).
const PIXELS_IN_FLIGHT: u64 = 64 << 20;

#[derive(Args, Debug)]
pub struct BatchArgs {
    /// A JSON array of {"scene": PATH, "output": PATH} (paths relative to
    /// its folder), or a folder of scene files (*.json in name order, each
    /// written to NAME.exr beside it). Frame k is the k-th entry, from 0.
    pub manifest: PathBuf,
    /// Render only the frames k with k mod N == I; `auto` reads I and N
    /// from a Slurm job array (task (ID - MIN) / STEP of COUNT, from the
    /// SLURM_ARRAY_TASK_* variables; any array that is not a regular range
    /// fails) or a Kubernetes Indexed Job (JOB_COMPLETION_INDEX, with
    /// --shard-count or VKSHADE_SHARD_COUNT).
    #[arg(long, value_name = "I/N|auto", value_parser = shard_arg)]
    pub shard: Option<String>,
    /// The shard count N for `--shard auto` (also VKSHADE_SHARD_COUNT).
    /// With it a Slurm task's ID is its shard index, 0 to N-1, so any part
    /// of the array can be resubmitted alone.
    #[arg(long, value_name = "N", requires = "shard")]
    pub shard_count: Option<u32>,
    /// Skip frames whose output exists (outputs are written atomically, so
    /// one that exists is complete): a re-run after a crash or preemption
    /// renders only the missing frames.
    #[arg(long)]
    pub skip_existing: bool,
    /// Also write ambient.RGB, diffuse.RGB, specular.RGB, lightcount.Y and
    /// luminance.Y.
    #[arg(long)]
    pub aovs: bool,
    #[command(flatten)]
    pub exr: ExrArgs,
    #[command(flatten)]
    pub shade: ShadeArgs,
    #[command(flatten)]
    pub device: DeviceArgs,
    /// Print a JSON line per frame and a summary line on stdout.
    #[arg(long)]
    pub json: bool,
}

/// A frame read and checked, ready to shade.
struct Loaded {
    entry: FrameEntry,
    scene: Scene,
    gbuffer: Arc<GBuffer>,
    /// The previous frame's G-buffer, not loaded again.
    gbuffer_reused: bool,
    started: Instant,
    load: Duration,
}

/// What the shading stage hands the writer (a `Done` is the large case and
/// the common one: boxing it would only add an allocation a frame).
#[allow(clippy::large_enum_variant)]
enum Shaded {
    Done {
        entry: FrameEntry,
        image: Rendered,
        info: HeaderInfo,
        lights: usize,
        started: Instant,
        load: Duration,
        shade: Duration,
        device_time_ns: u64,
        bands: u32,
        band_rows: u32,
        gbuffer_reused: bool,
    },
    Failed {
        entry: FrameEntry,
        started: Instant,
        error: String,
        /// Pixels it held in flight (0 if it never loaded).
        pixels: u64,
    },
}

/// One `--json` line per frame.
#[derive(Serialize)]
struct FrameLine {
    frame: usize,
    scene: PathBuf,
    output: PathBuf,
    /// `rendered`, `skipped` (its output existed) or `failed`.
    status: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    width: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    height: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    lights: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    bands: Option<u32>,
    /// Rows per band (the last may have fewer).
    #[serde(skip_serializing_if = "Option::is_none")]
    band_rows: Option<u32>,
    /// The previous frame's G-buffer was used again (same source).
    #[serde(skip_serializing_if = "Option::is_none")]
    gbuffer_reused: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    device_time_ms: Option<f64>,
    /// From the start of its loading to the end of its writing.
    #[serde(skip_serializing_if = "Option::is_none")]
    wall_time_ms: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    load_ms: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    shade_ms: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    write_ms: Option<f64>,
    /// The process's resident memory once the frame was written.
    #[serde(skip_serializing_if = "Option::is_none")]
    rss_bytes: Option<u64>,
}

impl FrameLine {
    fn new(entry: &FrameEntry, status: &'static str) -> FrameLine {
        FrameLine {
            frame: entry.index,
            scene: entry.scene.clone(),
            output: entry.output.clone(),
            status,
            error: None,
            width: None,
            height: None,
            lights: None,
            bands: None,
            band_rows: None,
            gbuffer_reused: None,
            device_time_ms: None,
            wall_time_ms: None,
            load_ms: None,
            shade_ms: None,
            write_ms: None,
            rss_bytes: None,
        }
    }
}

/// Sums over the batch, from the writer.
#[derive(Default)]
struct Tally {
    rendered: usize,
    failed: usize,
    gbuffers_reused: usize,
    load: Duration,
    shade: Duration,
    write: Duration,
    device_time_ns: u64,
}

/// The last `--json` line.
#[derive(Serialize)]
struct SummaryLine<'a> {
    summary: &'a Summary,
}

#[derive(Serialize)]
struct Summary {
    manifest: PathBuf,
    shard: String,
    /// Frames in the manifest.
    frames: usize,
    /// Frames of this shard.
    selected: usize,
    rendered: usize,
    skipped: usize,
    failed: usize,
    /// Rendered frames that used the previous frame's G-buffer again.
    gbuffers_reused: usize,
    device: String,
    wall_time_s: f64,
    frames_per_second: f64,
    /// Each stage's time summed over the frames; with the stages
    /// overlapped, the wall time approaches the largest of them.
    load_s: f64,
    shade_s: f64,
    write_s: f64,
    device_time_s: f64,
    #[serde(flatten)]
    resident: Resident,
    peak_device_bytes: u64,
    /// Vulkan objects still alive once the shader is gone (zero).
    live_objects_at_exit: i64,
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// `--shard`'s value, for clap: `auto` or a well-formed `I/N`.
fn shard_arg(text: &str) -> std::result::Result<String, String> {
    match text {
        "auto" => Ok(text.into()),
        _ => Shard::parse(text)
            .map(|_| text.into())
            .map_err(|e| e.to_string()),
    }
}

fn shard_of(args: &BatchArgs) -> Result<Shard> {
    Ok(match args.shard.as_deref() {
        None => Shard::default(),
        Some("auto") => {
            let env = |k: &str| std::env::var(k).ok().filter(|v| !v.trim().is_empty());
            let shard = Shard::from_env(env, args.shard_count)?;
            let counted = args.shard_count.is_some() || env("VKSHADE_SHARD_COUNT").is_some();
            if env("SLURM_ARRAY_TASK_ID").is_some()
                && !counted
                && env("SLURM_ARRAY_TASK_COUNT").as_deref() == Some("1")
            {
                eprintln!(
                    "vkshade: note: a one-task Slurm array takes every frame; to re-run one \
                     shard of a larger array, give its count (--shard-count N or \
                     VKSHADE_SHARD_COUNT=N), and the task ID is the shard index"
                );
            }
            shard
        }
        Some(text) => {
            if args.shard_count.is_some() {
                return Err(super::Usage(format!(
                    "--shard-count goes with --shard auto, not --shard {text}"
                ))
                .into());
            }
            Shard::parse(text)?
        }
    })
}

pub fn run(args: BatchArgs) -> Result<Exit> {
    let started = Instant::now();
    let options = args.shade.options(args.aovs);
    let shard = shard_of(&args)?;
    let frames = load_manifest(&args.manifest)?;
    let mine: Vec<FrameEntry> = frames
        .iter()
        .filter(|f| shard.includes(f.index))
        .cloned()
        .collect();
    let (existing, todo): (Vec<FrameEntry>, Vec<FrameEntry>) = if args.skip_existing {
        // A resumed run owns its frames: what a killed write left is stale.
        for f in &mine {
            crate::output::remove_stale_temporaries(&f.output)?;
        }
        mine.iter().cloned().partition(|f| f.output.is_file())
    } else {
        (Vec::new(), mine.clone())
    };

    let ctx = Context::new(&args.device.options())?;
    let device = ctx.device_info().name.clone();
    let reporter = Reporter::new(todo.len(), args.json);
    super::signals::batch_started(todo.len());
    for f in &existing {
        reporter.line(&FrameLine::new(f, "skipped"), None);
    }

    let (load_tx, load_rx) =
        sync_channel::<Result<Loaded, (FrameEntry, Instant, String)>>(QUEUED_FRAMES);
    let (shade_tx, shade_rx) = sync_channel::<Shaded>(QUEUED_FRAMES);
    let in_flight = Arc::new(InFlight::new(PIXELS_IN_FLIGHT));
    let loader = {
        let in_flight = in_flight.clone();
        std::thread::Builder::new()
            .name("vkshade-load".into())
            .spawn(move || load_stage(todo, load_tx, &in_flight))
    }
    .context("starting the loader thread")?;
    let writer = {
        let (exr, aovs) = (args.exr.output(), args.aovs);
        let in_flight = in_flight.clone();
        std::thread::Builder::new()
            .name("vkshade-write".into())
            .spawn(move || write_stage(shade_rx, exr, aovs, reporter, &in_flight))
            .context("starting the writer thread")?
    };

    let mut shader = GpuShader::new(&ctx)?;
    shade_stage(&mut shader, &device, &options, load_rx, shade_tx);
    in_flight.close();
    drop(shader);
    let live_objects_at_exit = ctx.live_objects();

    let loader_ok = loader.join().is_ok();
    // After a SIGINT or SIGTERM every stage has stopped at its next frame;
    // what was written is complete, what was being written is deleted.
    let stopped = crate::cancel::check();
    let (tally, reporter) = writer
        .join()
        .map_err(|_| anyhow::anyhow!("internal error: the writer thread panicked"))?;
    if !loader_ok {
        anyhow::bail!("internal error: the loader thread panicked");
    }
    reporter.finish();
    if let Err(crate::Error::Cancelled(signal)) = stopped {
        // Frames written before the signal are complete and stay; only
        // the ones in progress (and those not started) are missing.
        eprintln!("vkshade: {}", super::signals::stop_message(signal));
        return Ok(Exit(u8::try_from(128 + signal).unwrap_or(EXIT_FAILED)));
    }
    stopped?;
    ctx.check_validation()?;
    // After a timeout the device's objects are left alive on purpose.
    if live_objects_at_exit != 0 && !ctx.is_stalled() {
        anyhow::bail!(
            "internal error: {live_objects_at_exit} Vulkan objects were left alive after the batch"
        );
    }

    let wall = started.elapsed();
    let summary = Summary {
        manifest: args.manifest.clone(),
        shard: shard.to_string(),
        frames: frames.len(),
        selected: mine.len(),
        rendered: tally.rendered,
        skipped: existing.len(),
        failed: tally.failed,
        gbuffers_reused: tally.gbuffers_reused,
        device,
        wall_time_s: wall.as_secs_f64(),
        frames_per_second: tally.rendered as f64 / wall.as_secs_f64().max(1e-9),
        load_s: tally.load.as_secs_f64(),
        shade_s: tally.shade.as_secs_f64(),
        write_s: tally.write.as_secs_f64(),
        device_time_s: tally.device_time_ns as f64 * 1e-9,
        resident: resident(),
        peak_device_bytes: ctx.peak_device_bytes(),
        live_objects_at_exit,
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&SummaryLine { summary: &summary })?
        );
    } else {
        print_summary(&summary);
    }
    if tally.failed > 0 {
        eprintln!(
            "vkshade: {} of {} frames failed (see the messages above)",
            tally.failed,
            summary.selected - summary.skipped
        );
        return Ok(Exit(EXIT_FAILED));
    }
    Ok(Exit(EXIT_OK))
}

/// A rate of frames with three significant digits at most: `3.06 frames/s`,
/// `30.6 frames/s`, `306 frames/s`, `0.125 frames/s`.
fn frames_per_second(rate: f64) -> String {
    let digits = if !rate.is_finite() || rate >= 100.0 {
        0
    } else if rate >= 10.0 {
        1
    } else if rate >= 1.0 {
        2
    } else {
        3
    };
    format!("{rate:.digits$} frames/s")
}

fn print_summary(s: &Summary) {
    println!(
        "rendered {} frames of {} (shard {}: {} selected, {} skipped, {} failed; \
         {} reused the previous frame's G-buffer)",
        s.rendered, s.frames, s.shard, s.selected, s.skipped, s.failed, s.gbuffers_reused
    );
    println!("device: {}", s.device);
    println!(
        "time: {:.2} s ({}); summed over frames: load {:.2} s, shade {:.2} s \
         ({:.2} s on the device), write {:.2} s",
        s.wall_time_s,
        frames_per_second(s.frames_per_second),
        s.load_s,
        s.shade_s,
        s.device_time_s,
        s.write_s
    );
    println!(
        "memory: {} resident at peak, {} of device memory at peak",
        crate::gpu::human_bytes(s.resident.peak_rss_bytes),
        crate::gpu::human_bytes(s.peak_device_bytes)
    );
}

type LoadResult = Result<Loaded, (FrameEntry, Instant, String)>;

fn load_stage(frames: Vec<FrameEntry>, to_shader: SyncSender<LoadResult>, in_flight: &InFlight) {
    let mut gbuffers = GBufferCache::default();
    for entry in frames {
        if crate::cancel::requested().is_some() {
            return; // a signal: the frames not begun are left for a re-run
        }
        in_flight.admit();
        let started = Instant::now();
        let loaded =
            Scene::load(&entry.scene).and_then(|scene| gbuffers.load(&scene).map(|g| (scene, g)));
        let message = match loaded {
            Ok((scene, (gbuffer, gbuffer_reused))) => Ok({
                if !gbuffer_reused {
                    super::note_view_layer(&scene);
                }
                // Counted per frame even when shared: a bound, not a tally.
                in_flight.hold(gbuffer.pixel_count() as u64);
                Loaded {
                    entry,
                    scene,
                    gbuffer,
                    gbuffer_reused,
                    started,
                    load: started.elapsed(),
                }
            }),
            Err(e) => Err((entry, started, e.to_string())),
        };
        if to_shader.send(message).is_err() {
            return; // the shading stage has stopped
        }
    }
}

fn shade_stage(
    shader: &mut GpuShader,
    device: &str,
    options: &RenderOptions,
    from_loader: Receiver<LoadResult>,
    to_writer: SyncSender<Shaded>,
) {
    for loaded in from_loader {
        if crate::cancel::requested().is_some() {
            return;
        }
        let message = match loaded {
            Err((entry, started, error)) => Shaded::Failed {
                entry,
                started,
                error,
                pixels: 0,
            },
            Ok(f) => {
                let shading = Instant::now();
                match shader.render(&f.scene, &f.gbuffer, options) {
                    Ok((image, stats)) => Shaded::Done {
                        info: HeaderInfo {
                            device: device.to_string(),
                            scene: f.scene.label.clone(),
                            max_exponent: f.scene.max_exponent(),
                        },
                        lights: f.scene.lights.len(),
                        entry: f.entry,
                        image,
                        started: f.started,
                        load: f.load,
                        shade: shading.elapsed(),
                        device_time_ns: stats.device_time_ns,
                        bands: stats.bands,
                        band_rows: stats.band_rows,
                        gbuffer_reused: f.gbuffer_reused,
                    },
                    Err(e) => Shaded::Failed {
                        entry: f.entry,
                        started: f.started,
                        error: e.to_string(),
                        pixels: f.gbuffer.pixel_count() as u64,
                    },
                }
                // The G-buffer is let go here, before the next is taken (the
                // loader may still hold it, to reuse for the next frame).
            }
        };
        if to_writer.send(message).is_err() {
            return;
        }
    }
}

fn write_frame(
    entry: &FrameEntry,
    image: &Rendered,
    info: &HeaderInfo,
    exr: &ExrOutput,
) -> Result<()> {
    if let Some(dir) = entry.output.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| crate::Error::io(dir, e))?;
    }
    image::write_exr_with(image, info, exr, &entry.output)?;
    Ok(())
}

fn write_stage(
    from_shader: Receiver<Shaded>,
    exr: ExrOutput,
    aovs: bool,
    reporter: Reporter,
    in_flight: &InFlight,
) -> (Tally, Reporter) {
    let mut tally = Tally::default();
    for shaded in from_shader {
        if crate::cancel::requested().is_some() {
            break;
        }
        match shaded {
            Shaded::Failed {
                entry,
                started,
                error,
                pixels,
            } => {
                in_flight.release(pixels);
                tally.failed += 1;
                let mut line = FrameLine::new(&entry, "failed");
                line.wall_time_ms = Some(ms(started.elapsed()));
                line.error = Some(error);
                reporter.line(&line, Some(&entry));
            }
            Shaded::Done {
                entry,
                mut image,
                info,
                lights,
                started,
                load,
                shade,
                device_time_ns,
                bands,
                band_rows,
                gbuffer_reused,
            } => {
                let writing = Instant::now();
                if !aovs {
                    image.aovs = None;
                }
                let written = write_frame(&entry, &image, &info, &exr);
                let write = writing.elapsed();
                let (w, h) = (image.width, image.height);
                drop(image);
                in_flight.release(w as u64 * h as u64);
                let mut line = FrameLine::new(&entry, "rendered");
                line.wall_time_ms = Some(ms(started.elapsed()));
                match written {
                    Ok(()) => {
                        tally.rendered += 1;
                        tally.load += load;
                        tally.shade += shade;
                        tally.write += write;
                        tally.device_time_ns += device_time_ns;
                        line.width = Some(w);
                        line.height = Some(h);
                        line.lights = Some(lights);
                        line.bands = Some(bands);
                        line.band_rows = Some(band_rows);
                        line.gbuffer_reused = Some(gbuffer_reused);
                        tally.gbuffers_reused += usize::from(gbuffer_reused);
                        line.device_time_ms = Some(device_time_ns as f64 * 1e-6);
                        line.load_ms = Some(ms(load));
                        line.shade_ms = Some(ms(shade));
                        line.write_ms = Some(ms(write));
                        line.rss_bytes = Some(resident().rss_bytes);
                    }
                    Err(e) => {
                        tally.failed += 1;
                        line.status = "failed";
                        line.error = Some(super::message(&e));
                    }
                }
                reporter.line(&line, Some(&entry));
                if line.status == "rendered" {
                    super::signals::batch_wrote_frame();
                }
            }
        }
    }
    (tally, reporter)
}

/// Progress on stderr (a bar with rate and ETA on a terminal, a line per
/// frame otherwise) and `--json` lines on stdout.
struct Reporter {
    json: bool,
    bar: Option<ProgressBar>,
    total: usize,
    done: std::cell::Cell<usize>,
}

impl Reporter {
    fn new(total: usize, json: bool) -> Reporter {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = ProgressBar::new(total as u64);
            let style = ProgressStyle::with_template(
                "{bar:40} {pos}/{len} frames  {rate}  ETA {eta}  {msg}",
            )
            .map(|s| {
                s.with_key(
                    "rate",
                    |state: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                        let _ = write!(w, "{}", frames_per_second(state.per_sec()));
                    },
                )
            })
            .unwrap_or_else(|_| ProgressStyle::default_bar());
            bar.set_style(style);
            bar
        });
        Reporter {
            json,
            bar,
            total,
            done: std::cell::Cell::new(0),
        }
    }

    /// Reports a frame; `counted` for one this run worked on (not a skip).
    fn line(&self, line: &FrameLine, counted: Option<&FrameEntry>) {
        if self.json {
            if let Ok(text) = serde_json::to_string(line) {
                println!("{text}");
            }
        }
        if counted.is_some() {
            self.done.set(self.done.get() + 1);
        }
        let text = match (&line.error, line.status) {
            (Some(e), _) => format!(
                "vkshade: frame {} ({}) failed: {e}",
                line.frame,
                line.scene.display()
            ),
            (None, "skipped") => format!(
                "frame {}: {} exists, skipped",
                line.frame,
                line.output.display()
            ),
            (None, _) => format!(
                "frame {} [{}/{}]: wrote {} ({:.1} ms on the device, {:.1} ms in all)",
                line.frame,
                self.done.get(),
                self.total,
                line.output.display(),
                line.device_time_ms.unwrap_or(0.0),
                line.wall_time_ms.unwrap_or(0.0)
            ),
        };
        match &self.bar {
            Some(bar) => {
                if line.error.is_some() {
                    bar.println(text);
                }
                if counted.is_some() {
                    bar.inc(1);
                }
            }
            None => eprintln!("{text}"),
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn rates_have_three_significant_digits_at_most() {
        assert_eq!(super::frames_per_second(3.0575), "3.06 frames/s");
        assert_eq!(super::frames_per_second(30.575), "30.6 frames/s");
        assert_eq!(super::frames_per_second(305.75), "306 frames/s");
        assert_eq!(super::frames_per_second(0.12549), "0.125 frames/s");
    }
}
