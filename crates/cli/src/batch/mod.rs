//! `vkshade batch`: many frames on one device, pipeline and set of buffers.
//!
//! Three stages run at once on three threads, joined by bounded channels:
//! a loader (scene parse, G-buffer read or ray-cast, validation), the main
//! thread shading on the device, and a writer (EXR encode and atomic
//! write, and all reporting). The loader's channel holds one frame and the
//! writer's two messages (a frame's start, a band, its end), so at most
//! four frames are in flight (one being loaded, one queued, one shading,
//! one being written); and the loader waits while the frames
//! loaded and not yet written hold more than [`PIXELS_IN_FLIGHT`] pixels,
//! so huge frames go one at a time. Host memory stays bounded whatever
//! the batch's length and its frames' sizes. A frame that fails in any stage is reported by the
//! writer, in frame order, and the others go on; the exit code is 1 if any
//! failed.
//!
//! Here the arguments, the shards and the run that starts the stages;
//! `stages` holds the three stages and the messages between them,
//! `report` the frame lines, the summary and the progress bar. What has
//! no threads or devices is apart, so that the rules a cluster relies on
//! (every frame rendered by exactly one shard, frame numbers that do not
//! depend on the shard) can be tested on their own: `manifest` (the
//! frames a manifest lists), `shard` (which of them one shard renders),
//! `cache` (a G-buffer reused by the next frame), `in_flight` (the bound
//! on pixels held) and `resident` (the memory the process holds).

mod cache;
mod in_flight;
mod manifest;
mod report;
mod resident;
mod shard;
mod stages;

use in_flight::InFlight;
use manifest::{FrameEntry, load_manifest};
use report::{FrameLine, Reporter, Summary, SummaryLine, print_summary};
use resident::resident;
use shard::Shard;
use stages::{LoadResult, ToWriter, load_stage, shade_stage, write_stage};

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::mpsc::sync_channel;
use std::time::Instant;

use anyhow::{Context as _, Result};
use clap::Args;
use vkshade::{Context, GpuShader};

use crate::{DeviceArgs, EXIT_FAILED, EXIT_OK, Exit, ExrArgs, ShadeArgs};

/// Frames the channel from the loader to the shading stage holds.
const QUEUED_FRAMES: usize = 1;
/// Messages (a frame's start and end, its bands) the channel from the
/// shading stage to the writer holds: the shading runs at most a band or
/// two ahead of the writing.
const QUEUED_BANDS: usize = 2;
/// Pixels of loaded, unwritten frames beyond which the loader waits
/// (under 3 GiB of host memory at 45 bytes a pixel).
const PIXELS_IN_FLIGHT: u64 = 64 << 20;

#[derive(Args, Debug)]
pub struct BatchArgs {
    /// A JSON array of {"scene": PATH, "output": PATH} (paths relative to
    /// its folder), or a folder of scene files (*.json in name order, each
    /// written to NAME.exr beside it). Frame k is the k-th entry, from 0.
    pub manifest: PathBuf,
    /// Render only the frames k with k mod N == I; `auto` reads I and N
    /// from a Slurm job array (task (ID - MIN) / STEP of COUNT, from the
    /// SLURM_ARRAY_TASK_* variables; any array that is not a regular range
    /// fails) or a Kubernetes Indexed Job (JOB_COMPLETION_INDEX, with
    /// --shard-count or VKSHADE_SHARD_COUNT).
    #[arg(long, value_name = "I/N|auto", value_parser = shard_arg)]
    pub shard: Option<String>,
    /// The shard count N for `--shard auto` (also VKSHADE_SHARD_COUNT).
    /// With it a Slurm task's ID is its shard index, 0 to N-1, so any part
    /// of the array can be resubmitted alone.
    #[arg(long, value_name = "N", requires = "shard")]
    pub shard_count: Option<u32>,
    /// Skip frames whose output exists (outputs are written atomically, so
    /// one that exists is complete): a re-run after a crash or preemption
    /// renders only the missing frames.
    #[arg(long)]
    pub skip_existing: bool,
    /// Also write ambient.RGB, diffuse.RGB, specular.RGB, lightcount.Y and
    /// luminance.Y.
    #[arg(long)]
    pub aovs: bool,
    #[command(flatten)]
    pub exr: ExrArgs,
    #[command(flatten)]
    pub shade: ShadeArgs,
    #[command(flatten)]
    pub device: DeviceArgs,
    /// Print a JSON line per frame and a summary line on stdout.
    #[arg(long)]
    pub json: bool,
}

/// `--shard`'s value, for clap: `auto` or a well-formed `I/N`.
fn shard_arg(text: &str) -> std::result::Result<String, String> {
    match text {
        "auto" => Ok(text.into()),
        _ => Shard::parse(text)
            .map(|_| text.into())
            .map_err(|e| e.to_string()),
    }
}

