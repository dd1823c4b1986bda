//! Exact light culling, on the host.
//!
//! Only lights with a range are culled; docs/model.md makes their contribution
//! exactly zero at `dist ≥ r`, so a light whose bounding sphere misses a
//! tile's surface points cannot change any of its pixels. Each frame:
//!
//! 1. Each ranged light gets a bounding sphere (the range sphere, or for a
//!    spot the smaller sphere around its cone), inflated so that f32
//!    rounding on the GPU can never make it too small, and goes into a
//!    [`LightGrid`]: a few uniform grids over the G-buffer's covered
//!    positions, their cells the median radius times a power of two. A
//!    light is binned once, in the cell of its centre at the level whose
//!    cells are at least as wide as its sphere (a counting sort, so every
//!    cell's list is exactly sized, and stored with the spheres in cell
//!    order, so a walk reads memory forwards). Lights larger than the
//!    coarsest level go to a short list that every tile tests.
//! 2. Per 8×8 tile of each band ([`TileLists::build`]): the tile's
//!    surface points come from its own pixels (there is no depth buffer),
//!    in one box, or, where they spread wider than a grid cell (a
//!    silhouette against the ground behind it), in a box per cell. A
//!    light can touch a box only if its centre lies within one cell width
//!    of it, so each level's cells there are walked, and every light whose
//!    sphere touches a box is listed once. Lists hold pairs of light texel
//!    offsets, padded to whole pairs with a light that adds nothing, so
//!    the shader takes them two at a time.
//! 3. `shade.comp` applies the unranged lights to every pixel and each
//!    tile's list to its pixels.
//!
//! This was a two-pass compute shader until the lists moved here: on a CPU
//! driver it cost 35-280 ms a frame, and a round trip to the host between
//! its passes; on the host, in parallel over tile rows, it is a few
//! milliseconds (docs in the README's performance section).

use glam::DVec3;
use rayon::prelude::*;

use super::types::{GpuPoint, GpuSpot, PackedLights, TILE, Texel, TileInfo, texels_of};
use crate::gbuffer::GBuffer;
use crate::scene::{Light, LightKind};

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

/// One level of a [`LightGrid`]: the lights whose sphere's radius is at
/// most `reach`, each in the cell (`cell_size` wide, half the reach) of
/// its centre, clamped to the grid.
#[derive(Debug, Clone, Default)]
struct Level {
    reach: f64,
    cell_size: f64,
    dims: glam::UVec3,
    /// `cells + 1` offsets into `lights` and `spheres`.
    cell_start: Vec<u32>,
    /// Ranged-local light indices, in cell order.
    lights: Vec<u32>,
    /// Their spheres (centre, radius), in the same order.
    spheres: Vec<[f32; 4]>,
}

/// Ranged lights binned for culling; all light indices are local to the
/// ranged lights in [`kind_order`](super::types::kind_order): the ranged
/// points, then the ranged spots.
#[derive(Debug, Clone, Default)]
pub struct LightGrid {
    origin: DVec3,
    levels: Vec<Level>,
    /// Lights larger than the coarsest level, tested by every tile, with
    /// their spheres.
    large: Vec<(u32, [f32; 4])>,
    /// A tile whose pixels spread wider than this gets a box per cell of
    /// this size: twice the median radius.
    group_size: f32,
    /// Ranged lights in all (binned or not).
    ranged: u32,
}

/// A grid level never has more cells along an axis than this.
const MAX_DIM: u32 = 256;
/// Nor more cells in all.
const MAX_CELLS: f64 = (1 << 22) as f64;

