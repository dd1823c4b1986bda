//! Reading G-buffer EXR files: the one decoder ([`ExrBands`]), for a
//! whole frame and band by band alike. The headers are read once, and
//! each band of rows is decoded from the chunks that cover it
//! (`exr::block`'s chunk reader: the scanline blocks or the tiles of the
//! full-resolution level whose rows meet the band), straight into the
//! band's arrays. Host memory is the band's G-buffer and the few chunks
//! being decompressed, whatever the frame's size; a whole frame
//! ([`GBuffer::read_exr`](super::GBuffer::read_exr)) is the band of all
//! its rows.

use std::path::Path;
use std::sync::Arc;

use ::exr::block::UncompressedBlock;
use ::exr::block::reader::ChunksReader;
use ::exr::math::Vec2;
use ::exr::meta::BlockDescription;
use ::exr::meta::attribute::SampleType;
use ::exr::prelude::f16;
use glam::DVec3;

use super::exr::{ExrLayers, choose_part, layers_of};
use super::stream::{BandPixels, GBufferBands, PassProgress, WHOLE_FRAME_BYTES};
use super::{GBuffer, join_bounds};
use crate::error::{Error, Result};
use crate::exr as exrfile;
use crate::exr::{ExrLimits, ExrSource, read_error};
use crate::scene::{ColorUse, GBufferSource, Scene};

/// Pixels a band of the first pass (the covered pixels' bounds) holds at
/// most, before rounding up to whole chunks.
const FIRST_PASS_PIXELS: u64 = 1 << 21;

/// Where one channel of the chosen part goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Target {
    Skip,
    Position(usize),
    Normal(usize),
    Material,
    Albedo(usize),
    Gloss(usize),
}

/// A G-buffer EXR file, read band by band or whole. Made by
/// [`ExrBands::open`] (or [`ExrBands::from_bytes`]), which reads its
/// headers only.
#[derive(Debug)]
pub struct ExrBands {
    source: ExrSource,
    label: String,
    /// The G-buffers the file holds, and the view layer read.
    layers: ExrLayers,
    layer: Option<String>,
    /// The part read.
    part: usize,
    /// The display window's size: the frame's.
    width: u32,
    height: u32,
    /// The data window's top-left corner in the display window.
    origin: (i64, i64),
    /// The data window's absolute position (pixels are named by it in
    /// messages) and size.
    layer_position: (i64, i64),
    data_size: (usize, usize),
    /// Per channel of the part, in the file's order: where it goes, and
    /// how it is stored.
    targets: Vec<(Target, SampleType)>,
    material_name: String,
    albedo: bool,
    gloss: bool,
    /// Rows of one chunk: lines per scanline block, or the tile height.
    block_rows: u32,
    /// A small frame, read whole by the first pass.
    whole: Option<GBuffer>,
    /// Wall time spent reading, in seconds.
    read_seconds: f64,
}

impl ExrBands {
    /// Opens a G-buffer EXR file: its headers are read and checked
    /// against `limits` (size), and its channels and their sample types
    /// against what a G-buffer needs; no pixel is read. `layer` picks a
    /// Blender view layer by name, and then only that layer will do;
    /// without it, the canonical channels are preferred, then the first
    /// view layer found ([`ExrLayers::default_layer`]).
    pub fn open(path: &Path, layer: Option<&str>, limits: &ExrLimits) -> Result<ExrBands> {
        ExrBands::new(ExrSource::File(path.to_path_buf()), layer, limits)
    }

    /// The EXR file `scene`'s G-buffer is (its colours left out where the
    /// scene ignores them), opened within `limits`; `None` where it is a
    /// procedural preset.
    pub fn for_scene(scene: &Scene, limits: &ExrLimits) -> Result<Option<ExrBands>> {
        let GBufferSource::Exr {
            path,
            layer,
            colors,
        } = &scene.gbuffer
        else {
            return Ok(None);
        };
        let mut bands = ExrBands::open(path, layer.as_deref(), limits)?;
        if *colors == ColorUse::Ignore {
            bands.ignore_colors();
        }
        Ok(Some(bands))
    }

    /// [`ExrBands::open`] for a file held in memory; `label` names it in
    /// messages. The same checks run in the same order (the fuzz targets
    /// read through this).
    pub fn from_bytes(
        bytes: Vec<u8>,
        label: &str,
        layer: Option<&str>,
        limits: &ExrLimits,
    ) -> Result<ExrBands> {
        let source = ExrSource::Bytes {
            label: label.into(),
            bytes: Arc::from(bytes),
        };
        ExrBands::new(source, layer, limits)
    }

