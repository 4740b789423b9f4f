"""Velocity errors as defined by the evaluation protocols (see "Evaluation
metrics" on the Theory page of the documentation)."""

import numpy as np
from sklearn.metrics import make_scorer

__all__ = [
    "paper_mse",
    "velocity_rmse",
    "velocity_cosine_error",
    "paper_mse_scorer",
    "velocity_rmse_scorer",
    "velocity_cosine_scorer",
]


def _check_pair(y_true, y_pred):
    y_true = np.asarray(y_true, dtype=float)
    y_pred = np.asarray(y_pred, dtype=float)
    if y_true.shape != y_pred.shape:
        raise ValueError(
            f"y_true and y_pred must have the same shape; got {y_true.shape} and "
            f"{y_pred.shape}."
        )
    if y_true.ndim == 1:
        y_true, y_pred = y_true[:, None], y_pred[:, None]
    return y_true.reshape(len(y_true), -1), y_pred.reshape(len(y_pred), -1)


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
    y_true, y_pred = _check_pair(y_true, y_pred)
    return 0.5 * float(np.mean(np.sum((y_true - y_pred) ** 2, axis=1)))


def velocity_rmse(y_true, y_pred):
    """ds-opt's velocity RMSE: ``mean_s sqrt(mean_i (yhat_si - y_si)^2)``.

    Parameters
    ----------
    y_true, y_pred : array-like of shape (n_samples, n_dims)

    Returns
    -------
    rmse : float
        In the units of the velocities.

    Examples
    --------
    >>> velocity_rmse([[3.0, 0.0], [0.0, 0.0]], [[0.0, 0.0], [0.0, 0.0]])
    1.0606...
    """
    y_true, y_pred = _check_pair(y_true, y_pred)
    return float(np.mean(np.sqrt(np.mean((y_true - y_pred) ** 2, axis=1))))


def velocity_cosine_error(y_true, y_pred):
    """ds-opt's direction error ``e_dot = mean_s |1 - cos(angle(yhat_s, y_s))|``.

    Samples where either velocity is zero (no direction) are left out.

    Parameters
    ----------
    y_true, y_pred : array-like of shape (n_samples, n_dims)

    Returns
    -------
    e_dot : float
        0 for identical directions, 1 for orthogonal, 2 for opposite.

    Examples
    --------
    >>> velocity_cosine_error([[1.0, 0.0], [1.0, 0.0]], [[2.0, 0.0], [0.0, 1.0]])
    0.5
    """
    y_true, y_pred = _check_pair(y_true, y_pred)
    norms = np.linalg.norm(y_true, axis=1) * np.linalg.norm(y_pred, axis=1)
    keep = norms > 0
    if not np.any(keep):
        raise ValueError("every sample has a zero velocity: no direction to compare.")
    cosine = np.sum(y_true[keep] * y_pred[keep], axis=1) / norms[keep]
    return float(np.mean(np.abs(1.0 - cosine)))


paper_mse_scorer = make_scorer(paper_mse, greater_is_better=False)
paper_mse_scorer.__doc__ = "Scorer of :func:`paper_mse` (negated, for ``scoring=``)."
velocity_rmse_scorer = make_scorer(velocity_rmse, greater_is_better=False)
velocity_cosine_scorer = make_scorer(velocity_cosine_error, greater_is_better=False)
