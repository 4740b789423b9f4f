"""The target of the motion, and checks that the demonstrations agree with it.

Recorded demonstrations rarely end at the origin of their coordinates. The
target a user means is where the demonstrations end: ``attractor="auto"``
is the mean of their final positions, as in LPV-DS (ds-opt). A certificate
about another point would be a proof about the wrong motion, so the data are
checked against the target and against themselves, and each disagreement is
a warning that names its likely cause.
"""

import warnings

import numpy as np

__all__ = ["axis_sample_intervals", "demonstration_warnings", "final_positions",
           "resolve_attractor"]

# a demonstration ends "at rest" below this fraction of the fastest speed
_REST_FRACTION = 0.05
# the samples near the attractor must slow below this fraction of it: a
# subsampled recording skips its last, slowest samples (LASA's Sine, every
# 10th sample: 16% of the peak speed, up to 25% in the tests' subsamples),
# a recording cut 5% before its end moves at 35% there
_ARRIVAL_FRACTION = 0.3
# ... and "at the attractor" within this fraction of the data's extent
_END_TOLERANCE = 0.05
# the velocities' time scale may differ from axis to axis by this factor
_MAX_AXIS_STEP_RATIO = 1.25
# an axis counts for that check when it carries this share of the motion
_MIN_AXIS_SHARE = 0.05


def final_positions(X, velocities, demos):
    """Where the demonstrations end: the last position of each that ends at rest.

    A demonstration's last sample is its final position; those that still
    move there (a chain recovered from shuffled rows may stop short of the
    end, :func:`~plyds_sklearn._core._demonstrations.recover_demonstrations`)
    are left out unless none ends at rest (below 5% of the fastest speed).

    Parameters
    ----------
    X, velocities : ndarray of shape (n_samples, n_dims)
    demos : list of ndarray of int
        Each demonstration's rows, in time order.

    Returns
    -------
    ends : ndarray of shape (n_ends, n_dims)

    Examples
    --------
    >>> import numpy as np
    >>> X = np.array([[2.0], [1.0], [0.0], [3.0], [2.5]])
    >>> V = np.array([[-1.0], [-1.0], [0.0], [-1.0], [-1.0]])
    >>> final_positions(X, V, [np.arange(3), np.arange(3, 5)])
    array([[0.]])
    """
    last = np.array([demo[-1] for demo in demos])
    speeds = np.linalg.norm(velocities, axis=1)
    at_rest = speeds[last] <= _REST_FRACTION * speeds.max()
    return X[last[at_rest]] if np.any(at_rest) else X[last]


def resolve_attractor(attractor, ends, n_dims):
    """The attractor in the user's units.

    Parameters
    ----------
    attractor : "auto", None or array-like of shape (n_dims,)
        ``"auto"``: the mean of ``ends``; ``None``: the origin; an array is
        used as given.
    ends : ndarray of shape (n_demos, n_dims)
        The demonstrations' final positions.
    n_dims : int

    Returns
    -------
    attractor : ndarray of shape (n_dims,)

    Raises
    ------
    ValueError
        If an explicit attractor is not a finite point with ``n_dims``
        coordinates.

    Examples
    --------
    >>> import numpy as np
    >>> resolve_attractor("auto", np.array([[1.0, 2.0], [3.0, 2.0]]), 2)
    array([2., 2.])
    """
    if isinstance(attractor, str) and attractor == "auto":
        return np.mean(ends, axis=0)
    if attractor is None:
        return np.zeros(n_dims)
    point = np.asarray(attractor, dtype=float).ravel()
    if point.shape != (n_dims,) or not np.all(np.isfinite(point)):
        raise ValueError(
            f"attractor must be a finite point with {n_dims} coordinates (one per "
            f"column of X), 'auto' or None; got {attractor!r}."
        )
    return point


