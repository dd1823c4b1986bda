//! Frames band by band (issue 25): a G-buffer EXR read a band at a time
//! holds the rows the whole-file reader gives, for every layout, sample
//! type, compression and block shape; a frame shaded from it band by band
//! and written band by band is the whole-frame render's file, channel for
//! channel and bit for bit, for each compression the writer has; bad files
//! fail with messages, never a panic.

mod common;

use std::path::Path;

use common::*;
use exr::prelude::*;
use vkshade::{
    BandLayout, ExrBandWriter, ExrBands, ExrImage, ExrOutput, FrameBands, GBuffer, GBufferLayout,
    GBufferOutput, HeaderInfo, OutputCompression, PreviewBands, RenderOptions, Rendered, Scene,
    Tonemap,
};

/// A scene over the demo preset with enough ranged lights to cull (the
/// grid's bounds then come from the first pass), a spot and a directional
/// light, at a size no band or chunk height divides.
fn scene(w: u32, h: u32) -> Scene {
    let mut lights = light_set("point", 300, 7, 0.05, r#", "range": [0.4, 1.2]"#);
    lights.push(spot(
        [0.0, 4.0, 0.5],
        [0.0, -1.0, -0.1],
        50.0,
        4.0,
        [3.0, 2.5, 2.0],
    ));
    lights.push(directional([-0.3, -1.0, -0.2], [0.2, 0.2, 0.2]));
    scene_with(lights, perspective(), w, h)
}

fn info() -> HeaderInfo {
    HeaderInfo {
        device: "test device".into(),
        scene: "streaming test".into(),
        max_exponent: 64.0,
    }
}

/// Every band of `heights` read from `path` is those rows of the whole
/// file's G-buffer.
fn assert_bands_read_like_the_file(path: &Path, layer: Option<&str>) {
    let whole = GBuffer::read_exr(path, layer).unwrap();
    let bands = ExrBands::open(path, layer, &Default::default()).unwrap();
    assert_eq!(bands.size(), (whole.width, whole.height));
    for step in [1, 7, 16, 33, whole.height] {
        let mut y = 0;
        while y < whole.height {
            let rows = step.min(whole.height - y);
            let band = bands.read_rows(y, rows).unwrap();
            assert!(
                band == whole.rows(y, rows).unwrap(),
                "{}: rows {y}..{} in bands of {step}",
                path.display(),
                y + rows
            );
            y += rows;
        }
    }
}

fn write_image(path: &Path, display: IntegerBounds, layer: Layer<AnyChannels<FlatSamples>>) {
    let mut image = Image::from_layer(layer);
    image.attributes.display_window = display;
    image.write().to_file(path).unwrap();
}

/// The G-buffer's channels in the canonical layout, as `exr` layers, for
/// files of any encoding and data window.
fn canonical_channels(g: &GBuffer, half: bool) -> AnyChannels<FlatSamples> {
    let floats = |v: Vec<f32>| {
        if half {
            FlatSamples::F16(v.into_iter().map(f16::from_f32).collect())
        } else {
            FlatSamples::F32(v)
        }
    };
    let mut list: Vec<AnyChannel<FlatSamples>> = Vec::new();
    for (name, set) in [
        ("P", &g.position),
        ("N", &g.normal),
        ("albedo", g.albedo.as_ref().unwrap()),
    ] {
        for (axis, suffix) in if name == "albedo" {
            ["R", "G", "B"]
        } else {
            ["X", "Y", "Z"]
        }
        .iter()
        .enumerate()
        {
            let v: Vec<f32> = set.iter().map(|p| p[axis]).collect();
            list.push(AnyChannel::new(
                format!("{name}.{suffix}").as_str(),
                floats(v),
            ));
        }
    }
    list.push(AnyChannel::new(
        "materialID",
        FlatSamples::U32(g.material.clone()),
    ));
    AnyChannels::sort(list.into())
}

#[test]
fn bands_hold_the_rows_the_whole_file_reader_gives() {
    let s = scene(61, 45);
    let g = gbuffer_of(&s);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("g.exr");
    // vkshade's own files: canonical and Blender, FLOAT and HALF.
    for options in [
        GBufferOutput::default(),
        GBufferOutput {
            half: true,
            ..Default::default()
        },
        GBufferOutput {
            layout: GBufferLayout::Blender {
                layer: "ViewLayer".into(),
            },
            half: false,
        },
        GBufferOutput {
            layout: GBufferLayout::Blender {
                layer: "ViewLayer".into(),
            },
            half: true,
        },
    ] {
        g.write_exr(&p, &options).unwrap();
        assert_bands_read_like_the_file(&p, None);
    }
    // Every compression, scanlines and tiles (tiles no multiple of the
    // frame), and data windows inside, across and outside the display.
    let display = IntegerBounds::new((0, 0), (g.width as usize, g.height as usize));
    let compressions = [
        Compression::Uncompressed,
        Compression::RLE,
        Compression::ZIP1,
        Compression::ZIP16,
        Compression::PIZ,
        Compression::PXR24,
        Compression::B44,
        Compression::B44A,
    ];
    for compression in compressions {
        for blocks in [Blocks::ScanLines, Blocks::Tiles(Vec2(16, 8))] {
            for half in [false, true] {
                let encoding = Encoding {
                    compression,
                    blocks,
                    line_order: LineOrder::Increasing,
                };
                let layer = Layer::new(
                    (g.width as usize, g.height as usize),
                    LayerAttributes::default(),
                    encoding,
                    canonical_channels(&g, half),
                );
                write_image(&p, display, layer);
                assert_bands_read_like_the_file(&p, None);
            }
        }
    }
    for (position, size) in [
        ((5, 3), (40, 30)),
        ((-7, -4), (30, 20)),
        ((30, 33), (50, 40)),
    ] {
        let window = rows_of_window(&g, position, size);
        let attributes = LayerAttributes {
            layer_position: Vec2(position.0, position.1),
            ..LayerAttributes::default()
        };
        let layer = Layer::new(
            size,
            attributes,
            Encoding::SMALL_LOSSLESS,
            canonical_channels(&window, false),
        );
        write_image(&p, display, layer);
        assert_bands_read_like_the_file(&p, None);
    }
}

/// The pixels of a `size` data window at `position` (outside the frame:
/// the frame's pixels wrapped, any values will do).
fn rows_of_window(g: &GBuffer, position: (i32, i32), size: (usize, usize)) -> GBuffer {
    let n = size.0 * size.1;
    let at = |i: usize| {
        let (x, y) = (
            (position.0 + (i % size.0) as i32).rem_euclid(g.width as i32) as u32,
            (position.1 + (i / size.0) as i32).rem_euclid(g.height as i32) as u32,
        );
        (y * g.width + x) as usize
    };
    GBuffer {
        width: size.0 as u32,
        height: size.1 as u32,
        position: (0..n).map(|i| g.position[at(i)]).collect(),
        normal: (0..n).map(|i| g.normal[at(i)]).collect(),
        material: (0..n).map(|i| g.material[at(i)]).collect(),
        albedo: g
            .albedo
            .as_ref()
            .map(|c| (0..n).map(|i| c[at(i)]).collect()),
        gloss: None,
    }
}

/// Renders `path`'s G-buffer band by band into `out` and gathers the
/// frame too; returns the gathered frame.
fn render_streamed(
    s: &Scene,
    path: &Path,
    layer: Option<&str>,
    out: &Path,
    exr: &ExrOutput,
    options: &RenderOptions,
) -> Rendered {
    let mut source = ExrBands::open(path, layer, &Default::default()).unwrap();
    let layout = BandLayout {
        aovs: options.aovs,
        spectrum: None,
    };
    let writer = ExrBandWriter::create(out, &info(), exr, source.size(), &layout).unwrap();
    let mut sink = (writer, FrameBands::new(source.size().0, &layout));
    with_gpu(|shader| {
        shader
            .render_bands(s, &mut source, &mut sink, options)
            .expect("streamed render");
        assert_eq!(shader.context().validation_messages(), 0);
    });
    let (writer, frame) = sink;
    writer.finish().unwrap();
    frame.image
}

/// Two EXR files hold the same channels, bit for bit, and attributes.
fn assert_same_file_content(a: &Path, b: &Path) {
    let (a, b) = (
        ExrImage::read(a, &Default::default()).unwrap(),
        ExrImage::read(b, &Default::default()).unwrap(),
    );
    assert_eq!((a.width, a.height), (b.width, b.height));
    assert_eq!(a.sample_types, b.sample_types);
    assert_eq!(a.attributes, b.attributes);
    assert_eq!(
        a.channels.keys().collect::<Vec<_>>(),
        b.channels.keys().collect::<Vec<_>>()
    );
    for (name, values) in &a.channels {
        let other = &b.channels[name];
        assert!(
            values
                .iter()
                .zip(other)
                .all(|(x, y)| x.to_bits() == y.to_bits()),
            "channel {name} differs"
        );
    }
}

#[test]
fn a_frame_streamed_from_its_file_is_the_whole_frame_render_for_every_compression() {
    let s = scene(83, 57);
    let g = gbuffer_of(&s);
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("g.exr");
    g.write_exr(&input, &Default::default()).unwrap();
    let whole_g = GBuffer::read_exr(&input, None).unwrap();
    assert!(
        whole_g == g,
        "the canonical FLOAT file reads back bit for bit"
    );
    // Bands of 13 rows: no chunk height (1, 16, 32) divides them, and
    // the frame's last band is short.
    let options = RenderOptions {
        aovs: true,
        band_rows: Some(13),
        ..RenderOptions::default()
    };
    let whole = render_gpu_with(&s, &g, &options);
    let culled = render_gpu_stats(&s, &g, &options).1;
    assert!(culled.culled && culled.bands > 3, "{culled:?}");
    for compression in [
        OutputCompression::Zip,
        OutputCompression::Zips,
        OutputCompression::Piz,
        OutputCompression::Rle,
        OutputCompression::None,
    ] {
        for half in [false, true] {
            let exr = ExrOutput { half, compression };
            let (a, b) = (
                dir.path().join("streamed.exr"),
                dir.path().join("whole.exr"),
            );
            let streamed = render_streamed(&s, &input, None, &a, &exr, &options);
            assert!(
                streamed == whole,
                "{compression:?}: the gathered bands differ"
            );
            whole.write_exr(&b, &info(), &exr).unwrap();
            assert_same_file_content(&a, &b);
        }
    }
    // Without AOVs, and in bands the device chooses (one band here).
    let plain = RenderOptions::default();
    let (a, b) = (
        dir.path().join("streamed.exr"),
        dir.path().join("whole.exr"),
    );
    let streamed = render_streamed(&s, &input, None, &a, &ExrOutput::default(), &plain);
    assert!(streamed == render_gpu_with(&s, &g, &plain));
    streamed
        .write_exr(&b, &info(), &ExrOutput::default())
        .unwrap();
    assert_same_file_content(&a, &b);
}

#[test]
fn blender_multilayer_and_tiled_files_stream_like_their_whole_read() {
    let s = scene(70, 52);
    let g = gbuffer_of(&s);
    let dir = tempfile::tempdir().unwrap();
    let options = RenderOptions {
        aovs: true,
        band_rows: Some(9),
        ..RenderOptions::default()
    };
    // Two view layers in one part, as Blender writes a multilayer file:
    // the second one's passes are the first's with another name.
    let p = dir.path().join("multilayer.exr");
    let mut channels: Vec<AnyChannel<FlatSamples>> = Vec::new();
    for layer in ["A Layer", "ViewLayer"] {
        let q = dir.path().join("one.exr");
        g.write_exr(
            &q,
            &GBufferOutput {
                layout: GBufferLayout::Blender {
                    layer: layer.into(),
                },
                half: layer == "A Layer",
            },
        )
        .unwrap();
        let image = exr::prelude::read_all_flat_layers_from_file(&q).unwrap();
        channels.extend(image.layer_data[0].channel_data.list.iter().cloned());
    }
    let layer = Layer::new(
        (g.width as usize, g.height as usize),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(channels.into()),
    );
    write_image(
        &p,
        IntegerBounds::from_dimensions((g.width as usize, g.height as usize)),
        layer,
    );
    for want in [Some("ViewLayer"), Some("A Layer"), None] {
        assert_bands_read_like_the_file(&p, want);
        let whole = render_gpu_with(&s, &GBuffer::read_exr(&p, want).unwrap(), &options);
        let out = dir.path().join("out.exr");
        let streamed = render_streamed(&s, &p, want, &out, &ExrOutput::default(), &options);
        assert!(streamed == whole, "layer {want:?}");
    }
    // Tiles of 16 × 8 over bands of 9 rows, PIZ and HALF.
    let tiled = dir.path().join("tiled.exr");
    let layer = Layer::new(
        (g.width as usize, g.height as usize),
        LayerAttributes::default(),
        Encoding {
            compression: Compression::PIZ,
            blocks: Blocks::Tiles(Vec2(16, 8)),
            line_order: LineOrder::Increasing,
        },
        canonical_channels(&g, true),
    );
    write_image(
        &tiled,
        IntegerBounds::from_dimensions((g.width as usize, g.height as usize)),
        layer,
    );
    let whole = render_gpu_with(&s, &GBuffer::read_exr(&tiled, None).unwrap(), &options);
    let out = dir.path().join("out.exr");
    let streamed = render_streamed(&s, &tiled, None, &out, &ExrOutput::default(), &options);
    assert!(streamed == whole, "tiled");
}

#[test]
fn the_preview_built_from_bands_is_the_whole_frame_preview() {
    let s = scene(64, 40);
    let g = gbuffer_of(&s);
    let img = render_gpu(&s, &g);
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("bands.png"), dir.path().join("whole.png"));
    let mut preview = PreviewBands::new((img.width, img.height), 0.5, Tonemap::Aces);
    let layout = BandLayout {
        aovs: true,
        spectrum: None,
    };
    for y in (0..img.height).step_by(7) {
        let rows = 7.min(img.height - y);
        let r = (y * img.width) as usize..((y + rows) * img.width) as usize;
        let mut band = FrameBands::new(img.width, &layout).image;
        band.height = rows;
        band.rgba = img.rgba[r].to_vec();
        band.aovs = None;
        vkshade::BandSink::band(&mut preview, y, &band).unwrap();
    }
    preview.write(&a).unwrap();
    img.write_png(&b, 0.5, Tonemap::Aces).unwrap();
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn bad_files_fail_band_by_band_with_messages() {
    let s = scene(40, 30);
    let g = gbuffer_of(&s);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("g.exr");
    g.write_exr(&p, &Default::default()).unwrap();
    // Truncated: the headers read, the chunks past the end do not.
    let bytes = std::fs::read(&p).unwrap();
    let cut = dir.path().join("cut.exr");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let bands = ExrBands::open(&cut, None, &Default::default()).unwrap();
    assert!(bands.read_rows(0, 5).is_ok(), "the first rows are whole");
    let err = bands.read_rows(25, 5).unwrap_err().to_string();
    assert!(err.contains("cut.exr"), "{err}");
    // Cut inside the headers.
    std::fs::write(&cut, &bytes[..100]).unwrap();
    assert!(ExrBands::open(&cut, None, &Default::default()).is_err());
    // Missing channels: the whole reader's message.
    let list: Vec<AnyChannel<FlatSamples>> = canonical_channels(&g, false)
        .list
        .into_iter()
        .filter(|c| c.name.to_string() != "N.Y")
        .collect();
    let layer = Layer::new(
        (g.width as usize, g.height as usize),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(list.into()),
    );
    write_image(&p, IntegerBounds::from_dimensions((40, 30)), layer);
    let whole = GBuffer::read_exr(&p, None).unwrap_err().to_string();
    let banded = ExrBands::open(&p, None, &Default::default())
        .unwrap_err()
        .to_string();
    assert_eq!(whole, banded);
    assert!(banded.contains("missing G-buffer channels"), "{banded}");
    // A material index that is no whole number, in the last band: the
    // message names the pixel in the frame, as the whole reader does.
    let mut bad = g.clone();
    let i = (27 * g.width + 11) as usize;
    bad.normal[i] = [0.0, 1.0, 0.0];
    bad.material[i] = 1;
    bad.write_exr(
        &p,
        &GBufferOutput {
            layout: GBufferLayout::Blender {
                layer: "ViewLayer".into(),
            },
            half: false,
        },
    )
    .unwrap();
    let mut image = exr::prelude::read_all_flat_layers_from_file(&p).unwrap();
    for c in image.layer_data[0].channel_data.list.iter_mut() {
        if c.name.to_string() == "ViewLayer.IndexMA.X" {
            if let FlatSamples::F32(v) = &mut c.sample_data {
                v[i] = 1.5;
            }
        }
    }
    image.write().to_file(&p).unwrap();
    let whole = GBuffer::read_exr(&p, None).unwrap_err().to_string();
    let bands = ExrBands::open(&p, None, &Default::default()).unwrap();
    assert!(bands.read_rows(0, 20).is_ok());
    let banded = bands.read_rows(20, 10).unwrap_err().to_string();
    assert_eq!(whole, banded);
    assert!(banded.contains("pixel (11, 27)"), "{banded}");
    // A covered pixel whose material does not exist fails the render at
    // its band, naming the pixel in the frame, and leaves no file.
    let mut bad = g.clone();
    bad.material[i] = 99;
    bad.write_exr(&p, &Default::default()).unwrap();
    let out = dir.path().join("out.exr");
    let layout = BandLayout::default();
    let mut source = ExrBands::open(&p, None, &Default::default()).unwrap();
    let writer =
        ExrBandWriter::create(&out, &info(), &ExrOutput::default(), (40, 30), &layout).unwrap();
    let mut sink = writer;
    let options = RenderOptions {
        band_rows: Some(8),
        ..RenderOptions::default()
    };
    let err = with_gpu(|shader| {
        let err = shader.render_bands(&s, &mut source, &mut sink, &options);
        assert_eq!(shader.context().validation_messages(), 0);
        err
    })
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("pixel (11, 27)") && err.contains("material ID 99"),
        "{err}"
    );
    assert!(sink.finish().is_err(), "an unfinished frame is no file");
    assert!(!out.exists());
    assert_eq!(names(dir.path()), ["cut.exr", "g.exr"]);
}

