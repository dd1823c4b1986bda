//! Device culling: a band's tile lists built by `shaders/cull.comp` by
//! the host's algorithm, so that `TileInfo` and the lists are the host's
//! bit for bit (tested against them).
//!
//! The frame's grid is binned on the device with its first band, from the
//! host's plan (`GridPlan`: each level's size and place, each ranged
//! light's f32 sphere): six passes of the host's counting sort, in
//! workgroups that each take a chunk of lights or cells (O(L) a frame).
//! On a CPU device the host bins it instead (unless told otherwise:
//! `RenderOptions::device_grid`), faster on the same cores, and it is
//! copied with the first band ([`DeviceGrid`]).
//! Each band is one submission before its shading, in dispatches none of
//! which grows with the light count:
//!
//! 1. a one-workgroup LIST that resets the totals;
//! 2. LIST: per block of 4×4 tiles, its tiles' boxes, its query boxes, a
//!    walk of the grid's cells within reach, its candidates sorted, and
//!    each tile's lights written to its run of hits;
//! 3. SCAN: the tiles' `TileInfo` in tile order, and the totals;
//! 4. FILL: per block, its tiles' lists copied from the lights' records.
//!
//! The host waits for it and reads the totals: the longest list sizes the
//! shading's light windows exactly. Hits or lists past their buffers grow
//! the buffer and the passes run again, before any shading; a block the
//! device cannot list (more candidates than its shared memory holds,
//! 2,048, or more loop iterations than lavapipe allows) or lists past what
//! host lists may hold hand the band to the
//! host's lists (counted in `FrameStats::device_cull_overflows`). No band
//! is shaded twice.

use std::sync::Arc;

use ash::vk;
use bytemuck::Zeroable;

use super::grid::{DeviceGrid, FrameGrid};
use crate::error::{Error, Result};
use crate::gpu::bindings::{self, Binding};
use crate::gpu::buffer::{Direction, StorageBuffer, TexelBuffer};
use crate::gpu::context::Context;
use crate::gpu::pack::lights::PackedLights;
use crate::gpu::pipeline::ComputePipeline;
use crate::gpu::shaders;
use crate::gpu::submit::Submitter;
use crate::gpu::types::{
    CULL_BLOCK_TILES, CULL_CANDIDATES, CULL_FAILED, CULL_GRID_CHUNK, CULL_GRID_LIGHTS,
    CULL_PASS_FILL, CULL_PASS_GRID_COUNT, CULL_PASS_GRID_SCATTER, CULL_PASS_GRID_STARTS,
    CULL_PASS_GRID_SUMS, CULL_PASS_GRID_TOP, CULL_PASS_GRID_ZERO, CULL_PASS_LIST, CULL_PASS_SCAN,
    CullConstants, CullLevel, CullTotals, SPEC_CULL_GROUP, SPEC_CULL_PASS, TEXEL_BYTES, TILE,
    Texel, TileHits, TileInfo,
};

/// The lists' room at first, in texels (16 MiB); it grows to what a band
/// needs.
const FIRST_CAPACITY: u64 = 1 << 20;

/// The hits' room at first, in lights.
const FIRST_HITS: u64 = 1 << 19;

/// The split tiles' extra boxes' room at first.
const FIRST_BOXES: u64 = 1 << 14;

/// An extra box's bytes: two texels.
const BOX_BYTES: u64 = 2 * TEXEL_BYTES;

/// The loop iterations one LIST workgroup may run on a CPU device:
/// lavapipe stops every loop of a shader run after 65,535 in all
/// (docs/performance.md), and the shader counts its own loops, all but a
/// few short ones, which the rest leaves room for.
const CPU_LOOP_BUDGET: u32 = 60_000;

/// The passes, in the order of their pipelines.
const PASSES: [u32; 9] = [
    CULL_PASS_LIST,
    CULL_PASS_SCAN,
    CULL_PASS_FILL,
    CULL_PASS_GRID_ZERO,
    CULL_PASS_GRID_COUNT,
    CULL_PASS_GRID_SUMS,
    CULL_PASS_GRID_TOP,
    CULL_PASS_GRID_STARTS,
    CULL_PASS_GRID_SCATTER,
];

/// The workgroups a grid pass dispatches at most (the least
/// `maxComputeWorkGroupCount` a device may have); each takes chunks in
/// turn.
const MAX_GROUPS: u32 = 65_535;

