//! Shading a frame on the GPU.
//!
//! The frame is shaded in horizontal bands: each band's G-buffer, colour
//! and AOV buffers fit in one binding (lavapipe allows 128 MiB of storage
//! buffer, less than a 4K frame's AOVs) and under a fixed cap, so device
//! memory stays bounded whatever the frame size. Lights and materials are
//! uploaded once per frame; buffers are kept between frames and grow when
//! a frame needs more.
//!
//! Each band is one submission: its G-buffer (and, when the frame culls,
//! its tile lists, built on the host by `cull.rs`) go up, `shade.comp`
//! shades it, its colour comes back. The pipeline is specialised per frame
//! for the light loops the frame needs and for the pixels an invocation
//! shades (see `shade.comp`).

use std::collections::HashMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

use ash::vk;
use bytemuck::Zeroable;
use glam::DVec3;

use super::buffer::{DeviceBuffer, Direction, TexelBuffer, human_bytes};
use super::context::Context;
use super::cull::{LightGrid, TileLists, covered_per_tile};
use super::pipeline::{Binding, ComputePipeline};
use super::shaders;
use super::submit::Submitter;
use super::types::{
    FLAG_FIRST_WINDOW, FLAG_LAST_WINDOW, GpuAov, GpuMaterial, GpuPixel, GpuSums, INTERLEAVE,
    LOOP_DIRECTIONAL, LOOP_LISTED_POINTS, LOOP_LISTED_SPOTS, LOOP_PLAIN_POINTS, LOOP_PLAIN_SPOTS,
    LOOP_POINTS, LOOP_SPOTS, PackedLights, Run, SPECULAR_BLINN, SPECULAR_PHONG, ShadeConstants,
    TEXEL_BYTES, TILE, TileInfo, kind_groups, light_texels,
};
use crate::error::{Error, Result};
use crate::gbuffer::GBuffer;
use crate::image::{Aovs, Rendered};
use crate::scene::{Light, Scene, SpecularModel};

/// The most bytes one band's largest buffer may take.
pub const BAND_BYTES_CAP: u64 = 128 << 20;

/// Light pairs one shading dispatch applies to a pixel at most: lavapipe
/// stops any shader loop after 65535 iterations (silently), counted over
/// all loops of an invocation group, so longer sequences are split over
/// several dispatches that carry partial sums. Each pair is one iteration;
/// the loops' own overhead is a handful more.
const PAIRS_PER_DISPATCH: u32 = 16384;

/// Below this many ranged lights, [`Culling::Auto`] shades without lists:
/// building and walking them costs more than the lights they skip
/// (measured on lavapipe; see the README's performance section).
pub const AUTO_CULLING_MIN_LIGHTS: u32 = 16;

/// Whether a frame's ranged lights are culled per tile.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Culling {
    /// Cull when the frame has at least [`AUTO_CULLING_MIN_LIGHTS`]
    /// ranged lights.
    #[default]
    Auto,
    /// Cull whenever the frame has a ranged light.
    On,
    /// Apply every light to every pixel.
    Off,
}

#[derive(Debug, Clone)]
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
}

/// Checks, before any light is generated or uploaded, that `points` point
/// lights, `spots` spot lights and `directional` directional lights fit
/// the device's light buffer, one texel buffer. The error gives the limit.
pub fn check_light_count(ctx: &Context, points: u64, spots: u64, directional: u64) -> Result<()> {
    let texels = light_texels(points, spots, directional);
    let limit = ctx.info.max_texel_buffer_elements;
    if texels > limit {
        let count = points + spots + directional;
        return Err(Error::Memory(format!(
            "{count} lights need {texels} texels ({}) for the light buffer, more than the \
             device's maxTexelBufferElements of {limit} (at most {} point lights)",
            human_bytes(texels * TEXEL_BYTES),
            limit.saturating_sub(light_texels(0, 0, 0)) / 2
        )));
    }
    Ok(())
}

/// Whether a frame with `ranged` lights that have a range culls them.
fn culls(culling: Culling, ranged: u32) -> bool {
    match culling {
        Culling::Auto => ranged >= AUTO_CULLING_MIN_LIGHTS,
        Culling::On => ranged > 0,
        Culling::Off => false,
    }
}

/// The runs of lights that every pixel takes, in the order of the pixel's
/// sequence and of `LOOP_*`: directional, plain points, other points (but
/// the ranged ones when the frame culls), plain spots, other spots.
fn every_pixel_runs(lights: &PackedLights, culled: bool) -> [Run; 5] {
    let (points, spots) = if culled {
        (lights.falloff_points, lights.falloff_spots)
    } else {
        (lights.attenuated_points(), lights.attenuated_spots())
    };
    [
        lights.directional,
        lights.plain_points,
        points,
        lights.plain_spots,
        spots,
    ]
}

