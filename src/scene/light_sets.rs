//! Generated light sets (`light_sets` in docs/scene-format.md).
//!
//! The generator is PCG32 (`rand_pcg::Pcg32`, O'Neill's XSH-RR 64/32) seeded
//! with `Pcg32::new(seed, STREAM)`, and every number it draws is
//! `next_u32() / 2^32`, mapped linearly onto its interval. Draws happen in a
//! fixed order per light (position x, y, z; luminance; chroma weights r, g,
//! b; then range if given; for spots the aim's cosine and azimuth, the cone
//! angle and the exponent), so a seed gives the same lights on every
//! platform and with any thread count: sets are generated in parallel,
//! each task jumping its generator ahead to its first light. Tests pin the
//! first lights of a set and a digest of every light of two large sets,
//! so that a change to this order or to the generator is caught.

use glam::DVec3;
use rand_core::Rng;
use rand_pcg::Pcg32;
use rayon::prelude::*;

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

/// Uniform draws from PCG32, as the format defines them: `next_u32() / 2^32`
/// mapped linearly (the selftest's random cases draw the same way).
pub(crate) struct Draw(pub(crate) Pcg32);

impl Draw {
    /// In `[0, 1)`.
    pub(crate) fn unit(&mut self) -> f64 {
        self.0.next_u32() as f64 * (1.0 / 4_294_967_296.0)
    }

    /// In `[lo, hi)` for `lo < hi`.
    pub(crate) fn between(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

/// The lights of one (already checked) set, collected (what the tests
/// pin).
#[cfg(test)]
fn generate(set: &LightSetFile) -> Vec<Light> {
    let mut lights = Vec::new();
    lights.par_extend(lights_of(set));
    lights
}

/// The lights of one (already checked) set, in order, generated in
/// parallel: light `i`'s draws start at draw `i × draws_per_light` of the
/// stream, so each thread's run of lights starts its generator there
/// (PCG jumps ahead in O(log n)) and the lights are the same as drawn one
/// after another.
pub(super) fn lights_of(set: &LightSetFile) -> impl IndexedParallelIterator<Item = Light> + '_ {
    drawn(set).map(|d| d.light)
}

/// A light of a set with the draws a spectral scene colours it by.
pub(super) struct Drawn {
    pub light: Light,
    /// Its luminance `Y`.
    pub luminance: f64,
    /// Its blackbody temperature, uniform in [2500, 9000) K: mapped from
    /// the chroma's red weight, so that a spectral scene's set has the same
    /// lights in the same places as an RGB one.
    pub temperature_k: f64,
}

/// Lights a parallel task generates at least.
const LIGHTS_PER_TASK: usize = 4096;

/// The lights of one (already checked) set with their draws, in order,
/// in parallel (see [`lights_of`]).
pub(super) fn drawn(set: &LightSetFile) -> impl IndexedParallelIterator<Item = Drawn> + '_ {
    (0..set.count as usize)
        .into_par_iter()
        .with_min_len(LIGHTS_PER_TASK)
        .map_init(
            || None::<Generator>,
            move |generator, i| {
                let i = i as u64;
                let g = match generator {
                    Some(g) if g.next == i => g,
                    _ => generator.insert(Generator::at(set, i)),
                };
                g.light()
            },
        )
}

/// A set's generator, at light `next`.
struct Generator<'a> {
    set: &'a LightSetFile,
    rng: Draw,
    next: u64,
    falloff: Falloff,
    cone: [f64; 2],
    spot_exponent: [f64; 2],
}

