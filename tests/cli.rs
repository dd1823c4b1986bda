//! The `vkshade` binary: commands, outputs and exit codes (CLI.md), run as
//! a user would, with validation on.

mod common;

use std::path::{Path, PathBuf};

use common::{code, text, vkshade};
use vkshade::image::{self, HeaderInfo, Rendered};

const SCENE: &str = r#"{
  "camera": { "position": [0, 2.6, 7.8] },
  "ambient": [0.02, 0.02, 0.02],
  "background": [0.1, 0.1, 0.1],
  "materials": [ { "diffuse": [0.8, 0.2, 0.2], "exponent": 64, "ks": 0.5 }, { "exponent": 500 } ],
  "lights": [
    { "type": "point", "position": [1, 3, 2], "color": [4, 4, 4], "falloff": "inverse_square" },
    { "type": "parallel", "direction": [-0.3, -1, -0.2], "luminance": 0.6, "chroma": [0.4, 0.35, 0.25] },
    { "type": "spot", "position": [0, 4, 0], "direction": [0, -1, 0], "cone_angle": 40, "exponent": 8,
      "color": [10, 9, 8], "range": 12, "falloff": "inverse_square", "intensity": 2 }
  ],
  "light_sets": [ { "kind": "point", "count": 200, "seed": 7, "bounds": { "min": [-5, 0.2, -5], "max": [5, 2, 5] },
                    "range": [0.5, 1.5], "luminance": [0.2, 0.6] } ],
  "gbuffer": { "procedural": { "preset": "demo", "width": 120, "height": 80 } }
}"#;

fn write_scene(dir: &Path, name: &str, json: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, json).unwrap();
    path
}

#[test]
fn render_on_gpu_and_cpu_and_compare_them() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_scene(d, "scene.json", SCENE);
    let o = vkshade(
        d,
        &[
            "render",
            "scene.json",
            "-o",
            "gpu.exr",
            "--preview",
            "gpu.png",
            "--exposure",
            "-1",
            "--tonemap",
            "reinhard",
        ],
    );
    assert_eq!(code(&o), 0, "{:?}", text(&o));
    let (out, _) = text(&o);
    assert!(out.contains("lights: 203"), "{out}");
    assert!(
        out.contains("device: llvmpipe") || std::env::var("VKSHADE_DEVICE").is_ok(),
        "{out}"
    );
    let o = vkshade(
        d,
        &[
            "render",
            "scene.json",
            "-o",
            "cpu.exr",
            "--backend",
            "cpu",
            "--json",
        ],
    );
    assert_eq!(code(&o), 0, "{:?}", text(&o));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).expect("--json prints JSON");
    assert_eq!(summary["lights"], 203);
    assert_eq!(summary["width"], 120);
    assert_eq!(summary["backend"], "cpu");
    assert!(summary["wall_time_ms"].as_f64().unwrap() > 0.0);

    let o = vkshade(d, &["compare", "gpu.exr", "cpu.exr"]);
    assert_eq!(code(&o), 0, "GPU and oracle must match: {:?}", text(&o));
    let (out, _) = text(&o);
    for word in [
        "mean abs error",
        "rms error",
        "max abs error",
        "failing pixels",
        "psnr",
    ] {
        assert!(out.contains(word), "{word} missing from {out}");
    }
    let header = image::read_exr(&d.join("gpu.exr")).unwrap();
    assert!(header.attributes["vkshadeDevice"].len() > 3);
    assert!(header.attributes["vkshadeScene"].ends_with("scene.json"));
    assert_eq!(
        header.max_exponent(),
        Some(500.0),
        "n_max of the scene: material exponent 500"
    );
    let png = ::image::open(d.join("gpu.png"))
        .expect("a readable PNG")
        .to_rgb8();
    assert_eq!(png.dimensions(), (120, 80));
    assert!(
        png.pixels().any(|p| p.0.iter().any(|&c| c > 30)),
        "the preview is not black"
    );
}

#[test]
fn half_output_from_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    write_scene(dir.path(), "scene.json", SCENE);
    let o = vkshade(
        dir.path(),
        &[
            "render",
            "scene.json",
            "-o",
            "half.exr",
            "--half",
            "--backend",
            "cpu",
        ],
    );
    assert_eq!(code(&o), 0, "{:?}", text(&o));
    let back = image::read_exr(&dir.path().join("half.exr")).unwrap();
    assert_eq!(back.sample_types["R"], exr::prelude::SampleType::F16);
}

