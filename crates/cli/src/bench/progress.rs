//! `bench`'s progress: the shared display (`cli/progress.rs`) with the
//! cases done of all, the case running and its run; without a terminal,
//! a line as each case starts.

use crate::progress::Progress;

pub(super) struct BenchProgress {
    display: Progress,
    done: usize,
    total: usize,
    case: String,
}

impl BenchProgress {
    pub(super) fn new(total: usize) -> BenchProgress {
        BenchProgress {
            display: Progress::new(
                total as u64,
                "{bar:20} {pos}/{len} cases  {elapsed}  {wide_msg}",
                |s| s,
            ),
            done: 0,
            total,
            case: String::new(),
        }
    }

    /// A case begins (the one before it, if any, is done).
    pub(super) fn start(&mut self, case: &str) {
        if !self.case.is_empty() {
            self.done += 1;
        }
        self.case = case.to_string();
        if self.display.is_bar() {
            self.display.set(self.done as u64, case.to_string());
        } else {
            eprintln!("vkshade: case {} of {}: {case}", self.done + 1, self.total);
        }
    }

    /// Run `run` of a case begins (the first `warmup` are not timed).
    pub(super) fn run(&self, run: usize, warmup: usize, runs: usize) {
        if run < warmup {
            self.message(&format!("warm-up {} of {warmup}", run + 1));
        } else {
            self.message(&format!("run {} of {runs}", run - warmup + 1));
        }
    }

    pub(super) fn message(&self, what: &str) {
        self.display.message(format!("{}: {what}", self.case));
    }

    /// Prints to stdout without tearing the bar.
    pub(super) fn println(&self, text: &str) {
        self.display.println(text);
    }

    pub(super) fn finish(&mut self) {
        self.display.finish();
    }
}
