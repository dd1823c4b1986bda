//! `vkshade batch` (docs/cli.md) and the pieces it stands on: banded shading
//! equal to unbanded, shards that split a batch exactly, resuming a killed
//! batch with `--skip-existing`, a bad frame that fails alone, and no
//! Vulkan object or device memory left behind.

mod common;

use std::collections::BTreeSet;
use std::io::{BufRead as _, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use common::{
    code, gbuffer_of, light_set, names, perspective, point, scene_with, spot, text, vkshade,
};
use vkshade::{Context, ContextOptions, GpuShader, RenderOptions};

/// A scene over the demo preset with `count` ranged point lights.
fn scene_json(w: u32, h: u32, count: u32, seed: u32) -> String {
    format!(
        r#"{{
  "camera": {{ "position": [0, 2.6, 7.8] }},
  "ambient": [0.02, 0.02, 0.02],
  "materials": [ {{ "diffuse": [0.8, 0.2, 0.2], "exponent": 64, "ks": 0.5 }}, {{ "exponent": 200 }} ],
  "lights": [ {{ "type": "directional", "direction": [-0.3, -1, -0.2], "color": [0.3, 0.3, 0.3] }} ],
  "light_sets": [ {{ "kind": "point", "count": {count}, "seed": {seed},
                     "bounds": {{ "min": [-5, 0.2, -5], "max": [5, 2, 5] }},
                     "range": [0.5, 2.0], "luminance": [0.2, 0.6] }} ],
  "gbuffer": {{ "procedural": {{ "preset": "demo", "width": {w}, "height": {h} }} }}
}}"#
    )
}

/// Writes `scenes` as f{k}.json and a manifest listing them with outputs
/// out/f{k}.exr.
fn batch_dir(dir: &Path, scenes: &[String]) -> PathBuf {
    let mut entries = Vec::new();
    for (k, s) in scenes.iter().enumerate() {
        std::fs::write(dir.join(format!("f{k}.json")), s).unwrap();
        entries.push(serde_json::json!({
            "scene": format!("f{k}.json"),
            "output": format!("out/f{k}.exr"),
        }));
    }
    let manifest = dir.join("frames.json");
    std::fs::write(&manifest, serde_json::to_string(&entries).unwrap()).unwrap();
    manifest
}

/// The `--json` lines of a run: per-frame lines and the summary.
fn lines(stdout: &str) -> (Vec<serde_json::Value>, serde_json::Value) {
    let mut frames = Vec::new();
    let mut summary = serde_json::Value::Null;
    for line in stdout.lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap_or_else(|e| {
            panic!("not a JSON line ({e}): {line}");
        });
        match v.get("summary") {
            Some(s) => summary = s.clone(),
            None => frames.push(v),
        }
    }
    (frames, summary)
}

fn frames_with(frames: &[serde_json::Value], status: &str) -> BTreeSet<u64> {
    frames
        .iter()
        .filter(|f| f["status"] == status)
        .map(|f| f["frame"].as_u64().unwrap())
        .collect()
}

/// The largest channel difference relative to the channel's size, and
/// its pixel.
fn largest_relative_difference(a: &[[f32; 4]], b: &[[f32; 4]]) -> (f32, usize) {
    assert_eq!(a.len(), b.len());
    let mut worst = (0.0f32, 0);
    for (i, (p, q)) in a.iter().zip(b).enumerate() {
        for c in 0..4 {
            let d = (p[c] - q[c]).abs() / p[c].abs().max(q[c].abs()).max(1e-30);
            if d > worst.0 || d.is_nan() {
                worst = (d, i);
            }
        }
    }
    worst
}

