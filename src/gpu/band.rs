//! One band of a frame, in the steps it goes through: its pixels and
//! per-pixel colours written for the device ([`upload_pixels`]), its
//! tiles' light lists built when the frame culls ([`tile_lists`]), the
//! band's buffers sized and its push constants set ([`prepare`]), its
//! light windows recorded and submitted ([`Shading::submit`]), and its
//! results copied into the frame's image ([`read_back`]).

use std::time::Instant;

use bytemuck::Zeroable;

use super::context::Context;
use super::cull::{
    DeviceLists, LightGrid, Listed, TileLists, covered_per_tile, digest_lists, list_pairs,
};
use super::frame::{FrameBuffers, Uploads};
use super::options::{FrameStats, RenderOptions, RenderProgress};
use super::pack::frame::{color_flags, pixel_colors_into};
use super::pipeline::ComputePipeline;
use super::plan::FramePlan;
use super::submit::Submitter;
use super::types::{
    FLAG_FIRST_WINDOW, FLAG_LAST_WINDOW, GpuAov, GpuPixel, INTERLEAVE, ShadeConstants, TILE, Texel,
    TileInfo,
};
use crate::error::Result;
use crate::gbuffer::GBuffer;
use crate::scene::Scene;

/// Light pairs one shading dispatch applies to a pixel at most: lavapipe
/// stops any shader loop after 65535 iterations (silently), counted over
/// all loops of an invocation group, so longer sequences are split over
/// several dispatches that carry partial sums. Each pair is one iteration;
/// the loops' own overhead is a handful more.
pub const PAIRS_PER_DISPATCH: u32 = 16384;

/// Rows `y0..y0 + rows` of a frame.
#[derive(Debug, Clone, Copy)]
pub struct Band {
    pub y0: u32,
    pub rows: u32,
}

impl Band {
    /// Its pixels' indices in the frame `width` wide.
    pub fn pixels(&self, width: u32) -> std::ops::Range<usize> {
        let start = self.y0 as usize * width as usize;
        start..start + self.rows as usize * width as usize
    }

    fn pixel_count(&self, width: u32) -> u64 {
        self.rows as u64 * width as u64
    }
}

/// What a band's tiles hold.
pub struct Tiles {
    /// Covered pixels per tile.
    pub covered: Vec<u32>,
    /// The tiles with a covered pixel: the ones shaded.
    pub occupied: Vec<u32>,
    /// The light pairs of the longest pixel sequence: every pixel's runs
    /// and the longest list.
    pub sequence: u32,
    /// Whether the lists are built on the device, before the shading.
    pub device: bool,
}

/// Where a band's lists come from on the host.
pub enum Lists<'a> {
    /// None: the frame does not cull.
    None,
    /// The host, from the frame's grid.
    Host(&'a LightGrid),
}

/// The lights the tiles' own host lists may hold: at most three texels
/// each, in one texel buffer that may also hold the list of every ranged
/// light (and at most `max_list_entries`).
pub fn host_capacity(ctx: &Context, plan: &FramePlan, options: &RenderOptions) -> u64 {
    options.max_list_entries.unwrap_or(u64::MAX).min(
        (ctx.info.max_texel_buffer_elements / 3).saturating_sub(plan.lights.ranged() as u64 + 2),
    )
}

impl Tiles {
    /// The dispatches the band's light loop is cut into.
    pub fn windows(&self) -> u32 {
        self.sequence.div_ceil(PAIRS_PER_DISPATCH).max(1)
    }
}

/// Writes the band's G-buffer pixels and per-pixel colours (or a zero
/// placeholder where the G-buffer has none) into the frame's buffers;
/// returns the flags that say which colours the band has.
pub fn upload_pixels(
    ctx: &std::sync::Arc<Context>,
    frame: &mut FrameBuffers,
    g: &GBuffer,
    band: Band,
) -> Result<u32> {
    let pixels = band.pixel_count(g.width);
    let start = band.pixels(g.width).start;
    let texels = frame.pixels.reserve(ctx, 2 * pixels)?;
    GpuPixel::pack_into(g, start, bytemuck::cast_slice_mut(texels));
    let flags = color_flags(g);
    if flags == 0 {
        frame.colors.fill(ctx, &[Texel::default()])?;
    } else {
        let texels = frame.colors.reserve(ctx, 2 * pixels)?;
        pixel_colors_into(g, start, bytemuck::cast_slice_mut(texels));
    }
    Ok(flags)
}

