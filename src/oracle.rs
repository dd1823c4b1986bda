//! The CPU oracle: docs/model.md written out plainly in f64.
//!
//! It shares nothing with the GPU path but the validated scene types (and
//! the band loop's inputs and outputs: G-buffer bands in, shaded bands
//! out), so a mistake in the shader or in the GPU data layout cannot hide
//! in both. It is written for reading, not speed; rows are shaded in
//! parallel.

use std::ops::Range;

use glam::DVec3;
use rayon::prelude::*;

use crate::cancel::CancelToken;
use crate::error::Result;
use crate::gbuffer::{GBuffer, GBufferBands, take_band};
use crate::gpu::{FrameStats, RenderOptions, RenderProgress};
use crate::image::{Aovs, BandLayout, BandSink, FrameBands, Rendered, SpectralImage};
use crate::scene::{
    Camera, DiffuseModel, Falloff, Fresnel, GGX_MIN_ALPHA_SQ, Light, LightKind, Material, Scene,
    SpectralScene, SpecularModel,
};

/// One pixel's result, split as docs/model.md's AOVs.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PixelShade {
    pub ambient: DVec3,
    pub diffuse: DVec3,
    pub specular: DVec3,
    pub lightcount: u32,
}

impl PixelShade {
    pub fn total(&self) -> DVec3 {
        self.ambient + self.diffuse + self.specular
    }
}

/// `x^n` with `x^0 = 1` (also for `x = 0`).
fn pow0(x: f64, n: f64) -> f64 {
    if n == 0.0 { 1.0 } else { x.powf(n) }
}

fn saturate(x: f64) -> f64 {
    x.clamp(0.0, 1.0)
}

/// The view vector `v` at `p`.
pub fn view_vector(camera: &Camera, p: DVec3) -> DVec3 {
    match *camera {
        Camera::Perspective { position } => (position - p).normalize(),
        Camera::Orthographic { direction } => -direction.normalize(),
    }
}

/// The direction `u` in which light `light` arrives at `p`, and its
/// distance (infinite for a directional light); `None` at the light itself,
/// where the direction is undefined.
fn incidence(light: &Light, p: DVec3) -> Option<(DVec3, f64)> {
    match light.kind {
        LightKind::Directional { direction } => Some((direction, f64::INFINITY)),
        LightKind::Point { position } | LightKind::Spot { position, .. } => {
            let d = p - position;
            let dist = d.length();
            (dist != 0.0).then(|| (d / dist, dist))
        }
    }
}

/// What a light does at a surface point, the same for every colour channel
/// or band: its weight `s·a`, the diffuse factor (`n·l`, times the
/// Principled diffuse's where the material has it), the specular factor
/// (Phong's or Blinn-Phong's power, or GGX's microfacet term) and the
/// Principled Fresnel's interpolant `F_H` (0 without it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightGeometry {
    pub weight: f64,
    pub diffuse: f64,
    pub specular: f64,
    pub fresnel: f64,
}

impl LightGeometry {
    /// The specular colour factor `F` at `f0` (1 without a Fresnel).
    pub fn fresnel_color(&self, f0: f64) -> f64 {
        f0 * (1.0 - self.fresnel) + self.fresnel
    }
}