/// The pipeline a frame needs: its loops are those with lights, the
/// listed ones when it culls (`listed` then holds the lights).
fn pipeline_key(
    scene: &Scene,
    options: &RenderOptions,
    px: u32,
    runs: &[Run; 5],
    listed: Option<&PackedLights>,
) -> PipelineKey {
    let listed_pairs = |r: fn(&PackedLights) -> Run| listed.map_or(0, |l| r(l).pairs);
    let pairs = runs.map(|r| r.pairs).into_iter().chain([
        listed_pairs(|l| l.ranged_points),
        listed_pairs(|l| l.ranged_spots),
    ]);
    let bits = [
        LOOP_DIRECTIONAL,
        LOOP_PLAIN_POINTS,
        LOOP_POINTS,
        LOOP_PLAIN_SPOTS,
        LOOP_SPOTS,
        LOOP_LISTED_POINTS,
        LOOP_LISTED_SPOTS,
    ];
    let loops = pairs
        .zip(bits)
        .filter(|&(p, _)| p > 0)
        .fold(0, |loops, (_, bit)| loops | bit);
    PipelineKey {
        specular_model: match scene.specular_model {
            SpecularModel::Phong => SPECULAR_PHONG,
            SpecularModel::Blinn => SPECULAR_BLINN,
        },
        pixels_per_invocation: px,
        loops,
        aovs: options.aovs,
    }
}

/// Which specialisation of `shade.comp` a frame uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
struct PipelineKey {
    specular_model: u32,
    pixels_per_invocation: u32,
    loops: u32,
    aovs: bool,
}

/// A shading pipeline and its buffers, reusable across frames.
pub struct GpuShader {
    // Fields drop in order: buffers and pipelines before the context.
    pixels: TexelBuffer,
    lights: TexelBuffer,
    materials: TexelBuffer,
    tile_info: TexelBuffer,
    tile_lights: TexelBuffer,
    occupied: TexelBuffer,
    color: Option<DeviceBuffer>,
    aovs: Option<DeviceBuffer>,
    partial: Option<DeviceBuffer>,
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

/// Makes `slot` hold a storage buffer of at least `bytes`, growing it if
/// needed.
fn ensure(
    ctx: &Arc<Context>,
    slot: &mut Option<DeviceBuffer>,
    name: &str,
    bytes: u64,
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
    let usage = vk::BufferUsageFlags::STORAGE_BUFFER;
    *slot = Some(DeviceBuffer::new(
        ctx,
        name,
        bytes.max(64),
        usage,
        direction,
    )?);
    Ok(())
}

fn slot<'a>(slot: &'a Option<DeviceBuffer>, name: &str) -> Result<&'a DeviceBuffer> {
    slot.as_ref()
        .ok_or_else(|| Error::Internal(format!("{name} was used before it was made")))
}

fn slot_mut<'a>(slot: &'a mut Option<DeviceBuffer>, name: &str) -> Result<&'a mut DeviceBuffer> {
    slot.as_mut()
        .ok_or_else(|| Error::Internal(format!("{name} was used before it was made")))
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

/// The box around every covered pixel's position.
fn covered_bounds(g: &GBuffer) -> Option<(DVec3, DVec3)> {
    use rayon::prelude::*;
    let join = |a: Option<(DVec3, DVec3)>, b: Option<(DVec3, DVec3)>| match (a, b) {
        (Some((l0, h0)), Some((l1, h1))) => Some((l0.min(l1), h0.max(h1))),
        (a, b) => a.or(b),
    };
    (0..g.pixel_count())
        .into_par_iter()
        .with_min_len(1 << 14)
        .filter(|&i| !g.is_empty_pixel(i))
        .map(|i| {
            let p = DVec3::from(g.position[i].map(f64::from));
            Some((p, p))
        })
        .reduce(|| None, join)
}

fn covered_pixels(g: &GBuffer, start: usize, count: usize) -> u64 {
    (start..start + count)
        .filter(|&i| !g.is_empty_pixel(i))
        .count() as u64
}

