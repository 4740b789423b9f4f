"""The simulated arm: control law, workspace map, demonstrations, closed-loop rollouts."""

import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose

from plyds_sklearn import PolynomialDSRegressor
from plyds_sklearn.sim import (
    Push,
    TaskSpaceMap,
    joint_velocity_command,
    orientation_error,
    run_policy,
)


pybullet = pytest.importorskip("pybullet")

from plyds_sklearn.datasets import make_manipulation_demos, manipulation_task_names  # noqa: E402
from plyds_sklearn.sim import PandaArm  # noqa: E402


@pytest.fixture(scope="module")
def arm():
    with PandaArm() as simulated:
        yield simulated


@pytest.fixture(scope="module")
def sine_policy(lasa):
    sine = lasa("Sine")
    return sine, PolynomialDSRegressor().fit(sine.data, sine.target)


@pytest.fixture(scope="module")
def pick_and_place():
    return make_manipulation_demos("pick_and_place", n_demos=4, random_state=0)


# -- control law (numpy only) ----------------------------------------------------
def test_joint_command_realises_the_twist_and_respects_limits():
    rng = np.random.default_rng(0)
    J = rng.normal(size=(6, 7))
    twist = rng.normal(size=6) * 0.1
    q = np.zeros(7)
    wide = np.full(7, 10.0)
    qdot = joint_velocity_command(J, twist, q, lower=-wide, upper=wide, max_velocity=wide,
                                  rest=rng.normal(size=7), damping=0.0)
    # the null-space pull does not disturb the task
    assert_allclose(J @ qdot, twist, atol=1e-10)
    # speed limits scale the whole vector: same direction in task space
    slow = np.full(7, 0.01)
    limited = joint_velocity_command(J, twist, q, lower=-wide, upper=wide,
                                     max_velocity=slow, damping=0.0)
    assert np.max(np.abs(limited)) == pytest.approx(0.01)
    free = joint_velocity_command(J, twist, q, lower=-wide, upper=wide, max_velocity=wide,
                                  damping=0.0)
    assert_allclose(limited / np.linalg.norm(limited), free / np.linalg.norm(free))
    # a joint at its limit never moves further out
    at_limit = np.where(np.arange(7) == 2, wide, 0.0)
    blocked = joint_velocity_command(J, np.sign(free[2]) * twist, at_limit, lower=-wide,
                                     upper=wide, max_velocity=wide, damping=0.0)
    assert blocked[2] <= 0.0


def test_posture_pull_stays_in_the_null_space_with_damping():
    # the damped inverse realises the twist slightly short, but the posture
    # term must not move the end effector at all (else it fights the policy
    # near the target and leaves a steady-state offset)
    rng = np.random.default_rng(1)
    J = rng.normal(size=(6, 7))
    wide = np.full(7, 10.0)
    kwargs = dict(lower=-wide, upper=wide, max_velocity=wide, damping=0.1)
    twist = rng.normal(size=6) * 0.1
    with_pull = joint_velocity_command(J, twist, np.zeros(7), rest=rng.normal(size=7),
                                       **kwargs)
    without = joint_velocity_command(J, twist, np.zeros(7), **kwargs)
    assert_allclose(J @ with_pull, J @ without, atol=1e-12)


def test_orientation_error_is_the_rotation_vector():
    angle = 0.3
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    turned = np.append(np.sin(angle / 2) * axis, np.cos(angle / 2))
    assert_allclose(orientation_error([0, 0, 0, 1], turned), angle * axis, atol=1e-12)
    assert_allclose(orientation_error(turned, turned), 0.0, atol=1e-12)


