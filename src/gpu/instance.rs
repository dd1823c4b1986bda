//! The Vulkan loader and instance, with the validation layer's messenger
//! when validation is on. [`Instance`] owns them and destroys them on drop;
//! a [`Context`](super::Context) holds one and drops it last.

use std::ffi::{CStr, c_void};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex};

use ash::vk;

use crate::error::{Error, Result};

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// The Vulkan loader to use instead of the system's `libvulkan.so.1`: a
/// path to a loader library (a custom build, a loader in a container's
/// bundle). Tests point it at nothing to see the no-loader error.
pub const LOADER_ENV: &str = "VKSHADE_VULKAN_LOADER";

/// How serious a validation message is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Severity {
    /// A use of Vulkan that the specification forbids.
    Error,
    /// A use that is legal but probably wrong.
    Warning,
}

/// Where validation messages go as they arrive. The library never prints
/// them; the command line passes a hook that writes them to stderr.
pub type MessageHook = Arc<dyn Fn(Severity, &str) + Send + Sync>;

/// Messages kept for `Context::validation_log`.
const KEPT_MESSAGES: usize = 32;

/// The messages the validation layer reported: counted, the first few
/// kept, and each handed to the hook.
#[derive(Default)]
pub(super) struct Messages {
    errors: AtomicU32,
    warnings: AtomicU32,
    kept: Mutex<Vec<String>>,
    hook: Option<MessageHook>,
}

impl Messages {
    pub(super) fn count(&self) -> u32 {
        self.errors.load(Ordering::Relaxed) + self.warnings.load(Ordering::Relaxed)
    }

    pub(super) fn kept(&self) -> Vec<String> {
        self.kept.lock().unwrap_or_else(|p| p.into_inner()).clone()
    }

    fn report(&self, severity: Severity, text: &str) {
        match severity {
            Severity::Error => self.errors.fetch_add(1, Ordering::Relaxed),
            Severity::Warning => self.warnings.fetch_add(1, Ordering::Relaxed),
        };
        let mut kept = self.kept.lock().unwrap_or_else(|p| p.into_inner());
        if kept.len() < KEPT_MESSAGES {
            kept.push(text.to_string());
        }
        drop(kept);
        if let Some(hook) = &self.hook {
            hook(severity, text);
        }
    }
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
        messages.report(Severity::Error, &text);
    } else if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING) {
        messages.report(Severity::Warning, &text);
    }
    vk::FALSE
}

pub(super) fn no_device_message() -> String {
    "no Vulkan device found; install a driver (for the CPU driver lavapipe: \
     apt-get install mesa-vulkan-drivers), or use --backend cpu"
        .to_string()
}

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

/// The loader, the instance and, with validation, the messenger and what
/// it has reported.
pub(super) struct Instance {
    pub(super) raw: ash::Instance,
    debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    /// Boxed so that its address, given to the messenger, never moves.
    pub(super) messages: Box<Messages>,
    _entry: ash::Entry,
}

impl Instance {
    /// Loads Vulkan and makes an instance; with `validation`, turns on
    /// `VK_LAYER_KHRONOS_validation` with synchronization validation and
    /// sends its messages to `hook`.
    pub(super) fn new(validation: bool, hook: Option<MessageHook>) -> Result<Instance> {
        let entry = load_entry()?;
        let raw = create_instance(&entry, validation)?;
        let mut instance = Instance {
            raw,
            debug: None,
            messages: Box::new(Messages {
                hook,
                ..Messages::default()
            }),
            _entry: entry,
        };
        if validation {
            let loader = ash::ext::debug_utils::Instance::new(&instance._entry, &instance.raw);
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
                .user_data(&*instance.messages as *const Messages as *mut c_void);
            // SAFETY: the callback's user data is the boxed messages, which
            // live until after the messenger is destroyed (Drop below).
            let messenger = unsafe { loader.create_debug_utils_messenger(&info, None) }
                .map_err(Error::vk("vkCreateDebugUtilsMessengerEXT"))?;
            instance.debug = Some((loader, messenger));
        }
        Ok(instance)
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // SAFETY: whatever was made from the instance (the device) is gone
        // by now: the context destroys its device before dropping this.
        unsafe {
            if let Some((loader, messenger)) = self.debug.take() {
                loader.destroy_debug_utils_messenger(messenger, None);
            }
            self.raw.destroy_instance(None);
        }
    }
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
