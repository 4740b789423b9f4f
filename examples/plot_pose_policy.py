"""
A full-pose policy: pouring with a wrist rotation, certified and run on the arm
===============================================================================

A pouring motion is a pose: the cup is carried sideways and tilted by about
100 degrees on arrival. :class:`~plyds_sklearn.orientation.PoseDSRegressor`
learns it from demonstrations of positions ``p`` (mm), unit quaternions ``q``
(``x, y, z, w``), linear velocities ``v`` and world-frame angular velocities
``W`` (rad/s). The position is a :class:`~plyds_sklearn.PolynomialDSRegressor`;
the orientation a :class:`~plyds_sklearn.orientation.QuaternionDSRegressor`,
the same certified polynomial fitted in a chart around the target orientation
(the Cayley chart, ``2 tan(angle / 2)`` along the rotation axis, which maps
every orientation less than 180 degrees from the target onto all of R^3: the
certificate then proves that every such orientation converges).

No continuous field on the rotations can bring *every* orientation home (the
rotations by exactly 180 degrees cannot all be), so that is what is proved,
and what 200 random orientations test below. The demonstrations are recorded
on the simulated Panda (pybullet); without it the example says so and stops.
"""

import matplotlib.pyplot as plt
import numpy as np
from scipy.spatial.transform import Rotation

from plyds_sklearn.orientation import PoseDSRegressor, geodesic_angle
from plyds_sklearn.plotting import plot_orientation_paths

try:
    from plyds_sklearn.datasets import make_pose_demos
    from plyds_sklearn.sim import PandaArm, run_policy

    data = make_pose_demos("pouring", n_demos=6, n_samples=300, random_state=0)
except ImportError as exc:  # pybullet missing: no arm to record on
    print(exc)
    data = None

if data is not None:
    train, test = data.demos[0::2], data.demos[1::2]

    def poses(demos):
        X = np.vstack([np.hstack([d.pos, d.quat]) for d in demos])
        Y = np.vstack([np.hstack([d.vel, d.angvel]) for d in demos])
        groups = np.concatenate([np.full(len(d.pos), i) for i, d in enumerate(demos)])
        return X, Y, groups

    X, Y, groups = poses(train)
    policy = PoseDSRegressor().fit(X, Y, groups=groups)
    print("position certified:", policy.position_certificate_.verified,
          "| orientation certified:", policy.orientation_certificate_.verified,
          f"(proved for every start less than "
          f"{np.degrees(policy.orientation_estimator_.convergence_angle_):.0f} degrees away)")
    print("target found in the data:", policy.attractor_[:3].round(1), "mm,",
          policy.attractor_[3:].round(3))

    # %%
    # Held-out starts, integrated on the unit quaternions for twice the
    # demonstration's duration, then 200 uniformly random orientations.
    dt = test[0].t[1] - test[0].t[0]
    starts = np.array([np.hstack([d.pos[0], d.quat[0]]) for d in test])
    paths = policy.rollout(starts, dt=dt, n_steps=2 * (len(test[0].t) - 1))
    for d, path in zip(test, paths):
        print(f"held out: ends {np.linalg.norm(path[-1, :3] - policy.attractor_[:3]):.2f} "
              f"mm and {np.degrees(geodesic_angle(path[-1, 3:], policy.attractor_[3:])):.2f}"
              " degrees from the target")
    random_starts = Rotation.random(200, random_state=0).as_quat()
    far = policy.orientation_estimator_.rollout(random_starts, dt=0.1, n_steps=600)
    final = np.degrees(geodesic_angle(far[:, -1], policy.attractor_[3:]))
    print(f"random orientations within 1 degree after 60 s: {np.sum(final < 1.0)} of 200")

    # %%
    # The same policy drives the arm, closed loop on position and orientation.
    with PandaArm() as arm:
        result = run_policy(policy, starts[0], arm=arm, task_map=data.workspace_map,
                            n_steps=int(2 * test[0].t[-1] / arm.dt))
    print(f"on the arm: {1e3 * result.final_error:.1f} mm and "
          f"{result.final_angle_error:.2f} degrees from the target")

    fig = plt.figure(figsize=(11, 4.5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    for d in train:
        ax.plot(*d.pos.T, color="0.6", lw=1)
    for path in paths:
        ax.plot(*path[:, :3].T, color="C0", lw=1.5)
    ax.plot(*result.policy_position.T, color="C1", lw=1.5, label="arm")
    ax.set_title("positions (mm): demonstrations, rollouts, arm")
    ax.legend(fontsize=8)
    ax = fig.add_subplot(1, 2, 2, projection="3d")
    plot_orientation_paths(list(paths[:, :, 3:]) + [result.orientation],
                           [d.quat for d in train], target=policy.attractor_[3:], ax=ax,
                           title="orientations: rotation from the target")
    plt.tight_layout()
    plt.show()
