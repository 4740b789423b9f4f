"""
The learned field, its streamlines and the Lyapunov level sets
==============================================================

A certified field and its Lyapunov function ``V`` side by side: the
streamlines of ``f`` cross every level set of ``V`` inwards, which is what
the certificate ``Vdot <= -eps |z|^2`` proves for the whole plane. The second
panel shows ``Vdot`` itself, negative everywhere but at the attractor. The
rollouts (red) from the demonstrations' starts run, at the demonstrations'
time step, for twice the longest demonstration's duration; all end at the
target.
"""

import matplotlib.pyplot as plt
import numpy as np

from plyds_sklearn import PolynomialDSRegressor
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.plotting import plot_field

motion = load_lasa("CShape")
model = PolynomialDSRegressor(alpha=3, beta=2).fit(motion.data, motion.target)
print(model.certificate_.message)

fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.5))
n_steps = int(np.ceil(2 * max(d.t[-1] for d in motion.demos) / motion.dt))
plot_field(model, [d.pos for d in motion.demos], ax=left, lyapunov_levels=10,
           dt=motion.dt, n_steps=n_steps,
           title="CShape: streamlines and level sets of V (beta=2)")

# %%
# ``Vdot`` on a grid twice the data's size, on a symmetric log scale.
low, high = motion.data.min(axis=0), motion.data.max(axis=0)
pad = 0.5 * (high - low)
g1, g2 = np.meshgrid(np.linspace(low[0] - pad[0], high[0] + pad[0], 120),
                     np.linspace(low[1] - pad[1], high[1] + pad[1], 120))
grid = np.column_stack([g1.ravel(), g2.ravel()])
vdot = model.lyapunov_derivative(grid).reshape(g1.shape)
print(f"largest Vdot on the grid: {vdot.max():.3g} (<= 0: the proof holds)")
image = right.pcolormesh(g1, g2, -np.log10(1e-12 - vdot), shading="auto", cmap="viridis")
fig.colorbar(image, ax=right, label="-log10(-Vdot)")
right.plot(*motion.data.T, ",", color="w")
right.set_aspect("equal")
right.set_title("decrease rate of V along the field")
fig.tight_layout()
plt.show()
