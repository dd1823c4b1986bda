//! The fixed suite: small frames of the demo's geometry, each lit to
//! exercise one part of the model or of the machinery.

use std::path::Path;

use super::{Case, Expects};
use crate::gbuffer::GBuffer;
use crate::gpu::Culling;
use crate::scene::Scene;

/// The frame size of most cases: small enough that the whole suite runs in
/// seconds on a CPU device, big enough for every object to cover pixels.
const W: u32 = 64;
const H: u32 = 40;

const PERSPECTIVE: &str = r#"{"position": [0.5, 3.2, 7.5]}"#;
const ORTHOGRAPHIC: &str = r#"{"direction": [-0.3, -0.6, -1.0]}"#;
const POINT: &str = r#"{"type": "point", "position": [1.5, 2.5, 2.0], "color": [2.0, 1.8, 1.5]}"#;
const PARALLEL: &str =
    r#"{"type": "parallel", "direction": [-0.4, -1, -0.3], "color": [0.9, 0.85, 0.8]}"#;
const SPOT: &str = r#"{"type": "spot", "position": [0.3, 4, 1], "direction": [0, -1, -0.2],
    "cone_angle": 50, "exponent": 4, "color": [3, 2.8, 2.5]}"#;

/// Blender's materials, in the demo's order (floor, three spheres, an
/// object out of view, the box): Principled dielectric, tinted and
/// metallic, a Glossy BSDF over a Principled diffuse, Lambert with GGX and
/// the Principled Fresnel, and GGX below Cycles' roughness cut-off.
const GGX_MATERIALS: &[&str] = &[
    r#"{"principled": {"base_color": [0.55, 0.55, 0.58], "roughness": 0.5}}"#,
    r#"{"principled": {"base_color": [0.85, 0.2, 0.15], "specular": 0.8, "specular_tint": 0.7, "roughness": 0.3}}"#,
    r#"{"principled": {"base_color": [0.95, 0.64, 0.54], "metallic": 1, "roughness": 0.25}}"#,
    r#"{"diffuse": [0.2, 0.25, 0.3], "specular": [0.9, 0.75, 0.3], "roughness": 0.4,
        "diffuse_model": "principled"}"#,
    r#"{"diffuse": [0.3, 0.8, 0.35], "roughness": 0.6, "fresnel": "principled",
        "f0": [0.9, 0.6, 0.2], "ior": 2.5}"#,
    r#"{"diffuse": [0.8, 0.8, 0.8], "roughness": 0.01, "ka": 2}"#,
];

/// A case's scene, written as a scene file would be.
#[derive(Clone)]
struct Spec {
    camera: &'static str,
    model: &'static str,
    /// Every material's exponent, or the default table's.
    exponent: Option<f64>,
    lights: Vec<String>,
    sets: Vec<String>,
    size: (u32, u32),
    /// The `spectral` block of a spectral case (docs/spectral.md).
    spectral: Option<&'static str>,
    /// The materials, in place of the default table's.
    materials: Option<&'static [&'static str]>,
}

impl Spec {
    fn new(lights: &[&str]) -> Spec {
        Spec {
            camera: PERSPECTIVE,
            model: "phong",
            exponent: None,
            lights: lights.iter().map(|l| l.to_string()).collect(),
            sets: Vec::new(),
            size: (W, H),
            spectral: None,
            materials: None,
        }
    }

