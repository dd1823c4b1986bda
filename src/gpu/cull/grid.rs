//! The light grid: ranged lights binned by the size and place of their
//! bounding spheres, so that a tile walks only the cells near it.

use glam::DVec3;
use rayon::prelude::*;

use crate::gpu::types::CullLevel;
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
pub(super) struct Level {
    reach: f64,
    cell_size: f64,
    dims: glam::UVec3,
    /// `cells + 1` offsets into the grid's [`Spheres`]: cell `c`'s lights
    /// are entries `cell_start[c]..cell_start[c + 1]`.
    cell_start: Vec<u32>,
}

/// Bounding spheres as the tile walk tests them, structure of arrays so
/// that a run of entries is tested eight at a time: centres, squared
/// radii (f32, rounded up from f64), and each one's light, ranged-local.
/// Eight entries of padding follow the last, so a chunk of eight may
/// always be read whole.
#[derive(Debug, Clone, Default)]
pub(super) struct Spheres {
    pub x: Vec<f32>,
    pub y: Vec<f32>,
    pub z: Vec<f32>,
    pub r2: Vec<f32>,
    pub light: Vec<u32>,
}

/// The entries of padding after the last sphere.
pub(super) const PADDING: usize = 8;

impl Spheres {
    /// The spheres of lights `order` (indices into `spheres`, each light's
    /// centre and squared radius), in that order, then the padding: spheres of
    /// radius 0 whose lights no test keeps. Filled in parallel.
    fn gathered(order: &[u32], spheres: &[[f32; 4]]) -> Spheres {
        let n = order.len() + PADDING;
        let mut s = Spheres {
            x: vec![0.0; n],
            y: vec![0.0; n],
            z: vec![0.0; n],
            r2: vec![0.0; n],
            light: vec![u32::MAX; n],
        };
        const CHUNK: usize = 1 << 14;
        order
            .par_chunks(CHUNK)
            .zip(s.x.par_chunks_mut(CHUNK))
            .zip(s.y.par_chunks_mut(CHUNK))
            .zip(s.z.par_chunks_mut(CHUNK))
            .zip(s.r2.par_chunks_mut(CHUNK))
            .zip(s.light.par_chunks_mut(CHUNK))
            .for_each(|(((((order, x), y), z), r2), light)| {
                for (k, &i) in order.iter().enumerate() {
                    let sphere = spheres[i as usize];
                    (x[k], y[k], z[k], r2[k]) = (sphere[0], sphere[1], sphere[2], sphere[3]);
                    light[k] = i;
                }
            });
        s
    }

    /// Entries, without the padding.
    pub fn len(&self) -> usize {
        self.light.len().saturating_sub(PADDING)
    }

    /// Empties it, padding and all, keeping its memory.
    pub fn clear(&mut self) {
        self.x.clear();
        self.y.clear();
        self.z.clear();
        self.r2.clear();
        self.light.clear();
    }

    /// Appends entry `e` of `from` (before any padding).
    pub fn push(&mut self, from: &Spheres, e: usize) {
        self.x.push(from.x[e]);
        self.y.push(from.y[e]);
        self.z.push(from.z[e]);
        self.r2.push(from.r2[e]);
        self.light.push(from.light[e]);
    }

    /// Appends the padding after the last entry.
    pub fn pad(&mut self) {
        for v in [&mut self.x, &mut self.y, &mut self.z, &mut self.r2] {
            v.extend_from_slice(&[0.0; PADDING]);
        }
        self.light.extend_from_slice(&[u32::MAX; PADDING]);
    }
}

/// Ranged lights binned for culling; all light indices are local to the
/// ranged lights in `pack::lights::KindGroups::ranged`'s order: the ranged points, then
/// the ranged spots.
#[derive(Debug, Clone, Default)]
pub struct LightGrid {
    pub(super) origin: DVec3,
    /// The levels that hold lights, finest first.
    pub(super) levels: Vec<Level>,
    /// Every level's lights, cell after cell, level after level.
    pub(super) spheres: Spheres,
    /// Lights larger than the coarsest level, tested by every tile.
    pub(super) large: Spheres,
    /// A tile whose pixels spread wider than this gets a box per cell of
    /// this size: twice the median radius.
    pub(super) group_size: f32,
}

