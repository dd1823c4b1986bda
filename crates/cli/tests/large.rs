//! Frames beyond the device's limits: an 8192×8192 frame with 4,096
//! ranged lights, shaded in bands, checked against the oracle on the rows
//! at band edges. It takes minutes on lavapipe, so it is ignored by
//! default: `cargo test --release --test large -- --ignored --nocapture`
//! runs it and prints the time and memory it took.

mod common;

use std::path::Path;

use common::{code, gbuffer_of, light_set, perspective, scene_with, text, vkshade};
use vkshade::GBuffer;
use vkshade::Scene;
use vkshade::{Rendered, Tolerance};

/// `rows` of the whole-frame image `img`.
fn rows_of(img: &[[f32; 4]], width: u32, rows: std::ops::Range<u32>) -> Vec<[f32; 4]> {
    img[(rows.start * width) as usize..(rows.end * width) as usize].to_vec()
}

fn assert_rows_match(scene: &Scene, g: &GBuffer, gpu: &[[f32; 4]], rows: std::ops::Range<u32>) {
    let band = g.rows(rows.start, rows.end - rows.start).unwrap();
    let cpu = vkshade::render_oracle(scene, &band, false).unwrap();
    let part = rows_of(gpu, g.width, rows.clone());
    let part = Rendered {
        width: g.width,
        height: cpu.height,
        rgba: part,
        aovs: None,
        spectrum: None,
    };
    let report = vkshade::compare_images(&part, &cpu, &Tolerance::for_scene(scene)).unwrap();
    assert!(report.matches, "rows {rows:?}: {report:#?}");
}

/// The oracle shades each pixel on its own, so rows of a G-buffer shaded
/// alone are those rows of the whole frame: how the large frames below
/// are checked on a few rows.
#[test]
fn oracle_rows_are_the_rows_of_the_whole_frame() {
    let lights = light_set("point", 40, 2, 0.2, r#", "range": [0.5, 2.5]"#);
    let s = scene_with(lights, perspective(), 50, 30);
    let g = gbuffer_of(&s);
    let whole: Rendered = vkshade::render_oracle(&s, &g, true).unwrap();
    let part = vkshade::render_oracle(&s, &g.rows(7, 12).unwrap(), true).unwrap();
    assert_eq!((part.width, part.height), (50, 12));
    assert_eq!(part.rgba, rows_of(&whole.rgba, 50, 7..19));
    let a = part.aovs.unwrap();
    assert_eq!(
        a.lightcount[..],
        whole.aovs.unwrap().lightcount[7 * 50..19 * 50]
    );
}

/// Renders a `w`×`h` frame lit by `light_sets` (JSON) with `vkshade batch`,
/// checks it against the oracle on the rows either side of three band
/// edges and the first and last rows, and prints what it took.
fn check_large_frame(w: u32, h: u32, light_sets: &str, lights: usize) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene_text = format!(
        r#"{{
  "camera": {{ "position": [0, 2.6, 7.8] }},
  "ambient": [0.02, 0.02, 0.02],
  "materials": [ {{ "diffuse": [0.8, 0.2, 0.2], "exponent": 64, "ks": 0.5 }}, {{ "exponent": 200 }} ],
  "light_sets": {light_sets},
  "gbuffer": {{ "procedural": {{ "preset": "demo", "width": {w}, "height": {h} }} }}
}}"#
    );
    std::fs::write(d.join("big.json"), scene_text).unwrap();
    std::fs::write(
        d.join("frames.json"),
        r#"[{"scene": "big.json", "output": "big.exr"}]"#,
    )
    .unwrap();
    let o = vkshade(d, &["batch", "frames.json", "--json"]);
    let (out, err) = text(&o);
    assert_eq!(code(&o), 0, "{err}");
    println!("{out}");
    let lines: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let frame = &lines[0];
    let summary = &lines[1]["summary"];
    assert_eq!(frame["status"], "rendered");
    let peak_device = summary["peak_device_bytes"].as_u64().unwrap();
    assert!(
        peak_device < 1 << 30,
        "{peak_device} bytes of device memory"
    );

    let scene = Scene::load(&d.join("big.json")).unwrap();
    assert_eq!(scene.lights.len(), lights);
    let g = gbuffer_of(&scene);
    let gpu = vkshade::ExrImage::read(Path::new(&d.join("big.exr")), &Default::default()).unwrap();
    let rgba = gpu.rgba().unwrap();
    let band = frame["band_rows"].as_u64().unwrap() as u32;
    let bands = frame["bands"].as_u64().unwrap() as u32;
    assert!(bands > 1, "the frame must be banded");
    let mut sampled = vec![0..1, h - 1..h];
    for b in [1, bands / 2, bands - 1] {
        sampled.push(b * band - 1..b * band + 1);
    }
    for rows in sampled {
        assert_rows_match(&scene, &g, &rgba, rows);
    }
    println!(
        "{w}x{h}, {lights} ranged lights: {bands} bands of {band} rows; device {:.1} s, wall {:.1} s; \
         peak resident {:.2} GiB; peak device memory {:.0} MiB",
        frame["device_time_ms"].as_f64().unwrap() / 1e3,
        frame["wall_time_ms"].as_f64().unwrap() / 1e3,
        summary["peak_rss_bytes"].as_f64().unwrap() / (1u64 << 30) as f64,
        peak_device as f64 / (1u64 << 20) as f64,
    );
}

