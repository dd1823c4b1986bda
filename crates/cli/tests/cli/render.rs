//! `render` and the no-argument demo: outputs, previews, `--check`, usage errors.

use super::{SCENE, code, run, text, vkshade, write_scene};

#[test]
fn render_on_gpu_and_cpu_and_compare_them() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_scene(d, "scene.json", SCENE);
    let o = run(
        d,
        "render scene.json -o gpu.exr --preview gpu.png --exposure -1 --tonemap reinhard",
    );
    assert_eq!(code(&o), 0, "{:?}", text(&o));
    let (out, _) = text(&o);
    assert!(out.contains("lights: 203"), "{out}");
    // Whatever the device, the summary names it.
    assert!(
        out.lines()
            .any(|l| l.starts_with("device: ") && l.len() > "device: ".len()),
        "{out}"
    );
    let o = run(d, "render scene.json -o cpu.exr --backend cpu --json");
    assert_eq!(code(&o), 0, "{:?}", text(&o));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).expect("--json prints JSON");
    assert_eq!(summary["lights"], 203);
    assert_eq!(summary["width"], 120);
    assert_eq!(summary["backend"], "cpu");
    assert!(summary["wall_time_ms"].as_f64().unwrap() > 0.0);

    let o = run(d, "compare gpu.exr cpu.exr");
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
    let header = vkshade::ExrImage::read(&d.join("gpu.exr"), &Default::default()).unwrap();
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
    let o = run(
        dir.path(),
        "render scene.json -o half.exr --half --backend cpu",
    );
    assert_eq!(code(&o), 0, "{:?}", text(&o));
    let back = vkshade::ExrImage::read(&dir.path().join("half.exr"), &Default::default()).unwrap();
    assert_eq!(back.sample_types["R"], vkshade::SampleType::F16);
}

#[test]
fn usage_errors_exit_64() {
    let dir = tempfile::tempdir().unwrap();
    assert_eq!(code(&run(dir.path(), "render")), 64);
    assert_eq!(
        code(&run(dir.path(), "render x.json -o y.exr --no-such-flag")),
        64
    );
    assert_eq!(code(&run(dir.path(), "frobnicate")), 64);
    assert_eq!(code(&run(dir.path(), "--help")), 0);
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
    let img =
        vkshade::ExrImage::read(&dir.path().join("vkshade-demo.exr"), &Default::default()).unwrap();
    assert_eq!((img.width, img.height), (1280, 720));
    assert!(dir.path().join("vkshade-demo.png").exists());
}

#[test]
fn preview_aov_lightcount_draws_counts_with_a_colour_scale() {
    use crate::common::heatmap::{EMPTY, turbo};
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
    let render = |a: Vec<String>| {
        let refs: Vec<&str> = a.iter().map(String::as_str).collect();
        let o = vkshade(d, &refs);
        assert_eq!(code(&o), 0, "{:?}", text(&o));
    };
    render(args("with.exr", "with.png", true));
    render(args("without.exr", "without.png", false));

    let exr = vkshade::ExrImage::read(&d.join("with.exr"), &Default::default()).unwrap();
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
    assert!(png.height() > 80 + 20, "the image, then the legend");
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
    let without = vkshade::ExrImage::read(&d.join("without.exr"), &Default::default()).unwrap();
    assert!(!without.channels.contains_key("lightcount.Y"));
    assert_eq!(
        std::fs::read(d.join("without.png")).unwrap(),
        std::fs::read(d.join("with.png")).unwrap()
    );
    let o = run(d, "render scene.json -o x.exr --preview-aov lightcount");
    assert_eq!(code(&o), 64, "--preview-aov needs --preview");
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
    let o = run(d, "render scene.json -o ref.exr --backend cpu");
    assert_eq!(code(&o), 0);

    let o = run(d, "render scene.json -o out.exr --check ref.exr");
    let (out, err) = text(&o);
    assert_eq!(code(&o), 0, "the GPU matches the oracle: {err}");
    assert!(out.contains("wrote out.exr"), "{out}");
    assert!(
        err.contains("check against ref.exr") && err.contains("result: match"),
        "{err}"
    );
    // The same numbers as `compare OUT REF`.
    let o = run(d, "compare out.exr ref.exr");
    assert_eq!(code(&o), 0);
    let (compared, _) = text(&o);
    assert!(err.contains(&compared), "{err}\n---\n{compared}");

    let o = run(d, "render brighter.json -o b.exr --check ref.exr --json");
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
    let o = run(
        d,
        "render brighter.json -o b.exr --check ref.exr --fail-percent 100",
    );
    assert_eq!(code(&o), 0, "compare's tolerance options apply");

    let o = run(d, "render small.json -o s.exr --check ref.exr");
    let (_, err) = text(&o);
    assert_eq!(code(&o), 3, "{err}");
    assert!(
        err.contains("sizes differ") && err.contains("60x40"),
        "{err}"
    );
    assert!(d.join("s.exr").exists());

    let o = run(d, "render scene.json -o m.exr --check missing.exr");
    assert_eq!(code(&o), 1);
    assert!(text(&o).1.contains("missing.exr"));
    assert!(
        !d.join("m.exr").exists(),
        "nothing is rendered without a reference"
    );
    let o = run(d, "render scene.json -o m.exr --rtol 0.1");
    assert_eq!(code(&o), 64, "a tolerance without --check");
}

