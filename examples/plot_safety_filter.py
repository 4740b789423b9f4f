"""
Avoiding an obstacle: a control-barrier safety filter
=====================================================

A disc is placed on the demonstrations of "CShape", in the way of every
demonstrated motion. :class:`plyds_sklearn.safety.SafetyFilter` wraps the
fitted PLYDS policy and, at each position, returns the velocity closest to
the policy's that keeps ``grad h . u >= -gamma h`` (``h`` the disc's
barrier: the distance to its surface). Far from the disc the filter returns
the policy's own velocity; near it the motion slides around the disc and
then rejoins the certified field, which brings it to the target. Left: the
policy alone, whose rollouts cross the disc. Right: the filtered field.
"""

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle

from plyds_sklearn import PolynomialDSRegressor
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.safety import SafetyFilter, Sphere

motion = load_lasa("CShape")
policy = PolynomialDSRegressor().fit(motion.data, motion.target)
extent = np.ptp(motion.data, axis=0).max()
mean_path = np.mean([demo.pos for demo in motion.demos], axis=0)
disc = Sphere(mean_path[400], 0.08 * extent)
safe = SafetyFilter(policy, [disc])

rng = np.random.default_rng(0)
starts = np.array([motion.demos[rng.integers(7)].pos[0] for _ in range(12)])
starts += rng.normal(scale=0.05 * extent, size=starts.shape)
n_steps = 3 * len(motion.demos[0].pos)
paths = {"policy alone": policy.rollout(starts, dt=motion.dt, n_steps=n_steps),
         "behind the safety filter": safe.rollout(starts, dt=motion.dt, n_steps=n_steps)}

low, high = motion.data.min(axis=0) - 8, motion.data.max(axis=0) + 8
grid = np.stack(np.meshgrid(np.linspace(low[0], high[0], 60),
                            np.linspace(low[1], high[1], 60)), axis=-1).reshape(-1, 2)
fig, axes = plt.subplots(1, 2, figsize=(12, 5), sharex=True, sharey=True)
for ax, (name, rollouts), model in zip(axes, paths.items(), (policy, safe)):
    U = model.predict(grid).reshape(60, 60, 2)
    ax.streamplot(grid[:60, 0], grid[::60, 1], U[..., 0], U[..., 1], color="0.8",
                  density=1.2, linewidth=0.6)
    for demo in motion.demos:
        ax.plot(*demo.pos.T, color="tab:blue", lw=1, alpha=0.5)
    h = disc.barrier(rollouts.reshape(-1, 2)).reshape(rollouts.shape[:2])
    for path, clearance in zip(rollouts, h.min(axis=1)):
        ax.plot(*path.T, color="tab:red" if clearance < 0 else "tab:green", lw=1.5)
    ax.plot(*starts.T, "ko", ms=3)
    ax.add_patch(Circle(disc.center, disc.radius, color="0.3", alpha=0.6))
    ax.plot(0, 0, "k*", ms=10)
    reached = np.mean(np.linalg.norm(rollouts[:, -1], axis=1) < 0.01 * extent)
    unsafe = np.mean(h.min(axis=1) < 0)
    ax.set(title=f"{name}\n{unsafe:.0%} of rollouts enter the disc, {reached:.0%} reach "
                 "the target", xlabel="x (mm)", aspect="equal",
           xlim=(low[0], high[0]), ylim=(low[1], high[1]))
    print(f"{name:26s} enter the disc: {unsafe:.0%}   reach the target: {reached:.0%}   "
          f"closest approach to the surface: {h.min():.2f} mm")
axes[0].set_ylabel("y (mm)")
fig.tight_layout()
plt.show()
