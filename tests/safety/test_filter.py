"""SafetyFilter: the QP, exactness far away, safety and convergence of rollouts, errors."""

import pickle

import cvxpy as cp
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from sklearn.base import BaseEstimator, RegressorMixin, clone

from plyds_sklearn import BCRegressor, LPVDSRegressor, PolynomialDSRegressor, SEDSRegressor
from plyds_sklearn.safety import Box, Ellipsoid, SafetyFilter, Sphere
from plyds_sklearn.safety._qp import BarrierQP, escape_velocity, filter_velocities


class LinearPolicy(RegressorMixin, BaseEstimator):
    """``xdot = -x``: a policy that heads straight into an obstacle on its way."""

    def fit(self, X, y=None):
        self.n_features_in_ = np.asarray(X).shape[1]
        self.attractor_ = np.zeros(self.n_features_in_)
        self.max_demo_speed_ = float(np.abs(X).max())
        return self

    def predict(self, X):
        return -np.asarray(X, dtype=float)


@pytest.fixture(scope="module")
def sine(lasa):
    data = lasa("Sine")
    return data, PolynomialDSRegressor().fit(data.data, data.target)


def _disc_on(data, index=400, radius_fraction=0.08):
    extent = np.ptp(data.data, axis=0).max()
    mean = np.mean([d.pos for d in data.demos], axis=0)
    return Sphere(mean[index], radius_fraction * extent)


# -- the QP ---------------------------------------------------------------------
def test_one_binding_constraint_is_the_projection():
    U, n_qp = filter_velocities(np.array([[-2.0, 1.0]]), np.array([[0.5]]),
                                np.array([[[1.0, 0.0]]]), gamma=2.0)
    assert n_qp == 0
    assert_allclose(U, [[-1.0, 1.0]], atol=1e-8)  # grad h . u = -gamma h
    assert U[0, 0] >= -1.0


def test_several_binding_constraints_match_an_independent_solver():
    rng = np.random.default_rng(0)
    qp = BarrierQP(3, 3)
    for _ in range(20):
        G = rng.normal(size=(3, 3))
        H = rng.uniform(0, 0.2, size=3)
        u_ref = rng.normal(size=3) * 3
        U, _ = filter_velocities(u_ref[None], H[None], G[None], 1.5, qp)
        u = cp.Variable(3)
        cp.Problem(cp.Minimize(cp.sum_squares(u - u_ref)), [G @ u >= -1.5 * H]).solve(
            solver="CLARABEL")
        # Clarabel's own tolerance is 1e-8 relative: compare at 1e-6
        assert_allclose(U[0], u.value, atol=1e-6 * max(1.0, np.abs(u_ref).max()))
        assert np.all(G @ U[0] >= -1.5 * H)  # feasible exactly, not up to tolerance


def test_the_qp_runs_only_where_several_constraints_bind():
    U_ref = np.array([[-1.0, -2.0], [1.0, 1.0], [-1.0, 0.5]])
    H = np.zeros((3, 2))
    G = np.tile(np.eye(2), (3, 1, 1))  # u1 >= 0 and u2 >= 0
    U, n_qp = filter_velocities(U_ref, H, G, 1.0)
    assert n_qp == 1
    # the filter aims 1e-9 (relative) inside each constraint it enforces
    assert_allclose(U[0], [0.0, 0.0], atol=1e-8)
    assert_array_equal(U[1], U_ref[1])
    assert_allclose(U[2], [0.0, 0.5], atol=1e-8)
    assert np.all(U[[0, 2]] >= 0)


def test_escape_vanishes_away_from_the_obstacle_and_when_not_opposed():
    G = np.array([[[1.0, 0.0]]] * 3)
    H = np.array([[0.1], [5.0], [0.1]])
    U_ref = np.array([[-1.0, 0.0], [-1.0, 0.0], [1.0, 0.3]])
    E = escape_velocity(U_ref, H, G, np.array([1.0]), gain=1.0, distance=1.0)
    assert np.linalg.norm(E[0]) > 0.5 and abs(E[0, 0]) < 1e-12  # tangential, head-on
    assert_array_equal(E[1:], 0.0)


