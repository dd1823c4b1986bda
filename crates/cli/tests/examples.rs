//! The examples through the command line: the Blender example's G-buffer
//! is what `vkshade gbuffer` writes of its source scene.

mod common;

use common::*;
use vkshade::{GBufferSource, Scene};

fn examples() -> std::path::PathBuf {
    repo().join("examples")
}

#[test]
fn the_blender_example_is_what_the_gbuffer_command_writes() {
    let folder = examples().join("blender");
    let committed = folder.join("gbuffer.exr");
    let raw = vkshade::ExrImage::read(&committed, &Default::default()).unwrap();
    let names: Vec<&str> = raw.channels.keys().map(String::as_str).collect();
    assert_eq!(
        names,
        blender_names("ViewLayer"),
        "Blender's passes only, no canonical channels to fall back on"
    );
    assert!(
        raw.sample_types
            .values()
            .all(|t| *t == vkshade::SampleType::F16)
    );

    let dir = tempfile::tempdir().unwrap();
    let source = folder.join("source.json");
    let o = vkshade(
        dir.path(),
        &[
            "gbuffer",
            source.to_str().unwrap(),
            "-o",
            "again.exr",
            "--layout",
            "blender",
            "--layer",
            "ViewLayer",
            "--half",
        ],
    );
    assert_eq!(code(&o), 0, "{:?}", text(&o));
    let again =
        vkshade::GBuffer::read_exr(&dir.path().join("again.exr"), Some("ViewLayer")).unwrap();
    let ours = vkshade::GBuffer::read_exr(&committed, Some("ViewLayer")).unwrap();
    assert!(ours == again, "examples/blender/gbuffer.exr is out of date");

    // The scene reads it through the layer name, with the source's camera.
    let scene = Scene::load(&folder.join("scene.json")).unwrap();
    let source = Scene::load(&source).unwrap();
    assert_eq!(scene.camera, source.camera);
    assert!(matches!(
        &scene.gbuffer,
        GBufferSource::Exr { layer: Some(l), .. } if l == "ViewLayer"
    ));
}
