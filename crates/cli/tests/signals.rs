//! Outputs are atomic (docs/cli.md): a real `vkshade render` process, stopped by
//! a real signal, leaves neither its output nor a temporary file; SIGKILL
//! leaves nothing under the final name; two processes writing one path at
//! once leave one complete EXR.

mod common;

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::{names, text};

/// A frame of every light on every pixel, in bands of 16 rows.
const HEAVY: &str = r#"{
  "camera": { "position": [0, 2.6, 7.8] },
  "materials": [ {} ],
  "light_sets": [ { "kind": "point", "count": 2000, "seed": 1,
                    "bounds": { "min": [-5, 0, -5], "max": [5, 3, 5] }, "luminance": [0.01, 0.02] } ],
  "gbuffer": { "procedural": { "preset": "demo", "width": 1280, "height": 720 } }
}"#;

/// A render held after its first light window, and its stderr.
struct Held {
    child: Child,
    stderr: std::thread::JoinHandle<String>,
}

/// Starts `vkshade render` of [`HEAVY`] held after its first light window
/// (`VKSHADE_TEST_HOLD`: `cancel` holds until the command is cancelled,
/// `stuck` for a minute whatever happens), and returns once it says it is
/// shading there: a signal sent then lands mid-frame on any device,
/// however fast, and on any machine, however loaded.
fn start_held(dir: &Path, hold: &str, extra: &[&str]) -> Held {
    std::fs::write(dir.join("heavy.json"), HEAVY).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_vkshade"))
        .args(["render", "heavy.json", "-o", "out.exr", "--no-culling"])
        .args(["--band-rows", "16", "--preview", "out.png"])
        .args(extra)
        .current_dir(dir)
        .env("VKSHADE_VALIDATION", "1")
        .env("VKSHADE_TEST_HOLD", hold)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start vkshade");
    // stderr is read on a thread, which says when the hold is announced
    // and keeps every line for the test.
    let pipe = child.stderr.take().unwrap();
    let (held, at_hold) = std::sync::mpsc::channel();
    let stderr = std::thread::spawn(move || {
        use std::io::BufRead;
        let mut text = String::new();
        for line in std::io::BufReader::new(pipe).lines().map_while(Result::ok) {
            if line.contains("test hold: shading") {
                let _ = held.send(());
            }
            text += &line;
            text.push('\n');
        }
        text
    });
    at_hold
        .recv_timeout(Duration::from_secs(120))
        .expect("the render reached its first light window");
    assert!(child.try_wait().unwrap().is_none(), "it holds there");
    Held { child, stderr }
}

impl Held {
    fn send(&self, signal: i32) {
        // SAFETY: kill(2) on a child that has not been waited for yet.
        let r = unsafe { libc::kill(self.child.id() as libc::pid_t, signal) };
        assert_eq!(r, 0, "kill({}, {signal})", self.child.id());
    }

    /// Waits for it to end (at most `limit`): its exit code, and stderr.
    fn wait(mut self, limit: Duration) -> (Option<i32>, String) {
        let start = Instant::now();
        while self.child.try_wait().unwrap().is_none() {
            if start.elapsed() > limit {
                let _ = self.child.kill();
                panic!("vkshade did not stop within {limit:?} of the signal");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let code = self.child.wait().unwrap().code();
        (code, self.stderr.join().unwrap())
    }
}

fn stopped_by(signal: i32, name: &str) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let held = start_held(d, "cancel", &[]);
    held.send(signal);
    let (code, err) = held.wait(Duration::from_secs(60));
    assert_eq!(code, Some(128 + signal), "exits 128 + {name}: {err}");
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
    stopped_by(libc::SIGINT, "SIGINT");
}

#[test]
fn sigterm_during_a_render_stops_it_and_leaves_no_file() {
    stopped_by(libc::SIGTERM, "SIGTERM");
}

/// Work that does not unwind within the grace period (held for a minute,
/// whatever the signal asks: a dispatch that will not end, an oracle in
/// the middle of a band) is ended by the watchdog, which removes the
/// temporary files first; on the device and on the oracle.
#[test]
fn a_render_that_does_not_stop_is_ended_by_the_watchdog() {
    for backend in ["gpu", "cpu"] {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let held = start_held(d, "stuck", &["--backend", backend]);
        held.send(libc::SIGINT);
        let (code, err) = held.wait(Duration::from_secs(30));
        assert_eq!(code, Some(130), "{backend}: {err}");
        assert!(err.contains("SIGINT"), "{backend}: {err}");
        assert_eq!(names(d), ["heavy.json"], "{backend}");
    }
}

#[test]
fn sigkill_leaves_nothing_under_the_final_name() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let held = start_held(d, "cancel", &[]);
    held.send(libc::SIGKILL);
    let (code, _) = held.wait(Duration::from_secs(15));
    assert_eq!(code, None, "ended by the signal");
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
    let o = common::wait_at_most(child, Duration::from_secs(30), "the render did not end");
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(1), "the preview failed: {err}");
    assert!(err.contains("preview.fifo"), "{err}");
    assert_eq!(
        std::fs::read(d.join("same.exr")).expect("the other file stays"),
        other
    );
}
