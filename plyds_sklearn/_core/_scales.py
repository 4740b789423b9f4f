"""The units of the normalised coordinates: speed and per-axis scales."""

import numpy as np

__all__ = ["MIN_AXIS_RATIO", "axis_ratios", "rms_speed"]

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
