//! Shading a frame on the GPU, band by band.
//!
//! The frame is shaded in horizontal bands: each band's G-buffer, colour
//! and AOV buffers fit in one binding (lavapipe allows 128 MiB of storage
//! buffer, less than a 4K frame's AOVs) and under a fixed cap, so device
//! memory stays bounded whatever the frame size.
//!
//! A frame is checked and planned first (`plan.rs`: its lights packed,
//! whether it culls, its pipeline, its bands), its lights and materials go
//! up once, then each band goes through the steps of `band.rs`: its
//! G-buffer, its tile lists (built on the host, `cull/`) and the list of
//! its tiles with a covered pixel go up, `shade.comp` shades those tiles,
//! the colour comes back, and the host fills the empty tiles with the
//! background.

use std::collections::HashMap;
use std::sync::Arc;

use bytemuck::Zeroable;

use super::band::{self, Band, Shading};
use super::bindings;
use super::context::Context;
use super::cull::DeviceLists;
use super::frame::{FrameBuffers, Uploads};
use super::limits::LightCounts;
use super::options::{CullMethod, FrameStats, RenderOptions, RenderProgress, timed};
use super::pack;
use super::pipeline::ComputePipeline;
use super::plan::{FramePlan, PipelineKey};
use super::shaders;
use super::submit::Submitter;
use super::types::{GpuAov, ShadeConstants, Texel};
use crate::error::Result;
use crate::gbuffer::{GBuffer, GBufferBands, take_band};
use crate::image::{Aovs, BandSink, Rendered, SpectralImage};
use crate::scene::Scene;

/// A shading pipeline and its buffers, reusable across frames.
pub struct GpuShader {
    // Fields drop in order: buffers and pipelines before the context.
    frame: FrameBuffers,
    /// The device culling's pipeline and buffers.
    device: DeviceLists,
    submit: Submitter,
    /// Made when a frame first needs them.
    pipelines: HashMap<PipelineKey, ComputePipeline>,
    ctx: Arc<Context>,
}

impl Drop for GpuShader {
    fn drop(&mut self) {
        // SAFETY: a render that stopped early (a SIGINT) may have left a
        // submission running that reads the buffers dropped next; waiting
        // for the device first makes their destruction legal. After a
        // timeout nothing is waited for or destroyed (`is_stalled`).
        if self.ctx.is_stalled() {
            return;
        }
        unsafe {
            let _ = self.ctx.device.device_wait_idle();
        }
    }
}

impl GpuShader {
    /// The shading pipelines on `ctx`'s device (compiled by the driver at
    /// the first frame that needs each).
    pub fn new(ctx: &Arc<Context>) -> Result<GpuShader> {
        Ok(GpuShader {
            frame: FrameBuffers::new(),
            device: DeviceLists::new(),
            submit: Submitter::new(ctx)?,
            pipelines: HashMap::new(),
            ctx: ctx.clone(),
        })
    }

    /// Starts device culling's buffers at these rooms: the lists' texels,
    /// the tiles' hits and the split tiles' extra boxes (they grow as a
    /// band needs, running its passes again). For tests of that growth.
    #[doc(hidden)]
    pub fn set_device_list_room(&mut self, texels: u64, hits: u64, boxes: u64) {
        self.device.set_room(texels, hits, boxes);
    }

    /// The device it shades on.
    pub fn context(&self) -> &Arc<Context> {
        &self.ctx
    }

    /// The pixels an invocation shades on this device by default: 8 on a
    /// CPU device, where they share each light's fetch and the loop's
    /// overhead (lavapipe: 1.5x over 1 on unculled points), 1 on a GPU,
    /// where more pixels per invocation only add registers.
    pub fn default_pixels_per_invocation(&self) -> u32 {
        super::plan::default_pixels_per_invocation(&self.ctx.info)
    }

    /// The pipeline for `key`, made when first needed.
    fn pipeline(&mut self, key: PipelineKey) -> Result<&ComputePipeline> {
        if !self.pipelines.contains_key(&key) {
            let push = std::mem::size_of::<ShadeConstants>() as u32;
            let p = ComputePipeline::new::<bindings::Shade>(
                &self.ctx,
                shaders::SHADE,
                push,
                &key.specialization(),
            )?;
            self.pipelines.insert(key, p);
        }
        Ok(&self.pipelines[&key])
    }

