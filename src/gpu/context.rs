//! The logical device, its compute queue and the memory allocator, on the
//! device [`adapter`](super::adapter) chose from the [`Instance`]'s:
//! everything one process needs to talk to one GPU.
//!
//! Lifetimes are RAII: every other GPU object (buffers, pipelines, command
//! buffers) holds an `Arc<Context>`, so the context outlives them all, and
//! its `Drop` waits for the device to go idle and destroys what it created
//! in reverse order. Each create and destroy of a Vulkan object is counted,
//! so tests can check that nothing is left alive.

use std::mem::ManuallyDrop;
use std::sync::atomic::{AtomicBool, AtomicI64, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};

use super::adapter::{DeviceInfo, choose_device, enumerate};
use super::instance::{Instance, MessageHook};
use crate::error::{Error, Result};

/// How to open a context.
#[derive(Clone, Default)]
pub struct ContextOptions {
    /// `--device`: an index from `vkshade devices` or part of a name.
    pub device: Option<String>,
    /// Enable `VK_LAYER_KHRONOS_validation` with synchronization validation.
    pub validation: bool,
    /// Go through staging buffers even where device memory is host-visible,
    /// as on a discrete GPU; lets tests run that path on lavapipe.
    pub force_staging: bool,
    /// Called with each validation message as it arrives (they are also
    /// counted and the first ones kept: [`Context::validation_log`]).
    pub on_message: Option<MessageHook>,
}

impl std::fmt::Debug for ContextOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ContextOptions")
            .field("device", &self.device)
            .field("validation", &self.validation)
            .field("force_staging", &self.force_staging)
            .field("on_message", &self.on_message.as_ref().map(|_| "hook"))
            .finish()
    }
}

impl ContextOptions {
    /// The options that `VKSHADE_DEVICE` and `VKSHADE_VALIDATION=1` ask for.
    pub fn from_env() -> ContextOptions {
        ContextOptions {
            device: std::env::var("VKSHADE_DEVICE")
                .ok()
                .filter(|s| !s.is_empty()),
            validation: validation_from_env(),
            ..ContextOptions::default()
        }
    }
}

/// Whether `VKSHADE_VALIDATION` asks for validation.
pub fn validation_from_env() -> bool {
    matches!(
        std::env::var("VKSHADE_VALIDATION").as_deref(),
        Ok("1" | "true" | "yes" | "on")
    )
}

/// An open Vulkan device: its queue, its memory allocator and, with
/// validation on, the messages the layer reported. Shared (an `Arc`) by the
/// shaders that use it; dropped last, it checks that every object it made
/// was destroyed.
pub struct Context {
    allocator: ManuallyDrop<Mutex<Allocator>>,
    pub(crate) device: ash::Device,
    pub(crate) queue: Mutex<vk::Queue>,
    pub(crate) queue_family: u32,
    pub(crate) info: DeviceInfo,
    timestamp_valid_bits: u32,
    pub(crate) force_staging: bool,
    /// Dropped last, after the device.
    instance: ManuallyDrop<Instance>,
    live_objects: AtomicI64,
    /// Set when a submission ran past its timeout: it may still be running,
    /// so nothing it uses may be destroyed and nothing more is submitted.
    stalled: AtomicBool,
    /// Bytes of device memory bound to live buffers, and the most ever.
    device_bytes: AtomicU64,
    peak_device_bytes: AtomicU64,
}

