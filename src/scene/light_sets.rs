//! Generated light sets (`light_sets` in SCENE.md).
//!
//! The generator is PCG32 (`rand_pcg::Pcg32`, O'Neill's XSH-RR 64/32) seeded
//! with `Pcg32::new(seed, STREAM)`, and every number it draws is
//! `next_u32() / 2^32`, mapped linearly onto its interval. Draws happen in a
//! fixed order per light (position x, y, z; luminance; chroma weights r, g,
//! b; then range if given; for spots the aim's cosine and azimuth, the cone
//! angle and the exponent), so a seed gives the same lights on every
//! platform and with any thread count. A test pins the first lights of a
//! set, so that a change to this order or to the generator is caught.

use glam::DVec3;
use rand_core::Rng;
use rand_pcg::Pcg32;

use super::format::{Falloff, LightSetFile, LightSetKind};
use super::{Light, LightKind};
use crate::error::{Error, Result};

/// The PCG stream every set uses; part of the format, never change it.
const STREAM: u64 = 0x5851_f42d_4c95_7f2d;

/// The most lights one set may generate.
pub const MAX_SET_COUNT: u64 = 1 << 24;

/// The interval for spot cone angles (degrees) when a set gives none.
const DEFAULT_CONE_ANGLE: [f64; 2] = [20.0, 60.0];
/// The interval for spot exponents when a set gives none.
const DEFAULT_SPOT_EXPONENT: [f64; 2] = [1.0, 1.0];

/// Checks a set's fields, naming the JSON path of a bad one.
pub(super) fn check(
    err: &dyn Fn(String, String) -> Error,
    at: &str,
    set: &LightSetFile,
) -> Result<()> {
    let place = |name: &str| format!("{at}.{name}");
    if set.count > MAX_SET_COUNT {
        return Err(err(
            place("count"),
            format!("at most {MAX_SET_COUNT} lights per set, got {}", set.count),
        ));
    }
    for (name, v) in [
        ("bounds.min", set.bounds.min),
        ("bounds.max", set.bounds.max),
    ] {
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(err(
                format!("{at}.{name}[{i}]"),
                "expected a finite number".into(),
            ));
        }
    }
    for i in 0..3 {
        if set.bounds.min[i] > set.bounds.max[i] {
            return Err(err(
                place("bounds"),
                format!(
                    "min[{i}] = {} is above max[{i}] = {}",
                    set.bounds.min[i], set.bounds.max[i]
                ),
            ));
        }
    }
    let interval = |name: &str, v: [f64; 2], lowest: f64, lowest_open: bool, highest: f64| {
        let ok = v.iter().all(|x| x.is_finite())
            && v[0] <= v[1]
            && if lowest_open {
                v[0] > lowest
            } else {
                v[0] >= lowest
            }
            && v[1] <= highest;
        if ok {
            Ok(())
        } else {
            let open = if lowest_open { "(" } else { "[" };
            Err(err(
                place(name),
                format!(
                    "expected [lo, hi] with lo ≤ hi inside {open}{lowest}, {highest}], got [{}, {}]",
                    v[0], v[1]
                ),
            ))
        }
    };
    interval("luminance", set.luminance, 0.0, false, f64::MAX)?;
    if let Some(r) = set.range {
        interval("range", r, 0.0, true, f64::MAX)?;
    }
    match set.kind {
        LightSetKind::Point => {
            for (name, v) in [("cone_angle", &set.cone_angle), ("exponent", &set.exponent)] {
                if v.is_some() {
                    return Err(err(place(name), "not a field of a point light set".into()));
                }
            }
        }
        LightSetKind::Spot => {
            interval(
                "cone_angle",
                set.cone_angle.unwrap_or(DEFAULT_CONE_ANGLE),
                0.0,
                true,
                180.0,
            )?;
            interval(
                "exponent",
                set.exponent.unwrap_or(DEFAULT_SPOT_EXPONENT),
                0.0,
                false,
                f64::MAX,
            )?;
        }
    }
    Ok(())
}

struct Draw(Pcg32);

impl Draw {
    fn unit(&mut self) -> f64 {
        self.0.next_u32() as f64 * (1.0 / 4_294_967_296.0)
    }

    fn between(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

/// The lights of one (already checked) set.
pub fn generate(set: &LightSetFile) -> Vec<Light> {
    let mut rng = Draw(Pcg32::new(set.seed, STREAM));
    let (min, max) = (DVec3::from(set.bounds.min), DVec3::from(set.bounds.max));
    let falloff = set.falloff.unwrap_or(Falloff::None);
    let cone = set.cone_angle.unwrap_or(DEFAULT_CONE_ANGLE);
    let spot_exponent = set.exponent.unwrap_or(DEFAULT_SPOT_EXPONENT);
    (0..set.count)
        .map(|_| {
            let position = DVec3::new(
                rng.between(min.x, max.x),
                rng.between(min.y, max.y),
                rng.between(min.z, max.z),
            );
            let luminance = rng.between(set.luminance[0], set.luminance[1]);
            // Weights in [0.05, 1) keep every chroma's sum well away from zero.
            let chroma = DVec3::new(
                rng.between(0.05, 1.0),
                rng.between(0.05, 1.0),
                rng.between(0.05, 1.0),
            );
            let color = luminance * chroma / (chroma.x + chroma.y + chroma.z);
            let range = set.range.map(|r| rng.between(r[0], r[1]));
            let kind = match set.kind {
                LightSetKind::Point => LightKind::Point { position },
                LightSetKind::Spot => {
                    // Aims are uniform over the downward hemisphere, where a
                    // scene's surfaces usually are.
                    let cos_down = rng.unit();
                    let azimuth = rng.between(0.0, std::f64::consts::TAU);
                    let sin_down = (1.0 - cos_down * cos_down).max(0.0).sqrt();
                    let direction = DVec3::new(
                        sin_down * azimuth.cos(),
                        -cos_down,
                        sin_down * azimuth.sin(),
                    );
                    LightKind::Spot {
                        position,
                        direction: direction.normalize(),
                        cone_angle_deg: rng.between(cone[0], cone[1]),
                        exponent: rng.between(spot_exponent[0], spot_exponent[1]),
                    }
                }
            };
            Light {
                kind,
                color,
                range,
                falloff,
            }
        })
        .collect()
}
