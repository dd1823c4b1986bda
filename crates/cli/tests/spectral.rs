//! Spectral mode through the command line: `scene expand`, `render`,
//! `compare` and `batch` of spectral frames, `bench --spectral`, and
//! spectra past the device's limits refused before they are generated.

mod common;

use common::spectral::every_form;
use common::*;
use vkshade::spectral::{Observer, Wavelengths};
use vkshade::{Rendered, Scene};

#[test]
fn expand_writes_every_spectrum_per_band_and_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_scene(d, "s.json", &every_form(16, 8, "phong"));
    let o = run(d, "scene expand s.json -o x.json");
    assert_eq!(code(&o), 0, "{:?}", text(&o));
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("x.json")).unwrap()).unwrap();
    assert_eq!(doc["spectral"]["step_nm"], 10.0);
    assert_eq!(doc["lights"].as_array().unwrap().len(), 85);
    for l in doc["lights"].as_array().unwrap() {
        assert_eq!(l["color"].as_array().map(Vec::len), Some(36), "{l}");
    }
    for m in doc["materials"].as_array().unwrap() {
        for k in ["diffuse", "specular", "ambient"] {
            assert_eq!(m[k].as_array().map(Vec::len), Some(36), "{m}");
        }
    }
    let a = Scene::load(&d.join("s.json")).unwrap();
    let b = Scene::load(&d.join("x.json")).unwrap();
    let (sa, sb) = (a.spectral.unwrap(), b.spectral.unwrap());
    assert_eq!(sa.wavelengths, sb.wavelengths);
    let close = |x: &[f64], y: &[f64]| {
        x.iter()
            .zip(y)
            .all(|(p, q)| (p - q).abs() <= 1e-12 * (1.0 + p.abs()))
    };
    assert!(sa.lights.iter().zip(&sb.lights).all(|(x, y)| close(x, y)));
    assert!(close(&sa.background, &sb.background));
    assert!(
        sa.materials
            .iter()
            .zip(&sb.materials)
            .all(|(x, y)| close(&x.diffuse, &y.diffuse))
    );
}

/// `render --check` and `compare` compare the band channels too: a
/// difference in one band alone fails.
#[test]
fn compare_checks_band_channels_and_the_cli_renders_spectral_exrs() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_scene(d, "s.json", &every_form(48, 32, "phong"));
    let o = run(d, "render s.json -o gpu.exr --aovs");
    assert_eq!(code(&o), 0, "{:?}", text(&o));
    let o = run(d, "render s.json -o cpu.exr --backend cpu --check gpu.exr");
    assert_eq!(code(&o), 0, "{:?}", text(&o));
    let o = run(d, "compare gpu.exr cpu.exr");
    let (out, _) = text(&o);
    assert_eq!(code(&o), 0, "{out}");
    assert!(out.contains("band channels compared: 36"), "{out}");

    // luminance.Y is the CIE Y of each pixel's bands.
    let gpu = vkshade::ExrImage::read(&d.join("gpu.exr"), &Default::default()).unwrap();
    let bands = gpu.spectrum().unwrap();
    let observer = Observer::new(&Wavelengths::new(380.0, 730.0, 10.0).unwrap());
    let mut covered = 0;
    for (i, y) in gpu.channels["luminance.Y"].iter().enumerate() {
        if gpu.channels["A"][i] == 0.0 {
            assert_eq!(*y, 0.0);
            continue;
        }
        covered += 1;
        let values: Vec<f64> = bands.values[i * 36..(i + 1) * 36]
            .iter()
            .map(|&v| v as f64)
            .collect();
        let want = observer.luminance(&values);
        assert!(
            (*y as f64 - want).abs() <= 1e-4 * (1.0 + want),
            "pixel {i}: {y} against {want}"
        );
    }
    assert!(covered > 100);

    // A batch of spectral frames writes the same bands.
    std::fs::write(
        d.join("frames.json"),
        r#"[{"scene": "s.json", "output": "b/one.exr"}, {"scene": "s.json", "output": "b/two.exr"}]"#,
    )
    .unwrap();
    let o = run(d, "batch frames.json");
    assert_eq!(code(&o), 0, "{:?}", text(&o));
    for f in ["b/one.exr", "b/two.exr"] {
        let o = run(d, &format!("compare {f} cpu.exr"));
        let (out, _) = text(&o);
        assert_eq!(code(&o), 0, "{f}: {out}");
        assert!(out.contains("band channels compared: 36"), "{out}");
    }

    // One band of the covered pixels moved by 1%: RGB barely, the band
    // channel past the tolerance.
    let mut img = vkshade::ExrImage::read(&d.join("cpu.exr"), &Default::default()).unwrap();
    let alpha = img.channels["A"].clone();
    for (v, a) in img
        .channels
        .get_mut("S0.450nm")
        .unwrap()
        .iter_mut()
        .zip(&alpha)
    {
        if *a > 0.0 {
            *v *= 1.01;
        }
    }
    let spectrum = img.spectrum().unwrap();
    let r = Rendered {
        width: img.width,
        height: img.height,
        rgba: img.rgba().unwrap(),
        aovs: None,
        spectrum: Some(spectrum),
    };
    r.write_exr(
        &d.join("moved.exr"),
        &Default::default(),
        &Default::default(),
    )
    .unwrap();
    let o = run(d, "compare moved.exr gpu.exr");
    let (out, _) = text(&o);
    assert_ne!(code(&o), 0, "{out}");
    assert!(out.contains("channel S0.450nm"), "{out}");
}

#[test]
fn bench_measures_spectral_cases_against_rgb() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = run(
        d,
        "bench --lights 16 --ranged no --resolution 48x27 --runs 1 --warmup 0 --no-cpu --spectral 8,36 --json b.json",
    );
    let (out, err) = text(&o);
    assert_eq!(code(&o), 0, "{out}\n{err}");
    assert!(out.contains("spectral, 36 bands: "), "{out}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("b.json")).unwrap()).unwrap();
    let cases = report["cases"].as_array().unwrap();
    let bands: Vec<u64> = cases
        .iter()
        .map(|c| c["spectral_bands"].as_u64().unwrap())
        .collect();
    assert_eq!(bands, [0, 8, 36]);
    assert!(cases[0]["cost_vs_rgb"].is_null());
    for c in &cases[1..] {
        let ratio = c["cost_vs_rgb"].as_f64().unwrap();
        let expect = c["device_ms"].as_f64().unwrap() / cases[0]["device_ms"].as_f64().unwrap();
        assert!((ratio - expect).abs() < 1e-9 * expect);
    }
}

/// Lights whose spectra would not fit one texel buffer are refused before
/// any is generated, with the limit and how many would fit.
#[test]
fn lights_whose_spectra_would_not_fit_are_refused_early() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_scene(
        d,
        "huge.json",
        r#"{"spectral": {"start_nm": 380, "end_nm": 730, "step_nm": 10}, "camera": {"position": [0, 2, 8]},
        "materials": [{}], "light_sets": [{"kind": "point", "count": 16000000, "seed": 1,
        "bounds": {"min": [-4, 0.3, -4], "max": [4, 3, 4]}, "luminance": [0.1, 0.5]}],
        "gbuffer": {"procedural": {"preset": "demo", "width": 8, "height": 8}}}"#,
    );
    let o = run(d, "render huge.json -o h.exr");
    let (_, err) = text(&o);
    assert_eq!(code(&o), 1, "{err}");
    assert!(
        err.contains("spectra of 36 bands") && err.contains("maxTexelBufferElements"),
        "{err}"
    );
    assert!(!d.join("h.exr").exists());
}
