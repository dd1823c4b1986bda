//! What a program hands the library directly, and bytes no file should
//! hold, get errors, never a panic or an out-of-bounds read: the
//! library's rows of docs/robustness.md's table (the command line's are
//! its own tests).

mod common;

use std::path::Path;

use common::bad_files::{Lcg, SCENE, flat_gbuffer, setup};
use vkshade::GBuffer;

/// What a program hands the library directly, not through a file: each
/// is an error, never a panic or an out-of-bounds read on the device.
#[test]
fn the_library_checks_what_it_is_handed() {
    use vkshade::RenderOptions;
    let scene = common::small_scene(vec![common::point([0.5, 3.0, 2.0], [2.0, 1.5, 1.0])]);
    let g = common::gbuffer_of(&scene);
    let render = |s: &vkshade::Scene, g: &GBuffer| {
        common::with_gpu(|shader| shader.render(s, g, &RenderOptions::default()))
    };
    let fails = |result: vkshade::Result<_>, says: &[&str]| {
        let e = match result {
            Ok(_) => panic!("expected an error saying {says:?}"),
            Err(e) => e.to_string(),
        };
        for s in says {
            assert!(e.contains(s), "{e:?} should say {s:?}");
        }
    };

    // Both renderers refuse the same inputs with the same error (one check
    // that both call); the oracle, too, is a public entry point.
    let both = |s: &vkshade::Scene, g: &GBuffer, says: &[&str]| {
        let gpu = render(s, g)
            .map(|_| ())
            .expect_err("the GPU path refuses it");
        let oracle = vkshade::render_oracle(s, g, false)
            .map(|_| ())
            .expect_err("the oracle refuses it");
        assert_eq!(
            gpu.to_string(),
            oracle.to_string(),
            "the same error from both"
        );
        let mut sink = vkshade::FrameBands::new(g.width, &vkshade::BandLayout::default());
        let mut source = g.clone();
        let bands =
            vkshade::render_oracle_bands(s, &mut source, &mut sink, &RenderOptions::default());
        assert_eq!(
            bands.expect_err("and band by band").to_string(),
            oracle.to_string()
        );
        fails(Err::<(), _>(gpu), says);
    };

    // No material: the shader would index materials[-1].
    let mut none = scene.clone();
    none.materials.clear();
    both(&none, &g, &["materials", "at least one material"]);

    // G-buffer arrays that do not match the size, or one another.
    let mut short = g.clone();
    short.normal.pop();
    both(&scene, &short, &["channel lengths do not match"]);
    let mut wide = g.clone();
    wide.width += 1;
    both(&scene, &wide, &["channel lengths do not match"]);

    // A covered pixel whose material does not exist.
    let mut bad_id = g.clone();
    let i = (0..bad_id.pixel_count())
        .find(|&i| !bad_id.is_empty_pixel(i))
        .unwrap();
    bad_id.material[i] = 7;
    both(&scene, &bad_id, &["material ID 7 has no material"]);

    // A spectral scene built in code whose spectra do not match it: one
    // band short, a light's spectrum missing, a material's missing.
    let mut json = scene.to_json();
    json["spectral"] = serde_json::json!({"start_nm": 400, "end_nm": 700, "step_nm": 20});
    let spectral = vkshade::Scene::parse(&json.to_string(), "spectral.json", Path::new("."))
        .expect("the spectral scene");
    let mut bands = spectral.clone();
    bands.spectral.as_mut().unwrap().lights[0].pop();
    both(&bands, &g, &["spectral", "16 bands each"]);
    let mut lights = spectral.clone();
    lights.spectral.as_mut().unwrap().lights.clear();
    both(&lights, &g, &["one per light (0 for 1)"]);
    let mut materials = spectral.clone();
    materials.spectral.as_mut().unwrap().materials.pop();
    both(&materials, &g, &["per material"]);
    assert!(render(&spectral, &g).is_ok() && vkshade::render_oracle(&spectral, &g, false).is_ok());

    // From arrays: lengths checked when the G-buffer is made.
    fails(
        GBuffer::from_arrays(4, 2, vec![[0.0; 3]; 8], vec![[0.0; 3]; 7], vec![0; 8]).map(|_| ()),
        &["4x2", "normal"],
    );

    // A scene built in code, checked as a file of it would be.
    let mut odd = scene.clone();
    odd.materials[0].exponent = -1.0;
    fails(odd.validated().map(|_| ()), &["materials[0].exponent"]);
    let mut cone = scene.clone();
    cone.lights.push(common::spot(
        [0.0, 3.0, 0.0],
        [0.0, -1.0, 0.0],
        0.0,
        1.0,
        [1.0; 3],
    ));
    fails(cone.validated().map(|_| ()), &["lights[1].cone_angle"]);
    let mut aim = scene.clone();
    aim.lights
        .push(common::directional([0.0, -2.0, 0.0], [1.0; 3]));
    let v = aim.validated().expect("a valid scene");
    assert_eq!(
        v.lights[1].kind,
        vkshade::LightKind::Directional {
            direction: glam::DVec3::NEG_Y
        },
        "validated directions are unit length"
    );
    assert!(render(&v, &g).is_ok());

    // Images: compared only when their sizes agree and hold their pixels.
    let img = vkshade::render_oracle(&scene, &g, false).unwrap();
    let tolerance = vkshade::Tolerance::for_scene(&scene);
    let mut smaller = img.clone();
    smaller.height -= 1;
    smaller.rgba.truncate(smaller.pixel_count());
    fails(
        vkshade::compare_images(&smaller, &img, &tolerance).map(|_| ()),
        &["test image", "where the reference is"],
    );
    let mut torn = img.clone();
    torn.rgba.pop();
    fails(
        vkshade::compare_images(&img, &torn, &tolerance).map(|_| ()),
        &["reference image", "rgba"],
    );
    let same = vkshade::compare_images(&img, &img, &tolerance).expect("same size");
    assert!(same.matches && same.failing_pixels == 0);

    // Reading: a file that is missing, not an EXR, or has no colour.
    let dir = tempfile::tempdir().unwrap();
    fails(
        vkshade::Rendered::read_exr(&dir.path().join("missing.exr")).map(|_| ()),
        &["missing.exr"],
    );
    let junk = dir.path().join("junk.exr");
    std::fs::write(&junk, b"not an image").unwrap();
    fails(
        vkshade::Rendered::read_exr(&junk).map(|_| ()),
        &["junk.exr"],
    );
    let gbuffer_file = common::exr_gbuffer(&g, "library-checks.exr");
    fails(
        vkshade::Rendered::read_exr(&gbuffer_file).map(|_| ()),
        &["no R, G and B channels"],
    );
}