/// The geometry of a light at a surface point, or `None` where the light
/// adds nothing (`s·a = 0` or `ndotl ≤ 0`).
pub fn light_geometry(
    light: &Light,
    material: &Material,
    model: SpecularModel,
    p: DVec3,
    n: DVec3,
    v: DVec3,
) -> Option<LightGeometry> {
    let (u, dist) = incidence(light, p)?;

    let s = match light.kind {
        LightKind::Spot {
            direction,
            cone_angle_deg,
            exponent,
            ..
        } => {
            let cos_phi = u.dot(direction);
            if cos_phi < (cone_angle_deg.to_radians() / 2.0).cos() {
                0.0
            } else {
                pow0(cos_phi.max(0.0), exponent)
            }
        }
        _ => 1.0,
    };

    let a = match light.kind {
        LightKind::Directional { .. } => 1.0,
        _ => {
            let f = match light.falloff {
                Falloff::None => 1.0,
                Falloff::InverseSquare => 1.0 / (dist * dist).max(1e-4),
            };
            let w = match light.range {
                None => 1.0,
                Some(r) => saturate(1.0 - (dist / r).powi(4)).powi(2),
            };
            f * w
        }
    };

    if s * a <= 0.0 {
        return None;
    }
    let ndotl = -u.dot(n);
    if ndotl <= 0.0 {
        return None;
    }
    let l = -u;
    let diffuse = match material.diffuse_model {
        DiffuseModel::Lambert => ndotl,
        DiffuseModel::Principled => ndotl * principled_diffuse(material.roughness, n, v, l),
    };
    let mut fresnel = 0.0;
    let specular = match model {
        SpecularModel::Phong => {
            let r = u - 2.0 * u.dot(n) * n;
            pow0(r.dot(v).max(0.0), material.exponent)
        }
        SpecularModel::Blinn => {
            let h = (v - u).normalize();
            pow0(n.dot(h).max(0.0), material.exponent)
        }
        SpecularModel::Ggx => {
            if material.fresnel == Fresnel::Principled {
                fresnel = principled_fresnel(material.ior, l, (l + v).normalize());
            }
            ggx(material.roughness, n, v, l)
        }
    };
    Some(LightGeometry {
        weight: s * a,
        diffuse,
        specular,
        fresnel,
    })
}

/// GGX in vkshade's units: π times Cycles 3.4's single-scatter eval
/// (`bsdf_microfacet_ggx_eval_reflect`), `D G1(n·v) G1(n·l) / (4 n·v)`,
/// which has the cosine `n·l` in it already. 0 where `n·v ≤ 0` and where
/// `α² ≤ 1e-7`, as in Cycles.
fn ggx(roughness: f64, n: DVec3, v: DVec3, l: DVec3) -> f64 {
    let alpha = roughness * roughness;
    let a2 = alpha * alpha;
    let (ndotv, ndotl) = (n.dot(v), n.dot(l));
    if a2 <= GGX_MIN_ALPHA_SQ || ndotv <= 0.0 || ndotl <= 0.0 {
        return 0.0;
    }
    let c = n.dot((l + v).normalize());
    let d = a2 / (std::f64::consts::PI * (1.0 + (a2 - 1.0) * c * c).powi(2));
    let g1 = |x: f64| 2.0 / (1.0 + (1.0 + a2 * (1.0 - x * x) / (x * x)).sqrt());
    std::f64::consts::PI * d * g1(ndotv) * g1(ndotl) / (4.0 * ndotv)
}

/// The unpolarised Fresnel reflectance of a dielectric of relative index
/// `eta` at incidence cosine `c` (Cycles' `fresnel_dielectric_cos`).
fn fresnel_dielectric(c: f64, eta: f64) -> f64 {
    let g2 = eta * eta - 1.0 + c * c;
    if g2 <= 0.0 {
        return 1.0; // total internal reflection
    }
    let g = g2.sqrt();
    let a = (g - c) / (g + c);
    let b = (c * (g + c) - 1.0) / (c * (g - c) + 1.0);
    0.5 * a * a * (1.0 + b * b)
}

/// The Principled Fresnel's interpolant `F_H` (Cycles 3.4's
/// `interpolate_fresnel_color`): the dielectric Fresnel at `l·h`,
/// renormalised from its value at normal incidence to 1.
fn principled_fresnel(ior: f64, l: DVec3, h: DVec3) -> f64 {
    let f0 = fresnel_dielectric(1.0, ior);
    (fresnel_dielectric(l.dot(h), ior) - f0) / (1.0 - f0)
}

/// The Principled diffuse over Lambert (Cycles 3.4's
/// `bsdf_principled_diffuse_compute_brdf`): Burley's grazing darkening
/// and the retro-reflection that grows with roughness.
fn principled_diffuse(roughness: f64, n: DVec3, v: DVec3, l: DVec3) -> f64 {
    let schlick = |x: f64| saturate(1.0 - x).powi(5);
    let (fl, fv) = (schlick(n.dot(l)), schlick(n.dot(v)));
    let f_lambert = (1.0 - 0.5 * fv) * (1.0 - 0.5 * fl);
    let rr = roughness * (l.dot(v) + 1.0);
    let f_retro = rr * (fl + fv + fl * fv * (rr - 1.0));
    f_lambert + f_retro
}

