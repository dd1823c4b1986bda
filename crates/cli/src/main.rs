//! `vkshade`, the command line (docs/cli.md): a client of the `vkshade`
//! library's public API and nothing else. Here are the parsing, the
//! options several commands share and the mapping from failures to exit
//! codes.
//!
//! Each command lives in its own module and returns `anyhow::Result<Exit>`;
//! a library error inside the chain picks the exit code (docs/cli.md): bad
//! input 1, no usable Vulkan 4, usage 64.

// Signals (signal-hook), `_exit` and the atomic outputs' inode checks are
// Unix's; the library itself builds anywhere.
#[cfg(not(unix))]
compile_error!(
    "the vkshade command line runs on Unix (Linux, macOS, the BSDs) only; \
     the vkshade library builds on any platform"
);

mod alloc;
mod batch;
mod bench;
mod compare;
mod devices;
mod font;
mod heatmap;
mod png;
mod progress;
mod render;
mod scene_tools;
mod selftest;
mod signals;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand, ValueEnum};
use vkshade::Error;
use vkshade::Tonemap;

pub const EXIT_OK: u8 = 0;
pub const EXIT_FAILED: u8 = 1;
pub const EXIT_DIFFERENT: u8 = 2;
pub const EXIT_MISMATCH: u8 = 3;
pub const EXIT_NO_VULKAN: u8 = 4;
pub const EXIT_USAGE: u8 = 64;

/// `vkshade --version`: the release, the commit and which glslang compiled
/// the shaders (the system's static libraries or a build from source).
fn long_version() -> String {
    let build = vkshade::BUILD;
    format!(
        "{}\ncommit: {}\nglslang: {}",
        build.version, build.commit, build.glslang
    )
}

