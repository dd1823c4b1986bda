//! The benchmark plot: device time, host time, the culling's time,
//! throughput, the lists' efficiency and the culling's tests per entry
//! against light count, log-log, one
//! line per configuration (resolution, kind, ranged, where culled), each
//! in its own colour and marker, the legend beside the panels. The device
//! and host panels share their time axis, so that a frame bound by the
//! host shows at a glance.

use std::path::Path;

use anyhow::{Context as _, Result, bail};
use plotters::prelude::*;

use super::result::CaseResult;

/// Fonts tried for the labels, in order (Debian's fonts-dejavu-core).
const FONTS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

fn register_font() -> Result<()> {
    let bytes = FONTS
        .iter()
        .find_map(|p| std::fs::read(p).ok())
        .context("--plot needs a TrueType font: apt-get install fonts-dejavu-core")?;
    let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
    plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
        .map_err(|_| anyhow::anyhow!("the font could not be loaded"))?;
    Ok(())
}

/// Series colours that read on white and stay apart in greyscale (Okabe
/// and Ito's palette without its yellow, darkest first), cycled with
/// [`MARKERS`] so that no two of the first 42 series look alike.
const COLOURS: [RGBColor; 7] = [
    RGBColor(0, 0, 0),
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(230, 159, 0),
];

/// The marker shapes, one per series with its colour.
const MARKERS: usize = 6;

/// The colour and marker of series `i`.
fn style(i: usize) -> (RGBColor, usize) {
    (
        COLOURS[i % COLOURS.len()],
        (i / COLOURS.len() + i) % MARKERS,
    )
}

/// Runs `$body` with `$make`, a function from a position to marker `$shape`
/// in `$colour` there (each shape is its own element type, hence a macro).
macro_rules! with_marker {
    ($shape:expr, $colour:expr, $make:ident, $body:expr) => {{
        let fill = $colour.filled();
        let line = $colour.stroke_width(2);
        let r = 5;
        match $shape {
            0 => {
                let $make = |at| EmptyElement::at(at) + Circle::new((0, 0), r, fill);
                $body
            }
            1 => {
                let $make = |at| EmptyElement::at(at) + Rectangle::new([(-r, -r), (r, r)], fill);
                $body
            }
            2 => {
                let $make = |at| {
                    EmptyElement::at(at) + Polygon::new(vec![(0, -r - 1), (-r, r), (r, r)], fill)
                };
                $body
            }
            3 => {
                let $make = |at| {
                    EmptyElement::at(at)
                        + Polygon::new(vec![(0, -r - 1), (r + 1, 0), (0, r + 1), (-r - 1, 0)], fill)
                };
                $body
            }
            4 => {
                let $make = |at| EmptyElement::at(at) + Circle::new((0, 0), r, line);
                $body
            }
            _ => {
                let $make = |at| {
                    EmptyElement::at(at)
                        + PathElement::new(vec![(-r, -r), (r, r)], line)
                        + PathElement::new(vec![(-r, r), (r, -r)], line)
                };
                $body
            }
        }
    }};
}

/// The smallest and largest `y` of `series`.
fn y_range(series: &[(String, Vec<(f64, f64)>)]) -> (f64, f64) {
    series
        .iter()
        .flat_map(|(_, p)| p)
        .fold((f64::MAX, 0.0f64), |(lo, hi), &(_, y)| {
            (lo.min(y), hi.max(y))
        })
}

/// One panel: `y(case)` against light count, log-log, a line and markers
/// per series; its y axis spans `y_span` (the series' own range where
/// `None`) in whole decades.
fn panel(
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    series: &[(String, Vec<(f64, f64)>)],
    caption: &str,
    y_desc: &str,
    y_span: Option<(f64, f64)>,
) -> Result<()> {
    if series.iter().all(|(_, p)| p.is_empty()) {
        area.draw(&Text::new(
            format!("{caption}: no case"),
            (80, 40),
            ("sans-serif", 18),
        ))?;
        return Ok(());
    }
    let x_max = series
        .iter()
        .flat_map(|(_, p)| p)
        .fold(1.0f64, |x, &(px, _)| x.max(px));
    let (y_min, y_max) = y_span.unwrap_or_else(|| y_range(series));
    // Whole decades, so that the log axis labels every 1-2-5 step inside.
    let decade_below = |v: f64| 10f64.powf(v.log10().floor());
    let decade_above = |v: f64| 10f64.powf(v.log10().ceil());
    let (y_lo, y_hi) = (decade_below(y_min), decade_above(y_max * 1.01));
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d((0.8f64..x_max * 1.5).log_scale(), (y_lo..y_hi).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("lights")
        .y_desc(y_desc)
        .label_style(("sans-serif", 14))
        .x_labels(12)
        .y_labels(16)
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| {
            if *v >= 1e6 {
                format!("{v:.0e}")
            } else if *v >= 1.0 {
                format!("{v:.0}")
            } else {
                format!("{v}")
            }
        })
        .draw()?;
    for (i, (_, pts)) in series.iter().enumerate() {
        let (colour, shape) = style(i);
        chart.draw_series(LineSeries::new(pts.iter().copied(), colour.stroke_width(2)))?;
        with_marker!(shape, colour, make, {
            chart.draw_series(pts.iter().map(|&p| make(p)))?;
        });
    }
    Ok(())
}