fn shard_of(args: &BatchArgs) -> Result<Shard> {
    Ok(match args.shard.as_deref() {
        None => Shard::default(),
        Some("auto") => {
            let env = |k: &str| std::env::var(k).ok().filter(|v| !v.trim().is_empty());
            let shard = Shard::from_env(env, args.shard_count)?;
            let counted = args.shard_count.is_some() || env("VKSHADE_SHARD_COUNT").is_some();
            if env("SLURM_ARRAY_TASK_ID").is_some()
                && !counted
                && env("SLURM_ARRAY_TASK_COUNT").as_deref() == Some("1")
            {
                eprintln!(
                    "vkshade: note: a one-task Slurm array takes every frame; to re-run one \
                     shard of a larger array, give its count (--shard-count N or \
                     VKSHADE_SHARD_COUNT=N), and the task ID is the shard index"
                );
            }
            shard
        }
        Some(text) => {
            if args.shard_count.is_some() {
                return Err(crate::Usage(format!(
                    "--shard-count goes with --shard auto, not --shard {text}"
                ))
                .into());
            }
            Shard::parse(text)?
        }
    })
}

pub fn run(args: BatchArgs) -> Result<Exit> {
    let started = Instant::now();
    let options = args.shade.options(args.aovs);
    let shard = shard_of(&args)?;
    let frames = load_manifest(&args.manifest)?;
    let mine: Vec<FrameEntry> = frames
        .iter()
        .filter(|f| shard.includes(f.index))
        .cloned()
        .collect();
    let (existing, todo): (Vec<FrameEntry>, Vec<FrameEntry>) = if args.skip_existing {
        // A resumed run owns its frames: what a killed write left is stale.
        for f in &mine {
            vkshade::remove_stale_temporaries(&f.output)?;
        }
        mine.iter().cloned().partition(|f| f.output.is_file())
    } else {
        (Vec::new(), mine.clone())
    };

    let ctx = Context::new(&args.device.options())?;
    let device = ctx.device_info().name.clone();
    let reporter = Reporter::new(todo.len(), args.json);
    crate::signals::batch_started(todo.len());
    for f in &existing {
        reporter.line(&FrameLine::new(f, "skipped"), None);
    }

    let (load_tx, load_rx) = sync_channel::<LoadResult>(QUEUED_FRAMES);
    let (shade_tx, shade_rx) = sync_channel::<ToWriter>(QUEUED_BANDS);
    let in_flight = Arc::new(InFlight::new(PIXELS_IN_FLIGHT));
    let loader = {
        let in_flight = in_flight.clone();
        let info = ctx.device_info().clone();
        std::thread::Builder::new()
            .name("vkshade-load".into())
            .spawn(move || load_stage(todo, load_tx, &in_flight, &info))
    }
    .context("starting the loader thread")?;
    let writer = {
        let exr = args.exr.output();
        let in_flight = in_flight.clone();
        std::thread::Builder::new()
            .name("vkshade-write".into())
            .spawn(move || write_stage(shade_rx, exr, reporter, &in_flight))
            .context("starting the writer thread")?
    };

    let mut shader = GpuShader::new(&ctx)?;
    shade_stage(&mut shader, &device, &options, load_rx, shade_tx);
    in_flight.close();
    drop(shader);
    let live_objects_at_exit = ctx.live_objects();

    let loader_ok = loader.join().is_ok();
    // After a SIGINT or SIGTERM every stage has stopped at its next frame;
    // what was written is complete, what was being written is deleted.
    let stopped = crate::signals::token().check();
    let (tally, reporter) = writer
        .join()
        .map_err(|_| anyhow::anyhow!("internal error: the writer thread panicked"))?;
    if !loader_ok {
        anyhow::bail!("internal error: the loader thread panicked");
    }
    reporter.finish();
    if let Err(vkshade::Error::Cancelled {
        signal: Some(signal),
    }) = stopped
    {
        // Frames written before the signal are complete and stay; only
        // the ones in progress (and those not started) are missing.
        eprintln!("vkshade: {}", crate::signals::stop_message(signal));
        return Ok(Exit(u8::try_from(128 + signal).unwrap_or(EXIT_FAILED)));
    }
    stopped?;
    ctx.check_validation()?;
    // After a timeout the device's objects are left alive on purpose.
    if live_objects_at_exit != 0 && !ctx.is_stalled() {
        anyhow::bail!(
            "internal error: {live_objects_at_exit} Vulkan objects were left alive after the batch"
        );
    }

    let wall = started.elapsed();
    let summary = Summary {
        manifest: args.manifest.clone(),
        shard: shard.to_string(),
        frames: frames.len(),
        selected: mine.len(),
        rendered: tally.rendered,
        skipped: existing.len(),
        failed: tally.failed,
        gbuffers_reused: tally.gbuffers_reused,
        device,
        wall_time_s: wall.as_secs_f64(),
        frames_per_second: tally.rendered as f64 / wall.as_secs_f64().max(1e-9),
        load_s: tally.load.as_secs_f64(),
        shade_s: tally.shade.as_secs_f64(),
        write_s: tally.write.as_secs_f64(),
        device_time_s: tally.device_time_ns as f64 * 1e-9,
        resident: resident(),
        peak_device_bytes: ctx.peak_device_bytes(),
        live_objects_at_exit,
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&SummaryLine { summary: &summary })?
        );
    } else {
        print_summary(&summary);
    }
    if tally.failed > 0 {
        eprintln!(
            "vkshade: {} of {} frames failed (see the messages above)",
            tally.failed,
            summary.selected - summary.skipped
        );
        return Ok(Exit(EXIT_FAILED));
    }
    Ok(Exit(EXIT_OK))
}
