//! `vkshade bench`: device time of shading over sweeps of light count,
//! resolution, light kind, ranged or not, culled or not; optionally the
//! CPU oracle on the same scenes, device rooflines, JSON and a plot.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::bench_scenes::{BenchCase, BenchKind};
use crate::gpu::{Context, GpuShader, RenderOptions, Roofline};
use anyhow::{Context as _, Result, bail};
use clap::Args;
use serde::Serialize;

use super::{DeviceArgs, EXIT_OK, Exit};

mod plot;

/// Arithmetic of one light evaluation in `shaders/inc/shading.glsl`,
/// counted from the source (`pow` as four operations, `inversesqrt` as
/// two, compares and selects as one), by the bench's kinds of light: a
/// plain point (no range, no falloff) 47; with inverse-square falloff and
/// a range, 9 more for the attenuation; a spot, 12 more for its cone.
fn flops_per_evaluation(case: &BenchCase) -> f64 {
    let attenuation = if case.ranged { 9.0 } else { 0.0 };
    let cone = if case.kind == BenchKind::Spot {
        12.0
    } else {
        0.0
    };
    47.0 + attenuation + cone
}
/// Bytes a pixel moves to and from memory once: G-buffer in, colour out.
const BYTES_PER_PIXEL: f64 = 48.0;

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
    /// Ranged (constant density) lights, unranged lights, or both.
    #[arg(long, value_delimiter = ',', default_value = "yes,no")]
    pub ranged: Vec<YesNo>,
    /// Culling on, off, or both.
    #[arg(long, value_delimiter = ',', default_value = "on,off")]
    pub culling: Vec<OnOff>,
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

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum OnOff {
    On,
    Off,
}

#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    /// The scene file, for `--scene` cases.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scene: Option<String>,
    #[serde(flatten)]
    pub case: BenchCase,
    pub culled: bool,
    pub pixels_per_invocation: u32,
    /// Bands of a spectral case; 0 for RGB.
    pub bands: u32,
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
    pub cull_ms: f64,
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
    fn key(&self) -> String {
        case_key(
            self.scene.as_deref(),
            &self.case,
            self.culled,
            self.pixels_per_invocation,
            self.bands,
        )
    }
}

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

/// What identifies a case across reports: its scene and how it was shaded.
fn case_key(scene: Option<&str>, case: &BenchCase, culled: bool, px: u32, bands: u32) -> String {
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

/// A baseline case's device time: median and spread, in ms.
#[derive(Debug, Clone, Copy)]
struct Baseline {
    device_ms: f64,
    spread_ms: f64,
}

/// The cases of an earlier `--json` report, by [`case_key`].
fn read_baseline(path: &Path) -> Result<std::collections::HashMap<String, Baseline>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let doc: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a vkshade bench --json report", path.display()))?;
    let cases = doc["cases"]
        .as_array()
        .with_context(|| format!("{}: no \"cases\" array", path.display()))?;
    let mut out = std::collections::HashMap::new();
    for (i, c) in cases.iter().enumerate() {
        let case: BenchCase = serde_json::from_value(c.clone())
            .with_context(|| format!("{}: cases[{i}]", path.display()))?;
        let number = |k: &str| c[k].as_f64();
        let (Some(device_ms), Some(culled), Some(px)) = (
            number("device_ms"),
            c["culled"].as_bool(),
            c["pixels_per_invocation"].as_u64(),
        ) else {
            anyhow::bail!(
                "{}: cases[{i}] lacks device_ms, culled or pixels_per_invocation",
                path.display()
            );
        };
        // Reports from before 0.2.0 have no spread: take none.
        let spread_ms = number("device_spread_ms").unwrap_or(0.0);
        out.insert(
            case_key(
                c["scene"].as_str(),
                &case,
                culled,
                px as u32,
                c["bands"].as_u64().unwrap_or(0) as u32,
            ),
            Baseline {
                device_ms,
                spread_ms,
            },
        );
    }
    Ok(out)
}

