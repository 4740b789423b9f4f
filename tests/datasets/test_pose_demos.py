"""Full-pose demonstrations recorded on the simulated arm (make_pose_demos)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

pytest.importorskip("pybullet")

from plyds_sklearn.datasets import make_pose_demos, pose_task_names  # noqa: E402
from plyds_sklearn.orientation._quaternion import (  # noqa: E402
    angular_velocities,
    geodesic_angle,
)

_DOWN = np.array([1.0, 0.0, 0.0, 0.0])
_IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


@pytest.fixture(scope="module", params=pose_task_names())
def clean(request):
    """Two noise-free demonstrations of each task: the arm's own measurements."""
    return make_pose_demos(request.param, n_demos=2, noise=0.0, angle_noise=0.0,
                           random_state=0)


@pytest.fixture(scope="module")
def noisy():
    return make_pose_demos("regrasp", n_demos=3, random_state=1)


def test_task_names():
    assert pose_task_names() == ["pouring", "regrasp"]


def test_bunch_shapes_and_contents(noisy):
    assert noisy.data.shape == (3000, 7) and noisy.target.shape == (3000, 6)
    assert_allclose(np.bincount(noisy.groups), [1000] * 3)
    assert len(noisy.demos) == 3
    for i, demo in enumerate(noisy.demos):
        assert demo.pos.shape == demo.vel.shape == demo.angvel.shape == (1000, 3)
        assert demo.quat.shape == (1000, 4) and demo.t.shape == (1000,)
        assert_allclose(np.diff(demo.t), demo.dt, rtol=1e-9)
        rows = noisy.groups == i
        assert_allclose(noisy.data[rows], np.hstack([demo.pos, demo.quat]))
        assert_allclose(noisy.target[rows], np.hstack([demo.vel, demo.angvel]))
        # 6-8 s of motion and 1 s at rest
        assert 7.0 <= demo.t[-1] <= 9.0
    assert noisy.dt == pytest.approx(np.mean([d.dt for d in noisy.demos]))
    assert noisy.name == "regrasp" and "regrasp" in noisy.DESCR
    assert noisy.workspace_map.scale == 1e-3
    assert_allclose(noisy.workspace_map.origin, 0.0)
    X, y = make_pose_demos("regrasp", n_demos=3, random_state=1, return_X_y=True)
    assert_allclose(X, noisy.data) and assert_allclose(y, noisy.target)


def test_quaternions_are_unit_and_continuous(noisy, clean):
    for data in (noisy, clean):
        for demo in data.demos:
            assert_allclose(np.linalg.norm(demo.quat, axis=1), 1.0, atol=1e-12)
            # no sign flips: neighbours about 0.1 degree apart, dot ~ 1
            assert np.min(np.sum(demo.quat[1:] * demo.quat[:-1], axis=1)) > 0.99
            # every demonstration ends on the attractor's sign
            assert demo.quat[-1] @ data.attractor[3:] > 0.99


def test_demonstrations_end_on_the_target(clean, noisy):
    for data, radius, angle in ((clean, 1.0, 0.5), (noisy, 3.0, 1.0)):
        target = data.target_pose
        for demo in data.demos:
            assert np.linalg.norm(demo.pos[-1] - target[:3]) < radius
            assert np.degrees(geodesic_angle(demo.quat[-1], target[3:])) < angle
            # and rest there (mm/s)
            assert np.linalg.norm(demo.vel[-1]) < radius
        assert_allclose(data.attractor[:3], target[:3], atol=radius)
        assert_allclose(data.attractor[3:], target[3:])


def test_recorded_angular_velocity_matches_the_orientations(clean):
    # W is the arm's measurement (pybullet's link velocity), independent of the
    # recorded orientations; both agree up to the physics' half-step lag
    # (1/480 s) and the second-order differences on the ~8 ms grid of the
    # resampled path: measured 0.1-0.2 % of the peak angular speed, the
    # tolerance is 1 % (that of the linear velocities' test)
    for demo in clean.demos:
        finite_difference = angular_velocities(demo.quat, demo.dt)
        peak = np.linalg.norm(demo.angvel, axis=1).max()
        assert peak > 0.2  # rad/s: the orientation really turns
        error = np.linalg.norm(finite_difference - demo.angvel, axis=1)
        assert np.sqrt(np.mean(error**2)) < 0.01 * peak
        assert error.max() < 0.03 * peak
        linear = np.gradient(demo.pos, demo.t, axis=0)
        speed = np.linalg.norm(demo.vel, axis=1).max()
        assert np.sqrt(np.mean((linear - demo.vel) ** 2)) < 0.01 * speed


def test_the_orientation_turns_a_lot_and_ends_off_the_identity(clean):
    target = clean.attractor[3:]
    # the attractor is found by the package's attractor="auto": not the origin
    assert np.linalg.norm(clean.attractor[:3]) > 300.0
    for special in (_IDENTITY, _DOWN):
        assert np.degrees(geodesic_angle(target, special)) > 20.0
    for demo in clean.demos:
        turned = np.degrees(geodesic_angle(demo.quat[0], demo.quat[-1]))
        assert 60.0 < turned < 140.0, clean.name  # nominally 100 and 90 (+ yaw's tilt)
        assert np.linalg.norm(demo.pos[0] - demo.pos[-1]) > 250.0
    if clean.name == "pouring":
        # a tilt about the world x axis: the gripper's axis ends sideways
        assert np.degrees(geodesic_angle(target, _DOWN)) == pytest.approx(100.0)


def test_noise_levels(noisy):
    clean = make_pose_demos("regrasp", n_demos=1, noise=0.0, angle_noise=0.0,
                            random_state=1)
    # the noise is drawn after the recording: the same path underneath
    demo, reference = noisy.demos[0], clean.demos[0]
    assert np.std(demo.pos - reference.pos) == pytest.approx(0.5, rel=0.1)
    angle = np.degrees(geodesic_angle(demo.quat, reference.quat))
    # a rotation vector of 0.2 degrees per axis: RMS angle 0.2 sqrt(3)
    assert np.sqrt(np.mean(angle**2)) == pytest.approx(0.2 * np.sqrt(3), rel=0.1)
    assert np.degrees(np.std(demo.angvel - reference.angvel)) == pytest.approx(0.2,
                                                                                rel=0.1)


def test_reproducible_and_validated():
    a = make_pose_demos("pouring", n_demos=1, n_samples=50, random_state=3)
    b = make_pose_demos("pouring", n_demos=1, n_samples=50, random_state=3)
    assert_allclose(a.data, b.data) and assert_allclose(a.target, b.target)
    assert a.data.shape == (50, 7)
    with pytest.raises(ValueError, match="valid tasks are: pouring, regrasp"):
        make_pose_demos("juggling")
    with pytest.raises(ValueError, match="n_demos must be"):
        make_pose_demos("pouring", n_demos=0)
    with pytest.raises(ValueError, match="angle_spread must be a non-negative"):
        make_pose_demos("pouring", angle_spread=-1.0)
    with pytest.raises(ValueError, match="angle_noise must be a non-negative"):
        make_pose_demos("pouring", angle_noise=np.nan)
