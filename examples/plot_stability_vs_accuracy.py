"""
Stability against accuracy: unconstrained versus certified
==========================================================

:class:`~plyds_sklearn.PolynomialLSRegressor` fits the same monomials as
:class:`~plyds_sklearn.PolynomialDSRegressor` by plain least squares. It fits
the demonstrations a little better, but nothing stops its rollouts from
running away or stalling at a spurious equilibrium. The stability rate counts
the random starts, in a box three times the data's size, whose rollouts reach
the target.
"""

import matplotlib.pyplot as plt
import numpy as np

from plyds_sklearn import PolynomialDSRegressor, PolynomialLSRegressor
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.metrics import paper_mse, stability_rate

motion = load_lasa("NShape")
X, y = motion.data, motion.target
models = {"certified PLYDS": PolynomialDSRegressor(alpha=3).fit(X, y),
          "unconstrained least squares": PolynomialLSRegressor(alpha=3).fit(X, y)}
for name, model in models.items():
    print(f"{name:28s} training MSE {paper_mse(y, model.predict(X)):6.1f} (mm/s)^2, "
          f"stability rate {stability_rate(model, X, n_starts=100):.2f}")

# %%
# Rollouts of both fields from a ring of starts around the data, for 75 s
# (14 times the longest demonstration's duration). Every rollout of the
# certified field reaches the target; 7 of the 16 least-squares rollouts run
# away instead (drawn up to the plot's edge; they end thousands of mm out),
# and the other 9 arrive.
angles = np.linspace(0, 2 * np.pi, 16, endpoint=False)
starts = 80 * np.column_stack([np.cos(angles), np.sin(angles)])
fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), sharex=True, sharey=True)
for ax, (name, model) in zip(axes, models.items()):
    paths = model.rollout(starts, dt=0.05, n_steps=1500)
    for demo in motion.demos:
        ax.plot(*demo.pos.T, color="0.7")
    for path in paths:
        ax.plot(*np.clip(path, -150, 150).T, color="C0", lw=1)
    reached = np.mean(np.linalg.norm(paths[:, -1], axis=1) < 1.0)
    ax.plot(0, 0, "k*", ms=12)
    ax.set(title=f"{name}: {reached:.0%} of the ring reaches the target",
           xlim=(-150, 150), ylim=(-150, 150), aspect="equal")
fig.tight_layout()
plt.show()
