//! Shading a frame on the GPU, band by band.
//!
//! The frame is shaded in horizontal bands: each band's G-buffer, colour
//! and AOV buffers fit in one binding (lavapipe allows 128 MiB of storage
//! buffer, less than a 4K frame's AOVs) and under a fixed cap, so device
//! memory stays bounded whatever the frame size.
//!
//! A frame is planned first (`plan.rs`: its lights packed, whether it
//! culls, its pipeline), its lights and materials go up once, then each
//! band is one submission: its G-buffer, its tile lists (built on the host,
//! `cull.rs`) and the list of its tiles with a covered pixel go up,
//! `shade.comp` shades those tiles, the colour comes back, and the host
//! fills the empty tiles with the background.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

use ash::vk;
use bytemuck::Zeroable;

use super::bindings;
use super::buffer::{DeviceBuffer, human_bytes};
use super::context::Context;
use super::cull::{TileLists, covered_per_tile};
use super::frame::FrameBuffers;
use super::pipeline::ComputePipeline;
use super::plan::{FramePlan, PipelineKey};
use super::shaders;
use super::submit::Submitter;
use super::types::{
    FLAG_ALBEDO, FLAG_FIRST_WINDOW, FLAG_GLOSS, FLAG_LAST_WINDOW, GpuAov, GpuMaterial, GpuPixel,
    GpuSums, INTERLEAVE, ShadeConstants, TEXEL_BYTES, TILE, Texel, light_texels,
};
use crate::error::{Error, Result};
use crate::gbuffer::GBuffer;
use crate::image::{Aovs, Rendered};
use crate::scene::Scene;

/// The most bytes one band's largest buffer may take.
pub const BAND_BYTES_CAP: u64 = 128 << 20;

/// Light pairs one shading dispatch applies to a pixel at most: lavapipe
/// stops any shader loop after 65535 iterations (silently), counted over
/// all loops of an invocation group, so longer sequences are split over
/// several dispatches that carry partial sums. Each pair is one iteration;
/// the loops' own overhead is a handful more.
const PAIRS_PER_DISPATCH: u32 = 16384;

/// Whether a frame's ranged lights are culled per tile.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Culling {
    /// Cull when the frame has at least
    /// [`AUTO_CULLING_MIN_LIGHTS`](super::AUTO_CULLING_MIN_LIGHTS) ranged
    /// lights.
    #[default]
    Auto,
    /// Cull whenever the frame has a ranged light.
    On,
    /// Apply every light to every pixel.
    Off,
}

/// Where a frame's shading stands: told to a [`ProgressHook`] after each
/// light window of each band (a band's light loop is cut into windows of
/// at most 16384 light pairs, one submission each).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RenderProgress {
    /// The band in progress, from 1.
    pub band: u32,
    /// The frame's bands.
    pub bands: u32,
    /// The light windows of this band shaded so far.
    pub window: u32,
    /// This band's light windows.
    pub windows: u32,
}

impl RenderProgress {
    /// The part of the frame shaded, from 0 to 1 (bands count alike).
    pub fn fraction(&self) -> f64 {
        let band = self.window as f64 / self.windows.max(1) as f64;
        ((self.band.max(1) - 1) as f64 + band) / self.bands.max(1) as f64
    }

    /// Whether this is the frame's last report.
    pub fn is_done(&self) -> bool {
        self.band == self.bands && self.window == self.windows
    }
}

/// Called with the frame's [`RenderProgress`] after each light window of
/// each band, from the thread that renders.
pub type ProgressHook = std::sync::Arc<dyn Fn(&RenderProgress) + Send + Sync>;

