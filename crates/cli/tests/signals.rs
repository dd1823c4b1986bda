//! Outputs are atomic (docs/cli.md): a real `vkshade render` process, stopped by
//! a real signal, leaves neither its output nor a temporary file; SIGKILL
//! leaves nothing under the final name; two processes writing one path at
//! once leave one complete EXR.

mod common;

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::{names, text};

/// A render that takes seconds on lavapipe: every light on every pixel,
/// in bands of 16 rows, so that a stop is noticed between bands.
const HEAVY: &str = r#"{
  "camera": { "position": [0, 2.6, 7.8] },
  "materials": [ {} ],
  "light_sets": [ { "kind": "point", "count": 2000, "seed": 1,
                    "bounds": { "min": [-5, 0, -5], "max": [5, 3, 5] }, "luminance": [0.01, 0.02] } ],
  "gbuffer": { "procedural": { "preset": "demo", "width": 1280, "height": 720 } }
}"#;

fn spawn_render(dir: &Path, output: &str, extra: &[&str]) -> Child {
    std::fs::write(dir.join("heavy.json"), HEAVY).unwrap();
    Command::new(env!("CARGO_BIN_EXE_vkshade"))
        .args(["render", "heavy.json", "-o", output, "--no-culling"])
        .args(["--band-rows", "16", "--preview", "out.png"])
        .args(extra)
        .current_dir(dir)
        .env("VKSHADE_VALIDATION", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start vkshade")
}

fn send(child: &Child, signal: i32) {
    // SAFETY: kill(2) on a child that has not been waited for yet.
    let r = unsafe { libc::kill(child.id() as libc::pid_t, signal) };
    assert_eq!(r, 0, "kill({}, {signal})", child.id());
}

fn wait_at_most(child: Child, limit: Duration) -> std::process::Output {
    common::wait_at_most(child, limit, "vkshade did not stop after the signal")
}

/// Waits until the render has surely started shading: the process is
/// still running after its device has been opened. Two seconds covers
/// instance and pipeline creation with the validation layer on lavapipe;
/// the frame itself takes several more.
fn let_it_start(child: &mut Child) {
    std::thread::sleep(Duration::from_secs(2));
    assert!(
        child.try_wait().unwrap().is_none(),
        "the render ended before the signal; the test scene is too light"
    );
}

fn stopped_by(signal: i32, name: &str) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut child = spawn_render(d, "out.exr", &[]);
    let_it_start(&mut child);
    send(&child, signal);
    let o = wait_at_most(child, Duration::from_secs(15));
    let (_, err) = text(&o);
    assert_eq!(
        o.status.code(),
        Some(128 + signal),
        "exits 128 + {name}, having caught it: {err}"
    );
    assert!(err.contains(&format!("stopped by {name}")), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        !err.contains("Validation Error"),
        "stopping mid-frame is clean: {err}"
    );
    assert_eq!(
        names(d),
        ["heavy.json"],
        "no output and no temporary file is left"
    );
}

#[test]
fn sigint_during_a_render_stops_it_and_leaves_no_file() {
    if !common::slow_enough_for("sigint_during_a_render_stops_it_and_leaves_no_file") {
        return;
    }
    stopped_by(libc::SIGINT, "SIGINT");
}

#[test]
fn sigterm_during_a_render_stops_it_and_leaves_no_file() {
    if !common::slow_enough_for("sigterm_during_a_render_stops_it_and_leaves_no_file") {
        return;
    }
    stopped_by(libc::SIGTERM, "SIGTERM");
}

/// The CPU oracle does not look at the flag mid-frame; the watchdog ends
/// the process after its grace period, having removed the temporaries.
#[test]
fn sigint_during_a_cpu_render_is_handled_by_the_watchdog() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut child = spawn_render(d, "out.exr", &["--backend", "cpu"]);
    let_it_start(&mut child);
    send(&child, libc::SIGINT);
    let o = wait_at_most(child, Duration::from_secs(15));
    assert_eq!(o.status.code(), Some(130), "{:?}", text(&o));
    assert!(text(&o).1.contains("SIGINT"), "{:?}", text(&o));
    assert_eq!(names(d), ["heavy.json"]);
}

#[test]
fn sigkill_leaves_nothing_under_the_final_name() {
    if !common::slow_enough_for("sigkill_leaves_nothing_under_the_final_name") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut child = spawn_render(d, "out.exr", &[]);
    let_it_start(&mut child);
    send(&child, libc::SIGKILL);
    let o = wait_at_most(child, Duration::from_secs(15));
    assert_eq!(o.status.code(), None, "ended by the signal");
    let left = names(d);
    assert!(
        !left.iter().any(|n| n == "out.exr" || n == "out.png"),
        "nothing under a final name: {left:?}"
    );
}

