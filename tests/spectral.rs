//! Spectral mode (docs/spectral.md): every spectral form and light type on
//! the GPU against the f64 oracle, culled, unculled, banded and past one
//! light window; the conversion against colour-science; the model's
//! properties per band; scene errors by JSON path; `scene expand`,
//! `compare` and `bench --spectral`; the metamers example.

mod common;

use std::path::Path;
use std::process::Command;

use common::spectral::every_form;
use common::*;
use vkshade::spectral::{Illuminant, Observer, Wavelengths};
use vkshade::{Culling, GBuffer, RenderOptions, Rendered, Scene};

fn parse(json: &str) -> Scene {
    Scene::parse(json, "<spectral test>", Path::new(".")).expect("a valid scene")
}

fn parse_err(json: &str) -> String {
    Scene::parse(json, "t.json", Path::new("."))
        .expect_err("an invalid scene")
        .to_string()
}

fn options(culling: Culling, px: Option<u32>, band_rows: Option<u32>) -> RenderOptions {
    RenderOptions {
        aovs: true,
        culling,
        pixels_per_invocation: px,
        band_rows,
        ..RenderOptions::default()
    }
}

/// GPU against oracle with the band channels compared too.
fn assert_matches(name: &str, s: &Scene, g: &GBuffer, o: &RenderOptions) -> (Rendered, Rendered) {
    let (gpu, stats) = render_gpu_stats(s, g, o);
    let cpu = vkshade::render_oracle(s, g, true).unwrap();
    let r = check(&gpu, &cpu, s);
    let bands = s.spectral.as_ref().unwrap().wavelengths.count as usize;
    assert_eq!(r.bands_compared, bands, "{name}: band channels compared");
    assert!(r.matches, "{name} ({stats:?}): {r:#?}");
    assert!(
        cpu.covered_pixels() > 0 && peak(&cpu) > 0.0,
        "{name}: a real image"
    );
    assert_eq!(
        gpu.aovs.as_ref().unwrap().lightcount,
        cpu.aovs.as_ref().unwrap().lightcount,
        "{name}: light counts"
    );
    // The AOVs are the RGB of the components' spectra.
    let (ga, ca) = (gpu.aovs.as_ref().unwrap(), cpu.aovs.as_ref().unwrap());
    let worst = ga
        .diffuse
        .iter()
        .zip(&ca.diffuse)
        .flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs()))
        .fold(0.0f32, f32::max);
    assert!(
        worst < 1e-3 * (1.0 + peak(&cpu)),
        "{name}: diffuse AOV off by {worst}"
    );
    (gpu, cpu)
}

#[test]
fn every_spectral_form_and_light_type_matches_the_oracle() {
    let s = parse(&every_form(96, 64, "phong"));
    let g = gbuffer_of(&s);
    let sp = s.spectral.as_ref().unwrap();
    assert_eq!(sp.wavelengths.count, 36);
    assert_eq!(sp.lights.len(), 85);
    for (culling, px, rows) in [
        (Culling::Off, None, None),
        (Culling::Host, None, None),
        (Culling::Host, Some(1), Some(8)),
        (Culling::Off, Some(4), Some(24)),
        (Culling::Host, Some(8), None),
    ] {
        let name = format!("culling {culling:?}, px {px:?}, band rows {rows:?}");
        let (gpu, _) = assert_matches(&name, &s, &g, &options(culling, px, rows));
        let spectrum = gpu.spectrum.as_ref().expect("band values");
        assert_eq!(spectrum.wavelengths_nm, sp.wavelengths.centres());
        assert_eq!(spectrum.values.len(), g.pixel_count() * 36);
    }
    // Device lists are the host's, bit for bit (the digests of every band's
    // lists): the same band values, bit for bit.
    let measured = |culling| vkshade::RenderOptions {
        measure_lists: true,
        ..options(culling, Some(1), Some(8))
    };
    let (host, host_stats) = render_gpu_stats(&s, &g, &measured(Culling::Host));
    let (device, stats) = render_gpu_stats(&s, &g, &measured(Culling::Device));
    assert_eq!(stats.cull_method, vkshade::CullMethod::Device);
    assert_eq!(stats.device_cull_overflows, 0, "{stats:?}");
    assert!(stats.bands > 1, "{stats:?}");
    assert_ne!(host_stats.lists_digest, 0);
    assert_eq!(host_stats.lists_digest, stats.lists_digest);
    assert!(
        host == device,
        "device lists shade a spectral frame as host lists do"
    );
    let blinn = parse(&every_form(64, 40, "blinn"));
    assert_matches(
        "blinn",
        &blinn,
        &gbuffer_of(&blinn),
        &options(Culling::Auto, None, None),
    );
}

