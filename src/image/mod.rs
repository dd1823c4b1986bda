//! Rendered images: the shaded result in memory, its EXR and PNG files, and
//! the comparison of two images under docs/model.md's precision rule.

mod compare;
mod exr;
mod preview;
mod stream;

use std::path::Path;

use crate::error::{Error, Result};
use crate::output::WrittenFile;
pub use compare::{
    CompareReport, Comparison, Incomparable, Tolerance, compare_exr, difference, pixel_errors,
};
pub use exr::{ExrImage, ExrOutput, HeaderInfo, OutputCompression, SampleType};
pub use preview::Tonemap;
use preview::write_preview;
pub use stream::{BandLayout, BandSink, ExrBandWriter, FrameBands, PreviewBands};

/// A shaded frame: straight (not premultiplied) RGBA, alpha 0 on empty
/// pixels, and optionally the separated components.
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear HDR colour and coverage, row-major from the top-left pixel.
    pub rgba: Vec<[f32; 4]>,
    /// The separated components, when the render was asked for them.
    pub aovs: Option<Aovs>,
    /// A spectral frame's band values (docs/spectral.md); `rgba` is their
    /// conversion to linear sRGB.
    pub spectrum: Option<SpectralImage>,
}

/// The band values of a spectral frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SpectralImage {
    /// The band centres, in nm.
    pub wavelengths_nm: Vec<f64>,
    /// Pixel-major: pixel `i`'s band `b` is `values[i * bands + b]`.
    pub values: Vec<f32>,
}

impl SpectralImage {
    /// How many bands.
    pub fn wavelength_count(&self) -> usize {
        self.wavelengths_nm.len()
    }

    /// Wavelength band `b` of every pixel, or `None` where the image has
    /// no band `b`.
    pub fn wavelength(&self, b: usize) -> Option<Vec<f32>> {
        let n = self.wavelength_count();
        (b < n).then(|| self.values.iter().skip(b).step_by(n).copied().collect())
    }
}

/// The separated components of a frame, per pixel (`docs/model.md`):
/// `ambient + diffuse + specular` is the pixel's colour.
#[derive(Debug, Clone, PartialEq)]
pub struct Aovs {
    /// The ambient term.
    pub ambient: Vec<[f32; 3]>,
    /// The sum of the lights' diffuse terms.
    pub diffuse: Vec<[f32; 3]>,
    /// The sum of the lights' specular terms.
    pub specular: Vec<[f32; 3]>,
    /// How many lights add light at the pixel (in range, in the spot's
    /// cone, facing the surface).
    pub lightcount: Vec<u32>,
}

impl Rendered {
    /// `width × height`.
    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// The luminance of each covered pixel's colour, 0 in empty ones: the
    /// `luminance.Y` AOV. Rec. 709's `0.2126 R + 0.7152 G + 0.0722 B`; in
    /// a spectral frame the same row of the inverse of the XYZ-to-sRGB
    /// matrix the colours were converted with, so that it is the CIE Y of
    /// the pixel's spectrum.
    pub fn luminance(&self) -> Vec<f32> {
        let w = match self.spectrum {
            Some(_) => crate::spectral::srgb_luminance_weights().as_vec3(),
            None => glam::Vec3::new(0.2126, 0.7152, 0.0722),
        };
        self.rgba
            .iter()
            .map(|p| {
                if p[3] > 0.0 {
                    w.x * p[0] + w.y * p[1] + w.z * p[2]
                } else {
                    0.0
                }
            })
            .collect()
    }

    /// Pixels with geometry (alpha > 0).
    pub fn covered_pixels(&self) -> usize {
        self.rgba.iter().filter(|p| p[3] > 0.0).count()
    }

    /// Writes the frame as an OpenEXR file (`docs/scene-format.md`): `R,G,B,A`,
    /// the AOVs when present, and `info` in the header. The file appears
    /// complete under `path` or not at all.
    pub fn write_exr(
        &self,
        path: &Path,
        info: &HeaderInfo,
        output: &ExrOutput,
    ) -> Result<WrittenFile> {
        exr::write_exr_with(self, info, output, path)
    }

    /// Reads the colour of an EXR file written by vkshade or any other
    /// tool: `R,G,B` and `A` (1 where it has none), and its band channels
    /// (`S0.<λ>nm`) where it has them, without AOVs.
    pub fn read_exr(path: &Path) -> Result<Rendered> {
        let image = ExrImage::read(path, &crate::exr::ExrLimits::default())?;
        let rgba = image.rgba().ok_or_else(|| Error::Exr {
            path: path.to_path_buf(),
            message: "has no R, G and B channels".into(),
        })?;
        Ok(Rendered {
            width: image.width,
            height: image.height,
            rgba,
            aovs: None,
            spectrum: image.spectrum(),
        })
    }

    /// Writes an 8-bit sRGB PNG preview: scaled by `2^exposure_ev`, then
    /// tone-mapped.
    pub fn write_png(
        &self,
        path: &Path,
        exposure_ev: f32,
        tonemap: Tonemap,
    ) -> Result<WrittenFile> {
        write_preview(self, exposure_ev, tonemap, path)
    }
}

/// Writes an 8-bit RGB picture as a PNG file, atomically.
pub(crate) fn write_rgb_png(path: &Path, picture: &::image::RgbImage) -> Result<WrittenFile> {
    crate::output::write_atomic(path, |w| {
        picture
            .write_to(w, ::image::ImageFormat::Png)
            .map_err(|e| Error::io(path, std::io::Error::other(e)))
    })
}

/// Compares `test` against `reference` under the precision rule of
/// `docs/model.md` (`tolerance` overrides its defaults), and their band
/// channels too when both are spectral with the same bands. Images of
/// different sizes are an error, not a report.
pub fn compare_images(
    test: &Rendered,
    reference: &Rendered,
    tolerance: &Tolerance,
) -> Result<CompareReport> {
    for (what, img) in [("test", test), ("reference", reference)] {
        if img.rgba.len() != img.pixel_count() {
            return Err(Error::input(
                format!("the {what} image"),
                "rgba",
                format!(
                    "{} pixels, where {}x{} needs {}",
                    img.rgba.len(),
                    img.width,
                    img.height,
                    img.pixel_count()
                ),
            ));
        }
    }
    if (test.width, test.height) != (reference.width, reference.height) {
        return Err(Error::input(
            "the test image",
            "size",
            format!(
                "{}x{}, where the reference is {}x{}",
                test.width, test.height, reference.width, reference.height
            ),
        ));
    }
    let bands = compare::shared_bands(
        test.spectrum.as_ref(),
        reference.spectrum.as_ref(),
        test.rgba.len(),
    );
    Ok(compare::compare_with_bands(
        &test.rgba,
        &reference.rgba,
        bands,
        test.width,
        test.height,
        *tolerance,
    ))
}