def test_task_space_map_round_trip_and_errors():
    plane = TaskSpaceMap.lasa()
    Z = np.array([[10.0, -20.0], [0.0, 0.0]])
    assert_allclose(plane.to_policy(plane.to_world(Z)), Z)
    assert_allclose(plane.to_world([[0.0, 0.0]])[0], plane.origin)
    assert_allclose(plane.velocity_to_world([[1.0, 0.0]])[0], [0.0, 0.004, 0.0])
    with pytest.raises(ValueError, match="orthonormal"):
        TaskSpaceMap([0.5, 0, 0.3], basis=[[1, 0, 0], [1, 0, 0]])
    with pytest.raises(ValueError, match="scale must be a positive"):
        TaskSpaceMap([0.5, 0, 0.3], scale=0)
    with pytest.raises(ValueError, match="origin must be 3"):
        TaskSpaceMap([0.5, 0])


def test_push_validation():
    with pytest.raises(ValueError, match="displacement must be 3"):
        Push(time=1.0, displacement=(0.1, 0.0))
    with pytest.raises(ValueError, match="duration must be positive"):
        Push(time=1.0, displacement=(0.1, 0.0, 0.0), duration=0.0)


def test_arm_time_step_is_dt():
    with pytest.raises(ValueError, match="dt must be in"):
        PandaArm(dt=0.0)
    with PandaArm(dt=0.01) as coarse:
        assert coarse.dt == 0.01


def test_missing_pybullet_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "pybullet", None)
    with pytest.raises(ImportError, match=r"plyds-sklearn\[sim\]"):
        PandaArm()


# -- the arm ---------------------------------------------------------------------
def test_move_to_places_the_gripper_down(arm):
    for target in ([0.5, 0.0, 0.3], [0.4, -0.3, 0.2], [0.6, 0.2, 0.5]):
        assert arm.move_to(target) < 1e-5
        assert_allclose(arm.end_effector_position(), target, atol=1e-5)
        assert np.linalg.norm(orientation_error(arm.end_effector_orientation(),
                                                arm.down_orientation_)) < 1e-3
    assert arm.move_to([0.5, 0.0, 0.3], max_error=1e-3) < 1e-3
    with pytest.raises(ValueError, match="outside its workspace"):
        arm.move_to([2.0, 0.0, 0.3])


def test_velocity_command_is_tracked(arm):
    arm.move_to([0.5, -0.1, 0.3])
    velocity = np.array([0.0, 0.1, 0.05])
    for _ in range(240):
        qdot = arm.step(velocity)
        assert np.all(np.abs(qdot) <= arm.max_joint_velocity_ + 1e-12)
    moved = arm.end_effector_position() - [0.5, -0.1, 0.3]
    assert_allclose(moved, velocity, atol=5e-3)  # 1 s at that velocity


def test_the_floor_does_not_stop_the_arm(arm):
    # the floor is drawn for the camera only: a path below z = 0 is followed
    arm.move_to([0.5, 0.0, 0.05])
    for _ in range(240):
        arm.step([0.0, 0.0, -0.1])
    assert arm.end_effector_position()[2] < -0.03


# -- demonstrations --------------------------------------------------------------
def test_manipulation_demos_are_three_dimensional(pick_and_place):
    for task in manipulation_task_names():
        data = (pick_and_place if task == "pick_and_place"
                else make_manipulation_demos(task, n_demos=2, random_state=1))
        assert data.data.shape == (2000 if task != "pick_and_place" else 4000, 3)
        assert data.data.shape == data.target.shape
        for demo in data.demos:
            centred = demo.pos - demo.pos.mean(axis=0)
            singular = np.linalg.svd(centred, compute_uv=False)
            # no plane holds the path: the off-plane spread is real (mm, noise 0.5)
            assert singular[2] / singular[0] > 0.02, task
            assert singular[2] / np.sqrt(len(centred)) > 2.0, task
            assert np.linalg.norm(demo.pos[-1]) < 3.0  # ends on the target
            assert np.linalg.norm(demo.pos[0]) > 200.0  # starts far from it


def test_recorded_velocities_match_the_positions():
    data = make_manipulation_demos("root_parabola", n_demos=1, noise=0.0, random_state=0)
    demo = data.demos[0]
    finite_difference = np.gradient(demo.pos, demo.t, axis=0)
    speed = np.linalg.norm(demo.vel, axis=1).max()
    assert np.sqrt(np.mean((finite_difference - demo.vel) ** 2)) < 0.01 * speed