/// The band's tiles: with host culling, their lists built and written
/// into the frame's list buffers (the time counted as culling; the light
/// evaluations, tests and fallback tiles counted into `stats`); without,
/// their covered pixels. Lists built on the device are counted by
/// [`device_tiles`].
#[allow(clippy::too_many_arguments)] // the band's inputs, each an argument
pub fn tile_lists(
    ctx: &std::sync::Arc<Context>,
    frame: &mut FrameBuffers,
    plan: &FramePlan,
    lists: Lists,
    g: &GBuffer,
    band: Band,
    options: &RenderOptions,
    stats: &mut FrameStats,
) -> Result<Tiles> {
    let every_pixel = plan.every_pixel_lights as u64;
    let grid = match lists {
        Lists::Host(grid) => grid,
        Lists::None => {
            let covered = covered_per_tile(g, band.y0, band.rows);
            let sum: u64 = covered.iter().map(|&c| c as u64).sum();
            stats.light_evaluations += sum * every_pixel;
            let needed = windows_needed(plan, std::iter::empty());
            stats.light_windows_needed = stats.light_windows_needed.max(needed);
            return Ok(Tiles::new(covered, plan.every_pixel_pairs));
        }
    };
    let capacity = host_capacity(ctx, plan, options);
    let started = Instant::now();
    let lists = TileLists::build(grid, &plan.lights, g, band.y0, band.rows, capacity);
    frame.tile_info.fill(ctx, &lists.tiles)?;
    let texels = frame.tile_lights.reserve(ctx, lists.texel_count() as u64)?;
    let texels: &mut [Texel] = bytemuck::cast_slice_mut(texels);
    lists.write_texels(&plan.lights, texels);
    stats.cull_time_ns += started.elapsed().as_nanos() as u64;
    stats.cull_tests += lists.tests;
    if options.measure_lists {
        // (The buffer holds a texel at least, past an empty band's lists.)
        let texels = &texels[..lists.texel_count()];
        measure(&lists.tiles, texels, g, band, stats);
    }
    let covered: u64 = lists.covered.iter().map(|&c| c as u64).sum();
    stats.light_evaluations += lists.listed_evaluations + covered * every_pixel;
    stats.fallback_tiles += lists.fallback_tiles;
    stats.culled_tiles += lists.covered.iter().filter(|&&c| c > 0).count() as u64;
    stats.list_entries += lists
        .tiles
        .iter()
        .zip(&lists.covered)
        .filter(|(_, c)| **c > 0)
        .map(|(t, _)| 2 * (t.point_pairs + t.spot_pairs) as u64)
        .sum::<u64>();
    let needed = windows_needed(
        plan,
        lists.tiles.iter().map(|t| (t.point_pairs, t.spot_pairs)),
    );
    stats.light_windows_needed = stats.light_windows_needed.max(needed);
    Ok(Tiles::new(
        lists.covered,
        plan.every_pixel_pairs + lists.longest_pairs,
    ))
}

/// Counts what `tiles`' lists (records in `texels`) list into `stats`:
/// their light-pixel pairs, those that contribute, and the lists' digest.
fn measure(tiles: &[TileInfo], texels: &[Texel], g: &GBuffer, band: Band, stats: &mut FrameStats) {
    let (listed, contributing) = list_pairs(tiles, texels, g, band.y0, band.rows);
    stats.listed_pairs += listed;
    stats.contributing_pairs += contributing;
    digest_lists(&mut stats.lists_digest, tiles, texels);
}

/// The light windows a band's longest pixel sequence needs: its every-pixel
/// runs and the longest of `lists` (each a tile's point and spot pairs).
fn windows_needed(plan: &FramePlan, lists: impl Iterator<Item = (u32, u32)>) -> u32 {
    let longest = lists.map(|(p, s)| p + s).max().unwrap_or(0);
    (plan.every_pixel_pairs + longest)
        .div_ceil(PAIRS_PER_DISPATCH)
        .max(1)
}

