"""QuaternionDSRegressor: certified, convergent, sign-blind, a scikit-learn estimator."""

import pickle

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation
from sklearn.base import clone
from sklearn.model_selection import GridSearchCV, GroupKFold

from plyds_sklearn import (
    DemonstrationWarning,
    LPVDSRegressor,
    PolynomialDSRegressor,
    verify_certificate,
)
from plyds_sklearn.metrics import make_rollout_scorer, reproduction_errors
from plyds_sklearn.orientation import QuaternionDSRegressor, geodesic_angle, quaternion_exp
from plyds_sklearn.orientation._charts import chart_coordinates, chart_velocities

from orientation_data import TARGET, lasa_orientations, stack

TRAIN, TEST = [0, 2, 4, 6], [1, 3, 5]


@pytest.fixture(scope="module")
def sine_orientations():
    return lasa_orientations("Sine")

FAST = PolynomialDSRegressor(alpha=2)


@pytest.fixture(scope="module")
def fitted(sine_orientations):
    Q, W, groups = stack(sine_orientations, TRAIN)
    return {chart: QuaternionDSRegressor(FAST, chart=chart).fit(Q, W, groups=groups)
            for chart in ("log", "cayley")}


@pytest.mark.parametrize("chart", ["log", "cayley"])
def test_fit_is_certified_exactly_and_finds_the_target(fitted, chart):
    model = fitted[chart]
    assert model.certificate_.verified and model.certificate_.proof == "exact"
    assert verify_certificate(model.estimator_, exact=True).verified
    # the demonstrations end within 0.2 degrees of TARGET, far from the identity
    assert np.degrees(geodesic_angle(model.attractor_, TARGET)) < 0.5
    assert_allclose(model.predict(model.attractor_[None]), 0.0, atol=1e-12)