/// How [`GpuShader::render`] shades a frame.
#[derive(Clone)]
pub struct RenderOptions {
    /// Also produce the separated components.
    pub aovs: bool,
    /// Rows per band, at most; `None` lets the device's limits decide.
    pub band_rows: Option<u32>,
    /// How long one dispatch may take before the render fails.
    pub timeout: Duration,
    /// Cull lights that have a range per tile (exact either way).
    pub culling: Culling,
    /// The most light-list entries the tiles' own lists may use in one
    /// band; beyond it the tiles with the longest lists take every ranged
    /// light instead. `None`: as many as one texel buffer holds.
    pub max_list_entries: Option<u64>,
    /// Pixels one invocation shades (1, 2, 4 or 8); `None`: the device's
    /// choice ([`GpuShader::default_pixels_per_invocation`]).
    pub pixels_per_invocation: Option<u32>,
    /// Told of each light window of each band as it completes, for a
    /// progress display.
    pub progress: Option<ProgressHook>,
}

impl std::fmt::Debug for RenderOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RenderOptions")
            .field("aovs", &self.aovs)
            .field("band_rows", &self.band_rows)
            .field("timeout", &self.timeout)
            .field("culling", &self.culling)
            .field("max_list_entries", &self.max_list_entries)
            .field("pixels_per_invocation", &self.pixels_per_invocation)
            .field("progress", &self.progress.as_ref().map(|_| "hook"))
            .finish()
    }
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            aovs: false,
            band_rows: None,
            timeout: Duration::from_secs(600),
            culling: Culling::Auto,
            max_list_entries: None,
            pixels_per_invocation: None,
            progress: None,
        }
    }
}

/// Timings and counts of one frame.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct FrameStats {
    /// Device time of all dispatches, from timestamp queries.
    pub device_time_ns: u64,
    /// Host time spent building the light grid and the tile lists.
    pub cull_time_ns: u64,
    /// Dispatches the frame was cut into, to stay within the device's
    /// limits.
    pub bands: u32,
    /// Whether the frame culled its ranged lights.
    pub culled: bool,
    /// Pixels an invocation shaded.
    pub pixels_per_invocation: u32,
    /// Light evaluations the shader did: for each covered pixel, the
    /// lights it looped over.
    pub light_evaluations: u64,
    /// Lights × covered pixels: what an unculled shader would do.
    pub effective_evaluations: u64,
    /// Tiles whose list did not fit and that applied every ranged light.
    pub fallback_tiles: u64,
    /// The most dispatches one band's light loop was split into (past
    /// the shader's loop budget of 16,384 light pairs a dispatch).
    pub light_windows: u32,
}

/// Checks, before any light is generated or uploaded, that `points` point
/// lights, `spots` spot lights and `directional` directional lights fit
/// the device's light buffer, one texel buffer. The error gives the limit.
pub fn check_light_count(ctx: &Context, points: u64, spots: u64, directional: u64) -> Result<()> {
    let texels = light_texels(points, spots, directional);
    let limit = ctx.info.max_texel_buffer_elements;
    if texels > limit {
        let count = points + spots + directional;
        return Err(Error::limit(
            format!(
                "{count} lights need {texels} texels ({}) for the light buffer, more than the \
                 device's maxTexelBufferElements of {limit} (at most {} point lights)",
                human_bytes(texels * TEXEL_BYTES),
                limit.saturating_sub(light_texels(0, 0, 0)) / 2
            ),
            texels,
            limit,
        ));
    }
    Ok(())
}

/// A shading pipeline and its buffers, reusable across frames.
pub struct GpuShader {
    // Fields drop in order: buffers and pipelines before the context.
    frame: FrameBuffers,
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

/// One band of a frame: rows `y0..y0 + rows`, and per tile its covered
/// pixels.
struct Band {
    y0: u32,
    rows: u32,
    covered: Vec<u32>,
}

impl Band {
    fn pixels(&self, width: u32) -> std::ops::Range<usize> {
        let start = self.y0 as usize * width as usize;
        start..start + self.rows as usize * width as usize
    }
}

impl GpuShader {
    /// The shading pipelines on `ctx`'s device (compiled by the driver at
    /// the first frame that needs each).
    pub fn new(ctx: &Arc<Context>) -> Result<GpuShader> {
        Ok(GpuShader {
            frame: FrameBuffers::new(),
            submit: Submitter::new(ctx)?,
            pipelines: HashMap::new(),
            ctx: ctx.clone(),
        })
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
        if self.ctx.info.device_type == "CPU" {
            8
        } else {
            1
        }
    }

