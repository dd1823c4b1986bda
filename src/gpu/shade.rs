//! Shading a frame on the GPU.
//!
//! The frame is shaded in horizontal bands: each band's G-buffer, colour
//! and AOV buffers fit in one storage-buffer binding (lavapipe allows
//! 128 MiB, less than a 4K frame's G-buffer) and under a fixed cap, so
//! device memory stays bounded whatever the frame size. Lights, materials
//! and the light grid are uploaded once per frame; buffers are kept
//! between frames and grow when a frame needs more.
//!
//! With culling (the default when the scene has lights with a range), each
//! band takes two submissions: `cull.comp` counts each tile's lights, the
//! host turns the counts into list offsets, then `cull.comp` writes the
//! lists and `shade.comp` shades (see `cull.rs`). Without it, one
//! submission shades every pixel with every light.

use std::sync::Arc;
use std::time::Duration;

use ash::vk;
use bytemuck::{Pod, Zeroable};
use glam::DVec3;

use super::buffer::{DeviceBuffer, Direction, TexelView, human_bytes};
use super::context::Context;
use super::cull::{LightGrid, plan_lists};
use super::pipeline::{Binding, ComputePipeline};
use super::shaders;
use super::submit::Submitter;
use super::types::{
    CULL_COUNT, CULL_WRITE, CullConstants, FLAG_CULLED, FLAG_FIRST_WINDOW, FLAG_LAST_WINDOW,
    GpuAov, GpuMaterial, GpuPixel, GpuSums, SPECULAR_BLINN, SPECULAR_PHONG, ShadeConstants,
    TileInfo, pack_lights, sorted_lights,
};
use crate::error::{Error, Result};
use crate::gbuffer::GBuffer;
use crate::image::{Aovs, Rendered};
use crate::scene::{Scene, SpecularModel};

/// The most bytes one band's largest buffer may take.
pub const BAND_BYTES_CAP: u64 = 64 << 20;

/// The workgroup size of `shade.comp`, which is also the culling tile.
const TILE: u32 = 8;
/// `INTERLEAVE` of `shade.comp`: how workgroups are spread over the frame.
const INTERLEAVE: u32 = 64;
/// The workgroup size of `cull.comp`.
const CULL_GROUP: u32 = 64;
/// Lights one shading dispatch applies to a pixel at most: lavapipe stops
/// any shader loop after 65535 iterations (silently), so longer sequences
/// are split over several dispatches that carry partial sums.
const LIGHTS_PER_DISPATCH: u32 = 32768;

#[derive(Debug, Clone)]
pub struct RenderOptions {
    /// Also produce the separated components.
    pub aovs: bool,
    /// Rows per band, at most; `None` lets the device's limits decide.
    pub band_rows: Option<u32>,
    /// How long one dispatch may take before the render fails.
    pub timeout: Duration,
    /// Cull lights that have a range per tile (exact; off: every light
    /// shades every pixel).
    pub culling: bool,
    /// The most light-list entries one band may use; beyond it the tiles
    /// with the longest lists apply every ranged light. `None`: as many
    /// as one storage buffer holds.
    pub max_list_entries: Option<u64>,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            aovs: false,
            band_rows: None,
            timeout: Duration::from_secs(600),
            culling: true,
            max_list_entries: None,
        }
    }
}

/// Timings and counts of one frame.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct FrameStats {
    /// Device time of all dispatches, from timestamp queries.
    pub device_time_ns: u64,
    /// The part of it spent building light lists.
    pub cull_time_ns: u64,
    pub bands: u32,
    /// Light evaluations the shader did: for each covered pixel, the
    /// lights it looped over.
    pub light_evaluations: u64,
    /// Lights × covered pixels: what an unculled shader would do.
    pub effective_evaluations: u64,
    /// Tiles whose list did not fit and that applied every ranged light.
    pub fallback_tiles: u64,
}

/// A buffer read through a uniform texel buffer view, uploaded from the
/// host.
#[derive(Default)]
struct Texels {
    view: Option<TexelView>,
    buffer: Option<DeviceBuffer>,
    bytes: u64,
}