    fn scene(&self, name: &str) -> (Scene, GBuffer) {
        let exponents = match self.exponent {
            Some(n) => [n; 6],
            None => [16.0, 64.0, 500.0, 32.0, 1.0, 8.0],
        };
        let table = exponents
            .iter()
            .zip([
                "[0.55, 0.55, 0.58]",
                "[0.85, 0.2, 0.15]",
                "[0.15, 0.6, 0.85]",
                "[0.9, 0.75, 0.3]",
                "[0.3, 0.8, 0.35]",
                "[0.8, 0.8, 0.8]",
            ])
            .map(|(n, d)| format!(r#"{{"diffuse": {d}, "exponent": {n}, "ks": 0.6}}"#));
        let materials: Vec<String> = match self.materials {
            Some(own) => own.iter().map(|m| m.to_string()).collect(),
            None => table.collect(),
        };
        let spectral = self
            .spectral
            .map_or(String::new(), |b| format!(r#""spectral": {b}, "#));
        let json = format!(
            r#"{{{spectral}"camera": {}, "ambient": [0.02, 0.02, 0.025], "background": [0.05, 0.05, 0.06],
                "specular_model": "{}", "materials": [{}], "lights": [{}], "light_sets": [{}],
                "gbuffer": {{"procedural": {{"preset": "demo", "width": {}, "height": {},
                             "view_height": 7}}}}}}"#,
            self.camera,
            self.model,
            materials.join(", "),
            self.lights.join(", "),
            self.sets.join(", "),
            self.size.0,
            self.size.1
        );
        let label = format!("<selftest {name}>");
        let scene = Scene::parse(&json, &label, Path::new("."))
            .unwrap_or_else(|e| panic!("the selftest case {name} is not a valid scene: {e}"));
        let g = GBuffer::for_scene(&scene).expect("a procedural G-buffer");
        (scene, g)
    }
}

/// A light set of `count` lights of `kind` (`extra` adds fields).
fn set(kind: &str, count: u32, seed: u32, extra: &str) -> String {
    dim_set(kind, count, seed, 0.05, 0.3, extra)
}

/// A light set with luminances in `[lo, hi)`.
fn dim_set(kind: &str, count: u32, seed: u32, lo: f64, hi: f64, extra: &str) -> String {
    format!(
        r#"{{"kind": "{kind}", "count": {count}, "seed": {seed},
            "bounds": {{"min": [-5, 0.2, -5], "max": [5, 3.5, 5]}},
            "luminance": [{lo}, {hi}]{extra}}}"#
    )
}

fn spot(cone: f64, exponent: f64) -> String {
    format!(
        r#"{{"type": "spot", "position": [0.2, 3.5, 0.5], "direction": [0.1, -1, -0.15],
            "cone_angle": {cone}, "exponent": {exponent}, "color": [3, 2.8, 2.5]}}"#
    )
}

struct Builder(Vec<Case>);

impl Builder {
    fn add(&mut self, name: &str, about: &str, spec: Spec) -> &mut Case {
        let (scene, gbuffer) = spec.scene(name);
        self.0.push(Case {
            name: name.into(),
            about: about.into(),
            seed: None,
            scene,
            gbuffer,
            aovs: false,
            culling: Culling::Auto,
            device_grid: None,
            band_rows: None,
            expects: Expects::default(),
        });
        self.0.last_mut().unwrap()
    }

    /// Adds a case of 40,000 dim unculled lights (`seed`'s) over 24 × 16
    /// pixels of `spec`: past lavapipe's loop budget, so its light loop is
    /// split over at least two dispatches (the case fails otherwise).
    fn add_windows(&mut self, name: &str, about: &str, mut spec: Spec, seed: u32) -> &mut Case {
        spec.sets
            .push(dim_set("point", 40_000, seed, 0.0005, 0.003, ""));
        spec.size = (24, 16);
        let case = self.add(name, about, spec);
        case.culling = Culling::Off;
        case.expects.light_windows = 2;
        case
    }

    /// Adds a case whose lights are culled on the device, every band's
    /// lists built there (the case fails otherwise).
    fn add_device_culled(&mut self, name: &str, about: &str, spec: Spec) -> &mut Case {
        let case = self.add(name, about, spec);
        case.culling = Culling::Device;
        case.expects.culled = Some(true);
        case.expects.on_device = true;
        case
    }
}