fn save(dir: &Path, name: &str, img: &Rendered) {
    let info = HeaderInfo {
        device: "test".into(),
        scene: "test".into(),
        max_exponent: 0.0,
    };
    image::write_exr(img, &info, false, &dir.join(name)).unwrap();
}

fn flat(w: u32, h: u32, v: f32) -> Rendered {
    Rendered {
        width: w,
        height: h,
        rgba: vec![[v, v * 0.5, v * 0.25, 1.0]; (w * h) as usize],
        aovs: None,
    }
}

#[test]
fn compare_exit_codes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    save(d, "a.exr", &flat(20, 10, 1.0));
    save(d, "same.exr", &flat(20, 10, 1.0));
    save(d, "close.exr", &flat(20, 10, 1.0 + 5e-5));
    save(d, "far.exr", &flat(20, 10, 1.01));
    save(d, "small.exr", &flat(10, 10, 1.0));
    std::fs::write(d.join("text.exr"), "this is not an EXR file").unwrap();

    assert_eq!(code(&vkshade(d, &["compare", "a.exr", "same.exr"])), 0);
    assert_eq!(
        code(&vkshade(d, &["compare", "close.exr", "a.exr"])),
        0,
        "within rtol 1e-4"
    );
    let o = vkshade(d, &["compare", "far.exr", "a.exr"]);
    assert_eq!(code(&o), 2, "{:?}", text(&o));
    assert!(text(&o).0.contains("failing pixels: 200"), "{:?}", text(&o));
    assert_eq!(
        code(&vkshade(
            d,
            &["compare", "far.exr", "a.exr", "--rtol", "0.02"]
        )),
        0,
        "--rtol overrides"
    );
    assert_eq!(
        code(&vkshade(
            d,
            &["compare", "far.exr", "a.exr", "--fail-percent", "100"]
        )),
        0,
        "--fail-percent overrides"
    );
    assert_eq!(
        code(&vkshade(d, &["compare", "small.exr", "a.exr"])),
        3,
        "different sizes"
    );
    let o = vkshade(d, &["compare", "text.exr", "a.exr"]);
    assert_eq!(code(&o), 1, "not an EXR");
    assert!(text(&o).1.contains("text.exr"), "{:?}", text(&o));
    assert_eq!(code(&vkshade(d, &["compare", "missing.exr", "a.exr"])), 1);

    let o = vkshade(
        d,
        &[
            "compare", "far.exr", "a.exr", "--json", "--diff", "diff.exr",
        ],
    );
    assert_eq!(code(&o), 2);
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(report["failing_pixels"], 200);
    assert_eq!(report["matches"], false);
    let diff = image::read_exr(&d.join("diff.exr")).unwrap();
    assert!((diff.channels["R"][0] - 0.01).abs() < 1e-6);
}

