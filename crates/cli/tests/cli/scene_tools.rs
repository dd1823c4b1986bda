//! `scene expand` and `gbuffer`: files that reproduce a render bit for bit, Blender layouts.

use super::{SCENE, code, run, text, vkshade, write_scene};

#[test]
fn expand_and_gbuffer_reproduce_the_render_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_scene(d, "scene.json", SCENE);
    assert_eq!(code(&run(d, "scene expand scene.json -o expanded.json")), 0);
    assert_eq!(code(&run(d, "gbuffer scene.json -o g.exr")), 0);
    let expanded: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("expanded.json")).unwrap()).unwrap();
    assert_eq!(expanded["lights"].as_array().unwrap().len(), 203);
    assert!(expanded.get("light_sets").is_none());
    let mut e = expanded.clone();
    e["gbuffer"] = serde_json::json!({"exr": "g.exr"});
    write_scene(d, "explicit.json", &serde_json::to_string(&e).unwrap());
    for backend in ["gpu", "cpu"] {
        assert_eq!(
            code(&vkshade(
                d,
                &["render", "scene.json", "-o", "a.exr", "--backend", backend]
            )),
            0
        );
        assert_eq!(
            code(&vkshade(
                d,
                &[
                    "render",
                    "explicit.json",
                    "-o",
                    "b.exr",
                    "--backend",
                    backend
                ]
            )),
            0
        );
        let (a, b) = (
            vkshade::ExrImage::read(&d.join("a.exr"), &Default::default()).unwrap(),
            vkshade::ExrImage::read(&d.join("b.exr"), &Default::default()).unwrap(),
        );
        assert_eq!(a.rgba().unwrap(), b.rgba().unwrap(), "{backend}");
    }
}

#[test]
fn blender_gbuffers_written_and_read_from_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_scene(d, "scene.json", SCENE);
    let ok = |args: &[&str]| {
        let o = vkshade(d, args);
        assert_eq!(code(&o), 0, "{args:?}: {:?}", text(&o));
    };
    ok(&["gbuffer", "scene.json", "-o", "canonical.exr"]);
    ok(&[
        "gbuffer",
        "scene.json",
        "-o",
        "blender.exr",
        "--layout",
        "blender",
        "--layer",
        "View Layer",
    ]);
    ok(&[
        "gbuffer",
        "scene.json",
        "-o",
        "blender-half.exr",
        "--layout",
        "blender",
        "--half",
    ]);
    let names = |f: &str| {
        let img = vkshade::ExrImage::read(&d.join(f), &Default::default()).unwrap();
        img.channels.keys().cloned().collect::<Vec<_>>().join(" ")
    };
    assert!(names("blender.exr").contains("View Layer.IndexMA.X"));
    assert!(
        names("blender-half.exr").contains("ViewLayer.Position.Z"),
        "Blender's default layer name"
    );

    let with_gbuffer = |name: &str, gbuffer: &str| {
        let scene = SCENE.replace(
            r#"{ "procedural": { "preset": "demo", "width": 120, "height": 80 } }"#,
            gbuffer,
        );
        assert_ne!(scene, SCENE);
        write_scene(d, name, &scene);
    };
    with_gbuffer("canonical.json", r#"{ "exr": "canonical.exr" }"#);
    with_gbuffer(
        "blender.json",
        r#"{ "exr": "blender.exr", "layer": "View Layer" }"#,
    );
    with_gbuffer("half.json", r#"{ "exr": "blender-half.exr" }"#);
    with_gbuffer(
        "wrong.json",
        r#"{ "exr": "blender.exr", "layer": "Other" }"#,
    );
    for backend in ["gpu", "cpu"] {
        ok(&[
            "render",
            "canonical.json",
            "-o",
            "a.exr",
            "--backend",
            backend,
        ]);
        ok(&[
            "render",
            "blender.json",
            "-o",
            "b.exr",
            "--backend",
            backend,
        ]);
        let (a, b) = (
            vkshade::ExrImage::read(&d.join("a.exr"), &Default::default()).unwrap(),
            vkshade::ExrImage::read(&d.join("b.exr"), &Default::default()).unwrap(),
        );
        assert_eq!(a.rgba().unwrap(), b.rgba().unwrap(), "{backend}");
    }
    // HALF positions shade a little differently, within the tolerance of
    // a comparison made for it.
    ok(&["render", "half.json", "-o", "h.exr", "--backend", "cpu"]);
    ok(&[
        "compare",
        "h.exr",
        "a.exr",
        "--rtol",
        "0.05",
        "--fail-percent",
        "1",
    ]);

    let o = run(d, "render wrong.json -o w.exr");
    let (_, err) = text(&o);
    assert_eq!(code(&o), 1, "{err}");
    assert!(
        err.contains("blender.exr") && err.contains("Other.Position"),
        "{err}"
    );
    assert!(
        err.contains("\"View Layer\"") && err.contains("View Layer.Normal.X"),
        "the layers and channels it has: {err}"
    );
    assert!(!d.join("w.exr").exists());

    let o = run(d, "gbuffer scene.json -o x.exr --layer L");
    assert_eq!(code(&o), 64, "--layer without --layout blender");
    assert!(!d.join("x.exr").exists());
}

/// An expanded scene names its G-buffer file from where it is written, so
/// that it still finds it in another folder (and a moved pair of folders).
#[test]
fn an_expanded_scene_finds_its_gbuffer_from_another_folder() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir_all(d.join("scenes/shot")).unwrap();
    std::fs::create_dir_all(d.join("plates")).unwrap();
    write_scene(&d.join("plates"), "source.json", SCENE);
    assert_eq!(
        code(&run(d, "gbuffer plates/source.json -o plates/g.exr")),
        0
    );
    let mut source: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("plates/source.json")).unwrap())
            .unwrap();
    source["gbuffer"] = serde_json::json!({"exr": "g.exr"});
    write_scene(
        &d.join("plates"),
        "scene.json",
        &serde_json::to_string(&source).unwrap(),
    );

    let o = run(
        d,
        "scene expand plates/scene.json -o scenes/shot/expanded.json",
    );
    assert_eq!(code(&o), 0, "{:?}", text(&o));
    let expanded: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(d.join("scenes/shot/expanded.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(expanded["gbuffer"]["exr"], "../../plates/g.exr");
    let o = run(
        &d.join("scenes"),
        "render shot/expanded.json -o a.exr --backend cpu",
    );
    assert_eq!(code(&o), 0, "{:?}", text(&o));
    let o = run(d, "render plates/scene.json -o b.exr --backend cpu");
    assert_eq!(code(&o), 0, "{:?}", text(&o));
    let a = vkshade::Rendered::read_exr(&d.join("scenes/a.exr")).unwrap();
    let b = vkshade::Rendered::read_exr(&d.join("b.exr")).unwrap();
    assert!(
        a.rgba == b.rgba,
        "the expanded scene renders the same frame"
    );
}