# -- the filter -----------------------------------------------------------------
def test_far_from_every_obstacle_the_policy_velocity_is_returned_exactly(sine):
    data, policy = sine
    far = Sphere([500.0, 500.0], 5.0)
    assert_array_equal(SafetyFilter(policy, [far]).predict(data.data), policy.predict(data.data))
    assert_array_equal(SafetyFilter(policy).predict(data.data), policy.predict(data.data))


def test_rollouts_stay_safe_and_reach_the_target(sine):
    data, policy = sine
    disc = _disc_on(data)
    extent = np.ptp(data.data, axis=0).max()
    rng = np.random.default_rng(0)
    starts = np.array([data.demos[rng.integers(7)].pos[0] for _ in range(30)])
    starts += rng.normal(scale=0.05 * extent, size=starts.shape)
    plain = policy.rollout(starts, dt=data.dt, n_steps=3000)
    assert np.mean(disc.barrier(plain.reshape(-1, 2)) < 0) > 0  # it needs the filter
    paths = SafetyFilter(policy, [disc]).rollout(starts, dt=data.dt, n_steps=3000)
    assert disc.barrier(paths.reshape(-1, 2)).min() >= 0
    assert np.all(np.linalg.norm(paths[:, -1], axis=1) < 0.01 * extent)


def test_head_on_deadlock_is_escaped():
    policy = LinearPolicy().fit(np.array([[10.0, 0.0], [-10.0, 3.0]]))
    disc = Sphere([5.0, 0.0], 1.0)
    start = np.array([[10.0, 0.0]])  # the straight path to 0 crosses the centre
    stuck = SafetyFilter(policy, [disc], escape=0.0).rollout(start, dt=0.01, n_steps=3000)
    assert np.linalg.norm(stuck[0, -1] - [6.0, 0.0]) < 0.05  # held on the surface
    free = SafetyFilter(policy, [disc]).rollout(start, dt=0.01, n_steps=3000)
    assert np.linalg.norm(free[0, -1]) < 1e-3
    assert disc.barrier(free[0]).min() >= 0


def test_several_obstacles_in_3d():
    policy = LinearPolicy().fit(np.array([[10.0, 0.0, 0.0], [0.0, 10.0, 10.0]]))
    obstacles = [Sphere([5.0, 0.3, 0.0], 1.0), Ellipsoid([2.0, -1.0, 0.5], [0.8, 1.5, 1.0]),
                 Box([6.0, 4.0, 4.0], [7.0, 6.0, 6.0])]
    rng = np.random.default_rng(1)
    starts = rng.uniform(6.0, 11.0, size=(40, 3))
    safe = SafetyFilter(policy, obstacles, gamma=5.0)
    paths = safe.rollout(starts, dt=0.01, n_steps=2000)
    for obstacle in obstacles:
        assert obstacle.barrier(paths.reshape(-1, 3)).min() >= 0
    assert np.mean(np.linalg.norm(paths[:, -1], axis=1) < 1e-2) >= 0.95


@pytest.mark.parametrize("make", [
    lambda: LPVDSRegressor(n_components=3, random_state=0),
    lambda: SEDSRegressor(n_components=2, max_iter=30, random_state=0),
    lambda: BCRegressor(hidden_layer_sizes=(32,), max_iter=30, random_state=0),
], ids=["LPV-DS", "SEDS", "BC"])
def test_baselines_are_kept_safe(sine, make):
    data, _ = sine
    policy = make().fit(data.data, data.target)
    disc = _disc_on(data)
    starts = np.array([d.pos[0] for d in data.demos])
    paths = SafetyFilter(policy, [disc]).rollout(starts, dt=data.dt, n_steps=2000)
    assert disc.barrier(paths.reshape(-1, 2)).min() >= 0


