//! Built-in analytic scenes, ray-cast on the host in f64.
//!
//! `demo`: a square floor with four spheres and a box, each object using
//! material `i mod materials.len()` (floor 0, spheres 1 to 4, box 5), so any
//! material table works. The view follows the scene's camera: perspective
//! from `camera.position` towards `look_at` with a vertical `fov_deg`, or
//! orthographic along `camera.direction` through `center`, `view_height`
//! world units tall. Rays that miss leave empty pixels.
//!
//! It also paints per-pixel colours (`albedo` and `gloss`): the floor is a
//! checkerboard of half-unit squares, its dark squares at 30% of the
//! material's diffuse colour and 15% of its specular; the first sphere has
//! eight latitude bands alternating its material's colours with an ivory
//! one; every other object has its material's colours. A spectral
//! scene's G-buffer keeps none of them (`GBuffer::for_scene`): its
//! materials are spectra, which painted RGB would replace.

use glam::DVec3;
use rayon::prelude::*;

use super::GBuffer;
use crate::scene::{Camera, Material, Procedural};

enum Shape {
    Sphere {
        center: DVec3,
        radius: f64,
    },
    /// A horizontal square at height `y`, `half` wide each way from the origin.
    Floor {
        y: f64,
        half: f64,
    },
    Box {
        min: DVec3,
        max: DVec3,
    },
}

struct Object {
    shape: Shape,
    material: u32,
}

fn demo_objects() -> Vec<Object> {
    let sphere = |c: [f64; 3], r: f64, m: u32| Object {
        shape: Shape::Sphere {
            center: DVec3::from(c),
            radius: r,
        },
        material: m,
    };
    vec![
        Object {
            shape: Shape::Floor { y: 0.0, half: 6.0 },
            material: 0,
        },
        sphere([-1.8, 0.8, 0.0], 0.8, 1),
        sphere([0.2, 0.5, 1.3], 0.5, 2),
        sphere([1.7, 1.0, -0.7], 1.0, 3),
        sphere([-0.4, 0.3, -2.4], 0.3, 4),
        Object {
            shape: Shape::Box {
                min: DVec3::new(-0.9, 0.0, -1.4),
                max: DVec3::new(0.1, 1.3, -0.5),
            },
            material: 5,
        },
    ]
}

/// Nearest hit along `o + t d` for `t > 1e-9`: distance and outward normal.
fn intersect(shape: &Shape, o: DVec3, d: DVec3) -> Option<(f64, DVec3)> {
    const EPS: f64 = 1e-9;
    match *shape {
        Shape::Sphere { center, radius } => {
            let oc = o - center;
            let b = oc.dot(d);
            let c = oc.length_squared() - radius * radius;
            let disc = b * b - c;
            if disc < 0.0 {
                return None;
            }
            let s = disc.sqrt();
            let t = if -b - s > EPS { -b - s } else { -b + s };
            (t > EPS).then(|| (t, (o + t * d - center) / radius))
        }
        Shape::Floor { y, half } => {
            if d.y.abs() < 1e-12 {
                return None;
            }
            let t = (y - o.y) / d.y;
            let p = o + t * d;
            (t > EPS && p.x.abs() <= half && p.z.abs() <= half).then_some((t, DVec3::Y))
        }
        Shape::Box { min, max } => {
            let inv = d.recip();
            let t0 = (min - o) * inv;
            let t1 = (max - o) * inv;
            let near = t0.min(t1);
            let far = t0.max(t1);
            let t_near = near.max_element();
            let t_far = far.min_element();
            if t_near > t_far || t_far < EPS {
                return None;
            }
            let t = if t_near > EPS { t_near } else { t_far };
            let p = o + t * d;
            // The face hit is the one whose slab the point lies on.
            let center = (min + max) * 0.5;
            let rel = (p - center) / ((max - min) * 0.5);
            let a = rel.abs();
            let n = if a.x >= a.y && a.x >= a.z {
                DVec3::new(rel.x.signum(), 0.0, 0.0)
            } else if a.y >= a.z {
                DVec3::new(0.0, rel.y.signum(), 0.0)
            } else {
                DVec3::new(0.0, 0.0, rel.z.signum())
            };
            Some((t, n))
        }
    }
}

