"""
An exact proof, and a certified time to the target
==================================================

``fit`` proves the stability of the field it returns in exact rational
arithmetic: the stored floats are read as the rationals they are, the
identity ``-grad V . f = w^T G w`` is rebuilt coefficient by coefficient with
no rounding, and ``Q`` and ``G`` are shown positive definite exactly. The
proof holds for the very coefficients that ``predict`` evaluates, from every
start. It survives an export: the JSON file carries every float bit for bit,
and ``python -m plyds_sklearn.verify`` proves it again with no solver.

Stability bounds no time. ``decay_rate`` asks the fit to prove
``dV/dt <= -gamma V`` as well, which bounds the time for any start in the
data's box to reach the target (``time_to_target``). Here the left panel
shows ``V`` along rollouts from the box's corners with the proved envelope
``V(0) exp(-gamma t)``, for the default fit and for ``decay_rate=1.0``.
"""

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from plyds_sklearn import PolynomialDSRegressor, verify_certificate
from plyds_sklearn.datasets import load_lasa

sine = load_lasa("Sine")
train = np.isin(sine.groups, [0, 2, 4, 6])
X, y, groups = sine.data[train], sine.target[train], sine.groups[train]
duration = np.median([d.dt * (len(d.pos) - 1) for d in sine.demos])

models = {
    "default (decay_rate=0)": PolynomialDSRegressor().fit(X, y, groups=groups),
    "decay_rate=0.5 per s": PolynomialDSRegressor(decay_rate=0.5).fit(X, y, groups=groups),
}
for name, model in models.items():
    cert = model.certificate_
    held_out = np.mean(np.sum((model.predict(sine.data[~train]) - sine.target[~train]) ** 2, 1))
    print(f"{name}: proof {cert.proof}, proved decay {cert.decay_rate:.3g} per s, every start "
          f"of the data's box within 1% after {model.time_to_target(0.01):.1f} s "
          f"(demonstrations last {duration:.1f} s); held-out velocity MSE {held_out:.1f}")

# %%
# The export is proved again from its numbers alone, in a fresh interpreter
model = models["decay_rate=0.5 per s"]
with tempfile.TemporaryDirectory() as folder:
    path = Path(folder) / "sine.json"
    path.write_text(json.dumps(model.to_dict()))
    run = subprocess.run([sys.executable, "-m", "plyds_sklearn.verify", str(path)],
                         capture_output=True, text=True)
    print(run.stdout.replace(str(path), "sine.json"))
    print("exit status", run.returncode)

# an edited coefficient breaks the proof or not: the exact check says which,
# with no tolerance to argue about
edited = PolynomialDSRegressor.from_dict(model.to_dict())
edited.coef_ = edited.coef_.copy()
edited.coef_[0, 0] *= -1.0  # the linear term along x now pushes away
print("sign of one linear coefficient flipped:", verify_certificate(edited).message)

# %%
# V along rollouts from the box's corners, against the proved envelopes
corners = np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]], dtype=float)
fig, (ax_v, ax_path) = plt.subplots(1, 2, figsize=(11, 4.2))
# a small step: at the corners, far from the data, the degree-9 field reaches
# 1e5 mm/s; and no speed limit, since the envelope is in the field's own time
dt, n_steps = 0.0005, 30000
t = dt * np.arange(n_steps + 1)
for (name, model), color in zip(models.items(), ("tab:blue", "tab:red")):
    starts = model.attractor_ + corners * model.axis_scale_
    paths = model.rollout(starts, dt=dt, n_steps=n_steps, max_speed=np.inf)
    gamma = model.certificate_.decay_rate
    for k, path in enumerate(paths):
        V = model.lyapunov_value(path)
        ax_v.semilogy(t, V, color=color, lw=1, label=name if k == 0 else None)
        ax_v.semilogy(t, V[0] * np.exp(-gamma * t), color=color, lw=0.8, ls="--")
        ax_path.plot(path[:, 0], path[:, 1], color=color, lw=1)
ax_v.set_ylim(1e-8, None)
ax_v.set_xlabel("time (s)")
ax_v.set_ylabel("V along the rollout (dashed: proved envelope)")
ax_v.legend()
for demo in sine.demos:
    ax_path.plot(demo.pos[:, 0], demo.pos[:, 1], color="0.7", lw=0.8)
ax_path.set_aspect("equal")
ax_path.set_title("rollouts from the corners of the data's box")
fig.tight_layout()
plt.show()
