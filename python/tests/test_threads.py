"""The GIL is released while the device or the oracle works: two Python
threads render at once on two contexts, and Python code runs meanwhile."""

import threading
import time

import numpy as np

import vkshade
from conftest import scene_dict


def ticks_until_done(thread, done):
    """Starts `thread` and counts this thread's 1 ms sleeps until `done`
    is set: a count that stays near 0 means the thread held the GIL."""
    ticks = 0
    thread.start()
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    thread.join()
    return ticks


def test_two_threads_render_at_once_on_two_contexts():
    scene = vkshade.Scene.from_dict(scene_dict(480, 270, points=400))
    gbuffer = vkshade.GBuffer.for_scene(scene)
    contexts = [vkshade.Context(validation=True) for _ in range(2)]
    for c in contexts:  # first frames compile the pipelines
        c.render(scene, gbuffer, culling="off")
    spans, images, errors = {}, {}, []
    barrier = threading.Barrier(2)

    def work(k):
        try:
            barrier.wait()
            t0 = time.perf_counter()
            for _ in range(3):
                images[k], _ = contexts[k].render(scene, gbuffer, culling="off")
            spans[k] = (t0, time.perf_counter())
        except BaseException as e:  # reported below
            errors.append(e)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    (a0, a1), (b0, b1) = spans[0], spans[1]
    assert a0 < b1 and b0 < a1, "the renders did not overlap"
    np.testing.assert_array_equal(images[0], images[1])
    oracle, _ = vkshade.render_oracle(scene, gbuffer)
    assert vkshade.compare(images[0], oracle, scene)["matches"]
    for c in contexts:
        c.check_validation()


def test_python_runs_while_a_render_does(context):
    scene = vkshade.Scene.from_dict(scene_dict(640, 360, points=600))
    gbuffer = vkshade.GBuffer.for_scene(scene)
    context.render(scene, gbuffer, culling="off")
    done = threading.Event()
    took = []

    def render():
        t0 = time.perf_counter()
        context.render(scene, gbuffer, culling="off")
        took.append(time.perf_counter() - t0)
        done.set()

    ticks = ticks_until_done(threading.Thread(target=render), done)
    # With the GIL held for the whole render, the loop would not have run.
    assert took[0] > 0.02 and ticks > 5, (ticks, took)


def test_one_context_shared_by_two_threads_renders_one_at_a_time(context, scene, gbuffer):
    results, errors = [], []

    def work():
        try:
            results.append(context.render(scene, gbuffer)[0])
        except BaseException as e:
            errors.append(e)

    threads = [threading.Thread(target=work) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    for image in results[1:]:
        np.testing.assert_array_equal(image, results[0])


def test_the_oracle_releases_the_gil():
    scene = vkshade.Scene.from_dict(scene_dict(320, 180, points=400))
    gbuffer = vkshade.GBuffer.for_scene(scene)
    done = threading.Event()
    thread = threading.Thread(target=lambda: (vkshade.render_oracle(scene, gbuffer), done.set()))
    assert ticks_until_done(thread, done) > 5
