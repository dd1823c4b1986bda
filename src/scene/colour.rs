//! A scene's colours as the file gives them, resolved once for RGB and
//! spectral scenes alike: `[r, g, b]` (upsampled by Smits' method in a
//! spectral scene), and per-band values, tables, blackbodies and CIE
//! illuminants (spectral scenes only), each checked where it is written.

use glam::DVec3;

use super::checker::Checker;
use super::format::ColorFile;
use super::{SpectralMaterial, SpectralScene};
use crate::error::Result;
use crate::spectral::{self, Illuminant, Observer, Wavelengths};

/// How a scene's colours are read: as RGB, or as spectra at its bands.
pub(super) struct Palette<'a> {
    pub(super) c: &'a Checker<'a>,
    pub(super) spectral: Option<(Wavelengths, Observer)>,
}

/// A colour as the validated scene holds it: RGB, or in a spectral scene a
/// spectrum at its bands, with the linear sRGB it shows as.
pub(super) enum Colour {
    Rgb(DVec3),
    Spectrum { rgb: DVec3, values: Vec<f64> },
}

impl Colour {
    /// What the scene's RGB fields hold: the colour, or a spectrum's sRGB.
    pub(super) fn rgb(&self) -> DVec3 {
        match self {
            Colour::Rgb(rgb) | Colour::Spectrum { rgb, .. } => *rgb,
        }
    }

    /// A spectral scene's spectrum (a palette gives spectra in a spectral
    /// scene and RGB in an RGB one, so this is `Some` exactly there).
    pub(super) fn into_spectrum(self) -> Option<Vec<f64>> {
        match self {
            Colour::Rgb(_) => None,
            Colour::Spectrum { values, .. } => Some(values),
        }
    }
}

