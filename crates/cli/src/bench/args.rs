//! `vkshade bench`'s arguments, and the parsers of their values.

use std::path::PathBuf;

use anyhow::{Context as _, Result, bail};
use clap::Args;

use super::scenes::{BenchKind, BenchSpecular};
use crate::DeviceArgs;

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Light counts, comma-separated [default for the built-in scenes:
    /// 1,4,16,64,256,1024,4096,16384,65536,262144,1048576; with --scene:
    /// the scene's own lights, and a count scales its light_sets to it].
    #[arg(long, value_delimiter = ',')]
    pub lights: Option<Vec<u32>>,
    /// Benchmark this scene file (its G-buffer, materials and lights)
    /// instead of the built-in scenes; --resolution, --kind and --ranged
    /// do not apply to it.
    #[arg(long, value_name = "SCENE.json")]
    pub scene: Option<PathBuf>,
    /// Resolutions, comma-separated WxH.
    #[arg(long, value_delimiter = ',', default_value = "1920x1080")]
    pub resolution: Vec<String>,
    /// Light kinds.
    #[arg(long, value_delimiter = ',', value_enum, default_value = "point")]
    pub kind: Vec<KindArg>,
    /// Specular models, comma-separated: phong (the demo's materials),
    /// blinn, ggx (each material a Principled BSDF of its colour, at the
    /// roughness of its exponent).
    #[arg(long, value_delimiter = ',', value_enum, default_value = "phong")]
    pub specular: Vec<SpecularArg>,
    /// Ranged (constant density) lights, unranged lights, or both.
    #[arg(long, value_delimiter = ',', default_value = "yes,no")]
    pub ranged: Vec<YesNo>,
    /// Culling: host (the host's lists), device (lists built on the
    /// device), off (every light on every pixel),
    /// comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "host,off")]
    pub culling: Vec<CullingAxis>,
    /// With device culling, who bins the light grid: auto (the device on
    /// a GPU, the host on a CPU device), host or device.
    #[arg(long, value_enum, default_value_t = crate::CullGridArg::Auto, value_name = "WHO")]
    pub cull_grid: crate::CullGridArg,
    /// Pixels an invocation shades (1, 2, 4, 8), comma-separated; by
    /// default the device's choice.
    #[arg(long, value_delimiter = ',', value_name = "N", value_parser = pixels_per_invocation)]
    pub pixels_per_invocation: Vec<u32>,
    /// Timed runs per case (the median is reported).
    #[arg(long, default_value_t = 5,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub runs: usize,
    /// Untimed runs before them.
    #[arg(long, default_value_t = 1)]
    pub warmup: usize,
    /// Skip cases that would do more light evaluations than this (unculled
    /// cases do lights × pixels).
    #[arg(long, default_value_t = 3e9)]
    pub budget: f64,
    /// Also shade each case in spectral mode with this many bands (1 to
    /// 64, evenly from 380 to 730 nm, every colour upsampled from its RGB
    /// by Smits' method), comma-separated, and print each one's device
    /// time as a ratio to the RGB case's.
    #[arg(long, value_delimiter = ',', value_name = "BANDS")]
    pub spectral: Vec<u32>,
    /// Do not time the CPU oracle (by default it runs on every case of at
    /// most --cpu-budget light evaluations).
    #[arg(long)]
    pub no_cpu: bool,
    #[arg(long, default_value_t = 1e9)]
    pub cpu_budget: f64,
    /// Measure the device's FMA throughput and memory bandwidth and report
    /// the shading kernel's share of each.
    #[arg(long)]
    pub roofline: bool,
    /// Write the results as JSON.
    #[arg(long, value_name = "OUT.json")]
    pub json: Option<PathBuf>,
    /// Plot device time against light count (log-log).
    #[arg(long, value_name = "OUT.png")]
    pub plot: Option<PathBuf>,
    /// A earlier `--json` file: print each case's device time as a ratio
    /// to the same case there, marking changes larger than both runs'
    /// spreads (run with the same flags to compare every case).
    #[arg(long, value_name = "OLD.json")]
    pub baseline: Option<PathBuf>,
    #[command(flatten)]
    pub device: DeviceArgs,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SpecularArg {
    Phong,
    Blinn,
    Ggx,
}

impl From<SpecularArg> for BenchSpecular {
    fn from(s: SpecularArg) -> BenchSpecular {
        match s {
            SpecularArg::Phong => BenchSpecular::Phong,
            SpecularArg::Blinn => BenchSpecular::Blinn,
            SpecularArg::Ggx => BenchSpecular::Ggx,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum KindArg {
    Point,
    Spot,
}

impl From<KindArg> for BenchKind {
    fn from(k: KindArg) -> BenchKind {
        match k {
            KindArg::Point => BenchKind::Point,
            KindArg::Spot => BenchKind::Spot,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum YesNo {
    Yes,
    No,
}

/// One value of `--culling`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CullingAxis {
    /// On the host.
    Host,
    /// On the device.
    Device,
    Off,
}

impl CullingAxis {
    /// Its name in the table, the JSON and the plot.
    pub fn name(self) -> &'static str {
        match self {
            CullingAxis::Host => "host",
            CullingAxis::Device => "device",
            CullingAxis::Off => "off",
        }
    }

    pub fn culling(self) -> vkshade::Culling {
        match self {
            CullingAxis::Host => vkshade::Culling::Host,
            CullingAxis::Device => vkshade::Culling::Device,
            CullingAxis::Off => vkshade::Culling::Off,
        }
    }
}

pub(super) fn parse_resolution(s: &str) -> Result<(u32, u32)> {
    let (w, h) = s
        .split_once('x')
        .with_context(|| format!("resolution {s:?}: expected WxH"))?;
    let (w, h): (u32, u32) = (w.trim().parse()?, h.trim().parse()?);
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        bail!("resolution {s:?}: each side must be 1 to 16384");
    }
    Ok((w, h))
}

/// `--pixels-per-invocation`'s values, for clap.
pub(super) fn pixels_per_invocation(text: &str) -> std::result::Result<u32, String> {
    match text.parse::<u32>() {
        Ok(px @ (1 | 2 | 4 | 8)) => Ok(px),
        _ => Err(format!("1, 2, 4 or 8, not {text:?}")),
    }
}