/// The band's tiles from lists the device built, counted into `stats` as
/// [`tile_lists`] counts host lists (and, with `measure_lists`, their
/// pairs and digest, from the lists brought back).
pub fn device_tiles(
    device: &mut DeviceLists,
    plan: &FramePlan,
    g: &GBuffer,
    band: Band,
    listed: Listed,
    options: &RenderOptions,
    stats: &mut FrameStats,
) -> Result<Tiles> {
    let every_pixel = plan.every_pixel_lights as u64;
    let pairs = |(p, s): (u32, u32)| (p.div_ceil(2), s.div_ceil(2));
    for (&(p, s), &c) in listed.counts.iter().zip(&listed.covered) {
        stats.light_evaluations += c as u64 * (every_pixel + (p + s) as u64);
        if c > 0 {
            stats.culled_tiles += 1;
            stats.list_entries += 2 * (p.div_ceil(2) + s.div_ceil(2)) as u64;
        }
    }
    let needed = windows_needed(plan, listed.counts.iter().map(|&c| pairs(c)));
    stats.light_windows_needed = stats.light_windows_needed.max(needed);
    if options.measure_lists {
        let (info, texels) = device.lists(listed.covered.len(), listed.texels as usize)?;
        measure(&info, &texels, g, band, stats);
    }
    let mut tiles = Tiles::new(
        listed.covered,
        plan.every_pixel_pairs + listed.longest_pairs,
    );
    tiles.device = true;
    Ok(tiles)
}

impl Tiles {
    fn new(covered: Vec<u32>, sequence: u32) -> Tiles {
        let occupied = (0..covered.len() as u32)
            .filter(|&t| covered[t as usize] > 0)
            .collect();
        Tiles {
            covered,
            occupied,
            sequence,
            device: false,
        }
    }
}

/// Uploads the band's occupied tiles, sizes its per-pixel buffers for its
/// windows, and gives its push constants (all except the window's fields).
pub fn prepare(
    ctx: &std::sync::Arc<Context>,
    frame: &mut FrameBuffers,
    plan: &FramePlan,
    band: Band,
    g: &GBuffer,
    tiles: &Tiles,
    color_flags: u32,
) -> Result<ShadeConstants> {
    let pixels = band.pixel_count(g.width);
    frame.occupied.fill(ctx, &tiles.occupied)?;
    let windows = tiles.windows();
    frame.size_partial(ctx, pixels, windows)?;
    frame.size_spectral(
        ctx,
        pixels,
        (plan.key.spectrum_texels, plan.key.partial_spectra()),
        windows,
    )?;
    let mut push = plan.push;
    push.flags |= color_flags;
    push.rows = band.rows;
    push.tiles_x = g.width.div_ceil(TILE);
    push.tile_count = tiles.occupied.len() as u32;
    push.tile_stride = push.tile_count.div_ceil(INTERLEAVE);
    Ok(push)
}

/// What one band's submissions need: the device, the frame's buffers, the
/// command buffer and the frame's pipeline.
pub struct Shading<'a> {
    pub ctx: &'a std::sync::Arc<Context>,
    pub frame: &'a FrameBuffers,
    pub submit: &'a Submitter,
    pub pipeline: &'a ComputePipeline,
    /// The device lists, when the band's are built there.
    pub device: Option<&'a DeviceLists>,
}

