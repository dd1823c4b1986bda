//! `devices`, and choosing one.

use super::{SCENE, code, run, text, write_scene};

#[test]
fn devices_lists_the_default_device() {
    let dir = tempfile::tempdir().unwrap();
    let o = run(dir.path(), "devices");
    assert_eq!(code(&o), 0);
    let (out, _) = text(&o);
    assert!(
        out.contains("(default)") && out.contains("max storage buffer range"),
        "{out}"
    );
    let o = run(dir.path(), "devices --json");
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(!doc["devices"].as_array().unwrap().is_empty());
    assert!(doc["devices"][0]["subgroup_size"].as_u64().unwrap() > 0);
    for device in doc["devices"].as_array().unwrap() {
        // A GPU that can cull on the device does; one that cannot says why.
        let able = !device["cull_workgroup"].is_null();
        let expected = match device["device_type"].as_str().unwrap() {
            "discrete GPU" | "integrated GPU" | "virtual GPU" if able => "device",
            _ => "host",
        };
        assert_eq!(device["auto_culling"], expected, "{device}");
        let reason = device["auto_culling_reason"].as_str().unwrap();
        match device["device_type"].as_str().unwrap() {
            "CPU" if able => assert!(reason.contains("host's own cores"), "{reason}"),
            _ if !able => assert!(reason.contains("cannot build tile lists"), "{reason}"),
            _ => {}
        }
    }
    // lavapipe: eight lanes, with the subgroup operations device culling
    // takes, and their size fixed.
    if let Some(lavapipe) = doc["devices"]
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["name"].as_str().unwrap().contains("llvmpipe"))
    {
        assert_eq!(lavapipe["cull_workgroup"], 8, "{lavapipe}");
    }
    assert!(
        out.contains("--culling auto builds tile lists on the "),
        "{out}"
    );
    let o = run(dir.path(), "render x.json -o y.exr --device no-such-gpu");
    assert_eq!(
        code(&o),
        1,
        "a missing scene is reported before the device is opened"
    );
}

#[test]
fn a_device_that_does_not_exist_exits_4() {
    let dir = tempfile::tempdir().unwrap();
    write_scene(dir.path(), "scene.json", SCENE);
    let o = run(
        dir.path(),
        "render scene.json -o out.exr --device no-such-gpu",
    );
    assert_eq!(code(&o), 4, "{:?}", text(&o));
    assert!(text(&o).1.contains("no-such-gpu"));
    assert!(!dir.path().join("out.exr").exists());
}
