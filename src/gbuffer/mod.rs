//! G-buffers: per-pixel world position, normal and material ID.
//!
//! A G-buffer comes from an EXR file (`exr.rs`: vkshade's canonical channels
//! or Blender's view-layer passes; read by `exr_read.rs`, written by
//! `exr_write.rs`) or from a built-in analytic scene ray-cast on the host
//! (`procedural.rs`), whole or band by band (`stream.rs`), each made one
//! way: a whole frame is the band of all its rows. Either way it is
//! checked here before any shading: finite values, and a material for
//! every covered pixel.

mod exr;
mod exr_read;
mod exr_write;
mod procedural;
mod stream;

use std::path::Path;

use glam::DVec3;

pub use exr::{BLENDER_DEFAULT_LAYER, ExrLayers};
pub use exr_read::ExrBands;
pub use exr_write::{GBufferBandWriter, GBufferLayout, GBufferOutput, write_exr_with};
pub(crate) use procedural::render_rows as render_procedural_rows;
pub(crate) use stream::take_band;
pub use stream::{BandPixels, GBufferBands, PassProgress, ProceduralBands};

use crate::error::{Error, Result};
use crate::exr::ExrLimits;
use crate::scene::{GBufferSource, Scene};

/// The box around two boxes, either of which may be missing.
pub(crate) fn join_bounds(
    a: Option<(DVec3, DVec3)>,
    b: Option<(DVec3, DVec3)>,
) -> Option<(DVec3, DVec3)> {
    match (a, b) {
        (Some((l0, h0)), Some((l1, h1))) => Some((l0.min(l1), h0.max(h1))),
        (a, b) => a.or(b),
    }
}

/// A frame (or a G-buffer) of `width × height` has a pixel: one with none
/// is an error where it is made or handed over, before any renderer
/// divides by its size.
pub(crate) fn check_size(label: &str, width: u32, height: u32) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(Error::input(
            label,
            "size",
            format!("{width}x{height} has no pixels; a G-buffer needs at least one"),
        ));
    }
    Ok(())
}

pub use crate::interface::EMPTY_NORMAL_LENGTH;

/// A G-buffer: per pixel, the world-space position, normal and material ID
/// of the surface seen there. Build one with [`GBuffer::for_scene`],
/// [`GBuffer::read_exr`] or [`GBuffer::from_arrays`].
#[derive(Debug, Clone, PartialEq)]
pub struct GBuffer {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// World-space positions, row-major from the top-left pixel.
    pub position: Vec<[f32; 3]>,
    /// World-space normals, not necessarily unit length; (near) zero marks
    /// an empty pixel.
    pub normal: Vec<[f32; 3]>,
    /// Indices into the scene's materials (ignored on empty pixels).
    pub material: Vec<u32>,
    /// Per-pixel diffuse colours, linear RGB, where the G-buffer has them
    /// (`albedo.*`, Blender's `DiffCol`): they replace the material's
    /// `diffuse` at that pixel (`docs/model.md`).
    pub albedo: Option<Vec<[f32; 3]>>,
    /// Per-pixel specular colours (`gloss.*`, Blender's `GlossCol`): they
    /// replace the material's `specular`.
    pub gloss: Option<Vec<[f32; 3]>>,
}

impl GBuffer {
    /// An all-empty G-buffer of `width × height` pixels (at least one).
    pub fn empty(width: u32, height: u32) -> Result<GBuffer> {
        check_size("the G-buffer", width, height)?;
        Ok(GBuffer::blank(width, height))
    }

    /// An all-empty G-buffer, of any size (a band's template may have no
    /// rows).
    pub(crate) fn blank(width: u32, height: u32) -> GBuffer {
        let n = width as usize * height as usize;
        GBuffer {
            width,
            height,
            position: vec![[0.0; 3]; n],
            normal: vec![[0.0; 3]; n],
            material: vec![0; n],
            albedo: None,
            gloss: None,
        }
    }

    /// A G-buffer from arrays a program already has, row-major from the
    /// top-left pixel; their lengths must be `width × height`. (Its values
    /// are checked when it is rendered, or by [`GBuffer::check`].)
    pub fn from_arrays(
        width: u32,
        height: u32,
        position: Vec<[f32; 3]>,
        normal: Vec<[f32; 3]>,
        material: Vec<u32>,
    ) -> Result<GBuffer> {
        check_size("the G-buffer", width, height)?;
        let n = width as usize * height as usize;
        for (name, len) in [
            ("position", position.len()),
            ("normal", normal.len()),
            ("material", material.len()),
        ] {
            if len != n {
                return Err(Error::input(
                    "the G-buffer",
                    name,
                    format!("{len} values, where {width}x{height} needs {n}"),
                ));
            }
        }
        Ok(GBuffer {
            width,
            height,
            position,
            normal,
            material,
            albedo: None,
            gloss: None,
        })
    }