/// A sink takes bands in order from the top: one that skips rows, or
/// comes back to rows already given, is an error and leaves no file,
/// rather than rows written where they do not belong.
#[test]
fn bands_out_of_order_are_refused_not_written_elsewhere() {
    let s = scene(24, 16);
    let g = gbuffer_of(&s);
    let img = vkshade::render_oracle(&s, &g, false).unwrap();
    let band = |y0: u32, rows: u32| {
        let range = (y0 * img.width) as usize..((y0 + rows) * img.width) as usize;
        Rendered {
            height: rows,
            rgba: img.rgba[range].to_vec(),
            ..img.clone()
        }
    };
    let dir = tempfile::tempdir().unwrap();
    let layout = BandLayout::default();
    for order in [[8, 0], [0, 0], [0, 12]] {
        let out = dir.path().join("out.exr");
        let mut exr =
            ExrBandWriter::create(&out, &info(), &ExrOutput::default(), (24, 16), &layout).unwrap();
        let mut preview = PreviewBands::new((24, 16), 0.0, Tonemap::Aces);
        for (k, y0) in order.into_iter().enumerate() {
            use vkshade::BandSink;
            let result = exr.band(y0, &band(y0, 4));
            let shown = preview.band(y0, &band(y0, 4));
            if k == 0 && y0 == 0 {
                result.unwrap();
                shown.unwrap();
                continue;
            }
            let e = result.expect_err("out of order").to_string();
            assert!(e.contains(&format!("rows {y0}..")), "{e}");
            assert!(e.contains("in order from the top"), "{e}");
            assert!(shown.is_err(), "the preview refuses it too");
            break;
        }
        assert!(exr.finish().is_err(), "an unfinished frame is no file");
        assert!(!out.exists());
    }
}
