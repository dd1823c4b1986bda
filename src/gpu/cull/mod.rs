//! Exact light culling: on the host, the light grid (`grid.rs`), built
//! once a frame, and the tile lists (`lists.rs`), built per band from it
//! and the tiles' boxes (`tile_boxes.rs`), written as records
//! (`records.rs`);
//! on the device (`device.rs`, `shaders/cull.comp`), the same lists, bit
//! for bit, built by the same algorithm in compute passes before each
//! band's shading, from the same grid plan ([`GridPlan`]), which the
//! device bins itself.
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
//!    block of 4×4 tiles gathers its candidates once: a light can touch a
//!    box only if its centre lies within its level's reach of it, so each
//!    level's cells there are walked for the box around the block's
//!    tiles' boxes, and the lights whose spheres touch it are kept, in
//!    light order; each quadrant of 2×2 tiles keeps those that touch the
//!    box around its tiles' boxes, and each tile lists the quadrant's
//!    candidates whose spheres touch one of its boxes, each once. Lists hold copies of the lights'
//!    records, padded to whole pairs with a light that adds nothing, so
//!    the shader takes them two at a time.
//! 3. `shade.comp` applies the unranged lights to every pixel and each
//!    tile's list to its pixels.
//!

mod device;
mod grid;
mod lists;
mod records;
mod tile_boxes;

pub use device::{BandInputs, DeviceLists, Listed};
pub use grid::{FrameGrid, GridPlan, LightGrid};
pub use lists::{TileLists, digest_lists, list_pairs};
pub use tile_boxes::covered_per_tile;
