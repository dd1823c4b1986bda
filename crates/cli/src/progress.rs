//! Progress on stderr, one display for every command (docs/cli.md): a bar
//! on a terminal, plain lines otherwise. `render` shows a frame's bands
//! and light windows ([`frame_hook`]), `bench` its cases, `batch` its
//! frames; each says what a step is and when it prints a line.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

/// A bar on a terminal, or nothing but the lines the caller prints.
pub struct Progress {
    bar: Option<ProgressBar>,
}

impl Progress {
    /// A bar of `len` steps drawn with `template` (indicatif's), where
    /// stderr is a terminal; `style` may add keys to it.
    pub fn new(
        len: u64,
        template: &str,
        style: impl FnOnce(ProgressStyle) -> ProgressStyle,
    ) -> Progress {
        use std::io::IsTerminal;
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = ProgressBar::new(len);
            if let Ok(s) = ProgressStyle::with_template(template) {
                bar.set_style(style(s));
            }
            bar.enable_steady_tick(Duration::from_millis(250));
            bar
        });
        Progress { bar }
    }

    /// Whether it draws a bar (else the caller's lines are all there is).
    pub fn is_bar(&self) -> bool {
        self.bar.is_some()
    }

    /// Moves the bar to `position` with `message`.
    pub fn set(&self, position: u64, message: String) {
        if let Some(bar) = &self.bar {
            bar.set_position(position);
            bar.set_message(message);
        }
    }

    /// The bar's message alone.
    pub fn message(&self, message: String) {
        if let Some(bar) = &self.bar {
            bar.set_message(message);
        }
    }

    /// One step more.
    pub fn inc(&self) {
        if let Some(bar) = &self.bar {
            bar.inc(1);
        }
    }

    /// A line on stderr, above the bar.
    pub fn note(&self, text: &str) {
        match &self.bar {
            Some(bar) => bar.println(text),
            None => eprintln!("{text}"),
        }
    }

    /// A line on stdout, without tearing the bar.
    pub fn println(&self, text: &str) {
        match &self.bar {
            Some(bar) => bar.suspend(|| println!("{text}")),
            None => println!("{text}"),
        }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// A frame's progress for a render that takes longer than a second: a bar
/// with the bands and light windows done, the time elapsed and an
/// estimate of what is left on a terminal, a line at most once a second
/// otherwise. A short frame shows nothing.
pub fn frame_hook() -> vkshade::ProgressHook {
    const STEPS: u64 = 1000;
    let started = Instant::now();
    let state: Mutex<(Option<Progress>, Option<Instant>)> = Mutex::new((None, None));
    Arc::new(move |p: &vkshade::RenderProgress| {
        let elapsed = started.elapsed();
        let Ok(mut state) = state.lock() else {
            return;
        };
        let (shown, last_line) = &mut *state;
        if elapsed < Duration::from_secs(1) && shown.is_none() {
            return;
        }
        let display = shown.get_or_insert_with(|| {
            Progress::new(STEPS, "{bar:40} {msg}  {elapsed} elapsed  ETA {eta}", |s| s)
        });
        let windows = if p.windows > 1 {
            format!(", light window {} of {}", p.window, p.windows)
        } else {
            String::new()
        };
        let what = if p.bands == 0 {
            format!(
                "first pass over the G-buffer, {:.0}% read",
                p.first_pass.unwrap_or(0.0) * 100.0
            )
        } else {
            format!("band {} of {}{windows} shaded", p.band, p.bands)
        };
        if display.is_bar() {
            display.set((p.fraction() * STEPS as f64).round() as u64, what);
            if p.is_done() {
                display.finish();
            }
        } else if p.is_done() || last_line.is_none_or(|t| t.elapsed() >= Duration::from_secs(1)) {
            let fraction = p.fraction().max(1e-6);
            let left = elapsed.as_secs_f64() * (1.0 - fraction) / fraction;
            eprintln!(
                "vkshade: {what}, {:.1} s elapsed, about {left:.1} s left",
                elapsed.as_secs_f64()
            );
            *last_line = Some(Instant::now());
        }
    })
}