def axis_sample_intervals(X, velocities, demos):
    """The time step implied by each axis of each demonstration.

    ``x_{k+1} - x_k = dt (v_k + v_{k+1}) / 2`` holds on every axis with one
    ``dt`` when positions and velocities share their units. The least-squares
    ``dt`` of each axis separately (as
    :func:`~plyds_sklearn.metrics.sample_interval`, one axis at a time) then
    agree; a per-axis scaling of ``X`` alone (a ``StandardScaler`` in front of
    the estimator in a pipeline, which does not transform ``y``) or mixed
    units make them differ by the ratio of the scales.

    Parameters
    ----------
    X, velocities : ndarray of shape (n_samples, n_dims)
    demos : list of ndarray of int
        Each demonstration's rows, in time order.

    Returns
    -------
    steps : ndarray of shape (n_demos, n_dims)
        NaN where an axis carries less than 5% of a demonstration's motion.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 1, 101)[:, None]
    >>> X, V = np.hstack([t, np.sin(t)]), np.hstack([np.ones_like(t), np.cos(t)])
    >>> axis_sample_intervals(X, V, [np.arange(101)]).round(6)
    array([[0.01, 0.01]])
    >>> axis_sample_intervals(X * [1, 2], V, [np.arange(101)]).round(6)
    array([[0.01, 0.02]])
    """
    steps = np.full((len(demos), X.shape[1]), np.nan)
    for k, demo in enumerate(demos):
        if len(demo) < 2:
            continue
        dx = np.diff(X[demo], axis=0)
        mean_velocity = 0.5 * (velocities[demo][1:] + velocities[demo][:-1])
        power = np.sum(mean_velocity**2, axis=0)
        counted = power > _MIN_AXIS_SHARE * power.sum()
        steps[k, counted] = np.sum(dx * mean_velocity, axis=0)[counted] / power[counted]
    return steps


def demonstration_warnings(X, velocities, demos, attractor):
    """Messages for what in the data disagrees with the attractor or with itself.

    - no sample comes near the attractor, or the samples near it do not
      slow down (the target is not where the motion stops);
    - demonstrations come to rest away from the attractor;
    - the positions' differences along the demonstrations imply a different
      time step on different axes (:func:`axis_sample_intervals`): ``X`` and ``y``
      are not in the same units on every axis.

    Parameters
    ----------
    X, velocities : ndarray of shape (n_samples, n_dims)
    demos : list of ndarray of int
        Each demonstration's rows, in time order.
    attractor : ndarray of shape (n_dims,)

    Returns
    -------
    messages : list of str
        Empty when the data agree.
    """
    messages = []
    speeds = np.linalg.norm(velocities, axis=1)
    extent = float(np.max(np.ptp(X, axis=0)))
    peak = float(speeds.max())
    distance = np.linalg.norm(X - attractor, axis=1)
    near = distance <= _END_TOLERANCE * extent
    if not np.any(near):
        messages.append(
            f"no demonstrated position comes within {_END_TOLERANCE:.0%} of the data's "
            f"extent of the attractor {np.round(attractor, 6).tolist()} (the nearest is "
            f"{distance.min() / extent:.0%} of it away): the motion is certified to "
            "converge to a point the demonstrations never reach. Pass the target as "
            "attractor=..., or leave attractor='auto' (the mean of the demonstrations' "
            "final positions)."
        )
    elif speeds[near].min() > _ARRIVAL_FRACTION * peak:
        messages.append(
            f"the demonstrated velocities do not vanish near the attractor "
            f"{np.round(attractor, 6).tolist()} (the slowest sample within "
            f"{_END_TOLERANCE:.0%} of the extent moves at {speeds[near].min() / peak:.0%} "
            "of the fastest speed): the demonstrations do not stop there. Were the "
            "recordings cut before the motion ended, or is the attractor elsewhere?"
        )
    ends = np.array([demo[-1] for demo in demos])
    at_rest = speeds[ends] <= _REST_FRACTION * peak
    away = at_rest & (distance[ends] > _END_TOLERANCE * extent)
    if np.any(away):
        messages.append(
            f"{int(away.sum())} of {len(demos)} demonstrations come to rest away from "
            f"the attractor (up to {distance[ends][away].max() / extent:.0%} of the data's "
            "extent): a certified field has one equilibrium, so it cannot stop where "
            "they do. Are the demonstrations of one motion, with one target?"
        )
    steps = axis_sample_intervals(X, velocities, demos)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows: too little motion
        positive = np.where(steps > 0, steps, np.nan)
        ratio = np.nanmax(positive, axis=1) / np.nanmin(positive, axis=1)
        counted = np.sum(np.isfinite(steps), axis=1) >= 2
        per_axis = np.nanmedian(np.where(counted[:, None], steps, np.nan), axis=0)
        typical = np.nanmedian(np.where(counted, ratio, np.nan))
    if np.any(counted):
        if np.any(per_axis <= 0) or not typical <= _MAX_AXIS_STEP_RATIO:
            messages.append(
                "the velocities y do not match the positions X in the same units on every "
                "axis: along the demonstrations, the position differences imply a time "
                f"step of {np.array2string(per_axis, precision=3)} per axis. A "
                "transformer that scales each axis of X differently in front of the "
                "estimator (StandardScaler, MinMaxScaler in a pipeline) does not scale y, "
                "and the certificate then describes another motion: scale every axis by "
                "one factor (or translate only), or scale X and y together before fitting."
            )
    return messages