impl Context {
    /// Opens the device `options` name (or the most capable one: a discrete
    /// GPU before an integrated one, GPUs before CPU devices such as
    /// lavapipe). Fails with [`Error::NoVulkan`] when there is no loader,
    /// no usable device, or none that matches.
    pub fn new(options: &ContextOptions) -> Result<Arc<Context>> {
        let instance = Instance::new(options.validation, options.on_message.clone())?;
        let devices = enumerate(&instance.raw)?;
        let infos: Vec<DeviceInfo> = devices.iter().map(|(_, d)| d.clone()).collect();
        let chosen = choose_device(&infos, options.device.as_deref())?;
        let (pd, info) = devices[chosen].clone();

        // SAFETY: `pd` is a device of this instance.
        let families = unsafe { instance.raw.get_physical_device_queue_family_properties(pd) };
        let (queue_family, family) = families
            .iter()
            .enumerate()
            .find(|(_, f)| f.queue_flags.contains(vk::QueueFlags::COMPUTE))
            .map(|(i, f)| (i as u32, *f))
            .ok_or_else(|| Error::NoVulkan(format!("{} has no compute queue", info.name)))?;

        let priorities = [1.0f32];
        let queues = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(queue_family)
            .queue_priorities(&priorities)];
        // Device culling pins its subgroup's size where the device lets it.
        let extensions = [super::adapter::SUBGROUP_SIZE_CONTROL.as_ptr()];
        let mut size_control =
            vk::PhysicalDeviceSubgroupSizeControlFeaturesEXT::default().subgroup_size_control(true);
        let mut device_info = vk::DeviceCreateInfo::default().queue_create_infos(&queues);
        if info.subgroup_size_control {
            device_info = device_info
                .enabled_extension_names(&extensions)
                .push_next(&mut size_control);
        }
        // SAFETY: `device_info` points at locals that outlive the call.
        let device = unsafe { instance.raw.create_device(pd, &device_info, None) }
            .map_err(Error::vk("vkCreateDevice"))?;
        // SAFETY: family `queue_family`, index 0 was created above.
        let queue = unsafe { device.get_device_queue(queue_family, 0) };

        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.raw.clone(),
            device: device.clone(),
            physical_device: pd,
            debug_settings: Default::default(),
            buffer_device_address: false,
            allocation_sizes: Default::default(),
        });
        let allocator = match allocator {
            Ok(a) => a,
            Err(e) => {
                // SAFETY: nothing was made from the device yet.
                unsafe { device.destroy_device(None) };
                return Err(Error::Memory(format!(
                    "could not create the allocator: {e}"
                )));
            }
        };

        Ok(Arc::new(Context {
            allocator: ManuallyDrop::new(Mutex::new(allocator)),
            device,
            queue: Mutex::new(queue),
            queue_family,
            info,
            timestamp_valid_bits: family.timestamp_valid_bits,
            force_staging: options.force_staging,
            instance: ManuallyDrop::new(instance),
            live_objects: AtomicI64::new(0),
            stalled: AtomicBool::new(false),
            device_bytes: AtomicU64::new(0),
            peak_device_bytes: AtomicU64::new(0),
        }))
    }

    /// The device in use.
    pub fn device_info(&self) -> &DeviceInfo {
        &self.info
    }

    /// Whether the queue supports timestamps.
    pub fn has_timestamps(&self) -> bool {
        self.timestamp_valid_bits > 0
    }

    pub(crate) fn allocator(&self) -> std::sync::MutexGuard<'_, Allocator> {
        self.allocator.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Validation errors and warnings reported so far.
    pub fn validation_messages(&self) -> u32 {
        self.instance.messages.count()
    }

    /// The first validation messages reported (up to 32): what
    /// [`Context::check_validation`]'s error counts, for a program that
    /// reports them in its own way (vkshade's tests print them with the
    /// failing test).
    pub fn validation_log(&self) -> Vec<String> {
        self.instance.messages.kept()
    }

    /// Fails if the validation layer has said anything.
    pub fn check_validation(&self) -> Result<()> {
        match self.validation_messages() {
            0 => Ok(()),
            n => Err(Error::Validation(n)),
        }
    }

    /// Vulkan objects created through this context and not yet destroyed
    /// (buffers, memory allocations, pipelines and their parts, command
    /// buffers, fences, query pools). Public for a program's own leak
    /// checks: 0 once every [`GpuShader`](crate::GpuShader) made on it is
    /// dropped, which vkshade's tests and `batch --json` check.
    pub fn live_objects(&self) -> i64 {
        self.live_objects.load(Ordering::Relaxed)
    }

    /// Whether a submission ran past its timeout and the device was given
    /// up on: its objects are left alive (destroying what a running
    /// submission uses is illegal, and waiting for it may never end), and
    /// every later submission fails with [`Error::Abandoned`]. Public so
    /// that a program that caught a [`Error::Timeout`] knows not to use
    /// the context again (a batch fails its remaining frames at once).
    pub fn is_stalled(&self) -> bool {
        self.stalled.load(Ordering::SeqCst)
    }

    /// Gives up on the device after a fence wait timed out.
    pub(crate) fn mark_stalled(&self) {
        self.stalled.store(true, Ordering::SeqCst);
        ANY_STALLED.store(true, Ordering::SeqCst);
    }

    /// `Err(Error::Abandoned)` once the device has been given up on.
    pub(crate) fn check_not_stalled(&self) -> Result<()> {
        if self.is_stalled() {
            return Err(Error::Abandoned);
        }
        Ok(())
    }

    pub(crate) fn created(&self, n: i64) {
        self.live_objects.fetch_add(n, Ordering::Relaxed);
    }

    pub(crate) fn destroyed(&self, n: i64) {
        self.live_objects.fetch_sub(n, Ordering::Relaxed);
    }

    /// Bytes of device memory held by live buffers now.
    pub fn device_bytes(&self) -> u64 {
        self.device_bytes.load(Ordering::Relaxed)
    }

    /// The most bytes of device memory live buffers ever held at once.
    pub fn peak_device_bytes(&self) -> u64 {
        self.peak_device_bytes.load(Ordering::Relaxed)
    }

    pub(crate) fn allocated(&self, bytes: u64) {
        let now = self.device_bytes.fetch_add(bytes, Ordering::Relaxed) + bytes;
        self.peak_device_bytes.fetch_max(now, Ordering::Relaxed);
    }

    pub(crate) fn freed(&self, bytes: u64) {
        self.device_bytes.fetch_sub(bytes, Ordering::Relaxed);
    }
}

/// Whether any context of this process has given up on its device.
static ANY_STALLED: AtomicBool = AtomicBool::new(false);

/// Whether this process gave up on a device whose submission ran past its
/// timeout. That submission may still be running on driver threads (on
/// lavapipe, threads of this process), so the process should end with
/// `_exit`, not run the driver's global destructors under it.
pub fn device_abandoned() -> bool {
    ANY_STALLED.load(Ordering::SeqCst)
}

impl Drop for Context {
    fn drop(&mut self) {
        if self.is_stalled() {
            // Left for the process's end: waiting idle may never return.
            return;
        }
        // SAFETY: every object made from the device holds an Arc of this
        // context, so none is left; waiting idle makes the teardown safe even
        // after an error. Destruction runs in reverse order of creation.
        unsafe {
            let _ = self.device.device_wait_idle();
            ManuallyDrop::drop(&mut self.allocator);
            self.device.destroy_device(None);
            ManuallyDrop::drop(&mut self.instance);
        }
    }
}
