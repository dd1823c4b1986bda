//! SIGINT and SIGTERM: the command's cancellation token, and a watchdog.
//!
//! The first signal cancels the command's [`token`], which every render
//! and loop of the command was given; the work unwinds, removing what it
//! wrote.
//! If the process has not exited [`GRACE`] after that signal (a dispatch
//! that will not end, the CPU oracle in the middle of a frame), or at a
//! second signal, the watchdog deletes every registered temporary file
//! itself and ends the process at once with exit code 128 + the signal
//! number.
//!
//! SIGKILL cannot be caught; what it leaves is at most a temporary file
//! (`.NAME.XXXXXX.tmp`), never a file under the final name, because a
//! final name only ever appears by an atomic rename of a complete file.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use vkshade::signal_name;
use vkshade::{CancelToken, Error, Result, remove_temporaries};

/// The command's cancellation, cancelled by the first SIGINT or SIGTERM.
static TOKEN: OnceLock<CancelToken> = OnceLock::new();

/// The token every render and loop of this command is given.
pub fn token() -> CancelToken {
    TOKEN.get_or_init(CancelToken::new).clone()
}

/// How long cleanly unwinding work may take after a signal before the
/// watchdog cleans up and exits on its own.
pub const GRACE: Duration = Duration::from_millis(700);

/// A batch's frames written so far and the frames it set out to render,
/// for the message a stop prints (a total of 0: not a batch).
static BATCH_WRITTEN: AtomicUsize = AtomicUsize::new(0);
static BATCH_TOTAL: AtomicUsize = AtomicUsize::new(0);

/// A batch is about to render `total` frames.
pub fn batch_started(total: usize) {
    BATCH_TOTAL.store(total, Ordering::SeqCst);
}

/// A batch has written a frame and printed its line.
pub fn batch_wrote_frame() {
    BATCH_WRITTEN.fetch_add(1, Ordering::SeqCst);
}

/// What a stop by `signal` left: for a batch, the frames written (kept)
/// and those that were not; for anything else, that nothing was.
pub fn stop_message(signal: i32) -> String {
    let total = BATCH_TOTAL.load(Ordering::SeqCst);
    let written = BATCH_WRITTEN.load(Ordering::SeqCst);
    if total == 0 {
        return format!(
            "stopped by {}; temporary files removed: the outputs in progress were not written",
            signal_name(signal)
        );
    }
    format!(
        "stopped by {}: {written} of this run's {total} frames were written (each listed \
         above), {} were not (the one in progress among them; its temporary file was \
         removed); run again with --skip-existing to render only those",
        signal_name(signal),
        total.saturating_sub(written)
    )
}

/// Turns SIGINT and SIGTERM into a cancellation request and starts the
/// watchdog. Call once, early, from `main`.
pub fn install_handlers() -> Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])
        .map_err(|e| Error::Internal(format!("could not install signal handlers: {e}")))?;
    std::thread::Builder::new()
        .name("vkshade-signals".into())
        .spawn(move || {
            let Some(first) = signals.forever().next() else {
                return;
            };
            token().cancel_by_signal(first);
            // A second signal, or the grace period running out, ends the
            // process here; a clean exit of the main thread ends it first.
            let deadline = std::time::Instant::now() + GRACE;
            while std::time::Instant::now() < deadline {
                if signals.pending().next().is_some() {
                    break;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            remove_temporaries();
            // Straight to fd 2: the main thread may hold stderr's lock.
            let message = format!("vkshade: {}\n", stop_message(first));
            // SAFETY: fd 2 stays open for the life of the process, and the
            // `File` is never dropped, so it is never closed here.
            let mut stderr = std::mem::ManuallyDrop::new(unsafe {
                <std::fs::File as std::os::fd::FromRawFd>::from_raw_fd(2)
            });
            let _ = std::io::Write::write_all(&mut *stderr, message.as_bytes());
            // SAFETY: `_exit` ends the process without running atexit
            // handlers or destructors, which may be mid-use on the main
            // thread; every file that must go has been removed above.
            unsafe { libc_exit(128 + first) }
        })
        .map_err(|e| Error::Internal(format!("could not start the signal thread: {e}")))?;
    Ok(())
}

/// Ends the process at once with `status`, running no destructors and no
/// `atexit` handlers: for a process whose device was abandoned with a
/// submission still running on the driver's threads
/// (`vkshade::device_abandoned`), where the driver's global teardown
/// must not run under it. Flush what must be seen first.
pub fn exit_now(status: u8) -> ! {
    // SAFETY: see `libc_exit` below; the caller has flushed its output.
    unsafe { libc_exit(i32::from(status)) }
}

unsafe extern "C" {
    #[link_name = "_exit"]
    fn libc_exit(status: i32) -> !;
}