#[derive(Parser)]
#[command(
    name = "vkshade",
    version,
    long_version = long_version(),
    about = "Many-light G-buffer shading on Vulkan compute, checked against a CPU oracle."
)]
#[command(
    long_about = "Many-light G-buffer shading on Vulkan compute, checked against a CPU oracle.\n\n\
    With no command, renders the built-in demo scene to vkshade-demo.exr and vkshade-demo.png."
)]
struct Cli {
    /// Refuse any EXR input (G-buffer, image to compare, --check reference)
    /// whose header claims more pixels than this, before reading pixels.
    #[arg(long, global = true, value_name = "PIXELS", default_value_t = vkshade::MAX_PIXELS)]
    max_pixels: u64,
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Shade a scene and write an HDR EXR image.
    Render(render::RenderArgs),
    /// Time shading over sweeps of light count and resolution.
    Bench(bench::BenchArgs),
    /// Render every frame a manifest lists on one device, with loading,
    /// shading and writing overlapped; `--shard` splits it over a cluster.
    Batch(batch::BatchArgs),
    /// Compare two EXR images under docs/model.md's precision rule.
    Compare(compare::CompareArgs),
    /// List the Vulkan devices and the limits that matter.
    Devices(devices::DevicesArgs),
    /// Write a scene's G-buffer: canonical channels, or Blender's passes.
    Gbuffer(scene_tools::GbufferArgs),
    /// Scene file tools.
    #[command(subcommand)]
    Scene(scene_tools::SceneCommand),
    /// Check a device: shade fixed and random cases on it and with the
    /// oracle, and compare them under the precision rule.
    Selftest(selftest::SelftestArgs),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Backend {
    /// Vulkan compute.
    Gpu,
    /// The f64 CPU oracle.
    Cpu,
}

/// Options shared by every command that opens a Vulkan device.
#[derive(Args, Debug, Clone, Default)]
pub struct DeviceArgs {
    /// The device: an index from `vkshade devices` or part of its name
    /// (case-insensitive); also VKSHADE_DEVICE.
    #[arg(long, value_name = "SEL")]
    pub device: Option<String>,
    /// Enable VK_LAYER_KHRONOS_validation with synchronization validation;
    /// any message fails the command (also VKSHADE_VALIDATION=1).
    #[arg(long)]
    pub validation: bool,
}

impl DeviceArgs {
    pub fn options(&self) -> vkshade::ContextOptions {
        let env = vkshade::ContextOptions::from_env();
        vkshade::ContextOptions {
            device: self.device.clone().or(env.device),
            validation: self.validation || env.validation,
            force_staging: false,
            on_message: Some(std::sync::Arc::new(|severity, text: &str| {
                let what = match severity {
                    vkshade::Severity::Error => "error",
                    vkshade::Severity::Warning => "warning",
                    _ => "message",
                };
                eprintln!("vulkan validation {what}: {text}");
            })),
        }
    }
}

/// How `render` and `batch` encode their EXRs.
#[derive(Args, Debug, Clone)]
pub struct ExrArgs {
    /// Write R, G, B, A as HALF instead of FLOAT.
    #[arg(long)]
    pub half: bool,
    /// Lossless compression: zip (16 scanlines a block), zips (one),
    /// piz, rle (fastest to write) or none.
    #[arg(long, value_enum, default_value_t = CompressionArg::Zip)]
    pub compression: CompressionArg,
}

impl ExrArgs {
    pub fn output(&self) -> vkshade::ExrOutput {
        vkshade::ExrOutput {
            half: self.half,
            compression: self.compression.into(),
        }
    }
}

/// Shading options shared by `render` and `batch`.
#[derive(Args, Debug, Clone)]
pub struct ShadeArgs {
    /// Shade at most this many rows per dispatch (the default fits the
    /// device's storage-buffer limit).
    #[arg(long, value_name = "ROWS", value_parser = clap::value_parser!(u32).range(1..))]
    pub band_rows: Option<u32>,
    /// Cull lights that have a range per 8x8 tile: auto (when the frame
    /// has enough of them to pay: on the host on a CPU device, on the
    /// device on a GPU), host, device (compute passes on the device), or
    /// off (every light on every pixel). The result is
    /// the same either way.
    #[arg(long, value_enum, default_value_t = CullingArg::Auto, value_name = "WHEN")]
    pub culling: CullingArg,
    /// The same as --culling off.
    #[arg(long, conflicts_with = "culling")]
    pub no_culling: bool,
    /// With device culling, who bins the light grid: auto (the device on
    /// a GPU, the host on a CPU device), host or device. The lists are
    /// the same either way.
    #[arg(long, value_enum, default_value_t = CullGridArg::Auto, value_name = "WHO")]
    pub cull_grid: CullGridArg,
    /// Fail if one dispatch takes longer than this.
    #[arg(long, default_value_t = 600.0, value_name = "SECONDS", value_parser = positive)]
    pub timeout: f64,
}

impl ShadeArgs {
    pub fn options(&self, aovs: bool) -> vkshade::RenderOptions {
        vkshade::RenderOptions {
            aovs,
            band_rows: self.band_rows,
            timeout: std::time::Duration::from_secs_f64(self.timeout),
            culling: if self.no_culling {
                vkshade::Culling::Off
            } else {
                self.culling.into()
            },
            max_list_entries: None,
            pixels_per_invocation: None,
            progress: None,
            measure_lists: false,
            device_grid: self.cull_grid.device_grid(),
            cancel: Some(signals::token()),
        }
    }
}

/// A finite number > 0, for clap: anything else is a usage error.
pub fn positive(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("a positive number is needed, got {text:?}")),
    }
}

/// A finite number ≥ 0, for clap: anything else is a usage error.
pub fn non_negative(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!("a number ≥ 0 is needed, got {text:?}")),
    }
}

/// A command line that parses but does not make sense (flags that do not
/// go together): exit 64, as for clap's own errors.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Usage(pub String);

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CullingArg {
    Auto,
    /// On the host.
    Host,
    /// On the device.
    Device,
    Off,
}

