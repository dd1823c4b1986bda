//! Shading a frame on the GPU.
//!
//! The frame is shaded in horizontal bands: each band's G-buffer, colour
//! and AOV buffers fit in one storage-buffer binding (lavapipe allows
//! 128 MiB, less than a 4K frame's G-buffer) and under a fixed cap, so
//! device memory stays bounded whatever the frame size. Lights and
//! materials are uploaded once per frame; buffers are kept between frames
//! and grow when a frame needs more.

use std::sync::Arc;
use std::time::Duration;

use ash::vk;
use bytemuck::Zeroable;

use super::buffer::{DeviceBuffer, Direction, TexelView, human_bytes};
use super::context::Context;
use super::pipeline::{Binding, ComputePipeline};
use super::shaders;
use super::submit::Submitter;
use super::types::{
    GpuAov, GpuMaterial, GpuPixel, SPECULAR_BLINN, SPECULAR_PHONG, ShadeConstants, pack_lights,
};
use crate::error::{Error, Result};
use crate::gbuffer::GBuffer;
use crate::image::{Aovs, Rendered};
use crate::scene::{Scene, SpecularModel};

/// The most bytes one band's largest buffer may take.
pub const BAND_BYTES_CAP: u64 = 64 << 20;

/// The workgroup size of `shade.comp`.
const GROUP: [u32; 2] = [8, 8];
/// `INTERLEAVE` of `shade.comp`: how workgroups are spread over the frame.
const INTERLEAVE: u32 = 64;

#[derive(Debug, Clone)]
pub struct RenderOptions {
    /// Also produce the separated components.
    pub aovs: bool,
    /// Rows per band, at most; `None` lets the device's limits decide.
    pub band_rows: Option<u32>,
    /// How long one dispatch may take before the render fails.
    pub timeout: Duration,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            aovs: false,
            band_rows: None,
            timeout: Duration::from_secs(600),
        }
    }
}

/// Timings of one frame.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct FrameStats {
    /// Device time of the shading dispatches, from timestamp queries.
    pub device_time_ns: u64,
    pub bands: u32,
    /// Lights × covered pixels: the light evaluations the shader did.
    pub light_evaluations: u64,
}

