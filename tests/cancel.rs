//! Stopping a render (`CancelToken`): a token stops only the render it
//! was given to, within one fence-wait slice, and a render cancelled
//! while the device was still working leaves its shader fit for the next
//! frame: that one waits for the cancelled submission before it touches
//! anything the device reads, and shades what an uncancelled render does,
//! bit for bit, with no validation message.

mod common;

use std::sync::Arc;
use std::time::Duration;

use common::*;
use vkshade::{CancelToken, Error, RenderOptions, RenderProgress};

/// A frame whose every pixel takes 98,304 unranged lights: three light
/// windows of a fraction of a second each on lavapipe.
fn heavy() -> (vkshade::Scene, vkshade::GBuffer) {
    let scene = scene_with(
        light_set("point", 98_304, 3, 0.1, ""),
        perspective(),
        160,
        120,
    );
    let g = gbuffer_of(&scene);
    (scene, g)
}

#[test]
fn a_render_cancelled_mid_wait_leaves_the_shader_fit_for_the_next() {
    let (scene, g) = heavy();
    let reference = render_gpu_with(&scene, &g, &RenderOptions::default());

    let token = CancelToken::new();
    let cancel_later = token.clone();
    let options = RenderOptions {
        cancel: Some(token.clone()),
        // After the first window, cancel while the second is on the
        // device: its fence wait notices, and returns with it running.
        progress: Some(Arc::new(move |p: &RenderProgress| {
            if p.window == 1 {
                let token = cancel_later.clone();
                std::thread::spawn(move || {
                    std::thread::sleep(Duration::from_millis(100));
                    token.cancel();
                });
            }
        })),
        ..RenderOptions::default()
    };
    let (stopped, again) = with_gpu(|shader| {
        let stopped = shader.render(&scene, &g, &options).map(|_| ());
        // The same shader, the next frame, with a token of its own.
        let next = RenderOptions {
            cancel: Some(CancelToken::new()),
            ..RenderOptions::default()
        };
        let again = shader.render(&scene, &g, &next).map(|(image, _)| image);
        assert_eq!(
            shader.context().validation_messages(),
            0,
            "{:#?}",
            shader.context().validation_log()
        );
        (stopped, again)
    });
    let e = stopped.expect_err("the first render was cancelled");
    assert!(matches!(e, Error::Cancelled { signal: None }), "{e}");
    assert_eq!(e.to_string(), "cancelled; no output written");
    assert!(token.is_cancelled());
    let again = again.expect("the next render shades");
    assert!(
        again == reference,
        "the next frame is what an uncancelled render shades"
    );
}

#[test]
fn a_token_stops_only_the_render_it_was_given_to() {
    let scene = small_scene(vec![point([0.5, 3.0, 2.0], [2.0, 1.5, 1.0])]);
    let g = gbuffer_of(&scene);
    let cancelled = CancelToken::new();
    cancelled.cancel_by_signal(15);
    let stopped = with_gpu(|shader| {
        let options = RenderOptions {
            cancel: Some(cancelled.clone()),
            ..RenderOptions::default()
        };
        shader.render(&scene, &g, &options).map(|_| ())
    });
    let e = stopped.expect_err("a cancelled token stops its render");
    assert!(matches!(e, Error::Cancelled { signal: Some(15) }), "{e}");
    assert!(e.to_string().contains("stopped by SIGTERM"), "{e}");

    // Another render, another token (or none): unaffected.
    let own = RenderOptions {
        cancel: Some(CancelToken::new()),
        ..RenderOptions::default()
    };
    let image = render_gpu_with(&scene, &g, &own);
    let oracle = vkshade::render_oracle(&scene, &g, false).unwrap();
    assert!(check(&image, &oracle, &scene).matches);
}
