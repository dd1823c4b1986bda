//! The checks both renderers run on their inputs before shading: the GPU
//! path ([`GpuShader::render`](crate::GpuShader::render)) and the oracle
//! ([`render_oracle`](crate::render_oracle)) take the same scenes and
//! G-buffers and refuse the same ones, with the same errors. A scene from
//! a file or [`Scene::validated`] passes the scene's half by construction;
//! a scene or G-buffer built or changed in code may not.

use crate::error::{Error, Result};
use crate::gbuffer::GBuffer;
use crate::scene::Scene;

/// What both renderers rely on, checked: at least one material, a
/// spectral scene's spectra one per light and material at its bands,
/// G-buffer arrays of `width × height`, finite values, and a material for
/// every covered pixel.
pub fn check(scene: &Scene, g: &GBuffer) -> Result<()> {
    check_scene(scene)?;
    g.check("the G-buffer", scene.materials.len())
}

/// The scene's half of [`check`]: what a frame read band by band checks
/// before its first band (each band's pixels are checked as they come).
pub fn check_scene(scene: &Scene) -> Result<()> {
    if scene.materials.is_empty() {
        return Err(Error::input(
            &scene.label,
            "materials",
            "at least one material is needed",
        ));
    }
    if let Some(s) = &scene.spectral {
        let n = s.wavelengths.count as usize;
        let lengths = [s.ambient.len(), s.background.len()]
            .into_iter()
            .chain(s.lights.iter().map(Vec::len))
            .chain(
                s.materials
                    .iter()
                    .flat_map(|m| [m.diffuse.len(), m.specular.len(), m.ambient.len()]),
            );
        if s.lights.len() != scene.lights.len()
            || s.materials.len() != scene.materials.len()
            || lengths.into_iter().any(|l| l != n)
        {
            return Err(Error::input(
                &scene.label,
                "spectral",
                format!(
                    "the spectra must match the scene: one per light ({} for {}) and per \
                     material ({} for {}), {n} bands each",
                    s.lights.len(),
                    scene.lights.len(),
                    s.materials.len(),
                    scene.materials.len()
                ),
            ));
        }
        if scene.lights.len() >= 1 << 24 {
            return Err(Error::input(
                &scene.label,
                "lights",
                "a spectral scene may have at most 16,777,215 lights",
            ));
        }
    }
    Ok(())
}
