//! Helpers shared by the integration tests: scenes built in code, one GPU
//! context per test binary (validation on), and the oracle check.
#![allow(dead_code)] // each test binary uses a different subset

pub mod bad_files;
pub mod colors;
pub mod gbuffer_files;
pub mod spectral;

use std::path::{Path, PathBuf};
use std::process::Output;
use std::sync::{Arc, Mutex, OnceLock};

use glam::DVec3;
use vkshade::GBuffer;
use vkshade::{
    Camera, Falloff, GBufferSource, Light, LightKind, Material, Procedural, Scene, SpecularModel,
};
use vkshade::{CompareReport, HeaderInfo, Rendered, Tolerance};
use vkshade::{Context, ContextOptions, GpuShader, RenderOptions};

static SHADER: OnceLock<Mutex<Option<GpuShader>>> = OnceLock::new();

/// The test binary's one shader, on the default device with validation.
/// It is dropped when the binary exits, and the teardown is checked too:
/// no validation message, no Vulkan object left alive.
pub fn with_gpu<R>(f: impl FnOnce(&mut GpuShader) -> R) -> R {
    let shader = SHADER.get_or_init(|| {
        let options = ContextOptions {
            device: std::env::var("VKSHADE_DEVICE").ok(),
            validation: true,
            force_staging: false,
            ..ContextOptions::default()
        };
        let ctx: Arc<Context> =
            Context::new(&options).expect("a Vulkan device with the validation layer");
        let shader = GpuShader::new(&ctx).expect("the shading pipeline");
        // SAFETY: registering a plain `extern "C"` function.
        unsafe { libc::atexit(teardown) };
        Mutex::new(Some(shader))
    });
    let mut guard = shader.lock().unwrap_or_else(|p| p.into_inner());
    f(guard.as_mut().expect("the shader lives until exit"))
}

extern "C" fn teardown() {
    let Some(slot) = SHADER.get() else { return };
    let Some(shader) = slot.lock().unwrap_or_else(|p| p.into_inner()).take() else {
        return;
    };
    let ctx = shader.context().clone();
    drop(shader);
    let (live, messages) = (ctx.live_objects(), ctx.validation_messages());
    let log = ctx.validation_log();
    drop(ctx);
    if live != 0 || messages != 0 {
        eprintln!(
            "teardown of the test shader: {live} Vulkan objects left alive, \
             {messages} validation messages: {log:#?}"
        );
        // SAFETY: ends the process with a failing status, as a failed test.
        unsafe { libc::_exit(101) };
    }
}

pub fn render_gpu_with(scene: &Scene, g: &GBuffer, options: &RenderOptions) -> Rendered {
    render_gpu_stats(scene, g, options).0
}

pub fn render_gpu_stats(
    scene: &Scene,
    g: &GBuffer,
    options: &RenderOptions,
) -> (Rendered, vkshade::FrameStats) {
    with_gpu(|shader| {
        let result = shader.render(scene, g, options).expect("GPU render");
        assert_eq!(
            shader.context().validation_messages(),
            0,
            "validation messages were reported: {:#?}",
            shader.context().validation_log()
        );
        result
    })
}

pub fn render_gpu(scene: &Scene, g: &GBuffer) -> Rendered {
    render_gpu_with(
        scene,
        g,
        &RenderOptions {
            aovs: true,
            ..RenderOptions::default()
        },
    )
}

pub fn default_material() -> Material {
    Material::default()
}

pub fn perspective() -> Camera {
    Camera::Perspective {
        position: DVec3::new(0.0, 2.6, 7.8),
    }
}

