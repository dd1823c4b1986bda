//! Checking a Vulkan driver (docs/selftest.md): cases shaded on a device
//! and by the oracle, and judged. [`fixed_suite`] and [`random_suite`]
//! make the cases, [`Case::run`] shades one on a [`GpuShader`] and gives
//! its [`Outcome`], and [`Case::keep`] writes one where `vkshade render`
//! reproduces it. `vkshade selftest` is these and its report (text,
//! JSON, JUnit XML).
//!
//! A case passes when both of these hold:
//!
//! * the precision rule of docs/model.md, exactly as `vkshade compare`
//!   applies it to `R,G,B`;
//! * no pixel fails the rule's per-sample bound unless the oracle finds a
//!   light at one of the model's step functions there (the oracle's
//!   uncertainty, which it works out per pixel). The rule allows `max(1, 0.01%)` failing
//!   pixels because of those steps; where no step is near, a driver has no
//!   excuse, and a single wrong sample fails the case.
//!
//! With AOVs, `ambient`, `diffuse` and `specular` are held to the same
//! bound, and `lightcount` may differ from the oracle's only by the lights
//! it calls uncertain.

mod fixed;
mod random;

use std::borrow::Cow;
use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::DVec3;
use serde::Serialize;

use crate::error::Result;
use crate::gbuffer::GBuffer;
use crate::gbuffer::GBufferOutput;
use crate::gpu::{Culling, FrameStats, GpuShader, RenderOptions};
use crate::image::{ExrOutput, HeaderInfo, Rendered, Tolerance, compare_images};
use crate::oracle;
use crate::scene::{GBufferSource, Scene};

pub use fixed::fixed_suite;
pub use random::random_suite;

/// One case: a scene, its G-buffer and how to shade it.
#[derive(Debug, Clone)]
pub struct Case {
    /// A name unique in its suite (`spot-cone-180`, `random-17`).
    pub name: String,
    /// What it checks, in a few words.
    pub about: String,
    /// The seed that regenerates a random case (`--random 1 --seed S`).
    pub seed: Option<u64>,
    /// The scene, validated.
    pub scene: Scene,
    /// The G-buffer it shades.
    pub gbuffer: GBuffer,
    /// Whether the AOVs are rendered and compared too.
    pub aovs: bool,
    /// How its lights are culled.
    pub culling: Culling,
    /// With device culling, who bins the grid
    /// ([`RenderOptions::device_grid`]).
    pub device_grid: Option<bool>,
    /// Rows per band, where the case forces bands.
    pub band_rows: Option<u32>,
    /// What the case is there to exercise, checked on the frame's
    /// statistics so that a case cannot pass without doing it.
    pub expects: Expects,
}

/// Machinery a case must have gone through.
#[derive(Debug, Clone, Copy, Default)]
pub struct Expects {
    /// The frame was cut into at least this many bands.
    pub bands: u32,
    /// At least one band needed this many light windows.
    pub light_windows: u32,
    /// The frame culled (`Some(true)`) or did not (`Some(false)`).
    pub culled: Option<bool>,
    /// Every band's lists were built on the device (none handed to host
    /// lists).
    pub on_device: bool,
}

/// The largest error of a case relative to the tolerance, and where.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Worst {
    /// The pixel's column.
    pub x: u32,
    /// The pixel's row.
    pub y: u32,
    /// `R`, `G`, `B`, or an AOV's channel (`diffuse.G`, `lightcount`).
    pub channel: String,
    /// The device's value.
    pub device: f64,
    /// The oracle's.
    pub oracle: f64,
    /// `|device - oracle| / (atol + rtol·|oracle|)`: above 1 fails.
    pub ratio: f64,
}

/// A case's result.
#[derive(Debug, Clone, Serialize)]
pub struct Outcome {
    /// The case's name.
    pub name: String,
    /// What it checks.
    pub about: String,
    /// A random case's seed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Whether it passed.
    pub passed: bool,
    /// The frame's width.
    pub width: u32,
    /// The frame's height.
    pub height: u32,
    /// The scene's lights.
    pub lights: usize,
    /// The largest error relative to the tolerance over every sample off
    /// a step (0 for identical images).
    pub worst_ratio: f64,
    /// Where that is.
    pub worst: Option<Worst>,
    /// Samples outside the bound where no step excuses them.
    pub failing_samples: usize,
    /// Covered pixels with a light at a step, where only the rule applies.
    pub step_pixels: usize,
    /// The rule's own count of failing pixels.
    pub rule_failing_pixels: usize,
    /// And how many it allows.
    pub rule_allowed_pixels: usize,
    /// Why the case failed, in one line; empty when it passed.
    pub message: String,
    /// Wall time: device render, oracle and comparison.
    pub seconds: f64,
    /// The device render's statistics, where it finished.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stats: Option<FrameStats>,
    /// The render's error, if it did not finish (JUnit's `<error>`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// The oracle's image of a failing case, for [`Case::keep`].
    #[serde(skip)]
    pub oracle: Option<Rendered>,
}