impl LightGrid {
    /// Bins `ranged` (in GPU order) over the box `lo..hi` that holds every
    /// covered pixel's position.
    pub fn build(ranged: &[&Light], lo: DVec3, hi: DVec3) -> LightGrid {
        let spheres: Vec<(DVec3, f64)> = ranged
            .par_iter()
            .map(|l| bounding_sphere(l).expect("ranged lights have a sphere"))
            .collect();
        let extent = (hi - lo).max(DVec3::splat(1e-6));
        // Slack for pixel positions far from the origin.
        let margin = 8.0 * f32::EPSILON as f64 * lo.abs().max(hi.abs()).max_element();
        // A light that misses the covered box reaches no pixel.
        let reaches = |(c, r): (DVec3, f64)| {
            let d = (lo - margin - c).max(c - hi - margin).max(DVec3::ZERO);
            d.length_squared() <= r * r
        };
        let mut grid = LightGrid {
            origin: lo,
            ranged: ranged.len() as u32,
            ..LightGrid::default()
        };
        if spheres.is_empty() {
            return grid;
        }
        // The median of at most 4096 radii, evenly spaced: it only sizes
        // the levels.
        let step = spheres.len().div_ceil(4096);
        let mut radii: Vec<f64> = spheres.iter().step_by(step).map(|s| s.1).collect();
        let mid = radii.len() / 2;
        let median = *radii.select_nth_unstable_by(mid, f64::total_cmp).1;
        // Levels reach the median radius times 2^k, so that a set of equal
        // lights sits in one level that reaches exactly its radius. Cells
        // half the reach wide make a tile walk about 2.5 times the lights
        // that can touch it (cells as wide as the reach: about 6 times),
        // but no finer than the bound that keeps the grid small; the
        // coarsest level covers the whole box in one cell.
        let finest = (extent.max_element() / MAX_DIM as f64)
            .max((extent.x * extent.y * extent.z / MAX_CELLS).cbrt())
            .max(1e-9);
        let k_min = (2.0 * finest / median).log2().ceil() as i32;
        let k_max = ((extent.max_element() / median).log2().ceil() as i32).max(k_min);
        let cell_of_level = |k: i32| median * 2f64.powi(k);
        grid.group_size = (2.0 * median) as f32;
        let mut levels: Vec<Level> = (k_min..=k_max)
            .map(|k| {
                let reach = cell_of_level(k);
                let cell_size = (reach / 2.0).max(finest);
                let dims = (extent / cell_size)
                    .ceil()
                    .max(DVec3::ONE)
                    .as_uvec3()
                    .min(glam::UVec3::splat(MAX_DIM));
                Level {
                    reach,
                    cell_size,
                    dims,
                    ..Level::default()
                }
            })
            .collect();
        // The level of a sphere: the first that reaches its radius.
        let sizes: Vec<f64> = levels.iter().map(|l| l.reach).collect();
        let level_of = |r: f64| sizes.iter().position(|&c| c >= r);

        // Each light's level and cell, then a counting sort per level
        // (only the levels that hold lights get cells).
        #[derive(Clone, Copy)]
        enum Place {
            Missed,
            Large,
            Cell(u32, u32),
        }
        let placed: Vec<Place> = spheres
            .par_iter()
            .map(|&(c, r)| {
                if !reaches((c, r)) {
                    return Place::Missed;
                }
                match level_of(r) {
                    Some(level) => Place::Cell(level as u32, levels[level].cell_index(c - lo)),
                    None => Place::Large,
                }
            })
            .collect();
        let mut used = vec![false; levels.len()];
        for (i, p) in placed.iter().enumerate() {
            match *p {
                Place::Cell(level, _) => used[level as usize] = true,
                Place::Large => {
                    let (c, r) = spheres[i];
                    grid.large.push((i as u32, sphere_f32(c, r)));
                }
                Place::Missed => {}
            }
        }
        for (level, _) in levels.iter_mut().zip(&used).filter(|(_, u)| **u) {
            level.cell_start = vec![0; level.cell_count() + 1];
        }
        for p in &placed {
            if let Place::Cell(level, cell) = *p {
                levels[level as usize].cell_start[cell as usize + 1] += 1;
            }
        }
        for level in &mut levels {
            for c in 1..level.cell_start.len() {
                level.cell_start[c] += level.cell_start[c - 1];
            }
            let n = *level.cell_start.last().unwrap_or(&0) as usize;
            level.lights = vec![0; n];
            level.spheres = vec![[0.0; 4]; n];
        }
        let mut cursor: Vec<Vec<u32>> = levels.iter().map(|l| l.cell_start.clone()).collect();
        for (i, p) in placed.iter().enumerate() {
            if let Place::Cell(level, cell) = *p {
                let at = &mut cursor[level as usize][cell as usize];
                let (c, r) = spheres[i];
                let level = &mut levels[level as usize];
                level.lights[*at as usize] = i as u32;
                level.spheres[*at as usize] = sphere_f32(c, r);
                *at += 1;
            }
        }
        levels.retain(|l| !l.lights.is_empty());
        grid.levels = levels;
        grid
    }
}