def test_manipulation_demos_are_reproducible_and_validated():
    a = make_manipulation_demos("prolonged_sine", n_demos=1, n_samples=50, random_state=3)
    b = make_manipulation_demos("prolonged_sine", n_demos=1, n_samples=50, random_state=3)
    assert_allclose(a.data, b.data)
    assert a.groups.shape == (50,) and a.workspace_map.scale == 1e-3
    with pytest.raises(ValueError, match="valid tasks are"):
        make_manipulation_demos("juggling")
    with pytest.raises(ValueError, match="n_demos must be"):
        make_manipulation_demos("prolonged_sine", n_demos=0)


# -- closed-loop rollouts ----------------------------------------------------------
def test_lasa_policy_reaches_the_target_from_every_demo_start(arm, sine_policy):
    sine, policy = sine_policy
    for demo in sine.demos:
        result = run_policy(policy, demo.pos[0], arm=arm, task_map=TaskSpaceMap.lasa(),
                            n_steps=1920)  # 8 s at the arm's 240 Hz
        assert result.final_error < 0.01
        assert result.reached
        # it stayed on its plane (x = 0.5 m)
        assert np.max(np.abs(result.position[:, 0] - 0.5)) < 2e-3


def test_3d_policy_reaches_the_target_from_every_demo_start(arm, pick_and_place):
    policy = PolynomialDSRegressor(alpha=2, lambda2=1e-3)
    policy.fit(pick_and_place.data, pick_and_place.target)
    assert policy.certificate_.verified
    for demo in pick_and_place.demos:
        result = run_policy(policy, demo.pos[0], arm=arm,
                            task_map=pick_and_place.workspace_map, n_steps=4800)
        assert result.final_error < 0.01, result.final_error


def _ball_on_path(demos, fraction=0.4, radius=0.08):
    from plyds_sklearn.safety import Sphere

    mean = np.mean([d.pos for d in demos], axis=0)
    extent = np.ptp(np.vstack([d.pos for d in demos]), axis=0).max()
    return Sphere(mean[int(fraction * (len(mean) - 1))], radius * extent)


def test_arm_avoids_a_ball_on_the_demonstrated_path(arm, sine_policy):
    sine, policy = sine_policy
    ball = _ball_on_path(sine.demos)
    lasa_map = TaskSpaceMap.lasa()
    for demo in sine.demos[::3]:
        plain = run_policy(policy, demo.pos[0], arm=arm, task_map=lasa_map,
                           n_steps=1920)
        assert ball.barrier(plain.policy_position).min() < 0  # the path runs through it
        safe = run_policy(policy, demo.pos[0], arm=arm, task_map=lasa_map, n_steps=1920,
                          obstacles=[ball])
        assert ball.barrier(safe.policy_position).min() >= 0
        assert safe.reached


def test_arm_avoids_a_ball_in_3d(arm, pick_and_place):
    from plyds_sklearn.safety import SafetyFilter

    policy = PolynomialDSRegressor(alpha=2, lambda2=1e-3)
    policy.fit(pick_and_place.data, pick_and_place.target)
    ball = _ball_on_path(pick_and_place.demos)
    # 2 mm of margin for the arm's tracking error (the policy is in mm)
    safe = SafetyFilter(policy, [ball], margin=2.0)
    for demo in pick_and_place.demos[:2]:
        result = run_policy(safe, demo.pos[0], arm=arm,
                            task_map=pick_and_place.workspace_map, n_steps=4800)
        assert ball.barrier(result.policy_position).min() >= 0
        assert result.final_error < 0.01