/// The fixed cases, in the order they run.
pub fn fixed_suite() -> Vec<Case> {
    let mut b = Builder(Vec::new());
    b.add("point", "one point light", Spec::new(&[POINT]));
    b.add("parallel", "one parallel light", Spec::new(&[PARALLEL]));
    b.add("spot", "one spot light", Spec::new(&[SPOT]));
    for cone in [10.0, 60.0, 120.0, 170.0, 180.0] {
        b.add(
            &format!("spot-cone-{cone}"),
            "a spot whose cone edge crosses the frame (180: a hemisphere)",
            Spec::new(&[&spot(cone, 2.0)]),
        );
    }
    for n in [0.0, 1.0, 50.0, 500.0] {
        b.add(
            &format!("spot-exponent-{n}"),
            "the spot's falloff exponent n_L",
            Spec::new(&[&spot(150.0, n)]),
        );
        let mut spec = Spec::new(&[POINT, PARALLEL]);
        spec.exponent = Some(n);
        b.add(
            &format!("specular-exponent-{n}"),
            "every material's specular exponent n_s",
            spec,
        );
    }
    b.add(
        "grazing",
        "light along the floor and tangent to the spheres",
        Spec::new(&[
            r#"{"type": "parallel", "direction": [1, -0.008, 0.1], "color": [2, 2, 2]}"#,
            r#"{"type": "point", "position": [-5, 1.0, 0], "color": [3, 3, 3]}"#,
        ]),
    );
    b.add(
        "back-facing",
        "lights under the floor and behind the objects",
        Spec::new(&[
            r#"{"type": "point", "position": [0, -1, 0], "color": [5, 5, 5]}"#,
            r#"{"type": "parallel", "direction": [0, 1, 0], "color": [1, 1, 1]}"#,
            r#"{"type": "point", "position": [0, 1, -8], "color": [4, 4, 4]}"#,
        ]),
    );
    let mut odd = Spec::new(&[POINT, SPOT, PARALLEL]);
    odd.sets.push(set("point", 40, 3, r#", "range": [1, 3]"#));
    let normals = b.add(
        "unnormalised-normals",
        "normals from 1e-3 to 1e3 long, renormalised per pixel",
        odd,
    );
    for (i, n) in normals.gbuffer.normal.iter_mut().enumerate() {
        let k = [1e-3, 0.05, 0.7, 1.0, 3.0, 40.0, 1e3][i % 7];
        *n = n.map(|c| c * k);
    }
    let empty = b.add(
        "empty-pixels",
        "a checkerboard of empty pixels inside the objects",
        Spec::new(&[POINT, PARALLEL]),
    );
    for i in 0..empty.gbuffer.pixel_count() {
        let (x, y) = (i % W as usize, i / W as usize);
        if (x / 3 + y / 3) % 2 == 0 {
            empty.gbuffer.normal[i] = [0.0; 3];
        }
    }
    let mixed = || {
        let mut s = Spec::new(&[POINT, PARALLEL, SPOT]);
        s.sets.push(set(
            "point",
            60,
            5,
            r#", "range": [1, 3], "falloff": "inverse_square""#,
        ));
        s.sets.push(set(
            "spot",
            20,
            6,
            r#", "cone_angle": [20, 120], "exponent": [0, 30]"#,
        ));
        s
    };
    b.add("perspective", "mixed lights, perspective camera", mixed());
    let mut ortho = mixed();
    ortho.camera = ORTHOGRAPHIC;
    b.add("orthographic", "mixed lights, orthographic camera", ortho);
    for n in [32.0, 500.0] {
        let mut blinn = mixed();
        blinn.model = "blinn";
        blinn.exponent = Some(n);
        b.add(
            &format!("blinn-phong-{n}"),
            "Blinn-Phong's half vector",
            blinn,
        );
    }
    // Back-facing normals lit from behind along the view ray: Blinn's half
    // vector h = v - u is nearly zero there, and only an explicit h keeps
    // its direction (an earlier kernel's 2 - 2 u.v erred by 0.3%).
    let mut behind = Spec::new(&[
        r#"{"type": "point", "position": [0.02, 0.01, -4], "color": [3, 3, 3]}"#,
        r#"{"type": "parallel", "direction": [0.004, -0.003, 1], "color": [0.5, 0.5, 0.5]}"#,
    ]);
    (behind.camera, behind.model, behind.exponent) =
        (r#"{"position": [0, 0, 30]}"#, "blinn", Some(200.0));
    let back_lit = b.add(
        "blinn-back-lit",
        "Blinn-Phong where the light is behind a back face, on the view ray",
        behind,
    );
    let g = &mut back_lit.gbuffer;
    for i in 0..g.pixel_count() {
        let (x, y) = ((i % W as usize) as f32, (i / W as usize) as f32);
        g.position[i] = [(x - 31.5) / 32.0 * 2.0, (19.5 - y) / 20.0 * 1.25, 0.0];
        // Facing away from the camera and nearly edge-on to it, so that
        // the small h lines up with it and makes a highlight.
        g.normal[i] = [1.0, 0.0, -0.06];
        g.material[i] = (i % 6) as u32;
    }
    let mut ranged = Spec::new(&[]);
    ranged.sets.push(set(
        "point",
        80,
        8,
        r#", "range": [0.5, 2.5], "falloff": "none""#,
    ));
    b.add("ranged", "ranged point lights, no falloff", ranged);
    let mut inverse = Spec::new(&[]);
    inverse
        .sets
        .push(set("point", 30, 9, r#", "falloff": "inverse_square""#));
    b.add(
        "inverse-square",
        "unranged inverse-square point lights",
        inverse,
    );
    let many_ranged = || {
        let mut s = Spec::new(&[PARALLEL]);
        s.sets.push(set(
            "point",
            600,
            10,
            r#", "range": [0.4, 1.5], "falloff": "inverse_square""#,
        ));
        s.sets.push(set(
            "spot",
            100,
            11,
            r#", "range": [2, 4], "cone_angle": [30, 160]"#,
        ));
        s
    };
    let on = b.add("culled", "700 ranged lights culled per tile", many_ranged());
    on.culling = Culling::Host;
    on.expects.culled = Some(true);
    let off = b.add(
        "unculled",
        "the same lights, every one on every pixel",
        many_ranged(),
    );
    off.culling = Culling::Off;
    off.expects.culled = Some(false);
    let bands = b.add("bands", "the frame shaded 3 rows at a time", mixed());
    bands.band_rows = Some(3);
    bands.expects.bands = H.div_ceil(3);
    let culled_bands = b.add("culled-bands", "culled, 5 rows at a time", many_ranged());
    (culled_bands.culling, culled_bands.band_rows) = (Culling::Host, Some(5));
    culled_bands.expects = Expects {
        bands: H.div_ceil(5),
        culled: Some(true),
        ..Expects::default()
    };
    // The same lists built on the device (the host's, bit for bit).
    b.add_device_culled(
        "device-culled",
        "700 ranged lights culled per tile on the device",
        many_ranged(),
    );
    // From a grid the device binned itself (atomics, a scan, a scatter).
    b.add_device_culled(
        "device-binned-grid",
        "culled on the device, from a grid the device binned",
        many_ranged(),
    )
    .device_grid = Some(true);
    let device_bands = b.add_device_culled(
        "device-culled-bands",
        "culled on the device, 5 rows at a time",
        many_ranged(),
    );
    (device_bands.band_rows, device_bands.expects.bands) = (Some(5), H.div_ceil(5));
    b.add_windows(
        "light-windows",
        "40,000 unculled lights: the light loop split over several dispatches",
        Spec::new(&[]),
        12,
    );
    let aovs = b.add("aovs", "ambient, diffuse, specular and lightcount", mixed());
    aovs.aovs = true;
    let mut many = mixed();
    many.sets
        .push(set("point", 2000, 13, r#", "range": [0.3, 1.2]"#));
    many.sets.push(set(
        "spot",
        400,
        14,
        r#", "range": [2, 5], "cone_angle": [10, 180], "exponent": [0, 500]"#,
    ));
    for k in 0..6 {
        let a = k as f64;
        many.lights.push(format!(
            r#"{{"type": "directional", "direction": [{}, -1, {}], "color": [0.03, 0.03, 0.04]}}"#,
            a.cos(),
            a.sin()
        ));
    }
    let many = b.add("many-mixed", "2,489 lights of every kind, with AOVs", many);
    many.aovs = true;

    // Spectral mode: every form of spectrum, culled blackbody sets, and
    // the most bands past one light window.
    let mut spectral = Spec::new(&[POINT, PARALLEL, SPOT]);
    spectral.spectral = Some(r#"{"start_nm": 380, "end_nm": 730, "step_nm": 10}"#);
    spectral.lights.extend([
        r#"{"type": "spot", "position": [-1.5, 4, 1.5], "direction": [0.3, -1, -0.2], "cone_angle": 70,
            "color": {"illuminant": "D65"}, "luminance": 2}"#
            .to_string(),
        r#"{"type": "point", "position": [2, 1.5, 1], "color": {"blackbody_k": 2700}, "luminance": 1.5,
            "falloff": "inverse_square", "range": 6}"#
            .to_string(),
        r#"{"type": "point", "position": [-2, 1.2, 2], "color": {"samples": [[575, 0], [589, 1], [600, 0]]},
            "luminance": 1}"#
            .to_string(),
    ]);
    spectral
        .sets
        .push(set("point", 300, 15, r#", "range": [0.5, 1.5]"#));
    let sp = b.add(
        "spectral-36",
        "36 bands: illuminants, a blackbody, a table, RGB upsampled, culled blackbody sets, AOVs",
        spectral.clone(),
    );
    (sp.aovs, sp.culling) = (true, Culling::Host);
    sp.expects.culled = Some(true);
    b.add_device_culled(
        "spectral-36-device",
        "the 36-band frame with its blackbody sets culled on the device",
        spectral,
    );
    // Blender's own materials as Cycles 3.4 shades them.
    let ggx = {
        let mut s = mixed();
        (s.model, s.materials) = ("ggx", Some(GGX_MATERIALS));
        s
    };
    b.add(
        "ggx-principled",
        "GGX: Principled dielectric, tinted and metallic, Glossy, the Principled diffuse, AOVs",
        ggx.clone(),
    )
    .aovs = true;
    let mut ortho = ggx.clone();
    ortho.camera = ORTHOGRAPHIC;
    b.add("ggx-orthographic", "the GGX materials, orthographic", ortho);
    b.add_device_culled(
        "ggx-device-culled",
        "the GGX materials, their ranged lights culled on the device",
        ggx.clone(),
    );
    let mut ggx_spectral = ggx.clone();
    ggx_spectral.spectral = Some(r#"{"start_nm": 380, "end_nm": 730, "step_nm": 10}"#);
    b.add(
        "ggx-spectral-36",
        "the GGX materials in 36 bands: f0 upsampled, the Fresnel per band",
        ggx_spectral,
    )
    .aovs = true;
    let mut ggx_windows = Spec::new(&[]);
    (ggx_windows.model, ggx_windows.materials) = ("ggx", Some(GGX_MATERIALS));
    b.add_windows(
        "ggx-windows",
        "the GGX materials over 40,000 lights in several dispatches",
        ggx_windows,
        17,
    );
    let mut wide = Spec::new(&[]);
    wide.spectral = Some(r#"{"start_nm": 380, "end_nm": 695, "step_nm": 5}"#);
    b.add_windows(
        "spectral-64-windows",
        "64 bands, the most allowed, over 40,000 lights in several dispatches",
        wide,
        16,
    );
    b.0
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_fixed_cases_are_valid_and_uniquely_named() {
        let cases = super::fixed_suite();
        let names: std::collections::BTreeSet<&str> =
            cases.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names.len(), cases.len());
        for c in &cases {
            c.gbuffer.check(&c.name, c.scene.materials.len()).unwrap();
            assert!(c.gbuffer.pixel_count() > 0);
        }
    }
}