fn sphere_f32(c: DVec3, r: f64) -> [f32; 4] {
    // Rounding the radius up keeps the f32 sphere around the f64 one.
    [
        c.x as f32,
        c.y as f32,
        c.z as f32,
        (r as f32) * (1.0 + f32::EPSILON),
    ]
}

impl Level {
    fn cell_count(&self) -> usize {
        (self.dims.x * self.dims.y * self.dims.z) as usize
    }

    /// The cell of a point `local` to the grid's origin, clamped.
    fn cell_index(&self, local: DVec3) -> u32 {
        let c = self.cell_xyz(local);
        (c.z as u32 * self.dims.y + c.y as u32) * self.dims.x + c.x as u32
    }

    /// Calls `visit` with the ranges of entries whose lights may touch the
    /// box `lo..hi` (local to the grid's origin): those of the cells within
    /// the level's reach of it. Cells at the grid's faces also hold the
    /// lights beyond them, so they reach out to infinity.
    fn walk(&self, lo: DVec3, hi: DVec3, mut visit: impl FnMut(std::ops::Range<usize>)) {
        let reach = self.reach;
        let a = self.cell_xyz(lo - reach);
        let b = self.cell_xyz(hi + reach);
        let c = self.cell_size;
        let top = self.dims.as_ivec3() - glam::IVec3::ONE;
        // The distance from [lo, hi] to the slab of cell `i` along an axis.
        let gap = |i: i32, top: i32, lo: f64, hi: f64| -> f64 {
            let below = if i == 0 { f64::MIN } else { i as f64 * c };
            let above = if i == top {
                f64::MAX
            } else {
                (i + 1) as f64 * c
            };
            (below - hi).max(lo - above).max(0.0)
        };
        let reach_sq = reach * reach;
        for z in a.z..=b.z {
            let dz = gap(z, top.z, lo.z, hi.z);
            for y in a.y..=b.y {
                let dy = gap(y, top.y, lo.y, hi.y);
                let left = reach_sq - dz * dz - dy * dy;
                if left < 0.0 {
                    continue;
                }
                let dx = left.sqrt();
                let x0 = self.cell_xyz(DVec3::new(lo.x - dx, 0.0, 0.0)).x;
                let x1 = self.cell_xyz(DVec3::new(hi.x + dx, 0.0, 0.0)).x;
                let row = (z as u32 * self.dims.y + y as u32) * self.dims.x;
                let begin = self.cell_start[(row + x0 as u32) as usize] as usize;
                let end = self.cell_start[(row + x1 as u32) as usize + 1] as usize;
                visit(begin..end);
            }
        }
    }

    fn cell_xyz(&self, local: DVec3) -> glam::IVec3 {
        // Truncating a non-negative number floors it (and `f64::floor` is
        // a library call on baseline x86-64).
        let c = (local / self.cell_size).max(DVec3::ZERO);
        let top = self.dims - glam::UVec3::ONE;
        glam::UVec3::new(c.x as u32, c.y as u32, c.z as u32)
            .min(top)
            .as_ivec3()
    }
}

/// Whether a sphere (centre, radius) touches the box `lo..hi`.
#[inline]
fn touches(sphere: [f32; 4], lo: [f32; 3], hi: [f32; 3]) -> bool {
    // Plain compares rather than `f32::max`, whose NaN rules cost
    // instructions (nothing here is NaN).
    let gap = |k: usize| {
        let (below, above) = (lo[k] - sphere[k], sphere[k] - hi[k]);
        let d = if below > above { below } else { above };
        if d > 0.0 { d } else { 0.0 }
    };
    let (dx, dy, dz) = (gap(0), gap(1), gap(2));
    dx * dx + dy * dy + dz * dz <= sphere[3] * sphere[3]
}

