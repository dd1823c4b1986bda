//! Benchmark scenes: the demo's geometry lit by generated light sets, so
//! that `vkshade bench` and `cargo bench` measure the same work.
//!
//! Ranged lights use *constant density*: the range shrinks as
//! `count^(-1/3)`, `range = DENSITY_RANGE_M · count^(-1/3)`, so that a
//! covered pixel sees about 32 lights whatever the count (the lights fill
//! the box above the floor, and a floor point sees a half ball of radius
//! `range`: `count/V · (2/3)π r³ = 32`). Unranged lights reach everything.

use std::path::Path;

use serde::Serialize;
use vkshade::{GBuffer, GBufferSource, Material, Principled, Result, Scene, SpecularModel};

/// The box the lights are scattered through: the demo's floor and the
/// space above it.
pub const LIGHT_BOUNDS: ([f64; 3], [f64; 3]) = ([-6.0, 0.05, -6.0], [6.0, 2.5, 6.0]);

/// `range · count^(1/3)` for about 32 lights per covered pixel.
pub const DENSITY_RANGE_M: f64 = 17.5;

/// The kind of light a benchmark scene is lit by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BenchKind {
    /// Point lights.
    Point,
    /// Spot lights (a wide cone, so that most pixels see most of them).
    Spot,
}

/// The specular model a benchmark scene is shaded with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BenchSpecular {
    /// The demo's materials as they are: Phong.
    #[default]
    Phong,
    /// The same materials with Blinn-Phong's half vector.
    Blinn,
    /// Each material as a Blender Principled BSDF of its diffuse colour
    /// (GGX, the Principled Fresnel and diffuse), at the roughness whose
    /// GGX highlight is as wide as its Blinn-Phong exponent's.
    Ggx,
}

/// One benchmark configuration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct BenchCase {
    /// How many lights.
    pub lights: u32,
    /// The G-buffer's width.
    pub width: u32,
    /// The G-buffer's height.
    pub height: u32,
    /// Their kind.
    pub kind: BenchKind,
    /// Ranged at constant density (about 32 lights per covered pixel), or
    /// reaching every pixel.
    pub ranged: bool,
    /// The specular model (reports written before there was a choice
    /// are Phong's).
    #[serde(default)]
    pub specular: BenchSpecular,
}

impl BenchSpecular {
    /// How a case's name says it: nothing for Phong.
    pub fn suffix(self) -> &'static str {
        match self {
            BenchSpecular::Phong => "",
            BenchSpecular::Blinn => " blinn",
            BenchSpecular::Ggx => " ggx",
        }
    }
}

impl BenchCase {
    /// The range of each light, for ranged cases.
    pub fn range_m(&self) -> Option<f64> {
        self.ranged
            .then(|| DENSITY_RANGE_M * (self.lights.max(1) as f64).powf(-1.0 / 3.0))
    }

    /// The scene and its G-buffer: the demo's geometry at the case's
    /// size, lit by the case's light set alone (generated as a scene
    /// file's `light_sets` entry is).
    pub fn build(&self) -> Result<(Scene, GBuffer)> {
        let mut scene = Scene::demo()?;
        if let GBufferSource::Procedural(p) = &mut scene.gbuffer {
            p.width = self.width;
            p.height = self.height;
        }
        // Keep the image near 1 whatever the count: about 32 ranged lights
        // (inverse-square) or all unranged lights reach a pixel.
        let n = self.lights.max(1) as f64;
        let luminance = if self.ranged {
            [0.02, 0.06]
        } else {
            [0.4 / n, 1.2 / n]
        };
        let mut set = serde_json::json!({
            "kind": match self.kind {
                BenchKind::Point => "point",
                BenchKind::Spot => "spot",
            },
            "count": self.lights,
            "seed": 1,
            "bounds": { "min": LIGHT_BOUNDS.0, "max": LIGHT_BOUNDS.1 },
            "luminance": luminance,
            "falloff": if self.ranged { "inverse_square" } else { "none" },
        });
        if let Some(r) = self.range_m() {
            set["range"] = serde_json::json!([r, r]);
        }
        if self.kind == BenchKind::Spot {
            set["cone_angle"] = serde_json::json!([40.0, 90.0]);
            set["exponent"] = serde_json::json!([1.0, 4.0]);
        }
        let lights = serde_json::json!({
            "camera": { "position": [0, 2.6, 7.8] },
            "materials": [{}],
            "light_sets": [set],
            "gbuffer": { "procedural": { "preset": "demo", "width": 1, "height": 1 } },
        });
        scene.lights = Scene::parse(&lights.to_string(), "<bench lights>", Path::new("."))?.lights;
        scene.label = format!(
            "<bench {}x{} {} {:?}{}{}>",
            self.width,
            self.height,
            self.lights,
            self.kind,
            if self.ranged { " ranged" } else { "" },
            self.specular.suffix()
        );
        match self.specular {
            BenchSpecular::Phong => {}
            BenchSpecular::Blinn => scene.specular_model = SpecularModel::Blinn,
            BenchSpecular::Ggx => {
                scene.specular_model = SpecularModel::Ggx;
                for m in &mut scene.materials {
                    // Walter et al.'s match of Blinn-Phong to a microfacet
                    // distribution: n = 2 / α² - 2.
                    let alpha = (2.0 / (m.exponent + 2.0)).sqrt();
                    *m = Material {
                        ka: m.ka,
                        kd: m.kd,
                        ks: m.ks,
                        ambient: m.ambient,
                        ..Principled {
                            base_color: m.diffuse,
                            roughness: alpha.sqrt(),
                            ..Principled::default()
                        }
                        .material()
                    };
                }
            }
        }
        let g = GBuffer::for_scene(&scene)?;
        Ok((scene, g))
    }
}