/// A G-buffer with no pixels (0 wide, or 0 tall) is an error where it is
/// made, and where one built in code is handed to a renderer: the GPU
/// path, the oracle and a frame read band by band all refuse it, rather
/// than dividing by its width or returning an empty image.
#[test]
fn a_gbuffer_with_no_pixels_is_refused_where_it_is_made_and_rendered() {
    for (w, h) in [(0, 4), (4, 0), (0, 0)] {
        let made = GBuffer::from_arrays(w, h, vec![], vec![], vec![]);
        let e = made.expect_err("from_arrays refuses it").to_string();
        assert!(e.contains(&format!("{w}x{h} has no pixels")), "{e}");
        let e = GBuffer::empty(w, h).expect_err("empty refuses it");
        assert!(e.to_string().contains("no pixels"), "{e}");
    }
    let scene = common::small_scene(vec![common::point([0.5, 3.0, 2.0], [2.0, 1.5, 1.0])]);
    for (w, h) in [(0, 4), (4, 0)] {
        let g = GBuffer {
            width: w,
            height: h,
            position: vec![],
            normal: vec![],
            material: vec![],
            albedo: None,
            gloss: None,
        };
        let gpu = common::with_gpu(|s| s.render(&scene, &g, &vkshade::RenderOptions::default()));
        let gpu = gpu.map(|_| ()).expect_err("the GPU path refuses it");
        let oracle = vkshade::render_oracle(&scene, &g, false).map(|_| ());
        let oracle = oracle.expect_err("the oracle refuses it");
        assert_eq!(gpu.to_string(), oracle.to_string());
        assert!(gpu.to_string().contains("has no pixels"), "{gpu}");
        let mut sink = vkshade::FrameBands::new(w, &vkshade::BandLayout::default());
        let mut source = g.clone();
        let bands = common::with_gpu(|s| {
            s.render_bands(
                &scene,
                &mut source,
                &mut sink,
                &vkshade::RenderOptions::default(),
            )
        });
        let e = bands.expect_err("a band source with no pixels is refused");
        assert!(e.to_string().contains("has no pixels"), "{e}");
    }
}