    /// Rows per band for an RGB frame `width` wide.
    pub fn band_rows(&self, width: u32, height: u32, options: &RenderOptions) -> u32 {
        self.band_rows_for(width, height, options, 0)
    }

    /// Rows per band for a frame `width` wide whose spectra take
    /// `band_texels` texels (0: RGB).
    fn band_rows_for(
        &self,
        width: u32,
        height: u32,
        options: &RenderOptions,
        band_texels: u32,
    ) -> u32 {
        // The largest per-pixel buffers: the G-buffer and the partial sums
        // (32 bytes), and the AOVs (48) when asked for.
        let per_pixel = if options.aovs {
            std::mem::size_of::<GpuAov>()
        } else {
            std::mem::size_of::<GpuPixel>().max(std::mem::size_of::<GpuSums>())
        } as u64;
        // A spectral band's partial sums: two spectra of `band_texels`.
        let per_pixel = per_pixel.max(2 * band_texels as u64 * TEXEL_BYTES);
        let cap = self.ctx.info.max_storage_buffer_range.min(BAND_BYTES_CAP);
        let rows = (cap / (per_pixel * width as u64)).max(1) as u32;
        // A band's tiles, rounded up to whole INTERLEAVE runs, are one
        // dispatch's workgroups: within maxComputeWorkGroupCount[0]
        // (65535 on most devices: a 16384-wide band is at most 248 rows).
        let groups = self.ctx.info.max_compute_workgroup_count[0] / INTERLEAVE * INTERLEAVE;
        let tile_rows = (groups / width.div_ceil(TILE)).max(1);
        let rows = rows.min(tile_rows * TILE);
        let rows = options.band_rows.map_or(rows, |r| r.clamp(1, rows));
        rows.min(height)
    }

    /// The pipeline for `key`, made when first needed.
    fn pipeline(&mut self, key: PipelineKey) -> Result<&ComputePipeline> {
        if !self.pipelines.contains_key(&key) {
            let push = std::mem::size_of::<ShadeConstants>() as u32;
            // Specialisation constants 0 to 6 of shade.comp.
            let constants = [
                key.specular_model,
                key.pixels_per_invocation,
                key.loops,
                TILE / key.pixels_per_invocation,
                u32::from(key.aovs),
                u32::from(key.aovs),
                key.band_texels,
            ];
            let p = ComputePipeline::new::<bindings::Shade>(
                &self.ctx,
                shaders::SHADE,
                push,
                &constants,
            )?;
            self.pipelines.insert(key, p);
        }
        Ok(&self.pipelines[&key])
    }

    /// Makes the pipeline that `render` will need for `scene` (over a
    /// G-buffer with covered pixels) ahead of the first frame. Optional. (A
    /// CPU driver such as lavapipe still compiles the shader to machine
    /// code at the frame's first dispatch; see `record_warm_up`.)
    pub fn prepare(&mut self, scene: &Scene, options: &RenderOptions) -> Result<()> {
        let px = self.pixels_per_invocation(options, scene)?;
        self.pipeline(FramePlan::key_for(scene, options, px))?;
        Ok(())
    }