impl Texels {
    /// Uploads `items` (at least one texel's worth is kept, so the view is
    /// never empty) and makes a view of `format` over them.
    fn fill<T: Pod>(
        &mut self,
        ctx: &Arc<Context>,
        name: &str,
        items: &[T],
        format: vk::Format,
        texel_bytes: u64,
    ) -> Result<()> {
        let bytes: &[u8] = bytemuck::cast_slice(items);
        let usage =
            vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER | vk::BufferUsageFlags::STORAGE_BUFFER;
        let size = (bytes.len() as u64).max(texel_bytes);
        self.view = None; // unused since the last wait; it may point at the old buffer
        ensure(ctx, &mut self.buffer, name, size, usage, Direction::Upload)?;
        let buffer = self.buffer.as_mut().unwrap();
        buffer.host_bytes()[..bytes.len()].copy_from_slice(bytes);
        self.bytes = size;
        self.view = Some(TexelView::new(
            ctx,
            &buffer.device,
            format,
            texel_bytes,
            size / texel_bytes,
        )?);
        Ok(())
    }

    fn view(&self) -> vk::BufferView {
        self.view.as_ref().expect("filled before use").raw
    }

    fn record_copy(&self, device: &ash::Device, cmd: vk::CommandBuffer) {
        if let Some(b) = &self.buffer {
            b.record_copy(device, cmd, self.bytes);
        }
    }

    fn is_staged(&self) -> bool {
        self.buffer.as_ref().is_some_and(|b| b.is_staged())
    }
}

/// The grid of ranged lights, as the culling pass reads it.
#[derive(Default)]
struct GridBuffers {
    cell_start: Texels,
    cell_lights: Texels,
    spheres: Texels,
    light_cells: Texels,
    large: Texels,
}

impl GridBuffers {
    fn all(&self) -> [&Texels; 5] {
        [
            &self.cell_start,
            &self.cell_lights,
            &self.spheres,
            &self.light_cells,
            &self.large,
        ]
    }
}

