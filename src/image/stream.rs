//! Rendered frames band by band: what a frame shaded in bands hands its
//! rows to ([`BandSink`]), and the sinks: an EXR written as the bands come
//! ([`ExrBandWriter`], the file the whole-frame writer makes from the same
//! frame, byte for byte), a PNG preview built from them
//! ([`PreviewBands`]), and a frame gathered whole ([`FrameBands`]).

use std::path::Path;

use ::exr::image::write::layers::WritableLayers;
use ::exr::prelude::*;

use super::exr::{HeaderInfo, channel_list, layer};
use super::preview::Tonemap;
use super::{Aovs, ExrOutput, Rendered, SpectralImage};
use crate::error::{Error, Result};
use crate::exr::{Rows, RowsWriter};

/// Where a frame shaded band by band goes: each band once, from the top.
pub trait BandSink {
    /// Rows `y0..y0 + band.height` of the frame, shaded (`band` is as wide
    /// as the frame).
    fn band(&mut self, y0: u32, band: &Rendered) -> Result<()>;

    /// [`BandSink::band`] for a band the renderer no longer needs, so
    /// that a sink that keeps it (hands it to another thread) need not
    /// copy it. The renderers give their bands this way.
    fn band_owned(&mut self, y0: u32, band: Rendered) -> Result<()> {
        self.band(y0, &band)
    }
}

/// What a frame's bands hold besides their colour: whether they have AOVs
/// and a spectral frame's band centres.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BandLayout {
    /// The AOV channels.
    pub aovs: bool,
    /// A spectral frame's band centres, in nm.
    pub spectrum: Option<Vec<f64>>,
}

impl BandLayout {
    /// An image of the layout with no pixel, `width × height` in name.
    fn empty(&self, width: u32, height: u32) -> Rendered {
        Rendered {
            width,
            height,
            rgba: Vec::new(),
            aovs: self.aovs.then(|| Aovs {
                ambient: Vec::new(),
                diffuse: Vec::new(),
                specular: Vec::new(),
                lightcount: Vec::new(),
            }),
            spectrum: self.spectrum.as_ref().map(|bands| SpectralImage {
                wavelengths_nm: bands.clone(),
                values: Vec::new(),
            }),
        }
    }
}

/// A rendered EXR written band by band: the channels of its layout, of
/// each band (a band's AOVs, where the layout has none, are left out).
pub struct ExrBandWriter {
    writer: RowsWriter,
    width: u32,
    half: bool,
    aovs: bool,
}

impl ExrBandWriter {
    /// Starts writing a `width × height` frame of `layout` to `path`, as
    /// [`Rendered::write_exr`] would write it whole.
    pub fn create(
        path: &Path,
        info: &HeaderInfo,
        output: &ExrOutput,
        (width, height): (u32, u32),
        layout: &BandLayout,
    ) -> Result<ExrBandWriter> {
        let template = layout.empty(width, height);
        let image = Image::from_layer(layer(&template, info, output));
        let mut headers = image.layer_data.infer_headers(&image.attributes);
        let header = headers
            .pop()
            .ok_or_else(|| Error::Internal("an image with no header".into()))?;
        Ok(ExrBandWriter {
            writer: RowsWriter::start(path, header)?,
            width,
            half: output.half,
            aovs: layout.aovs,
        })
    }

    /// Waits for the file to be complete and in place.
    pub fn finish(self) -> Result<crate::output::WrittenFile> {
        self.writer.finish()
    }
}

impl BandSink for ExrBandWriter {
    fn band(&mut self, y0: u32, band: &Rendered) -> Result<()> {
        if band.width != self.width {
            return Err(Error::Internal(format!(
                "a band {} wide for a frame {} wide",
                band.width, self.width
            )));
        }
        if self.aovs && band.aovs.is_none() {
            return Err(Error::input(
                "the frame",
                format!("rows {y0}..{}", y0 + band.height),
                "a band without the AOVs the file was made with",
            ));
        }
        let channels = channel_list(band, self.half, self.aovs)
            .list
            .into_iter()
            .map(|c| c.sample_data)
            .collect();
        self.writer.push(Rows {
            y0: y0 as usize,
            rows: band.height as usize,
            channels,
        })
    }
}