/// The device lists' pipelines and buffers, kept between frames.
pub struct DeviceLists {
    // Fields drop in order: buffers and the pipelines before the context.
    pub tile_info: StorageBuffer,
    pub tile_lights: StorageBuffer,
    spheres: StorageBuffer,
    lights: StorageBuffer,
    light_spheres: StorageBuffer,
    cell_starts: StorageBuffer,
    places: StorageBuffer,
    sums: StorageBuffer,
    levels: StorageBuffer,
    tile_hits: StorageBuffer,
    hit_lights: StorageBuffer,
    totals: StorageBuffer,
    extra_boxes: StorageBuffer,
    /// Every pass's, by `CULL_PASS_*`, once made.
    pipelines: Vec<ComputePipeline>,
    /// The lists' room in texels, the hits' in lights, and the extra
    /// boxes'.
    capacity: u64,
    hit_capacity: u64,
    box_capacity: u64,
    /// The frame's grid is binned (or copied) with its first band.
    grid_pending: bool,
    /// Whether the device bins it.
    grid_on_device: bool,
    /// The band's push constants.
    push: CullConstants,
}

/// A band's lists, built on the device.
#[derive(Debug, Clone, Default)]
pub struct Listed {
    /// Per tile: covered pixels, and the points and spots listed.
    pub covered: Vec<u32>,
    pub counts: Vec<(u32, u32)>,
    /// The most pairs of any tile's list.
    pub longest_pairs: u32,
    /// The lists' texels.
    pub texels: u32,
}

/// What a band's culling reads of the frame's buffers, and how it waits.
pub struct BandInputs<'a> {
    /// The band's pixels and the frame's lights, written by the host.
    pub pixels: &'a TexelBuffer,
    pub lights: &'a TexelBuffer,
    /// Records the staging copies of what the host wrote for the band
    /// (and the frame, with its first band); whether there were any.
    pub record_uploads: &'a dyn Fn(vk::CommandBuffer) -> bool,
    pub timeout: std::time::Duration,
    pub cancel: Option<&'a crate::CancelToken>,
}

/// What a band's device culling did.
#[derive(Debug, Clone, Default)]
pub struct Outcome {
    /// The lists, or `None` where the band must take host lists.
    pub listed: Option<Listed>,
    /// Sphere–box tests done, over all runs.
    pub tests: u64,
    /// Dispatches recorded.
    pub dispatches: u32,
    /// Runs of passes after a buffer grew.
    pub reruns: u32,
    /// Device time of the culling, in ns, and of it the grid's binning.
    pub device_ns: u64,
    pub grid_ns: u64,
}

impl Default for DeviceLists {
    fn default() -> Self {
        DeviceLists::new()
    }
}

/// Which runs of passes a band records.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Run {
    /// LIST, SCAN and FILL.
    All,
    /// FILL again, after the lists' buffer grew.
    Fill,
}

impl DeviceLists {
    pub fn new() -> DeviceLists {
        let rgba32f = vk::Format::R32G32B32A32_SFLOAT;
        DeviceLists {
            tile_info: StorageBuffer::texels(
                "the device tile lists",
                Direction::Download,
                vk::Format::R32G32B32A32_UINT,
                std::mem::size_of::<TileInfo>() as u64,
            ),
            tile_lights: StorageBuffer::texels(
                "the device tile light lists",
                Direction::Download,
                rgba32f,
                TEXEL_BYTES,
            ),
            spheres: StorageBuffer::new("the light grid's spheres", Direction::Upload),
            lights: StorageBuffer::new("the light grid's lights", Direction::Upload),
            light_spheres: StorageBuffer::new("the ranged lights' spheres", Direction::Upload),
            cell_starts: StorageBuffer::new("the light grid's cells", Direction::Upload),
            places: StorageBuffer::new("the lights' places in the grid", Direction::DeviceOnly),
            sums: StorageBuffer::new("the grid's chunk sums", Direction::DeviceOnly),
            levels: StorageBuffer::new("the light grid's levels", Direction::Upload),
            tile_hits: StorageBuffer::new("the tiles' hits", Direction::Download),
            hit_lights: StorageBuffer::new("the tiles' hit lights", Direction::DeviceOnly),
            totals: StorageBuffer::new("the culling totals", Direction::Download),
            extra_boxes: StorageBuffer::new("the split tiles' boxes", Direction::DeviceOnly),
            pipelines: Vec::new(),
            capacity: 0,
            hit_capacity: FIRST_HITS,
            box_capacity: FIRST_BOXES,
            grid_pending: false,
            grid_on_device: false,
            push: bytemuck::Zeroable::zeroed(),
        }
    }

