"""
Learning from a single demonstration
====================================

One demonstration leaves most of the plane without data. The certificate
still guarantees convergence from everywhere, but how the field behaves away
from the curve depends on the prior: without one, a degree-8 field is free
to do anything off the data (while still converging); the curvature prior
(``smoothing``, on by default) keeps it close to the simplest field that
explains the demonstration, and the tube prior (``tube_width``) makes it
lead back to the curve from either side.
"""

import matplotlib.pyplot as plt

from plyds_sklearn import PolynomialDSRegressor
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.metrics import paper_mse
from plyds_sklearn.plotting import plot_field

motion = load_lasa("Sine")
one = motion.groups == 0
X, y = motion.data[one][::2], motion.target[one][::2]  # every 2nd sample suffices
fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
settings = {"no prior": {"smoothing": 0.0, "tube_width": 0.0}, "defaults": {}}
for ax, (name, params) in zip(axes, settings.items()):
    model = PolynomialDSRegressor(beta=1, **params).fit(X, y)
    mse = paper_mse(motion.target[~one], model.predict(motion.data[~one]))
    print(f"{name:9s}: MSE on the 6 other demonstrations {mse:9.1f} (mm/s)^2, "
          f"smoothing {model.smoothing_:.2g}, certified {model.certificate_.verified}")
    plot_field(model, [d.pos for d in motion.demos], ax=ax, grid_size=50,
               title=f"one demonstration, {name} (MSE {mse:.0f})")
fig.tight_layout()
plt.show()
