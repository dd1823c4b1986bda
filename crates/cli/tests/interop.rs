//! What vkshade writes, read by an independent reader: OpenEXR's reference
//! implementation, through its Python bindings (PyPI `OpenEXR`, which
//! `.ci/run` installs). Channel names, sample types, header attributes and
//! every sample value must be what vkshade meant to write.

mod common;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

use common::{blender_names, code, text, vkshade};
use vkshade::GBuffer;

/// Prints, for each file named on the command line, its windows, header
/// text attributes and every channel's type and samples (row-major), as
/// one JSON document.
const READER: &str = r#"
import json, sys
import OpenEXR
out = {}
for path in sys.argv[1:]:
    with OpenEXR.File(path, separate_channels=True) as f:
        h = f.header()
        channels = {}
        for name, ch in f.channels().items():
            channels[name] = {
                "type": ch.type().name,
                "values": [float(v) for v in ch.pixels.ravel()],
            }
        (x0, y0), (x1, y1) = h["dataWindow"]
        out[path] = {
            "size": [int(x1 - x0 + 1), int(y1 - y0 + 1)],
            "text": {k: v for k, v in h.items() if isinstance(v, str)},
            "max_exponent": [float(v) for v in h.get("vkshadeMaxExponent", [])],
            "compression": str(h["compression"]),
            "channels": channels,
        }
print(json.dumps(out))
"#;

#[derive(serde::Deserialize, Debug)]
struct Channel {
    #[serde(rename = "type")]
    kind: String,
    values: Vec<f64>,
}

#[derive(serde::Deserialize, Debug)]
struct File {
    size: [u32; 2],
    text: BTreeMap<String, String>,
    max_exponent: Vec<f64>,
    /// As the bindings print it: `Compression.ZIP_COMPRESSION`.
    compression: String,
    channels: BTreeMap<String, Channel>,
}

/// `scene` rendered in `dir` as `float.exr` (with AOVs) and `half.exr`
/// (`--half`), both read back by OpenEXR.
fn float_and_half(dir: &Path, scene: &str) -> BTreeMap<String, File> {
    std::fs::write(dir.join("scene.json"), scene).unwrap();
    for args in [
        &["render", "scene.json", "-o", "float.exr", "--aovs"][..],
        &["render", "scene.json", "-o", "half.exr", "--half"][..],
    ] {
        let o = vkshade(dir, args);
        assert_eq!(code(&o), 0, "{:?}", text(&o));
    }
    read_with_openexr(dir, &["float.exr", "half.exr"])
}

fn read_with_openexr(dir: &Path, files: &[&str]) -> BTreeMap<String, File> {
    let o = Command::new("python3")
        .arg("-c")
        .arg(READER)
        .args(files)
        .current_dir(dir)
        .output()
        .expect("python3 runs (the tests need Python 3 with the OpenEXR package)");
    assert!(
        o.status.success(),
        "OpenEXR's Python reader failed; install it with `python3 -m pip install OpenEXR` \
         (as .ci/run does):\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("the reader prints JSON")
}

const SCENE: &str = r#"{
  "camera": { "position": [0, 2.6, 7.8] },
  "ambient": [0.02, 0.02, 0.02],
  "materials": [ { "diffuse": [0.8, 0.2, 0.2], "exponent": 64 }, { "exponent": 300 } ],
  "lights": [
    { "type": "point", "position": [1, 3, 2], "color": [4, 4, 4], "falloff": "inverse_square" },
    { "type": "spot", "position": [0, 4, 0], "direction": [0, -1, 0], "cone_angle": 40, "exponent": 8,
      "color": [10, 9, 8], "range": 12 }
  ],
  "gbuffer": { "procedural": { "preset": "demo", "width": 64, "height": 40 } }
}"#;

fn f32s(c: &Channel) -> Vec<f32> {
    c.values.iter().map(|&v| v as f32).collect()
}

