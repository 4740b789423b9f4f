"""Pieces of one fit in threads: the same results, in the same order, as in one."""

import threading

import numpy as np
import pytest

from plyds_sklearn._core import _threads
from plyds_sklearn._core._certified_fit import fit_certified_field
from plyds_sklearn._core._threads import map_in_threads

from conftest import simulate


@pytest.mark.parametrize("threads", [1, 2])
def test_map_in_threads_keeps_the_order(threads, monkeypatch):
    monkeypatch.setattr(_threads, "blas_threads", lambda: threads)
    assert map_in_threads(lambda k: k * k, range(7)) == [k * k for k in range(7)]
    assert map_in_threads(lambda k: -k, range(3), min_items=5) == [0, -1, -2]


def test_map_in_threads_is_serial_inside_another_thread(monkeypatch):
    # a caller that is itself a thread (a threaded search) gets no nested pool
    monkeypatch.setattr(_threads, "blas_threads", lambda: 2)
    names = {}

    def record(k):
        names[k] = threading.current_thread().name
        return k

    assert map_in_threads(record, range(4)) == [0, 1, 2, 3]
    assert set(names.values()) != {threading.main_thread().name}  # in the pool
    names.clear()
    outer = threading.Thread(target=map_in_threads, args=(record, range(4)), name="outer")
    outer.start()
    outer.join()
    assert set(names.values()) == {"outer"}


def test_the_starts_f_steps_in_threads_give_the_serial_fit(monkeypatch):
    # the f-steps of the data Lyapunov starts are independent solves: in
    # threads they give the same pair and the same solve history, in order
    starts = np.random.default_rng(3).uniform(-1, 1, size=(6, 2))
    X, y, _ = simulate(lambda Z: -Z + 0.3 * Z[:, ::-1] ** 2 * [1, -1], starts,
                       dt=0.04, n_steps=60)
    fits = {}
    for threads in (1, 2):
        monkeypatch.setattr(_threads, "blas_threads", lambda: threads)
        fits[threads] = fit_certified_field(X, y, alpha=2, beta=2)
    serial, threaded = fits[1], fits[2]
    assert serial.certificate.verified and threaded.certificate.verified
    np.testing.assert_array_equal(threaded.coef, serial.coef)
    np.testing.assert_array_equal(threaded.lyapunov_gram, serial.lyapunov_gram)
    assert [h["step"] for h in threaded.history] == [h["step"] for h in serial.history]
    # the starts' f-steps are recorded in the order of their V-steps
    v_steps = [h["step"] for h in threaded.history if h["step"].startswith("V-step (data")]
    f_steps = dict.fromkeys(step for step in (h["step"] for h in threaded.history)
                            if step.startswith("f-step (data") and "+refined" not in step)
    assert len(v_steps) == 2 and list(f_steps) == [
        step.replace("V-step (data, ", "f-step (data (") + ")" for step in v_steps
    ]


def test_one_blas_thread_limits_the_main_thread_only():
    import threading

    from plyds_sklearn._core._threads import blas_threads, one_blas_thread

    before = blas_threads()
    with one_blas_thread():
        assert blas_threads() == 1
    assert blas_threads() == before
    seen = []

    def worker():
        # a process-wide limit from a worker thread could outlive its caller's
        with one_blas_thread():
            seen.append(blas_threads())

    thread = threading.Thread(target=worker)
    thread.start()
    thread.join()
    assert seen == [before]
