"""The SDS-EF field's mathematics, in NumPy (no PyTorch needed)."""

import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose

from plyds_sklearn.neural import SDSEFRegressor
from plyds_sklearn.neural._flow import (
    flow_velocity,
    flow_with_jacobian,
    init_flow_parameters,
    latent_distance,
    speed_network,
)


@pytest.fixture(params=[2, 3])
def random_flow(request):
    """A flow with random (non-identity) weights, the speed network as initialised."""
    rng = np.random.default_rng(request.param)
    params = init_flow_parameters(request.param, n_layers=4, n_features=30,
                                  length_scale=0.5, speed_hidden=(8,), random_state=rng)
    params["weight_scale"] = 0.05 * rng.normal(size=params["weight_scale"].shape)
    params["weight_shift"] = 0.05 * rng.normal(size=params["weight_shift"].shape)
    return params, rng.uniform(-1.5, 1.5, size=(20, request.param))


def test_jacobian_is_the_derivative_of_the_flow(random_flow):
    params, Z = random_flow
    _, J = flow_with_jacobian(np, params, Z)
    h = 1e-6
    numeric = np.stack([
        (flow_with_jacobian(np, params, Z + h * e)[0]
         - flow_with_jacobian(np, params, Z - h * e)[0]) / (2 * h)
        for e in np.eye(Z.shape[1])
    ], axis=-1)
    # central differences are exact to O(h^2) plus rounding of O(eps / h) ~ 1e-10
    assert_allclose(J, numeric, rtol=1e-7, atol=1e-8)


def test_the_latent_distance_decreases_at_rate_two_s(random_flow):
    # dV/dt along the field is -2 s V for any weights: stability by construction
    params, Z = random_flow
    field = flow_velocity(np, params, Z)
    h = 1e-6
    dV = (latent_distance(params, Z + h * field) - latent_distance(params, Z - h * field)) / (2 * h)
    expected = -2 * speed_network(np, params, Z) * latent_distance(params, Z)
    assert np.all(expected < 0)
    assert_allclose(dV, expected, rtol=1e-6, atol=1e-9)


def test_the_attractor_is_the_only_zero(random_flow):
    params, Z = random_flow
    assert_allclose(flow_velocity(np, params, np.zeros((1, Z.shape[1]))), 0, atol=1e-15)
    assert np.all(np.linalg.norm(flow_velocity(np, params, Z), axis=1) > 0)
    assert latent_distance(params, np.zeros((1, Z.shape[1])))[0] == 0


def test_initial_flow_is_the_identity():
    params = init_flow_parameters(2, n_layers=3, n_features=5, length_scale=1.0,
                                  speed_hidden=(4,), random_state=np.random.default_rng(0))
    Z = np.random.default_rng(1).normal(size=(6, 2))
    Y, J = flow_with_jacobian(np, params, Z)
    assert_allclose(Y, Z)
    assert_allclose(J, np.broadcast_to(np.eye(2), J.shape))


def test_fit_without_torch_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "torch", None)  # import torch now fails
    X = np.random.default_rng(0).uniform(-1, 1, size=(50, 2))
    with pytest.raises(ImportError, match=r"plyds-sklearn\[neural\]"):
        SDSEFRegressor(max_iter=2).fit(X, -X)


def test_one_dimensional_data_is_rejected():
    X = np.linspace(1, 0, 20)[:, None]
    with pytest.raises(ValueError, match="at least 2 coordinates"):
        SDSEFRegressor(max_iter=2).fit(X, -X)