@pytest.mark.parametrize("chart", ["log", "cayley"])
def test_predict_is_the_inner_field_pulled_back_exactly(fitted, chart, sine_orientations):
    model = fitted[chart]
    Q = sine_orientations[1][0]
    p, r = chart_coordinates(Q, model.attractor_, chart)
    # W mapped into the chart is the inner estimator's velocity
    assert_allclose(chart_velocities(r, model.predict(Q), chart),
                    model.estimator_.predict(p), rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("chart", ["log", "cayley"])
def test_held_out_rollouts_follow_and_reach_the_target(fitted, chart, sine_orientations):
    model = fitted[chart]
    for i in TEST:
        Q, W, dt = sine_orientations[i]
        path = model.rollout(Q[0], dt=dt, n_steps=2 * (len(Q) - 1))[0]
        assert np.max(np.abs(np.linalg.norm(path, axis=1) - 1.0)) < 1e-12
        assert np.degrees(geodesic_angle(path[-1], model.attractor_)) < 1.0
        # time-aligned, within a quarter of the turn the demonstration makes
        turn = geodesic_angle(Q[0], model.attractor_)
        assert np.mean(geodesic_angle(path[: len(Q)], Q)) < 0.25 * turn


def test_uniformly_random_orientations_converge(fitted):
    model = fitted["cayley"]
    starts = Rotation.random(200, random_state=0).as_quat()
    paths = model.rollout(starts, dt=0.05, n_steps=1200)  # 60 s, 12x the motion
    final = np.degrees(geodesic_angle(paths[:, -1], model.attractor_))
    assert np.all(final < 1.0), np.sort(final)[-5:]
    # the Cayley chart's proof covers every start less than pi from the target
    assert model.convergence_angle_ == np.pi


def test_the_log_chart_states_a_smaller_proved_region(fitted):
    model = fitted["log"]
    assert 0.0 < model.convergence_angle_ < np.pi
    # within that angle V is below its minimum on the sphere |r| = pi
    rng = np.random.default_rng(0)
    axes = rng.normal(size=(500, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    inside = model.orientations(0.99 * model.convergence_angle_ * axes)
    boundary = model.orientations(np.pi * axes)
    assert model.lyapunov_value(inside).max() < model.lyapunov_value(boundary).min()


def test_sign_flips_and_row_order_change_nothing(sine_orientations):
    clean = lasa_orientations("Sine", flip_fraction=0.0)
    Q, W, groups = stack(clean, TRAIN)
    flipped = Q * np.where(np.random.default_rng(1).random(len(Q)) < 0.5, -1.0, 1.0)[:, None]
    order = np.random.default_rng(2).permutation(len(Q))
    a = QuaternionDSRegressor(FAST).fit(Q, W, groups=groups)
    b = QuaternionDSRegressor(FAST).fit(flipped[order], W[order], groups=groups[order])
    probe = sine_orientations[3][0]
    assert_allclose(b.predict(probe), a.predict(probe), rtol=1e-6, atol=1e-9)
    assert_allclose(a.predict(probe), a.predict(-probe), rtol=1e-12)


def test_explicit_attractor_and_identity(sine_orientations):
    Q, W, groups = stack(sine_orientations, TRAIN)
    given = quaternion_exp([0.1, 0.0, 0.0])
    model = QuaternionDSRegressor(PolynomialDSRegressor(alpha=1), attractor=-given)
    # neither is where the demonstrations end, and the fit says so
    with pytest.warns(DemonstrationWarning, match="never reach"):
        model.fit(Q, W, groups=groups)
    assert_allclose(model.attractor_, given, atol=1e-15)  # scalar part made >= 0
    identity = QuaternionDSRegressor(PolynomialDSRegressor(alpha=1), attractor=None)
    with pytest.warns(DemonstrationWarning, match="never reach"):
        identity.fit(Q, W, groups=groups)
    assert_allclose(identity.attractor_, [0, 0, 0, 1])


def test_lpvds_in_the_tangent_space_is_certified(sine_orientations):
    Q, W, groups = stack(sine_orientations, TRAIN)
    model = QuaternionDSRegressor(LPVDSRegressor(random_state=0), chart="log")
    model.fit(Q, W, groups=groups)
    assert model.certificate_.verified
    assert 0.0 < model.convergence_angle_ <= np.pi
    Q, _, dt = sine_orientations[1]
    # at the demonstration's own step: LPV-DS's field is stiff at the target
    # (|df/dr| ~ 90 /s here), beyond RK4's stability at a step of 0.05 s
    path = model.rollout(Q[0], dt=dt, n_steps=4 * len(Q))[0]
    assert np.degrees(geodesic_angle(path[-1], model.attractor_)) < 1.0


def test_velocity_function_equals_predict_and_limits_speed(fitted, sine_orientations):
    model = fitted["cayley"]
    step = model.velocity_function()
    Q = sine_orientations[1][0]
    assert_allclose(np.array([step(q) for q in Q[::25]]), model.predict(Q[::25]),
                    rtol=1e-10, atol=1e-13)
    limited = model.velocity_function(max_speed=0.1)
    far = Rotation.from_euler("x", 170, degrees=True).as_quat()
    assert np.linalg.norm(limited(far)) <= 0.1 + 1e-15


def test_reproduction_errors_and_scorers_measure_angles(fitted, sine_orientations):
    model = fitted["log"]
    demos = [sine_orientations[i][0] for i in TEST]
    dts = [sine_orientations[i][2] for i in TEST]
    errors = reproduction_errors(model, demos, dt=dts)
    assert set(errors) == {"angle", "angle_dtw", "final_angle", "paths"}
    assert np.all(errors["angle_dtw"] <= errors["angle"] + 1e-12)  # DTW matches best
    assert np.all(np.degrees(errors["final_angle"]) < 1.0)
    Q, W, _ = stack(sine_orientations, TEST)
    score = make_rollout_scorer("angle")(model, Q, W)
    # the scorer infers each time step from the data (within 1% of the true ones)
    assert score == pytest.approx(-errors["angle"].mean(), rel=1e-2)
    with pytest.raises(ValueError, match="does not apply"):
        make_rollout_scorer("dtw")(model, Q, W)


def test_scikit_learn_conventions(fitted, sine_orientations):
    model = fitted["cayley"]
    again = pickle.loads(pickle.dumps(model))
    Q = sine_orientations[1][0]
    assert_allclose(again.predict(Q), model.predict(Q))
    assert clone(model).get_params()["estimator__alpha"] == 2
    Qt, Wt, groups = stack(sine_orientations, TRAIN)
    search = GridSearchCV(QuaternionDSRegressor(PolynomialDSRegressor()),
                          {"estimator__alpha": [1, 2]}, cv=GroupKFold(2))
    search.fit(Qt, Wt, groups=groups)
    assert search.best_params_["estimator__alpha"] in (1, 2)
    assert search.best_estimator_.certificate_.verified


def test_bad_input_is_named():
    model = QuaternionDSRegressor(PolynomialDSRegressor(alpha=1))
    s = np.linspace(1.0, 0.0, 20)
    Q = quaternion_exp(np.outer(s, [0.0, 0.0, 1.0]))
    W = np.outer(-s, [0.0, 0.0, 1.0])  # comes to rest at the target
    with pytest.raises(ValueError, match="unit quaternions"):
        model.fit(2.0 * Q, W)
    with pytest.raises(ValueError, match="unit quaternions"):
        model.fit(Q[:, :3], W)
    with pytest.raises(ValueError, match="angular velocities"):
        model.fit(Q, np.hstack([W, W]))
    with pytest.raises(ValueError, match="attractor"):
        QuaternionDSRegressor(attractor=[0.0, 0.0, 1.0]).fit(Q, W)
    model.fit(Q, W)
    with pytest.raises(ValueError, match="unit quaternions"):
        model.predict(3.0 * Q)
