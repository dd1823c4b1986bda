//! What a frame shades and how, decided before any band and not changed
//! after: its lights packed in runs, whether it culls them (and, if so,
//! the light grid), the pixels an invocation shades, the rows of a band,
//! and the pipeline it needs (the light loops it has lights for, the
//! specular model, the AOVs, a spectral frame's band texels).

use glam::DVec3;

use super::adapter::{DeviceInfo, DeviceType};
use super::cull::{FrameGrid, GridPlan};
use super::limits::band_rows;
use super::options::{CullMethod, Culling, FrameStats, RenderOptions, timed};
use super::pack::lights::{PackedLights, Run, kind_groups};
use super::pack::spectral::{lights_by_spectrum_row, spectrum_texels};
use super::types::{
    LOOP_DIRECTIONAL, LOOP_LISTED_POINTS, LOOP_LISTED_SPOTS, LOOP_PLAIN_POINTS, LOOP_PLAIN_SPOTS,
    LOOP_POINTS, LOOP_SPOTS, SPEC_AOVS, SPEC_COUNT_LIGHTS, SPEC_FRESNEL, SPEC_LOOPS,
    SPEC_PRINCIPLED_DIFFUSE, SPEC_PX, SPEC_SPECTRUM_TEXELS, SPEC_SPECULAR_MODEL,
    SPEC_WORKGROUP_ROWS, SPECULAR_BLINN, SPECULAR_GGX, SPECULAR_PHONG, ShadeConstants, TILE,
};
use crate::error::{Error, Result};
use crate::scene::{DiffuseModel, Fresnel, Scene, SpecularModel};

/// Which specialisation of `shade.comp` a frame uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(super) struct PipelineKey {
    pub specular_model: u32,
    pub pixels_per_invocation: u32,
    pub loops: u32,
    pub aovs: bool,
    /// Texels of four bands per spectrum; 0 for an RGB frame.
    pub spectrum_texels: u32,
    /// Whether a material has the Principled Fresnel (GGX frames only).
    pub fresnel: bool,
    /// Whether a material has the Principled diffuse.
    pub principled_diffuse: bool,
}

impl PipelineKey {
    /// The per-band sums a spectral pixel carries between light windows:
    /// diffuse and specular, and the Principled Fresnel's (`shade.comp`'s
    /// `PARTIAL_SPECTRA`).
    pub fn partial_spectra(&self) -> u32 {
        2 + u32::from(self.fresnel)
    }

    /// Its specialization constants, as (`constant_id`, value).
    pub fn specialization(&self) -> [(u32, u32); 9] {
        [
            (SPEC_SPECULAR_MODEL, self.specular_model),
            (SPEC_PX, self.pixels_per_invocation),
            (SPEC_LOOPS, self.loops),
            (SPEC_WORKGROUP_ROWS, TILE / self.pixels_per_invocation),
            (SPEC_COUNT_LIGHTS, u32::from(self.aovs)),
            (SPEC_AOVS, u32::from(self.aovs)),
            (SPEC_SPECTRUM_TEXELS, self.spectrum_texels),
            (SPEC_FRESNEL, u32::from(self.fresnel)),
            (SPEC_PRINCIPLED_DIFFUSE, u32::from(self.principled_diffuse)),
        ]
    }
}

/// A frame, planned.
pub(super) struct FramePlan {
    pub lights: PackedLights,
    /// Where the frame culls.
    pub cull: CullMethod,
    /// The ranged lights' grid, when the frame culls: planned, and binned
    /// on the host before any band with host culling (on the device, with
    /// device culling).
    pub grid: Option<FrameGrid>,
    pub key: PipelineKey,
    /// The push constants, all except the band's and the window's fields.
    pub push: ShadeConstants,
    /// Lights, and light pairs, that every pixel takes (the listed ones
    /// come on top).
    pub every_pixel_lights: u32,
    pub every_pixel_pairs: u32,
    /// Rows a band has (the last may have fewer).
    pub band_rows: u32,
    /// The stats known before shading: the choices, and the grid's time.
    pub stats: FrameStats,
}

/// The pixels an invocation shades on a device by default: 8 on a CPU
/// device, where they share each light's fetch and the loop's overhead
/// (lavapipe: 1.5x over 1 on unculled points), 1 on a GPU, where more
/// pixels per invocation only add registers.
pub fn default_pixels_per_invocation(info: &DeviceInfo) -> u32 {
    if info.device_type == DeviceType::Cpu {
        8
    } else {
        1
    }
}

/// The pixels an invocation shades: as asked, or the device's choice,
/// which a spectral frame lowers until `px × band texels ≤ 18`: each pixel
/// keeps two sums per band texel, and lavapipe's compile time grows with
/// their number (36 bands: 2 pixels, about 2 s to compile; 4 pixels take
/// 7 s for 1.4× the speed, docs/performance.md).
fn pixels_per_invocation(info: &DeviceInfo, options: &RenderOptions, scene: &Scene) -> Result<u32> {
    let t = spectrum_texels(scene);
    let px = options.pixels_per_invocation.unwrap_or_else(|| {
        let px = default_pixels_per_invocation(info);
        if t == 0 {
            px
        } else {
            [8, 4, 2, 1]
                .into_iter()
                .find(|&p| p <= px && p * t <= 18)
                .unwrap_or(1)
        }
    });
    if ![1, 2, 4, 8].contains(&px) {
        return Err(Error::input(
            "the render options",
            "pixels_per_invocation",
            format!("must be 1, 2, 4 or 8, not {px}"),
        ));
    }
    Ok(px)
}

