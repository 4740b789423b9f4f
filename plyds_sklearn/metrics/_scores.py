"""Velocity errors as defined by the evaluation protocols."""

import numpy as np
from sklearn.utils import check_consistent_length

__all__ = ["paper_mse"]


def paper_mse(y_true, y_pred):
    """The PLYDS paper's velocity MSE, ``1/(2N) * sum_s |yhat_s - y_s|^2``.

    It sums the squared error over dimensions, unlike
    :func:`sklearn.metrics.mean_squared_error`, which averages over them too:
    ``paper_mse = n_dims / 2 * mean_squared_error``.

    Parameters
    ----------
    y_true, y_pred : array-like of shape (n_samples, n_dims)
        Demonstrated and predicted velocities.

    Returns
    -------
    mse : float

    Examples
    --------
    >>> paper_mse([[1.0, 0.0], [0.0, 0.0]], [[0.0, 0.0], [0.0, 2.0]])
    1.25
    """
    y_true = np.asarray(y_true, dtype=float)
    y_pred = np.asarray(y_pred, dtype=float)
    check_consistent_length(y_true, y_pred)
    if y_true.shape != y_pred.shape:
        raise ValueError(
            f"y_true and y_pred must have the same shape; got {y_true.shape} and "
            f"{y_pred.shape}."
        )
    errors = (y_true - y_pred).reshape(len(y_true), -1)
    return 0.5 * float(np.mean(np.sum(errors**2, axis=1)))
