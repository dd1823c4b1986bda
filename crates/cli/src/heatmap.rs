//! Heat maps: a scalar per pixel drawn with the Turbo colormap, above a
//! legend strip with the colour scale, its numbers and a caption, so that
//! the picture can be read on its own.
//!
//! Two are made: lights per pixel (`render --preview-aov lightcount`, the
//! standard picture of many-light work, linear from 0 to the image's
//! largest count) and the error of a comparison (`compare --diff-png`, the
//! largest absolute channel difference of each pixel on a log scale over
//! six decades). Empty pixels (in both images, for errors) are black; a count of 0 and an error at or
//! below the scale's bottom are Turbo's darkest colour; a pixel that is not
//! finite in either image is white, a colour Turbo never takes.
//!
//! The PNG is the image's width (wider if the legend needs it) and its
//! height plus the strip's; the image sits at the top left.

use std::path::Path;

use crate::font;
use vkshade::Result;

/// Google's Turbo colormap (Anton Mikhailov, 2019), in the polynomial
/// approximation of Ruofei Du (Google, 2019, Apache-2.0: "Polynomial
/// approximation in GLSL for the Turbo colormap",
/// gist.github.com/mikhailov-work/0d177465a8151eb6ede1768d51d476c7).
/// `t` in [0, 1] (clamped) to display-encoded (sRGB) 8-bit RGB.
pub fn turbo(t: f32) -> [u8; 3] {
    const R4: [f64; 4] = [0.135_721_38, 4.615_392_6, -42.660_322_58, 132.131_082_34];
    const G4: [f64; 4] = [0.091_402_61, 2.194_188_39, 4.842_966_58, -14.185_033_33];
    const B4: [f64; 4] = [0.106_673_3, 12.641_946_08, -60.582_048_36, 110.362_767_71];
    const R2: [f64; 2] = [-152.942_393_96, 59.286_379_43];
    const G2: [f64; 2] = [4.277_298_57, 2.829_566_04];
    const B2: [f64; 2] = [-89.903_109_12, 27.348_249_73];
    let x = if t.is_nan() {
        0.0
    } else {
        f64::from(t.clamp(0.0, 1.0))
    };
    let v4 = [1.0, x, x * x, x * x * x];
    let v2 = [v4[2] * v4[2], v4[3] * v4[2]];
    let dot = |k4: [f64; 4], k2: [f64; 2]| {
        let v = k4.iter().zip(v4).map(|(k, v)| k * v).sum::<f64>() + k2[0] * v2[0] + k2[1] * v2[1];
        (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8
    };
    [dot(R4, R2), dot(G4, G2), dot(B4, B2)]
}

/// Empty pixels.
pub const EMPTY: [u8; 3] = [0, 0, 0];
/// Pixels that are not finite.
pub const NON_FINITE: [u8; 3] = [255, 255, 255];

const STRIP_BACKGROUND: [u8; 3] = [28, 28, 28];
const INK: [u8; 3] = [235, 235, 235];

/// A mark on the colour scale: where (0 at the left end, 1 at the right)
/// and what it reads.
#[derive(Debug, Clone, PartialEq)]
pub struct Tick {
    pub at: f32,
    pub label: String,
}

/// A heat map ready to draw: the pixels' colours, the caption, the ticks.
pub struct HeatMap {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<[u8; 3]>,
    pub caption: String,
    pub ticks: Vec<Tick>,
}

/// The pixel scale of the legend's font for an image this wide.
fn font_scale(width: u32) -> u32 {
    if width >= 640 { 2 } else { 1 }
}

/// The legend strip's height, in image pixels, at font scale `s`: margin,
/// caption, gap, bar, tick, labels, margin.
pub fn strip_height(s: u32) -> u32 {
    let fh = font::GLYPH_HEIGHT * s;
    4 * s + fh + 3 * s + 8 * s + 2 * s + fh + 4 * s
}

impl HeatMap {
    /// The picture with its legend, as RGB rows.
    pub fn draw(&self) -> image::RgbImage {
        let s = font_scale(self.width);
        let margin = 4 * s;
        let min_width = font::text_width(&self.caption, s).max(120 * s) + 2 * margin;
        let (cw, ch) = (self.width.max(min_width), self.height + strip_height(s));
        let mut canvas = image::RgbImage::from_pixel(cw, ch, image::Rgb(STRIP_BACKGROUND));
        for y in 0..self.height {
            for x in 0..self.width {
                let c = self.pixels[(y * self.width + x) as usize];
                canvas.put_pixel(x, y, image::Rgb(c));
            }
        }
        let mut put = |x: i64, y: i64, c: [u8; 3]| {
            if (0..cw as i64).contains(&x) && (0..ch as i64).contains(&y) {
                canvas.put_pixel(x as u32, y as u32, image::Rgb(c));
            }
        };

        let top = (self.height + margin) as i64;
        font::draw(&self.caption, margin as i64, top, s, |x, y| put(x, y, INK));
        let bar_top = top + ((font::GLYPH_HEIGHT + 3) * s) as i64;
        let bar_height = (8 * s) as i64;
        let (left, right) = (margin as i64, (cw - margin) as i64 - 1);
        let span = (right - left).max(1) as f32;
        for x in left..=right {
            let c = turbo((x - left) as f32 / span);
            for y in bar_top..bar_top + bar_height {
                put(x, y, c);
            }
        }

        // Ticks and their labels; the ends first, then the inner ones
        // where they do not crowd a label already drawn.
        let label_top = bar_top + bar_height + (2 * s) as i64;
        let mut order: Vec<&Tick> = Vec::with_capacity(self.ticks.len());
        if let (Some(first), Some(last)) = (self.ticks.first(), self.ticks.last()) {
            order.push(first);
            if self.ticks.len() > 1 {
                order.push(last);
            }
            order.extend(&self.ticks[1..self.ticks.len().saturating_sub(1)]);
        }
        let mut taken: Vec<(i64, i64)> = Vec::new();
        let gap = (font::ADVANCE * s) as i64;
        for tick in order {
            let x = left + (tick.at.clamp(0.0, 1.0) * span).round() as i64;
            let w = font::text_width(&tick.label, s) as i64;
            let x0 = (x - w / 2).clamp(left, (right + 1 - w).max(left));
            if taken.iter().any(|&(a, b)| x0 < b + gap && a < x0 + w + gap) {
                continue;
            }
            taken.push((x0, x0 + w));
            for y in bar_top + bar_height..label_top {
                for dx in 0..s as i64 {
                    put(x + dx, y, INK);
                }
            }
            font::draw(&tick.label, x0, label_top, s, |x, y| put(x, y, INK));
        }
        canvas
    }

    /// Writes the PNG atomically.
    pub fn write_png(&self, path: &Path) -> Result<vkshade::WrittenFile> {
        crate::png::write(path, &self.draw())
    }
}

/// Ticks at round numbers from 0 to `max` (inclusive, `max` itself last).
fn count_ticks(max: u32) -> Vec<Tick> {
    // The smallest of 1, 2, 5, 10, 20, 50, ... that makes at most five ticks.
    let mut decade: u64 = 1;
    let step = 'search: loop {
        for m in [1, 2, 5] {
            if max as u64 / (decade * m) <= 4 {
                break 'search decade * m;
            }
        }
        decade *= 10;
    };
    let at = |v: u32| v as f32 / max.max(1) as f32;
    let mut ticks: Vec<Tick> = (0..=max as u64 / step)
        .map(|k| (k * step) as u32)
        .map(|v| Tick {
            at: at(v),
            label: v.to_string(),
        })
        .collect();
    if ticks.last().map(|t| t.label.as_str()) != Some(&max.to_string()) {
        ticks.push(Tick {
            at: 1.0,
            label: max.to_string(),
        });
    }
    ticks
}

