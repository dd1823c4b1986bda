//! The batch's three stages, each on its own thread: loading (scene and
//! G-buffer), shading on the device, and writing (EXR and every report),
//! and the messages that pass between them.
//!
//! Every frame takes one path: its G-buffer is a band source (a G-buffer
//! held in memory, perhaps the last frame's again, or for a large frame
//! its file read band by band), the shading stage shades it band by band
//! into a sink that hands each band to the writer, and the writer writes
//! the bands into the frame's EXR as they come. So a frame's writing
//! overlaps the next frame's shading, and no stage ever holds a whole
//! large frame.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender};
use std::time::{Duration, Instant};

use super::cache::GBufferCache;
use super::{FrameEntry, InFlight, resident};
use anyhow::Result;
use vkshade::GBufferBands;
use vkshade::Scene;
use vkshade::{BandLayout, BandSink, ExrBandWriter, ExrOutput, HeaderInfo, Rendered};
use vkshade::{GpuShader, RenderOptions};

use super::report::{FrameLine, Reporter, Tally, ms};

/// A frame read and checked, ready to shade.
pub(super) struct Loaded {
    pub(super) entry: FrameEntry,
    pub(super) scene: Scene,
    pub(super) source: Box<dyn GBufferBands + Send>,
    /// Pixels of G-buffer it holds in memory (0 for a file read band by
    /// band while it shades).
    pub(super) held: u64,
    /// The previous frame's G-buffer, not loaded again.
    pub(super) gbuffer_reused: bool,
    pub(super) started: Instant,
    pub(super) load: Duration,
}

/// What the shading stage tells the writer, frame after frame: a frame
/// starts, its bands follow in order, and it ends, shaded or failed.
pub(super) enum ToWriter {
    Start {
        entry: FrameEntry,
        info: HeaderInfo,
        layout: BandLayout,
        size: (u32, u32),
        /// Set by the writer when it cannot write the frame: the shading
        /// stops at its next band.
        failed: Arc<AtomicBool>,
    },
    Band {
        y0: u32,
        image: Rendered,
    },
    Shaded(Box<Shaded>),
    Failed {
        entry: FrameEntry,
        started: Instant,
        error: String,
        /// Pixels it held in flight (0 if it never loaded).
        pixels: u64,
    },
}

/// A frame shaded, with what its line reports.
pub(super) struct Shaded {
    lights: usize,
    started: Instant,
    load: Duration,
    shade: Duration,
    stats: vkshade::FrameStats,
    gbuffer_reused: bool,
    /// Whether its G-buffer was read band by band from its file.
    streamed: bool,
    held: u64,
}

/// Frames of at least this many pixels are not held in memory: their
/// G-buffer is read (a file) or ray-cast (a preset) a band at a time as
/// they shade (docs/batch.md).
pub(super) const STREAMED_PIXELS: u64 = 16 << 20;

/// [`STREAMED_PIXELS`], or `VKSHADE_BATCH_STREAMED_PIXELS` where set (so
/// that tests can stream small frames).
fn streamed_pixels() -> u64 {
    std::env::var("VKSHADE_BATCH_STREAMED_PIXELS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(STREAMED_PIXELS)
}

/// The G-buffer of `scene` as a band source: opened for bands when it is
/// large, else loaded whole through the cache; the pixels it holds, and
/// whether it was the last one.
fn load_gbuffer(
    gbuffers: &mut GBufferCache,
    scene: &Scene,
) -> vkshade::Result<(Box<dyn GBufferBands + Send>, u64, bool)> {
    let source = crate::open_gbuffer(scene)?;
    let (w, h) = source.size();
    if w as u64 * h as u64 >= streamed_pixels() {
        return Ok((source, 0, false));
    }
    drop(source);
    let (g, reused) = gbuffers.load(scene, &crate::exr_limits())?;
    let held = g.pixel_count() as u64;
    Ok((Box::new(g), held, reused))
}

pub(super) type LoadResult = Result<Loaded, (FrameEntry, Instant, String)>;

/// Loads each frame's scene and G-buffer; a scene whose lights (or their
/// spectra) would not fit the device (`info`) fails before its light
/// sets are generated.
pub(super) fn load_stage(
    frames: Vec<FrameEntry>,
    to_shader: SyncSender<LoadResult>,
    in_flight: &InFlight,
    info: &vkshade::DeviceInfo,
) {
    let mut gbuffers = GBufferCache::default();
    let token = crate::signals::token();
    for entry in frames {
        if token.is_cancelled() {
            return; // a signal: the frames not begun are left for a re-run
        }
        in_flight.admit();
        let started = Instant::now();
        let loaded = vkshade::check_scene_file_lights(&entry.scene, || Ok(info.clone()))
            .and_then(|()| Scene::load(&entry.scene))
            .and_then(|scene| load_gbuffer(&mut gbuffers, &scene).map(|g| (scene, g)));
        let message = match loaded {
            Ok((scene, (source, held, gbuffer_reused))) => {
                // Counted per frame even when shared: a bound, not a tally.
                in_flight.hold(held);
                Ok(Loaded {
                    entry,
                    scene,
                    source,
                    held,
                    gbuffer_reused,
                    started,
                    load: started.elapsed(),
                })
            }
            Err(e) => Err((entry, started, e.to_string())),
        };
        if to_shader.send(message).is_err() {
            return; // the shading stage has stopped
        }
    }
}

/// The shading stage's sink: each band to the writer, as it comes.
struct ToWriterSink<'a> {
    to_writer: &'a SyncSender<ToWriter>,
    failed: &'a AtomicBool,
}

