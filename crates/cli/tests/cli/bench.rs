//! `bench`: sweeps, JSON and the plot.

use super::{code, run, text};

#[test]
fn bench_sweeps_and_reports_json_and_a_plot() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = run(
        d,
        "bench --lights 1,16 --resolution 64x36 --runs 1 --warmup 0 --json b.json --plot b.png",
    );
    let (out, err) = text(&o);
    assert_eq!(code(&o), 0, "{out}\n{err}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("b.json")).unwrap()).unwrap();
    let cases = report["cases"].as_array().unwrap();
    // ranged culled, ranged unculled, unranged: for 1 and 16 lights.
    assert_eq!(cases.len(), 6, "{report:#}");
    // Progress on stderr (not a terminal here): a line as each case
    // starts, counting the cases of the run.
    let started: Vec<&str> = err.lines().filter(|l| l.contains(" of 6: ")).collect();
    assert_eq!(started.len(), 6, "{err}");
    assert!(started[0].starts_with("vkshade: case 1 of 6: 1 Point lights 64x36 ranged culled"));
    assert!(started[5].starts_with("vkshade: case 6 of 6: 16 Point lights 64x36"));
    assert!(!out.contains(" of 6: "), "progress goes to stderr: {out}");
    for c in cases {
        assert!(c["device_ms"].as_f64().unwrap() > 0.0);
        assert!(c["cpu_ms"].as_f64().unwrap() > 0.0);
        let (done, effective) = (
            c["evaluations"].as_u64().unwrap(),
            c["effective_evaluations"].as_u64().unwrap(),
        );
        // The host's share: packing in every frame, culling only in a
        // culled one.
        let ms = |k: &str| c[k].as_f64().unwrap_or_else(|| panic!("{k} in {c}"));
        assert!(ms("pack_ms") > 0.0, "{c}");
        assert!(ms("host_ms") >= ms("pack_ms").min(ms("cull_ms")), "{c}");
        assert_eq!(ms("cull_ms") > 0.0, c["culled"].as_bool().unwrap(), "{c}");
        if c["culled"].as_bool().unwrap() {
            assert!(done <= effective);
        } else {
            assert_eq!(
                done, effective,
                "unculled shading evaluates every light at every covered pixel"
            );
        }
    }
    let png = ::image::open(d.join("b.png"))
        .expect("a readable plot")
        .to_rgb8();
    assert_eq!(png.dimensions(), (1200, 2400));
    // Three series (ranged culled, ranged unculled, unranged): the second
    // and third colours of the palette are drawn in the panels of every
    // case (device time, host time, throughput; the culling time and the
    // list efficiency have the culled series alone).
    for colour in [[0u8, 114, 178], [213, 94, 0]] {
        for (top, bottom) in [(0, 400), (400, 800), (1200, 1600)] {
            let found = (top..bottom)
                .flat_map(|y| (0..900).map(move |x| (x, y)))
                .any(|(x, y)| png.get_pixel(x, y).0 == colour);
            assert!(found, "{colour:?} in rows {top}..{bottom}");
        }
    }
}

#[test]
fn bench_reports_record_the_build_and_machine_and_compare_with_a_baseline() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sweep = "bench --resolution 48x27 --runs 3 --warmup 0 --no-cpu";
    let o = run(d, &format!("{sweep} --lights 4 --json old.json"));
    assert_eq!(code(&o), 0, "{:?}", text(&o));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("old.json")).unwrap()).unwrap();
    assert_eq!(report["vkshade_version"], env!("CARGO_PKG_VERSION"));
    for key in [
        "git_commit",
        "date",
        "device",
        "device_type",
        "driver",
        "vulkan_api",
        "cpu_model",
    ] {
        assert!(
            report[key].as_str().is_some_and(|s| !s.is_empty()),
            "{key}: {report:#}"
        );
    }
    assert!(report["cpu_cores"].as_u64().unwrap() >= 1);
    for c in report["cases"].as_array().unwrap() {
        let (median, min, spread) = (
            c["device_ms"].as_f64().unwrap(),
            c["device_min_ms"].as_f64().unwrap(),
            c["device_spread_ms"].as_f64().unwrap(),
        );
        assert!(min <= median && median <= min + spread, "{c}");
    }

    // Against itself: every case has its ratio, and the summary adds up.
    let o = run(d, &format!("{sweep} --lights 4,8 --baseline old.json"));
    let (out, err) = text(&o);
    assert_eq!(code(&o), 0, "{out}\n{err}");
    let n = report["cases"].as_array().unwrap().len();
    assert_eq!(out.matches("vs baseline: ").count(), n, "{out}");
    let summary = out
        .lines()
        .find(|l| l.starts_with("against the baseline: "))
        .unwrap_or_else(|| panic!("{out}"));
    assert!(
        summary.ends_with(&format!("{n} new")),
        "the 8-light cases: {summary}"
    );

    // A file that is not a report is refused before any work.
    std::fs::write(d.join("junk.json"), "{\"cases\": 3}").unwrap();
    let o = run(d, &format!("{sweep} --lights 4 --baseline junk.json"));
    assert_eq!(code(&o), 1);
    assert!(text(&o).1.contains("junk.json"), "{:?}", text(&o));
}

