"""PoseDSRegressor: both parts certified, run side by side, measured by both metrics."""

import pickle

import numpy as np
import pytest
from numpy.testing import assert_allclose
from sklearn.base import clone
from sklearn.model_selection import GridSearchCV, GroupKFold

from plyds_sklearn import PolynomialDSRegressor
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.metrics import reproduction_errors
from plyds_sklearn.orientation import PoseDSRegressor, QuaternionDSRegressor, geodesic_angle

from orientation_data import TARGET, lasa_orientations

TRAIN, TEST = [0, 2, 4, 6], [1, 3, 5]
FAST = dict(position=PolynomialDSRegressor(),
            orientation=QuaternionDSRegressor(PolynomialDSRegressor(alpha=2)))
OFFSET = np.array([400.0, -150.0, 250.0])  # mm: the target is not the origin


def pose_demos():
    """Sine's positions (lifted to 3-D, moved to OFFSET) with Angle's turn."""
    positions = load_lasa("Sine")
    turns = lasa_orientations("Angle")
    demos = []
    for demo, (Q, W, dt) in zip(positions.demos, turns):
        p, v = demo.pos[::4], demo.vel[::4]
        p3 = np.column_stack([p, 0.2 * p[:, 0]]) + OFFSET
        v3 = np.column_stack([v, 0.2 * v[:, 0]])
        n = min(len(p3), len(Q))
        demos.append((np.hstack([p3[:n], Q[:n]]), np.hstack([v3[:n], W[:n]]), dt))
    return demos


@pytest.fixture(scope="module")
def data():
    demos = pose_demos()
    X = np.vstack([demos[i][0] for i in TRAIN])
    Y = np.vstack([demos[i][1] for i in TRAIN])
    groups = np.concatenate([np.full(len(demos[i][0]), i) for i in TRAIN])
    return demos, X, Y, groups


@pytest.fixture(scope="module")
def model(data):
    _, X, Y, groups = data
    return PoseDSRegressor(**FAST, coupling="none").fit(X, Y, groups=groups)


def test_both_parts_are_certified_and_aim_at_the_demonstrations_end(model):
    assert model.position_certificate_.verified and model.orientation_certificate_.verified
    assert_allclose(model.attractor_[:3], OFFSET, atol=0.5)
    assert np.degrees(geodesic_angle(model.attractor_[3:], TARGET)) < 0.5
    assert_allclose(model.predict(model.attractor_[None]), 0.0, atol=1e-10)


def test_predict_is_each_part_and_velocity_function_agrees(model, data):
    demos = data[0]
    X = demos[1][0][::20]
    twist = model.predict(X)
    assert_allclose(twist[:, :3], model.position_estimator_.predict(X[:, :3]))
    assert_allclose(twist[:, 3:], model.orientation_estimator_.predict(X[:, 3:]))
    step = model.velocity_function()
    assert_allclose(np.array([step(x) for x in X]), twist, rtol=1e-10, atol=1e-12)


def test_held_out_rollouts_reach_the_pose(model, data):
    demos = data[0]
    starts = np.array([demos[i][0][0] for i in TEST])
    paths = model.rollout(starts, dt=demos[1][2], n_steps=2 * len(demos[1][0]))
    assert paths.shape == (3, 2 * len(demos[1][0]) + 1, 7)
    assert np.all(np.linalg.norm(paths[:, -1, :3] - model.attractor_[:3], axis=1) < 1.0)
    assert np.all(np.degrees(geodesic_angle(paths[:, -1, 3:], model.attractor_[3:])) < 1.0)
    errors = reproduction_errors(model, [demos[i][0] for i in TEST],
                                 dt=[demos[i][2] for i in TEST])
    assert {"dtw", "relative_dtw", "mse", "final_error", "angle", "angle_dtw",
            "final_angle"} <= set(errors)
    assert np.all(errors["final_error"] < 1.0)
    assert np.all(np.degrees(errors["final_angle"]) < 1.0)


def test_scikit_learn_conventions(model, data):
    demos, X, Y, groups = data
    again = pickle.loads(pickle.dumps(model))
    assert_allclose(again.predict(X[:50]), model.predict(X[:50]))
    assert clone(model).get_params()["orientation__estimator__alpha"] == 2
    light = PoseDSRegressor(PolynomialDSRegressor(alpha=1),
                            QuaternionDSRegressor(PolynomialDSRegressor(alpha=1)))
    search = GridSearchCV(light, {"orientation__estimator__alpha": [1, 2]}, cv=GroupKFold(2))
    search.fit(X, Y, groups=groups)
    assert search.best_estimator_.orientation_certificate_.verified


def test_bad_shapes_are_named(data):
    _, X, Y, _ = data
    with pytest.raises(ValueError, match=r"\(n_samples, 7\)"):
        PoseDSRegressor(**FAST).fit(X[:, :6], Y)
    with pytest.raises(ValueError, match="unit quaternions"):
        PoseDSRegressor(**FAST).fit(np.hstack([X[:, :3], 2 * X[:, 3:]]), Y)


def test_pace_coupling_keeps_the_proof_and_times_the_orientation(data):
    demos, X, Y, groups = data
    paced = PoseDSRegressor(**FAST, coupling="pace").fit(X, Y, groups=groups)
    low, high = paced.pace_.bounds
    assert 0.0 < low <= high
    # the factor is positive and bounded everywhere, far from the data too
    far = np.random.default_rng(0).uniform(-1e4, 1e4, size=(1000, 3))
    factor = paced.pace_(far)
    assert np.all((factor >= low * (1 - 1e-12)) & (factor <= high * (1 + 1e-12)))
    # W is the factor times the certified orientation field
    Xt = demos[1][0][::25]
    assert_allclose(paced.predict(Xt)[:, 3:],
                    paced.pace_(Xt[:, :3])[:, None]
                    * paced.orientation_estimator_.predict(Xt[:, 3:]), rtol=1e-12)
    step = paced.velocity_function()
    assert_allclose(np.array([step(x) for x in Xt]), paced.predict(Xt), rtol=1e-10,
                    atol=1e-12)
    # the joint rollout reaches the pose and stays on the unit quaternions
    start = demos[1][0][0]
    path = paced.rollout(start, dt=demos[1][2], n_steps=3 * len(demos[1][0]))[0]
    assert np.max(np.abs(np.linalg.norm(path[:, 3:], axis=1) - 1.0)) < 1e-12
    assert np.linalg.norm(path[-1, :3] - paced.attractor_[:3]) < 1.0
    assert np.degrees(geodesic_angle(path[-1, 3:], paced.attractor_[3:])) < 1.0
    # the orientation's Lyapunov function decreases along it
    V = paced.orientation_estimator_.lyapunov_value(path[::10, 3:])
    assert np.all(np.diff(V) <= 1e-12 * V[0])
