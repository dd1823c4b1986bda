//! Buffers and their memory.
//!
//! A [`Buffer`] owns one `VkBuffer` and its gpu-allocator allocation and
//! destroys both on drop. [`DeviceBuffer`] is what the shading code uses: a
//! device-local buffer that is written or read directly when its memory is
//! host-visible and coherent (lavapipe, integrated GPUs, resizable BAR),
//! and through a staging buffer and a recorded copy otherwise (discrete
//! GPUs), so one code path is right on both.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};

use super::context::Context;
use crate::error::{Error, Result, human_bytes};

pub struct Buffer {
    ctx: Arc<Context>,
    pub(crate) raw: vk::Buffer,
    allocation: Option<Allocation>,
    pub(crate) size: u64,
}

impl Buffer {
    pub fn new(
        ctx: &Arc<Context>,
        name: &str,
        size: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> Result<Buffer> {
        let info = vk::BufferCreateInfo::default()
            .size(size.max(16))
            .usage(usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        // SAFETY: a plain create on a live device.
        let raw = unsafe { ctx.device.create_buffer(&info, None) }
            .map_err(Error::vk("vkCreateBuffer"))?;
        ctx.created(1);
        // From here the buffer is destroyed by Drop, even on failure below.
        let mut buffer = Buffer {
            ctx: ctx.clone(),
            raw,
            allocation: None,
            size,
        };
        // SAFETY: `raw` is a live buffer of this device.
        let requirements = unsafe { ctx.device.get_buffer_memory_requirements(raw) };
        let allocation = ctx
            .allocator()
            .allocate(&AllocationCreateDesc {
                name,
                requirements,
                location,
                linear: true,
                allocation_scheme: AllocationScheme::GpuAllocatorManaged,
            })
            .map_err(|e| {
                Error::Memory(format!(
                    "could not allocate {} for {name}: {e} (the device has a {} heap)",
                    human_bytes(requirements.size),
                    human_bytes(ctx.info.device_local_heap)
                ))
            })?;
        ctx.created(1);
        // SAFETY: the allocation was made for this buffer's requirements.
        let bound = unsafe {
            ctx.device
                .bind_buffer_memory(raw, allocation.memory(), allocation.offset())
        };
        ctx.allocated(allocation.size());
        buffer.allocation = Some(allocation);
        bound.map_err(Error::vk("vkBindBufferMemory"))?;
        Ok(buffer)
    }

    /// The mapped bytes, where the memory is host-visible and coherent (so
    /// no flush or invalidate is needed).
    pub fn host_bytes(&mut self) -> Option<&mut [u8]> {
        let a = self.allocation.as_mut()?;
        let coherent =
            vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT;
        if !a.memory_properties().contains(coherent) {
            return None;
        }
        let size = self.size as usize;
        a.mapped_slice_mut().map(|s| &mut s[..size])
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        if self.ctx.is_stalled() {
            return; // a submission still running may use it: left alive
        }
        // SAFETY: the owner waited for every submission using the buffer
        // (each submission is fenced and waited for before return).
        unsafe { self.ctx.device.destroy_buffer(self.raw, None) };
        self.ctx.destroyed(1);
        if let Some(a) = self.allocation.take() {
            self.ctx.freed(a.size());
            let _ = self.ctx.allocator().free(a);
            self.ctx.destroyed(1);
        }
    }
}

/// A view of a buffer as an array of texels, for uniform texel buffer
/// bindings.
pub struct TexelView {
    ctx: Arc<Context>,
    pub(crate) raw: vk::BufferView,
}

impl TexelView {
    /// A view of the first `texels` texels of `format` (`texel_bytes` each)
    /// in `buffer`, which must have UNIFORM_TEXEL_BUFFER usage.
    pub fn new(
        ctx: &Arc<Context>,
        buffer: &Buffer,
        format: vk::Format,
        texel_bytes: u64,
        texels: u64,
    ) -> Result<TexelView> {
        let limit = ctx.info.max_texel_buffer_elements;
        if texels > limit {
            return Err(Error::limit(
                format!(
                    "{texels} texels in one texel buffer, more than the device's \
                     maxTexelBufferElements of {limit}"
                ),
                texels,
                limit,
            ));
        }
        let range = (texels.max(1) * texel_bytes).min(buffer.size);
        let info = vk::BufferViewCreateInfo::default()
            .buffer(buffer.raw)
            .format(format)
            .offset(0)
            .range(range);
        // SAFETY: the buffer is live and has texel usage; the range lies inside it.
        let raw = unsafe { ctx.device.create_buffer_view(&info, None) }
            .map_err(Error::vk("vkCreateBufferView"))?;
        ctx.created(1);
        Ok(TexelView {
            ctx: ctx.clone(),
            raw,
        })
    }
}

impl Drop for TexelView {
    fn drop(&mut self) {
        if self.ctx.is_stalled() {
            return; // a submission still running may use it: left alive
        }
        // SAFETY: no pending submission uses the view (every submission is
        // waited for).
        unsafe { self.ctx.device.destroy_buffer_view(self.raw, None) };
        self.ctx.destroyed(1);
    }
}

/// Which way data goes between the host and a [`DeviceBuffer`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    Upload,
    Download,
    /// Written and read by the device alone: never staged.
    DeviceOnly,
}

/// A device-local buffer with a staging twin when its memory is not
/// host-visible.
pub struct DeviceBuffer {
    pub(crate) device: Buffer,
    staging: Option<Buffer>,
    direction: Direction,
}

impl DeviceBuffer {
    pub fn new(
        ctx: &Arc<Context>,
        name: &str,
        size: u64,
        usage: vk::BufferUsageFlags,
        direction: Direction,
    ) -> Result<DeviceBuffer> {
        let transfer = match direction {
            Direction::Upload => vk::BufferUsageFlags::TRANSFER_DST,
            Direction::Download => vk::BufferUsageFlags::TRANSFER_SRC,
            Direction::DeviceOnly => vk::BufferUsageFlags::empty(),
        };
        let mut device = Buffer::new(ctx, name, size, usage | transfer, MemoryLocation::GpuOnly)?;
        let staging = if direction == Direction::DeviceOnly
            || (device.host_bytes().is_some() && !ctx.force_staging)
        {
            None
        } else {
            let (usage, location) = match direction {
                Direction::Upload => (vk::BufferUsageFlags::TRANSFER_SRC, MemoryLocation::CpuToGpu),
                Direction::Download => {
                    (vk::BufferUsageFlags::TRANSFER_DST, MemoryLocation::GpuToCpu)
                }
                Direction::DeviceOnly => unreachable!("never staged"),
            };
            let mut staging =
                Buffer::new(ctx, &format!("{name} (staging)"), size, usage, location)?;
            if staging.host_bytes().is_none() {
                return Err(Error::Memory(format!(
                    "no host-visible coherent memory for staging {name}"
                )));
            }
            Some(staging)
        };
        Ok(DeviceBuffer {
            device,
            staging,
            direction,
        })
    }