#[test]
fn banded_rendering_equals_unbanded() {
    // Ranged lights straddle band edges at every band height tried, and
    // band heights that are not multiples of the 8-row tile split tiles.
    let mut lights = light_set("point", 300, 3, 0.2, r#", "range": [0.5, 2.5]"#);
    lights.extend(light_set(
        "spot",
        60,
        4,
        0.2,
        r#", "range": [1, 3], "cone_angle": [20, 90], "exponent": [1, 20]"#,
    ));
    lights.push(point([0.0, 3.0, 1.0], [1.0, 1.0, 1.0]));
    lights.push(spot([1.0, 4.0, 0.0], [0.0, -1.0, 0.0], 50.0, 4.0, [3.0; 3]));
    let scene = scene_with(lights, perspective(), 96, 70);
    let g = gbuffer_of(&scene);
    let whole = RenderOptions {
        aovs: true,
        ..RenderOptions::default()
    };
    let (reference, stats) = common::render_gpu_stats(&scene, &g, &whole);
    assert_eq!(stats.bands, 1);
    assert!(common::peak(&reference) > 0.0);
    for rows in [1, 5, 8, 13, 69] {
        let banded = RenderOptions {
            band_rows: Some(rows),
            ..whole.clone()
        };
        let (img, stats) = common::render_gpu_stats(&scene, &g, &banded);
        assert_eq!(stats.bands, 70u32.div_ceil(rows), "{rows} rows a band");
        // The same lights reach each pixel (the counts are equal); the sums
        // may round differently in the last bit, as a band's tile lists
        // differ from the whole frame's.
        let (diff, at) = largest_relative_difference(&img.rgba, &reference.rgba);
        assert!(diff <= 1e-6, "{rows} rows a band: {diff} at pixel {at}");
        let (a, b) = (img.aovs.unwrap(), reference.aovs.as_ref().unwrap().clone());
        assert_eq!(a.lightcount, b.lightcount, "{rows} rows a band");
    }
    // And the banded image is right, not merely consistent.
    let cpu = vkshade::render_oracle(&scene, &g, false).unwrap();
    assert!(common::check(&reference, &cpu, &scene).matches);
}

#[test]
fn device_memory_does_not_grow_with_frame_height() {
    let options = ContextOptions {
        device: std::env::var("VKSHADE_DEVICE").ok(),
        validation: true,
        force_staging: false,
        ..ContextOptions::default()
    };
    let banded = RenderOptions {
        band_rows: Some(16),
        ..RenderOptions::default()
    };
    let mut peaks = Vec::new();
    for h in [32, 640] {
        let ctx = Context::new(&options).unwrap();
        let mut shader = GpuShader::new(&ctx).unwrap();
        let lights = light_set("point", 100, 5, 0.2, r#", "range": [0.5, 2.5]"#);
        let scene = scene_with(lights, perspective(), 64, h);
        let (_, stats) = shader.render(&scene, &gbuffer_of(&scene), &banded).unwrap();
        assert_eq!(stats.bands, h.div_ceil(16));
        assert!(ctx.device_bytes() > 0);
        drop(shader);
        assert_eq!(ctx.device_bytes(), 0, "device memory left allocated");
        assert_eq!(ctx.live_objects(), 0, "objects left alive");
        assert_eq!(ctx.validation_messages(), 0);
        peaks.push(ctx.peak_device_bytes());
    }
    // A frame 20 times taller, in bands of the same height, takes no more
    // device memory (the light grid may differ a little with the bounds).
    assert!(peaks[1] <= peaks[0] + (1 << 20), "{peaks:?}");
}

#[test]
fn one_shader_renders_frames_of_different_sizes_and_leaves_nothing_alive() {
    let options = ContextOptions {
        device: std::env::var("VKSHADE_DEVICE").ok(),
        validation: true,
        force_staging: false,
        ..ContextOptions::default()
    };
    let ctx = Context::new(&options).unwrap();
    let mut shader = GpuShader::new(&ctx).unwrap();
    // Small, large, small again, with light counts up and down: buffers
    // grow and are reused, and a stale buffer must never leak into a frame.
    for (k, (w, h, n)) in [(40, 30, 10), (130, 90, 400), (33, 17, 1), (90, 60, 150)]
        .into_iter()
        .enumerate()
    {
        let lights = light_set("point", n, k as u64, 0.2, r#", "range": [0.5, 2.5]"#);
        let scene = scene_with(lights, perspective(), w, h);
        let g = gbuffer_of(&scene);
        let (gpu, _) = shader
            .render(&scene, &g, &RenderOptions::default())
            .unwrap();
        let cpu = vkshade::render_oracle(&scene, &g, false).unwrap();
        assert!(common::check(&gpu, &cpu, &scene).matches, "frame {k}");
    }
    assert!(ctx.live_objects() > 0);
    drop(shader);
    assert_eq!(ctx.live_objects(), 0, "objects left alive");
    assert_eq!(ctx.validation_messages(), 0);
}

#[test]
fn a_batch_renders_what_separate_renders_do() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scenes = [
        scene_json(64, 40, 50, 1),
        scene_json(120, 80, 300, 2),
        scene_json(30, 20, 0, 3),
        scene_json(100, 60, 120, 4),
    ];
    let manifest = batch_dir(d, &scenes);
    let o = vkshade(
        d,
        &[
            "batch",
            manifest.to_str().unwrap(),
            "--json",
            "--band-rows",
            "7",
        ],
    );
    let (out, err) = text(&o);
    assert_eq!(code(&o), 0, "{err}");
    let (frames, summary) = lines(&out);
    assert_eq!(frames_with(&frames, "rendered"), (0..4).collect());
    assert_eq!(summary["rendered"], 4);
    assert_eq!(summary["live_objects_at_exit"], 0);
    assert!(summary["peak_rss_bytes"].as_u64().unwrap() > 0);
    let peak_device = summary["peak_device_bytes"].as_u64().unwrap();
    assert!(peak_device > 0 && peak_device < 1 << 30, "{peak_device}");
    for f in &frames {
        assert!(f["device_time_ms"].as_f64().unwrap() > 0.0, "{f}");
        assert!(f["wall_time_ms"].as_f64().unwrap() > 0.0, "{f}");
        assert_eq!(f["bands"], f["height"].as_u64().unwrap().div_ceil(7));
    }
    // Text progress: a line per frame on stderr (not a terminal here).
    assert_eq!(err.matches("wrote").count(), 4, "{err}");

    for k in 0..4 {
        let single = d.join(format!("single{k}.exr"));
        let o = vkshade(
            d,
            &[
                "render",
                &format!("f{k}.json"),
                "-o",
                single.to_str().unwrap(),
                "--band-rows",
                "7",
            ],
        );
        assert_eq!(code(&o), 0, "{}", text(&o).1);
        let a =
            vkshade::ExrImage::read(&d.join(format!("out/f{k}.exr")), &Default::default()).unwrap();
        let b = vkshade::ExrImage::read(&single, &Default::default()).unwrap();
        assert_eq!((a.width, a.height), (b.width, b.height));
        // Bit for bit: reused, grown buffers leak nothing between frames.
        assert_eq!(a.rgba(), b.rgba(), "frame {k}");
    }
}

/// Frames whose G-buffer comes from the same source (the same procedural
/// preset and camera; the same unchanged EXR file) load it once, and what
/// they render is what separate renders give; a different size loads
/// again (a rewritten EXR file too: `gbuffer::tests`).
#[test]
fn frames_that_share_a_gbuffer_load_it_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let exr_scene = |seed: u32| {
        scene_json(1, 1, 40, seed).replace(
            r#""procedural": { "preset": "demo", "width": 1, "height": 1 }"#,
            r#""exr": "g.exr""#,
        )
    };
    let scenes = [
        scene_json(64, 40, 50, 1),
        scene_json(64, 40, 60, 2), // the same G-buffer, other lights
        scene_json(64, 40, 70, 3),
        scene_json(48, 30, 50, 4), // another size
        exr_scene(5),
        exr_scene(6),
    ];
    let manifest = batch_dir(d, &scenes);
    let m = manifest.to_str().unwrap();
    let write_gbuffer = |json: &str| {
        std::fs::write(d.join("g-source.json"), json).unwrap();
        let o = vkshade(d, &["gbuffer", "g-source.json", "-o", "g.exr"]);
        assert_eq!(code(&o), 0, "{}", text(&o).1);
    };
    write_gbuffer(&scene_json(40, 24, 0, 0));
    let o = vkshade(d, &["batch", m, "--json"]);
    let (out, err) = text(&o);
    assert_eq!(code(&o), 0, "{err}");
    let (frames, summary) = lines(&out);
    let reused: Vec<bool> = frames
        .iter()
        .map(|f| f["gbuffer_reused"].as_bool().unwrap())
        .collect();
    assert_eq!(reused, [false, true, true, false, false, true], "{out}");
    assert_eq!(summary["gbuffers_reused"], 3);
    for k in 0..scenes.len() {
        let o = vkshade(d, &["render", &format!("f{k}.json"), "-o", "single.exr"]);
        assert_eq!(code(&o), 0, "{}", text(&o).1);
        let a =
            vkshade::ExrImage::read(&d.join(format!("out/f{k}.exr")), &Default::default()).unwrap();
        let b = vkshade::ExrImage::read(&d.join("single.exr"), &Default::default()).unwrap();
        assert_eq!(a.rgba(), b.rgba(), "frame {k}");
    }
}

/// Frames whose G-buffer is an EXR file go band by band once they are
/// large (`VKSHADE_BATCH_STREAMED_PIXELS` lowers the threshold here), and
/// a streamed batch writes exactly what a whole-frame batch writes, frame
/// for frame, with the culled lists carried across band edges.
#[test]
fn large_frames_from_files_stream_and_render_what_whole_frames_do() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let exr_scene = |count: u32, seed: u32| {
        scene_json(1, 1, count, seed).replace(
            r#""procedural": { "preset": "demo", "width": 1, "height": 1 }"#,
            r#""exr": "g.exr""#,
        )
    };
    std::fs::write(d.join("g-source.json"), scene_json(96, 61, 0, 0)).unwrap();
    let o = vkshade(d, &["gbuffer", "g-source.json", "-o", "g.exr"]);
    assert_eq!(code(&o), 0, "{}", text(&o).1);
    let manifest = batch_dir(d, &[exr_scene(300, 1), exr_scene(0, 2), exr_scene(40, 3)]);
    let m = manifest.to_str().unwrap();
    let run = |streamed_pixels: Option<&str>, out: &str| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_vkshade"));
        c.args(["batch", m, "--json", "--band-rows", "16"])
            .current_dir(d)
            .env("VKSHADE_VALIDATION", "1");
        match streamed_pixels {
            Some(p) => c.env("VKSHADE_BATCH_STREAMED_PIXELS", p),
            None => c.env_remove("VKSHADE_BATCH_STREAMED_PIXELS"),
        };
        let o = c.output().unwrap();
        let (stdout, err) = text(&o);
        assert_eq!(code(&o), 0, "{err}");
        let (frames, summary) = lines(&stdout);
        assert_eq!(summary["rendered"], 3, "{stdout}");
        std::fs::rename(d.join("out"), d.join(out)).unwrap();
        frames
            .iter()
            .map(|f| f["streamed"].as_bool().unwrap_or_else(|| panic!("{f}")))
            .collect::<Vec<bool>>()
    };
    assert_eq!(run(None, "whole"), [false; 3]);
    assert_eq!(run(Some("1"), "bands"), [true; 3]);
    for k in 0..3 {
        let read = |folder: &str| {
            vkshade::ExrImage::read(
                &d.join(folder).join(format!("f{k}.exr")),
                &Default::default(),
            )
            .unwrap()
        };
        let (a, b) = (read("whole"), read("bands"));
        assert_eq!((a.width, a.height), (96, 61));
        assert_eq!(a.rgba(), b.rgba(), "frame {k}");
    }
}

