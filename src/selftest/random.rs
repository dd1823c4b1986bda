//! Random cases for differential testing: scenes and G-buffers drawn from
//! a seed. Case `k` of `--random N --seed S` comes from the seed `S + k`
//! alone, so `--random 1 --seed S+k` regenerates exactly that case, on any
//! machine (PCG32, as for light sets, with a stream of its own).

use glam::DVec3;
use rand_pcg::Pcg32;

use super::{Case, Expects};
use crate::gbuffer::{GBuffer, render_procedural_rows};
use crate::gpu::Culling;
use crate::scene::format::Preset;
use crate::scene::light_sets::Draw as Uniform;
use crate::scene::{
    Camera, DiffuseModel, Falloff, Fresnel, GBufferSource, Light, LightKind, Material, Principled,
    Procedural, Scene, SpecularModel,
};

/// The PCG32 stream of selftest cases (light sets use another).
const STREAM: u64 = 0x7e57_ca5e_5eed_0001;

struct Draw(Uniform);

impl Draw {
    fn unit(&mut self) -> f64 {
        self.0.unit()
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        self.0.between(lo, hi)
    }

    /// Log-uniform in `[lo, hi)`.
    fn log_range(&mut self, lo: f64, hi: f64) -> f64 {
        (lo.ln() + (hi.ln() - lo.ln()) * self.unit()).exp()
    }

    fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }

    /// An integer in `lo..=hi`.
    fn int(&mut self, lo: u32, hi: u32) -> u32 {
        lo + (self.unit() * (hi - lo + 1) as f64) as u32
    }

    fn vec(&mut self, lo: DVec3, hi: DVec3) -> DVec3 {
        DVec3::new(
            self.range(lo.x, hi.x),
            self.range(lo.y, hi.y),
            self.range(lo.z, hi.z),
        )
    }

    fn colour(&mut self, hi: f64) -> DVec3 {
        self.vec(DVec3::ZERO, DVec3::splat(hi))
    }

    /// A unit vector, uniform over the sphere.
    fn direction(&mut self) -> DVec3 {
        let c = self.range(-1.0, 1.0);
        let phi = self.range(0.0, std::f64::consts::TAU);
        let s = (1.0 - c * c).sqrt();
        DVec3::new(s * phi.cos(), c, s * phi.sin())
    }

    /// An exponent, often one of the edge values.
    /// A roughness: mostly the range Blender's materials use, sometimes
    /// one of GGX's extremes (dark below α² = 1e-7, and 1).
    fn roughness(&mut self) -> f64 {
        match self.int(0, 7) {
            0 => self.range(0.0, 0.02),
            1 => 1.0,
            2 => self.range(0.02, 0.15),
            _ => self.range(0.15, 1.0),
        }
    }

    fn exponent(&mut self) -> f64 {
        match self.int(0, 5) {
            0 => 0.0,
            1 => 1.0,
            2 => 500.0,
            _ => self.range(0.0, 100.0),
        }
    }
}

/// `n` random cases from `seed`: case `k` is `random_case(seed + k)`.
pub fn random_suite(n: u64, seed: u64) -> impl Iterator<Item = Case> {
    (0..n).map(move |k| random_case(seed.wrapping_add(k)))
}