impl From<CullingArg> for vkshade::Culling {
    fn from(c: CullingArg) -> Self {
        match c {
            CullingArg::Auto => vkshade::Culling::Auto,
            CullingArg::Host => vkshade::Culling::Host,
            CullingArg::Device => vkshade::Culling::Device,
            CullingArg::Off => vkshade::Culling::Off,
        }
    }
}

/// Who bins the light grid when the device culls.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CullGridArg {
    /// The device on a GPU, the host on a CPU device.
    Auto,
    /// The host, which uploads it.
    Host,
    /// The device.
    Device,
}

impl CullGridArg {
    pub fn device_grid(self) -> Option<bool> {
        match self {
            CullGridArg::Auto => None,
            CullGridArg::Host => Some(false),
            CullGridArg::Device => Some(true),
        }
    }
}

/// Preview options shared by `render` and the demo.
#[derive(Args, Debug, Clone)]
pub struct PreviewArgs {
    /// Also write a tone-mapped sRGB PNG.
    #[arg(long, value_name = "OUT.png")]
    pub preview: Option<PathBuf>,
    /// Exposure in stops applied before tone mapping.
    #[arg(
        long,
        default_value_t = 0.0,
        value_name = "EV",
        allow_negative_numbers = true
    )]
    pub exposure: f32,
    /// The tone map of the preview.
    #[arg(long, value_enum, default_value_t = TonemapArg::Aces)]
    pub tonemap: TonemapArg,
}

/// `--max-pixels`, set once from the command line.
static LIMITS: std::sync::OnceLock<vkshade::ExrLimits> = std::sync::OnceLock::new();

/// What every EXR input of this command may claim (`--max-pixels`).
pub fn exr_limits() -> vkshade::ExrLimits {
    LIMITS.get().copied().unwrap_or_default()
}

/// `--compression`: the library's [`vkshade::OutputCompression`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum CompressionArg {
    /// ZIP over blocks of 16 scanlines: small files, what Blender and most
    /// tools write by default.
    Zip,
    /// ZIP over single scanlines (ZIPS): a little larger, about a quarter
    /// faster to write.
    Zips,
    /// PIZ (wavelet and Huffman): the smallest files for noisy float
    /// images, about as fast as ZIP.
    Piz,
    /// Run-length: about ten times faster to write than ZIP, files 30%
    /// larger on the demo and little compression on fully covered frames.
    Rle,
    /// No compression.
    None,
}

impl From<CompressionArg> for vkshade::OutputCompression {
    fn from(c: CompressionArg) -> Self {
        match c {
            CompressionArg::Zip => vkshade::OutputCompression::Zip,
            CompressionArg::Zips => vkshade::OutputCompression::Zips,
            CompressionArg::Piz => vkshade::OutputCompression::Piz,
            CompressionArg::Rle => vkshade::OutputCompression::Rle,
            CompressionArg::None => vkshade::OutputCompression::None,
        }
    }
}

/// `--tonemap`: the library's [`Tonemap`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TonemapArg {
    /// Clip to [0, 1].
    Clamp,
    /// `x / (1 + x)`.
    Reinhard,
    /// Narkowicz's ACES fit.
    Aces,
}

impl From<TonemapArg> for Tonemap {
    fn from(t: TonemapArg) -> Self {
        match t {
            TonemapArg::Clamp => Tonemap::Clamp,
            TonemapArg::Reinhard => Tonemap::Reinhard,
            TonemapArg::Aces => Tonemap::Aces,
        }
    }
}

/// How a command ended without an error.
pub struct Exit(pub u8);

/// The G-buffer `scene` names, as a band source (`--max-pixels` applied);
/// says on stderr which view layer a file is read from when the scene
/// names none and the file has several (the library takes the first).
pub fn open_gbuffer(
    scene: &vkshade::Scene,
) -> vkshade::Result<Box<dyn vkshade::GBufferBands + Send>> {
    match vkshade::ExrBands::for_scene(scene, &exr_limits())? {
        Some(file) => {
            if let vkshade::GBufferSource::Exr {
                path, layer: None, ..
            } = &scene.gbuffer
            {
                note_view_layer(path, file.layers());
            }
            Ok(Box::new(file))
        }
        None => vkshade::GBuffer::bands_for_scene(scene, &exr_limits()),
    }
}

