//! The scene file as it is written (docs/scene-format.md), before validation.
//!
//! Every struct rejects unknown fields so that a typo never passes silently.
//! Lights are one flat struct rather than a tagged enum: serde buffers
//! tagged enums, which would lose the JSON path of an error inside a light,
//! and a flat struct lets validation say "`cone_angle` is not a field of a
//! point light" instead of "unknown field".

use serde::{Deserialize, Serialize};

pub type Rgb = [f64; 3];
pub type Vec3 = [f64; 3];

/// A colour as written: three numbers in an RGB scene; in a spectral one
/// also per-band values, a table, a blackbody or a CIE illuminant
/// (docs/spectral.md).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(
    untagged,
    expecting = "a colour: an array of numbers, or {\"samples\": [[nm, value], …]}, \
                 {\"blackbody_k\": T} or {\"illuminant\": \"D65\" | \"A\" | \"E\"}"
)]
pub enum ColorFile {
    /// `[r, g, b]`, or one value per band.
    Values(Vec<f64>),
    /// A table at increasing wavelengths.
    Samples(SamplesFile),
    /// Planck's law.
    Blackbody(BlackbodyFile),
    /// A CIE standard illuminant.
    Illuminant(IlluminantFile),
}

impl From<Rgb> for ColorFile {
    fn from(rgb: Rgb) -> ColorFile {
        ColorFile::Values(rgb.to_vec())
    }
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SamplesFile {
    pub samples: Vec<[f64; 2]>,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BlackbodyFile {
    pub blackbody_k: f64,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct IlluminantFile {
    pub illuminant: String,
}

/// The bands of a spectral scene (docs/spectral.md).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SpectralFile {
    pub start_nm: f64,
    pub end_nm: f64,
    pub step_nm: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spectral: Option<SpectralFile>,
    pub camera: CameraFile,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ambient: Option<ColorFile>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub background: Option<ColorFile>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub specular_model: Option<SpecularModel>,
    pub materials: Vec<MaterialFile>,
    #[serde(default)]
    pub lights: Vec<LightFile>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub light_sets: Vec<LightSetFile>,
    pub gbuffer: GBufferFile,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CameraFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position: Option<Vec3>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub direction: Option<Vec3>,
}

/// The specular lobe (`docs/model.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum SpecularModel {
    /// Phong: `(r·v)^n` with `r` the light direction mirrored about `n`.
    Phong,
    /// Blinn-Phong: `(n·h)^n` with `h` halfway between light and view.
    Blinn,
    /// GGX microfacets (Cycles 3.4's single-scatter GGX): each material's
    /// `roughness`, and optionally the Principled BSDF's Fresnel.
    Ggx,
}

/// A material's diffuse lobe (`docs/model.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum DiffuseModel {
    /// Lambert: `n·l`.
    #[default]
    Lambert,
    /// Cycles 3.4's Principled diffuse: Lambert times Burley's grazing
    /// terms, with a retro-reflection that grows with `roughness`.
    Principled,
}

/// The Fresnel factor of a GGX material's specular lobe.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Fresnel {
    /// None: the lobe is its colour times the microfacet term (Blender's
    /// Glossy BSDF).
    #[default]
    None,
    /// The Principled BSDF's: `f0` at normal incidence rising to 1 at
    /// grazing, as the exact dielectric Fresnel of `ior` does.
    Principled,
}

/// Blender's Principled BSDF (3.4), which a material expands into
/// (`docs/model.md`).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PrincipledFile {
    pub base_color: Rgb,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub metallic: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub specular: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub specular_tint: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub roughness: Option<f64>,
}

#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diffuse: Option<ColorFile>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub specular: Option<ColorFile>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exponent: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ka: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kd: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ks: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ambient: Option<ColorFile>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub roughness: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diffuse_model: Option<DiffuseModel>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fresnel: Option<Fresnel>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f0: Option<ColorFile>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ior: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub principled: Option<PrincipledFile>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LightType {
    Point,
    #[serde(alias = "parallel")]
    Directional,
    Spot,
}

/// How a light's intensity falls off with distance (`docs/model.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Falloff {
    /// No falloff: full intensity up to the light's range.
    None,
    /// `1 / d²` (with the distance floored), as physical point lights.
    InverseSquare,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LightFile {
    #[serde(rename = "type")]
    pub kind: LightType,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position: Option<Vec3>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub direction: Option<Vec3>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cone_angle: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exponent: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub color: Option<ColorFile>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub luminance: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chroma: Option<Rgb>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub intensity: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub falloff: Option<Falloff>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LightSetKind {
    Point,
    Spot,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BoundsFile {
    pub min: Vec3,
    pub max: Vec3,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LightSetFile {
    pub kind: LightSetKind,
    pub count: u64,
    pub seed: u64,
    pub bounds: BoundsFile,
    pub luminance: [f64; 2],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range: Option<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub falloff: Option<Falloff>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cone_angle: Option<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exponent: Option<[f64; 2]>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GBufferFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exr: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub layer: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub procedural: Option<ProceduralFile>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub colors: Option<ColorUse>,
}

/// Whether an EXR G-buffer's per-pixel colours are used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ColorUse {
    /// Use `albedo`/`gloss` (Blender's `DiffCol`/`GlossCol`) where the file
    /// has them.
    #[default]
    Auto,
    /// Shade with the materials' colours even where the file has its own.
    Ignore,
}

/// The built-in analytic scenes a G-buffer can be ray-cast from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Preset {
    /// Spheres and a box on a floor, one material each (the demo's).
    Demo,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ProceduralFile {
    pub preset: Preset,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub width: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height: Option<u32>,
    /// Perspective: the point the camera looks at.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub look_at: Option<Vec3>,
    /// Perspective: vertical field of view in degrees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fov_deg: Option<f64>,
    /// Orthographic: the height of the view in world units.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub view_height: Option<f64>,
    /// Orthographic: the point at the centre of the view.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub center: Option<Vec3>,
}
