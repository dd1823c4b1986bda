//! From the file model to the validated [`Scene`]: defaults, rules, and
//! errors that name the JSON path of the bad value.

use std::path::Path;

use glam::DVec3;

use super::format::{
    ColorFile, Falloff, GBufferFile, LightFile, LightType, MaterialFile, ProceduralFile, SceneFile,
    SpecularModel,
};
use super::{
    Camera, GBufferSource, Light, LightKind, Material, Procedural, Scene, SpectralMaterial,
    SpectralScene, light_sets,
};
use crate::error::{Error, Result};
use crate::spectral::{self, Bands, Illuminant, Observer};

/// The largest procedural G-buffer side, as for any frame (docs/cli.md).
pub const MAX_SIDE: u32 = 16384;

struct Checker<'a> {
    label: &'a str,
}

impl Checker<'_> {
    fn err(&self, place: impl Into<String>, message: impl Into<String>) -> Error {
        Error::input(self.label, place, message)
    }

    fn finite(&self, place: &str, x: f64) -> Result<f64> {
        if x.is_finite() {
            Ok(x)
        } else {
            Err(self.err(place, format!("expected a finite number, got {x}")))
        }
    }

    fn vec3(&self, place: &str, v: [f64; 3]) -> Result<DVec3> {
        for (i, x) in v.iter().enumerate() {
            self.finite(&format!("{place}[{i}]"), *x)?;
        }
        Ok(DVec3::from_array(v))
    }

    fn non_negative(&self, place: &str, x: f64) -> Result<f64> {
        let x = self.finite(place, x)?;
        if x < 0.0 {
            return Err(self.err(place, format!("expected a number ≥ 0, got {x}")));
        }
        Ok(x)
    }

    fn color(&self, place: &str, v: [f64; 3]) -> Result<DVec3> {
        for (i, x) in v.iter().enumerate() {
            let at = format!("{place}[{i}]");
            self.finite(&at, *x)?;
            if *x < 0.0 {
                return Err(self.err(at, format!("colours must not be negative, got {x}")));
            }
        }
        Ok(DVec3::from_array(v))
    }

    fn direction(&self, place: &str, v: [f64; 3]) -> Result<DVec3> {
        let d = self.vec3(place, v)?;
        let len = d.length();
        // Written so that NaN fails too.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(len > 1e-12) || !len.is_finite() {
            return Err(self.err(place, "a direction must not be zero-length"));
        }
        Ok(d / len)
    }

    fn cone_angle(&self, place: &str, x: f64) -> Result<f64> {
        let x = self.finite(place, x)?;
        if !(x > 0.0 && x <= 180.0) {
            return Err(self.err(
                place,
                format!("a cone angle must be in (0, 180] degrees, got {x}"),
            ));
        }
        Ok(x)
    }

    fn range(&self, place: &str, x: f64) -> Result<f64> {
        let x = self.finite(place, x)?;
        if x <= 0.0 {
            return Err(self.err(place, format!("a range must be > 0, got {x}")));
        }
        Ok(x)
    }

    fn absent<T>(&self, place: &str, v: &Option<T>, kind: &str) -> Result<()> {
        match v {
            Some(_) => Err(self.err(place, format!("not a field of a {kind} light"))),
            None => Ok(()),
        }
    }

    fn required<T: Copy>(&self, place: &str, v: Option<T>, kind: &str) -> Result<T> {
        v.ok_or_else(|| self.err(place, format!("a {kind} light needs this field")))
    }
}

/// How a scene's colours are read: as RGB, or as spectra at its bands.
struct Palette<'a> {
    c: &'a Checker<'a>,
    spectral: Option<(Bands, Observer)>,
}

/// A colour read: its RGB, and its spectrum in a spectral scene.
struct Colour {
    rgb: DVec3,
    spectrum: Option<Vec<f64>>,
}

