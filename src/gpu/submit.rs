//! One command buffer, its fence and a timestamp query pool: record, submit,
//! wait with a timeout, read the device time.
//!
//! A wait that is cancelled returns at once, with its submission still
//! running: the submitter remembers it as pending, and waits for it (and
//! resets the fence) before anything records, submits or writes what the
//! submission reads: [`Submitter::settle`], which `begin` and every frame
//! call first. So a cancelled render leaves the shader fit for the next.

use std::cell::Cell;
use std::sync::Arc;
use std::time::{Duration, Instant};

use ash::vk;

use super::buffer::DeviceBuffer;
use super::context::Context;
use crate::cancel::CancelToken;
use crate::error::{Error, Result};

/// How often a fence wait looks at the cancellation flag.
const CANCEL_POLL: Duration = Duration::from_millis(50);

/// Timestamps one submission can take.
pub const QUERIES: u32 = 4;

pub struct Submitter {
    ctx: Arc<Context>,
    pool: vk::CommandPool,
    pub(crate) cmd: vk::CommandBuffer,
    fence: vk::Fence,
    queries: vk::QueryPool,
    /// A submission whose wait was cancelled: still running, its fence
    /// not yet waited for or reset.
    pending: Cell<bool>,
}

impl Submitter {
    pub fn new(ctx: &Arc<Context>) -> Result<Submitter> {
        let d = &ctx.device;
        let mut s = Submitter {
            ctx: ctx.clone(),
            pool: vk::CommandPool::null(),
            cmd: vk::CommandBuffer::null(),
            fence: vk::Fence::null(),
            queries: vk::QueryPool::null(),
            pending: Cell::new(false),
        };
        // SAFETY: creates on a live device; each handle goes into `s` at
        // once so that Drop cleans up after a failure.
        unsafe {
            let info = vk::CommandPoolCreateInfo::default()
                .queue_family_index(ctx.queue_family)
                .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER);
            s.pool = d
                .create_command_pool(&info, None)
                .map_err(Error::vk("vkCreateCommandPool"))?;
            ctx.created(1);
            let info = vk::CommandBufferAllocateInfo::default()
                .command_pool(s.pool)
                .level(vk::CommandBufferLevel::PRIMARY)
                .command_buffer_count(1);
            s.cmd = d
                .allocate_command_buffers(&info)
                .map_err(Error::vk("vkAllocateCommandBuffers"))?[0];
            s.fence = d
                .create_fence(&vk::FenceCreateInfo::default(), None)
                .map_err(Error::vk("vkCreateFence"))?;
            ctx.created(1);
            if ctx.has_timestamps() {
                let info = vk::QueryPoolCreateInfo::default()
                    .query_type(vk::QueryType::TIMESTAMP)
                    .query_count(QUERIES);
                s.queries = d
                    .create_query_pool(&info, None)
                    .map_err(Error::vk("vkCreateQueryPool"))?;
                ctx.created(1);
            }
        }
        Ok(s)
    }

    /// Waits for a submission whose wait was cancelled, up to `timeout`,
    /// and resets its fence: after it, nothing the device was given is
    /// still in use. Does nothing when no submission is pending.
    pub fn settle(&self, timeout: Duration) -> Result<()> {
        self.ctx.check_not_stalled()?;
        if self.pending.get() {
            self.wait("the cancelled dispatch", timeout, None)?;
        }
        Ok(())
    }

    /// Starts recording, with a barrier that orders everything this
    /// submission does after everything earlier submissions did.
    pub fn begin(&self) -> Result<()> {
        // After a timeout the command buffer may still be pending.
        self.ctx.check_not_stalled()?;
        if self.pending.get() {
            return Err(Error::Internal(
                "a cancelled submission was not settled before the next".into(),
            ));
        }
        let d = &self.ctx.device;
        // SAFETY: the command buffer is not pending: every submission is
        // waited for before the next begin, and a cancelled wait's by
        // `settle` (checked above).
        unsafe {
            d.reset_command_buffer(self.cmd, vk::CommandBufferResetFlags::empty())
                .map_err(Error::vk("vkResetCommandBuffer"))?;
            let info = vk::CommandBufferBeginInfo::default()
                .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
            d.begin_command_buffer(self.cmd, &info)
                .map_err(Error::vk("vkBeginCommandBuffer"))?;
            if self.queries != vk::QueryPool::null() {
                d.cmd_reset_query_pool(self.cmd, self.queries, 0, QUERIES);
            }
        }
        self.barrier(
            vk::PipelineStageFlags::ALL_COMMANDS,
            vk::AccessFlags::MEMORY_WRITE,
            vk::PipelineStageFlags::ALL_COMMANDS,
            vk::AccessFlags::MEMORY_READ | vk::AccessFlags::MEMORY_WRITE,
        );
        Ok(())
    }

    /// A global memory barrier.
    pub fn barrier(
        &self,
        src_stage: vk::PipelineStageFlags,
        src: vk::AccessFlags,
        dst_stage: vk::PipelineStageFlags,
        dst: vk::AccessFlags,
    ) {
        let b = [vk::MemoryBarrier::default()
            .src_access_mask(src)
            .dst_access_mask(dst)];
        // SAFETY: the command buffer is recording.
        unsafe {
            self.ctx.device.cmd_pipeline_barrier(
                self.cmd,
                src_stage,
                dst_stage,
                vk::DependencyFlags::empty(),
                &b,
                &[],
                &[],
            )
        };
    }

    /// Orders the shaders recorded next after the staging copies recorded
    /// before, where `staged` says there were some.
    pub fn after_uploads(&self, staged: bool) {
        if staged {
            self.barrier(
                vk::PipelineStageFlags::TRANSFER,
                vk::AccessFlags::TRANSFER_WRITE,
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::AccessFlags::SHADER_READ,
            );
        }
    }

    /// Records what makes shader writes to `buffer` (its first `bytes`)
    /// visible to the host, through its staging copy where it has one.
    pub fn record_download(&self, buffer: &DeviceBuffer, bytes: u64) {
        if buffer.is_staged() {
            self.barrier(
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::AccessFlags::SHADER_WRITE,
                vk::PipelineStageFlags::TRANSFER,
                vk::AccessFlags::TRANSFER_READ,
            );
            buffer.record_copy(&self.ctx.device, self.cmd, bytes);
            self.barrier(
                vk::PipelineStageFlags::TRANSFER,
                vk::AccessFlags::TRANSFER_WRITE,
                vk::PipelineStageFlags::HOST,
                vk::AccessFlags::HOST_READ,
            );
        } else {
            self.barrier(
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::AccessFlags::SHADER_WRITE,
                vk::PipelineStageFlags::HOST,
                vk::AccessFlags::HOST_READ,
            );
        }
    }

    /// Writes timestamp `index` (0 before the work, the others after each
    /// part of it).
    pub fn timestamp(&self, index: u32) {
        if self.queries == vk::QueryPool::null() {
            return;
        }
        let stage = if index == 0 {
            vk::PipelineStageFlags::TOP_OF_PIPE
        } else {
            vk::PipelineStageFlags::BOTTOM_OF_PIPE
        };
        // SAFETY: recording; the query was reset at begin.
        unsafe {
            self.ctx
                .device
                .cmd_write_timestamp(self.cmd, stage, self.queries, index)
        };
    }

    /// Ends, submits and waits; returns the device time in nanoseconds
    /// between consecutive timestamps `0..stamps` (zeros without timestamp
    /// support). A `cancel` noticed while waiting returns
    /// `Error::Cancelled` with the submission left pending.
    pub fn submit_and_wait(
        &self,
        what: &'static str,
        timeout: Duration,
        stamps: u32,
        cancel: Option<&CancelToken>,
    ) -> Result<Vec<u64>> {
        assert!((2..=QUERIES).contains(&stamps), "2 to {QUERIES} timestamps");
        let d = &self.ctx.device;
        // SAFETY: recording ends here; the queue is used under its lock, and
        // the fence is unsignalled (reset after every wait).
        unsafe {
            d.end_command_buffer(self.cmd)
                .map_err(Error::vk("vkEndCommandBuffer"))?;
            let cmds = [self.cmd];
            let submit = [vk::SubmitInfo::default().command_buffers(&cmds)];
            let queue = self.ctx.queue.lock().unwrap_or_else(|p| p.into_inner());
            d.queue_submit(*queue, &submit, self.fence)
                .map_err(Error::vk("vkQueueSubmit"))?;
        }
        self.pending.set(true);
        self.wait(what, timeout, cancel)?;
        if self.queries == vk::QueryPool::null() {
            return Ok(vec![0; stamps as usize - 1]);
        }
        let mut raw = vec![0u64; stamps as usize];
        // SAFETY: the submission that wrote the queries has completed.
        unsafe {
            d.get_query_pool_results(
                self.queries,
                0,
                &mut raw,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
            .map_err(Error::vk("vkGetQueryPoolResults"))?;
        }
        let period = self.ctx.info.timestamp_period_ns as f64;
        Ok(raw
            .windows(2)
            .map(|w| (w[1].saturating_sub(w[0]) as f64 * period) as u64)
            .collect())
    }

    /// Waits for the pending submission's fence, in slices so that a
    /// `cancel` is noticed within one slice even while a long dispatch
    /// runs; then resets the fence. Past `timeout` the device is given up
    /// on (`Context::mark_stalled`).
    fn wait(
        &self,
        what: &'static str,
        timeout: Duration,
        cancel: Option<&CancelToken>,
    ) -> Result<()> {
        let d = &self.ctx.device;
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let slice = left.min(CANCEL_POLL);
            let slice_ns = u64::try_from(slice.as_nanos()).unwrap_or(u64::MAX);
            // SAFETY: the fence belongs to this device and was submitted.
            match unsafe { d.wait_for_fences(&[self.fence], true, slice_ns) } {
                Ok(()) => break,
                Err(vk::Result::TIMEOUT) => {
                    // Left pending: `settle` waits for it before reuse.
                    crate::cancel::check(cancel)?;
                    if slice == left {
                        self.ctx.mark_stalled();
                        return Err(Error::Timeout {
                            what,
                            timeout_ms: timeout.as_millis() as u64,
                        });
                    }
                }
                Err(e) => return Err(Error::vk("vkWaitForFences")(e)),
            }
        }
        // SAFETY: the fence is signalled and no longer in use.
        unsafe { d.reset_fences(&[self.fence]) }.map_err(Error::vk("vkResetFences"))?;
        self.pending.set(false);
        Ok(())
    }
}

impl Drop for Submitter {
    fn drop(&mut self) {
        if self.ctx.is_stalled() {
            return; // the submission may still be running: left alive
        }
        let d = &self.ctx.device;
        // SAFETY: after a timeout the submission may still run, so wait for
        // the device before destroying what it uses; reverse order.
        unsafe {
            let _ = d.device_wait_idle();
            let mut n = 0;
            if self.queries != vk::QueryPool::null() {
                d.destroy_query_pool(self.queries, None);
                n += 1;
            }
            if self.fence != vk::Fence::null() {
                d.destroy_fence(self.fence, None);
                n += 1;
            }
            if self.pool != vk::CommandPool::null() {
                // Frees the command buffer with it.
                d.destroy_command_pool(self.pool, None);
                n += 1;
            }
            self.ctx.destroyed(n);
        }
    }
}