    /// Makes the pipeline that `render` will need for `scene` (over a
    /// G-buffer with covered pixels) ahead of the first frame. Optional. (A
    /// CPU driver such as lavapipe still compiles the shader to machine
    /// code at the frame's first dispatch; see `band.rs`'s warm-up.)
    pub fn prepare(&mut self, scene: &Scene, options: &RenderOptions) -> Result<()> {
        let key = FramePlan::key_for(&self.ctx.info, scene, options)?;
        self.pipeline(key)?;
        Ok(())
    }

    /// Shades `g` lit by `scene`. The inputs are checked as the oracle
    /// checks them, and the lights against the device's limits, before
    /// anything goes to the device.
    pub fn render(
        &mut self,
        scene: &Scene,
        g: &GBuffer,
        options: &RenderOptions,
    ) -> Result<(Rendered, FrameStats)> {
        // After a timeout the buffers may still be read by the device;
        // after a cancel, until the submission is settled.
        self.submit.settle(options.timeout)?;
        crate::inputs::check(scene, g)?;
        let mut image = blank_image(scene, g);
        let mut aovs = options
            .aovs
            .then(|| vec![GpuAov::zeroed(); g.pixel_count()]);
        let output = Output::Frame {
            image: &mut image,
            aovs: aovs.as_deref_mut(),
        };
        let stats = self.shade_bands(scene, &mut &*g, output, options, true)?;
        image.aovs = aovs.map(|a| to_aovs(&a));
        Ok((image, stats))
    }

    /// Shades the frame `source` gives, band by band, lit by `scene`, and
    /// hands each band's rows to `sink` as they are shaded: host memory
    /// holds a few bands, not the frame. The scene is checked first, each
    /// band's pixels as they come (an error names the pixel in the frame);
    /// the bands are those [`GpuShader::render`] shades, and their pixels
    /// the same, bit for bit.
    pub fn render_bands(
        &mut self,
        scene: &Scene,
        source: &mut dyn GBufferBands,
        sink: &mut dyn BandSink,
        options: &RenderOptions,
    ) -> Result<FrameStats> {
        self.submit.settle(options.timeout)?;
        crate::inputs::check_scene(scene)?;
        self.shade_bands(scene, source, Output::Sink(sink), options, false)
    }

    /// The steps of a frame: planned (with the first pass over the
    /// G-buffer where it culls), its lights and materials uploaded, then
    /// each band read, shaded and handed to `output`.
    fn shade_bands(
        &mut self,
        scene: &Scene,
        source: &mut dyn GBufferBands,
        mut output: Output<'_>,
        options: &RenderOptions,
        mut checked: bool,
    ) -> Result<FrameStats> {
        LightCounts::of_scene(scene).check(&self.ctx.info)?;
        let (width, height) = source.size();
        let label = source.label().to_string();
        crate::gbuffer::check_size(&label, width, height)?;
        let materials = scene.materials.len();
        let mut progress = RenderProgress {
            band: 0,
            bands: 0,
            window: 0,
            windows: 1,
            first_pass: source.has_first_pass().then_some(0.0),
        };
        let plan = FramePlan::new(
            &self.ctx.info,
            scene,
            (width, height),
            || {
                source.covered_bounds(&mut |done| {
                    if progress.first_pass.is_some() {
                        progress.first_pass = Some(done);
                        if let Some(hook) = &options.progress {
                            hook(&progress);
                        }
                    }
                    crate::cancel::check(options.cancel.as_ref())
                })
            },
            options,
        )?;
        if progress.first_pass.is_some() {
            progress.first_pass = Some(1.0);
        }
        self.pipeline(plan.key)?;
        let mut stats = plan.stats;
        let mut plan = plan;
        timed(&mut stats.pack_time_ns, || {
            self.upload_frame(scene, &mut plan)
        })?;
        stats.cull_method = plan.cull;
        stats.grid_on_device = plan.stats.grid_on_device;
        let band_pixels = plan.band_rows as u64 * width as u64;
        self.frame
            .size_outputs(&self.ctx, band_pixels, options.aovs)?;

        let bands: Vec<Band> = plan
            .bands(height)
            .map(|(y0, rows)| Band { y0, rows })
            .collect();
        progress.bands = bands.len() as u32;
        // The frame's lights and materials go to the device with the first
        // band that is shaded (with device culling, the first band).
        let mut frame_uploaded = false;
        let mut covered = 0u64;
        for band in bands {
            crate::cancel::check(options.cancel.as_ref())?;
            progress.band += 1;
            let pixels = take_band(
                source,
                (width, height),
                (band.y0, band.rows),
                materials,
                &mut checked,
            )?;
            let g = pixels.gbuffer();
            let local = Band {
                y0: pixels.first_row(band.y0),
                rows: band.rows,
            };
            let (tiles, uploaded) = self.shade_band(
                &plan,
                g,
                local,
                !frame_uploaded,
                options,
                (&mut progress, &mut stats),
            )?;
            frame_uploaded |= uploaded;
            stats.bands += 1;
            covered += tiles.covered.iter().map(|&c| c as u64).sum::<u64>();
            // The band's G-buffer is no longer needed.
            drop(pixels);
            let size = (width, band.rows);
            match &mut output {
                Output::Frame { image, aovs } => {
                    let range = band.pixels(width);
                    let n = scene
                        .spectral
                        .as_ref()
                        .map_or(0, |s| s.wavelengths.count as usize);
                    let out = band::BandOut {
                        rgba: &mut image.rgba[range.clone()],
                        aovs: aovs.as_deref_mut().map(|a| &mut a[range.clone()]),
                        values: image
                            .spectrum
                            .as_mut()
                            .map(|s| &mut s.values[range.start * n..range.end * n]),
                    };
                    band::read_back(&mut self.frame, scene, size, &tiles, out)?;
                }
                Output::Sink(sink) => {
                    let mut image = blank(scene, width, band.rows);
                    let mut aovs = options
                        .aovs
                        .then(|| vec![GpuAov::zeroed(); image.pixel_count()]);
                    let out = band::BandOut {
                        rgba: &mut image.rgba,
                        aovs: aovs.as_deref_mut(),
                        values: image.spectrum.as_mut().map(|s| &mut s.values[..]),
                    };
                    band::read_back(&mut self.frame, scene, size, &tiles, out)?;
                    image.aovs = aovs.map(|a| to_aovs(&a));
                    sink.band_owned(band.y0, image)?;
                }
            }
        }
        self.ctx.check_validation()?;

        stats.effective_evaluations = covered * scene.lights.len() as u64;
        Ok(stats)
    }