    /// Sets the rooms the lists (texels), hits (lights) and split tiles'
    /// extra boxes start from; they grow as bands need.
    pub fn set_room(&mut self, texels: u64, hits: u64, boxes: u64) {
        self.capacity = texels.max(1);
        self.hit_capacity = hits.max(1);
        self.box_capacity = boxes.max(1);
    }

    /// The most texels the lists may take on this device: one storage
    /// buffer, one texel view.
    fn limit(ctx: &Context) -> u64 {
        ctx.info
            .max_texel_buffer_elements
            .min(ctx.info.max_storage_buffer_range / TEXEL_BYTES)
    }

    /// Gets a frame ready: the pipelines made when first needed, the
    /// grid's buffers sized and written for the device (binned there with
    /// the first band where `on_device`, else the host's binning, copied
    /// with it), and the push constants' frame fields. `Ok(false)` where
    /// the grid does not fit the device's buffers: the frame then culls
    /// on the host.
    pub fn prepare_frame(
        &mut self,
        ctx: &Arc<Context>,
        grid: &FrameGrid,
        lights: &PackedLights,
        on_device: bool,
    ) -> Result<bool> {
        let Some(group) = ctx.info.cull_workgroup else {
            return Ok(false);
        };
        if self.pipelines.is_empty() {
            let push = std::mem::size_of::<CullConstants>() as u32;
            for pass in PASSES {
                self.pipelines
                    .push(ComputePipeline::with_subgroup::<bindings::Cull>(
                        ctx,
                        shaders::CULL,
                        push,
                        &[(SPEC_CULL_PASS, pass), (SPEC_CULL_GROUP, group)],
                        Some(group),
                    )?);
            }
        }
        let plan = &grid.plan;
        let ranged = plan.lights() as u64;
        debug_assert_eq!(ranged, lights.ranged() as u64);
        // The cells' slots: every level's, the large lights', the end.
        let slots = plan.cells() as u64 + 2;
        let range = ctx.info.max_storage_buffer_range;
        let fits = ranged * TEXEL_BYTES <= range && slots * 4 <= range && slots < u32::MAX as u64;
        if !fits {
            return Ok(false);
        }
        let spheres = plan.device_spheres();
        self.light_spheres.fill(
            ctx,
            if spheres.is_empty() {
                &[[0.0; 4]]
            } else {
                spheres
            },
        )?;
        let (levels, large_slot, cell_chunks, light_chunks) = if on_device {
            let cell_chunks = slots.div_ceil(CULL_GRID_CHUNK as u64);
            let light_chunks = ranged.div_ceil(CULL_GRID_LIGHTS as u64);
            self.spheres.ensure(ctx, ranged.max(1) * TEXEL_BYTES)?;
            self.lights.ensure(ctx, ranged.max(1) * 4)?;
            self.places.ensure(ctx, ranged.max(1) * 8)?;
            self.cell_starts.ensure(ctx, slots * 4)?;
            self.sums.ensure(ctx, cell_chunks * 4)?;
            (
                plan.device_levels(),
                plan.cells(),
                cell_chunks,
                light_chunks,
            )
        } else {
            let DeviceGrid {
                spheres,
                lights: entry_lights,
                levels,
                cell_starts,
                large_slot,
            } = grid.host().device_grid();
            self.spheres.fill(ctx, &pad(spheres, [0.0; 4]))?;
            self.lights.fill(ctx, &pad(entry_lights, 0))?;
            self.cell_starts.fill(ctx, &cell_starts)?;
            // Bound, if unused.
            self.places.ensure(ctx, 8)?;
            self.sums.ensure(ctx, 4)?;
            (levels, large_slot, 0, 0)
        };
        let level_count = levels.len() as u32;
        self.levels.fill(ctx, &pad(levels, CullLevel::zeroed()))?;
        self.grid_pending = true;
        self.grid_on_device = on_device;
        let group_size = plan.group_size();
        let (grid_lo, grid_hi) = plan.bounds_f32();
        self.push = CullConstants {
            origin: plan.origin_f32(),
            group_size,
            group_inv: 1.0 / group_size,
            levels: level_count,
            large_slot,
            ranged_lights: ranged as u32,
            ranged_points: lights.ranged_points.lights,
            point_texel: lights.ranged_points.texel,
            spot_texel: lights.ranged_spots.texel,
            padding_texel: lights.padding_texel,
            candidate_cap: CULL_CANDIDATES,
            budget: if ctx.info.device_type == crate::gpu::adapter::DeviceType::Cpu {
                CPU_LOOP_BUDGET
            } else {
                u32::MAX
            },
            grid_lo,
            grid_hi,
            cell_chunks: cell_chunks as u32,
            light_chunks: light_chunks as u32,
            ..CullConstants::zeroed()
        };
        Ok(true)
    }

