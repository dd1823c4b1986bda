//! Device culling: one band's tile lists built by `shaders/cull.comp` in
//! compute passes recorded before the band's shading, in the same
//! submission, with no read-back in between.
//!
//! The host gives the device what the host grid would have chosen
//! ([`DeviceSpheres`]: each ranged light's f32 sphere, the grid's origin
//! and group size, computed once a frame); the device finds each tile's
//! boxes from the band's G-buffer, tests every ranged light against them
//! with the host's f32 arithmetic, and writes the lists in light order, so
//! they are the host's lists, record for record (tested against them), and
//! the image is the host-culled image bit for bit. Each band:
//!
//! 1. RESET the totals; BLOCK: each block of 4×4 tiles keeps the lights
//!    that touch the box of all its covered pixels, its candidates (every
//!    light, past the block's room), 4096 lights a dispatch (lavapipe's
//!    loop budget);
//! 2. COUNT each tile's lights among its block's candidates, 4096 a
//!    dispatch, summing over dispatches;
//! 3. ALLOCATE each tile's list from one counter against the buffer's room
//!    and write its `TileInfo` and padding;
//! 4. FILL the lists, the same tests again, each hit at its rank.
//!
//! A list that finds no room lists nothing and is counted; the host sees
//! the count when the band comes back, shades the band again from host
//! lists and grows the buffer for the next band (never silently wrong).
//! The host does not know a band's longest list before it is shaded, so a
//! band's light windows are sized for a list of every ranged light.

use std::sync::Arc;

use ash::vk;

use super::grid::DeviceSpheres;
use crate::error::Result;
use crate::gpu::bindings::{self, Binding};
use crate::gpu::buffer::{Direction, StorageBuffer, TexelBuffer};
use crate::gpu::context::Context;
use crate::gpu::pack::lights::PackedLights;
use crate::gpu::pipeline::ComputePipeline;
use crate::gpu::shaders;
use crate::gpu::submit::Submitter;
use crate::gpu::types::{
    CULL_BLOCK_TILES, CULL_LIGHTS_PER_DISPATCH, CULL_PASS_ALLOCATE, CULL_PASS_BLOCK,
    CULL_PASS_COUNT, CULL_PASS_FILL, CULL_PASS_RESET, CullConstants, CullTotals, TEXEL_BYTES, TILE,
    Texel, TileInfo,
};

/// The lists' room at first, in texels (64 MiB), within the device's
/// limits; it grows fourfold after a band overflows it.
const FIRST_CAPACITY: u64 = 1 << 22;

/// The bytes of all blocks' candidates, at most (within the device's
/// storage-buffer range): a block's room is its share.
const CANDIDATE_BYTES: u64 = 64 << 20;

/// The device lists' pipeline and buffers, kept between frames.
pub struct DeviceLists {
    // Fields drop in order: buffers and the pipeline before the context.
    pub tile_info: StorageBuffer,
    pub tile_lights: StorageBuffer,
    spheres: TexelBuffer,
    counts: StorageBuffer,
    totals: StorageBuffer,
    candidates: StorageBuffer,
    blocks: StorageBuffer,
    pipeline: Option<ComputePipeline>,
    /// The lists' room in texels; 0 until first sized.
    capacity: u64,
    /// The band's push constants (all except the pass's fields) and its tiles.
    push: CullConstants,
    tiles: u32,
}

/// What one band's device culling found, read after the band.
#[derive(Debug, Clone, Default)]
pub struct DeviceOutcome {
    /// Tiles whose list found no room: the band must be shaded again.
    pub overflowed_tiles: u32,
    /// Per tile, the ranged points and spots listed (padding not counted).
    pub counts: Vec<(u32, u32)>,
}

impl Default for DeviceLists {
    fn default() -> Self {
        DeviceLists::new()
    }
}

impl DeviceLists {
    pub fn new() -> DeviceLists {
        let rgba32f = vk::Format::R32G32B32A32_SFLOAT;
        let tile_info_bytes = std::mem::size_of::<TileInfo>() as u64;
        DeviceLists {
            tile_info: StorageBuffer::texels(
                "the device tile lists",
                Direction::Download,
                vk::Format::R32G32B32A32_UINT,
                tile_info_bytes,
            ),
            tile_lights: StorageBuffer::texels(
                "the device tile light lists",
                Direction::Download,
                rgba32f,
                TEXEL_BYTES,
            ),
            spheres: TexelBuffer::new("the light spheres", rgba32f, TEXEL_BYTES),
            counts: StorageBuffer::new("the tile light counts", Direction::Download),
            totals: StorageBuffer::new("the culling totals", Direction::Download),
            candidates: StorageBuffer::new("the blocks' candidates", Direction::DeviceOnly),
            blocks: StorageBuffer::new("the culling blocks", Direction::DeviceOnly),
            pipeline: None,
            capacity: 0,
            push: bytemuck::Zeroable::zeroed(),
            tiles: 0,
        }
    }

