//! A case's result as the report keeps it, and the key that matches a case
//! across reports.

use serde::Serialize;

use super::scenes::BenchCase;

#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    /// The scene file, for `--scene` cases.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scene: Option<String>,
    #[serde(flatten)]
    pub case: BenchCase,
    pub culled: bool,
    /// Where the lists were built: `host`, `device` or `off`.
    pub culling: &'static str,
    pub pixels_per_invocation: u32,
    /// Wavelength bands of a spectral case; 0 for RGB. (`bands` in JSON
    /// elsewhere means bands of rows, as in `FrameStats`.)
    pub spectral_bands: u32,
    /// A spectral case's device time over the same case's in RGB.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cost_vs_rgb: Option<f64>,
    pub runs: usize,
    /// The median of the timed runs' device times.
    pub device_ms: f64,
    /// The fastest run's.
    pub device_min_ms: f64,
    /// The slowest run's less the fastest's.
    pub device_spread_ms: f64,
    /// The median host time of culling (the grid and the lists; with
    /// device lists, the spheres the device tests).
    pub cull_ms: f64,
    /// The median host time of packing lights, materials, pixels and tile
    /// records into the device's layouts.
    pub pack_ms: f64,
    /// The median of culling and packing together: the host's share,
    /// beside `device_ms`.
    pub host_ms: f64,
    /// Device time of the culling passes (device lists), median.
    pub cull_device_ms: f64,
    /// Of it, the device's binning of the light grid, median.
    pub cull_grid_device_ms: f64,
    /// Whether the device binned the grid (`--cull-grid`).
    pub grid_on_device: bool,
    /// Device time of the shading dispatches: `device_ms` less
    /// `cull_device_ms`, median.
    pub shade_device_ms: f64,
    /// List entries (padding included) per tile with a covered pixel.
    pub entries_per_tile: f64,
    /// Light-pixel pairs the lists hold whose pixel lies inside the
    /// light's range and cone, over all pairs they hold (one untimed run
    /// counts them, exactly, from the lists); none unculled.
    pub list_efficiency: Option<f64>,
    /// Bands culled on the device whose lists were the host's instead.
    pub device_cull_overflows: u32,
    /// Sphere–box tests the culling did per list entry (padding
    /// included): the light assignment's efficiency; none unculled.
    pub cull_tests_per_entry: Option<f64>,
    /// Device culling's dispatches per band of rows (0 on the host).
    pub cull_dispatches_per_band: f64,
    /// The light windows (dispatches) a band's shading was cut into, at
    /// most, and the most its longest list needed.
    pub light_windows: u32,
    pub light_windows_needed: u32,
    pub wall_ms: f64,
    /// Light evaluations done per frame.
    pub evaluations: u64,
    /// Lights × covered pixels per frame.
    pub effective_evaluations: u64,
    pub evaluations_per_s: f64,
    pub effective_evaluations_per_s: f64,
    pub cpu_ms: Option<f64>,
    pub kernel_gflops: f64,
    pub kernel_gbytes_per_s: f64,
}

impl CaseResult {
    /// The case's key in a baseline report.
    pub(super) fn key(&self) -> String {
        case_key(
            self.scene.as_deref(),
            &self.case,
            self.culling,
            self.pixels_per_invocation,
            self.spectral_bands,
        )
    }
}

/// What identifies a case across reports: its scene and how it was shaded.
pub(super) fn case_key(
    scene: Option<&str>,
    case: &BenchCase,
    culling: &str,
    px: u32,
    bands: u32,
) -> String {
    format!(
        "{}{} {:?}{} {}x{} ranged={} culling={culling} px={px}{}",
        scene.map(|s| format!("{s}: ")).unwrap_or_default(),
        case.lights,
        case.kind,
        case.specular.suffix(),
        case.width,
        case.height,
        case.ranged,
        if bands > 0 {
            format!(" bands={bands}")
        } else {
            String::new()
        }
    )
}
