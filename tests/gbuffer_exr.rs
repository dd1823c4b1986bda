//! G-buffer EXR files as other programs write them: Blender's view-layer
//! passes in FLOAT and HALF, several view layers in one part, data windows
//! smaller than (or sticking out of) the display window, tiles, several
//! parts, HALF canonical channels. Each must read back as the same
//! G-buffer as the canonical file, and so shade identically on the GPU and
//! on the oracle.

mod common;

use std::path::{Path, PathBuf};

use common::*;
use exr::prelude::*;
use vkshade::{Camera, Scene};
use vkshade::{GBuffer, GBufferLayout, GBufferOutput, SampleType};

fn scene() -> Scene {
    small_scene(vec![
        point([0.5, 3.0, 2.0], [2.0, 1.5, 1.0]),
        spot(
            [0.0, 4.0, 0.5],
            [0.0, -1.0, -0.1],
            50.0,
            4.0,
            [3.0, 2.5, 2.0],
        ),
        directional([-0.3, -1.0, -0.2], [0.4, 0.4, 0.4]),
    ])
}

/// The scene's G-buffer without the demo's painted colours: the files this
/// module builds by hand hold the three geometric quantities only
/// (`tests/colors.rs` covers the colour channels).
fn plain_gbuffer_of(s: &Scene) -> GBuffer {
    GBuffer {
        albedo: None,
        gloss: None,
        ..gbuffer_of(s)
    }
}

/// The same scene seen by an orthographic camera, for a second view layer.
fn other_view() -> GBuffer {
    let mut s = scene();
    s.camera = Camera::Orthographic {
        direction: glam::DVec3::new(0.3, -0.6, -1.0).normalize(),
    };
    plain_gbuffer_of(&s)
}

/// `a` and `b` are the same G-buffer and shade to the same images, bit for
/// bit, on both paths.
fn assert_shades_identically(s: &Scene, a: &GBuffer, b: &GBuffer) {
    assert_eq!((a.width, a.height), (b.width, b.height));
    assert!(a == b, "the G-buffers differ");
    assert!(
        (0..a.pixel_count()).any(|i| !a.is_empty_pixel(i)),
        "nothing covered: the test would prove nothing"
    );
    assert_eq!(
        vkshade::render_oracle(s, a, true).unwrap(),
        vkshade::render_oracle(s, b, true).unwrap()
    );
    assert_eq!(render_gpu(s, a), render_gpu(s, b));
}

/// The G-buffer with every value rounded to HALF, as a HALF file holds it.
fn rounded_to_half(g: &GBuffer) -> GBuffer {
    let h = |v: [f32; 3]| v.map(|x| half::f16::from_f32(x).to_f32());
    GBuffer {
        position: g.position.iter().map(|&p| h(p)).collect(),
        normal: g.normal.iter().map(|&n| h(n)).collect(),
        ..g.clone()
    }
}

fn blender(layer: &str, half: bool) -> GBufferOutput {
    GBufferOutput {
        layout: GBufferLayout::Blender {
            layer: layer.into(),
        },
        half,
    }
}

fn path(dir: &Path, name: &str) -> PathBuf {
    dir.join(name)
}

/// Reads back what a canonical FLOAT file of `g` holds.
fn canonical_read_back(dir: &Path, g: &GBuffer) -> GBuffer {
    let p = path(dir, "canonical.exr");
    g.write_exr(&p, &Default::default()).unwrap();
    vkshade::GBuffer::read_exr(&p, None).unwrap()
}

#[test]
fn a_blender_float_file_shades_like_the_canonical_one() {
    let s = scene();
    let g = plain_gbuffer_of(&s);
    let dir = tempfile::tempdir().unwrap();
    let p = path(dir.path(), "blender.exr");
    g.write_exr(&p, &blender("ViewLayer", false)).unwrap();
    let raw = vkshade::ExrImage::read(&p, &Default::default()).unwrap();
    let names: Vec<&str> = raw.channels.keys().map(String::as_str).collect();
    let geometry: Vec<String> = blender_names("ViewLayer")
        .into_iter()
        .filter(|n| !n.contains("Col."))
        .collect();
    assert_eq!(names, geometry);
    assert!(raw.sample_types.values().all(|t| *t == SampleType::F32));
    // Empty pixels hold zeros in every pass, as Blender writes them.
    let empty: Vec<usize> = (0..g.pixel_count())
        .filter(|&i| g.is_empty_pixel(i))
        .collect();
    assert!(empty.len() > 100, "the view shows background");
    for &i in &empty {
        for c in raw.channels.values() {
            assert_eq!(c[i], 0.0);
        }
    }
    let back = vkshade::GBuffer::read_exr(&p, None).unwrap();
    assert_shades_identically(&s, &back, &canonical_read_back(dir.path(), &g));
}

