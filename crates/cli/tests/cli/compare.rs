//! `compare`: exit codes, non-finite pixels, the difference images.

use std::path::Path;

use vkshade::{HeaderInfo, Rendered};

use super::{code, run, text, vkshade};

fn save(dir: &Path, name: &str, img: &Rendered) {
    let info = HeaderInfo {
        device: "test".into(),
        scene: "test".into(),
        max_exponent: 0.0,
    };
    img.write_exr(
        &dir.join(name),
        &info,
        &vkshade::ExrOutput {
            half: false,
            ..Default::default()
        },
    )
    .unwrap();
}

fn flat(w: u32, h: u32, v: f32) -> Rendered {
    Rendered {
        width: w,
        height: h,
        rgba: vec![[v, v * 0.5, v * 0.25, 1.0]; (w * h) as usize],
        aovs: None,
        spectrum: None,
    }
}

#[test]
fn compare_exit_codes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    save(d, "a.exr", &flat(20, 10, 1.0));
    save(d, "same.exr", &flat(20, 10, 1.0));
    save(d, "close.exr", &flat(20, 10, 1.0 + 5e-5));
    save(d, "far.exr", &flat(20, 10, 1.01));
    save(d, "small.exr", &flat(10, 10, 1.0));
    std::fs::write(d.join("text.exr"), "this is not an EXR file").unwrap();

    assert_eq!(code(&run(d, "compare a.exr same.exr")), 0);
    assert_eq!(
        code(&run(d, "compare close.exr a.exr")),
        0,
        "within rtol 1e-4"
    );
    let o = run(d, "compare far.exr a.exr");
    assert_eq!(code(&o), 2, "{:?}", text(&o));
    assert!(text(&o).0.contains("failing pixels: 200"), "{:?}", text(&o));
    assert_eq!(
        code(&run(d, "compare far.exr a.exr --rtol 0.02")),
        0,
        "--rtol overrides"
    );
    assert_eq!(
        code(&run(d, "compare far.exr a.exr --fail-percent 100")),
        0,
        "--fail-percent overrides"
    );
    assert_eq!(
        code(&run(d, "compare small.exr a.exr")),
        3,
        "different sizes"
    );
    let o = run(d, "compare text.exr a.exr");
    assert_eq!(code(&o), 1, "not an EXR");
    assert!(text(&o).1.contains("text.exr"), "{:?}", text(&o));
    assert_eq!(code(&run(d, "compare missing.exr a.exr")), 1);

    let o = run(d, "compare far.exr a.exr --json --diff diff.exr");
    assert_eq!(code(&o), 2);
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(report["failing_pixels"], 200);
    assert_eq!(report["matches"], false);
    let diff = vkshade::ExrImage::read(&d.join("diff.exr"), &Default::default()).unwrap();
    assert!((diff.channels["R"][0] - 0.01).abs() < 1e-6);
}

/// A 4 × 2 image with the given pixels changed.
fn image_with(changes: &[(usize, [f32; 4])]) -> Rendered {
    let mut img = flat(4, 2, 1.0);
    for &(i, p) in changes {
        img.rgba[i] = p;
    }
    img
}