/// A shading pipeline and its buffers, reusable across frames.
pub struct GpuShader {
    // Fields drop in order: views, buffers and pipelines before the context.
    pixel_view: Option<TexelView>,
    pixels: Option<DeviceBuffer>,
    lights: Texels,
    materials: Option<DeviceBuffer>,
    color: Option<DeviceBuffer>,
    aovs: Option<DeviceBuffer>,
    grid: GridBuffers,
    tile_info: Texels,
    tile_counts: Option<DeviceBuffer>,
    list_view: Option<TexelView>,
    tile_lights: Option<DeviceBuffer>,
    partial: Option<DeviceBuffer>,
    submit: Submitter,
    /// One pipeline per specular model (a specialization constant), made
    /// when first needed.
    pipelines: [Option<ComputePipeline>; 2],
    cull: Option<ComputePipeline>,
    ctx: Arc<Context>,
    staging_pixels: Vec<GpuPixel>,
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

/// Checks, before any light is generated or uploaded, that `count` lights
/// fit the device's light buffer: one storage buffer and one texel view of
/// `GpuLight`s. The error gives the memory needed and the limit.
pub fn check_light_count(ctx: &Context, count: u64) -> Result<()> {
    let light_bytes = std::mem::size_of::<super::types::GpuLight>() as u64;
    let bytes = count.saturating_mul(light_bytes);
    let limit = ctx.info.max_storage_buffer_range;
    if bytes > limit {
        return Err(Error::Memory(format!(
            "{count} lights need {} for the light buffer, more than the device's \
             maxStorageBufferRange of {} (at most {} lights)",
            human_bytes(bytes),
            human_bytes(limit),
            limit / light_bytes
        )));
    }
    let texels = bytes / 16;
    let texel_limit = ctx.info.max_texel_buffer_elements;
    if texels > texel_limit {
        return Err(Error::Memory(format!(
            "{count} lights need {texels} texels in one texel buffer, more than the \
             device's maxTexelBufferElements of {texel_limit} (at most {} lights)",
            texel_limit * 16 / light_bytes
        )));
    }
    Ok(())
}

/// Makes `slot` hold a buffer of at least `bytes`, growing it if needed.
fn ensure(
    ctx: &Arc<Context>,
    slot: &mut Option<DeviceBuffer>,
    name: &str,
    bytes: u64,
    usage: vk::BufferUsageFlags,
    direction: Direction,
) -> Result<()> {
    let limit = ctx.info.max_storage_buffer_range;
    if bytes > limit {
        return Err(Error::Memory(format!(
            "{name} needs {} in one storage buffer, more than the device's maxStorageBufferRange of {}",
            human_bytes(bytes),
            human_bytes(limit)
        )));
    }
    if slot.as_ref().is_some_and(|b| b.size() >= bytes) {
        return Ok(());
    }
    *slot = None; // free the old one first
    *slot = Some(DeviceBuffer::new(
        ctx,
        name,
        bytes.max(64),
        usage,
        direction,
    )?);
    Ok(())
}

fn write_pod<T: Pod>(buffer: &mut DeviceBuffer, items: &[T]) {
    let bytes: &[u8] = bytemuck::cast_slice(items);
    buffer.host_bytes()[..bytes.len()].copy_from_slice(bytes);
}

/// The box around every covered pixel's position.
fn covered_bounds(g: &GBuffer) -> Option<(DVec3, DVec3)> {
    let mut bounds: Option<(DVec3, DVec3)> = None;
    for i in (0..g.pixel_count()).filter(|&i| !g.is_empty_pixel(i)) {
        let p = DVec3::from(g.position[i].map(f64::from));
        bounds = Some(bounds.map_or((p, p), |(lo, hi)| (lo.min(p), hi.max(p))));
    }
    bounds
}

/// Covered pixels per tile of one band.
fn covered_per_tile(g: &GBuffer, y0: u32, rows: u32) -> Vec<u32> {
    let tiles_x = g.width.div_ceil(TILE);
    let mut counts = vec![0u32; (tiles_x * rows.div_ceil(TILE)) as usize];
    for y in 0..rows {
        for x in 0..g.width {
            if !g.is_empty_pixel(((y0 + y) * g.width + x) as usize) {
                counts[((y / TILE) * tiles_x + x / TILE) as usize] += 1;
            }
        }
    }
    counts
}

const STORAGE: vk::DescriptorType = vk::DescriptorType::STORAGE_BUFFER;
const TEXELS: vk::DescriptorType = vk::DescriptorType::UNIFORM_TEXEL_BUFFER;

impl GpuShader {
    pub fn new(ctx: &Arc<Context>) -> Result<GpuShader> {
        Ok(GpuShader {
            pixel_view: None,
            pixels: None,
            lights: Texels::default(),
            materials: None,
            color: None,
            aovs: None,
            grid: GridBuffers::default(),
            tile_info: Texels::default(),
            tile_counts: None,
            list_view: None,
            tile_lights: None,
            partial: None,
            submit: Submitter::new(ctx)?,
            pipelines: [None, None],
            cull: None,
            ctx: ctx.clone(),
            staging_pixels: Vec::new(),
        })
    }

    pub fn context(&self) -> &Arc<Context> {
        &self.ctx
    }

    /// Rows per band for a frame `width` wide.
    pub fn band_rows(&self, width: u32, height: u32, options: &RenderOptions) -> u32 {
        let per_pixel = std::mem::size_of::<GpuAov>().max(std::mem::size_of::<GpuPixel>()) as u64;
        let cap = self.ctx.info.max_storage_buffer_range.min(BAND_BYTES_CAP);
        let rows = (cap / (per_pixel * width as u64)).max(1) as u32;
        let rows = options.band_rows.map_or(rows, |r| r.clamp(1, rows));
        rows.min(height)
    }

    fn pipeline(&mut self, model: u32) -> Result<()> {
        if self.pipelines[model as usize].is_none() {
            let push = std::mem::size_of::<ShadeConstants>() as u32;
            let bindings = [
                STORAGE, TEXELS, STORAGE, STORAGE, STORAGE, TEXELS, TEXELS, STORAGE,
            ];
            let p = ComputePipeline::new(&self.ctx, shaders::SHADE, &bindings, push, &[model])?;
            self.pipelines[model as usize] = Some(p);
        }
        if self.cull.is_none() {
            let push = std::mem::size_of::<CullConstants>() as u32;
            let bindings = [
                TEXELS, TEXELS, TEXELS, TEXELS, TEXELS, TEXELS, TEXELS, STORAGE, STORAGE,
            ];
            self.cull = Some(ComputePipeline::new(
                &self.ctx,
                shaders::CULL,
                &bindings,
                push,
                &[],
            )?);
        }
        Ok(())
    }