/// A scene over the `demo` preset at `w`×`h`, with the given lights.
pub fn scene_with(lights: Vec<Light>, camera: Camera, w: u32, h: u32) -> Scene {
    Scene {
        camera,
        ambient: DVec3::splat(0.02),
        background: DVec3::new(0.1, 0.2, 0.3),
        specular_model: SpecularModel::Phong,
        materials: vec![
            Material {
                diffuse: DVec3::new(0.6, 0.6, 0.6),
                exponent: 16.0,
                ks: 0.5,
                ..Material::default()
            },
            Material {
                diffuse: DVec3::new(0.9, 0.2, 0.1),
                exponent: 64.0,
                ..Material::default()
            },
            Material {
                diffuse: DVec3::new(0.1, 0.5, 0.9),
                exponent: 500.0,
                ..Material::default()
            },
            Material {
                diffuse: DVec3::new(0.8, 0.7, 0.2),
                specular: DVec3::new(1.0, 0.8, 0.5),
                exponent: 1.0,
                ..Material::default()
            },
            Material {
                exponent: 0.0,
                ks: 0.1,
                ..Material::default()
            },
            Material {
                ka: 3.0,
                kd: 0.5,
                ks: 2.0,
                ambient: DVec3::new(0.5, 1.0, 2.0),
                ..Material::default()
            },
        ],
        lights,
        gbuffer: GBufferSource::Procedural(Procedural {
            preset: vkshade::Preset::Demo,
            width: w,
            height: h,
            look_at: DVec3::new(0.0, 0.6, 0.0),
            fov_deg: 45.0,
            view_height: 7.0,
            center: DVec3::new(0.0, 0.6, 0.0),
        }),
        label: "<test>".into(),
        spectral: None,
    }
}

pub fn small_scene(lights: Vec<Light>) -> Scene {
    scene_with(lights, perspective(), 96, 64)
}

pub fn gbuffer_of(scene: &Scene) -> GBuffer {
    GBuffer::for_scene(scene).expect("G-buffer")
}

pub fn point(position: [f64; 3], color: [f64; 3]) -> Light {
    Light {
        kind: LightKind::Point {
            position: DVec3::from(position),
        },
        color: DVec3::from(color),
        range: None,
        falloff: Falloff::None,
    }
}

pub fn directional(direction: [f64; 3], color: [f64; 3]) -> Light {
    Light {
        kind: LightKind::Directional {
            direction: DVec3::from(direction).normalize(),
        },
        color: DVec3::from(color),
        range: None,
        falloff: Falloff::None,
    }
}

pub fn spot(
    position: [f64; 3],
    direction: [f64; 3],
    cone_angle_deg: f64,
    exponent: f64,
    color: [f64; 3],
) -> Light {
    Light {
        kind: LightKind::Spot {
            position: DVec3::from(position),
            direction: DVec3::from(direction).normalize(),
            cone_angle_deg,
            exponent,
        },
        color: DVec3::from(color),
        range: None,
        falloff: Falloff::None,
    }
}

pub fn out_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("vkshade-tests");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Renders on the GPU and the oracle and asserts docs/model.md's precision
/// rule, and that the image is not trivially empty or black. On failure
/// the actual, expected and diff images are written for inspection.
pub fn assert_gpu_matches_oracle(name: &str, scene: &Scene) -> (Rendered, Rendered) {
    let g = gbuffer_of(scene);
    assert_gpu_matches_oracle_on(name, scene, &g)
}

pub fn assert_gpu_matches_oracle_on(
    name: &str,
    scene: &Scene,
    g: &GBuffer,
) -> (Rendered, Rendered) {
    let gpu = render_gpu(scene, g);
    let cpu = vkshade::render_oracle(scene, g, true).unwrap();
    let report = check(&gpu, &cpu, scene);
    if !report.matches {
        let dir = out_dir();
        let info = HeaderInfo {
            device: "test".into(),
            scene: name.into(),
            max_exponent: scene.max_exponent(),
        };
        gpu.write_exr(
            &dir.join(format!("{name}-actual.exr")),
            &info,
            &vkshade::ExrOutput {
                half: false,
                ..Default::default()
            },
        )
        .unwrap();
        cpu.write_exr(
            &dir.join(format!("{name}-expected.exr")),
            &info,
            &vkshade::ExrOutput {
                half: false,
                ..Default::default()
            },
        )
        .unwrap();
        let diff = difference(&gpu, &cpu);
        diff.write_exr(
            &dir.join(format!("{name}-diff.exr")),
            &info,
            &vkshade::ExrOutput {
                half: false,
                ..Default::default()
            },
        )
        .unwrap();
        panic!(
            "{name}: GPU differs from the oracle: {report:#?}\nimages in {}",
            dir.display()
        );
    }
    let covered = cpu.covered_pixels();
    assert!(
        covered > 0,
        "{name}: no covered pixels, the test would prove nothing"
    );
    (gpu, cpu)
}