impl GpuShader {
    pub fn new(ctx: &Arc<Context>) -> Result<GpuShader> {
        let rgba32f = vk::Format::R32G32B32A32_SFLOAT;
        Ok(GpuShader {
            pixels: TexelBuffer::new("the G-buffer band", rgba32f, TEXEL_BYTES),
            lights: TexelBuffer::new("the light buffer", rgba32f, TEXEL_BYTES),
            materials: TexelBuffer::new("the material buffer", rgba32f, TEXEL_BYTES),
            tile_info: TexelBuffer::new(
                "the tile lists",
                vk::Format::R32G32B32A32_UINT,
                std::mem::size_of::<TileInfo>() as u64,
            ),
            tile_lights: TexelBuffer::new("the tile light lists", rgba32f, TEXEL_BYTES),
            occupied: TexelBuffer::new("the occupied tiles", vk::Format::R32_UINT, 4),
            color: None,
            aovs: None,
            partial: None,
            submit: Submitter::new(ctx)?,
            pipelines: HashMap::new(),
            ctx: ctx.clone(),
        })
    }

    pub fn context(&self) -> &Arc<Context> {
        &self.ctx
    }

    /// The pixels an invocation shades on this device by default: 8 on a
    /// CPU device, where they share each light's fetch and the loop's
    /// overhead (lavapipe: 2.0x over 1 on unculled points), 1 on a GPU,
    /// where more pixels per invocation only add registers.
    pub fn default_pixels_per_invocation(&self) -> u32 {
        if self.ctx.info.device_type == "CPU" {
            8
        } else {
            1
        }
    }

