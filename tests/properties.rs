//! Properties of the model (SHADING.md), checked on the oracle and on the
//! GPU: physics-style statements rather than pixel references.

mod common;

use common::*;
use glam::DVec3;
use vkshade::gbuffer::GBuffer;
use vkshade::image::Rendered;
use vkshade::oracle;
use vkshade::scene::{Falloff, LightKind, Scene};

/// Both renders of a scene, with AOVs.
fn both(s: &Scene) -> [Rendered; 2] {
    let g = gbuffer_of(s);
    [oracle::render(s, &g, true), render_gpu(s, &g)]
}

fn position(g: &GBuffer, i: usize) -> Option<DVec3> {
    (!g.is_empty_pixel(i)).then(|| DVec3::from(g.position[i].map(f64::from)))
}

#[test]
fn a_light_with_range_r_adds_nothing_at_distance_r_or_more() {
    for falloff in [Falloff::None, Falloff::InverseSquare] {
        let center = DVec3::new(0.3, 0.4, 0.8);
        let range = 1.6;
        let mut l = point(center.to_array(), [3.0, 3.0, 3.0]);
        l.range = Some(range);
        l.falloff = falloff;
        let s = small_scene(vec![l]);
        let g = gbuffer_of(&s);
        let [cpu, gpu] = both(&s);
        let (mut inside, mut outside) = (0, 0);
        for i in 0..g.pixel_count() {
            let Some(p) = position(&g, i) else { continue };
            let d = (p - center).length();
            // Keep clear of f32's view of the boundary.
            if d >= range * (1.0 + 1e-5) {
                outside += 1;
                for img in [&cpu, &gpu] {
                    assert_eq!(lit(img, i), [0.0; 3], "pixel {i} at distance {d}");
                    assert_eq!(img.aovs.as_ref().unwrap().lightcount[i], 0);
                }
            } else if d < range * 0.9 && lit(&cpu, i)[0] > 0.0 {
                inside += 1;
                assert!(lit(&gpu, i)[0] > 0.0);
            }
        }
        assert!(
            inside > 50 && outside > 50,
            "the range must cut through the view: {inside} in, {outside} out"
        );
    }
}

#[test]
fn a_spot_adds_nothing_outside_its_cone() {
    let (apex, aim, cone) = (
        DVec3::new(-0.5, 4.0, 0.5),
        DVec3::new(0.2, -1.0, 0.1).normalize(),
        35.0f64,
    );
    let s = small_scene(vec![spot(
        apex.to_array(),
        aim.to_array(),
        cone,
        2.0,
        [4.0, 4.0, 4.0],
    )]);
    let g = gbuffer_of(&s);
    let [cpu, gpu] = both(&s);
    let cos_half = (cone.to_radians() / 2.0).cos();
    let (mut inside, mut outside) = (0, 0);
    for i in 0..g.pixel_count() {
        let Some(p) = position(&g, i) else { continue };
        let cos_phi = (p - apex).normalize().dot(aim);
        if cos_phi < cos_half - 1e-4 {
            outside += 1;
            for img in [&cpu, &gpu] {
                assert_eq!(lit(img, i), [0.0; 3], "pixel {i}, cos φ {cos_phi}");
            }
        } else if cos_phi > cos_half + 1e-4 && lit(&cpu, i)[0] > 0.0 {
            inside += 1;
            assert!(lit(&gpu, i)[0] > 0.0);
        }
    }
    assert!(inside > 50 && outside > 50, "{inside} in, {outside} out");
}

#[test]
fn doubling_a_lights_colour_doubles_its_contribution() {
    let lights = |k: f64| {
        vec![
            point([0.5, 3.0, 2.0], [1.0 * k, 0.7 * k, 0.3 * k]),
            spot(
                [0.0, 4.0, 0.5],
                [0.0, -1.0, -0.1],
                60.0,
                3.0,
                [2.0 * k, 2.0 * k, 1.0 * k],
            ),
            directional([-0.3, -1.0, -0.2], [0.4 * k, 0.4 * k, 0.4 * k]),
        ]
    };
    let [cpu1, gpu1] = both(&small_scene(lights(1.0)));
    let [cpu2, gpu2] = both(&small_scene(lights(2.0)));
    for (one, two) in [(&cpu1, &cpu2), (&gpu1, &gpu2)] {
        let mut lit_pixels = 0;
        for i in 0..one.rgba.len() {
            // Scaling by two is exact in binary floating point.
            let (a, b) = (lit(one, i), lit(two, i));
            assert_eq!(b, a.map(|v| 2.0 * v), "pixel {i}");
            lit_pixels += usize::from(a[0] > 0.0);
        }
        assert!(lit_pixels > 1000);
    }
}

