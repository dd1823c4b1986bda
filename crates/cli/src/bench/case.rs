//! One benchmark case: timed on the device (and the oracle), printed as a
//! row, and kept as a [`CaseResult`] for the report, the baseline and the
//! plot.

use std::time::Instant;

use super::args::{BenchArgs, CullingAxis};
use super::baseline::{Baseline, against};
use super::progress::BenchProgress;
use super::result::CaseResult;
use super::scenarios::Scenario;
use super::scenes::{BenchCase, BenchKind};
use anyhow::Result;
use vkshade::{GpuShader, RenderOptions, Roofline};

/// Arithmetic of one light evaluation in `shaders/inc/shading.glsl`,
/// counted from the source (`pow` as four operations, `inversesqrt` as
/// two, compares and selects as one), by the bench's kinds of light: a
/// plain point (no range, no falloff) 47; with inverse-square falloff and
/// a range, 9 more for the attenuation; a spot, 12 more for its cone.
pub(super) fn flops_per_evaluation(case: &BenchCase) -> f64 {
    let attenuation = if case.ranged { 9.0 } else { 0.0 };
    let cone = if case.kind == BenchKind::Spot {
        12.0
    } else {
        0.0
    };
    47.0 + attenuation + cone
}
/// Bytes a pixel moves to and from memory once: G-buffer in, colour out.
pub(super) const BYTES_PER_PIXEL: f64 = 48.0;

/// What every case of a run shares.
pub(super) struct Bench<'a> {
    pub(super) args: &'a BenchArgs,
    pub(super) shader: &'a mut GpuShader,
    pub(super) roofline: Option<&'a Roofline>,
    pub(super) baseline: Option<&'a std::collections::HashMap<String, Baseline>>,
}

