//! Light culling is exact: culled, unculled and oracle renders agree under
//! docs/model.md's rule on scenes built to break it, and culling does skip
//! work where it can. Every culled render is made twice, with host and
//! with device lists, which must give the same image bit for bit and the
//! same lists: the same digest of every band's `TileInfo` and list texels,
//! so the same buffers, bit for bit.

mod common;

use common::*;
use glam::DVec3;
use vkshade::GBuffer;
use vkshade::{Camera, Falloff, Light, Scene};
use vkshade::{CullMethod, Culling, FrameStats, RenderOptions};

/// Culling forced on or off.
fn opts(culling: bool) -> RenderOptions {
    RenderOptions {
        aovs: true,
        culling: if culling { Culling::Host } else { Culling::Off },
        ..RenderOptions::default()
    }
}

fn ranged(mut l: Light, r: f64) -> Light {
    l.range = Some(r);
    l.falloff = Falloff::InverseSquare;
    l
}

/// Whether device culling lists a scene's bands itself, or hands each to
/// host lists before shading it (a block of more candidates than the
/// device holds, or lists past their room).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum OnDevice {
    Listed,
    HandedToHost,
}

/// The same render with device lists: the same image, bit for bit, as
/// with host lists, and the same lists (their buffers' digests, and the
/// pairs they list); returns the device render's stats.
fn assert_device_equals_host(
    name: &str,
    s: &Scene,
    g: &GBuffer,
    host: RenderOptions,
    on_device: OnDevice,
) -> FrameStats {
    let measured = |culling, device_grid| RenderOptions {
        culling,
        measure_lists: true,
        device_grid,
        ..host.clone()
    };
    let (host_img, host_stats) = render_gpu_stats(s, g, &measured(Culling::Host, None));
    // The grid binned on the device, and by the host and copied.
    let (binned_img, binned_stats) = render_gpu_stats(s, g, &measured(Culling::Device, Some(true)));
    let (device_img, device_stats) =
        render_gpu_stats(s, g, &measured(Culling::Device, Some(false)));
    assert!(binned_stats.grid_on_device && !device_stats.grid_on_device);
    assert_eq!(
        binned_stats.lists_digest, device_stats.lists_digest,
        "{name}: the device's grid lists differently from the host's"
    );
    assert!(binned_img == device_img, "{name}");
    assert!(binned_stats.cull_grid_device_time_ns > 0 || !binned_stats.culled);
    assert_eq!(device_stats.cull_grid_device_time_ns, 0, "{name}");
    assert_eq!(host_stats.cull_method, CullMethod::Host, "{name}");
    assert_eq!(device_stats.cull_method, CullMethod::Device, "{name}");
    let handed = match on_device {
        OnDevice::Listed => 0,
        OnDevice::HandedToHost => device_stats.bands,
    };
    assert_eq!(
        device_stats.device_cull_overflows, handed,
        "{name}: {device_stats:?}"
    );
    assert_ne!(host_stats.lists_digest, 0, "{name}");
    assert_eq!(
        host_stats.lists_digest, device_stats.lists_digest,
        "{name}: device lists are not the host's, bit for bit"
    );
    assert!(
        host_img == device_img,
        "{name}: device lists shade differently from host lists"
    );
    assert_eq!(
        (host_stats.listed_pairs, host_stats.contributing_pairs),
        (device_stats.listed_pairs, device_stats.contributing_pairs),
        "{name}: device lists list other pairs than host lists"
    );
    assert_eq!(
        host_stats.light_evaluations, device_stats.light_evaluations,
        "{name}"
    );
    assert_eq!(host_stats.culled_tiles, device_stats.culled_tiles, "{name}");
    assert_eq!(host_stats.list_entries, device_stats.list_entries, "{name}");
    assert!(
        0 < device_stats.contributing_pairs
            && device_stats.contributing_pairs <= device_stats.listed_pairs,
        "{name}: {device_stats:?}"
    );
    assert!(device_stats.cull_device_time_ns <= device_stats.device_time_ns);
    device_stats
}