    /// Culls the band of `rows` rows of `width` pixels that `inputs`
    /// holds: one submission, waited for, and more where a buffer must
    /// grow. `host_room` is the most entries host lists may hold (lists
    /// past it are the host's, which fall back); `measure` also brings the
    /// lists back to the host.
    #[allow(clippy::too_many_arguments)] // the band's inputs, each an argument
    pub fn cull_band(
        &mut self,
        ctx: &Arc<Context>,
        submit: &Submitter,
        inputs: &BandInputs,
        (width, rows): (u32, u32),
        host_room: u64,
        measure: bool,
    ) -> Result<Outcome> {
        let tiles_x = width.div_ceil(TILE);
        let tile_rows = rows.div_ceil(TILE);
        let tiles = tiles_x * tile_rows;
        let group = ctx.info.cull_workgroup.unwrap_or(1);
        let mut outcome = Outcome::default();
        // SCAN's one workgroup takes the tiles `group` at a time.
        if self.push.budget != u32::MAX && tiles / group + 2 > self.push.budget {
            return Ok(outcome);
        }
        let limit = Self::limit(ctx);
        if self.capacity == 0 {
            self.capacity = FIRST_CAPACITY.min(limit);
        }
        let tile_bytes = tiles.max(1) as u64 * std::mem::size_of::<TileInfo>() as u64;
        self.tile_info.ensure(ctx, tile_bytes)?;
        self.tile_hits.ensure(ctx, tile_bytes)?;
        self.totals
            .ensure(ctx, std::mem::size_of::<CullTotals>() as u64)?;
        self.push.width = width;
        self.push.rows = rows;
        self.push.tiles_x = tiles_x;
        self.push.tile_rows = tile_rows;
        self.push.tile_count = tiles;
        self.push.blocks_x = tiles_x.div_ceil(CULL_BLOCK_TILES);
        let block_rows = tile_rows.div_ceil(CULL_BLOCK_TILES);

        let mut run = Run::All;
        let mut first = true;
        loop {
            self.tile_lights.ensure(ctx, self.capacity * TEXEL_BYTES)?;
            self.hit_lights.ensure(ctx, self.hit_capacity * 4)?;
            self.extra_boxes
                .ensure(ctx, self.box_capacity * BOX_BYTES)?;
            self.push.box_capacity = self.box_capacity.min(u32::MAX as u64) as u32;
            self.push.capacity_texels = self.capacity.min(u32::MAX as u64) as u32;
            self.push.hit_capacity = self.hit_capacity.min(u32::MAX as u64) as u32;
            self.bind(inputs)?;
            submit.begin()?;
            if first {
                let mut staged = (inputs.record_uploads)(submit.cmd);
                if self.grid_pending {
                    staged |= self.light_spheres.record_upload(&ctx.device, submit.cmd);
                    staged |= self.levels.record_upload(&ctx.device, submit.cmd);
                    if !self.grid_on_device {
                        for b in [&self.spheres, &self.lights, &self.cell_starts] {
                            staged |= b.record_upload(&ctx.device, submit.cmd);
                        }
                    }
                }
                submit.after_uploads(staged);
            }
            let grid = self.grid_pending && self.grid_on_device;
            let (dispatches, stamps) = self.record(submit, run, grid, block_rows)?;
            outcome.dispatches += dispatches;
            for (buffer, bytes) in self.downloads(tiles, measure)? {
                submit.record_download(buffer, bytes);
            }
            let times = submit.submit_and_wait(
                "the culling dispatch",
                inputs.timeout,
                stamps,
                inputs.cancel,
            )?;
            outcome.device_ns += times.iter().sum::<u64>();
            if stamps == 3 {
                outcome.grid_ns += times[0];
            }
            self.grid_pending = false;
            first = false;

            let totals = self.read_totals()?;
            if run == Run::All {
                outcome.tests += (totals.tests_carry as u64) << 32 | totals.tests as u64;
            }
            let range = ctx.info.max_storage_buffer_range;
            if totals.boxes as u64 > self.box_capacity {
                // More split tiles' boxes than room (their blocks failed):
                // more room, and the passes again.
                let grown = (totals.boxes as u64).next_power_of_two();
                if grown * BOX_BYTES > range {
                    return Ok(outcome);
                }
                self.box_capacity = grown;
                outcome.reruns += 1;
                run = Run::All;
                continue;
            }
            if totals.failed_blocks > 0 {
                return Ok(outcome);
            }
            if totals.hits as u64 > self.hit_capacity {
                // More hits than room: more room, and the passes again.
                let grown = (totals.hits as u64).next_power_of_two();
                if grown * 4 > range {
                    return Ok(outcome);
                }
                self.hit_capacity = grown;
                outcome.reruns += 1;
                run = Run::All;
                continue;
            }
            if 2 * totals.pairs as u64 > host_room {
                return Ok(outcome); // host lists, which fall back past their room
            }
            if totals.texels as u64 > self.capacity {
                if totals.texels as u64 > limit {
                    return Ok(outcome);
                }
                self.capacity = (totals.texels as u64).next_power_of_two().min(limit);
                outcome.reruns += 1;
                run = Run::Fill;
                continue;
            }
            outcome.listed = Some(self.listed(tiles, &totals)?);
            return Ok(outcome);
        }
    }