fn note_view_layer(path: &std::path::Path, layers: &vkshade::ExrLayers) {
    if let (true, Some(chosen)) = (layers.is_ambiguous(), layers.default_layer()) {
        let all: Vec<String> = layers
            .view_layers
            .iter()
            .map(|l| format!("{l:?}"))
            .collect();
        eprintln!(
            "note: {} has view layers {}; using {chosen:?} \
             (pick one with \"gbuffer\": {{\"exr\": ..., \"layer\": NAME}})",
            path.display(),
            all.join(", ")
        );
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = match e.kind() {
                clap::error::ErrorKind::DisplayHelp
                | clap::error::ErrorKind::DisplayVersion
                | clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => EXIT_OK,
                _ => EXIT_USAGE,
            };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let _ = LIMITS.set(vkshade::ExrLimits::with_max_pixels(cli.max_pixels));
    if let Err(e) = signals::install_handlers() {
        eprintln!("vkshade: warning: {e}; SIGINT and SIGTERM will not clean up");
    }
    let result = match cli.command {
        None => render::demo(),
        Some(Command::Render(args)) => render::run(args),
        Some(Command::Batch(args)) => batch::run(args),
        Some(Command::Compare(args)) => compare::run(args),
        Some(Command::Bench(args)) => bench::run(args),
        Some(Command::Devices(args)) => devices::run(args),
        Some(Command::Gbuffer(args)) => scene_tools::gbuffer(args),
        Some(Command::Scene(cmd)) => scene_tools::run(cmd),
        Some(Command::Selftest(args)) => selftest::run(args),
    };
    let code = match result {
        Ok(Exit(code)) => code,
        Err(e) => {
            eprintln!("vkshade: error: {}", message(&e));
            exit_code(&e)
        }
    };
    if vkshade::device_abandoned() {
        // A dispatch that ran past --timeout may still run on the driver's
        // threads: end without tearing the driver down under it.
        let _ = std::io::Write::flush(&mut std::io::stdout());
        signals::exit_now(code);
    }
    ExitCode::from(code)
}

/// The error and its causes, each said once: a library error's message
/// often already holds its source's (`path: No such file or directory`).
fn message(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let part = cause.to_string();
        if text.contains(&part) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&part);
    }
    text
}

fn exit_code(e: &anyhow::Error) -> u8 {
    if e.chain().any(|c| c.is::<Usage>()) {
        return EXIT_USAGE;
    }
    match e.chain().find_map(|c| c.downcast_ref::<Error>()) {
        Some(Error::NoVulkan(_)) => EXIT_NO_VULKAN,
        // The shells' convention for a process ended by a signal.
        Some(Error::Cancelled {
            signal: Some(signal),
        }) => u8::try_from(128 + signal).unwrap_or(EXIT_FAILED),
        _ => EXIT_FAILED,
    }
}

/// Files a command has written, removed again if the command fails, so a
/// failure leaves no output behind (docs/cli.md's exit code 1): only the
/// files this command wrote ([`vkshade::WrittenFile::remove`]), never a
/// device written as a stream (`-o /dev/null`) nor another process's
/// complete file renamed onto the same path since.
#[derive(Default)]
pub struct Outputs(Vec<vkshade::WrittenFile>);

impl Outputs {
    pub fn wrote(&mut self, file: vkshade::WrittenFile) {
        self.0.push(file);
    }

    /// The command succeeded: keep them.
    pub fn keep(mut self) {
        self.0.clear();
    }
}

impl Drop for Outputs {
    fn drop(&mut self) {
        for file in &self.0 {
            file.remove();
        }
    }
}
