//! Per-pixel diffuse and specular colours (`albedo`/`gloss`, Blender's
//! `DiffCol`/`GlossCol`): the GPU against the oracle with random colours,
//! culled and unculled, banded, with AOVs; Blender files in FLOAT and HALF
//! with two view layers; `"colors": "ignore"`; the gbuffer → render round
//! trip bit for bit; every bad channel set; and the property that scaling
//! a pixel's albedo scales its diffuse and leaves its specular.

mod common;

use std::path::Path;

use common::*;
use vkshade::{Culling, GBuffer, GBufferLayout, GBufferOutput, RenderOptions, Scene};

/// The lights every test here shades with: ranged and unranged, all kinds.
fn lights() -> Vec<vkshade::Light> {
    let mut lights = vec![
        point([0.5, 3.0, 2.0], [2.0, 1.5, 1.0]),
        directional([-0.3, -1.0, -0.2], [0.4, 0.4, 0.45]),
        spot(
            [0.0, 4.0, 0.5],
            [0.0, -1.0, -0.1],
            60.0,
            4.0,
            [3.0, 2.8, 2.5],
        ),
    ];
    lights.extend(light_set("point", 300, 5, 0.2, r#", "range": [0.5, 1.5]"#));
    lights
}

/// A small G-buffer of the demo with random colours (a fixed seed), some
/// of them 0 and some above 1.
fn colored(scene: &Scene, albedo: bool, gloss: bool) -> GBuffer {
    let g = gbuffer_of(scene);
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    let n = g.pixel_count();
    let mut random = |on: bool| -> Option<Vec<[f32; 3]>> {
        on.then(|| {
            (0..n)
                .map(|i| match i % 17 {
                    0 => [0.0; 3],
                    1 => [1.5, 2.0, 1.2],
                    _ => [next(), next(), next()],
                })
                .collect()
        })
    };
    let (a, s) = (random(albedo), random(gloss));
    g.with_colors(a, s).unwrap()
}

fn render_with(scene: &Scene, g: &GBuffer, options: RenderOptions) -> vkshade::Rendered {
    render_gpu_with(scene, g, &options)
}

#[test]
fn random_colors_on_the_gpu_match_the_oracle_culled_unculled_banded() {
    let scene = small_scene(lights());
    for (albedo, gloss) in [(true, true), (true, false), (false, true)] {
        let g = colored(&scene, albedo, gloss);
        let oracle = vkshade::render_oracle(&scene, &g, true).unwrap();
        for (culling, band_rows) in [
            (Culling::Host, None),
            (Culling::Off, None),
            (Culling::Host, Some(7)),
            (Culling::Off, Some(5)),
        ] {
            let gpu = render_with(
                &scene,
                &g,
                RenderOptions {
                    aovs: true,
                    culling,
                    band_rows,
                    ..RenderOptions::default()
                },
            );
            let r = check(&gpu, &oracle, &scene);
            assert!(
                r.matches,
                "{albedo} {gloss} {culling:?} {band_rows:?}: {r:#?}"
            );
            let (a, b) = (gpu.aovs.as_ref().unwrap(), oracle.aovs.as_ref().unwrap());
            for (x, y) in a
                .diffuse
                .iter()
                .zip(&b.diffuse)
                .chain(a.specular.iter().zip(&b.specular))
            {
                for c in 0..3 {
                    assert!(
                        (x[c] - y[c]).abs() <= 1e-4 * (1.0 + y[c].abs()),
                        "{x:?} {y:?}"
                    );
                }
            }
        }
        // The colours change the picture: the same frame with the
        // materials' colours is another image.
        let plain = GBuffer {
            albedo: None,
            gloss: None,
            ..g.clone()
        };
        let flat = vkshade::render_oracle(&scene, &plain, false).unwrap();
        assert!(!check(&flat, &oracle, &scene).matches);
    }
}

#[test]
fn scaling_a_pixels_albedo_scales_its_diffuse_and_leaves_its_specular() {
    let scene = small_scene(lights());
    let g = colored(&scene, true, true);
    let k = 2.5f32;
    let mut scaled = g.clone();
    for a in scaled.albedo.as_mut().unwrap() {
        *a = a.map(|v| v * k);
    }
    for (before, after) in [
        (
            vkshade::render_oracle(&scene, &g, true).unwrap(),
            vkshade::render_oracle(&scene, &scaled, true).unwrap(),
        ),
        (render_gpu(&scene, &g), render_gpu(&scene, &scaled)),
    ] {
        let (b, a) = (before.aovs.unwrap(), after.aovs.unwrap());
        let mut lit = 0;
        for i in 0..g.pixel_count() {
            for c in 0..3 {
                let want = k * b.diffuse[i][c];
                assert!(
                    (a.diffuse[i][c] - want).abs() <= 1e-5 * (1.0 + want.abs()),
                    "{i}"
                );
                assert_eq!(a.specular[i][c], b.specular[i][c], "specular at {i}");
                assert_eq!(a.ambient[i][c], b.ambient[i][c], "ambient at {i}");
            }
            lit += usize::from(b.diffuse[i][1] > 0.0);
        }
        assert!(lit > 100, "{lit} lit pixels");
    }
}

fn write(g: &GBuffer, path: &Path, layout: GBufferLayout, half: bool) {
    g.write_exr(path, &GBufferOutput { layout, half }).unwrap();
}

#[test]
fn blender_diffcol_and_glosscol_relight_with_their_textures_in_float_and_half() {
    let scene = small_scene(lights());
    let g = colored(&scene, true, true);
    let dir = tempfile::tempdir().unwrap();
    for half in [false, true] {
        // Two view layers in one file: the second holds other colours.
        let other = colored(&small_scene(vec![]), true, false);
        let path = dir.path().join(format!("two-{half}.exr"));
        let mut channels = Vec::new();
        for (layer, gb) in [("Back", &other), ("ViewLayer", &g)] {
            let one = dir.path().join(format!("{layer}-{half}.exr"));
            write(
                gb,
                &one,
                GBufferLayout::Blender {
                    layer: layer.into(),
                },
                half,
            );
            channels.push(vkshade::ExrImage::read(&one, &Default::default()).unwrap());
        }
        merge(&channels, &path);
        let back = GBuffer::read_exr(&path, Some("ViewLayer")).unwrap();
        let other_back = GBuffer::read_exr(&path, Some("Back")).unwrap();
        assert!(back.gloss.is_some() && other_back.gloss.is_none());
        let json = format!(
            r#"{{"camera": {{"position": [0, 2.6, 7.8]}}, "materials": [{{"exponent": 16, "ks": 0.5}}, {{}}, {{}}, {{}}, {{}}, {{}}],
                "gbuffer": {{"exr": "{}", "layer": "ViewLayer"}}}}"#,
            path.file_name().unwrap().to_str().unwrap()
        );
        let mut from_file = Scene::parse(&json, "two-layers", dir.path()).unwrap();
        from_file.lights = scene.lights.clone();
        let loaded = GBuffer::for_scene(&from_file).unwrap();
        assert!(loaded.albedo.is_some());
        let (gpu, cpu) =
            assert_gpu_matches_oracle_on(&format!("blender-colors-{half}"), &from_file, &loaded);
        // The HALF file's colours are the FLOAT ones rounded, no more
        // (Blender's layout holds zeros in empty pixels).
        let want = g.albedo.as_ref().unwrap();
        let got = loaded.albedo.as_ref().unwrap();
        for i in (0..g.pixel_count()).filter(|&i| !g.is_empty_pixel(i)) {
            let (a, b) = (got[i], want[i]);
            for c in 0..3 {
                let tol = if half { 1e-3 * (1.0 + b[c]) } else { 0.0 };
                assert!((a[c] - b[c]).abs() <= tol, "{a:?} {b:?}");
            }
        }
        assert!(peak(&gpu) > 0.0 && peak(&cpu) > 0.0);
    }
}

