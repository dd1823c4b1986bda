//! G-buffer files through the command line: which view layer a render
//! reads when the scene names none.

mod common;

use common::gbuffer_files::*;
use common::*;
use exr::prelude::*;

#[test]
fn without_a_layer_name_the_first_is_used_with_a_note() {
    let s = scene();
    let (g1, g2) = (plain_gbuffer_of(&s), other_view());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut channels = blender_channels("ViewLayer", &g1, frame(&g1), false);
    channels.extend(blender_channels("View Layer.001", &g2, frame(&g2), false));
    write_parts(
        &path(d, "layers.exr"),
        frame(&g1),
        vec![part(channels, frame(&g1), None, Encoding::SMALL_LOSSLESS)],
    );
    std::fs::write(
        d.join("default.json"),
        scene_json(r#"{"exr": "layers.exr"}"#),
    )
    .unwrap();
    std::fs::write(
        d.join("picked.json"),
        scene_json(r#"{"exr": "layers.exr", "layer": "View Layer.001"}"#),
    )
    .unwrap();
    let o = vkshade(d, &["render", "default.json", "-o", "default.exr"]);
    let (_, err) = text(&o);
    assert_eq!(code(&o), 0, "{err}");
    assert!(
        err.contains("note: ")
            && err.contains("layers.exr")
            && err.contains("\"View Layer.001\", \"ViewLayer\"")
            && err.contains("using \"View Layer.001\""),
        "{err}"
    );
    let o = vkshade(d, &["render", "picked.json", "-o", "picked.exr"]);
    let (_, err) = text(&o);
    assert_eq!(code(&o), 0, "{err}");
    assert!(!err.contains("note"), "a chosen layer needs no note: {err}");
    let read = |f: &str| {
        vkshade::ExrImage::read(&d.join(f), &Default::default())
            .unwrap()
            .rgba()
            .unwrap()
    };
    assert_eq!(read("default.exr"), read("picked.exr"));

    // The choice comes from the library, which says it and prints nothing.
    let layers = vkshade::GBuffer::exr_layers(&path(d, "layers.exr")).unwrap();
    assert!(!layers.canonical && layers.is_ambiguous(), "{layers:?}");
    assert_eq!(layers.view_layers, ["View Layer.001", "ViewLayer"]);
    assert_eq!(layers.default_layer(), Some("View Layer.001"));
    let library = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "reads_a_file_for_the_parent_test",
            "--ignored",
            "--nocapture",
        ])
        .env("VKSHADE_TEST_READ", path(d, "layers.exr"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&library.stderr);
    assert!(library.status.success(), "{stderr}");
    assert!(
        String::from_utf8_lossy(&library.stdout).contains("1 passed"),
        "the child test ran"
    );
    assert!(stderr.trim().is_empty(), "the library printed: {stderr}");
}

/// Not a test of its own: the child process of the test above, which reads
/// the file it names with the library.
#[test]
#[ignore = "run by without_a_layer_name_the_first_is_used_with_a_note"]
fn reads_a_file_for_the_parent_test() {
    let p = std::env::var_os("VKSHADE_TEST_READ").expect("run by the parent test");
    vkshade::GBuffer::read_exr(std::path::Path::new(&p), None).unwrap();
}