const POINTS_AND_SPOTS: &str = r#"[
  { "kind": "point", "count": 3072, "seed": 11,
    "bounds": { "min": [-5, 0.2, -5], "max": [5, 2.5, 5] },
    "range": [0.4, 1.5], "luminance": [0.05, 0.3] },
  { "kind": "spot", "count": 1024, "seed": 12,
    "bounds": { "min": [-5, 0.5, -5], "max": [5, 3, 5] },
    "range": [1, 3], "luminance": [0.1, 0.5],
    "cone_angle": [20, 90], "exponent": [1, 20] } ]"#;

#[test]
#[ignore = "about a minute on lavapipe, 4.5 GiB of host memory; run by hand to measure"]
fn an_8192_square_frame_with_4096_ranged_lights() {
    check_large_frame(8192, 8192, POINTS_AND_SPOTS, 4096);
}

#[test]
#[ignore = "a minute on lavapipe; run by hand to measure"]
fn a_frame_16384_wide_and_one_16384_tall() {
    check_large_frame(16384, 1024, POINTS_AND_SPOTS, 4096);
    check_large_frame(512, 16384, POINTS_AND_SPOTS, 4096);
}

#[test]
#[ignore = "minutes on lavapipe, about 12 GiB of host memory; run by hand to measure"]
fn a_16384_square_frame() {
    check_large_frame(16384, 16384, POINTS_AND_SPOTS, 4096);
}

/// RGBA of rows `rows` of a rendered EXR, read from the chunks that hold
/// them alone (a 16384² frame read whole would take 4 GiB more).
fn exr_rows(path: &Path, rows: std::ops::Range<u32>) -> Vec<[f32; 4]> {
    use exr::block::reader::ChunksReader;
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let reader = exr::block::read(file, false).unwrap();
    let header = reader.headers()[0].clone();
    let width = header.layer_size.0;
    let names: Vec<String> = header
        .channels
        .list
        .iter()
        .map(|c| c.name.to_string())
        .collect();
    let (lo, hi) = (rows.start as usize, rows.end as usize);
    let mut out = vec![[0.0f32; 4]; (hi - lo) * width];
    reader
        .filter_chunks(false, |_, _, b| {
            b.pixel_position.1 < hi && b.pixel_position.1 + b.pixel_size.1 > lo
        })
        .unwrap()
        .decompress_sequential(false, |_, block| {
            for line in block.lines(&header.channels) {
                let y = line.location.position.1;
                let Some(c) = ["R", "G", "B", "A"]
                    .iter()
                    .position(|n| *n == names[line.location.channel])
                else {
                    continue;
                };
                if !(lo..hi).contains(&y) {
                    continue;
                }
                let mut values = vec![0.0f32; width];
                line.read_samples_into_slice(&mut values).unwrap();
                for (x, v) in values.into_iter().enumerate() {
                    out[(y - lo) * width + x][c] = v;
                }
            }
            Ok(())
        })
        .unwrap();
    out
}

/// The peak resident memory of the children waited for so far, in bytes.
fn children_peak_rss() -> u64 {
    // SAFETY: getrusage fills the struct it is given.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut usage) };
    usage.ru_maxrss as u64 * 1024
}

