//! Scenes: the JSON format of docs/scene-format.md, its validation, and the validated
//! model that the oracle and the GPU path both read.
//!
//! Loading is two steps. `format` mirrors the file exactly (serde, unknown
//! fields rejected); `validate` turns it into [`Scene`], where every default
//! of docs/model.md is filled in, every direction is unit length, light colours
//! are final (`c_L` with intensity applied) and generated light sets are
//! expanded. Nothing downstream needs to know the file's spellings.

mod checker;
mod colour;
mod expand;
pub mod format;
pub(crate) mod light_sets;
mod validate;

use std::path::{Path, PathBuf};

use glam::DVec3;

use crate::error::{Error, Result};
pub use format::{ColorUse, DiffuseModel, Falloff, Fresnel, SpecularModel};
pub use light_sets::MAX_SET_COUNT;

/// A scene: the camera, the materials, the lights and where the G-buffer
/// comes from (`docs/scene-format.md`). One from [`Scene::load`] or
/// [`Scene::parse`] is valid, with every default filled in and light sets
/// expanded into `lights`; check one built in code with
/// [`Scene::validated`].
#[derive(Debug, Clone)]
pub struct Scene {
    /// Where the view vector comes from.
    pub camera: Camera,
    /// The ambient light `I_a`, linear RGB.
    pub ambient: DVec3,
    /// The colour of empty pixels (their alpha is 0).
    pub background: DVec3,
    /// Phong, Blinn-Phong or GGX, for every material.
    pub specular_model: SpecularModel,
    /// The materials a G-buffer's material IDs index; at least one.
    pub materials: Vec<Material>,
    /// Every light, generated sets included.
    pub lights: Vec<Light>,
    /// Where the G-buffer comes from ([`GBuffer::for_scene`] loads it).
    ///
    /// [`GBuffer::for_scene`]: crate::GBuffer::for_scene
    pub gbuffer: GBufferSource,
    /// The file it came from (or a label such as `<demo>`), for messages and
    /// the EXR header.
    pub label: String,
    /// The bands and band spectra of a spectral scene (docs/spectral.md);
    /// `None` in an RGB one. In a spectral scene the RGB colours above are
    /// the linear sRGB of these spectra (lights), or what was written
    /// (materials, given as RGB), for information only: shading reads the
    /// spectra.
    pub spectral: Option<SpectralScene>,
}

/// A spectral scene's bands and every colour of it as a band spectrum.
#[derive(Debug, Clone, PartialEq)]
pub struct SpectralScene {
    /// The bands.
    pub wavelengths: crate::spectral::Wavelengths,
    /// The ambient light `I_a` per band.
    pub ambient: Vec<f64>,
    /// The background per band.
    pub background: Vec<f64>,
    /// Each material's colours per band, in the order of
    /// [`Scene::materials`].
    pub materials: Vec<SpectralMaterial>,
    /// Each light's `c_L` per band (luminance and intensity applied), in
    /// the order of [`Scene::lights`].
    pub lights: Vec<Vec<f64>>,
}

/// A material's colours as band spectra.
#[derive(Debug, Clone, PartialEq)]
pub struct SpectralMaterial {
    /// `C_d` per band.
    pub diffuse: Vec<f64>,
    /// `C_s` per band.
    pub specular: Vec<f64>,
    /// `C_a` per band.
    pub ambient: Vec<f64>,
    /// `f0` per band (GGX with the Principled Fresnel).
    pub f0: Vec<f64>,
}

/// The camera, which fixes the view vector `v` at every pixel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Camera {
    /// A perspective camera: `v = normalize(e - p)`.
    Perspective {
        /// The eye position `e`.
        position: DVec3,
    },
    /// An orthographic camera: `v = -direction` everywhere.
    Orthographic {
        /// Where the camera looks, unit length.
        direction: DVec3,
    },
}

/// A material (`docs/model.md`): its colours, weights, lobes and their
/// parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// The diffuse colour `C_d`, linear RGB.
    pub diffuse: DVec3,
    /// The specular colour `C_s`, linear RGB.
    pub specular: DVec3,
    /// The specular exponent `n ≥ 0` (Phong and Blinn-Phong).
    pub exponent: f64,
    /// The ambient weight `k_a`.
    pub ka: f64,
    /// The diffuse weight `k_d`.
    pub kd: f64,
    /// The specular weight `k_s`.
    pub ks: f64,
    /// The ambient colour `C_a`, linear RGB.
    pub ambient: DVec3,
    /// The roughness `ρ` in [0, 1]: GGX's `α = ρ²`, and the Principled
    /// diffuse's own.
    pub roughness: f64,
    /// Lambert or the Principled diffuse.
    pub diffuse_model: DiffuseModel,
    /// GGX's Fresnel factor: none, or the Principled BSDF's.
    pub fresnel: Fresnel,
    /// The Principled Fresnel's colour at normal incidence, linear RGB.
    pub f0: DVec3,
    /// The Principled Fresnel's index of refraction, `≥ 1`.
    pub ior: f64,
}

