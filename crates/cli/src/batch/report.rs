//! What a batch tells: a line per frame (text, or JSON with `--json`), the
//! summary at the end, and the progress bar between them.

use std::path::PathBuf;
use std::time::Duration;

use super::manifest::FrameEntry;
use super::resident::Resident;
use crate::progress::Progress;
use serde::Serialize;

/// One `--json` line per frame.
#[derive(Serialize)]
pub(super) struct FrameLine {
    pub(super) frame: usize,
    pub(super) scene: PathBuf,
    pub(super) output: PathBuf,
    /// `rendered`, `skipped` (its output existed) or `failed`.
    pub(super) status: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) error: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) width: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) height: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) lights: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) bands: Option<u32>,
    /// Rows per band (the last may have fewer).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) band_rows: Option<u32>,
    /// The previous frame's G-buffer was used again (same source).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) gbuffer_reused: Option<bool>,
    /// The frame went band by band (read, shaded and written a band at a
    /// time) rather than whole.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) streamed: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) device_time_ms: Option<f64>,
    /// From the start of its loading to the end of its writing.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) wall_time_ms: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) load_ms: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) shade_ms: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) write_ms: Option<f64>,
    /// The process's resident memory once the frame was written.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) rss_bytes: Option<u64>,
}

impl FrameLine {
    pub(super) fn new(entry: &FrameEntry, status: &'static str) -> FrameLine {
        FrameLine {
            frame: entry.index,
            scene: entry.scene.clone(),
            output: entry.output.clone(),
            status,
            error: None,
            width: None,
            height: None,
            lights: None,
            bands: None,
            band_rows: None,
            gbuffer_reused: None,
            streamed: None,
            device_time_ms: None,
            wall_time_ms: None,
            load_ms: None,
            shade_ms: None,
            write_ms: None,
            rss_bytes: None,
        }
    }
}

/// Sums over the batch, from the writer.
#[derive(Default)]
pub(super) struct Tally {
    pub(super) rendered: usize,
    pub(super) failed: usize,
    pub(super) gbuffers_reused: usize,
    pub(super) load: Duration,
    pub(super) shade: Duration,
    pub(super) write: Duration,
    pub(super) device_time_ns: u64,
}

/// The last `--json` line.
#[derive(Serialize)]
pub(super) struct SummaryLine<'a> {
    pub(super) summary: &'a Summary,
}

#[derive(Serialize)]
pub(super) struct Summary {
    pub(super) manifest: PathBuf,
    pub(super) shard: String,
    /// Frames in the manifest.
    pub(super) frames: usize,
    /// Frames of this shard.
    pub(super) selected: usize,
    pub(super) rendered: usize,
    pub(super) skipped: usize,
    pub(super) failed: usize,
    /// Rendered frames that used the previous frame's G-buffer again.
    pub(super) gbuffers_reused: usize,
    pub(super) device: String,
    pub(super) wall_time_s: f64,
    pub(super) frames_per_second: f64,
    /// Each stage's time summed over the frames; with the stages
    /// overlapped, the wall time approaches the largest of them.
    pub(super) load_s: f64,
    pub(super) shade_s: f64,
    pub(super) write_s: f64,
    pub(super) device_time_s: f64,
    #[serde(flatten)]
    pub(super) resident: Resident,
    pub(super) peak_device_bytes: u64,
    /// Vulkan objects still alive once the shader is gone (zero).
    pub(super) live_objects_at_exit: i64,
}

pub(super) fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// A rate of frames with three significant digits at most: `3.06 frames/s`,
/// `30.6 frames/s`, `306 frames/s`, `0.125 frames/s`.
pub(super) fn frames_per_second(rate: f64) -> String {
    let digits = if !rate.is_finite() || rate >= 100.0 {
        0
    } else if rate >= 10.0 {
        1
    } else if rate >= 1.0 {
        2
    } else {
        3
    };
    format!("{rate:.digits$} frames/s")
}

pub(super) fn print_summary(s: &Summary) {
    println!(
        "rendered {} frames of {} (shard {}: {} selected, {} skipped, {} failed; \
         {} reused the previous frame's G-buffer)",
        s.rendered, s.frames, s.shard, s.selected, s.skipped, s.failed, s.gbuffers_reused
    );
    println!("device: {}", s.device);
    println!(
        "time: {:.2} s ({}); summed over frames: load {:.2} s, shade {:.2} s \
         ({:.2} s on the device), write {:.2} s",
        s.wall_time_s,
        frames_per_second(s.frames_per_second),
        s.load_s,
        s.shade_s,
        s.device_time_s,
        s.write_s
    );
    println!(
        "memory: {} resident at peak, {} of device memory at peak",
        vkshade::human_bytes(s.resident.peak_rss_bytes),
        vkshade::human_bytes(s.peak_device_bytes)
    );
}

/// Progress on stderr (the shared display with a bar, rate and ETA on a
/// terminal; a line per frame otherwise) and `--json` lines on stdout.
pub(super) struct Reporter {
    pub(super) json: bool,
    display: Progress,
    pub(super) total: usize,
    pub(super) done: std::cell::Cell<usize>,
}

impl Reporter {
    pub(super) fn new(total: usize, json: bool) -> Reporter {
        let display = Progress::new(
            total as u64,
            "{bar:40} {pos}/{len} frames  {rate}  ETA {eta}  {msg}",
            |s| {
                s.with_key(
                    "rate",
                    |state: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                        let _ = write!(w, "{}", frames_per_second(state.per_sec()));
                    },
                )
            },
        );
        Reporter {
            json,
            display,
            total,
            done: std::cell::Cell::new(0),
        }
    }

    /// Reports a frame; `counted` for one this run worked on (not a skip).
    pub(super) fn line(&self, line: &FrameLine, counted: Option<&FrameEntry>) {
        if self.json {
            if let Ok(text) = serde_json::to_string(line) {
                println!("{text}");
            }
        }
        if counted.is_some() {
            self.done.set(self.done.get() + 1);
        }
        let text = match (&line.error, line.status) {
            (Some(e), _) => format!(
                "vkshade: frame {} ({}) failed: {e}",
                line.frame,
                line.scene.display()
            ),
            (None, "skipped") => format!(
                "frame {}: {} exists, skipped",
                line.frame,
                line.output.display()
            ),
            (None, _) => format!(
                "frame {} [{}/{}]: wrote {} ({:.1} ms on the device, {:.1} ms in all)",
                line.frame,
                self.done.get(),
                self.total,
                line.output.display(),
                line.device_time_ms.unwrap_or(0.0),
                line.wall_time_ms.unwrap_or(0.0)
            ),
        };
        // On a terminal the bar counts frames; only failures get a line.
        if !self.display.is_bar() || line.error.is_some() {
            self.display.note(&text);
        }
        if counted.is_some() {
            self.display.inc();
        }
    }

    pub(super) fn finish(&self) {
        self.display.finish();
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn rates_have_three_significant_digits_at_most() {
        assert_eq!(super::frames_per_second(3.0575), "3.06 frames/s");
        assert_eq!(super::frames_per_second(30.575), "30.6 frames/s");
        assert_eq!(super::frames_per_second(305.75), "306 frames/s");
        assert_eq!(super::frames_per_second(0.12549), "0.125 frames/s");
    }
}
