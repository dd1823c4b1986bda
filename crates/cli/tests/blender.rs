//! The Blender exporter, `scripts/blender/vkshade_export.py`, checked
//! against Cycles itself (docs/blender.md#the-cross-check).
//!
//! `scripts/blender/cross_check.py` builds the scenes in Blender. The main
//! one is a floor, two spheres and a box with Diffuse BSDF materials under
//! three point lights, a sun and two spot lights (blend 0 and blend 0.5),
//! all of radius 0 and without shadows. Cycles renders each light alone
//! (it samples one light per path vertex; one light at a time makes its
//! direct diffuse deterministic), the exporter writes the scene and its
//! G-buffer, vkshade relights it with `--aovs`, and vkshade's `diffuse` is
//! compared with Cycles' DiffDir × DiffCol light by light, over covered
//! pixels away from silhouettes (all eight neighbours covered by the same
//! material). A pixel's difference is its largest channel difference over
//! Cycles' largest channel there, the latter floored at 1% of the light's
//! 99th percentile; a pixel counts where either image is above that floor.
//!
//! | light | tolerance | measured (lavapipe, Blender 3.4.1) |
//! | --- | --- | --- |
//! | point, sun, spot of blend 0 | median ≤ 1%, 99th percentile ≤ 3% | median ≤ 2.3e-7, p99 ≤ 6.2e-7, max ≤ 2.8e-6 |
//! | spot of blend 0.5, as 8 nested spots | median ≤ 5%; ≤ 1/16 of the unblended spot's light | median 2.5%; 0.0624 |
//! | Cycles against itself, seeds 0 and 1 | p99 ≤ 1e-3 | max 1.4e-6 |
//!
//! The material cross-check does the same on Principled BSDFs (a
//! dielectric, a tinted one, a metal, a half metal), Glossy BSDFs (alone,
//! and mixed with a Diffuse BSDF) and a Diffuse BSDF, all GGX of
//! roughness 0.25 to 0.6, under point lights, a sun and spots of blend 0:
//! vkshade's `diffuse + specular` against Cycles' DiffDir × DiffCol +
//! GlossDir × GlossCol, and its `specular` against GlossDir × GlossCol,
//! pooled per light kind and material kind.
//!
//! | compared | tolerance (issue 34) |
//! | --- | --- |
//! | diffuse + specular | median ≤ 0.5%, 99th percentile ≤ 3% |
//! | specular alone | median ≤ 1%, 99th percentile ≤ 5% |
//!
//! The tests print what they measure (`--nocapture`). The others export an
//! animation as a batch (every frame's camera and light against Blender's
//! own evaluation, three frames against their single-frame exports, the
//! batch relit), a scene with an area light, a light with a node tree and
//! an emissive material (one warning each, no traceback), one of the lobes
//! the model approximates (Multiscatter GGX, sheen, clearcoat, textured
//! inputs, Beckmann: one warning each), bad input (one error line, status
//! 2), an orthographic camera, the add-on's operator (its Render menu
//! entry, the settings put back) and the exporter's example.
//!
//! They need Blender 3.4 (`blender` on the PATH, or the program that
//! `VKSHADE_BLENDER` names). Without it each test says so and passes,
//! except with `CI=true`, where it fails (`.ci/run` installs Blender).

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use common::{out_dir, text, vkshade};
use serde_json::{Value, json};
use vkshade::{ExrImage, GBuffer, Rendered, Tolerance, Tonemap};

/// How long one Blender or vkshade run may take before the test calls it
/// hung (a hang check: the runs here take seconds).
const LIMIT: Duration = Duration::from_secs(300);

/// The tolerances of the diffuse cross-check.
const MEDIAN: f64 = 0.01;
const P99: f64 = 0.03;
const BLENDED_SPOT_MEDIAN: f64 = 0.05;
/// The nested spots the exporter writes for one spot with a blend.
const SPOT_STEPS: f64 = 8.0;
/// Cycles against itself (two seeds) must be well under the tolerance.
const NOISE_P99: f64 = 1e-3;

fn root() -> PathBuf {
    common::repo()
}

fn script(name: &str) -> PathBuf {
    root().join("scripts/blender").join(name)
}

/// The Blender to run: `VKSHADE_BLENDER`, else `blender` on the PATH.
/// None (after saying so) where there is none, unless `CI=true`.
fn blender(test: &str) -> Option<PathBuf> {
    let found = match std::env::var_os("VKSHADE_BLENDER") {
        Some(p) => Some(PathBuf::from(p)),
        None => std::env::var_os("PATH").and_then(|path| {
            std::env::split_paths(&path)
                .map(|d| d.join("blender"))
                .find(|p| p.is_file())
        }),
    };
    let found = found.filter(|p| {
        Command::new(p)
            .args(["-b", "--factory-startup", "--version"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success())
    });
    if found.is_none() {
        let why = "Blender is not installed (apt-get install blender, or set VKSHADE_BLENDER)";
        if std::env::var("CI").is_ok_and(|v| v == "true") {
            panic!("{test}: {why}, and CI=true");
        }
        eprintln!("skipped {test}: {why}");
    }
    found
}

/// Runs `cmd` to its end, collecting its output, or kills it (by its PID)
/// and fails after [`LIMIT`].
fn run(mut cmd: Command, what: &str) -> Output {
    let child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{what}: cannot start: {e}"));
    let pid = child.id();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output());
    });
    match rx.recv_timeout(LIMIT) {
        Ok(output) => output.expect("the child's output"),
        Err(_) => {
            // SAFETY: signals the process this test started.
            unsafe { libc::kill(pid as i32, libc::SIGKILL) };
            panic!("{what} did not end within {LIMIT:?}");
        }
    }
}

/// `blender -b --factory-startup [BLEND] -P SCRIPT -- ARGS`.
fn blender_run(exe: &Path, blend: Option<&Path>, script: &Path, args: &[&str]) -> Output {
    let mut cmd = Command::new(exe);
    cmd.args(["-b", "--factory-startup"]);
    if let Some(b) = blend {
        cmd.arg(b);
    }
    cmd.arg("-P").arg(script).arg("--").args(args);
    let what = format!("blender -P {} -- {}", script.display(), args.join(" "));
    let out = run(cmd, &what);
    let (stdout, stderr) = text(&out);
    for (name, s) in [("stdout", &stdout), ("stderr", &stderr)] {
        assert!(
            !s.contains("Traceback"),
            "{what}: a Python traceback on {name}:\n{s}"
        );
    }
    out
}

