"""
Learning from a single demonstration
====================================

One demonstration leaves most of the plane without data. The certificate
still guarantees convergence from everywhere, but how the field behaves away
from the curve depends on regularisation: with ``lambda2 = 0`` a degree-6
field is free to do anything off the data (while still converging), and a
small ridge weight keeps it tame.
"""

import matplotlib.pyplot as plt

from plyds_sklearn import PolynomialDSRegressor
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.metrics import paper_mse
from plyds_sklearn.plotting import plot_field

motion = load_lasa("Sine")
one = motion.groups == 0
fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
for ax, lambda2 in zip(axes, [0.0, 1e-3]):
    model = PolynomialDSRegressor(alpha=3, lambda2=lambda2)
    model.fit(motion.data[one], motion.target[one])
    mse = paper_mse(motion.target[~one], model.predict(motion.data[~one]))
    print(f"lambda2 = {lambda2:g}: MSE on the 6 other demonstrations {mse:.1f} (mm/s)^2, "
          f"certified {model.certificate_.verified}")
    plot_field(model, [d.pos for d in motion.demos], ax=ax, grid_size=50,
               title=f"one demonstration, lambda2 = {lambda2:g} (MSE {mse:.0f})")
fig.tight_layout()
plt.show()
