//! G-buffers: per-pixel world position, normal and material ID.
//!
//! A G-buffer comes from an EXR file (`exr.rs`: vkshade's canonical channels
//! or Blender's view-layer passes) or from a built-in analytic scene
//! ray-cast on the host (`procedural.rs`). Either way it is checked here
//! before any shading: finite values, and a material for every covered
//! pixel.

mod exr;
mod procedural;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::SystemTime;

pub use self::exr::{
    BLENDER_DEFAULT_LAYER, Layout, WriteOptions, read_exr, read_exr_bytes, write_exr,
    write_exr_with,
};
pub use procedural::{PRESETS, render as render_procedural};

use crate::error::{Error, Result};
use crate::scene::{Camera, GBufferSource, Procedural, Scene};

/// Normals shorter than this mark an empty pixel (SHADING.md).
pub const EMPTY_NORMAL_LENGTH: f32 = 1e-6;

#[derive(Debug, Clone, PartialEq)]
pub struct GBuffer {
    pub width: u32,
    pub height: u32,
    /// World-space positions, row-major from the top-left pixel.
    pub position: Vec<[f32; 3]>,
    /// World-space normals, not necessarily unit length; (near) zero marks
    /// an empty pixel.
    pub normal: Vec<[f32; 3]>,
    pub material: Vec<u32>,
}

impl GBuffer {
    /// An all-empty G-buffer.
    pub fn empty(width: u32, height: u32) -> GBuffer {
        let n = width as usize * height as usize;
        GBuffer {
            width,
            height,
            position: vec![[0.0; 3]; n],
            normal: vec![[0.0; 3]; n],
            material: vec![0; n],
        }
    }

    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// Whether pixel `i` holds no geometry.
    pub fn is_empty_pixel(&self, i: usize) -> bool {
        let [x, y, z] = self.normal[i];
        (x * x + y * y + z * z).sqrt() < EMPTY_NORMAL_LENGTH
    }

    /// The G-buffer a scene names, loaded and checked against its materials.
    pub fn for_scene(scene: &Scene) -> Result<GBuffer> {
        let (gbuffer, label) = match &scene.gbuffer {
            GBufferSource::Exr { path, layer } => (
                read_exr(path, layer.as_deref())?,
                path.display().to_string(),
            ),
            GBufferSource::Procedural(p) => (
                render_procedural(p, &scene.camera, scene.materials.len()),
                scene.label.clone(),
            ),
        };
        gbuffer.check(&label, scene.materials.len())?;
        Ok(gbuffer)
    }

