//! Exact light culling: the host side.
//!
//! Only lights with a range are culled; SHADING.md makes their contribution
//! exactly zero at `dist ≥ r`, so a light whose bounding sphere misses a
//! tile's bounds cannot change any of its pixels. Culling runs in three
//! steps:
//!
//! 1. Here, on the host: each ranged light gets a bounding sphere (the
//!    range sphere, or for a spot the smaller sphere around its cone),
//!    inflated so f32 rounding on the GPU can never make it too small, and
//!    is binned into a uniform world grid over the G-buffer's covered
//!    positions (a counting sort, so every cell's list is exactly sized).
//!    Lights too large for the grid go to a short list every tile tests.
//! 2. `cull.comp`, per 8×8 tile: the tile's world-space bounds come from
//!    its own pixels (there is no depth buffer), then the grid cells under
//!    those bounds are walked and each light's sphere is tested against
//!    the bounds. A first pass counts, the host turns the counts into
//!    offsets, and a second pass writes the lists, so no list has a fixed
//!    size and none can overflow. If all lists together would not fit the
//!    list buffer, the tiles with the longest lists fall back to applying
//!    every ranged light (never silently dropping one).
//! 3. `shade.comp` applies the unranged lights to every pixel and each
//!    tile's list to its pixels.

use glam::DVec3;

use crate::scene::{Light, LightKind};

/// A light whose sphere spans more grid cells than this goes to the list
/// that every tile tests.
const MAX_CELLS_PER_LIGHT: u64 = 64;
/// The most cells along one axis of the grid.
const MAX_DIM: u32 = 256;

/// The bounding sphere of everything a ranged light can reach, inflated
/// for f32: centre and radius.
pub fn bounding_sphere(light: &Light) -> Option<(DVec3, f64)> {
    let r = light.reach()?;
    let (center, radius) = match light.kind {
        LightKind::Directional { .. } => return None,
        LightKind::Point { position } => (position, r),
        LightKind::Spot {
            position,
            direction,
            cone_angle_deg,
            ..
        } => {
            let half = (cone_angle_deg / 2.0).to_radians();
            if half <= std::f64::consts::FRAC_PI_4 {
                // Through the apex and the cap's rim.
                let radius = r / (2.0 * half.cos());
                if radius < r {
                    (position + direction * radius, radius)
                } else {
                    (position, r)
                }
            } else if half < std::f64::consts::FRAC_PI_2 {
                // Around the cap's rim circle; it holds the apex and the cap.
                (position + direction * (r * half.cos()), r * half.sin())
            } else {
                (position, r)
            }
        }
    };
    // Relative slack for f32 positions, distances and cone tests, and an
    // absolute one for coordinates far from the origin.
    let slack = 1e-4 * radius + 8.0 * f32::EPSILON as f64 * center.abs().max_element();
    Some((center, radius + slack))
}

/// Ranged lights binned into a uniform grid; all indices are local to the
/// run of ranged lights (`ranged_begin ..` in the GPU light buffer).
#[derive(Debug, Clone, Default)]
pub struct LightGrid {
    pub origin: [f32; 3],
    pub cell_size: f32,
    pub dims: [u32; 3],
    /// `cells + 1` offsets into `cell_lights`.
    pub cell_start: Vec<u32>,
    pub cell_lights: Vec<u32>,
    /// Per ranged light: centre and radius.
    pub spheres: Vec<[f32; 4]>,
    /// Per ranged light: its first and last cell, packed as
    /// `x | y << 8 | z << 16`, so the GPU can take a light once per tile
    /// even when it lies in several of the tile's cells.
    pub light_cells: Vec<[u32; 4]>,
    /// Lights too large for the grid, tested by every tile.
    pub large: Vec<u32>,
}