#[test]
fn empty_pixels_hold_the_background_spectrum() {
    let s = parse(&every_form(64, 40, "phong"));
    let g = gbuffer_of(&s);
    let gpu = render_gpu_with(&s, &g, &options(Culling::Auto, None, Some(8)));
    let bg = &s.spectral.as_ref().unwrap().background;
    let spectrum = gpu.spectrum.as_ref().unwrap();
    let empty: Vec<usize> = (0..g.pixel_count())
        .filter(|&i| g.is_empty_pixel(i))
        .collect();
    assert!(!empty.is_empty());
    for i in empty {
        for (b, v) in bg.iter().enumerate() {
            assert_eq!(spectrum.values[i * 36 + b], *v as f32, "pixel {i} band {b}");
        }
        assert_eq!(gpu.rgba[i][3], 0.0);
    }
}

#[test]
fn more_lights_than_one_light_window_and_sixty_four_bands() {
    let lights: String = (0..40_000)
        .map(|k| {
            let t = k as f64 / 40_000.0;
            format!(
                r#"{{"type": "point", "position": [{:.4}, 2.5, 1], "color": {{"blackbody_k": {}}}, "luminance": 2e-5}}"#,
                -2.0 + 4.0 * t,
                2500 + (k % 13) * 500
            )
        })
        .collect::<Vec<_>>()
        .join(",");
    let scene = |bands: &str| {
        parse(&format!(
            r#"{{"spectral": {bands}, "camera": {{"position": [0, 2.6, 7.8]}}, "materials": [{{}}, {{"exponent": 40}}],
            "lights": [{lights}], "gbuffer": {{"procedural": {{"preset": "demo", "width": 24, "height": 16}}}}}}"#
        ))
    };
    let s = scene(r#"{"start_nm": 400, "end_nm": 700, "step_nm": 50}"#);
    let g = gbuffer_of(&s);
    let (_, stats) = render_gpu_stats(&s, &g, &options(Culling::Off, Some(2), None));
    assert!(stats.light_windows >= 2, "{stats:?}");
    assert_matches(
        "40000 lights",
        &s,
        &g,
        &options(Culling::Off, Some(2), None),
    );

    // 64 bands, the most a scene may have: 16 texels of sums a pixel.
    let wide = parse(
        &every_form(40, 24, "phong")
            .replace(
                r#"{"start_nm": 380, "end_nm": 730, "step_nm": 10}"#,
                r#"{"start_nm": 380, "end_nm": 695, "step_nm": 5}"#,
            )
            .replace(
                &format!(
                    "[{}]",
                    (0..36)
                        .map(|i| format!("{:.3}", 0.1 + 0.8 * i as f64 / 35.0))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                "[0.3, 0.5, 0.7]",
            ),
    );
    assert_eq!(wide.spectral.as_ref().unwrap().wavelengths.count, 64);
    assert_matches(
        "64 bands",
        &wide,
        &gbuffer_of(&wide),
        &options(Culling::Auto, None, None),
    );
}

#[test]
fn per_pixel_colours_are_upsampled_by_smits_on_both_paths() {
    let s = parse(&every_form(64, 40, "phong"));
    // The RGB demo's painted colours, on the spectral scene's G-buffer.
    let mut rgb = s.clone();
    rgb.spectral = None;
    let painted = GBuffer::for_scene(&rgb).unwrap();
    assert!(painted.albedo.is_some() && painted.gloss.is_some());
    assert!(
        gbuffer_of(&s).albedo.is_none(),
        "a spectral scene's preset paints nothing"
    );
    let (gpu, _) = assert_matches("painted", &s, &painted, &options(Culling::Auto, None, None));
    let plain = render_gpu_with(&s, &gbuffer_of(&s), &options(Culling::Auto, None, None));
    let moved = gpu
        .rgba
        .iter()
        .zip(&plain.rgba)
        .filter(|(a, b)| (a[0] - b[0]).abs() > 1e-3)
        .count();
    assert!(moved > 100, "the colours change the image: {moved} pixels");
}

/// The model is linear per band: twice a light's spectrum is twice its
/// light, and a band outside a light's spectrum gets none of it.
#[test]
fn doubling_a_spectrum_doubles_its_light_and_bands_outside_it_stay_dark() {
    let scene = |scale: f64| {
        parse(&format!(
            r#"{{"spectral": {{"start_nm": 400, "end_nm": 700, "step_nm": 20}},
            "camera": {{"position": [0, 2.6, 7.8]}}, "materials": [{{}}, {{"exponent": 30}}],
            "lights": [{{"type": "point", "position": [1, 3, 2],
                "color": {{"samples": [[600, 1], [650, 2]]}}, "intensity": {scale}}},
                {{"type": "spot", "position": [-1, 3, 2], "direction": [0, -1, -0.3], "cone_angle": 60,
                "color": {{"samples": [[600, 0.5], [660, 0.5]]}}, "intensity": {scale}}}],
            "gbuffer": {{"procedural": {{"preset": "demo", "width": 64, "height": 40}}}}}}"#
        ))
    };
    let (one, two) = (scene(1.0), scene(2.0));
    let g = gbuffer_of(&one);
    let o = options(Culling::Auto, None, None);
    let (a, _) = assert_matches("once", &one, &g, &o);
    let (b, _) = assert_matches("twice", &two, &g, &o);
    let (sa, sb) = (a.spectrum.unwrap(), b.spectrum.unwrap());
    let bands = sa.wavelengths_nm.clone();
    let mut lit = 0;
    for i in 0..g.pixel_count() {
        for (k, nm) in bands.iter().enumerate() {
            let (x, y) = (sa.values[i * 16 + k], sb.values[i * 16 + k]);
            if *nm < 600.0 || *nm > 660.0 {
                assert_eq!((x, y), (0.0, 0.0), "pixel {i} at {nm} nm: no light there");
            } else {
                assert!(
                    (y - 2.0 * x).abs() <= 1e-5 * (1.0 + y.abs()),
                    "pixel {i} {nm} nm: {x} {y}"
                );
                lit += usize::from(x > 0.0);
            }
        }
    }
    assert!(lit > 1000, "the lit bands are lit: {lit}");
}

