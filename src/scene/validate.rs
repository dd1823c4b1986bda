//! From the file model to the validated [`Scene`]: defaults, rules, and
//! errors that name the JSON path of the bad value.

use std::path::Path;

use glam::DVec3;
use rayon::prelude::*;

use super::checker::Checker;
use super::colour::{Colour, Palette, Spectra};
use super::format::{
    ColorFile, DiffuseModel, Falloff, Fresnel, GBufferFile, LightFile, LightType, MaterialFile,
    ProceduralFile, SceneFile, SpecularModel,
};
use super::{
    Camera, GBufferSource, Light, LightKind, Material, Procedural, Scene, SpectralScene, light_sets,
};
use crate::error::Result;
use crate::spectral::{self, Observer, Wavelengths};

/// The largest procedural G-buffer side, as for any frame (docs/cli.md).
pub const MAX_SIDE: u32 = 16384;

/// The largest index of refraction a material may have (real materials
/// stay below 4; past 100 η² - 1 loses the grazing term in f32).
pub const MAX_IOR: f64 = 100.0;

pub(super) fn validate(file: &SceneFile, label: &str, base_dir: &Path) -> Result<Scene> {
    let c = Checker { label };
    let bands = file
        .spectral
        .map(|s| {
            Wavelengths::new(s.start_nm, s.end_nm, s.step_nm)
                .map_err(|e| c.err(format!("spectral.{}", e.field), e.message))
        })
        .transpose()?;
    let palette = Palette {
        c: &c,
        spectral: bands.map(|b| (b, Observer::new(&b))),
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
    let (ambient_rgb, background_rgb) = (ambient.rgb(), background.rgb());
    let mut spectra = Spectra(bands.map(|bands| SpectralScene {
        wavelengths: bands,
        ambient: ambient.into_spectrum().unwrap_or_default(),
        background: background.into_spectrum().unwrap_or_default(),
        materials: Vec::new(),
        lights: Vec::new(),
    }));

    if file.materials.is_empty() {
        return Err(c.err("materials", "at least one material is needed"));
    }
    let specular_model = file.specular_model.unwrap_or(SpecularModel::Phong);
    let mut materials = Vec::with_capacity(file.materials.len());
    for (i, m) in file.materials.iter().enumerate() {
        let (material, colours) =
            material(&palette, &format!("materials[{i}]"), m, specular_model)?;
        materials.push(material);
        spectra.push_material(colours);
    }

    let mut lights = Vec::with_capacity(file.lights.len());
    for (i, l) in file.lights.iter().enumerate() {
        let (light, colour) = light(&palette, &format!("lights[{i}]"), l)?;
        lights.push(light);
        spectra.push_light(colour);
    }
    for (i, set) in file.light_sets.iter().enumerate() {
        let place = format!("light_sets[{i}]");
        light_sets::check(&|p, m| c.err(p, m), &place, set)?;
    }
    let generated: u64 = file.light_sets.iter().map(|s| s.count).sum();
    lights.reserve(generated as usize);
    for set in &file.light_sets {
        match &palette.spectral {
            None => lights.par_extend(light_sets::lights_of(set)),
            Some((bands, observer)) => {
                // A blackbody per light, at the luminance drawn.
                let coloured: Vec<(Light, Colour)> = light_sets::drawn(set)
                    .map(|d| {
                        let s = spectral::blackbody(bands, d.temperature_k);
                        let k = d.luminance / observer.luminance(&s).max(f64::MIN_POSITIVE);
                        let colour = palette.scaled(palette.spectrum(s), k);
                        let light = Light {
                            color: colour.rgb(),
                            ..d.light
                        };
                        (light, colour)
                    })
                    .collect();
                for (light, colour) in coloured {
                    lights.push(light);
                    spectra.push_light(colour);
                }
            }
        }
    }

    let gbuffer = gbuffer(&c, &file.gbuffer, base_dir, &camera)?;

    Ok(Scene {
        camera,
        ambient: ambient_rgb,
        background: background_rgb,
        specular_model,
        materials,
        lights,
        gbuffer,
        label: label.to_string(),
        spectral: spectra.0,
    })
}

fn material(
    palette: &Palette,
    at: &str,
    m: &MaterialFile,
    model: SpecularModel,
) -> Result<(Material, [Colour; 4])> {
    let c = palette.c;
    let d = Material::default();
    let f = |name: &str| format!("{at}.{name}");
    let get = |name: &str, v: Option<f64>, default: f64| -> Result<f64> {
        v.map_or(Ok(default), |x| c.non_negative(&f(name), x))
    };
    let colour = |name: &str, v: &Option<ColorFile>, default: DVec3| -> Result<Colour> {
        palette.colour(&f(name), v.as_ref(), default)
    };
    let unit = |name: &str, v: Option<f64>, default: f64| -> Result<f64> {
        let x = c.finite(&f(name), v.unwrap_or(default))?;
        if !(0.0..=1.0).contains(&x) {
            return Err(c.err(f(name), format!("expected a number in [0, 1], got {x}")));
        }
        Ok(x)
    };
    let ggx = model == SpecularModel::Ggx;
    // A field that only some lobes read is an error elsewhere, as an
    // unknown field is: it would be silently ignored.
    let only = |name: &str, present: bool, allowed: bool, why: &str| -> Result<()> {
        if present && !allowed {
            return Err(c.err(f(name), format!("not used here: {why}")));
        }
        Ok(())
    };
    let ambient = colour("ambient", &m.ambient, d.ambient)?;
    let (ka, kd, ks) = (
        get("ka", m.ka, d.ka)?,
        get("kd", m.kd, d.kd)?,
        get("ks", m.ks, d.ks)?,
    );

    if let Some(p) = &m.principled {
        for (name, present) in [
            ("diffuse", m.diffuse.is_some()),
            ("specular", m.specular.is_some()),
            ("exponent", m.exponent.is_some()),
            ("roughness", m.roughness.is_some()),
            ("diffuse_model", m.diffuse_model.is_some()),
            ("fresnel", m.fresnel.is_some()),
            ("f0", m.f0.is_some()),
            ("ior", m.ior.is_some()),
        ] {
            only(
                name,
                present,
                false,
                "a `principled` material sets it from its own inputs",
            )?;
        }
        if !ggx {
            return Err(c.err(
                f("principled"),
                "a Principled material needs the scene's `specular_model` to be \"ggx\"",
            ));
        }
        let pd = super::Principled::default();
        let at_p = |name: &str| format!("principled.{name}");
        let principled = super::Principled {
            base_color: c.color(&f("principled.base_color"), p.base_color)?,
            metallic: unit(&at_p("metallic"), p.metallic, pd.metallic)?,
            specular: unit(&at_p("specular"), p.specular, pd.specular)?,
            specular_tint: unit(&at_p("specular_tint"), p.specular_tint, pd.specular_tint)?,
            roughness: unit(&at_p("roughness"), p.roughness, pd.roughness)?,
        };
        let material = Material {
            ka,
            kd,
            ks,
            ambient: ambient.rgb(),
            ..principled.material()
        };
        // In a spectral scene the RGB colours are upsampled, as any
        // written as `[r, g, b]`.
        let colours = [
            palette.computed(material.diffuse),
            palette.computed(material.specular),
            ambient,
            palette.computed(material.f0),
        ];
        return Ok((material, colours));
    }

    let diffuse_model = m.diffuse_model.unwrap_or(d.diffuse_model);
    let principled_diffuse = diffuse_model == DiffuseModel::Principled;
    only(
        "exponent",
        m.exponent.is_some(),
        !ggx,
        "GGX has `roughness`, not an exponent",
    )?;
    only(
        "roughness",
        m.roughness.is_some(),
        ggx || principled_diffuse,
        "only GGX and the Principled diffuse have a roughness",
    )?;
    only(
        "fresnel",
        m.fresnel.is_some(),
        ggx,
        "only GGX has a Fresnel factor",
    )?;
    let fresnel = m.fresnel.unwrap_or(d.fresnel);
    let fresnel_on = fresnel == Fresnel::Principled;
    let why = "only `\"fresnel\": \"principled\"` reads it";
    only("f0", m.f0.is_some(), fresnel_on, why)?;
    only("ior", m.ior.is_some(), fresnel_on, why)?;
    let ior = c.finite(&f("ior"), m.ior.unwrap_or(d.ior))?;
    if !(1.0..=MAX_IOR).contains(&ior) {
        return Err(c.err(
            f("ior"),
            format!("an index of refraction must be in [1, {MAX_IOR}], got {ior}"),
        ));
    }
    let diffuse = colour("diffuse", &m.diffuse, d.diffuse)?;
    let specular = colour("specular", &m.specular, d.specular)?;
    let f0 = colour("f0", &m.f0, d.f0)?;
    let material = Material {
        diffuse: diffuse.rgb(),
        specular: specular.rgb(),
        exponent: get("exponent", m.exponent, d.exponent)?,
        ka,
        kd,
        ks,
        ambient: ambient.rgb(),
        roughness: unit("roughness", m.roughness, d.roughness)?,
        diffuse_model,
        fresnel,
        f0: f0.rgb(),
        ior,
    };
    Ok((material, [diffuse, specular, ambient, f0]))
}

fn light(palette: &Palette, at: &str, l: &LightFile) -> Result<(Light, Colour)> {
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
    let colour = light_colour(palette, at, l, intensity)?;
    let light = Light {
        kind,
        color: colour.rgb(),
        range,
        falloff,
    };
    Ok((light, colour))
}

/// A light's `c_L`, intensity applied. RGB scenes take `color`, or
/// `luminance` with an optional `chroma`; spectral scenes take a `color`
/// (any colour form), optionally scaled to a `luminance` (CIE Y).
fn light_colour(palette: &Palette, at: &str, l: &LightFile, intensity: f64) -> Result<Colour> {
    let c = palette.c;
    let f = |name: &str| format!("{at}.{name}");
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
        let colour = palette.colour(&f("color"), Some(color), DVec3::ZERO)?;
        let mut k = intensity;
        if let Some(y) = l.luminance {
            let y = c.non_negative(&f("luminance"), y)?;
            let own = match &colour {
                Colour::Spectrum { values, .. } => observer.luminance(values),
                Colour::Rgb(_) => 0.0,
            };
            if own <= 0.0 {
                return Err(c.err(
                    f("color"),
                    "has no luminance (CIE Y = 0) in the scene's bands, so `luminance` cannot \
                     scale it",
                ));
            }
            k *= y / own;
        }
        return Ok(palette.scaled(colour, k));
    }
    let base = match (&l.color, l.luminance, l.chroma) {
        (Some(color), None, None) => palette.colour(&f("color"), Some(color), DVec3::ZERO)?,
        (None, Some(y), chroma) => {
            let y = c.non_negative(&f("luminance"), y)?;
            let chroma = c.color(&f("chroma"), chroma.unwrap_or([1.0; 3]))?;
            let sum = chroma.x + chroma.y + chroma.z;
            #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN fails too
            if !(sum > 0.0) {
                return Err(c.err(f("chroma"), "a chroma must have a positive sum"));
            }
            Colour::Rgb(y * chroma / sum)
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
    Ok(palette.scaled(base, intensity))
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
    fn defaults_are_those_of_docs_model_md() {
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