    /// The pixels an invocation shades: as asked, or the device's choice,
    /// which a spectral frame lowers until `px × band texels ≤ 18`: each
    /// pixel keeps two sums per band texel, and lavapipe's compile time
    /// grows with their number (36 bands: 2 pixels, about 2 s to compile;
    /// 4 pixels take 7 s for 1.4× the speed, docs/performance.md).
    fn pixels_per_invocation(&self, options: &RenderOptions, scene: &Scene) -> Result<u32> {
        let t = super::plan::band_texels(scene);
        let px = options.pixels_per_invocation.unwrap_or_else(|| {
            let px = self.default_pixels_per_invocation();
            if t == 0 {
                px
            } else {
                [8, 4, 2, 1]
                    .into_iter()
                    .find(|&p| p <= px && p * t <= 18)
                    .unwrap_or(1)
            }
        });
        if ![1, 2, 4, 8].contains(&px) {
            return Err(Error::Internal(format!(
                "pixels per invocation must be 1, 2, 4 or 8, not {px}"
            )));
        }
        Ok(px)
    }

    /// Shades `g` lit by `scene`.
    pub fn render(
        &mut self,
        scene: &Scene,
        g: &GBuffer,
        options: &RenderOptions,
    ) -> Result<(Rendered, FrameStats)> {
        // After a timeout the buffers may still be read by the device.
        self.ctx.check_not_stalled()?;
        check_inputs(scene, g)?;
        let px = self.pixels_per_invocation(options, scene)?;
        let mut plan = FramePlan::new(scene, g, options, px);
        self.pipeline(plan.key)?;
        self.upload_frame(scene, &plan)?;
        let band_texels = plan.key.band_texels;
        let band_rows = self.band_rows_for(g.width, g.height, options, band_texels);
        let band_pixels = band_rows as u64 * g.width as u64;
        self.frame
            .size_outputs(&self.ctx, band_pixels, options.aovs)?;

        let mut image = Rendered {
            width: g.width,
            height: g.height,
            rgba: vec![[0.0; 4]; g.pixel_count()],
            aovs: None,
            spectrum: scene
                .spectral
                .as_ref()
                .map(|s| crate::image::SpectralImage {
                    bands_nm: s.bands.centres(),
                    values: vec![0.0; g.pixel_count() * s.bands.count as usize],
                }),
        };
        let mut aovs = options
            .aovs
            .then(|| vec![GpuAov::zeroed(); g.pixel_count()]);
        let mut stats = plan.stats;
        let mut y0 = 0;
        let mut progress = RenderProgress {
            band: 0,
            bands: g.height.div_ceil(band_rows.max(1)),
            window: 0,
            windows: 1,
        };
        while y0 < g.height {
            crate::cancel::check()?;
            let rows = band_rows.min(g.height - y0);
            progress.band += 1;
            let band =
                self.shade_band(g, &mut plan, options, (y0, rows), &mut progress, &mut stats)?;
            self.read_band(scene, g, &band, &mut image, aovs.as_deref_mut())?;
            y0 += rows;
        }
        self.ctx.check_validation()?;

        let covered = (0..g.pixel_count())
            .filter(|&i| !g.is_empty_pixel(i))
            .count() as u64;
        stats.effective_evaluations = covered * scene.lights.len() as u64;
        image.aovs = aovs.map(|a| Aovs {
            ambient: a.iter().map(|p| p.ambient).collect(),
            diffuse: a.iter().map(|p| p.diffuse).collect(),
            specular: a.iter().map(|p| p.specular).collect(),
            lightcount: a.iter().map(|p| p.lightcount).collect(),
        });
        Ok((image, stats))
    }

    /// Fills the frame's light and material buffers (copied to the device
    /// with the first band), and placeholders for lists it will not use.
    fn upload_frame(&mut self, scene: &Scene, plan: &FramePlan) -> Result<()> {
        let ctx = &self.ctx;
        self.frame.lights.fill(ctx, &plan.lights.texels)?;
        let materials: Vec<GpuMaterial> = scene
            .materials
            .iter()
            .map(|m| GpuMaterial::pack(m, scene.ambient))
            .collect();
        self.frame.materials.fill(ctx, &materials)?;
        match &scene.spectral {
            Some(spectral) => {
                let t = plan.key.band_texels as usize;
                self.frame.light_spectra.fill(
                    ctx,
                    &spectral_texels(spectral.lights.iter().map(|l| &l[..]), t),
                )?;
                self.frame
                    .spectral_data
                    .fill(ctx, &spectral_constants(scene, spectral, t))?;
            }
            None => {
                self.frame.light_spectra.fill(ctx, &[Texel::default()])?;
                self.frame.spectral_data.fill(ctx, &[Texel::default()])?;
            }
        }
        if plan.grid.is_none() {
            self.frame.no_lists(ctx)?;
        }
        Ok(())
    }