impl Palette<'_> {
    /// The colour at `place`, or `default` (a grey: a flat spectrum in a
    /// spectral scene, not Smits' upsampling of it) when it is not given.
    /// Every form a file may write goes through here: `[r, g, b]` in
    /// either kind of scene (upsampled by Smits' method in a spectral
    /// one), and per-band values, tables, blackbodies and illuminants in a
    /// spectral one.
    pub(super) fn colour(
        &self,
        place: &str,
        v: Option<&ColorFile>,
        default: DVec3,
    ) -> Result<Colour> {
        let c = self.c;
        let n = self.spectral.as_ref().map(|(b, _)| b.count as usize);
        let Some(v) = v else {
            return Ok(match &self.spectral {
                None => Colour::Rgb(default),
                Some((bands, _)) => self.spectrum(bands.flat(default.x)),
            });
        };
        let bands = match (&self.spectral, v) {
            (Some(_), ColorFile::Values(v)) if Some(v.len()) == n => {
                for (i, x) in v.iter().enumerate() {
                    let at = format!("{place}[{i}]");
                    c.finite(&at, *x)?;
                    if *x < 0.0 {
                        return Err(c.err(at, format!("spectra must not be negative, got {x}")));
                    }
                }
                return Ok(self.spectrum(v.clone()));
            }
            (spectral, ColorFile::Values(v)) if v.len() == 3 => {
                let rgb = c.color(place, [v[0], v[1], v[2]])?;
                return Ok(match spectral {
                    None => Colour::Rgb(rgb),
                    Some((bands, _)) => self.spectrum(spectral::smits(rgb, bands)),
                });
            }
            (None, ColorFile::Values(v)) => {
                return Err(c.err(
                    place,
                    format!(
                        "expected an RGB colour [r, g, b], got {} numbers (per-band values need \
                         the scene's `spectral` bands)",
                        v.len()
                    ),
                ));
            }
            (None, _) => {
                return Err(c.err(
                    place,
                    "a spectrum needs the scene's `spectral` bands (docs/spectral.md); \
                     an RGB scene takes [r, g, b]",
                ));
            }
            (Some((bands, _)), _) => bands,
        };
        let values = match v {
            ColorFile::Values(v) => {
                return Err(c.err(
                    place,
                    format!(
                        "expected {} values (one per band of `spectral`) or 3 (RGB, upsampled \
                         by Smits' method), got {}",
                        bands.count,
                        v.len()
                    ),
                ));
            }
            ColorFile::Samples(t) => {
                let at = format!("{place}.samples");
                if t.samples.is_empty() {
                    return Err(c.err(at, "a table needs at least one [nm, value] sample"));
                }
                for (i, [nm, x]) in t.samples.iter().enumerate() {
                    c.finite(&format!("{at}[{i}][0]"), *nm)?;
                    c.finite(&format!("{at}[{i}][1]"), *x)?;
                    if *x < 0.0 {
                        return Err(c.err(
                            format!("{at}[{i}][1]"),
                            format!("spectra must not be negative, got {x}"),
                        ));
                    }
                    if i > 0 && *nm <= t.samples[i - 1][0] {
                        return Err(c.err(
                            format!("{at}[{i}][0]"),
                            format!(
                                "wavelengths must increase, got {nm} after {}",
                                t.samples[i - 1][0]
                            ),
                        ));
                    }
                }
                spectral::from_samples(&t.samples, bands)
            }
            ColorFile::Blackbody(b) => {
                let at = format!("{place}.blackbody_k");
                let t = c.finite(&at, b.blackbody_k)?;
                if t < 100.0 {
                    return Err(c.err(at, format!("expected a temperature ≥ 100 K, got {t}")));
                }
                spectral::blackbody(bands, t)
            }
            ColorFile::Illuminant(i) => {
                let Some(illuminant) = Illuminant::from_name(&i.illuminant) else {
                    return Err(c.err(
                        format!("{place}.illuminant"),
                        format!(
                            "unknown illuminant {:?}: expected \"D65\", \"A\" or \"E\"",
                            i.illuminant
                        ),
                    ));
                };
                illuminant.spectrum(bands)
            }
        };
        Ok(self.spectrum(values))
    }

    /// An RGB colour computed on load: itself in an RGB scene, upsampled by
    /// Smits' method in a spectral one, as one written `[r, g, b]`.
    pub(super) fn computed(&self, rgb: DVec3) -> Colour {
        match &self.spectral {
            None => Colour::Rgb(rgb),
            Some((bands, _)) => self.spectrum(spectral::smits(rgb, bands)),
        }
    }

    /// A spectrum of the scene's bands, with its sRGB.
    pub(super) fn spectrum(&self, values: Vec<f64>) -> Colour {
        let rgb = self
            .spectral
            .as_ref()
            .map_or(DVec3::ZERO, |(_, observer)| observer.rgb(&values));
        Colour::Spectrum { rgb, values }
    }

    /// `colour` times `k`: a spectrum's sRGB is that of the scaled one.
    pub(super) fn scaled(&self, colour: Colour, k: f64) -> Colour {
        match colour {
            Colour::Rgb(rgb) => Colour::Rgb(rgb * k),
            Colour::Spectrum { mut values, .. } => {
                values.iter_mut().for_each(|v| *v *= k);
                self.spectrum(values)
            }
        }
    }
}

/// The scene's spectra as they are read, light by light and material by
/// material, beside the lights and materials themselves (`None` in an RGB
/// scene).
pub(super) struct Spectra(pub(super) Option<SpectralScene>);

impl Spectra {
    pub(super) fn push_material(&mut self, [diffuse, specular, ambient, f0]: [Colour; 4]) {
        if let Some(s) = &mut self.0 {
            s.materials.push(SpectralMaterial {
                diffuse: diffuse.into_spectrum().unwrap_or_default(),
                specular: specular.into_spectrum().unwrap_or_default(),
                ambient: ambient.into_spectrum().unwrap_or_default(),
                f0: f0.into_spectrum().unwrap_or_default(),
            });
        }
    }

    pub(super) fn push_light(&mut self, colour: Colour) {
        if let Some(s) = &mut self.0 {
            s.lights.push(colour.into_spectrum().unwrap_or_default());
        }
    }
}