    pub fn size(&self) -> u64 {
        self.device.size
    }

    /// Where the host writes (upload) or reads (download).
    pub fn host_bytes(&mut self) -> &mut [u8] {
        let b = self.staging.as_mut().unwrap_or(&mut self.device);
        b.host_bytes().expect("checked host-visible at creation")
    }

    /// Records the staging copy, if any, for `bytes` bytes, with the barrier
    /// that orders it against the shader: upload copies go before, download
    /// copies after the dispatch that the caller records around them.
    pub(crate) fn record_copy(&self, device: &ash::Device, cmd: vk::CommandBuffer, bytes: u64) {
        let Some(staging) = &self.staging else { return };
        let region = [vk::BufferCopy::default().size(bytes.max(4))];
        // SAFETY: both buffers are live and at least `bytes` long; the
        // command buffer is recording.
        unsafe {
            match self.direction {
                Direction::Upload => {
                    device.cmd_copy_buffer(cmd, staging.raw, self.device.raw, &region)
                }
                Direction::Download => {
                    device.cmd_copy_buffer(cmd, self.device.raw, staging.raw, &region)
                }
                Direction::DeviceOnly => {}
            }
        }
    }

    pub(crate) fn is_staged(&self) -> bool {
        self.staging.is_some()
    }
}

/// A [`DeviceBuffer`] that shaders read as texels, with its view. The two
/// are made and replaced together, so a view can never outlive its buffer
/// or point at one that was replaced.
pub struct TexelBuffer {
    // Fields drop in order: the view before its buffer.
    view: Option<TexelView>,
    buffer: Option<DeviceBuffer>,
    name: &'static str,
    format: vk::Format,
    texel_bytes: u64,
    usage: vk::BufferUsageFlags,
    /// Bytes written by the last fill, which staged copies carry over.
    filled: u64,
}

impl TexelBuffer {
    /// A buffer read as a uniform texel buffer.
    pub fn new(name: &'static str, format: vk::Format, texel_bytes: u64) -> TexelBuffer {
        TexelBuffer {
            view: None,
            buffer: None,
            name,
            format,
            texel_bytes,
            usage: vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER,
            filled: 0,
        }
    }