#[test]
fn compare_counts_nan_and_infinity_in_each_image_and_never_matches_them() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let nan = [f32::NAN, 0.5, 0.25, 1.0];
    let inf = [1.0, f32::INFINITY, 0.25, 1.0];
    let neg_inf = [1.0, 0.5, f32::NEG_INFINITY, 1.0];
    save(d, "clean.exr", &image_with(&[]));
    save(d, "a.exr", &image_with(&[(1, nan), (2, inf), (6, neg_inf)]));
    save(d, "b.exr", &image_with(&[(1, nan)]));

    let json = |a: &str, b: &str| {
        let o = vkshade(d, &["compare", a, b, "--json"]);
        let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        (code(&o), report)
    };
    let (c, r) = json("a.exr", "b.exr");
    assert_eq!(c, 2);
    assert_eq!(
        (
            r["nonfinite_test"].as_u64(),
            r["nonfinite_reference"].as_u64()
        ),
        (Some(3), Some(1))
    );
    assert_eq!(
        r["failing_pixels"], 3,
        "every pixel non-finite in either fails"
    );
    assert_eq!(r["matches"], false);
    // NaN against NaN, at the same pixel, is a failure, not a match.
    let (c, r) = json("b.exr", "b.exr");
    assert_eq!(c, 2);
    assert_eq!(r["failing_pixels"], 1);
    assert_eq!(
        (
            r["nonfinite_test"].as_u64(),
            r["nonfinite_reference"].as_u64()
        ),
        (Some(1), Some(1))
    );
    let (c, r) = json("clean.exr", "b.exr");
    assert_eq!(c, 2, "a non-finite reference fails too");
    assert_eq!(
        (
            r["nonfinite_test"].as_u64(),
            r["nonfinite_reference"].as_u64()
        ),
        (Some(0), Some(1))
    );
    assert!(
        r["mean_abs_error"].as_f64().unwrap().is_finite(),
        "statistics skip non-finite pixels"
    );

    let o = run(d, "compare a.exr b.exr --diff-png diff.png");
    assert_eq!(code(&o), 2);
    assert!(
        text(&o).0.contains("non-finite pixels: 3 in a, 1 in b"),
        "{:?}",
        text(&o)
    );
    let png = ::image::open(d.join("diff.png")).unwrap().to_rgb8();
    use crate::common::heatmap::{NON_FINITE, turbo};
    for i in [1, 2, 6] {
        assert_eq!(png.get_pixel(i % 4, i / 4).0, NON_FINITE, "pixel {i}");
    }
    assert_eq!(png.get_pixel(0, 0).0, turbo(0.0), "no error");
}

#[test]
fn compare_diff_png_shows_the_error_on_a_log_scale() {
    use crate::common::heatmap::{EMPTY, turbo};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let reference = image_with(&[(7, [0.0, 0.0, 0.0, 0.0])]);
    let mut test = reference.clone();
    // Errors of 1e-3 and 1e-1 (in G), none elsewhere; pixel 7 empty in both.
    test.rgba[2][1] += 1e-3;
    test.rgba[5][1] += 0.1;
    save(d, "ref.exr", &reference);
    save(d, "test.exr", &test);
    let o = run(d, "compare test.exr ref.exr --diff-png d.png --diff d.exr");
    assert_eq!(code(&o), 2, "{:?}", text(&o));
    let png = ::image::open(d.join("d.png")).unwrap().to_rgb8();
    assert!(png.height() > 2 + 20, "the image, then the legend");
    // The largest error, 0.1 (a little more in f32), puts the top of the
    // scale at 1e0 and the bottom at 1e-6.
    let at = |e: f64| turbo(((e.log10() + 6.0) / 6.0) as f32);
    let err = |i: usize| (test.rgba[i][1] as f64 - reference.rgba[i][1] as f64).abs();
    assert_eq!(png.get_pixel(2, 0).0, at(err(2)));
    assert_eq!(png.get_pixel(1, 1).0, at(err(5)));
    assert_eq!(png.get_pixel(0, 0).0, turbo(0.0));
    assert_eq!(png.get_pixel(3, 1).0, EMPTY);
    assert!(at(err(2)) != at(err(5)));
    let diff = vkshade::ExrImage::read(&d.join("d.exr"), &Default::default()).unwrap();
    assert_eq!(diff.channels["G"][5], err(5) as f32);

    // A failed write of the PNG leaves neither output.
    let o = run(
        d,
        "compare test.exr ref.exr --diff e.exr --diff-png no/such/e.png",
    );
    assert_eq!(code(&o), 1);
    assert!(!d.join("e.exr").exists());
}