def test_pushed_rollout_recovers(arm, sine_policy):
    sine, policy = sine_policy
    start = sine.demos[0].pos[0]
    plain = run_policy(policy, start, arm=arm, task_map=TaskSpaceMap.lasa(),
                       n_steps=1920)
    push = Push(time=1.0, displacement=(0.0, 0.0, 0.1), duration=0.2)
    pushed = run_policy(policy, start, arm=arm, task_map=TaskSpaceMap.lasa(),
                        n_steps=1920, pushes=[push])
    # the push really moved the arm off its path ...
    assert np.max(np.linalg.norm(pushed.position - plain.position, axis=1)) > 0.05
    # ... and the policy brought it back
    assert pushed.recovered
    assert 0 < pushed.recovery_time < 7.0
    assert pushed.final_error < 0.01
    assert not plain.recovered and np.isnan(plain.recovery_time)


def test_run_policy_validates_its_input(arm, sine_policy):
    _, policy = sine_policy
    with pytest.raises(ValueError, match="start has 3 coordinates"):
        run_policy(policy, [1.0, 2.0, 3.0], arm=arm, task_map=TaskSpaceMap.lasa())
    with pytest.raises(TypeError, match="task_map must be a TaskSpaceMap"):
        run_policy(policy, [1.0, 2.0], arm=arm, task_map=None)
    with pytest.raises(TypeError, match="pushes must be Push"):
        run_policy(policy, [1.0, 2.0], arm=arm, task_map=TaskSpaceMap.lasa(),
                   pushes=[(1.0, 0.0, 0.0)])
    for n_steps in (0, 8.0):  # a count of control steps, not seconds
        with pytest.raises(ValueError, match="n_steps must be a positive integer"):
            run_policy(policy, [1.0, 2.0], arm=arm, task_map=TaskSpaceMap.lasa(),
                       n_steps=n_steps)
    with pytest.raises(ValueError, match="target_radius must be a positive"):
        run_policy(policy, [1.0, 2.0], arm=arm, task_map=TaskSpaceMap.lasa(),
                   target_radius=0.0)


def test_rollout_lasts_n_steps_of_the_arm_and_settles_within_target_radius(arm,
                                                                           sine_policy):
    sine, policy = sine_policy
    start = sine.demos[0].pos[0]
    result = run_policy(policy, start, arm=arm, task_map=TaskSpaceMap.lasa(),
                        n_steps=480)
    assert result.position.shape == (481, 3) and result.command.shape == (480, 3)
    assert_allclose(result.time[-1], 480 * arm.dt)  # 2 s at 1/240 s
    assert result.target_radius == 0.01
    # 2 s are too short to settle within 1 cm; twice the final distance counts
    assert result.final_error > 0.01 and not result.reached
    radius = 2 * result.final_error
    wide = run_policy(policy, start, arm=arm, task_map=TaskSpaceMap.lasa(), n_steps=480,
                      target_radius=radius)
    assert wide.target_radius == radius and wide.reached


def test_the_arm_follows_a_moving_target_and_settles_on_it(arm, sine_policy):
    sine, policy = sine_policy
    lasa_map = TaskSpaceMap.lasa()
    slide = np.array([0.0, 30.0])  # mm in the policy's plane, over the first 2 s

    def target(t):
        return policy.attractor_ + min(t / 2.0, 1.0) * slide

    result = run_policy(policy, sine.demos[0].pos[0], arm=arm, task_map=lasa_map,
                        n_steps=1920, target=target)
    assert_allclose(result.target_path, lasa_map.to_world(
        np.array([target(t) for t in result.time])))
    assert_allclose(result.target, result.target_path[-1])
    # measured to the moved target, which the fixed field would miss by 30 mm
    assert result.reached and result.final_error < 0.01
    final = result.policy_position[-1]
    assert np.linalg.norm(final - policy.attractor_) > 20.0
    with pytest.raises(TypeError, match="target must be a callable"):
        run_policy(policy, sine.demos[0].pos[0], arm=arm, task_map=lasa_map, n_steps=10,
                   target=policy.attractor_)
    with pytest.raises(ValueError, match=r"target\(t\) must return a finite position"):
        run_policy(policy, sine.demos[0].pos[0], arm=arm, task_map=lasa_map, n_steps=10,
                   target=lambda t: [0.0, 0.0, 0.0])
