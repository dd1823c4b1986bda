//! docs/robustness.md's table of bad inputs, one test per row: each exits 1 with a
//! message that names the file and the place, and leaves no output file.
//! docs/scene-format.md's scene errors are rows too (`scene_files` below). No input,
//! however mangled, makes vkshade panic; and the library checks what a
//! program hands it directly.

mod common;

use std::os::unix::fs::FileTypeExt;
use std::path::Path;

use common::bad_files::{Lcg, SCENE, flat_gbuffer, larger_gbuffer, setup};
use common::{code, names, text, vkshade};
use exr::prelude::*;

/// Runs vkshade in `dir`; asserts exit 1, every `says` in the message, no
/// panic, and that the folder holds what it held before.
fn fails(dir: &Path, args: &[&str], says: &[&str]) -> String {
    let before = names(dir);
    let o = vkshade(dir, args);
    let (_, err) = text(&o);
    assert_eq!(code(&o), 1, "{args:?}: {err}");
    for s in says {
        assert!(err.contains(s), "{args:?}: the message says {s:?}: {err}");
    }
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    assert_eq!(names(dir), before, "{args:?}: a file was left behind");
    err
}

fn render_fails(dir: &Path, says: &[&str]) -> String {
    fails(
        dir,
        &[
            "render",
            "scene.json",
            "-o",
            "out.exr",
            "--preview",
            "out.png",
        ],
        says,
    )
}

/// Writes one part of FLOAT/UINT channels, `w`×`h`.
fn write_channels(path: &Path, (w, h): (usize, usize), channels: Vec<(&str, FlatSamples)>) {
    let list: Vec<AnyChannel<FlatSamples>> = channels
        .into_iter()
        .map(|(name, samples)| AnyChannel::new(name, samples))
        .collect();
    let layer = Layer::new(
        (w, h),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(list.into()),
    );
    Image::from_layer(layer).write().to_file(path).unwrap();
}

fn floats(n: usize, v: f32) -> FlatSamples {
    FlatSamples::F32(vec![v; n])
}

#[test]
fn a_missing_gbuffer_file_is_named() {
    let dir = setup(&flat_gbuffer());
    std::fs::remove_file(dir.path().join("g.exr")).unwrap();
    render_fails(dir.path(), &["g.exr", "No such file or directory"]);
}

#[test]
fn a_truncated_gbuffer_is_not_readable() {
    let dir = setup(&larger_gbuffer());
    let p = dir.path().join("g.exr");
    let bytes = std::fs::read(&p).unwrap();
    for (keep, place) in [
        (0, "header"),
        (4, "header"),
        (100, "header"),
        (bytes.len() / 2, "pixel data"),
        (bytes.len() - 1, "pixel data"),
    ] {
        std::fs::write(&p, &bytes[..keep]).unwrap();
        render_fails(
            dir.path(),
            &["g.exr", &format!("{place}: not a readable OpenEXR file")],
        );
    }
}

#[test]
fn a_corrupt_gbuffer_is_not_readable() {
    let dir = setup(&larger_gbuffer());
    let p = dir.path().join("g.exr");
    let mut bytes = std::fs::read(&p).unwrap();
    // The compressed pixel data is the second half of the file.
    let n = bytes.len();
    for b in &mut bytes[n / 2..] {
        *b = 0xa5;
    }
    std::fs::write(&p, &bytes).unwrap();
    render_fails(
        dir.path(),
        &["g.exr", "pixel data: not a readable OpenEXR file"],
    );
}

#[test]
fn a_file_that_is_not_an_exr_says_so() {
    let dir = setup(&flat_gbuffer());
    std::fs::write(dir.path().join("g.exr"), "P3\n1 1\n255\n0 0 0\n").unwrap();
    render_fails(
        dir.path(),
        &[
            "g.exr",
            "not a readable OpenEXR file",
            "file identifier missing",
        ],
    );
}

#[test]
fn a_missing_channel_lists_the_channels_the_file_has() {
    let dir = setup(&flat_gbuffer());
    let n = 16 * 8;
    let mut channels = vec![];
    for c in ["P.X", "P.Y", "P.Z", "N.X", "N.Y"] {
        channels.push((c, floats(n, 0.0)));
    }
    channels.push(("N.Z", floats(n, 1.0)));
    write_channels(&dir.path().join("g.exr"), (16, 8), channels);
    render_fails(
        dir.path(),
        &[
            "g.exr",
            "channels",
            "missing G-buffer channels",
            "the file has: N.X, N.Y, N.Z, P.X, P.Y, P.Z",
        ],
    );
}

