"""
PLYDS, SEDS, LPV-DS and behavioural cloning on one motion
=========================================================

The four estimators share one API, so they are compared in a loop: held-out
velocity error, fit time, and what each promises about stability. BC is
usually the most accurate near the data and has no guarantee; the other
three carry a certificate that every start converges.
"""

from time import perf_counter

import matplotlib.pyplot as plt

from plyds_sklearn import BCRegressor, LPVDSRegressor, PolynomialDSRegressor, SEDSRegressor
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.metrics import paper_mse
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
fig, axes = plt.subplots(1, 4, figsize=(18, 4.5))
for ax, (name, model) in zip(axes, models.items()):
    start = perf_counter()
    model.fit(X, y)
    seconds = perf_counter() - start
    mse = paper_mse(motion.target[~train], model.predict(motion.data[~train]))
    certificate = getattr(model, "certificate_", None)
    promise = "certified" if certificate is not None and certificate.verified else "no guarantee"
    print(f"{name:7s} fit {seconds:6.2f} s   held-out MSE {mse:7.1f} (mm/s)^2   {promise}")
    plot_field(model, [d.pos for d in motion.demos], ax=ax, grid_size=40,
               title=f"{name}: MSE {mse:.0f}, {promise}")
fig.tight_layout()
plt.show()
