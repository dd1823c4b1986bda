//! Scenes: the JSON format of SCENE.md, its validation, and the validated
//! model that the oracle and the GPU path both read.
//!
//! Loading is two steps. `format` mirrors the file exactly (serde, unknown
//! fields rejected); `validate` turns it into [`Scene`], where every default
//! of SHADING.md is filled in, every direction is unit length, light colours
//! are final (`c_L` with intensity applied) and generated light sets are
//! expanded. Nothing downstream needs to know the file's spellings.

mod expand;
pub mod format;
mod light_sets;
mod validate;

use std::path::{Path, PathBuf};

use glam::DVec3;

use crate::error::{Error, Result};
pub use format::{Falloff, SpecularModel};
pub use light_sets::{MAX_SET_COUNT, generate as generate_light_set};

/// A validated scene.
#[derive(Debug, Clone)]
pub struct Scene {
    pub camera: Camera,
    pub ambient: DVec3,
    pub background: DVec3,
    pub specular_model: SpecularModel,
    pub materials: Vec<Material>,
    pub lights: Vec<Light>,
    pub gbuffer: GBufferSource,
    /// The file it came from (or a label such as `<demo>`), for messages and
    /// the EXR header.
    pub label: String,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Camera {
    /// The eye position `e`; `v = normalize(e - p)`.
    Perspective { position: DVec3 },
    /// Where the camera looks, unit length; `v = -direction`.
    Orthographic { direction: DVec3 },
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    pub diffuse: DVec3,
    pub specular: DVec3,
    pub exponent: f64,
    pub ka: f64,
    pub kd: f64,
    pub ks: f64,
    pub ambient: DVec3,
}

impl Default for Material {
    /// SHADING.md's defaults.
    fn default() -> Self {
        Material {
            diffuse: DVec3::splat(0.8),
            specular: DVec3::ONE,
            exponent: 32.0,
            ka: 1.0,
            kd: 1.0,
            ks: 1.0,
            ambient: DVec3::ONE,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Light {
    pub kind: LightKind,
    /// `c_L` with `intensity` applied.
    pub color: DVec3,
    /// `r`; `None` means the light reaches every pixel.
    pub range: Option<f64>,
    pub falloff: Falloff,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LightKind {
    Point {
        position: DVec3,
    },
    /// `direction` is where the rays travel, unit length.
    Directional {
        direction: DVec3,
    },
    Spot {
        position: DVec3,
        /// The aim `u_L`, unit length.
        direction: DVec3,
        /// The full cone angle `θ_L`, in (0, 180].
        cone_angle_deg: f64,
        /// `n_L ≥ 0`.
        exponent: f64,
    },
}

impl Light {
    /// The largest distance at which the light can contribute, if finite.
    pub fn reach(&self) -> Option<f64> {
        match self.kind {
            LightKind::Directional { .. } => None,
            _ => self.range,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum GBufferSource {
    Exr {
        path: PathBuf,
        layer: Option<String>,
    },
    Procedural(Procedural),
}

/// A built-in analytic scene, ray-cast on the host into a G-buffer.
#[derive(Debug, Clone, PartialEq)]
pub struct Procedural {
    pub preset: format::Preset,
    pub width: u32,
    pub height: u32,
    pub look_at: DVec3,
    pub fov_deg: f64,
    pub view_height: f64,
    pub center: DVec3,
}

impl Scene {
    /// Reads and validates a scene file.
    pub fn load(path: &Path) -> Result<Scene> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let base = path.parent().unwrap_or(Path::new("."));
        Scene::parse(&text, &path.display().to_string(), base)
    }

    /// Parses and validates scene JSON; `label` names it in messages and
    /// relative paths resolve against `base_dir`.
    pub fn parse(text: &str, label: &str, base_dir: &Path) -> Result<Scene> {
        let file = parse_file(text, label)?;
        validate::validate(&file, label, base_dir)
    }

    /// The scene checked exactly as a file of it would be, for a scene
    /// built in code: every rule of the format holds or the error names
    /// the place as the file's JSON path would (`lights[3].cone_angle`),
    /// and the result has the format's defaults and normalisations
    /// (directions unit length). A scene from [`Scene::load`] or
    /// [`Scene::parse`] comes back unchanged.
    pub fn validated(&self) -> Result<Scene> {
        validate::validate(&self.to_file(), &self.label, Path::new(""))
    }

    /// `n_max` of SHADING.md's precision rule: the largest specular or spot
    /// exponent in the scene.
    pub fn max_exponent(&self) -> f64 {
        let materials = self.materials.iter().map(|m| m.exponent);
        let spots = self.lights.iter().filter_map(|l| match l.kind {
            LightKind::Spot { exponent, .. } => Some(exponent),
            _ => None,
        });
        materials.chain(spots).fold(0.0, f64::max)
    }

    /// The scene written out with every light explicit and every default
    /// filled in (`vkshade scene expand`).
    pub fn to_file(&self) -> format::SceneFile {
        expand::to_file(self)
    }
}

/// Parses scene JSON into the file model, with errors that give the JSON
/// path (for type errors and unknown fields) or the line and column (for
/// syntax errors).
pub fn parse_file(text: &str, label: &str) -> Result<format::SceneFile> {
    parse_json(text, label)
}

/// Parses JSON text into `T`, with errors that give the JSON path or the
/// line and column, as [`parse_file`] does (batch manifests use it too).
pub(crate) fn parse_json<T: serde::de::DeserializeOwned>(text: &str, label: &str) -> Result<T> {
    let mut de = serde_json::Deserializer::from_str(text);
    let value: T = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let path = path.trim_end_matches(".?");
        let inner = e.into_inner();
        let at = format!("line {} column {}", inner.line(), inner.column());
        // serde_path_to_error writes `?` where it lost track (a syntax error).
        let place = if path == "." || path == "?" || path.is_empty() {
            at
        } else {
            format!("{path} ({at})")
        };
        Error::input(label, place, strip_position(&inner.to_string()))
    })?;
    de.end().map_err(|e| {
        Error::input(
            label,
            format!("line {} column {}", e.line(), e.column()),
            strip_position(&e.to_string()),
        )
    })?;
    Ok(value)
}

/// serde_json appends " at line L column C" to its messages; the place is
/// given separately, so drop it.
fn strip_position(message: &str) -> String {
    match message.rfind(" at line ") {
        Some(at) => message[..at].to_string(),
        None => message.to_string(),
    }
}

/// The built-in demo scene: `examples/demo.json`, embedded.
pub const DEMO_SCENE_JSON: &str = include_str!("../../examples/demo.json");

impl Scene {
    /// The built-in demo scene (`vkshade` with no arguments).
    pub fn demo() -> Result<Scene> {
        Scene::parse(DEMO_SCENE_JSON, "<demo>", Path::new("."))
    }
}
