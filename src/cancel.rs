//! Stopping long work cleanly.
//!
//! Two pieces:
//!
//! * a process-wide cancellation flag, set by [`request`] (the command
//!   line's SIGINT and SIGTERM handler calls it) and polled by long work
//!   at safe points: between bands, between frames, while waiting on a
//!   fence ([`check`]). The work then returns [`Error::Cancelled`] and
//!   unwinds normally, so every destructor runs: temporary files are
//!   deleted, written outputs are removed, the device is idled before it
//!   is destroyed;
//! * a registry of the temporary files that are being written
//!   ([`TempGuard`], used by `output::write_atomic`), which a handler that
//!   cannot wait for the unwinding deletes ([`remove_temporaries`]).
//!
//! The command line's watchdog, which ends the process when unwinding
//! takes too long, is in `src/cli/signals.rs`.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicI32, Ordering};

use crate::error::{Error, Result};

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

/// Deletes every registered temporary file: for a signal handler that
/// ends the process without unwinding.
pub fn remove_temporaries() {
    for p in lock().iter() {
        let _ = std::fs::remove_file(p);
    }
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
