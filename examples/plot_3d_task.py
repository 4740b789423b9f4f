"""
A 3-D manipulation task
=======================

The estimators work in any dimension. Here the demonstrations of the
pick-and-place task are positions of a simulated robot's gripper (lift,
carry along an arc, lower), recorded by
:func:`~plyds_sklearn.datasets.make_manipulation_demos`. It needs pybullet
(the ``sim`` extra); without it, the example says so and stops.
"""

import matplotlib.pyplot as plt

from plyds_sklearn import PolynomialDSRegressor
from plyds_sklearn.datasets import make_manipulation_demos
from plyds_sklearn.metrics import paper_mse

try:
    data = make_manipulation_demos("pick_and_place", n_demos=8, n_samples=300,
                                   random_state=0)
except ImportError as exc:  # pybullet missing: nothing to record the demos on
    print(exc)
    data = None

if data is not None:
    train = data.groups < 6
    # in 3-D the defaults are alpha=4, beta=1; the priors tame the thin tube
    model = PolynomialDSRegressor()
    model.fit(data.data[train], data.target[train])
    mse = paper_mse(data.target[~train], model.predict(data.data[~train]))
    print(f"certified: {model.certificate_.verified}; held-out MSE {mse:.0f} (mm/s)^2")

    starts = [demo.pos[0] for demo in data.demos]
    paths = model.rollout(starts, dt=0.02, n_steps=1500)
    ax = plt.figure(figsize=(6, 5)).add_subplot(projection="3d")
    for demo in data.demos:
        ax.plot(*demo.pos.T, color="0.6")
    for path in paths:
        ax.plot(*path.T, color="C0")
    ax.plot([0], [0], [0], "k*", ms=12)
    ax.set(xlabel="x (mm)", ylabel="y (mm)", zlabel="z (mm)",
           title="pick and place: demonstrations (grey), rollouts (blue)")
    plt.show()
