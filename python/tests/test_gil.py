"""The GIL is released while a step runs: another Python thread makes progress inside every step. The same
measurement on a C call that holds the GIL (`sorted` on a list) shows that it would see a held GIL."""

import random
import threading
import time

import numpy as np
import pytest

import probeact
from conftest import random_probe_weights, write_probe


def stall_share(call, repeats=30):
    """Runs `call` `repeats` times while another thread records timestamps as fast as it can; returns the
    median, over calls, of the longest stretch inside a call in which that thread recorded nothing, as a
    share of the call's duration, and the median duration. A call holding the GIL stalls the other thread
    for all of it (share near 1); one that releases it, hardly at all."""
    ticks, windows = [], []
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            ticks.append(time.perf_counter())

    spinner = threading.Thread(target=spin)
    spinner.start()
    try:
        time.sleep(0.01)
        for _ in range(repeats):
            t0 = time.perf_counter()
            call()
            windows.append((t0, time.perf_counter()))
    finally:
        stop.set()
        spinner.join()
    t = np.array(ticks)
    shares = []
    for t0, t1 in windows:
        inside = np.concatenate([[t0], t[(t > t0) & (t < t1)], [t1]])
        shares.append(np.diff(inside).max() / (t1 - t0))
    return float(np.median(shares)), float(np.median([b - a for a, b in windows]))


ACTION, EE = [0.1, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0], [0.0, 0.0, 1.0]


@pytest.fixture(scope="module")
def big_probe(tmp_path_factory):
    """A probe large enough that a step takes tens of milliseconds (about 100 MB of weights read per step),
    well above the scheduler's time slices on a loaded machine; and a hidden state for it."""
    rng = np.random.default_rng(5)
    dims = dict(feature_dim=8192, pca_dim=2048, hidden=[2048, 2048])
    path = tmp_path_factory.mktemp("gil") / "big.safetensors"
    write_probe(path, random_probe_weights(rng, **dims), **dims)
    return path, rng.normal(size=(1, 8192)).astype(np.float32)


def test_another_thread_runs_python_while_steps_run(big_probe):
    path, hidden = big_probe
    loop = probeact.Intervention(path)
    action, ee = ACTION, EE

    share, duration = stall_share(lambda: loop.step(action, ee, 0.08, hidden=hidden), 20)
    assert duration > 1e-3, f"a step took {duration * 1e3:.2f} ms: too short to tell"
    assert share < 0.5, f"the other thread stalled for {share:.0%} of a median step ({duration * 1e3:.1f} ms)"

    # The control: a C call of about the same length that keeps the GIL.
    values = [random.random() for _ in range(int(2e5))]
    n = max(1000, int(len(values) * duration / max(1e-6, stall_share(lambda: sorted(values), 3)[1])))
    values = [random.random() for _ in range(n)]
    held, _ = stall_share(lambda: sorted(values), 10)
    assert held > 0.5, f"the measurement cannot see a held GIL ({held:.0%})"


def test_one_loop_stepped_from_two_threads_refuses_the_second(big_probe):
    """With the GIL released another thread could reach the same chain mid-step: whichever thread comes
    second gets PyO3's RuntimeError (already borrowed), and the running step finishes untouched."""
    path, hidden = big_probe
    loop, fresh = probeact.Intervention(path), probeact.Intervention(path)
    errors, results = [], []
    done = threading.Event()

    def other():
        while not done.is_set():
            try:
                loop.step(ACTION, EE, 0.08)
            except RuntimeError as e:
                errors.append(str(e))

    t = threading.Thread(target=other)
    t.start()
    try:
        while len(results) < 10:
            try:
                results.append(loop.step(ACTION, EE, 0.08, hidden=hidden)[1]["detections"])
            except RuntimeError as e:
                errors.append(str(e))
    finally:
        done.set()
        t.join()
    assert errors and set(errors) == {"Already borrowed"}
    # The probe is stateless: every step that ran read this hidden state as a lone loop does.
    want = fresh.step(ACTION, EE, 0.08, hidden=hidden)[1]["detections"]
    assert all(r == want for r in results)