/// One light's `(k_d·I_d, k_s·I_s)` at a surface point, or `None` where it
/// adds nothing (`s·a = 0` or `ndotl ≤ 0`).
pub fn light_contribution(
    light: &Light,
    material: &Material,
    model: SpecularModel,
    p: DVec3,
    n: DVec3,
    v: DVec3,
) -> Option<(DVec3, DVec3)> {
    let g = light_geometry(light, material, model, p, n, v)?;
    let c_in = light.color * g.weight;
    let f = match material.fresnel {
        Fresnel::Principled => material.f0.map(|f0| g.fresnel_color(f0)),
        _ => DVec3::ONE,
    };
    let i_d = g.diffuse * (c_in * material.diffuse);
    let i_s = g.specular * (c_in * material.specular * f);
    Some((material.kd * i_d, material.ks * i_s))
}

/// The per-pixel colours of a G-buffer pixel, where it has them: they take
/// the place of the material's `diffuse` and `specular`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PixelColors {
    pub diffuse: Option<DVec3>,
    pub specular: Option<DVec3>,
}

impl PixelColors {
    /// Pixel `i`'s colours in `g`.
    pub fn of(g: &GBuffer, i: usize) -> PixelColors {
        let at = |c: &Option<Vec<[f32; 3]>>| c.as_ref().map(|c| DVec3::from(c[i].map(f64::from)));
        PixelColors {
            diffuse: at(&g.albedo),
            specular: at(&g.gloss),
        }
    }
}

/// Shades one covered pixel.
pub fn shade_pixel(
    scene: &Scene,
    p: DVec3,
    n_raw: DVec3,
    material_id: u32,
    colors: PixelColors,
) -> PixelShade {
    let n = n_raw.normalize();
    let mut material = scene.materials[material_id as usize];
    material.diffuse = colors.diffuse.unwrap_or(material.diffuse);
    material.specular = colors.specular.unwrap_or(material.specular);
    let m = &material;
    let v = view_vector(&scene.camera, p);
    let mut out = PixelShade {
        ambient: m.ka * (scene.ambient * m.ambient),
        ..PixelShade::default()
    };
    for light in &scene.lights {
        if let Some((d, s)) = light_contribution(light, m, scene.specular_model, p, n, v) {
            out.diffuse += d;
            out.specular += s;
            out.lightcount += 1;
        }
    }
    out
}

/// One covered pixel of a spectral scene, per band, split as the AOVs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SpectralShade {
    pub ambient: Vec<f64>,
    pub diffuse: Vec<f64>,
    pub specular: Vec<f64>,
    pub lightcount: u32,
}