/// One band's light lists, as the shader reads them.
#[derive(Debug, Clone, Default)]
pub struct TileLists {
    pub tiles: Vec<TileInfo>,
    /// The lists' rows of tiles, with the lights they found; their
    /// records (each tile's point records, padded to pairs, then its spot
    /// records, likewise) are written by [`TileLists::write_texels`].
    rows: Vec<Row>,
    /// Each row's texels.
    row_texels: Vec<usize>,
    /// The texels of the list of every ranged light, first, when a tile
    /// falls back to it (else 0).
    every_texels: usize,
    texel_count: usize,
    /// Ranged lights listed, summed over covered pixels.
    pub listed_evaluations: u64,
    /// Covered pixels per tile.
    pub covered: Vec<u32>,
    /// Tiles whose lists did not fit and that take every ranged light.
    pub fallback_tiles: u64,
    /// The most listed pairs of any tile.
    pub longest_pairs: u32,
}

/// One tile of a [`Row`].
#[derive(Debug, Clone, Copy)]
struct Found {
    covered: u32,
    points: u32,
    spots: u32,
}

impl Found {
    /// The list's length in texels, padding included.
    fn texels(&self) -> u32 {
        2 * self.points.div_ceil(2) * texels_of::<GpuPoint>()
            + 2 * self.spots.div_ceil(2) * texels_of::<GpuSpot>()
    }
}

/// What one row of tiles found: per tile its covered pixels and how many
/// of `locals` are its points and its spots.
#[derive(Debug, Clone, Default)]
struct Row {
    tiles: Vec<Found>,
    locals: Vec<u32>,
}

/// Scratch for one thread: a tile's pixel boxes, and a stamp per light so
/// that one found from several boxes is listed once.
struct Scratch {
    boxes: Vec<(u32, [f32; 3], [f32; 3])>,
    stamp: Vec<u32>,
    tile: u32,
    points: Vec<u32>,
    spots: Vec<u32>,
}

/// Writes the records of ranged lights `locals` (all points or all spots)
/// at the start of `out`, padded to a whole pair; returns the texels.
fn write_records(out: &mut [Texel], lights: &PackedLights, locals: &[u32], spots: bool) -> usize {
    let mut at = 0;
    for &l in locals {
        let (from, len) = lights.ranged_record(l);
        out[at..at + len].copy_from_slice(&lights.texels[from..from + len]);
        at += len;
    }
    if locals.len() % 2 == 1 {
        let spot: [Texel; 3] = bytemuck::cast(GpuSpot::PADDING);
        let point: [Texel; 2] = bytemuck::cast(GpuPoint::PADDING);
        let pad: &[Texel] = if spots { &spot } else { &point };
        out[at..at + pad.len()].copy_from_slice(pad);
        at += pad.len();
    }
    at
}

impl TileLists {
    /// The texels of all lists.
    pub fn texel_count(&self) -> usize {
        self.texel_count
    }

    /// Writes the lists' records into `out`, [`TileLists::texel_count`]
    /// long, copied from `lights` (as given to [`TileLists::build`]), in
    /// parallel over rows of tiles.
    pub fn write_texels(&self, lights: &PackedLights, out: &mut [Texel]) {
        let ranged_points = lights.ranged_points.lights;
        let (every, mut rest) = out.split_at_mut(self.every_texels);
        if self.every_texels > 0 {
            let points: Vec<u32> = (0..ranged_points).collect();
            let spots: Vec<u32> = (ranged_points..lights.ranged()).collect();
            let n = write_records(every, lights, &points, false);
            write_records(&mut every[n..], lights, &spots, true);
        }
        let mut slices = Vec::with_capacity(self.rows.len());
        for (row, &len) in self.rows.iter().zip(&self.row_texels) {
            let (head, tail) = rest.split_at_mut(len);
            slices.push((row, head));
            rest = tail;
        }
        slices.into_par_iter().for_each(|(row, out)| {
            let mut at = 0;
            let mut locals = &row.locals[..];
            for t in &row.tiles {
                let (points, rest) = locals.split_at(t.points as usize);
                let (spots, rest) = rest.split_at(t.spots as usize);
                locals = rest;
                if t.covered == u32::MAX {
                    continue; // fell back: its lights are in the shared list
                }
                at += write_records(&mut out[at..], lights, points, false);
                at += write_records(&mut out[at..], lights, spots, true);
            }
        });
    }

