//! The GPU path against the f64 oracle, under docs/model.md's precision rule,
//! for each part of the model on its own and for a mixed scene of many
//! lights. Every render runs with the validation layer on.

mod common;

use common::*;
use glam::DVec3;
use vkshade::{Camera, Falloff, LightKind, Scene, SpecularModel};

const ABOVE: [f64; 3] = [0.5, 3.0, 2.0];

#[test]
fn a_point_light_alone() {
    let (_, cpu) =
        assert_gpu_matches_oracle("point", &small_scene(vec![point(ABOVE, [2.0, 1.5, 1.0])]));
    assert!(peak(&cpu) > 0.5, "the point light lights the scene");
}

#[test]
fn a_directional_light_alone() {
    let s = small_scene(vec![directional([-0.3, -1.0, -0.2], [0.9, 0.8, 0.7])]);
    let (_, cpu) = assert_gpu_matches_oracle("directional", &s);
    assert!(peak(&cpu) > 0.5);
}

#[test]
fn a_spot_light_alone() {
    let s = small_scene(vec![spot(
        [0.0, 4.0, 0.5],
        [0.0, -1.0, -0.1],
        40.0,
        8.0,
        [3.0, 2.5, 2.0],
    )]);
    let (_, cpu) = assert_gpu_matches_oracle("spot", &s);
    assert!(peak(&cpu) > 0.5);
}

#[test]
fn spot_lights_at_many_cone_angles_and_exponents() {
    for cone in [1.0, 20.0, 45.0, 90.0, 135.0, 179.0, 180.0] {
        for exponent in [0.0, 1.0, 50.0] {
            let s = small_scene(vec![spot(
                [0.3, 3.5, 1.0],
                [-0.1, -1.0, -0.3],
                cone,
                exponent,
                [4.0, 3.0, 2.0],
            )]);
            assert_gpu_matches_oracle(&format!("spot-{cone}-{exponent}"), &s);
        }
    }
}

#[test]
fn a_cone_of_180_degrees_lights_the_whole_half_space() {
    // Aimed straight down from above the floor: every floor point is inside.
    let s = small_scene(vec![spot(
        [0.0, 6.0, 0.0],
        [0.0, -1.0, 0.0],
        180.0,
        0.0,
        [1.0, 1.0, 1.0],
    )]);
    let (gpu, cpu) = assert_gpu_matches_oracle("spot-180-floor", &s);
    let g = gbuffer_of(&s);
    let floor: Vec<usize> = (0..g.pixel_count())
        .filter(|&i| !g.is_empty_pixel(i) && g.material[i] == 0)
        .collect();
    assert!(floor.len() > 100);
    for i in floor {
        assert!(lit(&cpu, i)[0] > 0.0, "oracle: floor pixel {i} is unlit");
        assert!(lit(&gpu, i)[0] > 0.0, "GPU: floor pixel {i} is unlit");
    }
}

#[test]
fn grazing_light() {
    // Almost parallel to the floor: ndotl is tiny but positive there.
    let s = small_scene(vec![directional([1.0, -0.002, 0.3], [5.0, 5.0, 5.0])]);
    let (gpu, cpu) = assert_gpu_matches_oracle("grazing", &s);
    let g = gbuffer_of(&s);
    let floor = (0..g.pixel_count())
        .find(|&i| !g.is_empty_pixel(i) && g.material[i] == 0)
        .unwrap();
    let (d_cpu, d_gpu) = (
        cpu.aovs.as_ref().unwrap().diffuse[floor][0],
        gpu.aovs.as_ref().unwrap().diffuse[floor][0],
    );
    assert!(
        d_cpu > 0.0 && d_cpu < 0.01,
        "grazing diffuse on the floor is small but not zero: {d_cpu}"
    );
    assert!((d_gpu - d_cpu).abs() <= 1e-4 * d_cpu + 1e-6);
}

#[test]
fn back_facing_light_adds_nothing() {
    // From below: the floor faces away, so it gets ambient only.
    let s = small_scene(vec![
        directional([0.0, 1.0, 0.0], [5.0, 5.0, 5.0]),
        point([0.0, -1.0, 0.0], [9.0, 9.0, 9.0]),
    ]);
    let (gpu, cpu) = assert_gpu_matches_oracle("back-facing", &s);
    let g = gbuffer_of(&s);
    let mut floor = 0;
    for i in (0..g.pixel_count()).filter(|&i| !g.is_empty_pixel(i) && g.material[i] == 0) {
        floor += 1;
        assert_eq!(lit(&cpu, i), [0.0; 3], "oracle pixel {i}");
        assert_eq!(lit(&gpu, i), [0.0; 3], "GPU pixel {i}");
        assert_eq!(gpu.aovs.as_ref().unwrap().lightcount[i], 0);
    }
    assert!(floor > 100);
    // The spheres' undersides do face the lights.
    assert!(peak(&cpu) > 0.5);
}

