"""End-effector paths of rollouts on the simulated arm against the demonstrations."""

import numpy as np

from ..utils._optional import import_optional

__all__ = ["plot_arm_paths"]


def plot_arm_paths(rollouts, demos=None, *, ax=None, title=None):
    """Plot the arm's end-effector paths, in the policy's coordinates.

    Works for 2-D policies (drawn in their plane) and 3-D ones (a 3-D axes).

    Parameters
    ----------
    rollouts : list of ArmRollout
        Results of :func:`plyds_sklearn.sim.run_policy`.
    demos : list of ndarray of shape (n_samples_i, n_dims), default=None
        Demonstrated paths in the policy's coordinates.
    ax : matplotlib Axes, default=None
        Where to draw (a 3-D axes for 3-D policies); a new figure if None.
    title : str, default=None

    Returns
    -------
    ax : matplotlib Axes

    Examples
    --------
    >>> from plyds_sklearn import PolynomialDSRegressor
    >>> from plyds_sklearn.datasets import load_lasa
    >>> from plyds_sklearn.plotting import plot_arm_paths
    >>> from plyds_sklearn.sim import PandaArm, TaskSpaceMap, run_policy
    >>> sine = load_lasa("Sine")
    >>> policy = PolynomialDSRegressor(alpha=2).fit(sine.data, sine.target)
    >>> with PandaArm() as arm:
    ...     rollouts = [run_policy(policy, d.pos[0], arm=arm, task_map=TaskSpaceMap.lasa(),
    ...                            n_steps=1440) for d in sine.demos[:2]]
    >>> ax = plot_arm_paths(rollouts, [d.pos for d in sine.demos], title="Sine on the arm")
    >>> len(ax.get_lines())  # 7 demonstrations, 2 paths and their starts, the target
    12
    """
    plt = import_optional("matplotlib.pyplot", extra="plot", caller="plot_arm_paths")
    rollouts = list(rollouts)
    if not rollouts:
        raise ValueError("rollouts is empty: nothing to plot.")
    n_dims = rollouts[0].policy_position.shape[1]
    if n_dims not in (2, 3):
        raise ValueError(f"only 2-D and 3-D policies can be plotted; got {n_dims}-D.")
    if ax is None:
        fig = plt.figure(figsize=(6, 5))
        ax = fig.add_subplot(projection="3d" if n_dims == 3 else None)
    for i, demo in enumerate(demos or []):
        ax.plot(*np.asarray(demo).T, color="0.6", lw=1.5,
                label="demonstrations" if i == 0 else None)
    push_label = "push"  # on the first push drawn, whichever rollout has it
    for i, result in enumerate(rollouts):
        path = result.policy_position
        ax.plot(*path.T, color="C0", lw=1.5, label="arm (end effector)" if i == 0 else None)
        ax.plot(*path[0][:, None], "o", color="C0", ms=4)
        for push in result.pushes:
            k = np.searchsorted(result.time, push.time)
            ax.plot(*path[k][:, None], "x", color="C3", ms=8, mew=2, label=push_label)
            push_label = None
    ax.plot(*np.zeros((n_dims, 1)), "*", color="k", ms=12, label="target")
    units = ["x1", "x2", "x3"]
    for axis, name in zip("xyz"[:n_dims], units):
        getattr(ax, f"set_{axis}label")(f"{name} (policy units)")
    if n_dims == 2:
        ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title)
    return ax