#[test]
fn a_channel_of_the_wrong_type_is_named() {
    let dir = setup(&flat_gbuffer());
    let n = 16 * 8;
    write_channels(
        &dir.path().join("g.exr"),
        (16, 8),
        vec![
            ("P.X", FlatSamples::U32(vec![0; n])),
            ("P.Y", floats(n, 0.0)),
            ("P.Z", floats(n, 0.0)),
            ("N.X", floats(n, 0.0)),
            ("N.Y", floats(n, 0.0)),
            ("N.Z", floats(n, 1.0)),
            ("materialID", FlatSamples::U32(vec![0; n])),
        ],
    );
    render_fails(
        dir.path(),
        &[
            "g.exr",
            "channel P.X",
            "expected FLOAT or HALF samples, got UINT",
        ],
    );
}

#[test]
fn non_finite_positions_and_normals_name_the_first_pixel() {
    for (what, x, y, value) in [
        ("position", 3, 2, f32::NAN),
        ("position", 15, 7, f32::INFINITY),
        ("normal", 1, 0, f32::NEG_INFINITY),
        ("normal", 0, 5, f32::NAN),
    ] {
        let mut g = flat_gbuffer();
        let i = y * 16 + x;
        match what {
            "position" => g.position[i][1] = value,
            _ => g.normal[i][2] = value,
        }
        // A later bad pixel too: the first one is named.
        g.position[16 * 8 - 1][0] = if i == 16 * 8 - 1 { value } else { f32::NAN };
        let dir = setup(&g);
        render_fails(
            dir.path(),
            &[
                "g.exr",
                &format!("pixel ({x}, {y})"),
                &format!("{what} "),
                "is not finite",
            ],
        );
    }
}

#[test]
fn a_material_id_without_a_material_names_the_pixel_and_the_id() {
    let mut g = flat_gbuffer();
    g.material[2 * 16 + 9] = 2;
    let dir = setup(&g);
    render_fails(
        dir.path(),
        &[
            "g.exr",
            "pixel (9, 2)",
            "material ID 2 has no material (the scene has 2)",
        ],
    );
}

