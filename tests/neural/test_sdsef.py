"""SDSEFRegressor fitted with PyTorch (skipped without the neural extra)."""

import pickle
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose
from sklearn.base import clone

pytest.importorskip("torch")

from plyds_sklearn.datasets import load_lasa  # noqa: E402
from plyds_sklearn.metrics import stability_rate  # noqa: E402
from plyds_sklearn.neural import SDSEFRegressor  # noqa: E402
from plyds_sklearn.neural._flow import flow_velocity  # noqa: E402


def _small(**params):
    params = {"n_layers": 4, "n_features": 30, "speed_hidden": (16,), "max_iter": 200,
              "random_state": 0, **params}
    return SDSEFRegressor(**params)


@pytest.fixture(scope="module")
def sine():
    motion = load_lasa("Sine")
    keep = motion.groups < 3
    return motion, motion.data[keep][::10], motion.target[keep][::10]


@pytest.fixture(scope="module")
def fitted(sine):
    _, X, y = sine
    return _small().fit(X, y)


def test_fits_the_demonstrations(sine, fitted):
    _, X, y = sine
    assert fitted.loss_curve_[-1] < 0.2 * fitted.loss_curve_[0]
    assert fitted.score(X, y) > 0.6  # 200 epochs of a small flow


def test_numpy_field_is_the_trained_one(sine, fitted):
    # the training loss (float32 PyTorch) is the NumPy field's loss at the
    # returned weights, to float32 rounding
    _, X, y = sine
    Z = (X - fitted.attractor_) / fitted.scale_
    target = y / fitted.scale_ / fitted.velocity_scale_
    residual = flow_velocity(np, fitted.params_, Z) - target
    loss = np.mean(np.sum(residual**2, axis=1))
    assert loss == pytest.approx(fitted.loss_curve_.min(), rel=1e-3)


def test_rollouts_from_a_wide_box_converge(sine, fitted):
    # stable by construction: starts in a box 3x the data reach the target
    _, X, _ = sine
    rate = stability_rate(fitted, X, factor=3.0, n_starts=40, random_state=0)
    assert rate >= 0.95


def test_lyapunov_function_decreases_along_rollouts(sine, fitted):
    motion, X, _ = sine
    paths = fitted.rollout(X[:1], dt=motion.dt, n_steps=2000)  # twice the demonstration
    V = fitted.lyapunov_value(paths[0])
    assert np.all(np.diff(V) <= 1e-12 * V[0])
    assert V[-1] < 1e-2 * V[0]


def test_same_seed_same_model(sine):
    _, X, y = sine
    first = _small(max_iter=20).fit(X, y)
    again = clone(first).fit(X, y)
    assert_allclose(again.predict(X), first.predict(X), rtol=1e-4, atol=1e-6)
    other = clone(first).set_params(random_state=1).fit(X, y)
    assert not np.allclose(other.predict(X), first.predict(X), rtol=1e-2)


def test_pickled_model_predicts_without_torch(sine, fitted, monkeypatch):
    _, X, _ = sine
    restored = pickle.loads(pickle.dumps(fitted))
    monkeypatch.setitem(sys.modules, "torch", None)
    assert_allclose(restored.predict(X), fitted.predict(X))


def test_model_pickled_before_min_speed_existed_loads_with_the_original_floor(sine, fitted):
    # such a model has neither the attribute nor the parameter entry
    from plyds_sklearn.neural._flow import SPEED_FLOOR

    _, X, _ = sine
    old = pickle.loads(pickle.dumps(fitted))
    del old.min_speed, old.params_["min_speed"]
    restored = pickle.loads(pickle.dumps(old))
    assert restored.get_params()["min_speed"] == SPEED_FLOOR
    assert np.all(np.isfinite(restored.predict(X)))


def test_max_samples_thins_the_training_set(sine):
    _, X, y = sine
    model = _small(max_samples=50, max_iter=5).fit(X, y)
    assert model.n_iter_ == 5 and np.all(np.isfinite(model.predict(X)))


def test_min_speed_bounds_the_speed_scalar_everywhere():
    # a piecewise-linear network sends exp(mlp) to zero far away in some
    # direction; the bound keeps the latent distance decreasing at >= 2 * min_speed
    from plyds_sklearn.neural._flow import init_flow_parameters, speed_network

    params = init_flow_parameters(2, n_layers=2, n_features=8, length_scale=0.5,
                                  speed_hidden=(4,), random_state=np.random.default_rng(0),
                                  min_speed=0.3)
    far = 1e3 * np.random.default_rng(1).normal(size=(200, 2))
    speed = speed_network(np, params, far)
    assert np.all(speed >= 0.3) and np.min(speed) < 0.3 + 1e-6  # the network vanishes there
    original = {**params, "min_speed": np.array(1e-12)}
    assert np.min(speed_network(np, original, far)) < 1e-6


def test_a_singular_jacobian_stops_training_with_the_best_weights(sine, monkeypatch):
    # float32 training can meet a flow Jacobian that is numerically singular
    # (measured: LASA Angle trained on its third demonstration alone); the fit
    # keeps the weights of the lowest loss before it and warns
    import torch
    from sklearn.exceptions import ConvergenceWarning

    from plyds_sklearn.neural import _training

    _, X, y = sine
    calls = {"n": 0}

    def breaks_at_epoch_30(xp, params, Z, origin=None):
        calls["n"] += 1
        if calls["n"] > 30:
            raise torch.linalg.LinAlgError("singular")
        return flow_velocity(xp, params, Z, origin)

    monkeypatch.setattr(_training, "flow_velocity", breaks_at_epoch_30)
    with pytest.warns(ConvergenceWarning, match="singular in float32 at epoch 30"):
        model = _small().fit(X, y)
    assert model.n_iter_ == 30
    assert np.isfinite(model.predict(X)).all()
    # 30 epochs of training kept, not the initial weights (those of one epoch)
    monkeypatch.setattr(_training, "flow_velocity", flow_velocity)
    untrained = _small(max_iter=1).fit(X, y)
    assert model.score(X, y) > untrained.score(X, y) + 0.1
