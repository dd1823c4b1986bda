//! `vkshade selftest`: the fixed suite and random cases on one device or
//! every device, as text, JSON or JUnit XML (docs/selftest.md).

use std::io::Write as _;
use std::path::PathBuf;
use std::time::{Instant, SystemTime};

use anyhow::{Context as _, Result};
use clap::Args;
use serde::Serialize;
use vkshade::selftest::{Case, Outcome, fixed_suite, random_suite};
use vkshade::{Context, ContextOptions, DeviceInfo, GpuShader};

use crate::{DeviceArgs, EXIT_DIFFERENT, EXIT_OK, Exit};

#[derive(Args, Debug)]
pub struct SelftestArgs {
    /// Also run this many random cases (scenes and G-buffers drawn from
    /// --seed).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub random: u64,
    /// The first random case's seed; case k uses SEED + k, so
    /// `--random 1 --seed S` regenerates the case printed with seed S.
    #[arg(long, value_name = "SEED", default_value_t = 1)]
    pub seed: u64,
    /// Only the random cases, not the fixed suite.
    #[arg(long, requires = "random")]
    pub random_only: bool,
    /// Only the cases whose name contains this.
    #[arg(long, value_name = "NAME")]
    pub case: Option<String>,
    /// The device: an index from `vkshade devices`, part of its name, or
    /// `all` for every usable device in turn; also VKSHADE_DEVICE.
    #[arg(long, value_name = "SEL")]
    pub device: Option<String>,
    /// Enable VK_LAYER_KHRONOS_validation; any message fails the case
    /// (also VKSHADE_VALIDATION=1).
    #[arg(long)]
    pub validation: bool,
    /// Print the results as JSON on stdout instead of text.
    #[arg(long)]
    pub json: bool,
    /// Also write the results as JUnit XML: a testsuite per device, a
    /// testcase per case.
    #[arg(long, value_name = "OUT.xml")]
    pub junit: Option<PathBuf>,
    /// Write each failing case here as a scene, its G-buffer and the
    /// oracle's image, which `vkshade render` reproduces.
    #[arg(long, value_name = "DIR")]
    pub keep_failures: Option<PathBuf>,
    /// Test-only: move one sample of this case's device image just past
    /// the tolerance, to prove that a wrong pixel fails the case.
    #[arg(long, hide = true, value_name = "NAME")]
    pub perturb: Option<String>,
    /// Development: keep every case as --keep-failures keeps a failure,
    /// passed or not, so that two builds can render the same cases
    /// (scripts/same-renders.sh).
    #[arg(
        long,
        hide = true,
        value_name = "DIR",
        conflicts_with = "keep_failures"
    )]
    pub keep_all: Option<PathBuf>,
}

/// One device's results.
#[derive(Serialize)]
struct DeviceRun {
    device: DeviceInfo,
    passed: usize,
    failed: usize,
    seconds: f64,
    /// The largest error relative to the tolerance in any case, and where.
    worst_ratio: f64,
    worst_case: Option<String>,
    cases: Vec<Outcome>,
    /// Where each kept failure went, and the command that reproduces it.
    kept: Vec<String>,
    #[serde(skip)]
    timestamp: SystemTime,
}