/// Culled against unculled against the oracle, and host lists against
/// device lists; returns the host-culled stats.
fn assert_exact(name: &str, s: &Scene, g: &GBuffer, culled_options: RenderOptions) -> FrameStats {
    assert_exact_on(name, s, g, culled_options, OnDevice::Listed)
}

/// [`assert_exact`], the device listing the bands or handing them to host
/// lists as `on_device` says.
fn assert_exact_on(
    name: &str,
    s: &Scene,
    g: &GBuffer,
    culled_options: RenderOptions,
    on_device: OnDevice,
) -> FrameStats {
    assert_device_equals_host(name, s, g, culled_options.clone(), on_device);
    let (culled, stats) = render_gpu_stats(s, g, &culled_options);
    let unculled = render_gpu_with(s, g, &opts(false));
    let cpu = vkshade::render_oracle(s, g, true).unwrap();
    for (what, img) in [("culled", &culled), ("unculled", &unculled)] {
        let r = check(img, &cpu, s);
        assert!(r.matches, "{name}: {what} differs from the oracle: {r:#?}");
    }
    let r = check(&culled, &unculled, s);
    assert!(r.matches, "{name}: culled differs from unculled: {r:#?}");
    assert!(peak(&cpu) > 0.0, "{name}: the lights must light something");
    // Every light that contributes is in the lists: counts agree except
    // where f32 sits on a cutoff, which is the same on both GPU paths.
    let (a, b) = (
        &culled.aovs.as_ref().unwrap().lightcount,
        &unculled.aovs.as_ref().unwrap().lightcount,
    );
    assert_eq!(
        a, b,
        "{name}: a culled light contributed in the unculled render"
    );
    stats
}

/// Lights whose centres sit on the G-buffer's own pixels.
fn lights_on_pixels(g: &GBuffer, every: usize, range: f64, lift: f64) -> Vec<Light> {
    (0..g.pixel_count())
        .filter(|&i| !g.is_empty_pixel(i))
        .step_by(every)
        .map(|i| {
            let p = DVec3::from(g.position[i].map(f64::from))
                + DVec3::from(g.normal[i].map(f64::from)) * lift;
            ranged(point(p.to_array(), [0.02, 0.015, 0.01]), range)
        })
        .collect()
}

#[test]
fn lights_straddling_tile_edges() {
    let s0 = small_scene(vec![]);
    let g = gbuffer_of(&s0);
    // Pixels on tile borders (x or y a multiple of 8, or one before).
    let mut lights = Vec::new();
    for y in 0..g.height as usize {
        for x in 0..g.width as usize {
            let i = y * g.width as usize + x;
            let border = x % 8 == 0 || x % 8 == 7 || y % 8 == 0 || y % 8 == 7;
            if border && !g.is_empty_pixel(i) && (x * 31 + y * 17) % 23 == 0 {
                let p = DVec3::from(g.position[i].map(f64::from))
                    + DVec3::from(g.normal[i].map(f64::from)) * 0.01;
                lights.push(ranged(
                    point(p.to_array(), [0.05, 0.04, 0.03]),
                    0.08 + 0.02 * (i % 5) as f64,
                ));
            }
        }
    }
    assert!(lights.len() > 50);
    let s = small_scene(lights);
    let stats = assert_exact("straddling", &s, &g, opts(true));
    assert!(
        stats.light_evaluations * 5 < stats.effective_evaluations,
        "small lights are culled: {stats:?}"
    );
}

#[test]
fn huge_and_tiny_ranges_together() {
    let s0 = small_scene(vec![]);
    let g = gbuffer_of(&s0);
    let mut lights = lights_on_pixels(&g, 97, 0.02, 0.005);
    lights.extend(lights_on_pixels(&g, 211, 0.5, 0.1));
    lights.push(ranged(point([0.0, 3.0, 0.0], [1.0, 1.0, 1.0]), 1000.0));
    lights.push(ranged(
        point([50.0, 3.0, 50.0], [100.0, 100.0, 100.0]),
        80.0,
    ));
    lights.push(ranged(point([0.0, 30.0, 0.0], [1.0, 1.0, 1.0]), 1.0)); // reaches nothing
    lights.push(directional([-0.3, -1.0, -0.2], [0.2, 0.2, 0.2]));
    lights.push(point([2.0, 2.0, 2.0], [0.5, 0.5, 0.5])); // no range: everywhere
    let s = small_scene(lights);
    assert_exact("huge-and-tiny", &s, &g, opts(true));
}

