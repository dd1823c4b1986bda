//! The `vkshade` binary as a user runs it, with validation on: its
//! commands, outputs and exit codes, one module per capability (render,
//! compare, the scene tools, devices, bench, selftest, no Vulkan). Bad inputs are
//! in `tests/bad_inputs.rs`.

#[path = "../common/mod.rs"]
mod common;

mod bench;
mod compare;
mod devices;
mod no_vulkan;
mod render;
mod scene_tools;
mod selftest;

pub use common::{code, text, vkshade};

pub use common::{SCENE, run, write_scene};