/// The orthonormal view basis for looking along `forward`.
fn basis(forward: DVec3) -> (DVec3, DVec3) {
    let up = if forward.cross(DVec3::Y).length() < 1e-6 {
        DVec3::Z
    } else {
        DVec3::Y
    };
    let right = forward.cross(up).normalize();
    (right, right.cross(forward))
}

/// The painted colours of a hit on object `object` at `point` with normal
/// `n`, given the material's.
fn paint(object: usize, point: DVec3, n: DVec3, m: &Material) -> ([f32; 3], [f32; 3]) {
    let (mut d, mut g) = (m.diffuse, m.specular);
    match object {
        0 => {
            let square = (point.x * 2.0).floor() as i64 + (point.z * 2.0).floor() as i64;
            if square.rem_euclid(2) == 1 {
                (d, g) = (d * 0.3, g * 0.15);
            }
        }
        1 if ((n.y + 1.0) * 4.0).floor() as i64 % 2 == 1 => {
            (d, g) = (DVec3::new(0.85, 0.8, 0.65), DVec3::splat(0.9));
        }
        _ => {}
    }
    (d.as_vec3().to_array(), g.as_vec3().to_array())
}

/// Rows `y0..y0 + rows` of the preset ray-cast into a G-buffer whose
/// object `i` uses material `i mod materials.len()`, with its painted
/// colours: each row the same, bit for bit, whatever band it is cast in.
pub fn render_rows(
    p: &Procedural,
    camera: &Camera,
    materials: &[Material],
    y0: u32,
    rows: u32,
) -> GBuffer {
    let fallback = [Material::default()];
    let materials = if materials.is_empty() {
        &fallback[..]
    } else {
        materials
    };
    let material_count = materials.len();
    let objects = demo_objects();
    let (w, h) = (p.width as usize, p.height as usize);
    let aspect = w as f64 / h as f64;
    let ray = move |x: usize, y: usize| -> (DVec3, DVec3) {
        let sx = 2.0 * (x as f64 + 0.5) / w as f64 - 1.0;
        let sy = 1.0 - 2.0 * (y as f64 + 0.5) / h as f64;
        match *camera {
            Camera::Perspective { position } => {
                let forward = (p.look_at - position).normalize();
                let (right, up) = basis(forward);
                let t = (p.fov_deg.to_radians() * 0.5).tan();
                (
                    position,
                    (forward + right * (sx * t * aspect) + up * (sy * t)).normalize(),
                )
            }
            Camera::Orthographic { direction } => {
                let (right, up) = basis(direction);
                let half = p.view_height * 0.5;
                let origin =
                    p.center + right * (sx * half * aspect) + up * (sy * half) - direction * 1e3;
                (origin, direction)
            }
        }
    };

    let mut g = GBuffer::blank(p.width, rows);
    let n = g.pixel_count();
    let (mut albedo, mut gloss) = (vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n]);
    let material_count = material_count as u32;
    // Each row is cast straight into the G-buffer: no per-pixel f64 hits
    // are kept, so host memory is the G-buffer's 28 bytes a pixel.
    let GBuffer {
        position,
        normal,
        material,
        ..
    } = &mut g;
    position
        .par_chunks_mut(w.max(1))
        .zip(normal.par_chunks_mut(w.max(1)))
        .zip(material.par_chunks_mut(w.max(1)))
        .zip(albedo.par_chunks_mut(w.max(1)))
        .zip(gloss.par_chunks_mut(w.max(1)))
        .enumerate()
        .for_each(|(y, ((((pos_row, n_row), m_row), a_row), g_row))| {
            let y = y0 as usize + y;
            for x in 0..w {
                let (o, d) = ray(x, y);
                let hit = objects
                    .iter()
                    .enumerate()
                    .filter_map(|(k, obj)| {
                        intersect(&obj.shape, o, d).map(|(t, n)| (t, n, obj.material, k))
                    })
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                if let Some((t, n, m, object)) = hit {
                    let point = o + t * d;
                    pos_row[x] = point.as_vec3().to_array();
                    n_row[x] = n.as_vec3().to_array();
                    m_row[x] = m % material_count;
                    (a_row[x], g_row[x]) = paint(object, point, n, &materials[m_row[x] as usize]);
                }
            }
        });
    g.albedo = Some(albedo);
    g.gloss = Some(gloss);
    g
}
