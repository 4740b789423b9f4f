"""
Trajectories from scattered starts: the defaults read them as a flow
====================================================================

The tube of corrective samples and the lead-in behind each start, two of
the default priors of :class:`~plyds_sklearn.PolynomialDSRegressor`, are
made for *recordings*: demonstrations of a skill that start from rest and
follow a route. They make the field contract onto the demonstrations and
carry a start from behind them into the motion. Trajectories of a running
system, sampled from starts spread over the region while already in motion
(simulated or logged data, a field to identify), are another kind of data:
there the data themselves say what the field does between and behind them,
and those priors would only bend it.

``fit`` tells the two apart from the data: when at least two trajectories
are given, most of them start in motion (their first speed at least half
their peak) and their starts are scattered (the median distance between two
starts at least half the median distance to the target), it reads them as a
flow, fits them without the tube and the lead-in, and says so in
``flow_data_`` (``data_kind`` overrides it). Here four trajectories of a known
globally stable field (a saturated spiral, not polynomial) from starts on
the border of a box train the estimator, and the field error is measured on
the box. On the scattered-starts tuning set (five known 2-D and 3-D systems,
``python -m benchmarks.tune_defaults --set scattered --configs in_motion``)
reading such data as a flow took the field's error on the box from 0.322
to 0.049 (geometric mean) and the held-out velocity MSE from 75 to 9.9
times LPV-DS's.
"""

import matplotlib.pyplot as plt
import numpy as np
from scipy.integrate import solve_ivp

from plyds_sklearn import PolynomialDSRegressor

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
print(f"read as a flow: flow_data_={default.flow_data_}; "
      f"certified {default.certificate_.verified}")

points = np.random.default_rng(0).uniform(X.min(axis=0), X.max(axis=0), size=(4000, 2))


def field_error(model):
    """Relative RMS error of the fitted field on the data's box."""
    error = model.predict(points) - field(points)
    return np.sqrt(np.mean(np.sum(error**2, axis=1)) / np.mean(np.sum(field(points)**2,
                                                                         axis=1)))


print(f"field error on the box: {field_error(default):.3f}")

grid = np.linspace(-55.0, 55.0, 25)
G = np.stack(np.meshgrid(grid, grid), axis=-1).reshape(-1, 2)
fig, axes = plt.subplots(1, 2, figsize=(8.5, 4), sharex=True, sharey=True)
for ax, (title, velocity) in zip(axes, [
        ("known field", field(G)),
        (f"fitted, read as a flow (error {field_error(default):.2f})",
         default.predict(G))]):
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
