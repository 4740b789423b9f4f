"""
Trajectories from scattered starts: the search switches the priors off
======================================================================

The default priors of :class:`~plyds_sklearn.PolynomialDSRegressor` (the
tube of corrective samples and the lead-in behind each start) assume a
bundle of demonstrations along one route: they make the field contract onto
the demonstrations and carry a start from behind them into the motion.
Trajectories of a field recorded from starts spread over the region are
another kind of data: there the priors only bias the field.

:class:`~plyds_sklearn.PolynomialDSRegressorCV` tells the two apart. Its grid
has tube widths ``(0, 0.05)`` and lead-ins ``(0, "auto")``, and it compares
these prior settings by what they are for, the rollouts from the held-out
demonstrations' starts; the default priors stay unless another setting's
rollouts are more than 25% closer and better beyond the folds' noise.

Here four trajectories of a known globally stable field (a saturated
spiral, not polynomial) from starts on the border of a box train both
estimators; the field error is measured on the box.
"""

import matplotlib.pyplot as plt
import numpy as np
from scipy.integrate import solve_ivp

from plyds_sklearn import PolynomialDSRegressor, PolynomialDSRegressorCV

A = np.array([[-0.6, -1.5], [1.5, -1.2]])  # Hurwitz: a stable spiral


def field(X):
    """The known field, mm/s at X in mm: ``50 A tanh(2 X / 50) / 2``."""
    return 50.0 * np.tanh(2.0 * X / 50.0) @ A.T / 2.0


rng = np.random.default_rng(1)
starts = rng.uniform(-1.0, 1.0, size=(4, 2))
starts = 50.0 * starts / np.abs(starts).max(axis=1, keepdims=True)  # on the border
t = np.linspace(0.0, 12.0, 200)
paths = [solve_ivp(lambda _, x: field(x[None])[0], (0.0, 12.0), x0, t_eval=t,
                   rtol=1e-9, atol=1e-9).y.T for x0 in starts]
X = np.vstack(paths)
y = field(X)
groups = np.repeat(np.arange(len(paths)), len(t))

default = PolynomialDSRegressor(alpha=3, beta=1).fit(X, y, groups=groups)
search = PolynomialDSRegressorCV(alphas=[3], betas=[1], smoothings=[1e-5])
search.fit(X, y, groups=groups)
for row in search.prior_scores_:
    print(f"tube {row['tube_width']:.2f}, lead-in {row['lead_in']:.2f}: held-out rollout "
          f"relative DTW {row['rollout_error']:.4f}")
print(f"chosen: tube_width_={search.tube_width_}, lead_in_={search.lead_in_}; "
      f"certified {search.certificate_.verified}")

points = np.random.default_rng(0).uniform(X.min(axis=0), X.max(axis=0), size=(4000, 2))


def field_error(model):
    """Relative RMS error of the fitted field on the data's box."""
    error = model.predict(points) - field(points)
    return np.sqrt(np.mean(np.sum(error**2, axis=1)) / np.mean(np.sum(field(points)**2,
                                                                         axis=1)))


print(f"field error on the box: defaults {field_error(default):.3f}, "
      f"search {field_error(search):.3f}")

grid = np.linspace(-55.0, 55.0, 25)
G = np.stack(np.meshgrid(grid, grid), axis=-1).reshape(-1, 2)
fig, axes = plt.subplots(1, 3, figsize=(12, 4), sharex=True, sharey=True)
for ax, (title, velocity) in zip(axes, [
        ("known field", field(G)),
        (f"defaults (error {field_error(default):.2f})", default.predict(G)),
        (f"search: tube {search.tube_width_:g}, lead-in {search.lead_in_:g} "
         f"(error {field_error(search):.2f})", search.predict(G))]):
    V = velocity.reshape(len(grid), len(grid), 2)
    ax.streamplot(grid, grid, V[..., 0], V[..., 1], color="0.6", density=0.9)
    for path in paths:
        ax.plot(*path.T, color="C0", lw=1.5)
    ax.set_title(title, fontsize=10)
    ax.set_aspect("equal")
axes[0].set_ylabel("mm")
for ax in axes:
    ax.set_xlabel("mm")
fig.tight_layout()
plt.show()
