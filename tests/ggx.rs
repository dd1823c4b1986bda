//! GGX specular, the Principled Fresnel and the Principled diffuse
//! (docs/model.md): the oracle against values computed independently from
//! Cycles 3.4's formulas, the GPU against the oracle under the precision
//! rule (every light kind, culled or not, RGB and spectral, one light
//! window and several), and the scene format's rules for them.

mod common;

use common::*;
use glam::DVec3;
use vkshade::{
    Camera, Culling, DiffuseModel, Falloff, Fresnel, GBuffer, Light, Material, Principled,
    RenderOptions, Scene, SpecularModel,
};

/// Six materials, in the demo preset's order (floor, three spheres, an
/// object out of view, the box): Principled tinted, a Glossy BSDF, Lambert
/// and GGX with the Principled Fresnel and diffuse, Principled metallic,
/// Principled dielectric, and GGX below Cycles' roughness cut-off.
fn ggx_materials() -> Vec<Material> {
    vec![
        Principled {
            base_color: DVec3::new(0.8, 0.7, 0.2),
            specular: 0.8,
            specular_tint: 0.7,
            roughness: 0.45,
            ..Principled::default()
        }
        .material(),
        Material {
            diffuse: DVec3::ZERO,
            specular: DVec3::new(0.8, 0.7, 0.6),
            roughness: 0.5,
            ..Material::default()
        },
        Material {
            diffuse: DVec3::new(0.9, 0.2, 0.1),
            roughness: 0.3,
            diffuse_model: DiffuseModel::Principled,
            fresnel: Fresnel::Principled,
            f0: DVec3::new(0.04, 0.05, 0.06),
            ior: 1.45,
            ..Material::default()
        },
        Principled {
            base_color: DVec3::new(0.95, 0.64, 0.54),
            metallic: 1.0,
            roughness: 0.35,
            ..Principled::default()
        }
        .material(),
        Principled {
            base_color: DVec3::new(0.1, 0.5, 0.9),
            roughness: 0.25,
            ..Principled::default()
        }
        .material(),
        Material {
            roughness: 0.01,
            ka: 3.0,
            ..Material::default()
        },
    ]
}

fn ggx_scene(lights: Vec<Light>, camera: Camera, w: u32, h: u32) -> Scene {
    let mut s = scene_with(lights, camera, w, h);
    s.specular_model = SpecularModel::Ggx;
    s.materials = ggx_materials();
    s.validated().expect("a valid GGX scene")
}

fn ranged(mut l: Light, r: f64) -> Light {
    l.range = Some(r);
    l.falloff = Falloff::InverseSquare;
    l
}

fn every_kind() -> Vec<Light> {
    let mut lights = vec![
        directional([-0.4, -1.0, -0.3], [0.5, 0.45, 0.4]),
        point([2.5, 3.0, 3.0], [3.0, 2.8, 2.5]),
        spot(
            [0.0, 4.0, 0.5],
            [0.0, -1.0, -0.1],
            50.0,
            1.0,
            [2.0, 1.8, 1.5],
        ),
    ];
    for k in 0..40 {
        let t = k as f64 / 40.0;
        let (x, z) = ((t * 37.0).sin() * 4.0, (t * 23.0).cos() * 4.0);
        let l = if k % 3 == 0 {
            spot([x, 2.5, z], [0.1, -1.0, 0.0], 40.0, 2.0, [0.8, 0.6, 0.9])
        } else {
            point([x, 0.4 + t, z], [0.6, 0.9, 0.7])
        };
        lights.push(ranged(l, 2.0 + 2.0 * t));
    }
    lights
}

fn render_options(culling: Culling, px: u32) -> RenderOptions {
    RenderOptions {
        aovs: true,
        culling,
        pixels_per_invocation: Some(px),
        ..RenderOptions::default()
    }
}