/// `gpu` against `cpu` under the precision rule for `scene`.
pub fn check(gpu: &Rendered, cpu: &Rendered, scene: &Scene) -> CompareReport {
    vkshade::compare_images(gpu, cpu, &Tolerance::for_scene(scene)).expect("images of one size")
}

/// `|a - b|` per channel, alpha 1, for looking at where two images differ.
pub fn difference(a: &Rendered, b: &Rendered) -> Rendered {
    let rgba = a
        .rgba
        .iter()
        .zip(&b.rgba)
        .map(|(p, q)| {
            [
                (p[0] - q[0]).abs(),
                (p[1] - q[1]).abs(),
                (p[2] - q[2]).abs(),
                1.0,
            ]
        })
        .collect();
    Rendered {
        rgba,
        aovs: None,
        spectrum: None,
        ..a.clone()
    }
}

/// The largest colour channel of the covered pixels.
pub fn peak(img: &Rendered) -> f32 {
    img.rgba
        .iter()
        .filter(|p| p[3] > 0.0)
        .flat_map(|p| p[..3].iter().copied())
        .fold(0.0, f32::max)
}

/// Light sum (diffuse + specular) of pixel `i`, from the AOVs.
pub fn lit(img: &Rendered, i: usize) -> [f32; 3] {
    let a = img.aovs.as_ref().expect("AOVs");
    [0, 1, 2].map(|c| a.diffuse[i][c] + a.specular[i][c])
}

pub fn exr_gbuffer(g: &GBuffer, name: &str) -> PathBuf {
    let path = out_dir().join(name);
    g.write_exr(&path, &Default::default()).unwrap();
    path
}

/// The names of the files in `dir`, sorted: what a command left there.
pub fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

pub fn code(o: &Output) -> i32 {
    o.status.code().expect("exited normally, not by a signal")
}

/// stdout and stderr.
pub fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// The lights of a generated set over the demo preset's volume, with
/// luminance in [0.01, 0.05]; `extra` adds JSON fields (`, "range": [1, 2]`).
pub fn light_set(kind: &str, count: u64, seed: u64, bottom: f64, extra: &str) -> Vec<Light> {
    let json = format!(
        r#"{{"kind": "{kind}", "count": {count}, "seed": {seed},
            "bounds": {{"min": [-5, {bottom}, -5], "max": [5, 3, 5]}}, "luminance": [0.01, 0.05] {extra}}}"#
    );
    generated_lights(&json)
}

/// The lights the light set `json` (a scene file's `light_sets` entry)
/// generates.
pub fn generated_lights(json: &str) -> Vec<Light> {
    let scene = format!(
        r#"{{"camera": {{"position": [0, 2.6, 7.8]}}, "materials": [{{}}], "light_sets": [{json}],
            "gbuffer": {{"procedural": {{"preset": "demo", "width": 1, "height": 1}}}}}}"#
    );
    Scene::parse(&scene, "light set", Path::new("."))
        .expect("a light set")
        .lights
}

/// The channels of a Blender-layout G-buffer for view layer `layer` with
/// per-pixel colours (as the procedural demo paints them), in the file's
/// (alphabetical) order, spelled out as docs/scene-format.md names them.
pub fn blender_names(layer: &str) -> Vec<String> {
    [
        "DiffCol.B",
        "DiffCol.G",
        "DiffCol.R",
        "GlossCol.B",
        "GlossCol.G",
        "GlossCol.R",
        "IndexMA.X",
        "Normal.X",
        "Normal.Y",
        "Normal.Z",
        "Position.X",
        "Position.Y",
        "Position.Z",
    ]
    .iter()
    .map(|c| format!("{layer}.{c}"))
    .collect()
}