/// Two processes render different scenes to the same path at the same
/// time; each writes its own temporary file and renames it into place, so
/// the survivor is one whole, readable image: all of one scene, none of
/// the other.
#[test]
fn two_renders_to_one_path_leave_one_complete_exr() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene = |background: f32| {
        HEAVY
            .replace("\"count\": 2000", "\"count\": 4")
            .replace("1280, \"height\": 720", "1024, \"height\": 1024")
            .replace(
                "\"materials\"",
                &format!("\"background\": [{background}, 0, 0],\n  \"materials\""),
            )
    };
    std::fs::write(d.join("a.json"), scene(0.25)).unwrap();
    std::fs::write(d.join("b.json"), scene(0.75)).unwrap();
    for round in 0..3 {
        let start = |name: &str| {
            Command::new(env!("CARGO_BIN_EXE_vkshade"))
                .args(["render", name, "-o", "same.exr", "--aovs"])
                .args(["--backend", "cpu"])
                .current_dir(d)
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .expect("start vkshade")
        };
        let (a, b) = (start("a.json"), start("b.json"));
        for child in [a, b] {
            let o = child.wait_with_output().unwrap();
            assert_eq!(o.status.code(), Some(0), "round {round}: {:?}", text(&o));
        }
        let img = vkshade::ExrImage::read(&d.join("same.exr"), &Default::default())
            .expect("a complete EXR");
        assert_eq!((img.width, img.height), (1024, 1024));
        let red = &img.channels["R"];
        let alpha = &img.channels["A"];
        let backgrounds: Vec<f32> = red
            .iter()
            .zip(alpha)
            .filter(|(_, a)| **a == 0.0)
            .map(|(r, _)| *r)
            .collect();
        assert!(!backgrounds.is_empty(), "round {round}: no empty pixels");
        let first = backgrounds[0];
        assert!(
            first == 0.25 || first == 0.75,
            "round {round}: background {first}"
        );
        assert!(
            backgrounds.iter().all(|&r| r == first),
            "round {round}: pixels of both renders in one file"
        );
        let mut left = names(d);
        left.retain(|n| n != "a.json" && n != "b.json");
        assert_eq!(left, ["same.exr"], "round {round}: temporaries left");
    }
}

/// A render that fails after renaming its EXR into place removes only its
/// own file: if another process has renamed a complete EXR onto the path
/// meanwhile, that one stays. The failing render's preview goes to a FIFO,
/// which holds it after the EXR is written until the test has put the
/// other file in place, and whose reader then hangs up mid-write.
#[test]
fn a_failing_render_never_removes_another_process_output() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("small.json"),
        // A preview of about 200 KB: more than a pipe holds (64 KiB).
        HEAVY.replace("\"count\": 2000", "\"count\": 50"),
    )
    .unwrap();
    let fifo = d.join("preview.fifo");
    let c_path = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c_path.as_ptr(), 0o644) }, 0);
    let child = Command::new(env!("CARGO_BIN_EXE_vkshade"))
        .args(["render", "small.json", "-o", "same.exr", "--backend", "cpu"])
        .args(["--preview", "preview.fifo"])
        .current_dir(d)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start vkshade");
    let start = Instant::now();
    while !d.join("same.exr").exists() {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "the EXR never appeared"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    // Another writer's complete file replaces it, atomically.
    let other = std::fs::read(d.join("same.exr")).unwrap();
    std::fs::write(d.join("other.tmp"), &other).unwrap();
    std::fs::rename(d.join("other.tmp"), d.join("same.exr")).unwrap();
    // Open the FIFO, take one byte (the preview is being written, and most
    // of it cannot fit in the pipe yet) and hang up: the rest of the write
    // fails (EPIPE), whenever the writer got to it.
    let mut reader = std::fs::File::open(&fifo).unwrap();
    std::io::Read::read_exact(&mut reader, &mut [0u8; 1]).unwrap();
    drop(reader);
    let o = wait_at_most(child, Duration::from_secs(30));
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(1), "the preview failed: {err}");
    assert!(err.contains("preview.fifo"), "{err}");
    assert_eq!(
        std::fs::read(d.join("same.exr")).expect("the other file stays"),
        other
    );
}