impl Generator<'_> {
    /// The draws one light of `set` takes: position (3), luminance,
    /// chroma (3), the range if the set has one, and a spot's aim (2),
    /// cone angle and exponent.
    fn draws_per_light(set: &LightSetFile) -> u64 {
        let range = u64::from(set.range.is_some());
        let spot = match set.kind {
            LightSetKind::Point => 0,
            LightSetKind::Spot => 4,
        };
        7 + range + spot
    }

    /// The generator of `set` at light `i`.
    fn at(set: &LightSetFile, i: u64) -> Generator<'_> {
        let mut rng = Pcg32::new(set.seed, STREAM);
        rng.advance(i.wrapping_mul(Generator::draws_per_light(set)));
        Generator {
            set,
            rng: Draw(rng),
            next: i,
            falloff: set.falloff.unwrap_or(Falloff::None),
            cone: set.cone_angle.unwrap_or(DEFAULT_CONE_ANGLE),
            spot_exponent: set.exponent.unwrap_or(DEFAULT_SPOT_EXPONENT),
        }
    }

    /// Light `next`, drawn in the format's order; moves to the next.
    fn light(&mut self) -> Drawn {
        let (set, rng) = (self.set, &mut self.rng);
        let (min, max) = (set.bounds.min, set.bounds.max);
        let position = DVec3::new(
            rng.between(min[0], max[0]),
            rng.between(min[1], max[1]),
            rng.between(min[2], max[2]),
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
                    cone_angle_deg: rng.between(self.cone[0], self.cone[1]),
                    exponent: rng.between(self.spot_exponent[0], self.spot_exponent[1]),
                }
            }
        };
        self.next += 1;
        Drawn {
            light: Light {
                kind,
                color,
                range,
                falloff: self.falloff,
            },
            luminance,
            temperature_k: 2500.0 + 6500.0 * (chroma.x - 0.05) / 0.95,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(kind: &str, seed: u64) -> LightSetFile {
        serde_json::from_str(&format!(
            r#"{{"kind": "{kind}", "count": 3, "seed": {seed}, "bounds": {{"min": [-1, 0, -1], "max": [1, 2, 1]}},
                "luminance": [1, 2], "range": [0.5, 1.5]}}"#
        ))
        .unwrap()
    }

    /// The first lights of a pinned set: a change to the generator or to
    /// the order of draws changes every scene that uses `light_sets`.
    #[test]
    fn a_seed_gives_the_pinned_lights() {
        let want = [
            (
                [
                    0.23416808573529124,
                    0.012570179533213377,
                    0.8785910606384277,
                ],
                [
                    -0.9386812945313934,
                    -0.14203129126690328,
                    -0.31417278621472555,
                ],
                37.85927520133555,
                [0.5715529874396007, 0.27524481740271844, 0.4953213561972719],
                0.7516718397382647,
            ),
            (
                [0.15067329723387957, 0.7781916530802846, 0.28303446155041456],
                [
                    -0.6637710938439314,
                    -0.22518613934516907,
                    -0.7132314754860787,
                ],
                49.11681984551251,
                [0.7762422419598327, 0.5465822824792149, 0.660297905837078],
                0.8338060881942511,
            ),
            (
                [
                    -0.9246797426603734,
                    0.21583291562274098,
                    -0.6542417905293405,
                ],
                [
                    -0.868966409163146,
                    -0.15979975531809032,
                    0.46836035052765335,
                ],
                44.67973931692541,
                [0.6245342968962054, 0.3231239661827317, 0.5482101753102152],
                0.5093676133546978,
            ),
        ];
        let got = generate(&set("spot", 42));
        assert_eq!(got.len(), 3);
        let close = |a: DVec3, b: [f64; 3]| (a - DVec3::from(b)).abs().max_element() < 1e-12;
        for (l, (p, d, cone, c, r)) in got.iter().zip(want) {
            let LightKind::Spot {
                position,
                direction,
                cone_angle_deg,
                exponent,
            } = l.kind
            else {
                panic!("a spot")
            };
            assert!(
                close(position, p) && close(direction, d) && close(l.color, c),
                "{l:?}"
            );
            assert!((cone_angle_deg - cone).abs() < 1e-12 && exponent == 1.0);
            assert!((l.range.unwrap() - r).abs() < 1e-12);
        }
    }

    #[test]
    fn same_seed_same_lights_other_seed_other_lights() {
        assert_eq!(generate(&set("point", 5)), generate(&set("point", 5)));
        assert_ne!(generate(&set("point", 5)), generate(&set("point", 6)));
    }

    #[test]
    fn lights_stay_inside_their_bounds_and_intervals() {
        let mut s = set("spot", 1);
        s.count = 5000;
        for l in generate(&s) {
            let LightKind::Spot {
                position,
                direction,
                cone_angle_deg,
                ..
            } = l.kind
            else {
                panic!()
            };
            assert!(
                position.cmpge(DVec3::new(-1.0, 0.0, -1.0)).all()
                    && position.cmple(DVec3::new(1.0, 2.0, 1.0)).all()
            );
            assert!((direction.length() - 1.0).abs() < 1e-12 && direction.y <= 0.0);
            assert!((20.0..=60.0).contains(&cone_angle_deg));
            let lum = l.color.x + l.color.y + l.color.z;
            assert!((1.0..=2.0).contains(&(lum + 1e-12)) && l.color.min_element() > 0.0);
            assert!((0.5..=1.5).contains(&l.range.unwrap()));
        }
    }

    /// FNV-1a over every f64 a light holds: position, colour, range,
    /// and a spot's aim, cone angle and exponent.
    fn digest(lights: &[Light]) -> u64 {
        let mut h = 0xcbf2_9ce4_8422_2325u64;
        let mut add = |v: f64| {
            h ^= v.to_bits();
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        };
        for l in lights {
            let position = match l.kind {
                LightKind::Point { position } | LightKind::Spot { position, .. } => position,
                LightKind::Directional { .. } => panic!("sets have no directional lights"),
            };
            position.to_array().into_iter().for_each(&mut add);
            l.color.to_array().into_iter().for_each(&mut add);
            l.range.into_iter().for_each(&mut add);
            if let LightKind::Spot {
                direction,
                cone_angle_deg,
                exponent,
                ..
            } = l.kind
            {
                direction.to_array().into_iter().for_each(&mut add);
                add(cone_angle_deg);
                add(exponent);
            }
        }
        h
    }

    /// Every light of two large sets, as the generator drew them one after
    /// another before it ran in parallel (digests recorded from `scene
    /// expand` of 7276123), and a few of them in full.
    #[test]
    fn large_sets_give_the_lights_they_gave_before() {
        let points: LightSetFile = serde_json::from_str(
            r#"{"kind": "point", "count": 1048576, "seed": 42,
                "bounds": {"min": [-6, 0.05, -6], "max": [6, 2.5, 6]},
                "range": [0.15, 0.2], "luminance": [0.0005, 0.0015], "falloff": "inverse_square"}"#,
        )
        .unwrap();
        let spots: LightSetFile = serde_json::from_str(
            r#"{"kind": "spot", "count": 100000, "seed": 7,
                "bounds": {"min": [-1, 0, -1], "max": [1, 2, 1]},
                "luminance": [1, 2], "cone_angle": [10, 80], "exponent": [1, 9]}"#,
        )
        .unwrap();
        let (p, s) = (generate(&points), generate(&spots));
        assert_eq!((p.len(), s.len()), (1 << 20, 100_000));
        assert_eq!(digest(&p), 0x0a42_2e15_9ae4_0392, "the million points");
        assert_eq!(digest(&s), 0xd66f_7e6a_08ce_595e, "the spots");
        // Light 1048575 of the points, past every task's first light.
        let LightKind::Point { position } = p[1_048_575].kind else {
            panic!("a point")
        };
        assert_eq!(
            position.to_array(),
            [-3.048000798560679, 1.5309103457257154, -4.6018408024683595]
        );
        assert_eq!(p[1_048_575].range, Some(0.17647647236008196));
        let LightKind::Spot {
            direction,
            cone_angle_deg,
            exponent,
            ..
        } = s[4096].kind
        else {
            panic!("a spot")
        };
        assert_eq!(
            direction.to_array(),
            [0.22061966615904524, -0.950921464478597, 0.2169685030085053]
        );
        assert_eq!(
            (cone_angle_deg, exponent),
            (19.17226197430864, 8.091862428933382)
        );
        assert_eq!(
            s[99_999].color.to_array(),
            [0.27100855672636376, 0.6128861040496572, 0.5606826455001664]
        );
    }

    /// Generated in parallel or drawn one light after another from the
    /// start of the stream: the same lights, for every kind of set.
    #[test]
    fn parallel_generation_draws_what_one_generator_draws() {
        for (kind, range) in [
            ("point", true),
            ("point", false),
            ("spot", true),
            ("spot", false),
        ] {
            let mut s = set(kind, 11);
            s.count = 3 * LIGHTS_PER_TASK as u64 + 77;
            if !range {
                s.range = None;
            }
            let mut one = Generator::at(&s, 0);
            let sequential: Vec<Light> = (0..s.count).map(|_| one.light().light).collect();
            assert_eq!(generate(&s), sequential, "{kind}, range {range}");
        }
    }
}