    /// The same G-buffer with per-pixel diffuse (`albedo`) and specular
    /// (`gloss`) colours, either or both; each must have a value per pixel.
    pub fn with_colors(
        mut self,
        albedo: Option<Vec<[f32; 3]>>,
        gloss: Option<Vec<[f32; 3]>>,
    ) -> Result<GBuffer> {
        let n = self.pixel_count();
        for (name, len) in [
            ("albedo", albedo.as_ref().map(Vec::len)),
            ("gloss", gloss.as_ref().map(Vec::len)),
        ] {
            if let Some(len) = len.filter(|&len| len != n) {
                return Err(Error::input(
                    "the G-buffer",
                    name,
                    format!(
                        "{len} values, where {}x{} needs {n}",
                        self.width, self.height
                    ),
                ));
            }
        }
        self.albedo = albedo;
        self.gloss = gloss;
        Ok(self)
    }

    /// `width × height`.
    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// The box around every covered pixel's position (the light grid's
    /// bounds), or `None` where no pixel is covered.
    pub(crate) fn covered_bounds(&self) -> Option<(DVec3, DVec3)> {
        use rayon::prelude::*;
        (0..self.pixel_count())
            .into_par_iter()
            .with_min_len(1 << 14)
            .filter(|&i| !self.is_empty_pixel(i))
            .map(|i| {
                let p = DVec3::from(self.position[i].map(f64::from));
                Some((p, p))
            })
            .reduce(|| None, join_bounds)
    }

    /// A copy of rows `y0..y0 + rows`: an error where they are not all
    /// in the G-buffer (or its arrays are shorter than its size says).
    pub fn rows(&self, y0: u32, rows: u32) -> Result<GBuffer> {
        let width = self.width as usize;
        let (start, end) = (y0 as usize * width, (y0 as usize + rows as usize) * width);
        let held = [&self.position, &self.normal]
            .iter()
            .map(|c| c.len())
            .chain([self.material.len()])
            .chain(
                [&self.albedo, &self.gloss]
                    .iter()
                    .filter_map(|c| c.as_ref().map(Vec::len)),
            )
            .min()
            .unwrap_or(0);
        if y0 as u64 + rows as u64 > self.height as u64 || end > held {
            return Err(Error::input(
                "the G-buffer",
                format!("rows {y0}..{}", y0 as u64 + rows as u64),
                format!(
                    "outside the G-buffer's {}x{} ({held} pixels held)",
                    self.width, self.height
                ),
            ));
        }
        let r = start..end;
        Ok(GBuffer {
            width: self.width,
            height: rows,
            position: self.position[r.clone()].to_vec(),
            normal: self.normal[r.clone()].to_vec(),
            material: self.material[r.clone()].to_vec(),
            albedo: self.albedo.as_ref().map(|c| c[r.clone()].to_vec()),
            gloss: self.gloss.as_ref().map(|c| c[r.clone()].to_vec()),
        })
    }

    /// Whether pixel `i` holds no geometry.
    pub fn is_empty_pixel(&self, i: usize) -> bool {
        let [x, y, z] = self.normal[i];
        (x * x + y * y + z * z).sqrt() < EMPTY_NORMAL_LENGTH
    }

    /// The G-buffer a scene names, loaded and checked against its materials
    /// (without its colours where the scene says `"colors": "ignore"`): an
    /// EXR file read whole (within the default [`ExrLimits`]), or a
    /// procedural preset ray-cast.
    pub fn for_scene(scene: &Scene) -> Result<GBuffer> {
        GBuffer::for_scene_within(scene, &ExrLimits::default())
    }

    /// [`GBuffer::for_scene`], an EXR file read within `limits`.
    pub fn for_scene_within(scene: &Scene, limits: &ExrLimits) -> Result<GBuffer> {
        let (gbuffer, label) = match &scene.gbuffer {
            GBufferSource::Exr { path, .. } => {
                let bands = ExrBands::for_scene(scene, limits)?
                    .ok_or_else(|| Error::Internal("a file with no file".into()))?;
                (bands.read_all()?, path.display().to_string())
            }
            GBufferSource::Procedural(p) => {
                let bands = ProceduralBands::for_scene(scene)
                    .ok_or_else(|| Error::Internal("a preset with no preset".into()))?;
                (bands.rows(0, p.height), scene.label.clone())
            }
        };
        gbuffer.check(&label, scene.materials.len())?;
        Ok(gbuffer)
    }

