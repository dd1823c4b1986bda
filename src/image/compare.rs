//! Comparing a test image against a reference under docs/model.md's precision
//! rule.
//!
//! A pixel passes when every colour channel obeys
//! `|t - r| <= atol + rtol·|r|`. The image matches when both images are
//! finite everywhere, agree exactly on which pixels are empty (alpha 0), and
//! at most `max(1, 0.0001 · covered pixels)` pixels fail (`fail_percent`
//! overrides the fraction).

use serde::Serialize;

use super::{ExrImage, Rendered, SpectralImage};

/// The precision rule's parameters for one comparison: `None` takes the
/// rule's default (`docs/model.md`).
#[derive(Debug, Clone, Copy, Default)]
pub struct Tolerance {
    /// The relative tolerance; by default `1e-4 + 2e-6 · n_max`.
    pub rtol: Option<f64>,
    /// The absolute tolerance; by default `1e-5 · (1 + peak)`, with `peak`
    /// the reference's largest colour value.
    pub atol: Option<f64>,
    /// The percentage of covered pixels allowed to fail.
    pub fail_percent: Option<f64>,
    /// `n_max`: the largest specular or spot exponent of the scene.
    pub max_exponent: f64,
}

impl Tolerance {
    /// `(rtol, atol, peak)` against `reference`: the given values or the
    /// rule's defaults, `peak` being the reference's largest finite colour
    /// value.
    /// A spectral reference's band values (`bands`, empty for RGB) count
    /// for `peak` too (docs/spectral.md).
    pub(crate) fn bounds(&self, reference: &[[f32; 4]], bands: &[f32]) -> (f64, f64, f64) {
        let peak = reference
            .iter()
            .filter(|p| p.iter().all(|v| v.is_finite()))
            .flat_map(|p| p[..3].iter().copied())
            .chain(bands.iter().copied().filter(|v| v.is_finite()))
            .fold(0.0f64, |m, v| m.max(v.abs() as f64));
        let rtol = self.rtol.unwrap_or(1e-4 + 2e-6 * self.max_exponent);
        let atol = self.atol.unwrap_or(1e-5 * (1.0 + peak));
        (rtol, atol, peak)
    }

    /// The rule's defaults for images of `scene`.
    pub fn for_scene(scene: &crate::scene::Scene) -> Tolerance {
        Tolerance {
            max_exponent: scene.max_exponent(),
            ..Tolerance::default()
        }
    }
}

/// The outcome of a comparison: the error statistics and the verdict.
#[derive(Debug, Clone, Serialize)]
#[non_exhaustive]
pub struct CompareReport {
    /// Width of both images.
    pub width: u32,
    /// Height of both images.
    pub height: u32,
    /// The relative tolerance applied.
    pub rtol: f64,
    /// The absolute tolerance applied.
    pub atol: f64,
    /// `n_max`, from which the default `rtol` follows.
    pub max_exponent: f64,
    /// Mean absolute error over every colour sample.
    pub mean_abs_error: f64,
    /// Root-mean-square error over every colour sample.
    pub rms_error: f64,
    /// Against the reference's largest colour value; infinite if equal.
    pub psnr_db: f64,
    /// The largest absolute error of any colour sample.
    pub max_abs_error: f64,
    /// `(x, y, channel)` of the largest error: `R`, `G`, `B`, or `S` for
    /// a band channel (then `max_error_band_nm` says which).
    pub max_error_at: (u32, u32, char),
    /// The band of the largest error, when it is in a band channel.
    pub max_error_band_nm: Option<f64>,
    /// Band channels compared besides `R,G,B`: those of two spectral
    /// images with the same bands, else 0.
    pub bands_compared: usize,
    /// Pixels the reference covers (alpha > 0).
    pub covered_pixels: usize,
    /// Pixels with a colour channel outside the tolerance, or not finite.
    pub failing_pixels: usize,
    /// How many may fail: `max(1, 0.0001 · covered)` by default.
    pub allowed_failing_pixels: usize,
    /// Pixels of the test image with a NaN or infinite value.
    pub nonfinite_test: usize,
    /// Pixels of the reference with a NaN or infinite value.
    pub nonfinite_reference: usize,
    /// Pixels empty in one image and covered in the other.
    pub emptiness_mismatches: usize,
    /// The verdict: both finite, the same empty pixels, and no more
    /// failing pixels than allowed.
    pub matches: bool,
}

