//! Properties of the model (docs/model.md), checked on the oracle and on the
//! GPU: physics-style statements rather than pixel references.

mod common;

use common::*;
use glam::DVec3;
use vkshade::GBuffer;
use vkshade::Rendered;
use vkshade::{Falloff, LightKind, Scene};

/// Both renders of a scene, with AOVs.
fn both(s: &Scene) -> [Rendered; 2] {
    let g = gbuffer_of(s);
    [
        vkshade::render_oracle(s, &g, true).unwrap(),
        render_gpu(s, &g),
    ]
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
            for (got, want) in img.rgba[i].iter().zip(want) {
                assert!((got - want).abs() <= 1e-6 * want.max(1.0));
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

/// Whether light `l` sits within f32's reach of one of docs/model.md's
/// cutoffs at `p` (unit normal `n`), where an f32 shader and the f64 oracle
/// may legitimately decide differently: the back-face test, the cone's
/// edge, the range's end, a spot or attenuation factor that underflows, a
/// light at the surface point itself. The margin grows as the light comes
/// close, where f32's error in `p - x_L` weighs more in the direction.
fn near_a_cutoff(l: &vkshade::Light, p: DVec3, n: DVec3) -> Option<&'static str> {
    let (u, dist) = match l.kind {
        LightKind::Directional { direction } => (direction, f64::INFINITY),
        LightKind::Point { position } | LightKind::Spot { position, .. } => {
            let d = p - position;
            (d.normalize_or_zero(), d.length())
        }
    };
    if dist < 1e-3 {
        return Some("at the light");
    }
    let margin = 1e-5 * (1.0 + 1.0 / dist);
    if (-u.dot(n)).abs() < margin {
        return Some("back face");
    }
    if let Some(r) = l.range {
        if (dist / r - 1.0).abs() < margin {
            return Some("range end");
        }
    }
    if let LightKind::Spot {
        direction,
        cone_angle_deg,
        exponent,
        ..
    } = l.kind
    {
        let cos_phi = u.dot(direction);
        let cos_half = (cone_angle_deg.to_radians() / 2.0).cos();
        if (cos_phi - cos_half).abs() < margin {
            return Some("cone edge");
        }
        let f = match l.falloff {
            Falloff::InverseSquare => 1.0 / (dist * dist).max(1e-4),
            Falloff::None => 1.0,
        };
        let w = l
            .range
            .map_or(1.0, |r| (1.0 - (dist / r).powi(4)).clamp(0.0, 1.0).powi(2));
        // f32's smallest normal number is 1.2e-38; the GPU may flush below.
        let s_a = cos_phi.max(0.0).powf(exponent) * f * w;
        if cos_phi >= cos_half && w > 0.0 && s_a < 1e-36 {
            return Some("underflow");
        }
    }
    None
}

#[test]
fn lightcount_equals_the_oracles_exactly_away_from_cutoffs() {
    let mut lights = Vec::new();
    for (kind, count, seed, extra) in [
        (
            "point",
            400,
            11,
            r#", "range": [0.5, 3.0], "falloff": "inverse_square""#,
        ),
        ("point", 100, 12, r#", "range": [1.0, 4.0]"#),
        (
            "spot",
            150,
            13,
            r#", "cone_angle": [10, 120], "exponent": [0, 30], "range": [2, 6]"#,
        ),
        // Cones up to a half space, whose edge is where ndotl may be 0 too.
        (
            "spot",
            30,
            14,
            r#", "cone_angle": [170, 180], "exponent": [1, 8]"#,
        ),
        ("point", 20, 15, ""),
    ] {
        lights.extend(light_set(kind, count, seed, 0.05, extra));
    }
    lights.push(directional([-0.3, -1.0, -0.2], [0.2, 0.2, 0.2]));
    lights.push(directional([0.6, -0.2, 0.5], [0.1, 0.1, 0.1]));
    let s = scene_with(lights, perspective(), 128, 80);
    let g = gbuffer_of(&s);
    let [cpu, gpu] = both(&s);
    let (cc, gc) = (
        &cpu.aovs.as_ref().unwrap().lightcount,
        &gpu.aovs.as_ref().unwrap().lightcount,
    );

    // The oracle's count is its own per-light rule, summed: a scene lit by
    // one light counts 1 exactly where that light contributes.
    let mut direct = vec![0u32; g.pixel_count()];
    for l in &s.lights {
        let alone = Scene {
            lights: vec![*l],
            ..s.clone()
        };
        let one = vkshade::render_oracle(&alone, &g, true).unwrap();
        for (d, c) in direct.iter_mut().zip(&one.aovs.unwrap().lightcount) {
            *d += c;
        }
    }
    let (mut exact, mut ambiguous, mut differing_ambiguous) = (0, 0, 0);
    let mut mismatches = Vec::new();
    let mut reasons = std::collections::BTreeMap::new();
    for i in 0..g.pixel_count() {
        let Some(p) = position(&g, i) else {
            assert_eq!((cc[i], gc[i]), (0, 0), "empty pixel {i}");
            continue;
        };
        let n = DVec3::from(g.normal[i].map(f64::from)).normalize();
        assert_eq!(cc[i], direct[i], "pixel {i}");
        if let Some(why) = s.lights.iter().find_map(|l| near_a_cutoff(l, p, n)) {
            *reasons.entry(why).or_insert(0) += 1;
            ambiguous += 1;
            differing_ambiguous += usize::from(cc[i] != gc[i]);
        } else {
            exact += 1;
            if cc[i] != gc[i] {
                mismatches.push((i % g.width as usize, i / g.width as usize, cc[i], gc[i]));
            }
        }
    }
    assert!(
        mismatches.is_empty(),
        "(x, y, oracle, GPU) away from every cutoff: {mismatches:?}"
    );
    let covered = exact + ambiguous;
    assert!(
        ambiguous * 50 <= covered,
        "{ambiguous} of {covered} pixels near a cutoff ({reasons:?}): the margin is too wide to prove much"
    );
    assert!(exact > 5000, "{exact} pixels checked exactly");
    assert!(
        cc.iter().copied().max().unwrap() > 30,
        "pixels see many lights"
    );
    let distinct: std::collections::BTreeSet<u32> = cc.iter().copied().collect();
    assert!(distinct.len() > 20, "counts vary across the image");
    eprintln!(
        "lightcount: {exact} pixels exact, {ambiguous} near a cutoff ({reasons:?}; {differing_ambiguous} of them differ)"
    );
}