/// The device bins the grid itself (docs/design.md): a grid of many
/// chunks of cells and of lights, small lights, lights larger than its
/// coarsest level and lights that reach no pixel, binned on the device,
/// lists the host's lists.
#[test]
fn a_grid_of_many_chunks_binned_on_the_device_lists_the_hosts_lists() {
    let json = r#"{"kind": "point", "count": 5000, "seed": 11, "bounds": {"min": [-6, 0.05, -6], "max": [6, 2.5, 6]},
                   "range": [0.1, 0.4], "luminance": [0.02, 0.05], "falloff": "inverse_square"}"#;
    let mut lights = common::generated_lights(json);
    for k in 0..40 {
        let far = 100.0 + k as f64;
        lights.push(ranged(point([far, 1.0, -far], [1.0, 1.0, 1.0]), 2.0)); // reaches nothing
    }
    lights.push(ranged(point([0.0, 3.0, 0.0], [0.5, 0.5, 0.5]), 500.0));
    let s = scene_with(lights, perspective(), 160, 96);
    let g = gbuffer_of(&s);
    let stats = assert_exact("many-chunks", &s, &g, opts(true));
    // More cells than one scan chunk (4,096) and lights than one COUNT
    // workgroup takes (4,096).
    assert!(stats.grid_cells > 4 * 4096, "{stats:?}");
    assert!(s.lights.len() > 4096, "{}", s.lights.len());
}

#[test]
fn spot_cones_culled_by_their_bounds() {
    let s0 = small_scene(vec![]);
    let g = gbuffer_of(&s0);
    let mut lights = Vec::new();
    for (i, cone) in [2.0, 10.0, 30.0, 60.0, 89.0, 90.0, 91.0, 150.0, 180.0]
        .into_iter()
        .enumerate()
    {
        for j in 0..6 {
            let a = (i * 6 + j) as f64 * 0.7;
            // Heights avoid the box top (y = 1.3), where light would graze.
            let pos = [2.5 * a.cos(), 0.45 + 0.3 * j as f64, 2.5 * a.sin()];
            // Aimed across the scene, at the floor, and up into nothing.
            let aim = match j % 3 {
                0 => [-a.cos(), -0.3, -a.sin()],
                1 => [0.1, -1.0, 0.05],
                _ => [0.0, 1.0, 0.0],
            };
            lights.push(ranged(
                spot(pos, aim, cone, (j % 4) as f64 * 5.0, [2.0, 1.6, 1.2]),
                1.5 + j as f64,
            ));
        }
    }
    let s = small_scene(lights);
    let stats = assert_exact("spot-cones", &s, &g, opts(true));
    assert!(
        stats.light_evaluations < stats.effective_evaluations,
        "{stats:?}"
    );
}

#[test]
fn more_lights_on_one_tile_than_any_fixed_list_holds() {
    let s0 = small_scene(vec![]);
    let g = gbuffer_of(&s0);
    // Thousands of lights around one floor pixel, all reaching its tile.
    let center = (0..g.pixel_count())
        .find(|&i| !g.is_empty_pixel(i) && g.material[i] == 0 && i % 96 > 40)
        .unwrap();
    let c = DVec3::from(g.position[center].map(f64::from));
    // 4,000 lights: lists of bevy or Filament hold a few hundred, and four
    // grid cells of 4,000 lights each stay inside the walk's loop budget.
    let lights: Vec<Light> = (0..4000)
        .map(|k| {
            let a = k as f64 * 2.399963;
            let off = DVec3::new(a.cos(), 0.0, a.sin()) * (0.02 * (k % 37) as f64 / 37.0);
            ranged(
                point(
                    (c + off + DVec3::Y * 0.05).to_array(),
                    [0.001, 0.0008, 0.0006],
                ),
                0.3,
            )
        })
        .collect();
    let s = small_scene(lights);
    // Its block holds more candidates (4,000) than the device's (2,048):
    // the device hands the band to host lists.
    let stats = assert_exact_on("crowded-tile", &s, &g, opts(true), OnDevice::HandedToHost);
    assert_eq!(
        stats.fallback_tiles, 0,
        "lists are sized from counts, so they never overflow"
    );
    let tile_pixels = 64u64;
    assert!(
        stats.light_evaluations >= 4000 * tile_pixels / 2,
        "the crowded tile saw its lights: {stats:?}"
    );
}

