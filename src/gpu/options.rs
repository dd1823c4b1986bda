//! How a frame is shaded, as a caller asks for it ([`RenderOptions`],
//! [`Culling`]), and what it cost ([`FrameStats`], told as it goes through
//! [`RenderProgress`]). The planning and the band loop both read these;
//! they import nothing from either.

use std::time::Duration;

use super::adapter::{DeviceInfo, DeviceType};

/// Below this many ranged lights, [`Culling::Auto`] shades without lists:
/// building and walking them costs more than the lights they skip
/// (measured on lavapipe at 1080p: even at 16; see docs/performance.md).
const AUTO_CULLING_MIN_LIGHTS: u32 = 16;

/// Whether, and where, a frame's ranged lights are culled per tile.
/// Either way the lists are exact, and the same lists: device lists equal
/// host lists, so the images are bit for bit the same.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Culling {
    /// Cull when the frame has enough ranged lights to pay (16): on the
    /// host on a CPU device (lavapipe), on the device on a GPU
    /// (docs/design.md says why); [`Culling::method`] tells which.
    #[default]
    Auto,
    /// Cull on the host whenever the frame has a ranged light.
    Host,
    /// Cull on the device, in compute passes before the shading, whenever
    /// the frame has a ranged light.
    Device,
    /// Apply every light to every pixel.
    Off,
}

/// Where a frame's tile lists were built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum CullMethod {
    /// Not culled: every light on every pixel.
    #[default]
    None,
    /// On the host (`cull/grid.rs`, `cull/lists.rs`).
    Host,
    /// On the device (`cull/device.rs`, `shaders/cull.comp`).
    Device,
}

impl Culling {
    /// Where a frame with `ranged` lights that have a range builds its
    /// tile lists on `device`, asked for this way (what [`FrameStats`]'s
    /// `cull_method` will say).
    pub fn method(self, ranged: u32, device: &DeviceInfo) -> CullMethod {
        let device_type = device.device_type;
        let on_device = |device: bool| {
            if device {
                CullMethod::Device
            } else {
                CullMethod::Host
            }
        };
        let able = device.cull_workgroup.is_some();
        match self {
            Culling::Auto if ranged >= AUTO_CULLING_MIN_LIGHTS => {
                on_device(able && auto_culls_on_device(device_type))
            }
            Culling::Host if ranged > 0 => CullMethod::Host,
            Culling::Device if ranged > 0 => on_device(able),
            _ => CullMethod::None,
        }
    }
}

impl Culling {
    /// Why [`Culling::Auto`] builds the lists of a frame with many ranged
    /// lights where it does on `device`, in a sentence (what `vkshade
    /// devices` says).
    pub fn auto_reason(device: &DeviceInfo) -> String {
        if let Some(why) = device_culling_unavailable(device) {
            return why;
        }
        match device.device_type {
            DeviceType::Cpu => "a CPU device runs the device's culling passes on the host's own \
                 cores, where they cost 5 to 9 times the host's lists (docs/performance.md)"
                .into(),
            DeviceType::Other => "a device of an unknown kind: the host's lists".into(),
            _ => "on a GPU the device builds the lists where its shading reads them, in a \
                 fixed number of passes, and the host keeps its time (docs/performance.md)"
                .into(),
        }
    }
}

/// Why `device` cannot build tile lists, if it cannot: device culling
/// runs in a workgroup of one subgroup ([`DeviceInfo::cull_workgroup`]).
pub fn device_culling_unavailable(device: &DeviceInfo) -> Option<String> {
    device.cull_workgroup.is_none().then(|| {
        format!(
            "{} cannot build tile lists on the device: device culling needs compute \
             subgroups with arithmetic and ballot operations, of one size from 4 to 64 that \
             the device keeps or lets vkshade fix (VK_EXT_subgroup_size_control; its \
             subgroups are {} wide), and {} bytes of shared memory (it has {})",
            device.name,
            device.subgroup_size,
            crate::gpu::types::CULL_SHARED_BYTES,
            device.max_compute_shared_memory
        )
    })
}

/// Whether [`Culling::Auto`] builds the lists on a device of this type:
/// on a GPU (discrete, integrated, virtual); not on a CPU device, where
/// the device's compute passes run on the host's own cores and cost 5 to
/// 9 times the host's lists (measured on lavapipe, docs/performance.md),
/// nor on an unknown kind.
fn auto_culls_on_device(device_type: DeviceType) -> bool {
    matches!(
        device_type,
        DeviceType::DiscreteGpu | DeviceType::IntegratedGpu | DeviceType::VirtualGpu
    )
}