/// Lights per pixel: `count[i]` where `covered(i)`, linear from 0 to the
/// largest count.
pub fn lightcount(
    width: u32,
    height: u32,
    count: &[u32],
    covered: impl Fn(usize) -> bool,
) -> HeatMap {
    let max = (0..count.len())
        .filter(|&i| covered(i))
        .map(|i| count[i])
        .max()
        .unwrap_or(0);
    let pixels = (0..count.len())
        .map(|i| {
            if covered(i) {
                turbo(count[i] as f32 / max.max(1) as f32)
            } else {
                EMPTY
            }
        })
        .collect();
    HeatMap {
        width,
        height,
        pixels,
        caption: "lights per pixel".into(),
        ticks: count_ticks(max),
    }
}

/// A non-negative quantity per pixel (`value[i]` where `covered(i)`),
/// linear from 0 to its largest value, with ticks at quarters.
pub fn linear(
    width: u32,
    height: u32,
    value: &[f32],
    covered: impl Fn(usize) -> bool,
    caption: &str,
) -> HeatMap {
    let max = (0..value.len())
        .filter(|&i| covered(i) && value[i].is_finite())
        .map(|i| value[i])
        .fold(0.0f32, f32::max);
    let pixels = (0..value.len())
        .map(|i| match value[i] {
            _ if !covered(i) => EMPTY,
            v if !v.is_finite() => NON_FINITE,
            v => turbo(if max > 0.0 { v / max } else { 0.0 }),
        })
        .collect();
    let ticks = (0..=4)
        .map(|k| Tick {
            at: k as f32 / 4.0,
            label: format!("{:.3}", max * k as f32 / 4.0),
        })
        .collect();
    HeatMap {
        width,
        height,
        pixels,
        caption: caption.into(),
        ticks,
    }
}

/// How many decades the error scale spans.
pub const ERROR_DECADES: i32 = 6;

