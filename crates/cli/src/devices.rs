//! `vkshade devices`.

use anyhow::Result;
use clap::Args;
use vkshade::{CullMethod, Culling, DeviceInfo, human_bytes};

use crate::{EXIT_OK, Exit};

#[derive(Args, Debug)]
pub struct DevicesArgs {
    /// Print the list as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: DevicesArgs) -> Result<Exit> {
    let devices = vkshade::list_devices()?;
    let selector = std::env::var("VKSHADE_DEVICE")
        .ok()
        .filter(|s| !s.is_empty());
    let chosen = vkshade::choose_device(&devices, selector.as_deref()).ok();
    if args.json {
        let build = serde_json::json!({
            "version": vkshade::BUILD.version,
            "commit": vkshade::BUILD.commit,
            "glslang": vkshade::BUILD.glslang,
        });
        // Each device with where `--culling auto` builds its tile lists.
        let listed: Vec<serde_json::Value> = devices
            .iter()
            .map(|d| {
                let mut v = serde_json::to_value(d)?;
                v["auto_culling"] = auto_culling(d).into();
                v["auto_culling_reason"] = Culling::auto_reason(d).into();
                Ok(v)
            })
            .collect::<Result<_>>()?;
        let doc = serde_json::json!({ "devices": listed, "default": chosen, "build": build });
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(Exit(EXIT_OK));
    }
    for d in &devices {
        let mark = if Some(d.index) == chosen {
            " (default)"
        } else {
            ""
        };
        println!("{}: {} [{}]{mark}", d.index, d.name, d.device_type);
        println!("    Vulkan {}, driver {}", d.api_version, d.driver);
        println!(
            "    max storage buffer range {}, shared memory {}, subgroup size {}, device-local heap {}",
            human_bytes(d.max_storage_buffer_range),
            human_bytes(d.max_compute_shared_memory as u64),
            d.subgroup_size,
            human_bytes(d.device_local_heap)
        );
        println!(
            "    --culling auto builds tile lists on the {}: {}",
            auto_culling(d),
            Culling::auto_reason(d)
        );
        if !d.usable {
            println!("    not usable: vkshade needs Vulkan 1.2 and a compute queue");
        }
    }
    if devices.is_empty() {
        println!("no Vulkan devices");
    }
    Ok(Exit(EXIT_OK))
}

/// Where `--culling auto` builds a device's tile lists for a frame with
/// many ranged lights: `host` or `device` (docs/design.md says why).
fn auto_culling(d: &DeviceInfo) -> &'static str {
    match Culling::Auto.method(u32::MAX, d) {
        CullMethod::Device => "device",
        _ => "host",
    }
}
