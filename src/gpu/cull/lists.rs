//! A band's tile lists: per 8×8 tile, the ranged lights whose bounding
//! spheres touch its surface points, found among its block's candidates
//! from the light grid, and written as copies of the lights' records in
//! the layout `shade.comp` reads.

use std::ops::Range;

use glam::DVec3;
use rayon::prelude::*;

use super::grid::{LightGrid, Spheres};
use super::records::write_records;
use super::tile_boxes::{
    Lanes, PixelBox, Summary, add_to_group, group_key, grow, row_summaries, tile_boxes,
};
use crate::gbuffer::GBuffer;
use crate::gpu::pack::lights::PackedLights;
use crate::gpu::types::{GpuPoint, GpuSpot, TILE, Texel, TileInfo, texels_of};

/// Which of the eight spheres from entry `at` of `spheres` touch the box
/// `lo..hi`, as bits: the gap from the box to the centre along each axis
/// (0 inside), squared and summed, against the squared radius.
/// Branch-free, so that the compiler keeps the eight in SIMD lanes; the
/// caller masks off entries past its range.
#[inline]
fn touch_mask(spheres: &Spheres, at: usize, lo: [f32; 3], hi: [f32; 3]) -> u32 {
    let (x, y, z, r2) = (
        &spheres.x[at..at + 8],
        &spheres.y[at..at + 8],
        &spheres.z[at..at + 8],
        &spheres.r2[at..at + 8],
    );
    let mut mask = 0;
    for j in 0..8 {
        // Plain compares rather than `f32::max`, whose NaN rules cost
        // instructions (nothing here is NaN).
        let gap = |c: f32, lo: f32, hi: f32| {
            let (below, above) = (lo - c, c - hi);
            let d = if below > above { below } else { above };
            if d > 0.0 { d } else { 0.0 }
        };
        let (dx, dy, dz) = (
            gap(x[j], lo[0], hi[0]),
            gap(y[j], lo[1], hi[1]),
            gap(z[j], lo[2], hi[2]),
        );
        mask |= ((dx * dx + dy * dy + dz * dz <= r2[j]) as u32) << j;
    }
    mask
}