/// How the run compares with the baseline overall, and which of its cases
/// this run did not have.
fn print_baseline_summary(old: &std::collections::HashMap<String, Baseline>, cases: &[CaseResult]) {
    let (mut faster, mut slower, mut same) = (0, 0, 0);
    let mut ran = std::collections::HashSet::new();
    for r in cases {
        let key = r.key();
        if let Some(b) = old.get(&key) {
            if (r.device_ms - b.device_ms).abs() <= r.device_spread_ms + b.spread_ms {
                same += 1;
            } else if r.device_ms < b.device_ms {
                faster += 1;
            } else {
                slower += 1;
            }
        }
        ran.insert(key);
    }
    println!(
        "against the baseline: {faster} faster and {slower} slower beyond both spreads, {same} \
         within them, {} new",
        cases.len() - faster - slower - same
    );
    let mut missing: Vec<&String> = old.keys().filter(|k| !ran.contains(*k)).collect();
    missing.sort();
    for k in missing {
        println!("  not run here (in the baseline): {k}");
    }
}

/// `r`'s device time against the baseline's: the ratio, and whether the
/// change is larger than both runs' spreads together.
fn against(r: &CaseResult, old: &Baseline) -> String {
    let ratio = r.device_ms / old.device_ms;
    let beyond = (r.device_ms - old.device_ms).abs() > r.device_spread_ms + old.spread_ms;
    format!(
        "vs baseline: {:.2} ms -> {:.2} ms, {ratio:.3}x the time{}",
        old.device_ms,
        r.device_ms,
        match (beyond, ratio < 1.0) {
            (true, true) => " (faster, beyond both spreads)",
            (true, false) => " (slower, beyond both spreads)",
            (false, _) => " (within the spreads)",
        }
    )
}

/// What every case of a run shares.
struct Bench<'a> {
    args: &'a BenchArgs,
    shader: &'a mut GpuShader,
    roofline: Option<&'a Roofline>,
    baseline: Option<&'a std::collections::HashMap<String, Baseline>>,
}