/// The error of each pixel (its largest channel difference; `None` where a
/// value is not finite), on a log scale whose top is the decade at or above
/// the largest error and whose bottom is `ERROR_DECADES` decades lower;
/// pixels for which `empty(i)` holds are black.
pub fn error(
    width: u32,
    height: u32,
    errors: &[Option<f64>],
    empty: impl Fn(usize) -> bool,
) -> HeatMap {
    let largest = errors.iter().flatten().fold(0.0f64, |m, &e| m.max(e));
    let top = if largest > 0.0 {
        largest.log10().ceil() as i32
    } else {
        0
    };
    let bottom = top - ERROR_DECADES;
    let pixels = errors
        .iter()
        .enumerate()
        .map(|(i, e)| match *e {
            _ if empty(i) => EMPTY,
            None => NON_FINITE,
            Some(e) if e > 0.0 => {
                turbo(((e.log10() - bottom as f64) / ERROR_DECADES as f64) as f32)
            }
            Some(_) => turbo(0.0),
        })
        .collect();
    let ticks = (bottom..=top)
        .map(|d| Tick {
            at: (d - bottom) as f32 / ERROR_DECADES as f32,
            label: format!("1e{d}"),
        })
        .collect();
    HeatMap {
        width,
        height,
        pixels,
        caption: "abs error (log scale); white: not finite".into(),
        ticks,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn luma(c: [u8; 3]) -> f32 {
        0.2126 * c[0] as f32 + 0.7152 * c[1] as f32 + 0.0722 * c[2] as f32
    }

    #[test]
    fn turbo_runs_from_dark_through_green_to_dark_red() {
        let (lo, mid, hi) = (turbo(0.0), turbo(0.5), turbo(1.0));
        assert!(luma(lo) < 40.0, "0 is dark: {lo:?}");
        assert!(
            mid[1] > 200 && mid[1] > mid[2],
            "the middle is green: {mid:?}"
        );
        assert!(
            hi[0] > 100 && hi[1] < 30 && hi[2] < 30,
            "1 is dark red: {hi:?}"
        );
        assert_eq!(turbo(-3.0), lo);
        assert_eq!(turbo(7.0), hi);
        assert_eq!(turbo(f32::NAN), lo);
        assert!((0..=100).all(|k| turbo(k as f32 / 100.0) != NON_FINITE));
    }

    #[test]
    fn count_ticks_are_round_and_end_at_the_maximum() {
        let labels = |m| {
            count_ticks(m)
                .into_iter()
                .map(|t| t.label)
                .collect::<Vec<_>>()
        };
        assert_eq!(labels(0), ["0"]);
        assert_eq!(labels(3), ["0", "1", "2", "3"]);
        assert_eq!(labels(37), ["0", "10", "20", "30", "37"]);
        assert_eq!(labels(100), ["0", "50", "100"]);
        assert_eq!(labels(12345), ["0", "5000", "10000", "12345"]);
        assert!(count_ticks(u32::MAX).len() <= 6);
        for t in count_ticks(37) {
            assert!((0.0..=1.0).contains(&t.at));
        }
    }

    #[test]
    fn lightcount_maps_counts_and_leaves_empty_pixels_black() {
        let counts = [0, 5, 10, 3];
        let map = lightcount(2, 2, &counts, |i| i != 3);
        assert_eq!(map.pixels, [turbo(0.0), turbo(0.5), turbo(1.0), EMPTY]);
        let img = map.draw();
        assert_eq!(img.height(), 2 + strip_height(1));
        assert!(img.width() >= 120, "room for the legend");
        assert_eq!(img.get_pixel(1, 1).0, EMPTY);
        assert_eq!(img.get_pixel(1, 0).0, turbo(0.5));
        assert_eq!(img.get_pixel(0, 1).0, turbo(1.0));
        // The strip has its ink: caption and labels.
        let ink = img.pixels().filter(|p| p.0 == INK).count();
        assert!(ink > 50, "{ink} ink pixels");
    }

    #[test]
    fn errors_are_on_a_log_scale_and_non_finite_is_white() {
        let errors = [Some(0.0), Some(1e-3), Some(0.05), None, Some(0.0)];
        let map = error(5, 1, &errors, |i| i == 4);
        // The largest error 0.05 puts the top at 1e-1, the bottom at 1e-7.
        assert_eq!(map.ticks.first().unwrap().label, "1e-7");
        assert_eq!(map.ticks.last().unwrap().label, "1e-1");
        assert_eq!(map.pixels[0], turbo(0.0));
        assert_eq!(map.pixels[1], turbo(4.0 / 6.0));
        assert_eq!(map.pixels[2], turbo(((0.05f64).log10() + 7.0) as f32 / 6.0));
        assert_eq!(map.pixels[3], NON_FINITE);
        assert_eq!(map.pixels[4], EMPTY);
        let all_zero = error(2, 1, &[Some(0.0), Some(0.0)], |_| false);
        assert!(all_zero.pixels.iter().all(|&c| c == turbo(0.0)));
    }
}
