"""
The final approach: a rate asked of the field at the target
===========================================================

Demonstrations arrive at the target at rest, so near it their velocities
are small and a least-squares fit hardly sees them. The certificate proves
that every start converges, but a field whose linearisation at the target
is weak converges slowly there: a rollout that followed the demonstration
well can still be a few percent of the motion's extent away after twice its
duration.

``terminal_rate="auto"`` (the default) asks of the f-step that every
eigenvalue of the field's Jacobian ``A`` at the target have real part at
most ``-r``, ``r`` five times the reciprocal of the demonstrations' typical
duration. It is one more semidefinite constraint on the block of the Gram
matrix of ``-dV/dt`` that holds its quadratic part,
``A^T Q_1 + Q_1 A <= -2 r Q_1`` with ``Q_1`` the quadratic part of ``V``:
nothing is asked away from the target, and the proof does not depend on it.

Here the same demonstrations are fitted with the option off
(``terminal_rate=0.0``) and at its default; the left panel shows the
distance to the target along rollouts from the held-out starts (log scale),
the right panel the paths.
"""

import matplotlib.pyplot as plt
import numpy as np

from plyds_sklearn import PolynomialDSRegressor
from plyds_sklearn.datasets import load_lasa

motion = load_lasa("Multi_Models_3")
train, held_out = [0, 2, 4, 6], [1, 3, 5]
rows = np.isin(motion.groups, train)
X, y, groups = motion.data[rows], motion.target[rows], motion.groups[rows]
duration = np.median([d.dt * (len(d.pos) - 1) for d in motion.demos])
extent = np.ptp(motion.data, axis=0).max()


def jacobian_at(model, point, step=1e-3):
    """The field's Jacobian by central differences (exact to O(step^2))."""
    columns = [(model.predict([point + step * e])[0] - model.predict([point - step * e])[0])
               / (2 * step) for e in np.eye(len(point))]
    return np.column_stack(columns)


models = {
    "terminal_rate=0": PolynomialDSRegressor(terminal_rate=0.0).fit(X, y, groups=groups),
    "terminal_rate='auto'": PolynomialDSRegressor().fit(X, y, groups=groups),
}
starts = np.array([motion.demos[k].pos[0] for k in held_out])
n_steps = int(2 * duration / motion.dt)
fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.5))
for (name, model), color in zip(models.items(), ["tab:orange", "tab:blue"]):
    slowest = np.max(np.linalg.eigvals(jacobian_at(model, model.attractor_)).real)
    paths = model.rollout(starts, dt=motion.dt, n_steps=n_steps)
    distance = np.linalg.norm(paths - model.attractor_, axis=2) / extent
    print(f"{name}: slowest eigenvalue at the target {slowest:.2f} per s, "
          f"farthest held-out rollout after twice the duration {100 * distance[:, -1].max():.3f}% "
          f"of the extent (certified: {model.certificate_.verified})")
    times = np.arange(n_steps + 1) * motion.dt
    for k, path in enumerate(paths):
        label = name if k == 0 else None
        left.semilogy(times, distance[k], color=color, label=label)
        right.plot(path[:, 0], path[:, 1], color=color, label=label)
for k in held_out:
    right.plot(*motion.demos[k].pos.T, "k--", lw=0.8)
left.axvline(duration, color="0.5", lw=0.8)
left.axhline(0.01, color="0.5", lw=0.8, ls=":")
left.set(xlabel="time (s)", ylabel="distance to the target / extent",
         title="held-out starts: the final approach")
right.set(xlabel="x (mm)", ylabel="y (mm)", title="paths (dashed: held-out demonstrations)")
right.set_aspect("equal")
left.legend()
fig.tight_layout()
plt.show()
