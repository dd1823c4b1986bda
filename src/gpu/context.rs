//! The Vulkan instance, the chosen physical device, its logical device and
//! compute queue, and the memory allocator: everything one process needs to
//! talk to one GPU.
//!
//! Lifetimes are RAII: every other GPU object (buffers, pipelines, command
//! buffers) holds an `Arc<Context>`, so the context outlives them all, and
//! its `Drop` waits for the device to go idle and destroys what it created
//! in reverse order. Each create and destroy of a Vulkan object is counted,
//! so tests can check that nothing is left alive.

use std::ffi::{CStr, c_void};
use std::mem::ManuallyDrop;
use std::sync::atomic::{AtomicBool, AtomicI64, AtomicU32, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};

use crate::error::{Error, Result};

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// How to open a context.
#[derive(Debug, Clone, Default)]
pub struct ContextOptions {
    /// `--device`: an index from `vkshade devices` or part of a name.
    pub device: Option<String>,
    /// Enable `VK_LAYER_KHRONOS_validation` with synchronization validation.
    pub validation: bool,
    /// Go through staging buffers even where device memory is host-visible,
    /// as on a discrete GPU; lets tests run that path on lavapipe.
    pub force_staging: bool,
}

impl ContextOptions {
    /// The options that `VKSHADE_DEVICE` and `VKSHADE_VALIDATION=1` ask for.
    pub fn from_env() -> ContextOptions {
        ContextOptions {
            device: std::env::var("VKSHADE_DEVICE")
                .ok()
                .filter(|s| !s.is_empty()),
            validation: validation_from_env(),
            force_staging: false,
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

/// What `vkshade devices` shows about one physical device.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DeviceInfo {
    pub index: usize,
    pub name: String,
    pub device_type: String,
    pub api_version: String,
    pub driver: String,
    pub max_storage_buffer_range: u64,
    pub max_texel_buffer_elements: u64,
    pub max_compute_shared_memory: u32,
    pub max_compute_workgroup_invocations: u32,
    pub max_compute_workgroup_count: [u32; 3],
    pub subgroup_size: u32,
    pub timestamp_period_ns: f32,
    /// The largest device-local heap, in bytes.
    pub device_local_heap: u64,
    /// Whether vkshade can use it (Vulkan 1.2 and a compute queue).
    pub usable: bool,
    #[serde(skip)]
    rank: u32,
}

/// Counts of validation-layer messages, shared with the messenger callback.
#[derive(Default)]
struct Messages {
    errors: AtomicU32,
    warnings: AtomicU32,
}

pub struct Context {
    allocator: ManuallyDrop<Mutex<Allocator>>,
    pub(crate) device: ash::Device,
    pub(crate) queue: Mutex<vk::Queue>,
    pub(crate) queue_family: u32,
    pub(crate) info: DeviceInfo,
    timestamp_valid_bits: u32,
    pub(crate) force_staging: bool,
    debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    instance: ash::Instance,
    _entry: ash::Entry,
    /// Boxed so that its address, given to the messenger, never moves.
    messages: Box<Messages>,
    live_objects: AtomicI64,
    /// Set when a submission ran past its timeout: it may still be running,
    /// so nothing it uses may be destroyed and nothing more is submitted.
    stalled: AtomicBool,
    /// Bytes of device memory bound to live buffers, and the most ever.
    device_bytes: AtomicU64,
    peak_device_bytes: AtomicU64,
}

/// The Vulkan loader to use instead of the system's `libvulkan.so.1`: a
/// path to a loader library (a custom build, a loader in a container's
/// bundle). Tests point it at nothing to see the no-loader error.
pub const LOADER_ENV: &str = "VKSHADE_VULKAN_LOADER";

fn load_entry() -> Result<ash::Entry> {
    let custom = std::env::var_os(LOADER_ENV).filter(|p| !p.is_empty());
    // SAFETY: loading a Vulkan loader runs its initialisation, which is
    // what every Vulkan program does; a custom path is the user's choice
    // of loader library.
    let loaded = match &custom {
        Some(path) => unsafe { ash::Entry::load_from(path) },
        None => unsafe { ash::Entry::load() },
    };
    loaded.map_err(|e| {
        let which = match &custom {
            Some(path) => format!(
                "{} (from {LOADER_ENV})",
                std::path::Path::new(path).display()
            ),
            None => "libvulkan.so.1".to_string(),
        };
        Error::NoVulkan(format!(
            "no Vulkan loader could be loaded: {which}: {e}; install libvulkan1 and a driver \
             (for the CPU driver lavapipe: apt-get install libvulkan1 mesa-vulkan-drivers)"
        ))
    })
}

fn no_device_message() -> String {
    "no Vulkan device found; install a driver (for the CPU driver lavapipe: \
     apt-get install mesa-vulkan-drivers), or use --backend cpu"
        .to_string()
}

unsafe extern "system" fn on_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: the layer passes valid callback data for the duration of the
    // call, and `user` is the `Messages` box, which outlives the messenger.
    let (messages, text) = unsafe {
        let text = if data.is_null() || (*data).p_message.is_null() {
            "(no message)".into()
        } else {
            CStr::from_ptr((*data).p_message).to_string_lossy()
        };
        (&*(user as *const Messages), text)
    };
    if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
        messages.errors.fetch_add(1, Ordering::Relaxed);
        eprintln!("vulkan validation error: {text}");
    } else if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING) {
        messages.warnings.fetch_add(1, Ordering::Relaxed);
        eprintln!("vulkan validation warning: {text}");
    }
    vk::FALSE
}

