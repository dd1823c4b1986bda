//! G-buffer EXR files as other programs write them, made here with the
//! `exr` crate: a test scene and its G-buffer, a second view, Blender's
//! channels for a view layer, and files of several parts.

use std::path::Path;

use exr::prelude::*;
use vkshade::{Camera, GBuffer, Scene};

use super::*;

pub fn scene() -> Scene {
    small_scene(vec![
        point([0.5, 3.0, 2.0], [2.0, 1.5, 1.0]),
        spot(
            [0.0, 4.0, 0.5],
            [0.0, -1.0, -0.1],
            50.0,
            4.0,
            [3.0, 2.5, 2.0],
        ),
        directional([-0.3, -1.0, -0.2], [0.4, 0.4, 0.4]),
    ])
}

/// The scene's G-buffer without the demo's painted colours: the files this
/// module builds by hand hold the three geometric quantities only
/// (`tests/colors.rs` covers the colour channels).
pub fn plain_gbuffer_of(s: &Scene) -> GBuffer {
    GBuffer {
        albedo: None,
        gloss: None,
        ..gbuffer_of(s)
    }
}

/// The same scene seen by an orthographic camera, for a second view layer.
pub fn other_view() -> GBuffer {
    let mut s = scene();
    s.camera = Camera::Orthographic {
        direction: glam::DVec3::new(0.3, -0.6, -1.0).normalize(),
    };
    plain_gbuffer_of(&s)
}

/// One part's channels for `g` under Blender's names for `layer`, over the
/// data window `window` (in display coordinates, the display window being
/// `g`'s frame at the origin); pixels outside `g` hold zeros.
pub fn blender_channels(
    layer: &str,
    g: &GBuffer,
    window: IntegerBounds,
    half: bool,
) -> Vec<AnyChannel<FlatSamples>> {
    let (w, h) = (g.width as i64, g.height as i64);
    let inside = |x: i64, y: i64| (0..w).contains(&x) && (0..h).contains(&y);
    let sample = |f: &dyn Fn(usize) -> f32| {
        let mut out = Vec::with_capacity(window.size.area());
        for y in 0..window.size.1 as i64 {
            for x in 0..window.size.0 as i64 {
                let (gx, gy) = (window.position.0 as i64 + x, window.position.1 as i64 + y);
                out.push(if inside(gx, gy) {
                    f((gy * w + gx) as usize)
                } else {
                    0.0
                });
            }
        }
        if half {
            FlatSamples::F16(out.into_iter().map(f16::from_f32).collect())
        } else {
            FlatSamples::F32(out)
        }
    };
    let mut list = Vec::new();
    for (pass, data) in [("Position", &g.position), ("Normal", &g.normal)] {
        for (axis, name) in ["X", "Y", "Z"].iter().enumerate() {
            list.push(AnyChannel::new(
                format!("{layer}.{pass}.{name}").as_str(),
                sample(&|i| data[i][axis]),
            ));
        }
    }
    list.push(AnyChannel::new(
        format!("{layer}.IndexMA.X").as_str(),
        sample(&|i| g.material[i] as f32),
    ));
    list
}

pub fn part(
    channels: Vec<AnyChannel<FlatSamples>>,
    window: IntegerBounds,
    name: Option<&str>,
    encoding: Encoding,
) -> Layer<AnyChannels<FlatSamples>> {
    let mut attributes = match name {
        Some(n) => LayerAttributes::named(n),
        None => LayerAttributes::default(),
    };
    attributes.layer_position = window.position;
    Layer::new(
        window.size,
        attributes,
        encoding,
        AnyChannels::sort(channels.into()),
    )
}

pub fn write_parts(
    path: &Path,
    display: IntegerBounds,
    parts: Vec<Layer<AnyChannels<FlatSamples>>>,
) {
    Image::from_layers(ImageAttributes::new(display), parts)
        .write()
        .to_file(path)
        .unwrap();
}

pub fn frame(g: &GBuffer) -> IntegerBounds {
    IntegerBounds::from_dimensions((g.width as usize, g.height as usize))
}

/// A scene file over `gbuffer` (JSON) with materials for every ID of the
/// demo preset.
pub fn scene_json(gbuffer: &str) -> String {
    format!(
        r#"{{"camera": {{"position": [0, 2.6, 7.8]}}, "materials": [{{}}, {{}}, {{}}, {{}}, {{}}, {{}}],
            "lights": [{{"type": "point", "position": [0.5, 3, 2], "color": [2, 2, 2]}}],
            "gbuffer": {gbuffer}}}"#
    )
}

pub fn path(dir: &Path, name: &str) -> PathBuf {
    dir.join(name)
}
