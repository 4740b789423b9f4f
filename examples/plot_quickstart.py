"""
Quickstart: a certified policy for one LASA motion
==================================================

Fit :class:`~plyds_sklearn.PolynomialDSRegressor` to four demonstrations of
the LASA "Sine" motion, check its stability certificate, measure the velocity
error on the three held-out demonstrations, and plot the learned field with
rollouts from every demonstration's start and level sets of the learned
Lyapunov function.
"""

import matplotlib.pyplot as plt
import numpy as np

from plyds_sklearn import PolynomialDSRegressor
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.metrics import paper_mse
from plyds_sklearn.plotting import plot_field

motion = load_lasa("Sine")
train = motion.groups < 4

model = PolynomialDSRegressor()  # alpha=5, beta=2 in 2-D; curvature and tube priors
model.fit(motion.data[train], motion.target[train])
print(model.certificate_.message)

test_mse = paper_mse(motion.target[~train], model.predict(motion.data[~train]))
print(f"held-out velocity MSE: {test_mse:.2f} (mm/s)^2")

# %%
# The learned field, its rollouts and the Lyapunov level sets. The rollouts
# take the demonstrations' time step for twice the longest demonstration's
# duration, and cap the speed at twice the fastest demonstration, which only
# rescales time; every one ends at the target.
n_steps = int(np.ceil(2 * max(demo.t[-1] for demo in motion.demos) / motion.dt))
ax = plot_field(model, [demo.pos for demo in motion.demos],
                dt=motion.dt, n_steps=n_steps,
                title=f"Sine: certified polynomial field (degree {2 * model.alpha_})")
plt.show()

# %%
# The field and the Lyapunov function as formulas in normalised coordinates.
print(model.equations(precision=3))