pub fn run(args: SelftestArgs) -> Result<Exit> {
    let cases = cases(&args);
    if cases.is_empty() {
        return Err(crate::Usage(format!(
            "no case matches --case {:?}",
            args.case.as_deref().unwrap_or("")
        ))
        .into());
    }
    let device_args = DeviceArgs {
        device: args.device.clone(),
        validation: args.validation,
    };
    let mut options = device_args.options();
    let all = options.device.as_deref() == Some("all");
    let selectors: Vec<Option<String>> = if all {
        let devices: Vec<DeviceInfo> = vkshade::list_devices()?
            .into_iter()
            .filter(|d| d.usable)
            .collect();
        // Chooses none and says why (no Vulkan: exit 4).
        vkshade::choose_device(&devices, None)?;
        devices.iter().map(|d| Some(d.index.to_string())).collect()
    } else {
        vec![options.device.clone()]
    };

    let mut runs = Vec::new();
    for selector in selectors {
        options.device = selector;
        let keep = args
            .keep_failures
            .as_ref()
            .or(args.keep_all.as_ref())
            .map(|dir| {
                if all {
                    dir.join(format!(
                        "device-{}",
                        options.device.as_deref().unwrap_or("")
                    ))
                } else {
                    dir.clone()
                }
            });
        runs.push(run_device(&args, &options, &cases, keep)?);
    }

    if let Some(path) = &args.junit {
        let xml = junit(&runs);
        vkshade::write_atomic(path, |w| {
            w.write_all(xml.as_bytes())
                .map_err(|e| vkshade::Error::io(path, e))
        })
        .with_context(|| format!("writing {}", path.display()))?;
    }
    if args.json {
        let doc = serde_json::json!({
            "passed": runs.iter().all(|r| r.failed == 0),
            "devices": runs,
        });
        println!("{}", serde_json::to_string_pretty(&doc)?);
    }
    Ok(Exit(if runs.iter().all(|r| r.failed == 0) {
        EXIT_OK
    } else {
        EXIT_DIFFERENT
    }))
}

fn cases(args: &SelftestArgs) -> Vec<Case> {
    let fixed = (!args.random_only).then(fixed_suite).unwrap_or_default();
    fixed
        .into_iter()
        .chain(random_suite(args.random, args.seed))
        .filter(|c| {
            args.case
                .as_ref()
                .is_none_or(|n| c.name.contains(n.as_str()))
        })
        .collect()
}

fn run_device(
    args: &SelftestArgs,
    options: &ContextOptions,
    cases: &[Case],
    keep: Option<PathBuf>,
) -> Result<DeviceRun> {
    let timestamp = SystemTime::now();
    let started = Instant::now();
    let ctx = Context::new(options)?;
    let mut shader = GpuShader::new(&ctx)?;
    let info = ctx.device_info().clone();
    let text = !args.json;
    if text {
        println!(
            "vkshade selftest on {} ({}, Vulkan {}): {} cases",
            info.name,
            info.driver,
            info.api_version,
            cases.len()
        );
    }
    let mut run = DeviceRun {
        device: info,
        passed: 0,
        failed: 0,
        seconds: 0.0,
        worst_ratio: 0.0,
        worst_case: None,
        cases: Vec::new(),
        kept: Vec::new(),
        timestamp,
    };
    for case in cases {
        crate::signals::token().check()?;
        let perturb = args.perturb.as_deref() == Some(case.name.as_str());
        let mut outcome = case.run(&mut shader, perturb);
        let oracle = outcome.oracle.take();
        if outcome.worst_ratio > run.worst_ratio || run.worst_case.is_none() {
            run.worst_ratio = outcome.worst_ratio;
            run.worst_case = Some(case.name.clone());
        }
        if outcome.passed {
            run.passed += 1;
        } else {
            run.failed += 1;
        }
        if text {
            print_line(case, &outcome);
        }
        if (!outcome.passed || args.keep_all.is_some())
            && let Some(dir) = &keep
        {
            let command = case
                .keep(dir, oracle.as_ref())
                .with_context(|| format!("keeping case {} in {}", case.name, dir.display()))?;
            if text {
                println!("      reproduce: {command}");
            }
            run.kept.push(command);
        }
        run.cases.push(outcome);
    }
    run.seconds = started.elapsed().as_secs_f64();
    if text {
        println!(
            "{}: {} passed, {} failed, {:.1} s; largest error {} of the tolerance ({})",
            run.device.name,
            run.passed,
            run.failed,
            run.seconds,
            ratio(run.worst_ratio),
            run.worst_case.as_deref().unwrap_or("-")
        );
    }
    Ok(run)
}

fn ratio(r: f64) -> String {
    if r == 0.0 {
        "0".into()
    } else if r.is_finite() {
        format!("{r:.3}")
    } else {
        "∞".into()
    }
}

fn print_line(case: &Case, o: &Outcome) {
    let seed = o.seed.map(|s| format!(" (seed {s})")).unwrap_or_default();
    println!(
        "{} {:<24} {:>7} of the tolerance  {:>5}x{:<3} {:>6} lights {:>8.1} ms  {}{seed}",
        if o.passed { "  ok" } else { "FAIL" },
        case.name,
        ratio(o.worst_ratio),
        o.width,
        o.height,
        o.lights,
        o.seconds * 1e3,
        case.about,
    );
    if !o.passed {
        println!("      {}", o.message);
    }
}

