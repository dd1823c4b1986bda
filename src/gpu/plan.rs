//! What a frame shades and how, decided before any band: its lights packed
//! in runs, whether it culls them (and, if so, the light grid), and the
//! pipeline it needs: the light loops it has lights for, the pixels an
//! invocation shades, the specular model, the AOVs.

use std::time::Instant;

use glam::DVec3;

use super::cull::LightGrid;
use super::shade::{Culling, FrameStats, RenderOptions};
use super::types::{
    LOOP_DIRECTIONAL, LOOP_LISTED_POINTS, LOOP_LISTED_SPOTS, LOOP_PLAIN_POINTS, LOOP_PLAIN_SPOTS,
    LOOP_POINTS, LOOP_SPOTS, PackedLights, Run, SPECULAR_BLINN, SPECULAR_PHONG, ShadeConstants,
    kind_groups,
};
use crate::gbuffer::GBuffer;
use crate::scene::{Light, Scene, SpecularModel};

/// Below this many ranged lights, [`Culling::Auto`] shades without lists:
/// building and walking them costs more than the lights they skip
/// (measured on lavapipe at 1080p: even at 16; see docs/performance.md).
pub const AUTO_CULLING_MIN_LIGHTS: u32 = 16;

/// Which specialisation of `shade.comp` a frame uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(super) struct PipelineKey {
    pub specular_model: u32,
    pub pixels_per_invocation: u32,
    pub loops: u32,
    pub aovs: bool,
    /// Texels of four bands per spectrum; 0 for an RGB frame.
    pub band_texels: u32,
}

/// Texels of four bands a spectrum of `scene` takes (0: an RGB scene).
pub(super) fn band_texels(scene: &Scene) -> u32 {
    scene
        .spectral
        .as_ref()
        .map_or(0, |s| s.bands.count.div_ceil(4))
}

/// The lights as the GPU packs them: a spectral scene's carry the index
/// of their spectrum in place of a colour (`color.x`; exact in f32 for
/// the light counts allowed).
fn packed_lights(scene: &Scene) -> std::borrow::Cow<'_, [Light]> {
    if scene.spectral.is_none() {
        return std::borrow::Cow::Borrowed(&scene.lights);
    }
    scene
        .lights
        .iter()
        .enumerate()
        .map(|(k, l)| Light {
            color: DVec3::new(k as f64, 0.0, 0.0),
            ..*l
        })
        .collect()
}

/// A frame, planned.
pub(super) struct FramePlan {
    pub lights: PackedLights,
    /// The ranged lights binned, when the frame culls.
    pub grid: Option<LightGrid>,
    pub key: PipelineKey,
    /// The push constants but the band's and the window's fields.
    pub push: ShadeConstants,
    /// Lights, and light pairs, that every pixel takes (the listed ones
    /// come on top).
    pub every_pixel_lights: u32,
    pub every_pixel_pairs: u32,
    /// The stats known before shading: the choices, and the grid's time.
    pub stats: FrameStats,
    /// Whether the frame's lights and materials have gone to the device
    /// (with the first band that is submitted).
    pub uploaded: bool,
}

impl FramePlan {
    /// Plans `scene` over `g`, `px` pixels an invocation.
    pub fn new(scene: &Scene, g: &GBuffer, options: &RenderOptions, px: u32) -> FramePlan {
        let packed = packed_lights(scene);
        let groups = kind_groups(&packed);
        let lights = PackedLights::from_groups(&groups);
        let ranged = lights.ranged();
        let bounds = if ranged > 0 && options.culling != Culling::Off {
            covered_bounds(g)
        } else {
            None
        };
        let culled = bounds.is_some() && culls(options.culling, ranged);
        let mut stats = FrameStats {
            culled,
            pixels_per_invocation: px,
            ..FrameStats::default()
        };
        let started = Instant::now();
        let grid = match bounds {
            Some((lo, hi)) if culled => {
                let ranged: Vec<&Light> = groups[3].iter().chain(&groups[4]).copied().collect();
                Some(LightGrid::build(&ranged, lo, hi))
            }
            _ => None,
        };
        stats.cull_time_ns += started.elapsed().as_nanos() as u64;

        let runs = every_pixel_runs(&lights, culled);
        let mut push = ShadeConstants::for_scene(scene, g.width);
        [
            (push.directional_texel, push.directional_pairs),
            (push.plain_point_texel, push.plain_point_pairs),
            (push.point_texel, push.point_pairs),
            (push.plain_spot_texel, push.plain_spot_pairs),
            (push.spot_texel, push.spot_pairs),
        ] = runs.map(|run| (run.texel, run.pairs));
        let key = pipeline_key(scene, options, px, &runs, culled.then_some(&lights));
        FramePlan {
            every_pixel_lights: runs.iter().map(|r| r.lights).sum(),
            every_pixel_pairs: runs.iter().map(|r| r.pairs).sum(),
            lights,
            grid,
            key,
            push,
            stats,
            uploaded: false,
        }
    }

