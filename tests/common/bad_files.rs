//! Inputs for the bad-input tests: small G-buffers, a folder holding a
//! scene over one, and a deterministic byte generator (no test depends
//! on a seed's luck).

use vkshade::GBuffer;

/// A small covered G-buffer: every pixel faces the camera, material 0.
pub fn flat_gbuffer() -> GBuffer {
    let mut g = GBuffer::empty(16, 8).unwrap();
    for i in 0..g.pixel_count() {
        g.position[i] = [(i % 16) as f32 * 0.1, (i / 16) as f32 * 0.1, 0.0];
        g.normal[i] = [0.0, 0.0, 1.0];
    }
    g
}

/// A G-buffer whose pixel data is most of its file (16x8's is not).
pub fn larger_gbuffer() -> GBuffer {
    let mut g = GBuffer::empty(128, 64).unwrap();
    for i in 0..g.pixel_count() {
        g.position[i] = [(i % 128) as f32 * 0.01, (i / 128) as f32 * 0.01, 0.0];
        g.normal[i] = [0.0, 0.0, 1.0];
    }
    g
}

/// A folder with `scene.json` (over `g.exr`) and `g.exr` holding `g`.
pub fn setup(g: &GBuffer) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scene.json"), SCENE).unwrap();
    g.write_exr(&dir.path().join("g.exr"), &Default::default())
        .unwrap();
    dir
}

/// A deterministic byte generator (no test depends on a seed's luck).
pub struct Lcg(pub u64);

impl Lcg {
    pub fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }
}

/// A scene over `g.exr`, with lights of each kind and a light set.
pub const SCENE: &str = r#"{
  "camera": { "position": [0, 2.6, 7.8] },
  "materials": [ { "diffuse": [0.8, 0.2, 0.2] }, { "exponent": 500 } ],
  "lights": [ { "type": "point", "position": [1, 3, 2], "color": [4, 4, 4] },
              { "type": "spot", "position": [0, 4, 0], "direction": [0, -1, 0], "cone_angle": 40,
                "color": [10, 9, 8], "range": 12 } ],
  "light_sets": [ { "kind": "point", "count": 200, "seed": 7, "bounds": { "min": [-5, 0.2, -5], "max": [5, 2, 5] },
                    "range": [0.5, 1.5], "luminance": [0.2, 0.6] } ],
  "gbuffer": { "exr": "g.exr" }
}"#;
