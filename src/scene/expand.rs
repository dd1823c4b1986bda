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
pub(super) fn to_file(s: &Scene) -> SceneFile {
    let arr = |v: DVec3| v.to_array();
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
        .map(|m| MaterialFile {
            diffuse: Some(arr(m.diffuse)),
            specular: Some(arr(m.specular)),
            exponent: Some(m.exponent),
            ka: Some(m.ka),
            kd: Some(m.kd),
            ks: Some(m.ks),
            ambient: Some(arr(m.ambient)),
        })
        .collect();
    let lights = s
        .lights
        .iter()
        .map(|l| {
            let mut out = LightFile {
                kind: LightType::Point,
                position: None,
                direction: None,
                cone_angle: None,
                exponent: None,
                color: Some(arr(l.color)),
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
        camera,
        ambient: Some(arr(s.ambient)),
        background: Some(arr(s.background)),
        specular_model: Some(s.specular_model),
        materials,
        lights,
        light_sets: Vec::new(),
        gbuffer,
    }
}