    /// Makes the list buffer hold `entries` light indices, with a view.
    fn ensure_lists(&mut self, entries: u64) -> Result<()> {
        let bytes = entries.max(1) * 4;
        if self.tile_lights.as_ref().is_some_and(|b| b.size() >= bytes) && self.list_view.is_some()
        {
            return Ok(());
        }
        self.list_view = None;
        let usage =
            vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER;
        ensure(
            &self.ctx,
            &mut self.tile_lights,
            "the tile light lists",
            bytes,
            usage,
            Direction::DeviceOnly,
        )?;
        let b = self.tile_lights.as_ref().unwrap();
        self.list_view = Some(TexelView::new(
            &self.ctx,
            &b.device,
            vk::Format::R32_UINT,
            4,
            b.size() / 4,
        )?);
        Ok(())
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
        let ctx = self.ctx.clone();
        let (w, h) = (g.width, g.height);
        let band = self.band_rows(w, h, options);
        let band_pixels = band as u64 * w as u64;
        let model = match scene.specular_model {
            SpecularModel::Phong => SPECULAR_PHONG,
            SpecularModel::Blinn => SPECULAR_BLINN,
        };
        self.pipeline(model)?;

        let mut push = ShadeConstants::for_scene(scene, w, options.aovs);
        let ranged_count = (push.ranged_points + push.ranged_spots) as u64;
        let bounds = covered_bounds(g);
        let culled = options.culling && ranged_count > 0 && bounds.is_some();
        if culled {
            push.flags |= FLAG_CULLED;
        }

        // Per-frame data.
        let rgba32f = vk::Format::R32G32B32A32_SFLOAT;
        let lights = pack_lights(&scene.lights);
        self.lights
            .fill(&ctx, "the light buffer", &lights, rgba32f, 16)?;
        let materials: Vec<GpuMaterial> = scene.materials.iter().map(GpuMaterial::pack).collect();
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let material_bytes = std::mem::size_of_val(materials.as_slice()) as u64;
        ensure(
            &ctx,
            &mut self.materials,
            "the material buffer",
            material_bytes,
            storage,
            Direction::Upload,
        )?;
        write_pod(self.materials.as_mut().unwrap(), &materials);
        let mut cull_push = CullConstants::zeroed();
        if culled {
            let sorted = sorted_lights(&scene.lights);
            let begin = push.ranged_begin as usize;
            let (lo, hi) = bounds.unwrap();
            let grid = LightGrid::build(&sorted[begin..begin + ranged_count as usize], lo, hi);
            let (u32x1, u32x4) = (vk::Format::R32_UINT, vk::Format::R32G32B32A32_UINT);
            let gb = &mut self.grid;
            gb.cell_start
                .fill(&ctx, "the light grid's cells", &grid.cell_start, u32x1, 4)?;
            gb.cell_lights
                .fill(&ctx, "the light grid's lists", &grid.cell_lights, u32x1, 4)?;
            gb.spheres
                .fill(&ctx, "the light spheres", &grid.spheres, rgba32f, 16)?;
            gb.light_cells
                .fill(&ctx, "the light cells", &grid.light_cells, u32x4, 16)?;
            gb.large
                .fill(&ctx, "the large lights", &grid.large, u32x1, 4)?;
            cull_push = CullConstants {
                grid_origin: grid.origin,
                cell_size: grid.cell_size,
                grid_dims: grid.dims,
                mode: CULL_COUNT,
                width: w,
                rows: 0,
                tiles_x: w.div_ceil(TILE),
                tile_count: 0,
                ranged_begin: push.ranged_begin,
                ranged_points: push.ranged_points,
                ranged_spots: push.ranged_spots,
                large_count: grid.large.len() as u32,
            };
        }

        // Per-band buffers.
        let texel_usage = storage | vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER;
        let pixel_bytes = band_pixels * std::mem::size_of::<GpuPixel>() as u64;
        if self.pixels.as_ref().is_none_or(|b| b.size() < pixel_bytes) {
            self.pixel_view = None;
            ensure(
                &ctx,
                &mut self.pixels,
                "the G-buffer band",
                pixel_bytes,
                texel_usage,
                Direction::Upload,
            )?;
            let b = self.pixels.as_ref().unwrap();
            self.pixel_view = Some(TexelView::new(&ctx, &b.device, rgba32f, 16, b.size() / 16)?);
        }
        ensure(
            &ctx,
            &mut self.color,
            "the colour band",
            band_pixels * 16,
            storage,
            Direction::Download,
        )?;
        let sums_bytes = band_pixels * std::mem::size_of::<GpuSums>() as u64;
        ensure(
            &ctx,
            &mut self.partial,
            "the partial sums",
            sums_bytes,
            storage,
            Direction::DeviceOnly,
        )?;
        let aov_bytes = if options.aovs { band_pixels * 48 } else { 48 };
        ensure(
            &ctx,
            &mut self.aovs,
            "the AOV band",
            aov_bytes,
            storage,
            Direction::Download,
        )?;
        let band_tiles = (w.div_ceil(TILE) * band.div_ceil(TILE)) as u64;
        ensure(
            &ctx,
            &mut self.tile_counts,
            "the tile counts",
            band_tiles * 16,
            storage,
            Direction::Download,
        )?;
        // Unculled, the shader reads no list, but the bindings need targets.
        if !culled || self.tile_info.view.is_none() {
            self.tile_info.fill(
                &ctx,
                "the tile lists",
                &[TileInfo::default()],
                vk::Format::R32G32B32A32_UINT,
                16,
            )?;
        }
        self.ensure_lists(1)?;

        let n = g.pixel_count();
        let mut rgba = vec![[0.0f32; 4]; n];
        let mut aov_out = options.aovs.then(|| vec![GpuAov::zeroed(); n]);
        let mut stats = FrameStats::default();
        let list_capacity = options
            .max_list_entries
            .unwrap_or(u64::MAX)
            .min(ctx.info.max_storage_buffer_range / 4)
            .min(ctx.info.max_texel_buffer_elements);
        let unranged = scene.lights.len() as u64 - ranged_count;

        let mut y0 = 0u32;
        while y0 < h {
            crate::cancel::check()?;
            let rows = band.min(h - y0);
            let start = y0 as usize * w as usize;
            let count = rows as usize * w as usize;
            GpuPixel::pack_range(g, start, count, &mut self.staging_pixels);
            write_pod(self.pixels.as_mut().unwrap(), &self.staging_pixels);
            push.rows = rows;
            push.tiles_x = w.div_ceil(TILE);
            push.tile_count = push.tiles_x * rows.div_ceil(TILE);
            push.tile_stride = push.tile_count.div_ceil(INTERLEAVE);
            let covered = covered_per_tile(g, y0, rows);
            let first = y0 == 0;

            if culled {
                cull_push.rows = rows;
                cull_push.tile_count = push.tile_count;
                // Pass 1: count each tile's lights.
                cull_push.mode = CULL_COUNT;
                self.bind_cull();
                let s = &self.submit;
                s.begin()?;
                self.record_uploads(first, true);
                s.timestamp(0);
                self.record_cull(&cull_push);
                s.timestamp(1);
                self.record_download(
                    &[self.tile_counts.as_ref().unwrap()],
                    push.tile_count as u64 * 16,
                );
                stats.cull_time_ns +=
                    s.submit_and_wait("the light culling pass", options.timeout, 2)?[0];

                let mut tiles: Vec<TileInfo> = bytemuck::cast_slice::<u8, TileInfo>(
                    &self.tile_counts.as_mut().unwrap().host_bytes()
                        [..push.tile_count as usize * 16],
                )
                .to_vec();
                let entries = plan_lists(&mut tiles, list_capacity);
                let longest = tiles
                    .iter()
                    .map(|t| {
                        if t.fallback != 0 {
                            ranged_count
                        } else {
                            (t.points + t.spots) as u64
                        }
                    })
                    .max()
                    .unwrap_or(0);
                let sequence = (unranged + longest) as u32;
                for (t, &c) in tiles.iter().zip(&covered) {
                    let listed = if t.fallback != 0 {
                        ranged_count
                    } else {
                        (t.points + t.spots) as u64
                    };
                    stats.light_evaluations += c as u64 * (listed + unranged);
                    stats.fallback_tiles += u64::from(t.fallback != 0);
                }
                self.tile_info.fill(
                    &ctx,
                    "the tile lists",
                    &tiles,
                    vk::Format::R32G32B32A32_UINT,
                    16,
                )?;
                self.ensure_lists(entries)?;

                // Pass 2: write the lists, then shade.
                cull_push.mode = CULL_WRITE;
                self.bind_cull();
                self.bind_shade(model);
                let s = &self.submit;
                s.begin()?;
                self.tile_info.record_copy(&ctx.device, s.cmd);
                self.transfer_to_compute(self.tile_info.is_staged());
                s.timestamp(0);
                self.record_cull(&cull_push);
                s.barrier(
                    vk::PipelineStageFlags::COMPUTE_SHADER,
                    vk::AccessFlags::SHADER_WRITE,
                    vk::PipelineStageFlags::COMPUTE_SHADER,
                    vk::AccessFlags::SHADER_READ,
                );
                s.timestamp(1);
                self.record_shade(model, &mut push, sequence);
                s.timestamp(2);
                self.record_output(count as u64, options.aovs);
                let times = s.submit_and_wait("the shading dispatch", options.timeout, 3)?;
                stats.cull_time_ns += times[0];
                stats.device_time_ns += times[1];
            } else {
                self.bind_shade(model);
                let s = &self.submit;
                s.begin()?;
                self.record_uploads(first, false);
                s.timestamp(0);
                self.record_shade(model, &mut push, scene.lights.len() as u32);
                s.timestamp(1);
                self.record_output(count as u64, options.aovs);
                stats.device_time_ns +=
                    s.submit_and_wait("the shading dispatch", options.timeout, 2)?[0];
                stats.light_evaluations +=
                    covered.iter().map(|&c| c as u64).sum::<u64>() * scene.lights.len() as u64;
            }
            stats.bands += 1;

            let cb = self.color.as_mut().unwrap();
            let colors: &[[f32; 4]] = bytemuck::cast_slice(&cb.host_bytes()[..count * 16]);
            rgba[start..start + count].copy_from_slice(colors);
            if let Some(out) = aov_out.as_mut() {
                let ab = self.aovs.as_mut().unwrap();
                let a: &[GpuAov] = bytemuck::cast_slice(&ab.host_bytes()[..count * 48]);
                out[start..start + count].copy_from_slice(a);
            }
            y0 += rows;
        }
        stats.device_time_ns += stats.cull_time_ns;
        ctx.check_validation()?;

        let covered = (0..n).filter(|&i| !g.is_empty_pixel(i)).count() as u64;
        stats.effective_evaluations = covered * scene.lights.len() as u64;
        let aovs = aov_out.map(|a| Aovs {
            ambient: a.iter().map(|p| p.ambient).collect(),
            diffuse: a.iter().map(|p| p.diffuse).collect(),
            specular: a.iter().map(|p| p.specular).collect(),
            lightcount: a.iter().map(|p| p.lightcount).collect(),
        });
        Ok((
            Rendered {
                width: w,
                height: h,
                rgba,
                aovs,
            },
            stats,
        ))
    }