impl Bench<'_> {
    /// Times one case, prints its row (and its ratio to the baseline, its
    /// share of the rooflines), and returns it, or why it was skipped.
    fn case(
        &mut self,
        scenario: &Scenario,
        spectral: Option<&crate::scene::Scene>,
        (culled, px): (bool, Option<u32>),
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
        let bands = scene.spectral.as_ref().map_or(0, |s| s.bands.count);
        let (lights, width, height) = (case.lights, case.width, case.height);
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
                describe(case, culled, bands)
            )));
        }
        let options = RenderOptions {
            culling: if culled {
                crate::gpu::Culling::On
            } else {
                crate::gpu::Culling::Off
            },
            pixels_per_invocation: px,
            ..RenderOptions::default()
        };
        let (mut device_t, mut cull_t, mut wall_t) = (Vec::new(), Vec::new(), Vec::new());
        let mut stats = Default::default();
        for run in 0..args.warmup + args.runs {
            progress.run(run, args.warmup, args.runs);
            let started = Instant::now();
            let (_, s) = self.shader.render(scene, g, &options)?;
            if run >= args.warmup {
                device_t.push(s.device_time_ns as f64 / 1e6);
                cull_t.push(s.cull_time_ns as f64 / 1e6);
                wall_t.push(started.elapsed().as_secs_f64() * 1e3);
            }
            stats = s;
        }
        let cpu_budget = args.cpu_budget / (1 + bands) as f64;
        let cpu_ms = (!args.no_cpu && lights as f64 * covered <= cpu_budget).then(|| {
            progress.message("the CPU oracle");
            let started = Instant::now();
            let _ = crate::oracle::render(scene, g, false);
            started.elapsed().as_secs_f64() * 1e3
        });
        let device_min_ms = device_t.iter().copied().fold(f64::INFINITY, f64::min);
        let device_spread_ms = device_t.iter().copied().fold(0.0, f64::max) - device_min_ms;
        let device_ms = median(device_t);
        let seconds = device_ms / 1e3;
        let r = CaseResult {
            scene: label.clone(),
            case: *case,
            culled,
            pixels_per_invocation: stats.pixels_per_invocation,
            bands,
            cost_vs_rgb: None,
            runs: args.runs,
            device_ms,
            device_min_ms,
            device_spread_ms,
            cull_ms: median(cull_t),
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
            "{:>8} {:>10} {:>5} {:>6} {:>6} {:>3} {:>11.2} {:>9.2} {:>10.2} {:>13} {:>10.3} {:>10.3} {:>10} {:>5}",
            lights,
            format!("{width}x{height}"),
            format!("{:?}", case.kind).to_lowercase(),
            if case.ranged { "yes" } else { "no" },
            if culled { "yes" } else { "no" },
            r.pixels_per_invocation,
            r.device_ms,
            r.cull_ms,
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
fn describe(case: &BenchCase, culled: bool, bands: u32) -> String {
    format!(
        "{} {:?} lights {}x{}{}{}{}",
        case.lights,
        case.kind,
        case.width,
        case.height,
        if case.ranged { " ranged" } else { "" },
        if culled { " culled" } else { "" },
        if bands > 0 {
            format!(", {bands} bands")
        } else {
            String::new()
        }
    )
}

/// The bench's progress on stderr: on a terminal, a bar under the table
/// with the cases done of all, the case running and its run; otherwise a
/// line as each case starts.
struct BenchProgress {
    bar: Option<indicatif::ProgressBar>,
    done: usize,
    total: usize,
    case: String,
}

impl BenchProgress {
    fn new(total: usize) -> BenchProgress {
        use std::io::IsTerminal;
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = indicatif::ProgressBar::new(total as u64);
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "{bar:20} {pos}/{len} cases  {elapsed}  {wide_msg}",
            ) {
                bar.set_style(style);
            }
            bar.enable_steady_tick(std::time::Duration::from_millis(250));
            bar
        });
        BenchProgress {
            bar,
            done: 0,
            total,
            case: String::new(),
        }
    }

    /// A case begins (the one before it, if any, is done).
    fn start(&mut self, case: &str) {
        if !self.case.is_empty() {
            self.done += 1;
        }
        self.case = case.to_string();
        match &self.bar {
            Some(bar) => {
                bar.set_position(self.done as u64);
                bar.set_message(case.to_string());
            }
            None => eprintln!("vkshade: case {} of {}: {case}", self.done + 1, self.total),
        }
    }

    /// Run `run` of a case begins (the first `warmup` are not timed).
    fn run(&self, run: usize, warmup: usize, runs: usize) {
        if run < warmup {
            self.message(&format!("warm-up {} of {warmup}", run + 1));
        } else {
            self.message(&format!("run {} of {runs}", run - warmup + 1));
        }
    }

    fn message(&self, what: &str) {
        if let Some(bar) = &self.bar {
            bar.set_message(format!("{}: {what}", self.case));
        }
    }

    /// Prints to stdout without tearing the bar.
    fn println(&self, text: &str) {
        match &self.bar {
            Some(bar) => bar.suspend(|| println!("{text}")),
            None => println!("{text}"),
        }
    }

    fn finish(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
    }
}

/// One case's scene and G-buffer, built when its turn comes.
struct Scenario {
    case: BenchCase,
    scene: crate::scene::Scene,
    g: crate::gbuffer::GBuffer,
    /// The scene file, for `--scene`.
    label: Option<String>,
}

/// A scene to bench, made when its turn comes.
struct Build {
    /// Whether its lights have ranges (known before it is made, for the
    /// count of cases).
    ranged: bool,
    make: Box<dyn Fn() -> Result<Scenario>>,
}

/// The light counts of the built-in sweeps by default.
const DEFAULT_LIGHTS: [u32; 11] = [1, 4, 16, 64, 256, 1024, 4096, 16384, 65536, 262144, 1048576];