    /// Binds the pipelines to the buffers.
    fn bind(&self, inputs: &BandInputs) -> Result<()> {
        for pipeline in &self.pipelines {
            pipeline.bind(&bindings::Cull {
                pixel_texels: Binding::texels(inputs.pixels)?,
                light_texels: Binding::texels(inputs.lights)?,
                grid_spheres: Binding::storage(self.spheres.get()?),
                grid_lights: Binding::storage(self.lights.get()?),
                light_spheres: Binding::storage(self.light_spheres.get()?),
                cell_starts: Binding::storage(self.cell_starts.get()?),
                levels: Binding::storage(self.levels.get()?),
                tile_info: Binding::storage(self.tile_info.get()?),
                tile_lights: Binding::storage(self.tile_lights.get()?),
                tile_hits: Binding::storage(self.tile_hits.get()?),
                hit_lights: Binding::storage(self.hit_lights.get()?),
                totals: Binding::storage(self.totals.get()?),
                extra_boxes: Binding::storage(self.extra_boxes.get()?),
                grid_places: Binding::storage(self.places.get()?),
                grid_sums: Binding::storage(self.sums.get()?),
            })?;
        }
        Ok(())
    }

    /// Records `run`'s dispatches (after the grid's passes with `grid`),
    /// the passes between the submission's timestamps (the grid's between
    /// the first two); returns the dispatches and timestamps recorded.
    fn record(&self, s: &Submitter, run: Run, grid: bool, block_rows: u32) -> Result<(u32, u32)> {
        if self.pipelines.len() != PASSES.len() {
            return Err(Error::Internal(
                "device culling used before its frame".into(),
            ));
        }
        let pass = |p: u32| &self.pipelines[p as usize];
        let (list, scan, fill) = (
            pass(CULL_PASS_LIST),
            pass(CULL_PASS_SCAN),
            pass(CULL_PASS_FILL),
        );
        let after = || {
            s.barrier(
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::AccessFlags::SHADER_WRITE | vk::AccessFlags::SHADER_READ,
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE,
            )
        };
        // Over no tile and no light: LIST only resets the totals, the
        // others return.
        let nothing = CullConstants {
            tiles_x: 0,
            tile_rows: 0,
            tile_count: 0,
            ranged_lights: 0,
            cell_chunks: 0,
            light_chunks: 0,
            ..self.push
        };
        let push = bytemuck::bytes_of(&self.push);
        // After the last submission's reads of these buffers.
        after();
        // Each pass over nothing (a CPU driver compiles a shader when it
        // first runs it: not inside the timestamps), SCAN's last, which
        // resets the totals.
        let nothing = bytemuck::bytes_of(&nothing);
        let blocks = [self.push.blocks_x, block_rows, 1];
        let mut dispatches = 0;
        let mut dispatch = |p: &ComputePipeline, push: &[u8], groups: [u32; 3]| {
            p.record_dispatch(s.cmd, push, groups);
            dispatches += 1;
        };
        let grid_passes = [
            (CULL_PASS_GRID_ZERO, self.push.cell_chunks),
            (CULL_PASS_GRID_COUNT, self.push.light_chunks),
            (CULL_PASS_GRID_SUMS, self.push.cell_chunks),
            (CULL_PASS_GRID_TOP, 1),
            (CULL_PASS_GRID_STARTS, self.push.cell_chunks),
            (CULL_PASS_GRID_SCATTER, self.push.light_chunks),
        ];
        let mut stamps = 2;
        match run {
            Run::All => {
                if grid {
                    for (p, _) in grid_passes {
                        dispatch(pass(p), nothing, [1, 1, 1]);
                    }
                }
                for p in [fill, list, scan] {
                    dispatch(p, nothing, [1, 1, 1]);
                }
                after();
                s.timestamp(0);
                if grid {
                    // The grid, binned; its chunks taken in turn by at most
                    // a dispatch's workgroups.
                    for (p, chunks) in grid_passes {
                        dispatch(pass(p), push, [chunks.clamp(1, MAX_GROUPS), 1, 1]);
                        after();
                    }
                    s.timestamp(1);
                    stamps = 3;
                }
                dispatch(list, push, blocks);
                after();
                dispatch(scan, push, [1, 1, 1]);
                after();
                dispatch(fill, push, blocks);
            }
            Run::Fill => {
                s.timestamp(0);
                dispatch(fill, push, blocks);
            }
        }
        s.timestamp(stamps - 1);
        Ok((dispatches, stamps))
    }