#[test]
fn half_files_blender_and_canonical_hold_the_half_rounded_gbuffer() {
    let s = scene();
    let g = plain_gbuffer_of(&s);
    let want = rounded_to_half(&g);
    assert!(want != g, "HALF must round something, or the test is empty");
    let dir = tempfile::tempdir().unwrap();

    let b = path(dir.path(), "blender-half.exr");
    g.write_exr(&b, &blender("ViewLayer", true)).unwrap();
    let raw = vkshade::ExrImage::read(&b, &Default::default()).unwrap();
    assert!(raw.sample_types.values().all(|t| *t == SampleType::F16));

    let c = path(dir.path(), "canonical-half.exr");
    let half_canonical = GBufferOutput {
        layout: GBufferLayout::Canonical,
        half: true,
    };
    g.write_exr(&c, &half_canonical).unwrap();
    let raw = vkshade::ExrImage::read(&c, &Default::default()).unwrap();
    assert_eq!(raw.sample_types["P.X"], SampleType::F16);
    assert_eq!(raw.sample_types["N.Z"], SampleType::F16);
    assert_eq!(raw.sample_types["materialID"], SampleType::U32);

    let from_blender = vkshade::GBuffer::read_exr(&b, None).unwrap();
    let from_canonical = vkshade::GBuffer::read_exr(&c, None).unwrap();
    assert!(from_blender == want, "Blender HALF reads back as HALF(g)");
    assert_shades_identically(&s, &from_blender, &from_canonical);
    assert_shades_identically(&s, &from_blender, &canonical_read_back(dir.path(), &want));
}

/// One part's channels for `g` under Blender's names for `layer`, over the
/// data window `window` (in display coordinates, the display window being
/// `g`'s frame at the origin); pixels outside `g` hold zeros.
fn blender_channels(
    layer: &str,
    g: &GBuffer,
    window: IntegerBounds,
    half: bool,
) -> Vec<AnyChannel<FlatSamples>> {
    let (w, h) = (g.width as i64, g.height as i64);
    let inside = |x: i64, y: i64| (0..w).contains(&x) && (0..h).contains(&y);
    let sample = |f: &dyn Fn(usize) -> f32| {
        let mut out = Vec::with_capacity(window.size.area());
        for y in 0..window.size.1 as i64 {
            for x in 0..window.size.0 as i64 {
                let (gx, gy) = (window.position.0 as i64 + x, window.position.1 as i64 + y);
                out.push(if inside(gx, gy) {
                    f((gy * w + gx) as usize)
                } else {
                    0.0
                });
            }
        }
        if half {
            FlatSamples::F16(out.into_iter().map(f16::from_f32).collect())
        } else {
            FlatSamples::F32(out)
        }
    };
    let mut list = Vec::new();
    for (pass, data) in [("Position", &g.position), ("Normal", &g.normal)] {
        for (axis, name) in ["X", "Y", "Z"].iter().enumerate() {
            list.push(AnyChannel::new(
                format!("{layer}.{pass}.{name}").as_str(),
                sample(&|i| data[i][axis]),
            ));
        }
    }
    list.push(AnyChannel::new(
        format!("{layer}.IndexMA.X").as_str(),
        sample(&|i| g.material[i] as f32),
    ));
    list
}

fn part(
    channels: Vec<AnyChannel<FlatSamples>>,
    window: IntegerBounds,
    name: Option<&str>,
    encoding: Encoding,
) -> Layer<AnyChannels<FlatSamples>> {
    let mut attributes = match name {
        Some(n) => LayerAttributes::named(n),
        None => LayerAttributes::default(),
    };
    attributes.layer_position = window.position;
    Layer::new(
        window.size,
        attributes,
        encoding,
        AnyChannels::sort(channels.into()),
    )
}