/// Shades one covered pixel of a spectral scene: each light's geometry
/// once, applied to every band (docs/spectral.md).
pub fn shade_pixel_spectral<'a>(
    scene: &Scene,
    spectral: &'a SpectralScene,
    p: DVec3,
    n_raw: DVec3,
    material_id: u32,
    colors: PixelColors,
) -> SpectralShade {
    let bands = &spectral.wavelengths;
    let n = n_raw.normalize();
    let material = &scene.materials[material_id as usize];
    let spectra = &spectral.materials[material_id as usize];
    // Per-pixel colours are RGB, upsampled by Smits' method; otherwise the
    // material's own spectra, borrowed.
    use std::borrow::Cow;
    let own = |c: Option<DVec3>, material: &'a [f64]| -> Cow<'a, [f64]> {
        c.map_or(Cow::Borrowed(material), |c| {
            Cow::Owned(crate::spectral::smits(c, bands))
        })
    };
    let diffuse = own(colors.diffuse, &spectra.diffuse);
    let specular = own(colors.specular, &spectra.specular);
    let v = view_vector(&scene.camera, p);
    let count = bands.count as usize;
    let (mut sum_d, mut sum_s) = (vec![0.0; count], vec![0.0; count]);
    let mut lightcount = 0;
    for (light, c_l) in scene.lights.iter().zip(&spectral.lights) {
        let Some(g) = light_geometry(light, material, scene.specular_model, p, n, v) else {
            continue;
        };
        lightcount += 1;
        let fresnel = material.fresnel == Fresnel::Principled;
        for b in 0..count {
            let c_in = c_l[b] * g.weight;
            let f = if fresnel {
                g.fresnel_color(spectra.f0[b])
            } else {
                1.0
            };
            sum_d[b] += g.diffuse * c_in;
            sum_s[b] += g.specular * f * c_in;
        }
    }
    SpectralShade {
        ambient: (0..count)
            .map(|b| material.ka * spectral.ambient[b] * spectra.ambient[b])
            .collect(),
        diffuse: (0..count)
            .map(|b| material.kd * diffuse[b] * sum_d[b])
            .collect(),
        specular: (0..count)
            .map(|b| material.ks * specular[b] * sum_s[b])
            .collect(),
        lightcount,
    }
}

/// Shades a whole G-buffer; `aovs` keeps the separated components. The
/// inputs are checked as the GPU path checks them (the same errors). It
/// is [`render_oracle_bands`] gathering the frame.
pub fn render_oracle(scene: &Scene, g: &GBuffer, aovs: bool) -> Result<Rendered> {
    let options = RenderOptions {
        aovs,
        ..RenderOptions::default()
    };
    let layout = BandLayout {
        aovs,
        spectrum: scene.spectral.as_ref().map(|s| s.wavelengths.centres()),
    };
    let mut frame = FrameBands::new(g.width, &layout);
    render_oracle_bands(scene, &mut &*g, &mut frame, &options)?;
    Ok(frame.image)
}

/// Pixels the oracle shades a band at a time by default: a 1080p frame
/// is two bands.
const BAND_PIXELS: u64 = 1 << 20;

/// Shades the frame `source` gives, band by band, and hands each band's
/// rows to `sink`, as [`GpuShader::render_bands`](crate::GpuShader::render_bands)
/// does on a device: the scene is checked first, each band's pixels as
/// they come. Of `options` it takes `aovs`, `band_rows`, `cancel` (looked
/// at before each row) and `progress` (told after each band); the stats it
/// returns count bands and light evaluations.
pub fn render_oracle_bands(
    scene: &Scene,
    source: &mut dyn GBufferBands,
    sink: &mut dyn BandSink,
    options: &RenderOptions,
) -> Result<FrameStats> {
    crate::inputs::check_scene(scene)?;
    let (width, height) = source.size();
    let label = source.label().to_string();
    crate::gbuffer::check_size(&label, width, height)?;
    let rows = options
        .band_rows
        .unwrap_or((BAND_PIXELS / width as u64).max(1).min(height as u64) as u32)
        .clamp(1, height);
    let mut stats = FrameStats {
        band_rows: rows,
        ..FrameStats::default()
    };
    let mut progress = RenderProgress {
        band: 0,
        bands: height.div_ceil(rows),
        window: 1,
        windows: 1,
        first_pass: None,
    };
    let mut checked = false;
    for y0 in (0..height).step_by(rows as usize) {
        crate::cancel::check(options.cancel.as_ref())?;
        let n = rows.min(height - y0);
        let pixels = take_band(
            source,
            (width, height),
            (y0, n),
            scene.materials.len(),
            &mut checked,
        )?;
        let first = pixels.first_row(y0);
        let g = pixels.gbuffer();
        let cancel = options.cancel.as_ref();
        let image = shade_checked(scene, g, first..first + n, options.aovs, cancel);
        // Rows after a cancel are left unshaded: the band is not handed on.
        crate::cancel::check(cancel)?;
        let covered = image.covered_pixels() as u64;
        drop(pixels);
        sink.band_owned(y0, image)?;
        stats.bands += 1;
        stats.light_evaluations += covered * scene.lights.len() as u64;
        progress.band += 1;
        if let Some(hook) = &options.progress {
            hook(&progress);
        }
    }
    stats.effective_evaluations = stats.light_evaluations;
    Ok(stats)
}