#[test]
fn a_folder_is_a_manifest_and_takes_the_exr_options() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for name in ["b", "a"] {
        std::fs::write(d.join(format!("{name}.json")), scene_json(24, 16, 5, 1)).unwrap();
    }
    let o = vkshade(
        d,
        &["batch", ".", "--json", "--compression", "piz", "--half"],
    );
    let (out, err) = text(&o);
    assert_eq!(code(&o), 0, "{err}");
    let (frames, _) = lines(&out);
    assert_eq!(frames[0]["output"], "./a.exr");
    assert_eq!(frames[1]["output"], "./b.exr");
    for name in ["a.exr", "b.exr"] {
        // The EXR options of `render` hold for a batch too.
        let meta = exr::meta::MetaData::read_from_file(d.join(name), false).unwrap();
        assert_eq!(
            meta.headers[0].compression,
            exr::compression::Compression::PIZ
        );
        let img = vkshade::ExrImage::read(&d.join(name), &Default::default()).unwrap();
        assert_eq!(img.sample_types["R"], vkshade::SampleType::F16);
    }
}

#[test]
fn shards_cover_every_frame_exactly_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scenes: Vec<String> = (0..7).map(|k| scene_json(16, 8, 2, k)).collect();
    let manifest = batch_dir(d, &scenes);
    let m = manifest.to_str().unwrap();
    let mut seen = Vec::new();
    // Shard 0 by --shard I/N, 1 as a Slurm array task (ids from 1), 2 as a
    // Kubernetes Indexed Job pod.
    type Run<'a> = (Vec<&'a str>, Vec<(&'a str, &'a str)>);
    let runs: [Run; 3] = [
        (vec!["--shard", "0/3"], vec![]),
        (
            vec!["--shard", "auto"],
            vec![
                ("SLURM_ARRAY_TASK_ID", "2"),
                ("SLURM_ARRAY_TASK_MIN", "1"),
                ("SLURM_ARRAY_TASK_COUNT", "3"),
            ],
        ),
        (
            vec!["--shard", "auto", "--shard-count", "3"],
            vec![("JOB_COMPLETION_INDEX", "2")],
        ),
    ];
    for (i, (flags, env)) in runs.iter().enumerate() {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_vkshade"));
        cmd.args(["batch", m, "--json"])
            .args(flags)
            .current_dir(d)
            .env("VKSHADE_VALIDATION", "1");
        for (k, v) in env {
            cmd.env(k, v);
        }
        let o = cmd.output().unwrap();
        let (out, err) = text(&o);
        assert_eq!(code(&o), 0, "shard {i}: {err}");
        let (frames, summary) = lines(&out);
        assert_eq!(summary["shard"], format!("{i}/3"));
        let rendered = frames_with(&frames, "rendered");
        assert!(rendered.iter().all(|k| k % 3 == i as u64), "{rendered:?}");
        seen.extend(rendered);
    }
    seen.sort();
    assert_eq!(seen, (0..7).collect::<Vec<u64>>());
    for k in 0..7 {
        assert!(d.join(format!("out/f{k}.exr")).is_file());
    }

    // A malformed shard is a usage error; `auto` without an array's
    // variables is a failure of the environment.
    for (bad, exit) in [(vec!["--shard", "3/3"], 64), (vec!["--shard", "auto"], 1)] {
        let o = Command::new(env!("CARGO_BIN_EXE_vkshade"))
            .args(["batch", m])
            .args(&bad)
            .current_dir(d)
            .env_remove("SLURM_ARRAY_TASK_ID")
            .env_remove("JOB_COMPLETION_INDEX")
            .output()
            .unwrap();
        assert_eq!(code(&o), exit, "{bad:?}");
        assert!(text(&o).1.contains("--shard"), "{}", text(&o).1);
    }
}