impl LightGrid {
    /// Bins `ranged` (in GPU order) over the box `lo..hi` that holds every
    /// covered pixel's position.
    pub fn build(ranged: &[&Light], lo: DVec3, hi: DVec3) -> LightGrid {
        let spheres: Vec<(DVec3, f64)> = ranged
            .iter()
            .map(|l| bounding_sphere(l).expect("ranged lights have a sphere"))
            .collect();
        let extent = (hi - lo).max(DVec3::splat(1e-6));
        // Cells about the median radius wide: a typical light lands in up
        // to 27 cells, and a tile's cells hold about 6 times the lights
        // that reach it (measured: cells twice as wide, 8 cells a light,
        // make the list passes 1.7 times slower at 1,048,576 lights).
        // Bounded so the grid stays small.
        let mut radii: Vec<f64> = spheres.iter().map(|s| s.1).collect();
        let median = if radii.is_empty() {
            extent.max_element()
        } else {
            let mid = radii.len() / 2;
            *radii.select_nth_unstable_by(mid, f64::total_cmp).1
        };
        let cell = (1.0 * median).max(extent.max_element() / MAX_DIM as f64);
        let dims = (extent / cell)
            .ceil()
            .max(DVec3::ONE)
            .as_uvec3()
            .min(glam::UVec3::splat(MAX_DIM));
        let cell = cell.max((extent / dims.as_dvec3()).max_element());
        let cells = (dims.x * dims.y * dims.z) as usize;
        let margin = 1e-4 * cell + 8.0 * f32::EPSILON as f64 * lo.abs().max(hi.abs()).max_element();

        let index = |c: glam::IVec3| (c.z as u32 * dims.y + c.y as u32) * dims.x + c.x as u32;
        let max_cell = dims.as_ivec3() - glam::IVec3::ONE;
        let range_of = |(c, r): (DVec3, f64)| {
            let a = ((c - r - margin - lo) / cell)
                .floor()
                .as_ivec3()
                .clamp(glam::IVec3::ZERO, max_cell);
            let b = ((c + r + margin - lo) / cell)
                .floor()
                .as_ivec3()
                .clamp(glam::IVec3::ZERO, max_cell);
            (a, b)
        };
        // Sphere against the grid's box: a light that misses it reaches no pixel.
        let reaches = |(c, r): (DVec3, f64)| {
            let d = (lo - margin - c).max(c - hi - margin).max(DVec3::ZERO);
            d.length_squared() <= r * r
        };

        let mut counts = vec![0u32; cells + 1];
        let mut large = Vec::new();
        let mut light_cells = vec![[0u32; 4]; spheres.len()];
        let mut binned = Vec::with_capacity(spheres.len());
        for (i, &s) in spheres.iter().enumerate() {
            if !reaches(s) {
                continue;
            }
            let (a, b) = range_of(s);
            let span = (b - a + glam::IVec3::ONE).as_u64vec3();
            if span.x * span.y * span.z > MAX_CELLS_PER_LIGHT {
                large.push(i as u32);
                continue;
            }
            let pack = |c: glam::IVec3| c.x as u32 | (c.y as u32) << 8 | (c.z as u32) << 16;
            light_cells[i] = [pack(a), pack(b), 0, 0];
            binned.push((i as u32, a, b));
            for z in a.z..=b.z {
                for y in a.y..=b.y {
                    for x in a.x..=b.x {
                        counts[index(glam::IVec3::new(x, y, z)) as usize + 1] += 1;
                    }
                }
            }
        }
        for c in 1..=cells {
            counts[c] += counts[c - 1];
        }
        let mut cursor = counts.clone();
        let mut cell_lights = vec![0u32; counts[cells] as usize];
        for (i, a, b) in binned {
            for z in a.z..=b.z {
                for y in a.y..=b.y {
                    for x in a.x..=b.x {
                        let c = index(glam::IVec3::new(x, y, z)) as usize;
                        cell_lights[cursor[c] as usize] = i;
                        cursor[c] += 1;
                    }
                }
            }
        }
        LightGrid {
            origin: lo.as_vec3().to_array(),
            cell_size: cell as f32,
            dims: dims.to_array(),
            cell_start: counts,
            cell_lights,
            spheres: spheres
                .iter()
                .map(|(c, r)| [c.x as f32, c.y as f32, c.z as f32, *r as f32])
                .collect(),
            light_cells,
            large,
        }
    }
}