/// One single-part EXR holding every channel of `parts` (same size).
fn merge(parts: &[vkshade::ExrImage], path: &Path) {
    use exr::prelude::*;
    let (w, h) = (parts[0].width as usize, parts[0].height as usize);
    let mut list = Vec::new();
    for p in parts {
        for (name, values) in &p.channels {
            let samples = match p.sample_types[name] {
                vkshade::SampleType::F16 => {
                    FlatSamples::F16(values.iter().map(|v| f16::from_f32(*v)).collect())
                }
                _ => FlatSamples::F32(values.clone()),
            };
            list.push(AnyChannel::new(name.as_str(), samples));
        }
    }
    write_single_part(path, (w, h), list);
}

/// One single-part, ZIP-compressed EXR of `channels`.
fn write_single_part(
    path: &Path,
    size: (usize, usize),
    channels: Vec<exr::prelude::AnyChannel<exr::prelude::FlatSamples>>,
) {
    use exr::prelude::*;
    let layer = Layer::new(
        size,
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(channels.into_iter().collect()),
    );
    Image::from_layer(layer).write().to_file(path).unwrap();
}

#[test]
fn colors_ignore_renders_as_a_file_without_the_channels() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene = small_scene(lights());
    let g = colored(&scene, true, true);
    write(&g, &d.join("with.exr"), GBufferLayout::Canonical, false);
    let plain = GBuffer {
        albedo: None,
        gloss: None,
        ..g.clone()
    };
    write(
        &plain,
        &d.join("without.exr"),
        GBufferLayout::Canonical,
        false,
    );
    let scene_json = |exr: &str, extra: &str| {
        format!(
            r#"{{"camera": {{"position": [0, 2.6, 7.8]}},
                "materials": [{{"diffuse": [0.6, 0.6, 0.6], "exponent": 16, "ks": 0.5}}, {{}}, {{}}, {{}}, {{}}, {{}}],
                "lights": [{{"type": "point", "position": [0.5, 3, 2], "color": [2, 1.5, 1]}}],
                "gbuffer": {{"exr": "{exr}"{extra}}}}}"#
        )
    };
    write_scene(
        d,
        "ignore.json",
        &scene_json("with.exr", r#", "colors": "ignore""#),
    );
    write_scene(d, "plain.json", &scene_json("without.exr", ""));
    write_scene(
        d,
        "auto.json",
        &scene_json("with.exr", r#", "colors": "auto""#),
    );
    for (scene, out) in [
        ("ignore.json", "i.exr"),
        ("plain.json", "p.exr"),
        ("auto.json", "a.exr"),
    ] {
        let o = run(d, &format!("render {scene} -o {out}"));
        assert_eq!(code(&o), 0, "{:?}", text(&o));
    }
    let read = |n: &str| vkshade::Rendered::read_exr(&d.join(n)).unwrap().rgba;
    assert!(
        read("i.exr") == read("p.exr"),
        "ignore equals a file without them"
    );
    assert!(read("a.exr") != read("p.exr"), "auto uses them");
    // `scene expand` keeps the choice.
    assert_eq!(
        code(&run(d, "scene expand ignore.json -o expanded.json")),
        0
    );
    let expanded = std::fs::read_to_string(d.join("expanded.json")).unwrap();
    assert!(expanded.contains(r#""colors": "ignore""#), "{expanded}");
    assert_eq!(code(&run(d, "render expanded.json -o e.exr")), 0);
    assert!(read("e.exr") == read("i.exr"));
}

#[test]
fn gbuffer_then_render_is_bit_for_bit_the_procedural_render() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_scene(d, "scene.json", SCENE);
    for layout in ["canonical", "blender"] {
        let out = format!("g-{layout}.exr");
        let o = run(d, &format!("gbuffer scene.json -o {out} --layout {layout}"));
        assert_eq!(code(&o), 0, "{:?}", text(&o));
        let back =
            GBuffer::read_exr(&d.join(&out), (layout == "blender").then_some("ViewLayer")).unwrap();
        let source = gbuffer_of(&Scene::load(&d.join("scene.json")).unwrap());
        assert!(back.albedo.is_some() && back.gloss.is_some());
        assert!(
            back == source,
            "{layout}: the colours read back bit for bit"
        );
        let mut json: serde_json::Value = serde_json::from_str(SCENE).unwrap();
        json["gbuffer"] = if layout == "blender" {
            serde_json::json!({"exr": out, "layer": "ViewLayer"})
        } else {
            serde_json::json!({"exr": out})
        };
        write_scene(d, &format!("{layout}.json"), &json.to_string());
        for (scene, exr) in [
            ("scene.json", "a.exr"),
            (&format!("{layout}.json")[..], "b.exr"),
        ] {
            let o = run(d, &format!("render {scene} -o {exr} --aovs"));
            assert_eq!(code(&o), 0, "{:?}", text(&o));
        }
        let a = vkshade::ExrImage::read(&d.join("a.exr"), &Default::default()).unwrap();
        let b = vkshade::ExrImage::read(&d.join("b.exr"), &Default::default()).unwrap();
        assert!(
            a.channels == b.channels,
            "{layout}: the same frame bit for bit"
        );
        assert!(a.channels.contains_key("luminance.Y"));
    }
}

#[test]
fn a_bad_color_channel_set_exits_1_with_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene = small_scene(lights());
    assert_eq!(scene.materials.len(), 6, "the scene files below have six");
    let g = colored(&scene, true, true);
    let good = d.join("good.exr");
    write(&g, &good, GBufferLayout::Canonical, false);
    let image = vkshade::ExrImage::read(&good, &Default::default()).unwrap();
    // Files that drop channels of a set, or hold bad values in a covered
    // pixel (and the same bad value in an empty pixel, which is fine).
    let covered = (0..g.pixel_count())
        .find(|&i| !g.is_empty_pixel(i))
        .unwrap();
    let empty = (0..g.pixel_count()).find(|&i| g.is_empty_pixel(i)).unwrap();
    let at = |i: usize| format!("pixel ({}, {})", i % g.width as usize, i / g.width as usize);
    let cases: Vec<BadFile> = vec![
        (
            "one-missing",
            vec!["albedo.G"],
            None,
            vec!["missing: albedo.G".into(), "2 of its three".into()],
        ),
        (
            "two-missing",
            vec!["gloss.R", "gloss.B"],
            None,
            vec!["missing: gloss.R, gloss.B".into()],
        ),
        (
            "negative",
            vec![],
            Some(("albedo.R", covered, -0.5)),
            vec![at(covered), "albedo".into(), "at least 0".into()],
        ),
        (
            "nan",
            vec![],
            Some(("gloss.G", covered, f32::NAN)),
            vec![at(covered), "gloss".into()],
        ),
        (
            "infinite",
            vec![],
            Some(("albedo.B", covered, f32::INFINITY)),
            vec![at(covered)],
        ),
    ];
    for (name, drop, bad, says) in cases {
        let file = d.join(format!("{name}.exr"));
        write_channels(&image, &file, &drop, bad);
        let json = format!(
            r#"{{"camera": {{"position": [0, 2.6, 7.8]}}, "materials": [{{}}, {{}}, {{}}, {{}}, {{}}, {{}}],
                "lights": [{{"type": "point", "position": [0.5, 3, 2], "color": [2, 1.5, 1]}}],
                "gbuffer": {{"exr": "{name}.exr"}}}}"#
        );
        write_scene(d, &format!("{name}.json"), &json);
        let o = run(
            d,
            &format!("render {name}.json -o {name}-out.exr --preview {name}-out.png"),
        );
        let (_, err) = text(&o);
        assert_eq!(code(&o), 1, "{name}: {err}");
        for s in &says {
            assert!(err.contains(s.as_str()), "{name}: {err:?} should say {s:?}");
        }
        assert!(
            !d.join(format!("{name}-out.exr")).exists()
                && !d.join(format!("{name}-out.png")).exists()
        );
    }
    // A bad value where the pixel is empty is no error.
    let file = d.join("empty-bad.exr");
    write_channels(&image, &file, &[], Some(("albedo.R", empty, f32::NAN)));
    let back = GBuffer::read_exr(&file, None).unwrap();
    back.check("empty-bad", 6)
        .expect("empty pixels' colours are not read");
}

/// A channel, a pixel and the value to put there.
type BadSample<'a> = (&'a str, usize, f32);

/// A bad file's name, the channels it lacks, the bad sample it holds and
/// what the error must say.
type BadFile<'a> = (&'a str, Vec<&'a str>, Option<BadSample<'a>>, Vec<String>);

/// `image`'s channels written to `path` without `drop`, and with `bad`
/// set.
fn write_channels(image: &vkshade::ExrImage, path: &Path, drop: &[&str], bad: Option<BadSample>) {
    use exr::prelude::*;
    let mut list = Vec::new();
    for (name, values) in &image.channels {
        if drop.contains(&name.as_str()) {
            continue;
        }
        let samples = if image.sample_types[name] == vkshade::SampleType::U32 {
            FlatSamples::U32(values.iter().map(|v| *v as u32).collect())
        } else {
            let mut v = values.clone();
            if let Some((channel, i, value)) = bad {
                if channel == name {
                    v[i] = value;
                }
            }
            FlatSamples::F32(v)
        };
        list.push(AnyChannel::new(name.as_str(), samples));
    }
    write_single_part(path, (image.width as usize, image.height as usize), list);
}
