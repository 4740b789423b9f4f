"""
Demonstrations in any order, with their own target
==================================================

Recorded demonstrations arrive as rows of positions and velocities. Three
things a user should not have to think about:

- **the order of the rows** (``train_test_split`` shuffles them): the fit
  is the same for any order; ``groups`` (routed by scikit-learn's metadata
  routing in model selection) says which rows form a demonstration;
- **where the target is**: ``attractor="auto"`` is the mean of the
  demonstrations' final positions, not the origin of the coordinates;
- **a scaler in a pipeline**: ``StandardScaler`` scales each axis of ``X``
  but not ``y``, so the velocities no longer describe the motion; ``fit``
  says so.

Here LASA's Sine is moved to end at (36, -41) cm from the origin of its
coordinates, as a recording would, and its rows are shuffled.
"""

import warnings

import matplotlib.pyplot as plt
import numpy as np
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from plyds_sklearn import PolynomialDSRegressor
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.metrics import paper_mse

motion = load_lasa("Sine")
target = np.array([360.0, -410.0])  # mm: where the recordings end
every = np.arange(len(motion.data)) % 4 == 3  # every 4th sample, each demo's end kept
X, y, groups = motion.data[every] + target, motion.target[every], motion.groups[every]
train = groups < 5

# the training rows shuffled, as train_test_split or ShuffleSplit hand them over
rows = np.random.default_rng(0).permutation(np.flatnonzero(train))
ordered = PolynomialDSRegressor(alpha=3, beta=1).fit(X[train], y[train])
shuffled = PolynomialDSRegressor(alpha=3, beta=1).fit(X[rows], y[rows], groups=groups[rows])
gap = np.abs(shuffled.predict(X) - ordered.predict(X)).max() / np.abs(ordered.predict(X)).max()
print(f"attractor_ {ordered.attractor_} (the demonstrations' end), certified "
      f"{ordered.certificate_.verified}; shuffled rows change the predictions by {gap:.1e}")
print(f"held-out MSE: ordered {paper_mse(y[~train], ordered.predict(X[~train])):.2f}, "
      f"shuffled {paper_mse(y[~train], shuffled.predict(X[~train])):.2f} (mm/s)^2")

# a per-axis scaler in front: the fit warns
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    make_pipeline(StandardScaler(), PolynomialDSRegressor(alpha=3, beta=1)).fit(
        X[train], y[train])
print("StandardScaler in front:", [str(w.message)[:60] + "..." for w in caught])

starts = [X[groups == k][0] for k in range(7)]
paths = ordered.rollout(starts, dt=0.01, n_steps=1500)
fig, ax = plt.subplots(figsize=(6, 4))
ax.plot(*X[train].T, ".", color="0.7", ms=2, label="training demonstrations")
ax.plot(*X[~train].T, ".", color="C1", ms=2, label="held out")
for path in paths:
    ax.plot(*path.T, color="C0", lw=1)
ax.plot(*ordered.attractor_, "k*", ms=12, label="attractor_ (auto)")
ax.set(xlabel="x (mm)", ylabel="y (mm)", aspect="equal",
       title="a target taken from the demonstrations")
ax.legend(loc="lower left", fontsize=8)
plt.show()