#[test]
fn skip_existing_after_a_kill_renders_each_frame_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scenes: Vec<String> = (0..20).map(|k| scene_json(160, 100, 200, k)).collect();
    let manifest = batch_dir(d, &scenes);
    let m = manifest.to_str().unwrap();

    let mut child = Command::new(env!("CARGO_BIN_EXE_vkshade"))
        .args(["batch", m, "--json"])
        .current_dir(d)
        .env("VKSHADE_VALIDATION", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut first = BTreeSet::new();
    let stdout = child.stdout.take().unwrap();
    for line in BufReader::new(stdout).lines() {
        let v: serde_json::Value = serde_json::from_str(&line.unwrap()).unwrap();
        if v["status"] == "rendered" {
            first.insert(v["frame"].as_u64().unwrap());
        }
        if first.len() == 3 {
            break;
        }
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    assert_eq!(first.len(), 3, "the batch ended before it could be killed");
    let existing: BTreeSet<u64> = (0..20)
        .filter(|k| d.join(format!("out/f{k}.exr")).is_file())
        .collect();
    assert!(existing.is_superset(&first));
    assert!(existing.len() < 20, "every frame was done before the kill");

    let o = vkshade(d, &["batch", m, "--json", "--skip-existing"]);
    let (out, err) = text(&o);
    assert_eq!(code(&o), 0, "{err}");
    let (frames, summary) = lines(&out);
    let second = frames_with(&frames, "rendered");
    assert_eq!(frames_with(&frames, "skipped"), existing);
    assert!(second.is_disjoint(&existing), "a frame was rendered twice");
    assert_eq!(
        second.union(&existing).copied().collect::<Vec<_>>(),
        (0..20).collect::<Vec<u64>>()
    );
    assert_eq!(summary["skipped"], existing.len());
    for k in 0..20 {
        let img =
            vkshade::ExrImage::read(&d.join(format!("out/f{k}.exr")), &Default::default()).unwrap();
        assert_eq!((img.width, img.height), (160, 100), "frame {k}");
    }
    // What the killed write left under a temporary name is gone too.
    let leftovers: Vec<_> = std::fs::read_dir(d.join("out"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");

    // Once complete, a re-run renders nothing.
    let o = vkshade(d, &["batch", m, "--json", "--skip-existing"]);
    assert_eq!(code(&o), 0);
    let (frames, _) = lines(&text(&o).0);
    assert!(frames_with(&frames, "rendered").is_empty());
}

/// SIGTERM in the middle of a batch stops it at once: exit 128 + 15, the
/// frames written are complete EXRs, no temporary file is left, and the
/// frames not begun are left for `--skip-existing`.
#[test]
fn sigterm_stops_a_batch_between_frames() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scenes: Vec<String> = (0..40).map(|k| scene_json(320, 200, 400, k)).collect();
    let manifest = batch_dir(d, &scenes);
    let mut child = Command::new(env!("CARGO_BIN_EXE_vkshade"))
        .args([
            "batch",
            manifest.to_str().unwrap(),
            "--json",
            "--no-culling",
        ])
        .current_dir(d)
        .env("VKSHADE_VALIDATION", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    stdout.read_line(&mut line).unwrap();
    let first: serde_json::Value = serde_json::from_str(&line).expect("a frame line");
    assert_eq!(first["status"], "rendered", "{line}");
    // SAFETY: kill(2) on a child that has not been waited for yet.
    assert_eq!(
        unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) },
        0
    );
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut stdout, &mut rest).unwrap();
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(128 + libc::SIGTERM), "{err}");
    assert!(err.contains("SIGTERM"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let left: Vec<String> = std::fs::read_dir(d.join("out"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(left.iter().all(|n| n.ends_with(".exr")), "{left:?}");
    assert!(left.len() < 40, "the batch finished before the signal");
    for n in &left {
        let img = vkshade::ExrImage::read(&d.join("out").join(n), &Default::default())
            .expect("a complete EXR");
        assert_eq!((img.width, img.height), (320, 200), "{n}");
    }
    // It says what it wrote and what it did not, not "no output written".
    let said = format!(
        "stopped by SIGTERM: {} of this run's 40 frames were written (each listed above), {} were not",
        left.len(),
        40 - left.len()
    );
    assert!(err.contains(&said), "{err}");
    assert!(!err.contains("no output written"), "{err}");
    assert!(err.contains("--skip-existing"), "{err}");
    let listed = (line + &rest)
        .lines()
        .filter(|l| l.contains("\"status\":\"rendered\""))
        .count();
    assert_eq!(listed, left.len(), "each written frame has its line");
}

#[test]
fn a_bad_frame_fails_alone() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut scenes: Vec<String> = (0..4).map(|k| scene_json(32, 20, 10, k)).collect();
    scenes[2] = scenes[2].replace("\"exponent\": 200", "\"exponent\": -1");
    let manifest = batch_dir(d, &scenes);
    // Frame 4's scene does not exist.
    let mut entries: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&manifest).unwrap()).unwrap();
    entries.as_array_mut().unwrap().push(serde_json::json!({
        "scene": "missing.json", "output": "out/f4.exr"
    }));
    std::fs::write(&manifest, entries.to_string()).unwrap();

    let o = vkshade(d, &["batch", manifest.to_str().unwrap(), "--json"]);
    let (out, err) = text(&o);
    assert_eq!(code(&o), 1, "{err}");
    assert!(
        err.contains("frame 2") && err.contains("materials[1].exponent"),
        "{err}"
    );
    assert!(
        err.contains("frame 4") && err.contains("missing.json"),
        "{err}"
    );
    assert!(err.contains("2 of 5 frames failed"), "{err}");
    let (frames, summary) = lines(&out);
    assert_eq!(frames_with(&frames, "failed"), [2, 4].into());
    assert_eq!(frames_with(&frames, "rendered"), [0, 1, 3].into());
    assert_eq!(summary["failed"], 2);
    for k in [0, 1, 3] {
        assert!(d.join(format!("out/f{k}.exr")).is_file());
    }
    assert!(!d.join("out/f2.exr").exists() && !d.join("out/f4.exr").exists());
}