    /// The lists' texels in one vector.
    #[cfg(test)]
    pub fn texels(&self, lights: &PackedLights) -> Vec<Texel> {
        let mut out = vec![[0.0; 4]; self.texel_count];
        self.write_texels(lights, &mut out);
        out
    }

    /// The lists of the tiles of rows `y0..y0 + rows` of `g`. When the
    /// tiles' own lists would need more than `capacity` lights (padding
    /// included), the tiles with the longest fall back to one list of
    /// every ranged light. The records are written by
    /// [`TileLists::write_texels`].
    pub fn build(
        grid: &LightGrid,
        lights: &PackedLights,
        g: &GBuffer,
        y0: u32,
        rows: u32,
        capacity: u64,
    ) -> TileLists {
        let tiles_x = g.width.div_ceil(TILE);
        let tile_rows = rows.div_ceil(TILE);
        let ranged_points = lights.ranged_points.lights;
        let mut found: Vec<Row> = (0..tile_rows)
            .into_par_iter()
            .map_init(
                || Scratch {
                    boxes: Vec::new(),
                    stamp: vec![0; grid.ranged as usize],
                    tile: 0,
                    points: Vec::new(),
                    spots: Vec::new(),
                },
                |scratch, ty| {
                    let mut row = Row::default();
                    let top = y0 + ty * TILE;
                    for tx in 0..tiles_x {
                        let covered = tile_boxes(grid, g, top, y0 + rows, tx, &mut scratch.boxes);
                        find(grid, ranged_points, scratch);
                        row.tiles.push(Found {
                            covered,
                            points: scratch.points.len() as u32,
                            spots: scratch.spots.len() as u32,
                        });
                        row.locals.extend_from_slice(&scratch.points);
                        row.locals.extend_from_slice(&scratch.spots);
                    }
                    row
                },
            )
            .collect();

        // A list's length in lights, with its padding.
        let length = |t: &Found| (2 * t.points.div_ceil(2) + 2 * t.spots.div_ceil(2)) as u64;
        let mut total: u64 = found.iter().flat_map(|r| &r.tiles).map(length).sum();
        let mut fallback = vec![false; found.iter().map(|r| r.tiles.len()).sum()];
        if total > capacity {
            let lengths: Vec<u64> = found.iter().flat_map(|r| &r.tiles).map(length).collect();
            let mut order: Vec<usize> = (0..lengths.len()).collect();
            order.sort_by_key(|&i| std::cmp::Reverse(lengths[i]));
            for i in order {
                if total <= capacity {
                    break;
                }
                total -= lengths[i];
                fallback[i] = true;
            }
        }

        let mut lists = TileLists::default();
        let info = |first_texel: u32, points: u32, spots: u32| TileInfo {
            first_texel,
            point_pairs: points.div_ceil(2),
            spot_pairs: spots.div_ceil(2),
            pad0: 0,
        };
        // The list of every ranged light first, when a tile falls back.
        let every = Found {
            covered: 0,
            points: ranged_points,
            spots: lights.ranged() - ranged_points,
        };
        if fallback.contains(&true) {
            lists.every_texels = every.texels() as usize;
        }
        let mut offset = lists.every_texels as u32;
        let mut fallback = fallback.into_iter();
        for row in &mut found {
            let start = offset;
            for t in &mut row.tiles {
                lists.covered.push(t.covered);
                if fallback.next() == Some(true) {
                    lists.fallback_tiles += 1;
                    lists.listed_evaluations += t.covered as u64 * lights.ranged() as u64;
                    lists.tiles.push(info(0, every.points, every.spots));
                    t.covered = u32::MAX; // marks it for write_texels
                    continue;
                }
                lists.listed_evaluations += t.covered as u64 * (t.points + t.spots) as u64;
                lists.tiles.push(info(offset, t.points, t.spots));
                offset += t.texels();
            }
            lists.row_texels.push((offset - start) as usize);
        }
        lists.texel_count = offset as usize;
        lists.rows = found;
        lists.longest_pairs = lists
            .tiles
            .iter()
            .map(|t| t.point_pairs + t.spot_pairs)
            .max()
            .unwrap_or(0);
        lists
    }
}