#[test]
fn ggx_and_principled_materials_match_the_oracle_culled_or_not() {
    let cameras = [
        perspective(),
        Camera::Orthographic {
            direction: DVec3::new(0.2, -0.6, -1.0).normalize(),
        },
    ];
    for (c, camera) in cameras.into_iter().enumerate() {
        let s = ggx_scene(every_kind(), camera, 96, 64);
        let g = gbuffer_of(&s);
        let cpu = vkshade::render_oracle(&s, &g, true).unwrap();
        for (culling, px) in [
            (Culling::Off, 1),
            (Culling::Off, 8),
            (Culling::Host, 4),
            (Culling::Device, 1),
        ] {
            let (gpu, _) = render_gpu_stats(&s, &g, &render_options(culling, px));
            let r = check(&gpu, &cpu, &s);
            assert!(r.matches, "camera {c}, {culling:?}, {px} px: {r:#?}");
        }
        // The lobes are there to be compared: the specular AOV lights
        // every GGX material somewhere, and nothing below the cut-off.
        let aovs = cpu.aovs.as_ref().unwrap();
        for m in 0..s.materials.len() as u32 {
            let pixels: Vec<usize> = (0..g.pixel_count())
                .filter(|&i| !g.is_empty_pixel(i) && g.material[i] == m)
                .collect();
            let brightest = pixels
                .iter()
                .map(|&i| aovs.specular[i].iter().copied().fold(0.0, f32::max))
                .fold(0.0, f32::max);
            if m == 4 {
                assert!(pixels.is_empty(), "the preset's material 4 is out of view");
            } else if m == 5 {
                assert_eq!(brightest, 0.0, "roughness 0.01 is dark, as in Cycles");
            } else if c == 0 {
                assert!(brightest > 0.01, "material {m}: {brightest}");
            }
        }
    }
}

/// A 1×1 G-buffer: the point at the origin, normal +z, material 0.
fn one_pixel() -> GBuffer {
    let mut g = GBuffer::empty(1, 1).unwrap();
    g.position[0] = [0.0, 0.0, 0.0];
    g.normal[0] = [0.0, 0.0, 1.0];
    g.material[0] = 0;
    g
}

/// The notes' set-up (a Python transcription of Cycles 3.4's formulas,
/// evaluated independently of this code): the camera at (0.3, 0, 1), a
/// 1000 W point light at (-0.4, 0.2, 2), exported as vkshade exports
/// Blender's lights (P / 4π², inverse square).
fn reference_scene(material: Material) -> Scene {
    let mut s = scene_with(
        vec![Light {
            falloff: Falloff::InverseSquare,
            ..point(
                [-0.4, 0.2, 2.0],
                [1000.0 / (4.0 * std::f64::consts::PI.powi(2)); 3],
            )
        }],
        Camera::Perspective {
            position: DVec3::new(0.3, 0.0, 1.0),
        },
        1,
        1,
    );
    s.ambient = DVec3::ZERO;
    s.specular_model = SpecularModel::Ggx;
    s.materials = vec![material];
    s.validated().unwrap()
}

#[test]
fn the_oracle_and_the_gpu_give_cycles_values_at_one_point() {
    let g = one_pixel();
    // Glossy BSDF, roughness 0.5, colour 0.8: GlossDir × GlossCol.
    let glossy = Material {
        diffuse: DVec3::ZERO,
        specular: DVec3::splat(0.8),
        roughness: 0.5,
        ..Material::default()
    };
    // Principled defaults: GlossDir (GlossCol = 1) and DiffDir × DiffCol.
    let principled = Principled::default().material();
    for (name, material, diffuse, specular) in [
        ("glossy", glossy, 0.0, 17.497231),
        ("principled", principled, 4.7085408, 0.8762968),
    ] {
        let s = reference_scene(material);
        let cpu = vkshade::render_oracle(&s, &g, true).unwrap();
        let gpu = render_gpu_with(&s, &g, &render_options(Culling::Off, 1));
        for (path, image, tol) in [("oracle", &cpu, 1e-6), ("gpu", &gpu, 2e-5)] {
            let aovs = image.aovs.as_ref().unwrap();
            for (what, got, want) in [
                ("diffuse", aovs.diffuse[0], diffuse),
                ("specular", aovs.specular[0], specular),
            ] {
                for v in got {
                    let err = (f64::from(v) - want).abs() / want.max(1.0);
                    assert!(err < tol, "{name} {path} {what}: {v} against {want}");
                }
            }
        }
    }
}