/// Each of SCENE.md's errors: exit 1, a message naming the JSON path, and
/// no output file.
#[test]
fn bad_scenes_name_the_json_path_and_leave_no_output() {
    let base: serde_json::Value = serde_json::from_str(SCENE).unwrap();
    type Edit = Box<dyn Fn(&mut serde_json::Value)>;
    let cases: Vec<(&str, Edit, &str)> = vec![
        (
            "negative colour",
            Box::new(|s| s["lights"][0]["color"][1] = (-1.0).into()),
            "lights[0].color[1]",
        ),
        (
            "negative ambient",
            Box::new(|s| s["ambient"][2] = (-0.5).into()),
            "ambient[2]",
        ),
        (
            "zero direction",
            Box::new(|s| s["lights"][1]["direction"] = serde_json::json!([0, 0, 0])),
            "lights[1].direction",
        ),
        (
            "cone angle 0",
            Box::new(|s| s["lights"][2]["cone_angle"] = 0.into()),
            "lights[2].cone_angle",
        ),
        (
            "cone angle 181",
            Box::new(|s| s["lights"][2]["cone_angle"] = 181.into()),
            "lights[2].cone_angle",
        ),
        (
            "range 0",
            Box::new(|s| s["lights"][2]["range"] = 0.into()),
            "lights[2].range",
        ),
        (
            "range -1",
            Box::new(|s| s["lights"][0]["range"] = (-1.0).into()),
            "lights[0].range",
        ),
        (
            "camera with both",
            Box::new(|s| s["camera"]["direction"] = serde_json::json!([0, 0, -1])),
            "camera",
        ),
        (
            "camera with neither",
            Box::new(|s| s["camera"] = serde_json::json!({})),
            "camera",
        ),
        (
            "unknown field",
            Box::new(|s| s["lights"][0]["colour"] = serde_json::json!([1, 1, 1])),
            "lights[0]",
        ),
        (
            "unknown top-level field",
            Box::new(|s| s["lightz"] = serde_json::json!([])),
            "lightz",
        ),
        (
            "no materials",
            Box::new(|s| s["materials"] = serde_json::json!([])),
            "materials",
        ),
        (
            "negative exponent",
            Box::new(|s| s["materials"][1]["exponent"] = (-2).into()),
            "materials[1].exponent",
        ),
        (
            "wrong type",
            Box::new(|s| s["lights"][0]["position"] = "up".into()),
            "lights[0].position",
        ),
        (
            "bad light type",
            Box::new(|s| s["lights"][0]["type"] = "area".into()),
            "lights[0].type",
        ),
        (
            "light set bad range",
            Box::new(|s| s["light_sets"][0]["range"] = serde_json::json!([0, 1])),
            "light_sets[0].range",
        ),
        (
            "cone on a point light",
            Box::new(|s| s["lights"][0]["cone_angle"] = 30.into()),
            "lights[0].cone_angle",
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (what, edit, place) in &cases {
        let mut s = base.clone();
        edit(&mut s);
        write_scene(d, "bad.json", &serde_json::to_string_pretty(&s).unwrap());
        let o = vkshade(
            d,
            &[
                "render",
                "bad.json",
                "-o",
                "out.exr",
                "--preview",
                "out.png",
            ],
        );
        let (_, err) = text(&o);
        assert_eq!(code(&o), 1, "{what}: {err}");
        assert!(
            err.contains("bad.json"),
            "{what}: the message names the file: {err}"
        );
        assert!(
            err.contains(place),
            "{what}: the message names {place}: {err}"
        );
        assert!(!err.contains("panicked"), "{what}: {err}");
        assert!(
            !d.join("out.exr").exists() && !d.join("out.png").exists(),
            "{what}: an output was left"
        );
    }
}

#[test]
fn non_finite_numbers_and_syntax_errors_give_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_scene(
        d,
        "huge.json",
        &SCENE.replace("\"color\": [4, 4, 4]", "\"color\": [4, 1e999, 4]"),
    );
    let o = vkshade(d, &["render", "huge.json", "-o", "out.exr"]);
    assert_eq!(code(&o), 1);
    assert!(text(&o).1.contains("lights[0].color"), "{:?}", text(&o));
    write_scene(
        d,
        "broken.json",
        "{\n  \"camera\": { \"position\": [0, 1, 2] \n",
    );
    let o = vkshade(d, &["render", "broken.json", "-o", "out.exr"]);
    assert_eq!(code(&o), 1);
    assert!(text(&o).1.contains("line 3 column"), "{:?}", text(&o));
    assert!(!d.join("out.exr").exists());
}

#[test]
fn a_material_id_without_a_material_names_the_pixel() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut g = vkshade::gbuffer::GBuffer::empty(8, 4);
    for i in 0..g.pixel_count() {
        g.normal[i] = [0.0, 0.0, 1.0];
        g.material[i] = if i == 13 { 7 } else { 0 };
    }
    vkshade::gbuffer::write_exr(&g, &d.join("gbuffer.exr")).unwrap();
    let scene = SCENE.replace(
        r#""procedural": { "preset": "demo", "width": 120, "height": 80 }"#,
        r#""exr": "gbuffer.exr""#,
    );
    write_scene(d, "scene.json", &scene);
    let o = vkshade(d, &["render", "scene.json", "-o", "out.exr"]);
    let (_, err) = text(&o);
    assert_eq!(code(&o), 1, "{err}");
    assert!(
        err.contains("pixel (5, 1)") && err.contains("material ID 7"),
        "{err}"
    );
    assert!(!d.join("out.exr").exists());
}

