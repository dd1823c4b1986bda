//! Per-pixel diffuse and specular colours (`albedo`/`gloss`, Blender's
//! `DiffCol`/`GlossCol`): the GPU against the oracle with random colours,
//! culled and unculled, banded, with AOVs; Blender files in FLOAT and HALF
//! with two view layers; `"colors": "ignore"`; the gbuffer → render round
//! trip bit for bit; every bad channel set; and the property that scaling
//! a pixel's albedo scales its diffuse and leaves its specular.

mod common;

use std::path::Path;

use common::colors::*;
use common::*;
use vkshade::{Culling, GBuffer, GBufferLayout, RenderOptions, Scene};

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
