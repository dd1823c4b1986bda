//! The physical devices: what each offers, and which one to use.

use ash::vk;

use super::instance::{Instance, no_device_message};
use crate::error::{Error, Result};

/// What kind of device it is; written `discrete GPU`, `integrated GPU`,
/// `virtual GPU`, `CPU` or `other` (in `vkshade devices` and its JSON).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[non_exhaustive]
pub enum DeviceType {
    /// A GPU of its own.
    #[serde(rename = "discrete GPU")]
    DiscreteGpu,
    /// A GPU sharing the CPU's memory.
    #[serde(rename = "integrated GPU")]
    IntegratedGpu,
    /// A virtualised GPU.
    #[serde(rename = "virtual GPU")]
    VirtualGpu,
    /// A CPU driver, such as Mesa's lavapipe.
    #[serde(rename = "CPU")]
    Cpu,
    /// Anything else.
    #[serde(rename = "other")]
    Other,
}

impl DeviceType {
    /// Its name, as `vkshade devices` writes it.
    pub fn name(self) -> &'static str {
        match self {
            DeviceType::DiscreteGpu => "discrete GPU",
            DeviceType::IntegratedGpu => "integrated GPU",
            DeviceType::VirtualGpu => "virtual GPU",
            DeviceType::Cpu => "CPU",
            DeviceType::Other => "other",
        }
    }
}

impl std::fmt::Display for DeviceType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What `vkshade devices` shows about one physical device.
#[derive(Debug, Clone, serde::Serialize)]
#[non_exhaustive]
pub struct DeviceInfo {
    /// The index `--device` and [`ContextOptions::device`] accept.
    ///
    /// [`ContextOptions::device`]: crate::ContextOptions::device
    pub index: usize,
    /// The device's name, such as `llvmpipe (LLVM 15.0.6, 256 bits)`.
    pub name: String,
    /// A GPU of some kind, a CPU (lavapipe), or other.
    pub device_type: DeviceType,
    /// The Vulkan version it supports, `major.minor.patch`.
    pub api_version: String,
    /// The driver's name and version.
    pub driver: String,
    /// `maxStorageBufferRange`, in bytes: bounds a band's output buffer.
    pub max_storage_buffer_range: u64,
    /// `maxTexelBufferElements`: bounds the light buffer (lights × texels).
    pub max_texel_buffer_elements: u64,
    /// `maxComputeSharedMemorySize`, in bytes.
    pub max_compute_shared_memory: u32,
    /// `maxComputeWorkGroupInvocations`.
    pub max_compute_workgroup_invocations: u32,
    /// `maxComputeWorkGroupCount`: bounds a band's tiles.
    pub max_compute_workgroup_count: [u32; 3],
    /// The subgroup size (8 on lavapipe, 32 or 64 on GPUs).
    pub subgroup_size: u32,
    /// The workgroup device culling runs in: one subgroup, of a size the
    /// device keeps fixed (or is told to keep, through
    /// `VK_EXT_subgroup_size_control`), with the subgroup operations it
    /// uses (arithmetic and ballot) in compute shaders; `None` where the
    /// device cannot promise one, and then device culling is unavailable.
    pub cull_workgroup: Option<u32>,
    /// Whether vkshade enables `VK_EXT_subgroup_size_control` on it, to
    /// pin device culling's subgroup to `cull_workgroup`.
    #[serde(skip)]
    pub(crate) subgroup_size_control: bool,
    /// Nanoseconds a timestamp tick lasts.
    pub timestamp_period_ns: f32,
    /// The largest device-local heap, in bytes.
    pub device_local_heap: u64,
    /// Whether vkshade can use it (Vulkan 1.2 and a compute queue).
    pub usable: bool,
    /// Preference when no device is named: lower is better.
    #[serde(skip)]
    rank: u32,
}

/// The subgroup-size-control extension: with it, a pipeline can ask for
/// subgroups of one size.
pub(super) const SUBGROUP_SIZE_CONTROL: &std::ffi::CStr = ash::ext::subgroup_size_control::NAME;

fn describe(instance: &ash::Instance, index: usize, pd: vk::PhysicalDevice) -> DeviceInfo {
    // SAFETY: `pd` came from this instance.
    let extensions =
        unsafe { instance.enumerate_device_extension_properties(pd) }.unwrap_or_default();
    let has_size_control = extensions
        .iter()
        .any(|e| e.extension_name_as_c_str() == Ok(SUBGROUP_SIZE_CONTROL));
    let mut subgroup = vk::PhysicalDeviceSubgroupProperties::default();
    let mut driver = vk::PhysicalDeviceDriverProperties::default();
    let mut size_control = vk::PhysicalDeviceSubgroupSizeControlPropertiesEXT::default();
    let mut props2 = vk::PhysicalDeviceProperties2::default()
        .push_next(&mut subgroup)
        .push_next(&mut driver);
    if has_size_control {
        props2 = props2.push_next(&mut size_control);
    }
    // SAFETY: `pd` came from this instance; the chained structs live on the
    // stack, and the size-control one only where the device has it.
    unsafe { instance.get_physical_device_properties2(pd, &mut props2) };
    let p = props2.properties;
    let mut size_control_features = vk::PhysicalDeviceSubgroupSizeControlFeaturesEXT::default();
    if has_size_control {
        let mut features =
            vk::PhysicalDeviceFeatures2::default().push_next(&mut size_control_features);
        // SAFETY: as above.
        unsafe { instance.get_physical_device_features2(pd, &mut features) };
    }
    let can_pin = has_size_control
        && size_control_features.subgroup_size_control == vk::TRUE
        && size_control
            .required_subgroup_size_stages
            .contains(vk::ShaderStageFlags::COMPUTE);
    let fixed =
        has_size_control && size_control.min_subgroup_size == size_control.max_subgroup_size;
    let needed = vk::SubgroupFeatureFlags::BASIC
        | vk::SubgroupFeatureFlags::ARITHMETIC
        | vk::SubgroupFeatureFlags::BALLOT;
    let size = subgroup.subgroup_size;
    let cull_workgroup = (subgroup
        .supported_stages
        .contains(vk::ShaderStageFlags::COMPUTE)
        && subgroup.supported_operations.contains(needed)
        && size.is_power_of_two()
        && (4..=crate::gpu::types::CULL_MAX_GROUP).contains(&size)
        && p.limits.max_compute_shared_memory_size >= crate::gpu::types::CULL_SHARED_BYTES
        && (can_pin || fixed))
        .then_some(size);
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
        vk::PhysicalDeviceType::DISCRETE_GPU => (DeviceType::DiscreteGpu, 0),
        vk::PhysicalDeviceType::INTEGRATED_GPU => (DeviceType::IntegratedGpu, 1),
        vk::PhysicalDeviceType::VIRTUAL_GPU => (DeviceType::VirtualGpu, 2),
        vk::PhysicalDeviceType::CPU => (DeviceType::Cpu, 3),
        _ => (DeviceType::Other, 4),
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
        device_type,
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
        cull_workgroup,
        subgroup_size_control: can_pin,
        timestamp_period_ns: p.limits.timestamp_period,
        device_local_heap: heap,
        usable,
        rank,
    }
}

pub(super) fn enumerate(instance: &ash::Instance) -> Result<Vec<(vk::PhysicalDevice, DeviceInfo)>> {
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
    let instance = Instance::new(false, None)?;
    Ok(enumerate(&instance.raw)?
        .into_iter()
        .map(|(_, d)| d)
        .collect())
}
