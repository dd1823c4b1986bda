//! Writing G-buffer EXR files, in either layout ([`GBufferLayout`]): whole
//! ([`write_exr_with`]) or band by band ([`GBufferBandWriter`]), the same
//! file either way. The writer makes Blender-style files too, so that
//! they can be made (for tests and examples) by the same code that reads
//! them, with no Blender at hand.

use std::path::Path;

use ::exr::image::Image;
use ::exr::image::write::layers::WritableLayers;
use ::exr::prelude::*;
use smallvec::SmallVec;

use super::GBuffer;
use super::exr::Names;
use crate::error::{Error, Result};
use crate::exr as exrfile;
use crate::exr::{Rows, RowsWriter};

/// How a G-buffer file names its channels.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum GBufferLayout {
    /// vkshade's `P.*`, `N.*` and `materialID` (UINT); in FLOAT every
    /// pixel is stored as it is, so the file reads back bit for bit.
    Canonical,
    /// Blender's view-layer passes `<layer>.Position.*`, `<layer>.Normal.*`
    /// and `<layer>.IndexMA.X` (a float), as Cycles and EEVEE write them:
    /// empty pixels hold zeros in every pass.
    Blender {
        /// The view layer's name (`ViewLayer` in a new Blender file).
        layer: String,
    },
}

/// How a G-buffer EXR is written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GBufferOutput {
    /// Which channel names.
    pub layout: GBufferLayout,
    /// Positions and normals (and Blender's material index) as HALF rather
    /// than FLOAT, with zeros in empty pixels; the canonical `materialID`
    /// stays UINT.
    pub half: bool,
}

impl Default for GBufferOutput {
    fn default() -> Self {
        GBufferOutput {
            layout: GBufferLayout::Canonical,
            half: false,
        }
    }
}

/// The largest whole number that HALF holds exactly, and every one below it.
const HALF_EXACT_INTEGER_MAX: u32 = 2048;

/// Writes a G-buffer in either layout, ZIP-compressed scanlines. Fails,
/// naming the pixel and channel, where a value does not fit the sample
/// type (HALF's largest value is 65504). HALF cannot turn a covered pixel
/// empty: its subnormal steps (6e-8) are too fine near the 1e-6 cutoff.
pub fn write_exr_with(
    g: &GBuffer,
    path: &Path,
    options: &GBufferOutput,
) -> Result<crate::output::WrittenFile> {
    let label = path.display().to_string();
    let names = layout_names(&label, &options.layout)?;
    let channels = channels(g, &names, options, &label, 0)?;
    let layer = gbuffer_layer((g.width, g.height), channels);
    crate::exr::write_layer(path, layer)
}

/// The channel names of a layout (a view layer name checked).
pub(super) fn layout_names(label: &str, layout: &GBufferLayout) -> Result<Names> {
    Ok(match layout {
        GBufferLayout::Canonical => Names::canonical(),
        GBufferLayout::Blender { layer } => {
            check_layer_name(label, layer)?;
            Names::blender(layer)
        }
    })
}

/// A G-buffer file's one layer, `width × height`, of `channels`.
pub(super) fn gbuffer_layer(
    (width, height): (u32, u32),
    channels: AnyChannels<FlatSamples>,
) -> Layer<AnyChannels<FlatSamples>> {
    Layer::new(
        (width as usize, height as usize),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        channels,
    )
}

/// The channels a G-buffer file holds of `g`, rows `y0..` of a frame (an
/// error names the pixel in the frame), in the file's sorted order.
pub(super) fn channels(
    g: &GBuffer,
    names: &Names,
    options: &GBufferOutput,
    label: &str,
    y0: u32,
) -> Result<AnyChannels<FlatSamples>> {
    // Blender writes zeros where there is no geometry; in HALF, whatever an
    // empty pixel held might not fit, and is of no use to anyone.
    let zero_empty = options.half || matches!(options.layout, GBufferLayout::Blender { .. });
    let covered = |i: usize| !g.is_empty_pixel(i);
    let keep = |i: usize| !zero_empty || covered(i);

    let mut list: SmallVec<[AnyChannel<FlatSamples>; 4]> = SmallVec::new();
    let mut sets = vec![
        (&g.position, &names.position, "position"),
        (&g.normal, &names.normal, "normal"),
    ];
    if let Some(albedo) = &g.albedo {
        sets.push((albedo, &names.albedo, "diffuse colour"));
    }
    if let Some(gloss) = &g.gloss {
        sets.push((gloss, &names.gloss, "specular colour"));
    }
    for (values, channel_names, what) in sets {
        for (axis, name) in channel_names.iter().enumerate() {
            let at = |i: usize| (i, name.as_str(), what);
            let raw = (0..g.pixel_count()).map(|i| if keep(i) { values[i][axis] } else { 0.0 });
            let samples = if options.half {
                let mut out = Vec::with_capacity(g.pixel_count());
                for (i, v) in raw.enumerate() {
                    out.push(to_half(label, (g, y0), at(i), v)?);
                }
                FlatSamples::F16(out)
            } else {
                FlatSamples::F32(raw.collect())
            };
            list.push(AnyChannel::new(exrfile::text(name), samples));
        }
    }
    let material = |i: usize| if keep(i) { g.material[i] } else { 0 };
    let material_samples = match (&options.layout, options.half) {
        (GBufferLayout::Canonical, _) => {
            FlatSamples::U32((0..g.pixel_count()).map(material).collect())
        }
        (GBufferLayout::Blender { .. }, half) => {
            let limit = if half {
                HALF_EXACT_INTEGER_MAX
            } else {
                1 << f32::MANTISSA_DIGITS
            };
            if let Some(i) = (0..g.pixel_count()).find(|&i| material(i) > limit) {
                return Err(Error::input(
                    label,
                    pixel_at(g, y0, i, &names.material),
                    format!(
                        "material ID {} does not fit a {} sample exactly (at most {limit})",
                        g.material[i],
                        if half { "HALF" } else { "FLOAT" }
                    ),
                ));
            }
            let ids = (0..g.pixel_count()).map(|i| material(i) as f32);
            if half {
                FlatSamples::F16(ids.map(f16::from_f32).collect())
            } else {
                FlatSamples::F32(ids.collect())
            }
        }
    };
    list.push(AnyChannel::new(
        exrfile::text(&names.material),
        material_samples,
    ));
    Ok(AnyChannels::sort(list))
}

