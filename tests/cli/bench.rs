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
    for c in cases {
        assert!(c["device_ms"].as_f64().unwrap() > 0.0);
        assert!(c["cpu_ms"].as_f64().unwrap() > 0.0);
        let (done, effective) = (
            c["evaluations"].as_u64().unwrap(),
            c["effective_evaluations"].as_u64().unwrap(),
        );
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
    assert_eq!(png.dimensions(), (1100, 700));
}