    /// Uploads one band, builds its lists (on the host or the device, as
    /// the plan says), and shades it (the frame's lights and materials go
    /// up with it on `upload`); returns its tiles, and whether the frame's
    /// lights and materials went up.
    fn shade_band(
        &mut self,
        plan: &FramePlan,
        g: &GBuffer,
        band: Band,
        upload: bool,
        options: &RenderOptions,
        (progress, stats): (&mut RenderProgress, &mut FrameStats),
    ) -> Result<(band::Tiles, bool)> {
        let ctx = &self.ctx;
        let flags = timed(&mut stats.pack_time_ns, || {
            band::upload_pixels(ctx, &mut self.frame, g, band)
        })?;
        let mut uploads = Uploads {
            pixels: true,
            occupied: true,
            frame: upload,
            lists: upload,
        };
        let mut device_listed = None;
        if plan.cull == CullMethod::Device {
            let room = band::host_capacity(ctx, plan, options);
            let size = (g.width, band.rows);
            let measure = options.measure_lists;
            let frame = &self.frame;
            let record_uploads = |cmd| {
                let what = Uploads {
                    pixels: true,
                    frame: upload,
                    ..Uploads::default()
                };
                frame.record_uploads(&ctx.device, cmd, what)
            };
            let inputs = super::cull::BandInputs {
                pixels: &frame.pixels,
                lights: &frame.lights,
                record_uploads: &record_uploads,
                timeout: options.timeout,
                cancel: options.cancel.as_ref(),
            };
            let outcome = self
                .device
                .cull_band(ctx, &self.submit, &inputs, size, room, measure)?;
            stats.cull_device_time_ns += outcome.device_ns;
            stats.cull_grid_device_time_ns += outcome.grid_ns;
            stats.device_time_ns += outcome.device_ns;
            stats.cull_tests += outcome.tests;
            stats.cull_dispatches += outcome.dispatches;
            stats.device_cull_reruns += outcome.reruns;
            // The band's pixels and the frame's data are on the device.
            uploads.pixels = false;
            uploads.frame = false;
            match outcome.listed {
                Some(listed) => device_listed = Some(listed),
                None => stats.device_cull_overflows += 1,
            }
        }
        let tiles = match (device_listed, &plan.grid) {
            (Some(listed), _) => {
                uploads.lists = false;
                band::device_tiles(&mut self.device, plan, g, band, listed, options, stats)?
            }
            (None, Some(grid)) => {
                uploads.lists = true;
                // Binned now where the device's lists fell through.
                let host = timed(&mut stats.cull_time_ns, || grid.host());
                let lists = band::Lists::Host(host);
                band::tile_lists(ctx, &mut self.frame, plan, lists, g, band, options, stats)?
            }
            (None, None) => {
                let lists = band::Lists::None;
                band::tile_lists(ctx, &mut self.frame, plan, lists, g, band, options, stats)?
            }
        };
        let push = timed(&mut stats.pack_time_ns, || {
            band::prepare(ctx, &mut self.frame, plan, band, g, &tiles, flags)
        })?;
        if tiles.occupied.is_empty() {
            progress.tell(1, 1, options);
            return Ok((tiles, !uploads.frame && upload));
        }
        let shading = Shading {
            ctx,
            frame: &self.frame,
            submit: &self.submit,
            pipeline: &self.pipelines[&plan.key],
            device: Some(&self.device),
        };
        let pixels = band.rows as u64 * g.width as u64;
        shading.submit(
            plan, push, &tiles, pixels, uploads, options, progress, stats,
        )?;
        Ok((tiles, upload))
    }