/// A grid planned but not yet binned: its levels (all of them, empty or
/// not) and every ranged light's bounding sphere. The host bins it into a
/// [`LightGrid`]; device culling bins it on the device
/// (`shaders/cull.comp`'s grid passes), by the same rules.
#[derive(Debug, Clone, Default)]
pub struct GridPlan {
    /// The box around the covered pixels' positions; `lo` is the grid's
    /// origin.
    lo: DVec3,
    hi: DVec3,
    /// Every level from the finest to the one of a single cell.
    levels: Vec<Level>,
    /// Where each level's cells start among all levels' cells, and the
    /// cells in all (last).
    first_cell: Vec<u32>,
    /// Each ranged light's bounding sphere, centre and radius, and the
    /// same in f32 as every test takes it, centre and squared radius.
    spheres: Vec<(DVec3, f64)>,
    spheres_f32: Vec<[f32; 4]>,
    group_size: f32,
}

/// A grid level never has more cells along an axis than this.
const MAX_DIM: u32 = 256;
/// Nor more cells in all.
const MAX_CELLS: f64 = (1 << 22) as f64;

/// Where a light goes: a cell of all levels' cells, numbered level after
/// level, or one of these.
const LARGE: u32 = u32::MAX - 1;
const MISSED: u32 = u32::MAX;

impl GridPlan {
    /// Plans the grid of `ranged` (in GPU order) over the box `lo..hi`
    /// that holds every covered pixel's position: the spheres in
    /// parallel, the levels from a sample of their radii.
    pub fn new(ranged: &[&Light], lo: DVec3, hi: DVec3) -> GridPlan {
        let extent = (hi - lo).max(DVec3::splat(1e-6));
        let mut plan = GridPlan {
            lo,
            hi,
            first_cell: vec![0],
            ..GridPlan::default()
        };
        if ranged.is_empty() {
            return plan;
        }
        (plan.spheres, plan.spheres_f32) = ranged
            .par_iter()
            .with_min_len(1 << 12)
            .map(|l| {
                let (c, r) = sphere(l);
                ((c, r), sphere_f32(c, r))
            })
            .unzip();
        let (smallest, median) = sampled_radii(&plan.spheres);
        // Levels reach the median radius times 2^k, so that a set of equal
        // lights sits in one level that reaches exactly its radius. Cells
        // half the reach wide make a tile walk about 2.5 times the lights
        // that can touch it (cells as wide as the reach: about 6 times),
        // but no finer than the bound that keeps the grid small; the
        // coarsest level covers the whole box in one cell.
        let finest = (extent.max_element() / MAX_DIM as f64)
            .max((extent.x * extent.y * extent.z / MAX_CELLS).cbrt())
            .max(1e-9);
        // A little over the median, so that lights of one range whose
        // spheres differ only by the f32 slack (which grows with the
        // distance from the origin) share a level rather than half of
        // them landing in the next, whose walk reaches twice as far.
        let base = median * (1.0 + 1.0 / 128.0);
        let cell_of_level = |k: i32| base * 2f64.powi(k);
        // No level finer than the one the smallest sampled light goes to:
        // finer ones would hold few lights (any smaller light goes to the
        // finest level there is, whose walk reaches past it) and cost
        // their cells' memory.
        let k_min = ((2.0 * finest / median).log2().ceil() as i32)
            .max((smallest / base).log2().ceil() as i32);
        let k_max = ((extent.max_element() / median).log2().ceil() as i32).max(k_min);
        plan.group_size = group_size(median);
        plan.levels = (k_min..=k_max)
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
        for level in &plan.levels {
            let last = *plan.first_cell.last().unwrap();
            plan.first_cell.push(last + level.cell_count() as u32);
        }
        plan
    }

    /// The ranged lights it plans for.
    pub fn lights(&self) -> usize {
        self.spheres.len()
    }

    /// Every level's cells, all together.
    pub fn cells(&self) -> u32 {
        *self.first_cell.last().unwrap_or(&0)
    }

    /// Every level as the device walks it, empty or not, its cells'
    /// starts from `first_start` in one scan of all levels' cells.
    pub fn device_levels(&self) -> Vec<CullLevel> {
        self.levels
            .iter()
            .zip(&self.first_cell)
            .map(|(level, &first)| level.device(first))
            .collect()
    }

