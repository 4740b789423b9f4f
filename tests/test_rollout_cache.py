"""The rollout cache of the rollout scorers: shared within a thread, never across."""

import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from joblib import parallel_config
from numpy.testing import assert_allclose
from sklearn.model_selection import GroupKFold, cross_validate

from plyds_sklearn import PolynomialDSRegressor
from plyds_sklearn.metrics import make_rollout_scorer, paper_mse_scorer, reproduction_errors

from conftest import NO_PRIORS

METRICS = ("dtw", "mse", "final_error")


@pytest.fixture(scope="module")
def two_models(spiral_demos):
    """Two fitted fields that differ (the second fitted to slower demonstrations)."""
    X, y, groups = spiral_demos
    first = PolynomialDSRegressor(alpha=1, beta=1, **NO_PRIORS).fit(X, y, groups=groups)
    second = PolynomialDSRegressor(alpha=1, beta=1, **NO_PRIORS).fit(X, 0.5 * y,
                                                                    groups=groups)
    return first, second


def _expected(model, X, groups):
    errors = reproduction_errors(model, [X[groups == g] for g in np.unique(groups)],
                                 dt=0.02)
    return {metric: -float(np.mean(errors[metric])) for metric in METRICS}


def _counting_rollouts(monkeypatch):
    calls = []
    lock = threading.Lock()
    original = PolynomialDSRegressor.rollout

    def counted(self, *args, **kwargs):
        with lock:
            calls.append(threading.get_ident())
        return original(self, *args, **kwargs)

    monkeypatch.setattr(PolynomialDSRegressor, "rollout", counted)
    return calls


def test_threads_keep_their_own_last_rollouts(spiral_demos, two_models, monkeypatch):
    # thread A scores its first metric, thread B scores another model in
    # between, then A scores the others: A still rolls out once, and gets
    # its own model's errors (a cache shared by the threads would have lost
    # A's entry to B's, or handed A B's errors)
    X, y, groups = spiral_demos
    first, second = two_models
    expected = {id(first): _expected(first, X, groups),
                id(second): _expected(second, X, groups)}
    assert expected[id(first)]["mse"] != pytest.approx(expected[id(second)]["mse"])
    calls = _counting_rollouts(monkeypatch)
    scorers = {metric: make_rollout_scorer(metric, dt=0.02) for metric in METRICS}
    a_scored_one, b_done = threading.Event(), threading.Event()
    results = {}

    def thread_a():
        scores = {"dtw": scorers["dtw"](first, X, y)}
        a_scored_one.set()
        b_done.wait(timeout=60)
        scores.update({m: scorers[m](first, X, y) for m in METRICS[1:]})
        results["a"] = scores

    def thread_b():
        a_scored_one.wait(timeout=60)
        results["b"] = {m: scorers[m](second, X, y) for m in METRICS}
        b_done.set()

    threads = [threading.Thread(target=thread_a), threading.Thread(target=thread_b)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=120)
    for name, model in (("a", first), ("b", second)):
        for metric in METRICS:
            assert results[name][metric] == pytest.approx(expected[id(model)][metric],
                                                          rel=1e-12), (name, metric)
    # one rollout per thread: each thread's scorers shared theirs
    assert len(calls) == 2 and len(set(calls)) == 2


def test_concurrent_scoring_matches_serial_scoring(spiral_demos, two_models):
    X, y, groups = spiral_demos
    models = list(two_models)
    scorers = [make_rollout_scorer(metric, dt=0.02) for metric in METRICS]
    serial = [[scorer(model, X, y) for scorer in scorers] for model in models]

    def score(k):
        model = models[k % 2]
        return k % 2, [scorer(model, X, y) for scorer in scorers]

    with ThreadPoolExecutor(max_workers=4) as pool:
        for k, scores in pool.map(score, range(16)):
            assert_allclose(scores, serial[k], rtol=1e-12)


def test_a_refit_of_the_same_estimator_rolls_out_anew(spiral_demos, monkeypatch):
    X, y, groups = spiral_demos
    model = PolynomialDSRegressor(alpha=1, beta=1, **NO_PRIORS).fit(X, y, groups=groups)
    scorer = make_rollout_scorer("mse", dt=0.02)
    before = scorer(model, X, y)
    model.fit(X, 0.5 * y, groups=groups)  # the same object, a slower field
    assert scorer(model, X, y) == pytest.approx(_expected(model, X, groups)["mse"])
    assert scorer(model, X, y) != pytest.approx(before)


def test_cross_validate_in_threads_scores_as_in_one(spiral_demos):
    X, y, groups = spiral_demos
    scoring = {"mse": paper_mse_scorer,
               **{metric: make_rollout_scorer(metric, dt=0.02) for metric in METRICS}}
    model = PolynomialDSRegressor(alpha=1, beta=1, **NO_PRIORS)
    cv = GroupKFold(n_splits=3)
    serial = cross_validate(model, X, y, groups=groups, cv=cv, scoring=scoring)
    with parallel_config(backend="threading", n_jobs=2):
        threaded = cross_validate(model, X, y, groups=groups, cv=cv, scoring=scoring,
                                  n_jobs=2)
    for key in scoring:
        assert_allclose(threaded[f"test_{key}"], serial[f"test_{key}"], rtol=1e-9)
