//! Rendered EXR files: `R,G,B,A` as FLOAT (or HALF), AOV channels as FLOAT,
//! lossless compression (ZIP unless asked otherwise), and header attributes
//! that record where the image came from. Reading accepts any EXR with `R,G,B` (and optionally `A`) channels.

use std::collections::BTreeMap;
use std::path::Path;

use ::exr::prelude::*;
use smallvec::SmallVec;

use crate::error::Result;
use crate::exr as exrfile;
use crate::exr::{ExrLimits, ExrSource, read_error};
use crate::image::{Aovs, Rendered, SpectralImage};
use crate::output::WrittenFile;

/// Header attribute names.
pub const ATTR_VERSION: &str = "vkshadeVersion";
pub const ATTR_DEVICE: &str = "vkshadeDevice";
pub const ATTR_SCENE: &str = "vkshadeScene";
/// `n_max` of the scene, so that `compare` can apply docs/model.md's rule.
pub const ATTR_MAX_EXPONENT: &str = "vkshadeMaxExponent";
/// The spectral layout's version attribute (Fichet, Pacanowski and Wilkie,
/// JCGT 2021), on files with band channels.
pub const ATTR_SPECTRAL_LAYOUT: &str = "spectralLayoutVersion";

/// What the header of a rendered EXR records about the render.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HeaderInfo {
    /// The device that shaded it (`vkshadeDevice`), or `cpu oracle`.
    pub device: String,
    /// The scene file or label (`vkshadeScene`).
    pub scene: String,
    /// `n_max`, the scene's largest exponent (`vkshadeMaxExponent`), from
    /// which a later comparison takes its tolerance.
    pub max_exponent: f64,
}

/// The lossless compressions a rendered EXR can be written with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum OutputCompression {
    /// ZIP over blocks of 16 scanlines: small files, what Blender and most
    /// tools write by default.
    #[default]
    Zip,
    /// ZIP over single scanlines (ZIPS): a little larger, about a quarter
    /// faster to write.
    Zips,
    /// PIZ (wavelet and Huffman): the smallest files for noisy float
    /// images, about as fast as ZIP.
    Piz,
    /// Run-length: about ten times faster to write than ZIP, files 30%
    /// larger on the demo and little compression on fully covered frames.
    Rle,
    /// No compression.
    None,
}

impl OutputCompression {
    pub(super) fn to_exr(self) -> Compression {
        match self {
            OutputCompression::Zip => Compression::ZIP16,
            OutputCompression::Zips => Compression::ZIP1,
            OutputCompression::Piz => Compression::PIZ,
            OutputCompression::Rle => Compression::RLE,
            OutputCompression::None => Compression::Uncompressed,
        }
    }
}

/// How a rendered EXR is encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ExrOutput {
    /// `R,G,B,A` as HALF instead of FLOAT (AOVs stay FLOAT).
    pub half: bool,
    /// The lossless compression.
    pub compression: OutputCompression,
}

/// Writes a rendered frame as `output` says.
pub fn write_exr_with(
    img: &Rendered,
    info: &HeaderInfo,
    output: &ExrOutput,
    path: &Path,
) -> Result<WrittenFile> {
    crate::exr::write_layer(path, layer(img, info, output))
}