/// The random case of one seed.
pub fn random_case(seed: u64) -> Case {
    let mut d = Draw(Uniform(Pcg32::new(seed, STREAM)));
    let (w, h) = (d.int(4, 64), d.int(3, 48));
    let camera = if d.chance(0.7) {
        let dir = d.direction();
        let dir = DVec3::new(dir.x, dir.y.abs().max(0.15), dir.z).normalize();
        Camera::Perspective {
            position: dir * d.range(5.0, 9.0),
        }
    } else {
        let dir = d.direction();
        Camera::Orthographic {
            direction: DVec3::new(dir.x, -dir.y.abs().max(0.1), dir.z).normalize(),
        }
    };
    let specular_model = match d.int(0, 2) {
        0 => SpecularModel::Phong,
        1 => SpecularModel::Blinn,
        _ => SpecularModel::Ggx,
    };
    let ggx = specular_model == SpecularModel::Ggx;
    let materials: Vec<Material> = (0..d.int(1, 6))
        .map(|_| {
            let base = Material {
                diffuse: d.colour(1.0),
                specular: d.colour(1.0),
                ka: d.range(0.0, 1.0),
                kd: d.range(0.0, 1.5),
                ks: d.range(0.0, 1.5),
                ambient: d.colour(1.0),
                ..Material::default()
            };
            let principled_diffuse = d.chance(0.4);
            let roughness = d.roughness();
            match (ggx, d.chance(0.5)) {
                (false, _) => Material {
                    exponent: d.exponent(),
                    diffuse_model: if principled_diffuse {
                        DiffuseModel::Principled
                    } else {
                        DiffuseModel::Lambert
                    },
                    roughness: if principled_diffuse { roughness } else { 0.5 },
                    ..base
                },
                // Blender's Principled BSDF, expanded.
                (true, true) => Material {
                    ka: base.ka,
                    kd: base.kd,
                    ks: base.ks,
                    ambient: base.ambient,
                    ..Principled {
                        base_color: d.colour(1.0),
                        metallic: if d.chance(0.3) {
                            1.0
                        } else {
                            d.range(0.0, 1.0)
                        },
                        specular: d.range(0.0, 1.0),
                        specular_tint: d.range(0.0, 1.0),
                        roughness,
                    }
                    .material()
                },
                (true, false) => {
                    let fresnel = d.chance(0.5);
                    Material {
                        roughness,
                        diffuse_model: if principled_diffuse {
                            DiffuseModel::Principled
                        } else {
                            DiffuseModel::Lambert
                        },
                        fresnel: if fresnel {
                            Fresnel::Principled
                        } else {
                            Fresnel::None
                        },
                        f0: if fresnel {
                            d.colour(1.0)
                        } else {
                            Material::default().f0
                        },
                        ior: if fresnel { d.range(1.0, 3.0) } else { 1.5 },
                        ..base
                    }
                }
            }
        })
        .collect();
    let count = if d.chance(0.05) {
        0
    } else {
        d.log_range(1.0, 3000.0) as u32
    };
    let lights: Vec<Light> = (0..count).map(|_| light(&mut d)).collect();
    let procedural = d.chance(0.5);
    let scene = Scene {
        camera,
        ambient: d.colour(0.05),
        background: d.colour(0.2),
        specular_model,
        materials,
        lights,
        gbuffer: GBufferSource::Procedural(Procedural {
            preset: Preset::Demo,
            width: w,
            height: h,
            look_at: DVec3::new(0.0, 0.6, 0.0),
            fov_deg: d.range(25.0, 70.0),
            view_height: d.range(4.0, 12.0),
            center: DVec3::new(0.0, 0.6, 0.0),
        }),
        label: format!("<selftest random-{seed}>"),
        spectral: None,
    };
    let scene = scene
        .validated()
        .unwrap_or_else(|e| panic!("random case {seed} is not a valid scene: {e}"));
    let gbuffer = if procedural {
        let GBufferSource::Procedural(p) = &scene.gbuffer else {
            unreachable!()
        };
        render_procedural_rows(p, &scene.camera, &scene.materials, 0, p.height)
    } else {
        arrays(&mut d, w, h, scene.materials.len() as u32)
    };
    let culling =
        [Culling::Auto, Culling::Host, Culling::Device, Culling::Off][d.int(0, 3) as usize];
    let band_rows = d.chance(0.25).then(|| d.int(1, h));
    let aovs = d.chance(0.3);
    // Drawn last, so that the draws before it stay what they were.
    let device_grid = (culling == Culling::Device && d.chance(0.5)).then_some(true);
    Case {
        name: format!("random-{seed}"),
        about: format!(
            "{w}x{h}, {count} lights, {} G-buffer",
            if procedural { "procedural" } else { "random" }
        ),
        seed: Some(seed),
        scene,
        gbuffer,
        aovs,
        culling,
        device_grid,
        band_rows,
        expects: Expects::default(),
    }
}

