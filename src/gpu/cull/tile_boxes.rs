//! The geometry of a band's tiles: their covered pixels, counted, and the
//! boxes around them that the lights are tested against. One box a tile,
//! or, where its pixels spread wider than a grid cell (a silhouette
//! against the ground behind it), one box per cell, keyed by the cell.

use rayon::prelude::*;

use super::grid::LightGrid;
use crate::gbuffer::{EMPTY_NORMAL_LENGTH, GBuffer};
use crate::gpu::types::TILE;

/// A box around some of a tile's covered pixels: the key of the grouping
/// cell it was made for, and its corners.
pub(super) type PixelBox = (u32, [f32; 3], [f32; 3]);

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

/// The covered pixels of each tile of one row of tiles, counted, and
/// their box.
#[derive(Debug, Clone, Copy)]
pub(super) struct Summary {
    pub(super) covered: u32,
    lo: [f32; 3],
    hi: [f32; 3],
}

/// A tile's [`Summary`] while its rows are read: a lane per pixel column,
/// so that the compiler keeps the lanes in SIMD registers.
#[derive(Clone, Copy)]
pub(super) struct Lanes {
    covered: [u32; TILE as usize],
    lo: [[f32; TILE as usize]; 3],
    hi: [[f32; TILE as usize]; 3],
}

impl Lanes {
    const EMPTY: Lanes = Lanes {
        covered: [0; TILE as usize],
        lo: [[f32::MAX; TILE as usize]; 3],
        hi: [[f32::MIN; TILE as usize]; 3],
    };

    /// Adds the `TILE` pixels of a tile's row, without branches: the test
    /// of [`GBuffer::is_empty_pixel`], and plain compares (which make the
    /// box `f32::min`/`max` make of finite positions).
    #[inline]
    fn add(&mut self, normal: &[[f32; 3]], position: &[[f32; 3]]) {
        const N: usize = TILE as usize;
        let normal: &[[f32; 3]; N] = normal.try_into().expect("a tile's row");
        let position: &[[f32; 3]; N] = position.try_into().expect("a tile's row");
        for j in 0..N {
            let [x, y, z] = normal[j];
            let empty = (x * x + y * y + z * z).sqrt() < EMPTY_NORMAL_LENGTH;
            let covered = !empty;
            self.covered[j] += covered as u32;
            for (k, &v) in position[j].iter().enumerate() {
                let (low, high) = if covered {
                    (v, v)
                } else {
                    (f32::MAX, f32::MIN)
                };
                let (lo, hi) = (&mut self.lo[k][j], &mut self.hi[k][j]);
                *lo = if low < *lo { low } else { *lo };
                *hi = if high > *hi { high } else { *hi };
            }
        }
    }

    fn summary(&self) -> Summary {
        let fold = |lanes: &[f32; TILE as usize], pick: fn(f32, f32) -> f32| {
            lanes.iter().copied().fold(lanes[0], pick)
        };
        Summary {
            covered: self.covered.iter().sum(),
            lo: self.lo.map(|l| fold(&l, f32::min)),
            hi: self.hi.map(|h| fold(&h, f32::max)),
        }
    }
}