/// `--scene`: the user's scene as it is, and its light sets scaled to each
/// `--lights` count at constant density (the culled evaluations a pixel
/// stay about the same while the lights grow eightfold).
#[test]
fn bench_runs_the_users_scene_and_scales_its_light_sets() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    super::write_scene(
        d,
        "mine.json",
        r#"{"camera": {"position": [0, 2.6, 7.8]}, "materials": [{}],
            "lights": [{"type": "directional", "direction": [0, -1, 0], "color": [0.1, 0.1, 0.1]}],
            "light_sets": [
              {"kind": "point", "count": 300, "seed": 1, "bounds": {"min": [-5, 0.2, -5], "max": [5, 2, 5]},
               "luminance": [0.1, 0.3], "range": [0.5, 1.0]},
              {"kind": "spot", "count": 100, "seed": 2, "bounds": {"min": [-5, 2, -5], "max": [5, 4, 5]},
               "luminance": [0.1, 0.3], "range": [2, 3]}],
            "gbuffer": {"procedural": {"preset": "demo", "width": 96, "height": 54}}}"#,
    );
    let sweep = "bench --scene mine.json --runs 1 --warmup 0 --no-cpu --culling host";
    let o = run(d, &format!("{sweep} --json as-is.json"));
    assert_eq!(code(&o), 0, "{:?}", text(&o));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("as-is.json")).unwrap()).unwrap();
    let cases = report["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 1);
    assert_eq!(cases[0]["lights"], 401);
    assert_eq!(cases[0]["scene"], "mine.json");
    assert_eq!(
        (cases[0]["width"].as_u64(), cases[0]["height"].as_u64()),
        (Some(96), Some(54))
    );

    let o = run(d, &format!("{sweep} --lights 400,3200 --json scaled.json"));
    assert_eq!(code(&o), 0, "{:?}", text(&o));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("scaled.json")).unwrap()).unwrap();
    let cases = report["cases"].as_array().unwrap();
    let lights: Vec<u64> = cases
        .iter()
        .map(|c| c["lights"].as_u64().unwrap())
        .collect();
    assert_eq!(
        lights,
        [401, 3201],
        "the sets scaled to the count, the explicit light kept"
    );
    let evaluations: Vec<f64> = cases
        .iter()
        .map(|c| c["evaluations"].as_f64().unwrap())
        .collect();
    let growth = evaluations[1] / evaluations[0];
    assert!(
        (0.5..2.0).contains(&growth),
        "constant density: culled evaluations {evaluations:?} for 8x the lights"
    );

    // A scene without light sets cannot be scaled; a missing one fails.
    super::write_scene(
        d,
        "fixed.json",
        r#"{"camera": {"position": [0, 2.6, 7.8]}, "materials": [{}],
            "gbuffer": {"procedural": {"preset": "demo", "width": 16, "height": 9}}}"#,
    );
    let o = run(d, "bench --scene fixed.json --lights 10 --runs 1 --no-cpu");
    assert_eq!(code(&o), 1);
    assert!(text(&o).1.contains("has none"), "{:?}", text(&o));
    let o = run(d, "bench --scene missing.json --runs 1");
    assert_eq!(code(&o), 1);
    assert!(text(&o).1.contains("missing.json"), "{:?}", text(&o));
}