#[test]
fn an_unwritable_output_fails_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    write_scene(dir.path(), "scene.json", SCENE);
    let o = vkshade(
        dir.path(),
        &[
            "render",
            "scene.json",
            "-o",
            "no/such/folder/out.exr",
            "--backend",
            "cpu",
        ],
    );
    assert_eq!(code(&o), 1, "{:?}", text(&o));
    assert!(text(&o).1.contains("no/such/folder/out.exr"));
    // The EXR is written, then the preview fails: the EXR is removed again.
    let o = vkshade(
        dir.path(),
        &[
            "render",
            "scene.json",
            "-o",
            "out.exr",
            "--preview",
            "missing/p.png",
            "--backend",
            "cpu",
        ],
    );
    assert_eq!(code(&o), 1);
    assert!(!dir.path().join("out.exr").exists());
}

#[test]
fn usage_errors_exit_64() {
    let dir = tempfile::tempdir().unwrap();
    assert_eq!(code(&vkshade(dir.path(), &["render"])), 64);
    assert_eq!(
        code(&vkshade(
            dir.path(),
            &["render", "x.json", "-o", "y.exr", "--no-such-flag"]
        )),
        64
    );
    assert_eq!(code(&vkshade(dir.path(), &["frobnicate"])), 64);
    assert_eq!(code(&vkshade(dir.path(), &["--help"])), 0);
}

#[test]
fn no_arguments_renders_the_demo() {
    let dir = tempfile::tempdir().unwrap();
    let o = vkshade(dir.path(), &[]);
    let (out, err) = text(&o);
    assert_eq!(code(&o), 0, "{out}\n{err}");
    assert!(
        out.contains("vkshade-demo.exr") && out.contains("vkshade-demo.png"),
        "{out}"
    );
    assert!(
        out.contains("device: ") && out.contains("lights: 372") && out.contains("time: "),
        "{out}"
    );
    let img = image::read_exr(&dir.path().join("vkshade-demo.exr")).unwrap();
    assert_eq!((img.width, img.height), (1280, 720));
    assert!(dir.path().join("vkshade-demo.png").exists());
}

#[test]
fn devices_lists_the_default_device() {
    let dir = tempfile::tempdir().unwrap();
    let o = vkshade(dir.path(), &["devices"]);
    assert_eq!(code(&o), 0);
    let (out, _) = text(&o);
    assert!(
        out.contains("(default)") && out.contains("max storage buffer range"),
        "{out}"
    );
    let o = vkshade(dir.path(), &["devices", "--json"]);
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(!doc["devices"].as_array().unwrap().is_empty());
    assert!(doc["devices"][0]["subgroup_size"].as_u64().unwrap() > 0);
    let o = vkshade(
        dir.path(),
        &["render", "x.json", "-o", "y.exr", "--device", "no-such-gpu"],
    );
    assert_eq!(
        code(&o),
        1,
        "a missing scene is reported before the device is opened"
    );
}

#[test]
fn a_device_that_does_not_exist_exits_4() {
    let dir = tempfile::tempdir().unwrap();
    write_scene(dir.path(), "scene.json", SCENE);
    let o = vkshade(
        dir.path(),
        &[
            "render",
            "scene.json",
            "-o",
            "out.exr",
            "--device",
            "no-such-gpu",
        ],
    );
    assert_eq!(code(&o), 4, "{:?}", text(&o));
    assert!(text(&o).1.contains("no-such-gpu"));
    assert!(!dir.path().join("out.exr").exists());
}

#[test]
fn expand_and_gbuffer_reproduce_the_render_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_scene(d, "scene.json", SCENE);
    assert_eq!(
        code(&vkshade(
            d,
            &["scene", "expand", "scene.json", "-o", "expanded.json"]
        )),
        0
    );
    assert_eq!(
        code(&vkshade(d, &["gbuffer", "scene.json", "-o", "g.exr"])),
        0
    );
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
            image::read_exr(&d.join("a.exr")).unwrap(),
            image::read_exr(&d.join("b.exr")).unwrap(),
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
        let img = image::read_exr(&d.join(f)).unwrap();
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
            image::read_exr(&d.join("a.exr")).unwrap(),
            image::read_exr(&d.join("b.exr")).unwrap(),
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

    let o = vkshade(d, &["render", "wrong.json", "-o", "w.exr"]);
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

    let o = vkshade(d, &["gbuffer", "scene.json", "-o", "x.exr", "--layer", "L"]);
    assert_eq!(code(&o), 64, "--layer without --layout blender");
    assert!(!d.join("x.exr").exists());
}

