//! G-buffer EXR files as other programs write them: Blender's view-layer
//! passes in FLOAT and HALF, several view layers in one part, data windows
//! smaller than (or sticking out of) the display window, tiles, several
//! parts, HALF canonical channels. Each must read back as the same
//! G-buffer as the canonical file, and so shade identically on the GPU and
//! on the oracle.

mod common;

use std::path::Path;

use common::gbuffer_files::*;
use common::*;
use exr::prelude::*;
use vkshade::Scene;
use vkshade::{GBuffer, GBufferLayout, GBufferOutput, SampleType};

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