#[test]
fn openexr_reads_rendered_images_as_vkshade_wrote_them() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let files = float_and_half(d, SCENE);

    let float = &files["float.exr"];
    assert_eq!(float.size, [64, 40]);
    let names: Vec<&str> = float.channels.keys().map(String::as_str).collect();
    assert_eq!(
        names,
        [
            "A",
            "B",
            "G",
            "R",
            "ambient.B",
            "ambient.G",
            "ambient.R",
            "diffuse.B",
            "diffuse.G",
            "diffuse.R",
            "lightcount.Y",
            "luminance.Y",
            "specular.B",
            "specular.G",
            "specular.R"
        ]
    );
    assert!(float.channels.values().all(|c| c.kind == "FLOAT"));
    assert_eq!(
        float.text["vkshadeVersion"],
        concat!("vkshade ", env!("CARGO_PKG_VERSION"))
    );
    assert_eq!(float.text["software"], float.text["vkshadeVersion"]);
    assert!(float.text["vkshadeScene"].ends_with("scene.json"));
    assert!(!float.text["vkshadeDevice"].is_empty());
    assert_eq!(float.max_exponent, [300.0]);

    // Every sample, as vkshade reads it back.
    let ours = vkshade::ExrImage::read(&d.join("float.exr"), &Default::default()).unwrap();
    for (name, c) in &float.channels {
        assert_eq!(f32s(c), ours.channels[name], "{name}");
    }
    let counts = &float.channels["lightcount.Y"].values;
    assert!(counts.iter().all(|v| v.fract() == 0.0 && *v <= 2.0));
    assert!(counts.contains(&2.0), "both lights reach some pixel");
    assert!(float.channels["R"].values.iter().any(|&v| v > 0.1));

    let half = &files["half.exr"];
    let names: Vec<&str> = half.channels.keys().map(String::as_str).collect();
    assert_eq!(names, ["A", "B", "G", "R"]);
    assert!(half.channels.values().all(|c| c.kind == "HALF"));
    let ours = vkshade::ExrImage::read(&d.join("half.exr"), &Default::default()).unwrap();
    for (name, c) in &half.channels {
        assert_eq!(f32s(c), ours.channels[name], "{name}");
    }
}

/// Every `--compression` is lossless and standard: OpenEXR's reader sees
/// the compression asked for and exactly the samples of the ZIP file.
#[test]
fn openexr_reads_every_output_compression() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("scene.json"), SCENE).unwrap();
    let kinds = [
        ("zip", "ZIP_COMPRESSION"),
        ("zips", "ZIPS_COMPRESSION"),
        ("piz", "PIZ_COMPRESSION"),
        ("rle", "RLE_COMPRESSION"),
        ("none", "NO_COMPRESSION"),
    ];
    let mut names = Vec::new();
    for (flag, _) in kinds {
        for half in [false, true] {
            let name = format!("{flag}{}.exr", if half { "-half" } else { "" });
            let mut args = vec!["render", "scene.json", "-o", &name, "--aovs"];
            args.extend(["--compression", flag]);
            if half {
                args.push("--half");
            }
            let o = vkshade(d, &args);
            assert_eq!(code(&o), 0, "{:?}", text(&o));
            names.push(name);
        }
    }
    let files = read_with_openexr(d, &names.iter().map(String::as_str).collect::<Vec<_>>());
    let reference = [
        vkshade::ExrImage::read(&d.join("zip.exr"), &Default::default()).unwrap(),
        vkshade::ExrImage::read(&d.join("zip-half.exr"), &Default::default()).unwrap(),
    ];
    for (flag, compression) in kinds {
        for (half, ours) in [false, true].into_iter().zip(&reference) {
            let name = format!("{flag}{}.exr", if half { "-half" } else { "" });
            let file = &files[&name];
            assert_eq!(
                file.compression,
                format!("Compression.{compression}"),
                "{name}"
            );
            assert_eq!(file.channels.len(), 15, "{name}");
            for (channel, c) in &file.channels {
                let want = if half && channel.len() == 1 {
                    "HALF"
                } else {
                    "FLOAT"
                };
                assert_eq!(c.kind, want, "{name} {channel}");
                assert_eq!(f32s(c), ours.channels[channel], "{name} {channel}");
            }
        }
    }
}

