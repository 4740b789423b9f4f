"""Orientation paths drawn as rotation vectors from the target (a 3-D axes)."""

import numpy as np

from ..orientation._charts import chart_coordinates
from ..utils._optional import import_optional

__all__ = ["plot_orientation_paths"]


def plot_orientation_paths(paths, demos=None, *, target, ax=None, title=None):
    """Plot orientation paths as rotation vectors ``log(q * conj(target))`` (degrees).

    Each orientation is drawn at its rotation from the target (axis times
    angle), so the target is the origin, a path's distance from it is its
    angle, and ``q`` and ``-q`` fall on one point.

    Parameters
    ----------
    paths : list of array-like of shape (n_points_i, 4)
        Orientation paths (unit quaternions ``(x, y, z, w)``), e.g. rollouts.
    demos : list of array-like of shape (n_samples_i, 4), default=None
        Demonstrated orientations, drawn in grey.
    target : array-like of shape (4,)
        The target orientation (e.g. the model's ``attractor_``).
    ax : matplotlib 3-D Axes, default=None
        Where to draw; a new figure if None.
    title : str, default=None

    Returns
    -------
    ax : matplotlib Axes

    Examples
    --------
    >>> import numpy as np
    >>> from plyds_sklearn.orientation import quaternion_exp
    >>> from plyds_sklearn.plotting import plot_orientation_paths
    >>> path = quaternion_exp(np.outer(np.linspace(1.0, 0.0, 50), [0.0, 0.5, 1.0]))
    >>> ax = plot_orientation_paths([path], target=[0.0, 0.0, 0.0, 1.0])
    >>> len(ax.get_lines())  # the path, its start, the target
    3
    """
    plt = import_optional("matplotlib.pyplot", extra="plot", caller="plot_orientation_paths")
    paths = [np.asarray(path, dtype=float) for path in paths]
    if not paths:
        raise ValueError("paths is empty: nothing to plot.")
    for path in paths + [np.asarray(d, dtype=float) for d in (demos or [])]:
        if path.ndim != 2 or path.shape[1] != 4:
            raise ValueError("orientation paths must have shape (n_points, 4) (unit "
                             f"quaternions x, y, z, w); got {path.shape}.")
    target = np.asarray(target, dtype=float)
    if ax is None:
        fig = plt.figure(figsize=(6, 5))
        ax = fig.add_subplot(projection="3d")

    def degrees(Q):
        return np.degrees(chart_coordinates(Q, target, "log")[1])

    for i, demo in enumerate(demos or []):
        ax.plot(*degrees(np.asarray(demo, dtype=float)).T, color="0.6", lw=1.5,
                label="demonstrations" if i == 0 else None)
    for i, path in enumerate(paths):
        r = degrees(path)
        ax.plot(*r.T, color="C0", lw=1.5, label="rollouts" if i == 0 else None)
        ax.plot(*r[0][:, None], "o", color="C0", ms=4)
    ax.plot([0.0], [0.0], [0.0], "*", color="k", ms=12, label="target")
    for axis in "xyz":
        getattr(ax, f"set_{axis}label")(f"rotation about {axis} (deg)")
    ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title)
    return ax