impl CompareReport {
    /// Failing pixels as a percentage of covered ones.
    pub fn failing_percent(&self) -> f64 {
        100.0 * self.failing_pixels as f64 / self.covered_pixels.max(1) as f64
    }
}

/// Compares `test` against `reference`, both `width × height` RGBA.
#[cfg(test)]
pub fn compare(
    test: &[[f32; 4]],
    reference: &[[f32; 4]],
    width: u32,
    height: u32,
    tol: Tolerance,
) -> CompareReport {
    compare_with_bands(test, reference, None, width, height, tol)
}

/// The band values two images share: both spectral with the same band
/// centres and a full set of values, or `None`.
pub fn shared_bands<'a>(
    test: Option<&'a SpectralImage>,
    reference: Option<&'a SpectralImage>,
    pixels: usize,
) -> Option<(&'a SpectralImage, &'a SpectralImage)> {
    let (t, r) = (test?, reference?);
    let n = r.wavelength_count();
    (n > 0
        && t.wavelengths_nm == r.wavelengths_nm
        && t.values.len() == pixels * n
        && r.values.len() == pixels * n)
        .then_some((t, r))
}

/// [`compare`] with the band channels of two spectral images too: a pixel
/// fails when any of its `R,G,B` or band values is outside the tolerance,
/// whose `atol` follows the largest of the reference's colour and band
/// values (docs/spectral.md).
pub fn compare_with_bands(
    test: &[[f32; 4]],
    reference: &[[f32; 4]],
    bands: Option<(&SpectralImage, &SpectralImage)>,
    width: u32,
    height: u32,
    tol: Tolerance,
) -> CompareReport {
    assert_eq!(
        test.len(),
        reference.len(),
        "compare needs images of one size"
    );
    let finite = |p: &[f32; 4]| p.iter().all(|v| v.is_finite());
    let n = bands.map_or(0, |(_, r)| r.wavelength_count());
    let (rtol, atol, peak) = tol.bounds(reference, bands.map_or(&[][..], |(_, r)| &r.values[..]));
    let mut max_band = None;

    let (mut sum, mut sum_sq, mut max_err, mut max_at) =
        (0.0f64, 0.0f64, 0.0f64, (0u32, 0u32, 'R'));
    let (mut failing, mut covered, mut nonfinite_t, mut nonfinite_r, mut empty_mismatch) =
        (0, 0, 0, 0, 0);
    for (i, (t, r)) in test.iter().zip(reference).enumerate() {
        let (ft, fr) = (finite(t), finite(r));
        nonfinite_t += usize::from(!ft);
        nonfinite_r += usize::from(!fr);
        let (empty_t, empty_r) = (t[3] == 0.0, r[3] == 0.0);
        covered += usize::from(!empty_r);
        empty_mismatch += usize::from(empty_t != empty_r);
        if !(ft && fr) {
            // NaN against NaN is a failure, not a match.
            failing += 1;
            continue;
        }
        let mut fails = false;
        let xy = ((i % width as usize) as u32, (i / width as usize) as u32);
        for c in 0..3 {
            let (tv, rv) = (t[c] as f64, r[c] as f64);
            let e = (tv - rv).abs();
            sum += e;
            sum_sq += e * e;
            if e > max_err {
                max_err = e;
                max_at = (xy.0, xy.1, ['R', 'G', 'B'][c]);
                max_band = None;
            }
            fails |= e > atol + rtol * rv.abs();
        }
        if let Some((tb, rb)) = bands {
            for b in 0..n {
                let (tv, rv) = (tb.values[i * n + b] as f64, rb.values[i * n + b] as f64);
                let e = (tv - rv).abs();
                if !e.is_finite() {
                    fails = true;
                    continue;
                }
                sum += e;
                sum_sq += e * e;
                if e > max_err {
                    max_err = e;
                    max_at = (xy.0, xy.1, 'S');
                    max_band = Some(rb.wavelengths_nm[b]);
                }
                fails |= e > atol + rtol * rv.abs();
            }
        }
        failing += usize::from(fails);
    }
    let samples = (test.len() * (3 + n)).max(1) as f64;
    let mse = sum_sq / samples;
    let allowed = match tol.fail_percent {
        Some(p) => (p / 100.0 * covered as f64).floor() as usize,
        None => ((1e-4 * covered as f64).floor() as usize).max(1),
    };
    let psnr_db = if mse == 0.0 {
        f64::INFINITY
    } else {
        10.0 * (peak.max(f64::MIN_POSITIVE).powi(2) / mse).log10()
    };
    CompareReport {
        width,
        height,
        rtol,
        atol,
        max_exponent: tol.max_exponent,
        mean_abs_error: sum / samples,
        rms_error: mse.sqrt(),
        psnr_db,
        max_abs_error: max_err,
        max_error_at: max_at,
        max_error_band_nm: max_band,
        bands_compared: n,
        covered_pixels: covered,
        failing_pixels: failing,
        allowed_failing_pixels: allowed,
        nonfinite_test: nonfinite_t,
        nonfinite_reference: nonfinite_r,
        emptiness_mismatches: empty_mismatch,
        matches: nonfinite_t == 0 && nonfinite_r == 0 && empty_mismatch == 0 && failing <= allowed,
    }
}