    fn new(source: ExrSource, layer: Option<&str>, limits: &ExrLimits) -> Result<ExrBands> {
        let meta = source.headers(limits)?;
        let label = source.path().display().to_string();
        let parts: Vec<Vec<String>> = meta
            .headers
            .iter()
            .map(|h| {
                h.channels
                    .list
                    .iter()
                    .map(|c| exrfile::to_string(&c.name))
                    .collect()
            })
            .collect();
        let (part, names) = choose_part(&label, &parts, layer)?;
        let header = &meta.headers[part];
        if header.deep {
            return Err(Error::input(
                &label,
                format!("part {part}"),
                "deep data is not a G-buffer",
            ));
        }
        let channel_names = &parts[part];
        let find = |name: &str| channel_names.iter().position(|n| n == name);
        let mut targets: Vec<(Target, SampleType)> = header
            .channels
            .list
            .iter()
            .map(|c| (Target::Skip, c.sample_type))
            .collect();
        let material = find(&names.material)
            .ok_or_else(|| Error::Internal(format!("{label}: channel vanished")))?;
        targets[material].0 = Target::Material;
        let mut float_set = |set: &[String; 3], make: fn(usize) -> Target| -> Result<()> {
            for (axis, name) in set.iter().enumerate() {
                let i = find(name)
                    .ok_or_else(|| Error::Internal(format!("{label}: channel {name} vanished")))?;
                if targets[i].1 == SampleType::U32 {
                    return Err(Error::input(
                        &label,
                        format!("channel {name}"),
                        "expected FLOAT or HALF samples, got UINT",
                    ));
                }
                targets[i].0 = make(axis);
            }
            Ok(())
        };
        float_set(&names.position, Target::Position)?;
        float_set(&names.normal, Target::Normal)?;
        // The optional colours: all three channels of a set, or none.
        let mut optional = |set: &[String; 3], what: &str, make: fn(usize) -> Target| {
            let missing: Vec<&str> = set
                .iter()
                .filter(|n| find(n).is_none())
                .map(String::as_str)
                .collect();
            match missing.len() {
                3 => Ok(false),
                0 => float_set(set, make).map(|()| true),
                _ => Err(Error::input(
                    &label,
                    "channels",
                    format!(
                        "the {what} has {} of its three channels; missing: {}",
                        3 - missing.len(),
                        missing.join(", ")
                    ),
                )),
            }
        };
        let albedo = optional(&names.albedo, "diffuse colour (albedo)", Target::Albedo)?;
        let gloss = optional(&names.gloss, "specular colour (gloss)", Target::Gloss)?;
        // (The chunk's lines are laid out for whole-resolution channels.)
        for c in &header.channels.list {
            if c.sampling != Vec2(1, 1) {
                return Err(Error::input(
                    &label,
                    format!("channel {}", exrfile::to_string(&c.name)),
                    "sub-sampled channels are not supported in a G-buffer",
                ));
            }
        }
        let display = header.shared_attributes.display_window;
        let position = header.own_attributes.layer_position;
        let block_rows = match header.blocks {
            BlockDescription::ScanLines => header.compression.scan_lines_per_block(),
            BlockDescription::Tiles(t) => t.tile_size.1,
        } as u32;
        let layers = layers_of(&parts);
        Ok(ExrBands {
            source,
            label,
            layers,
            layer: names.layer.clone(),
            part,
            width: display.size.0 as u32,
            height: display.size.1 as u32,
            origin: (
                position.0 as i64 - display.position.0 as i64,
                position.1 as i64 - display.position.1 as i64,
            ),
            layer_position: (position.0 as i64, position.1 as i64),
            data_size: (header.layer_size.0, header.layer_size.1),
            targets,
            material_name: names.material.clone(),
            albedo,
            gloss,
            block_rows: block_rows.max(1),
            whole: None,
            read_seconds: 0.0,
        })
    }

    /// Reads no per-pixel colours (a scene's `"colors": "ignore"`).
    pub fn ignore_colors(&mut self) {
        (self.albedo, self.gloss) = (false, false);
        for (target, _) in &mut self.targets {
            if matches!(target, Target::Albedo(_) | Target::Gloss(_)) {
                *target = Target::Skip;
            }
        }
    }

    /// The frame's size (the display window's).
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// The G-buffers the file holds (its canonical channels, its Blender
    /// view layers), as its headers list them.
    pub fn layers(&self) -> &ExrLayers {
        &self.layers
    }

    /// The Blender view layer read, or `None` for the canonical channels.
    pub fn view_layer(&self) -> Option<&str> {
        self.layer.as_deref()
    }

    /// Every row: the whole frame's G-buffer (its values not checked).
    pub fn read_all(&self) -> Result<GBuffer> {
        self.read_rows(0, self.height)
    }