#[test]
fn lists_that_do_not_fit_fall_back_to_every_light_and_stay_exact() {
    let s0 = small_scene(vec![]);
    let g = gbuffer_of(&s0);
    let lights = lights_on_pixels(&g, 7, 0.4, 0.05);
    let s = small_scene(lights);
    let tight = RenderOptions {
        max_list_entries: Some(500),
        ..opts(true)
    };
    // Lists past their room are the host's, which fall back: the device
    // hands each band to them.
    let stats = assert_exact_on("fallback", &s, &g, tight.clone(), OnDevice::HandedToHost);
    assert!(
        stats.fallback_tiles > 0,
        "the tiny list budget forces a fallback: {stats:?}"
    );
    let roomy = render_gpu_stats(&s, &g, &opts(true)).1;
    assert_eq!(roomy.fallback_tiles, 0);
    // On the device the same budget is found past before shading, and each
    // band takes host lists (checked above to be the host image).
    let banded = |culling| RenderOptions {
        culling,
        band_rows: Some(16),
        ..tight.clone()
    };
    let (device, stats) = render_gpu_stats(&s, &g, &banded(Culling::Device));
    assert_eq!(stats.cull_method, CullMethod::Device);
    assert!(stats.device_cull_overflows > 0, "{stats:?}");
    assert!(stats.device_cull_overflows <= stats.bands);
    assert_eq!(stats.device_cull_reruns, 0, "no pass runs again: {stats:?}");
    assert!(device == render_gpu_with(&s, &g, &banded(Culling::Host)));
    let roomy = render_gpu_stats(
        &s,
        &g,
        &RenderOptions {
            culling: Culling::Device,
            ..opts(true)
        },
    )
    .1;
    assert_eq!(roomy.device_cull_overflows, 0, "{roomy:?}");
}

#[test]
fn culling_with_bands_orthographic_views_and_blinn() {
    let camera = Camera::Orthographic {
        direction: DVec3::new(-0.3, -0.8, -1.0).normalize(),
    };
    let s0 = scene_with(vec![], camera, 90, 70);
    let g = gbuffer_of(&s0);
    let mut s = scene_with(lights_on_pixels(&g, 13, 0.6, 0.1), camera, 90, 70);
    s.specular_model = vkshade::SpecularModel::Blinn;
    s.lights.push(ranged(
        spot(
            [0.0, 3.0, 0.0],
            [0.0, -1.0, 0.0],
            40.0,
            2.0,
            [3.0, 3.0, 3.0],
        ),
        5.0,
    ));
    let banded = RenderOptions {
        band_rows: Some(11),
        ..opts(true)
    };
    let stats = assert_exact("ortho-banded", &s, &g, banded);
    assert_eq!(stats.bands, 7);
    assert_eq!(
        render_gpu_with(
            &s,
            &g,
            &RenderOptions {
                band_rows: Some(11),
                ..opts(true)
            }
        ),
        render_gpu_with(
            &s,
            &g,
            &RenderOptions {
                band_rows: Some(11),
                ..opts(true)
            }
        ),
        "culled renders are deterministic"
    );
}