impl Bench<'_> {
    /// Times one case, prints its row (and its ratio to the baseline, its
    /// share of the rooflines), and returns it, or why it was skipped.
    pub(super) fn case(
        &mut self,
        scenario: &Scenario,
        spectral: Option<&vkshade::Scene>,
        (culling, px): (CullingAxis, Option<u32>),
        progress: &mut BenchProgress,
    ) -> Result<std::result::Result<CaseResult, String>> {
        let args = self.args;
        let Scenario {
            case,
            scene,
            g,
            label,
        } = scenario;
        let scene = spectral.unwrap_or(scene);
        let bands = scene.spectral.as_ref().map_or(0, |s| s.wavelengths.count);
        let (lights, width, height) = (case.lights, case.width, case.height);
        let culled = culling != CullingAxis::Off;
        let covered = (0..g.pixel_count())
            .filter(|&i| !g.is_empty_pixel(i))
            .count() as f64;
        let estimate = if culled {
            200.0 * covered
        } else {
            lights as f64 * covered
        };
        if estimate > args.budget {
            return Ok(Err(format!(
                "{}: about {estimate:.1e} evaluations, over --budget",
                describe(case, culling, bands)
            )));
        }
        let options = RenderOptions {
            culling: culling.culling(),
            pixels_per_invocation: px,
            device_grid: args.cull_grid.device_grid(),
            ..RenderOptions::default()
        };
        let (mut device_t, mut cull_t, mut pack_t, mut wall_t) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let (mut cull_device_t, mut cull_grid_t) = (Vec::new(), Vec::new());
        let mut stats = Default::default();
        for run in 0..args.warmup + args.runs {
            progress.run(run, args.warmup, args.runs);
            let started = Instant::now();
            let (_, s) = self.shader.render(scene, g, &options)?;
            if run >= args.warmup {
                device_t.push(s.device_time_ns as f64 / 1e6);
                cull_t.push(s.cull_time_ns as f64 / 1e6);
                pack_t.push(s.pack_time_ns as f64 / 1e6);
                cull_device_t.push(s.cull_device_time_ns as f64 / 1e6);
                cull_grid_t.push(s.cull_grid_device_time_ns as f64 / 1e6);
                wall_t.push(started.elapsed().as_secs_f64() * 1e3);
            }
            stats = s;
        }
        // The lists' efficiency, counted from them in one more, untimed run.
        let list_efficiency = if stats.culled {
            progress.message("counting the lists' pairs");
            let measured = RenderOptions {
                measure_lists: true,
                ..options.clone()
            };
            let (_, s) = self.shader.render(scene, g, &measured)?;
            Some(s.contributing_pairs as f64 / s.listed_pairs.max(1) as f64)
        } else {
            None
        };
        let cpu_budget = args.cpu_budget / (1 + bands) as f64;
        let cpu_ms = (!args.no_cpu && lights as f64 * covered <= cpu_budget).then(|| {
            progress.message("the CPU oracle");
            let started = Instant::now();
            let _ = vkshade::render_oracle(scene, g, false);
            started.elapsed().as_secs_f64() * 1e3
        });
        let device_min_ms = device_t.iter().copied().fold(f64::INFINITY, f64::min);
        let device_spread_ms = device_t.iter().copied().fold(0.0, f64::max) - device_min_ms;
        let shade_t: Vec<f64> = device_t
            .iter()
            .zip(&cull_device_t)
            .map(|(d, c)| d - c)
            .collect();
        let device_ms = median(device_t);
        let seconds = device_ms / 1e3;
        let r = CaseResult {
            scene: label.clone(),
            case: *case,
            culled: stats.culled,
            culling: if stats.culled { culling.name() } else { "off" },
            pixels_per_invocation: stats.pixels_per_invocation,
            spectral_bands: bands,
            cost_vs_rgb: None,
            runs: args.runs,
            device_ms,
            device_min_ms,
            device_spread_ms,
            host_ms: median(cull_t.iter().zip(&pack_t).map(|(c, p)| c + p).collect()),
            cull_ms: median(cull_t),
            pack_ms: median(pack_t),
            cull_device_ms: median(cull_device_t),
            cull_grid_device_ms: median(cull_grid_t),
            grid_on_device: stats.grid_on_device,
            shade_device_ms: median(shade_t),
            entries_per_tile: stats.list_entries as f64 / stats.culled_tiles.max(1) as f64,
            list_efficiency,
            device_cull_overflows: stats.device_cull_overflows,
            cull_tests_per_entry: stats
                .culled
                .then(|| stats.cull_tests as f64 / stats.list_entries.max(1) as f64),
            cull_dispatches_per_band: stats.cull_dispatches as f64 / stats.bands.max(1) as f64,
            light_windows: stats.light_windows,
            light_windows_needed: stats.light_windows_needed,
            wall_ms: median(wall_t),
            evaluations: stats.light_evaluations,
            effective_evaluations: stats.effective_evaluations,
            evaluations_per_s: stats.light_evaluations as f64 / seconds,
            effective_evaluations_per_s: stats.effective_evaluations as f64 / seconds,
            cpu_ms,
            kernel_gflops: stats.light_evaluations as f64 * flops_per_evaluation(case)
                / seconds
                / 1e9,
            kernel_gbytes_per_s: covered * BYTES_PER_PIXEL / seconds / 1e9,
        };
        let mut lines = vec![format!(
            "{:>8} {:>10} {:>11} {:>6} {:>7} {:>3} {:>11.2} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>8} {:>6} {:>9} {:>9} {:>7} {:>10.2} {:>13} {:>10.3} {:>10.3} {:>10} {:>5}",
            lights,
            format!("{width}x{height}"),
            format!("{:?}{}", case.kind, case.specular.suffix()).to_lowercase(),
            if case.ranged { "yes" } else { "no" },
            r.culling,
            r.pixels_per_invocation,
            r.device_ms,
            r.shade_device_ms,
            r.cull_device_ms,
            r.cull_ms,
            r.pack_ms,
            if r.culled {
                format!("{:.1}", r.entries_per_tile)
            } else {
                "-".to_string()
            },
            r.list_efficiency
                .map_or("-".to_string(), |e| format!("{:.1}%", 100.0 * e)),
            r.cull_tests_per_entry
                .map_or("-".to_string(), |t| format!("{t:.2}")),
            format!("{:.0}", r.cull_dispatches_per_band),
            format!("{}/{}", r.light_windows, r.light_windows_needed),
            r.wall_ms,
            r.evaluations,
            r.evaluations_per_s / 1e9,
            r.effective_evaluations_per_s / 1e9,
            r.cpu_ms.map_or("-".to_string(), |c| format!("{c:.1}")),
            if bands > 0 {
                bands.to_string()
            } else {
                "-".to_string()
            },
        )];
        if r.device_cull_overflows > 0 {
            lines.push(format!(
                "{:>8} device lists overflowed in {} band(s), shaded again from host lists",
                "", r.device_cull_overflows
            ));
        }
        if let Some(old) = self.baseline.and_then(|b| b.get(&r.key())) {
            lines.push(format!("{:>8} {}", "", against(&r, old)));
        }
        if let Some(roof) = self.roofline {
            lines.push(format!(
                "{:>8} kernel: {:.1} GFLOP/s ({:.1}% of FMA peak), {:.2} GB/s ({:.2}% of storage bandwidth)",
                "",
                r.kernel_gflops,
                100.0 * r.kernel_gflops / roof.fma_gflops,
                r.kernel_gbytes_per_s,
                100.0 * r.kernel_gbytes_per_s / roof.storage_gbytes_per_s
            ));
        }
        progress.println(&lines.join("\n"));
        Ok(Ok(r))
    }
}

/// A case in words, for progress and skips.
pub(super) fn describe(case: &BenchCase, culling: CullingAxis, bands: u32) -> String {
    format!(
        "{} {:?} lights{} {}x{}{}{}{}",
        case.lights,
        case.kind,
        case.specular.suffix(),
        case.width,
        case.height,
        if case.ranged { " ranged" } else { "" },
        match culling {
            CullingAxis::Host => " culled",
            CullingAxis::Device => " culled on the device",
            CullingAxis::Off => "",
        },
        if bands > 0 {
            format!(", {bands} bands")
        } else {
            String::new()
        }
    )
}

pub(super) fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}