    fn bind_shade(&self, model: u32) {
        let b = |slot: &Option<DeviceBuffer>| {
            let b = slot.as_ref().expect("allocated before binding");
            Binding::Storage(b.device.raw, b.size())
        };
        self.pipelines[model as usize].as_ref().unwrap().bind(&[
            b(&self.pixels),
            Binding::Texels(self.lights.view()),
            b(&self.materials),
            b(&self.color),
            b(&self.aovs),
            Binding::Texels(self.tile_info.view()),
            Binding::Texels(
                self.list_view
                    .as_ref()
                    .expect("lists made before binding")
                    .raw,
            ),
            b(&self.partial),
        ]);
    }

    fn bind_cull(&self) {
        let g = &self.grid;
        let counts = self.tile_counts.as_ref().unwrap();
        let lists = self.tile_lights.as_ref().unwrap();
        self.cull.as_ref().unwrap().bind(&[
            Binding::Texels(self.pixel_view.as_ref().unwrap().raw),
            Binding::Texels(g.cell_start.view()),
            Binding::Texels(g.cell_lights.view()),
            Binding::Texels(g.spheres.view()),
            Binding::Texels(g.light_cells.view()),
            Binding::Texels(g.large.view()),
            Binding::Texels(self.tile_info.view()),
            Binding::Storage(counts.device.raw, counts.size()),
            Binding::Storage(lists.device.raw, lists.size()),
        ]);
    }