impl Case {
    /// The options it is rendered with.
    pub fn options(&self) -> RenderOptions {
        RenderOptions {
            aovs: self.aovs,
            band_rows: self.band_rows,
            culling: self.culling,
            device_grid: self.device_grid,
            ..RenderOptions::default()
        }
    }

    /// The `vkshade render` flags that shade it as the selftest does.
    pub fn render_flags(&self) -> String {
        let mut flags = format!(
            "--culling {}",
            match self.culling {
                Culling::Auto => "auto",
                Culling::Host => "host",
                Culling::Device => "device",
                Culling::Off => "off",
            }
        );
        if let Some(on_device) = self.device_grid {
            flags += if on_device {
                " --cull-grid device"
            } else {
                " --cull-grid host"
            };
        }
        if let Some(rows) = self.band_rows {
            flags += &format!(" --band-rows {rows}");
        }
        if self.aovs {
            flags += " --aovs";
        }
        flags
    }

    /// Shades the case on `shader`'s device and with the oracle, and
    /// compares. `perturb` moves one sample of the device's image just past
    /// the tolerance first: the test-only path that proves a wrong pixel
    /// is caught.
    pub fn run(&self, shader: &mut GpuShader, perturb: bool) -> Outcome {
        let start = Instant::now();
        let mut outcome = Outcome {
            name: self.name.clone(),
            about: self.about.clone(),
            seed: self.seed,
            passed: false,
            width: self.gbuffer.width,
            height: self.gbuffer.height,
            lights: self.scene.lights.len(),
            worst_ratio: 0.0,
            worst: None,
            failing_samples: 0,
            step_pixels: 0,
            rule_failing_pixels: 0,
            rule_allowed_pixels: 0,
            message: String::new(),
            seconds: 0.0,
            stats: None,
            error: None,
            oracle: None,
        };
        let rendered = shader
            .render(&self.scene, &self.gbuffer, &self.options())
            .and_then(|r| shader.context().check_validation().map(|()| r));
        let failed = |mut outcome: Outcome, what: &str, e: crate::Error| {
            outcome.message = format!("{what} failed: {e}");
            outcome.error = Some(e.to_string());
            outcome.seconds = start.elapsed().as_secs_f64();
            outcome
        };
        let (mut device, stats) = match rendered {
            Ok(r) => r,
            Err(e) => return failed(outcome, "the render", e),
        };
        outcome.stats = Some(stats);
        let reference = match oracle::render_oracle(&self.scene, &self.gbuffer, self.aovs) {
            Ok(r) => r,
            Err(e) => return failed(outcome, "the oracle", e),
        };
        let judge = Judge::new(self, &reference);
        if perturb {
            judge.perturb(&mut device, &reference);
        }
        judge.verdict(self, &device, &reference, &stats, &mut outcome);
        if !outcome.passed {
            outcome.oracle = Some(reference);
        }
        outcome.seconds = start.elapsed().as_secs_f64();
        outcome
    }