    /// Checks sizes, finiteness, and that every covered pixel's material
    /// exists; the error names the first bad pixel.
    pub fn check(&self, label: &str, material_count: usize) -> Result<()> {
        let n = self.pixel_count();
        if self.position.len() != n || self.normal.len() != n || self.material.len() != n {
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
                i / self.width as usize
            )
        };
        for i in 0..n {
            if self.normal[i].iter().any(|v| !v.is_finite()) {
                return Err(Error::input(
                    label,
                    at(i),
                    format!("normal {:?} is not finite", self.normal[i]),
                ));
            }
            if self.is_empty_pixel(i) {
                continue;
            }
            if self.position[i].iter().any(|v| !v.is_finite()) {
                return Err(Error::input(
                    label,
                    at(i),
                    format!("position {:?} is not finite", self.position[i]),
                ));
            }
            if self.material[i] as usize >= material_count {
                return Err(Error::input(
                    label,
                    at(i),
                    format!(
                        "material ID {} has no material (the scene has {material_count})",
                        self.material[i]
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Writes the G-buffer in the canonical channels.
    pub fn save(&self, path: &Path) -> Result<()> {
        write_exr(self, path)
    }
}

/// What a scene's G-buffer is made from, as far as it decides the result:
/// equal keys give equal checked G-buffers.
#[derive(Debug, Clone, PartialEq)]
enum SourceKey {
    Exr {
        path: PathBuf,
        layer: Option<String>,
        /// The file as it is now: a rewritten file is read again.
        len: u64,
        modified: Option<SystemTime>,
        materials: usize,
    },
    Procedural {
        procedural: Procedural,
        camera: Camera,
        materials: usize,
    },
}

impl SourceKey {
    /// `None` when the file cannot be looked at (loading then reports why).
    fn of(scene: &Scene) -> Option<SourceKey> {
        let materials = scene.materials.len();
        Some(match &scene.gbuffer {
            GBufferSource::Exr { path, layer } => {
                let meta = std::fs::metadata(path).ok()?;
                SourceKey::Exr {
                    path: std::fs::canonicalize(path).unwrap_or_else(|_| path.clone()),
                    layer: layer.clone(),
                    len: meta.len(),
                    modified: meta.modified().ok(),
                    materials,
                }
            }
            GBufferSource::Procedural(p) => SourceKey::Procedural {
                procedural: p.clone(),
                camera: scene.camera,
                materials,
            },
        })
    }
}

/// Loads the G-buffers of a sequence of scenes, reusing the last one when
/// the next scene's comes from the same source (the same EXR file,
/// unchanged, and layer, or the same procedural preset and camera, with
/// the same number of materials to check against): a batch that relights
/// one G-buffer frame after frame reads or ray-casts it once. Only the
/// last G-buffer is kept, and it is let go before a different one is
/// loaded, so at most one extra is ever alive.
#[derive(Debug, Default)]
pub struct GBufferCache {
    last: Option<(SourceKey, Arc<GBuffer>)>,
}

impl GBufferCache {
    /// The checked G-buffer of `scene`, and whether it was reused.
    pub fn load(&mut self, scene: &Scene) -> Result<(Arc<GBuffer>, bool)> {
        let key = SourceKey::of(scene);
        if let (Some(key), Some((last, g))) = (&key, &self.last) {
            if key == last {
                return Ok((g.clone(), true));
            }
        }
        self.last = None;
        let g = Arc::new(GBuffer::for_scene(scene)?);
        if let Some(key) = key {
            self.last = Some((key, g.clone()));
        }
        Ok((g, false))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene_over(dir: &Path, gbuffer: &str, materials: usize) -> Scene {
        let text = format!(
            r#"{{ "camera": {{ "position": [0, 2, 5] }}, "materials": [{}], "gbuffer": {gbuffer} }}"#,
            vec!["{}"; materials].join(", ")
        );
        Scene::parse(&text, "s.json", dir).unwrap()
    }

    #[test]
    fn the_cache_reuses_only_an_unchanged_source() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let path = d.join("g.exr");
        write_exr(&GBuffer::empty(8, 4), &path).unwrap();
        let exr = r#"{ "exr": "g.exr" }"#;
        let mut cache = GBufferCache::default();
        let (a, reused) = cache.load(&scene_over(d, exr, 1)).unwrap();
        assert!(!reused);
        let (b, reused) = cache.load(&scene_over(d, exr, 1)).unwrap();
        assert!(reused && Arc::ptr_eq(&a, &b));
        // Another material count checks differently: loaded again.
        assert!(!cache.load(&scene_over(d, exr, 2)).unwrap().1);
        // The file rewritten: read again, with its new size.
        write_exr(&GBuffer::empty(6, 3), &path).unwrap();
        let (c, reused) = cache.load(&scene_over(d, exr, 2)).unwrap();
        assert!(!reused);
        assert_eq!((c.width, c.height), (6, 3));

        let demo = |w: u32| {
            format!(r#"{{ "procedural": {{ "preset": "demo", "width": {w}, "height": 6 }} }}"#)
        };
        let (p, reused) = cache.load(&scene_over(d, &demo(8), 1)).unwrap();
        assert!(!reused);
        let (q, reused) = cache.load(&scene_over(d, &demo(8), 1)).unwrap();
        assert!(reused && Arc::ptr_eq(&p, &q));
        assert!(!cache.load(&scene_over(d, &demo(9), 1)).unwrap().1);
        // A G-buffer that fails its check is not kept.
        let bad = GBuffer {
            material: vec![5; 8 * 4],
            normal: vec![[0.0, 0.0, 1.0]; 8 * 4],
            ..GBuffer::empty(8, 4)
        };
        write_exr(&bad, &path).unwrap();
        assert!(cache.load(&scene_over(d, exr, 1)).is_err());
        assert!(cache.load(&scene_over(d, exr, 1)).is_err());
    }
}