#[test]
fn contributions_add_up_light_by_light() {
    let a = point([0.5, 3.0, 2.0], [1.0, 0.7, 0.3]);
    let b = spot(
        [0.0, 4.0, 0.5],
        [0.0, -1.0, -0.1],
        60.0,
        3.0,
        [2.0, 2.0, 1.0],
    );
    let [both_cpu, _] = both(&small_scene(vec![a, b]));
    let [a_cpu, _] = both(&small_scene(vec![a]));
    let [b_cpu, _] = both(&small_scene(vec![b]));
    for i in 0..both_cpu.rgba.len() {
        let (x, y, z) = (lit(&both_cpu, i), lit(&a_cpu, i), lit(&b_cpu, i));
        for c in 0..3 {
            assert!(
                (x[c] - (y[c] + z[c])).abs() <= 1e-6 * (1.0 + x[c].abs()),
                "pixel {i}"
            );
        }
    }
}

#[test]
fn a_light_behind_the_surface_adds_nothing() {
    // Below the floor, pointing up into it.
    let s = small_scene(vec![
        point([0.0, -0.5, 0.0], [5.0, 5.0, 5.0]),
        spot(
            [1.0, -2.0, 1.0],
            [0.0, 1.0, 0.0],
            120.0,
            1.0,
            [5.0, 5.0, 5.0],
        ),
    ]);
    let g = gbuffer_of(&s);
    let [cpu, gpu] = both(&s);
    let floor: Vec<usize> = (0..g.pixel_count())
        .filter(|&i| !g.is_empty_pixel(i) && g.material[i] == 0)
        .collect();
    assert!(floor.len() > 500);
    for &i in &floor {
        for img in [&cpu, &gpu] {
            assert_eq!(lit(img, i), [0.0; 3]);
            let bg_free = img.aovs.as_ref().unwrap().ambient[i];
            assert_eq!(img.rgba[i][..3], bg_free, "only ambient reaches pixel {i}");
        }
    }
}

#[test]
fn aovs_add_up_to_the_colour_on_both_paths() {
    let s = small_scene(vec![
        point([0.5, 3.0, 2.0], [1.0, 0.7, 0.3]),
        spot(
            [0.0, 4.0, 0.5],
            [0.0, -1.0, -0.1],
            60.0,
            3.0,
            [2.0, 2.0, 1.0],
        ),
        directional([-0.3, -1.0, -0.2], [0.4, 0.4, 0.4]),
    ]);
    for img in both(&s) {
        let a = img.aovs.as_ref().unwrap();
        for i in 0..img.rgba.len() {
            if img.rgba[i][3] == 0.0 {
                continue;
            }
            for c in 0..3 {
                let sum = a.ambient[i][c] + a.diffuse[i][c] + a.specular[i][c];
                assert!(
                    (sum - img.rgba[i][c]).abs()
                        <= 2.0 * f32::EPSILON * img.rgba[i][c].abs().max(1e-30)
                );
            }
        }
    }
}

#[test]
fn ambient_alone_is_ka_times_ambient_light_times_material_ambient() {
    let mut s = small_scene(vec![]);
    s.ambient = DVec3::new(0.2, 0.3, 0.4);
    let g = gbuffer_of(&s);
    for img in both(&s) {
        for i in (0..g.pixel_count()).filter(|&i| !g.is_empty_pixel(i)) {
            let m = &s.materials[g.material[i] as usize];
            let want = (m.ka * (s.ambient * m.ambient)).as_vec3().to_array();
            for c in 0..3 {
                assert!((img.rgba[i][c] - want[c]).abs() <= 1e-6 * want[c].max(1.0));
            }
        }
    }
}

#[test]
fn luminance_and_chroma_mean_the_same_as_rgb() {
    let scene_json = |light: &str| {
        format!(
            r#"{{"camera": {{"position": [0, 2.6, 7.8]}}, "materials": [{{}}],
                "lights": [{light}], "gbuffer": {{"procedural": {{"preset": "demo", "width": 48, "height": 32}}}}}}"#
        )
    };
    let rgb = Scene::parse(
        &scene_json(
            r#"{"type": "point", "position": [0, 3, 2], "color": [0.6, 0.3, 0.1], "intensity": 2}"#,
        ),
        "rgb",
        std::path::Path::new("."),
    )
    .unwrap();
    let lum = Scene::parse(
        &scene_json(
            r#"{"type": "point", "position": [0, 3, 2], "luminance": 2.0, "chroma": [6, 3, 1]}"#,
        ),
        "lum",
        std::path::Path::new("."),
    )
    .unwrap();
    assert!(
        (rgb.lights[0].color - lum.lights[0].color)
            .abs()
            .max_element()
            < 1e-12
    );
    let LightKind::Point { .. } = rgb.lights[0].kind else {
        panic!()
    };
    let [a, _] = both(&rgb);
    let [b, _] = both(&lum);
    assert!(check(&a, &b, &rgb).matches);
}