/// The image's one layer: its channels ([`channel_list`]), the header's
/// attributes and the encoding.
pub(super) fn layer(
    img: &Rendered,
    info: &HeaderInfo,
    output: &ExrOutput,
) -> Layer<AnyChannels<FlatSamples>> {
    let mut attributes = LayerAttributes::default();
    let mut text = |k: &str, v: &str| {
        attributes
            .other
            .insert(exrfile::text(k), AttributeValue::Text(exrfile::text(v)));
    };
    text(ATTR_VERSION, concat!("vkshade ", env!("CARGO_PKG_VERSION")));
    text(ATTR_DEVICE, &info.device);
    text(ATTR_SCENE, &info.scene);
    if img.spectrum.is_some() {
        text(ATTR_SPECTRAL_LAYOUT, "1.0");
    }
    attributes.other.insert(
        exrfile::text(ATTR_MAX_EXPONENT),
        AttributeValue::F64(info.max_exponent),
    );
    attributes.software_name = Some(exrfile::text(concat!(
        "vkshade ",
        env!("CARGO_PKG_VERSION")
    )));

    Layer::new(
        (img.width as usize, img.height as usize),
        attributes,
        Encoding {
            compression: output.compression.to_exr(),
            blocks: Blocks::ScanLines,
            line_order: LineOrder::Increasing,
        },
        channel_list(img, output.half, true),
    )
}

/// The image's channels in the file's (sorted) order: `R,G,B,A`, the AOVs
/// and the spectral bands, whichever it has.
/// The channels of `img` a file holds: its colour, its AOVs where it has
/// them and `aovs` asks for them, and its band values.
pub(super) fn channel_list(img: &Rendered, half: bool, aovs: bool) -> AnyChannels<FlatSamples> {
    let color = |c: usize| -> FlatSamples {
        if half {
            FlatSamples::F16(img.rgba.iter().map(|p| f16::from_f32(p[c])).collect())
        } else {
            FlatSamples::F32(img.rgba.iter().map(|p| p[c]).collect())
        }
    };
    let mut list: SmallVec<[AnyChannel<FlatSamples>; 4]> = SmallVec::new();
    for (c, name) in ["R", "G", "B", "A"].iter().enumerate() {
        list.push(AnyChannel::new(*name, color(c)));
    }
    if let Some(parts) = img.aovs.as_ref().filter(|_| aovs) {
        push_aovs(&mut list, parts, img);
    }
    if let Some(spectrum) = &img.spectrum {
        for (b, &nm) in spectrum.wavelengths_nm.iter().enumerate() {
            let band = spectrum.wavelength(b).unwrap_or_default();
            let samples = if half {
                FlatSamples::F16(band.iter().map(|&v| f16::from_f32(v)).collect())
            } else {
                FlatSamples::F32(band)
            };
            let name = crate::spectral::channel_name(nm);
            list.push(AnyChannel::new(name.as_str(), samples));
        }
    }
    AnyChannels::sort(list)
}

/// The AOV channels, and `luminance.Y` ([`Rendered::luminance`]).
fn push_aovs(list: &mut SmallVec<[AnyChannel<FlatSamples>; 4]>, aovs: &Aovs, img: &Rendered) {
    for (prefix, data) in [
        ("ambient", &aovs.ambient),
        ("diffuse", &aovs.diffuse),
        ("specular", &aovs.specular),
    ] {
        for (c, ch) in ["R", "G", "B"].iter().enumerate() {
            let samples = FlatSamples::F32(data.iter().map(|p| p[c]).collect());
            list.push(AnyChannel::new(format!("{prefix}.{ch}").as_str(), samples));
        }
    }
    let count = FlatSamples::F32(aovs.lightcount.iter().map(|&n| n as f32).collect());
    list.push(AnyChannel::new("lightcount.Y", count));
    let luminance = FlatSamples::F32(img.luminance());
    list.push(AnyChannel::new("luminance.Y", luminance));
}

/// How an EXR channel stores its samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum SampleType {
    /// 16-bit float (OpenEXR HALF).
    F16,
    /// 32-bit float (OpenEXR FLOAT).
    F32,
    /// 32-bit unsigned integer (OpenEXR UINT).
    U32,
}