/// JUnit XML as GitLab, Jenkins and GitHub's test reporters read it.
fn junit(runs: &[DeviceRun]) -> String {
    use quick_xml::escape::escape;
    let mut x = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let tests: usize = runs.iter().map(|r| r.cases.len()).sum();
    let failures: usize = runs.iter().map(|r| r.failed).sum();
    let seconds: f64 = runs.iter().map(|r| r.seconds).sum();
    x += &format!(
        "<testsuites name=\"vkshade selftest\" tests=\"{tests}\" failures=\"{failures}\" \
         time=\"{seconds:.3}\">\n"
    );
    for run in runs {
        let errors = run.cases.iter().filter(|c| c.error.is_some()).count();
        let suite = format!("{} ({})", run.device.name, run.device.driver);
        x += &format!(
            "  <testsuite name=\"{}\" tests=\"{}\" failures=\"{}\" errors=\"{errors}\" \
             skipped=\"0\" time=\"{:.3}\" timestamp=\"{}\">\n",
            escape(&suite),
            run.cases.len(),
            run.failed - errors,
            run.seconds,
            iso8601(run.timestamp)
        );
        x += "    <properties>\n";
        for (name, value) in [
            ("device", run.device.name.as_str()),
            ("driver", run.device.driver.as_str()),
            ("vulkan", run.device.api_version.as_str()),
            ("device_type", run.device.device_type.name()),
            ("vkshade", vkshade::BUILD.version),
        ] {
            x += &format!(
                "      <property name=\"{name}\" value=\"{}\"/>\n",
                escape(value)
            );
        }
        x += "    </properties>\n";
        let class = format!("vkshade.selftest.{}", slug(&run.device.name));
        for c in &run.cases {
            x += &format!(
                "    <testcase classname=\"{}\" name=\"{}\" time=\"{:.3}\"",
                escape(&class),
                escape(&c.name),
                c.seconds
            );
            let detail = format!(
                "{}\n{}x{}, {} lights{}; largest error {} of the tolerance",
                c.about,
                c.width,
                c.height,
                c.lights,
                c.seed.map(|s| format!(", seed {s}")).unwrap_or_default(),
                ratio(c.worst_ratio)
            );
            if c.passed {
                x += &format!(
                    ">\n      <system-out>{}</system-out>\n    </testcase>\n",
                    escape(&detail)
                );
            } else {
                let tag = if c.error.is_some() {
                    "error"
                } else {
                    "failure"
                };
                x += &format!(
                    ">\n      <{tag} message=\"{}\" type=\"{}\">{}</{tag}>\n    </testcase>\n",
                    escape(&c.message),
                    if c.error.is_some() {
                        "render"
                    } else {
                        "mismatch"
                    },
                    escape(&detail)
                );
            }
        }
        x += "  </testsuite>\n";
    }
    x += "</testsuites>\n";
    x
}

/// `llvmpipe (LLVM 15.0.6, 256 bits)` → `llvmpipe_llvm_15_0_6_256_bits`.
fn slug(name: &str) -> String {
    let mut out = String::new();
    for c in name.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c.to_ascii_lowercase());
        } else if !out.ends_with('_') {
            out.push('_');
        }
    }
    out.trim_matches('_').to_string()
}

/// `2026-12-17T05:13:20` (UTC, no zone suffix), as JUnit's `timestamp`
/// wants it.
fn iso8601(t: SystemTime) -> String {
    let text = humantime::format_rfc3339_seconds(t).to_string();
    text.trim_end_matches('Z').to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestamps_are_iso_8601_without_a_zone() {
        let t = SystemTime::UNIX_EPOCH + std::time::Duration::from_secs(1_797_398_000);
        assert_eq!(iso8601(t), "2026-12-16T05:13:20");
    }

    #[test]
    fn device_names_become_class_names() {
        assert_eq!(
            slug("llvmpipe (LLVM 15.0.6, 256 bits)"),
            "llvmpipe_llvm_15_0_6_256_bits"
        );
    }
}
