//! Per-pixel colours through the command line: a scene that ignores a
//! file's colours, `gbuffer` then `render` against the procedural render,
//! and a colour channel set that is not whole.

mod common;

use std::path::Path;

use common::colors::*;
use common::*;
use vkshade::{GBuffer, GBufferLayout, Scene};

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