#[test]
fn bad_manifests_and_flags() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("m.json"), r#"[{"scene": "a.json"}]"#).unwrap();
    let o = vkshade(d, &["batch", "m.json"]);
    assert_eq!(code(&o), 1);
    assert!(text(&o).1.contains("m.json") && text(&o).1.contains("output"));
    let o = vkshade(d, &["batch", "nothing.json"]);
    assert_eq!(code(&o), 1);
    assert!(text(&o).1.contains("nothing.json"));
    // Values out of range and flags that do not go together are usage
    // errors, as clap's own are.
    for flags in [
        &["--band-rows", "0"][..],
        &["--timeout", "0"],
        &["--timeout", "nan"],
        &["--shard", "3/3"],
        &["--shard", "2"],
        &["--shard", "0/2", "--shard-count", "2"],
    ] {
        let o = vkshade(d, &[&["batch", "m.json"][..], flags].concat());
        assert_eq!(code(&o), 64, "{flags:?}: {:?}", text(&o));
    }
    let o = vkshade(d, &["batch"]);
    assert_eq!(code(&o), 64);
}

/// `--shard auto` as a Slurm task sees it, through the command line: the
/// environment of each array form, no Slurm needed (tests/slurm.rs runs a
/// real one).
#[test]
fn slurm_array_forms_through_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scenes: Vec<String> = (0..5).map(|k| scene_json(24, 16, 4, k)).collect();
    let manifest = batch_dir(d, &scenes);
    let m = manifest.to_str().unwrap();
    let task = |vars: &[(&str, &str)], extra: &[&str]| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_vkshade"));
        c.args(["batch", m, "--shard", "auto", "--skip-existing", "--json"])
            .args(extra)
            .current_dir(d)
            .env("VKSHADE_VALIDATION", "1");
        for v in [
            "SLURM_ARRAY_TASK_ID",
            "SLURM_ARRAY_TASK_MIN",
            "SLURM_ARRAY_TASK_MAX",
            "SLURM_ARRAY_TASK_STEP",
            "SLURM_ARRAY_TASK_COUNT",
            "JOB_COMPLETION_INDEX",
            "VKSHADE_SHARD_COUNT",
        ] {
            c.env_remove(v);
        }
        c.envs(vars.iter().copied()).output().unwrap()
    };
    let summary = |o: &std::process::Output| -> serde_json::Value {
        let (out, err) = text(o);
        let last = out.lines().last().unwrap_or_else(|| panic!("{err}"));
        serde_json::from_str::<serde_json::Value>(last).unwrap()["summary"].clone()
    };
    // --array=1-5:2, task 3: shard 1 of 3 (frames 1 and 4).
    let o = task(
        &[
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "5"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ],
        &[],
    );
    assert_eq!(code(&o), 0, "{:?}", text(&o));
    assert_eq!(summary(&o)["shard"], "1/3");
    assert_eq!(names(&d.join("out")), ["f1.exr", "f4.exr"]);

    // --array=0,1,5: every task fails before rendering, saying what to do.
    let o = task(
        &[
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "5"),
            ("SLURM_ARRAY_TASK_STEP", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ],
        &[],
    );
    assert_eq!(code(&o), 1);
    let (_, err) = text(&o);
    assert!(
        err.contains("not a regular range") && err.contains("--array=0-7"),
        "{err}"
    );
    assert_eq!(
        names(&d.join("out")),
        ["f1.exr", "f4.exr"],
        "nothing rendered"
    );

    // `sbatch --array=2` alone: a note without the count; with it, shard 2/3.
    let alone = [
        ("SLURM_ARRAY_TASK_ID", "2"),
        ("SLURM_ARRAY_TASK_MIN", "2"),
        ("SLURM_ARRAY_TASK_MAX", "2"),
        ("SLURM_ARRAY_TASK_STEP", "1"),
        ("SLURM_ARRAY_TASK_COUNT", "1"),
    ];
    let mut counted = alone.to_vec();
    counted.push(("VKSHADE_SHARD_COUNT", "3"));
    let o = task(&counted, &[]);
    assert_eq!(code(&o), 0, "{:?}", text(&o));
    assert_eq!(summary(&o)["shard"], "2/3");
    assert!(!text(&o).1.contains("one-task Slurm array"));
    assert_eq!(names(&d.join("out")), ["f1.exr", "f2.exr", "f4.exr"]);
    let o = task(&alone, &["--shard-count", "3"]);
    assert_eq!(summary(&o)["shard"], "2/3");
    assert_eq!(summary(&o)["rendered"], 0, "its frame exists");
    let o = task(&alone, &[]);
    assert_eq!(code(&o), 0);
    assert_eq!(summary(&o)["shard"], "0/1");
    assert!(
        text(&o)
            .1
            .contains("one-task Slurm array takes every frame"),
        "{:?}",
        text(&o)
    );
}