#[test]
fn specular_exponents_0_1_32_and_500() {
    for exponent in [0.0, 1.0, 32.0, 500.0] {
        let mut s = small_scene(vec![
            point(ABOVE, [1.0, 1.0, 1.0]),
            directional([0.2, -1.0, -0.6], [0.5, 0.5, 0.5]),
        ]);
        for m in &mut s.materials {
            m.exponent = exponent;
            m.ks = 1.0;
        }
        assert_gpu_matches_oracle(&format!("exponent-{exponent}"), &s);
    }
}

#[test]
fn unnormalised_normals() {
    let s = small_scene(vec![
        point(ABOVE, [2.0, 2.0, 2.0]),
        spot(
            [0.0, 4.0, 1.0],
            [0.0, -1.0, 0.0],
            60.0,
            2.0,
            [2.0, 2.0, 2.0],
        ),
    ]);
    let mut g = gbuffer_of(&s);
    let reference = gbuffer_of(&s);
    for (i, n) in g.normal.iter_mut().enumerate() {
        // Lengths from 0.01 to 100, all well above the empty threshold.
        let scale = 10f32.powf(((i * 7919) % 401) as f32 / 100.0 - 2.0);
        *n = n.map(|c| c * scale);
    }
    let (gpu, cpu) = assert_gpu_matches_oracle_on("unnormalised", &s, &g);
    // Normalising in the shader means the scale changes nothing.
    let (_, cpu_unit) = assert_gpu_matches_oracle_on("unnormalised-reference", &s, &reference);
    assert!(check(&gpu, &cpu_unit, &s).matches);
    assert!(check(&cpu, &cpu_unit, &s).matches);
}

#[test]
fn empty_pixels_get_the_background_and_alpha_0() {
    let s = small_scene(vec![point(ABOVE, [1.0, 1.0, 1.0])]);
    let g = gbuffer_of(&s);
    let (gpu, cpu) = assert_gpu_matches_oracle("empty", &s);
    let empty: Vec<usize> = (0..g.pixel_count())
        .filter(|&i| g.is_empty_pixel(i))
        .collect();
    assert!(empty.len() > 100, "the demo view has sky");
    let bg = s.background.as_vec3();
    for i in empty {
        for img in [&gpu, &cpu] {
            assert_eq!(img.rgba[i], [bg.x, bg.y, bg.z, 0.0]);
        }
    }
}

#[test]
fn orthographic_camera() {
    let camera = Camera::Orthographic {
        direction: DVec3::new(-0.3, -0.6, -1.0).normalize(),
    };
    let s = scene_with(
        vec![
            point(ABOVE, [2.0, 2.0, 2.0]),
            directional([0.3, -1.0, 0.1], [0.6, 0.6, 0.6]),
        ],
        camera,
        96,
        64,
    );
    let (_, cpu) = assert_gpu_matches_oracle("orthographic", &s);
    assert!(cpu.covered_pixels() > 1000);
}

#[test]
fn perspective_camera_from_another_side() {
    let camera = Camera::Perspective {
        position: DVec3::new(-5.0, 1.2, -4.0),
    };
    let s = scene_with(
        vec![point([-2.0, 2.0, -2.0], [3.0, 3.0, 3.0])],
        camera,
        80,
        60,
    );
    assert_gpu_matches_oracle("perspective-side", &s);
}

#[test]
fn blinn_phong() {
    let mut s = small_scene(vec![
        point(ABOVE, [2.0, 2.0, 2.0]),
        spot(
            [-1.0, 3.0, 1.0],
            [0.3, -1.0, -0.2],
            50.0,
            3.0,
            [2.0, 1.0, 0.5],
        ),
    ]);
    s.specular_model = SpecularModel::Blinn;
    let (blinn, _) = assert_gpu_matches_oracle("blinn", &s);
    s.specular_model = SpecularModel::Phong;
    let (phong, _) = assert_gpu_matches_oracle("phong", &s);
    assert!(
        !check(&blinn, &phong, &s).matches,
        "Blinn-Phong and Phong must differ"
    );
}