#[test]
fn preview_aov_lightcount_draws_counts_with_a_colour_scale() {
    use vkshade::image::heatmap::{EMPTY, strip_height, turbo};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_scene(d, "scene.json", SCENE);
    let args = |out: &str, png: &str, aovs: bool| {
        let mut a = vec![
            "render",
            "scene.json",
            "-o",
            out,
            "--preview",
            png,
            "--preview-aov",
            "lightcount",
        ];
        if aovs {
            a.push("--aovs");
        }
        a.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let run = |a: Vec<String>| {
        let refs: Vec<&str> = a.iter().map(String::as_str).collect();
        let o = vkshade(d, &refs);
        assert_eq!(code(&o), 0, "{:?}", text(&o));
    };
    run(args("with.exr", "with.png", true));
    run(args("without.exr", "without.png", false));

    let exr = image::read_exr(&d.join("with.exr")).unwrap();
    let counts = &exr.channels["lightcount.Y"];
    let alpha = &exr.channels["A"];
    let max = counts
        .iter()
        .zip(alpha)
        .filter(|(_, a)| **a > 0.0)
        .map(|(c, _)| *c)
        .fold(0.0, f32::max);
    assert!(max >= 5.0, "pixels see several lights: {max}");
    let png = ::image::open(d.join("with.png")).unwrap().to_rgb8();
    assert!(png.width() >= 120);
    assert_eq!(
        png.height(),
        80 + strip_height(1),
        "the image, then the legend"
    );
    let mut colours = std::collections::BTreeSet::new();
    for y in 0..80 {
        for x in 0..120 {
            let i = (y * 120 + x) as usize;
            let want = if alpha[i] > 0.0 {
                turbo(counts[i] / max)
            } else {
                EMPTY
            };
            assert_eq!(png.get_pixel(x, y).0, want, "pixel ({x}, {y})");
            colours.insert(want);
        }
    }
    assert!(colours.len() > 5, "the map shows different counts");
    // The legend holds the colour bar from turbo(0) to turbo(1) and text.
    let legend: Vec<[u8; 3]> = (80..png.height())
        .flat_map(|y| (0..png.width()).map(move |x| (x, y)))
        .map(|(x, y)| png.get_pixel(x, y).0)
        .collect();
    assert!(legend.contains(&turbo(0.0)) && legend.contains(&turbo(1.0)));
    assert!(
        legend
            .iter()
            .filter(|p| p[0] > 200 && p[0] == p[1] && p[1] == p[2])
            .count()
            > 100
    );

    // Without --aovs the counts are still computed for the map, but the
    // EXR does not get the AOV channels.
    let without = image::read_exr(&d.join("without.exr")).unwrap();
    assert!(!without.channels.contains_key("lightcount.Y"));
    assert_eq!(
        std::fs::read(d.join("without.png")).unwrap(),
        std::fs::read(d.join("with.png")).unwrap()
    );
    let o = vkshade(
        d,
        &[
            "render",
            "scene.json",
            "-o",
            "x.exr",
            "--preview-aov",
            "lightcount",
        ],
    );
    assert_eq!(code(&o), 64, "--preview-aov needs --preview");
}

/// A 4 × 2 image with the given pixels changed.
fn image_with(changes: &[(usize, [f32; 4])]) -> Rendered {
    let mut img = flat(4, 2, 1.0);
    for &(i, p) in changes {
        img.rgba[i] = p;
    }
    img
}

#[test]
fn compare_counts_nan_and_infinity_in_each_image_and_never_matches_them() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let nan = [f32::NAN, 0.5, 0.25, 1.0];
    let inf = [1.0, f32::INFINITY, 0.25, 1.0];
    let neg_inf = [1.0, 0.5, f32::NEG_INFINITY, 1.0];
    save(d, "clean.exr", &image_with(&[]));
    save(d, "a.exr", &image_with(&[(1, nan), (2, inf), (6, neg_inf)]));
    save(d, "b.exr", &image_with(&[(1, nan)]));

    let json = |a: &str, b: &str| {
        let o = vkshade(d, &["compare", a, b, "--json"]);
        let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        (code(&o), report)
    };
    let (c, r) = json("a.exr", "b.exr");
    assert_eq!(c, 2);
    assert_eq!(
        (
            r["nonfinite_test"].as_u64(),
            r["nonfinite_reference"].as_u64()
        ),
        (Some(3), Some(1))
    );
    assert_eq!(
        r["failing_pixels"], 3,
        "every pixel non-finite in either fails"
    );
    assert_eq!(r["matches"], false);
    // NaN against NaN, at the same pixel, is a failure, not a match.
    let (c, r) = json("b.exr", "b.exr");
    assert_eq!(c, 2);
    assert_eq!(r["failing_pixels"], 1);
    assert_eq!(
        (
            r["nonfinite_test"].as_u64(),
            r["nonfinite_reference"].as_u64()
        ),
        (Some(1), Some(1))
    );
    let (c, r) = json("clean.exr", "b.exr");
    assert_eq!(c, 2, "a non-finite reference fails too");
    assert_eq!(
        (
            r["nonfinite_test"].as_u64(),
            r["nonfinite_reference"].as_u64()
        ),
        (Some(0), Some(1))
    );
    assert!(
        r["mean_abs_error"].as_f64().unwrap().is_finite(),
        "statistics skip non-finite pixels"
    );

    let o = vkshade(d, &["compare", "a.exr", "b.exr", "--diff-png", "diff.png"]);
    assert_eq!(code(&o), 2);
    assert!(
        text(&o).0.contains("non-finite pixels: 3 in a, 1 in b"),
        "{:?}",
        text(&o)
    );
    let png = ::image::open(d.join("diff.png")).unwrap().to_rgb8();
    use vkshade::image::heatmap::{NON_FINITE, turbo};
    for i in [1, 2, 6] {
        assert_eq!(png.get_pixel(i % 4, i / 4).0, NON_FINITE, "pixel {i}");
    }
    assert_eq!(png.get_pixel(0, 0).0, turbo(0.0), "no error");
}

