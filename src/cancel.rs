//! Stopping cleanly on SIGINT and SIGTERM.
//!
//! Three pieces, each usable alone by any command (render today, batch
//! next):
//!
//! * a process-wide cancellation flag, set by a signal (or by
//!   [`request`]) and polled by long work at safe points: between bands,
//!   between frames, while waiting on a fence ([`check`]). The work then
//!   returns [`Error::Cancelled`] and unwinds normally, so every
//!   destructor runs: temporary files are deleted, written outputs are
//!   removed, the device is idled before it is destroyed;
//! * a registry of the temporary files that are being written
//!   ([`TempGuard`], used by `output::write_atomic`);
//! * a watchdog thread ([`install_handlers`]): if the process has not
//!   exited [`GRACE`] after the first signal (a dispatch that will not
//!   end, the CPU oracle in the middle of a frame), or at a second signal,
//!   it deletes every registered temporary file itself and ends the
//!   process at once with exit code 128 + the signal number.
//!
//! SIGKILL cannot be caught; what it leaves is at most a temporary file
//! (`.NAME.XXXXXX.tmp`), never a file under the final name, because a
//! final name only ever appears by an atomic rename of a complete file.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicI32, Ordering};
use std::time::Duration;

use crate::error::{Error, Result};

/// How long cleanly unwinding work may take after a signal before the
/// watchdog cleans up and exits on its own.
pub const GRACE: Duration = Duration::from_millis(700);

/// The signal that asked to stop, 0 while none has.
static REQUESTED: AtomicI32 = AtomicI32::new(0);

/// Temporary files being written, deleted by the watchdog if it has to
/// end the process.
static TEMPORARIES: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Asks every cancellable loop to stop; `signal` is what `Error::Cancelled`
/// reports (SIGINT is 2, SIGTERM 15).
pub fn request(signal: i32) {
    let _ = REQUESTED.compare_exchange(0, signal.max(1), Ordering::SeqCst, Ordering::SeqCst);
}

/// The signal that asked to stop, if any.
pub fn requested() -> Option<i32> {
    match REQUESTED.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// `Err(Error::Cancelled)` once a stop has been asked for.
pub fn check() -> Result<()> {
    match requested() {
        None => Ok(()),
        Some(signal) => Err(Error::Cancelled(signal)),
    }
}

/// The name of a signal vkshade stops on.
pub fn signal_name(signal: i32) -> String {
    match signal {
        signal_hook::consts::SIGINT => "SIGINT".into(),
        signal_hook::consts::SIGTERM => "SIGTERM".into(),
        other => format!("signal {other}"),
    }
}

/// Registers a temporary file for deletion by the watchdog while the
/// guard lives; dropping it unregisters the path (it does not delete it).
pub struct TempGuard(PathBuf);

impl TempGuard {
    pub fn new(path: &Path) -> TempGuard {
        lock().push(path.to_path_buf());
        TempGuard(path.to_path_buf())
    }
}

impl Drop for TempGuard {
    fn drop(&mut self) {
        let mut list = lock();
        if let Some(i) = list.iter().rposition(|p| *p == self.0) {
            list.swap_remove(i);
        }
    }
}

fn lock() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    TEMPORARIES.lock().unwrap_or_else(|p| p.into_inner())
}

/// Deletes every registered temporary file.
fn remove_temporaries() {
    for p in lock().iter() {
        let _ = std::fs::remove_file(p);
    }
}

/// Turns SIGINT and SIGTERM into a cancellation request and starts the
/// watchdog. Call once, early, from a program's `main`.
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
            request(first);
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
            let message = format!(
                "vkshade: stopped by {}; temporary files removed, no output written\n",
                signal_name(first)
            );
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
/// ([`crate::gpu::device_abandoned`]), where the driver's global teardown
/// must not run under it. Flush what must be seen first.
pub fn exit_now(status: u8) -> ! {
    // SAFETY: see `libc_exit` below; the caller has flushed its output.
    unsafe { libc_exit(i32::from(status)) }
}

unsafe extern "C" {
    #[link_name = "_exit"]
    fn libc_exit(status: i32) -> !;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_guard_registers_its_file_until_dropped() {
        let p = PathBuf::from("/nonexistent/.x.tmp");
        let g = TempGuard::new(&p);
        assert!(lock().contains(&p));
        drop(g);
        assert!(!lock().contains(&p));
    }
}