    /// Shades rows `y0..y0 + rows`: packs the band's G-buffer, builds its
    /// lists when the frame culls, and shades its tiles with a covered
    /// pixel, one submission per light window (so that progress is told
    /// and a cancel noticed between them; the partial sums stay on the
    /// device).
    fn shade_band(
        &mut self,
        g: &GBuffer,
        plan: &mut FramePlan,
        options: &RenderOptions,
        (y0, rows): (u32, u32),
        progress: &mut RenderProgress,
        stats: &mut FrameStats,
    ) -> Result<Band> {
        let ctx = self.ctx.clone();
        let pixels = rows as u64 * g.width as u64;
        let texels = self.frame.pixels.reserve(&ctx, 2 * pixels)?;
        GpuPixel::pack_into(g, (y0 * g.width) as usize, bytemuck::cast_slice_mut(texels));
        let color_flags = self.upload_colors(g, y0, pixels)?;
        plan.push.flags = (plan.push.flags & !(FLAG_ALBEDO | FLAG_GLOSS)) | color_flags;

        // Lights the tiles' own lists may hold: at most three texels each,
        // in one texel buffer that may also hold the list of every ranged
        // light.
        let list_capacity = options.max_list_entries.unwrap_or(u64::MAX).min(
            (ctx.info.max_texel_buffer_elements / 3)
                .saturating_sub(plan.lights.ranged() as u64 + 2),
        );
        let mut sequence = plan.every_pixel_pairs;
        let covered = match &plan.grid {
            Some(grid) => {
                let started = Instant::now();
                let lists = TileLists::build(grid, &plan.lights, g, y0, rows, list_capacity);
                self.frame.tile_info.fill(&ctx, &lists.tiles)?;
                let texels = self
                    .frame
                    .tile_lights
                    .reserve(&ctx, lists.texel_count() as u64)?;
                lists.write_texels(&plan.lights, bytemuck::cast_slice_mut(texels));
                stats.cull_time_ns += started.elapsed().as_nanos() as u64;
                sequence += lists.longest_pairs;
                let covered: u64 = lists.covered.iter().map(|&c| c as u64).sum();
                stats.light_evaluations +=
                    lists.listed_evaluations + covered * plan.every_pixel_lights as u64;
                stats.fallback_tiles += lists.fallback_tiles;
                lists.covered
            }
            None => {
                let covered = covered_per_tile(g, y0, rows);
                let sum: u64 = covered.iter().map(|&c| c as u64).sum();
                stats.light_evaluations += sum * plan.every_pixel_lights as u64;
                covered
            }
        };
        // Only tiles with a covered pixel are shaded; `read_band` fills
        // the rest with the background.
        let occupied: Vec<u32> = (0..covered.len() as u32)
            .filter(|&t| covered[t as usize] > 0)
            .collect();
        self.frame.occupied.fill(&ctx, &occupied)?;
        let windows = sequence.div_ceil(PAIRS_PER_DISPATCH).max(1);
        stats.light_windows = stats.light_windows.max(windows);
        self.frame.size_partial(&ctx, pixels, windows)?;
        self.frame
            .size_spectral(&ctx, pixels, plan.key.band_texels, windows)?;
        stats.bands += 1;
        let tell = |progress: &mut RenderProgress, window: u32, windows: u32| {
            (progress.window, progress.windows) = (window, windows);
            if let Some(hook) = &options.progress {
                hook(progress);
            }
        };
        if occupied.is_empty() {
            tell(progress, 1, 1);
            return Ok(Band { y0, rows, covered });
        }

        let push = &mut plan.push;
        push.rows = rows;
        push.tiles_x = g.width.div_ceil(TILE);
        push.tile_count = occupied.len() as u32;
        push.tile_stride = push.tile_count.div_ceil(INTERLEAVE);
        self.pipelines[&plan.key].bind(&self.frame.bindings()?)?;
        let s = &self.submit;
        for w in 0..windows {
            if w > 0 {
                crate::cancel::check()?;
            }
            // `begin` orders this submission after the last one: a window
            // reads the sums the one before wrote.
            s.begin()?;
            if w == 0 {
                let first = !plan.uploaded;
                plan.uploaded = true;
                let lists = plan.grid.is_some() || first;
                if self.frame.record_uploads(&ctx.device, s.cmd, first, lists) {
                    s.barrier(
                        vk::PipelineStageFlags::TRANSFER,
                        vk::AccessFlags::TRANSFER_WRITE,
                        vk::PipelineStageFlags::COMPUTE_SHADER,
                        vk::AccessFlags::SHADER_READ,
                    );
                }
                self.record_warm_up(plan.key);
            }
            s.timestamp(0);
            self.record_window(plan.key, push, sequence, (w, windows));
            s.timestamp(1);
            if w + 1 == windows {
                let outputs = self
                    .frame
                    .outputs(pixels, options.aovs, plan.key.band_texels)?;
                for (buffer, bytes) in outputs {
                    self.record_download(buffer, bytes);
                }
            }
            stats.device_time_ns +=
                s.submit_and_wait("the shading dispatch", options.timeout, 2)?[0];
            tell(progress, w + 1, windows);
        }
        Ok(Band { y0, rows, covered })
    }

