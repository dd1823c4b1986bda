//! A case's result as the report keeps it, and the key that matches a case
//! across reports.

use serde::Serialize;

use crate::bench_scenes::BenchCase;

#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    /// The scene file, for `--scene` cases.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scene: Option<String>,
    #[serde(flatten)]
    pub case: BenchCase,
    pub culled: bool,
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
    /// The median host time of building the light grid and tile lists.
    pub cull_ms: f64,
    /// The median host time of packing lights, materials, pixels and tile
    /// records into the device's layouts.
    pub pack_ms: f64,
    /// The median of culling and packing together: the host's share,
    /// beside `device_ms`.
    pub host_ms: f64,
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
            self.culled,
            self.pixels_per_invocation,
            self.spectral_bands,
        )
    }
}

/// What identifies a case across reports: its scene and how it was shaded.
pub(super) fn case_key(
    scene: Option<&str>,
    case: &BenchCase,
    culled: bool,
    px: u32,
    bands: u32,
) -> String {
    format!(
        "{}{} {:?} {}x{} ranged={} culled={culled} px={px}{}",
        scene.map(|s| format!("{s}: ")).unwrap_or_default(),
        case.lights,
        case.kind,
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