#[test]
fn ranged_and_inverse_square_lights() {
    let mut lights = Vec::new();
    for (i, (range, falloff)) in [
        (None, Falloff::InverseSquare),
        (Some(2.0), Falloff::None),
        (Some(3.5), Falloff::InverseSquare),
        (Some(0.05), Falloff::InverseSquare),
        (Some(100.0), Falloff::None),
    ]
    .into_iter()
    .enumerate()
    {
        let mut l = point(
            [-2.0 + i as f64, 0.8 + 0.2 * i as f64, 0.5],
            [1.0, 0.8, 0.6],
        );
        l.range = range;
        l.falloff = falloff;
        lights.push(l);
    }
    let mut s = spot(
        [1.0, 2.5, 1.0],
        [0.0, -1.0, 0.0],
        70.0,
        2.0,
        [3.0, 3.0, 3.0],
    );
    s.range = Some(3.0);
    s.falloff = Falloff::InverseSquare;
    lights.push(s);
    assert_gpu_matches_oracle("ranged", &small_scene(lights));
}

#[test]
fn a_mixed_scene_of_many_lights() {
    let mut lights = light_set(
        "point",
        700,
        1,
        0.1,
        r#", "range": [0.5, 3.0], "falloff": "inverse_square""#,
    );
    lights.extend(light_set(
        "spot",
        300,
        2,
        0.1,
        r#", "cone_angle": [10, 120], "exponent": [0, 30]"#,
    ));
    lights.extend(light_set("point", 40, 3, 0.1, ""));
    lights.push(directional([-0.3, -1.0, -0.2], [0.2, 0.2, 0.2]));
    lights.push(directional([0.5, -0.4, 0.6], [0.1, 0.05, 0.02]));
    let kinds = |f: fn(&LightKind) -> bool| lights.iter().filter(|l| f(&l.kind)).count();
    assert!(kinds(|k| matches!(k, LightKind::Spot { .. })) >= 300);
    assert!(kinds(|k| matches!(k, LightKind::Directional { .. })) >= 2);
    let s = scene_with(lights, perspective(), 128, 80);
    assert!(s.lights.len() >= 1000);
    let (gpu, cpu) = assert_gpu_matches_oracle("mixed-1000", &s);
    assert!(peak(&cpu) > 0.3);
    // Light counts may differ only where f32 and f64 fall on different
    // sides of a cutoff (cone edge, back face, range end).
    let (gc, cc) = (
        &gpu.aovs.as_ref().unwrap().lightcount,
        &cpu.aovs.as_ref().unwrap().lightcount,
    );
    let differing: Vec<usize> = (0..gc.len()).filter(|&i| gc[i] != cc[i]).collect();
    assert!(
        differing.len() * 100 <= cpu.covered_pixels(),
        "{} pixels with other light counts",
        differing.len()
    );
    assert!(differing.iter().all(|&i| gc[i].abs_diff(cc[i]) <= 2));
    assert!(
        cc.iter().copied().max().unwrap() > 20,
        "pixels see many lights"
    );
}

#[test]
fn the_demo_scene_matches_at_small_size() {
    let mut s = vkshade::Scene::demo().unwrap();
    if let vkshade::GBufferSource::Procedural(p) = &mut s.gbuffer {
        p.width = 160;
        p.height = 90;
    }
    assert!(s.lights.len() >= 300);
    assert_gpu_matches_oracle("demo-small", &s);
}

#[test]
fn banded_rendering_equals_one_band() {
    let s = small_scene(vec![
        point(ABOVE, [2.0, 1.5, 1.0]),
        spot(
            [0.0, 4.0, 0.5],
            [0.0, -1.0, -0.1],
            40.0,
            8.0,
            [3.0, 2.5, 2.0],
        ),
    ]);
    let g = gbuffer_of(&s);
    let whole = render_gpu(&s, &g);
    for rows in [1, 7, 13, 64] {
        let options = vkshade::RenderOptions {
            aovs: true,
            band_rows: Some(rows),
            ..Default::default()
        };
        assert_eq!(
            render_gpu_with(&s, &g, &options),
            whole,
            "{rows} rows per band"
        );
    }
}