    /// Records the staging copies of this band's G-buffer and, for the
    /// first band, of the frame's lights, materials and grid.
    fn record_uploads(&self, first_band: bool, culled: bool) {
        let (d, cmd) = (&self.ctx.device, self.submit.cmd);
        let pixels = self.pixels.as_ref().unwrap();
        pixels.record_copy(d, cmd, self.staging_pixels.len() as u64 * 32);
        let mut staged = pixels.is_staged();
        if first_band {
            self.lights.record_copy(d, cmd);
            let materials = self.materials.as_ref().unwrap();
            materials.record_copy(d, cmd, materials.size());
            self.tile_info.record_copy(d, cmd);
            staged |=
                self.lights.is_staged() || materials.is_staged() || self.tile_info.is_staged();
            if culled {
                for t in self.grid.all() {
                    t.record_copy(d, cmd);
                    staged |= t.is_staged();
                }
            }
        }
        self.transfer_to_compute(staged);
    }

    fn transfer_to_compute(&self, staged: bool) {
        if staged {
            self.submit.barrier(
                vk::PipelineStageFlags::TRANSFER,
                vk::AccessFlags::TRANSFER_WRITE,
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::AccessFlags::SHADER_READ,
            );
        }
    }

    fn record_cull(&self, push: &CullConstants) {
        let groups = push.tile_count.div_ceil(CULL_GROUP);
        self.cull.as_ref().unwrap().record_dispatch(
            self.submit.cmd,
            bytemuck::bytes_of(push),
            [groups, 1, 1],
        );
    }