/// Runs `blender` and fails unless it succeeded.
fn blender_ok(exe: &Path, blend: Option<&Path>, script: &Path, args: &[&str]) -> String {
    let out = blender_run(exe, blend, script, args);
    let (stdout, stderr) = text(&out);
    assert!(
        out.status.success(),
        "blender -P {} -- {}: {:?}\n{stdout}\n{stderr}",
        script.display(),
        args.join(" "),
        out.status
    );
    stdout
}

/// Builds one of cross_check.py's scenes in `dir`, with `extra` arguments.
fn build(exe: &Path, dir: &Path, scene: &str, extra: &[&str]) -> PathBuf {
    let mut args = vec![dir.to_str().unwrap(), scene];
    args.extend_from_slice(extra);
    blender_ok(exe, None, &script("cross_check.py"), &args);
    dir.join(format!("{scene}.blend"))
}

/// Exports `blend` to `out` with the exporter; its stdout.
fn export(exe: &Path, blend: &Path, out: &Path, extra: &[&str]) -> String {
    let mut args = vec![out.to_str().unwrap()];
    args.extend_from_slice(extra);
    blender_ok(exe, Some(blend), &script("vkshade_export.py"), &args)
}

/// The exporter's warning lines.
fn warnings(stdout: &str) -> Vec<&str> {
    stdout
        .lines()
        .filter(|l| l.starts_with("vkshade_export: warning:"))
        .collect()
}