    /// Fills the frame's light and material buffers (copied to the device
    /// with the first band), the spectral ones (placeholders in an RGB
    /// frame), and placeholder lists for a frame that does not cull.
    /// A frame whose grid does not fit the device's culling buffers culls
    /// on the host instead (`plan.cull` says so).
    fn upload_frame(&mut self, scene: &Scene, plan: &mut FramePlan) -> Result<()> {
        let ctx = &self.ctx;
        self.frame.lights.fill(ctx, &plan.lights.texels)?;
        self.frame
            .materials
            .fill(ctx, &pack::frame::materials(scene))?;
        match &scene.spectral {
            Some(spectral) => {
                let t = plan.key.spectrum_texels as usize;
                let spectra = pack::spectral::light_spectra(spectral, t);
                self.frame.light_spectra.fill(ctx, &spectra)?;
                let constants = pack::spectral::constants(scene, spectral, t);
                self.frame.spectral_data.fill(ctx, &constants)?;
            }
            None => {
                self.frame.light_spectra.fill(ctx, &[Texel::default()])?;
                self.frame.spectral_data.fill(ctx, &[Texel::default()])?;
            }
        }
        if plan.grid.is_none() {
            self.frame.no_lists(ctx)?;
        }
        if let (CullMethod::Device, Some(grid)) = (plan.cull, &plan.grid) {
            let on_device = plan.stats.grid_on_device;
            if !self
                .device
                .prepare_frame(ctx, grid, &plan.lights, on_device)?
            {
                plan.cull = CullMethod::Host;
                plan.stats.grid_on_device = false;
            }
        }
        Ok(())
    }
}

/// Where a frame's shaded bands go: into the frame's image (and its
/// AOVs), or to a sink band by band.
enum Output<'a> {
    Frame {
        image: &'a mut Rendered,
        aovs: Option<&'a mut [GpuAov]>,
    },
    Sink(&'a mut dyn BandSink),
}

/// The AOVs the device wrote, as an image's.
fn to_aovs(a: &[GpuAov]) -> Aovs {
    Aovs {
        ambient: a.iter().map(|p| p.ambient).collect(),
        diffuse: a.iter().map(|p| p.diffuse).collect(),
        specular: a.iter().map(|p| p.specular).collect(),
        lightcount: a.iter().map(|p| p.lightcount).collect(),
    }
}

/// The frame's image before any band: zeros, with room for a spectral
/// frame's band values.
fn blank_image(scene: &Scene, g: &GBuffer) -> Rendered {
    blank(scene, g.width, g.height)
}

/// An image `width × height` of zeros, with room for a spectral frame's
/// band values.
fn blank(scene: &Scene, width: u32, height: u32) -> Rendered {
    let pixels = width as usize * height as usize;
    Rendered {
        width,
        height,
        rgba: vec![[0.0; 4]; pixels],
        aovs: None,
        spectrum: scene.spectral.as_ref().map(|s| SpectralImage {
            wavelengths_nm: s.wavelengths.centres(),
            values: vec![0.0; pixels * s.wavelengths.count as usize],
        }),
    }
}
