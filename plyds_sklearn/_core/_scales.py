"""The units of the normalised coordinates: speed, per-axis scales, time scale."""

import numpy as np

__all__ = ["DECAY_PER_DURATION", "MIN_AXIS_RATIO", "TERMINAL_PER_DURATION", "approach_rate",
           "axis_ratios", "default_terminal_rate", "rate_per_duration", "rms_speed",
           "typical_duration"]

# decay_rate="auto": the proved Vdot <= -gamma V with gamma this many times the
# reciprocal of the demonstrations' typical duration (benchmarks/results/tuning/
# tune_decay.md)
DECAY_PER_DURATION = 0.3

# terminal_rate="auto": the rate asked of the field's linearisation at the
# target, this many times the reciprocal of the typical duration
# (benchmarks/results/tuning/tune_terminal.md)
TERMINAL_PER_DURATION = 5.0
# ... but at most this fraction of the rate at which the demonstrations
# themselves approach the target, measured between these fractions of the
# data's extent from it
TERMINAL_FRACTION_OF_APPROACH = 0.5
_APPROACH_SHELL = (0.01, 0.1)
# ... and not asked of fields of degree 2 * alpha - 1 <= 3
_MAX_ALPHA_WITHOUT_TERMINAL = 2

# a coordinate that barely moves is scaled as if it spanned this fraction of
# the largest one, not blown up
MIN_AXIS_RATIO = 1e-2


def rms_speed(velocities, weights):
    """Weighted root-mean-square speed: the estimators' velocity unit.

    Parameters
    ----------
    velocities : ndarray of shape (n_samples, n_dims)
    weights : ndarray of shape (n_samples,)
        Summing to one.

    Returns
    -------
    speed : float

    Examples
    --------
    >>> import numpy as np
    >>> rms_speed(np.array([[3.0, 4.0], [0.0, 0.0]]), np.array([0.5, 0.5]))
    3.5355...
    """
    return float(np.sqrt(weights @ np.sum(velocities**2, axis=1)))


def axis_ratios(Z):
    """Each axis's extent relative to the largest: ``max |z_i|`` per axis,
    at least :data:`MIN_AXIS_RATIO`, for positions ``Z`` scaled so that the
    largest ``|z|`` coordinate is one.

    Parameters
    ----------
    Z : ndarray of shape (n_samples, n_dims)

    Returns
    -------
    ratios : ndarray of shape (n_dims,)

    Examples
    --------
    >>> import numpy as np
    >>> axis_ratios(np.array([[1.0, 0.5, 0.0], [-0.2, 0.1, 1e-4]]))
    array([1.  , 0.5 , 0.01])
    """
    return np.maximum(np.max(np.abs(Z), axis=0), MIN_AXIS_RATIO)


def typical_duration(Z, Zdot, demos):
    """The demonstrations' median duration, from positions and velocities alone.

    Each demonstration's duration is its path length over its mean speed
    (which is its number of steps times its time step, for samples taken
    at a fixed step), so no time stamps are needed.

    Parameters
    ----------
    Z, Zdot : ndarray of shape (n_samples, n_dims)
        Positions and velocities, in any consistent units.
    demos : list of ndarray of int
        Each demonstration's rows, in time order.

    Returns
    -------
    duration : float
        ``nan`` when no demonstration has two samples and some speed.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 2.0, 201)
    >>> Z = np.column_stack([np.cos(t), np.sin(t)])
    >>> Zdot = np.column_stack([-np.sin(t), np.cos(t)])
    >>> round(typical_duration(Z, Zdot, [np.arange(201)]), 3)
    2.0
    """
    durations = []
    for rows in demos:
        rows = np.asarray(rows)
        if rows.size < 2:
            continue
        length = float(np.sum(np.linalg.norm(np.diff(Z[rows], axis=0), axis=1)))
        speed = float(np.mean(np.linalg.norm(Zdot[rows], axis=1)))
        if speed > 0 and length > 0:
            durations.append(length / speed)
    return float(np.median(durations)) if durations else float("nan")


