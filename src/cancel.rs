//! Stopping long work cleanly: a [`CancelToken`] given to a render (in
//! [`RenderOptions::cancel`](crate::RenderOptions::cancel)) and polled at
//! safe points: between bands, between light windows, while a fence is
//! waited for, between the rows of a first pass. The work then returns
//! [`Error::Cancelled`](crate::Error::Cancelled) and unwinds normally, so
//! every destructor runs: temporary files are deleted, the device is
//! idled before anything it reads is destroyed or rewritten.
//!
//! A token belongs to whoever made it: cancelling one stops only the
//! work it was given to, so two renders in one process (two threads, two
//! contexts) stop independently. Cancelling is one atomic store, so a
//! signal handler may do it.

use std::sync::Arc;
use std::sync::atomic::{AtomicI32, Ordering};

use crate::error::{Error, Result};

/// What a token holds before anyone has cancelled it.
const LIVE: i32 = 0;
/// Cancelled without a signal.
const CANCELLED: i32 = -1;

/// Asks the work it was given to stop. Clones share one state: cancel any
/// of them and every holder sees it. A new token is not cancelled, and
/// stays cancelled once it is (make a new one for the next render).
#[derive(Clone, Debug, Default)]
pub struct CancelToken(Arc<AtomicI32>);

impl CancelToken {
    /// A token nobody has cancelled yet.
    pub fn new() -> CancelToken {
        CancelToken::default()
    }

    /// Asks the work to stop: it ends with `Error::Cancelled { signal:
    /// None }` at its next safe point.
    pub fn cancel(&self) {
        let _ = self
            .0
            .compare_exchange(LIVE, CANCELLED, Ordering::SeqCst, Ordering::SeqCst);
    }

    /// Asks the work to stop because of `signal` (SIGINT is 2, SIGTERM
    /// 15), which the error then names. Async-signal-safe.
    pub fn cancel_by_signal(&self, signal: i32) {
        let _ = self
            .0
            .compare_exchange(LIVE, signal.max(1), Ordering::SeqCst, Ordering::SeqCst);
    }

    /// Whether the work was asked to stop.
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::SeqCst) != LIVE
    }

    /// The signal that cancelled it, if a signal did.
    pub fn signal(&self) -> Option<i32> {
        Some(self.0.load(Ordering::SeqCst)).filter(|&s| s > 0)
    }

    /// `Err(Error::Cancelled)` once the work was asked to stop.
    pub fn check(&self) -> Result<()> {
        match self.0.load(Ordering::SeqCst) {
            LIVE => Ok(()),
            s => Err(Error::Cancelled {
                signal: (s > 0).then_some(s),
            }),
        }
    }
}

/// [`CancelToken::check`] of an optional token: no token, never cancelled.
pub(crate) fn check(token: Option<&CancelToken>) -> Result<()> {
    token.map_or(Ok(()), CancelToken::check)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_token_is_cancelled_once_and_says_how() {
        let token = CancelToken::new();
        assert!(token.check().is_ok() && !token.is_cancelled());
        let clone = token.clone();
        clone.cancel_by_signal(15);
        token.cancel(); // the first reason stays
        assert!(token.is_cancelled());
        assert_eq!(token.signal(), Some(15));
        assert!(matches!(
            token.check(),
            Err(Error::Cancelled { signal: Some(15) })
        ));
        let other = CancelToken::new();
        other.cancel();
        assert!(matches!(
            other.check(),
            Err(Error::Cancelled { signal: None })
        ));
        assert!(CancelToken::new().check().is_ok(), "tokens are independent");
    }
}