    /// Copies a shaded band's colour (and AOVs, and band values) into the
    /// frame's, and fills its empty tiles with the background.
    fn read_band(
        &mut self,
        scene: &Scene,
        g: &GBuffer,
        band: &Band,
        image: &mut Rendered,
        aovs: Option<&mut [GpuAov]>,
    ) -> Result<()> {
        let range = band.pixels(g.width);
        let count = range.len();
        let band_rgba = &mut image.rgba[range.clone()];
        band_rgba.copy_from_slice(self.frame.color(count)?);
        let mut band_aovs = match aovs {
            Some(out) => {
                let band = &mut out[range.clone()];
                band.copy_from_slice(self.frame.aovs(count)?);
                Some(band)
            }
            None => None,
        };
        let mut band_values = match (&mut image.spectrum, &scene.spectral) {
            (Some(out), Some(spectral)) => {
                let n = spectral.bands.count as usize;
                let t = n.div_ceil(4);
                let texels = self.frame.spectrum(count * t)?;
                let values = &mut out.values[range.start * n..range.end * n];
                for (pixel, texels) in values.chunks_exact_mut(n).zip(texels.chunks_exact(t)) {
                    let flat: &[f32] = bytemuck::cast_slice(texels);
                    pixel.copy_from_slice(&flat[..n]);
                }
                Some((values, &spectral.background))
            }
            _ => None,
        };
        let bg = scene.background.as_vec3();
        let background = [bg.x, bg.y, bg.z, 0.0];
        for_each_empty_tile_pixel(&band.covered, g.width, band.rows, |i| {
            band_rgba[i] = background;
            if let Some(a) = band_aovs.as_mut() {
                a[i] = GpuAov::zeroed();
            }
            if let Some((values, bg)) = band_values.as_mut() {
                let n = bg.len();
                for (v, b) in values[i * n..(i + 1) * n].iter_mut().zip(bg.iter()) {
                    *v = *b as f32;
                }
            }
        });
        Ok(())
    }