    /// Each ranged light's f32 sphere (centre, squared radius): the
    /// spheres every test takes, on the host or the device.
    pub fn device_spheres(&self) -> &[[f32; 4]] {
        &self.spheres_f32
    }

    /// The box around the covered pixels, in f32.
    pub fn bounds_f32(&self) -> ([f32; 3], [f32; 3]) {
        (self.lo.as_vec3().to_array(), self.hi.as_vec3().to_array())
    }

    /// The grid's origin, in f32.
    pub fn origin_f32(&self) -> [f32; 3] {
        self.lo.as_vec3().to_array()
    }

    /// A tile wider than this gets a box per cell of this size.
    pub fn group_size(&self) -> f32 {
        self.group_size
    }
}

/// A frame's grid: its plan, and the host's binning of it, made when the
/// host first lists a band (before the first band, with host culling;
/// device culling bins the plan on the device and needs the host's only
/// for a band it hands to the host).
#[derive(Debug, Default)]
pub struct FrameGrid {
    pub plan: GridPlan,
    host: std::cell::OnceCell<LightGrid>,
}

impl FrameGrid {
    pub fn new(plan: GridPlan) -> FrameGrid {
        FrameGrid {
            plan,
            host: std::cell::OnceCell::new(),
        }
    }

    /// The host's grid, binned the first time it is asked for.
    pub fn host(&self) -> &LightGrid {
        self.host.get_or_init(|| LightGrid::binned(&self.plan))
    }
}

impl LightGrid {
    /// Bins `ranged` (in GPU order) over the box `lo..hi` that holds every
    /// covered pixel's position (the tests' way to a grid).
    #[cfg(test)]
    pub fn build(ranged: &[&Light], lo: DVec3, hi: DVec3) -> LightGrid {
        LightGrid::binned(&GridPlan::new(ranged, lo, hi))
    }

    /// Bins the lights of `plan` on the host.
    pub fn binned(plan: &GridPlan) -> LightGrid {
        let mut grid = LightGrid {
            origin: plan.lo,
            group_size: plan.group_size,
            ..LightGrid::default()
        };
        let (first_cell, lo) = (&plan.first_cell, plan.lo);
        let reaches = reaches_box(plan.lo, plan.hi);
        let levels = &plan.levels;
        let cells = plan.cells() as usize;

        // Each light's place, in parallel.
        let place: Vec<u32> = plan
            .spheres
            .par_iter()
            .with_min_len(1 << 12)
            .map(|&(c, r)| {
                if !reaches((c, r)) {
                    MISSED
                } else {
                    match levels.iter().position(|level| level.reach >= r) {
                        Some(k) => first_cell[k] + levels[k].cell_index(c - lo),
                        None => LARGE,
                    }
                }
            })
            .collect();

        // A counting sort by cell: counts, then where each cell starts,
        // then every light's entry in cell order (in light order within a
        // cell), then the spheres gathered in that order.
        let mut start = vec![0u32; cells + 1];
        for &place in &place {
            if place < LARGE {
                start[place as usize + 1] += 1;
            }
        }
        for c in 1..start.len() {
            start[c] += start[c - 1];
        }
        let binned = start[cells] as usize;
        let mut order = vec![0u32; binned];
        let mut cursor = start.clone();
        for (i, &place) in place.iter().enumerate() {
            if place < LARGE {
                let at = &mut cursor[place as usize];
                order[*at as usize] = i as u32;
                *at += 1;
            }
        }
        drop(cursor);
        let spheres = &plan.spheres_f32;
        grid.spheres = Spheres::gathered(&order, spheres);
        let large: Vec<u32> = (0..place.len() as u32)
            .filter(|&i| place[i as usize] == LARGE)
            .collect();
        grid.large = Spheres::gathered(&large, spheres);
        // Each level its cells' starts; the levels that hold no light go.
        grid.levels = levels
            .iter()
            .enumerate()
            .map(|(k, level)| Level {
                cell_start: start[first_cell[k] as usize..=first_cell[k + 1] as usize].to_vec(),
                ..level.clone()
            })
            .filter(|l| l.cell_start.first() != l.cell_start.last())
            .collect();
        grid
    }
}