    /// Bytes the frame's G-buffer takes in memory.
    pub fn frame_bytes(&self) -> u64 {
        let per_pixel = 28 + 12 * (self.albedo as u64 + self.gloss as u64);
        self.width as u64 * self.height as u64 * per_pixel
    }

    /// Rows `y0..y0 + rows` of the frame, read from the chunks that cover
    /// them (rows outside the data window are empty). Its values are not
    /// checked here.
    pub fn read_rows(&self, y0: u32, rows: u32) -> Result<GBuffer> {
        let n = self.width as usize * rows as usize;
        let mut g = GBuffer::blank(self.width, rows);
        g.albedo = self.albedo.then(|| vec![[0.0; 3]; n]);
        g.gloss = self.gloss.then(|| vec![[0.0; 3]; n]);
        self.read_into(y0, rows, &mut g, false)?;
        Ok(g)
    }

    /// Reads rows `y0..y0 + rows` into `g`, which is `width × rows` and
    /// empty where the file has no pixel; with `geometry`, only the
    /// positions and normals.
    fn read_into(&self, y0: u32, rows: u32, g: &mut GBuffer, geometry: bool) -> Result<()> {
        let w = self.width as usize;
        // The band's rows in the data window.
        let lo = (y0 as i64 - self.origin.1).max(0);
        let hi = (y0 as i64 + rows as i64 - self.origin.1).min(self.data_size.1 as i64);
        if lo >= hi || w == 0 {
            return Ok(());
        }
        let path = self.source.path();
        let reader =
            ::exr::block::read(self.source.reader()?, false).map_err(|e| read_error(path, e))?;
        let part = self.part;
        let chunks = reader
            .filter_chunks(false, |_, _, block| {
                let top = block.pixel_position.1 as i64;
                let bottom = top + block.pixel_size.1 as i64;
                block.layer == part && block.level == Vec2(0, 0) && top < hi && bottom > lo
            })
            .map_err(|e| read_error(path, e))?;
        let mut failed = None;
        let mut scratch = Vec::new();
        let placed = chunks.decompress_parallel(false, |_, block| {
            match self.place(&block, (y0, rows), g, geometry, &mut scratch) {
                Ok(()) => Ok(()),
                Err(e) => {
                    failed = Some(e);
                    Err(::exr::error::Error::Aborted)
                }
            }
        });
        if let Some(e) = failed {
            return Err(e);
        }
        placed.map_err(|e| read_error(path, e))
    }

    /// Copies the lines of `block` that fall in the band into `g` (with
    /// `geometry`, only the positions and normals).
    fn place(
        &self,
        block: &UncompressedBlock,
        (y0, rows): (u32, u32),
        g: &mut GBuffer,
        geometry: bool,
        scratch: &mut Vec<f32>,
    ) -> Result<()> {
        let (bx, bw) = (block.index.pixel_position.0, block.index.pixel_size.0);
        let (by, bh) = (block.index.pixel_position.1, block.index.pixel_size.1);
        // The block's samples that fall in the display window's columns.
        let gx0 = self.origin.0 + bx as i64;
        let k0 = (-gx0).clamp(0, bw as i64) as usize;
        let k1 = (self.width as i64 - gx0).clamp(0, bw as i64) as usize;
        // A line of every channel for each row, in the file's channel order.
        let mut byte = 0usize;
        for y in by..by + bh {
            let gy = self.origin.1 + y as i64 - y0 as i64;
            let in_band = (0..rows as i64).contains(&gy);
            for &(target, ty) in &self.targets {
                let size = bw * ty.bytes_per_sample();
                let line = block
                    .data
                    .get(byte..byte + size)
                    .ok_or_else(|| Error::Exr {
                        path: self.source.path().to_path_buf(),
                        message: format!(
                            "pixel data: a block of {} bytes is too short for its lines",
                            block.data.len()
                        ),
                    })?;
                byte += size;
                let wanted = match target {
                    Target::Skip => false,
                    Target::Position(_) | Target::Normal(_) => true,
                    _ => !geometry,
                };
                if !in_band || !wanted || k0 >= k1 {
                    continue;
                }
                let start = gy as usize * self.width as usize + (gx0 + k0 as i64) as usize;
                let dst = start..start + (k1 - k0);
                if target == Target::Material {
                    let out = &mut g.material[dst];
                    if ty == SampleType::U32 {
                        let samples = line[4 * k0..4 * k1].chunks_exact(4);
                        for (m, b) in out.iter_mut().zip(samples) {
                            *m = u32::from_ne_bytes([b[0], b[1], b[2], b[3]]);
                        }
                    } else {
                        floats(line, ty, k0..k1, scratch);
                        for (k, (m, &v)) in out.iter_mut().zip(scratch.iter()).enumerate() {
                            *m = self.material_id(v, bx + k0 + k, y)?;
                        }
                    }
                    continue;
                }
                floats(line, ty, k0..k1, scratch);
                let (out, axis) = match target {
                    Target::Position(a) => (&mut g.position[dst], a),
                    Target::Normal(a) => (&mut g.normal[dst], a),
                    Target::Albedo(a) => match g.albedo.as_mut() {
                        Some(c) => (&mut c[dst], a),
                        None => continue,
                    },
                    Target::Gloss(a) => match g.gloss.as_mut() {
                        Some(c) => (&mut c[dst], a),
                        None => continue,
                    },
                    Target::Skip | Target::Material => continue,
                };
                for (p, &v) in out.iter_mut().zip(scratch.iter()) {
                    p[axis] = v;
                }
            }
        }
        Ok(())
    }