    /// Records a dispatch over no tile. A CPU driver such as lavapipe
    /// compiles a shader (for the state it is bound with) when it first
    /// runs, not when its pipeline is made: hundreds of milliseconds for
    /// this one, which belong before the timestamps, not in the shading
    /// time. Elsewhere it costs one empty workgroup.
    fn record_warm_up(&self, key: PipelineKey) {
        let push = ShadeConstants::zeroed(); // tile_count 0: returns at once
        self.pipelines[&key].record_dispatch(self.submit.cmd, bytemuck::bytes_of(&push), [1, 1, 1]);
    }

    /// Writes the band's per-pixel colours (`pixels` from row `y0`), two
    /// texels a pixel, or a zero placeholder if the G-buffer has none;
    /// returns the flags that say which the band has.
    fn upload_colors(&mut self, g: &GBuffer, y0: u32, pixels: u64) -> Result<u32> {
        let flags = if g.albedo.is_some() { FLAG_ALBEDO } else { 0 }
            | if g.gloss.is_some() { FLAG_GLOSS } else { 0 };
        if flags == 0 {
            self.frame
                .colors
                .fill(&self.ctx, &[super::types::Texel::default()])?;
            return Ok(0);
        }
        let texels = self.frame.colors.reserve(&self.ctx, 2 * pixels)?;
        let texels: &mut [[f32; 4]] = bytemuck::cast_slice_mut(texels);
        let start = (y0 * g.width) as usize;
        use rayon::prelude::*;
        texels.par_chunks_mut(2).enumerate().for_each(|(k, pair)| {
            let i = start + k;
            let rgb = |c: &Option<Vec<[f32; 3]>>| {
                c.as_ref()
                    .map_or([0.0; 4], |c| [c[i][0], c[i][1], c[i][2], 0.0])
            };
            pair[0] = rgb(&g.albedo);
            pair[1] = rgb(&g.gloss);
        });
        Ok(flags)
    }

    /// Records window `w` of a band's `windows`: the dispatch that applies
    /// light pairs `w × PAIRS_PER_DISPATCH` onwards (at most
    /// [`PAIRS_PER_DISPATCH`]) of the pixels' `sequence`.
    fn record_window(
        &self,
        key: PipelineKey,
        push: &mut ShadeConstants,
        sequence: u32,
        (w, windows): (u32, u32),
    ) {
        let pipeline = &self.pipelines[&key];
        let groups = [push.tile_stride * INTERLEAVE, 1, 1];
        let base_flags = push.flags & !(FLAG_FIRST_WINDOW | FLAG_LAST_WINDOW);
        push.window_begin = w * PAIRS_PER_DISPATCH;
        push.window_end = ((w + 1) * PAIRS_PER_DISPATCH).min(sequence);
        push.flags = base_flags;
        if w == 0 {
            push.flags |= FLAG_FIRST_WINDOW;
        }
        if w + 1 == windows {
            push.flags |= FLAG_LAST_WINDOW;
        }
        pipeline.record_dispatch(self.submit.cmd, bytemuck::bytes_of(&*push), groups);
        push.flags = base_flags;
    }

    /// Makes shader writes to `buffer` (its first `bytes`) visible to the
    /// host, through its staging copy where it has one.
    fn record_download(&self, buffer: &DeviceBuffer, bytes: u64) {
        let s = &self.submit;
        if buffer.is_staged() {
            s.barrier(
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::AccessFlags::SHADER_WRITE,
                vk::PipelineStageFlags::TRANSFER,
                vk::AccessFlags::TRANSFER_READ,
            );
            buffer.record_copy(&self.ctx.device, s.cmd, bytes);
            s.barrier(
                vk::PipelineStageFlags::TRANSFER,
                vk::AccessFlags::TRANSFER_WRITE,
                vk::PipelineStageFlags::HOST,
                vk::AccessFlags::HOST_READ,
            );
        } else {
            s.barrier(
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::AccessFlags::SHADER_WRITE,
                vk::PipelineStageFlags::HOST,
                vk::AccessFlags::HOST_READ,
            );
        }
    }
}

/// Spectra as texels of four bands, `t` texels each (the last padded with
/// zeros).
fn spectral_texels<'a>(spectra: impl Iterator<Item = &'a [f64]>, t: usize) -> Vec<Texel> {
    let mut out = Vec::new();
    for s in spectra {
        for k in 0..t {
            let at = |b: usize| s.get(4 * k + b).map_or(0.0, |&v| v as f32);
            out.push([at(0), at(1), at(2), at(3)]);
        }
    }
    out
}