#[test]
fn constant_density_light_sets_are_culled_hard() {
    let json = r#"{"kind": "point", "count": 4096, "seed": 5, "bounds": {"min": [-6, 0.05, -6], "max": [6, 2.5, 6]},
                   "range": [1.0, 1.2], "luminance": [0.02, 0.05], "falloff": "inverse_square"}"#;
    let s = scene_with(common::generated_lights(json), perspective(), 120, 72);
    let g = gbuffer_of(&s);
    let stats = assert_exact("density", &s, &g, opts(true));
    assert!(
        stats.light_evaluations * 10 < stats.effective_evaluations,
        "{stats:?}"
    );
}

/// lavapipe ends any shader loop after 65535 iterations; more lights than
/// that per pixel are split over several dispatches, culled or not.
#[test]
fn more_lights_per_pixel_than_one_dispatch_may_loop_over() {
    let n = 70_000;
    let lights: Vec<Light> = (0..n)
        .map(|k| {
            let t = k as f64 / n as f64;
            let l = point(
                [-2.0 + 4.0 * t, 2.5 + 0.5 * (k % 7) as f64 / 7.0, 1.0],
                [2e-5, 1.5e-5, 1e-5],
            );
            if k % 2 == 0 { ranged(l, 40.0) } else { l }
        })
        .collect();
    let s = scene_with(lights, perspective(), 24, 16);
    let g = gbuffer_of(&s);
    let cpu = vkshade::render_oracle(&s, &g, true).unwrap();
    // The loop budget is per group of 8 invocations: 8 pixels with one
    // pixel an invocation, 64 with eight.
    for (culling, px) in [
        (Culling::Off, 1),
        (Culling::Off, 8),
        (Culling::Host, 1),
        (Culling::Host, 8),
        (Culling::Device, 1),
        (Culling::Device, 8),
    ] {
        let told = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let hook = told.clone();
        let options = RenderOptions {
            pixels_per_invocation: Some(px),
            band_rows: Some(8),
            progress: Some(std::sync::Arc::new(move |p: &vkshade::RenderProgress| {
                hook.lock().unwrap().push(*p)
            })),
            culling,
            ..opts(true)
        };
        let (gpu, stats) = render_gpu_stats(&s, &g, &options);
        // Progress is told after every light window of every band, in
        // order, and ends at the whole frame.
        let told = told.lock().unwrap().clone();
        assert_eq!(stats.bands, 2);
        assert!(stats.light_windows >= 3, "{stats:?}");
        assert!(told.len() >= 2 * 3, "{told:?}");
        assert!(
            told.windows(2).all(|w| w[0].fraction() < w[1].fraction()),
            "{told:?}"
        );
        assert!(
            told.iter()
                .all(|p| p.bands == 2 && p.window >= 1 && p.window <= p.windows)
        );
        assert!(told.last().unwrap().is_done() && told.last().unwrap().fraction() == 1.0);
        assert_eq!(told.iter().filter(|p| p.is_done()).count(), 1);
        let r = check(&gpu, &cpu, &s);
        assert!(r.matches, "culling {culling:?}, {px} px: {r:#?}");
        let counts = &gpu.aovs.as_ref().unwrap().lightcount;
        assert!(
            counts.iter().any(|&c| c > 65_535),
            "culling {culling:?}, {px} px: no pixel saw more than 65535 lights"
        );
        assert_eq!(
            counts,
            &cpu.aovs.as_ref().unwrap().lightcount,
            "culling {culling:?}, {px} px"
        );
    }
}