#[test]
fn compare_diff_png_shows_the_error_on_a_log_scale() {
    use vkshade::image::heatmap::{EMPTY, strip_height, turbo};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let reference = image_with(&[(7, [0.0, 0.0, 0.0, 0.0])]);
    let mut test = reference.clone();
    // Errors of 1e-3 and 1e-1 (in G), none elsewhere; pixel 7 empty in both.
    test.rgba[2][1] += 1e-3;
    test.rgba[5][1] += 0.1;
    save(d, "ref.exr", &reference);
    save(d, "test.exr", &test);
    let o = vkshade(
        d,
        &[
            "compare",
            "test.exr",
            "ref.exr",
            "--diff-png",
            "d.png",
            "--diff",
            "d.exr",
        ],
    );
    assert_eq!(code(&o), 2, "{:?}", text(&o));
    let png = ::image::open(d.join("d.png")).unwrap().to_rgb8();
    assert_eq!(png.height(), 2 + strip_height(1));
    // The largest error, 0.1 (a little more in f32), puts the top of the
    // scale at 1e0 and the bottom at 1e-6.
    let at = |e: f64| turbo(((e.log10() + 6.0) / 6.0) as f32);
    let err = |i: usize| (test.rgba[i][1] as f64 - reference.rgba[i][1] as f64).abs();
    assert_eq!(png.get_pixel(2, 0).0, at(err(2)));
    assert_eq!(png.get_pixel(1, 1).0, at(err(5)));
    assert_eq!(png.get_pixel(0, 0).0, turbo(0.0));
    assert_eq!(png.get_pixel(3, 1).0, EMPTY);
    assert!(at(err(2)) != at(err(5)));
    let diff = image::read_exr(&d.join("d.exr")).unwrap();
    assert_eq!(diff.channels["G"][5], err(5) as f32);

    // A failed write of the PNG leaves neither output.
    let o = vkshade(
        d,
        &[
            "compare",
            "test.exr",
            "ref.exr",
            "--diff",
            "e.exr",
            "--diff-png",
            "no/such/e.png",
        ],
    );
    assert_eq!(code(&o), 1);
    assert!(!d.join("e.exr").exists());
}

