//! `vkshade compare A.exr B.exr`: A is tested against the reference B.
//!
//! The comparison itself is the library's (`vkshade::compare_exr`); this
//! module adds the options, the outputs (`--diff`, `--diff-png`) and the
//! report's text, which `render --check` shares.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::heatmap;
use anyhow::Result;
use clap::Args;
use vkshade::{CompareReport, ExrImage, HeaderInfo, Incomparable, Tolerance};

use crate::{EXIT_DIFFERENT, EXIT_MISMATCH, EXIT_OK, Exit, Outputs};

/// The tolerance options of `compare` and `render --check`.
#[derive(Args, Debug, Clone, Default)]
pub struct ToleranceArgs {
    /// Relative tolerance (default 1e-4 + 2e-6 · n_max, n_max from the headers).
    #[arg(long, value_parser = crate::non_negative)]
    pub rtol: Option<f64>,
    /// Absolute tolerance (default 1e-5 · (1 + the reference's largest value)).
    #[arg(long, value_parser = crate::non_negative)]
    pub atol: Option<f64>,
    /// Percentage of covered pixels allowed to fail (default 0.01%, at least one pixel).
    #[arg(long, value_name = "PERCENT", value_parser = crate::non_negative)]
    pub fail_percent: Option<f64>,
}

impl ToleranceArgs {
    /// The tolerance (clap has checked every value is a number ≥ 0).
    pub fn tolerance(&self) -> Tolerance {
        Tolerance {
            rtol: self.rtol,
            atol: self.atol,
            fail_percent: self.fail_percent,
            max_exponent: 0.0,
        }
    }
}

#[derive(Args, Debug)]
pub struct CompareArgs {
    /// The image under test (e.g. the GPU's).
    pub a: PathBuf,
    /// The reference image (e.g. the oracle's); atol scales with its largest value.
    pub b: PathBuf,
    #[command(flatten)]
    pub tolerance: ToleranceArgs,
    /// Write the per-pixel absolute error of R, G, B to this EXR.
    #[arg(long, value_name = "OUT.exr")]
    pub diff: Option<PathBuf>,
    /// Write a heat map of each pixel's largest channel error (log scale,
    /// with a colour scale; white where a value is not finite) to this PNG.
    #[arg(long, value_name = "OUT.png")]
    pub diff_png: Option<PathBuf>,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// How a comparison came out, and the exit code it gives (docs/cli.md).
pub enum Verdict {
    Compared(Box<vkshade::Comparison>),
    /// Why the images could not be compared, in words.
    Incomparable(String),
}

impl Verdict {
    pub fn exit(&self) -> Exit {
        Exit(match self {
            Verdict::Compared(c) if c.report.matches => EXIT_OK,
            Verdict::Compared(_) => EXIT_DIFFERENT,
            Verdict::Incomparable(_) => EXIT_MISMATCH,
        })
    }

    pub fn report(&self) -> Option<&CompareReport> {
        match self {
            Verdict::Compared(c) => Some(&c.report),
            Verdict::Incomparable(_) => None,
        }
    }
}

/// Compares the test image `a` (read from `a_path`) with the reference `b`.
pub fn judge(a: &ExrImage, a_path: &Path, b: &ExrImage, b_path: &Path, tol: Tolerance) -> Verdict {
    match vkshade::compare_exr(a, b, tol) {
        Ok(c) => Verdict::Compared(Box::new(c)),
        Err(Incomparable::Sizes { test, reference }) => Verdict::Incomparable(format!(
            "sizes differ: {} is {}x{}, {} is {}x{}",
            a_path.display(),
            test.0,
            test.1,
            b_path.display(),
            reference.0,
            reference.1
        )),
        Err(Incomparable::Channels { test, reference }) => Verdict::Incomparable(format!(
            "both images need R, G and B channels: {} has {}; {} has {}",
            a_path.display(),
            test.join(", "),
            b_path.display(),
            reference.join(", ")
        )),
    }
}

pub fn run(args: CompareArgs) -> Result<Exit> {
    let tol = args.tolerance.tolerance();
    let a = ExrImage::read(&args.a, &crate::exr_limits())?;
    let b = ExrImage::read(&args.b, &crate::exr_limits())?;
    let verdict = judge(&a, &args.a, &b, &args.b, tol);
    let Verdict::Compared(c) = &verdict else {
        if let Verdict::Incomparable(why) = &verdict {
            eprintln!("vkshade: {why}");
        }
        return Ok(verdict.exit());
    };

    let mut outputs = Outputs::default();
    let (w, h) = (a.width, a.height);
    if let Some(path) = &args.diff {
        let info = HeaderInfo {
            device: "vkshade compare".into(),
            scene: format!("|{} - {}|", args.a.display(), args.b.display()),
            max_exponent: c.report.max_exponent,
        };
        let diff = vkshade::difference(&c.test, &c.reference, w, h);
        outputs.wrote(diff.write_exr(path, &info, &vkshade::ExrOutput::default())?);
    }
    if let Some(path) = &args.diff_png {
        let errors = vkshade::pixel_errors(&c.test, &c.reference);
        let empty = |i: usize| c.test[i][3] == 0.0 && c.reference[i][3] == 0.0;
        outputs.wrote(heatmap::error(w, h, &errors, empty).write_png(path)?);
    }
    outputs.keep();

    if args.json {
        println!("{}", serde_json::to_string_pretty(&c.report)?);
    } else {
        print_report(&c.report, &mut std::io::stdout().lock())?;
    }
    Ok(verdict.exit())
}

/// The report as `compare` prints it.
pub fn print_report(r: &CompareReport, out: &mut dyn Write) -> std::io::Result<()> {
    let (x, y, c) = r.max_error_at;
    let channel = match r.max_error_band_nm {
        Some(nm) => vkshade::spectral::channel_name(nm),
        None => c.to_string(),
    };
    writeln!(
        out,
        "size: {}x{}, covered pixels: {}",
        r.width, r.height, r.covered_pixels
    )?;
    if r.bands_compared > 0 {
        writeln!(out, "band channels compared: {}", r.bands_compared)?;
    }
    writeln!(
        out,
        "tolerance: |a - b| <= {:.3e} + {:.3e}·|b|",
        r.atol, r.rtol
    )?;
    writeln!(out, "mean abs error: {:.6e}", r.mean_abs_error)?;
    writeln!(out, "rms error: {:.6e}", r.rms_error)?;
    writeln!(out, "psnr: {:.2} dB", r.psnr_db)?;
    writeln!(
        out,
        "max abs error: {:.6e} at pixel ({x}, {y}) channel {channel}",
        r.max_abs_error
    )?;
    writeln!(
        out,
        "failing pixels: {} ({:.4}%), allowed {}",
        r.failing_pixels,
        r.failing_percent(),
        r.allowed_failing_pixels
    )?;
    writeln!(
        out,
        "non-finite pixels: {} in a, {} in b",
        r.nonfinite_test, r.nonfinite_reference
    )?;
    if r.emptiness_mismatches > 0 {
        writeln!(
            out,
            "pixels empty in one image only: {}",
            r.emptiness_mismatches
        )?;
    }
    writeln!(
        out,
        "{}",
        if r.matches {
            "result: match"
        } else {
            "result: DIFFERENT"
        }
    )
}
