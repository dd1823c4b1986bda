//! G-buffers band by band: what a frame shaded in bands of rows reads
//! from ([`GBufferBands`]). A G-buffer in memory is one, handing out
//! itself; a G-buffer EXR read band by band ([`ExrBands`](super::ExrBands))
//! is another, holding a band at a time, and so is a procedural preset
//! ray-cast band by band ([`ProceduralBands`]).
//!
//! Whatever needs the whole frame before the first band, the light grid's
//! bounds around the covered pixels, comes from a first pass
//! ([`GBufferBands::covered_bounds`]).

use glam::DVec3;

use super::GBuffer;
use crate::error::Result;

/// The pixels of one band.
#[derive(Debug)]
pub enum BandPixels<'a> {
    /// The whole frame's G-buffer, of which the band is rows `y0..y0 +
    /// rows`: already checked as a whole.
    Frame(&'a GBuffer),
    /// A G-buffer of the band's rows alone (its height is the band's).
    Rows(GBuffer),
}

/// Where a frame's G-buffer comes from, band by band.
pub trait GBufferBands {
    /// The frame's width and height.
    fn size(&self) -> (u32, u32);

    /// What messages about its pixels name.
    fn label(&self) -> &str;

    /// The box around every covered pixel's position, or `None` where no
    /// pixel is covered: asked for once, before the first band, where the
    /// frame culls its lights. `progress` is told the part of the pass
    /// done, from 0 to 1.
    fn covered_bounds(&mut self, progress: &mut dyn FnMut(f64)) -> Result<Option<(DVec3, DVec3)>>;

    /// Whether [`GBufferBands::covered_bounds`] reads the frame (a file's
    /// first pass), rather than looking at what it holds.
    fn has_first_pass(&self) -> bool {
        false
    }

    /// Rows `y0..y0 + rows` of the frame. Bands are asked for from the
    /// top, each once.
    fn band(&mut self, y0: u32, rows: u32) -> Result<BandPixels<'_>>;

    /// Wall time spent reading (or making) pixels so far.
    fn read_time(&self) -> std::time::Duration {
        std::time::Duration::ZERO
    }
}

/// A G-buffer in memory (owned or borrowed) hands out itself.
impl<G: std::borrow::Borrow<GBuffer>> GBufferBands for G {
    fn size(&self) -> (u32, u32) {
        (self.borrow().width, self.borrow().height)
    }

    fn label(&self) -> &str {
        "the G-buffer"
    }

    fn covered_bounds(&mut self, progress: &mut dyn FnMut(f64)) -> Result<Option<(DVec3, DVec3)>> {
        let bounds = GBuffer::covered_bounds(self.borrow());
        progress(1.0);
        Ok(bounds)
    }

    fn band(&mut self, _y0: u32, _rows: u32) -> Result<BandPixels<'_>> {
        Ok(BandPixels::Frame(self.borrow()))
    }
}
