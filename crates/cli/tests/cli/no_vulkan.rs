//! Without a Vulkan loader or driver: GPU commands (selftest too) exit 4, the CPU backend works.

use super::common;
use super::{SCENE, code, text, write_scene};

/// With `env` hiding Vulkan, every GPU command (render, batch, devices,
/// bench, the demo) exits 4 with a message holding each of `says`, leaves
/// no output, and `--backend cpu` still renders.
fn gpu_commands_exit_4_without_vulkan(env: &[(&str, &str)], says: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_scene(d, "scene.json", SCENE);
    std::fs::write(
        d.join("frames.json"),
        r#"[{"scene": "scene.json", "output": "batch.exr"}]"#,
    )
    .unwrap();
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_vkshade"))
            .args(args)
            .current_dir(d)
            .envs(env.iter().copied())
            .output()
            .unwrap()
    };
    for args in [
        &["render", "scene.json", "-o", "gpu.exr"][..],
        &["batch", "frames.json"],
        &["devices"],
        &["bench", "--lights", "1", "--runs", "1"],
        &["selftest", "--junit", "selftest.xml"],
        &["selftest", "--device", "all"],
        &[],
    ] {
        let o = run(args);
        let (_, err) = text(&o);
        assert_eq!(code(&o), 4, "{args:?}: {err}");
        for s in says {
            assert!(err.contains(s), "{args:?}: the message says {s:?}: {err}");
        }
    }
    let left = common::names(d);
    assert_eq!(left, ["frames.json", "scene.json"], "no output is left");
    let o = run(&["render", "scene.json", "-o", "cpu.exr", "--backend", "cpu"]);
    assert_eq!(code(&o), 0, "{:?}", text(&o));
    assert!(d.join("cpu.exr").exists());
}

#[test]
fn without_a_vulkan_loader_gpu_commands_exit_4_and_the_cpu_backend_works() {
    gpu_commands_exit_4_without_vulkan(
        &[("VKSHADE_VULKAN_LOADER", "/nonexistent/libvulkan.so.1")],
        &[
            "no Vulkan loader",
            "/nonexistent/libvulkan.so.1",
            "libvulkan1 mesa-vulkan-drivers",
        ],
    );
}

#[test]
fn without_a_vulkan_driver_gpu_commands_exit_4_and_the_cpu_backend_works() {
    gpu_commands_exit_4_without_vulkan(
        &[
            ("VK_ICD_FILENAMES", "/nonexistent/icd.json"),
            ("VK_DRIVER_FILES", "/nonexistent/icd.json"),
        ],
        &["mesa-vulkan-drivers"],
    );
}