/// Device culling's buffers start too small for a band with split tiles:
/// the split tiles' boxes, the hits and the lists each grow, and the band's
/// passes run again before it is shaded, giving the host's lists.
#[test]
fn device_buffers_too_small_for_a_band_grow_before_it_is_shaded() {
    use vkshade::{Context, ContextOptions, GpuShader};
    let ctx = Context::new(&ContextOptions {
        device: std::env::var("VKSHADE_DEVICE").ok(),
        validation: true,
        ..ContextOptions::default()
    })
    .unwrap();
    let mut shader = GpuShader::new(&ctx).unwrap();
    let s0 = small_scene(vec![]);
    let g = gbuffer_of(&s0);
    let s = small_scene(lights_on_pixels(&g, 7, 0.4, 0.05));
    let measured = |culling| RenderOptions {
        culling,
        measure_lists: true,
        ..opts(true)
    };
    shader.set_device_list_room(8, 4, 1);
    let (img, stats) = shader.render(&s, &g, &measured(Culling::Device)).unwrap();
    let (host, host_stats) = render_gpu_stats(&s, &g, &measured(Culling::Host));
    assert_eq!(stats.cull_method, CullMethod::Device);
    assert_eq!(stats.device_cull_overflows, 0, "{stats:?}");
    // The boxes, then the hits (both with the passes again), then the
    // lists (the filling again).
    assert_eq!(stats.device_cull_reruns, 3, "{stats:?}");
    assert_eq!(stats.lists_digest, host_stats.lists_digest);
    assert_eq!(stats.light_evaluations, host_stats.light_evaluations);
    assert!(img == host, "the host's image");
    // Grown, they hold the next frame's at once.
    let (again, stats) = shader.render(&s, &g, &measured(Culling::Device)).unwrap();
    assert_eq!(stats.device_cull_reruns, 0, "{stats:?}");
    assert!(again == host);
    assert_eq!(ctx.validation_messages(), 0, "{:#?}", ctx.validation_log());
}

/// On a discrete GPU the device lists, their counts and totals come back
/// through staging buffers: the same image and the same lists as host
/// lists without staging, banded, over several frames of one shader.
#[test]
fn device_lists_through_the_staging_path_of_discrete_gpus() {
    use vkshade::{Context, ContextOptions, GpuShader};
    let ctx = Context::new(&ContextOptions {
        device: std::env::var("VKSHADE_DEVICE").ok(),
        validation: true,
        force_staging: true,
        ..ContextOptions::default()
    })
    .unwrap();
    let mut staged = GpuShader::new(&ctx).unwrap();
    let s0 = small_scene(vec![]);
    let g = gbuffer_of(&s0);
    let s = small_scene(lights_on_pixels(&g, 9, 0.5, 0.05));
    for rows in [13, 64] {
        let options = |culling| RenderOptions {
            culling,
            band_rows: Some(rows),
            measure_lists: true,
            ..opts(true)
        };
        let (img, stats) = staged.render(&s, &g, &options(Culling::Device)).unwrap();
        let (host, host_stats) = render_gpu_stats(&s, &g, &options(Culling::Host));
        assert_eq!(stats.cull_method, CullMethod::Device);
        assert_eq!(stats.device_cull_overflows, 0);
        assert!(img == host, "{rows} rows a band");
        assert_eq!(stats.listed_pairs, host_stats.listed_pairs);
        assert_eq!(stats.contributing_pairs, host_stats.contributing_pairs);
        assert!(stats.contributing_pairs > 0);
    }
    assert_eq!(ctx.validation_messages(), 0, "{:#?}", ctx.validation_log());
}

/// `auto` culls on the host on a CPU device (lavapipe) and on the device
/// on a GPU, and says which.
#[test]
fn auto_culls_on_the_host_on_a_cpu_device_and_on_the_device_on_a_gpu() {
    use vkshade::DeviceType;
    let info = with_gpu(|shader| shader.context().device_info().clone());
    let chosen = Culling::Auto.method(1 << 20, &info);
    match info.device_type {
        DeviceType::Cpu | DeviceType::Other => assert_eq!(chosen, CullMethod::Host),
        _ => assert_eq!(chosen, CullMethod::Device, "{:?}", info.device_type),
    }
    let s0 = small_scene(vec![]);
    let g = gbuffer_of(&s0);
    let s = small_scene(lights_on_pixels(&g, 9, 0.5, 0.05));
    let auto = RenderOptions {
        culling: Culling::Auto,
        ..opts(true)
    };
    let (_, stats) = render_gpu_stats(&s, &g, &auto);
    assert_eq!(
        stats.cull_method, chosen,
        "the frame culls where the policy says"
    );
    let few = small_scene(lights_on_pixels(&g, 900, 0.5, 0.05));
    assert_eq!(
        render_gpu_stats(&few, &g, &auto).1.cull_method,
        CullMethod::None
    );
}
