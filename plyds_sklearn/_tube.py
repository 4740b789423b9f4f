"""A tube prior: corrective samples that make the field contract toward the data.

Velocities demonstrated *on* a motion say nothing of what the field should
do a little *beside* it, and a rollout from a start slightly off the
demonstrations lives there. Corrective samples fill that in: each sample is
copied at a small distance on every side, perpendicular to its velocity,
with the demonstrated velocity plus a pull back toward the motion
(proportional to the displacement and to the sample's speed, so it vanishes
where the motion stops, at the attractor). Fitting them as data is convex
(they are least-squares rows like the others) and leaves the certificate
untouched; the field then both follows the tube and contracts onto it.
"""

import numpy as np

__all__ = ["corrective_samples", "perpendicular_directions"]


def perpendicular_directions(velocities):
    """An orthonormal basis of the complement of each velocity.

    Parameters
    ----------
    velocities : ndarray of shape (n_samples, n_dims)
        Non-zero rows.

    Returns
    -------
    directions : ndarray of shape (n_samples, n_dims - 1, n_dims)
        ``directions[s, j]`` is a unit vector orthogonal to ``velocities[s]``
        and to ``directions[s, k]``, ``k != j``: the columns of the
        Householder reflection that maps a coordinate axis to the velocity's
        direction, but that axis.

    Examples
    --------
    >>> perpendicular_directions(np.array([[2.0, 0.0]])).round(12) + 0.0
    array([[[0., 1.]]])
    """
    v = np.asarray(velocities, dtype=float)
    n_samples, n_dims = v.shape
    unit = v / np.linalg.norm(v, axis=1, keepdims=True)
    # reflect the axis least aligned with the velocity onto it (stable)
    axis = np.argmin(np.abs(unit), axis=1)
    e = np.zeros_like(unit)
    e[np.arange(n_samples), axis] = 1.0
    w = unit - e
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    H = np.eye(n_dims)[None] - 2.0 * w[:, :, None] * w[:, None, :]
    keep = np.ones((n_samples, n_dims), dtype=bool)
    keep[np.arange(n_samples), axis] = False
    # rows of H (symmetric) other than the reflected axis span the complement
    return H[keep].reshape(n_samples, n_dims - 1, n_dims)


def corrective_samples(X, velocities, weights, *, width, gain):
    """Copies of the samples beside the motion, with velocities pulled back to it.

    Each sample with non-zero velocity ``v`` at ``x`` gets ``2 (n_dims - 1)``
    copies at ``x + d u`` for ``u`` in :func:`perpendicular_directions` and
    ``d = +-width``, with velocity ``v - gain * |v| * d u / width_ref``, where
    ``width_ref`` is the data's largest extent: the copy returns toward the
    motion at a rate of ``gain * |v|`` per unit of that extent while it
    moves along. The copies of a sample share its weight equally.

    Parameters
    ----------
    X, velocities : ndarray of shape (n_samples, n_dims)
        Positions and velocities (any consistent units).
    weights : ndarray of shape (n_samples,)
        Sample weights (summing to one).
    width : float
        Distance of the copies, as a fraction of the data's largest extent
        (the largest ``max - min`` over the coordinates). ``0`` returns no
        copies.
    gain : float
        Strength of the pull back, relative to the sample's speed per extent.

    Returns
    -------
    X_copies, velocities_copies : ndarray of shape (n_copies, n_dims)
    weights_copies : ndarray of shape (n_copies,)

    Examples
    --------
    >>> import numpy as np
    >>> X = np.array([[0.0, 0.0], [1.0, 0.0]])
    >>> V = np.array([[1.0, 0.0], [1.0, 0.0]])
    >>> Xc, Vc, wc = corrective_samples(X, V, np.array([0.5, 0.5]), width=0.1, gain=2.0)
    >>> Xc[:2].round(12) + 0.0, Vc[:2].round(12) + 0.0, wc.tolist()
    (array([[ 0. ,  0.1],
           [ 0. , -0.1]]), array([[ 1. , -0.2],
           [ 1. ,  0.2]]), [0.25, 0.25, 0.25, 0.25])
    """
    X = np.asarray(X, dtype=float)
    velocities = np.asarray(velocities, dtype=float)
    n_dims = X.shape[1]
    speeds = np.linalg.norm(velocities, axis=1)
    moving = speeds > 0
    if width <= 0 or n_dims < 2 or not np.any(moving):
        empty = np.zeros((0, n_dims))
        return empty, empty.copy(), np.zeros(0)
    extent = float(np.max(X.max(axis=0) - X.min(axis=0)))
    X, velocities, speeds = X[moving], velocities[moving], speeds[moving]
    directions = perpendicular_directions(velocities)  # (n, d - 1, d)
    offsets = width * extent * np.concatenate([directions, -directions], axis=1)
    n_copies = offsets.shape[1]
    X_copies = X[:, None, :] + offsets
    pull = gain * (speeds / extent)[:, None, None] * offsets
    V_copies = velocities[:, None, :] - pull
    w_copies = np.repeat(np.asarray(weights, dtype=float)[moving] / n_copies, n_copies)
    return X_copies.reshape(-1, n_dims), V_copies.reshape(-1, n_dims), w_copies
