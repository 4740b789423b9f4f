"""SDSEFRegressor fitted with PyTorch (skipped without the neural extra)."""

import pickle
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose
from sklearn.base import clone
from torch_threads import one_torch_thread  # noqa: F401 (an autouse fixture)

pytest.importorskip("torch")

from plyds_sklearn.datasets import load_lasa  # noqa: E402
from plyds_sklearn.metrics import reproduction_errors, stability_rate  # noqa: E402
from plyds_sklearn.neural import SDSEFRegressor  # noqa: E402
from plyds_sklearn.neural._flow import (  # noqa: E402
    SPEED_FLOOR,
    flow_velocity,
    flow_with_jacobian,
    potential_gradient,
    speed_network,
)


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


@pytest.fixture(scope="module")
def quadratic(sine):
    _, X, y = sine
    return _small(potential="quadratic", axis_scaling="isotropic").fit(X, y)  # the landed model


def _network_coordinates(model, X):
    return (X - model.attractor_) / model.input_scale_


def test_fits_the_demonstrations(sine, fitted):
    _, X, y = sine
    assert fitted.loss_curve_[-1] < 0.2 * fitted.loss_curve_[0]
    assert fitted.score(X, y) > 0.6  # 200 epochs of a small flow


def test_numpy_field_is_the_trained_one(sine, fitted):
    # the training loss (float32 PyTorch) is the NumPy field's loss at the
    # returned weights, to float32 rounding
    _, X, y = sine
    W = _network_coordinates(fitted, X)
    target = y / fitted.input_scale_ / fitted.velocity_scale_
    residual = flow_velocity(np, fitted.params_, W, potential=fitted.potential,
                             delta=fitted.delta) - target
    learned = [v for k, v in fitted.params_.items() if k.startswith(("weight_", "speed_"))]
    loss = (np.mean(np.sum(residual**2, axis=1))
            + fitted.l2 * sum(np.sum(v**2) for v in learned))
    assert loss == pytest.approx(fitted.loss_curve_.min(), rel=1e-3)


@pytest.mark.parametrize("name", ["fitted", "quadratic"])
def test_field_of_a_fit_is_minus_inverse_jacobian_times_potential_gradient(sine, name,
                                                                           request):
    # the stability argument's field, on a trained flow: predict equals
    # -s J^-1 grad Phi(psi(w) - psi(0)) with J from the reference formula, to 1e-10
    model = request.getfixturevalue(name)
    motion, _, _ = sine
    rng = np.random.default_rng(0)
    low, high = motion.data.min(axis=0), motion.data.max(axis=0)
    X = rng.uniform(low - (high - low), high + (high - low), size=(300, 2))
    W = _network_coordinates(model, X)
    Y, J = flow_with_jacobian(np, model.params_, W)
    gradient = potential_gradient(np, Y - model.latent_origin_, model.potential, model.delta)
    expected = -(model.velocity_scale_ * speed_network(np, model.params_, W)[:, None]
                 * np.linalg.solve(J, gradient[..., None])[..., 0]) * model.input_scale_
    assert np.max(np.abs(model.predict(X) - expected)) <= 1e-10 * np.max(np.abs(expected))


def _rises(model, path):
    V = model.lyapunov_value(path)
    return int(np.sum(np.diff(V) > 1e-12 * V[0]))


@pytest.mark.parametrize("name", ["fitted", "quadratic"])
def test_lyapunov_value_decreases_along_held_out_and_box_rollouts(sine, name, request):
    # the held-out starts at their own step for twice their duration, and
    # starts in a box 3x the data for 10x the duration
    model = request.getfixturevalue(name)
    motion, X, _ = sine
    demos = motion.demos[3:5]
    errors = reproduction_errors(model, [d.pos for d in demos], dt=[d.dt for d in demos])
    assert all(_rises(model, path) == 0 for path in errors["paths"])
    rng = np.random.default_rng(0)
    low, high = X.min(axis=0), X.max(axis=0)
    starts = rng.uniform(1.5 * low - 0.5 * high, 1.5 * high - 0.5 * low, size=(20, 2))
    duration = demos[0].t[-1]
    paths = model.rollout(starts, dt=4 * demos[0].dt, n_steps=int(10 * duration / (4 * demos[0].dt)))
    assert all(_rises(model, path) == 0 for path in paths)