/// Calls `hit` with each entry of `range` of `spheres` whose sphere
/// touches the box `lo..hi`, in entry order, eight at a time; the padding
/// after the last entry lets the last chunk be read whole.
#[inline]
fn touching(
    spheres: &Spheres,
    range: Range<usize>,
    lo: [f32; 3],
    hi: [f32; 3],
    mut hit: impl FnMut(usize),
) {
    let mut at = range.start;
    while at < range.end {
        let n = (range.end - at).min(8);
        let mut mask = touch_mask(spheres, at, lo, hi) & ((1u32 << n) - 1);
        while mask != 0 {
            hit(at + mask.trailing_zeros() as usize);
            mask &= mask - 1;
        }
        at += 8;
    }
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
    /// Sphere–box tests done: the grid's entries walked, and each tile's
    /// candidates times its boxes.
    pub tests: u64,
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

/// Scratch for one thread, kept from block to block: the lanes a row of
/// tiles is read into and the [`Summary`] of each tile of the block's
/// rows; the block's tiles' pixel boxes, tile after tile, with where each
/// tile's end and its covered pixels; the boxes the block's candidates are
/// gathered for; the candidates found, as (light, entry) keys, and their
/// spheres.
#[derive(Default)]
struct Scratch {
    lanes: Vec<Lanes>,
    summaries: Vec<Summary>,
    boxes: Vec<PixelBox>,
    tiles: Vec<(usize, u32)>,
    queries: Vec<PixelBox>,
    keys: Vec<u64>,
    candidates: Spheres,
    /// The candidates that touch each quadrant's box.
    quadrants: [Spheres; 4],
    /// Sphere–box tests done.
    tests: u64,
}

/// Tiles along each side of a block, whose candidate lights are gathered
/// from the grid once for all its tiles and then tested against each
/// tile's boxes.
const BLOCK: u32 = 4;

/// The quadrant of 2×2 tiles of a block that its tile `k` lies in (tiles
/// numbered row by row, `cols` a row).
fn quadrant(k: usize, cols: usize) -> usize {
    (k / cols / 2) * 2 + (k % cols) / 2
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
        let block_rows = tile_rows.div_ceil(BLOCK);
        let tests = std::sync::atomic::AtomicU64::new(0);
        let mut found: Vec<Row> = (0..block_rows)
            .into_par_iter()
            .map_init(Scratch::default, |scratch, by| {
                scratch.tests = 0;
                let tys = by * BLOCK..((by + 1) * BLOCK).min(tile_rows);
                let mut found: Vec<Row> = tys.clone().map(|_| Row::default()).collect();
                let bottom = y0 + rows;
                scratch.summaries.clear();
                for ty in tys.clone() {
                    let top = y0 + ty * TILE;
                    row_summaries(g, top, bottom, &mut scratch.lanes, &mut scratch.summaries);
                }
                for bx in (0..tiles_x).step_by(BLOCK as usize) {
                    let txs = bx..(bx + BLOCK).min(tiles_x);
                    scratch.boxes.clear();
                    scratch.tiles.clear();
                    for ty in tys.clone() {
                        for tx in txs.clone() {
                            let top = y0 + ty * TILE;
                            let at = (ty - tys.start) * tiles_x + tx;
                            let summary = scratch.summaries[at as usize];
                            let span = (top, bottom);
                            tile_boxes(grid, g, summary, span, tx, &mut scratch.boxes);
                            scratch.tiles.push((scratch.boxes.len(), summary.covered));
                        }
                    }
                    gather(grid, scratch);
                    split_quadrants(scratch, txs.len());
                    let mut first = 0;
                    for (k, &(end, covered)) in scratch.tiles.iter().enumerate() {
                        let row = &mut found[k / txs.len()];
                        let before = row.locals.len();
                        let boxes = &scratch.boxes[first..end];
                        let near = &scratch.quadrants[quadrant(k, txs.len())];
                        select(near, boxes, &mut row.locals);
                        if !boxes.is_empty() {
                            scratch.tests += (near.len() * boxes.len()) as u64;
                        }
                        first = end;
                        // In light order, the points first.
                        let listed = &row.locals[before..];
                        let points = listed.partition_point(|&l| l < ranged_points) as u32;
                        row.tiles.push(Found {
                            covered,
                            points,
                            spots: listed.len() as u32 - points,
                        });
                    }
                }
                tests.fetch_add(scratch.tests, std::sync::atomic::Ordering::Relaxed);
                found
            })
            .flat_map_iter(|found| found)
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

        let mut lists = TileLists {
            tests: tests.into_inner(),
            ..TileLists::default()
        };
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

/// Splits the block's candidates by quadrant of 2×2 tiles (`cols` tiles a
/// row): each quadrant keeps, in order, those that touch the box around
/// its tiles' boxes, one test a candidate, and its tiles test only those.
/// A light that touches a tile's box touches its quadrant's (the box is
/// their exact minimum and maximum, and the test is monotone in the box),
/// so the lists are the same; a small light is tested against the tiles
/// of one or two quadrants rather than all 16.
fn split_quadrants(scratch: &mut Scratch, cols: usize) {
    let mut boxes: [Option<([f32; 3], [f32; 3])>; 4] = [None; 4];
    let mut first = 0;
    for (k, &(end, _)) in scratch.tiles.iter().enumerate() {
        for &(_, lo, hi) in &scratch.boxes[first..end] {
            let b = boxes[quadrant(k, cols)].get_or_insert((lo, hi));
            for a in 0..3 {
                b.0[a] = b.0[a].min(lo[a]);
                b.1[a] = b.1[a].max(hi[a]);
            }
        }
        first = end;
    }
    let candidates = &scratch.candidates;
    for (near, b) in scratch.quadrants.iter_mut().zip(boxes) {
        near.clear();
        if let Some((lo, hi)) = b {
            scratch.tests += candidates.len() as u64;
            touching(candidates, 0..candidates.len(), lo, hi, |e| {
                near.push(candidates, e)
            });
        }
        near.pad();
    }
}

/// Gathers into `scratch.candidates` the lights whose spheres touch a box
/// that holds some of the block's tile boxes, each once, in light order:
/// the tile boxes in one box, or, where they spread wider than a grid
/// cell, grouped by the cell of their centre. Every light that touches a
/// tile box touches the box that holds it, so the candidates hold each
/// tile's list. A light sits in one cell of one level, and one box walks
/// each cell once, so only a block of several boxes can find a light
/// twice.
fn gather(grid: &LightGrid, scratch: &mut Scratch) {
    let Scratch {
        boxes,
        queries,
        keys,
        candidates,
        tests,
        ..
    } = scratch;
    queries.clear();
    keys.clear();
    candidates.clear();
    if boxes.is_empty() {
        candidates.pad();
        return;
    }
    let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
    for (_, a, b) in boxes.iter() {
        grow(&mut lo, &mut hi, *a, *b);
    }
    let size = grid.group_size;
    if (0..3).all(|k| hi[k] - lo[k] <= size) {
        queries.push((0, lo, hi));
    } else {
        let origin = grid.origin.as_vec3().to_array();
        for (_, a, b) in boxes.iter() {
            let centre = [0, 1, 2].map(|k| 0.5 * (a[k] + b[k]));
            add_to_group(queries, 0, group_key(centre, origin, size), *a, *b);
        }
    }
    // (light, entry) keys; the large lights' entries follow the grid's.
    let large = grid.spheres.light.len();
    for &(_, lo, hi) in queries.iter() {
        let (lo64, hi64) = (
            DVec3::from(lo.map(f64::from)) - grid.origin,
            DVec3::from(hi.map(f64::from)) - grid.origin,
        );
        let spheres = &grid.spheres;
        for level in &grid.levels {
            level.walk(lo64, hi64, |range| {
                *tests += range.len() as u64;
                touching(spheres, range, lo, hi, |e| {
                    keys.push((spheres.light[e] as u64) << 32 | e as u64)
                });
            });
        }
        *tests += grid.large.len() as u64;
        touching(&grid.large, 0..grid.large.len(), lo, hi, |e| {
            keys.push((grid.large.light[e] as u64) << 32 | (large + e) as u64)
        });
    }
    keys.sort_unstable();
    if queries.len() > 1 {
        keys.dedup();
    }
    for &key in keys.iter() {
        let e = key as u32 as usize;
        let (from, e) = if e < large {
            (&grid.spheres, e)
        } else {
            (&grid.large, e - large)
        };
        candidates.push(from, e);
    }
    candidates.pad();
}

/// Appends to `out` the candidates' lights whose spheres touch one of
/// `boxes` (a tile's), in the candidates' order.
fn select(candidates: &Spheres, boxes: &[PixelBox], out: &mut Vec<u32>) {
    // A tile with no covered pixel lists nothing.
    let n = if boxes.is_empty() {
        0
    } else {
        candidates.len()
    };
    // Each chunk's eight lights are written in turn, each kept by moving
    // past it: no branch on which of them touch (a loop over the mask's
    // bits mispredicted once a chunk).
    let start = out.len();
    out.resize(start + n.next_multiple_of(8), 0);
    let listed = &mut out[start..];
    let mut len = 0;
    let mut at = 0;
    while at < n {
        let mut mask = 0;
        for &(_, lo, hi) in boxes {
            mask |= touch_mask(candidates, at, lo, hi);
        }
        mask &= (1u32 << (n - at).min(8)) - 1;
        for (j, &light) in candidates.light[at..at + 8].iter().enumerate() {
            listed[len] = light;
            len += (mask >> j & 1) as usize;
        }
        at += 8;
    }
    out.truncate(start + len);
}

/// Adds lists `tiles` (records in `texels`, as many as they take) to
/// `digest` (0: none yet), FNV-1a over each tile's info, then every
/// texel's bits: equal digests, equal lists.
pub fn digest_lists(digest: &mut u64, tiles: &[TileInfo], texels: &[Texel]) {
    let mut h = if *digest == 0 {
        0xcbf2_9ce4_8422_2325u64
    } else {
        *digest
    };
    let mut add = |v: u64| {
        h ^= v;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    };
    for t in tiles {
        add(t.first_texel as u64);
        add(t.point_pairs as u64);
        add(t.spot_pairs as u64);
    }
    for texel in texels {
        for v in texel {
            add(v.to_bits() as u64);
        }
    }
    *digest = h;
}

/// The light-pixel pairs that lists `tiles` (records in `texels`) of rows
/// `y0..y0 + rows` of `g` list, and those that contribute: the pixel is
/// covered and lies inside the light's range (and, for a spot, its cone).
/// Padding records are not counted. Exact, in f64, in parallel over tiles.
pub fn list_pairs(
    tiles: &[TileInfo],
    texels: &[Texel],
    g: &GBuffer,
    y0: u32,
    rows: u32,
) -> (u64, u64) {
    use glam::DVec3;
    use rayon::prelude::*;
    let tiles_x = g.width.div_ceil(TILE);
    let v = |t: &Texel| DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64);
    tiles
        .par_iter()
        .enumerate()
        .map(|(t, info)| {
            let (tx, ty) = (t as u32 % tiles_x, t as u32 / tiles_x);
            let pixels: Vec<DVec3> = (ty * TILE..((ty + 1) * TILE).min(rows))
                .flat_map(|y| {
                    (tx * TILE..((tx + 1) * TILE).min(g.width))
                        .map(move |x| ((y0 + y) * g.width + x) as usize)
                })
                .filter(|&i| !g.is_empty_pixel(i))
                .map(|i| DVec3::from(g.position[i].map(f64::from)))
                .collect();
            if pixels.is_empty() {
                return (0, 0);
            }
            let first = info.first_texel as usize;
            let (pn, sn) = (
                texels_of::<GpuPoint>() as usize,
                texels_of::<GpuSpot>() as usize,
            );
            let points = (0..2 * info.point_pairs as usize).map(|k| first + pn * k);
            let spot_start = first + 2 * pn * info.point_pairs as usize;
            let spots = (0..2 * info.spot_pairs as usize).map(|k| spot_start + sn * k);
            let (mut listed, mut contributing) = (0u64, 0u64);
            for at in points {
                let Some(record) = texels.get(at..at + pn) else {
                    continue;
                };
                if record[1][3] == 0.0 {
                    continue; // padding: code 0
                }
                let (pos, inv_r2) = (v(&record[0]), record[0][3] as f64);
                listed += pixels.len() as u64;
                contributing += pixels
                    .iter()
                    .filter(|p| (**p - pos).length_squared() * inv_r2 < 1.0)
                    .count() as u64;
            }
            for at in spots {
                let Some(record) = texels.get(at..at + sn) else {
                    continue;
                };
                if record[2][3] > 1.0 {
                    continue; // padding: outside any cone
                }
                let (pos, inv_r2) = (v(&record[0]), record[0][3] as f64);
                let (dir, cos_half) = (v(&record[2]), record[2][3] as f64);
                listed += pixels.len() as u64;
                contributing += pixels
                    .iter()
                    .filter(|p| {
                        let d = **p - pos;
                        let inside = d.length_squared() * inv_r2 < 1.0;
                        inside && d.normalize_or_zero().dot(dir) >= cos_half
                    })
                    .count() as u64;
            }
            (listed, contributing)
        })
        .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::cull::LightGrid;
    use crate::gpu::cull::grid::bounding_sphere;
    use crate::gpu::pack::lights::PackedLights;
    use crate::scene::{Falloff, Light, LightKind, Scene};

    /// Lights of many sizes (several grid levels, and some larger than
    /// the whole grid) over a G-buffer with a depth step inside tiles.
    fn crowd() -> (Vec<Light>, GBuffer) {
        let mut g = GBuffer::empty(37, 29).unwrap();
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
            grid.large.len() > 0,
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

    /// What `lists_are_the_ones_recorded_before` digested at 7276123.
    const RECORDED_CROWD: [u64; 4] = [
        0x8553_3b98_26da_4a61,
        0x5f39_3449_b997_14da,
        0x23dd_52cc_5ef6_70e8,
        0xb582_5319_a762_2516,
    ];
    const RECORDED_DENSE: [u64; 4] = [
        0x105b_21af_342e_d9f8,
        0x24ee_ea09_36a2_cef7,
        0x286e_82d3_c505_f732,
        0xe861_a660_fda0_cf8b,
    ];

    /// FNV-1a over a band's lists ([`digest_lists`]), then its fallback
    /// tiles and light evaluations.
    fn lists_digest(lists: &TileLists, lights: &PackedLights) -> u64 {
        let mut h = 0;
        digest_lists(&mut h, &lists.tiles, &lists.texels(lights));
        let mut add = |v: u64| {
            h ^= v;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        };
        add(lists.fallback_tiles);
        add(lists.listed_evaluations);
        h
    }

    /// The lists of `lights` over `g` for bands `bands`, digested, with
    /// room for every list and with room for half of them.
    fn digests(lights: &[Light], g: &GBuffer, bands: &[(u32, u32)]) -> Vec<u64> {
        let groups = crate::gpu::pack::lights::kind_groups(lights);
        let packed = PackedLights::from_groups(&groups);
        let ranged = groups.ranged();
        let (mut lo, mut hi) = (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN));
        for i in (0..g.pixel_count()).filter(|&i| !g.is_empty_pixel(i)) {
            let p = DVec3::from(g.position[i].map(f64::from));
            (lo, hi) = (lo.min(p), hi.max(p));
        }
        let grid = LightGrid::build(&ranged, lo, hi);
        let mut out = Vec::new();
        for &(y0, rows) in bands {
            let roomy = TileLists::build(&grid, &packed, g, y0, rows, u64::MAX);
            let listed: u64 = roomy
                .tiles
                .iter()
                .map(|t| 2 * (t.point_pairs + t.spot_pairs) as u64)
                .sum();
            let tight = TileLists::build(&grid, &packed, g, y0, rows, listed / 2);
            out.push(lists_digest(&roomy, &packed));
            out.push(lists_digest(&tight, &packed));
        }
        out
    }

    /// The lists are exactly what they were before culling was made
    /// faster (digests recorded at 7276123): the same lights per tile, in
    /// the same order, with the same fallbacks.
    #[test]
    fn lists_are_the_ones_recorded_before() {
        let (lights, g) = crowd();
        let crowd = digests(&lights, &g, &[(0, 29), (3, 17)]);
        // `vkshade bench`'s ranged scenes at 320x180 (its constant density:
        // range 17.5 / count^(1/3)), as a scene file's light set.
        let bench = |kind: &str, count: u32, cone: &str| {
            let range = 17.5 * (count as f64).powf(-1.0 / 3.0);
            let json = format!(
                r#"{{"camera": {{"position": [0, 2.6, 7.8]}}, "materials": [{{}}],
                    "light_sets": [{{"kind": "{kind}", "count": {count}, "seed": 1,
                        "bounds": {{"min": [-6, 0.05, -6], "max": [6, 2.5, 6]}},
                        "luminance": [0.02, 0.06], "range": [{range:?}, {range:?}],
                        "falloff": "inverse_square" {cone}}}],
                    "gbuffer": {{"procedural": {{"preset": "demo", "width": 320, "height": 180, "fov_deg": 42}}}}}}"#
            );
            let scene = Scene::parse(&json, "bench", std::path::Path::new(".")).unwrap();
            let g = GBuffer::for_scene(&scene).unwrap();
            (scene, g)
        };
        let (points, g) = bench("point", 65536, "");
        let (spots, _) = bench(
            "spot",
            4096,
            r#", "cone_angle": [40, 90], "exponent": [1, 4]"#,
        );
        let mut mixed = points.lights.clone();
        mixed.extend(spots.lights.iter().map(|l| Light {
            range: l.range.map(|r| r * 0.5),
            ..*l
        }));
        let dense = digests(&mixed, &g, &[(0, 180), (40, 77)]);
        assert_eq!(crowd, RECORDED_CROWD);
        assert_eq!(dense, RECORDED_DENSE);
    }
}