/// Rewrites the display and data windows in a file's header to claim
/// `side`×`side` pixels.
fn claim_size(path: &Path, side: i32) {
    let mut bytes = std::fs::read(path).unwrap();
    for name in [&b"dataWindow\0box2i\0"[..], b"displayWindow\0box2i\0"] {
        let at = bytes
            .windows(name.len())
            .position(|w| w == name)
            .expect("the attribute")
            + name.len()
            + 4;
        bytes[at + 8..at + 12].copy_from_slice(&(side - 1).to_le_bytes());
        bytes[at + 12..at + 16].copy_from_slice(&(side - 1).to_le_bytes());
    }
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn a_header_claiming_an_enormous_size_is_refused_before_reading_pixels() {
    let dir = setup(&flat_gbuffer());
    claim_size(&dir.path().join("g.exr"), 100_000);
    render_fails(
        dir.path(),
        &[
            "g.exr",
            "part 0 header",
            "100000x100000 = 10000000000 pixels, more than the 268435456 allowed",
            "--max-pixels",
        ],
    );
    // compare reads images through the same check.
    fails(
        dir.path(),
        &["compare", "g.exr", "g.exr"],
        &["g.exr", "more than the 268435456 allowed"],
    );
}

#[test]
fn max_pixels_lowers_the_limit_for_every_exr_read() {
    let dir = setup(&flat_gbuffer());
    let d = dir.path();
    let o = vkshade(
        d,
        &[
            "render",
            "scene.json",
            "-o",
            "ok.exr",
            "--backend",
            "cpu",
            "--max-pixels",
            "128",
        ],
    );
    assert_eq!(code(&o), 0, "16x8 is within 128 pixels: {:?}", text(&o));
    std::fs::remove_file(d.join("ok.exr")).unwrap();
    fails(
        d,
        &[
            "render",
            "scene.json",
            "-o",
            "out.exr",
            "--max-pixels",
            "127",
        ],
        &["g.exr", "16x8 = 128 pixels, more than the 127 allowed"],
    );
    fails(
        d,
        &["--max-pixels", "100", "compare", "g.exr", "g.exr"],
        &["g.exr", "more than the 100 allowed"],
    );
}

#[test]
fn an_output_folder_that_does_not_exist_or_is_not_writable() {
    let dir = setup(&flat_gbuffer());
    let d = dir.path();
    let cpu = ["--backend", "cpu"];
    fn render<'a>(out: &'a str, cpu: [&'a str; 2]) -> Vec<&'a str> {
        let mut v = vec!["render", "scene.json", "-o"];
        v.push(out);
        v.extend(cpu);
        v
    }
    fails(
        d,
        &render("no/such/out.exr", cpu),
        &[
            "no/such/out.exr",
            "cannot create a file in the folder no/such",
            "No such file or directory",
        ],
    );
    // A file where a folder should be.
    fails(
        d,
        &render("scene.json/out.exr", cpu),
        &["scene.json/out.exr", "not a directory"],
    );
    // /proc takes no new files, not even from root.
    fails(
        d,
        &render("/proc/vkshade-out.exr", cpu),
        &[
            "/proc/vkshade-out.exr",
            "cannot create a file in the folder /proc",
        ],
    );
}

/// A full disk: `/dev/full` is a device, so it is written as a stream
/// rather than renamed onto, and every write fails.
#[test]
fn a_full_disk_fails_with_no_space_left_and_the_device_is_untouched() {
    let dir = setup(&flat_gbuffer());
    let d = dir.path();
    fails(
        d,
        &[
            "render",
            "scene.json",
            "-o",
            "/dev/full",
            "--backend",
            "cpu",
        ],
        &["/dev/full", "No space left on device"],
    );
    fails(
        d,
        &[
            "render",
            "scene.json",
            "-o",
            "out.exr",
            "--preview",
            "/dev/full",
            "--backend",
            "cpu",
        ],
        &["/dev/full", "No space left on device"],
    );
    for dev in ["/dev/full", "/dev/null"] {
        let meta = std::fs::symlink_metadata(dev).unwrap();
        assert!(meta.file_type().is_char_device(), "{dev} is still a device");
    }
    // A device written successfully, then a later failure: the device is
    // not "removed" as a partial output.
    fails(
        d,
        &[
            "render",
            "scene.json",
            "-o",
            "/dev/null",
            "--preview",
            "no/such/p.png",
            "--backend",
            "cpu",
        ],
        &["no/such/p.png"],
    );
    assert!(
        std::fs::symlink_metadata("/dev/null")
            .unwrap()
            .file_type()
            .is_char_device()
    );
}

#[test]
fn lights_that_would_not_fit_the_device_give_the_memory_and_the_limit() {
    let dir = setup(&flat_gbuffer());
    let d = dir.path();
    // 50 million spot lights in three sets: 150 million texels of light
    // buffer, past lavapipe's maxTexelBufferElements (2^27); checked
    // before they are generated.
    let set = r#"{ "kind": "spot", "count": 16666667, "seed": 1,
                   "bounds": { "min": [0, 1, 0], "max": [1, 2, 1] }, "luminance": [1, 1] }"#;
    let json = SCENE.replace(
        "\"light_sets\": [",
        &format!("\"light_sets\": [{set}, {set}, {set}, "),
    );
    std::fs::write(d.join("scene.json"), json).unwrap();
    let limit = vkshade::list_devices()
        .ok()
        .and_then(|d| d.into_iter().find(|d| d.usable))
        .map(|d| d.max_texel_buffer_elements);
    if limit.is_some_and(|l| l >= 150_000_000) {
        eprintln!("skipped: this device holds 150 million light texels");
        return;
    }
    let err = render_fails(
        d,
        &[
            "scene.json",
            "light_sets",
            "lights need",
            "maxTexelBufferElements of",
        ],
    );
    assert!(err.contains("at most"), "{err}");
}

/// A dispatch that runs past `--timeout` fails with a message saying so,
/// and with no validation error (nothing it uses is destroyed under it).
#[test]
fn a_dispatch_past_the_timeout_says_so() {
    if !common::slow_enough_for("a_dispatch_past_the_timeout_says_so") {
        return;
    }
    let dir = setup(&flat_gbuffer());
    let d = dir.path();
    heavy_scene(d, 2000);
    let err = fails(
        d,
        &[
            "render",
            "scene.json",
            "-o",
            "out.exr",
            "--no-culling",
            "--band-rows",
            "16",
            "--timeout",
            "0.001",
        ],
        &[
            "rendering scene.json",
            "did not finish the shading dispatch within 1 ms",
        ],
    );
    assert!(!err.contains("Validation Error"), "{err}");
}

/// The demo preset at 1280x720 lit by `count` generated point lights
/// (with `--no-culling`, every light on every pixel).
fn heavy_scene(d: &Path, count: u32) {
    let json = SCENE
        .replace("\"count\": 200", &format!("\"count\": {count}"))
        .replace(
            "\"exr\": \"g.exr\"",
            "\"procedural\": { \"preset\": \"demo\", \"width\": 1280, \"height\": 720 }",
        );
    std::fs::write(d.join("scene.json"), json).unwrap();
}

/// A scene whose one band takes about a minute on lavapipe: 1280x720
/// pixels x 20,000 lights, every light on every pixel.
fn minute_long_scene(d: &Path) {
    heavy_scene(d, 20000);
}

const MINUTE_LONG_FLAGS: [&str; 5] = ["--no-culling", "--band-rows", "720", "--timeout", "1"];

/// Runs vkshade in `dir` and waits for it, at most `limit`: long enough
/// for everything but the dispatch it must not wait for.
fn run_at_most(dir: &Path, args: &[&str], limit: std::time::Duration) -> std::process::Output {
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_vkshade"))
        .args(args)
        .current_dir(dir)
        .env("VKSHADE_VALIDATION", "1")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    common::wait_at_most(child, limit, "vkshade waited for the dispatch: not done")
}

/// A dispatch that would run for a minute, past a one-second `--timeout`,
/// is abandoned rather than waited for: the render fails with the
/// timeout's message within seconds, with no output and no validation
/// message (nothing the dispatch uses is destroyed under it).
#[test]
fn a_dispatch_past_the_timeout_is_abandoned_not_waited_for() {
    if !common::slow_enough_for("a_dispatch_past_the_timeout_is_abandoned_not_waited_for") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    minute_long_scene(d);
    let mut args = vec!["render", "scene.json", "-o", "out.exr"];
    args.extend(MINUTE_LONG_FLAGS);
    let o = run_at_most(d, &args, std::time::Duration::from_secs(20));
    let (_, err) = text(&o);
    assert_eq!(code(&o), 1, "{err}");
    assert!(
        err.contains("did not finish the shading dispatch within 1000 ms (--timeout)")
            && err.contains("abandoned"),
        "{err}"
    );
    assert!(
        !err.contains("Validation Error") && !err.contains("panicked"),
        "{err}"
    );
    assert_eq!(names(d), ["scene.json"], "no output is left");
}

/// In a batch, the frame that ran past `--timeout` fails, and so does every
/// frame after it, as abandoned, without waiting for the device.
#[test]
fn a_batch_after_a_timeout_fails_the_frames_left() {
    if !common::slow_enough_for("a_batch_after_a_timeout_fails_the_frames_left") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    minute_long_scene(d);
    std::fs::write(
        d.join("frames.json"),
        r#"[{"scene": "scene.json", "output": "a.exr"},
            {"scene": "scene.json", "output": "b.exr"},
            {"scene": "scene.json", "output": "c.exr"}]"#,
    )
    .unwrap();
    let mut args = vec!["batch", "frames.json", "--json"];
    args.extend(MINUTE_LONG_FLAGS);
    let o = run_at_most(d, &args, std::time::Duration::from_secs(30));
    let (out, err) = text(&o);
    assert_eq!(code(&o), 1, "{err}");
    let lines: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let errors: Vec<&str> = lines
        .iter()
        .filter(|l| l["status"] == "failed")
        .map(|l| l["error"].as_str().unwrap())
        .collect();
    assert_eq!(errors.len(), 3, "{out}");
    assert!(errors[0].contains("within 1000 ms"), "{}", errors[0]);
    for e in &errors[1..] {
        assert!(e.contains("abandoned after an earlier dispatch"), "{e}");
    }
    assert_eq!(lines.last().unwrap()["summary"]["failed"], 3, "{out}");
    assert!(
        !err.contains("Validation Error") && !err.contains("panicked"),
        "{err}"
    );
    assert_eq!(names(d), ["frames.json", "scene.json"]);
}