/// A shading pipeline and its buffers, reusable across frames.
pub struct GpuShader {
    // Fields drop in order: buffers and pipeline before the context.
    pixels: Option<DeviceBuffer>,
    light_view: Option<TexelView>,
    lights: Option<DeviceBuffer>,
    materials: Option<DeviceBuffer>,
    color: Option<DeviceBuffer>,
    aovs: Option<DeviceBuffer>,
    submit: Submitter,
    /// One pipeline per specular model (a specialization constant), made
    /// when first needed.
    pipelines: [Option<ComputePipeline>; 2],
    ctx: Arc<Context>,
    staging_pixels: Vec<GpuPixel>,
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

fn write_pod<T: bytemuck::Pod>(buffer: &mut DeviceBuffer, items: &[T]) {
    let bytes: &[u8] = bytemuck::cast_slice(items);
    buffer.host_bytes()[..bytes.len()].copy_from_slice(bytes);
}

impl GpuShader {
    pub fn new(ctx: &Arc<Context>) -> Result<GpuShader> {
        Ok(GpuShader {
            pixels: None,
            light_view: None,
            lights: None,
            materials: None,
            color: None,
            aovs: None,
            submit: Submitter::new(ctx)?,
            pipelines: [None, None],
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

    /// Shades `g` lit by `scene`.
    pub fn render(
        &mut self,
        scene: &Scene,
        g: &GBuffer,
        options: &RenderOptions,
    ) -> Result<(Rendered, FrameStats)> {
        let ctx = self.ctx.clone();
        let (w, h) = (g.width, g.height);
        let band = self.band_rows(w, h, options);
        let band_pixels = band as u64 * w as u64;

        let model = match scene.specular_model {
            SpecularModel::Phong => SPECULAR_PHONG,
            SpecularModel::Blinn => SPECULAR_BLINN,
        };
        if self.pipelines[model as usize].is_none() {
            let push = std::mem::size_of::<ShadeConstants>() as u32;
            let (storage, texels) = (
                vk::DescriptorType::STORAGE_BUFFER,
                vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
            );
            let bindings = [storage, texels, storage, storage, storage];
            self.pipelines[model as usize] = Some(ComputePipeline::new(
                &ctx,
                shaders::SHADE,
                &bindings,
                push,
                &[model],
            )?);
        }
        let pipeline = self.pipelines[model as usize].as_ref().unwrap();
        let lights = pack_lights(&scene.lights);
        let materials: Vec<GpuMaterial> = scene.materials.iter().map(GpuMaterial::pack).collect();
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let light_bytes = std::mem::size_of_val(lights.as_slice()) as u64;
        let texels = light_bytes / 16;
        if texels > ctx.info.max_texel_buffer_elements {
            return Err(Error::Memory(format!(
                "{} lights need {texels} texels, more than the device's maxTexelBufferElements of {}",
                lights.len(),
                ctx.info.max_texel_buffer_elements
            )));
        }
        let light_usage = storage | vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER;
        ensure(
            &ctx,
            &mut self.lights,
            "the light buffer",
            light_bytes,
            light_usage,
            Direction::Upload,
        )?;
        let material_bytes = std::mem::size_of_val(materials.as_slice()) as u64;
        ensure(
            &ctx,
            &mut self.materials,
            "the material buffer",
            material_bytes,
            storage,
            Direction::Upload,
        )?;
        ensure(
            &ctx,
            &mut self.pixels,
            "the G-buffer band",
            band_pixels * 32,
            storage,
            Direction::Upload,
        )?;
        ensure(
            &ctx,
            &mut self.color,
            "the colour band",
            band_pixels * 16,
            storage,
            Direction::Download,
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

        let (lb, mb, pb, cb, ab) = (
            self.lights.as_mut().unwrap(),
            self.materials.as_mut().unwrap(),
            self.pixels.as_mut().unwrap(),
            self.color.as_mut().unwrap(),
            self.aovs.as_mut().unwrap(),
        );
        write_pod(lb, &lights);
        write_pod(mb, &materials);
        // The view covers this frame's lights; the old one is unused (every
        // submission was waited for), so it can go.
        self.light_view = None;
        let view = TexelView::new(&ctx, &lb.device, texels)?;
        pipeline.bind(&[
            Binding::Storage(pb.device.raw, pb.size()),
            Binding::Texels(view.raw),
            Binding::Storage(mb.device.raw, mb.size()),
            Binding::Storage(cb.device.raw, cb.size()),
            Binding::Storage(ab.device.raw, ab.size()),
        ]);
        self.light_view = Some(view);

        let n = g.pixel_count();
        let mut rgba = vec![[0.0f32; 4]; n];
        let mut aov_out = options.aovs.then(|| vec![GpuAov::zeroed(); n]);
        let mut push = ShadeConstants::for_scene(scene, w, options.aovs);
        let mut stats = FrameStats::default();

        let mut y0 = 0u32;
        while y0 < h {
            let rows = band.min(h - y0);
            let start = y0 as usize * w as usize;
            let count = rows as usize * w as usize;
            GpuPixel::pack_range(g, start, count, &mut self.staging_pixels);
            write_pod(pb, &self.staging_pixels);
            push.rows = rows;

            let s = &self.submit;
            s.begin()?;
            let d = &ctx.device;
            if y0 == 0 {
                lb.record_copy(d, s.cmd, (lights.len() * 64) as u64);
                mb.record_copy(d, s.cmd, (materials.len() * 64) as u64);
            }
            pb.record_copy(d, s.cmd, count as u64 * 32);
            if pb.is_staged() || lb.is_staged() {
                s.barrier(
                    vk::PipelineStageFlags::TRANSFER,
                    vk::AccessFlags::TRANSFER_WRITE,
                    vk::PipelineStageFlags::COMPUTE_SHADER,
                    vk::AccessFlags::SHADER_READ,
                );
            }
            s.timestamp(0);
            push.tile_count = w.div_ceil(GROUP[0]) * rows.div_ceil(GROUP[1]);
            push.tile_stride = push.tile_count.div_ceil(INTERLEAVE);
            let groups = [push.tile_stride * INTERLEAVE, 1, 1];
            pipeline.record_dispatch(s.cmd, bytemuck::bytes_of(&push), groups);
            s.timestamp(1);
            if cb.is_staged() {
                s.barrier(
                    vk::PipelineStageFlags::COMPUTE_SHADER,
                    vk::AccessFlags::SHADER_WRITE,
                    vk::PipelineStageFlags::TRANSFER,
                    vk::AccessFlags::TRANSFER_READ,
                );
                cb.record_copy(d, s.cmd, count as u64 * 16);
                if options.aovs {
                    ab.record_copy(d, s.cmd, count as u64 * 48);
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
            stats.device_time_ns += s.submit_and_wait("the shading dispatch", options.timeout)?;
            stats.bands += 1;

            let colors: &[[f32; 4]] = bytemuck::cast_slice(&cb.host_bytes()[..count * 16]);
            rgba[start..start + count].copy_from_slice(colors);
            if let Some(out) = aov_out.as_mut() {
                let a: &[GpuAov] = bytemuck::cast_slice(&ab.host_bytes()[..count * 48]);
                out[start..start + count].copy_from_slice(a);
            }
            y0 += rows;
        }
        ctx.check_validation()?;

        let covered = (0..n).filter(|&i| !g.is_empty_pixel(i)).count() as u64;
        stats.light_evaluations = covered * scene.lights.len() as u64;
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
}
