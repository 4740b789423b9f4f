"""
Stability against accuracy: unconstrained versus certified
==========================================================

Plain polynomial least squares (a scikit-learn pipeline) fits the
demonstrations a little better than the certified field, but nothing stops
its rollouts from running away or stalling at a spurious equilibrium. The
stability rate counts the random starts, in a box three times the data's
size, whose rollouts reach the target.
"""

import matplotlib.pyplot as plt
import numpy as np
from sklearn.linear_model import LinearRegression
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import MaxAbsScaler, PolynomialFeatures

from plyds_sklearn import PolynomialDSRegressor
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.metrics import paper_mse, stability_rate

motion = load_lasa("NShape")
X, y = motion.data, motion.target
certified = PolynomialDSRegressor(alpha=3).fit(X, y)
# scaled first: degree-6 monomials of raw mm would be numerically poor
free = make_pipeline(MaxAbsScaler(), PolynomialFeatures(6), LinearRegression()).fit(X, y)
print(f"training MSE: certified {paper_mse(y, certified.predict(X)):.1f}, "
      f"unconstrained {paper_mse(y, free.predict(X)):.1f} (mm/s)^2")
print(f"stability rate of the certified field: {stability_rate(certified, X, n_starts=100):.2f}")

# %%
# Rollouts of both fields from a ring of starts (explicit Euler for the
# unconstrained pipeline, with the same speed cap as the estimator's rollout).
angles = np.linspace(0, 2 * np.pi, 16, endpoint=False)
starts = 80 * np.column_stack([np.cos(angles), np.sin(angles)])
fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), sharex=True, sharey=True)
paths = certified.rollout(starts, dt=0.05, n_steps=1500)
cap = 2 * certified.max_demo_speed_
free_paths = [starts]
for _ in range(1500):
    v = free.predict(free_paths[-1])
    speed = np.linalg.norm(v, axis=1, keepdims=True)
    free_paths.append(free_paths[-1] + 0.05 * v * np.minimum(1, cap / np.maximum(speed, 1e-12)))
free_paths = np.stack(free_paths, axis=1)
for ax, rollouts, name in ((axes[0], paths, "certified PLYDS"),
                           (axes[1], free_paths, "unconstrained least squares")):
    for demo in motion.demos:
        ax.plot(*demo.pos.T, color="0.7")
    for path in rollouts:
        ax.plot(*np.clip(path, -150, 150).T, color="C0", lw=1)
    reached = np.mean(np.linalg.norm(rollouts[:, -1], axis=1) < 1.0)
    ax.plot(0, 0, "k*", ms=12)
    ax.set(title=f"{name}: {reached:.0%} of starts reach the target",
           xlim=(-150, 150), ylim=(-150, 150), aspect="equal")
fig.tight_layout()
plt.show()