fn create_instance(entry: &ash::Entry, validation: bool) -> Result<ash::Instance> {
    let app = vk::ApplicationInfo::default()
        .application_name(c"vkshade")
        .application_version(0)
        .engine_name(c"vkshade")
        .api_version(vk::API_VERSION_1_2);
    let mut layers = Vec::new();
    let mut extensions = Vec::new();
    if validation {
        // SAFETY: plain enumeration on a loaded entry.
        let available = unsafe { entry.enumerate_instance_layer_properties() }
            .map_err(Error::vk("vkEnumerateInstanceLayerProperties"))?;
        let found = available
            .iter()
            .any(|l| l.layer_name_as_c_str().is_ok_and(|n| n == VALIDATION_LAYER));
        if !found {
            return Err(Error::NoVulkan(
                "validation was asked for, but VK_LAYER_KHRONOS_validation is not installed \
                 (apt-get install vulkan-validationlayers)"
                    .into(),
            ));
        }
        layers.push(VALIDATION_LAYER.as_ptr());
        extensions.push(ash::ext::debug_utils::NAME.as_ptr());
        extensions.push(ash::ext::validation_features::NAME.as_ptr());
    }
    let enables = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
    let mut features = vk::ValidationFeaturesEXT::default().enabled_validation_features(&enables);
    let mut info = vk::InstanceCreateInfo::default()
        .application_info(&app)
        .enabled_layer_names(&layers)
        .enabled_extension_names(&extensions);
    if validation {
        info = info.push_next(&mut features);
    }
    // SAFETY: every pointer in `info` refers to locals that live past the call.
    unsafe { entry.create_instance(&info, None) }.map_err(|e| match e {
        vk::Result::ERROR_INCOMPATIBLE_DRIVER => Error::NoVulkan(no_device_message()),
        other => Error::vk("vkCreateInstance")(other),
    })
}

