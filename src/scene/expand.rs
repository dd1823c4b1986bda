//! From a [`Scene`] back to the file model (`vkshade scene expand`): every
//! light explicit, every default written out, so that the file validates
//! back to the same scene.

use glam::DVec3;

use super::format::{
    self, GBufferFile, LightFile, LightType, MaterialFile, ProceduralFile, SceneFile,
};
use super::{Camera, GBufferSource, LightKind, Scene};

/// The inverse of validation (`validate.rs`), with every light explicit and every default
/// written out.
/// A spectral scene's colours are written as per-band arrays.
pub(super) fn to_file(s: &Scene) -> SceneFile {
    let arr = |v: DVec3| v.to_array();
    let spectral = s.spectral.as_ref();
    // The colour `rgb`, or in a spectral scene its spectrum as per-band
    // values (`pick` finds it in the scene's spectra).
    let colour =
        |rgb: DVec3, pick: &dyn Fn(&super::SpectralScene) -> Option<Vec<f64>>| match spectral
            .and_then(pick)
        {
            Some(v) => format::ColorFile::Values(v),
            None => format::ColorFile::from(arr(rgb)),
        };
    let camera = match s.camera {
        Camera::Perspective { position } => format::CameraFile {
            position: Some(arr(position)),
            direction: None,
        },
        Camera::Orthographic { direction } => format::CameraFile {
            position: None,
            direction: Some(arr(direction)),
        },
    };
    let materials = s
        .materials
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let of = |f: fn(&super::SpectralMaterial) -> &Vec<f64>| {
                move |sp: &super::SpectralScene| sp.materials.get(i).map(|m| f(m).clone())
            };
            // A field the material's lobes do not read is written only
            // where it is not the default, so that validation sees it (as
            // it would in a file) rather than it being dropped; the
            // Lambert default is left out, so that a scene without the new
            // lobes reads as it did before they came.
            let d = super::Material::default();
            let ggx = s.specular_model == format::SpecularModel::Ggx;
            let principled = m.diffuse_model == format::DiffuseModel::Principled;
            let fresnel = m.fresnel == format::Fresnel::Principled;
            let when = |used: bool, differs: bool| used || differs;
            MaterialFile {
                diffuse: Some(colour(m.diffuse, &of(|m| &m.diffuse))),
                specular: Some(colour(m.specular, &of(|m| &m.specular))),
                exponent: when(!ggx, m.exponent != d.exponent).then_some(m.exponent),
                ka: Some(m.ka),
                kd: Some(m.kd),
                ks: Some(m.ks),
                ambient: Some(colour(m.ambient, &of(|m| &m.ambient))),
                roughness: when(ggx || principled, m.roughness != d.roughness)
                    .then_some(m.roughness),
                diffuse_model: (m.diffuse_model != d.diffuse_model).then_some(m.diffuse_model),
                fresnel: when(ggx, m.fresnel != d.fresnel).then_some(m.fresnel),
                // (A spectral scene's RGB `f0` is its spectrum's sRGB, not
                // the default's numbers, so only where it is read.)
                f0: fresnel.then(|| colour(m.f0, &of(|m| &m.f0))),
                ior: when(fresnel, m.ior != d.ior).then_some(m.ior),
                principled: None,
            }
        })
        .collect();
    let lights = s
        .lights
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let mut out = LightFile {
                kind: LightType::Point,
                position: None,
                direction: None,
                cone_angle: None,
                exponent: None,
                color: Some(colour(l.color, &|sp| sp.lights.get(i).cloned())),
                luminance: None,
                chroma: None,
                intensity: Some(1.0),
                range: l.range,
                falloff: None,
            };
            match l.kind {
                LightKind::Point { position } => {
                    out.position = Some(arr(position));
                    out.falloff = Some(l.falloff);
                }
                LightKind::Directional { direction } => {
                    out.kind = LightType::Directional;
                    out.direction = Some(arr(direction));
                }
                LightKind::Spot {
                    position,
                    direction,
                    cone_angle_deg,
                    exponent,
                } => {
                    out.kind = LightType::Spot;
                    out.position = Some(arr(position));
                    out.direction = Some(arr(direction));
                    out.cone_angle = Some(cone_angle_deg);
                    out.exponent = Some(exponent);
                    out.falloff = Some(l.falloff);
                }
            }
            out
        })
        .collect();
    let gbuffer = match &s.gbuffer {
        GBufferSource::Exr {
            path,
            layer,
            colors,
        } => GBufferFile {
            exr: Some(path.display().to_string()),
            layer: layer.clone(),
            procedural: None,
            colors: Some(*colors),
        },
        GBufferSource::Procedural(p) => GBufferFile {
            exr: None,
            layer: None,
            colors: None,
            procedural: Some(ProceduralFile {
                preset: p.preset,
                width: Some(p.width),
                height: Some(p.height),
                look_at: Some(arr(p.look_at)),
                fov_deg: Some(p.fov_deg),
                view_height: Some(p.view_height),
                center: Some(arr(p.center)),
            }),
        },
    };
    SceneFile {
        spectral: spectral.map(|sp| format::SpectralFile {
            start_nm: sp.wavelengths.start_nm,
            end_nm: sp.wavelengths.end_nm(),
            step_nm: sp.wavelengths.step_nm,
        }),
        camera,
        ambient: Some(colour(s.ambient, &|sp| Some(sp.ambient.clone()))),
        background: Some(colour(s.background, &|sp| Some(sp.background.clone()))),
        specular_model: Some(s.specular_model),
        materials,
        lights,
        light_sets: Vec::new(),
        gbuffer,
    }
}