impl Palette<'_> {
    /// The colour at `place`, or `default` (a grey: a flat spectrum in a
    /// spectral scene, not Smits' upsampling of it) when it is not given.
    fn colour(&self, place: &str, v: Option<&ColorFile>, default: DVec3) -> Result<Colour> {
        let c = self.c;
        let Some((bands, observer)) = &self.spectral else {
            return match v {
                None => Ok(Colour {
                    rgb: default,
                    spectrum: None,
                }),
                Some(ColorFile::Values(v)) if v.len() == 3 => Ok(Colour {
                    rgb: c.color(place, [v[0], v[1], v[2]])?,
                    spectrum: None,
                }),
                Some(ColorFile::Values(v)) => Err(c.err(
                    place,
                    format!(
                        "expected an RGB colour [r, g, b], got {} numbers (per-band values need \
                         the scene's `spectral` bands)",
                        v.len()
                    ),
                )),
                Some(_) => Err(c.err(
                    place,
                    "a spectrum needs the scene's `spectral` bands (docs/spectral.md); \
                     an RGB scene takes [r, g, b]",
                )),
            };
        };
        let n = bands.count as usize;
        let spectrum = match v {
            None => bands.flat(default.x),
            Some(ColorFile::Values(v)) if v.len() == n => {
                for (i, x) in v.iter().enumerate() {
                    let at = format!("{place}[{i}]");
                    c.finite(&at, *x)?;
                    if *x < 0.0 {
                        return Err(c.err(at, format!("spectra must not be negative, got {x}")));
                    }
                }
                v.clone()
            }
            Some(ColorFile::Values(v)) if v.len() == 3 => {
                spectral::smits(c.color(place, [v[0], v[1], v[2]])?, bands)
            }
            Some(ColorFile::Values(v)) => {
                return Err(c.err(
                    place,
                    format!(
                        "expected {n} values (one per band of `spectral`) or 3 (RGB, upsampled \
                         by Smits' method), got {}",
                        v.len()
                    ),
                ));
            }
            Some(ColorFile::Samples(t)) => {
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
            Some(ColorFile::Blackbody(b)) => {
                let at = format!("{place}.blackbody_k");
                let t = c.finite(&at, b.blackbody_k)?;
                if t < 100.0 {
                    return Err(c.err(at, format!("expected a temperature ≥ 100 K, got {t}")));
                }
                spectral::blackbody(bands, t)
            }
            Some(ColorFile::Illuminant(i)) => {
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
        Ok(Colour {
            rgb: observer.rgb(&spectrum),
            spectrum: Some(spectrum),
        })
    }
}

pub(super) fn validate(file: &SceneFile, label: &str, base_dir: &Path) -> Result<Scene> {
    let c = Checker { label };
    let spectral = file
        .spectral
        .map(|s| {
            Bands::new(s.start_nm, s.end_nm, s.step_nm)
                .map_err(|e| c.err(format!("spectral.{}", e.field), e.message))
        })
        .transpose()?;
    let palette = Palette {
        c: &c,
        spectral: spectral.map(|b| (b, Observer::new(&b))),
    };

    let camera = match (file.camera.position, file.camera.direction) {
        (Some(p), None) => Camera::Perspective {
            position: c.vec3("camera.position", p)?,
        },
        (None, Some(d)) => Camera::Orthographic {
            direction: c.direction("camera.direction", d)?,
        },
        (Some(_), Some(_)) => {
            return Err(c.err(
                "camera",
                "give exactly one of `position` (perspective) or `direction` (orthographic), not both",
            ));
        }
        (None, None) => {
            return Err(c.err(
                "camera",
                "give exactly one of `position` (perspective) or `direction` (orthographic)",
            ));
        }
    };

    let ambient = palette.colour("ambient", file.ambient.as_ref(), DVec3::ZERO)?;
    let background = palette.colour("background", file.background.as_ref(), DVec3::ZERO)?;

    if file.materials.is_empty() {
        return Err(c.err("materials", "at least one material is needed"));
    }
    let (materials, material_spectra): (Vec<_>, Vec<_>) = file
        .materials
        .iter()
        .enumerate()
        .map(|(i, m)| material(&palette, &format!("materials[{i}]"), m))
        .collect::<Result<Vec<_>>>()?
        .into_iter()
        .unzip();

    let (mut lights, mut light_spectra): (Vec<_>, Vec<_>) = file
        .lights
        .iter()
        .enumerate()
        .map(|(i, l)| light(&palette, &format!("lights[{i}]"), l))
        .collect::<Result<Vec<_>>>()?
        .into_iter()
        .unzip();
    for (i, set) in file.light_sets.iter().enumerate() {
        let place = format!("light_sets[{i}]");
        light_sets::check(&|p, m| c.err(p, m), &place, set)?;
    }
    let generated: u64 = file.light_sets.iter().map(|s| s.count).sum();
    lights.reserve(generated as usize);
    for set in &file.light_sets {
        match &palette.spectral {
            None => lights.extend(light_sets::lights_of(set)),
            Some((bands, observer)) => {
                // A blackbody per light, at the luminance drawn.
                for d in light_sets::drawn(set) {
                    let s = spectral::blackbody(bands, d.temperature_k);
                    let k = d.luminance / observer.luminance(&s).max(f64::MIN_POSITIVE);
                    let s: Vec<f64> = s.iter().map(|v| v * k).collect();
                    lights.push(Light {
                        color: observer.rgb(&s),
                        ..d.light
                    });
                    light_spectra.push(Some(s));
                }
            }
        }
    }
    let spectral = spectral.map(|bands| SpectralScene {
        bands,
        ambient: ambient.spectrum.clone().unwrap_or_default(),
        background: background.spectrum.clone().unwrap_or_default(),
        materials: material_spectra.into_iter().flatten().collect(),
        lights: light_spectra.into_iter().flatten().collect(),
    });
    let (ambient, background) = (ambient.rgb, background.rgb);

    let gbuffer = gbuffer(&c, &file.gbuffer, base_dir, &camera)?;

    Ok(Scene {
        camera,
        ambient,
        background,
        specular_model: file.specular_model.unwrap_or(SpecularModel::Phong),
        materials,
        lights,
        gbuffer,
        label: label.to_string(),
        spectral,
    })
}

fn material(
    palette: &Palette,
    at: &str,
    m: &MaterialFile,
) -> Result<(Material, Option<SpectralMaterial>)> {
    let c = palette.c;
    let d = Material::default();
    let get = |name: &str, v: Option<f64>, default: f64| -> Result<f64> {
        v.map_or(Ok(default), |x| c.non_negative(&format!("{at}.{name}"), x))
    };
    let colour = |name: &str, v: &Option<ColorFile>, default: DVec3| -> Result<Colour> {
        palette.colour(&format!("{at}.{name}"), v.as_ref(), default)
    };
    let diffuse = colour("diffuse", &m.diffuse, d.diffuse)?;
    let specular = colour("specular", &m.specular, d.specular)?;
    let ambient = colour("ambient", &m.ambient, d.ambient)?;
    let material = Material {
        diffuse: diffuse.rgb,
        specular: specular.rgb,
        exponent: get("exponent", m.exponent, d.exponent)?,
        ka: get("ka", m.ka, d.ka)?,
        kd: get("kd", m.kd, d.kd)?,
        ks: get("ks", m.ks, d.ks)?,
        ambient: ambient.rgb,
    };
    let spectra = match (diffuse.spectrum, specular.spectrum, ambient.spectrum) {
        (Some(diffuse), Some(specular), Some(ambient)) => Some(SpectralMaterial {
            diffuse,
            specular,
            ambient,
        }),
        _ => None,
    };
    Ok((material, spectra))
}

fn light(palette: &Palette, at: &str, l: &LightFile) -> Result<(Light, Option<Vec<f64>>)> {
    let c = palette.c;
    let f = |name: &str| format!("{at}.{name}");
    let kind_name = match l.kind {
        LightType::Point => "point",
        LightType::Directional => "directional",
        LightType::Spot => "spot",
    };
    let kind = match l.kind {
        LightType::Point => {
            c.absent(&f("direction"), &l.direction, kind_name)?;
            c.absent(&f("cone_angle"), &l.cone_angle, kind_name)?;
            c.absent(&f("exponent"), &l.exponent, kind_name)?;
            let p = c.required(&f("position"), l.position, kind_name)?;
            LightKind::Point {
                position: c.vec3(&f("position"), p)?,
            }
        }
        LightType::Directional => {
            c.absent(&f("position"), &l.position, kind_name)?;
            c.absent(&f("cone_angle"), &l.cone_angle, kind_name)?;
            c.absent(&f("exponent"), &l.exponent, kind_name)?;
            c.absent(&f("range"), &l.range, kind_name)?;
            c.absent(&f("falloff"), &l.falloff, kind_name)?;
            let d = c.required(&f("direction"), l.direction, kind_name)?;
            LightKind::Directional {
                direction: c.direction(&f("direction"), d)?,
            }
        }
        LightType::Spot => {
            let p = c.required(&f("position"), l.position, kind_name)?;
            let d = c.required(&f("direction"), l.direction, kind_name)?;
            let cone = c.required(&f("cone_angle"), l.cone_angle, kind_name)?;
            LightKind::Spot {
                position: c.vec3(&f("position"), p)?,
                direction: c.direction(&f("direction"), d)?,
                cone_angle_deg: c.cone_angle(&f("cone_angle"), cone)?,
                exponent: c.non_negative(&f("exponent"), l.exponent.unwrap_or(1.0))?,
            }
        }
    };

    let intensity = c.non_negative(&f("intensity"), l.intensity.unwrap_or(1.0))?;
    let range = l.range.map(|r| c.range(&f("range"), r)).transpose()?;
    let falloff = l.falloff.unwrap_or(Falloff::None);
    if let Some((_, observer)) = &palette.spectral {
        if l.chroma.is_some() {
            return Err(c.err(
                f("chroma"),
                "a spectral scene takes a `color` spectrum (with `luminance` to scale it), \
                 not `chroma`",
            ));
        }
        let Some(color) = &l.color else {
            return Err(c.err(
                at,
                "a light of a spectral scene needs a `color` (a spectrum, or RGB), \
                 optionally with `luminance`",
            ));
        };
        let mut s = palette
            .colour(&f("color"), Some(color), DVec3::ZERO)?
            .spectrum
            .unwrap_or_default();
        let mut k = intensity;
        if let Some(y) = l.luminance {
            let y = c.non_negative(&f("luminance"), y)?;
            let own = observer.luminance(&s);
            if own <= 0.0 {
                return Err(c.err(
                    f("color"),
                    "has no luminance (CIE Y = 0) in the scene's bands, so `luminance` cannot \
                     scale it",
                ));
            }
            k *= y / own;
        }
        s.iter_mut().for_each(|v| *v *= k);
        let light = Light {
            kind,
            color: observer.rgb(&s),
            range,
            falloff,
        };
        return Ok((light, Some(s)));
    }

    let base = match (&l.color, l.luminance, l.chroma) {
        (Some(color), None, None) => palette.colour(&f("color"), Some(color), DVec3::ZERO)?.rgb,
        (None, Some(y), chroma) => {
            let y = c.non_negative(&f("luminance"), y)?;
            let chroma = c.color(&f("chroma"), chroma.unwrap_or([1.0; 3]))?;
            let sum = chroma.x + chroma.y + chroma.z;
            #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN fails too
            if !(sum > 0.0) {
                return Err(c.err(f("chroma"), "a chroma must have a positive sum"));
            }
            y * chroma / sum
        }
        (Some(_), Some(_), _) => {
            return Err(c.err(
                f("luminance"),
                "give either `color` or `luminance` (with `chroma`), not both",
            ));
        }
        (Some(_), None, Some(_)) => {
            return Err(c.err(f("chroma"), "`chroma` goes with `luminance`, not `color`"));
        }
        (None, None, Some(_)) => {
            return Err(c.err(f("luminance"), "`chroma` needs a `luminance`"));
        }
        (None, None, None) => {
            return Err(c.err(at, "a light needs `color` or `luminance` (with `chroma`)"));
        }
    };
    Ok((
        Light {
            kind,
            color: base * intensity,
            range,
            falloff,
        },
        None,
    ))
}

fn gbuffer(
    c: &Checker,
    g: &GBufferFile,
    base_dir: &Path,
    camera: &Camera,
) -> Result<GBufferSource> {
    match (&g.exr, &g.procedural) {
        (Some(path), None) => Ok(GBufferSource::Exr {
            path: base_dir.join(path),
            layer: g.layer.clone(),
            colors: g.colors.unwrap_or_default(),
        }),
        (None, Some(p)) => {
            if g.layer.is_some() {
                return Err(c.err("gbuffer.layer", "`layer` goes with `exr`"));
            }
            if g.colors.is_some() {
                return Err(c.err("gbuffer.colors", "`colors` goes with `exr`"));
            }
            procedural(c, p, camera).map(GBufferSource::Procedural)
        }
        (Some(_), Some(_)) => Err(c.err(
            "gbuffer",
            "give exactly one of `exr` or `procedural`, not both",
        )),
        (None, None) => Err(c.err("gbuffer", "give one of `exr` or `procedural`")),
    }
}

fn procedural(c: &Checker, p: &ProceduralFile, camera: &Camera) -> Result<Procedural> {
    let side = |name: &str, v: Option<u32>, default: u32| -> Result<u32> {
        let v = v.unwrap_or(default);
        if v == 0 || v > MAX_SIDE {
            return Err(c.err(
                format!("gbuffer.procedural.{name}"),
                format!("expected 1 to {MAX_SIDE} pixels, got {v}"),
            ));
        }
        Ok(v)
    };
    let fov_deg = c.finite("gbuffer.procedural.fov_deg", p.fov_deg.unwrap_or(45.0))?;
    if !(fov_deg > 0.0 && fov_deg < 180.0) {
        return Err(c.err(
            "gbuffer.procedural.fov_deg",
            format!("a field of view must be in (0, 180) degrees, got {fov_deg}"),
        ));
    }
    let view_height = c.finite(
        "gbuffer.procedural.view_height",
        p.view_height.unwrap_or(7.0),
    )?;
    if view_height <= 0.0 {
        return Err(c.err("gbuffer.procedural.view_height", "expected a number > 0"));
    }
    let look_at = c.vec3(
        "gbuffer.procedural.look_at",
        p.look_at.unwrap_or([0.0, 0.6, 0.0]),
    )?;
    if let Camera::Perspective { position } = camera {
        if (*position - look_at).length() < 1e-9 {
            return Err(c.err(
                "gbuffer.procedural.look_at",
                "the camera must not be at the point it looks at",
            ));
        }
    }
    Ok(Procedural {
        preset: p.preset,
        width: side("width", p.width, 640)?,
        height: side("height", p.height, 360)?,
        look_at,
        fov_deg,
        view_height,
        center: c.vec3(
            "gbuffer.procedural.center",
            p.center.unwrap_or([0.0, 0.6, 0.0]),
        )?,
    })
}

#[cfg(test)]
mod tests {
    use crate::scene::{Camera, LightKind, Scene, SpecularModel};
    use std::path::Path;

    fn parse(json: &str) -> crate::Result<Scene> {
        Scene::parse(json, "t.json", Path::new("/scenes"))
    }

    const MINIMAL: &str =
        r#"{"camera": {"direction": [0, 0, -2]}, "materials": [{}], "gbuffer": {"exr": "g.exr"}}"#;

    #[test]
    fn defaults_are_shading_md_s() {
        let s = parse(MINIMAL).unwrap();
        assert_eq!(
            s.camera,
            Camera::Orthographic {
                direction: glam::DVec3::new(0.0, 0.0, -1.0)
            }
        );
        assert_eq!(s.ambient, glam::DVec3::ZERO);
        assert_eq!(s.background, glam::DVec3::ZERO);
        assert_eq!(s.specular_model, SpecularModel::Phong);
        let m = s.materials[0];
        assert_eq!((m.exponent, m.ka, m.kd, m.ks), (32.0, 1.0, 1.0, 1.0));
        assert_eq!(
            (m.diffuse, m.specular, m.ambient),
            (glam::DVec3::splat(0.8), glam::DVec3::ONE, glam::DVec3::ONE)
        );
        assert!(s.lights.is_empty());
        assert_eq!(
            s.gbuffer,
            crate::scene::GBufferSource::Exr {
                path: "/scenes/g.exr".into(),
                layer: None,
                colors: crate::scene::format::ColorUse::Auto,
            }
        );
    }

    #[test]
    fn light_fields_are_normalised_and_colours_final() {
        let s = parse(&MINIMAL.replace(
            r#""materials""#,
            r#""lights": [{"type": "spot", "position": [0, 1, 0], "direction": [0, -3, 0], "cone_angle": 30,
                          "luminance": 3, "chroma": [1, 1, 1], "intensity": 2},
                         {"type": "parallel", "direction": [2, 0, 0], "color": [1, 2, 3]}], "materials""#,
        ))
        .unwrap();
        let LightKind::Spot {
            direction,
            exponent,
            ..
        } = s.lights[0].kind
        else {
            panic!()
        };
        assert_eq!(direction, glam::DVec3::new(0.0, -1.0, 0.0));
        assert_eq!(exponent, 1.0, "the spot exponent defaults to 1");
        assert_eq!(s.lights[0].color, glam::DVec3::splat(2.0));
        assert!(
            matches!(s.lights[1].kind, LightKind::Directional { direction } if direction == glam::DVec3::X)
        );
    }

    #[test]
    fn errors_name_file_and_path() {
        let e = parse(&MINIMAL.replace("[0, 0, -2]", "[0, 0, 0]"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("t.json: camera.direction: "), "{e}");
        let e = parse(&MINIMAL.replace(r#"[{}]"#, r#"[{"kd": -1}]"#))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("t.json: materials[0].kd: "), "{e}");
        let e = parse(&MINIMAL.replace(r#"[{}]"#, r#"[{"shininess": 3}]"#))
            .unwrap_err()
            .to_string();
        assert!(e.contains("materials[0]") && e.contains("shininess"), "{e}");
    }
}