/// Turns per-tile counts into offsets. Tiles the GPU already marked fall
/// back; where the other lists would need more than `capacity` entries,
/// the tiles with the longest lists fall back too (to every ranged light)
/// until the rest fit. Returns the entries needed.
pub fn plan_lists(tiles: &mut [crate::gpu::types::TileInfo], capacity: u64) -> u64 {
    let len = |t: &crate::gpu::types::TileInfo| {
        if t.fallback != 0 {
            0
        } else {
            t.points as u64 + t.spots as u64
        }
    };
    let mut total: u64 = tiles.iter().map(len).sum();
    if total > capacity {
        let mut order: Vec<usize> = (0..tiles.len()).collect();
        order.sort_by_key(|&i| std::cmp::Reverse(len(&tiles[i])));
        for i in order {
            if total <= capacity {
                break;
            }
            total -= len(&tiles[i]);
            tiles[i].fallback = 1;
        }
    }
    let mut offset = 0u64;
    for t in tiles.iter_mut() {
        if t.fallback != 0 {
            t.offset = 0;
            continue;
        }
        t.offset = offset as u32;
        offset += len(t);
    }
    offset
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Falloff;

    fn spot(cone: f64) -> Light {
        Light {
            kind: LightKind::Spot {
                position: DVec3::ZERO,
                direction: DVec3::new(0.0, -1.0, 0.0),
                cone_angle_deg: cone,
                exponent: 1.0,
            },
            color: DVec3::ONE,
            range: Some(2.0),
            falloff: Falloff::None,
        }
    }

    /// Every point of a spot's cone, out to its range, lies in its sphere.
    #[test]
    fn cone_spheres_hold_their_cones() {
        for cone in [1.0, 10.0, 45.0, 89.0, 90.0, 91.0, 120.0, 179.0, 180.0] {
            let light = spot(cone);
            let (c, r) = bounding_sphere(&light).unwrap();
            assert!(
                r <= 2.0 * (1.0 + 2e-4),
                "never larger than the range sphere"
            );
            let half = (cone / 2.0f64).to_radians();
            for i in 0..=20 {
                for j in 0..=20 {
                    let phi = half * i as f64 / 20.0;
                    let dist = 2.0 * j as f64 / 20.0;
                    let p = DVec3::new(phi.sin(), -phi.cos(), 0.0) * dist;
                    assert!(
                        (p - c).length() <= r,
                        "cone {cone}: point at φ={phi} d={dist} outside"
                    );
                }
            }
        }
        let narrow = bounding_sphere(&spot(20.0)).unwrap().1;
        assert!(
            narrow < 1.1,
            "a narrow cone's sphere is much smaller than its range: {narrow}"
        );
    }

    #[test]
    fn lists_that_do_not_fit_fall_back_longest_first() {
        use crate::gpu::types::TileInfo;
        let t = |p, s| TileInfo {
            offset: 0,
            points: p,
            spots: s,
            fallback: 0,
        };
        let mut tiles = vec![t(5, 0), t(100, 20), t(3, 3), t(50, 0)];
        assert_eq!(plan_lists(&mut tiles.clone(), 1000), 181);
        let used = plan_lists(&mut tiles, 70);
        assert_eq!(used, 61);
        assert_eq!(
            tiles.iter().map(|t| t.fallback).collect::<Vec<_>>(),
            vec![0, 1, 0, 0]
        );
        assert_eq!(
            tiles.iter().map(|t| t.offset).collect::<Vec<_>>(),
            vec![0, 0, 5, 11]
        );
    }
}