/// Why two EXR files cannot be compared pixel by pixel (`compare`'s exit
/// code 3).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Incomparable {
    /// The data windows differ in size: `(width, height)` of each.
    Sizes {
        /// The image under test's.
        test: (u32, u32),
        /// The reference's.
        reference: (u32, u32),
    },
    /// One of them lacks an `R`, `G` or `B` channel: the channels of each.
    Channels {
        /// The image under test's channels.
        test: Vec<String>,
        /// The reference's.
        reference: Vec<String>,
    },
}

/// Two EXR images compared: the report and the RGBA pixels it was made of.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// What the precision rule found.
    pub report: CompareReport,
    /// The image under test's pixels.
    pub test: Vec<[f32; 4]>,
    /// The reference's.
    pub reference: Vec<[f32; 4]>,
}

/// Compares two EXR files' `R,G,B(,A)` as `vkshade compare` does: sizes and
/// colour channels must match, and `n_max` is the larger of
/// `tol.max_exponent` and what either header records (vkshade writes it;
/// 0 for other files).
pub fn compare_exr(
    test: &ExrImage,
    reference: &ExrImage,
    tol: Tolerance,
) -> Result<Comparison, Incomparable> {
    if (test.width, test.height) != (reference.width, reference.height) {
        return Err(Incomparable::Sizes {
            test: (test.width, test.height),
            reference: (reference.width, reference.height),
        });
    }
    let (Some(t), Some(r)) = (test.rgba(), reference.rgba()) else {
        let names = |i: &ExrImage| i.channels.keys().cloned().collect();
        return Err(Incomparable::Channels {
            test: names(test),
            reference: names(reference),
        });
    };
    let max_exponent = [test.max_exponent(), reference.max_exponent()]
        .into_iter()
        .flatten()
        .fold(tol.max_exponent, f64::max);
    let tol = Tolerance {
        max_exponent,
        ..tol
    };
    let (ts, rs) = (test.spectrum(), reference.spectrum());
    let pixels = t.len();
    let bands = shared_bands(ts.as_ref(), rs.as_ref(), pixels);
    Ok(Comparison {
        report: compare_with_bands(&t, &r, bands, test.width, test.height, tol),
        test: t,
        reference: r,
    })
}