/// A frame that takes seconds reports its bands on stderr (plain lines,
/// stderr being a pipe here, a bar on a terminal), and nothing with
/// `--json`; a short one nothing at all.
#[test]
fn a_long_render_shows_progress_on_stderr_and_json_stays_clean() {
    if !super::common::slow_enough_for("a_long_render_shows_progress") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_scene(
        d,
        "big.json",
        r#"{"camera": {"position": [0, 2.6, 7.8]}, "materials": [{}],
            "light_sets": [{"kind": "point", "count": 300, "seed": 3,
                "bounds": {"min": [-5, 0.2, -5], "max": [5, 3, 5]}, "luminance": [0.01, 0.05]}],
            "gbuffer": {"procedural": {"preset": "demo", "width": 3000, "height": 2000}}}"#,
    );
    let o = run(
        d,
        "render big.json -o big.exr --culling off --band-rows 100",
    );
    let (out, err) = text(&o);
    assert_eq!(code(&o), 0, "{err}");
    let lines: Vec<&str> = err
        .lines()
        .filter(|l| l.contains(" of 20 shaded"))
        .collect();
    assert!(!lines.is_empty(), "progress lines: {err}");
    assert!(
        lines.last().unwrap().contains("band 20 of 20 shaded"),
        "{err}"
    );
    assert!(
        lines.iter().all(|l| l.contains("s elapsed, about")),
        "{err}"
    );
    assert!(!out.contains("shaded,"), "progress goes to stderr: {out}");

    let o = run(
        d,
        "render big.json -o big.exr --culling off --band-rows 100 --json",
    );
    let (out, err) = text(&o);
    assert_eq!(code(&o), 0, "{err}");
    assert!(!err.contains("shaded,"), "--json: no progress: {err}");
    serde_json::from_str::<serde_json::Value>(&out).expect("one JSON document");

    write_scene(d, "small.json", SCENE);
    let o = run(d, "render small.json -o small.exr");
    assert!(!text(&o).1.contains("shaded,"), "{:?}", text(&o));

    // On a pseudo-terminal (util-linux's `script`) the same frame draws a
    // bar, with the band, the time elapsed and an estimate, and no lines.
    if std::process::Command::new("script")
        .arg("--version")
        .output()
        .is_err()
    {
        eprintln!("skipped the terminal half: no `script` command");
        return;
    }
    let line = format!(
        "{} render big.json -o tty.exr --culling off --band-rows 100",
        env!("CARGO_BIN_EXE_vkshade")
    );
    let o = std::process::Command::new("script")
        .args(["-qec", &line, "/dev/null"])
        .current_dir(d)
        .env("VKSHADE_VALIDATION", "1")
        .output()
        .expect("run script");
    let (tty, _) = text(&o);
    assert_eq!(code(&o), 0, "{tty}");
    assert!(
        tty.contains(" of 20") && tty.contains("elapsed  ETA"),
        "a bar: {tty}"
    );
    assert!(
        !tty.contains("shaded,"),
        "no plain lines on a terminal: {tty}"
    );
    assert!(d.join("tty.exr").exists());
}

/// `--culling` takes host, device, auto and off (not `on`, its old name);
/// `--json` says where the lists were built, the culling's tests and
/// dispatches, and how many bands' device lists overflowed or ran again;
/// host and device lists give the same file.
#[test]
fn culling_on_the_host_or_the_device_is_reported_and_gives_the_same_image() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_scene(d, "scene.json", SCENE);
    let mut files: Vec<String> = Vec::new();
    for (arg, method) in [("host", "host"), ("device", "device"), ("off", "none")] {
        let o = run(
            d,
            &format!("render scene.json -o {arg}.exr --culling {arg} --json"),
        );
        let (out, err) = text(&o);
        assert_eq!(code(&o), 0, "{err}");
        let summary: serde_json::Value = serde_json::from_str(&out).unwrap();
        let stats = &summary["stats"];
        assert_eq!(stats["cull_method"], method, "{out}");
        assert_eq!(stats["device_cull_overflows"], 0, "{out}");
        assert_eq!(stats["device_cull_reruns"], 0, "{out}");
        // Device culling's dispatches, its tests (any culling's), and the
        // light windows the shading used against those it needed.
        let dispatches = stats["cull_dispatches"].as_u64().unwrap();
        assert_eq!(dispatches > 0, method == "device", "{out}");
        let tests = stats["cull_tests"].as_u64().unwrap();
        assert_eq!(tests > 0, method != "none", "{out}");
        assert_eq!(
            stats["light_windows"], stats["light_windows_needed"],
            "{out}"
        );
        files.push(format!("{arg}.exr"));
    }
    // The same pixels (the headers differ: they record how it was made).
    for other in &files[1..2] {
        let o = run(d, &format!("compare {} {other}", files[0]));
        let (out, err) = text(&o);
        assert_eq!(code(&o), 0, "{other}: {out}{err}");
        assert!(out.contains("max abs error: 0.000000e0"), "{other}: {out}");
    }
    for gone in ["sideways", "on"] {
        let o = run(d, &format!("render scene.json -o x.exr --culling {gone}"));
        assert_eq!(code(&o), 64, "{gone}: {:?}", text(&o));
    }
}