    /// A float material index as a whole number, or the error that names
    /// its pixel.
    fn material_id(&self, v: f32, x: usize, y: usize) -> Result<u32> {
        if v >= 0.0 && v.fract() == 0.0 && v < u32::MAX as f32 {
            return Ok(v as u32);
        }
        let (x, y) = (
            self.layer_position.0 + x as i64,
            self.layer_position.1 + y as i64,
        );
        Err(Error::input(
            &self.label,
            format!("pixel ({x}, {y}) channel {}", self.material_name),
            format!("a material index must be a whole number ≥ 0, got {v}"),
        ))
    }

    /// Rows a band of the first pass has: about [`FIRST_PASS_PIXELS`],
    /// in whole chunks.
    fn first_pass_rows(&self) -> u32 {
        let rows = (FIRST_PASS_PIXELS / self.width.max(1) as u64).max(1) as u32;
        rows.div_ceil(self.block_rows) * self.block_rows
    }
}

/// Samples `range` of a line of `ty` samples into `out`, as f32 (HALF
/// widened as `f16::to_f32` does; UINT converted).
fn floats(line: &[u8], ty: SampleType, range: std::ops::Range<usize>, out: &mut Vec<f32>) {
    out.clear();
    match ty {
        SampleType::F16 => out.extend(
            line[2 * range.start..2 * range.end]
                .chunks_exact(2)
                .map(|b| f16::from_bits(u16::from_ne_bytes([b[0], b[1]])).to_f32()),
        ),
        SampleType::F32 => out.extend(
            line[4 * range.start..4 * range.end]
                .chunks_exact(4)
                .map(|b| f32::from_ne_bytes([b[0], b[1], b[2], b[3]])),
        ),
        SampleType::U32 => out.extend(
            line[4 * range.start..4 * range.end]
                .chunks_exact(4)
                .map(|b| u32::from_ne_bytes([b[0], b[1], b[2], b[3]]) as f32),
        ),
    }
}

impl GBufferBands for ExrBands {
    fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    fn label(&self) -> &str {
        &self.label
    }

    fn has_first_pass(&self) -> bool {
        true
    }

    fn colors(&self) -> (bool, bool) {
        (self.albedo, self.gloss)
    }

    fn read_time(&self) -> std::time::Duration {
        std::time::Duration::from_secs_f64(self.read_seconds)
    }

    fn covered_bounds(&mut self, progress: &mut PassProgress) -> Result<Option<(DVec3, DVec3)>> {
        let started = std::time::Instant::now();
        if self.frame_bytes() <= WHOLE_FRAME_BYTES {
            let g = self.read_rows(0, self.height)?;
            let bounds = g.covered_bounds();
            self.whole = Some(g);
            self.read_seconds += started.elapsed().as_secs_f64();
            progress(1.0)?;
            return Ok(bounds);
        }
        let step = self.first_pass_rows().min(self.height);
        let mut bounds = None;
        let mut y = 0;
        // One band's positions and normals, reused.
        let mut g = GBuffer::blank(self.width, step);
        while y < self.height {
            let rows = step.min(self.height - y);
            let n = self.width as usize * rows as usize;
            g.height = rows;
            for v in [&mut g.position, &mut g.normal] {
                v.truncate(n);
                v.fill([0.0; 3]);
            }
            g.material.truncate(n);
            self.read_into(y, rows, &mut g, true)?;
            bounds = join_bounds(bounds, g.covered_bounds());
            y += rows;
            progress(y as f64 / self.height.max(1) as f64)?;
        }
        self.read_seconds += started.elapsed().as_secs_f64();
        Ok(bounds)
    }

    fn band(&mut self, y0: u32, rows: u32) -> Result<BandPixels<'_>> {
        if let Some(g) = &self.whole {
            return Ok(BandPixels::Frame(g));
        }
        let started = std::time::Instant::now();
        let g = self.read_rows(y0, rows)?;
        self.read_seconds += started.elapsed().as_secs_f64();
        Ok(BandPixels::Rows(g))
    }
}