#[test]
fn openexr_reads_gbuffers_in_both_layouts() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("scene.json"), SCENE).unwrap();
    for args in [
        &["gbuffer", "scene.json", "-o", "canonical.exr"][..],
        &[
            "gbuffer",
            "scene.json",
            "-o",
            "blender.exr",
            "--layout",
            "blender",
            "--layer",
            "View Layer",
            "--half",
        ][..],
    ] {
        let o = vkshade(d, args);
        assert_eq!(code(&o), 0, "{:?}", text(&o));
    }
    let files = read_with_openexr(d, &["canonical.exr", "blender.exr"]);
    let g: GBuffer = vkshade::GBuffer::read_exr(&d.join("canonical.exr"), None).unwrap();
    assert!((0..g.pixel_count()).any(|i| !g.is_empty_pixel(i)));

    let canonical = &files["canonical.exr"];
    let kinds: Vec<(&str, &str)> = canonical
        .channels
        .iter()
        .map(|(n, c)| (n.as_str(), c.kind.as_str()))
        .collect();
    assert_eq!(
        kinds,
        [
            ("N.X", "FLOAT"),
            ("N.Y", "FLOAT"),
            ("N.Z", "FLOAT"),
            ("P.X", "FLOAT"),
            ("P.Y", "FLOAT"),
            ("P.Z", "FLOAT"),
            ("albedo.B", "FLOAT"),
            ("albedo.G", "FLOAT"),
            ("albedo.R", "FLOAT"),
            ("gloss.B", "FLOAT"),
            ("gloss.G", "FLOAT"),
            ("gloss.R", "FLOAT"),
            ("materialID", "UINT")
        ]
    );
    let rgb = |v: &Option<Vec<[f32; 3]>>, c: usize| {
        v.as_ref()
            .unwrap()
            .iter()
            .map(|p| p[c])
            .collect::<Vec<f32>>()
    };
    for (c, ch) in ["R", "G", "B"].iter().enumerate() {
        assert_eq!(
            f32s(&canonical.channels[&format!("albedo.{ch}")]),
            rgb(&g.albedo, c)
        );
        assert_eq!(
            f32s(&canonical.channels[&format!("gloss.{ch}")]),
            rgb(&g.gloss, c)
        );
    }
    let axis = |v: &[[f32; 3]], a: usize| v.iter().map(|p| p[a]).collect::<Vec<f32>>();
    for (a, x) in ["X", "Y", "Z"].iter().enumerate() {
        assert_eq!(
            f32s(&canonical.channels[&format!("P.{x}")]),
            axis(&g.position, a)
        );
        assert_eq!(
            f32s(&canonical.channels[&format!("N.{x}")]),
            axis(&g.normal, a)
        );
    }
    let ids: Vec<u32> = g.material.clone();
    let theirs: Vec<u32> = canonical.channels["materialID"]
        .values
        .iter()
        .map(|&v| v as u32)
        .collect();
    assert_eq!(theirs, ids);

    // Blender's names and HALF samples, zeros where nothing was hit.
    let blender = &files["blender.exr"];
    let names: Vec<&str> = blender.channels.keys().map(String::as_str).collect();
    assert_eq!(names, blender_names("View Layer"));
    assert!(blender.channels.values().all(|c| c.kind == "HALF"));
    let half = |v: f32| half::f16::from_f32(v).to_f32();
    for (a, x) in ["X", "Y", "Z"].iter().enumerate() {
        let want = |v: &[[f32; 3]]| -> Vec<f32> {
            (0..g.pixel_count())
                .map(|i| {
                    if g.is_empty_pixel(i) {
                        0.0
                    } else {
                        half(v[i][a])
                    }
                })
                .collect()
        };
        let got = |pass: &str| f32s(&blender.channels[&format!("View Layer.{pass}.{x}")]);
        assert_eq!(got("Position"), want(&g.position), "Position.{x}");
        assert_eq!(got("Normal"), want(&g.normal), "Normal.{x}");
    }
    let index = f32s(&blender.channels["View Layer.IndexMA.X"]);
    assert_eq!(
        index,
        g.material.iter().map(|&m| m as f32).collect::<Vec<_>>()
    );
}

/// A spectral frame (docs/spectral.md): OpenEXR reads `R,G,B,A`, one
/// `S0.<λ>nm` channel per band named as the spectral layout says, and the
/// `spectralLayoutVersion` attribute; `--half` stores the bands as HALF.
#[test]
fn openexr_reads_spectral_band_channels_and_the_layout_attribute() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Centres 400, 412.5, ... 700: commas in half of the names.
    let spectral = SCENE.replacen(
        "{\n",
        "{\n  \"spectral\": { \"start_nm\": 400, \"end_nm\": 700, \"step_nm\": 12.5 },\n",
        1,
    );
    let files = float_and_half(d, &spectral);
    let float = &files["float.exr"];
    let bands: Vec<String> = (0..25)
        .map(|i| {
            let nm = 400.0 + 12.5 * i as f64;
            if nm.fract() == 0.0 {
                format!("S0.{nm}nm")
            } else {
                format!("S0.{}nm", nm.to_string().replace('.', ","))
            }
        })
        .collect();
    assert!(bands.contains(&"S0.412,5nm".to_string()));
    for b in &bands {
        assert_eq!(float.channels[b].kind, "FLOAT", "{b}");
    }
    let others: Vec<&str> = float
        .channels
        .keys()
        .map(String::as_str)
        .filter(|n| !n.starts_with("S0."))
        .collect();
    assert_eq!(others.len(), 15, "RGBA and the AOVs: {others:?}");
    assert_eq!(float.channels.len(), 15 + 25);
    assert_eq!(float.text["spectralLayoutVersion"], "1.0");
    let ours = vkshade::ExrImage::read(&d.join("float.exr"), &Default::default()).unwrap();
    for (name, c) in &float.channels {
        assert_eq!(f32s(c), ours.channels[name], "{name}");
    }
    assert!(float.channels["S0.550nm"].values.iter().any(|&v| v > 0.01));

    let half = &files["half.exr"];
    assert_eq!(half.channels.len(), 4 + 25);
    assert!(half.channels.values().all(|c| c.kind == "HALF"));
    assert_eq!(half.text["spectralLayoutVersion"], "1.0");
}
