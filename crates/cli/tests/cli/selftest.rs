//! `vkshade selftest`: the fixed suite passes with validation on, its
//! reports (text, JSON, JUnit XML) say what ran, a wrong pixel fails its
//! case by name, random cases are the same for the same seed, and a kept
//! failure is a scene that `vkshade render` reproduces.

use std::path::Path;

use super::{code, run, text};

fn json(o: &std::process::Output) -> serde_json::Value {
    let (out, err) = text(o);
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}\n{err}"))
}

/// A JUnit testcase: its name, time and failure message.
type TestCase = (String, f64, Option<String>);

/// `(suite name, test cases)` of a JUnit file, read the way CI test
/// reporters read it.
fn junit(path: &Path) -> Vec<(String, Vec<TestCase>)> {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).expect("well-formed XML");
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "testsuites");
    root.children()
        .filter(|n| n.has_tag_name("testsuite"))
        .map(|suite| {
            let cases: Vec<_> = suite
                .children()
                .filter(|n| n.has_tag_name("testcase"))
                .map(|c| {
                    assert!(c.attribute("classname").is_some_and(|s| !s.is_empty()));
                    let failure = c
                        .children()
                        .find(|n| n.has_tag_name("failure") || n.has_tag_name("error"))
                        .map(|f| f.attribute("message").unwrap().to_string());
                    (
                        c.attribute("name").unwrap().to_string(),
                        c.attribute("time").unwrap().parse::<f64>().unwrap(),
                        failure,
                    )
                })
                .collect();
            let tests: usize = suite.attribute("tests").unwrap().parse().unwrap();
            let failures: usize = suite.attribute("failures").unwrap().parse().unwrap();
            let errors: usize = suite.attribute("errors").unwrap().parse().unwrap();
            assert_eq!(tests, cases.len());
            assert_eq!(
                failures + errors,
                cases.iter().filter(|c| c.2.is_some()).count()
            );
            (suite.attribute("name").unwrap().to_string(), cases)
        })
        .collect()
}

#[test]
fn the_fixed_suite_passes_and_every_report_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = run(d, "selftest --json --junit report.xml");
    assert_eq!(code(&o), 0, "{:?}", text(&o));
    let doc = json(&o);
    assert_eq!(doc["passed"], true);
    let devices = doc["devices"].as_array().unwrap();
    assert_eq!(devices.len(), 1, "one device unless --device all");
    let cases = devices[0]["cases"].as_array().unwrap();
    assert!(cases.len() >= 30, "{} cases", cases.len());
    let names: Vec<&str> = cases.iter().map(|c| c["name"].as_str().unwrap()).collect();
    for needed in [
        "point",
        "parallel",
        "spot",
        "spot-cone-180",
        "spot-exponent-500",
        "specular-exponent-0",
        "grazing",
        "back-facing",
        "unnormalised-normals",
        "empty-pixels",
        "orthographic",
        "blinn-phong-500",
        "ranged",
        "inverse-square",
        "culled",
        "unculled",
        "bands",
        "light-windows",
        "aovs",
        "many-mixed",
    ] {
        assert!(names.contains(&needed), "no case {needed}: {names:?}");
    }
    for c in cases {
        assert_eq!(c["passed"], true, "{c}");
        let ratio = c["worst_ratio"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&ratio), "{c}");
    }
    // The machinery cases did use the machinery.
    let stats = |name: &str| &cases[names.iter().position(|n| *n == name).unwrap()]["stats"];
    assert!(stats("light-windows")["light_windows"].as_u64().unwrap() >= 2);
    assert!(stats("bands")["bands"].as_u64().unwrap() >= 14);
    assert_eq!(stats("culled")["culled"], true);
    assert_eq!(stats("unculled")["culled"], false);

    let suites = junit(&d.join("report.xml"));
    assert_eq!(suites.len(), 1);
    let device = devices[0]["device"]["name"].as_str().unwrap();
    assert!(
        suites[0].0.contains(device),
        "{} names {device}",
        suites[0].0
    );
    let junit_names: Vec<&str> = suites[0].1.iter().map(|c| c.0.as_str()).collect();
    assert_eq!(junit_names, names);
    assert!(suites[0].1.iter().all(|c| c.2.is_none() && c.1 >= 0.0));
}

