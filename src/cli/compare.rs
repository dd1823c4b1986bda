//! `vkshade compare A.exr B.exr`: A is tested against the reference B.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use vkshade::image::{self, CompareReport, HeaderInfo, Rendered, Tolerance};

use super::{EXIT_DIFFERENT, EXIT_MISMATCH, EXIT_OK, Exit, Outputs};

#[derive(Args, Debug)]
pub struct CompareArgs {
    /// The image under test (e.g. the GPU's).
    pub a: PathBuf,
    /// The reference image (e.g. the oracle's); atol scales with its largest value.
    pub b: PathBuf,
    /// Relative tolerance (default 1e-4 + 2e-6 · n_max, n_max from the headers).
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance (default 1e-5 · (1 + the reference's largest value)).
    #[arg(long)]
    pub atol: Option<f64>,
    /// Percentage of covered pixels allowed to fail (default 0.01%, at least one pixel).
    #[arg(long, value_name = "PERCENT")]
    pub fail_percent: Option<f64>,
    /// Write the per-pixel absolute error of R, G, B to this EXR.
    #[arg(long, value_name = "OUT.exr")]
    pub diff: Option<PathBuf>,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: CompareArgs) -> Result<Exit> {
    for (name, v) in [
        ("--rtol", args.rtol),
        ("--atol", args.atol),
        ("--fail-percent", args.fail_percent),
    ] {
        if let Some(v) = v {
            anyhow::ensure!(
                v.is_finite() && v >= 0.0,
                "{name} must be a number ≥ 0, got {v}"
            );
        }
    }
    let a = image::read_exr(&args.a)?;
    let b = image::read_exr(&args.b)?;
    if (a.width, a.height) != (b.width, b.height) {
        eprintln!(
            "vkshade: sizes differ: {} is {}x{}, {} is {}x{}",
            args.a.display(),
            a.width,
            a.height,
            args.b.display(),
            b.width,
            b.height
        );
        return Ok(Exit(EXIT_MISMATCH));
    }
    let (Some(pa), Some(pb)) = (a.rgba(), b.rgba()) else {
        let names = |i: &image::ExrImage| i.channels.keys().cloned().collect::<Vec<_>>().join(", ");
        eprintln!(
            "vkshade: both images need R, G and B channels: {} has {}; {} has {}",
            args.a.display(),
            names(&a),
            args.b.display(),
            names(&b)
        );
        return Ok(Exit(EXIT_MISMATCH));
    };
    let max_exponent = a
        .max_exponent()
        .unwrap_or(0.0)
        .max(b.max_exponent().unwrap_or(0.0));
    let tol = Tolerance {
        rtol: args.rtol,
        atol: args.atol,
        fail_percent: args.fail_percent,
        max_exponent,
    };
    let report = image::compare(&pa, &pb, a.width, a.height, tol);

    if let Some(path) = &args.diff {
        let mut outputs = Outputs::default();
        let diff = Rendered {
            width: a.width,
            height: a.height,
            rgba: pa
                .iter()
                .zip(&pb)
                .map(|(x, y)| {
                    [
                        (x[0] - y[0]).abs(),
                        (x[1] - y[1]).abs(),
                        (x[2] - y[2]).abs(),
                        1.0,
                    ]
                })
                .collect(),
            aovs: None,
        };
        let info = HeaderInfo {
            device: "vkshade compare".into(),
            scene: format!("|{} - {}|", args.a.display(), args.b.display()),
            max_exponent,
        };
        image::write_exr(&diff, &info, false, path)?;
        outputs.wrote(path);
        outputs.keep();
    }

    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_report(&report);
    }
    Ok(Exit(if report.matches {
        EXIT_OK
    } else {
        EXIT_DIFFERENT
    }))
}

fn print_report(r: &CompareReport) {
    let (x, y, c) = r.max_error_at;
    println!(
        "size: {}x{}, covered pixels: {}",
        r.width, r.height, r.covered_pixels
    );
    println!("tolerance: |a - b| <= {:.3e} + {:.3e}·|b|", r.atol, r.rtol);
    println!("mean abs error: {:.6e}", r.mean_abs_error);
    println!("rms error: {:.6e}", r.rms_error);
    println!("psnr: {:.2} dB", r.psnr_db);
    println!(
        "max abs error: {:.6e} at pixel ({x}, {y}) channel {c}",
        r.max_abs_error
    );
    println!(
        "failing pixels: {} ({:.4}%), allowed {}",
        r.failing_pixels,
        r.failing_percent(),
        r.allowed_failing_pixels
    );
    if r.nonfinite_test + r.nonfinite_reference > 0 {
        println!(
            "non-finite pixels: {} in a, {} in b",
            r.nonfinite_test, r.nonfinite_reference
        );
    }
    if r.emptiness_mismatches > 0 {
        println!("pixels empty in one image only: {}", r.emptiness_mismatches);
    }
    println!(
        "{}",
        if r.matches {
            "result: match"
        } else {
            "result: DIFFERENT"
        }
    );
}
