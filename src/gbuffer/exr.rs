//! G-buffer EXR files: the canonical channels (`P.*`, `N.*`, `materialID`)
//! and Blender's view-layer passes (`<layer>.Position.*`, `<layer>.Normal.*`,
//! `<layer>.IndexMA.X`), in FLOAT or HALF, scanline or tiled, with a data
//! window that may be smaller than the display window.
//!
//! The writer can produce both layouts, so that Blender-style files can be
//! made (for tests and examples) by the same code that reads them, with no
//! Blender at hand.

use std::path::Path;

use ::exr::prelude::*;
use smallvec::SmallVec;

use super::GBuffer;
use crate::error::{Error, Result};
use crate::exr as exrfile;
use crate::exr::{check_size, check_size_of, read_error};

/// Blender's default view layer name.
pub const BLENDER_DEFAULT_LAYER: &str = "ViewLayer";

/// The channel names of the three quantities, and the two optional
/// colours, in one layout.
pub(super) struct Names {
    pub position: [String; 3],
    pub normal: [String; 3],
    pub material: String,
    pub albedo: [String; 3],
    pub gloss: [String; 3],
}

impl Names {
    fn canonical() -> Names {
        Names {
            position: ["P.X".into(), "P.Y".into(), "P.Z".into()],
            normal: ["N.X".into(), "N.Y".into(), "N.Z".into()],
            material: "materialID".into(),
            albedo: ["albedo.R".into(), "albedo.G".into(), "albedo.B".into()],
            gloss: ["gloss.R".into(), "gloss.G".into(), "gloss.B".into()],
        }
    }

    fn blender(layer: &str) -> Names {
        let c = |pass: &str, axis: &str| format!("{layer}.{pass}.{axis}");
        Names {
            position: [c("Position", "X"), c("Position", "Y"), c("Position", "Z")],
            normal: [c("Normal", "X"), c("Normal", "Y"), c("Normal", "Z")],
            material: c("IndexMA", "X"),
            albedo: [c("DiffCol", "R"), c("DiffCol", "G"), c("DiffCol", "B")],
            gloss: [c("GlossCol", "R"), c("GlossCol", "G"), c("GlossCol", "B")],
        }
    }

    fn all(&self) -> impl Iterator<Item = &String> {
        self.position
            .iter()
            .chain(&self.normal)
            .chain(std::iter::once(&self.material))
    }
}

/// The Blender view layers of a part: every prefix of a `.Position.X`
/// channel, in the file's (alphabetical) channel order.
fn blender_layers(names: &[String]) -> Vec<&str> {
    let mut layers: Vec<&str> = names
        .iter()
        .filter_map(|n| n.strip_suffix(".Position.X"))
        .collect();
    layers.dedup();
    layers
}

/// The G-buffers an EXR file holds, from its headers alone: whether it
/// has the canonical channels, and the Blender view layers that have
/// every pass, in the order of the file's parts and channels.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ExrLayers {
    /// `P.*`, `N.*` and `materialID` are all there (in one part).
    pub canonical: bool,
    /// The view layers with `Position`, `Normal` and `IndexMA` passes.
    pub view_layers: Vec<String>,
    /// What a read without a layer takes: the first part's canonical
    /// channels, else its first view layer, else the next part's.
    first: Option<Option<String>>,
}

impl ExrLayers {
    /// The view layer a read without a layer takes: `None` for the
    /// canonical channels (or a file with no G-buffer at all).
    pub fn default_layer(&self) -> Option<&str> {
        self.first.as_ref().and_then(|l| l.as_deref())
    }

    /// Whether a read without a layer chooses among several view layers
    /// (a caller may want to say which it took).
    pub fn is_ambiguous(&self) -> bool {
        self.default_layer().is_some() && self.view_layers.len() > 1
    }
}

/// The G-buffers `path` holds ([`ExrLayers`]), reading only its headers.
pub fn layers(path: &Path) -> Result<ExrLayers> {
    let meta = ::exr::meta::MetaData::read_from_file(path, false)
        .map_err(|e| crate::exr::read_error(path, e))?;
    let mut out = ExrLayers::default();
    for header in &meta.headers {
        let names: Vec<String> = header
            .channels
            .list
            .iter()
            .map(|c| exrfile::to_string(&c.name))
            .collect();
        if Names::canonical().all().all(|n| names.contains(n)) {
            out.canonical = true;
            out.first.get_or_insert(None);
        }
        for layer in blender_layers(&names) {
            if Names::blender(layer).all().all(|n| names.contains(n))
                && !out.view_layers.iter().any(|l| l == layer)
            {
                out.view_layers.push(layer.to_string());
                out.first.get_or_insert(Some(layer.to_string()));
            }
        }
    }
    Ok(out)
}