fn describe(instance: &ash::Instance, index: usize, pd: vk::PhysicalDevice) -> DeviceInfo {
    let mut subgroup = vk::PhysicalDeviceSubgroupProperties::default();
    let mut driver = vk::PhysicalDeviceDriverProperties::default();
    let mut props2 = vk::PhysicalDeviceProperties2::default()
        .push_next(&mut subgroup)
        .push_next(&mut driver);
    // SAFETY: `pd` came from this instance; the chained structs live on the stack.
    unsafe { instance.get_physical_device_properties2(pd, &mut props2) };
    let p = props2.properties;
    // SAFETY: as above.
    let memory = unsafe { instance.get_physical_device_memory_properties(pd) };
    // SAFETY: as above.
    let families = unsafe { instance.get_physical_device_queue_family_properties(pd) };
    let heap = memory.memory_heaps[..memory.memory_heap_count as usize]
        .iter()
        .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
        .map(|h| h.size)
        .max()
        .unwrap_or(0);
    let (device_type, rank) = match p.device_type {
        vk::PhysicalDeviceType::DISCRETE_GPU => ("discrete GPU", 0),
        vk::PhysicalDeviceType::INTEGRATED_GPU => ("integrated GPU", 1),
        vk::PhysicalDeviceType::VIRTUAL_GPU => ("virtual GPU", 2),
        vk::PhysicalDeviceType::CPU => ("CPU", 3),
        _ => ("other", 4),
    };
    let v = p.api_version;
    let usable = v >= vk::API_VERSION_1_2
        && families
            .iter()
            .any(|f| f.queue_flags.contains(vk::QueueFlags::COMPUTE));
    DeviceInfo {
        index,
        name: p
            .device_name_as_c_str()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        device_type: device_type.into(),
        api_version: format!(
            "{}.{}.{}",
            vk::api_version_major(v),
            vk::api_version_minor(v),
            vk::api_version_patch(v)
        ),
        driver: driver
            .driver_info_as_c_str()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        max_storage_buffer_range: p.limits.max_storage_buffer_range as u64,
        max_texel_buffer_elements: p.limits.max_texel_buffer_elements as u64,
        max_compute_shared_memory: p.limits.max_compute_shared_memory_size,
        max_compute_workgroup_invocations: p.limits.max_compute_work_group_invocations,
        max_compute_workgroup_count: p.limits.max_compute_work_group_count,
        subgroup_size: subgroup.subgroup_size,
        timestamp_period_ns: p.limits.timestamp_period,
        device_local_heap: heap,
        usable,
        rank,
    }
}

fn enumerate(instance: &ash::Instance) -> Result<Vec<(vk::PhysicalDevice, DeviceInfo)>> {
    // SAFETY: plain enumeration on a live instance.
    let pds = unsafe { instance.enumerate_physical_devices() }.map_err(|e| match e {
        vk::Result::ERROR_INITIALIZATION_FAILED => Error::NoVulkan(no_device_message()),
        other => Error::vk("vkEnumeratePhysicalDevices")(other),
    })?;
    Ok(pds
        .into_iter()
        .enumerate()
        .map(|(i, pd)| (pd, describe(instance, i, pd)))
        .collect())
}

/// The device `selector` picks, or by default the most capable kind:
/// discrete, then integrated, then virtual GPUs, then CPUs.
pub fn choose_device(devices: &[DeviceInfo], selector: Option<&str>) -> Result<usize> {
    let usable: Vec<&DeviceInfo> = devices.iter().filter(|d| d.usable).collect();
    if usable.is_empty() {
        return Err(Error::NoVulkan(if devices.is_empty() {
            no_device_message()
        } else {
            "no Vulkan 1.2 device with a compute queue was found; update the driver \
             (mesa-vulkan-drivers for lavapipe), or use --backend cpu"
                .into()
        }));
    }
    let names = || {
        devices
            .iter()
            .map(|d| format!("{}: {}", d.index, d.name))
            .collect::<Vec<_>>()
            .join(", ")
    };
    match selector {
        None => Ok(usable
            .iter()
            .min_by_key(|d| (d.rank, d.index))
            .unwrap()
            .index),
        Some(sel) => {
            if let Ok(i) = sel.parse::<usize>() {
                return match devices.get(i) {
                    Some(d) if d.usable => Ok(i),
                    Some(d) => Err(Error::NoVulkan(format!(
                        "device {i} ({}) is not usable: vkshade needs Vulkan 1.2",
                        d.name
                    ))),
                    None => Err(Error::NoVulkan(format!(
                        "there is no device {i}; the devices are {}",
                        names()
                    ))),
                };
            }
            let want = sel.to_lowercase();
            usable
                .iter()
                .find(|d| d.name.to_lowercase().contains(&want))
                .map(|d| d.index)
                .ok_or_else(|| {
                    Error::NoVulkan(format!(
                        "no device matches {sel:?}; the devices are {}",
                        names()
                    ))
                })
        }
    }
}

/// Lists the Vulkan devices without opening any.
pub fn list_devices() -> Result<Vec<DeviceInfo>> {
    let entry = load_entry()?;
    let instance = create_instance(&entry, false)?;
    let result = enumerate(&instance);
    // SAFETY: nothing was created from this instance but the enumeration.
    unsafe { instance.destroy_instance(None) };
    Ok(result?.into_iter().map(|(_, d)| d).collect())
}

