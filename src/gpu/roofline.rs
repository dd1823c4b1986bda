//! Device rooflines: the FMA throughput and memory bandwidth that a
//! device reaches on simple kernels, to set the shading kernel against.

use std::sync::Arc;
use std::time::Duration;

use ash::vk;
use serde::Serialize;

use super::bindings::{Binding, RooflineBandwidth, RooflineFma};
use super::buffer::{DeviceBuffer, Direction, TexelView};
use super::context::Context;
use super::pipeline::ComputePipeline;
use super::shaders;
use super::submit::Submitter;
use crate::error::Result;

/// A device's measured peaks ([`measure_roofline`]): what a shading
/// kernel's arithmetic and memory traffic are held against.
#[derive(Debug, Clone, Copy, Serialize)]
#[non_exhaustive]
pub struct Roofline {
    /// Fused multiply-adds, counted as two flops each.
    pub fma_gflops: f64,
    /// Storage buffer read + write.
    pub storage_gbytes_per_s: f64,
    /// Texel buffer read + storage buffer write.
    pub texel_gbytes_per_s: f64,
}

const FMA_GROUPS: u32 = 2048;
const FMA_ITERATIONS: u32 = 4096;
/// 64 MiB of vec4s per copy.
const COPY_ELEMENTS: u32 = 1 << 22;

/// Runs of each kernel at least: a roofline is a peak, so the fastest run
/// counts, and noise on a shared CPU only ever slows a run down.
const MIN_RUNS: usize = 7;

fn fastest(v: &[u64]) -> u64 {
    v.iter().copied().min().unwrap_or(u64::MAX).max(1)
}

/// Runs each kernel `runs` times (at least [`MIN_RUNS`], after one
/// warm-up) and takes the fastest run.
pub fn measure_roofline(ctx: &Arc<Context>, runs: usize) -> Result<Roofline> {
    let runs = runs.max(MIN_RUNS);
    let timeout = Duration::from_secs(120);
    let submit = Submitter::new(ctx)?;
    let storage = vk::BufferUsageFlags::STORAGE_BUFFER;

    let out = DeviceBuffer::new(
        ctx,
        "roofline output",
        FMA_GROUPS as u64 * 64 * 16,
        storage,
        Direction::DeviceOnly,
    )?;
    let fma = ComputePipeline::new::<RooflineFma>(ctx, shaders::ROOFLINE_FMA, 8, &[])?;
    fma.bind(&RooflineFma {
        result: Binding::storage(&out),
    })?;
    let push: [u32; 2] = [1.0f32.to_bits(), FMA_ITERATIONS];
    let mut times = Vec::new();
    for _ in 0..=runs {
        submit.begin()?;
        submit.timestamp(0);
        fma.record_dispatch(submit.cmd, bytemuck::bytes_of(&push), [FMA_GROUPS, 1, 1]);
        submit.timestamp(1);
        times.push(submit.submit_and_wait("the FMA roofline kernel", timeout, 2, None)?[0]);
    }
    times.remove(0);
    let flops = FMA_GROUPS as f64 * 64.0 * FMA_ITERATIONS as f64 * 64.0;
    let fma_gflops = flops / fastest(&times) as f64;

    let bytes = COPY_ELEMENTS as u64 * 16;
    let texel_usage = storage | vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER;
    let src = DeviceBuffer::new(
        ctx,
        "roofline source",
        bytes,
        texel_usage,
        Direction::DeviceOnly,
    )?;
    let dst = DeviceBuffer::new(
        ctx,
        "roofline destination",
        bytes,
        storage,
        Direction::DeviceOnly,
    )?;
    let view = TexelView::new(
        ctx,
        &src.device,
        vk::Format::R32G32B32A32_SFLOAT,
        16,
        COPY_ELEMENTS as u64,
    )?;
    let mut rates = [0.0; 2];
    for (mode, rate) in rates.iter_mut().enumerate() {
        let copy = ComputePipeline::new::<RooflineBandwidth>(
            ctx,
            shaders::ROOFLINE_BANDWIDTH,
            4,
            &[(0, mode as u32)],
        )?;
        copy.bind(&RooflineBandwidth {
            src: Binding::storage(&src),
            src_texels: Binding::view(&view),
            dst: Binding::storage(&dst),
        })?;
        let groups = COPY_ELEMENTS / 64;
        let (x, y) = (groups.min(65535), groups.div_ceil(65535));
        let mut times = Vec::new();
        for _ in 0..=runs {
            submit.begin()?;
            submit.timestamp(0);
            copy.record_dispatch(submit.cmd, bytemuck::bytes_of(&COPY_ELEMENTS), [x, y, 1]);
            submit.timestamp(1);
            times.push(
                submit.submit_and_wait("the bandwidth roofline kernel", timeout, 2, None)?[0],
            );
        }
        times.remove(0);
        *rate = 2.0 * bytes as f64 / fastest(&times) as f64;
    }
    ctx.check_validation()?;
    Ok(Roofline {
        fma_gflops,
        storage_gbytes_per_s: rates[0],
        texel_gbytes_per_s: rates[1],
    })
}
