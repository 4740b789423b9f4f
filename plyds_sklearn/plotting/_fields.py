"""Streamlines, demonstrations, rollouts and Lyapunov level sets of a 2-D field."""

import numpy as np

from ..utils._optional import import_optional
from ..utils._sklearn import check_is_fitted

__all__ = ["plot_field"]


def plot_field(
    estimator,
    demos=None,
    *,
    ax=None,
    dt=None,
    n_steps=None,
    margin=0.25,
    grid_size=80,
    lyapunov_levels=8,
    title=None,
):
    """Plot a fitted 2-D dynamical system.

    Draws the streamlines of the learned field, the demonstrations, rollouts
    from the demonstrations' starts and, when the estimator has one, level
    sets of its Lyapunov function.

    Parameters
    ----------
    estimator : fitted estimator with ``predict`` and ``rollout``
        A 2-D dynamical-system estimator of this package.
    demos : list of ndarray of shape (n_samples_i, 2), default=None
        Demonstrated paths (e.g. ``[d.pos for d in load_lasa("Sine").demos]``).
    ax : matplotlib Axes, default=None
        Where to draw; a new figure if None.
    dt : float, default=None
        Rollout time step; None picks one that crosses the plot in 500
        steps at the fastest demonstrated speed.
    n_steps : int, default=None
        Rollout steps; None rolls out until every rollout is within 1% of
        the plot's extent of the attractor (at most 50 000 steps), so that
        the rollouts drawn end where they converge.
    margin : float, default=0.25
        Fraction of the data range added around it.
    grid_size : int, default=80
        Grid points per axis for streamlines and level sets.
    lyapunov_levels : int, default=8
        Number of level sets of ``V`` (0 for none).
    title : str, default=None

    Returns
    -------
    ax : matplotlib Axes

    Examples
    --------
    >>> from plyds_sklearn import PolynomialDSRegressor
    >>> from plyds_sklearn.datasets import load_lasa
    >>> from plyds_sklearn.plotting import plot_field
    >>> sine = load_lasa("Sine")
    >>> model = PolynomialDSRegressor(alpha=2).fit(sine.data, sine.target)
    >>> ax = plot_field(model, [d.pos for d in sine.demos], grid_size=20, title="Sine")
    >>> ax.get_title()
    'Sine'
    """
    plt = import_optional("matplotlib.pyplot", extra="plot", caller="plot_field")
    check_is_fitted(estimator)
    if estimator.n_features_in_ != 2:
        raise ValueError(
            f"plot_field draws 2-D fields; the estimator has {estimator.n_features_in_} "
            "dimensions."
        )
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 5))
    points = [estimator.attractor_[None, :]] + [np.asarray(d) for d in demos or []]
    points = np.vstack(points)
    low, high = points.min(axis=0), points.max(axis=0)
    pad = margin * np.max(high - low) if np.max(high - low) > 0 else estimator.scale_
    low, high = low - pad, high + pad
    xs = np.linspace(low[0], high[0], grid_size)
    ys = np.linspace(low[1], high[1], grid_size)
    grid_x, grid_y = np.meshgrid(xs, ys)
    grid = np.column_stack([grid_x.ravel(), grid_y.ravel()])
    velocity = estimator.predict(grid)
    ax.streamplot(
        grid_x, grid_y,
        velocity[:, 0].reshape(grid_x.shape), velocity[:, 1].reshape(grid_x.shape),
        color="0.7", density=1.2, linewidth=0.7, arrowsize=0.8,
    )
    if lyapunov_levels and hasattr(estimator, "lyapunov_value"):
        values = estimator.lyapunov_value(grid).reshape(grid_x.shape)
        levels = np.quantile(values, np.linspace(0.02, 0.6, lyapunov_levels))
        ax.contour(grid_x, grid_y, values, levels=np.unique(levels), colors="tab:green",
                   linewidths=0.6, alpha=0.7)
    for i, demo in enumerate(demos or []):
        demo = np.asarray(demo)
        ax.plot(demo[:, 0], demo[:, 1], color="k", lw=1.0, ls="--",
                label="demonstrations" if i == 0 else None)
    if demos:
        starts = np.array([np.asarray(d)[0] for d in demos])
        if dt is None:
            dt = np.max(high - low) / (500 * estimator.max_demo_speed_)
        paths = (_rollout_until_arrived(estimator, starts, dt, radius=0.01 * np.max(high - low))
                 if n_steps is None else estimator.rollout(starts, dt=dt, n_steps=n_steps))
        for i, path in enumerate(paths):
            ax.plot(path[:, 0], path[:, 1], color="tab:red", lw=1.6,
                    label="rollouts" if i == 0 else None)
        ax.plot(starts[:, 0], starts[:, 1], "o", color="tab:red", ms=4)
    ax.plot(*estimator.attractor_, "*", color="k", ms=12, label="attractor")
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_aspect("equal")
    ax.legend(loc="best", fontsize="small")
    if title:
        ax.set_title(title)
    return ax


def _rollout_until_arrived(estimator, starts, dt, *, radius, chunk=1000, max_steps=50_000):
    # chunks of rollout from where the last one ended, until all are within
    # radius of the attractor (or max_steps)
    paths = estimator.rollout(starts, dt=dt, n_steps=chunk)
    while paths.shape[1] <= max_steps:
        distance = np.linalg.norm(paths[:, -1] - estimator.attractor_, axis=1)
        if np.all(distance <= radius):
            break
        more = estimator.rollout(paths[:, -1], dt=dt, n_steps=chunk)
        paths = np.concatenate([paths, more[:, 1:]], axis=1)
    return paths