    /// The buffers whose contents the host reads after a run, with their
    /// bytes: the totals and the tiles' hits, and with `lists` the lists.
    fn downloads(
        &self,
        tiles: u32,
        lists: bool,
    ) -> Result<Vec<(&crate::gpu::buffer::DeviceBuffer, u64)>> {
        let tile_bytes = tiles.max(1) as u64 * std::mem::size_of::<TileInfo>() as u64;
        let mut out = vec![
            (self.totals.get()?, std::mem::size_of::<CullTotals>() as u64),
            (self.tile_hits.get()?, tile_bytes),
        ];
        if lists {
            out.push((self.tile_info.get()?, tile_bytes));
            out.push((self.tile_lights.get()?, self.capacity.max(1) * TEXEL_BYTES));
        }
        Ok(out)
    }

    fn read_totals(&mut self) -> Result<CullTotals> {
        let bytes = &self.totals.get_mut()?.host_bytes()[..std::mem::size_of::<CullTotals>()];
        Ok(*bytemuck::from_bytes(bytes))
    }

    /// The band's lists as the tiles' hits say (after its submissions).
    fn listed(&mut self, tiles: u32, totals: &CullTotals) -> Result<Listed> {
        let tiles = tiles as usize;
        let bytes = &self.tile_hits.get_mut()?.host_bytes()[..tiles * 16];
        let hits: &[TileHits] = bytemuck::cast_slice(bytes);
        if hits.iter().any(|h| h.points == CULL_FAILED) {
            return Err(Error::Internal(
                "device culling listed a band with a failed block".into(),
            ));
        }
        Ok(Listed {
            covered: hits.iter().map(|h| h.covered).collect(),
            counts: hits.iter().map(|h| (h.points, h.spots)).collect(),
            longest_pairs: totals.longest_pairs,
            texels: totals.texels,
        })
    }

    /// The bindings of its lists for the shading: `TileInfo`s and texels.
    pub fn list_bindings(&self) -> Result<(Binding, Binding)> {
        Ok((
            Binding::view(self.tile_info.view()?),
            Binding::view(self.tile_lights.view()?),
        ))
    }

    /// The band's lists as the device left them (brought back with
    /// `measure`): each tile's info, and the lists' texels.
    pub fn lists(&mut self, tiles: usize, texels: usize) -> Result<(Vec<TileInfo>, Vec<Texel>)> {
        let info: Vec<TileInfo> = bytemuck::cast_slice(
            &self.tile_info.get_mut()?.host_bytes()[..tiles * std::mem::size_of::<TileInfo>()],
        )
        .to_vec();
        let texels: Vec<Texel> = bytemuck::cast_slice(
            &self.tile_lights.get_mut()?.host_bytes()[..texels * TEXEL_BYTES as usize],
        )
        .to_vec();
        Ok((info, texels))
    }
}

/// `items`, or one `empty` where there are none (a buffer is never empty).
fn pad<T: Clone>(mut items: Vec<T>, empty: T) -> Vec<T> {
    if items.is_empty() {
        items.push(empty);
    }
    items
}
