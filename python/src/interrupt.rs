//! Long work with the GIL released, stoppable by Ctrl-C.
//!
//! Python runs signal handlers only on its main thread, and only when that
//! thread calls back into the interpreter: a render that held the calling
//! thread in Rust for its whole length could be neither interrupted nor
//! shared with other Python threads. So the work runs on a helper thread
//! with a [`CancelToken`], and the calling thread waits for it with the
//! GIL released, waking every [`POLL`] to run the pending signal handlers
//! (`PyErr_CheckSignals`). When one raises (`KeyboardInterrupt` from
//! SIGINT, or whatever a handler of the caller's raises) the token is
//! cancelled; the library stops at its next safe point (between bands and
//! light windows, within 50 ms of a fence wait), and the handler's
//! exception is raised once the helper has returned. From a thread other
//! than the main one the check does nothing, as Python's own blocking
//! calls do.

use std::sync::{Condvar, Mutex};
use std::time::Duration;

use pyo3::prelude::*;
use vkshade::CancelToken;

/// How often the waiting thread runs Python's signal handlers.
const POLL: Duration = Duration::from_millis(50);

/// SIGINT's number, which the cancellation records.
const SIGINT: i32 = 2;

/// Sets `done` when dropped: when the work returns, or panics.
struct Finished<'a>(&'a (Mutex<bool>, Condvar));

impl Drop for Finished<'_> {
    fn drop(&mut self) {
        let (done, wake) = self.0;
        *done.lock().unwrap_or_else(|p| p.into_inner()) = true;
        wake.notify_all();
    }
}

/// Runs `work` with a token that a Python exception from a signal
/// handler cancels; the GIL is released meanwhile. `Err` is that
/// exception (the work's own result is dropped); `Ok` is the work's.
pub fn run<T, F>(py: Python<'_>, work: F) -> PyResult<vkshade::Result<T>>
where
    T: Send,
    F: FnOnce(&CancelToken) -> vkshade::Result<T> + Send,
{
    let token = CancelToken::new();
    let state = (Mutex::new(false), Condvar::new());
    std::thread::scope(|scope| {
        let worker_token = token.clone();
        let state = &state;
        let worker = std::thread::Builder::new()
            .name("vkshade".into())
            .spawn_scoped(scope, move || {
                let _finished = Finished(state);
                work(&worker_token)
            })
            .map_err(|e| {
                pyo3::exceptions::PyRuntimeError::new_err(format!("could not start a thread: {e}"))
            })?;
        let mut raised = None;
        loop {
            let finished = py.detach(|| {
                let (done, wake) = state;
                let done = done.lock().unwrap_or_else(|p| p.into_inner());
                let (done, _) = wake
                    .wait_timeout_while(done, POLL, |done| !*done)
                    .unwrap_or_else(|p| p.into_inner());
                *done
            });
            if finished {
                break;
            }
            if raised.is_none()
                && let Err(e) = py.check_signals()
            {
                token.cancel_by_signal(SIGINT);
                raised = Some(e);
            }
        }
        let result = py.detach(|| worker.join());
        match (raised, result) {
            (Some(e), _) => Err(e),
            (None, Ok(result)) => Ok(result),
            (None, Err(panic)) => std::panic::resume_unwind(panic),
        }
    })
}