impl Default for Material {
    /// The model's defaults (`docs/model.md`).
    fn default() -> Self {
        Material {
            diffuse: DVec3::splat(0.8),
            specular: DVec3::ONE,
            exponent: 32.0,
            ka: 1.0,
            kd: 1.0,
            ks: 1.0,
            ambient: DVec3::ONE,
            roughness: 0.5,
            diffuse_model: DiffuseModel::Lambert,
            fresnel: Fresnel::None,
            f0: DVec3::splat(0.04),
            ior: 1.5,
        }
    }
}

impl Material {
    /// The material's term in `n_max` (docs/model.md, "Precision"): its
    /// exponent, or for GGX `1 / α`, how much an error in the half
    /// vector's angle grows in the microfacet distribution. GGX at `α² ≤
    /// 1e-7` is dark (Cycles' cut-off) and counts 0.
    pub fn sharpness(&self, model: SpecularModel) -> f64 {
        match model {
            SpecularModel::Ggx => {
                let alpha = self.roughness * self.roughness;
                if alpha * alpha <= GGX_MIN_ALPHA_SQ {
                    0.0
                } else {
                    1.0 / alpha
                }
            }
            _ => self.exponent,
        }
    }
}

/// GGX with `α²` at most this reflects no light from point-like lights, as
/// in Cycles 3.4 (`bsdf_microfacet_ggx_eval`).
pub const GGX_MIN_ALPHA_SQ: f64 = 1e-7;

/// Blender 3.4's Principled BSDF, opaque (no transmission, subsurface,
/// sheen or clearcoat), as Cycles 3.4 shades it: what a scene's
/// `principled` material expands to ([`Principled::material`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Principled {
    /// Base Color, linear RGB.
    pub base_color: DVec3,
    /// Metallic, in [0, 1].
    pub metallic: f64,
    /// Specular, in [0, 1] (0.5 is an index of refraction of 1.5).
    pub specular: f64,
    /// Specular Tint, in [0, 1].
    pub specular_tint: f64,
    /// Roughness, in [0, 1].
    pub roughness: f64,
}

impl Default for Principled {
    /// Blender's defaults.
    fn default() -> Self {
        Principled {
            base_color: DVec3::splat(0.8),
            metallic: 0.0,
            specular: 0.5,
            specular_tint: 0.0,
            roughness: 0.5,
        }
    }
}

impl Principled {
    /// The material Cycles 3.4 shades (`svm_node_closure_bsdf`, its
    /// Principled case): the diffuse colour `base (1 - metallic)` with
    /// the Principled diffuse, and GGX of `α = roughness²` with the
    /// Principled Fresnel from `f0 = saturate(0.08 specular tint (1 -
    /// metallic) + base metallic)` (the tint a mix of white and the base
    /// colour over its luminance `0.3 R + 0.6 G + 0.1 B`) and the index of
    /// refraction whose `F0` is `0.08 specular`. The specular colour is 1:
    /// the colour lives in `f0`, as Cycles' Glossy Color pass of a
    /// Principled BSDF is its weight alone. Inputs outside their ranges
    /// are clamped as Cycles clamps them.
    pub fn material(&self) -> Material {
        let sat = |x: f64| x.clamp(0.0, 1.0);
        let base = self.base_color.max(DVec3::ZERO);
        let (metallic, specular, tint) = (
            sat(self.metallic),
            sat(self.specular),
            sat(self.specular_tint),
        );
        let lum = 0.3 * base.x + 0.6 * base.y + 0.1 * base.z;
        let ctint = if lum > 0.0 { base / lum } else { DVec3::ONE };
        let tmpcol = DVec3::splat(1.0 - tint) + ctint * tint;
        let f0 = (specular * 0.08 * tmpcol * (1.0 - metallic) + base * metallic)
            .clamp(DVec3::ZERO, DVec3::ONE);
        let s = (0.08 * specular).sqrt();
        Material {
            diffuse: base * (1.0 - metallic),
            specular: DVec3::ONE,
            roughness: sat(self.roughness),
            diffuse_model: DiffuseModel::Principled,
            fresnel: Fresnel::Principled,
            f0,
            ior: 2.0 / (1.0 - s) - 1.0,
            ..Material::default()
        }
    }
}