/// On a terminal (a pseudo-terminal through util-linux's `script`), the
/// bench draws a bar with the cases done of all instead of lines.
#[test]
fn bench_draws_a_bar_of_cases_on_a_terminal() {
    if std::process::Command::new("script")
        .arg("--version")
        .output()
        .is_err()
    {
        eprintln!("skipped: no `script` command");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let line = format!(
        "{} bench --lights 1,4 --ranged no --resolution 32x18 --runs 1 --warmup 0 --no-cpu",
        env!("CARGO_BIN_EXE_vkshade")
    );
    let o = std::process::Command::new("script")
        .args(["-qec", &line, "/dev/null"])
        .current_dir(dir.path())
        .env("VKSHADE_VALIDATION", "1")
        .output()
        .expect("run script");
    let (tty, _) = text(&o);
    assert_eq!(code(&o), 0, "{tty}");
    assert!(tty.contains("/2 cases"), "a bar: {tty}");
    assert!(
        !tty.contains("vkshade: case "),
        "no lines on a terminal: {tty}"
    );
    // The table's rows still come out whole.
    let rows = tty
        .lines()
        .filter(|l| l.contains(" 32x18 ") && l.contains(" point "))
        .count();
    assert_eq!(rows, 2, "{tty}");
}

/// `--culling off,host,device` (the device binning its grid): a case per
/// method, each with its culling's time (the host's, or the device
/// passes'), its shading's device time, its lists' entries per tile and
/// their efficiency, which is the same for host and device lists (they are
/// the same lists).
#[test]
fn bench_compares_host_and_device_culling() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = run(
        d,
        "bench --lights 64,1024 --resolution 96x64 --ranged yes --culling off,host,device \
         --cull-grid device --runs 1 --warmup 0 --no-cpu --json b.json --plot b.png",
    );
    let (out, err) = text(&o);
    assert_eq!(code(&o), 0, "{out}\n{err}");
    assert!(out.contains("culling") && out.contains("eff"), "{out}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("b.json")).unwrap()).unwrap();
    let cases = report["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 6, "{report:#}");
    for lights in [64, 1024] {
        let of = |method: &str| {
            cases
                .iter()
                .find(|c| c["lights"] == lights && c["culling"] == method)
                .unwrap_or_else(|| panic!("{lights} lights, {method}: {report:#}"))
        };
        let (off, host, device) = (of("off"), of("host"), of("device"));
        assert!(off["list_efficiency"].is_null() && off["cull_device_ms"] == 0.0);
        for c in [host, device] {
            let e = c["list_efficiency"].as_f64().unwrap();
            assert!(e > 0.0 && e <= 1.0, "{c:#}");
            assert!(c["entries_per_tile"].as_f64().unwrap() > 0.0, "{c:#}");
            assert_eq!(c["device_cull_overflows"], 0);
            let (total, shade, cull) = (
                c["device_ms"].as_f64().unwrap(),
                c["shade_device_ms"].as_f64().unwrap(),
                c["cull_device_ms"].as_f64().unwrap(),
            );
            assert!(
                (total - shade - cull).abs() < 1e-6 * total.max(1.0),
                "{c:#}"
            );
        }
        assert_eq!(host["cull_device_ms"], 0.0);
        assert_eq!(host["cull_grid_device_ms"], 0.0);
        let (cull, grid) = (
            device["cull_device_ms"].as_f64().unwrap(),
            device["cull_grid_device_ms"].as_f64().unwrap(),
        );
        assert!(cull > 0.0 && grid > 0.0 && grid < cull, "{device:#}");
        assert_eq!(device["grid_on_device"], true, "{device:#}");
        assert_eq!(host["grid_on_device"], false, "{host:#}");
        assert_eq!(host["list_efficiency"], device["list_efficiency"]);
        assert_eq!(host["entries_per_tile"], device["entries_per_tile"]);
        assert_eq!(host["evaluations"], device["evaluations"]);
        // The same walk, and each tile's candidates tested against its
        // boxes, the host's after a test of its quadrant (which can spare
        // or add tests): about the host's tests per entry, in a fixed
        // number of dispatches, in exactly the light windows the lists
        // need.
        let tests = |c: &serde_json::Value| c["cull_tests_per_entry"].as_f64().unwrap();
        assert!(tests(host) > 0.0, "{host:#}");
        assert!(
            tests(device) >= 0.75 * tests(host) && tests(device) <= 2.0 * tests(host),
            "{host:#}\n{device:#}"
        );
        assert!(off["cull_tests_per_entry"].is_null());
        assert_eq!(host["cull_dispatches_per_band"], 0.0);
        // One band: its six, and the grid's twelve (six over nothing).
        assert_eq!(device["cull_dispatches_per_band"], 18.0);
        for c in [off, host, device] {
            assert_eq!(c["light_windows"], c["light_windows_needed"], "{c:#}");
            assert_eq!(c["light_windows"], 1, "{c:#}");
        }
    }
    let png = ::image::open(d.join("b.png")).expect("a readable plot");
    assert_eq!((png.width(), png.height()), (1200, 2400));
}