    /// The G-buffer a scene names, to be read band by band: an EXR file
    /// opened (its headers read and checked against `limits`), or a
    /// procedural preset, ray-cast band by band. Each band's values are
    /// checked as the frame is shaded.
    pub fn bands_for_scene(
        scene: &Scene,
        limits: &ExrLimits,
    ) -> Result<Box<dyn GBufferBands + Send>> {
        if let Some(file) = ExrBands::for_scene(scene, limits)? {
            return Ok(Box::new(file));
        }
        let preset = ProceduralBands::for_scene(scene)
            .ok_or_else(|| Error::Internal("a G-buffer neither a file nor a preset".into()))?;
        Ok(Box::new(preset))
    }

    /// Checks sizes, finiteness, and that every covered pixel's material
    /// exists; the error names the first bad pixel.
    pub fn check(&self, label: &str, material_count: usize) -> Result<()> {
        self.check_rows(label, material_count, 0)
    }

    /// [`GBuffer::check`] for a band of a frame whose first row is row
    /// `y0` of the frame: the error names the pixel in the frame.
    pub fn check_rows(&self, label: &str, material_count: usize, y0: u32) -> Result<()> {
        check_size(label, self.width, self.height)?;
        let n = self.pixel_count();
        let colors_fit = [&self.albedo, &self.gloss]
            .iter()
            .all(|c| c.as_ref().is_none_or(|c| c.len() == n));
        if self.position.len() != n
            || self.normal.len() != n
            || self.material.len() != n
            || !colors_fit
        {
            return Err(Error::input(
                label,
                "G-buffer",
                format!(
                    "channel lengths do not match {}x{}",
                    self.width, self.height
                ),
            ));
        }
        let at = |i: usize| {
            format!(
                "pixel ({}, {})",
                i % self.width as usize,
                y0 as usize + i / self.width as usize
            )
        };
        let normal_bad = |i: usize| self.normal[i].iter().any(|v| !v.is_finite());
        let bad_color = |c: &Option<Vec<[f32; 3]>>, i: usize| {
            c.as_ref()
                .is_some_and(|c| c[i].iter().any(|v| !(v.is_finite() && *v >= 0.0)))
        };
        let covered_bad = |i: usize| {
            !self.is_empty_pixel(i)
                && (self.position[i].iter().any(|v| !v.is_finite())
                    || self.material[i] as usize >= material_count
                    || bad_color(&self.albedo, i)
                    || bad_color(&self.gloss, i))
        };
        // The first bad pixel, looked for in parallel.
        use rayon::prelude::*;
        let Some(i) = (0..n)
            .into_par_iter()
            .with_min_len(1 << 14)
            .find_first(|&i| normal_bad(i) || covered_bad(i))
        else {
            return Ok(());
        };
        Err(if normal_bad(i) {
            Error::input(
                label,
                at(i),
                format!("normal {:?} is not finite", self.normal[i]),
            )
        } else if self.position[i].iter().any(|v| !v.is_finite()) {
            Error::input(
                label,
                at(i),
                format!("position {:?} is not finite", self.position[i]),
            )
        } else if self.material[i] as usize >= material_count {
            Error::input(
                label,
                at(i),
                format!(
                    "material ID {} has no material (the scene has {material_count})",
                    self.material[i]
                ),
            )
        } else {
            let (what, c) = if bad_color(&self.albedo, i) {
                ("diffuse colour (albedo)", &self.albedo)
            } else {
                ("specular colour (gloss)", &self.gloss)
            };
            Error::input(
                label,
                at(i),
                format!(
                    "{what} {:?} must be finite and at least 0",
                    c.as_ref().unwrap()[i]
                ),
            )
        })
    }

    /// Reads a G-buffer EXR file whole (within the default
    /// [`ExrLimits`]): vkshade's canonical channels, or, with
    /// `blender_layer`, that view layer's passes as Blender writes them
    /// (`docs/scene-format.md`). Its values are checked when it is
    /// rendered, or by [`GBuffer::check`]. [`ExrBands`] reads the same
    /// file band by band, or whole within other limits.
    pub fn read_exr(path: &Path, blender_layer: Option<&str>) -> Result<GBuffer> {
        ExrBands::open(path, blender_layer, &ExrLimits::default())?.read_all()
    }

    /// The G-buffers an EXR file holds (its canonical channels, its Blender
    /// view layers), read from its headers alone: which one
    /// [`GBuffer::read_exr`] takes without a layer, and whether it had a
    /// choice to make.
    pub fn exr_layers(path: &Path) -> Result<ExrLayers> {
        exr::layers(path)
    }

    /// Writes the G-buffer as an EXR file, in the canonical channels or
    /// Blender's, in FLOAT or HALF. The file appears complete under `path`
    /// or not at all.
    pub fn write_exr(
        &self,
        path: &Path,
        options: &GBufferOutput,
    ) -> Result<crate::output::WrittenFile> {
        write_exr_with(self, path, options)
    }
}
