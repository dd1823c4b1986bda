//! `bench`'s progress on stderr.

/// The bench's progress on stderr: on a terminal, a bar under the table
/// with the cases done of all, the case running and its run; otherwise a
/// line as each case starts.
pub(super) struct BenchProgress {
    pub(super) bar: Option<indicatif::ProgressBar>,
    pub(super) done: usize,
    pub(super) total: usize,
    pub(super) case: String,
}

impl BenchProgress {
    pub(super) fn new(total: usize) -> BenchProgress {
        use std::io::IsTerminal;
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = indicatif::ProgressBar::new(total as u64);
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "{bar:20} {pos}/{len} cases  {elapsed}  {wide_msg}",
            ) {
                bar.set_style(style);
            }
            bar.enable_steady_tick(std::time::Duration::from_millis(250));
            bar
        });
        BenchProgress {
            bar,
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
        match &self.bar {
            Some(bar) => {
                bar.set_position(self.done as u64);
                bar.set_message(case.to_string());
            }
            None => eprintln!("vkshade: case {} of {}: {case}", self.done + 1, self.total),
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
        if let Some(bar) = &self.bar {
            bar.set_message(format!("{}: {what}", self.case));
        }
    }

    /// Prints to stdout without tearing the bar.
    pub(super) fn println(&self, text: &str) {
        match &self.bar {
            Some(bar) => bar.suspend(|| println!("{text}")),
            None => println!("{text}"),
        }
    }

    pub(super) fn finish(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
    }
}
