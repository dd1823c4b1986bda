//! A frame's materials and push constants, and a band's pixels and
//! per-pixel colours, as the shader reads them.

use bytemuck::Zeroable;
use rayon::prelude::*;

use super::lights::f3;
use crate::gbuffer::GBuffer;
use crate::gpu::types::{
    CAMERA_ORTHOGRAPHIC, CAMERA_PERSPECTIVE, EMPTY_MATERIAL, EMPTY_NORMAL_LENGTH, FLAG_ALBEDO,
    FLAG_GLOSS, GpuMaterial, GpuPixel, ShadeConstants, Texel,
};
use crate::scene::{Camera, DiffuseModel, Fresnel, GGX_MIN_ALPHA_SQ, Material, Scene};

/// Pixels packed per parallel task.
const CHUNK: usize = 1 << 14;

impl GpuMaterial {
    pub fn pack(m: &Material, scene_ambient: glam::DVec3) -> GpuMaterial {
        let alpha = m.roughness * m.roughness;
        let alpha_sq = alpha * alpha;
        let fresnel = m.fresnel == Fresnel::Principled;
        let f0 = fresnel_dielectric_normal(m.ior);
        GpuMaterial {
            kd_diffuse: f3(m.kd * m.diffuse),
            exponent: m.exponent as f32,
            ks_specular: f3(m.ks * m.specular),
            kd: m.kd as f32,
            ka_ambient: f3(m.ka * (scene_ambient * m.ambient)),
            ks: m.ks as f32,
            f0: if fresnel { f3(m.f0) } else { [1.0; 3] },
            alpha_sq: if alpha_sq <= GGX_MIN_ALPHA_SQ {
                0.0
            } else {
                alpha_sq as f32
            },
            eta_sq_minus_1: (m.ior * m.ior - 1.0) as f32,
            fresnel_f0: f0 as f32,
            fresnel_scale: (1.0 / (1.0 - f0)) as f32,
            diffuse_roughness: match m.diffuse_model {
                DiffuseModel::Principled => m.roughness as f32,
                _ => -1.0,
            },
        }
    }
}

/// The dielectric Fresnel reflectance at normal incidence, `((η - 1) / (η
/// + 1))²`: what Cycles' `fresnel_dielectric_cos(1, η)` is.
fn fresnel_dielectric_normal(eta: f64) -> f64 {
    ((eta - 1.0) / (eta + 1.0)).powi(2)
}

/// The scene's materials, in material-ID order.
pub fn materials(scene: &Scene) -> Vec<GpuMaterial> {
    scene
        .materials
        .iter()
        .map(|m| GpuMaterial::pack(m, scene.ambient))
        .collect()
}

impl GpuPixel {
    /// Pixels `start..start + out.len()` of a G-buffer, written into `out`
    /// (in parallel); an empty pixel's material is `EMPTY_MATERIAL`, the
    /// mark device culling reads (by [`GBuffer::is_empty_pixel`]'s test).
    pub fn pack_into(g: &GBuffer, start: usize, out: &mut [GpuPixel]) {
        out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, out)| {
            let from = start + c * CHUNK;
            let to = from + out.len();
            for (((o, p), n), m) in out
                .iter_mut()
                .zip(&g.position[from..to])
                .zip(&g.normal[from..to])
                .zip(&g.material[from..to])
            {
                let [x, y, z] = *n;
                let empty = (x * x + y * y + z * z).sqrt() < EMPTY_NORMAL_LENGTH;
                *o = GpuPixel {
                    position: *p,
                    material: if empty { EMPTY_MATERIAL } else { *m },
                    normal: *n,
                    pad0: 0,
                };
            }
        });
    }
}

/// Which per-pixel colours the G-buffer has (`FLAG_ALBEDO`, `FLAG_GLOSS`).
pub fn color_flags(g: &GBuffer) -> u32 {
    let albedo = if g.albedo.is_some() { FLAG_ALBEDO } else { 0 };
    let gloss = if g.gloss.is_some() { FLAG_GLOSS } else { 0 };
    albedo | gloss
}

/// Pixels `start..` of the G-buffer's per-pixel colours, two texels a
/// pixel (diffuse, specular; zero for the one it lacks), written into
/// `out` (in parallel).
pub fn pixel_colors_into(g: &GBuffer, start: usize, out: &mut [Texel]) {
    out.par_chunks_mut(2).enumerate().for_each(|(k, pair)| {
        let i = start + k;
        let rgb = |c: &Option<Vec<[f32; 3]>>| {
            c.as_ref()
                .map_or([0.0; 4], |c| [c[i][0], c[i][1], c[i][2], 0.0])
        };
        pair[0] = rgb(&g.albedo);
        pair[1] = rgb(&g.gloss);
    });
}

impl ShadeConstants {
    /// Everything except the band and the window, which are set per dispatch,
    /// and the light runs, set from the frame's culling choice.
    pub fn for_scene(scene: &Scene, width: u32) -> ShadeConstants {
        let (camera, camera_kind) = match scene.camera {
            Camera::Perspective { position } => (f3(position), CAMERA_PERSPECTIVE),
            Camera::Orthographic { direction } => (f3(-direction), CAMERA_ORTHOGRAPHIC),
        };
        ShadeConstants {
            camera,
            camera_kind,
            background: f3(scene.background),
            width,
            material_count: scene.materials.len() as u32,
            ..ShadeConstants::zeroed()
        }
    }
}