    /// The pipeline a frame of `scene` will need, planned from the light
    /// counts alone (over a G-buffer with covered pixels).
    pub fn key_for(scene: &Scene, options: &RenderOptions, px: u32) -> PipelineKey {
        let lights = PackedLights::layout_of(&scene.lights);
        let culled = culls(options.culling, lights.ranged());
        let runs = every_pixel_runs(&lights, culled);
        pipeline_key(scene, options, px, &runs, culled.then_some(&lights))
    }
}

/// Whether a frame with `ranged` lights that have a range culls them.
fn culls(culling: Culling, ranged: u32) -> bool {
    match culling {
        Culling::Auto => ranged >= AUTO_CULLING_MIN_LIGHTS,
        Culling::On => ranged > 0,
        Culling::Off => false,
    }
}

/// The runs of lights that every pixel takes, in the order of the pixel's
/// sequence and of `LOOP_*`: directional, plain points, other points (but
/// the ranged ones when the frame culls), plain spots, other spots.
fn every_pixel_runs(lights: &PackedLights, culled: bool) -> [Run; 5] {
    let (points, spots) = if culled {
        (lights.falloff_points, lights.falloff_spots)
    } else {
        (lights.attenuated_points(), lights.attenuated_spots())
    };
    [
        lights.directional,
        lights.plain_points,
        points,
        lights.plain_spots,
        spots,
    ]
}

/// The pipeline a frame needs: its loops are those with lights, the
/// listed ones when it culls (`listed` then holds the lights).
fn pipeline_key(
    scene: &Scene,
    options: &RenderOptions,
    px: u32,
    runs: &[Run; 5],
    listed: Option<&PackedLights>,
) -> PipelineKey {
    let listed_pairs = |r: fn(&PackedLights) -> Run| listed.map_or(0, |l| r(l).pairs);
    let pairs = runs.map(|r| r.pairs).into_iter().chain([
        listed_pairs(|l| l.ranged_points),
        listed_pairs(|l| l.ranged_spots),
    ]);
    let bits = [
        LOOP_DIRECTIONAL,
        LOOP_PLAIN_POINTS,
        LOOP_POINTS,
        LOOP_PLAIN_SPOTS,
        LOOP_SPOTS,
        LOOP_LISTED_POINTS,
        LOOP_LISTED_SPOTS,
    ];
    let loops = pairs
        .zip(bits)
        .filter(|&(p, _)| p > 0)
        .fold(0, |loops, (_, bit)| loops | bit);
    PipelineKey {
        specular_model: match scene.specular_model {
            SpecularModel::Phong => SPECULAR_PHONG,
            SpecularModel::Blinn => SPECULAR_BLINN,
        },
        pixels_per_invocation: px,
        loops,
        aovs: options.aovs,
        band_texels: band_texels(scene),
    }
}

/// The box around every covered pixel's position.
fn covered_bounds(g: &GBuffer) -> Option<(DVec3, DVec3)> {
    use rayon::prelude::*;
    let join = |a: Option<(DVec3, DVec3)>, b: Option<(DVec3, DVec3)>| match (a, b) {
        (Some((l0, h0)), Some((l1, h1))) => Some((l0.min(l1), h0.max(h1))),
        (a, b) => a.or(b),
    };
    (0..g.pixel_count())
        .into_par_iter()
        .with_min_len(1 << 14)
        .filter(|&i| !g.is_empty_pixel(i))
        .map(|i| {
            let p = DVec3::from(g.position[i].map(f64::from));
            Some((p, p))
        })
        .reduce(|| None, join)
}
