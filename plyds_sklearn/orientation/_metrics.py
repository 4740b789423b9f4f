"""Rollout errors of orientation paths: geodesic angles, time-aligned and by DTW (pure functions)."""

import numpy as np

from .._core._dtw import dtw_cost, subsample
from ._quaternion import geodesic_angle

__all__ = ["ORIENTATION_METRICS", "angle_dtw", "geodesic_angle_error",
           "orientation_errors"]

# the orientation entries of reproduction_errors (rad)
ORIENTATION_METRICS = ("angle", "angle_dtw", "final_angle")


def geodesic_angle_error(Q_true, Q_pred):
    """Mean geodesic angle (rad) between two orientation sequences of one length.

    Parameters
    ----------
    Q_true, Q_pred : array-like of shape (n, 4)
        Unit quaternions (either sign).

    Returns
    -------
    angle : float

    Examples
    --------
    >>> import numpy as np
    >>> from plyds_sklearn.orientation import quaternion_exp
    >>> Q = quaternion_exp([[0.0, 0.0, 0.1], [0.0, 0.2, 0.0]])
    >>> round(float(geodesic_angle_error(Q, -Q)), 12)  # -q is q
    0.0
    """
    Q_true = np.asarray(Q_true, dtype=float)
    Q_pred = np.asarray(Q_pred, dtype=float)
    if Q_true.shape != Q_pred.shape or Q_true.ndim != 2 or Q_true.shape[1] != 4:
        raise ValueError("geodesic_angle_error needs two arrays of quaternions of one "
                         f"shape (n, 4); got {Q_true.shape} and {Q_pred.shape}.")
    return float(np.mean(geodesic_angle(Q_true, Q_pred)))


def angle_dtw(path, reference, *, max_points=200):
    """Mean matched geodesic angle (rad) of the best monotone matching (DTW on SO(3)).

    The DTW cost with geodesic angles as point costs, both paths subsampled
    to at most ``max_points`` points, divided by the number of reference
    points matched: the DTW of :func:`~plyds_sklearn.metrics.relative_dtw_distance`
    with angles for distances, and without the division by a length (an
    angle is already comparable across motions).

    Parameters
    ----------
    path, reference : array-like of shape (n_points, 4)
    max_points : int, default=200

    Returns
    -------
    angle : float
    """
    path = subsample(np.asarray(path, dtype=float), max_points)
    reference = subsample(np.asarray(reference, dtype=float), max_points)
    costs = geodesic_angle(path[:, None, :], reference[None, :, :])
    return dtw_cost(costs) / len(reference)


def orientation_errors(paths, demos, target, *, max_points=200):
    """The orientation entries of :func:`~plyds_sklearn.metrics.reproduction_errors`.

    Parameters
    ----------
    paths : list of ndarray of shape (n_steps_i + 1, 4)
        Rollouts from each demonstration's first orientation, at its time
        step, at least as long as the demonstration.
    demos : list of ndarray of shape (n_points_i, 4)
    target : ndarray of shape (4,)
    max_points : int, default=200

    Returns
    -------
    errors : dict of ndarray of shape (n_demos,)
        ``"angle"``: mean time-aligned geodesic angle over the
        demonstration's duration; ``"angle_dtw"``: :func:`angle_dtw` of the
        whole rollout; ``"final_angle"``: angle of the rollout's last point
        from the target. All in rad.
    """
    out = {name: [] for name in ORIENTATION_METRICS}
    for path, demo in zip(paths, demos):
        out["angle"].append(geodesic_angle_error(demo, path[: len(demo)]))
        out["angle_dtw"].append(angle_dtw(path, demo, max_points=max_points))
        out["final_angle"].append(float(geodesic_angle(path[-1], target)))
    return {name: np.asarray(values) for name, values in out.items()}
