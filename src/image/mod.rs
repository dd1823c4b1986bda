//! Rendered images: the shaded result in memory, its EXR and PNG files, and
//! the comparison of two images under SHADING.md's precision rule.

mod compare;
mod font;
pub mod heatmap;
mod preview;

pub use crate::exr::image::{
    ATTR_DEVICE, ATTR_MAX_EXPONENT, ATTR_SCENE, ATTR_VERSION, ExrImage, ExrOutput, HeaderInfo,
    OutputCompression, read_exr, write_exr, write_exr_with,
};
pub use compare::{
    CompareReport, Comparison, Incomparable, Tolerance, compare, compare_exr, difference,
    pixel_errors,
};
pub use preview::{Tonemap, write_preview};

/// A shaded frame: straight (not premultiplied) RGBA, alpha 0 on empty
/// pixels, and optionally the separated components.
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<[f32; 4]>,
    pub aovs: Option<Aovs>,
}

/// SHADING.md's separated components, per pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct Aovs {
    pub ambient: Vec<[f32; 3]>,
    pub diffuse: Vec<[f32; 3]>,
    pub specular: Vec<[f32; 3]>,
    pub lightcount: Vec<u32>,
}

impl Rendered {
    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// Pixels with geometry (alpha > 0).
    pub fn covered_pixels(&self) -> usize {
        self.rgba.iter().filter(|p| p[3] > 0.0).count()
    }
}