/// Reads a G-buffer; `layer` picks a Blender view layer by name, and then
/// only that layer will do. Without it, the canonical channels are
/// preferred, then the first view layer found ([`ExrLayers::default_layer`]).
pub fn read_exr(path: &Path, layer: Option<&str>) -> Result<GBuffer> {
    check_size(path)?;
    let image = read_image(Source::File(path)).map_err(|e| read_error(path, e))?;
    from_image(path, image, layer)
}

/// [`read_exr`] for a file held in memory; `label` names it in messages.
/// The same checks, in the same order (the fuzz targets use this).
pub fn read_exr_bytes(bytes: &[u8], label: &str, layer: Option<&str>) -> Result<GBuffer> {
    let path = Path::new(label);
    check_size_of(path, bytes)?;
    let image = read_image(Source::Bytes(bytes)).map_err(|e| read_error(path, e))?;
    from_image(path, image, layer)
}

type AnyImage = Image<Layers<AnyChannels<FlatSamples>>>;

enum Source<'a> {
    File(&'a Path),
    Bytes(&'a [u8]),
}

/// Every channel of every part, at the largest resolution.
fn read_image(source: Source) -> std::result::Result<AnyImage, ::exr::error::Error> {
    let reader = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes();
    match source {
        Source::File(path) => reader.from_file(path),
        Source::Bytes(bytes) => reader.from_buffered(std::io::Cursor::new(bytes)),
    }
}

fn from_image(path: &Path, image: AnyImage, layer: Option<&str>) -> Result<GBuffer> {
    let label = path.display().to_string();
    let display = image.attributes.display_window;
    let parts: Vec<Vec<String>> = image
        .layer_data
        .iter()
        .map(|part| {
            part.channel_data
                .list
                .iter()
                .map(|c| exrfile::to_string(&c.name))
                .collect()
        })
        .collect();
    let (index, names) = choose_part(&label, &parts, layer)?;
    assemble(&label, &image.layer_data[index], display, &names)
}

/// The first part that has every channel, given each part's channel
/// names: the layer asked for, or else the canonical names and then
/// Blender's for the first layer found. The error lists what the file has.
pub(super) fn choose_part(
    label: &str,
    parts: &[Vec<String>],
    layer: Option<&str>,
) -> Result<(usize, Names)> {
    let mut have = Vec::new();
    let mut layers_seen = Vec::new();
    for (index, names) in parts.iter().enumerate() {
        let layers = blender_layers(names);
        let candidates = match layer {
            Some(want) => vec![Names::blender(want)],
            None => std::iter::once(Names::canonical())
                .chain(layers.iter().map(|l| Names::blender(l)))
                .collect(),
        };
        for cand in candidates {
            if !cand.all().all(|n| names.contains(n)) {
                continue;
            }
            return Ok((index, cand));
        }
        layers_seen.extend(layers.iter().map(|l| format!("{l:?}")));
        have.extend(names.iter().cloned());
    }
    let wanted = match layer {
        Some(l) => format!("{l}.Position/Normal/IndexMA, as \"layer\" asks"),
        None => "P.X/Y/Z, N.X/Y/Z and materialID, or <layer>.Position/Normal/IndexMA".to_string(),
    };
    let layers_note = if layers_seen.is_empty() {
        String::new()
    } else {
        format!(
            " (view layers with a Position pass: {})",
            layers_seen.join(", ")
        )
    };
    Err(Error::input(
        label,
        "channels",
        format!(
            "missing G-buffer channels (wanted {wanted}){layers_note}; the file has: {}",
            have.join(", ")
        ),
    ))
}

fn assemble(
    label: &str,
    part: &Layer<AnyChannels<FlatSamples>>,
    display: IntegerBounds,
    names: &Names,
) -> Result<GBuffer> {
    let find = |name: &str| -> Result<&FlatSamples> {
        part.channel_data
            .list
            .iter()
            .find(|c| exrfile::to_string(&c.name) == name)
            .map(|c| &c.sample_data)
            .ok_or_else(|| Error::Internal(format!("{label}: channel {name} vanished")))
    };
    let floats = |name: &str| -> Result<Vec<f32>> {
        match find(name)? {
            FlatSamples::F16(v) => Ok(v.iter().map(|x| x.to_f32()).collect()),
            FlatSamples::F32(v) => Ok(v.clone()),
            FlatSamples::U32(_) => Err(Error::input(
                label,
                format!("channel {name}"),
                "expected FLOAT or HALF samples, got UINT",
            )),
        }
    };
    let (dw, dh) = (part.size.0, part.size.1);
    let p = [
        floats(&names.position[0])?,
        floats(&names.position[1])?,
        floats(&names.position[2])?,
    ];
    let n = [
        floats(&names.normal[0])?,
        floats(&names.normal[1])?,
        floats(&names.normal[2])?,
    ];
    let m: Vec<u32> = match find(&names.material)? {
        FlatSamples::U32(v) => v.clone(),
        other => {
            let values: Vec<f32> = other.values_as_f32().collect();
            let mut ids = Vec::with_capacity(values.len());
            for (i, v) in values.into_iter().enumerate() {
                if !(v >= 0.0 && v.fract() == 0.0 && v < u32::MAX as f32) {
                    let (x, y) = (
                        part.attributes.layer_position.0 as i64 + (i % dw) as i64,
                        part.attributes.layer_position.1 as i64 + (i / dw) as i64,
                    );
                    return Err(Error::input(
                        label,
                        format!("pixel ({x}, {y}) channel {}", names.material),
                        format!("a material index must be a whole number ≥ 0, got {v}"),
                    ));
                }
                ids.push(v as u32);
            }
            ids
        }
    };

    // The optional colours: all three channels of a set, or none.
    let has = |name: &str| {
        part.channel_data
            .list
            .iter()
            .any(|c| exrfile::to_string(&c.name) == name)
    };
    let optional = |set: &[String; 3], what: &str| -> Result<Option<[Vec<f32>; 3]>> {
        let missing: Vec<&str> = set.iter().filter(|n| !has(n)).map(String::as_str).collect();
        match missing.len() {
            3 => Ok(None),
            0 => Ok(Some([floats(&set[0])?, floats(&set[1])?, floats(&set[2])?])),
            _ => Err(Error::input(
                label,
                "channels",
                format!(
                    "the {what} has {} of its three channels; missing: {}",
                    3 - missing.len(),
                    missing.join(", ")
                ),
            )),
        }
    };
    let albedo = optional(&names.albedo, "diffuse colour (albedo)")?;
    let gloss = optional(&names.gloss, "specular colour (gloss)")?;

    // Place the data window inside the display window; the rest is empty.
    let (w, h) = (display.size.0, display.size.1);
    let mut g = GBuffer::blank(w as u32, h as u32);
    let pixels = g.pixel_count();
    let mut albedo_out = albedo.as_ref().map(|_| vec![[0.0f32; 3]; pixels]);
    let mut gloss_out = gloss.as_ref().map(|_| vec![[0.0f32; 3]; pixels]);
    let origin = part.attributes.layer_position - display.position;
    for y in 0..dh {
        let gy = origin.1 as i64 + y as i64;
        if gy < 0 || gy >= h as i64 {
            continue;
        }
        for x in 0..dw {
            let gx = origin.0 as i64 + x as i64;
            if gx < 0 || gx >= w as i64 {
                continue;
            }
            let (src, dst) = (y * dw + x, gy as usize * w + gx as usize);
            g.position[dst] = [p[0][src], p[1][src], p[2][src]];
            g.normal[dst] = [n[0][src], n[1][src], n[2][src]];
            g.material[dst] = m[src];
            for (from, to) in [(&albedo, &mut albedo_out), (&gloss, &mut gloss_out)] {
                if let (Some(c), Some(out)) = (from, to.as_mut()) {
                    out[dst] = [c[0][src], c[1][src], c[2][src]];
                }
            }
        }
    }
    g.albedo = albedo_out;
    g.gloss = gloss_out;
    Ok(g)
}

/// How a G-buffer file names its channels.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Layout {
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
pub struct WriteOptions {
    /// Which channel names.
    pub layout: Layout,
    /// Positions and normals (and Blender's material index) as HALF rather
    /// than FLOAT, with zeros in empty pixels; the canonical `materialID`
    /// stays UINT.
    pub half: bool,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions {
            layout: Layout::Canonical,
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
pub fn write_exr_with(g: &GBuffer, path: &Path, options: &WriteOptions) -> Result<()> {
    let label = path.display().to_string();
    let names = layout_names(&label, &options.layout)?;
    let channels = channels(g, &names, options, &label, 0)?;
    let layer = gbuffer_layer((g.width, g.height), channels);
    crate::exr::write_layer(path, layer)
}

/// The channel names of a layout (a view layer name checked).
pub(super) fn layout_names(label: &str, layout: &Layout) -> Result<Names> {
    Ok(match layout {
        Layout::Canonical => Names::canonical(),
        Layout::Blender { layer } => {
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
    options: &WriteOptions,
    label: &str,
    y0: u32,
) -> Result<AnyChannels<FlatSamples>> {
    // Blender writes zeros where there is no geometry; in HALF, whatever an
    // empty pixel held might not fit, and is of no use to anyone.
    let zero_empty = options.half || matches!(options.layout, Layout::Blender { .. });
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
        (Layout::Canonical, _) => FlatSamples::U32((0..g.pixel_count()).map(material).collect()),
        (Layout::Blender { .. }, half) => {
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