/// The built-in scenes: resolution × kind × ranged × light count.
fn builtin_builders(args: &BenchArgs) -> Result<Vec<Build>> {
    let mut out: Vec<Build> = Vec::new();
    let lights = args
        .lights
        .clone()
        .unwrap_or_else(|| DEFAULT_LIGHTS.to_vec());
    for res in &args.resolution {
        let (width, height) = parse_resolution(res)?;
        for kind in args.kind.iter().map(|&k| BenchKind::from(k)) {
            for &ranged in &args.ranged {
                for &lights in &lights {
                    let case = BenchCase {
                        lights,
                        width,
                        height,
                        kind,
                        ranged: ranged == YesNo::Yes,
                    };
                    out.push(Build {
                        ranged: case.ranged,
                        make: Box::new(move || {
                            let (scene, g) = case.build()?;
                            Ok(Scenario {
                                case,
                                scene,
                                g,
                                label: None,
                            })
                        }),
                    });
                }
            }
        }
    }
    Ok(out)
}

/// A scene file as it is, or with its light sets scaled to each of
/// `lights` in total (their ranges shrunk as the count grows, so that the
/// lights per pixel stay the same, as the built-in ranged sweeps do).
fn scene_builders(path: &Path, lights: Option<Vec<u32>>) -> Result<Vec<Build>> {
    use crate::scene::{LightKind, Scene};
    let text = std::fs::read_to_string(path).map_err(|e| crate::Error::io(path, e))?;
    let label = path.display().to_string();
    let base = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let file = crate::scene::parse_file(&text, &label)?;
    let first = Scene::parse(&text, &label, &base)?;
    if lights.is_some() && file.light_sets.is_empty() {
        bail!(
            "--lights with --scene scales the scene's light_sets to each count, and {label} has none"
        );
    }
    let g = std::sync::Arc::new(crate::gbuffer::GBuffer::for_scene(&first)?);
    let counts: Vec<Option<u32>> = match lights {
        None => vec![None],
        Some(v) => v.into_iter().map(Some).collect(),
    };
    let file = std::sync::Arc::new(file);
    let ranged = first.lights.iter().any(|l| l.reach().is_some())
        || file.light_sets.iter().any(|s| s.range.is_some());
    Ok(counts
        .into_iter()
        .map(|n| {
            let (file, first, g, label, base) = (
                file.clone(),
                first.clone(),
                g.clone(),
                label.clone(),
                base.clone(),
            );
            let make = Box::new(move || {
                let scene = match n {
                    None => first.clone(),
                    Some(n) => {
                        let text = serde_json::to_string(&scaled(&file, n))?;
                        Scene::parse(&text, &label, &base)?
                    }
                };
                let spots = scene
                    .lights
                    .iter()
                    .filter(|l| matches!(l.kind, LightKind::Spot { .. }))
                    .count();
                let case = BenchCase {
                    lights: scene.lights.len() as u32,
                    width: g.width,
                    height: g.height,
                    kind: if 2 * spots > scene.lights.len() {
                        BenchKind::Spot
                    } else {
                        BenchKind::Point
                    },
                    ranged: scene.lights.iter().any(|l| l.reach().is_some()),
                };
                Ok(Scenario {
                    case,
                    scene,
                    g: (*g).clone(),
                    label: Some(label.clone()),
                })
            });
            Build { ranged, make }
        })
        .collect())
}

/// `file` with its light sets' counts scaled to `n` in total, in
/// proportion (the last set takes the rounding), and their ranges by
/// `(old / new)^(1/3)`: constant density.
fn scaled(file: &crate::scene::format::SceneFile, n: u32) -> crate::scene::format::SceneFile {
    let mut out = file.clone();
    let total: u64 = file.light_sets.iter().map(|s| s.count).sum();
    let mut given = 0u64;
    let last = out.light_sets.len().saturating_sub(1);
    for (i, set) in out.light_sets.iter_mut().enumerate() {
        let old = set.count;
        let new = if i == last {
            (n as u64).saturating_sub(given)
        } else {
            (n as u64 * old + total / 2).checked_div(total).unwrap_or(0)
        };
        given += new;
        set.count = new;
        if let (Some(range), true) = (set.range.as_mut(), old > 0 && new > 0) {
            let k = (old as f64 / new as f64).cbrt();
            *range = [range[0] * k, range[1] * k];
        }
    }
    out
}