#[test]
fn a_principled_material_expands_as_cycles_sets_up_its_closures() {
    // Specular 0.5 is an index of refraction of 1.5 and F0 0.04.
    let m = Principled::default().material();
    assert!((m.ior - 1.5).abs() < 1e-12, "{}", m.ior);
    assert!((m.f0 - DVec3::splat(0.04)).abs().max_element() < 1e-12);
    assert_eq!(m.diffuse, DVec3::splat(0.8));
    assert_eq!(m.specular, DVec3::ONE, "GlossCol of a Principled BSDF is 1");
    assert_eq!(
        (m.diffuse_model, m.fresnel),
        (DiffuseModel::Principled, Fresnel::Principled)
    );
    // Metallic: no diffuse, f0 the base colour.
    let base = DVec3::new(0.9, 0.6, 0.3);
    let metal = Principled {
        base_color: base,
        metallic: 1.0,
        ..Principled::default()
    }
    .material();
    assert_eq!(metal.diffuse, DVec3::ZERO);
    assert!((metal.f0 - base).abs().max_element() < 1e-12);
    // Full tint: 0.08 specular times the base over its luminance.
    let tinted = Principled {
        base_color: base,
        specular_tint: 1.0,
        ..Principled::default()
    }
    .material();
    let lum = 0.3 * 0.9 + 0.6 * 0.6 + 0.1 * 0.3;
    assert!((tinted.f0 - 0.04 * base / lum).abs().max_element() < 1e-12);
    // Specular 0 (and no metal): no specular light at all.
    let none = Principled {
        specular: 0.0,
        ..Principled::default()
    }
    .material();
    assert_eq!((none.f0, none.ior), (DVec3::ZERO, 1.0));
    let s = reference_scene(none);
    let cpu = vkshade::render_oracle(&s, &one_pixel(), true).unwrap();
    assert_eq!(cpu.aovs.unwrap().specular[0], [0.0; 3]);
}

#[test]
fn more_lights_than_one_window_with_the_principled_fresnel() {
    let lights: Vec<Light> = (0..40_000)
        .map(|k| {
            let t = k as f64 / 40_000.0;
            point([-2.0 + 4.0 * t, 2.5, 1.0], [2e-5, 1.5e-5 + 1e-5 * t, 1e-5])
        })
        .collect();
    let s = ggx_scene(lights, perspective(), 24, 16);
    let g = gbuffer_of(&s);
    let options = render_options(Culling::Off, 2);
    let (gpu, stats) = render_gpu_stats(&s, &g, &options);
    assert!(stats.light_windows >= 2, "{stats:?}");
    let cpu = vkshade::render_oracle(&s, &g, true).unwrap();
    let r = check(&gpu, &cpu, &s);
    assert!(r.matches, "RGB: {r:#?}");

    // The same in spectral mode: the Fresnel's per-band sums carried
    // between windows too.
    let spectral = s.upsampled(vkshade::spectral::Wavelengths::new(400.0, 700.0, 50.0).unwrap());
    assert!(
        spectral
            .materials
            .iter()
            .any(|m| m.fresnel == Fresnel::Principled)
    );
    let (gpu, stats) = render_gpu_stats(&spectral, &g, &options);
    assert!(stats.light_windows >= 2, "{stats:?}");
    let cpu = vkshade::render_oracle(&spectral, &g, true).unwrap();
    let r = check(&gpu, &cpu, &spectral);
    assert!(r.matches, "spectral: {r:#?}");
}