/// Appends to `out` the [`Summary`] of each tile of the row of tiles whose
/// first image row is `top` (rows from `bottom` on belong to the next
/// band), reading its pixels row after row, as they lie in memory (tile
/// by tile, in short runs from many rows, the lists took 1.3 times as
/// long).
pub(super) fn row_summaries(
    g: &GBuffer,
    top: u32,
    bottom: u32,
    lanes: &mut Vec<Lanes>,
    out: &mut Vec<Summary>,
) {
    let width = g.width as usize;
    let whole = width / TILE as usize;
    let tiles = width.div_ceil(TILE as usize);
    lanes.clear();
    lanes.resize(whole, Lanes::EMPTY);
    let first = out.len();
    out.resize(
        first + tiles,
        Summary {
            covered: 0,
            lo: [f32::MAX; 3],
            hi: [f32::MIN; 3],
        },
    );
    let rows = top..(top + TILE).min(bottom);
    for y in rows.clone() {
        let row = y as usize * width..(y as usize + 1) * width;
        let n = TILE as usize;
        let normals = g.normal[row.clone()].chunks_exact(n);
        let positions = g.position[row].chunks_exact(n);
        for ((lanes, normal), position) in lanes.iter_mut().zip(normals).zip(positions) {
            lanes.add(normal, position);
        }
    }
    for (s, lanes) in out[first..].iter_mut().zip(lanes.iter()) {
        *s = lanes.summary();
    }
    if whole < tiles {
        // The narrower last tile, pixel by pixel.
        let s = &mut out[first + whole];
        for y in rows {
            let row = y as usize * width;
            for i in row + whole * TILE as usize..row + width {
                if !g.is_empty_pixel(i) {
                    s.covered += 1;
                    grow(&mut s.lo, &mut s.hi, g.position[i], g.position[i]);
                }
            }
        }
    }
}

/// Appends to `boxes` the boxes of the covered pixels of tile `tx`, whose
/// first row is `top` (rows from `bottom` on belong to the next band) and
/// whose pixels `summary` holds: one box, or one per grid cell when they
/// spread wider than a cell.
pub(super) fn tile_boxes(
    grid: &LightGrid,
    g: &GBuffer,
    summary: Summary,
    (top, bottom): (u32, u32),
    tx: u32,
    boxes: &mut Vec<PixelBox>,
) {
    let Summary { covered, lo, hi } = summary;
    let size = grid.group_size;
    if covered == 0 {
        return;
    }
    if (0..3).all(|k| hi[k] - lo[k] <= size) {
        boxes.push((0, lo, hi));
        return;
    }
    // Grouped by cells of that size (any grouping is exact; this one
    // keeps each box within a cell): the tile read again, which only the
    // few tiles on a silhouette need.
    let (x0, x1) = (tx * TILE, ((tx + 1) * TILE).min(g.width));
    let origin = grid.origin.as_vec3().to_array();
    let first = boxes.len();
    for y in top..(top + TILE).min(bottom) {
        let row = y as usize * g.width as usize;
        for i in row + x0 as usize..row + x1 as usize {
            if g.is_empty_pixel(i) {
                continue;
            }
            let p = g.position[i];
            add_to_group(boxes, first, group_key(p, origin, size), p, p);
        }
    }
}

/// The key of the cell of size `size` (from `origin`) that holds `p`: a
/// product with `1 / size` rather than a quotient, which every Vulkan
/// device rounds as the host does (a device's division may be 2.5 ULP
/// off), so that device culling groups pixels exactly as the host does.
pub(super) fn group_key(p: [f32; 3], origin: [f32; 3], size: f32) -> u32 {
    let inv = 1.0 / size;
    let c = [0, 1, 2].map(|k| ((p[k] - origin[k]) * inv).max(0.0) as u32);
    c[0] ^ c[1].rotate_left(11) ^ c[2].rotate_left(22)
}

/// Grows the box of `groups[first..]` keyed `key` to hold the box
/// `a..b`, or adds one, keyed `key`, that is `a..b`.
pub(super) fn add_to_group(
    groups: &mut Vec<PixelBox>,
    first: usize,
    key: u32,
    a: [f32; 3],
    b: [f32; 3],
) {
    match groups[first..].iter_mut().find(|(k, _, _)| *k == key) {
        Some((_, lo, hi)) => grow(lo, hi, a, b),
        None => groups.push((key, a, b)),
    }
}

/// Grows the box `lo..hi` to hold the box `a..b`.
pub(super) fn grow(lo: &mut [f32; 3], hi: &mut [f32; 3], a: [f32; 3], b: [f32; 3]) {
    for k in 0..3 {
        lo[k] = lo[k].min(a[k]);
        hi[k] = hi[k].max(b[k]);
    }
}