/// The spectral constants of shade.comp's `spectral_data`, `t` texels
/// each: x̄, ȳ, z̄ band weights, Smits' seven basis spectra, the background,
/// then per material `k_d C_d`, `k_s C_s` and `k_a (C_a o I_a)`.
fn spectral_constants(
    scene: &Scene,
    spectral: &crate::scene::SpectralScene,
    t: usize,
) -> Vec<Texel> {
    use crate::spectral::{Observer, smits_basis_at};
    let bands = &spectral.bands;
    let observer = Observer::new(bands);
    let mut rows: Vec<Vec<f64>> = (0..3)
        .map(|c| observer.weights.iter().map(|w| w[c]).collect())
        .collect();
    rows.extend((0..7).map(|b| bands.sample(|nm| smits_basis_at(b, nm))));
    rows.push(spectral.background.clone());
    for (m, s) in scene.materials.iter().zip(&spectral.materials) {
        let scaled = |v: &[f64], k: f64| v.iter().map(|x| x * k).collect::<Vec<f64>>();
        rows.push(scaled(&s.diffuse, m.kd));
        rows.push(scaled(&s.specular, m.ks));
        rows.push(
            s.ambient
                .iter()
                .zip(&spectral.ambient)
                .map(|(a, i)| m.ka * a * i)
                .collect(),
        );
    }
    spectral_texels(rows.iter().map(|r| &r[..]), t)
}

/// What the shader relies on, checked: at least one material, G-buffer
/// arrays of `width × height`, finite values, and a material for every
/// covered pixel.
fn check_inputs(scene: &Scene, g: &GBuffer) -> Result<()> {
    if scene.materials.is_empty() {
        return Err(Error::input(
            &scene.label,
            "materials",
            "at least one material is needed",
        ));
    }
    if let Some(s) = &scene.spectral {
        let n = s.bands.count as usize;
        let lengths = [s.ambient.len(), s.background.len()]
            .into_iter()
            .chain(s.lights.iter().map(Vec::len))
            .chain(
                s.materials
                    .iter()
                    .flat_map(|m| [m.diffuse.len(), m.specular.len(), m.ambient.len()]),
            );
        if s.lights.len() != scene.lights.len()
            || s.materials.len() != scene.materials.len()
            || lengths.into_iter().any(|l| l != n)
        {
            return Err(Error::input(
                &scene.label,
                "spectral",
                format!(
                    "the spectra must match the scene: one per light ({} for {}) and per \
                     material ({} for {}), {n} bands each",
                    s.lights.len(),
                    scene.lights.len(),
                    s.materials.len(),
                    scene.materials.len()
                ),
            ));
        }
        if scene.lights.len() >= 1 << 24 {
            return Err(Error::input(
                &scene.label,
                "lights",
                "a spectral scene may have at most 16,777,215 lights",
            ));
        }
    }
    g.check("the G-buffer", scene.materials.len())
}

/// Calls `f` with the index (in the band) of every pixel of the tiles
/// with no covered pixel.
fn for_each_empty_tile_pixel(covered: &[u32], width: u32, rows: u32, mut f: impl FnMut(usize)) {
    let tiles_x = width.div_ceil(TILE);
    for (t, _) in covered.iter().enumerate().filter(|(_, c)| **c == 0) {
        let (tx, ty) = (t as u32 % tiles_x, t as u32 / tiles_x);
        for y in ty * TILE..((ty + 1) * TILE).min(rows) {
            for x in tx * TILE..((tx + 1) * TILE).min(width) {
                f((y * width + x) as usize);
            }
        }
    }
}