/// Public accessors take any index: rows outside a G-buffer (or past
/// what its arrays hold, at sizes whose pixel index passes 2^32) and a
/// band a spectral image does not have are refused, not a panic, a wrap
/// or another band's values.
#[test]
fn accessors_refuse_rows_and_bands_that_are_not_there() {
    let g = GBuffer::empty(16, 8).unwrap();
    assert_eq!(g.rows(2, 3).unwrap().height, 3);
    assert!(g.rows(6, 3).is_err(), "rows 6..9 of 8");
    assert!(g.rows(u32::MAX, 2).is_err(), "no overflow past u32");
    // 65536 x 131072 claimed, nothing held: row 65536 starts at pixel 2^32,
    // which a u32 product wraps to 0.
    let huge = GBuffer {
        width: 1 << 16,
        height: 1 << 17,
        ..GBuffer::empty(1, 1).unwrap()
    };
    let e = huge.rows(1 << 16, 1).expect_err("nothing is held there");
    assert!(e.to_string().contains("rows 65536..65537"), "{e}");

    let none = vkshade::SpectralImage {
        wavelengths_nm: vec![],
        values: vec![],
    };
    assert_eq!(
        none.wavelength(0),
        None,
        "an image with no bands has no band 0"
    );
    let three = vkshade::SpectralImage {
        wavelengths_nm: vec![450.0, 550.0, 650.0],
        values: (0..6).map(|v| v as f32).collect(),
    };
    assert_eq!(three.wavelength(1), Some(vec![1.0, 4.0]));
    assert_eq!(
        three.wavelength(3),
        None,
        "band 3 of 3 is not pixel 1's band 0"
    );
}

/// G-buffer bytes truncated everywhere and mangled at random, and scene
/// text truncated and edited, through the same functions the commands
/// use: each gives `Ok` or `Err`, never a panic.
#[test]
fn no_mangled_input_makes_the_library_panic() {
    let dir = setup(&flat_gbuffer());
    let p = dir.path().join("g.exr");
    let good = std::fs::read(&p).unwrap();
    let mut rng = Lcg(7);
    let mut inputs: Vec<Vec<u8>> = (0..good.len())
        .step_by(37)
        .map(|n| good[..n].to_vec())
        .collect();
    for _ in 0..300 {
        let mut b = good.clone();
        for _ in 0..1 + rng.next() % 8 {
            let i = rng.next() as usize % b.len();
            b[i] = rng.next() as u8;
        }
        inputs.push(b);
    }
    inputs.push((0..4000).map(|_| rng.next() as u8).collect());
    let (mut ok, mut err) = (0, 0);
    for (k, bytes) in inputs.iter().enumerate() {
        std::fs::write(&p, bytes).unwrap();
        let r = std::panic::catch_unwind(|| {
            vkshade::GBuffer::read_exr(&p, None).map(|g| g.check("g", 2))
        });
        match r {
            Ok(Ok(Ok(()))) => ok += 1,
            Ok(_) => err += 1,
            Err(_) => panic!("input {k} ({} bytes) panicked", bytes.len()),
        }
    }
    assert!(
        err > 0 && ok > 0,
        "both kinds of input were tried: {ok} ok, {err} errors"
    );

    let chars: Vec<char> = SCENE.chars().collect();
    let mut texts: Vec<String> = (0..chars.len())
        .step_by(5)
        .map(|n| chars[..n].iter().collect())
        .collect();
    let junk = [
        '{', '}', '[', ']', '"', ',', ':', '0', '9', '-', 'e', '.', ' ', 'x',
    ];
    for _ in 0..500 {
        let mut c = chars.clone();
        for _ in 0..1 + rng.next() % 3 {
            let i = rng.next() as usize % c.len();
            c[i] = junk[rng.next() as usize % junk.len()];
        }
        texts.push(c.into_iter().collect());
    }
    for (k, t) in texts.iter().enumerate() {
        let r = std::panic::catch_unwind(|| vkshade::Scene::parse(t, "s.json", dir.path()));
        assert!(r.is_ok(), "scene text {k} panicked: {t}");
    }
}