    /// The most texels the lists may take on this device: one storage
    /// buffer, one texel view.
    fn limit(ctx: &Context) -> u64 {
        ctx.info
            .max_texel_buffer_elements
            .min(ctx.info.max_storage_buffer_range / TEXEL_BYTES)
    }

    /// Gets a frame ready: its spheres written (copied to the device with
    /// the frame's lights), the pipeline made when first needed, and the
    /// push constants' frame fields.
    pub fn prepare_frame(
        &mut self,
        ctx: &Arc<Context>,
        spheres: &DeviceSpheres,
        lights: &PackedLights,
    ) -> Result<()> {
        if self.pipeline.is_none() {
            let push = std::mem::size_of::<CullConstants>() as u32;
            self.pipeline = Some(ComputePipeline::new::<bindings::Cull>(
                ctx,
                shaders::CULL,
                push,
                &[],
            )?);
        }
        if spheres.spheres.is_empty() {
            self.spheres.fill(ctx, &[Texel::default()])?;
        } else {
            self.spheres.fill(ctx, &spheres.spheres)?;
        }
        self.push = CullConstants {
            origin: spheres.origin,
            group_size: spheres.group_size,
            ranged_points: lights.ranged_points.lights,
            point_texel: lights.ranged_points.texel,
            spot_texel: lights.ranged_spots.texel,
            padding_texel: lights.padding_texel,
            light_end: lights.ranged(),
            light_count: lights.ranged(),
            ..bytemuck::Zeroable::zeroed()
        };
        Ok(())
    }

    /// Sizes the buffers for a band of `rows` rows of `width` pixels and
    /// binds them with the band's pixels and the frame's lights; `host_room`
    /// is the room host lists would have (in entries), which the device's
    /// stays within, so that lists that fit here fit there too.
    pub fn prepare_band(
        &mut self,
        ctx: &Arc<Context>,
        pixels: &TexelBuffer,
        lights: &TexelBuffer,
        (width, rows): (u32, u32),
        host_room: u64,
    ) -> Result<()> {
        let limit = Self::limit(ctx);
        if self.capacity == 0 {
            self.capacity = FIRST_CAPACITY.min(limit);
        }
        let capacity = self.capacity.min(host_room.saturating_mul(2)).max(1);
        let tiles_x = width.div_ceil(TILE);
        let tiles = tiles_x * rows.div_ceil(TILE);
        let tile_bytes = tiles.max(1) as u64 * std::mem::size_of::<TileInfo>() as u64;
        self.tile_info.ensure(ctx, tile_bytes)?;
        self.counts.ensure(ctx, tile_bytes)?;
        self.totals
            .ensure(ctx, std::mem::size_of::<CullTotals>() as u64)?;
        self.tile_lights.ensure(ctx, capacity * TEXEL_BYTES)?;
        let blocks_x = tiles_x.div_ceil(CULL_BLOCK_TILES);
        let blocks = blocks_x * rows.div_ceil(TILE).div_ceil(CULL_BLOCK_TILES);
        let room =
            CANDIDATE_BYTES.min(ctx.info.max_storage_buffer_range) / 4 / blocks.max(1) as u64;
        let block_capacity = room.min(self.push.light_count as u64).max(1);
        self.candidates
            .ensure(ctx, blocks.max(1) as u64 * block_capacity * 4)?;
        self.blocks.ensure(ctx, blocks.max(1) as u64 * 16)?;
        self.push.blocks_x = blocks_x;
        self.push.block_capacity = block_capacity as u32;
        self.tiles = tiles;
        self.push.width = width;
        self.push.rows = rows;
        self.push.tiles_x = tiles_x;
        self.push.tile_count = tiles;
        self.push.capacity_texels = capacity.min(u32::MAX as u64) as u32;
        let pipeline = self.pipeline()?;
        pipeline.bind(&bindings::Cull {
            pixel_texels: Binding::texels(pixels)?,
            light_texels: Binding::texels(lights)?,
            spheres: Binding::texels(&self.spheres)?,
            tile_info: Binding::storage(self.tile_info.get()?),
            tile_lights: Binding::storage(self.tile_lights.get()?),
            counts: Binding::storage(self.counts.get()?),
            totals: Binding::storage(self.totals.get()?),
            candidates: Binding::storage(self.candidates.get()?),
            blocks: Binding::storage(self.blocks.get()?),
        })
    }

    fn pipeline(&self) -> Result<&ComputePipeline> {
        self.pipeline.as_ref().ok_or_else(|| {
            crate::error::Error::Internal("device culling used before its frame".into())
        })
    }

    /// The spheres' staging copy (with the frame's uploads); whether there
    /// was one.
    pub fn record_upload(&self, device: &ash::Device, cmd: vk::CommandBuffer) -> bool {
        self.spheres.record_copy(device, cmd)
    }