    /// Makes room for `texels` texels (growing the buffer and its view if
    /// needed; at least one, so the view is never empty) and returns the
    /// bytes the host writes them to. The device must not be using the
    /// buffer.
    pub fn reserve(&mut self, ctx: &Arc<Context>, texels: u64) -> Result<&mut [u8]> {
        let bytes = texels.max(1) * self.texel_bytes;
        let limit = ctx.info.max_texel_buffer_elements;
        if texels > limit {
            return Err(Error::limit(
                format!(
                    "{} needs {texels} texels in one texel buffer, more than the device's \
                     maxTexelBufferElements of {limit}",
                    self.name
                ),
                texels,
                limit,
            ));
        }
        if self.buffer.as_ref().is_none_or(|b| b.size() < bytes) {
            self.view = None;
            self.buffer = None; // free the old one first
            let buffer = DeviceBuffer::new(ctx, self.name, bytes, self.usage, Direction::Upload)?;
            let texels = buffer.size() / self.texel_bytes;
            self.view = Some(TexelView::new(
                ctx,
                &buffer.device,
                self.format,
                self.texel_bytes,
                texels,
            )?);
            self.buffer = Some(buffer);
        }
        self.filled = bytes;
        let buffer = self.buffer.as_mut().expect("made above");
        Ok(&mut buffer.host_bytes()[..bytes as usize])
    }

    /// Fills the buffer with `items`.
    pub fn fill<T: bytemuck::Pod>(&mut self, ctx: &Arc<Context>, items: &[T]) -> Result<()> {
        let bytes: &[u8] = bytemuck::cast_slice(items);
        let texels = (bytes.len() as u64).div_ceil(self.texel_bytes);
        self.reserve(ctx, texels)?[..bytes.len()].copy_from_slice(bytes);
        Ok(())
    }

    /// The view, once the buffer has been filled.
    pub fn view(&self) -> Result<vk::BufferView> {
        self.view
            .as_ref()
            .map(|v| v.raw)
            .ok_or_else(|| Error::Internal(format!("{} was bound before it was filled", self.name)))
    }

    /// Records the staging copy of what the last fill wrote; returns
    /// whether there was one (and so a barrier is needed).
    pub(crate) fn record_copy(&self, device: &ash::Device, cmd: vk::CommandBuffer) -> bool {
        match &self.buffer {
            Some(b) if b.is_staged() => {
                b.record_copy(device, cmd, self.filled);
                true
            }
            _ => false,
        }
    }
}

/// A storage buffer that grows when asked for more than it holds (never
/// shrinks), within the device's `maxStorageBufferRange`; made with
/// [`StorageBuffer::texels`], also read as texels through a view of its
/// own (a shader writes it, another reads it as a texel buffer).
pub struct StorageBuffer {
    // Fields drop in order: the view before its buffer.
    view: Option<TexelView>,
    buffer: Option<DeviceBuffer>,
    name: &'static str,
    direction: Direction,
    texels: Option<(vk::Format, u64)>,
    /// Bytes written by the last [`StorageBuffer::fill`].
    filled: u64,
}

impl StorageBuffer {
    pub fn new(name: &'static str, direction: Direction) -> StorageBuffer {
        StorageBuffer {
            view: None,
            buffer: None,
            name,
            direction,
            texels: None,
            filled: 0,
        }
    }