fn pixel_at(g: &GBuffer, y0: u32, i: usize, channel: &str) -> String {
    let w = g.width as usize;
    format!(
        "pixel ({}, {}) channel {channel}",
        i % w,
        y0 as usize + i / w
    )
}

/// `v` as HALF, or an error where it overflows.
fn to_half(
    label: &str,
    (g, y0): (&GBuffer, u32),
    (i, name, what): (usize, &str, &str),
    v: f32,
) -> Result<f16> {
    let h = f16::from_f32(v);
    if v.is_finite() && !h.is_finite() {
        return Err(Error::input(
            label,
            pixel_at(g, y0, i, name),
            format!("{what} value {v} does not fit in HALF (at most 65504 in magnitude)"),
        ));
    }
    Ok(h)
}

/// A view layer name must make channel names that OpenEXR accepts: not
/// empty, no NUL, at most 255 bytes in all.
fn check_layer_name(label: &str, layer: &str) -> Result<()> {
    let longest = format!("{layer}.Position.X").len();
    let problem = if layer.is_empty() {
        Some("a view layer name must not be empty".to_string())
    } else if layer.contains('\0') {
        Some("a view layer name must not contain NUL".to_string())
    } else if longest > 255 {
        Some(format!(
            "the view layer name makes channel names of {longest} bytes; OpenEXR allows 255"
        ))
    } else {
        None
    };
    match problem {
        Some(message) => Err(Error::input(label, format!("layer {layer:?}"), message)),
        None => Ok(()),
    }
}

/// A G-buffer EXR written band by band: the file
/// [`write_exr_with`](super::write_exr_with) writes of the whole frame,
/// with the same channels, values and checks, holding a band at a time.
pub struct GBufferBandWriter {
    writer: RowsWriter,
    names: Names,
    options: GBufferOutput,
    label: String,
}

impl GBufferBandWriter {
    /// Starts writing a `width × height` G-buffer with the per-pixel
    /// colours `(albedo, gloss)` says it has.
    pub fn create(
        path: &Path,
        options: &GBufferOutput,
        (width, height): (u32, u32),
        (albedo, gloss): (bool, bool),
    ) -> Result<GBufferBandWriter> {
        let label = path.display().to_string();
        let names = layout_names(&label, &options.layout)?;
        let mut template = GBuffer::blank(width, 0);
        template.albedo = albedo.then(Vec::new);
        template.gloss = gloss.then(Vec::new);
        let layer = gbuffer_layer(
            (width, height),
            channels(&template, &names, options, &label, 0)?,
        );
        let image = Image::from_layer(layer);
        let header = image
            .layer_data
            .infer_headers(&image.attributes)
            .pop()
            .ok_or_else(|| Error::Internal("a G-buffer file with no header".into()))?;
        Ok(GBufferBandWriter {
            writer: RowsWriter::start(path, header)?,
            names,
            options: options.clone(),
            label,
        })
    }

    /// Rows `y0..y0 + g.height` of the frame, below those given before.
    pub fn band(&mut self, y0: u32, g: &GBuffer) -> Result<()> {
        let channels = channels(g, &self.names, &self.options, &self.label, y0)?;
        self.writer.push(Rows {
            y0: y0 as usize,
            rows: g.height as usize,
            channels: channels.list.into_iter().map(|c| c.sample_data).collect(),
        })
    }

    /// Waits for the file to be complete and in place.
    pub fn finish(self) -> Result<crate::output::WrittenFile> {
        self.writer.finish()
    }
}