/// Where a frame's shading stands: told to a [`ProgressHook`] after each
/// light window of each band (a band's light loop is cut into windows of
/// at most 16384 light pairs, one submission each).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct RenderProgress {
    /// The band in progress, from 1.
    pub band: u32,
    /// The frame's bands.
    pub bands: u32,
    /// The light windows of this band shaded so far.
    pub window: u32,
    /// This band's light windows.
    pub windows: u32,
    /// Where the frame's source has a first pass (a file or a preset read
    /// band by band, whose covered pixels' bounds are found before the
    /// first band), the part of it done, from 0 to 1; `None` for a
    /// G-buffer in memory.
    pub first_pass: Option<f64>,
}

/// The part of a job read from a file that its first pass counts for in
/// [`RenderProgress::fraction`]: it decodes the file once, and the bands
/// decode it again, shade and write it.
pub const FIRST_PASS_SHARE: f64 = 0.15;

impl RenderProgress {
    /// The part of the frame done, from 0 to 1: of its bands shaded
    /// (bands count alike), and, where it is read from a file, of its
    /// first pass (which counts for 15% of it).
    pub fn fraction(&self) -> f64 {
        let shaded = if self.bands == 0 {
            0.0
        } else {
            let band = self.window as f64 / self.windows.max(1) as f64;
            ((self.band.max(1) - 1) as f64 + band) / self.bands as f64
        };
        match self.first_pass {
            Some(read) => FIRST_PASS_SHARE * read + (1.0 - FIRST_PASS_SHARE) * shaded,
            None => shaded,
        }
    }

    /// Whether this is the frame's last report.
    pub fn is_done(&self) -> bool {
        self.bands > 0 && self.band == self.bands && self.window == self.windows
    }
}

/// Called with the frame's [`RenderProgress`] after each light window of
/// each band, from the thread that renders.
pub type ProgressHook = std::sync::Arc<dyn Fn(&RenderProgress) + Send + Sync>;

/// How [`GpuShader::render`](crate::GpuShader::render) shades a frame.
#[derive(Clone)]
pub struct RenderOptions {
    /// Also produce the separated components.
    pub aovs: bool,
    /// Rows per band, at most; `None` lets the device's limits decide.
    pub band_rows: Option<u32>,
    /// How long one dispatch may take before the render fails.
    pub timeout: Duration,
    /// Cull lights that have a range per tile (exact either way).
    pub culling: Culling,
    /// The most light-list entries the tiles' own lists may use in one
    /// band; beyond it the tiles with the longest lists take every ranged
    /// light instead. `None`: as many as one texel buffer holds.
    pub max_list_entries: Option<u64>,
    /// Pixels one invocation shades (1, 2, 4 or 8); `None`: the device's
    /// choice ([`GpuShader::default_pixels_per_invocation`](crate::GpuShader::default_pixels_per_invocation)).
    pub pixels_per_invocation: Option<u32>,
    /// Told of each light window of each band as it completes, for a
    /// progress display.
    pub progress: Option<ProgressHook>,
    /// Also count, from the lists, the light-pixel pairs they list and
    /// those that contribute ([`FrameStats::listed_pairs`],
    /// [`FrameStats::contributing_pairs`]): exact, and slow (bench).
    pub measure_lists: bool,
    /// With device culling, whether the device bins the frame's light
    /// grid (`Some(true)`) or the host bins it and uploads it
    /// (`Some(false)`); the lists are the same either way. `None`: the
    /// device on a GPU, the host on a CPU device, where the host's binning
    /// takes half the time on the same cores (docs/performance.md).
    pub device_grid: Option<bool>,
    /// Stops the render at its next safe point once cancelled (between
    /// bands and light windows, within 50 ms of a fence wait); the render
    /// then fails with [`Error::Cancelled`](crate::Error::Cancelled).
    pub cancel: Option<crate::CancelToken>,
}

impl std::fmt::Debug for RenderOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RenderOptions")
            .field("aovs", &self.aovs)
            .field("band_rows", &self.band_rows)
            .field("timeout", &self.timeout)
            .field("culling", &self.culling)
            .field("max_list_entries", &self.max_list_entries)
            .field("pixels_per_invocation", &self.pixels_per_invocation)
            .field("progress", &self.progress.as_ref().map(|_| "hook"))
            .field("measure_lists", &self.measure_lists)
            .field("device_grid", &self.device_grid)
            .field("cancel", &self.cancel)
            .finish()
    }
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            aovs: false,
            band_rows: None,
            timeout: Duration::from_secs(600),
            culling: Culling::Auto,
            max_list_entries: None,
            pixels_per_invocation: None,
            progress: None,
            measure_lists: false,
            device_grid: None,
            cancel: None,
        }
    }
}