def test_held_out_rollouts_reach_the_target(sine, fitted, quadratic):
    # the normalised potential's latent speed does not fade near the target:
    # every held-out rollout ends within 1% of the range after twice its duration
    motion, _, _ = sine
    demos = motion.demos[3:5]
    extent = np.max(np.ptp(motion.data, axis=0))
    final = reproduction_errors(fitted, [d.pos for d in demos],
                                dt=[d.dt for d in demos])["final_error"]
    assert np.max(final) < 0.01 * extent
    slow = reproduction_errors(quadratic, [d.pos for d in demos],
                               dt=[d.dt for d in demos])["final_error"]
    assert np.max(slow) > np.max(final)


def test_rollouts_from_a_wide_box_converge(sine, fitted):
    # stable by construction: starts in a box 3x the data reach the target
    _, X, _ = sine
    rate = stability_rate(fitted, X, factor=3.0, n_starts=40, random_state=0)
    assert rate >= 0.95


def test_velocity_function_is_predict(sine, fitted):
    _, X, _ = sine
    step = fitted.velocity_function()
    states = X[::7]
    expected = fitted.predict(states)
    got = np.array([step(x) for x in states])
    assert np.max(np.abs(got - expected)) <= 1e-12 * np.max(np.abs(expected))


def test_rollout_field_is_predict(sine, fitted):
    # the rollout integrates the field in the network's coordinates
    _, X, _ = sine
    path = fitted.rollout(X[:3], dt=1e-6, n_steps=1, max_speed=np.inf)
    assert_allclose((path[:, 1] - path[:, 0]) / 1e-6, fitted.predict(X[:3]), rtol=1e-5)


def test_same_seed_same_model(sine):
    _, X, y = sine
    first = _small(max_iter=20).fit(X, y)
    again = clone(first).fit(X, y)
    assert_allclose(again.predict(X), first.predict(X), rtol=1e-4, atol=1e-6)
    other = clone(first).set_params(random_state=1).fit(X, y)
    assert not np.allclose(other.predict(X), first.predict(X), rtol=1e-2)


@pytest.mark.parametrize("params", [
    {"loss": "smooth_l1"}, {"smoothing": 0.15, "trim_start": 0.05},
    {"axis_scaling": "per_axis"},
])
def test_options_fit(sine, params):
    _, X, y = sine
    model = _small(max_iter=30, **params).fit(X, y)
    assert model.n_iter_ == 30 and np.all(np.isfinite(model.predict(X)))
    if params.get("axis_scaling") == "per_axis":
        assert_allclose(model.input_scale_, np.ptp(X, axis=0))


def test_pickled_model_predicts_without_torch(sine, fitted, monkeypatch):
    _, X, _ = sine
    restored = pickle.loads(pickle.dumps(fitted))
    assert "_field_cache" not in restored.__dict__
    monkeypatch.setitem(sys.modules, "torch", None)
    assert_allclose(restored.predict(X), fitted.predict(X))


def test_model_pickled_before_min_speed_existed_loads_with_the_original_floor(sine, quadratic):
    # such a model has neither the attribute nor the parameter entry, nor those
    # of the normalised potential, the preprocessing and the per-axis scaling
    _, X, _ = sine
    old = pickle.loads(pickle.dumps(quadratic))
    for name in ("min_speed", "potential", "delta", "axis_scaling", "smoothing", "trim_start",
                 "loss", "input_scale_"):
        delattr(old, name)
    del old.params_["min_speed"]
    restored = pickle.loads(pickle.dumps(old))
    assert restored.get_params()["min_speed"] == SPEED_FLOOR
    assert restored.get_params()["potential"] == "quadratic"
    assert np.all(np.isfinite(restored.predict(X)))