def rate_per_duration(Z, Zdot, demos, per_duration):
    """A rate ``per_duration`` times the reciprocal of :func:`typical_duration`
    (0 when the duration is unknown): what ``decay_rate="auto"`` and
    ``terminal_rate="auto"`` compute.

    Examples
    --------
    >>> t = np.linspace(0.0, 2.0, 201)
    >>> Z = np.column_stack([np.cos(t), np.sin(t)])
    >>> Zdot = np.column_stack([-np.sin(t), np.cos(t)])
    >>> round(rate_per_duration(Z, Zdot, [np.arange(201)], 3.0), 3)
    1.5
    """
    duration = typical_duration(Z, Zdot, demos)
    if per_duration == 0 or not np.isfinite(duration) or duration <= 0:
        return 0.0
    return float(per_duration / duration)


def approach_rate(Z, Zdot, demos, *, shell=_APPROACH_SHELL):
    """The rate at which the demonstrations close in on the target (the origin).

    For each sample between ``shell[0]`` and ``shell[1]`` of the data's extent
    from the origin, the radial rate ``-(z . zdot) / |z|^2`` (the rate of
    decay of ``|z|``; for a linear field it is the real part of the
    eigenvalue along which the sample approaches); the median over each
    demonstration's samples, then over demonstrations.

    Parameters
    ----------
    Z, Zdot : ndarray of shape (n_samples, n_dims)
        Positions (target at the origin) and velocities.
    demos : list of ndarray of int
        Each demonstration's rows.
    shell : (float, float), default=(0.01, 0.1)

    Returns
    -------
    rate : float
        ``nan`` when no demonstration has samples in the shell.

    Examples
    --------
    >>> t = np.linspace(0.0, 5.0, 501)
    >>> Z = np.exp(-0.8 * t)[:, None] * np.column_stack([np.cos(3 * t), np.sin(3 * t)])
    >>> Zdot = Z @ np.array([[-0.8, 3.0], [-3.0, -0.8]])
    >>> round(approach_rate(Z, Zdot, [np.arange(501)]), 6)
    0.8
    """
    extent = float(np.max(np.ptp(Z, axis=0))) if len(Z) else 0.0
    if extent <= 0:
        return float("nan")
    rates = []
    for rows in demos:
        z, zdot = Z[np.asarray(rows)], Zdot[np.asarray(rows)]
        distance = np.linalg.norm(z, axis=1)
        near = (distance > shell[0] * extent) & (distance <= shell[1] * extent)
        if np.any(near):
            rates.append(float(np.median(-np.sum(z[near] * zdot[near], axis=1)
                                         / distance[near] ** 2)))
    return float(np.median(rates)) if rates else float("nan")


def default_terminal_rate(Z, Zdot, demos, alpha):
    """``terminal_rate="auto"``: :data:`TERMINAL_PER_DURATION` over
    :func:`typical_duration`, but at most :data:`TERMINAL_FRACTION_OF_APPROACH`
    of :func:`approach_rate`, so that a system whose own final approach is
    slow (a lightly damped linear one) is not asked to arrive faster than
    its demonstrations do; 0 when the demonstrations recede from the target,
    and 0 for fields of degree 3 or less (``alpha <= 2``), whose linear part
    shapes them over the whole region: on the LASA ds-opt split of the paper
    motions at ``alpha=2`` the rate raised the held-out velocity MSE from
    47.8 to 63.2 (benchmarks/README.md, section 4).
    """
    if alpha <= _MAX_ALPHA_WITHOUT_TERMINAL:
        return 0.0
    rate = rate_per_duration(Z, Zdot, demos, TERMINAL_PER_DURATION)
    observed = approach_rate(Z, Zdot, demos)
    if np.isfinite(observed):
        rate = min(rate, TERMINAL_FRACTION_OF_APPROACH * max(observed, 0.0))
    return rate