/// Six panels against light count, device time, host time (culling and
/// packing), the culling's own time, throughput (evaluations a second),
/// the lists' efficiency and the culling's tests per list entry, and the
/// legend to their right, outside the data.
pub fn device_time_plot(cases: &[CaseResult], device: &str, path: &Path) -> Result<()> {
    if cases.is_empty() {
        bail!("--plot: no case was measured");
    }
    register_font()?;
    let mut time: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    let mut host: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    let mut rate: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    let mut cull: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    let mut efficiency: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    let mut tests: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for c in cases {
        let name = format!(
            "{}x{} {:?}{}{}",
            c.case.width,
            c.case.height,
            c.case.kind,
            c.case.specular.suffix(),
            match (c.case.ranged, c.culling) {
                (true, "host") => " ranged, host lists",
                (true, "device") => " ranged, device lists",
                (true, _) => " ranged unculled",
                (false, _) => " unranged",
            },
        )
        .to_lowercase();
        let x = c.case.lights.max(1) as f64;
        // The culling's own time: on the host, or the device's passes.
        let cull_ms = if c.culling == "device" {
            c.cull_device_ms
        } else {
            c.cull_ms
        };
        for (list, y) in [
            (&mut time, Some(c.device_ms.max(1e-3))),
            (&mut host, Some(c.host_ms.max(1e-3))),
            (&mut rate, Some(c.effective_evaluations_per_s.max(1.0))),
            (&mut cull, c.culled.then_some(cull_ms.max(1e-3))),
            (
                &mut efficiency,
                c.list_efficiency.map(|e| (100.0 * e).max(1e-3)),
            ),
            (&mut tests, c.cull_tests_per_entry.map(|t| t.max(1e-3))),
        ] {
            let at = match list.iter().position(|(n, _)| *n == name) {
                Some(at) => at,
                None => {
                    list.push((name.clone(), Vec::new()));
                    list.len() - 1
                }
            };
            list[at].1.extend(y.map(|y| (x, y)));
        }
    }
    // The device and host panels on one time axis.
    let ((device_lo, device_hi), (host_lo, host_hi)) = (y_range(&time), y_range(&host));
    let both = Some((device_lo.min(host_lo), device_hi.max(host_hi)));
    let (width, height) = (1200, 2400);
    let mut pixels = vec![0u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (width, height)).into_drawing_area();
        root.fill(&WHITE)?;
        let root = root.titled(&format!("vkshade on {device}"), ("sans-serif", 24))?;
        let (plots, legend) = root.split_horizontally(width - 300);
        let panels = plots.split_evenly((6, 1));
        panel(&panels[0], &time, "device time per frame", "ms (log)", both)?;
        panel(
            &panels[1],
            &host,
            "host time per frame: culling and packing",
            "ms (log)",
            both,
        )?;
        panel(
            &panels[2],
            &cull,
            "culling per frame: host time (host lists), device time (device lists)",
            "ms (log)",
            None,
        )?;
        panel(
            &panels[3],
            &rate,
            "throughput: lights x covered pixels a second",
            "evaluations/s (log)",
            None,
        )?;
        panel(
            &panels[4],
            &efficiency,
            "list efficiency: contributing / listed light-pixel pairs",
            "% (log)",
            None,
        )?;
        panel(
            &panels[5],
            &tests,
            "light assignment: sphere-box tests per list entry",
            "tests (log)",
            None,
        )?;
        for (i, (name, _)) in time.iter().enumerate() {
            let (colour, shape) = style(i);
            let y = 60 + 28 * i as i32;
            legend.draw(&PathElement::new(
                vec![(10, y), (50, y)],
                colour.stroke_width(2),
            ))?;
            with_marker!(shape, colour, make, legend.draw(&make((30, y)))?);
            legend.draw(&Text::new(name.clone(), (60, y - 8), ("sans-serif", 15)))?;
        }
        root.present()?;
    }
    let picture =
        ::image::RgbImage::from_raw(width, height, pixels).context("the plot's pixels")?;
    crate::png::write(path, &picture).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