fn write_parts(path: &Path, display: IntegerBounds, parts: Vec<Layer<AnyChannels<FlatSamples>>>) {
    Image::from_layers(ImageAttributes::new(display), parts)
        .write()
        .to_file(path)
        .unwrap();
}

fn frame(g: &GBuffer) -> IntegerBounds {
    IntegerBounds::from_dimensions((g.width as usize, g.height as usize))
}

/// A Combined pass, as every Blender render has.
fn combined(layer: &str, g: &GBuffer) -> Vec<AnyChannel<FlatSamples>> {
    ["R", "G", "B", "A"]
        .iter()
        .map(|c| {
            AnyChannel::new(
                format!("{layer}.Combined.{c}").as_str(),
                FlatSamples::F32(vec![0.5; g.pixel_count()]),
            )
        })
        .collect()
}

#[test]
fn two_view_layers_in_one_part_are_picked_by_name() {
    let s = scene();
    let (g1, g2) = (plain_gbuffer_of(&s), other_view());
    assert!(g1 != g2);
    let dir = tempfile::tempdir().unwrap();
    let dir = dir.path();
    for half in [false, true] {
        let p = path(dir, "layers.exr");
        let mut channels = blender_channels("ViewLayer", &g1, frame(&g1), half);
        channels.extend(blender_channels("View Layer.001", &g2, frame(&g2), half));
        channels.extend(combined("ViewLayer", &g1));
        write_parts(
            &p,
            frame(&g1),
            vec![part(channels, frame(&g1), None, Encoding::SMALL_LOSSLESS)],
        );
        let expect = |g: &GBuffer| {
            if half { rounded_to_half(g) } else { g.clone() }
        };
        let first = vkshade::GBuffer::read_exr(&p, Some("ViewLayer")).unwrap();
        let second = vkshade::GBuffer::read_exr(&p, Some("View Layer.001")).unwrap();
        assert_shades_identically(&s, &first, &canonical_read_back(dir, &expect(&g1)));
        assert_shades_identically(&s, &second, &canonical_read_back(dir, &expect(&g2)));
        // Without a name: the first layer in the file's channel order
        // (' ' sorts before 'L').
        let default = vkshade::GBuffer::read_exr(&p, None).unwrap();
        assert!(default == second);

        let err = vkshade::GBuffer::read_exr(&p, Some("Nope"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("missing G-buffer channels"), "{err}");
        assert!(
            err.contains("\"View Layer.001\", \"ViewLayer\""),
            "the layers found are listed: {err}"
        );
        assert!(err.contains("ViewLayer.Combined.R"), "{err}");
    }
}

#[test]
fn a_data_window_smaller_than_the_display_window_leaves_the_rest_empty() {
    let s = scene();
    let g = plain_gbuffer_of(&s);
    let dir = tempfile::tempdir().unwrap();
    let dir = dir.path();
    // Inside, sticking out at the top left, and sticking out at the bottom right.
    let windows = [
        IntegerBounds::new((10, 7), (50, 40)),
        IntegerBounds::new((-5, -3), (30, 40)),
        IntegerBounds::new((70, 40), (40, 30)),
    ];
    for (k, window) in windows.into_iter().enumerate() {
        for display_origin in [(0, 0), (-20, 13)] {
            // Shifting both windows by the same amount changes nothing.
            let shift = |b: IntegerBounds| {
                IntegerBounds::new(
                    (
                        b.position.0 + display_origin.0,
                        b.position.1 + display_origin.1,
                    ),
                    b.size,
                )
            };
            let p = path(dir, "window.exr");
            let channels = blender_channels("ViewLayer", &g, window, false);
            let data = shift(window);
            write_parts(
                &p,
                shift(frame(&g)),
                vec![part(channels, data, None, Encoding::SMALL_LOSSLESS)],
            );
            let header = exr::meta::MetaData::read_from_file(&p, false).unwrap();
            assert_eq!(header.headers[0].layer_size, window.size, "window {k}");

            let mut want = g.clone();
            let mut kept = 0;
            for y in 0..g.height as i32 {
                for x in 0..g.width as i32 {
                    let i = (y * g.width as i32 + x) as usize;
                    let wx = x - window.position.0;
                    let wy = y - window.position.1;
                    let inside = (0..window.size.0 as i32).contains(&wx)
                        && (0..window.size.1 as i32).contains(&wy);
                    if inside {
                        kept += usize::from(!g.is_empty_pixel(i));
                    } else {
                        want.position[i] = [0.0; 3];
                        want.normal[i] = [0.0; 3];
                        want.material[i] = 0;
                    }
                }
            }
            assert!(kept > 100, "window {k} holds geometry");
            let back = vkshade::GBuffer::read_exr(&p, None).unwrap();
            assert_eq!((back.width, back.height), (g.width, g.height));
            assert_shades_identically(&s, &back, &canonical_read_back(dir, &want));
        }
    }
}

#[test]
fn tiled_files_read_like_scanline_files() {
    // A size that is no multiple of the tile size.
    let s = scene_with(scene().lights, perspective(), 90, 61);
    let g = plain_gbuffer_of(&s);
    let dir = tempfile::tempdir().unwrap();
    for (compression, half) in [(Compression::ZIP16, false), (Compression::PIZ, true)] {
        let p = path(dir.path(), "tiled.exr");
        let tiled = Encoding {
            compression,
            blocks: Blocks::Tiles(Vec2(16, 16)),
            line_order: LineOrder::Increasing,
        };
        let channels = blender_channels("ViewLayer", &g, frame(&g), half);
        write_parts(&p, frame(&g), vec![part(channels, frame(&g), None, tiled)]);
        let meta = exr::meta::MetaData::read_from_file(&p, false).unwrap();
        assert!(meta.headers[0].blocks.has_tiles());
        let want = if half { rounded_to_half(&g) } else { g.clone() };
        let back = vkshade::GBuffer::read_exr(&p, None).unwrap();
        assert_shades_identically(&s, &back, &canonical_read_back(dir.path(), &want));
    }
}

#[test]
fn in_a_multi_part_file_the_first_part_with_the_channels_is_read() {
    let s = scene();
    let g = plain_gbuffer_of(&s);
    let dir = tempfile::tempdir().unwrap();
    let p = path(dir.path(), "parts.exr");
    write_parts(
        &p,
        frame(&g),
        vec![
            part(
                combined("ViewLayer", &g),
                frame(&g),
                Some("beauty"),
                Encoding::SMALL_LOSSLESS,
            ),
            part(
                blender_channels("ViewLayer", &g, frame(&g), false),
                frame(&g),
                Some("passes"),
                Encoding::SMALL_LOSSLESS,
            ),
        ],
    );
    let back = vkshade::GBuffer::read_exr(&p, None).unwrap();
    assert_shades_identically(&s, &back, &canonical_read_back(dir.path(), &g));
}

#[test]
fn bad_blender_files_say_what_is_wrong_and_where() {
    let g = plain_gbuffer_of(&scene());
    let dir = tempfile::tempdir().unwrap();
    let p = path(dir.path(), "bad.exr");

    // No material index pass.
    let mut channels = blender_channels("ViewLayer", &g, frame(&g), false);
    channels.retain(|c| !c.name.to_string().contains("IndexMA"));
    write_parts(
        &p,
        frame(&g),
        vec![part(channels, frame(&g), None, Encoding::SMALL_LOSSLESS)],
    );
    let err = vkshade::GBuffer::read_exr(&p, None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("bad.exr") && err.contains("missing G-buffer channels"));
    assert!(
        err.contains("ViewLayer.Normal.X, ViewLayer.Normal.Y"),
        "the channels it has: {err}"
    );

    // A material index that is no whole number, in a data window offset
    // from the origin: the pixel is named in display coordinates.
    let window = IntegerBounds::new((4, 2), (20, 10));
    let mut channels = blender_channels("ViewLayer", &g, window, false);
    for c in &mut channels {
        if c.name.to_string().ends_with("IndexMA.X") {
            if let FlatSamples::F32(v) = &mut c.sample_data {
                v[3 * 20 + 5] = 1.5;
            }
        }
    }
    write_parts(
        &p,
        frame(&g),
        vec![part(channels, window, None, Encoding::SMALL_LOSSLESS)],
    );
    let err = vkshade::GBuffer::read_exr(&p, None)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("pixel (9, 5) channel ViewLayer.IndexMA.X") && err.contains("1.5"),
        "{err}"
    );

    // A UINT position.
    let mut channels = blender_channels("ViewLayer", &g, frame(&g), false);
    for c in &mut channels {
        if c.name.to_string() == "ViewLayer.Position.Y" {
            c.sample_data = FlatSamples::U32(vec![0; g.pixel_count()]);
        }
    }
    write_parts(
        &p,
        frame(&g),
        vec![part(channels, frame(&g), None, Encoding::SMALL_LOSSLESS)],
    );
    let err = vkshade::GBuffer::read_exr(&p, None)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("channel ViewLayer.Position.Y") && err.contains("UINT"),
        "{err}"
    );
}