/// A `w`×`h` frame from a ZIP EXR G-buffer that `vkshade gbuffer` writes,
/// rendered by `vkshade render` band by band (issue 25), checked against
/// the oracle on the rows either side of three band edges and the first
/// and last rows (the oracle shades the G-buffer rows read from the same
/// file); prints the peak resident memory of each command.
fn check_streamed_frame(w: u32, h: u32) {
    // VKSHADE_LARGE_DIR keeps the files there, and a run after one that
    // wrote them only checks them.
    let kept = std::env::var_os("VKSHADE_LARGE_DIR").map(std::path::PathBuf::from);
    let dir = tempfile::tempdir_in("/var/tmp").unwrap();
    let d = kept.as_deref().unwrap_or(dir.path());
    std::fs::create_dir_all(d).unwrap();
    let scene = |gbuffer: &str| {
        format!(
            r#"{{
  "camera": {{ "position": [0, 2.6, 7.8] }},
  "ambient": [0.02, 0.02, 0.02],
  "materials": [ {{ "diffuse": [0.8, 0.2, 0.2], "exponent": 64, "ks": 0.5 }}, {{ "exponent": 200 }} ],
  "light_sets": {POINTS_AND_SPOTS},
  "gbuffer": {gbuffer}
}}"#
        )
    };
    let preset =
        format!(r#"{{ "procedural": {{ "preset": "demo", "width": {w}, "height": {h} }} }}"#);
    std::fs::write(d.join("preset.json"), scene(&preset)).unwrap();
    std::fs::write(d.join("file.json"), scene(r#"{ "exr": "g.exr" }"#)).unwrap();
    if !d.join("g.exr").exists() {
        let o = vkshade(d, &["gbuffer", "preset.json", "-o", "g.exr"]);
        assert_eq!(code(&o), 0, "{}", text(&o).1);
    }
    let gbuffer_peak = children_peak_rss();
    if !d.join("render.json").exists() {
        let o = vkshade(d, &["render", "file.json", "-o", "out.exr", "--json"]);
        let (out, err) = text(&o);
        assert_eq!(code(&o), 0, "{err}");
        std::fs::write(d.join("render.json"), out).unwrap();
    }
    let render_peak = children_peak_rss();
    let out = std::fs::read_to_string(d.join("render.json")).unwrap();
    let summary: serde_json::Value = serde_json::from_str(&out).unwrap();
    let band = summary["stats"]["band_rows"].as_u64().unwrap() as u32;
    let bands = summary["stats"]["bands"].as_u64().unwrap() as u32;
    assert!(bands > 1, "the frame must be banded");

    let scene = Scene::load(&d.join("file.json")).unwrap();
    let file = vkshade::ExrBands::open(&d.join("g.exr"), None, &Default::default()).unwrap();
    let mut sampled = vec![0..1, h - 1..h];
    for b in [1, bands / 2, bands - 1] {
        sampled.push(b * band - 1..b * band + 1);
    }
    for rows in sampled {
        let g = file.read_rows(rows.start, rows.end - rows.start).unwrap();
        let cpu = vkshade::render_oracle(&scene, &g, false).unwrap();
        let gpu = Rendered {
            width: w,
            height: g.height,
            rgba: exr_rows(&d.join("out.exr"), rows.clone()),
            aovs: None,
            spectrum: None,
        };
        let report = vkshade::compare_images(&gpu, &cpu, &Tolerance::for_scene(&scene)).unwrap();
        assert!(report.matches, "rows {rows:?}: {report:#?}");
    }
    let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
    println!(
        "{w}x{h} from a ZIP EXR G-buffer ({:.0} MiB), 4096 ranged lights: {bands} bands of {band} rows; \
         render wall {:.1} s (phases {}); peak resident: gbuffer {:.2} GiB (of the children so far), \
         render {:.2} GiB",
        std::fs::metadata(d.join("g.exr")).unwrap().len() as f64 / (1u64 << 20) as f64,
        summary["wall_time_ms"].as_f64().unwrap() / 1e3,
        summary["phases_ms"],
        gib(gbuffer_peak),
        gib(render_peak),
    );
}

#[test]
#[ignore = "minutes on lavapipe, about 1 GiB of host memory and 0.3 GB of disk; run by hand to measure"]
fn an_8192_square_frame_streamed_from_a_zip_exr() {
    check_streamed_frame(8192, 8192);
}

#[test]
#[ignore = "many minutes on lavapipe, under 2 GiB of host memory and 1 GB of disk; run by hand to measure"]
fn a_16384_square_frame_streamed_from_a_zip_exr() {
    check_streamed_frame(16384, 16384);
}