#[test]
fn one_sample_just_past_the_tolerance_fails_its_case_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = run(
        d,
        "selftest --case spot --perturb spot-exponent-50 --junit report.xml --keep-failures kept",
    );
    let (out, err) = text(&o);
    assert_eq!(code(&o), 2, "{out}\n{err}");
    let failing: Vec<&str> = out.lines().filter(|l| l.starts_with("FAIL")).collect();
    assert_eq!(failing.len(), 1, "{out}");
    assert!(failing[0].contains("spot-exponent-50"), "{out}");
    assert!(
        out.contains(" ok spot ") || out.contains("  ok spot "),
        "{out}"
    );

    // The message names the pixel, the channel and both values.
    let suites = junit(&d.join("report.xml"));
    let failed: Vec<_> = suites[0].1.iter().filter(|c| c.2.is_some()).collect();
    assert_eq!(failed.len(), 1);
    assert_eq!(failed[0].0, "spot-exponent-50");
    let message = failed[0].2.as_deref().unwrap();
    assert!(message.contains("1 sample(s)"), "{message}");
    assert!(message.contains("worst G at ("), "{message}");
    assert!(
        message.contains("device ") && message.contains("oracle "),
        "{message}"
    );
    assert!(message.contains("1.01 times the tolerance"), "{message}");

    let o = run(
        d,
        "selftest --case spot-exponent-50 --perturb spot-exponent-50 --json",
    );
    assert_eq!(code(&o), 2);
    let case = &json(&o)["devices"][0]["cases"][0];
    let worst = &case["worst"];
    let at = format!("({}, {})", worst["x"], worst["y"]);
    assert!(case["message"].as_str().unwrap().contains(&at), "{case}");
    assert_eq!(worst["channel"], "G");
    let ratio = worst["ratio"].as_f64().unwrap();
    assert!(
        ratio > 1.0 && ratio < 1.02,
        "just past the tolerance: {ratio}"
    );
    assert_eq!(case["failing_samples"], 1);

    // The kept case is a scene that renders on the device and matches the
    // oracle's image kept beside it (the device itself was right).
    for f in [
        "spot-exponent-50.json",
        "spot-exponent-50-gbuffer.exr",
        "spot-exponent-50-oracle.exr",
    ] {
        assert!(d.join("kept").join(f).exists(), "kept/{f}");
    }
    let reproduce = out
        .lines()
        .find_map(|l| l.trim().strip_prefix("reproduce: vkshade "))
        .unwrap_or_else(|| panic!("no reproduce line: {out}"));
    let o = run(d, reproduce);
    assert_eq!(code(&o), 0, "{reproduce}: {:?}", text(&o));
    assert!(d.join("kept/spot-exponent-50-device.exr").exists());
}

#[test]
fn random_cases_pass_and_the_same_seed_makes_the_same_cases() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let first = run(d, "selftest --random 40 --seed 7 --random-only --json");
    assert_eq!(code(&first), 0, "{:?}", text(&first));
    let again = run(d, "selftest --random 3 --seed 9 --random-only --json");
    assert_eq!(code(&again), 0, "{:?}", text(&again));
    let describe = |c: &serde_json::Value| {
        (
            c["name"].clone(),
            c["seed"].clone(),
            c["about"].clone(),
            c["width"].clone(),
            c["height"].clone(),
            c["lights"].clone(),
            c["stats"]["light_evaluations"].clone(),
            c["stats"]["culled"].clone(),
            c["stats"]["bands"].clone(),
        )
    };
    let first = json(&first);
    let cases = first["devices"][0]["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 40);
    assert!(cases.iter().all(|c| c["passed"] == true));
    let again = json(&again);
    let regenerated: Vec<_> = again["devices"][0]["cases"]
        .as_array()
        .unwrap()
        .iter()
        .map(describe)
        .collect();
    let original: Vec<_> = cases[2..5].iter().map(describe).collect();
    assert_eq!(
        regenerated, original,
        "case k of seed S is the case of seed S + k"
    );
    assert_eq!(cases[2]["name"], "random-9");
    // The cases differ from one another.
    let sizes: std::collections::BTreeSet<String> = cases
        .iter()
        .map(|c| format!("{}x{} {}", c["width"], c["height"], c["lights"]))
        .collect();
    assert!(sizes.len() > 30, "{sizes:?}");
}

#[test]
fn device_all_reports_each_usable_device() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let listed = json(&run(d, "devices --json"));
    let usable = listed["devices"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|d| d["usable"] == true)
        .count();
    let o = run(
        d,
        "selftest --device all --case spot-cone --json --junit all.xml",
    );
    assert_eq!(code(&o), 0, "{:?}", text(&o));
    let doc = json(&o);
    let devices = doc["devices"].as_array().unwrap();
    assert_eq!(devices.len(), usable);
    for dev in devices {
        assert_eq!(
            dev["cases"].as_array().unwrap().len(),
            5,
            "five cone angles"
        );
    }
    assert_eq!(junit(&d.join("all.xml")).len(), usable);
    let o = run(d, "selftest --case no-such-case");
    assert_eq!(code(&o), 64, "{:?}", text(&o));
}