#[test]
fn the_writer_refuses_what_half_cannot_hold() {
    let mut g = GBuffer::empty(8, 4).unwrap();
    for i in 0..g.pixel_count() {
        g.normal[i] = [0.0, 1.0, 0.0];
    }
    let dir = tempfile::tempdir().unwrap();
    let p = path(dir.path(), "half.exr");

    let mut far = g.clone();
    far.position[9] = [0.0, 70000.0, 0.0];
    let err = far
        .write_exr(&p, &blender("ViewLayer", true))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("pixel (1, 1) channel ViewLayer.Position.Y") && err.contains("65504"),
        "{err}"
    );

    let mut many = g.clone();
    many.material[30] = 2049;
    let err = many
        .write_exr(&p, &blender("ViewLayer", true))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("pixel (6, 3) channel ViewLayer.IndexMA.X"),
        "{err}"
    );
    // FLOAT holds it, and UINT in the canonical layout anything.
    many.write_exr(&p, &blender("ViewLayer", false)).unwrap();
    assert_eq!(
        vkshade::GBuffer::read_exr(&p, None).unwrap().material[30],
        2049
    );

    let refused = path(dir.path(), "refused.exr");
    for bad in ["", "a\0b"] {
        assert!(g.write_exr(&refused, &blender(bad, false)).is_err());
    }
    let long = "x".repeat(250);
    let err = g
        .write_exr(&refused, &blender(&long, false))
        .unwrap_err()
        .to_string();
    assert!(err.contains("255"), "{err}");
    assert!(
        far.write_exr(&refused, &blender("ViewLayer", true))
            .is_err(),
        "as above"
    );
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, ["half.exr"], "refused writes leave no file behind");
}

