//! `vkshade devices`.

use crate::gpu::{self, human_bytes};
use anyhow::Result;
use clap::Args;

use super::{EXIT_OK, Exit};

#[derive(Args, Debug)]
pub struct DevicesArgs {
    /// Print the list as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: DevicesArgs) -> Result<Exit> {
    let devices = gpu::list_devices()?;
    let selector = std::env::var("VKSHADE_DEVICE")
        .ok()
        .filter(|s| !s.is_empty());
    let chosen = gpu::choose_device(&devices, selector.as_deref()).ok();
    if args.json {
        let build = serde_json::json!({
            "version": env!("CARGO_PKG_VERSION"),
            "commit": env!("VKSHADE_GIT_COMMIT"),
            "glslang": env!("VKSHADE_GLSLANG"),
        });
        let doc = serde_json::json!({ "devices": devices, "default": chosen, "build": build });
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
        if !d.usable {
            println!("    not usable: vkshade needs Vulkan 1.2 and a compute queue");
        }
    }
    if devices.is_empty() {
        println!("no Vulkan devices");
    }
    Ok(Exit(EXIT_OK))
}