    /// Rows per band for a frame `width` wide.
    pub fn band_rows(&self, width: u32, height: u32, options: &RenderOptions) -> u32 {
        // The largest per-pixel buffers: the G-buffer and the partial sums
        // (32 bytes), and the AOVs (48) when asked for.
        let per_pixel = if options.aovs {
            std::mem::size_of::<GpuAov>()
        } else {
            std::mem::size_of::<GpuPixel>().max(std::mem::size_of::<GpuSums>())
        } as u64;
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
            let storage = vk::DescriptorType::STORAGE_BUFFER;
            let texels = vk::DescriptorType::UNIFORM_TEXEL_BUFFER;
            let bindings = [
                texels, texels, texels, storage, storage, texels, texels, storage, texels,
            ];
            // Specialisation constants 0 to 5 of shade.comp.
            let constants = [
                key.specular_model,
                key.pixels_per_invocation,
                key.loops,
                TILE / key.pixels_per_invocation,
                u32::from(key.aovs),
                u32::from(key.aovs),
            ];
            let p = ComputePipeline::new(&self.ctx, shaders::SHADE, &bindings, push, &constants)?;
            self.pipelines.insert(key, p);
        }
        Ok(&self.pipelines[&key])
    }

    /// Makes the pipeline that `render` will need for `scene` (over a
    /// G-buffer with covered pixels) ahead of the first frame. Optional. (A
    /// CPU driver such as lavapipe still compiles the shader to machine
    /// code at the frame's first dispatch; see `record_warm_up`.)
    pub fn prepare(&mut self, scene: &Scene, options: &RenderOptions) -> Result<()> {
        let lights = PackedLights::layout_of(&scene.lights);
        let px = self.pixels_per_invocation(options)?;
        let culled = culls(options.culling, lights.ranged());
        let runs = every_pixel_runs(&lights, culled);
        let key = pipeline_key(scene, options, px, &runs, culled.then_some(&lights));
        self.pipeline(key)?;
        Ok(())
    }

    fn pixels_per_invocation(&self, options: &RenderOptions) -> Result<u32> {
        let px = options
            .pixels_per_invocation
            .unwrap_or_else(|| self.default_pixels_per_invocation());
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
        let ctx = self.ctx.clone();
        let (w, h) = (g.width, g.height);
        let band = self.band_rows(w, h, options);
        let band_pixels = band as u64 * w as u64;
        let px = self.pixels_per_invocation(options)?;

        // Per-frame data.
        let groups = kind_groups(&scene.lights);
        let lights = PackedLights::from_groups(&groups);
        self.lights.fill(&ctx, &lights.texels)?;
        let materials: Vec<GpuMaterial> = scene
            .materials
            .iter()
            .map(|m| GpuMaterial::pack(m, scene.ambient))
            .collect();
        self.materials.fill(&ctx, &materials)?;

        let ranged = lights.ranged();
        let bounds = if ranged > 0 && options.culling != Culling::Off {
            covered_bounds(g)
        } else {
            None
        };
        let culled = bounds.is_some() && culls(options.culling, ranged);
        let mut stats = FrameStats {
            culled,
            pixels_per_invocation: px,
            ..FrameStats::default()
        };
        let started = Instant::now();
        let grid = match bounds {
            Some((lo, hi)) if culled => {
                let ranged: Vec<&Light> = groups[3].iter().chain(&groups[4]).copied().collect();
                LightGrid::build(&ranged, lo, hi)
            }
            _ => LightGrid::default(),
        };
        stats.cull_time_ns += started.elapsed().as_nanos() as u64;

        let mut push = ShadeConstants::for_scene(scene, w);
        let runs = every_pixel_runs(&lights, culled);
        [
            (push.directional_texel, push.directional_pairs),
            (push.plain_point_texel, push.plain_point_pairs),
            (push.point_texel, push.point_pairs),
            (push.plain_spot_texel, push.plain_spot_pairs),
            (push.spot_texel, push.spot_pairs),
        ] = runs.map(|run| (run.texel, run.pairs));
        let every_pixel_lights: u32 = runs.iter().map(|r| r.lights).sum();
        let every_pixel_pairs: u32 = runs.iter().map(|r| r.pairs).sum();
        let key = pipeline_key(scene, options, px, &runs, culled.then_some(&lights));
        self.pipeline(key)?;

        // Per-band buffers.
        ensure(
            &ctx,
            &mut self.color,
            "the colour band",
            band_pixels * std::mem::size_of::<[f32; 4]>() as u64,
            Direction::Download,
        )?;
        let aov_bytes =
            std::mem::size_of::<GpuAov>() as u64 * if options.aovs { band_pixels } else { 1 };
        ensure(
            &ctx,
            &mut self.aovs,
            "the AOV band",
            aov_bytes,
            Direction::Download,
        )?;
        // Unculled, the shader reads no list, but the bindings need targets.
        if !culled {
            self.tile_info.fill(&ctx, &[TileInfo::default()])?;
            self.tile_lights.fill(&ctx, &[[0.0f32; 4]])?;
        }
        // Lights the tiles' own lists may hold: at most three texels each,
        // in one texel buffer that may also hold the list of every ranged
        // light.
        let list_capacity = options
            .max_list_entries
            .unwrap_or(u64::MAX)
            .min((ctx.info.max_texel_buffer_elements / 3).saturating_sub(ranged as u64 + 2));

        let n = g.pixel_count();
        let mut rgba = vec![[0.0f32; 4]; n];
        let mut aov_out = options.aovs.then(|| vec![GpuAov::zeroed(); n]);
        let mut y0 = 0u32;
        // Whether the frame's lights and materials were copied to the device.
        let mut uploaded = false;
        while y0 < h {
            crate::cancel::check()?;
            let rows = band.min(h - y0);
            let start = y0 as usize * w as usize;
            let count = rows as usize * w as usize;
            let texels = self.pixels.reserve(&ctx, 2 * count as u64)?;
            GpuPixel::pack_into(g, start, bytemuck::cast_slice_mut(texels));
            push.rows = rows;
            push.tiles_x = w.div_ceil(TILE);

            let mut sequence = every_pixel_pairs;
            let covered = if culled {
                let started = Instant::now();
                let lists = TileLists::build(&grid, &lights, g, y0, rows, list_capacity);
                self.tile_info.fill(&ctx, &lists.tiles)?;
                let texels = self.tile_lights.reserve(&ctx, lists.texel_count() as u64)?;
                lists.write_texels(&lights, bytemuck::cast_slice_mut(texels));
                stats.cull_time_ns += started.elapsed().as_nanos() as u64;
                sequence += lists.longest_pairs;
                let covered: u64 = lists.covered.iter().map(|&c| c as u64).sum();
                stats.light_evaluations +=
                    lists.listed_evaluations + covered * every_pixel_lights as u64;
                stats.fallback_tiles += lists.fallback_tiles;
                lists.covered
            } else {
                let covered = covered_per_tile(g, y0, rows);
                let sum: u64 = covered.iter().map(|&c| c as u64).sum();
                stats.light_evaluations += sum * scene.lights.len() as u64;
                covered
            };
            // Only tiles with a covered pixel are shaded; the rest is
            // background, filled here.
            let occupied: Vec<u32> = (0..covered.len() as u32)
                .filter(|&t| covered[t as usize] > 0)
                .collect();
            self.occupied.fill(&ctx, &occupied)?;
            push.tile_count = occupied.len() as u32;
            push.tile_stride = push.tile_count.div_ceil(INTERLEAVE);
            let windows = sequence.div_ceil(PAIRS_PER_DISPATCH).max(1);
            let sums_bytes =
                std::mem::size_of::<GpuSums>() as u64 * if windows > 1 { count as u64 } else { 1 };
            ensure(
                &ctx,
                &mut self.partial,
                "the partial sums",
                sums_bytes,
                Direction::DeviceOnly,
            )?;

            if !occupied.is_empty() {
                self.bind(key)?;
                let s = &self.submit;
                s.begin()?;
                let (d, cmd) = (&ctx.device, s.cmd);
                let mut staged = self.pixels.record_copy(d, cmd);
                staged |= self.occupied.record_copy(d, cmd);
                if !uploaded {
                    staged |= self.lights.record_copy(d, cmd);
                    staged |= self.materials.record_copy(d, cmd);
                }
                if culled || !uploaded {
                    staged |= self.tile_info.record_copy(d, cmd);
                    staged |= self.tile_lights.record_copy(d, cmd);
                }
                uploaded = true;
                if staged {
                    s.barrier(
                        vk::PipelineStageFlags::TRANSFER,
                        vk::AccessFlags::TRANSFER_WRITE,
                        vk::PipelineStageFlags::COMPUTE_SHADER,
                        vk::AccessFlags::SHADER_READ,
                    );
                }
                self.record_warm_up(key);
                s.timestamp(0);
                self.record_shade(key, &mut push, sequence, windows)?;
                s.timestamp(1);
                self.record_output(count as u64, options.aovs)?;
                stats.device_time_ns +=
                    s.submit_and_wait("the shading dispatch", options.timeout, 2)?[0];
            }
            stats.bands += 1;

            let cb = slot_mut(&mut self.color, "the colour band")?;
            let colors: &[[f32; 4]] = bytemuck::cast_slice(&cb.host_bytes()[..count * 16]);
            let band_rgba = &mut rgba[start..start + count];
            band_rgba.copy_from_slice(colors);
            let background = [
                scene.background.x as f32,
                scene.background.y as f32,
                scene.background.z as f32,
                0.0,
            ];
            let mut band_aovs = match aov_out.as_mut() {
                Some(out) => {
                    let ab = slot_mut(&mut self.aovs, "the AOV band")?;
                    let bytes = count * std::mem::size_of::<GpuAov>();
                    let band = &mut out[start..start + count];
                    band.copy_from_slice(bytemuck::cast_slice(&ab.host_bytes()[..bytes]));
                    Some(band)
                }
                None => None,
            };
            for_each_empty_tile_pixel(&covered, w, rows, |i| {
                band_rgba[i] = background;
                if let Some(a) = band_aovs.as_mut() {
                    a[i] = GpuAov::zeroed();
                }
            });
            y0 += rows;
        }
        ctx.check_validation()?;

        stats.effective_evaluations = covered_pixels(g, 0, n) * scene.lights.len() as u64;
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

    /// Points the pipeline's bindings at this band's buffers.
    fn bind(&self, key: PipelineKey) -> Result<()> {
        let storage = |b: &Option<DeviceBuffer>, name: &str| -> Result<Binding> {
            let b = slot(b, name)?;
            Ok(Binding::Storage(b.device.raw, b.size()))
        };
        self.pipelines[&key].bind(&[
            Binding::Texels(self.pixels.view()?),
            Binding::Texels(self.lights.view()?),
            Binding::Texels(self.materials.view()?),
            storage(&self.color, "the colour band")?,
            storage(&self.aovs, "the AOV band")?,
            Binding::Texels(self.tile_info.view()?),
            Binding::Texels(self.tile_lights.view()?),
            storage(&self.partial, "the partial sums")?,
            Binding::Texels(self.occupied.view()?),
        ]);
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

    /// Records the shading of one band: the pixel's `sequence` of light
    /// pairs in `windows` of at most [`PAIRS_PER_DISPATCH`], one dispatch
    /// each.
    fn record_shade(
        &self,
        key: PipelineKey,
        push: &mut ShadeConstants,
        sequence: u32,
        windows: u32,
    ) -> Result<()> {
        let pipeline = &self.pipelines[&key];
        let groups = [push.tile_stride * INTERLEAVE, 1, 1];
        let base_flags = push.flags & !(FLAG_FIRST_WINDOW | FLAG_LAST_WINDOW);
        for w in 0..windows {
            push.window_begin = w * PAIRS_PER_DISPATCH;
            push.window_end = ((w + 1) * PAIRS_PER_DISPATCH).min(sequence);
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
        Ok(())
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
    fn record_output(&self, pixels: u64, aovs: bool) -> Result<()> {
        let color = slot(&self.color, "the colour band")?;
        self.record_download(&[color], pixels * 16);
        if aovs {
            // Same barriers again are harmless; the copy is what matters.
            let a = slot(&self.aovs, "the AOV band")?;
            self.record_download(&[a], pixels * std::mem::size_of::<GpuAov>() as u64);
        }
        Ok(())
    }
}