    /// Writes the case where `vkshade render` reproduces it: `NAME.json`
    /// (the scene, every light explicit), `NAME-gbuffer.exr` and the
    /// oracle's `NAME-oracle.exr`. Returns the command line that renders
    /// and checks it.
    /// `oracle` is the case's oracle image if it was rendered already.
    pub fn keep(&self, dir: &Path, oracle: Option<&Rendered>) -> Result<String> {
        std::fs::create_dir_all(dir).map_err(|e| crate::Error::io(dir, e))?;
        let gbuffer = dir.join(format!("{}-gbuffer.exr", self.name));
        self.gbuffer
            .write_exr(&gbuffer, &GBufferOutput::default())?;
        let mut scene = self.scene.clone();
        scene.gbuffer = GBufferSource::Exr {
            path: PathBuf::from(gbuffer.file_name().unwrap()),
            layer: None,
            colors: crate::scene::ColorUse::Auto,
        };
        let json = dir.join(format!("{}.json", self.name));
        let text = serde_json::to_string_pretty(&scene.to_file())
            .map_err(|e| crate::Error::input(json.display().to_string(), "", e.to_string()))?;
        crate::output::write_atomic(&json, |w| {
            std::io::Write::write_all(w, text.as_bytes()).map_err(|e| crate::Error::io(&json, e))
        })?;
        let rendered;
        let reference = match oracle {
            Some(r) => r,
            None => {
                rendered = oracle::render_oracle(&self.scene, &self.gbuffer, self.aovs)?;
                &rendered
            }
        };
        let oracle_exr = dir.join(format!("{}-oracle.exr", self.name));
        let info = HeaderInfo {
            device: "oracle".into(),
            scene: json.display().to_string(),
            max_exponent: self.scene.max_exponent(),
        };
        reference.write_exr(&oracle_exr, &info, &ExrOutput::default())?;
        Ok(format!(
            "vkshade render {} -o {}-device.exr {} --check {}",
            json.display(),
            dir.join(&self.name).display(),
            self.render_flags(),
            oracle_exr.display()
        ))
    }
}

/// An image layer to compare: its channel prefix, the device's samples and
/// the oracle's.
type Layer<'a> = (&'a str, Cow<'a, [[f32; 3]]>, Cow<'a, [[f32; 3]]>);

/// The per-sample bound and the pixels at a step.
struct Judge {
    width: u32,
    rtol: f64,
    atol: f64,
    /// Per pixel: `None` if empty, else its uncertainty.
    uncertainty: Vec<Option<oracle::Uncertainty>>,
}

impl Judge {
    fn new(case: &Case, reference: &Rendered) -> Judge {
        // A spectral reference's band values count for atol too, as in
        // `compare`.
        let bands = reference
            .spectrum
            .as_ref()
            .map_or(&[][..], |s| &s.values[..]);
        let (rtol, atol, _) = Tolerance::for_scene(&case.scene).bounds(&reference.rgba, bands);
        let g = &case.gbuffer;
        let uncertainty = (0..g.pixel_count())
            .map(|i| {
                (!g.is_empty_pixel(i)).then(|| {
                    let p = DVec3::from(g.position[i].map(f64::from));
                    let n = DVec3::from(g.normal[i].map(f64::from));
                    oracle::uncertainty(&case.scene, p, n)
                })
            })
            .collect();
        Judge {
            width: g.width,
            rtol,
            atol,
            uncertainty,
        }
    }

    fn bound(&self, reference: f64) -> f64 {
        self.atol + self.rtol * reference.abs()
    }

    fn at_step(&self, i: usize) -> bool {
        self.uncertainty[i].is_some_and(|u| u.at_a_step)
    }

    /// Moves `G` of the covered pixel off a step nearest the image's centre
    /// to 1.01 times the bound above the oracle's value.
    fn perturb(&self, device: &mut Rendered, reference: &Rendered) {
        let centre = device.pixel_count() / 2 + self.width as usize / 2;
        let pick = (0..device.pixel_count())
            .filter(|&i| self.uncertainty[i].is_some() && !self.at_step(i))
            .min_by_key(|&i| i.abs_diff(centre));
        if let Some(i) = pick {
            let r = reference.rgba[i][1] as f64;
            device.rgba[i][1] = (r + 1.01 * self.bound(r)) as f32;
        }
    }