/// A light: where it is and how it shines.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Light {
    /// Point, directional or spot, with its geometry.
    pub kind: LightKind,
    /// `c_L` with `intensity` applied.
    pub color: DVec3,
    /// `r`; `None` means the light reaches every pixel.
    pub range: Option<f64>,
    /// How its intensity falls off with distance (directional lights have
    /// none).
    pub falloff: Falloff,
}

/// A light's kind and geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LightKind {
    /// A point light, shining in every direction.
    Point {
        /// Where it is.
        position: DVec3,
    },
    /// A parallel light, as from the sun: the same direction everywhere.
    Directional {
        /// Where the rays travel, unit length.
        direction: DVec3,
    },
    /// A spot light: a point light within a cone.
    Spot {
        /// Where it is.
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

/// Where a scene's G-buffer comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum GBufferSource {
    /// An EXR file.
    Exr {
        /// The file (resolved against the scene file's folder).
        path: PathBuf,
        /// Blender's view layer to read, or `None` for vkshade's canonical
        /// channels.
        layer: Option<String>,
        /// Whether the file's per-pixel colours are used.
        colors: format::ColorUse,
    },
    /// A built-in scene ray-cast on the host.
    Procedural(Procedural),
}

/// A built-in analytic scene, ray-cast on the host into a G-buffer.
#[derive(Debug, Clone, PartialEq)]
pub struct Procedural {
    /// Which scene.
    pub preset: format::Preset,
    /// The G-buffer's width.
    pub width: u32,
    /// The G-buffer's height.
    pub height: u32,
    /// The point a perspective camera looks at.
    pub look_at: DVec3,
    /// A perspective camera's vertical field of view, in degrees.
    pub fov_deg: f64,
    /// The height of an orthographic camera's view, in scene units.
    pub view_height: f64,
    /// The point at the centre of an orthographic camera's view.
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

    /// The scene made spectral at `bands`, every colour upsampled from its
    /// RGB by Smits' method, as if each had been written `[r, g, b]` (for
    /// `bench --spectral`: the same scene, shaded per band). A scene that
    /// is spectral already is re-upsampled from its RGB colours.
    pub fn upsampled(&self, bands: crate::spectral::Wavelengths) -> Scene {
        let up = |c: DVec3| crate::spectral::smits(c, &bands);
        let spectral = SpectralScene {
            wavelengths: bands,
            ambient: up(self.ambient),
            background: up(self.background),
            materials: self
                .materials
                .iter()
                .map(|m| SpectralMaterial {
                    diffuse: up(m.diffuse),
                    specular: up(m.specular),
                    ambient: up(m.ambient),
                    f0: up(m.f0),
                })
                .collect(),
            lights: self.lights.iter().map(|l| up(l.color)).collect(),
        };
        // The RGB fields are the sRGB of the spectra, as a validated
        // spectral scene's are (an empty pixel's RGB is the background's).
        let observer = crate::spectral::Observer::new(&bands);
        Scene {
            ambient: observer.rgb(&spectral.ambient),
            background: observer.rgb(&spectral.background),
            spectral: Some(spectral),
            ..self.clone()
        }
    }

    /// `n_max` of docs/model.md's precision rule: the largest specular or spot
    /// exponent in the scene, where a GGX material counts as `1 / α`.
    pub fn max_exponent(&self) -> f64 {
        let model = self.specular_model;
        let materials = self.materials.iter().map(|m| m.sharpness(model));
        let spots = self.lights.iter().filter_map(|l| match l.kind {
            LightKind::Spot { exponent, .. } => Some(exponent),
            _ => None,
        });
        materials.chain(spots).fold(0.0, f64::max)
    }

    /// The scene as a scene file's JSON (`docs/scene-format.md`), with
    /// every light explicit and every default filled in: what `vkshade
    /// scene expand` writes, and what [`Scene::parse`] reads back to the
    /// same scene.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self.to_file()).expect("the scene file model has string keys only")
    }

    /// The scene in the file model, for writing it out or checking it.
    pub(crate) fn to_file(&self) -> format::SceneFile {
        expand::to_file(self)
    }
}

/// Parses scene JSON into the file model, with errors that give the JSON
/// path (for type errors and unknown fields) or the line and column (for
/// syntax errors).
pub fn parse_file(text: &str, label: &str) -> Result<format::SceneFile> {
    parse_json(text, label)
}

/// Parses JSON text into `T` as vkshade parses scene files: an error gives
/// the JSON path (for type errors and unknown fields) or the line and
/// column (for syntax errors), with `label` naming the text (batch
/// manifests are read this way too).
pub fn parse_json<T: serde::de::DeserializeOwned>(text: &str, label: &str) -> Result<T> {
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
