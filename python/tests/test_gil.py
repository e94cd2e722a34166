# SPDX-License-Identifier: Apache-2.0
"""Long calls release the GIL: Python code runs while they do.

Worker threads make long C++ calls; the main thread keeps recording timestamps in Python. Were the
GIL held for a call, the main thread could record nothing inside it: only within one switch
interval of its start (the worker may be preempted between reading the clock and calling) and
after it. So the tests assert that main-thread ticks fall inside the recorded intervals, well away
from their ends: an overlap of intervals, not a speed.
"""
import sys
import threading
import time

import numpy as np

import aonav
from conftest import floor_and_wall_depth


def _run(calls):
    """Runs each call on its own thread (started together) while the main thread ticks."""
    intervals = [None] * len(calls)
    barrier = threading.Barrier(len(calls))

    def worker(i):
        barrier.wait()
        start = time.perf_counter()
        calls[i]()
        intervals[i] = (start, time.perf_counter())

    threads = [threading.Thread(target=worker, args=(i,)) for i in range(len(calls))]
    ticks = []
    for t in threads:
        t.start()
    while any(t.is_alive() for t in threads):
        ticks.append(time.perf_counter())
        time.sleep(0.0005)
    for t in threads:
        t.join()
    return intervals, ticks


def _ticks_inside(make_call, workers=1):
    """Main-thread ticks inside the common part of the workers' calls (away from its ends by ten
    switch intervals), growing the work until that part is long enough to tell."""
    switch = sys.getswitchinterval()
    margin = 10 * switch
    for repeat in (1, 4, 16, 64, 256, 1024):
        intervals, ticks = _run([make_call(repeat) for _ in range(workers)])
        # The intervals' common part: every worker was inside its call then (if the GIL was released).
        start = max(a for a, _ in intervals)
        end = min(b for _, b in intervals)
        if end - start > 4 * margin:
            break
    assert end - start > 4 * margin, "the calls did not run at the same time long enough to tell: %s" % intervals
    return [t for t in ticks if start + margin < t < end - margin], end - start


def _assert_python_ran_inside(make_call, workers=1):
    inside, duration = _ticks_inside(make_call, workers)
    assert len(inside) >= 3, "no Python ran during the C++ calls (%d ticks in %.3f s)" % (len(inside), duration)


def test_the_harness_sees_a_call_that_holds_the_gil():
    # aonav.dtw keeps the GIL (a short metric): no tick can fall inside it. This is what every test
    # below would see if its call did not release the GIL.
    a = np.zeros((2000, 3))
    inside, duration = _ticks_inside(lambda repeat: (lambda: aonav.dtw(np.zeros((2000 * repeat, 3)), a)))
    assert inside == [], "%d ticks inside a call that holds the GIL (%.3f s)" % (len(inside), duration)


def _wiggly_path(n):
    xs = np.linspace(0.2, 1.6, n)
    return np.stack([xs, 0.3 * np.sin(xs * 40.0), np.zeros_like(xs)], axis=1)


def test_validation_releases_the_gil(wall_map):
    validator = aonav.PathValidator(wall_map, unknown="free", floor_check=False)
    path = _wiggly_path(1000)
    _assert_python_ran_inside(lambda repeat: (lambda: validator.check(np.vstack([path] * repeat))))


def test_two_threads_validate_at_once_with_python_running_beside_them(wall_map):
    validator = aonav.PathValidator(wall_map, unknown="free", floor_check=False)
    path = _wiggly_path(1000)
    _assert_python_ran_inside(lambda repeat: (lambda: validator.check(np.vstack([path] * repeat))), workers=2)


def test_map_insertion_releases_the_gil():
    depth, camera = floor_and_wall_depth(256, 256, wall=6.0)

    def make_call(repeat):
        m = aonav.OccupancyMap(resolution=0.02, threads=1)
        views = [(depth, camera, aonav.camera_pose_for_view((0.05 * i, 0, 0, 0.3 * i), 1.25, "front"))
                 for i in range(repeat)]
        # One C++ call per worker: between two calls the worker would run Python (and could yield).
        return lambda: m.insert_views(views)

    _assert_python_ran_inside(make_call)