impl FramePlan {
    /// Plans `scene` over a frame `width × height` on a device described
    /// by `info`; `bounds` gives the box around the covered pixels'
    /// positions, asked for only when the frame culls.
    pub fn new(
        info: &DeviceInfo,
        scene: &Scene,
        (width, height): (u32, u32),
        bounds: impl FnOnce() -> Result<Option<(DVec3, DVec3)>>,
        options: &RenderOptions,
    ) -> Result<FramePlan> {
        let mut pack_time_ns = 0;
        let packed = timed(&mut pack_time_ns, || lights_by_spectrum_row(scene));
        let (groups, lights) = timed(&mut pack_time_ns, || {
            let groups = kind_groups(&packed);
            let lights = PackedLights::from_groups(&groups);
            (groups, lights)
        });
        let ranged = lights.ranged();
        if let (Culling::Device, true, Some(why)) = (
            options.culling,
            ranged > 0,
            super::options::device_culling_unavailable(info),
        ) {
            return Err(Error::input("the render options", "culling", why));
        }
        let mut cull = options.culling.method(ranged, info);
        let bounds = if cull != CullMethod::None {
            bounds()?
        } else {
            None
        };
        if bounds.is_none() {
            cull = CullMethod::None;
        }
        let culled = bounds.is_some();
        let (key, runs) = pipeline_key(info, scene, options, &lights, culled)?;
        let mut stats = FrameStats {
            culled,
            cull_method: cull,
            pixels_per_invocation: key.pixels_per_invocation,
            pack_time_ns,
            ..FrameStats::default()
        };
        // Device culling bins the grid on the device, but on a CPU device
        // (unless told otherwise), where the host bins it faster.
        stats.grid_on_device = cull == CullMethod::Device
            && options
                .device_grid
                .unwrap_or(info.device_type != DeviceType::Cpu);
        let grid = bounds.map(|(lo, hi)| {
            timed(&mut stats.cull_time_ns, || {
                let grid = FrameGrid::new(GridPlan::new(&groups.ranged(), lo, hi));
                stats.grid_cells = grid.plan.cells() as u64;
                if !stats.grid_on_device {
                    grid.host();
                }
                grid
            })
        });

        let mut push = ShadeConstants::for_scene(scene, width);
        [
            (push.directional_texel, push.directional_pairs),
            (push.plain_point_texel, push.plain_point_pairs),
            (push.point_texel, push.point_pairs),
            (push.plain_spot_texel, push.plain_spot_pairs),
            (push.spot_texel, push.spot_pairs),
        ] = runs.map(|run| (run.texel, run.pairs));
        let band_rows = band_rows(
            info,
            width,
            height,
            options,
            key.spectrum_texels,
            key.partial_spectra(),
        );
        stats.band_rows = band_rows;
        Ok(FramePlan {
            every_pixel_lights: runs.iter().map(|r| r.lights).sum(),
            every_pixel_pairs: runs.iter().map(|r| r.pairs).sum(),
            lights,
            cull,
            grid,
            key,
            push,
            band_rows,
            stats,
        })
    }

    /// The pipeline a frame of `scene` will need, planned from the light
    /// counts alone (over a G-buffer with covered pixels).
    pub fn key_for(
        info: &DeviceInfo,
        scene: &Scene,
        options: &RenderOptions,
    ) -> Result<PipelineKey> {
        let lights = PackedLights::layout_of(&scene.lights);
        let culled = options.culling.method(lights.ranged(), info) != CullMethod::None;
        Ok(pipeline_key(info, scene, options, &lights, culled)?.0)
    }

    /// The frame's bands: (first row, rows) from the top.
    pub fn bands(&self, height: u32) -> impl Iterator<Item = (u32, u32)> {
        let rows = self.band_rows.max(1);
        (0..height.div_ceil(rows)).map(move |b| (b * rows, rows.min(height - b * rows)))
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

/// The pipeline a frame of `lights` needs (the one place it is worked
/// out, for planning and for `prepare` alike), and the runs every pixel
/// takes: its loops are those with lights, the listed ones when it culls.
fn pipeline_key(
    info: &DeviceInfo,
    scene: &Scene,
    options: &RenderOptions,
    lights: &PackedLights,
    culled: bool,
) -> Result<(PipelineKey, [Run; 5])> {
    let px = pixels_per_invocation(info, options, scene)?;
    let runs = every_pixel_runs(lights, culled);
    let listed = culled.then_some(lights);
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
    let key = PipelineKey {
        specular_model: match scene.specular_model {
            SpecularModel::Phong => SPECULAR_PHONG,
            SpecularModel::Blinn => SPECULAR_BLINN,
            SpecularModel::Ggx => SPECULAR_GGX,
        },
        pixels_per_invocation: px,
        loops,
        aovs: options.aovs,
        spectrum_texels: spectrum_texels(scene),
        fresnel: scene.specular_model == SpecularModel::Ggx
            && scene
                .materials
                .iter()
                .any(|m| m.fresnel == Fresnel::Principled),
        principled_diffuse: scene
            .materials
            .iter()
            .any(|m| m.diffuse_model == DiffuseModel::Principled),
    };
    Ok((key, runs))
}