/// A fresh folder for one test's files, kept after it for inspection.
fn fresh(name: &str) -> PathBuf {
    let dir = out_dir().join("blender").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn write_json(path: &Path, value: &Value) {
    std::fs::write(path, serde_json::to_string_pretty(value).unwrap()).unwrap();
}

fn vkshade_ok(dir: &Path, args: &[&str]) -> String {
    let out = vkshade(dir, args);
    let (stdout, stderr) = text(&out);
    assert!(
        out.status.success(),
        "vkshade {}: {:?}\n{stdout}\n{stderr}",
        args.join(" "),
        out.status
    );
    stdout
}

fn exr(path: &Path) -> ExrImage {
    ExrImage::read(path, &Default::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// The RGB pass `name` (`diffuse`, `ViewLayer.DiffDir`) in f64.
fn rgb(img: &ExrImage, name: &str) -> Vec<[f64; 3]> {
    let channel = |c: &str| {
        img.channels
            .get(&format!("{name}.{c}"))
            .unwrap_or_else(|| panic!("no channel {name}.{c}"))
    };
    let (r, g, b) = (channel("R"), channel("G"), channel("B"));
    (0..r.len())
        .map(|i| [r[i] as f64, g[i] as f64, b[i] as f64])
        .collect()
}

fn times(a: &[[f64; 3]], b: &[[f64; 3]]) -> Vec<[f64; 3]> {
    a.iter()
        .zip(b)
        .map(|(x, y)| [x[0] * y[0], x[1] * y[1], x[2] * y[2]])
        .collect()
}

fn plus(a: &[[f64; 3]], b: &[[f64; 3]]) -> Vec<[f64; 3]> {
    a.iter()
        .zip(b)
        .map(|(x, y)| [x[0] + y[0], x[1] + y[1], x[2] + y[2]])
        .collect()
}

/// Cycles' direct diffuse light in a reference render: DiffDir × DiffCol.
fn cycles_diffuse(path: &Path, layer: &str) -> Vec<[f64; 3]> {
    let img = exr(path);
    times(
        &rgb(&img, &format!("{layer}.DiffDir")),
        &rgb(&img, &format!("{layer}.DiffCol")),
    )
}

/// Covered pixels whose eight neighbours are covered by the same material:
/// away from silhouettes, where a pixel's sample could land on either side.
fn interior(g: &GBuffer) -> Vec<bool> {
    let (w, h) = (g.width as i64, g.height as i64);
    (0..g.pixel_count())
        .map(|i| {
            let (x, y) = ((i as i64) % w, (i as i64) / w);
            !g.is_empty_pixel(i)
                && (-1..=1).all(|dy| {
                    (-1..=1).all(|dx| {
                        let (nx, ny) = (x + dx, y + dy);
                        if nx < 0 || ny < 0 || nx >= w || ny >= h {
                            return false;
                        }
                        let j = (ny * w + nx) as usize;
                        !g.is_empty_pixel(j) && g.material[j] == g.material[i]
                    })
                })
        })
        .collect()
}

fn largest(c: &[f64; 3]) -> f64 {
    c[0].max(c[1]).max(c[2])
}

/// `q`-quantile of `v` (sorted in place), by the nearest rank.
fn quantile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// How an image of one light compares with the reference.
#[derive(Debug, Clone, Copy)]
struct Stats {
    /// Pixels compared: lit in either, in the mask.
    lit: usize,
    median: f64,
    p99: f64,
    max: f64,
}

impl std::fmt::Display for Stats {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(
            f,
            "{:5} px  median {:.2e}  p99 {:.2e}  max {:.2e}",
            self.lit, self.median, self.p99, self.max
        )
    }
}

/// The floor of relative differences: 1% of the reference's 99th
/// percentile (largest channel) over the mask.
fn floor(reference: &[[f64; 3]], mask: &[bool]) -> f64 {
    let mut values: Vec<f64> = (0..reference.len())
        .filter(|&i| mask[i])
        .map(|i| largest(&reference[i]))
        .collect();
    0.01 * quantile(&mut values, 0.99)
}

/// Per-pixel relative differences of `test` against `reference` (module
/// docs), over the pixels of `mask` that either lights.
fn differences(test: &[[f64; 3]], reference: &[[f64; 3]], mask: &[bool]) -> Vec<f64> {
    let floor = floor(reference, mask);
    (0..reference.len())
        .filter(|&i| mask[i] && (largest(&reference[i]) > floor || largest(&test[i]) > floor))
        .map(|i| {
            let d = (0..3)
                .map(|c| (test[i][c] - reference[i][c]).abs())
                .fold(0.0, f64::max);
            d / largest(&reference[i]).max(floor)
        })
        .collect()
}

fn stats(test: &[[f64; 3]], reference: &[[f64; 3]], mask: &[bool]) -> Stats {
    let mut d = differences(test, reference, mask);
    assert!(
        !d.is_empty(),
        "no lit pixels: the comparison would prove nothing"
    );
    Stats {
        lit: d.len(),
        median: quantile(&mut d, 0.5),
        p99: quantile(&mut d, 0.99),
        max: quantile(&mut d, 1.0),
    }
}

/// The pixels (at most 10) where `a` and `b` are not the same surface
/// points: coverage, position and normal (and material ID if asked),
/// positions and normals within `tolerance` (relative to the position's
/// size). Two Cycles renders of one frame can differ a little in a normal
/// where a ray meets an edge between triangles: Cycles' threads may build
/// its BVH differently each time.
fn surface_differences(a: &GBuffer, b: &GBuffer, materials: bool, tolerance: f32) -> Vec<usize> {
    assert_eq!((a.width, a.height), (b.width, b.height));
    (0..a.pixel_count())
        .filter(|&i| {
            if a.is_empty_pixel(i) || b.is_empty_pixel(i) {
                return a.is_empty_pixel(i) != b.is_empty_pixel(i);
            }
            let scale = 1.0 + a.position[i].iter().fold(0.0f32, |m, v| m.max(v.abs()));
            (materials && a.material[i] != b.material[i])
                || (0..3).any(|c| {
                    (a.position[i][c] - b.position[i][c]).abs() > tolerance * scale
                        || (a.normal[i][c] - b.normal[i][c]).abs() > tolerance
                })
        })
        .take(10)
        .collect()
}

/// An RGB image as a `Rendered`, empty where `covered` is not, for a PNG.
fn as_rendered(g: &GBuffer, rgb: &[[f64; 3]]) -> Rendered {
    Rendered {
        width: g.width,
        height: g.height,
        rgba: (0..rgb.len())
            .map(|i| {
                let a = if g.is_empty_pixel(i) { 0.0 } else { 1.0 };
                let c = rgb[i].map(|x| (x * a) as f32);
                [c[0], c[1], c[2], a as f32]
            })
            .collect(),
        aovs: None,
        spectrum: None,
    }
}

/// The exported lights standing for the reference light `light` (one, or
/// several nested spots for a spot with a blend), matched by kind and
/// place, not by order.
fn lights_of(scene: &Value, light: &Value) -> Vec<Value> {
    let kind = light["type"].as_str().unwrap();
    let (key, want) = match kind {
        "sun" => ("direction", "directional"),
        "spot" => ("position", "spot"),
        "point" => ("position", "point"),
        other => panic!("no reference lights of kind {other}"),
    };
    let place: Vec<f64> = serde_json::from_value(light[key].clone()).unwrap();
    let found: Vec<Value> = scene["lights"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|l| {
            l["type"] == want && {
                let p: Vec<f64> = serde_json::from_value(l[key].clone()).unwrap();
                p.iter().zip(&place).all(|(a, b)| (a - b).abs() <= 1e-5)
            }
        })
        .cloned()
        .collect();
    assert!(
        !found.is_empty(),
        "no exported light for {light}: {}",
        scene["lights"]
    );
    found
}

/// The scene `scene` with only `lights`, its G-buffer path absolute.
fn scene_with(scene: &Value, lights: Vec<Value>, gbuffer: &Path) -> Value {
    let mut s = scene.clone();
    s["lights"] = Value::Array(lights);
    s["gbuffer"]["exr"] = json!(gbuffer.to_str().unwrap());
    s
}

/// A cross-check's scene built twice with its reference renders (seeds 0
/// and 1) and exported: the folders, the export's stdout and how long
/// Blender took.
struct References {
    dir: PathBuf,
    refs: PathBuf,
    seed1: PathBuf,
    out: PathBuf,
    stdout: String,
    built: std::time::Duration,
}

/// Builds cross_check.py's `scene` in `fresh(name)` with `--references` at
/// seeds 0 and 1 (and `extra`), and exports seed 0's.
fn references(exe: &Path, name: &str, scene: &str, extra: &[&str]) -> References {
    let started = Instant::now();
    let dir = fresh(name);
    let (refs, seed1, out) = (dir.join("cycles"), dir.join("seed1"), dir.join("export"));
    let seeded = |seed| [&["--references", "--seed", seed][..], extra].concat();
    let blend = build(exe, &refs, scene, &seeded("0"));
    build(exe, &seed1, scene, &seeded("1"));
    let built = started.elapsed();
    let stdout = export(exe, &blend, &out, &[]);
    References {
        dir,
        refs,
        seed1,
        out,
        stdout,
        built,
    }
}

/// The reference render of `light`, checked to have seen the same surface
/// points as the exporter's G-buffer `g`, pixel for pixel.
fn reference_render(refs: &Path, light: &Value, layer: &str, g: &GBuffer) -> PathBuf {
    let reference = refs.join(light["exr"].as_str().unwrap());
    let seen = GBuffer::read_exr(&reference, Some(layer)).unwrap();
    // (Its material IDs are all 0: pass indices are the exporter's.)
    let moved = surface_differences(&seen, g, false, 1e-5);
    assert!(
        moved.is_empty(),
        "{}: other surface points in pixels {moved:?}",
        light["name"]
    );
    reference
}

/// Writes `dir/TAG.json`, the exported scene lit by `lights` alone, and its
/// entry of the batch manifest.
fn light_scene(dir: &Path, tag: &str, scene: &Value, lights: Vec<Value>, gbuffer: &Path) -> Value {
    write_json(
        &dir.join(format!("{tag}.json")),
        &scene_with(scene, lights, gbuffer),
    );
    json!({"scene": format!("{tag}.json"), "output": format!("{tag}.exr")})
}

#[test]
fn diffuse_relit_from_a_blender_export_matches_cycles_light_by_light() {
    let Some(exe) = blender("diffuse cross-check") else {
        return;
    };
    let started = Instant::now();
    let References {
        dir,
        refs,
        seed1,
        out,
        stdout,
        built,
    } = references(&exe, "cross-check", "lights", &[]);
    assert!(warnings(&stdout).is_empty(), "{stdout}");

    let listed = read_json(&refs.join("references.json"));
    let layer = listed["layer"].as_str().unwrap().to_string();
    let gbuffer_path = out.join("gbuffer.exr");
    let g = GBuffer::read_exr(&gbuffer_path, Some(&layer)).unwrap();
    let mask = interior(&g);
    let inner = mask.iter().filter(|&&m| m).count();
    assert!(
        inner > g.pixel_count() / 3,
        "{inner} interior pixels of {}",
        g.pixel_count()
    );

    // The reference renders saw the same surface points as the exporter's
    // G-buffer: pixel for pixel, the passes agree.
    let exported = read_json(&out.join("scene.json"));
    let mut manifest = Vec::new();
    let mut cases = Vec::new();
    for light in listed["lights"].as_array().unwrap() {
        let name = light["name"].as_str().unwrap().to_string();
        let reference = reference_render(&refs, light, &layer, &g);
        let lights = lights_of(&exported, light);
        let mut write = |tag: &str, lights: Vec<Value>| {
            manifest.push(light_scene(&dir, tag, &exported, lights, &gbuffer_path));
        };
        write(&name, lights.clone());
        if light["spot_blend"].as_f64().unwrap_or(0.0) > 0.0 {
            // The same spot without its blend: the bound of the staircase.
            assert_eq!(lights.len() as f64, SPOT_STEPS, "{name}: {lights:?}");
            let mut whole = lights[0].clone();
            whole["cone_angle"] = light["spot_size"].clone();
            whole["intensity"] = json!(
                lights
                    .iter()
                    .map(|l| l["intensity"].as_f64().unwrap())
                    .sum::<f64>()
            );
            write(&format!("{name}-unblended"), vec![whole]);
        } else {
            assert_eq!(lights.len(), 1, "{name}: {lights:?}");
        }
        cases.push((name, light.clone(), reference));
    }
    write_json(&dir.join("lights.json"), &Value::Array(manifest));
    let relit_started = Instant::now();
    vkshade_ok(&dir, &["batch", "lights.json", "--aovs"]);
    // And the whole scene, as the docs relight it.
    vkshade_ok(
        &out,
        &[
            "render",
            "scene.json",
            "-o",
            "relit.exr",
            "--aovs",
            "--preview",
            "relit.png",
        ],
    );
    let relit = relit_started.elapsed();

    eprintln!("vkshade's diffuse against Cycles' DiffDir × DiffCol ({inner} interior pixels):");
    let mut total = vec![[0.0; 3]; g.pixel_count()];
    let mut failures = Vec::new();
    for (name, light, reference) in &cases {
        let cycles = cycles_diffuse(reference, &layer);
        total = plus(&total, &cycles);
        let ours = rgb(&exr(&dir.join(format!("{name}.exr"))), "diffuse");
        let s = stats(&ours, &cycles, &mask);
        let noise = stats(
            &cycles_diffuse(&seed1.join(light["exr"].as_str().unwrap()), &layer),
            &cycles,
            &mask,
        );
        let kind = light["type"].as_str().unwrap();
        let blend = light["spot_blend"].as_f64().unwrap_or(0.0);
        eprintln!("  {kind:5} {name:9} blend {blend:.1}: {s};  Cycles, seed 1 against 0: {noise}");
        if s.lit < 300 {
            failures.push(format!("{name}: only {} lit pixels", s.lit));
        }
        if noise.p99 > NOISE_P99 {
            failures.push(format!(
                "{name}: Cycles' noise p99 {:.2e} > {NOISE_P99}",
                noise.p99
            ));
        }
        if blend == 0.0 {
            if s.median > MEDIAN || s.p99 > P99 {
                failures.push(format!(
                    "{name}: {s} (tolerance: median {MEDIAN}, p99 {P99})"
                ));
            }
        } else {
            if s.median > BLENDED_SPOT_MEDIAN {
                failures.push(format!(
                    "{name}: {s} (tolerance: median {BLENDED_SPOT_MEDIAN})"
                ));
            }
            // The staircase's documented bound: nowhere further from
            // Cycles than 1/(2 steps) of the unblended spot's light, but
            // for pixels whose f32 and f64 land on two sides of a step.
            let whole = rgb(&exr(&dir.join(format!("{name}-unblended.exr"))), "diffuse");
            let peak = quantile(
                &mut (0..whole.len())
                    .filter(|&i| mask[i])
                    .map(|i| largest(&whole[i]))
                    .collect::<Vec<_>>(),
                1.0,
            );
            let over: Vec<usize> = (0..whole.len())
                .filter(|&i| mask[i])
                .filter(|&i| {
                    (0..3).any(|c| {
                        (ours[i][c] - cycles[i][c]).abs()
                            > whole[i][c] / (2.0 * SPOT_STEPS) + 1e-5 * peak
                    })
                })
                .collect();
            let largest_step = (0..whole.len())
                .filter(|&i| mask[i] && largest(&whole[i]) > 0.0)
                .map(|i| {
                    (0..3)
                        .map(|c| (ours[i][c] - cycles[i][c]).abs() / whole[i][c].max(1e-12))
                        .fold(0.0, f64::max)
                })
                .fold(0.0, f64::max);
            eprintln!(
                "        largest difference {largest_step:.4} of the unblended spot's light \
                 (bound {:.4}); pixels over it: {}",
                1.0 / (2.0 * SPOT_STEPS),
                over.len()
            );
            if over.len() > 2 {
                failures.push(format!(
                    "{name}: {} pixels beyond 1/{} of the unblended spot: {:?}",
                    over.len(),
                    2.0 * SPOT_STEPS,
                    &over[..over.len().min(10)]
                ));
            }
        }
    }

    // The whole export, every light at once, against the sum of Cycles'.
    let ours = rgb(&exr(&out.join("relit.exr")), "diffuse");
    let all = stats(&ours, &total, &mask);
    eprintln!("  every light at once: {all}");
    if all.median > MEDIAN {
        failures.push(format!("every light at once: {all}"));
    }
    as_rendered(&g, &total)
        .write_png(&out.join("cycles.png"), 0.0, Tonemap::Aces)
        .unwrap();
    eprintln!(
        "  Blender {:.1?} (scenes and {} reference renders, twice), vkshade {relit:.1?}, \
         whole test {:.1?}; images in {}",
        built,
        cases.len(),
        started.elapsed(),
        out.display()
    );
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn an_animation_exports_as_a_batch_whose_frames_are_their_single_frame_exports() {
    let Some(exe) = blender("animation export") else {
        return;
    };
    let dir = fresh("animation");
    let blend = build(&exe, &dir, "animated", &["--resolution", "48x36"]);
    let out = dir.join("frames");
    let stdout = export(&exe, &blend, &out, &["--frames", "1-24"]);
    assert!(warnings(&stdout).is_empty(), "{stdout}");

    // Every frame: the camera and the keyed light where Blender puts them,
    // the light's power converted as for a still.
    let manifest = read_json(&out.join("frames.json"));
    let frames = manifest.as_array().unwrap();
    assert_eq!(frames.len(), 24, "{manifest}");
    let truth = read_json(&dir.join("animation.json"));
    let close = |a: &Value, b: &Value| {
        let (a, b): (Vec<f64>, Vec<f64>) = (
            serde_json::from_value(a.clone()).unwrap(),
            serde_json::from_value(b.clone()).unwrap(),
        );
        a.len() == 3 && a.iter().zip(&b).all(|(x, y)| (x - y).abs() <= 1e-5)
    };
    let mut scenes = BTreeMap::new();
    for (k, entry) in frames.iter().enumerate() {
        let frame = k + 1;
        assert_eq!(entry["scene"], format!("scene_{frame:04}.json"));
        assert_eq!(entry["output"], format!("relit_{frame:04}.exr"));
        let scene = read_json(&out.join(entry["scene"].as_str().unwrap()));
        assert_eq!(scene["gbuffer"]["exr"], format!("gbuffer_{frame:04}.exr"));
        let want = &truth[k];
        assert_eq!(want["frame"], frame);
        assert!(
            close(&scene["camera"]["position"], &want["camera"]),
            "frame {frame}: camera {} where Blender has {}",
            scene["camera"],
            want["camera"]
        );
        let point = scene["lights"]
            .as_array()
            .unwrap()
            .iter()
            .find(|l| l["type"] == "point")
            .unwrap()
            .clone();
        assert!(
            close(&point["position"], &want["light"]),
            "frame {frame}: light {point} where Blender has {}",
            want["light"]
        );
        let power = want["energy"].as_f64().unwrap() / (4.0 * std::f64::consts::PI.powi(2));
        let intensity = point["intensity"].as_f64().unwrap();
        assert!(
            (intensity - power).abs() <= 1e-6 * power,
            "frame {frame}: intensity {intensity}, want {power}"
        );
        scenes.insert(frame, scene);
    }
    assert!(
        !close(
            &scenes[&1]["camera"]["position"],
            &scenes[&24]["camera"]["position"]
        ),
        "the camera does not move: the test would prove nothing"
    );

    let log = vkshade_ok(&out, &["batch", "frames.json", "--aovs", "--json"]);
    let summary: Value = serde_json::from_str(log.lines().last().unwrap()).unwrap();
    assert_eq!(summary["summary"]["rendered"], 24, "{log}");
    assert_eq!(summary["summary"]["failed"], 0, "{log}");

    // Frames exported alone are the batch's frames: the same scene, the
    // same passes, the same relit image.
    for frame in [1usize, 13, 24] {
        let single = dir.join(format!("frame{frame}"));
        export(&exe, &blend, &single, &["--frame", &frame.to_string()]);
        let mut alone = read_json(&single.join("scene.json"));
        assert_eq!(alone["gbuffer"]["exr"], "gbuffer.exr");
        alone["gbuffer"]["exr"] = json!(format!("gbuffer_{frame:04}.exr"));
        assert_eq!(alone, scenes[&frame], "frame {frame}");
        let a = GBuffer::read_exr(&single.join("gbuffer.exr"), Some("ViewLayer")).unwrap();
        let b = GBuffer::read_exr(
            &out.join(format!("gbuffer_{frame:04}.exr")),
            Some("ViewLayer"),
        )
        .unwrap();
        let moved = surface_differences(&a, &b, true, 1e-4);
        assert!(
            moved.is_empty(),
            "frame {frame}: the passes differ in pixels {moved:?}"
        );
        vkshade_ok(
            &single,
            &["render", "scene.json", "-o", "relit.exr", "--aovs"],
        );
        let one = Rendered::read_exr(&single.join("relit.exr")).unwrap();
        let batch = Rendered::read_exr(&out.join(format!("relit_{frame:04}.exr"))).unwrap();
        assert!(one.covered_pixels() > 100, "frame {frame}: nothing covered");
        let report = vkshade::compare_images(&batch, &one, &Tolerance::default()).unwrap();
        assert!(report.matches, "frame {frame}: {report:#?}");
    }
}

#[test]
fn unsupported_lights_and_emission_warn_once_each_and_still_export() {
    let Some(exe) = blender("unsupported items") else {
        return;
    };
    let dir = fresh("unsupported");
    let blend = build(&exe, &dir, "unsupported", &["--resolution", "48x36"]);
    for (out, extra) in [
        (dir.join("still"), vec![]),
        (dir.join("frames"), vec!["--frames", "1-3"]),
    ] {
        let stdout = export(&exe, &blend, &out, &extra);
        let found = warnings(&stdout);
        assert_eq!(found.len(), 3, "{extra:?}: one warning per item:\n{stdout}");
        for (item, about) in [
            ("light 'Panel'", "area light"),
            ("light 'Noded'", "node tree"),
            ("material 'SmallSphere'", "emission"),
        ] {
            assert!(
                found.iter().any(|w| w.contains(item) && w.contains(about)),
                "{extra:?}: no warning about {item}'s {about}:\n{stdout}"
            );
        }
        // What was approximated is still a scene vkshade relights.
        let scene = if extra.is_empty() {
            "scene.json"
        } else {
            "scene_0002.json"
        };
        vkshade_ok(&out, &["render", scene, "-o", "relit.exr"]);
    }
}

#[test]
fn bad_input_is_one_error_line_with_status_2() {
    let Some(exe) = blender("bad input") else {
        return;
    };
    let dir = fresh("bad-input");
    let panoramic = build(
        &exe,
        &dir.join("pano"),
        "panoramic",
        &["--resolution", "16x12"],
    );
    let file = dir.join("a-file");
    std::fs::write(&file, "").unwrap();
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    let cases: Vec<(Option<&Path>, Vec<&str>, &str)> = vec![
        (None, vec![], "missing OUT_DIR"),
        (None, vec![o, "--frames", "5-2"], "ends before it starts"),
        (None, vec![o, "--frames", "1-x"], "expected A-B"),
        (None, vec![o, "--frame"], "--frame needs a value"),
        (None, vec![o, "--spot-steps", "0"], "from 1 to 64"),
        (None, vec![o, "--fast"], "unknown option '--fast'"),
        (
            None,
            vec![o, "--no-render"],
            "export once without --no-render",
        ),
        (None, vec![file.to_str().unwrap()], "is not a folder"),
        (Some(&panoramic), vec![o], "is a panoramic camera"),
    ];
    for (blend, args, message) in cases {
        let got = blender_run(&exe, blend, &script("vkshade_export.py"), &args);
        let (stdout, stderr) = text(&got);
        let errors: Vec<&str> = stderr
            .lines()
            .filter(|l| l.contains("vkshade_export: error:"))
            .collect();
        assert_eq!(got.status.code(), Some(2), "{args:?}: {stdout}\n{stderr}");
        assert_eq!(errors.len(), 1, "{args:?}: {stderr}");
        assert!(errors[0].contains(message), "{args:?}: {stderr}");
        assert!(
            !out.exists(),
            "{args:?}: OUT_DIR was made for a refused export"
        );
    }
}

#[test]
fn the_exporter_example_is_what_its_script_and_the_exporter_make() {
    let Some(exe) = blender("exporter example") else {
        return;
    };
    let example = root().join("examples/blender/exporter");
    let dir = fresh("example");
    blender_ok(
        &exe,
        None,
        &example.join("build_scene.py"),
        &[dir.join("example.blend").to_str().unwrap()],
    );
    let out = dir.join("out");
    let started = Instant::now();
    export(&exe, &dir.join("example.blend"), &out, &[]);
    eprintln!("the exporter took {:.1?} on the example", started.elapsed());
    assert_eq!(
        read_json(&out.join("scene.json")),
        read_json(&example.join("scene.json")),
        "examples/blender/exporter/scene.json is out of date"
    );
    // Cycles on another CPU may round a position differently; the pixels
    // must be the same surface points.
    let ours = GBuffer::read_exr(&out.join("gbuffer.exr"), Some("ViewLayer")).unwrap();
    let committed = GBuffer::read_exr(&example.join("gbuffer.exr"), Some("ViewLayer")).unwrap();
    let moved = surface_differences(&ours, &committed, true, 1e-3);
    assert!(
        moved.is_empty(),
        "examples/blender/exporter/gbuffer.exr is out of date: pixels {moved:?} differ"
    );
}

#[test]
fn the_add_on_exports_from_its_render_menu_and_leaves_the_settings_as_they_were() {
    let Some(exe) = blender("add-on") else {
        return;
    };
    let dir = fresh("add-on");
    build(&exe, &dir, "addon", &["--resolution", "32x24"]);
    let record = read_json(&dir.join("addon.json"));
    assert_eq!(record["menu_entry"], true, "no entry in Render: {record}");
    assert_eq!(record["result"], json!(["FINISHED"]), "{record}");
    assert_eq!(
        record["changed"],
        json!([]),
        "settings left changed: {record}"
    );
    // The export saw the user's world, which the passes are rendered
    // without, and relit it as the ambient term.
    let scene = read_json(&dir.join("addon/scene.json"));
    assert_eq!(
        scene["ambient"],
        json!([0.02, 0.03, 0.05]),
        "{}",
        scene["ambient"]
    );
    assert!(dir.join("addon/gbuffer.exr").is_file());
}

/// The material IDs the exporter reported (`1 'BigSphere', 2 'Box', ...`).
fn pass_indices(stdout: &str) -> BTreeMap<String, u32> {
    let line = stdout
        .lines()
        .find(|l| l.contains("materials by pass index"))
        .unwrap_or_else(|| panic!("no material table in {stdout}"));
    let list = line.split("): ").nth(1).unwrap();
    list.split(", ")
        .map(|entry| {
            let (index, name) = entry.split_once(' ').unwrap();
            (name.trim_matches('\'').to_string(), index.parse().unwrap())
        })
        .collect()
}

/// A picture of the relative differences `d` (module docs) of the pixels of
/// `mask`, on a log scale from 1e-7 (black) through blue, green and
/// yellow to 1e-1 and more (red); grey where the mask is not (silhouettes,
/// unlit pixels), black where nothing is covered.
fn heat_map(g: &GBuffer, test: &[[f64; 3]], reference: &[[f64; 3]], mask: &[bool]) -> Rendered {
    let floor = floor(reference, mask);
    const RAMP: [[f64; 3]; 5] = [
        [0.0, 0.0, 0.0],
        [0.1, 0.2, 0.9],
        [0.1, 0.8, 0.3],
        [1.0, 0.9, 0.1],
        [0.9, 0.1, 0.1],
    ];
    // The PNG is sRGB-encoded from linear values: these are the ramp's.
    let linear = |c: f64| {
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    let rgb: Vec<[f64; 3]> = (0..reference.len())
        .map(|i| {
            let lit = largest(&reference[i]) > floor || largest(&test[i]) > floor;
            if !mask[i] || !lit {
                return [0.02; 3];
            }
            let d = (0..3)
                .map(|c| (test[i][c] - reference[i][c]).abs())
                .fold(0.0, f64::max)
                / largest(&reference[i]).max(floor);
            let t = ((d.max(1e-12).log10() + 7.0) / 6.0).clamp(0.0, 1.0) * 4.0;
            let (k, f) = ((t.floor() as usize).min(3), t - t.floor().min(3.0));
            let c = |j: usize| RAMP[k][j] + (RAMP[k + 1][j] - RAMP[k][j]) * f;
            [linear(c(0)), linear(c(1)), linear(c(2))]
        })
        .collect();
    as_rendered(g, &rgb)
}

/// The tolerances of the material cross-check (issue 34): diffuse +
/// specular against Cycles' diffuse + glossy, and the specular alone.
const TOTAL_MEDIAN: f64 = 0.005;
const TOTAL_P99: f64 = 0.03;
const GLOSSY_MEDIAN: f64 = 0.01;
const GLOSSY_P99: f64 = 0.05;

/// Median, 99th percentile and largest of pooled differences.
fn pooled(d: &mut [f64]) -> (usize, f64, f64, f64) {
    if d.is_empty() {
        return (0, f64::NAN, f64::NAN, f64::NAN);
    }
    (
        d.len(),
        quantile(d, 0.5),
        quantile(d, 0.99),
        quantile(d, 1.0),
    )
}

/// The `materials` scene of cross_check.py: Principled BSDFs (a
/// dielectric, a tinted one, a metal and a half metal), a Glossy BSDF
/// alone and one mixed with a Diffuse BSDF, and a Diffuse BSDF, GGX of
/// roughness 0.25 to 0.6, under three point lights, a sun and two spots
/// of blend 0. Each light alone: vkshade's `diffuse + specular` against
/// Cycles' DiffDir × DiffCol + GlossDir × GlossCol, and `specular` against
/// GlossDir × GlossCol, pooled per light kind and material kind over the
/// pixels away from silhouettes (the metric of the diffuse cross-check,
/// each light's floor taken over the material kind's pixels).
#[test]
fn principled_and_glossy_materials_relit_from_a_blender_export_match_cycles() {
    let Some(exe) = blender("material cross-check") else {
        return;
    };
    let started = Instant::now();
    let References {
        dir,
        refs,
        seed1,
        out,
        stdout,
        built,
    } = references(&exe, "materials", "materials", &["--resolution", "320x240"]);
    assert!(warnings(&stdout).is_empty(), "{stdout}");
    let ids = pass_indices(&stdout);
    let kinds: BTreeMap<String, String> =
        serde_json::from_value(read_json(&refs.join("materials.json"))).unwrap();
    let exported = read_json(&out.join("scene.json"));
    assert_eq!(exported["specular_model"], "ggx", "{exported}");
    for (name, kind) in &kinds {
        let material = &exported["materials"][ids[name] as usize];
        let principled = material.get("principled").is_some();
        assert_eq!(
            principled,
            !matches!(kind.as_str(), "glossy" | "diffuse"),
            "{name} ({kind}): {material}"
        );
    }

    let listed = read_json(&refs.join("references.json"));
    let layer = listed["layer"].as_str().unwrap().to_string();
    let gbuffer_path = out.join("gbuffer.exr");
    let g = GBuffer::read_exr(&gbuffer_path, Some(&layer)).unwrap();
    let mask = interior(&g);
    let of_kind = |kind: &str| -> Vec<bool> {
        let wanted: Vec<u32> = kinds
            .iter()
            .filter(|(_, k)| *k == kind)
            .map(|(name, _)| ids[name])
            .collect();
        (0..g.pixel_count())
            .map(|i| mask[i] && wanted.contains(&g.material[i]))
            .collect()
    };
    let material_kinds: Vec<String> = {
        let mut k: Vec<String> = kinds.values().cloned().collect();
        k.sort();
        k.dedup();
        k
    };

    let mut manifest = Vec::new();
    let mut cases = Vec::new();
    for light in listed["lights"].as_array().unwrap() {
        let name = light["name"].as_str().unwrap().to_string();
        let reference = reference_render(&refs, light, &layer, &g);
        let lights = lights_of(&exported, light);
        assert_eq!(lights.len(), 1, "{name}: {lights:?}");
        manifest.push(light_scene(&dir, &name, &exported, lights, &gbuffer_path));
        cases.push((name, light.clone(), reference));
    }
    write_json(&dir.join("lights.json"), &Value::Array(manifest));
    let relit_started = Instant::now();
    vkshade_ok(&dir, &["batch", "lights.json", "--aovs"]);
    vkshade_ok(&out, &["render", "scene.json", "-o", "relit.exr", "--aovs"]);
    let relit = relit_started.elapsed();

    let cycles_glossy = |path: &Path| {
        let img = exr(path);
        times(
            &rgb(&img, &format!("{layer}.GlossDir")),
            &rgb(&img, &format!("{layer}.GlossCol")),
        )
    };
    // (light kind, material kind) -> (total, glossy) differences, pooled
    // over the lights of the kind.
    let mut cells: BTreeMap<(String, String), (Vec<f64>, Vec<f64>)> = BTreeMap::new();
    let (mut all_cycles, mut failures) = (vec![[0.0; 3]; g.pixel_count()], Vec::new());
    for (name, light, reference) in &cases {
        let (diffuse, glossy) = (cycles_diffuse(reference, &layer), cycles_glossy(reference));
        let cycles = plus(&diffuse, &glossy);
        all_cycles = plus(&all_cycles, &cycles);
        let img = exr(&dir.join(format!("{name}.exr")));
        let (ours_d, ours_s) = (rgb(&img, "diffuse"), rgb(&img, "specular"));
        let ours = plus(&ours_d, &ours_s);
        let again = seed1.join(light["exr"].as_str().unwrap());
        let noise = stats(
            &plus(&cycles_diffuse(&again, &layer), &cycles_glossy(&again)),
            &cycles,
            &mask,
        );
        if noise.p99 > NOISE_P99 {
            failures.push(format!("{name}: Cycles' noise {noise} (p99 ≤ {NOISE_P99})"));
        }
        let kind = match light["type"].as_str().unwrap() {
            "spot" => "spot, blend 0",
            other => other,
        };
        for material in &material_kinds {
            let m = of_kind(material);
            let cell = cells
                .entry((kind.to_string(), material.clone()))
                .or_default();
            if m.iter().any(|&x| x) {
                cell.0.extend(differences(&ours, &cycles, &m));
                if material != "diffuse" {
                    cell.1.extend(differences(&ours_s, &glossy, &m));
                }
            }
        }
        eprintln!("  {kind:13} {name:9} Cycles, seed 1 against 0: {noise}");
    }

    eprintln!(
        "vkshade's diffuse + specular against Cycles' DiffDir × DiffCol + GlossDir × GlossCol \
         ({} interior pixels of {}):",
        mask.iter().filter(|&&m| m).count(),
        g.pixel_count()
    );
    eprintln!(
        "  | light | material | pixels | total: median | p99 | largest | glossy: median | p99 | largest |"
    );
    for ((light, material), (total, glossy)) in &mut cells {
        let (n, median, p99, max) = pooled(total);
        let (gn, gmedian, gp99, gmax) = pooled(glossy);
        let glossy_text = if gn == 0 {
            "- | - | -".to_string()
        } else {
            format!("{gmedian:.2e} | {gp99:.2e} | {gmax:.2e}")
        };
        eprintln!(
            "  | {light} | {material} | {n} | {median:.2e} | {p99:.2e} | {max:.2e} | {glossy_text} |"
        );
        if n < 100 {
            failures.push(format!("{light}, {material}: only {n} lit pixels"));
        }
        if median > TOTAL_MEDIAN || p99 > TOTAL_P99 {
            failures.push(format!(
                "{light}, {material}: total median {median:.2e}, p99 {p99:.2e} \
                 (tolerance: {TOTAL_MEDIAN}, {TOTAL_P99})"
            ));
        }
        if gn > 0 && (gmedian > GLOSSY_MEDIAN || gp99 > GLOSSY_P99) {
            failures.push(format!(
                "{light}, {material}: glossy median {gmedian:.2e}, p99 {gp99:.2e} \
                 (tolerance: {GLOSSY_MEDIAN}, {GLOSSY_P99})"
            ));
        }
        if material != "diffuse" && gn < 100 {
            failures.push(format!(
                "{light}, {material}: only {gn} pixels lit by the glossy lobe"
            ));
        }
    }

    // The whole export, every light at once, against the sum of Cycles'.
    let img = exr(&out.join("relit.exr"));
    let ours = plus(&rgb(&img, "diffuse"), &rgb(&img, "specular"));
    let all = stats(&ours, &all_cycles, &mask);
    eprintln!("  every light at once: {all}");
    if all.median > TOTAL_MEDIAN || all.p99 > TOTAL_P99 {
        failures.push(format!("every light at once: {all}"));
    }
    // Side by side (docs/blender.md#the-cross-check): vkshade, Cycles and
    // their difference.
    as_rendered(&g, &ours)
        .write_png(&out.join("vkshade.png"), -1.0, Tonemap::Aces)
        .unwrap();
    as_rendered(&g, &all_cycles)
        .write_png(&out.join("cycles.png"), -1.0, Tonemap::Aces)
        .unwrap();
    heat_map(&g, &ours, &all_cycles, &mask)
        .write_png(&out.join("difference.png"), 0.0, Tonemap::Clamp)
        .unwrap();
    eprintln!(
        "  Blender {built:.1?} (scenes and {} reference renders, twice), vkshade {relit:.1?}, \
         whole test {:.1?}; images in {}",
        cases.len(),
        started.elapsed(),
        out.display()
    );
    assert!(failures.is_empty(), "{failures:#?}");
}

/// What the model approximates is one warning each, saying why: a
/// Principled BSDF with Multiscatter GGX, sheen or clearcoat, a texture
/// on Roughness or on a metal's Base Color, a Beckmann Glossy BSDF; and
/// the scene still relights.
#[test]
fn approximated_lobes_warn_once_each_with_the_reason_and_still_export() {
    let Some(exe) = blender("approximated lobes") else {
        return;
    };
    let dir = fresh("lobes");
    let blend = build(&exe, &dir, "lobes", &["--resolution", "48x36"]);
    let out = dir.join("out");
    let stdout = export(&exe, &blend, &out, &[]);
    let found = warnings(&stdout);
    for (item, about) in [
        ("material 'Multiscatter'", "random walk"),
        ("material 'Sheen'", "sheen is not shaded"),
        ("material 'Clearcoat'", "clearcoat"),
        ("material 'RoughTexture'", "Roughness is fed by other nodes"),
        ("material 'MetalTexture'", "DiffCol pass carries it"),
        (
            "material 'Beckmann'",
            "Beckmann distribution is relit as GGX",
        ),
    ] {
        let matching: Vec<&&str> = found
            .iter()
            .filter(|w| w.contains(item) && w.contains(about))
            .collect();
        assert_eq!(
            matching.len(),
            1,
            "one warning about {item}'s {about}:\n{stdout}"
        );
    }
    assert_eq!(found.len(), 6, "one warning per item:\n{stdout}");
    let scene = read_json(&out.join("scene.json"));
    assert_eq!(scene["specular_model"], "ggx");
    let ids = pass_indices(&stdout);
    // Clearcoat adds its closure's weight to GlossCol: ks takes it out.
    let clearcoat = &scene["materials"][ids["Clearcoat"] as usize];
    assert_eq!(clearcoat["ks"], json!(0.5), "{clearcoat}");
    vkshade_ok(&out, &["render", "scene.json", "-o", "relit.exr"]);
}

#[test]
fn an_orthographic_camera_exports_as_its_view_direction() {
    let Some(exe) = blender("orthographic camera") else {
        return;
    };
    let dir = fresh("orthographic");
    let blend = build(&exe, &dir, "orthographic", &["--resolution", "48x36"]);
    let out = dir.join("out");
    export(&exe, &blend, &out, &[]);
    let scene = read_json(&out.join("scene.json"));
    assert!(
        scene["camera"].get("position").is_none(),
        "{}",
        scene["camera"]
    );
    // cross_check.py aims it from (6.5, -6, 4.6) at (0, 0, 0.7).
    let (from, to) = ([6.5, -6.0, 4.6], [0.0, 0.0, 0.7]);
    let d: Vec<f64> = (0..3).map(|i| to[i] - from[i]).collect();
    let length = d.iter().map(|x| x * x).sum::<f64>().sqrt();
    let direction: Vec<f64> = serde_json::from_value(scene["camera"]["direction"].clone()).unwrap();
    for i in 0..3 {
        assert!(
            (direction[i] - d[i] / length).abs() < 1e-6,
            "{direction:?} against {d:?}"
        );
    }
    vkshade_ok(&out, &["render", "scene.json", "-o", "relit.exr"]);
    let relit = Rendered::read_exr(&out.join("relit.exr")).unwrap();
    assert!(
        relit.covered_pixels() > 500,
        "{} covered",
        relit.covered_pixels()
    );
}
