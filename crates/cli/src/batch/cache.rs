//! The G-buffers of a batch's frames, loaded once per source.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::SystemTime;

use glam::DVec3;
use vkshade::Result;
use vkshade::{ExrLimits, GBuffer};

use vkshade::{Camera, ColorUse, GBufferSource, Procedural, Scene};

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
        colors: ColorUse,
        materials: usize,
    },
    Procedural {
        procedural: Procedural,
        camera: Camera,
        /// The materials' colours, which a preset paints its unpatterned
        /// objects with.
        materials: Vec<(DVec3, DVec3)>,
    },
}

impl SourceKey {
    /// `None` when the file cannot be looked at (loading then reports why).
    fn of(scene: &Scene) -> Option<SourceKey> {
        let materials = scene.materials.len();
        Some(match &scene.gbuffer {
            GBufferSource::Exr {
                path,
                layer,
                colors,
            } => {
                let meta = std::fs::metadata(path).ok()?;
                SourceKey::Exr {
                    path: std::fs::canonicalize(path).unwrap_or_else(|_| path.clone()),
                    layer: layer.clone(),
                    len: meta.len(),
                    modified: meta.modified().ok(),
                    colors: *colors,
                    materials,
                }
            }
            GBufferSource::Procedural(p) => SourceKey::Procedural {
                procedural: p.clone(),
                camera: scene.camera,
                materials: scene
                    .materials
                    .iter()
                    .map(|m| (m.diffuse, m.specular))
                    .collect(),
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
    /// The checked G-buffer of `scene` (a file read within `limits`), and
    /// whether it was reused.
    pub fn load(&mut self, scene: &Scene, limits: &ExrLimits) -> Result<(Arc<GBuffer>, bool)> {
        let key = SourceKey::of(scene);
        if let (Some(key), Some((last, g))) = (&key, &self.last) {
            if key == last {
                return Ok((g.clone(), true));
            }
        }
        self.last = None;
        let g = Arc::new(GBuffer::for_scene_within(scene, limits)?);
        if let Some(key) = key {
            self.last = Some((key, g.clone()));
        }
        Ok((g, false))
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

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
        GBuffer::empty(8, 4)
            .unwrap()
            .write_exr(&path, &Default::default())
            .unwrap();
        let exr = r#"{ "exr": "g.exr" }"#;
        let mut cache = GBufferCache::default();
        let (a, reused) = cache
            .load(&scene_over(d, exr, 1), &ExrLimits::default())
            .unwrap();
        assert!(!reused);
        let (b, reused) = cache
            .load(&scene_over(d, exr, 1), &ExrLimits::default())
            .unwrap();
        assert!(reused && Arc::ptr_eq(&a, &b));
        // Another material count checks differently: loaded again.
        assert!(
            !cache
                .load(&scene_over(d, exr, 2), &ExrLimits::default())
                .unwrap()
                .1
        );
        // The file rewritten: read again, with its new size.
        GBuffer::empty(6, 3)
            .unwrap()
            .write_exr(&path, &Default::default())
            .unwrap();
        let (c, reused) = cache
            .load(&scene_over(d, exr, 2), &ExrLimits::default())
            .unwrap();
        assert!(!reused);
        assert_eq!((c.width, c.height), (6, 3));

        let demo = |w: u32| {
            format!(r#"{{ "procedural": {{ "preset": "demo", "width": {w}, "height": 6 }} }}"#)
        };
        let (p, reused) = cache
            .load(&scene_over(d, &demo(8), 1), &ExrLimits::default())
            .unwrap();
        assert!(!reused);
        let (q, reused) = cache
            .load(&scene_over(d, &demo(8), 1), &ExrLimits::default())
            .unwrap();
        assert!(reused && Arc::ptr_eq(&p, &q));
        assert!(
            !cache
                .load(&scene_over(d, &demo(9), 1), &ExrLimits::default())
                .unwrap()
                .1
        );
        // A G-buffer that fails its check is not kept.
        let bad = GBuffer {
            material: vec![5; 8 * 4],
            normal: vec![[0.0, 0.0, 1.0]; 8 * 4],
            ..GBuffer::empty(8, 4).unwrap()
        };
        bad.write_exr(&path, &Default::default()).unwrap();
        assert!(
            cache
                .load(&scene_over(d, exr, 1), &ExrLimits::default())
                .is_err()
        );
        assert!(
            cache
                .load(&scene_over(d, exr, 1), &ExrLimits::default())
                .is_err()
        );
    }

    #[test]
    fn the_cache_reads_a_file_within_the_limits_it_is_given() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        GBuffer::empty(8, 4)
            .unwrap()
            .write_exr(&d.join("g.exr"), &Default::default())
            .unwrap();
        let scene = scene_over(d, r#"{ "exr": "g.exr" }"#, 1);
        let tight = ExrLimits::with_max_pixels(31);
        let err = GBufferCache::default().load(&scene, &tight).unwrap_err();
        assert!(err.to_string().contains("pixels"), "{err}");
        let exact = ExrLimits::with_max_pixels(32);
        assert!(GBufferCache::default().load(&scene, &exact).is_ok());
    }
}