impl BandSink for ToWriterSink<'_> {
    fn band(&mut self, y0: u32, band: &Rendered) -> vkshade::Result<()> {
        self.band_owned(y0, band.clone())
    }

    fn band_owned(&mut self, y0: u32, image: Rendered) -> vkshade::Result<()> {
        let stopped = || vkshade::Error::Internal("the frame's writing stopped".into());
        if self.failed.load(Ordering::SeqCst) {
            return Err(stopped());
        }
        self.to_writer
            .send(ToWriter::Band { y0, image })
            .map_err(|_| stopped())
    }
}

pub(super) fn shade_stage(
    shader: &mut GpuShader,
    device: &str,
    options: &RenderOptions,
    from_loader: Receiver<LoadResult>,
    to_writer: SyncSender<ToWriter>,
) {
    let token = crate::signals::token();
    for loaded in from_loader {
        if token.is_cancelled() {
            return;
        }
        let mut f = match loaded {
            Ok(f) => f,
            Err((entry, started, error)) => {
                let failed = ToWriter::Failed {
                    entry,
                    started,
                    error,
                    pixels: 0,
                };
                if to_writer.send(failed).is_err() {
                    return;
                }
                continue;
            }
        };
        let shading = Instant::now();
        let failed = Arc::new(AtomicBool::new(false));
        let start = ToWriter::Start {
            entry: f.entry.clone(),
            info: HeaderInfo {
                device: device.to_string(),
                scene: f.scene.label.clone(),
                max_exponent: f.scene.max_exponent(),
            },
            layout: BandLayout {
                aovs: options.aovs,
                spectrum: f.scene.spectral.as_ref().map(|s| s.wavelengths.centres()),
            },
            size: f.source.size(),
            failed: failed.clone(),
        };
        if to_writer.send(start).is_err() {
            return;
        }
        let mut sink = ToWriterSink {
            to_writer: &to_writer,
            failed: &failed,
        };
        let rendered = shader.render_bands(&f.scene, f.source.as_mut(), &mut sink, options);
        let streamed = f.held == 0;
        // The G-buffer is let go here, before the next is taken (the
        // loader may still hold it, to reuse for the next frame).
        drop(f.source);
        let message = match rendered {
            Ok(stats) => ToWriter::Shaded(Box::new(Shaded {
                lights: f.scene.lights.len(),
                started: f.started,
                load: f.load,
                shade: shading.elapsed(),
                stats,
                gbuffer_reused: f.gbuffer_reused,
                streamed,
                held: f.held,
            })),
            Err(e) => ToWriter::Failed {
                entry: f.entry,
                started: f.started,
                error: e.to_string(),
                pixels: f.held,
            },
        };
        if to_writer.send(message).is_err() {
            return;
        }
    }
}

/// The frame the writer is writing.
struct Writing {
    entry: FrameEntry,
    size: (u32, u32),
    /// `None` once it failed (the first error is kept).
    file: std::result::Result<ExrBandWriter, String>,
    failed: Arc<AtomicBool>,
    /// Time spent writing its bands so far.
    write: Duration,
}