#[test]
fn a_non_ascii_layer_name_round_trips_as_utf8() {
    let s = scene();
    let g = plain_gbuffer_of(&s);
    let dir = tempfile::tempdir().unwrap();
    let p = path(dir.path(), "utf8.exr");
    g.write_exr(&p, &blender("Vue_é 場景", false)).unwrap();
    let back = vkshade::GBuffer::read_exr(&p, Some("Vue_é 場景")).unwrap();
    assert!(back == g);
    let raw = vkshade::ExrImage::read(&p, &Default::default()).unwrap();
    assert!(raw.channels.contains_key("Vue_é 場景.Normal.X"));
}

/// A scene file over `gbuffer` (JSON) with materials for every ID of the
/// demo preset.
fn scene_json(gbuffer: &str) -> String {
    format!(
        r#"{{"camera": {{"position": [0, 2.6, 7.8]}}, "materials": [{{}}, {{}}, {{}}, {{}}, {{}}, {{}}],
            "lights": [{{"type": "point", "position": [0.5, 3, 2], "color": [2, 2, 2]}}],
            "gbuffer": {gbuffer}}}"#
    )
}

#[test]
fn without_a_layer_name_the_first_is_used_with_a_note() {
    let s = scene();
    let (g1, g2) = (plain_gbuffer_of(&s), other_view());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut channels = blender_channels("ViewLayer", &g1, frame(&g1), false);
    channels.extend(blender_channels("View Layer.001", &g2, frame(&g2), false));
    write_parts(
        &path(d, "layers.exr"),
        frame(&g1),
        vec![part(channels, frame(&g1), None, Encoding::SMALL_LOSSLESS)],
    );
    std::fs::write(
        d.join("default.json"),
        scene_json(r#"{"exr": "layers.exr"}"#),
    )
    .unwrap();
    std::fs::write(
        d.join("picked.json"),
        scene_json(r#"{"exr": "layers.exr", "layer": "View Layer.001"}"#),
    )
    .unwrap();
    let o = vkshade(d, &["render", "default.json", "-o", "default.exr"]);
    let (_, err) = text(&o);
    assert_eq!(code(&o), 0, "{err}");
    assert!(
        err.contains("note: ")
            && err.contains("layers.exr")
            && err.contains("\"View Layer.001\", \"ViewLayer\"")
            && err.contains("using \"View Layer.001\""),
        "{err}"
    );
    let o = vkshade(d, &["render", "picked.json", "-o", "picked.exr"]);
    let (_, err) = text(&o);
    assert_eq!(code(&o), 0, "{err}");
    assert!(!err.contains("note"), "a chosen layer needs no note: {err}");
    let read = |f: &str| {
        vkshade::ExrImage::read(&d.join(f), &Default::default())
            .unwrap()
            .rgba()
            .unwrap()
    };
    assert_eq!(read("default.exr"), read("picked.exr"));

    // The choice comes from the library, which says it and prints nothing.
    let layers = vkshade::GBuffer::exr_layers(&path(d, "layers.exr")).unwrap();
    assert!(!layers.canonical && layers.is_ambiguous(), "{layers:?}");
    assert_eq!(layers.view_layers, ["View Layer.001", "ViewLayer"]);
    assert_eq!(layers.default_layer(), Some("View Layer.001"));
    let library = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "reads_a_file_for_the_parent_test",
            "--ignored",
            "--nocapture",
        ])
        .env("VKSHADE_TEST_READ", path(d, "layers.exr"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&library.stderr);
    assert!(library.status.success(), "{stderr}");
    assert!(
        String::from_utf8_lossy(&library.stdout).contains("1 passed"),
        "the child test ran"
    );
    assert!(stderr.trim().is_empty(), "the library printed: {stderr}");
}

/// Not a test of its own: the child process of the test above, which reads
/// the file it names with the library.
#[test]
#[ignore = "run by without_a_layer_name_the_first_is_used_with_a_note"]
fn reads_a_file_for_the_parent_test() {
    let p = std::env::var_os("VKSHADE_TEST_READ").expect("run by the parent test");
    vkshade::GBuffer::read_exr(std::path::Path::new(&p), None).unwrap();
}

#[test]
fn a_named_layer_wins_over_canonical_channels_in_the_same_file() {
    let s = scene();
    let (g1, g2) = (plain_gbuffer_of(&s), other_view());
    let dir = tempfile::tempdir().unwrap();
    let p = path(dir.path(), "both.exr");
    let canonical = path(dir.path(), "canonical-only.exr");
    g1.write_exr(&canonical, &Default::default()).unwrap();
    let mut channels: Vec<AnyChannel<FlatSamples>> =
        exr::prelude::read_all_flat_layers_from_file(&canonical)
            .unwrap()
            .layer_data
            .remove(0)
            .channel_data
            .list
            .into_vec();
    channels.extend(blender_channels("ViewLayer", &g2, frame(&g2), false));
    write_parts(
        &p,
        frame(&g1),
        vec![part(channels, frame(&g1), None, Encoding::SMALL_LOSSLESS)],
    );
    assert!(
        vkshade::GBuffer::read_exr(&p, None).unwrap() == g1,
        "canonical first"
    );
    assert!(
        vkshade::GBuffer::read_exr(&p, Some("ViewLayer")).unwrap() == g2,
        "unless a layer is named"
    );
    let err = vkshade::GBuffer::read_exr(&canonical, Some("ViewLayer"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("ViewLayer.Position/Normal/IndexMA") && err.contains("P.X"),
        "a named layer that is not there is an error, not the canonical channels: {err}"
    );
}
