//! G-buffer EXR files: the canonical channels (`P.*`, `N.*`, `materialID`)
//! and Blender's view-layer passes (`<layer>.Position.*`, `<layer>.Normal.*`,
//! `<layer>.IndexMA.X`), in FLOAT or HALF, scanline or tiled, with a data
//! window that may be smaller than the display window.

use std::path::Path;

use ::exr::prelude::*;
use smallvec::smallvec;

use super::GBuffer;
use crate::error::{Error, Result};
use crate::output::write_atomic;

/// The largest G-buffer accepted, in pixels (16384 × 16384).
pub const MAX_PIXELS: u64 = 16384 * 16384;

fn exr_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Exr {
        path: path.to_path_buf(),
        message: format!("not a readable OpenEXR file: {e}"),
    }
}

/// The channel names one quantity may have, for one layer prefix.
struct Names {
    position: [String; 3],
    normal: [String; 3],
    material: String,
}

impl Names {
    fn canonical() -> Names {
        Names {
            position: ["P.X".into(), "P.Y".into(), "P.Z".into()],
            normal: ["N.X".into(), "N.Y".into(), "N.Z".into()],
            material: "materialID".into(),
        }
    }

    fn blender(layer: &str) -> Names {
        let c = |pass: &str, axis: &str| format!("{layer}.{pass}.{axis}");
        Names {
            position: [c("Position", "X"), c("Position", "Y"), c("Position", "Z")],
            normal: [c("Normal", "X"), c("Normal", "Y"), c("Normal", "Z")],
            material: c("IndexMA", "X"),
        }
    }

    fn all(&self) -> impl Iterator<Item = &String> {
        self.position
            .iter()
            .chain(&self.normal)
            .chain(std::iter::once(&self.material))
    }
}

/// Reads a G-buffer; `layer` picks a Blender view layer by name.
pub fn read_exr(path: &Path, layer: Option<&str>) -> Result<GBuffer> {
    let meta = ::exr::meta::MetaData::read_from_file(path, false).map_err(|e| match e {
        ::exr::error::Error::Io(io) => Error::io(path, io),
        other => exr_err(path, other),
    })?;
    for header in &meta.headers {
        let size = header.shared_attributes.display_window.size;
        if size.0 as u64 * size.1 as u64 > MAX_PIXELS {
            return Err(Error::input(
                path.display().to_string(),
                "header",
                format!(
                    "the display window is {}x{}, more than the {MAX_PIXELS} pixels allowed",
                    size.0, size.1
                ),
            ));
        }
    }

    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_file(path)
        .map_err(|e| exr_err(path, e))?;
    let label = path.display().to_string();
    let display = image.attributes.display_window;

    // The first part that has every channel: canonical names first, then
    // Blender's, for the layer asked for or the first one found.
    let mut have = Vec::new();
    for part in &image.layer_data {
        let names: Vec<String> = part
            .channel_data
            .list
            .iter()
            .map(|c| c.name.to_string())
            .collect();
        let mut candidates = vec![Names::canonical()];
        let mut layers: Vec<&str> = names
            .iter()
            .filter_map(|n| n.strip_suffix(".Position.X"))
            .collect();
        layers.dedup();
        match layer {
            Some(want) => candidates.push(Names::blender(want)),
            None => candidates.extend(layers.iter().map(|l| Names::blender(l))),
        }
        for cand in candidates {
            if cand.all().all(|n| names.contains(n)) {
                if layer.is_none() && layers.len() > 1 && cand.material != "materialID" {
                    eprintln!(
                        "note: {label} has view layers {}; using {:?} (pick one with \"layer\")",
                        layers.join(", "),
                        cand.material.trim_end_matches(".IndexMA.X")
                    );
                }
                return assemble(&label, part, display, &cand);
            }
        }
        have.extend(names);
    }
    let wanted = match layer {
        Some(l) => format!("P.X/Y/Z, N.X/Y/Z and materialID, or {l}.Position/Normal/IndexMA"),
        None => "P.X/Y/Z, N.X/Y/Z and materialID, or <layer>.Position/Normal/IndexMA".to_string(),
    };
    Err(Error::input(
        label,
        "channels",
        format!(
            "missing G-buffer channels (wanted {wanted}); the file has: {}",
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
    let find = |name: &str| {
        part.channel_data
            .list
            .iter()
            .find(|c| c.name.to_string() == name)
            .map(|c| &c.sample_data)
            .expect("channel presence was checked")
    };
    let floats = |name: &str| -> Result<Vec<f32>> {
        match find(name) {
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
    let m: Vec<u32> = match find(&names.material) {
        FlatSamples::U32(v) => v.clone(),
        other => {
            let values: Vec<f32> = other.values_as_f32().collect();
            let mut ids = Vec::with_capacity(values.len());
            for (i, v) in values.into_iter().enumerate() {
                if !(v >= 0.0 && v.fract() == 0.0 && v < u32::MAX as f32) {
                    return Err(Error::input(
                        label,
                        format!("pixel ({}, {}) channel {}", i % dw, i / dw, names.material),
                        format!("a material index must be a whole number ≥ 0, got {v}"),
                    ));
                }
                ids.push(v as u32);
            }
            ids
        }
    };

    // Place the data window inside the display window; the rest is empty.
    let (w, h) = (display.size.0, display.size.1);
    let mut g = GBuffer::empty(w as u32, h as u32);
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
        }
    }
    Ok(g)
}

/// Writes the canonical channels: `P.*` and `N.*` as FLOAT, `materialID` as
/// UINT, ZIP-compressed.
pub fn write_exr(g: &GBuffer, path: &Path) -> Result<()> {
    let axis = |v: &[[f32; 3]], a: usize| FlatSamples::F32(v.iter().map(|p| p[a]).collect());
    let channels = AnyChannels::sort(smallvec![
        AnyChannel::new("P.X", axis(&g.position, 0)),
        AnyChannel::new("P.Y", axis(&g.position, 1)),
        AnyChannel::new("P.Z", axis(&g.position, 2)),
        AnyChannel::new("N.X", axis(&g.normal, 0)),
        AnyChannel::new("N.Y", axis(&g.normal, 1)),
        AnyChannel::new("N.Z", axis(&g.normal, 2)),
        AnyChannel::new("materialID", FlatSamples::U32(g.material.clone())),
    ]);
    let layer = Layer::new(
        (g.width as usize, g.height as usize),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        channels,
    );
    let image = Image::from_layer(layer);
    write_atomic(path, |w| {
        image.write().to_buffered(w).map_err(|e| Error::Exr {
            path: path.to_path_buf(),
            message: format!("could not write: {e}"),
        })
    })
}
