//! Tone-mapped PNG previews of HDR images.
//!
//! The pixel is scaled by `2^exposure`, tone-mapped per channel, encoded
//! with the sRGB transfer function and quantised to 8 bits. The ACES curve
//! is Krzysztof Narkowicz's fit of the ACES RRT+ODT (2015):
//! `x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14)`, clamped to [0, 1].

use std::path::Path;

use super::Rendered;
use crate::error::{Error, Result};

/// How a preview maps HDR values into [0, 1] before sRGB encoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Tonemap {
    /// Clip to [0, 1].
    Clamp,
    /// `x / (1 + x)`.
    Reinhard,
    /// Narkowicz's ACES fit.
    #[default]
    Aces,
}

impl Tonemap {
    /// The curve applied to one channel value (negative values give 0).
    pub fn apply(self, x: f32) -> f32 {
        let x = x.max(0.0);
        let y = match self {
            Tonemap::Clamp => x,
            Tonemap::Reinhard => x / (1.0 + x),
            Tonemap::Aces => (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14),
        };
        y.clamp(0.0, 1.0)
    }
}

/// The sRGB transfer function (IEC 61966-2-1), linear [0, 1] to encoded.
pub fn srgb_encode(linear: f32) -> f32 {
    if linear <= 0.003_130_8 {
        12.92 * linear
    } else {
        1.055 * linear.powf(1.0 / 2.4) - 0.055
    }
}

/// The 8-bit sRGB colour of each pixel of `img`, 3 bytes a pixel.
pub(super) fn preview_bytes(img: &Rendered, exposure_ev: f32, tonemap: Tonemap) -> Vec<u8> {
    let scale = exposure_ev.exp2();
    img.rgba
        .iter()
        .flat_map(|p| {
            let q = |v: f32| {
                let v = if v.is_finite() { v } else { 0.0 };
                (srgb_encode(tonemap.apply(v * scale)) * 255.0 + 0.5) as u8
            };
            [q(p[0]), q(p[1]), q(p[2])]
        })
        .collect()
}

/// Writes an 8-bit sRGB PNG of the colour channels.
pub fn write_preview(
    img: &Rendered,
    exposure_ev: f32,
    tonemap: Tonemap,
    path: &Path,
) -> Result<crate::output::WrittenFile> {
    let bytes = preview_bytes(img, exposure_ev, tonemap);
    let buffer = image::RgbImage::from_raw(img.width, img.height, bytes).ok_or_else(|| {
        Error::Internal(format!(
            "a {}x{} preview from {} pixels",
            img.width,
            img.height,
            img.rgba.len()
        ))
    })?;
    super::write_rgb_png(path, &buffer)
}
