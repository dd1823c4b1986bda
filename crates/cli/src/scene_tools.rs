//! `vkshade gbuffer` and `vkshade scene expand`.

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::{Args, Subcommand, ValueEnum};
use vkshade::Scene;
use vkshade::write_atomic;
use vkshade::{BLENDER_DEFAULT_LAYER, BandPixels, GBufferBandWriter, GBufferLayout, GBufferOutput};

use crate::{EXIT_OK, EXIT_USAGE, Exit};

#[derive(Args, Debug)]
pub struct GbufferArgs {
    /// The scene file (docs/scene-format.md) whose G-buffer to write.
    pub scene: PathBuf,
    /// The EXR to write.
    #[arg(short, long, value_name = "OUT.exr")]
    pub output: PathBuf,
    /// The channel names: vkshade's canonical `P.*`, `N.*`, `materialID`
    /// (UINT), or Blender's view-layer passes `<layer>.Position.*`,
    /// `<layer>.Normal.*`, `<layer>.IndexMA.X` with zeros in empty pixels.
    #[arg(long, value_enum, default_value_t = LayoutArg::Canonical)]
    pub layout: LayoutArg,
    /// The view layer name of `--layout blender`.
    #[arg(long, value_name = "NAME")]
    pub layer: Option<String>,
    /// Store positions and normals (and Blender's material index) as HALF.
    #[arg(long)]
    pub half: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LayoutArg {
    /// `P.X/Y/Z`, `N.X/Y/Z`, `materialID`.
    Canonical,
    /// `<layer>.Position.X/Y/Z`, `<layer>.Normal.X/Y/Z`, `<layer>.IndexMA.X`.
    Blender,
}

#[derive(Subcommand, Debug)]
pub enum SceneCommand {
    /// Write SCENE with generated lights and every default made explicit.
    Expand {
        scene: PathBuf,
        #[arg(short, long, value_name = "OUT.json")]
        output: PathBuf,
    },
}

pub fn gbuffer(args: GbufferArgs) -> Result<Exit> {
    let layout = match (args.layout, args.layer) {
        (LayoutArg::Canonical, None) => GBufferLayout::Canonical,
        (LayoutArg::Canonical, Some(_)) => {
            eprintln!("vkshade: --layer names a Blender view layer: it needs --layout blender");
            return Ok(Exit(EXIT_USAGE));
        }
        (LayoutArg::Blender, layer) => GBufferLayout::Blender {
            layer: layer.unwrap_or_else(|| BLENDER_DEFAULT_LAYER.to_string()),
        },
    };
    let scene = Scene::load(&args.scene)?;
    let options = GBufferOutput {
        layout,
        half: args.half,
    };
    // Band by band, from the preset ray-cast or the file read a band at a
    // time: host memory holds a band, whatever the size.
    let mut source = crate::open_gbuffer(&scene)?;
    let (width, height) = source.size();
    let label = source.label().to_string();
    let mut writer =
        GBufferBandWriter::create(&args.output, &options, (width, height), source.colors())?;
    let step = (GBUFFER_BAND_PIXELS / width.max(1) as u64).max(1) as u32;
    let step = step.div_ceil(16) * 16;
    let mut y = 0;
    while y < height {
        crate::signals::token().check()?;
        let rows = step.min(height - y);
        let band = match source.band(y, rows)? {
            BandPixels::Rows(g) => g,
            BandPixels::Frame(g) => g.rows(y, rows)?,
        };
        band.check_rows(&label, scene.materials.len(), y)?;
        writer.band(y, &band)?;
        y += rows;
    }
    writer.finish()?;
    println!("wrote {} ({width}x{height})", args.output.display());
    Ok(Exit(EXIT_OK))
}

/// Pixels of a band `gbuffer` ray-casts (or reads) and writes at a time.
const GBUFFER_BAND_PIXELS: u64 = 1 << 22;

pub fn run(cmd: SceneCommand) -> Result<Exit> {
    match cmd {
        SceneCommand::Expand { scene, output } => {
            let mut s = Scene::load(&scene)?;
            // The G-buffer path was resolved against the scene's folder;
            // the expanded file may live elsewhere.
            if let vkshade::GBufferSource::Exr { path, .. } = &mut s.gbuffer {
                *path = path_from(&output, path);
            }
            let text = serde_json::to_string_pretty(&s.to_json())?;
            write_atomic(&output, |w| {
                use std::io::Write;
                w.write_all(text.as_bytes())
                    .map_err(|e| vkshade::Error::io(&output, e))
            })?;
            println!("wrote {} ({} lights)", output.display(), s.lights.len());
            Ok(Exit(EXIT_OK))
        }
    }
}

/// `target` as a scene written to `file` should name it: relative to the
/// file's folder where both resolve (so that a folder of scenes and
/// G-buffers can move as one), absolute otherwise.
fn path_from(file: &Path, target: &Path) -> PathBuf {
    let folder = file.parent().filter(|p| !p.as_os_str().is_empty());
    let folder = folder.unwrap_or(Path::new("."));
    let (Ok(from), Ok(to)) = (folder.canonicalize(), target.canonicalize()) else {
        return std::path::absolute(target).unwrap_or_else(|_| target.to_path_buf());
    };
    let common = from
        .components()
        .zip(to.components())
        .take_while(|(a, b)| a == b)
        .count();
    let mut relative: PathBuf = from.components().skip(common).map(|_| "..").collect();
    relative.extend(to.components().skip(common));
    relative
}
