//! What `bench` shades: the built-in sweeps over the demo's geometry, or a
//! user's scene as it is or with its light sets scaled to each count.

use std::path::Path;

use anyhow::{Result, bail};

use super::args::{BenchArgs, YesNo, parse_resolution};
use super::scenes::{BenchCase, BenchKind, BenchSpecular};

/// One case's scene and G-buffer, built when its turn comes.
pub(super) struct Scenario {
    pub(super) case: BenchCase,
    pub(super) scene: vkshade::Scene,
    pub(super) g: vkshade::GBuffer,
    /// The scene file, for `--scene`.
    pub(super) label: Option<String>,
}

/// A scene to bench, made when its turn comes.
pub(super) struct Build {
    /// Whether its lights have ranges (known before it is made, for the
    /// count of cases).
    pub(super) ranged: bool,
    pub(super) make: Box<dyn Fn() -> Result<Scenario>>,
}

/// The light counts of the built-in sweeps by default.
pub(super) const DEFAULT_LIGHTS: [u32; 11] =
    [1, 4, 16, 64, 256, 1024, 4096, 16384, 65536, 262144, 1048576];

/// The built-in scenes: resolution × kind × ranged × light count.
pub(super) fn builtin_builders(args: &BenchArgs) -> Result<Vec<Build>> {
    let mut out: Vec<Build> = Vec::new();
    let lights = args
        .lights
        .clone()
        .unwrap_or_else(|| DEFAULT_LIGHTS.to_vec());
    for res in &args.resolution {
        let (width, height) = parse_resolution(res)?;
        for kind in args.kind.iter().map(|&k| BenchKind::from(k)) {
            for &ranged in &args.ranged {
                for &lights in &lights {
                    for specular in args.specular.iter().map(|&s| BenchSpecular::from(s)) {
                        let case = BenchCase {
                            lights,
                            width,
                            height,
                            kind,
                            ranged: ranged == YesNo::Yes,
                            specular,
                        };
                        out.push(Build {
                            ranged: case.ranged,
                            make: Box::new(move || {
                                let (scene, g) = case.build()?;
                                Ok(Scenario {
                                    case,
                                    scene,
                                    g,
                                    label: None,
                                })
                            }),
                        });
                    }
                }
            }
        }
    }
    Ok(out)
}

/// A scene file as it is, or with its light sets scaled to each of
/// `lights` in total (their ranges shrunk as the count grows, so that the
/// lights per pixel stay the same, as the built-in ranged sweeps do).
pub(super) fn scene_builders(path: &Path, lights: Option<Vec<u32>>) -> Result<Vec<Build>> {
    use vkshade::{LightKind, Scene};
    let text = std::fs::read_to_string(path).map_err(|e| vkshade::Error::io(path, e))?;
    let label = path.display().to_string();
    let base = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let first = Scene::parse(&text, &label, &base)?;
    // Parsed, so the file is JSON with the fields a scene has.
    let file: serde_json::Value = serde_json::from_str(&text)?;
    let sets = file["light_sets"].as_array().cloned().unwrap_or_default();
    if lights.is_some() && sets.is_empty() {
        bail!(
            "--lights with --scene scales the scene's light_sets to each count, and {label} has none"
        );
    }
    let g = std::sync::Arc::new(vkshade::GBuffer::for_scene(&first)?);
    let counts: Vec<Option<u32>> = match lights {
        None => vec![None],
        Some(v) => v.into_iter().map(Some).collect(),
    };
    let file = std::sync::Arc::new(file);
    let ranged = first.lights.iter().any(|l| l.reach().is_some())
        || sets.iter().any(|s| s.get("range").is_some());
    Ok(counts
        .into_iter()
        .map(|n| {
            let (file, first, g, label, base) = (
                file.clone(),
                first.clone(),
                g.clone(),
                label.clone(),
                base.clone(),
            );
            let make = Box::new(move || {
                let scene = match n {
                    None => first.clone(),
                    Some(n) => {
                        let text = serde_json::to_string(&scaled(&file, n))?;
                        Scene::parse(&text, &label, &base)?
                    }
                };
                let spots = scene
                    .lights
                    .iter()
                    .filter(|l| matches!(l.kind, LightKind::Spot { .. }))
                    .count();
                let case = BenchCase {
                    lights: scene.lights.len() as u32,
                    width: g.width,
                    height: g.height,
                    kind: if 2 * spots > scene.lights.len() {
                        BenchKind::Spot
                    } else {
                        BenchKind::Point
                    },
                    ranged: scene.lights.iter().any(|l| l.reach().is_some()),
                    specular: match scene.specular_model {
                        vkshade::SpecularModel::Blinn => BenchSpecular::Blinn,
                        vkshade::SpecularModel::Ggx => BenchSpecular::Ggx,
                        _ => BenchSpecular::Phong,
                    },
                };
                Ok(Scenario {
                    case,
                    scene,
                    g: (*g).clone(),
                    label: Some(label.clone()),
                })
            });
            Build { ranged, make }
        })
        .collect())
}

/// `file` (a scene file's JSON) with its light sets' counts scaled to
/// `n` in total, in proportion (the last set takes the rounding), and
/// their ranges by `(old / new)^(1/3)`: constant density.
pub(super) fn scaled(file: &serde_json::Value, n: u32) -> serde_json::Value {
    let mut out = file.clone();
    let count = |s: &serde_json::Value| s["count"].as_u64().unwrap_or(0);
    let total: u64 = file["light_sets"]
        .as_array()
        .map_or(0, |sets| sets.iter().map(count).sum());
    let mut given = 0u64;
    let Some(sets) = out["light_sets"].as_array_mut() else {
        return out;
    };
    let last = sets.len().saturating_sub(1);
    for (i, set) in sets.iter_mut().enumerate() {
        let old = count(set);
        let new = if i == last {
            (n as u64).saturating_sub(given)
        } else {
            (n as u64 * old + total / 2).checked_div(total).unwrap_or(0)
        };
        given += new;
        set["count"] = new.into();
        let range = set.get("range").and_then(|r| r.as_array()).cloned();
        if let (Some(range), true) = (range, old > 0 && new > 0) {
            let k = (old as f64 / new as f64).cbrt();
            let scaled: Vec<f64> = range
                .iter()
                .filter_map(|r| r.as_f64())
                .map(|r| r * k)
                .collect();
            set["range"] = scaled.into();
        }
    }
    out
}