    /// Records the shading of one band: the pixel's `sequence` of lights in
    /// windows of at most [`LIGHTS_PER_DISPATCH`], one dispatch each.
    fn record_shade(&self, model: u32, push: &mut ShadeConstants, sequence: u32) {
        let pipeline = self.pipelines[model as usize].as_ref().unwrap();
        let groups = [push.tile_stride * INTERLEAVE, 1, 1];
        let windows = sequence.div_ceil(LIGHTS_PER_DISPATCH).max(1);
        let base_flags = push.flags & !(FLAG_FIRST_WINDOW | FLAG_LAST_WINDOW);
        for w in 0..windows {
            push.window_begin = w * LIGHTS_PER_DISPATCH;
            push.window_end = ((w + 1) * LIGHTS_PER_DISPATCH).min(sequence);
            push.flags = base_flags;
            if w == 0 {
                push.flags |= FLAG_FIRST_WINDOW;
            }
            if w + 1 == windows {
                push.flags |= FLAG_LAST_WINDOW;
            }
            if w > 0 {
                // This window reads the sums the last one wrote.
                self.submit.barrier(
                    vk::PipelineStageFlags::COMPUTE_SHADER,
                    vk::AccessFlags::SHADER_WRITE,
                    vk::PipelineStageFlags::COMPUTE_SHADER,
                    vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE,
                );
            }
            pipeline.record_dispatch(self.submit.cmd, bytemuck::bytes_of(&*push), groups);
        }
        push.flags = base_flags;
    }

    /// Makes shader writes to `buffers` (their first `bytes`) visible to
    /// the host, through their staging copies where they have them.
    fn record_download(&self, buffers: &[&DeviceBuffer], bytes: u64) {
        let s = &self.submit;
        if buffers.iter().any(|b| b.is_staged()) {
            s.barrier(
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::AccessFlags::SHADER_WRITE,
                vk::PipelineStageFlags::TRANSFER,
                vk::AccessFlags::TRANSFER_READ,
            );
            for b in buffers {
                b.record_copy(&self.ctx.device, s.cmd, bytes);
            }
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

    /// The band's colour (and AOVs) back to the host.
    fn record_output(&self, pixels: u64, aovs: bool) {
        let color = self.color.as_ref().unwrap();
        self.record_download(&[color], pixels * 16);
        if aovs {
            // Same barriers again are harmless; the copy is what matters.
            self.record_download(&[self.aovs.as_ref().unwrap()], pixels * 48);
        }
    }
}
