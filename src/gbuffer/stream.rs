//! G-buffers band by band: what a frame shaded in bands of rows reads
//! from ([`GBufferBands`]). A G-buffer in memory is one, handing out
//! itself; a G-buffer EXR read band by band ([`ExrBands`](super::ExrBands))
//! is another, holding a band at a time, and so is a procedural preset
//! ray-cast band by band ([`ProceduralBands`]).
//!
//! Whatever needs the whole frame before the first band, the light grid's
//! bounds around the covered pixels, comes from a first pass
//! ([`GBufferBands::covered_bounds`]).

use std::time::{Duration, Instant};

use glam::DVec3;

use super::GBuffer;
use crate::error::{Error, Result};
use crate::scene::{Camera, GBufferSource, Material, Procedural, Scene};

/// Told the part of a first pass done, from 0 to 1; an error stops the
/// pass.
pub type PassProgress<'a> = dyn FnMut(f64) -> Result<()> + 'a;

/// The pixels of one band.
#[derive(Debug)]
pub enum BandPixels<'a> {
    /// The whole frame's G-buffer, of which the band is rows `y0..y0 +
    /// rows`: already checked as a whole.
    Frame(&'a GBuffer),
    /// A G-buffer of the band's rows alone (its height is the band's).
    Rows(GBuffer),
}

impl BandPixels<'_> {
    /// The G-buffer the band's rows are in.
    pub fn gbuffer(&self) -> &GBuffer {
        match self {
            BandPixels::Frame(g) => g,
            BandPixels::Rows(g) => g,
        }
    }

    /// The row of [`BandPixels::gbuffer`] that is the band's first, row
    /// `y0` of the frame.
    pub fn first_row(&self, y0: u32) -> u32 {
        match self {
            BandPixels::Frame(_) => y0,
            BandPixels::Rows(_) => 0,
        }
    }
}

/// Rows `y0..y0 + rows` of the `width × height` frame `source` gives,
/// checked as both renderers need them: the size `source` hands out (a
/// frame of its size, or a band of its rows), and the values (a band's
/// as it comes, naming the pixel in the frame; a whole frame once, which
/// `checked` remembers) against `materials` materials.
pub(crate) fn take_band<'a>(
    source: &'a mut dyn GBufferBands,
    (width, height): (u32, u32),
    (y0, rows): (u32, u32),
    materials: usize,
    checked: &mut bool,
) -> Result<BandPixels<'a>> {
    let label = source.label().to_string();
    let pixels = source.band(y0, rows)?;
    match &pixels {
        BandPixels::Frame(g) => {
            if (g.width, g.height) != (width, height) {
                return Err(Error::Internal(format!(
                    "{label}: a frame {}x{} for one {width}x{height}",
                    g.width, g.height
                )));
            }
            if !*checked {
                g.check(&label, materials)?;
                *checked = true;
            }
        }
        BandPixels::Rows(g) => {
            if (g.width, g.height) != (width, rows) {
                return Err(Error::Internal(format!(
                    "{label}: a band {}x{} for rows {y0}..{} of a frame {width} wide",
                    g.width,
                    g.height,
                    y0 + rows
                )));
            }
            g.check_rows(&label, materials, y0)?;
        }
    }
    Ok(pixels)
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
    /// done, from 0 to 1, and the pass stops with its error (a
    /// cancellation).
    fn covered_bounds(&mut self, progress: &mut PassProgress) -> Result<Option<(DVec3, DVec3)>>;

    /// Whether [`GBufferBands::covered_bounds`] reads the frame (a file's
    /// first pass), rather than looking at what it holds.
    fn has_first_pass(&self) -> bool {
        false
    }

    /// Rows `y0..y0 + rows` of the frame. Bands are asked for from the
    /// top, each once.
    fn band(&mut self, y0: u32, rows: u32) -> Result<BandPixels<'_>>;

    /// Whether its bands have per-pixel diffuse and specular colours.
    fn colors(&self) -> (bool, bool);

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

    fn covered_bounds(&mut self, progress: &mut PassProgress) -> Result<Option<(DVec3, DVec3)>> {
        let bounds = GBuffer::covered_bounds(self.borrow());
        progress(1.0)?;
        Ok(bounds)
    }

    fn band(&mut self, _y0: u32, _rows: u32) -> Result<BandPixels<'_>> {
        Ok(BandPixels::Frame(self.borrow()))
    }

    fn colors(&self) -> (bool, bool) {
        let g = self.borrow();
        (g.albedo.is_some(), g.gloss.is_some())
    }
}

