//! The benchmark plot: device time against light count, log-log, one line
//! per configuration (resolution, kind, ranged, culled).

use std::path::Path;

use anyhow::{Context as _, Result, bail};
use plotters::prelude::*;

use super::CaseResult;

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

pub fn device_time_plot(cases: &[CaseResult], device: &str, path: &Path) -> Result<()> {
    if cases.is_empty() {
        bail!("--plot: no case was measured");
    }
    register_font()?;
    let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for c in cases {
        let name = format!(
            "{}x{} {:?}{}",
            c.case.width,
            c.case.height,
            c.case.kind,
            match (c.case.ranged, c.culled) {
                (true, true) => " ranged culled",
                (true, false) => " ranged unculled",
                (false, _) => " unranged",
            },
        )
        .to_lowercase();
        let point = (c.case.lights.max(1) as f64, c.device_ms.max(1e-3));
        match series.iter_mut().find(|(n, _)| *n == name) {
            Some((_, pts)) => pts.push(point),
            None => series.push((name, vec![point])),
        }
    }
    let (x_max, y_min, y_max) = cases
        .iter()
        .fold((1.0f64, f64::MAX, 0.0f64), |(x, lo, hi), c| {
            (
                x.max(c.case.lights as f64),
                lo.min(c.device_ms.max(1e-3)),
                hi.max(c.device_ms),
            )
        });
    // Whole decades, so that the log axis labels every 1-2-5 step inside.
    let decade_below = |v: f64| 10f64.powf(v.log10().floor());
    let decade_above = |v: f64| 10f64.powf(v.log10().ceil());
    let (y_lo, y_hi) = (decade_below(y_min), decade_above(y_max * 1.01));
    let (width, height) = (1100, 700);
    let mut pixels = vec![0u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (width, height)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("vkshade shading time on {device}"),
                ("sans-serif", 24),
            )
            .margin(20)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d((0.8f64..x_max * 1.5).log_scale(), (y_lo..y_hi).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("lights")
            .y_desc("device time per frame (ms)")
            .label_style(("sans-serif", 15))
            .x_labels(12)
            .y_labels(24)
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| {
                if *v >= 1.0 {
                    format!("{v:.0}")
                } else {
                    format!("{v}")
                }
            })
            .draw()?;
        for (i, (name, pts)) in series.iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))?
                .label(name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled())))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .draw()?;
        root.present()?;
    }
    let picture =
        ::image::RgbImage::from_raw(width, height, pixels).context("the plot's pixels")?;
    crate::image::write_rgb_png(path, &picture)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