/// The same, through the binary: every truncated file exits 1, every
/// mangled one 0 or 1, and none prints a panic.
#[test]
fn no_mangled_input_makes_the_binary_panic() {
    let dir = setup(&flat_gbuffer());
    let d = dir.path();
    let good = std::fs::read(d.join("g.exr")).unwrap();
    let mut rng = Lcg(11);
    let run = |expect_failure: bool, what: &str| {
        let o = vkshade(
            d,
            &["render", "scene.json", "-o", "out.exr", "--backend", "cpu"],
        );
        let (_, err) = text(&o);
        assert!(!err.contains("panicked"), "{what}: {err}");
        if expect_failure {
            assert_eq!(code(&o), 1, "{what}: {err}");
            assert!(!d.join("out.exr").exists(), "{what}");
        } else {
            assert!(matches!(code(&o), 0 | 1), "{what}: {err}");
        }
        let _ = std::fs::remove_file(d.join("out.exr"));
    };
    for n in (0..good.len()).step_by(good.len() / 12 + 1) {
        std::fs::write(d.join("g.exr"), &good[..n]).unwrap();
        run(true, &format!("G-buffer truncated to {n} bytes"));
    }
    for k in 0..12 {
        let mut b = good.clone();
        for _ in 0..4 {
            let i = rng.next() as usize % b.len();
            b[i] = rng.next() as u8;
        }
        std::fs::write(d.join("g.exr"), &b).unwrap();
        run(false, &format!("G-buffer mangled ({k})"));
    }
    std::fs::write(d.join("g.exr"), &good).unwrap();
    for n in (0..SCENE.len()).step_by(SCENE.len() / 10 + 1) {
        std::fs::write(d.join("scene.json"), &SCENE.as_bytes()[..n]).unwrap();
        run(true, &format!("scene truncated to {n} bytes"));
    }
    let bytes: Vec<u8> = (0..500).map(|_| rng.next() as u8).collect();
    std::fs::write(d.join("scene.json"), bytes).unwrap();
    run(true, "random bytes as a scene");
}

