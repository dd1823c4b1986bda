//! A bound on the pixels a pipelined batch holds at once.
//!
//! The stages of `vkshade batch` are joined by bounded channels, which
//! bound the frames in flight (four) but not their size: four
//! 16384 × 16384 frames would need tens of GiB. So the loader also waits,
//! before reading the next frame, until the frames already loaded and not
//! yet written hold fewer pixels than a budget. Small frames never wait;
//! frames beyond the budget go one at a time.

use std::sync::{Condvar, Mutex};

/// Pixels held by frames between loading and writing.
pub struct InFlight {
    budget: u64,
    /// Pixels held, and whether the batch is over (nothing waits then).
    held: Mutex<(u64, bool)>,
    changed: Condvar,
}

impl InFlight {
    pub fn new(budget_pixels: u64) -> InFlight {
        InFlight {
            budget: budget_pixels,
            held: Mutex::new((0, false)),
            changed: Condvar::new(),
        }
    }

    /// Waits until the frames held are under the budget, or the batch is
    /// closed.
    pub fn admit(&self) {
        let mut held = self.held.lock().unwrap_or_else(|p| p.into_inner());
        while held.0 >= self.budget && !held.1 {
            held = self.changed.wait(held).unwrap_or_else(|p| p.into_inner());
        }
    }

    /// A frame of `pixels` was loaded.
    pub fn hold(&self, pixels: u64) {
        self.held.lock().unwrap_or_else(|p| p.into_inner()).0 += pixels;
    }

    /// A frame of `pixels` was written (or failed).
    pub fn release(&self, pixels: u64) {
        let mut held = self.held.lock().unwrap_or_else(|p| p.into_inner());
        held.0 = held.0.saturating_sub(pixels);
        self.changed.notify_all();
    }

    /// The later stages have stopped: let a waiting loader go on (and find
    /// its channel closed) rather than wait for releases that never come.
    pub fn close(&self) {
        self.held.lock().unwrap_or_else(|p| p.into_inner()).1 = true;
        self.changed.notify_all();
    }

    /// Pixels held now.
    #[cfg(test)]
    pub fn held(&self) -> u64 {
        self.held.lock().unwrap_or_else(|p| p.into_inner()).0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};

    #[test]
    fn a_frame_over_the_budget_waits_for_the_last_to_be_written() {
        let f = Arc::new(InFlight::new(100));
        f.admit(); // nothing held
        f.hold(60);
        f.admit(); // 60 < 100
        f.hold(60);
        let admitted = Arc::new(AtomicBool::new(false));
        let waiter = {
            let (f, admitted) = (f.clone(), admitted.clone());
            std::thread::spawn(move || {
                f.admit();
                admitted.store(true, Ordering::SeqCst);
            })
        };
        std::thread::sleep(std::time::Duration::from_millis(50));
        assert!(!admitted.load(Ordering::SeqCst), "admitted over the budget");
        f.release(60);
        waiter.join().unwrap();
        assert!(admitted.load(Ordering::SeqCst));
        assert_eq!(f.held(), 60);

        // Closed, nothing waits.
        f.hold(100);
        f.close();
        f.admit();
    }
}
