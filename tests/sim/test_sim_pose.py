"""Full-pose control of the simulated arm: orientation commands and pose policies."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

pytest.importorskip("pybullet")

from plyds_sklearn.datasets import make_pose_demos  # noqa: E402
from plyds_sklearn.orientation._quaternion import (  # noqa: E402
    geodesic_angle,
    quaternion_conjugate,
    quaternion_exp,
    quaternion_log,
    quaternion_multiply,
)
from plyds_sklearn.sim import PandaArm, Push, TaskSpaceMap, run_policy  # noqa: E402

_DOWN = np.array([1.0, 0.0, 0.0, 0.0])


def _turned(rotation_vector, quaternion):
    return quaternion_multiply(quaternion_exp(rotation_vector), quaternion)


class ProportionalPose:
    """A stand-in pose policy: ``v = -k (p - p*)``, ``W = k log(q* conj(q))``."""

    n_features_in_ = 7

    def __init__(self, attractor, gain=1.0, max_demo_speed=150.0,
                 max_demo_angular_speed=0.6):
        self.attractor_ = np.asarray(attractor, dtype=float)
        self.gain = gain
        self.max_demo_speed_ = max_demo_speed
        self.max_demo_angular_speed_ = max_demo_angular_speed

    def predict(self, X):
        X = np.atleast_2d(X)
        v = -self.gain * (X[:, :3] - self.attractor_[:3])
        W = self.gain * quaternion_log(quaternion_multiply(
            self.attractor_[3:], quaternion_conjugate(X[:, 3:])))
        return np.hstack([v, W])


@pytest.fixture(scope="module")
def arm():
    with PandaArm() as simulated:
        yield simulated


@pytest.fixture(scope="module")
def pouring():
    return make_pose_demos("pouring", n_demos=3, random_state=0)


def _start(demo):
    return np.concatenate([demo.pos[0], demo.quat[0]])


# -- the arm ---------------------------------------------------------------------
@pytest.mark.parametrize("omega", [[0.0, 0.0, 0.4], [0.3, 0.0, 0.0], [0.1, -0.2, 0.2]])
def test_constant_angular_velocity_turns_the_gripper_at_that_rate(arm, omega):
    omega = np.asarray(omega)
    arm.move_to([0.5, 0.0, 0.3])
    start_position = arm.end_effector_position()
    start = arm.end_effector_orientation()
    measured = []
    for _ in range(240):  # 1 s
        arm.step(np.zeros(3), omega)
        measured.append(arm.end_effector_angular_velocity())
    # q(1 s) = exp(omega * 1 s) * q(0), up to the motors' start-up
    turned = quaternion_log(quaternion_multiply(arm.end_effector_orientation(),
                                                quaternion_conjugate(start)))
    assert_allclose(turned, omega, atol=0.02 * np.linalg.norm(omega))
    # the measured angular velocity is the command once the motors are up to speed
    assert_allclose(np.mean(measured[24:], axis=0), omega, atol=1e-3)
    # and the position is held
    assert np.linalg.norm(arm.end_effector_position() - start_position) < 1e-3


def test_angular_velocity_none_holds_the_gripper_down(arm):
    arm.move_to([0.5, 0.0, 0.3], _turned([0.2, 0.0, 0.0], _DOWN))
    for _ in range(480):
        arm.step(np.zeros(3))  # orientation_gain pulls it back down
    assert geodesic_angle(arm.end_effector_orientation(), _DOWN) < 1e-3
    with pytest.raises(ValueError, match="angular_velocity must have 3"):
        arm.step(np.zeros(3), [0.0, 1.0])


@pytest.mark.parametrize("position, rotation", [
    ([0.5, 0.15, 0.3], [np.radians(100.0), 0.0, 0.0]),  # pouring's target
    ([0.5, 0.25, 0.12], [0.0, 0.0, np.pi / 2]),
    ([0.45, -0.2, 0.35], [0.3, -0.4, 0.8]),
])
def test_move_to_reaches_the_orientation(arm, position, rotation):
    desired = _turned(rotation, _DOWN)
    assert arm.move_to(position, desired) < 1e-5
    assert_allclose(arm.end_effector_position(), position, atol=1e-5)
    assert geodesic_angle(arm.end_effector_orientation(), desired) < 1e-3
    # -q is the same orientation
    arm.move_to(position, -desired)
    assert geodesic_angle(arm.end_effector_orientation(), desired) < 1e-3


def test_move_to_rejects_unreachable_or_bad_orientations(arm):
    # gripper pointing forward, horizontally, close to the base: beyond joint 6
    forward = _turned([0.0, -np.pi / 2, 0.0], _DOWN)
    with pytest.raises(ValueError, match="cannot reach .* with orientation"):
        arm.move_to([0.5, 0.0, 0.3], forward)
    with pytest.raises(ValueError, match="outside its workspace"):
        arm.move_to([2.0, 0.0, 0.3], _DOWN)
    with pytest.raises(ValueError, match="unit quaternion"):
        arm.move_to([0.5, 0.0, 0.3], [0.0, 0.0, 0.0, 2.0])
    with pytest.raises(ValueError, match="unit quaternion"):
        arm.move_to([0.5, 0.0, 0.3], [0.0, 0.0, 1.0])


# -- pose policies ---------------------------------------------------------------
def test_pose_policy_reaches_the_target_pose(arm, pouring):
    policy = ProportionalPose(pouring.attractor)
    result = run_policy(policy, _start(pouring.demos[0]), arm=arm,
                        task_map=pouring.workspace_map, n_steps=2400)
    assert result.orientation.shape == (2401, 4)
    assert result.angular_command.shape == result.command.shape == (2400, 3)
    assert_allclose(result.target, 1e-3 * pouring.attractor[:3])
    assert_allclose(result.target_orientation, pouring.attractor[3:])
    assert result.final_error < 0.002  # m
    assert result.final_angle_error < 0.5  # degrees
    assert result.reached and result.target_angle == 2.0
    assert_allclose(result.policy_position[-1], pouring.attractor[:3], atol=2.0)
    # the path starts at the start pose and its orientation is continuous
    assert_allclose(result.policy_position[0], pouring.demos[0].pos[0], atol=0.01)
    assert geodesic_angle(result.orientation[0], pouring.demos[0].quat[0]) < 1e-3
    assert np.min(np.sum(result.orientation[1:] * result.orientation[:-1], axis=1)) > 0.99
    # the angle tolerance counts: 2 degrees is not reached within 1 s
    short = run_policy(policy, _start(pouring.demos[0]), arm=arm,
                       task_map=pouring.workspace_map, n_steps=240, target_radius=1.0)
    assert short.final_angle_error > 2.0 and not short.reached
    wide = run_policy(policy, _start(pouring.demos[0]), arm=arm,
                      task_map=pouring.workspace_map, n_steps=240, target_radius=1.0,
                      target_angle=180.0)
    assert wide.reached


def test_pose_speed_limits_rescale_each_part(arm, pouring):
    fast = ProportionalPose(pouring.attractor, gain=5.0)
    result = run_policy(fast, _start(pouring.demos[1]), arm=arm,
                        task_map=pouring.workspace_map, n_steps=480, max_speed=50.0,
                        max_angular_speed=0.2)
    assert np.linalg.norm(result.command, axis=1).max() <= 0.05 + 1e-12  # m/s
    assert np.linalg.norm(result.angular_command, axis=1).max() <= 0.2 + 1e-12
    # limited, not zeroed: each part keeps the policy's direction
    twist = fast.predict(np.concatenate([result.policy_position[0],
                                         result.orientation[0]])[None])[0]
    assert_allclose(result.angular_command[0] / 0.2, twist[3:] / np.linalg.norm(twist[3:]),
                    atol=1e-9)
    # the defaults are twice the demonstrated speeds
    default = run_policy(fast, _start(pouring.demos[1]), arm=arm,
                         task_map=pouring.workspace_map, n_steps=24)
    assert np.linalg.norm(default.angular_command, axis=1).max() == pytest.approx(1.2)


def test_pushed_pose_policy_recovers(arm, pouring):
    policy = ProportionalPose(pouring.attractor)
    push = Push(time=1.5, displacement=(0.0, 0.08, 0.0))
    result = run_policy(policy, _start(pouring.demos[2]), arm=arm,
                        task_map=pouring.workspace_map, n_steps=2400, pushes=[push])
    during = (result.time[:-1] >= 1.5) & (result.time[:-1] < 1.7)
    assert during.sum() == 48  # 0.2 s
    assert_allclose(result.command[during], np.tile([0.0, 0.4, 0.0], (48, 1)))
    assert_allclose(result.angular_command[during], 0.0)
    assert result.recovered and result.final_angle_error < 0.5


def test_position_rollouts_have_no_orientation(arm, lasa):
    from plyds_sklearn import PolynomialDSRegressor

    sine = lasa("Sine")
    policy = PolynomialDSRegressor(alpha=2).fit(sine.data, sine.target)
    result = run_policy(policy, sine.demos[0].pos[0], arm=arm,
                        task_map=TaskSpaceMap.lasa(), n_steps=24)
    assert result.orientation is None and result.angular_command is None
    assert result.target_orientation is None and np.isnan(result.final_angle_error)


def test_run_policy_validates_a_pose(arm, pouring):
    policy = ProportionalPose(pouring.attractor)
    start = _start(pouring.demos[0])
    task_map = pouring.workspace_map
    with pytest.raises(ValueError, match="starts from a pose"):
        run_policy(policy, start[:3], arm=arm, task_map=task_map)
    with pytest.raises(ValueError, match="unit quaternion"):
        run_policy(policy, np.concatenate([start[:3], 2 * start[3:]]), arm=arm,
                   task_map=task_map)
    with pytest.raises(ValueError, match="must not rotate"):
        run_policy(policy, start, arm=arm,
                   task_map=TaskSpaceMap([0, 0, 0], basis=[[0, 1, 0], [1, 0, 0],
                                                            [0, 0, 1]]))
    with pytest.raises(ValueError, match="must be 3-D"):
        run_policy(policy, start, arm=arm, task_map=TaskSpaceMap.lasa())
    with pytest.raises(ValueError, match="target_angle must be a positive"):
        run_policy(policy, start, arm=arm, task_map=task_map, target_angle=0.0)
    with pytest.raises(ValueError, match="max_angular_speed must be positive"):
        run_policy(policy, start, arm=arm, task_map=task_map, max_angular_speed=0.0)
    with pytest.raises(ValueError, match="not supported for pose"):
        from plyds_sklearn.safety import Sphere

        run_policy(policy, start, arm=arm, task_map=task_map,
                   obstacles=[Sphere([400.0, 0.0, 300.0], 10.0)])
    no_target = ProportionalPose(pouring.attractor)
    no_target.attractor_ = None
    no_target.predict = policy.predict
    with pytest.raises(ValueError, match="attractor_ of shape"):
        run_policy(no_target, start, arm=arm, task_map=task_map)
    position_only = ProportionalPose(pouring.attractor)
    position_only.n_features_in_ = 3
    with pytest.raises(ValueError, match="fitted on 3"):
        run_policy(position_only, start, arm=arm, task_map=task_map)


def test_real_pose_regressor_on_the_arm(arm):
    orientation = pytest.importorskip("plyds_sklearn.orientation")
    if not hasattr(orientation, "PoseDSRegressor"):
        pytest.skip("plyds_sklearn.orientation.PoseDSRegressor is not available yet")
    demos = make_pose_demos("pouring", n_demos=3, n_samples=300, random_state=0)
    train = demos.groups < 2
    policy = orientation.PoseDSRegressor().fit(demos.data[train], demos.target[train],
                                               groups=demos.groups[train])
    start = _start(demos.demos[2])  # held out
    result = run_policy(policy, start, arm=arm, task_map=demos.workspace_map,
                        n_steps=2880)  # 12 s: it settles in about 7
    assert result.final_error < 0.01
    assert result.final_angle_error < 2.0
    assert result.reached
    # closed loop, the arm follows the policy's own flow from the same start
    flow = policy.rollout(start, dt=arm.dt, n_steps=2880)[0]
    # the motors' lag and the damped least squares' shortfall shift the arm
    # along the flow: measured 10 mm (of a 43 cm path) and 1.3 degrees
    assert np.max(np.linalg.norm(result.policy_position - flow[:, :3], axis=1)) < 20.0
    assert np.degrees(np.max(geodesic_angle(result.orientation, flow[:, 3:]))) < 3.0
