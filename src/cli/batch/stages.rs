//! The batch's three stages, each on its own thread: loading (scene and
//! G-buffer), shading on the device, and writing (EXR and every report),
//! and the messages that pass between them.

use std::sync::Arc;
use std::sync::mpsc::{Receiver, SyncSender};
use std::time::{Duration, Instant};

use crate::batch::GBufferCache;
use crate::batch::{FrameEntry, InFlight, resident};
use crate::gbuffer::{GBuffer, GBufferBands};
use crate::gpu::{GpuShader, RenderOptions};
use crate::image::{self, ExrOutput, HeaderInfo, Rendered};
use crate::scene::Scene;
use anyhow::Result;

use super::report::{FrameLine, Reporter, Tally, ms};

/// A frame read and checked, ready to shade.
pub(super) struct Loaded {
    pub(super) entry: FrameEntry,
    pub(super) scene: Scene,
    pub(super) gbuffer: Input,
    /// The previous frame's G-buffer, not loaded again.
    pub(super) gbuffer_reused: bool,
    pub(super) started: Instant,
    pub(super) load: Duration,
}

/// What the shading stage hands the writer (a `Done` is the large case and
/// the common one: boxing it would only add an allocation a frame).
#[allow(clippy::large_enum_variant)]
pub(super) enum Shaded {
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
        /// Written already, band by band, in this long (`image` then holds
        /// its size alone).
        streamed: Option<Duration>,
    },
    Failed {
        entry: FrameEntry,
        started: Instant,
        error: String,
        /// Pixels it held in flight (0 if it never loaded).
        pixels: u64,
    },
}

/// A frame's G-buffer: loaded whole (and perhaps shared with the frames
/// before), or, for a large frame read from a file, opened to be read band
/// by band while it shades (docs/batch.md).
pub(super) enum Input {
    Whole(Arc<GBuffer>),
    Bands(Box<dyn GBufferBands + Send>),
}

impl Input {
    /// The pixels it holds in memory.
    fn held_pixels(&self) -> u64 {
        match self {
            Input::Whole(g) => g.pixel_count() as u64,
            Input::Bands(_) => 0,
        }
    }
}

/// Frames of at least this many pixels whose G-buffer is an EXR file go
/// band by band: read, shaded and written a band at a time in the shading
/// stage, holding a few bands rather than the frame.
pub(super) const STREAMED_PIXELS: u64 = 16 << 20;

