"""Ctrl-C stops a render within a second: the library's cancel token is
cancelled when Python's signal handler raises, and the render raises
KeyboardInterrupt; the context renders again afterwards."""

import _thread
import signal
import threading
import time

import numpy as np
import pytest

import vkshade
from conftest import scene_dict

# A frame that takes seconds on lavapipe: 1080p, every light on every pixel.
LONG = scene_dict(1920, 1080, points=3000)


@pytest.fixture(scope="module")
def long_frame():
    scene = vkshade.Scene.from_dict(LONG)
    return scene, vkshade.GBuffer.for_scene(scene)


def interrupted(render, after_s):
    """Runs `render()`, interrupting it as Ctrl-C would after `after_s`:
    the seconds from the interrupt to the KeyboardInterrupt."""
    sent = []

    def interrupt():
        sent.append(time.perf_counter())
        _thread.interrupt_main()

    timer = threading.Timer(after_s, interrupt)
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            render()
    finally:
        timer.cancel()
    return time.perf_counter() - sent[0]


def test_ctrl_c_stops_a_device_render_within_a_second(context, long_frame, scene, gbuffer):
    scene_l, g = long_frame
    # The pipeline is compiled at its first frame, which a small one pays.
    context.render(scene_l, gbuffer, culling="off")
    took = interrupted(lambda: context.render(scene_l, g, culling="off"), 0.5)
    assert took < 1.0, f"{took:.2f} s from the interrupt to KeyboardInterrupt"
    # The context renders again, and right.
    image, _ = context.render(scene, gbuffer)
    oracle, _ = vkshade.render_oracle(scene, gbuffer)
    assert vkshade.compare(image, oracle, scene)["matches"]


def test_a_signal_handler_that_raises_stops_a_render(context, long_frame, gbuffer):
    scene_l, g = long_frame
    context.render(scene_l, gbuffer, culling="off")

    def on_alarm(signum, frame):
        raise TimeoutError("the alarm went off")

    old = signal.signal(signal.SIGALRM, on_alarm)
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.3)
        t0 = time.perf_counter()
        with pytest.raises(TimeoutError, match="the alarm went off"):
            context.render(scene_l, g, culling="off")
        assert time.perf_counter() - t0 < 1.3
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def test_ctrl_c_stops_the_oracle_within_a_second(long_frame):
    scene_l, g = long_frame
    took = interrupted(lambda: vkshade.render_oracle(scene_l, g), 0.5)
    assert took < 1.0, f"{took:.2f} s"


def test_a_render_left_alone_finishes(context, scene, gbuffer):
    # No interrupt: the watcher's polling changes nothing.
    a, _ = context.render(scene, gbuffer)
    b, _ = context.render(scene, gbuffer)
    np.testing.assert_array_equal(a, b)
