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

The rollouts from the seven demonstrations' starts run for twice the longest
demonstration's duration (12 s). With the defaults all seven reach the
target. Without a prior, the rollout from the start of the one
demonstration fitted stalls a millimetre from it, where the free field is
almost zero (0.2 mm/s, against 16 mm/s on average along the demonstration):
it creeps on and reaches the target only after about 22 s, four times the
demonstration's duration. The field is certified, so it does arrive, but a
robot would wait. The panel titles count the rollouts that reach the target
(within 1% of the motion's extent) in the time drawn.
"""

import matplotlib.pyplot as plt
import numpy as np

from plyds_sklearn import PolynomialDSRegressor
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.metrics import final_point_error, paper_mse
from plyds_sklearn.plotting import plot_field

motion = load_lasa("Sine")
one = motion.groups == 0
X, y = motion.data[one][::2], motion.target[one][::2]  # every 2nd sample suffices
fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
settings = {"no prior": {"smoothing": 0.0, "tube_width": 0.0}, "defaults": {}}
# rollouts at the demonstrations' time step for twice the longest one's duration
n_steps = int(np.ceil(2 * max(demo.t[-1] for demo in motion.demos) / motion.dt))
starts = np.array([demo.pos[0] for demo in motion.demos])
extent = np.ptp(motion.data, axis=0).max()
for ax, (name, params) in zip(axes, settings.items()):
    model = PolynomialDSRegressor(beta=1, **params).fit(X, y)
    mse = paper_mse(motion.target[~one], model.predict(motion.data[~one]))
    # the rollouts plot_field draws: how far from the target each one ends
    paths = model.rollout(starts, dt=motion.dt, n_steps=n_steps)
    final = final_point_error(paths, model.attractor_) / extent
    arrived = int(np.sum(final < 0.01))
    print(f"{name:9s}: MSE on the 6 other demonstrations {mse:9.1f} (mm/s)^2, "
          f"smoothing {model.smoothing_:.2g}, certified {model.certificate_.verified}, "
          f"{arrived}/{len(starts)} rollouts reach the target, farthest end "
          f"{final.max():.0%} of the extent away")
    plot_field(model, [d.pos for d in motion.demos], ax=ax, grid_size=50,
               dt=motion.dt, n_steps=n_steps,
               title=f"one demonstration, {name} (MSE {mse:.0f})\n"
                     f"{arrived} of {len(starts)} rollouts reach the target in "
                     f"{n_steps * motion.dt:.0f} s")
fig.tight_layout()
plt.show()