#[test]
fn render_check_compares_like_compare_and_keeps_the_output() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_scene(d, "scene.json", SCENE);
    write_scene(
        d,
        "brighter.json",
        &SCENE.replace("\"color\": [4, 4, 4]", "\"color\": [4.4, 4, 4]"),
    );
    write_scene(
        d,
        "small.json",
        &SCENE.replace(
            "\"width\": 120, \"height\": 80",
            "\"width\": 60, \"height\": 40",
        ),
    );
    let o = vkshade(
        d,
        &["render", "scene.json", "-o", "ref.exr", "--backend", "cpu"],
    );
    assert_eq!(code(&o), 0);

    let o = vkshade(
        d,
        &[
            "render",
            "scene.json",
            "-o",
            "out.exr",
            "--check",
            "ref.exr",
        ],
    );
    let (out, err) = text(&o);
    assert_eq!(code(&o), 0, "the GPU matches the oracle: {err}");
    assert!(out.contains("wrote out.exr"), "{out}");
    assert!(
        err.contains("check against ref.exr") && err.contains("result: match"),
        "{err}"
    );
    // The same numbers as `compare OUT REF`.
    let o = vkshade(d, &["compare", "out.exr", "ref.exr"]);
    assert_eq!(code(&o), 0);
    let (compared, _) = text(&o);
    assert!(err.contains(&compared), "{err}\n---\n{compared}");

    let o = vkshade(
        d,
        &[
            "render",
            "brighter.json",
            "-o",
            "b.exr",
            "--check",
            "ref.exr",
            "--json",
        ],
    );
    let (_, err) = text(&o);
    assert_eq!(code(&o), 2, "{err}");
    assert!(
        err.contains("failing pixels: ") && err.contains("result: DIFFERENT"),
        "{err}"
    );
    assert!(
        d.join("b.exr").exists(),
        "kept on a mismatch, for a CI artifact"
    );
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["check"]["result"], "different");
    assert!(
        summary["check"]["report"]["failing_pixels"]
            .as_u64()
            .unwrap()
            > 100
    );
    let o = vkshade(
        d,
        &[
            "render",
            "brighter.json",
            "-o",
            "b.exr",
            "--check",
            "ref.exr",
            "--fail-percent",
            "100",
        ],
    );
    assert_eq!(code(&o), 0, "compare's tolerance options apply");

    let o = vkshade(
        d,
        &["render", "small.json", "-o", "s.exr", "--check", "ref.exr"],
    );
    let (_, err) = text(&o);
    assert_eq!(code(&o), 3, "{err}");
    assert!(
        err.contains("sizes differ") && err.contains("60x40"),
        "{err}"
    );
    assert!(d.join("s.exr").exists());

    let o = vkshade(
        d,
        &[
            "render",
            "scene.json",
            "-o",
            "m.exr",
            "--check",
            "missing.exr",
        ],
    );
    assert_eq!(code(&o), 1);
    assert!(text(&o).1.contains("missing.exr"));
    assert!(
        !d.join("m.exr").exists(),
        "nothing is rendered without a reference"
    );
    let o = vkshade(d, &["render", "scene.json", "-o", "m.exr", "--rtol", "0.1"]);
    assert_eq!(code(&o), 64, "a tolerance without --check");
}

#[test]
fn bench_sweeps_and_reports_json_and_a_plot() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = vkshade(
        d,
        &[
            "bench",
            "--lights",
            "1,16",
            "--resolution",
            "64x36",
            "--runs",
            "1",
            "--warmup",
            "0",
            "--json",
            "b.json",
            "--plot",
            "b.png",
        ],
    );
    let (out, err) = text(&o);
    assert_eq!(code(&o), 0, "{out}\n{err}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("b.json")).unwrap()).unwrap();
    let cases = report["cases"].as_array().unwrap();
    // ranged culled, ranged unculled, unranged: for 1 and 16 lights.
    assert_eq!(cases.len(), 6, "{report:#}");
    for c in cases {
        assert!(c["device_ms"].as_f64().unwrap() > 0.0);
        assert!(c["cpu_ms"].as_f64().unwrap() > 0.0);
        let (done, effective) = (
            c["evaluations"].as_u64().unwrap(),
            c["effective_evaluations"].as_u64().unwrap(),
        );
        if c["culled"].as_bool().unwrap() {
            assert!(done <= effective);
        } else {
            assert_eq!(
                done, effective,
                "unculled shading evaluates every light at every covered pixel"
            );
        }
    }
    let png = ::image::open(d.join("b.png"))
        .expect("a readable plot")
        .to_rgb8();
    assert_eq!(png.dimensions(), (1100, 700));
}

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