impl Context {
    pub fn new(options: &ContextOptions) -> Result<Arc<Context>> {
        let entry = load_entry()?;
        let instance = create_instance(&entry, options.validation)?;
        let messages = Box::<Messages>::default();

        // From here on, a failure must destroy what exists; `Partial` does.
        let mut partial = Partial {
            instance: Some(instance.clone()),
            debug: None,
            device: None,
        };

        if options.validation {
            let loader = ash::ext::debug_utils::Instance::new(&entry, &instance);
            let info = vk::DebugUtilsMessengerCreateInfoEXT::default()
                .message_severity(
                    vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
                        | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING,
                )
                .message_type(
                    vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                        | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                        | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
                )
                .pfn_user_callback(Some(on_message))
                .user_data(&*messages as *const Messages as *mut c_void);
            // SAFETY: the callback's user data is the boxed counters, which
            // live until after the messenger is destroyed.
            let messenger = unsafe { loader.create_debug_utils_messenger(&info, None) }
                .map_err(Error::vk("vkCreateDebugUtilsMessengerEXT"))?;
            partial.debug = Some((loader, messenger));
        }

        let devices = enumerate(&instance)?;
        let infos: Vec<DeviceInfo> = devices.iter().map(|(_, d)| d.clone()).collect();
        let chosen = choose_device(&infos, options.device.as_deref())?;
        let (pd, info) = devices[chosen].clone();

        // SAFETY: `pd` is a device of this instance.
        let families = unsafe { instance.get_physical_device_queue_family_properties(pd) };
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
        let device_info = vk::DeviceCreateInfo::default().queue_create_infos(&queues);
        // SAFETY: `device_info` points at locals that outlive the call.
        let device = unsafe { instance.create_device(pd, &device_info, None) }
            .map_err(Error::vk("vkCreateDevice"))?;
        partial.device = Some(device.clone());
        // SAFETY: family `queue_family`, index 0 was created above.
        let queue = unsafe { device.get_device_queue(queue_family, 0) };

        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.clone(),
            device: device.clone(),
            physical_device: pd,
            debug_settings: Default::default(),
            buffer_device_address: false,
            allocation_sizes: Default::default(),
        })
        .map_err(|e| Error::Memory(format!("could not create the allocator: {e}")))?;

        let debug = partial.debug.take();
        std::mem::forget(partial);
        Ok(Arc::new(Context {
            allocator: ManuallyDrop::new(Mutex::new(allocator)),
            device,
            queue: Mutex::new(queue),
            queue_family,
            info,
            timestamp_valid_bits: family.timestamp_valid_bits,
            force_staging: options.force_staging,
            debug,
            instance,
            _entry: entry,
            messages,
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
        self.messages.errors.load(Ordering::Relaxed)
            + self.messages.warnings.load(Ordering::Relaxed)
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
    /// buffers, fences, query pools).
    pub fn live_objects(&self) -> i64 {
        self.live_objects.load(Ordering::Relaxed)
    }

    /// Whether a submission ran past its timeout and the device was given
    /// up on: its objects are left alive (destroying what a running
    /// submission uses is illegal, and waiting for it may never end), and
    /// every later submission fails with [`Error::Abandoned`].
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
            if let Some((loader, messenger)) = self.debug.take() {
                loader.destroy_debug_utils_messenger(messenger, None);
            }
            self.instance.destroy_instance(None);
        }
    }
}

/// What `Context::new` has created so far, destroyed if it fails midway.
struct Partial {
    instance: Option<ash::Instance>,
    debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    device: Option<ash::Device>,
}

impl Drop for Partial {
    fn drop(&mut self) {
        // SAFETY: only reached when `Context::new` fails, before any object
        // beyond these exists; reverse order of creation.
        unsafe {
            if let Some(device) = self.device.take() {
                device.destroy_device(None);
            }
            if let Some((loader, messenger)) = self.debug.take() {
                loader.destroy_debug_utils_messenger(messenger, None);
            }
            if let Some(instance) = self.instance.take() {
                instance.destroy_instance(None);
            }
        }
    }
}
