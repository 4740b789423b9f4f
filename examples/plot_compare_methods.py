"""
PLYDS, SEDS, LPV-DS and behavioural cloning on one motion
=========================================================

The four estimators share one API, so they are compared in a loop: held-out
velocity error, fit time, and what each promises about stability. BC is
usually the most accurate near the data and has no guarantee; the other
three carry a certificate that every start converges.

Each panel draws the rollouts from the seven demonstrations' starts for
twice the longest demonstration's duration (13.5 s). The three certified
fields bring every one of them to the target (within 1% of the motion's
extent). BC's do not arrive: the network is not zero at the target (it
predicts about 12 mm/s there), so its rollouts run on past it and all seven
come to rest at a spurious equilibrium about 13% of the extent away; nothing
in its fit rules that out. The panel titles count the rollouts that arrive.
"""

from time import perf_counter

import matplotlib.pyplot as plt
import numpy as np

from plyds_sklearn import BCRegressor, LPVDSRegressor, PolynomialDSRegressor, SEDSRegressor
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.metrics import final_point_error, paper_mse
from plyds_sklearn.plotting import plot_field

motion = load_lasa("GShape")
train = motion.groups < 4
# every 4th sample: the demonstrations are densely sampled, and the mixtures
# and the network train 4 times faster on 1000 samples than on 4000
X, y = motion.data[train][::4], motion.target[train][::4]
models = {
    "PLYDS": PolynomialDSRegressor(),
    "SEDS": SEDSRegressor(n_components=4, max_iter=150, random_state=0),
    "LPV-DS": LPVDSRegressor(n_components=4, random_state=0),
    "BC": BCRegressor(hidden_layer_sizes=(64, 64), max_iter=150, random_state=0),
}
# rollouts at the demonstrations' time step for twice the longest one's duration
n_steps = int(np.ceil(2 * max(demo.t[-1] for demo in motion.demos) / motion.dt))
starts = np.array([demo.pos[0] for demo in motion.demos])
extent = np.ptp(motion.data, axis=0).max()
fig, axes = plt.subplots(1, 4, figsize=(18, 4.5))
for ax, (name, model) in zip(axes, models.items()):
    start = perf_counter()
    model.fit(X, y)
    seconds = perf_counter() - start
    mse = paper_mse(motion.target[~train], model.predict(motion.data[~train]))
    certificate = getattr(model, "certificate_", None)
    promise = "certified" if certificate is not None and certificate.verified else "no guarantee"
    # the rollouts plot_field draws: how far from the target each one ends
    paths = model.rollout(starts, dt=motion.dt, n_steps=n_steps)
    final = final_point_error(paths, model.attractor_) / extent
    arrived = int(np.sum(final < 0.01))
    print(f"{name:7s} fit {seconds:6.2f} s   held-out MSE {mse:7.1f} (mm/s)^2   "
          f"{promise:12s}   {arrived}/{len(starts)} rollouts reach the target, "
          f"farthest end {final.max():.1%} of the extent away; speed at the target "
          f"{np.linalg.norm(model.predict(model.attractor_[None])):.1f} mm/s")
    plot_field(model, [d.pos for d in motion.demos], ax=ax, grid_size=40,
               dt=motion.dt, n_steps=n_steps,
               title=f"{name}: MSE {mse:.0f}, {promise}\n"
                     f"{arrived} of {len(starts)} rollouts reach the target")
fig.tight_layout()
plt.show()