/// Properties of the conversion itself, on the bands scenes use.
#[test]
fn a_flat_spectrum_has_y_one_and_d65_comes_out_white() {
    for bands in [
        Wavelengths::new(380.0, 730.0, 10.0),
        Wavelengths::new(400.0, 700.0, 5.0),
    ] {
        let b = bands.unwrap();
        let o = Observer::new(&b);
        assert!((o.luminance(&b.flat(1.0)) - 1.0).abs() < 1e-12);
        let white = o.rgb(&Illuminant::D65.spectrum(&b));
        let white = white / white.y;
        assert!(
            (white - vkshade::glam::DVec3::ONE).abs().max_element() < 0.01,
            "{white}"
        );
    }
}

/// vkshade's XYZ and linear sRGB of several spectra, checked by
/// colour-science (`scripts/check_spectral.py`, which `.ci/run` installs
/// the package for).
#[test]
fn the_conversion_agrees_with_colour_science() {
    let mut cases = Vec::new();
    for (start, end, step) in [
        (380.0, 730.0, 10.0),
        (400.0, 700.0, 5.0),
        (360.0, 830.0, 10.0),
    ] {
        let b = Wavelengths::new(start, end, step).unwrap();
        let o = Observer::new(&b);
        let spectra: Vec<(&str, Vec<f64>)> = vec![
            ("flat 1", b.flat(1.0)),
            ("D65", Illuminant::D65.spectrum(&b)),
            ("A", Illuminant::A.spectrum(&b)),
            ("blackbody 5000 K", vkshade::spectral::blackbody(&b, 5000.0)),
            (
                "narrow band at 550 nm",
                vkshade::spectral::from_samples(&[[540.0, 0.0], [550.0, 1.0], [560.0, 0.0]], &b),
            ),
            (
                "Smits cyan-ish",
                vkshade::spectral::smits(vkshade::glam::DVec3::new(0.1, 0.7, 0.9), &b),
            ),
        ];
        for (name, values) in spectra {
            cases.push(serde_json::json!({
                "name": format!("{name}, {start}-{end} nm every {step}"),
                "bands_nm": b.centres(),
                "step_nm": step,
                "values": values,
                "xyz": o.xyz(&values).to_array(),
                "rgb": o.rgb(&values).to_array(),
            }));
        }
    }
    // The check script takes one band layout per file.
    let dir = tempfile::tempdir().unwrap();
    let mut files = Vec::new();
    for (k, group) in cases
        .chunk_by(|a, b| a["bands_nm"] == b["bands_nm"])
        .enumerate()
    {
        let path = dir.path().join(format!("cases-{k}.json"));
        let doc = serde_json::json!({
            "bands_nm": group[0]["bands_nm"],
            "step_nm": group[0]["step_nm"],
            "cases": group,
        });
        std::fs::write(&path, doc.to_string()).unwrap();
        files.push(path);
    }
    assert_eq!(files.len(), 3);
    for f in files {
        run_check_script(&f);
    }
}

