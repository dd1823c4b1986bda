//! EXR files: what is written reads back unchanged, with its header
//! attributes, in FLOAT and HALF; G-buffers round-trip too.

mod common;

use common::*;
use vkshade::GBuffer;
use vkshade::HeaderInfo;
use vkshade::SampleType;

fn rendered() -> (vkshade::Scene, vkshade::Rendered) {
    let s = small_scene(vec![
        point([0.5, 3.0, 2.0], [2.0, 1.5, 1.0]),
        directional([-0.3, -1.0, -0.2], [0.5, 0.5, 0.5]),
    ]);
    let g = gbuffer_of(&s);
    let img = vkshade::render_oracle(&s, &g, true).unwrap();
    (s, img)
}

fn info() -> HeaderInfo {
    HeaderInfo {
        device: "llvmpipe (test)".into(),
        scene: "scenes/test.json".into(),
        max_exponent: 500.0,
    }
}

/// `img` written (FLOAT or HALF) to `out.exr` in a scratch folder, and
/// read back: the folder (kept alive), the path and the file's contents.
fn write_and_read(
    img: &vkshade::Rendered,
    half: bool,
) -> (tempfile::TempDir, std::path::PathBuf, vkshade::ExrImage) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("out.exr");
    let output = vkshade::ExrOutput {
        half,
        ..Default::default()
    };
    img.write_exr(&path, &info(), &output).unwrap();
    let back = vkshade::ExrImage::read(&path, &Default::default()).unwrap();
    (dir, path, back)
}

#[test]
fn a_float_exr_reads_back_bit_for_bit_with_its_aovs() {
    let (_, img) = rendered();
    let (_dir, _, back) = write_and_read(&img, false);
    assert_eq!((back.width, back.height), (img.width, img.height));
    assert_eq!(back.rgba().unwrap(), img.rgba);
    let aovs = img.aovs.as_ref().unwrap();
    for (prefix, data) in [
        ("ambient", &aovs.ambient),
        ("diffuse", &aovs.diffuse),
        ("specular", &aovs.specular),
    ] {
        for (c, ch) in ["R", "G", "B"].iter().enumerate() {
            let name = format!("{prefix}.{ch}");
            let want: Vec<f32> = data.iter().map(|p| p[c]).collect();
            assert_eq!(back.channels[&name], want, "{name}");
            assert_eq!(back.sample_types[&name], SampleType::F32);
        }
    }
    let counts: Vec<f32> = aovs.lightcount.iter().map(|&n| n as f32).collect();
    assert_eq!(back.channels["lightcount.Y"], counts);
    for c in ["R", "G", "B", "A"] {
        assert_eq!(back.sample_types[c], SampleType::F32);
    }
}

#[test]
fn the_header_records_version_device_scene_and_exponent() {
    let (_, img) = rendered();
    let (_dir, _, back) = write_and_read(&img, false);
    assert_eq!(
        back.attributes["vkshadeVersion"],
        concat!("vkshade ", env!("CARGO_PKG_VERSION"))
    );
    assert_eq!(back.attributes["vkshadeDevice"], "llvmpipe (test)");
    assert_eq!(back.attributes["vkshadeScene"], "scenes/test.json");
    assert_eq!(back.max_exponent(), Some(500.0));
}

/// The same image written again is the same file, byte for byte: the
/// header's own attributes go in name order (the `exr` crate keeps them
/// in a `HashMap`, whose order changes from map to map).
#[test]
fn the_same_image_written_again_is_the_same_file() {
    let (_, img) = rendered();
    let files: Vec<Vec<u8>> = (0..6)
        .map(|_| {
            let (_dir, path, _) = write_and_read(&img, false);
            std::fs::read(path).unwrap()
        })
        .collect();
    for f in &files[1..] {
        assert!(f == &files[0], "two writes of one image differ");
    }
}

#[test]
fn half_output_stores_half_samples() {
    let (_, img) = rendered();
    let (dir, path, back) = write_and_read(&img, true);
    for c in ["R", "G", "B", "A"] {
        assert_eq!(back.sample_types[c], SampleType::F16, "{c}");
    }
    let want: Vec<[f32; 4]> = img
        .rgba
        .iter()
        .map(|p| p.map(|v| half::f16::from_f32(v).to_f32()))
        .collect();
    assert_eq!(back.rgba().unwrap(), want);
    let float = dir.path().join("float.exr");
    img.write_exr(
        &float,
        &info(),
        &vkshade::ExrOutput {
            half: false,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(std::fs::metadata(&path).unwrap().len() < std::fs::metadata(&float).unwrap().len());
}

#[test]
fn a_gbuffer_written_and_read_back_is_identical_and_shades_identically() {
    let (s, img) = rendered();
    let g = gbuffer_of(&s);
    let path = exr_gbuffer(&g, "roundtrip-gbuffer.exr");
    let back: GBuffer = vkshade::GBuffer::read_exr(&path, None).unwrap();
    assert_eq!(back, g);
    let raw = vkshade::ExrImage::read(&path, &Default::default()).unwrap();
    assert_eq!(raw.sample_types["materialID"], SampleType::U32);
    assert_eq!(raw.sample_types["P.X"], SampleType::F32);
    assert_eq!(vkshade::render_oracle(&s, &back, true).unwrap(), img);
    assert_eq!(render_gpu(&s, &back), render_gpu(&s, &g));
}

#[test]
fn a_gbuffer_without_the_channels_names_the_ones_it_has() {
    let (_, img) = rendered();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("color.exr");
    img.write_exr(
        &path,
        &info(),
        &vkshade::ExrOutput {
            half: false,
            ..Default::default()
        },
    )
    .unwrap();
    let err = vkshade::GBuffer::read_exr(&path, None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("missing G-buffer channels"), "{err}");
    assert!(err.contains("R, ") && err.contains("lightcount.Y"), "{err}");
}

/// Every output compression is lossless: FLOAT and HALF read back exactly
/// as the ZIP default does, and the header names the compression.
#[test]
fn every_output_compression_reads_back_bit_for_bit() {
    use vkshade::{ExrOutput, OutputCompression};
    let (_, img) = rendered();
    let dir = tempfile::tempdir().unwrap();
    for half in [false, true] {
        let zip = dir.path().join("zip.exr");
        img.write_exr(
            &zip,
            &info(),
            &vkshade::ExrOutput {
                half,
                ..Default::default()
            },
        )
        .unwrap();
        let want = vkshade::ExrImage::read(&zip, &Default::default()).unwrap();
        for (compression, name) in [
            (OutputCompression::Zip, exr::compression::Compression::ZIP16),
            (OutputCompression::Zips, exr::compression::Compression::ZIP1),
            (OutputCompression::Piz, exr::compression::Compression::PIZ),
            (OutputCompression::Rle, exr::compression::Compression::RLE),
            (
                OutputCompression::None,
                exr::compression::Compression::Uncompressed,
            ),
        ] {
            let path = dir.path().join(format!("{compression:?}-{half}.exr"));
            let output = ExrOutput { half, compression };
            img.write_exr(&path, &info(), &output).unwrap();
            let back = vkshade::ExrImage::read(&path, &Default::default()).unwrap();
            assert_eq!(back.channels, want.channels, "{compression:?}, half {half}");
            assert_eq!(back.sample_types, want.sample_types);
            let meta = exr::meta::MetaData::read_from_file(&path, false).unwrap();
            assert_eq!(meta.headers[0].compression, name, "{compression:?}");
        }
    }
}