/// Covered pixels per tile of rows `y0..y0 + rows` of `g`, in tile order.
pub fn covered_per_tile(g: &GBuffer, y0: u32, rows: u32) -> Vec<u32> {
    let tiles_x = g.width.div_ceil(TILE);
    (0..rows.div_ceil(TILE))
        .into_par_iter()
        .flat_map_iter(|ty| {
            let mut counts = vec![0u32; tiles_x as usize];
            let top = y0 + ty * TILE;
            for y in top..(top + TILE).min(y0 + rows) {
                let row = y as usize * g.width as usize;
                for x in 0..g.width {
                    if !g.is_empty_pixel(row + x as usize) {
                        counts[(x / TILE) as usize] += 1;
                    }
                }
            }
            counts
        })
        .collect()
}

/// The boxes of the covered pixels of tile `tx` whose first row is `top`
/// (rows from `bottom` on belong to the next band): one box, or one per
/// grid cell when they spread wider than a cell. Returns the covered
/// pixel count.
fn tile_boxes(
    grid: &LightGrid,
    g: &GBuffer,
    top: u32,
    bottom: u32,
    tx: u32,
    boxes: &mut Vec<(u32, [f32; 3], [f32; 3])>,
) -> u32 {
    boxes.clear();
    let (x0, x1) = (tx * TILE, ((tx + 1) * TILE).min(g.width));
    let rows = top..(top + TILE).min(bottom);
    let pixels = || {
        rows.clone().flat_map(move |y| {
            let row = y as usize * g.width as usize;
            (x0..x1).map(move |x| row + x as usize)
        })
    };
    let mut covered = 0;
    let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
    for i in pixels().filter(|&i| !g.is_empty_pixel(i)) {
        covered += 1;
        let p = g.position[i];
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    if covered == 0 {
        return 0;
    }
    let size = grid.group_size;
    if (0..3).all(|k| hi[k] - lo[k] <= size) {
        boxes.push((0, lo, hi));
        return covered;
    }
    // Grouped by cells of that size (any grouping is exact; this one
    // keeps each box within a cell).
    let origin = grid.origin.as_vec3().to_array();
    for i in pixels().filter(|&i| !g.is_empty_pixel(i)) {
        let p = g.position[i];
        let c = [0, 1, 2].map(|k| ((p[k] - origin[k]) / size).max(0.0) as u32);
        let key = c[0] ^ c[1].rotate_left(11) ^ c[2].rotate_left(22);
        match boxes.iter_mut().find(|(k, _, _)| *k == key) {
            Some((_, lo, hi)) => {
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            None => boxes.push((key, p, p)),
        }
    }
    covered
}

/// Fills `scratch.points` and `scratch.spots` with the ranged-local
/// lights whose spheres touch one of `scratch.boxes`.
fn find(grid: &LightGrid, ranged_points: u32, scratch: &mut Scratch) {
    scratch.points.clear();
    scratch.spots.clear();
    scratch.tile = scratch.tile.wrapping_add(1);
    if scratch.tile == 0 {
        // Once in 2^32 tiles: stamps from long ago could read as this one.
        scratch.stamp.fill(0);
        scratch.tile = 1;
    }
    let stamp = scratch.tile;
    let Scratch {
        boxes,
        stamp: stamps,
        points,
        spots,
        ..
    } = scratch;
    let mut take = |local: u32, stamps: &mut [u32]| {
        stamps[local as usize] = stamp;
        if local < ranged_points {
            points.push(local);
        } else {
            spots.push(local);
        }
    };
    for &(_, lo, hi) in boxes.iter() {
        let (lo64, hi64) = (
            DVec3::from(lo.map(f64::from)) - grid.origin,
            DVec3::from(hi.map(f64::from)) - grid.origin,
        );
        for level in &grid.levels {
            level.walk(lo64, hi64, |range| {
                let lights = &level.lights[range.clone()];
                for (&local, &sphere) in lights.iter().zip(&level.spheres[range]) {
                    if touches(sphere, lo, hi) && stamps[local as usize] != stamp {
                        take(local, stamps);
                    }
                }
            });
        }
    }
    for &(local, sphere) in &grid.large {
        if stamps[local as usize] != stamp
            && boxes.iter().any(|&(_, lo, hi)| touches(sphere, lo, hi))
        {
            take(local, stamps);
        }
    }
    // In light order, so that fetches walk the light buffer forwards.
    points.sort_unstable();
    spots.sort_unstable();
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::types::PackedLights;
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

    /// Lights of many sizes (several grid levels, and some larger than
    /// the whole grid) over a G-buffer with a depth step inside tiles.
    fn crowd() -> (Vec<Light>, GBuffer) {
        let mut g = GBuffer::empty(37, 29);
        for y in 0..29 {
            for x in 0..37 {
                let i = (y * 37 + x) as usize;
                // A floor, and a wall nearer the camera from x = 20 on.
                let far = x < 20;
                g.position[i] = if far {
                    [x as f32 * 0.1, 0.0, y as f32 * 0.1]
                } else {
                    [x as f32 * 0.1, 1.0 + y as f32 * 0.05, -2.0]
                };
                g.normal[i] = if (x + y) % 11 == 0 {
                    [0.0; 3]
                } else {
                    [0.0, 1.0, 0.0]
                };
            }
        }
        let mut lights = Vec::new();
        let mut seed = 7u32;
        let mut next = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f64 / (1 << 24) as f64
        };
        for k in 0..600 {
            let p = DVec3::new(next() * 4.0 - 0.3, next() * 2.5 - 0.5, next() * 5.0 - 3.0);
            let r = [0.02, 0.1, 0.3, 1.0, 40.0][k % 5] * (0.5 + next());
            let kind = if k % 3 == 0 {
                LightKind::Spot {
                    position: p,
                    direction: DVec3::new(next() - 0.5, -1.0, next() - 0.5).normalize(),
                    cone_angle_deg: 10.0 + 170.0 * next(),
                    exponent: 1.0,
                }
            } else {
                LightKind::Point { position: p }
            };
            lights.push(Light {
                kind,
                color: DVec3::ONE,
                range: Some(r),
                falloff: Falloff::InverseSquare,
            });
        }
        // Points first, then spots, as the GPU order has them.
        lights.sort_by_key(|l| matches!(l.kind, LightKind::Spot { .. }));
        (lights, g)
    }

    /// Every light whose sphere holds a covered pixel of a tile is in
    /// that tile's list, once: the walk against a brute-force test.
    #[test]
    fn lists_hold_every_light_that_reaches_a_tile() {
        let (lights, g) = crowd();
        let packed = PackedLights::pack(&lights);
        let ranged: Vec<&Light> = lights.iter().collect();
        let (mut lo, mut hi) = (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN));
        for i in (0..g.pixel_count()).filter(|&i| !g.is_empty_pixel(i)) {
            let p = DVec3::from(g.position[i].map(f64::from));
            (lo, hi) = (lo.min(p), hi.max(p));
        }
        let grid = LightGrid::build(&ranged, lo, hi);
        assert!(grid.levels.len() >= 3, "the sizes span several levels");
        assert!(
            !grid.large.is_empty(),
            "and some lights are larger than the grid"
        );
        // Records are copies: a light is known by its position (all differ).
        let light_at: std::collections::HashMap<[u32; 3], u32> = (0..lights.len() as u32)
            .map(|l| {
                let (at, _) = packed.ranged_record(l);
                ([0, 1, 2].map(|k| packed.texels[at][k].to_bits()), l)
            })
            .collect();
        for (y0, rows) in [(0, 29), (3, 17)] {
            let lists = TileLists::build(&grid, &packed, &g, y0, rows, u64::MAX);
            let texels = lists.texels(&packed);
            let tiles_x = g.width.div_ceil(TILE);
            for (t, info) in lists.tiles.iter().enumerate() {
                let first = info.first_texel as usize;
                let spots = first + 4 * info.point_pairs as usize;
                let records = (first..spots)
                    .step_by(2)
                    .chain((spots..spots + 6 * info.spot_pairs as usize).step_by(3));
                let listed: Vec<u32> = records
                    .filter_map(|at| {
                        let key: [u32; 3] = [0, 1, 2].map(|k| texels[at][k].to_bits());
                        light_at.get(&key).copied()
                    })
                    .collect();
                let pads = 2 * (info.point_pairs + info.spot_pairs) as usize - listed.len();
                assert!(pads <= 2, "tile {t}: at most one padding record a kind");
                let mut unique = listed.clone();
                unique.sort_unstable();
                unique.dedup();
                assert_eq!(unique.len(), listed.len(), "tile {t}: a light listed twice");
                let (tx, ty) = (t as u32 % tiles_x, t as u32 / tiles_x);
                for (l, light) in lights.iter().enumerate() {
                    let (c, r) = bounding_sphere(light).unwrap();
                    let reaches = (ty * TILE..((ty + 1) * TILE).min(rows)).any(|y| {
                        (tx * TILE..((tx + 1) * TILE).min(g.width)).any(|x| {
                            let i = ((y0 + y) * g.width + x) as usize;
                            !g.is_empty_pixel(i)
                                && (DVec3::from(g.position[i].map(f64::from)) - c).length() < r
                        })
                    });
                    if reaches {
                        assert!(
                            listed.contains(&(l as u32)),
                            "band at {y0}, tile {t}: light {l} reaches it but is not listed"
                        );
                    }
                }
            }
        }
    }

    /// Lists that do not fit fall back, longest first, to one shared list
    /// of every ranged light; the rest keep their own.
    #[test]
    fn lists_that_do_not_fit_fall_back_longest_first() {
        let (lights, g) = crowd();
        let packed = PackedLights::pack(&lights);
        let ranged: Vec<&Light> = lights.iter().collect();
        let grid = LightGrid::build(
            &ranged,
            DVec3::new(0.0, 0.0, -2.0),
            DVec3::new(3.7, 2.5, 2.9),
        );
        let roomy = TileLists::build(&grid, &packed, &g, 0, 29, u64::MAX);
        assert_eq!(roomy.fallback_tiles, 0);
        let own = |t: &TileInfo| 2 * (t.point_pairs + t.spot_pairs) as u64;
        let total: u64 = roomy.tiles.iter().map(own).sum();
        let tight = TileLists::build(&grid, &packed, &g, 0, 29, total / 2);
        assert!(tight.fallback_tiles > 0);
        let every = lights.len() as u64 + 2;
        assert!(tight.texel_count() as u64 <= 3 * (total / 2 + every));
        let shortest_fallen = roomy
            .tiles
            .iter()
            .zip(&tight.tiles)
            .filter(|(_, t)| t.first_texel == 0 && own(t) >= lights.len() as u64)
            .map(|(r, _)| own(r))
            .min()
            .unwrap();
        let longest_kept = roomy
            .tiles
            .iter()
            .zip(&tight.tiles)
            .filter(|(_, t)| t.first_texel != 0)
            .map(|(r, _)| own(r))
            .max()
            .unwrap();
        assert!(
            shortest_fallen >= longest_kept,
            "the longest lists fall back first"
        );
        assert!(tight.listed_evaluations >= roomy.listed_evaluations);
    }
}
