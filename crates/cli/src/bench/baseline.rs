//! `bench --baseline OLD.json`: an earlier report's cases, matched to this
//! run's by their keys, and each case's time against its old one.

use std::path::Path;

use anyhow::{Context as _, Result};

use super::result::{CaseResult, case_key};
use super::scenes::BenchCase;

/// A baseline case's device time: median and spread, in ms.
#[derive(Debug, Clone, Copy)]
pub(super) struct Baseline {
    pub(super) device_ms: f64,
    pub(super) spread_ms: f64,
}

/// The cases of an earlier `--json` report, by [`case_key`].
pub(super) fn read_baseline(path: &Path) -> Result<std::collections::HashMap<String, Baseline>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let doc: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a vkshade bench --json report", path.display()))?;
    let cases = doc["cases"]
        .as_array()
        .with_context(|| format!("{}: no \"cases\" array", path.display()))?;
    let mut out = std::collections::HashMap::new();
    for (i, c) in cases.iter().enumerate() {
        let case: BenchCase = serde_json::from_value(c.clone())
            .with_context(|| format!("{}: cases[{i}]", path.display()))?;
        let number = |k: &str| c[k].as_f64();
        let (Some(device_ms), Some(culled), Some(px)) = (
            number("device_ms"),
            c["culled"].as_bool(),
            c["pixels_per_invocation"].as_u64(),
        ) else {
            anyhow::bail!(
                "{}: cases[{i}] lacks device_ms, culled or pixels_per_invocation",
                path.display()
            );
        };
        // Reports from before 0.2.0 have no spread: take none.
        let spread_ms = number("device_spread_ms").unwrap_or(0.0);
        out.insert(
            case_key(
                c["scene"].as_str(),
                &case,
                // Reports before 0.3 said only whether lists were used
                // (always the host's then).
                c["culling"]
                    .as_str()
                    .unwrap_or(if culled { "host" } else { "off" }),
                px as u32,
                // Reports before 0.3 called them `bands`.
                c.get("spectral_bands")
                    .or_else(|| c.get("bands"))
                    .and_then(|b| b.as_u64())
                    .unwrap_or(0) as u32,
            ),
            Baseline {
                device_ms,
                spread_ms,
            },
        );
    }
    Ok(out)
}

/// How the run compares with the baseline overall, and which of its cases
/// this run did not have.
pub(super) fn print_baseline_summary(
    old: &std::collections::HashMap<String, Baseline>,
    cases: &[CaseResult],
) {
    let (mut faster, mut slower, mut same) = (0, 0, 0);
    let mut ran = std::collections::HashSet::new();
    for r in cases {
        let key = r.key();
        if let Some(b) = old.get(&key) {
            if (r.device_ms - b.device_ms).abs() <= r.device_spread_ms + b.spread_ms {
                same += 1;
            } else if r.device_ms < b.device_ms {
                faster += 1;
            } else {
                slower += 1;
            }
        }
        ran.insert(key);
    }
    println!(
        "against the baseline: {faster} faster and {slower} slower beyond both spreads, {same} \
         within them, {} new",
        cases.len() - faster - slower - same
    );
    let mut missing: Vec<&String> = old.keys().filter(|k| !ran.contains(*k)).collect();
    missing.sort();
    for k in missing {
        println!("  not run here (in the baseline): {k}");
    }
}

/// `r`'s device time against the baseline's: the ratio, and whether the
/// change is larger than both runs' spreads together.
pub(super) fn against(r: &CaseResult, old: &Baseline) -> String {
    let ratio = r.device_ms / old.device_ms;
    let beyond = (r.device_ms - old.device_ms).abs() > r.device_spread_ms + old.spread_ms;
    format!(
        "vs baseline: {:.2} ms -> {:.2} ms, {ratio:.3}x the time{}",
        old.device_ms,
        r.device_ms,
        match (beyond, ratio < 1.0) {
            (true, true) => " (faster, beyond both spreads)",
            (true, false) => " (slower, beyond both spreads)",
            (false, _) => " (within the spreads)",
        }
    )
}
