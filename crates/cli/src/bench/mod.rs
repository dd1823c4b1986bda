//! `vkshade bench`: device time of shading over sweeps of light count,
//! resolution, light kind, ranged or not, culled on the host, on the
//! device or not (the culling's and the shading's device time apart, the
//! lists' entries and efficiency); optionally the
//! CPU oracle on the same scenes, device rooflines, JSON and a plot.
//!
//! `args` parses the command line, `scenarios` makes what each case
//! shades, `case` times a case and prints its row, `result` is what the
//! report keeps of it, `baseline` compares with an earlier report, `progress` draws the bar and `plot` the PNG;
//! here is the run that ties them together and its JSON report.

use anyhow::{Result, bail};
use serde::Serialize;
use vkshade::{Context, GpuShader, Roofline};

use crate::{EXIT_OK, Exit};

mod args;
mod baseline;
mod case;
mod plot;
mod progress;
mod result;
mod scenarios;
pub(crate) mod scenes;

pub use args::BenchArgs;
use args::CullingAxis;
use baseline::{print_baseline_summary, read_baseline};
use case::{Bench, describe};
use progress::BenchProgress;
use result::CaseResult;
use scenarios::{builtin_builders, scene_builders};

/// What a benchmark ran on and with, so that two reports can be compared.
#[derive(Debug, Clone, Serialize)]
struct Report {
    vkshade_version: &'static str,
    /// The git commit of the build (`unknown` outside a checkout).
    git_commit: &'static str,
    /// When it ran (UTC, RFC 3339).
    date: String,
    device: String,
    device_type: String,
    driver: String,
    vulkan_api: String,
    cpu_model: String,
    cpu_cores: usize,
    lp_num_threads: Option<String>,
    roofline: Option<Roofline>,
    cases: Vec<CaseResult>,
    skipped: Vec<String>,
}

/// The CPU's model name (Linux's `/proc/cpuinfo`), or the architecture.
fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|text| {
            text.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string())
}

pub fn run(args: BenchArgs) -> Result<Exit> {
    let baseline = args.baseline.as_deref().map(read_baseline).transpose()?;
    let ctx = Context::new(&args.device.options())?;
    let mut shader = GpuShader::new(&ctx)?;
    let device = ctx.device_info().name.clone();
    eprintln!("device: {device}");

    let roofline = if args.roofline {
        let r = vkshade::measure_roofline(&ctx, args.runs)?;
        println!(
            "roofline: {:.1} GFLOP/s FMA, {:.1} GB/s storage-buffer copy, {:.1} GB/s texel-buffer copy",
            r.fma_gflops, r.storage_gbytes_per_s, r.texel_gbytes_per_s
        );
        Some(r)
    } else {
        None
    };

    println!(
        "{:>8} {:>10} {:>11} {:>6} {:>7} {:>3} {:>11} {:>9} {:>9} {:>9} {:>9} {:>8} {:>6} {:>9} {:>9} {:>7} {:>10} {:>13} {:>10} {:>10} {:>10} {:>5}",
        "lights",
        "size",
        "kind",
        "ranged",
        "culling",
        "px",
        "device ms",
        "shade ms",
        "cull dev",
        "cull ms",
        "pack ms",
        "entries",
        "eff",
        "tests/ent",
        "disp/band",
        "windows",
        "wall ms",
        "evaluations",
        "Geval/s",
        "eff Geval/s",
        "cpu ms",
        "spectral"
    );
    let builders = match &args.scene {
        Some(path) => scene_builders(path, args.lights.clone())?,
        None => builtin_builders(&args)?,
    };
    let pxs: Vec<Option<u32>> = if args.pixels_per_invocation.is_empty() {
        vec![None]
    } else {
        args.pixels_per_invocation
            .iter()
            .map(|&p| Some(p))
            .collect()
    };
    // The (culling, pixels per invocation) variants a scene is run with:
    // culling on is left out for lights without a range when culling off
    // runs too (nothing to cull: the same case).
    let variants = |ranged: bool| -> Vec<(CullingAxis, Option<u32>)> {
        let mut methods: Vec<CullingAxis> = Vec::new();
        for &c in &args.culling {
            let c = if ranged { c } else { CullingAxis::Off };
            if !methods.contains(&c) {
                methods.push(c);
            }
        }
        methods
            .into_iter()
            .flat_map(|c| pxs.iter().map(move |&p| (c, p)))
            .collect()
    };
    let spectral_bands = args
        .spectral
        .iter()
        .map(|&n| {
            vkshade::spectral::Wavelengths::evenly(n)
                .map_err(|e| anyhow::anyhow!("--spectral {n}: {}", e.message))
        })
        .collect::<Result<Vec<_>>>()?;
    let per_variant = 1 + spectral_bands.len();
    let total = builders
        .iter()
        .map(|b| variants(b.ranged).len() * per_variant)
        .sum();
    let mut progress = BenchProgress::new(total);
    let mut cases = Vec::new();
    let mut skipped = Vec::new();
    let mut bench = Bench {
        args: &args,
        shader: &mut shader,
        roofline: roofline.as_ref(),
        baseline: baseline.as_ref(),
    };
    for build in builders {
        let scenario = (build.make)()?;
        if !spectral_bands.is_empty() && scenario.scene.spectral.is_some() {
            bail!("--spectral shades an RGB scene per band, and the scene is spectral already");
        }
        let spectral: Vec<vkshade::Scene> = spectral_bands
            .iter()
            .map(|&b| scenario.scene.upsampled(b))
            .collect();
        for variant in variants(scenario.case.ranged) {
            let mut rgb_ms = None;
            for scene in std::iter::once(None).chain(spectral.iter().map(Some)) {
                let bands = scene
                    .and_then(|s| s.spectral.as_ref())
                    .map_or(0, |s| s.wavelengths.count);
                progress.start(&describe(&scenario.case, variant.0, bands));
                match bench.case(&scenario, scene, variant, &mut progress)? {
                    Ok(mut r) => {
                        if bands == 0 {
                            rgb_ms = Some(r.device_ms);
                        } else if let Some(rgb) = rgb_ms {
                            let ratio = r.device_ms / rgb;
                            r.cost_vs_rgb = Some(ratio);
                            progress.println(&format!(
                                "{:>8} spectral, {bands} bands: {ratio:.2}x the RGB case's device time",
                                ""
                            ));
                        }
                        cases.push(r);
                    }
                    Err(why) => {
                        progress.println(&format!("skipped: {why}"));
                        skipped.push(why);
                    }
                }
            }
        }
    }
    progress.finish();
    ctx.check_validation()?;
    if let Some(old) = &baseline {
        print_baseline_summary(old, &cases);
    }

    let info = ctx.device_info();
    let report = Report {
        vkshade_version: vkshade::BUILD.version,
        git_commit: vkshade::BUILD.commit,
        date: humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string(),
        device,
        device_type: info.device_type.name().to_string(),
        driver: info.driver.clone(),
        vulkan_api: info.api_version.clone(),
        cpu_model: cpu_model(),
        cpu_cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
        lp_num_threads: std::env::var("LP_NUM_THREADS").ok(),
        roofline,
        cases,
        skipped,
    };
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report)?;
        vkshade::write_atomic(path, |w| {
            use std::io::Write;
            w.write_all(text.as_bytes())
                .map_err(|e| vkshade::Error::io(path, e))
        })?;
        println!("wrote {}", path.display());
    }
    if let Some(path) = &args.plot {
        plot::device_time_plot(&report.cases, &report.device, path)?;
        println!("wrote {}", path.display());
    }
    Ok(Exit(EXIT_OK))
}