/// Waits for `child`, killing it (and failing with `what` and its output)
/// if it has not ended within `limit`: a hang check, not a measurement.
pub fn wait_at_most(
    mut child: std::process::Child,
    limit: std::time::Duration,
    what: &str,
) -> Output {
    let start = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > limit {
            let _ = child.kill();
            let o = child.wait_with_output().unwrap();
            panic!("{what} within {limit:?}: {:?}", text(&o));
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// Whether the tests' device is a CPU one (lavapipe or alike). Tests that
/// rely on a CPU device's speed (a frame that takes seconds, so that a
/// signal or a timeout lands while it shades) call this and skip, saying
/// so, on any other device: a GPU finishes their frames in milliseconds.
pub fn slow_enough_for(test: &str) -> bool {
    let devices = vkshade::list_devices().unwrap_or_default();
    let chosen = vkshade::choose_device(&devices, std::env::var("VKSHADE_DEVICE").ok().as_deref());
    let cpu = chosen.is_ok_and(|i| devices[i].device_type == vkshade::DeviceType::Cpu);
    if !cpu {
        eprintln!("skipped {test}: it relies on a CPU Vulkan device's speed");
    }
    cpu
}

/// The heat maps' colours as docs/cli.md states them, written out here
/// rather than taken from vkshade, so that the PNGs are checked against
/// the published colormap.
pub mod heatmap {
    /// Empty pixels are black.
    pub const EMPTY: [u8; 3] = [0, 0, 0];
    /// Pixels that are not finite are white, which Turbo never is.
    pub const NON_FINITE: [u8; 3] = [255, 255, 255];

    /// Google's Turbo colormap in its published degree-6 polynomial fit
    /// (Ruofei Du, 2019), `t` in [0, 1], rounded to 8 bits.
    pub fn turbo(t: f32) -> [u8; 3] {
        let x = f64::from(t.clamp(0.0, 1.0));
        let channel = |c: [f64; 6]| {
            let v = c.iter().rev().fold(0.0, |acc, k| acc * x + k);
            (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8
        };
        [
            channel([
                0.13572138,
                4.61539260,
                -42.66032258,
                132.13108234,
                -152.94239396,
                59.28637943,
            ]),
            channel([
                0.09140261,
                2.19418839,
                4.84296658,
                -14.18503333,
                4.27729857,
                2.82956604,
            ]),
            channel([
                0.10667330,
                12.64194608,
                -60.58204836,
                110.36276771,
                -89.90310912,
                27.34824973,
            ]),
        ]
    }
}

/// GitHub's anchors for the headings of a Markdown file: lower case,
/// everything but letters, digits, spaces, `-` and `_` dropped, spaces
/// made `-`, and `-1`, `-2` … after repeats.
pub fn anchors(markdown: &str) -> std::collections::BTreeSet<String> {
    let mut seen = std::collections::BTreeSet::new();
    let mut fenced = false;
    for line in markdown.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
        }
        if fenced || !line.starts_with('#') {
            continue;
        }
        let heading = line.trim_start_matches('#').trim();
        let slug: String = heading
            .to_lowercase()
            .chars()
            .filter(|c| c.is_alphanumeric() || matches!(c, ' ' | '-' | '_'))
            .map(|c| if c == ' ' { '-' } else { c })
            .collect();
        let mut unique = slug.clone();
        let mut n = 0;
        while seen.contains(&unique) {
            n += 1;
            unique = format!("{slug}-{n}");
        }
        seen.insert(unique);
    }
    seen
}

/// A scene with lights of every kind over a small demo G-buffer, for
/// command-line tests.
pub const SCENE: &str = r#"{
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