#[test]
fn a_spectral_ggx_scene_matches_the_oracle_band_by_band() {
    let s = ggx_scene(every_kind(), perspective(), 64, 48);
    let s = s.upsampled(vkshade::spectral::Wavelengths::new(400.0, 700.0, 10.0).unwrap());
    let g = gbuffer_of(&s);
    let cpu = vkshade::render_oracle(&s, &g, true).unwrap();
    for culling in [Culling::Off, Culling::Device] {
        let (gpu, _) = render_gpu_stats(&s, &g, &render_options(culling, 1));
        let r = check(&gpu, &cpu, &s);
        assert!(r.matches, "{culling:?}: {r:#?}");
        let (a, b) = (
            gpu.spectrum.as_ref().unwrap(),
            cpu.spectrum.as_ref().unwrap(),
        );
        let peak = b.values.iter().copied().fold(0.0, f32::max);
        let worst = a
            .values
            .iter()
            .zip(&b.values)
            .map(|(x, y)| (x - y).abs() / (y.abs() + 1e-3 * peak))
            .fold(0.0, f32::max);
        assert!(worst < 1e-3, "{culling:?}: band values off by {worst}");
    }
}

#[test]
fn a_ggx_scene_reads_back_as_itself() {
    let s = ggx_scene(every_kind(), perspective(), 32, 24);
    let text = serde_json::to_string(&s.to_json()).unwrap();
    let back = Scene::parse(&text, "<round trip>", std::path::Path::new(".")).unwrap();
    assert_eq!(back.materials, s.materials);
    assert_eq!(back.specular_model, SpecularModel::Ggx);
}

#[test]
fn the_scene_format_refuses_what_the_lobes_do_not_read() {
    let scene = |model: &str, material: &str| {
        format!(
            r#"{{"camera": {{"position": [0, 1, 5]}}, "specular_model": "{model}",
                "materials": [{material}], "gbuffer": {{"procedural": {{"preset": "demo"}}}}}}"#
        )
    };
    for (model, material, place, words) in [
        (
            "ggx",
            r#"{"exponent": 10}"#,
            "materials[0].exponent",
            "roughness",
        ),
        (
            "phong",
            r#"{"roughness": 0.5}"#,
            "materials[0].roughness",
            "GGX",
        ),
        (
            "blinn",
            r#"{"fresnel": "principled"}"#,
            "materials[0].fresnel",
            "GGX",
        ),
        (
            "ggx",
            r#"{"f0": [0.5, 0.5, 0.5]}"#,
            "materials[0].f0",
            "principled",
        ),
        (
            "ggx",
            r#"{"fresnel": "principled", "ior": 0.5}"#,
            "materials[0].ior",
            "[1, 100]",
        ),
        (
            "ggx",
            r#"{"roughness": 1.5}"#,
            "materials[0].roughness",
            "[0, 1]",
        ),
        (
            "phong",
            r#"{"principled": {"base_color": [1, 1, 1]}}"#,
            "materials[0].principled",
            "ggx",
        ),
        (
            "ggx",
            r#"{"principled": {"base_color": [1, 1, 1]}, "diffuse": [1, 0, 0]}"#,
            "materials[0].diffuse",
            "principled",
        ),
        (
            "ggx",
            r#"{"principled": {"base_color": [1, 1, 1], "metallic": 2}}"#,
            "materials[0].principled.metallic",
            "[0, 1]",
        ),
        (
            "ggx",
            r#"{"principled": {"base_color": [1, -1, 1]}}"#,
            "materials[0].principled.base_color[1]",
            "negative",
        ),
        (
            "ggx",
            r#"{"principled": {"color": [1, 1, 1]}}"#,
            "materials[0].principled",
            "unknown field",
        ),
        (
            "ggx",
            r#"{"fresnel": "schlick"}"#,
            "materials[0].fresnel",
            "unknown variant",
        ),
    ] {
        let e = Scene::parse(&scene(model, material), "t.json", std::path::Path::new("."))
            .expect_err(material)
            .to_string();
        assert!(
            e.starts_with(&format!("t.json: {place}")),
            "{material}: {e}"
        );
        assert!(e.contains(words), "{material}: {e}");
    }
    // Principled diffuse alone takes a roughness under any specular model.
    let s = Scene::parse(
        &scene(
            "phong",
            r#"{"diffuse_model": "principled", "roughness": 0.7}"#,
        ),
        "t.json",
        std::path::Path::new("."),
    )
    .unwrap();
    assert_eq!(s.materials[0].roughness, 0.7);
}