/// [`STREAMED_PIXELS`], or `VKSHADE_BATCH_STREAMED_PIXELS` where set (so
/// that tests can stream small frames).
fn streamed_pixels() -> u64 {
    std::env::var("VKSHADE_BATCH_STREAMED_PIXELS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(STREAMED_PIXELS)
}

/// The G-buffer of `scene`: opened for bands when it is a large file,
/// else loaded whole through the cache; and whether it was the last one.
fn load_gbuffer(gbuffers: &mut GBufferCache, scene: &Scene) -> crate::Result<(Input, bool)> {
    if let crate::scene::GBufferSource::Exr { .. } = &scene.gbuffer {
        let bands = GBuffer::bands_for_scene(scene, &super::super::exr_limits())?;
        let (w, h) = bands.size();
        if w as u64 * h as u64 >= streamed_pixels() {
            return Ok((Input::Bands(bands), false));
        }
    }
    let (g, reused) = gbuffers.load(scene)?;
    Ok((Input::Whole(g), reused))
}

pub(super) type LoadResult = Result<Loaded, (FrameEntry, Instant, String)>;

/// Loads each frame's scene and G-buffer; a scene whose lights (or their
/// spectra) would not fit the device (`info`) fails before its light
/// sets are generated.
pub(super) fn load_stage(
    frames: Vec<FrameEntry>,
    to_shader: SyncSender<LoadResult>,
    in_flight: &InFlight,
    info: &crate::gpu::DeviceInfo,
) {
    let mut gbuffers = GBufferCache::default();
    for entry in frames {
        if crate::cancel::requested().is_some() {
            return; // a signal: the frames not begun are left for a re-run
        }
        in_flight.admit();
        let started = Instant::now();
        let loaded = crate::gpu::check_scene_file_lights(&entry.scene, || Ok(info.clone()))
            .and_then(|()| Scene::load(&entry.scene))
            .and_then(|scene| load_gbuffer(&mut gbuffers, &scene).map(|g| (scene, g)));
        let message = match loaded {
            Ok((scene, (gbuffer, gbuffer_reused))) => Ok({
                if !gbuffer_reused {
                    super::super::note_view_layer(&scene);
                }
                // Counted per frame even when shared: a bound, not a tally.
                in_flight.hold(gbuffer.held_pixels());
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

pub(super) fn shade_stage(
    shader: &mut GpuShader,
    device: &str,
    (options, exr): (&RenderOptions, &ExrOutput),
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
            Ok(mut f) => {
                let shading = Instant::now();
                let info = HeaderInfo {
                    device: device.to_string(),
                    scene: f.scene.label.clone(),
                    max_exponent: f.scene.max_exponent(),
                };
                let pixels = f.gbuffer.held_pixels();
                let rendered = match &mut f.gbuffer {
                    Input::Whole(g) => shader
                        .render(&f.scene, g, options)
                        .map(|(image, stats)| (image, stats, None)),
                    Input::Bands(source) => stream_frame(
                        shader,
                        (&f.scene, &f.entry),
                        source.as_mut(),
                        &info,
                        (options, exr),
                    ),
                };
                match rendered {
                    Ok((image, stats, streamed)) => Shaded::Done {
                        info,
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
                        streamed,
                    },
                    Err(e) => Shaded::Failed {
                        entry: f.entry,
                        started: f.started,
                        error: e.to_string(),
                        pixels,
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

/// Shades a frame band by band from `source` straight into its EXR; the
/// image returned holds the frame's size alone, with the time spent
/// writing.
fn stream_frame(
    shader: &mut GpuShader,
    (scene, entry): (&Scene, &FrameEntry),
    source: &mut dyn GBufferBands,
    info: &HeaderInfo,
    (options, exr): (&RenderOptions, &ExrOutput),
) -> crate::Result<(Rendered, crate::gpu::FrameStats, Option<Duration>)> {
    if let Some(dir) = entry.output.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| crate::Error::io(dir, e))?;
    }
    let (width, height) = source.size();
    let layout = image::BandLayout {
        aovs: options.aovs,
        spectrum: scene.spectral.as_ref().map(|s| s.bands.centres()),
    };
    let mut writer =
        image::ExrBandWriter::create(&entry.output, info, exr, (width, height), &layout)?;
    let stats = shader.render_bands(scene, source, &mut writer, options)?;
    let finishing = Instant::now();
    writer.finish()?;
    let image = Rendered {
        width,
        height,
        rgba: Vec::new(),
        aovs: None,
        spectrum: None,
    };
    Ok((image, stats, Some(finishing.elapsed())))
}

pub(super) fn write_frame(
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

pub(super) fn write_stage(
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
                streamed,
            } => {
                let writing = Instant::now();
                if !aovs {
                    image.aovs = None;
                }
                let (written, write) = match streamed {
                    Some(write) => (Ok(()), write),
                    None => (write_frame(&entry, &image, &info, &exr), writing.elapsed()),
                };
                let (w, h) = (image.width, image.height);
                drop(image);
                in_flight.release(if streamed.is_some() {
                    0
                } else {
                    w as u64 * h as u64
                });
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
                        line.streamed = Some(streamed.is_some());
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
                        line.error = Some(super::super::message(&e));
                    }
                }
                reporter.line(&line, Some(&entry));
                if line.status == "rendered" {
                    super::super::signals::batch_wrote_frame();
                }
            }
        }
    }
    (tally, reporter)
}