def test_model_pickled_before_the_normalised_potential_predicts_as_before(sine, quadratic):
    # the landed model was the quadratic potential in isotropic coordinates
    _, X, _ = sine
    old = pickle.loads(pickle.dumps(quadratic))
    for name in ("potential", "delta", "axis_scaling", "smoothing", "trim_start", "loss",
                 "input_scale_"):
        delattr(old, name)
    restored = pickle.loads(pickle.dumps(old))
    assert_allclose(restored.predict(X), quadratic.predict(X), rtol=1e-12, atol=1e-12)
    assert_allclose(restored.lyapunov_value(X), quadratic.lyapunov_value(X), rtol=1e-12)


def test_max_samples_thins_the_training_set(sine):
    _, X, y = sine
    model = _small(max_samples=50, max_iter=5).fit(X, y)
    assert model.n_iter_ == 5 and np.all(np.isfinite(model.predict(X)))


def test_min_speed_bounds_the_speed_scalar_everywhere():
    # a piecewise-linear network sends exp(mlp) to zero far away in some
    # direction; the bound keeps the latent speed at least min_speed
    from plyds_sklearn.neural._flow import init_flow_parameters

    params = init_flow_parameters(2, n_layers=2, n_features=8, length_scale=0.5,
                                  speed_hidden=(4,), random_state=np.random.default_rng(0),
                                  min_speed=0.3)
    far = 1e3 * np.random.default_rng(1).normal(size=(200, 2))
    speed = speed_network(np, params, far)
    assert np.all(speed >= 0.3) and np.min(speed) < 0.3 + 1e-6  # the network vanishes there
    original = {**params, "min_speed": np.array(1e-12)}
    assert np.min(speed_network(np, original, far)) < 1e-6


def test_a_non_finite_loss_stops_training_with_the_best_weights(sine, monkeypatch):
    # float32 training can overflow an exponential scale; the fit keeps the
    # weights of the lowest loss before it and warns
    import torch
    from sklearn.exceptions import ConvergenceWarning

    from plyds_sklearn.neural import _training

    _, X, y = sine
    calls = {"n": 0}

    def breaks_at_epoch_30(xp, params, Z, origin=None, **kwargs):
        calls["n"] += 1
        field = flow_velocity(xp, params, Z, origin, **kwargs)
        return field * torch.nan if calls["n"] > 30 else field

    monkeypatch.setattr(_training, "flow_velocity", breaks_at_epoch_30)
    with pytest.warns(ConvergenceWarning, match="became nan at epoch 30"):
        model = _small().fit(X, y)
    assert model.n_iter_ == 31
    assert np.isfinite(model.predict(X)).all()
    # 30 epochs of training kept, not the initial weights (those of one epoch)
    monkeypatch.setattr(_training, "flow_velocity", flow_velocity)
    untrained = _small(max_iter=1).fit(X, y)
    assert model.score(X, y) > untrained.score(X, y) + 0.1


def test_training_runs_on_one_thread_and_restores_the_settings(sine):
    import torch
    from threadpoolctl import threadpool_info

    from plyds_sklearn.neural import _training

    _, X, y = sine
    seen = []
    original = _training._fit_flow

    def spy(torch_module, *args, **kwargs):
        blas = [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]
        seen.append((torch_module.get_num_threads(), max(blas, default=1)))
        return original(torch_module, *args, **kwargs)

    threads = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        _training._fit_flow, before = spy, _training._fit_flow
        SDSEFRegressor(max_iter=3, random_state=0).fit(X, y)
    finally:
        _training._fit_flow = before
        after = torch.get_num_threads()
        torch.set_num_threads(threads)
    assert seen == [(1, 1)]  # an epoch's arrays are small: one thread is faster
    assert after == 2  # the caller's setting is back