impl Shading<'_> {
    /// Shades the band's occupied tiles, one submission per light window
    /// (so that progress is told and a cancel noticed between them; the
    /// partial sums stay on the device), the first with the staging copies
    /// `uploads` names, the last with the copies of its results back.
    #[allow(clippy::too_many_arguments)] // the band's steps, each an argument
    pub fn submit(
        &self,
        plan: &FramePlan,
        mut push: ShadeConstants,
        tiles: &Tiles,
        band_pixels: u64,
        uploads: Uploads,
        options: &RenderOptions,
        progress: &mut RenderProgress,
        stats: &mut FrameStats,
    ) -> Result<()> {
        let s = self.submit;
        let windows = tiles.windows();
        stats.light_windows = stats.light_windows.max(windows);
        let device = self.device.filter(|_| tiles.device);
        let lists = device.map(DeviceLists::list_bindings).transpose()?;
        self.pipeline.bind(&self.frame.bindings(lists)?)?;
        for w in 0..windows {
            if w > 0 {
                crate::cancel::check(options.cancel.as_ref())?;
            }
            // `begin` orders this submission after the last one: a window
            // reads the sums the one before wrote.
            s.begin()?;
            if w == 0 {
                let staged = self.frame.record_uploads(&self.ctx.device, s.cmd, uploads);
                s.after_uploads(staged);
                self.record_warm_up();
            }
            s.timestamp(0);
            self.record_window(&mut push, tiles.sequence, (w, windows));
            s.timestamp(1);
            if w + 1 == windows {
                let outputs =
                    self.frame
                        .outputs(band_pixels, options.aovs, plan.key.spectrum_texels)?;
                for (buffer, bytes) in outputs {
                    s.record_download(buffer, bytes);
                }
            }
            let times = s.submit_and_wait(
                "the shading dispatch",
                options.timeout,
                2,
                options.cancel.as_ref(),
            )?;
            stats.device_time_ns += times.iter().sum::<u64>();
            progress.tell(w + 1, windows, options);
        }
        Ok(())
    }

    /// Records a dispatch over no tile. A CPU driver such as lavapipe
    /// compiles a shader (for the state it is bound with) when it first
    /// runs, not when its pipeline is made: hundreds of milliseconds for
    /// this one, which belong before the timestamps, not in the shading
    /// time. Elsewhere it costs one empty workgroup.
    fn record_warm_up(&self) {
        let push = ShadeConstants::zeroed(); // tile_count 0: returns at once
        self.pipeline
            .record_dispatch(self.submit.cmd, bytemuck::bytes_of(&push), [1, 1, 1]);
    }

    /// Records window `w` of a band's `windows`: the dispatch that applies
    /// light pairs `w × PAIRS_PER_DISPATCH` onwards (at most
    /// [`PAIRS_PER_DISPATCH`]) of the pixels' `sequence`.
    fn record_window(&self, push: &mut ShadeConstants, sequence: u32, (w, windows): (u32, u32)) {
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
        self.pipeline
            .record_dispatch(self.submit.cmd, bytemuck::bytes_of(&*push), groups);
        push.flags = base_flags;
    }
}

impl RenderProgress {
    /// Moves to window `window` of `windows` of the band, and tells the
    /// hook.
    pub(super) fn tell(&mut self, window: u32, windows: u32, options: &RenderOptions) {
        (self.window, self.windows) = (window, windows);
        if let Some(hook) = &options.progress {
            hook(self);
        }
    }
}

/// Where a band's results go: its rows of the colour, the AOVs and a
/// spectral frame's band values (in the frame's image, or a band's own).
pub struct BandOut<'a> {
    pub rgba: &'a mut [[f32; 4]],
    pub aovs: Option<&'a mut [GpuAov]>,
    pub values: Option<&'a mut [f32]>,
}

/// Copies a shaded band's colour (and AOVs, and band values) into `out`,
/// and fills its empty tiles with the background. A band with no
/// occupied tile was not shaded: all of it is background.
pub fn read_back(
    frame: &mut FrameBuffers,
    scene: &Scene,
    (width, rows): (u32, u32),
    tiles: &Tiles,
    out: BandOut<'_>,
) -> Result<()> {
    let count = out.rgba.len();
    let shaded = !tiles.occupied.is_empty();
    let band_rgba = out.rgba;
    if shaded {
        band_rgba.copy_from_slice(frame.color(count)?);
    }
    let mut band_aovs = match out.aovs {
        Some(band) => {
            if shaded {
                band.copy_from_slice(frame.aovs(count)?);
            }
            Some(band)
        }
        None => None,
    };
    let mut band_values = match (out.values, &scene.spectral) {
        (Some(values), Some(spectral)) => {
            let n = spectral.wavelengths.count as usize;
            if shaded {
                let t = super::pack::spectral::texels_per_spectrum(&spectral.wavelengths) as usize;
                let texels = frame.spectrum(count * t)?;
                for (pixel, texels) in values.chunks_exact_mut(n).zip(texels.chunks_exact(t)) {
                    let flat: &[f32] = bytemuck::cast_slice(texels);
                    pixel.copy_from_slice(&flat[..n]);
                }
            }
            Some((values, &spectral.background))
        }
        _ => None,
    };
    let bg = scene.background.as_vec3();
    let background = [bg.x, bg.y, bg.z, 0.0];
    for_each_empty_tile_pixel(&tiles.covered, width, rows, |i| {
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
