"""
A target that moves during the motion, followed on the simulated arm
====================================================================

A fitted field converges to its ``attractor_``. Every estimator of the package
holds that field in coordinates relative to the target, so
:meth:`~plyds_sklearn.PolynomialDSRegressor.with_attractor` translates it to
another target with the same coefficients, the same Lyapunov function and the
same proof (``verify_certificate`` proves the moved model exactly), and
``velocity_function(target=...)`` does the same at every control step for a
target that moves at run time: it asks ``target()`` for the current target and
returns the translated field's velocity there. :func:`~plyds_sklearn.sim.run_policy`
takes such a target as ``target(t)``, a function of time.

Here a pick-and-place policy recorded on the simulated Panda drives the arm
while its place target slides 12 cm sideways during the first 2.5 s (say, a
conveyor); the arm follows and settles on the target's final position. Each
translated field is certified; the proof covers convergence once the target
stops, not the tracking while it moves. Without pybullet the example says so
and stops.
"""

import matplotlib.pyplot as plt
import numpy as np

from plyds_sklearn import PolynomialDSRegressor, verify_certificate
from plyds_sklearn.datasets import make_manipulation_demos

try:
    from plyds_sklearn.sim import PandaArm, run_policy

    data = make_manipulation_demos("pick_and_place", n_demos=8, n_samples=300,
                                   random_state=0)
except ImportError as exc:  # pybullet missing: no arm to run on
    print(exc)
    data = None

if data is not None:
    policy = PolynomialDSRegressor().fit(data.data, data.target)  # mm, mm/s
    world = data.workspace_map  # policy mm -> arm metres, target at its origin
    slide = np.array([0.0, 120.0, 0.0])  # mm, along the world's y axis
    moved = policy.with_attractor(policy.attractor_ + slide)
    print(f"certified: {policy.certificate_.verified}; the moved model proved "
          f"{verify_certificate(moved).proof}: {verify_certificate(moved).verified}")

    def target(t):
        """The place target at time t (policy mm): slides for 2.5 s, then stays."""
        return policy.attractor_ + min(t / 2.5, 1.0) * slide

    # run_policy translates the field to target(t) at every control step
    # (policy.velocity_function(target=...) in a loop of your own does the same)
    with PandaArm() as arm:
        result = run_policy(policy, data.demos[0].pos[0], arm=arm, task_map=world,
                            n_steps=round(8.0 / arm.dt), target=target)
    path = result.policy_position
    goal = world.to_policy(result.target_path)
    print(f"final distance to the moved target: {1000 * result.final_error:.2f} mm "
          f"(the target moved {np.linalg.norm(slide):.0f} mm); settled within "
          f"{1000 * result.target_radius:.0f} mm after {result.reach_time:.1f} s")

    fig, (top, side) = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, (i, j), title in [(top, (0, 1), "from above (x, y)"),
                              (side, (1, 2), "from the side (y, z)")]:
        for demo in data.demos:
            ax.plot(demo.pos[:, i], demo.pos[:, j], color="0.8", lw=1)
        ax.plot(path[:, i], path[:, j], color="C0", lw=2, label="arm")
        ax.plot(goal[:, i], goal[:, j], color="C3", lw=3, label="target")
        ax.plot(*goal[-1, [i, j]], "C3*", ms=14)
        ax.set(xlabel="xyz"[i] + " (mm)", ylabel="xyz"[j] + " (mm)", title=title)
        ax.set_aspect("equal")
    top.legend()
    fig.suptitle("pick and place, the target sliding 12 cm during the motion")
    fig.tight_layout()
    plt.show()