/// An EXR read back: its size, every channel of its first part as f32, the
/// sample type of each, and its text and number attributes.
#[derive(Debug, Clone)]
pub struct ExrImage {
    /// Width of the data window, in pixels.
    pub width: u32,
    /// Height of the data window, in pixels.
    pub height: u32,
    /// Every channel by its full name (`R`, `diffuse.G`, `lightcount.Y`),
    /// row-major from the top-left pixel, converted to f32.
    pub channels: BTreeMap<String, Vec<f32>>,
    /// How the file stores each channel.
    pub sample_types: BTreeMap<String, SampleType>,
    /// Text and number attributes of the header, as text
    /// (`vkshadeDevice`, `vkshadeMaxExponent`, ...).
    pub attributes: BTreeMap<String, String>,
}

impl ExrImage {
    /// Reads the first part of any flat EXR file, refusing before any
    /// pixel is read a header that claims more than `limits` allow.
    pub fn read(path: &Path, limits: &ExrLimits) -> Result<ExrImage> {
        read_exr(path, limits)
    }

    /// RGBA pixels from `R,G,B` and `A` (1 where the file has no alpha),
    /// or `None` if a colour channel is missing.
    pub fn rgba(&self) -> Option<Vec<[f32; 4]>> {
        let (r, g, b) = (
            self.channels.get("R")?,
            self.channels.get("G")?,
            self.channels.get("B")?,
        );
        let a = self.channels.get("A");
        Some(
            (0..r.len())
                .map(|i| [r[i], g[i], b[i], a.map_or(1.0, |a| a[i])])
                .collect(),
        )
    }

    /// The band channels (`S0.<λ>nm`, docs/spectral.md), by increasing
    /// wavelength, or `None` if the file has none.
    pub fn spectrum(&self) -> Option<SpectralImage> {
        let mut bands: Vec<(f64, &Vec<f32>)> = self
            .channels
            .iter()
            .filter_map(|(name, v)| Some((crate::spectral::channel_wavelength(name)?, v)))
            .collect();
        if bands.is_empty() {
            return None;
        }
        bands.sort_by(|a, b| a.0.total_cmp(&b.0));
        let pixels = self.width as usize * self.height as usize;
        let n = bands.len();
        let mut values = vec![0.0; pixels * n];
        for (b, (_, v)) in bands.iter().enumerate() {
            for (i, x) in v.iter().enumerate().take(pixels) {
                values[i * n + b] = *x;
            }
        }
        Some(SpectralImage {
            wavelengths_nm: bands.iter().map(|b| b.0).collect(),
            values,
        })
    }

    /// The header's `n_max`, if vkshade wrote it.
    pub fn max_exponent(&self) -> Option<f64> {
        self.attributes.get(ATTR_MAX_EXPONENT)?.parse().ok()
    }
}

/// Reads the first part of any flat EXR file.
fn read_exr(path: &Path, limits: &ExrLimits) -> Result<ExrImage> {
    ExrSource::File(path.to_path_buf()).headers(limits)?;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|e| read_error(path, e))?;
    let layer = image.layer_data;
    let mut channels = BTreeMap::new();
    let mut sample_types = BTreeMap::new();
    for c in &layer.channel_data.list {
        let name = exrfile::to_string(&c.name);
        let ty = match &c.sample_data {
            FlatSamples::F16(_) => SampleType::F16,
            FlatSamples::F32(_) => SampleType::F32,
            FlatSamples::U32(_) => SampleType::U32,
        };
        sample_types.insert(name.clone(), ty);
        channels.insert(name, c.sample_data.values_as_f32().collect());
    }
    let mut attributes = BTreeMap::new();
    for (k, v) in &layer.attributes.other {
        let value = match v {
            AttributeValue::Text(t) => exrfile::to_string(t),
            AttributeValue::F64(x) => x.to_string(),
            AttributeValue::F32(x) => x.to_string(),
            AttributeValue::I32(x) => x.to_string(),
            _ => continue,
        };
        attributes.insert(exrfile::to_string(k), value);
    }
    Ok(ExrImage {
        width: layer.size.0 as u32,
        height: layer.size.1 as u32,
        channels,
        sample_types,
        attributes,
    })
}