/// Timings and counts of one frame.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
#[non_exhaustive]
pub struct FrameStats {
    /// Device time of all dispatches, from timestamp queries.
    pub device_time_ns: u64,
    /// Of it, the device time of the culling passes (device culling).
    pub cull_device_time_ns: u64,
    /// Of that, the device's binning of the light grid (its first band's
    /// grid passes).
    pub cull_grid_device_time_ns: u64,
    /// Whether the device binned the light grid (device culling; see
    /// [`RenderOptions::device_grid`]).
    pub grid_on_device: bool,
    /// Host time spent building the light grid and the tile lists (or,
    /// culling on the device, planning the grid: its levels and the
    /// lights' spheres, which the device bins and walks).
    pub cull_time_ns: u64,
    /// Host time spent packing the frame into the device's layouts:
    /// lights, materials and spectra once, each band's pixels and tile
    /// records. With `cull_time_ns`, the host's share of a frame.
    pub pack_time_ns: u64,
    /// Bands of rows the frame was cut into, to stay within the device's
    /// limits (a submission or more each).
    pub bands: u32,
    /// Rows a band has (the last may have fewer).
    pub band_rows: u32,
    /// Whether the frame culled its ranged lights.
    pub culled: bool,
    /// Where its lists were built.
    pub cull_method: CullMethod,
    /// Bands culled on the device whose lists were built on the host
    /// instead, before shading: a block the device could not list (more
    /// candidates than it holds, a tile of more boxes, lavapipe's loop
    /// budget), or lists past what host lists may hold, or past the
    /// device's buffers.
    pub device_cull_overflows: u32,
    /// Runs of device culling's passes again after a buffer grew to hold
    /// the band's hits or lists (before shading: no band is shaded twice).
    pub device_cull_reruns: u32,
    /// Device culling's dispatches, over all bands, the light grid's with
    /// the first (0 on the host).
    pub cull_dispatches: u32,
    /// Sphere–box tests the culling did (host or device): the light
    /// grid's entries its walks tested, and each tile's candidates times
    /// its boxes. Over `list_entries`, the assignment's efficiency.
    pub cull_tests: u64,
    /// Cells of the frame's light grid, all its levels' (0 when the frame
    /// does not cull).
    pub grid_cells: u64,
    /// Tiles with a covered pixel, of the culled frame's bands.
    pub culled_tiles: u64,
    /// Light-list entries of those tiles, padding included.
    pub list_entries: u64,
    /// With [`RenderOptions::measure_lists`]: light-pixel pairs listed
    /// (each covered pixel times its tile's ranged lights, padding not
    /// counted).
    pub listed_pairs: u64,
    /// Of those, the pairs where the pixel lies inside the light's range
    /// (and a spot's cone): the list efficiency is this over
    /// `listed_pairs`.
    pub contributing_pairs: u64,
    /// Pixels an invocation shaded.
    pub pixels_per_invocation: u32,
    /// Light evaluations the shader did: for each covered pixel, the
    /// lights it looped over.
    pub light_evaluations: u64,
    /// Lights × covered pixels: what an unculled shader would do.
    pub effective_evaluations: u64,
    /// Tiles whose list did not fit and that applied every ranged light.
    pub fallback_tiles: u64,
    /// The most dispatches one band's light loop was split into (past
    /// the shader's loop budget of 16,384 light pairs a dispatch).
    pub light_windows: u32,
    /// The most one band's longest pixel sequence needed, from its lists:
    /// `light_windows` is never more.
    pub light_windows_needed: u32,
    /// With [`RenderOptions::measure_lists`], a digest of every band's
    /// lists (each tile's `TileInfo`, then every texel of their records):
    /// host and device lists are the same lists where these are equal.
    pub lists_digest: u64,
}

/// Runs `f`, adding the host time it took to `ns`.
pub(crate) fn timed<T>(ns: &mut u64, f: impl FnOnce() -> T) -> T {
    let started = std::time::Instant::now();
    let result = f();
    *ns += started.elapsed().as_nanos() as u64;
    result
}
