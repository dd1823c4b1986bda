//! Per-pixel colours: lights that show them, a G-buffer painted with
//! random ones, and its file.

use std::path::Path;

use vkshade::{GBuffer, GBufferLayout, GBufferOutput, Scene};

use super::*;

/// The lights every test here shades with: ranged and unranged, all kinds.
pub fn lights() -> Vec<vkshade::Light> {
    let mut lights = vec![
        point([0.5, 3.0, 2.0], [2.0, 1.5, 1.0]),
        directional([-0.3, -1.0, -0.2], [0.4, 0.4, 0.45]),
        spot(
            [0.0, 4.0, 0.5],
            [0.0, -1.0, -0.1],
            60.0,
            4.0,
            [3.0, 2.8, 2.5],
        ),
    ];
    lights.extend(light_set("point", 300, 5, 0.2, r#", "range": [0.5, 1.5]"#));
    lights
}

/// A small G-buffer of the demo with random colours (a fixed seed), some
/// of them 0 and some above 1.
pub fn colored(scene: &Scene, albedo: bool, gloss: bool) -> GBuffer {
    let g = gbuffer_of(scene);
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    let n = g.pixel_count();
    let mut random = |on: bool| -> Option<Vec<[f32; 3]>> {
        on.then(|| {
            (0..n)
                .map(|i| match i % 17 {
                    0 => [0.0; 3],
                    1 => [1.5, 2.0, 1.2],
                    _ => [next(), next(), next()],
                })
                .collect()
        })
    };
    let (a, s) = (random(albedo), random(gloss));
    g.with_colors(a, s).unwrap()
}

pub fn write(g: &GBuffer, path: &Path, layout: GBufferLayout, half: bool) {
    g.write_exr(path, &GBufferOutput { layout, half }).unwrap();
}

/// One single-part, ZIP-compressed EXR of `channels`.
pub fn write_single_part(
    path: &Path,
    size: (usize, usize),
    channels: Vec<exr::prelude::AnyChannel<exr::prelude::FlatSamples>>,
) {
    use exr::prelude::*;
    let layer = Layer::new(
        size,
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(channels.into_iter().collect()),
    );
    Image::from_layer(layer).write().to_file(path).unwrap();
}