/// A spectral frame in a batch is cut into the bands its spectra need
/// (smaller than an RGB frame's of the same size) and reports them; and a
/// frame whose lights' spectra would not fit the device fails on its own,
/// before its light sets are generated, as `render` refuses it.
#[test]
fn spectral_frames_get_their_own_band_rows_and_light_limits() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let spectral = |json: String| {
        json.replacen(
            "{\n",
            "{\n  \"spectral\": { \"start_nm\": 380, \"end_nm\": 695, \"step_nm\": 5 },\n",
            1,
        )
    };
    // 64 bands: 16 texels a spectrum, 512 bytes of partial sums a pixel,
    // so a band of a 1024-wide frame holds 256 rows under the 128 MiB cap;
    // an RGB frame's band holds the whole frame.
    let rgb = scene_json(1024, 300, 8, 1);
    let huge = spectral(scene_json(16, 8, 16_000_000, 2));
    let manifest = batch_dir(d, &[spectral(rgb.clone()), rgb, huge]);
    let o = vkshade(d, &["batch", manifest.to_str().unwrap(), "--json"]);
    let (out, err) = text(&o);
    assert_eq!(code(&o), 1, "{err}");
    let (frames, _) = lines(&out);
    let frame = |k: u64| frames.iter().find(|f| f["frame"] == k).expect("frame line");
    assert_eq!(frame(0)["status"], "rendered", "{err}");
    assert_eq!(frame(1)["status"], "rendered", "{err}");
    let limit = vkshade::list_devices()
        .ok()
        .and_then(|d| d.into_iter().find(|d| d.usable))
        .map_or(0, |d| d.max_storage_buffer_range)
        .min(128 << 20);
    let rows = (limit / (512 * 1024)).min(300);
    assert_eq!(
        frame(0)["band_rows"],
        rows,
        "the spectral frame's band rows"
    );
    assert_eq!(frame(0)["bands"], 300u64.div_ceil(rows));
    assert_eq!(frame(1)["band_rows"], 300, "an RGB frame's: all of it");
    assert_eq!(frame(2)["status"], "failed");
    assert!(
        err.contains("frame 2")
            && err.contains("spectra of 64 bands")
            && err.contains("maxTexelBufferElements"),
        "{err}"
    );
}