/// Shades rows `rows` of a checked G-buffer (the image is `rows.len()`
/// rows tall); once `cancel` is cancelled the rows left are not shaded.
fn shade_checked(
    scene: &Scene,
    g: &GBuffer,
    rows: Range<u32>,
    aovs: bool,
    cancel: Option<&CancelToken>,
) -> Rendered {
    let height = rows.len() as u32;
    match &scene.spectral {
        None => {
            let shades = shade_rows(g, rows, cancel, |p, n, material, colors| {
                Stored::rgb(&shade_pixel(scene, p, n, material, colors), aovs)
            });
            let background = Stored::background(scene.background, Vec::new());
            assemble(g.width, height, shades, background, aovs, None)
        }
        Some(spectral) => {
            let observer = crate::spectral::Observer::new(&spectral.wavelengths);
            let shades = shade_rows(g, rows, cancel, |p, n, material, colors| {
                let shade = shade_pixel_spectral(scene, spectral, p, n, material, colors);
                Stored::spectral(&shade, &observer, aovs)
            });
            let bands = spectral.background.iter().map(|&v| v as f32).collect();
            let background = Stored::background(observer.rgb(&spectral.background), bands);
            let wavelengths_nm = spectral.wavelengths.centres();
            assemble(
                g.width,
                height,
                shades,
                background,
                aovs,
                Some(wavelengths_nm),
            )
        }
    }
}

/// One pixel as the image keeps it: its colour, its AOVs (when asked
/// for) and a spectral frame's band values, in f32.
struct Stored {
    color: [f32; 3],
    /// Ambient, diffuse, specular.
    parts: [[f32; 3]; 3],
    lightcount: u32,
    bands: Vec<f32>,
}

impl Stored {
    fn rgb(s: &PixelShade, aovs: bool) -> Stored {
        let f = |c: DVec3| c.as_vec3().to_array();
        Stored {
            color: f(s.total()),
            parts: if aovs {
                [f(s.ambient), f(s.diffuse), f(s.specular)]
            } else {
                [[0.0; 3]; 3]
            },
            lightcount: s.lightcount,
            bands: Vec::new(),
        }
    }

    /// A spectral pixel: its bands' sum and each AOV converted to RGB in
    /// f64, through the observer.
    fn spectral(s: &SpectralShade, observer: &crate::spectral::Observer, aovs: bool) -> Stored {
        let total: Vec<f64> = (0..s.ambient.len())
            .map(|b| s.ambient[b] + s.diffuse[b] + s.specular[b])
            .collect();
        let f = |bands: &[f64]| observer.rgb(bands).as_vec3().to_array();
        Stored {
            color: f(&total),
            parts: if aovs {
                [f(&s.ambient), f(&s.diffuse), f(&s.specular)]
            } else {
                [[0.0; 3]; 3]
            },
            lightcount: s.lightcount,
            bands: total.iter().map(|&v| v as f32).collect(),
        }
    }

    /// An empty pixel: the background, no AOVs.
    fn background(rgb: DVec3, bands: Vec<f32>) -> Stored {
        Stored {
            color: rgb.as_vec3().to_array(),
            parts: [[0.0; 3]; 3],
            lightcount: 0,
            bands,
        }
    }
}

