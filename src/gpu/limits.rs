//! What a frame needs of the device's limits, decided before anything is
//! generated or uploaded: whether its lights (and a spectral frame's light
//! spectra) fit a texel buffer, and how many rows a band may have.

use std::path::Path;

use super::adapter::DeviceInfo;
use super::options::RenderOptions;
use super::pack::lights::light_texels;
use super::pack::spectral::texels_per_spectrum;
use super::types::{GpuAov, GpuPixel, GpuSums, INTERLEAVE, TEXEL_BYTES, TILE};
use crate::error::human_bytes;
use crate::error::{Error, Result};
use crate::scene::Scene;
use crate::scene::format::{LightSetKind, LightType, SceneFile};
use crate::spectral::Wavelengths;

/// The most bytes one band's largest buffer may take.
pub const BAND_BYTES_CAP: u64 = 128 << 20;

/// Light counts at or below this fit every device: Vulkan guarantees a
/// maxTexelBufferElements of at least 65536, and a light takes at most
/// three texels (and at most 16 of spectrum, for 64 bands).
pub const LIGHTS_THAT_ALWAYS_FIT: u64 = 65536 / 16 - 8;

/// A frame's lights by kind, and its spectral bands: what its light
/// buffers need of the device.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LightCounts {
    pub points: u64,
    pub spots: u64,
    pub directional: u64,
    /// The bands of a spectral frame, whose lights also take a spectrum
    /// each.
    pub bands: Option<Wavelengths>,
}

impl LightCounts {
    /// The lights of a scene.
    pub fn of_scene(scene: &Scene) -> LightCounts {
        use crate::scene::LightKind;
        let mut counts = LightCounts {
            bands: scene.spectral.as_ref().map(|s| s.wavelengths),
            ..LightCounts::default()
        };
        for l in &scene.lights {
            *match l.kind {
                LightKind::Point { .. } => &mut counts.points,
                LightKind::Spot { .. } => &mut counts.spots,
                LightKind::Directional { .. } => &mut counts.directional,
            } += 1;
        }
        counts
    }

    /// The lights a scene file asks for, explicit and generated, counted
    /// before any light set is generated. (Wavelengths the file gets wrong are
    /// left to validation, which reports them.)
    pub fn of_file(file: &SceneFile) -> LightCounts {
        let mut counts = LightCounts {
            bands: file
                .spectral
                .and_then(|s| Wavelengths::new(s.start_nm, s.end_nm, s.step_nm).ok()),
            ..LightCounts::default()
        };
        for l in &file.lights {
            *match l.kind {
                LightType::Point => &mut counts.points,
                LightType::Spot => &mut counts.spots,
                LightType::Directional => &mut counts.directional,
            } += 1;
        }
        for s in &file.light_sets {
            *match s.kind {
                LightSetKind::Point => &mut counts.points,
                LightSetKind::Spot => &mut counts.spots,
            } += s.count.min(crate::scene::MAX_SET_COUNT);
        }
        counts
    }

    /// All the lights.
    pub fn total(&self) -> u64 {
        self.points + self.spots + self.directional
    }

    /// Checks that the lights, and their spectra, fit the device's texel
    /// buffers; the error gives the limit and how many lights would fit.
    pub fn check(&self, info: &DeviceInfo) -> Result<()> {
        let texels = light_texels(self.points, self.spots, self.directional);
        let limit = info.max_texel_buffer_elements;
        if texels > limit {
            return Err(Error::limit(
                format!(
                    "{} lights need {texels} texels ({}) for the light buffer, more than the \
                     device's maxTexelBufferElements of {limit} (at most {} point lights)",
                    self.total(),
                    human_bytes(texels * TEXEL_BYTES),
                    limit.saturating_sub(light_texels(0, 0, 0)) / 2
                ),
                texels,
                limit,
            ));
        }
        if let Some(bands) = &self.bands {
            let per_light = texels_per_spectrum(bands) as u64;
            let texels = self.total().saturating_mul(per_light);
            if texels > limit {
                return Err(Error::limit(
                    format!(
                        "{} lights' spectra of {} bands need {texels} texels, more than the \
                         device's maxTexelBufferElements of {limit} (at most {} lights at \
                         these bands)",
                        self.total(),
                        bands.count,
                        limit / per_light
                    ),
                    texels,
                    limit,
                ));
            }
        }
        Ok(())
    }
}

/// Checks the lights a scene file asks for against the device (`info`,
/// asked for only when the count is past what every device holds), before
/// the scene is loaded and its light sets generated. A file that cannot be
/// read or parsed passes: loading it reports why.
pub fn check_scene_file_lights(
    path: &Path,
    info: impl FnOnce() -> Result<DeviceInfo>,
) -> Result<()> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(());
    };
    let label = path.display().to_string();
    let Ok(file) = crate::scene::parse_file(&text, &label) else {
        return Ok(());
    };
    let counts = LightCounts::of_file(&file);
    if counts.total() <= LIGHTS_THAT_ALWAYS_FIT {
        return Ok(());
    }
    counts.check(&info()?).map_err(|e| match e {
        Error::DeviceLimit {
            message,
            needed,
            limit,
        } => Error::limit(
            format!("{label}: lights and light_sets: {message}"),
            needed,
            limit,
        ),
        other => other,
    })
}

/// Rows per band for a frame `width` wide whose spectra take
/// `spectrum_texels` texels (0: RGB), within the device's limits and
/// `options.band_rows`.
pub fn band_rows(
    info: &DeviceInfo,
    width: u32,
    height: u32,
    options: &RenderOptions,
    spectrum_texels: u32,
    partial_spectra: u32,
) -> u32 {
    // The largest per-pixel buffers: the G-buffer and the partial sums
    // (32 bytes), and the AOVs (48) when asked for.
    let per_pixel = if options.aovs {
        std::mem::size_of::<GpuAov>()
    } else {
        std::mem::size_of::<GpuPixel>().max(std::mem::size_of::<GpuSums>())
    } as u64;
    // A spectral band's partial sums: `partial_spectra` spectra of
    // `spectrum_texels` (the diffuse and specular sums, and the
    // Principled Fresnel's where a material has it).
    let per_pixel = per_pixel.max(partial_spectra as u64 * spectrum_texels as u64 * TEXEL_BYTES);
    let cap = info.max_storage_buffer_range.min(BAND_BYTES_CAP);
    let rows = (cap / (per_pixel * width as u64)).max(1) as u32;
    // A band's tiles, rounded up to whole INTERLEAVE runs, are one
    // dispatch's workgroups: within maxComputeWorkGroupCount[0]
    // (65535 on most devices: a 16384-wide band is at most 248 rows).
    let groups = info.max_compute_workgroup_count[0] / INTERLEAVE * INTERLEAVE;
    let tile_rows = (groups / width.div_ceil(TILE)).max(1);
    let rows = rows.min(tile_rows * TILE);
    let rows = options.band_rows.map_or(rows, |r| r.clamp(1, rows));
    rows.min(height)
}
