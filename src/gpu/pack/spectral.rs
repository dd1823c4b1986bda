//! A spectral frame's data (docs/spectral.md, "On the GPU"): every
//! spectrum as texels of four bands, the lights' spectra indexed by a row
//! number that a light's record carries in place of its colour, and the
//! frame's constants in the rows `shade.comp` reads them from (`SD_*`).

use std::borrow::Cow;

use glam::DVec3;

use crate::gpu::types::{
    SD_BACKGROUND, SD_CMF, SD_MATERIALS, SD_ROWS_PER_MATERIAL, SD_SMITS, Texel,
};
use crate::scene::{Light, Scene, SpectralScene};
use crate::spectral::{Observer, Wavelengths, smits_basis_at};

/// Texels of four bands a spectrum at `bands` takes.
pub fn texels_per_spectrum(bands: &Wavelengths) -> u32 {
    bands.count.div_ceil(4)
}

/// Texels of four bands a spectrum of `scene` takes (0: an RGB scene).
pub fn spectrum_texels(scene: &Scene) -> u32 {
    scene
        .spectral
        .as_ref()
        .map_or(0, |s| texels_per_spectrum(&s.wavelengths))
}

/// The lights as the GPU packs them: a spectral scene's carry the index
/// of their spectrum in place of a colour (`color.x`; exact in f32 for
/// the light counts allowed, below 2^24).
pub fn lights_by_spectrum_row(scene: &Scene) -> Cow<'_, [Light]> {
    if scene.spectral.is_none() {
        return Cow::Borrowed(&scene.lights);
    }
    scene
        .lights
        .iter()
        .enumerate()
        .map(|(k, l)| Light {
            color: DVec3::new(k as f64, 0.0, 0.0),
            ..*l
        })
        .collect()
}

/// Spectra as texels of four bands, `t` texels each (the last padded with
/// zeros).
pub fn texels<'a>(spectra: impl Iterator<Item = &'a [f64]>, t: usize) -> Vec<Texel> {
    let mut out = Vec::new();
    for s in spectra {
        for k in 0..t {
            let at = |b: usize| s.get(4 * k + b).map_or(0.0, |&v| v as f32);
            out.push([at(0), at(1), at(2), at(3)]);
        }
    }
    out
}

/// The lights' spectra, one row of `t` texels each, in light order.
pub fn light_spectra(spectral: &SpectralScene, t: usize) -> Vec<Texel> {
    texels(spectral.lights.iter().map(|l| &l[..]), t)
}

/// The frame's spectral constants, `t` texels a row, in the rows of
/// `SD_*`: x̄, ȳ, z̄ band weights, Smits' seven basis spectra, the
/// background, then per material `k_d C_d`, `k_s C_s` and `k_a (C_a o I_a)`.
pub fn constants(scene: &Scene, spectral: &SpectralScene, t: usize) -> Vec<Texel> {
    let bands = &spectral.wavelengths;
    let observer = Observer::new(bands);
    let count = SD_MATERIALS + SD_ROWS_PER_MATERIAL * scene.materials.len() as u32;
    let mut rows: Vec<Vec<f64>> = vec![Vec::new(); count as usize];
    let mut set = |row: u32, values: Vec<f64>| rows[row as usize] = values;
    for c in 0..3 {
        set(
            SD_CMF + c,
            observer.weights.iter().map(|w| w[c as usize]).collect(),
        );
    }
    for b in 0..7 {
        set(
            SD_SMITS + b,
            bands.sample(|nm| smits_basis_at(b as usize, nm)),
        );
    }
    set(SD_BACKGROUND, spectral.background.clone());
    for (k, (m, s)) in scene.materials.iter().zip(&spectral.materials).enumerate() {
        let row = SD_MATERIALS + SD_ROWS_PER_MATERIAL * k as u32;
        let scaled = |v: &[f64], k: f64| v.iter().map(|x| x * k).collect::<Vec<f64>>();
        set(row, scaled(&s.diffuse, m.kd));
        set(row + 1, scaled(&s.specular, m.ks));
        let ambient = s.ambient.iter().zip(&spectral.ambient);
        set(row + 2, ambient.map(|(a, i)| m.ka * a * i).collect());
        let fresnel = m.fresnel == crate::scene::Fresnel::Principled;
        set(
            row + 3,
            if fresnel {
                s.f0.clone()
            } else {
                bands.flat(1.0)
            },
        );
    }
    texels(rows.iter().map(|r| &r[..]), t)
}
