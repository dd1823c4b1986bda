//! Benchmark scenes: the demo's geometry lit by generated light sets, so
//! that `vkshade bench` and `cargo bench` measure the same work.
//!
//! Ranged lights use *constant density*: the range shrinks as
//! `count^(-1/3)`, `range = DENSITY_RANGE_M · count^(-1/3)`, so that a
//! covered pixel sees about 32 lights whatever the count (the lights fill
//! the box above the floor, and a floor point sees a half ball of radius
//! `range`: `count/V · (2/3)π r³ = 32`). Unranged lights reach everything.

use serde::Serialize;

use crate::error::Result;
use crate::gbuffer::GBuffer;
use crate::scene::format::{Falloff, LightSetFile, LightSetKind};
use crate::scene::{Scene, generate_light_set};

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
}

impl BenchCase {
    /// The range of each light, for ranged cases.
    pub fn range_m(&self) -> Option<f64> {
        self.ranged
            .then(|| DENSITY_RANGE_M * (self.lights.max(1) as f64).powf(-1.0 / 3.0))
    }

    /// The scene and its G-buffer.
    pub fn build(&self) -> Result<(Scene, GBuffer)> {
        let mut scene = Scene::demo()?;
        if let crate::scene::GBufferSource::Procedural(p) = &mut scene.gbuffer {
            p.width = self.width;
            p.height = self.height;
        }
        scene.lights.clear();
        let range = self.range_m();
        // Keep the image near 1 whatever the count: about 32 ranged lights
        // (inverse-square) or all unranged lights reach a pixel.
        let luminance = if self.ranged {
            [0.02, 0.06]
        } else {
            [
                0.4 / self.lights.max(1) as f64,
                1.2 / self.lights.max(1) as f64,
            ]
        };
        let set = LightSetFile {
            kind: match self.kind {
                BenchKind::Point => LightSetKind::Point,
                BenchKind::Spot => LightSetKind::Spot,
            },
            count: self.lights as u64,
            seed: 1,
            bounds: crate::scene::format::BoundsFile {
                min: LIGHT_BOUNDS.0,
                max: LIGHT_BOUNDS.1,
            },
            luminance,
            range: range.map(|r| [r, r]),
            falloff: Some(if self.ranged {
                Falloff::InverseSquare
            } else {
                Falloff::None
            }),
            cone_angle: (self.kind == BenchKind::Spot).then_some([40.0, 90.0]),
            exponent: (self.kind == BenchKind::Spot).then_some([1.0, 4.0]),
        };
        scene.lights = generate_light_set(&set);
        scene.label = format!(
            "<bench {}x{} {} {:?}{}>",
            self.width,
            self.height,
            self.lights,
            self.kind,
            if self.ranged { " ranged" } else { "" }
        );
        let g = GBuffer::for_scene(&scene)?;
        Ok((scene, g))
    }
}