/// A preview PNG built from the bands as they pass: their tone-mapped
/// 8-bit colour (3 bytes a pixel, not the frame's 16 of RGBA), the same
/// picture [`Rendered::write_png`] makes of the whole
/// frame.
pub struct PreviewBands {
    width: u32,
    height: u32,
    exposure_ev: f32,
    tonemap: Tonemap,
    bytes: Vec<u8>,
}

impl PreviewBands {
    /// A preview of a `width × height` frame.
    pub fn new((width, height): (u32, u32), exposure_ev: f32, tonemap: Tonemap) -> PreviewBands {
        PreviewBands {
            width,
            height,
            exposure_ev,
            tonemap,
            bytes: Vec::new(),
        }
    }

    /// Writes the PNG, once every band has passed.
    pub fn write(self, path: &Path) -> Result<crate::output::WrittenFile> {
        let buffer = ::image::RgbImage::from_raw(self.width, self.height, self.bytes)
            .ok_or_else(|| Error::Internal("a preview of the wrong size".into()))?;
        super::write_rgb_png(path, &buffer)
    }
}

impl BandSink for PreviewBands {
    fn band(&mut self, y0: u32, band: &Rendered) -> Result<()> {
        let next = self.bytes.len() / (3 * self.width.max(1) as usize);
        if y0 as usize != next || band.width != self.width {
            return Err(Error::input(
                "the preview",
                format!("rows {y0}..{}", y0 + band.height),
                format!(
                    "bands come in order from the top, as wide as the frame: the next starts at row {next}"
                ),
            ));
        }
        self.bytes.extend(super::preview::preview_bytes(
            band,
            self.exposure_ev,
            self.tonemap,
        ));
        Ok(())
    }
}

/// Bands gathered into the whole frame (tests compare it with a whole-frame
/// render).
pub struct FrameBands {
    /// The frame so far.
    pub image: Rendered,
}

impl FrameBands {
    /// An empty frame of `layout`, `width` wide, to which bands are added.
    pub fn new(width: u32, layout: &BandLayout) -> FrameBands {
        let mut image = layout.empty(width, 0);
        image.width = width;
        FrameBands { image }
    }
}

impl BandSink for FrameBands {
    fn band(&mut self, y0: u32, band: &Rendered) -> Result<()> {
        let image = &mut self.image;
        if y0 != image.height || band.width != image.width {
            return Err(Error::Internal(format!(
                "band at row {y0} after {} rows",
                image.height
            )));
        }
        image.height += band.height;
        image.rgba.extend_from_slice(&band.rgba);
        if let (Some(to), Some(from)) = (&mut image.aovs, &band.aovs) {
            to.ambient.extend_from_slice(&from.ambient);
            to.diffuse.extend_from_slice(&from.diffuse);
            to.specular.extend_from_slice(&from.specular);
            to.lightcount.extend_from_slice(&from.lightcount);
        }
        if let (Some(to), Some(from)) = (&mut image.spectrum, &band.spectrum) {
            to.values.extend_from_slice(&from.values);
        }
        Ok(())
    }
}

/// Both sinks get every band.
impl<A: BandSink, B: BandSink> BandSink for (A, B) {
    fn band(&mut self, y0: u32, band: &Rendered) -> Result<()> {
        self.0.band(y0, band)?;
        self.1.band(y0, band)
    }
}

impl<S: BandSink + ?Sized> BandSink for &mut S {
    fn band(&mut self, y0: u32, band: &Rendered) -> Result<()> {
        (**self).band(y0, band)
    }

    fn band_owned(&mut self, y0: u32, band: Rendered) -> Result<()> {
        (**self).band_owned(y0, band)
    }
}

impl<S: BandSink> BandSink for Option<S> {
    fn band(&mut self, y0: u32, band: &Rendered) -> Result<()> {
        match self {
            Some(s) => s.band(y0, band),
            None => Ok(()),
        }
    }
}