/// A host-binned grid as device culling reads it (`shaders/cull.comp`):
/// every entry's sphere (centre, squared radius) and light, the cells'
/// lights then the large ones; each level's walk parameters; each level's
/// cell starts with its end, level after level, then the large lights'
/// start and end at `large_slot`.
#[derive(Debug, Clone, Default)]
pub struct DeviceGrid {
    pub spheres: Vec<[f32; 4]>,
    pub lights: Vec<u32>,
    pub levels: Vec<CullLevel>,
    pub cell_starts: Vec<u32>,
    pub large_slot: u32,
}

impl LightGrid {
    /// Its arrays for the device (in parallel: a million lights are 20 MB).
    pub fn device_grid(&self) -> DeviceGrid {
        let (grid, large) = (self.spheres.len(), self.large.len());
        let entry = |k: usize| {
            let (from, e) = if k < grid {
                (&self.spheres, k)
            } else {
                (&self.large, k - grid)
            };
            ([from.x[e], from.y[e], from.z[e], from.r2[e]], from.light[e])
        };
        let (spheres, lights) = (0..grid + large)
            .into_par_iter()
            .with_min_len(1 << 14)
            .map(entry)
            .unzip();
        let mut levels = Vec::with_capacity(self.levels.len());
        let mut cell_starts = Vec::new();
        for level in &self.levels {
            levels.push(level.device(cell_starts.len() as u32));
            cell_starts.extend_from_slice(&level.cell_start);
        }
        let large_slot = cell_starts.len() as u32;
        cell_starts.extend_from_slice(&[grid as u32, (grid + large) as u32]);
        DeviceGrid {
            spheres,
            lights,
            levels,
            cell_starts,
            large_slot,
        }
    }
}

fn sphere(l: &Light) -> (DVec3, f64) {
    bounding_sphere(l).expect("ranged lights have a sphere")
}

/// Whether a sphere can reach the covered box `lo..hi`: a light that
/// misses it reaches no pixel.
fn reaches_box(lo: DVec3, hi: DVec3) -> impl Fn((DVec3, f64)) -> bool + Sync {
    // Slack for pixel positions far from the origin.
    let margin = 8.0 * f32::EPSILON as f64 * lo.abs().max(hi.abs()).max_element();
    move |(c, r): (DVec3, f64)| {
        let d = (lo - margin - c).max(c - hi - margin).max(DVec3::ZERO);
        d.length_squared() <= r * r
    }
}

/// The smallest and the median of at most 4096 of the radii of
/// `spheres` (not empty), evenly spaced: they only size the levels (and
/// the split boxes).
fn sampled_radii(spheres: &[(DVec3, f64)]) -> (f64, f64) {
    let step = spheres.len().div_ceil(4096);
    let mut radii: Vec<f64> = spheres.iter().step_by(step).map(|s| s.1).collect();
    let mid = radii.len() / 2;
    let (smaller, median, _) = radii.select_nth_unstable_by(mid, f64::total_cmp);
    let smallest = smaller.iter().copied().fold(*median, f64::min);
    (smallest, *median)
}

/// The width past which a tile's pixels get a box per cell: twice the
/// median radius.
fn group_size(median: f64) -> f32 {
    (2.0 * median) as f32
}

/// The f32 sphere of centre `c` and radius `r`: centre and squared
/// radius, as every test takes it.
fn sphere_f32(c: DVec3, r: f64) -> [f32; 4] {
    // Rounding the radius up keeps the f32 sphere around the f64 one.
    let r = (r as f32) * (1.0 + f32::EPSILON);
    [c.x as f32, c.y as f32, c.z as f32, r * r]
}

impl Level {
    /// The level as `cull.comp` walks it, its cell starts from `first`.
    fn device(&self, first: u32) -> CullLevel {
        CullLevel {
            reach: self.reach as f32,
            cell_size: self.cell_size as f32,
            first_start: first,
            pad0: 0,
            dims_x: self.dims.x,
            dims_y: self.dims.y,
            dims_z: self.dims.z,
            pad1: 0,
        }
    }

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
    pub(super) fn walk(&self, lo: DVec3, hi: DVec3, mut visit: impl FnMut(std::ops::Range<usize>)) {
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
}