def test_fit_clones_the_policy_and_the_filter_is_an_estimator(sine):
    data, policy = sine
    disc = _disc_on(data)
    unfitted = SafetyFilter(PolynomialDSRegressor(alpha=2, beta=1), [disc], margin=0.5)
    assert clone(unfitted).get_params()["margin"] == 0.5
    fitted = unfitted.fit(data.data, data.target)
    assert not hasattr(unfitted.policy, "coef_") and fitted.policy_.certificate_.verified
    assert fitted.n_features_in_ == 2
    assert -np.inf < fitted.score(data.data, data.target) <= 1
    again = pickle.loads(pickle.dumps(fitted))
    assert_array_equal(again.predict(data.data[:50]), fitted.predict(data.data[:50]))
    step = fitted.velocity_function()
    assert_allclose(step(data.data[10]), fitted.predict(data.data[10:11])[0], atol=1e-12)


def test_input_errors(sine):
    data, policy = sine
    with pytest.raises(ValueError, match="target .* lies inside"):
        SafetyFilter(policy, [Sphere([1.0, 1.0], 3.0)]).predict(data.data[:2])
    with pytest.raises(ValueError, match="target .*margin 2"):
        SafetyFilter(policy, [Sphere([4.0, 0.0], 3.0)], margin=2.0).predict(data.data[:2])
    disc = _disc_on(data)
    with pytest.raises(ValueError, match="start 0 .* inside an obstacle"):
        SafetyFilter(policy, [disc]).rollout(disc.center, dt=data.dt, n_steps=5)
    with pytest.raises(ValueError, match="gamma \\* dt"):
        SafetyFilter(policy, [disc], gamma=100.0).rollout(data.data[0], dt=0.1, n_steps=5)
    with pytest.raises(ValueError, match="3-D but the policy's positions are 2-D"):
        SafetyFilter(policy, [Sphere([50.0, 0.0, 0.0], 1.0)]).predict(data.data[:2])
    with pytest.raises(TypeError, match="obstacles\\[0\\] is a tuple"):
        SafetyFilter(policy, [((0.0, 0.0), 1.0)]).predict(data.data[:2])
    with pytest.raises(ValueError, match="gamma"):
        SafetyFilter(policy, [disc], gamma=-1.0).predict(data.data[:2])
    with pytest.raises(ValueError, match="max_demo_speed_"):
        no_speed = LinearPolicy().fit(data.data)
        del no_speed.max_demo_speed_
        SafetyFilter(no_speed, [disc]).predict(data.data[:2])
    from sklearn.exceptions import NotFittedError

    with pytest.raises(NotFittedError):
        SafetyFilter(PolynomialDSRegressor(), [disc]).predict(data.data[:2])


def test_a_pipeline_policy_needs_a_numeric_gamma(sine):
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import FunctionTransformer

    data, _ = sine
    # a pipeline has no attractor_ / max_demo_speed_ of its own (its last step's
    # may be in other coordinates): gamma="auto" cannot be worked out
    pipe = make_pipeline(FunctionTransformer(), PolynomialDSRegressor(alpha=2, beta=1))
    pipe.fit(data.data, data.target)
    disc = _disc_on(data)
    with pytest.raises(ValueError, match="give gamma as a number"):
        SafetyFilter(pipe, [disc]).predict(data.data[:2])
    starts = np.array([d.pos[0] for d in data.demos])
    paths = SafetyFilter(pipe, [disc], gamma=50.0).rollout(starts, dt=data.dt, n_steps=2000)
    assert disc.barrier(paths.reshape(-1, 2)).min() >= 0


def test_the_speed_limit_is_the_policys(sine):
    # rollouts and run_policy cap the speed at twice the policy's fastest
    # demonstrated speed, behind the filter as without it
    data, policy = sine
    safe = SafetyFilter(policy, [_disc_on(data)])
    assert safe.max_demo_speed_ == policy.max_demo_speed_
    start = data.demos[0].pos[0]
    capped = safe.rollout(start, dt=data.dt, n_steps=300)
    explicit = safe.rollout(start, dt=data.dt, n_steps=300,
                            max_speed=2.0 * policy.max_demo_speed_)
    assert_array_equal(capped, explicit)
    assert not hasattr(SafetyFilter(LinearPolicy()), "max_demo_speed_")  # unfitted