fn run_check_script(cases: &Path) {
    let o = Command::new("python3")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/check_spectral.py"))
        .arg(cases)
        .output()
        .expect("python3 runs (the tests need Python 3 with colour-science)");
    assert!(
        o.status.success(),
        "colour-science disagrees, or is missing (`python3 -m pip install colour-science`, as \
         .ci/run does):\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stdout).lines().count() >= 6);
}

#[test]
fn spectral_errors_name_the_json_path() {
    let base = |spectral: &str, material: &str, light: &str| {
        format!(
            r#"{{"spectral": {spectral}, "camera": {{"position": [0, 2, 8]}},
            "materials": [{material}], "lights": [{light}],
            "gbuffer": {{"procedural": {{"preset": "demo", "width": 8, "height": 8}}}}}}"#
        )
    };
    let ok_bands = r#"{"start_nm": 400, "end_nm": 700, "step_nm": 100}"#;
    let ok_light = r#"{"type": "point", "position": [0, 3, 0], "color": {"illuminant": "D65"}}"#;
    for (spectral, material, light, place, words) in [
        (
            r#"{"start_nm": 400, "end_nm": 700, "step_nm": 7}"#,
            "{}",
            ok_light,
            "spectral.step_nm",
            "whole",
        ),
        (
            r#"{"start_nm": 380, "end_nm": 780, "step_nm": 5}"#,
            "{}",
            ok_light,
            "spectral.step_nm",
            "64",
        ),
        (
            r#"{"start_nm": 300, "end_nm": 700, "step_nm": 10}"#,
            "{}",
            ok_light,
            "spectral.start_nm",
            "360",
        ),
        (
            r#"{"start_nm": 400, "end_nm": 900, "step_nm": 10}"#,
            "{}",
            ok_light,
            "spectral.end_nm",
            "830",
        ),
        (
            ok_bands,
            r#"{"diffuse": [0.1, 0.2]}"#,
            ok_light,
            "materials[0].diffuse",
            "4 values",
        ),
        (
            ok_bands,
            r#"{"diffuse": [0.1, 0.2, -0.3, 0.4]}"#,
            ok_light,
            "materials[0].diffuse[2]",
            "negative",
        ),
        (
            ok_bands,
            r#"{"specular": {"samples": [[500, 1], [450, 1]]}}"#,
            ok_light,
            "materials[0].specular.samples[1][0]",
            "increase",
        ),
        (
            ok_bands,
            r#"{"ambient": {"samples": [[500, -1]]}}"#,
            ok_light,
            "materials[0].ambient.samples[0][1]",
            "negative",
        ),
        (
            ok_bands,
            "{}",
            r#"{"type": "point", "position": [0, 3, 0], "color": {"illuminant": "F2"}}"#,
            "lights[0].color.illuminant",
            "D65",
        ),
        (
            ok_bands,
            "{}",
            r#"{"type": "point", "position": [0, 3, 0], "color": {"blackbody_k": 50}}"#,
            "lights[0].color.blackbody_k",
            "100",
        ),
        (
            ok_bands,
            "{}",
            r#"{"type": "point", "position": [0, 3, 0], "luminance": 2, "chroma": [1, 1, 1]}"#,
            "lights[0].chroma",
            "chroma",
        ),
        (
            ok_bands,
            "{}",
            r#"{"type": "point", "position": [0, 3, 0], "luminance": 2}"#,
            "lights[0]",
            "color",
        ),
        (
            ok_bands,
            "{}",
            r#"{"type": "point", "position": [0, 3, 0], "color": [0, 0, 0, 0], "luminance": 2}"#,
            "lights[0].color",
            "luminance",
        ),
    ] {
        let e = parse_err(&base(spectral, material, light));
        assert!(e.starts_with(&format!("t.json: {place}: ")), "{place}: {e}");
        assert!(e.contains(words), "{place}: {e}");
    }
    // Spectra need bands.
    let rgb = base(ok_bands, r#"{"diffuse": {"illuminant": "D65"}}"#, ok_light)
        .replace(&format!(r#""spectral": {ok_bands},"#), "");
    let e = parse_err(&rgb);
    assert!(
        e.starts_with("t.json: materials[0].diffuse: ") && e.contains("spectral"),
        "{e}"
    );
    let e = parse_err(&base(
        ok_bands,
        r#"{"diffuse": {"illuminant": "D65", "x": 1}}"#,
        ok_light,
    ));
    assert!(
        e.contains("materials[0].diffuse") && e.contains("a colour"),
        "{e}"
    );
}

#[test]
fn luminance_scales_a_spectrum_to_cie_y_and_defaults_are_flat() {
    let s = parse(
        r#"{"spectral": {"start_nm": 380, "end_nm": 730, "step_nm": 10},
        "camera": {"position": [0, 2, 8]}, "materials": [{}],
        "lights": [{"type": "point", "position": [0, 3, 0], "color": {"blackbody_k": 4000},
                    "luminance": 2.5, "intensity": 2}],
        "gbuffer": {"procedural": {"preset": "demo", "width": 8, "height": 8}}}"#,
    );
    let sp = s.spectral.as_ref().unwrap();
    let o = Observer::new(&sp.wavelengths);
    assert!((o.luminance(&sp.lights[0]) - 5.0).abs() < 1e-9);
    assert_eq!(
        sp.materials[0].diffuse,
        vec![0.8; 36],
        "the default grey is flat"
    );
    assert_eq!(sp.materials[0].specular, vec![1.0; 36]);
    assert_eq!(sp.ambient, vec![0.0; 36]);
}

/// examples/metamers.json: two spheres whose reflectances differ but look
/// alike in daylight part under a sodium-vapour lamp, which RGB rendering
/// cannot show. It matches the oracle, its pair is metameric under D65,
/// and its oracle pixels agree with colour-science's conversion.
#[test]
fn the_metamers_example_matches_the_oracle_and_its_pair_parts_under_sodium() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/metamers.json");
    let s = Scene::load(&path).unwrap();
    let sp = s.spectral.as_ref().unwrap();
    let g = gbuffer_of(&s);
    let (_, cpu) = assert_matches("metamers", &s, &g, &options(Culling::Auto, None, None));

    let o = Observer::new(&sp.wavelengths);
    let under = |light: &[f64], r: &[f64]| {
        let lit: Vec<f64> = light.iter().zip(r).map(|(l, r)| l * r).collect();
        o.rgb(&lit)
    };
    let (a, b) = (&sp.materials[2].diffuse, &sp.materials[3].diffuse);
    assert_ne!(a, b);
    let (daylight, sodium) = (&sp.lights[0], &sp.lights[1]);
    let (da, db) = (under(daylight, a), under(daylight, b));
    assert!(
        (da - db).abs().max_element() < 0.005 * da.max_element(),
        "{da} {db}"
    );
    let (na, nb) = (under(sodium, a), under(sodium, b));
    let y = vkshade::spectral::srgb_luminance_weights();
    assert!(na.dot(y) > 2.0 * nb.dot(y), "sodium parts them: {na} {nb}");

    // A few covered pixels of the oracle's image, bands and RGB, checked by
    // colour-science.
    let spectrum = cpu.spectrum.as_ref().unwrap();
    let n = spectrum.wavelength_count();
    let picked: Vec<usize> = (0..g.pixel_count())
        .filter(|&i| !g.is_empty_pixel(i))
        .step_by(4999)
        .take(12)
        .collect();
    assert!(picked.len() >= 6);
    let cases: Vec<serde_json::Value> = picked
        .iter()
        .map(|&i| {
            let values: Vec<f64> = spectrum.values[i * n..(i + 1) * n]
                .iter()
                .map(|&v| v as f64)
                .collect();
            serde_json::json!({
                "name": format!("metamers pixel {i}"),
                "values": values,
                "xyz": o.xyz(&values).to_array(),
                "rgb": cpu.rgba[i][..3].iter().map(|&v| v as f64).collect::<Vec<_>>(),
            })
        })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("metamers.json");
    let doc = serde_json::json!({"bands_nm": spectrum.wavelengths_nm, "step_nm": sp.wavelengths.step_nm, "cases": cases});
    std::fs::write(&file, doc.to_string()).unwrap();
    run_check_script(&file);
}