    fn verdict(
        &self,
        case: &Case,
        device: &Rendered,
        reference: &Rendered,
        stats: &FrameStats,
        out: &mut Outcome,
    ) {
        let report = match compare_images(device, reference, &Tolerance::for_scene(&case.scene)) {
            Ok(r) => r,
            Err(e) => {
                out.message = e.to_string();
                return;
            }
        };
        out.rule_failing_pixels = report.failing_pixels;
        out.rule_allowed_pixels = report.allowed_failing_pixels;
        out.step_pixels = (0..device.pixel_count())
            .filter(|&i| self.at_step(i))
            .count();

        let mut layers: Vec<Layer> = vec![(
            "",
            Cow::Owned(device.rgba.iter().map(|p| [p[0], p[1], p[2]]).collect()),
            Cow::Owned(reference.rgba.iter().map(|p| [p[0], p[1], p[2]]).collect()),
        )];
        let mut problems = Vec::new();
        match (&device.aovs, &reference.aovs) {
            (Some(d), Some(r)) => {
                for (prefix, d, r) in [
                    ("ambient.", &d.ambient, &r.ambient),
                    ("diffuse.", &d.diffuse, &r.diffuse),
                    ("specular.", &d.specular, &r.specular),
                ] {
                    layers.push((prefix, Cow::Borrowed(d), Cow::Borrowed(r)));
                }
                self.lightcounts(&d.lightcount, &r.lightcount, &mut problems);
            }
            (None, None) => {}
            _ => problems.push("the device's image has no AOVs".to_string()),
        }
        for (prefix, d, r) in &layers {
            self.samples(prefix, d, r, out);
        }
        if let Some(w) = out
            .worst
            .as_ref()
            .filter(|w| w.ratio > 1.0 || w.ratio.is_nan())
        {
            problems.insert(
                0,
                format!(
                    "{} sample(s) off any step outside the tolerance; worst {} at ({}, {}): \
                     device {:.9e}, oracle {:.9e}, {:.2} times the tolerance",
                    out.failing_samples, w.channel, w.x, w.y, w.device, w.oracle, w.ratio
                ),
            );
        }
        if !report.matches {
            problems.push(format!(
                "the precision rule fails: {} failing pixels of {} allowed, {} non-finite, \
                 {} empty in one image only",
                report.failing_pixels,
                report.allowed_failing_pixels,
                report.nonfinite_test,
                report.emptiness_mismatches
            ));
        }
        let e = case.expects;
        if stats.bands < e.bands {
            problems.push(format!(
                "{} bands, where the case needs {}",
                stats.bands, e.bands
            ));
        }
        if stats.light_windows < e.light_windows {
            problems.push(format!(
                "{} light windows, where the case needs {}",
                stats.light_windows, e.light_windows
            ));
        }
        if e.culled.is_some_and(|c| c != stats.culled) {
            problems.push(format!(
                "culled: {}, where the case needs the other",
                stats.culled
            ));
        }
        let device = crate::gpu::CullMethod::Device;
        let culled_on_device = stats.cull_method == crate::gpu::CullMethod::Device;
        if culled_on_device && case.device_grid.is_some_and(|d| d != stats.grid_on_device) {
            problems.push(format!(
                "grid binned on the device: {}, where the case needs the other",
                stats.grid_on_device
            ));
        }
        if e.on_device && (stats.cull_method != device || stats.device_cull_overflows > 0) {
            problems.push(format!(
                "lists built by {:?}, {} band(s) handed to host lists, where the case needs \
                 every band's on the device",
                stats.cull_method, stats.device_cull_overflows
            ));
        }
        out.passed = problems.is_empty();
        out.message = problems.join("; ");
    }

    /// Every colour sample of one layer against the bound.
    fn samples(&self, prefix: &str, device: &[[f32; 3]], oracle: &[[f32; 3]], out: &mut Outcome) {
        for (i, (d, r)) in device.iter().zip(oracle).enumerate() {
            if self.uncertainty[i].is_none() || self.at_step(i) {
                continue;
            }
            for c in 0..3 {
                let (dv, rv) = (d[c] as f64, r[c] as f64);
                let ratio = if dv.is_finite() {
                    (dv - rv).abs() / self.bound(rv)
                } else {
                    f64::INFINITY
                };
                out.failing_samples += usize::from(ratio > 1.0 || ratio.is_nan());
                if ratio > out.worst_ratio || (out.worst.is_none() && ratio.is_nan()) {
                    out.worst_ratio = ratio;
                    out.worst = Some(Worst {
                        x: i as u32 % self.width,
                        y: i as u32 / self.width,
                        channel: format!("{prefix}{}", ['R', 'G', 'B'][c]),
                        device: dv,
                        oracle: rv,
                        ratio,
                    });
                }
            }
        }
    }

    /// `lightcount` may differ by the uncertain lights, no more.
    fn lightcounts(&self, device: &[u32], oracle: &[u32], problems: &mut Vec<String>) {
        let wrong: Vec<usize> = (0..device.len())
            .filter(|&i| {
                let allowed = self.uncertainty[i].map_or(0, |u| u.uncertain_lights);
                device[i].abs_diff(oracle[i]) > allowed
            })
            .collect();
        if let Some(&i) = wrong.first() {
            let (x, y) = (i as u32 % self.width, i as u32 / self.width);
            problems.push(format!(
                "lightcount differs at {} pixel(s) by more than the uncertain lights; first at \
                 ({x}, {y}): device {}, oracle {}",
                wrong.len(),
                device[i],
                oracle[i]
            ));
        }
    }
}
