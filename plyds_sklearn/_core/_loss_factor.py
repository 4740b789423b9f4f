"""The least-squares loss of the f-step, factored once (pure numeric core).

The samples enter the certified fit only through a small triangular factor
of their weighted features and velocities: :func:`sample_factor` (a
tall-skinny QR by blocks), :func:`leading_factor` (the factor of lower
degrees, for a search), :func:`regression_factor` (the curvature prior folded
in, and the preconditioner of the f-step's variables).
"""

from typing import NamedTuple

import numpy as np
from scipy import linalg

from ._threads import map_in_threads, one_blas_thread

__all__ = ["LossFactor", "leading_factor", "regression_factor", "sample_factor"]

# beyond this condition number of the scaled factor, do not invert it
_MAX_CONDITION = 1e8
# rows per block of the tall-skinny QR of the samples (fits in cache)
_QR_BLOCK_ROWS = 4096
# from this many blocks on, they are factored in parallel threads (measured on
# 2 cores, 130 columns: threads 1.4x slower at 5 blocks, even at 10, 1.07x
# faster at 18; a thread pool and threadpoolctl cost ~10 ms per call)
_PARALLEL_BLOCKS = 12


class LossFactor(NamedTuple):
    """``1/2 |R C - B|^2`` (+ const) and the f-step's preconditioner.

    Attributes
    ----------
    R : ndarray of shape (n_features, n_features)
        Upper triangular.
    B : ndarray of shape (n_features, n_outputs)
    transform : ndarray of shape (n_features, n_features)
        ``C = transform @ D`` conditions the loss in ``D``.
    whitened : bool
        Whether ``transform`` inverts ``R`` (``R`` well conditioned after
        column equilibration); else it only scales the columns.
    """

    R: np.ndarray
    B: np.ndarray
    transform: np.ndarray
    whitened: bool


def _triangular_factor(block):
    """``R`` (``min(rows, cols)`` rows) of a Householder QR of ``block``, on one
    BLAS thread (:func:`~._threads.one_blas_thread`)."""
    with one_blas_thread():
        raw = linalg.qr(block, mode="raw", overwrite_a=True, check_finite=False)[0][0]
    return np.triu(raw[: block.shape[1]])


def sample_factor(features, targets, weights):
    """Triangular factor of the weighted samples ``[features | targets]``.

    Returns ``U`` with ``sum_s w_s |[features_s, targets_s] @ v|^2 = |U @ v|^2``
    for every ``v``: a tall-skinny QR by blocks of :data:`_QR_BLOCK_ROWS`
    samples (the blocks' factors stacked and factored again), as accurate as
    one Householder QR, without a weighted copy of all the samples, and 3-4
    times faster on 10^5 samples, where one LAPACK call on the whole matrix
    runs out of cache. Because ``U`` is triangular, its leading columns
    factor the leading features (:func:`leading_factor`): a search over
    degrees factors the samples once, at the highest.
    """
    root_w = np.sqrt(weights)[:, None]
    size = _QR_BLOCK_ROWS
    starts = range(0, len(features), size)

    def block_factor(s):
        return _triangular_factor(root_w[s:s + size]
                                  * np.hstack([features[s:s + size], targets[s:s + size]]))

    factors = map_in_threads(block_factor, starts, min_items=_PARALLEL_BLOCKS)
    return _triangular_factor(np.vstack(factors))


def leading_factor(upper, n_features_total, n_features):
    """The :func:`sample_factor` of the first ``n_features`` of
    ``n_features_total`` feature columns (with the same targets), from ``upper``.

    Rows beyond ``n_features`` of a triangular factor vanish on those columns;
    on the target columns they only add a constant to the loss, so they are
    dropped.
    """
    rows = upper[:n_features]
    return np.hstack([rows[:, :n_features], rows[:, n_features_total:]])


def regression_factor(features, targets, weights, penalty_rows=None, *, samples=None):
    """Small factor of the weighted least-squares loss, and a preconditioner.

    Returns a :class:`LossFactor` ``(R, B, transform, whitened)`` with
    ``1/2 sum_s w_s |features_s C - targets_s|^2 + 1/2 |penalty_rows C|^2
    = 1/2 |R C - B|^2 + const`` (a QR of the
    samples' :func:`sample_factor` stacked with the penalty rows; the SDP
    never sees the samples), and ``transform`` such that ``C = transform @ D``
    makes the loss ``1/2 |R transform D - B|^2`` well conditioned: it is
    ``R^-1`` after column equilibration, unless ``R`` is near-singular.
    Folding the penalty into the factor before equilibrating keeps its rows
    scaled like the data's (added beside them, large penalties stall the
    interior point). ``samples``, when given, is the samples' factor already
    computed (``features`` then only gives the number of columns).
    """
    n_features = features.shape[1]
    upper = sample_factor(features, targets, weights) if samples is None else samples
    if penalty_rows is not None:
        upper = _triangular_factor(np.vstack([upper, np.hstack(
            [penalty_rows, np.zeros((penalty_rows.shape[0], targets.shape[1]))]
        )]))
    # fewer rows than unknowns: a square factor with zero rows (singular)
    upper = np.vstack([upper, np.zeros((upper.shape[1] - upper.shape[0], upper.shape[1]))])
    R, B = upper[:n_features, :n_features], upper[:n_features, n_features:]
    # column norms of the stacked rows (R^T R is their Gram matrix); a QR is
    # invariant to column scaling, so equilibrating afterwards is exact
    column_norm = np.sqrt(np.sum(R**2, axis=0))
    column_scale = 1.0 / np.maximum(column_norm, 1e-300)
    R_scaled = R * column_scale
    whitened = bool(np.all(column_norm > 0) and np.linalg.cond(R_scaled) < _MAX_CONDITION)
    if whitened:
        inverse = linalg.solve_triangular(R_scaled, np.eye(n_features))
        transform = column_scale[:, None] * inverse
    else:  # too few distinct samples for the degree: scale columns only
        transform = np.diag(column_scale)
    return LossFactor(R, B, transform, whitened)
