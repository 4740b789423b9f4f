"""Quaternions, the tangent charts and the group integrator against references."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from plyds_sklearn.orientation import (
    angular_velocities,
    average_orientation,
    geodesic_angle,
    make_continuous,
    quaternion_conjugate,
    quaternion_exp,
    quaternion_log,
    quaternion_multiply,
)
from plyds_sklearn.orientation._charts import (
    CHARTS,
    chart_coordinates,
    chart_orientations,
    chart_velocities,
    world_velocities,
)
from plyds_sklearn.orientation._quaternion import left_jacobian, left_jacobian_inverse
from plyds_sklearn.orientation._rollout import rkmk4_rollout


def random_rotation_vectors(n, max_angle=np.pi, seed=0):
    rng = np.random.default_rng(seed)
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    return axes * rng.uniform(0.0, max_angle, size=(n, 1))


def test_exp_log_and_product_agree_with_scipy():
    r = random_rotation_vectors(500, max_angle=np.pi - 1e-6)
    assert_allclose(quaternion_exp(r), Rotation.from_rotvec(r).as_quat(), atol=1e-15)
    assert_allclose(quaternion_log(quaternion_exp(r)), r, atol=1e-12)
    p, q = Rotation.random(100, random_state=1), Rotation.random(100, random_state=2)
    assert_allclose(quaternion_multiply(p.as_quat(), q.as_quat()), (p * q).as_quat(),
                    atol=1e-15)


def test_log_is_the_same_for_q_and_minus_q_and_exact_near_the_identity():
    r = np.array([[1e-9, -2e-9, 3e-10], [0.0, 0.0, 0.0], [0.2, 0.1, -2.9]])
    Q = quaternion_exp(r)
    assert_allclose(quaternion_log(-Q), r, rtol=1e-12, atol=1e-20)
    assert_allclose(quaternion_conjugate(Q)[:, :3], -Q[:, :3])


def test_left_jacobian_matches_finite_differences_and_its_inverse():
    rng = np.random.default_rng(3)
    for r in random_rotation_vectors(20, max_angle=np.pi - 1e-3, seed=4):
        rdot = rng.normal(size=3)
        h = 1e-6
        forward = quaternion_exp(r + h * rdot)
        backward = quaternion_exp(r - h * rdot)
        W = quaternion_log(quaternion_multiply(forward, quaternion_conjugate(backward))) / (2 * h)
        assert_allclose(left_jacobian(r) @ rdot, W, atol=1e-8)
        assert_allclose(left_jacobian_inverse(r) @ left_jacobian(r), np.eye(3), atol=1e-12)
    # the series below 0.05 rad continue the closed forms
    for angle in (1e-9, 1e-4, 0.0499999, 0.0500001, 0.2):
        r = angle * np.array([0.6, 0.0, 0.8])
        assert_allclose(left_jacobian_inverse(r) @ left_jacobian(r), np.eye(3), atol=1e-15)
    below, above = (left_jacobian(s * np.array([0.6, 0.0, 0.8])) for s in (0.05 - 1e-12, 0.05))
    assert_allclose(below, above, atol=1e-14)


@pytest.mark.parametrize("chart", CHARTS)
def test_chart_velocities_are_the_derivative_of_the_chart(chart):
    target = Rotation.from_euler("zyx", [30.0, -50.0, 100.0], degrees=True).as_quat()
    rng = np.random.default_rng(5)
    Q = quaternion_multiply(quaternion_exp(random_rotation_vectors(30, np.pi - 0.05)), target)
    W = rng.normal(size=(30, 3))
    p, r = chart_coordinates(Q, target, chart)
    h = 1e-6
    ahead = chart_coordinates(quaternion_multiply(quaternion_exp(h * W), Q), target, chart)[0]
    behind = chart_coordinates(quaternion_multiply(quaternion_exp(-h * W), Q), target, chart)[0]
    pdot = chart_velocities(r, W, chart)
    assert_allclose(pdot, (ahead - behind) / (2 * h), rtol=1e-6, atol=1e-6)
    assert_allclose(world_velocities(r, pdot, chart), W, atol=1e-10)
    back = chart_orientations(p, target, chart)
    assert_allclose(np.abs(np.sum(back * Q, axis=1)), 1.0, atol=1e-12)


def test_the_cayley_chart_covers_every_orientation_less_than_pi_away():
    target = np.array([0.0, 0.0, 0.0, 1.0])
    near_pi = quaternion_exp(np.array([[np.pi - 1e-6, 0.0, 0.0]]))
    p, _ = chart_coordinates(near_pi, target, "cayley")
    assert np.linalg.norm(p) > 1e6  # pi is at infinity
    assert np.linalg.norm(chart_coordinates(near_pi, target, "log")[0]) < np.pi


def test_make_continuous_and_angular_velocities_survive_sign_flips():
    t = np.linspace(0.0, 2.0, 201)
    rate = np.array([0.3, -0.4, 1.2])
    Q = quaternion_exp(np.outer(t, rate))
    flipped = Q * np.where(np.random.default_rng(6).random(len(Q)) < 0.5, -1.0, 1.0)[:, None]
    continuous = make_continuous(flipped)
    assert np.all(np.sum(continuous[1:] * continuous[:-1], axis=1) > 0)
    assert_allclose(angular_velocities(flipped, 0.01), np.tile(rate, (len(t), 1)), atol=1e-12)


def test_angular_velocities_are_second_order_on_a_varying_rotation():
    # a rotation whose axis turns: W(t) from the exact derivative of the path
    def path(t):
        return quaternion_multiply(quaternion_exp(np.outer(np.sin(t), [0.0, 0.0, 1.0])),
                                   quaternion_exp(np.outer(0.5 * t, [1.0, 0.0, 0.0])))

    def exact(t, h=1e-6):
        return quaternion_log(quaternion_multiply(path(t + h), quaternion_conjugate(path(t - h)))) / (2 * h)

    errors = []
    for dt in (0.02, 0.01):
        t = np.arange(0.0, 2.0, dt)
        errors.append(np.max(np.abs(angular_velocities(path(t), dt) - exact(t))))
    assert errors[1] < errors[0] / 3.0  # second order: about a quarter


def test_average_orientation_and_geodesic_angle():
    Q = quaternion_exp([[0.0, 0.0, 0.2], [0.0, 0.0, -0.2], [0.0, 0.0, 0.0]])
    assert_allclose(average_orientation(np.vstack([Q[0], -Q[1], Q[2]])), [0, 0, 0, 1],
                    atol=1e-15)
    assert_allclose(geodesic_angle(Q[0], -Q[1]), 0.4, atol=1e-15)


def test_the_group_integrator_is_fourth_order_and_stays_on_the_sphere():
    def field(Q):  # a world-frame rotation that varies along the path
        return np.column_stack([np.sin(Q[:, 3]), 0.5 * np.ones(len(Q)), Q[:, 0]])

    start = quaternion_exp([[0.3, -0.2, 0.1]])
    reference = rkmk4_rollout(field, start, dt=4e-3, n_steps=500)[0, -1]
    errors = [geodesic_angle(rkmk4_rollout(field, start, dt=dt, n_steps=int(2 / dt))[0, -1],
                             reference) for dt in (0.1, 0.05)]
    assert errors[1] < errors[0] / 10.0  # fourth order: about a sixteenth
    long = rkmk4_rollout(field, start, dt=0.01, n_steps=5000)[0]
    assert np.max(np.abs(np.linalg.norm(long, axis=1) - 1.0)) < 1e-13