impl Writing {
    fn start(
        entry: FrameEntry,
        (info, exr, layout): (&HeaderInfo, &ExrOutput, &BandLayout),
        size: (u32, u32),
        failed: Arc<AtomicBool>,
    ) -> Writing {
        let started = Instant::now();
        let file = (|| {
            if let Some(dir) = entry.output.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir).map_err(|e| vkshade::Error::io(dir, e))?;
            }
            ExrBandWriter::create(&entry.output, info, exr, size, layout)
        })()
        .map_err(|e| e.to_string());
        let writing = Writing {
            entry,
            size,
            file,
            failed,
            write: started.elapsed(),
        };
        writing.note_failure();
        writing
    }

    fn band(&mut self, y0: u32, image: &Rendered) {
        let started = Instant::now();
        if let Ok(file) = &mut self.file {
            if let Err(e) = file.band(y0, image) {
                self.file = Err(e.to_string());
                self.note_failure();
            }
        }
        self.write += started.elapsed();
    }

    /// Tells the shading stage to stop this frame.
    fn note_failure(&self) {
        if self.file.is_err() {
            self.failed.store(true, Ordering::SeqCst);
        }
    }

    /// The file complete and in place, or why not; and the time spent
    /// writing it.
    fn finish(self) -> Finished {
        let started = Instant::now();
        let done = self
            .file
            .and_then(|f| f.finish().map(|_| ()).map_err(|e| e.to_string()));
        Finished {
            entry: self.entry,
            size: self.size,
            done,
            write: self.write + started.elapsed(),
        }
    }
}

/// A frame's writing, ended.
struct Finished {
    entry: FrameEntry,
    size: (u32, u32),
    done: std::result::Result<(), String>,
    write: Duration,
}

pub(super) fn write_stage(
    from_shader: Receiver<ToWriter>,
    exr: ExrOutput,
    reporter: Reporter,
    in_flight: &InFlight,
) -> (Tally, Reporter) {
    let mut tally = Tally::default();
    let token = crate::signals::token();
    let mut writing: Option<Writing> = None;
    let fail = |tally: &mut Tally, entry: &FrameEntry, started: Instant, error: String| {
        tally.failed += 1;
        let mut line = FrameLine::new(entry, "failed");
        line.wall_time_ms = Some(ms(started.elapsed()));
        line.error = Some(error);
        reporter.line(&line, Some(entry));
    };
    for message in from_shader {
        if token.is_cancelled() {
            break;
        }
        match message {
            ToWriter::Start {
                entry,
                info,
                layout,
                size,
                failed,
            } => {
                writing = Some(Writing::start(entry, (&info, &exr, &layout), size, failed));
            }
            ToWriter::Band { y0, image } => {
                if let Some(w) = writing.as_mut() {
                    w.band(y0, &image);
                }
            }
            ToWriter::Failed {
                entry,
                started,
                error,
                pixels,
            } => {
                in_flight.release(pixels);
                // The writer's own error, where it stopped the frame, says
                // more than the shading's "writing stopped".
                // (An unfinished file, dropped, leaves nothing behind.)
                let error = match writing.take().map(|w| w.file) {
                    Some(Err(why)) => why,
                    _ => error,
                };
                fail(&mut tally, &entry, started, error);
            }
            ToWriter::Shaded(shaded) => {
                in_flight.release(shaded.held);
                let Some(Finished {
                    entry,
                    size: (w, h),
                    done,
                    write,
                }) = writing.take().map(Writing::finish)
                else {
                    continue;
                };
                if let Err(error) = done {
                    fail(&mut tally, &entry, shaded.started, error);
                    continue;
                }
                let Shaded {
                    lights,
                    started,
                    load,
                    shade,
                    stats,
                    gbuffer_reused,
                    streamed,
                    ..
                } = *shaded;
                let mut line = FrameLine::new(&entry, "rendered");
                line.wall_time_ms = Some(ms(started.elapsed()));
                tally.rendered += 1;
                tally.load += load;
                tally.shade += shade;
                tally.write += write;
                tally.device_time_ns += stats.device_time_ns;
                tally.gbuffers_reused += usize::from(gbuffer_reused);
                line.width = Some(w);
                line.height = Some(h);
                line.lights = Some(lights);
                line.bands = Some(stats.bands);
                line.band_rows = Some(stats.band_rows);
                line.gbuffer_reused = Some(gbuffer_reused);
                line.streamed = Some(streamed);
                line.device_time_ms = Some(stats.device_time_ns as f64 * 1e-6);
                line.load_ms = Some(ms(load));
                line.shade_ms = Some(ms(shade));
                line.write_ms = Some(ms(write));
                line.rss_bytes = Some(resident().rss_bytes);
                reporter.line(&line, Some(&entry));
                crate::signals::batch_wrote_frame();
            }
        }
    }
    (tally, reporter)
}