fn parse_resolution(s: &str) -> Result<(u32, u32)> {
    let (w, h) = s
        .split_once('x')
        .with_context(|| format!("resolution {s:?}: expected WxH"))?;
    let (w, h): (u32, u32) = (w.trim().parse()?, h.trim().parse()?);
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        bail!("resolution {s:?}: each side must be 1 to 16384");
    }
    Ok((w, h))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// `--pixels-per-invocation`'s values, for clap.
fn pixels_per_invocation(text: &str) -> std::result::Result<u32, String> {
    match text.parse::<u32>() {
        Ok(px @ (1 | 2 | 4 | 8)) => Ok(px),
        _ => Err(format!("1, 2, 4 or 8, not {text:?}")),
    }
}

pub fn run(args: BenchArgs) -> Result<Exit> {
    let baseline = args.baseline.as_deref().map(read_baseline).transpose()?;
    let ctx = Context::new(&args.device.options())?;
    let mut shader = GpuShader::new(&ctx)?;
    let device = ctx.device_info().name.clone();
    eprintln!("device: {device}");

    let roofline = if args.roofline {
        let r = crate::gpu::measure_roofline(&ctx, args.runs)?;
        println!(
            "roofline: {:.1} GFLOP/s FMA, {:.1} GB/s storage-buffer copy, {:.1} GB/s texel-buffer copy",
            r.fma_gflops, r.storage_gbytes_per_s, r.texel_gbytes_per_s
        );
        Some(r)
    } else {
        None
    };

    println!(
        "{:>8} {:>10} {:>5} {:>6} {:>6} {:>3} {:>11} {:>9} {:>10} {:>13} {:>10} {:>10} {:>10} {:>5}",
        "lights",
        "size",
        "kind",
        "ranged",
        "culled",
        "px",
        "device ms",
        "cull ms",
        "wall ms",
        "evaluations",
        "Geval/s",
        "eff Geval/s",
        "cpu ms",
        "bands"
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
    let variants = |ranged: bool| -> Vec<(bool, Option<u32>)> {
        args.culling
            .iter()
            .filter(|&&c| ranged || c == OnOff::Off || !args.culling.contains(&OnOff::Off))
            .flat_map(|&c| pxs.iter().map(move |&p| (c == OnOff::On && ranged, p)))
            .collect()
    };
    let spectral_bands = args
        .spectral
        .iter()
        .map(|&n| {
            crate::spectral::Bands::evenly(n)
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
        let spectral: Vec<crate::scene::Scene> = spectral_bands
            .iter()
            .map(|&b| scenario.scene.upsampled(b))
            .collect();
        for variant in variants(scenario.case.ranged) {
            let mut rgb_ms = None;
            for scene in std::iter::once(None).chain(spectral.iter().map(Some)) {
                let bands = scene
                    .and_then(|s| s.spectral.as_ref())
                    .map_or(0, |s| s.bands.count);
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
        vkshade_version: env!("CARGO_PKG_VERSION"),
        git_commit: env!("VKSHADE_GIT_COMMIT"),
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
        crate::output::write_atomic(path, |w| {
            use std::io::Write;
            w.write_all(text.as_bytes())
                .map_err(|e| crate::Error::io(path, e))
        })?;
        println!("wrote {}", path.display());
    }
    if let Some(path) = &args.plot {
        plot::device_time_plot(&report.cases, &report.device, path)?;
        println!("wrote {}", path.display());
    }
    Ok(Exit(EXIT_OK))
}