/// The image of `shades` (`None` for an empty pixel, which gets
/// `background` and alpha 0), the same way for RGB and spectral frames.
fn assemble(
    width: u32,
    height: u32,
    shades: Vec<Option<Stored>>,
    background: Stored,
    aovs: bool,
    wavelengths_nm: Option<Vec<f64>>,
) -> Rendered {
    fn or<'a>(s: &'a Option<Stored>, background: &'a Stored) -> &'a Stored {
        s.as_ref().unwrap_or(background)
    }
    let at = |s| or(s, &background);
    let rgba = shades
        .iter()
        .map(|s| {
            let [r, g, b] = at(s).color;
            [r, g, b, if s.is_some() { 1.0 } else { 0.0 }]
        })
        .collect();
    let aovs = aovs.then(|| {
        let part = |k: usize| shades.iter().map(|s| at(s).parts[k]).collect();
        Aovs {
            ambient: part(0),
            diffuse: part(1),
            specular: part(2),
            lightcount: shades.iter().map(|s| at(s).lightcount).collect(),
        }
    });
    let spectrum = wavelengths_nm.map(|wavelengths_nm| SpectralImage {
        wavelengths_nm,
        values: shades
            .iter()
            .flat_map(|s| at(s).bands.iter().copied())
            .collect(),
    });
    Rendered {
        width,
        height,
        rgba,
        aovs,
        spectrum,
    }
}

/// `shade(p, n, material, colours)` of every covered pixel of `rows`, in
/// parallel over rows; `None` for the empty ones.
fn shade_rows<T: Send>(
    g: &GBuffer,
    rows: Range<u32>,
    cancel: Option<&CancelToken>,
    shade: impl Fn(DVec3, DVec3, u32, PixelColors) -> T + Sync,
) -> Vec<Option<T>> {
    let w = g.width as usize;
    let shade = &shade;
    (rows.start as usize..rows.end as usize)
        .into_par_iter()
        .flat_map_iter(|y| {
            // A row started after a cancel is left empty, so that a band of
            // many lights stops within a row's time.
            let stopped = cancel.is_some_and(CancelToken::is_cancelled);
            (0..w).map(move |x| {
                let i = y * w + x;
                if stopped || g.is_empty_pixel(i) {
                    return None;
                }
                let p = DVec3::from(g.position[i].map(f64::from));
                let n = DVec3::from(g.normal[i].map(f64::from));
                Some(shade(p, n, g.material[i], PixelColors::of(g, i)))
            })
        })
        .collect()
}

/// How far f32 may legitimately take a pixel from the oracle's answer
/// (docs/model.md, "The failing pixels"), for `vkshade selftest`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Uncertainty {
    /// A light sits within [`STEP_MARGIN`] of one of the model's two step
    /// functions (the cone edge, the back-face test), so a whole light may
    /// be in one answer and not in the other.
    pub at_a_step: bool,
    /// Lights that one path may count and the other not: those at a
    /// step, at the very end of their range, or so faint that f32 flushes
    /// them to zero.
    pub uncertain_lights: u32,
}

/// How close to a step function, in cosine, counts as at it: about 170 f32
/// roundings, far more than a direction computed in f32 is off by.
pub const STEP_MARGIN: f64 = 1e-5;

/// The [`Uncertainty`] of one covered pixel.
pub fn uncertainty(scene: &Scene, p: DVec3, n_raw: DVec3) -> Uncertainty {
    let n = n_raw.normalize();
    let mut out = Uncertainty::default();
    for light in &scene.lights {
        let Some((u, dist)) = incidence(light, p) else {
            continue;
        };
        let mut s = 1.0;
        let mut step = false;
        // Whether the light may reach the point at all: only then does the
        // back-face test decide anything.
        let mut reaches = light
            .range
            .is_none_or(|r| !dist.is_finite() || dist <= r * (1.0 + STEP_MARGIN));
        if let LightKind::Spot {
            direction,
            cone_angle_deg,
            exponent,
            ..
        } = light.kind
        {
            let cos_phi = u.dot(direction);
            let edge = (cone_angle_deg.to_radians() / 2.0).cos();
            step |= reaches && (cos_phi - edge).abs() <= STEP_MARGIN;
            reaches &= cos_phi >= edge - STEP_MARGIN;
            s = pow0(cos_phi.max(0.0), exponent);
        }
        let ndotl = -u.dot(n);
        step |= reaches && ndotl.abs() <= STEP_MARGIN;
        let range_end = light
            .range
            .is_some_and(|r| dist.is_finite() && (1.0 - dist / r).abs() <= STEP_MARGIN);
        let faint = s < 1e-30;
        out.at_a_step |= step;
        out.uncertain_lights += u32::from(step || range_end || faint);
    }
    out
}
