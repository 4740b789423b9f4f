"""GAILRegressor through imitation (skipped without the neural extra)."""

import pickle
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose
from torch_threads import one_torch_thread  # noqa: F401 (an autouse fixture)

pytest.importorskip("imitation")

from plyds_sklearn.datasets import load_lasa  # noqa: E402
from plyds_sklearn.neural import GAILRegressor  # noqa: E402


@pytest.fixture(scope="module")
def trained():
    motion = load_lasa("Angle")
    keep = motion.groups < 2
    X, y = motion.data[keep], motion.target[keep]
    model = GAILRegressor(n_timesteps=2048, n_steps=50, n_envs=2, random_state=0)
    return motion, X, y, model.fit(X, y)


def test_policy_predicts_bounded_velocities(trained):
    _, X, y, model = trained
    V = model.predict(X)
    assert V.shape == y.shape and np.all(np.isfinite(V))
    bound = model.action_bound_ * model.velocity_scale_ * model.scale_
    assert np.all(np.abs(V) <= bound * (1 + 1e-12))


def test_environment_step_covers_a_demonstration(trained):
    # n_steps steps of the environment last as long as a training demonstration
    # (their recorded durations: 2.5 and 3.0 s, sampled 20% apart)
    motion, X, _, model = trained
    durations = [demo.t[-1] - demo.t[0] for demo in motion.demos[:2]]
    assert max(durations) / min(durations) > 1.1
    assert min(durations) <= model.env_dt_ * model.n_steps <= max(durations)


def test_pickled_policy_predicts_without_torch(trained, monkeypatch):
    _, X, _, model = trained
    restored = pickle.loads(pickle.dumps(model))
    monkeypatch.setitem(sys.modules, "torch", None)
    assert_allclose(restored.predict(X[:50]), model.predict(X[:50]))
    assert np.all(np.isfinite(restored.rollout(X[:2], dt=0.01, n_steps=20)))


def test_sample_weight_is_refused(trained):
    _, X, y, _ = trained
    with pytest.raises(ValueError, match="sample_weight"):
        GAILRegressor(n_timesteps=64).fit(X, y, sample_weight=np.ones(len(X)))


@pytest.mark.parametrize("verbose", [0, 1])
def test_fit_prints_only_when_asked(trained, capfd, verbose):
    # scikit-learn's convention: silent by default, a progress bar with verbose
    _, X, y, _ = trained
    capfd.readouterr()
    GAILRegressor(n_timesteps=128, n_steps=50, n_envs=2, random_state=0,
                  verbose=verbose).fit(X, y)
    out, err = capfd.readouterr()
    if verbose:
        assert "round" in err
    else:
        assert out == "" and err == ""


def test_fewer_timesteps_than_one_round_are_refused(trained):
    _, X, y, _ = trained
    with pytest.raises(ValueError, match="less than one GAIL round"):
        GAILRegressor(n_timesteps=64, n_steps=50, n_envs=2).fit(X, y)