    /// Fills an upload buffer with `items` (growing it if needed), for
    /// [`StorageBuffer::record_upload`] to copy. The device must not be
    /// using it.
    pub fn fill<T: bytemuck::Pod>(&mut self, ctx: &Arc<Context>, items: &[T]) -> Result<()> {
        let bytes: &[u8] = bytemuck::cast_slice(items);
        self.ensure(ctx, bytes.len() as u64)?;
        self.get_mut()?.host_bytes()[..bytes.len()].copy_from_slice(bytes);
        self.filled = bytes.len() as u64;
        Ok(())
    }

    /// Records the staging copy of what the last fill wrote; returns
    /// whether there was one (and so a barrier is needed).
    pub(crate) fn record_upload(&self, device: &ash::Device, cmd: vk::CommandBuffer) -> bool {
        match &self.buffer {
            Some(b) if b.is_staged() && self.direction == Direction::Upload => {
                b.record_copy(device, cmd, self.filled);
                true
            }
            _ => false,
        }
    }

    /// One that is also read as texels of `format`, `texel_bytes` each.
    pub fn texels(
        name: &'static str,
        direction: Direction,
        format: vk::Format,
        texel_bytes: u64,
    ) -> StorageBuffer {
        StorageBuffer {
            texels: Some((format, texel_bytes)),
            ..StorageBuffer::new(name, direction)
        }
    }

    /// Makes the buffer hold at least `bytes` (64 at least). The device
    /// must not be using it.
    pub fn ensure(&mut self, ctx: &Arc<Context>, bytes: u64) -> Result<()> {
        let limit = ctx.info.max_storage_buffer_range;
        if bytes > limit {
            return Err(Error::limit(
                format!(
                    "{} needs {} in one storage buffer, more than the device's \
                     maxStorageBufferRange of {}",
                    self.name,
                    human_bytes(bytes),
                    human_bytes(limit)
                ),
                bytes,
                limit,
            ));
        }
        if self.buffer.as_ref().is_some_and(|b| b.size() >= bytes) {
            return Ok(());
        }
        self.view = None;
        self.buffer = None; // free the old one first
        let mut usage = vk::BufferUsageFlags::STORAGE_BUFFER;
        if self.texels.is_some() {
            usage |= vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER;
        }
        let b = DeviceBuffer::new(ctx, self.name, bytes.max(64), usage, self.direction)?;
        if let Some((format, texel_bytes)) = self.texels {
            let texels = (b.size() / texel_bytes).min(ctx.info.max_texel_buffer_elements);
            self.view = Some(TexelView::new(ctx, &b.device, format, texel_bytes, texels)?);
        }
        self.buffer = Some(b);
        Ok(())
    }

    /// The buffer, once made.
    pub fn get(&self) -> Result<&DeviceBuffer> {
        self.buffer
            .as_ref()
            .ok_or_else(|| Error::Internal(format!("{} was used before it was made", self.name)))
    }

    pub fn get_mut(&mut self) -> Result<&mut DeviceBuffer> {
        let name = self.name;
        self.buffer
            .as_mut()
            .ok_or_else(|| Error::Internal(format!("{name} was used before it was made")))
    }

    /// Its texel view (made with [`StorageBuffer::texels`]), once made.
    pub fn view(&self) -> Result<&TexelView> {
        self.view
            .as_ref()
            .ok_or_else(|| Error::Internal(format!("{} has no texel view", self.name)))
    }
}
