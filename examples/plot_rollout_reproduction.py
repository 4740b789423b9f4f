"""
What the robot executes: rollouts from held-out starts
======================================================

A robot does not replay the demonstrated velocities: it starts somewhere and
follows the field. The rollout from a new start is what must look like the
demonstrations. Here PLYDS and LPV-DS learn "NShape" from four
demonstrations, and each is rolled out from the starts of the three it never
saw, for twice their duration. The errors are the relative DTW (mean
matched distance as a fraction of the motion's length) and the paper's
rollout MSE (rollout and demonstration compared point by point in time),
both from one set of rollouts (:func:`plyds_sklearn.metrics.reproduction_errors`).
"""

import matplotlib.pyplot as plt
import numpy as np

from plyds_sklearn import LPVDSRegressor, PolynomialDSRegressor
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.metrics import reproduction_errors

motion = load_lasa("NShape")
train = motion.groups < 4
held_out = [demo.pos for demo in motion.demos[4:]]
held_out_dt = [demo.dt for demo in motion.demos[4:]]  # each its own time step
models = {
    "PLYDS (defaults)": PolynomialDSRegressor(),
    "PLYDS, no tube prior": PolynomialDSRegressor(tube_width=0.0),
    "LPV-DS": LPVDSRegressor(random_state=0),
}
fig, axes = plt.subplots(1, len(models), figsize=(15, 4.5), sharex=True, sharey=True)
for ax, (name, model) in zip(axes, models.items()):
    model.fit(motion.data[train][::2], motion.target[train][::2])
    errors = reproduction_errors(model, held_out, dt=held_out_dt)
    print(f"{name:22s} relative DTW {np.mean(errors['relative_dtw']):.4f}   rollout MSE "
          f"{np.mean(errors['mse']):8.1f} mm^2   final distance "
          f"{np.max(errors['final_error']):.2f} mm")
    for demo in motion.demos[:4]:
        ax.plot(*demo.pos.T, color="0.75", lw=1)
    for demo, path in zip(held_out, errors["paths"]):
        ax.plot(*demo.T, color="tab:blue", lw=2)
        ax.plot(*path.T, color="tab:red", lw=1.5, ls="--")
        ax.plot(*demo[0], "ko", ms=4)
    ax.plot(0, 0, "k*", ms=10)
    ax.set(title=f"{name}\nrelative DTW {np.mean(errors['relative_dtw']):.3f}",
           xlabel="x (mm)", aspect="equal")
axes[0].set_ylabel("y (mm)")
axes[0].plot([], [], color="0.75", label="training demonstrations")
axes[0].plot([], [], color="tab:blue", label="held-out demonstrations")
axes[0].plot([], [], color="tab:red", ls="--", label="rollouts from their starts")
axes[0].legend(fontsize="small", loc="lower left")
fig.tight_layout()
plt.show()