fn light(d: &mut Draw) -> Light {
    let lo = DVec3::new(-5.0, -1.0, -5.0);
    let hi = DVec3::new(5.0, 5.0, 5.0);
    let kind = match d.int(0, 9) {
        0..=4 => LightKind::Point {
            position: d.vec(lo, hi),
        },
        5..=7 => LightKind::Spot {
            position: d.vec(lo, hi),
            direction: d.direction(),
            cone_angle_deg: if d.chance(0.1) {
                180.0
            } else {
                d.range(1.0, 180.0)
            },
            exponent: d.exponent(),
        },
        _ => LightKind::Directional {
            direction: d.direction(),
        },
    };
    let directional = matches!(kind, LightKind::Directional { .. });
    let range = (!directional && d.chance(0.5)).then(|| d.range(0.3, 4.0));
    let falloff = if !directional && d.chance(0.5) {
        Falloff::InverseSquare
    } else {
        Falloff::None
    };
    Light {
        kind,
        color: d.colour(1.5),
        range,
        falloff,
    }
}

/// A G-buffer of scattered points: random positions, normals of random
/// direction and length (some empty), random materials.
fn arrays(d: &mut Draw, w: u32, h: u32, materials: u32) -> GBuffer {
    let n = w as usize * h as usize;
    let mut g = GBuffer::blank(w, h);
    for i in 0..n {
        g.position[i] = d
            .vec(DVec3::new(-4.0, -0.5, -4.0), DVec3::new(4.0, 3.0, 4.0))
            .as_vec3()
            .to_array();
        let normal = if d.chance(0.1) {
            DVec3::ZERO
        } else {
            d.direction() * d.log_range(1e-3, 1e3)
        };
        g.normal[i] = normal.as_vec3().to_array();
        g.material[i] = d.int(0, materials - 1);
    }
    // Per-pixel colours, either, both or none.
    let mut colors = |p: f64| {
        d.chance(p)
            .then(|| (0..n).map(|_| d.colour(1.0).as_vec3().to_array()).collect())
    };
    let (albedo, gloss) = (colors(0.5), colors(0.5));
    g.with_colors(albedo, gloss).expect("one colour a pixel")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fingerprint(c: &Case) -> String {
        format!(
            "{:?} {:?} {:?} {:?} {:?} {:?}",
            c.scene.lights, c.scene.materials, c.scene.camera, c.gbuffer, c.culling, c.band_rows
        )
    }

    #[test]
    fn a_seed_gives_the_same_case_and_case_k_is_seed_plus_k() {
        let suite: Vec<Case> = random_suite(4, u64::MAX - 1).collect();
        assert_eq!(suite[1].name, format!("random-{}", u64::MAX));
        assert_eq!(suite[2].name, "random-0", "seeds wrap");
        for (k, case) in suite.iter().enumerate() {
            let again = random_case((u64::MAX - 1).wrapping_add(k as u64));
            assert_eq!(fingerprint(case), fingerprint(&again));
        }
        assert_ne!(fingerprint(&suite[0]), fingerprint(&suite[1]));
    }

    #[test]
    fn every_drawn_case_is_a_valid_scene_and_the_draws_cover_the_options() {
        let (mut culling, mut bands, mut aovs, mut empty, mut spots_180) =
            (std::collections::BTreeSet::new(), 0, 0, 0, 0);
        for case in random_suite(300, 1) {
            // random_case validates (and would panic on an invalid scene);
            // the G-buffer fits the scene's materials.
            case.gbuffer
                .check(&case.name, case.scene.materials.len())
                .unwrap();
            culling.insert(format!("{:?}", case.culling));
            bands += usize::from(case.band_rows.is_some());
            aovs += usize::from(case.aovs);
            empty += usize::from(case.scene.lights.is_empty());
            spots_180 += case
                .scene
                .lights
                .iter()
                .filter(|l| matches!(l.kind, LightKind::Spot { cone_angle_deg, .. } if cone_angle_deg == 180.0))
                .count();
        }
        assert_eq!(culling.len(), 4);
        assert!(bands > 40 && aovs > 50 && empty > 3 && spots_180 > 10);
    }
}
