"""The SDS-EF field's mathematics, in NumPy (no PyTorch needed)."""

import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose
from torch_threads import one_torch_thread  # noqa: F401 (an autouse fixture)

from plyds_sklearn.neural import SDSEFRegressor
from plyds_sklearn.neural._flow import (
    _features,
    coupling_tables,
    flow_forward,
    flow_velocity,
    flow_with_jacobian,
    init_flow_parameters,
    latent_distance,
    potential_gradient,
    speed_network,
)

POTENTIALS = [("quadratic", 0.0), ("normalized", 0.05)]


@pytest.fixture(params=[2, 3, 4])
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


def test_one_pass_flow_is_the_reference(random_flow):
    # the half-angle features and tables give psi as the cos/sin formula does
    params, Z = random_flow
    Y, _ = flow_with_jacobian(np, params, Z)
    assert_allclose(flow_forward(np, coupling_tables(np, params), Z), Y, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("derivative", [True, False])
def test_float32_features_are_the_float64_ones(derivative):
    # training's float32 features (cosine and sine) against float64's (tangent
    # of the half angle): equal to float32 rounding, arguments over many periods
    rng = np.random.default_rng(0)
    U, freq = rng.uniform(-2, 2, size=(500, 3)), rng.normal(scale=3.0, size=(3, 64))
    phase = rng.uniform(0, np.pi, size=64)
    r64, hr64 = _features(U, freq, phase, derivative)
    r32, hr32 = _features(*(a.astype(np.float32) for a in (U, freq, phase)), derivative)
    assert r32.dtype == np.float32
    # float32 arguments of size ~20 carry an absolute error ~20 * 6e-8 into the angle
    assert_allclose(r32, r64, atol=5e-6)
    if derivative:
        assert_allclose(hr32, hr64, atol=5e-6)
    else:
        assert hr32 is None and hr64 is None


@pytest.mark.parametrize("potential, delta", POTENTIALS)
def test_field_is_minus_the_inverse_jacobian_times_the_potential_gradient(random_flow,
                                                                          potential, delta):
    # back-substitution through the layers is J^-1, to rounding
    params, Z = random_flow
    Y, J = flow_with_jacobian(np, params, Z)
    origin = flow_with_jacobian(np, params, np.zeros((1, Z.shape[1])))[0]
    gradient = potential_gradient(np, Y - origin, potential, delta)
    expected = -speed_network(np, params, Z)[:, None] * np.linalg.solve(J, gradient[..., None])[..., 0]
    field = flow_velocity(np, params, Z, potential=potential, delta=delta)
    assert np.max(np.abs(field - expected)) <= 1e-12 * np.max(np.abs(expected))


@pytest.mark.parametrize("potential, delta", POTENTIALS)
def test_the_latent_distance_decreases_at_the_potentials_rate(random_flow, potential, delta):
    # dV/dt = -2 s e . grad Phi(e) for any weights: stability by construction
    params, Z = random_flow
    field = flow_velocity(np, params, Z, potential=potential, delta=delta)
    h = 1e-6
    dV = (latent_distance(params, Z + h * field) - latent_distance(params, Z - h * field)) / (2 * h)
    V = latent_distance(params, Z)
    rate = V if potential == "quadratic" else V / np.sqrt(V + delta**2)
    expected = -2 * speed_network(np, params, Z) * rate
    assert np.all(expected < 0)
    assert_allclose(dV, expected, rtol=1e-6, atol=1e-9)


def test_the_normalised_latent_motion_has_constant_speed_beyond_delta(random_flow):
    # J ydot = -s e / sqrt(|e|^2 + delta^2): unit speed (times s) far from the target
    params, _ = random_flow
    E = np.array([[3.0] + [0.0] * (params["mask"].shape[1] - 1), [1e-4] * params["mask"].shape[1]])
    speed = np.linalg.norm(potential_gradient(np, E, "normalized", 0.01), axis=1)
    assert speed[0] == pytest.approx(1.0, abs=1e-5) and speed[1] < 0.05
    with pytest.raises(ValueError, match="potential"):
        potential_gradient(np, E, "linear", 0.01)


@pytest.mark.parametrize("potential, delta", POTENTIALS)
def test_the_attractor_is_the_only_zero(random_flow, potential, delta):
    params, Z = random_flow
    zero = np.zeros((1, Z.shape[1]))
    # the field's latent offset psi(0) - psi(0) is a difference of two float
    # evaluations (a few eps); the normalised potential divides it by delta
    gain = 1.0 / delta if potential == "normalized" else 1.0
    assert_allclose(flow_velocity(np, params, zero, potential=potential, delta=delta), 0,
                    atol=64 * np.finfo(float).eps * gain)
    assert np.all(np.linalg.norm(flow_velocity(np, params, Z, potential=potential,
                                               delta=delta), axis=1) > 0)
    assert latent_distance(params, zero)[0] == 0


@pytest.mark.parametrize("potential, delta", POTENTIALS)
def test_one_planar_state_is_the_batched_field(random_flow, potential, delta):
    # one 2-D state goes through the scalar path, more through the batched one
    params, Z = random_flow
    if Z.shape[1] != 2:
        pytest.skip("the scalar path is for planar flows")
    batched = flow_velocity(np, params, Z, potential=potential, delta=delta)
    single = np.vstack([flow_velocity(np, params, z[None], potential=potential, delta=delta)
                        for z in Z])
    assert np.max(np.abs(single - batched)) <= 1e-13 * np.max(np.abs(batched))


def test_a_workspace_gives_the_same_field(random_flow):
    params, Z = random_flow
    workspace = {}
    first = flow_velocity(np, params, Z, delta=0.05, workspace=workspace)
    again = flow_velocity(np, params, Z[::-1], delta=0.05, workspace=workspace)
    assert_allclose(again[::-1], first, rtol=0, atol=0)
    assert_allclose(flow_velocity(np, params, Z, delta=0.05), first, rtol=0, atol=0)


def test_initial_flow_is_the_identity():
    params = init_flow_parameters(2, n_layers=3, n_features=5, length_scale=1.0,
                                  speed_hidden=(4,), random_state=np.random.default_rng(0))
    Z = np.random.default_rng(1).normal(size=(6, 2))
    Y, J = flow_with_jacobian(np, params, Z)
    assert_allclose(Y, Z)
    assert_allclose(J, np.broadcast_to(np.eye(2), J.shape))
    assert_allclose(flow_forward(np, coupling_tables(np, params), Z), Z, atol=1e-15)


def test_fit_without_torch_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "torch", None)  # import torch now fails
    X = np.random.default_rng(0).uniform(-1, 1, size=(50, 2))
    with pytest.raises(ImportError, match=r"plyds-sklearn\[neural\]"):
        SDSEFRegressor(max_iter=2).fit(X, -X)


def test_one_dimensional_data_is_rejected():
    X = np.linspace(1, 0, 20)[:, None]
    with pytest.raises(ValueError, match="at least 2 coordinates"):
        SDSEFRegressor(max_iter=2).fit(X, -X)