/// docs/scene-format.md's scene errors and unwritable outputs, through the command
/// line: exit 1, the JSON path (or line and column) named, no output left.
mod scene_files {
    use super::common::{SCENE, code, run, text, write_scene};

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
            let o = run(d, "render bad.json -o out.exr --preview out.png");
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
        let o = run(d, "render huge.json -o out.exr");
        assert_eq!(code(&o), 1);
        assert!(text(&o).1.contains("lights[0].color"), "{:?}", text(&o));
        write_scene(
            d,
            "broken.json",
            "{\n  \"camera\": { \"position\": [0, 1, 2] \n",
        );
        let o = run(d, "render broken.json -o out.exr");
        assert_eq!(code(&o), 1);
        assert!(text(&o).1.contains("line 3 column"), "{:?}", text(&o));
        assert!(!d.join("out.exr").exists());
    }

    #[test]
    fn a_material_id_without_a_material_names_the_pixel() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let mut g = vkshade::GBuffer::empty(8, 4).unwrap();
        for i in 0..g.pixel_count() {
            g.normal[i] = [0.0, 0.0, 1.0];
            g.material[i] = if i == 13 { 7 } else { 0 };
        }
        g.write_exr(&d.join("gbuffer.exr"), &Default::default())
            .unwrap();
        let scene = SCENE.replace(
            r#""procedural": { "preset": "demo", "width": 120, "height": 80 }"#,
            r#""exr": "gbuffer.exr""#,
        );
        write_scene(d, "scene.json", &scene);
        let o = run(d, "render scene.json -o out.exr");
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
        let o = run(
            dir.path(),
            "render scene.json -o no/such/folder/out.exr --backend cpu",
        );
        assert_eq!(code(&o), 1, "{:?}", text(&o));
        assert!(text(&o).1.contains("no/such/folder/out.exr"));
        // The EXR is written, then the preview fails: the EXR is removed again.
        let o = run(
            dir.path(),
            "render scene.json -o out.exr --preview missing/p.png --backend cpu",
        );
        assert_eq!(code(&o), 1);
        assert!(!dir.path().join("out.exr").exists());
    }
}
