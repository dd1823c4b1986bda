//! The process's resident memory, from `/proc/self/status` (Linux; zero
//! elsewhere), for the memory figures `vkshade batch --json` reports.

/// Resident set sizes in bytes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Resident {
    /// Now (`VmRSS`).
    pub rss_bytes: u64,
    /// The most so far (`VmHWM`).
    pub peak_rss_bytes: u64,
}

/// The resident memory now and at its peak.
pub fn resident() -> Resident {
    let text = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let field = |name: &str| -> u64 {
        text.lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|rest| {
                rest.trim()
                    .trim_end_matches("kB")
                    .trim()
                    .parse::<u64>()
                    .ok()
            })
            .map_or(0, |kib| kib * 1024)
    };
    Resident {
        rss_bytes: field("VmRSS:"),
        peak_rss_bytes: field("VmHWM:"),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    #[cfg(target_os = "linux")]
    fn resident_memory_grows_with_a_touched_allocation() {
        let before = super::resident();
        assert!(before.rss_bytes > 0 && before.peak_rss_bytes >= before.rss_bytes);
        let block = std::hint::black_box(vec![1u8; 64 << 20]);
        let during = super::resident();
        assert!(
            during.rss_bytes >= before.rss_bytes + (48 << 20),
            "{during:?}"
        );
        drop(block);
        // The kernel batches per-thread RSS counts, so allow a few MiB.
        let after = super::resident();
        assert!(
            after.peak_rss_bytes + (4 << 20) >= during.rss_bytes,
            "{after:?}"
        );
    }
}