#[test]
fn the_staging_path_of_discrete_gpus_gives_the_same_image() {
    use vkshade::{Context, ContextOptions, GpuShader, RenderOptions};
    let options = ContextOptions {
        device: std::env::var("VKSHADE_DEVICE").ok(),
        validation: true,
        force_staging: true,
        ..ContextOptions::default()
    };
    let ctx = Context::new(&options).unwrap();
    let mut staged = GpuShader::new(&ctx).unwrap();
    let s = small_scene(vec![
        point(ABOVE, [2.0, 1.5, 1.0]),
        spot(
            [0.0, 4.0, 0.5],
            [0.0, -1.0, -0.1],
            40.0,
            8.0,
            [3.0, 2.5, 2.0],
        ),
    ]);
    let g = gbuffer_of(&s);
    let opts = RenderOptions {
        aovs: true,
        band_rows: Some(9),
        ..Default::default()
    };
    let (img, stats) = staged.render(&s, &g, &opts).unwrap();
    assert_eq!(stats.bands, 8);
    assert_eq!(img, render_gpu(&s, &g));
    assert_eq!(ctx.validation_messages(), 0);
}

#[test]
fn every_vulkan_object_is_destroyed() {
    use vkshade::{Context, ContextOptions, GpuShader, RenderOptions};
    let options = ContextOptions {
        device: std::env::var("VKSHADE_DEVICE").ok(),
        validation: true,
        force_staging: true,
        ..ContextOptions::default()
    };
    let ctx = Context::new(&options).unwrap();
    assert_eq!(ctx.live_objects(), 0);
    {
        let mut shader = GpuShader::new(&ctx).unwrap();
        let s = small_scene(vec![point(ABOVE, [2.0, 1.5, 1.0])]);
        let g = gbuffer_of(&s);
        shader.render(&s, &g, &RenderOptions::default()).unwrap();
        // Buffers grow for a larger frame: the old ones must go.
        let big = scene_with(vec![point(ABOVE, [1.0; 3]); 50], perspective(), 200, 120);
        shader
            .render(
                &big,
                &gbuffer_of(&big),
                &RenderOptions {
                    aovs: true,
                    ..Default::default()
                },
            )
            .unwrap();
        assert!(ctx.live_objects() > 10);
    }
    assert_eq!(ctx.live_objects(), 0, "objects left alive");
    assert_eq!(ctx.validation_messages(), 0);
}