    /// Records the totals' reset: a dispatch that also makes a CPU driver
    /// compile the shader before the timestamps.
    pub fn record_reset(&self, s: &Submitter) -> Result<()> {
        // After the shading's warm-up, which may read the lists.
        s.barrier(
            vk::PipelineStageFlags::COMPUTE_SHADER,
            vk::AccessFlags::SHADER_READ,
            vk::PipelineStageFlags::COMPUTE_SHADER,
            vk::AccessFlags::SHADER_WRITE,
        );
        let push = CullConstants {
            pass: CULL_PASS_RESET,
            ..self.push
        };
        self.pipeline()?
            .record_dispatch(s.cmd, bytemuck::bytes_of(&push), [1, 1, 1]);
        Ok(())
    }

    /// Records the band's passes, each after the last, and a barrier that
    /// orders the shading after them.
    pub fn record_passes(&self, s: &Submitter) -> Result<()> {
        let pipeline = self.pipeline()?;
        let after = || {
            s.barrier(
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::AccessFlags::SHADER_WRITE,
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE,
            )
        };
        after(); // the reset
        let tile_groups = [
            self.push.tiles_x,
            self.push.tile_count / self.push.tiles_x,
            1,
        ];
        let lights = self.push.light_end;
        let windows = lights.div_ceil(CULL_LIGHTS_PER_DISPATCH).max(1);
        let block_groups = [
            self.push.blocks_x,
            tile_groups[1].div_ceil(CULL_BLOCK_TILES),
            1,
        ];
        // Window `w` of a pass over lights (BLOCK) or candidates.
        let window = |pass: u32, w: u32, groups: [u32; 3]| {
            let push = CullConstants {
                pass,
                light_begin: w * CULL_LIGHTS_PER_DISPATCH,
                light_end: ((w + 1) * CULL_LIGHTS_PER_DISPATCH).min(lights),
                first_window: u32::from(w == 0),
                ..self.push
            };
            pipeline.record_dispatch(s.cmd, bytemuck::bytes_of(&push), groups);
            after();
        };
        for w in 0..windows {
            window(CULL_PASS_BLOCK, w, block_groups);
        }
        for w in 0..windows {
            window(CULL_PASS_COUNT, w, tile_groups);
        }
        let push = CullConstants {
            pass: CULL_PASS_ALLOCATE,
            ..self.push
        };
        let groups = self.push.tile_count.div_ceil(TILE * TILE);
        pipeline.record_dispatch(s.cmd, bytemuck::bytes_of(&push), [groups, 1, 1]);
        after();
        for w in 0..windows {
            window(CULL_PASS_FILL, w, tile_groups);
        }
        Ok(())
    }

    /// The buffers whose contents the host reads after the band, with
    /// their bytes: the totals and counts, and with `lists` the lists.
    pub fn downloads(&self, lists: bool) -> Result<Vec<(&crate::gpu::buffer::DeviceBuffer, u64)>> {
        let tile_bytes = self.tiles.max(1) as u64 * std::mem::size_of::<TileInfo>() as u64;
        let mut out = vec![
            (self.totals.get()?, std::mem::size_of::<CullTotals>() as u64),
            (self.counts.get()?, tile_bytes),
        ];
        if lists {
            out.push((self.tile_info.get()?, tile_bytes));
            let texels = self.tile_lights.get()?.size();
            out.push((self.tile_lights.get()?, texels));
        }
        Ok(out)
    }

    /// What the band's culling found (after the band's submissions).
    pub fn outcome(&mut self) -> Result<DeviceOutcome> {
        let tiles = self.tiles as usize;
        let totals: CullTotals = *bytemuck::from_bytes(
            &self.totals.get_mut()?.host_bytes()[..std::mem::size_of::<CullTotals>()],
        );
        let counts: &[[u32; 4]] =
            bytemuck::cast_slice(&self.counts.get_mut()?.host_bytes()[..tiles * 16]);
        Ok(DeviceOutcome {
            overflowed_tiles: totals.overflowed_tiles,
            counts: counts.iter().map(|c| (c[0], c[1])).collect(),
        })
    }

    /// After a band overflowed: more room for the next, within the
    /// device's limits.
    pub fn grow(&mut self, ctx: &Context) {
        self.capacity = self.capacity.saturating_mul(4).min(Self::limit(ctx));
    }

    /// The band's lists as the device left them (downloaded with
    /// `lists`): each tile's info, and the list texels.
    pub fn lists(&mut self) -> Result<(Vec<TileInfo>, Vec<Texel>)> {
        let tiles = self.tiles as usize;
        let info: Vec<TileInfo> = bytemuck::cast_slice(
            &self.tile_info.get_mut()?.host_bytes()[..tiles * std::mem::size_of::<TileInfo>()],
        )
        .to_vec();
        let texels: Vec<Texel> =
            bytemuck::cast_slice(self.tile_lights.get_mut()?.host_bytes()).to_vec();
        Ok((info, texels))
    }
}
