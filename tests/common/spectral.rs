//! Spectral scenes: one with every form of spectrum and every light type.

/// A 36-band scene with every form of spectral value and every light
/// type, a set of ranged lights (blackbodies), at `w`×`h`.
pub fn every_form(w: u32, h: u32, specular: &str) -> String {
    format!(
        r#"{{"spectral": {{"start_nm": 380, "end_nm": 730, "step_nm": 10}},
        "camera": {{"position": [0, 2.6, 7.8]}}, "specular_model": "{specular}",
        "ambient": {{"illuminant": "E"}}, "background": {{"blackbody_k": 8000}},
        "materials": [
          {{"ka": 0.02, "diffuse": {{"samples": [[400, 0.1], [550, 0.7], [700, 0.3]]}}, "exponent": 20}},
          {{"ka": 0.03, "diffuse": [0.8, 0.3, 0.1], "specular": {{"illuminant": "A"}}, "exponent": 60}},
          {{"ka": 0.01, "diffuse": [{ramp}], "exponent": 5, "ks": 0.4}},
          {{"ka": 0.02, "exponent": 0}}],
        "lights": [
          {{"type": "point", "position": [2, 3, 2], "color": {{"illuminant": "D65"}}, "luminance": 3}},
          {{"type": "spot", "position": [-2, 4, 1], "direction": [0.3, -1, 0], "cone_angle": 50,
            "exponent": 4, "color": {{"blackbody_k": 3000}}, "luminance": 2, "range": 9,
            "falloff": "inverse_square"}},
          {{"type": "spot", "position": [1, 3, 3], "direction": [0, -1, -0.5], "cone_angle": 90,
            "color": [0.2, 0.9, 0.4]}},
          {{"type": "directional", "direction": [0, -1, -0.5], "color": {{"illuminant": "A"}},
            "intensity": 0.3}},
          {{"type": "point", "position": [-1, 1.5, 2], "color": {{"samples": [[585, 0], [589, 1], [600, 0]]}},
            "luminance": 1}}],
        "light_sets": [{{"kind": "point", "count": 60, "seed": 1,
          "bounds": {{"min": [-4, 0.3, -4], "max": [4, 2, 4]}}, "luminance": [0.1, 0.5],
          "range": [1, 3], "falloff": "inverse_square"}},
          {{"kind": "spot", "count": 20, "seed": 2, "bounds": {{"min": [-4, 2, -4], "max": [4, 3, 4]}},
          "luminance": [0.2, 0.6], "range": [3, 6]}}],
        "gbuffer": {{"procedural": {{"preset": "demo", "width": {w}, "height": {h}}}}}}}"#,
        ramp = (0..36)
            .map(|i| format!("{:.3}", 0.1 + 0.8 * i as f64 / 35.0))
            .collect::<Vec<_>>()
            .join(", ")
    )
}