/// The per-channel absolute difference `|test - reference|` as an image
/// (alpha 1), for `--diff` files and failing tests.
pub fn difference(test: &[[f32; 4]], reference: &[[f32; 4]], width: u32, height: u32) -> Rendered {
    Rendered {
        width,
        height,
        rgba: test
            .iter()
            .zip(reference)
            .map(|(a, b)| {
                [
                    (a[0] - b[0]).abs(),
                    (a[1] - b[1]).abs(),
                    (a[2] - b[2]).abs(),
                    1.0,
                ]
            })
            .collect(),
        aovs: None,
        spectrum: None,
    }
}

/// Each pixel's largest colour-channel difference, `None` where either
/// image holds a value that is not finite.
pub fn pixel_errors(test: &[[f32; 4]], reference: &[[f32; 4]]) -> Vec<Option<f64>> {
    test.iter()
        .zip(reference)
        .map(|(a, b)| {
            let finite = a.iter().chain(b).all(|v| v.is_finite());
            finite.then(|| {
                (0..3)
                    .map(|c| (a[c] as f64 - b[c] as f64).abs())
                    .fold(0.0, f64::max)
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const COVERED: [f32; 4] = [0.5, 0.25, 1.0, 1.0];

    #[test]
    fn equal_images_match_with_zero_error() {
        let img = vec![COVERED; 16];
        let r = compare(&img, &img, 4, 4, Tolerance::default());
        assert!(r.matches);
        assert_eq!(r.failing_pixels, 0);
        assert_eq!(r.max_abs_error, 0.0);
        assert!(r.psnr_db.is_infinite());
    }

    #[test]
    fn one_bad_pixel_is_allowed_two_are_not() {
        let reference = vec![COVERED; 100];
        let mut test = reference.clone();
        test[7][1] += 0.1;
        let r = compare(&test, &reference, 10, 10, Tolerance::default());
        assert!(
            r.matches,
            "the precision rule allows max(1, 0.0001 * covered) failing pixels"
        );
        assert_eq!(r.failing_pixels, 1);
        assert_eq!(r.max_error_at, (7, 0, 'G'));
        test[55][2] -= 0.1;
        let r = compare(&test, &reference, 10, 10, Tolerance::default());
        assert!(!r.matches);
        assert_eq!(r.failing_pixels, 2);
    }

    #[test]
    fn tolerance_follows_the_rule() {
        let reference = vec![[1000.0, 0.0, 0.0, 1.0]; 4];
        // atol = 1e-5 * (1 + 1000); rtol = 1e-4 + 2e-6 * 500 = 1.1e-3.
        let tol = Tolerance {
            max_exponent: 500.0,
            ..Tolerance::default()
        };
        let limit = 1e-5 * 1001.0 + 1.1e-3 * 1000.0;
        let mut test = reference.clone();
        for p in &mut test {
            p[0] += (limit * 0.99) as f32;
        }
        assert_eq!(compare(&test, &reference, 2, 2, tol).failing_pixels, 0);
        for p in &mut test {
            p[0] = 1000.0 + (limit * 1.02) as f32;
        }
        assert_eq!(compare(&test, &reference, 2, 2, tol).failing_pixels, 4);
    }

    #[test]
    fn nan_in_both_is_a_failure_and_emptiness_must_agree() {
        let mut a = vec![COVERED; 4];
        a[0][0] = f32::NAN;
        let r = compare(&a, &a, 2, 2, Tolerance::default());
        assert!(!r.matches);
        assert_eq!((r.nonfinite_test, r.nonfinite_reference), (1, 1));

        let b = vec![COVERED; 4];
        let mut c = b.clone();
        c[3] = [0.5, 0.25, 1.0, 0.0];
        let r = compare(&c, &b, 2, 2, Tolerance::default());
        assert_eq!(r.emptiness_mismatches, 1);
        assert!(!r.matches);
    }
}