/// Frames whose G-buffer takes at most this many bytes are read (or
/// ray-cast) once, in the first pass, and their bands taken from memory:
/// decoding a small file twice costs more than holding it.
pub(crate) const WHOLE_FRAME_BYTES: u64 = 256 << 20;

/// Rows of the first pass of [`ProceduralBands`] at a time.
const PROCEDURAL_PASS_PIXELS: u64 = 1 << 21;

/// A procedural preset ray-cast band by band: each band's rows are those
/// of [`GBuffer::for_scene`]'s G-buffer, bit for bit (and its colours
/// dropped the same way in a spectral scene). A frame of at most
/// [`WHOLE_FRAME_BYTES`] that needs
/// a first pass is ray-cast once, in it, and its bands taken from memory.
#[derive(Debug, Clone)]
pub struct ProceduralBands {
    preset: Procedural,
    camera: Camera,
    materials: Vec<Material>,
    colors: bool,
    label: String,
    time: Duration,
    /// A small frame, ray-cast whole by the first pass.
    whole: Option<GBuffer>,
}

impl ProceduralBands {
    /// The preset `scene` names, or `None` where its G-buffer is a file.
    pub fn for_scene(scene: &Scene) -> Option<ProceduralBands> {
        let GBufferSource::Procedural(preset) = &scene.gbuffer else {
            return None;
        };
        Some(ProceduralBands {
            preset: preset.clone(),
            camera: scene.camera,
            materials: scene.materials.clone(),
            colors: scene.spectral.is_none(),
            label: scene.label.clone(),
            time: Duration::ZERO,
            whole: None,
        })
    }

    /// Rows `y0..y0 + rows`, ray-cast.
    pub fn rows(&self, y0: u32, rows: u32) -> GBuffer {
        let mut g =
            super::procedural::render_rows(&self.preset, &self.camera, &self.materials, y0, rows);
        if !self.colors {
            (g.albedo, g.gloss) = (None, None);
        }
        g
    }
}

impl GBufferBands for ProceduralBands {
    fn size(&self) -> (u32, u32) {
        (self.preset.width, self.preset.height)
    }

    fn label(&self) -> &str {
        &self.label
    }

    fn has_first_pass(&self) -> bool {
        true
    }

    fn covered_bounds(&mut self, progress: &mut PassProgress) -> Result<Option<(DVec3, DVec3)>> {
        let started = Instant::now();
        let (width, height) = self.size();
        let bytes = width as u64 * height as u64 * 52;
        if bytes <= WHOLE_FRAME_BYTES {
            let g = self.rows(0, height);
            let bounds = g.covered_bounds();
            self.whole = Some(g);
            self.time += started.elapsed();
            progress(1.0)?;
            return Ok(bounds);
        }
        let step = (PROCEDURAL_PASS_PIXELS / width.max(1) as u64).max(1) as u32;
        let mut bounds = None;
        let mut y = 0;
        while y < height {
            let rows = step.min(height - y);
            bounds = super::join_bounds(bounds, self.rows(y, rows).covered_bounds());
            y += rows;
            progress(y as f64 / height as f64)?;
        }
        self.time += started.elapsed();
        Ok(bounds)
    }

    fn band(&mut self, y0: u32, rows: u32) -> Result<BandPixels<'_>> {
        if let Some(g) = &self.whole {
            return Ok(BandPixels::Frame(g));
        }
        let started = Instant::now();
        let g = self.rows(y0, rows);
        self.time += started.elapsed();
        Ok(BandPixels::Rows(g))
    }

    fn colors(&self) -> (bool, bool) {
        (self.colors, self.colors)
    }

    fn read_time(&self) -> Duration {
        self.time
    }
}