/// Lights of every group the shader has a loop for (directional; plain,
/// falloff-only and ranged points; ranged, falloff-only and plain spots),
/// each group an odd count so that every run ends in padding.
fn every_light_group() -> Scene {
    let mut lights = light_set("point", 21, 11, 0.1, "");
    lights.extend(light_set(
        "point",
        17,
        12,
        0.1,
        r#", "falloff": "inverse_square""#,
    ));
    lights.extend(light_set(
        "point",
        61,
        13,
        0.1,
        r#", "range": [0.5, 2.0], "falloff": "inverse_square""#,
    ));
    lights.extend(light_set(
        "spot",
        15,
        14,
        0.5,
        r#", "range": [2.0, 5.0], "exponent": [0, 8]"#,
    ));
    lights.extend(light_set(
        "spot",
        9,
        15,
        0.5,
        r#", "falloff": "inverse_square", "cone_angle": [30, 180], "exponent": [0, 3]"#,
    ));
    lights.extend(light_set("spot", 7, 16, 0.5, r#", "cone_angle": [10, 90]"#));
    lights.push(directional([-0.3, -1.0, -0.2], [0.2, 0.2, 0.2]));
    lights.push(directional([0.5, -0.4, 0.6], [0.1, 0.05, 0.02]));
    lights.push(directional([0.1, -0.9, 0.3], [0.05, 0.1, 0.1]));
    scene_with(lights, perspective(), 72, 40)
}

/// The pixels an invocation shades change nothing: every choice matches
/// the oracle, culled and not, and on lavapipe (IEEE arithmetic, no fused
/// operations) every choice gives the same bits.
#[test]
fn every_pixels_per_invocation_matches_the_oracle() {
    use vkshade::{Culling, RenderOptions};
    let s = every_light_group();
    let g = gbuffer_of(&s);
    let cpu = vkshade::render_oracle(&s, &g, true).unwrap();
    let llvmpipe = with_gpu(|s| s.context().device_info().name.contains("llvmpipe"));
    for culling in [Culling::Host, Culling::Off] {
        let mut first = None;
        for px in [1, 2, 4, 8] {
            let options = RenderOptions {
                aovs: true,
                culling,
                pixels_per_invocation: Some(px),
                ..RenderOptions::default()
            };
            let (img, stats) = render_gpu_stats(&s, &g, &options);
            assert_eq!(stats.pixels_per_invocation, px);
            assert_eq!(stats.culled, culling == Culling::Host);
            let r = check(&img, &cpu, &s);
            assert!(r.matches, "{px} pixels an invocation, {culling:?}: {r:#?}");
            if llvmpipe {
                let first = first.get_or_insert_with(|| img.clone());
                assert_eq!(
                    &img, first,
                    "{px} pixels an invocation, {culling:?}: other bits"
                );
            }
        }
    }
}

/// An all-empty frame has no tile to shade: background everywhere, alpha 0,
/// with no dispatch at all.
#[test]
fn a_frame_with_no_covered_pixel() {
    let s = small_scene(vec![point(ABOVE, [2.0, 1.5, 1.0])]);
    let g = vkshade::GBuffer::empty(37, 21).unwrap();
    let (img, stats) = render_gpu_stats(&s, &g, &vkshade::RenderOptions::default());
    let bg = s.background.as_vec3().to_array();
    assert!(img.rgba.iter().all(|p| p[..3] == bg && p[3] == 0.0));
    assert_eq!(stats.device_time_ns, 0, "nothing was dispatched");
    assert_eq!(stats.light_evaluations, 0);
}

/// `Culling::Auto` culls a frame with enough ranged lights and not one
/// with a few; `Host` and `Off` force it.
#[test]
fn the_renderer_chooses_culling_per_frame() {
    use vkshade::{CullMethod, Culling, RenderOptions};
    // The fewest ranged lights `Auto` culls on this device.
    let info = with_gpu(|shader| shader.context().device_info().clone());
    let threshold = (1..1024)
        .find(|&n| Culling::Auto.method(n, &info) != CullMethod::None)
        .expect("Auto culls many ranged lights");
    assert!(
        threshold > 1,
        "a frame of one ranged light is not worth lists"
    );
    let ranged = |n: u64| {
        light_set(
            "point",
            n,
            3,
            0.1,
            r#", "range": [0.5, 1.0], "falloff": "inverse_square""#,
        )
    };
    let few = small_scene(ranged(threshold as u64 - 1));
    let many = small_scene(ranged(threshold as u64));
    let unranged = small_scene(vec![point(ABOVE, [2.0, 1.5, 1.0]); 200]);
    for (name, s, auto) in [
        ("few", &few, false),
        ("many", &many, true),
        ("unranged", &unranged, false),
    ] {
        let g = gbuffer_of(s);
        for (culling, expected) in [
            (Culling::Auto, auto),
            (Culling::Host, name != "unranged"),
            (Culling::Off, false),
        ] {
            let options = RenderOptions {
                culling,
                ..RenderOptions::default()
            };
            let (img, stats) = render_gpu_stats(s, &g, &options);
            assert_eq!(stats.culled, expected, "{name}, {culling:?}");
            assert!(check(&img, &vkshade::render_oracle(s, &g, false).unwrap(), s).matches);
        }
    }
}

/// A band's tiles are one dispatch's workgroups, so a wide frame is cut
/// into bands of at most maxComputeWorkGroupCount[0] tiles (the 256 rows
/// that fit 128 MiB of G-buffer would be 65,536 tiles of this frame, every
/// one covered).
#[test]
fn a_wide_frame_stays_within_the_workgroup_count() {
    let s = scene_with(
        vec![point(ABOVE, [2.0, 1.5, 1.0])],
        perspective(),
        16384,
        264,
    );
    let mut g = vkshade::GBuffer::empty(16384, 264).unwrap();
    for i in 0..g.pixel_count() {
        let (x, y) = ((i % 16384) as f32, (i / 16384) as f32);
        g.position[i] = [x * 4e-4 - 3.0, 0.0, y * 0.01 - 1.0];
        g.normal[i] = [0.0, 1.0, 0.0];
    }
    let (img, stats) = render_gpu_stats(&s, &g, &vkshade::RenderOptions::default());
    assert!(stats.bands >= 2, "{stats:?}");
    let r = check(&img, &vkshade::render_oracle(&s, &g, false).unwrap(), &s);
    assert!(r.matches, "{r:#?}");
}
