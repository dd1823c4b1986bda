//! `vkshade gbuffer` and `vkshade scene expand`.

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, Subcommand};
use vkshade::gbuffer::GBuffer;
use vkshade::output::write_atomic;
use vkshade::scene::Scene;

use super::{EXIT_OK, Exit};

#[derive(Args, Debug)]
pub struct GbufferArgs {
    pub scene: PathBuf,
    #[arg(short, long, value_name = "OUT.exr")]
    pub output: PathBuf,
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
    let scene = Scene::load(&args.scene)?;
    let g = GBuffer::for_scene(&scene)?;
    g.save(&args.output)?;
    println!("wrote {} ({}x{})", args.output.display(), g.width, g.height);
    Ok(Exit(EXIT_OK))
}

pub fn run(cmd: SceneCommand) -> Result<Exit> {
    match cmd {
        SceneCommand::Expand { scene, output } => {
            let s = Scene::load(&scene)?;
            let text = serde_json::to_string_pretty(&s.to_file())?;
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
