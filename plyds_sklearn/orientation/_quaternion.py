"""Unit quaternions and the tangent space of SO(3) (pure numpy functions).

Conventions (the package's, as scipy's ``Rotation``): quaternions are
scalar-last ``(x, y, z, w)``; angular velocities ``W`` are in the world frame,
rad/s, so that ``q(t + dt) ~ exp(W dt) * q(t)``; ``q`` and ``-q`` are the same
orientation. A rotation vector ``r`` (axis times angle) is the tangent
coordinate of ``exp(r)``; ``log`` returns the one of angle at most pi.

Every function broadcasts over leading axes.

The tangent space at a target ``q*``: ``r = log(q * conj(q*))`` is the
rotation that takes the target to ``q``. If ``q(t)`` turns with the
world-frame angular velocity ``W``, so does ``q * conj(q*)``, and ``W =
J_l(r) rdot`` with ``J_l`` the left Jacobian of SO(3)
(:func:`left_jacobian`), invertible for angles below 2 pi.
"""

import numpy as np

__all__ = [
    "angular_velocities",
    "average_orientation",
    "geodesic_angle",
    "left_jacobian",
    "left_jacobian_inverse",
    "make_continuous",
    "quaternion_conjugate",
    "quaternion_exp",
    "quaternion_log",
    "quaternion_multiply",
    "quaternion_state_derivative",
    "skew",
    "to_hemisphere",
]

# below this angle (rad) exp uses its Taylor series (0 / 0 at 0)
_SMALL_ANGLE = 1e-4
# below this one the Jacobians' coefficients do: their closed forms lose
# eps / t^2 to cancellation (4e-14 here), the series' four terms t^8 / 9! (1e-17)
_JACOBIAN_SERIES = 0.05


def quaternion_multiply(p, q):
    """Hamilton product ``p * q`` of quaternions ``(x, y, z, w)``.

    Examples
    --------
    >>> import numpy as np
    >>> half = np.sqrt(0.5)
    >>> quaternion_multiply([0, 0, half, half], [0, 0, half, half]).round(6).tolist()  # 2 x 90 deg
    [0.0, 0.0, 1.0, 0.0]
    """
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    pv, pw = p[..., :3], p[..., 3:]
    qv, qw = q[..., :3], q[..., 3:]
    vector = pw * qv + qw * pv + np.cross(pv, qv)
    scalar = pw * qw - np.sum(pv * qv, axis=-1, keepdims=True)
    return np.concatenate([vector, scalar], axis=-1)


def quaternion_conjugate(q):
    """``(-x, -y, -z, w)``: the inverse of a unit quaternion."""
    return np.asarray(q, dtype=float) * np.array([-1.0, -1.0, -1.0, 1.0])


def quaternion_exp(r):
    """Unit quaternion of the rotation vector ``r`` (axis times angle, rad).

    Examples
    --------
    >>> import numpy as np
    >>> quaternion_exp([0.0, 0.0, np.pi / 2]).round(6).tolist()
    [0.0, 0.0, 0.707107, 0.707107]
    """
    r = np.asarray(r, dtype=float)
    angle = np.linalg.norm(r, axis=-1, keepdims=True)
    # sin(angle / 2) / angle, with its series near 0
    safe = np.where(angle < _SMALL_ANGLE, 1.0, angle)
    factor = np.where(angle < _SMALL_ANGLE, 0.5 - angle**2 / 48.0,
                      np.sin(0.5 * safe) / safe)
    return np.concatenate([factor * r, np.cos(0.5 * angle)], axis=-1)


def quaternion_log(q):
    """Rotation vector of a unit quaternion, of angle in ``[0, pi]``.

    ``q`` and ``-q`` give the same vector (the scalar part is made
    non-negative first).

    Examples
    --------
    >>> import numpy as np
    >>> r = np.array([0.3, -0.2, 1.1])
    >>> bool(np.allclose(quaternion_log(quaternion_exp(r)), r))
    True
    >>> bool(np.allclose(quaternion_log(-quaternion_exp(r)), r))
    True
    """
    q = np.asarray(q, dtype=float)
    q = np.where(q[..., 3:] < 0, -q, q)
    vector, scalar = q[..., :3], q[..., 3:]
    sin_half = np.linalg.norm(vector, axis=-1, keepdims=True)
    # angle / sin(angle / 2) = 2 atan2(s, w) / s, with its series for small s
    # (then w ~ 1: 2 / w * (1 - s^2 / (3 w^2)))
    small = sin_half < 1e-8
    safe = np.where(small, 1.0, sin_half)
    factor = np.where(small, 2.0 / np.maximum(scalar, 1e-300),
                      2.0 * np.arctan2(sin_half, scalar) / safe)
    return factor * vector


def geodesic_angle(p, q):
    """Angle (rad, in ``[0, pi]``) of the rotation between orientations ``p`` and ``q``.

    ``2 atan2(|v|, |w|)`` of ``p * conj(q)``: accurate at small angles too,
    and the same for ``q`` and ``-q``.

    Examples
    --------
    >>> import numpy as np
    >>> float(np.degrees(geodesic_angle([0, 0, 0, 1], quaternion_exp([0, 0.5, 0]))).round(4))
    28.6479
    """
    relative = quaternion_multiply(p, quaternion_conjugate(q))
    sin_half = np.linalg.norm(relative[..., :3], axis=-1)
    return 2.0 * np.arctan2(sin_half, np.abs(relative[..., 3]))


def skew(r):
    """The cross-product matrix ``[r]x`` (``[r]x v = r x v``)."""
    r = np.asarray(r, dtype=float)
    zero = np.zeros(r.shape[:-1])
    x, y, z = r[..., 0], r[..., 1], r[..., 2]
    return np.stack([
        np.stack([zero, -z, y], axis=-1),
        np.stack([z, zero, -x], axis=-1),
        np.stack([-y, x, zero], axis=-1),
    ], axis=-2)


def _jacobian_terms(r):
    r = np.asarray(r, dtype=float)
    angle = np.linalg.norm(r, axis=-1)[..., None, None]
    small = angle < _JACOBIAN_SERIES
    safe = np.where(small, 1.0, angle)
    K = skew(r)
    return r, angle, small, safe, K, K @ K


def left_jacobian(r):
    """Left Jacobian of SO(3): ``W = J_l(r) rdot`` for ``R = exp([r]x)``.

    ``J_l = I + (1 - cos t) / t^2 K + (t - sin t) / t^3 K^2`` with
    ``K = [r]x`` and ``t = |r|``.

    Parameters
    ----------
    r : array-like of shape (..., 3)
        Rotation vectors.

    Returns
    -------
    J : ndarray of shape (..., 3, 3)

    Examples
    --------
    >>> import numpy as np
    >>> bool(np.allclose(left_jacobian(np.zeros(3)), np.eye(3)))
    True
    """
    r, angle, small, safe, K, K2 = _jacobian_terms(r)
    t2 = angle**2
    first = np.where(small, 1 / 2 - t2 / 24 * (1 - t2 / 30 * (1 - t2 / 56)),
                     (1.0 - np.cos(safe)) / safe**2)
    second = np.where(small, 1 / 6 - t2 / 120 * (1 - t2 / 42 * (1 - t2 / 72)),
                      (safe - np.sin(safe)) / safe**3)
    return np.eye(3) + first * K + second * K2


def left_jacobian_inverse(r):
    """Inverse of :func:`left_jacobian`: ``rdot = J_l(r)^-1 W``.

    ``J_l^-1 = I - K / 2 + (1 / t^2 - (1 + cos t) / (2 t sin t)) K^2``;
    finite for every angle below 2 pi (at pi the coefficient is 1 / pi^2).

    Examples
    --------
    >>> import numpy as np
    >>> r = np.array([0.4, -1.2, 2.5])
    >>> bool(np.allclose(left_jacobian_inverse(r) @ left_jacobian(r), np.eye(3)))
    True
    """
    r, angle, small, safe, K, K2 = _jacobian_terms(r)
    # (1 + cos t) / (2 t sin t) = cot(t / 2) / (2 t): no 0 / 0 at t = pi
    half = 0.5 * safe
    t2 = angle**2
    second = np.where(small, 1 / 12 + t2 / 720 + t2**2 / 30240 + t2**3 / 1209600,
                      1.0 / safe**2 - np.cos(half) / (2.0 * safe * np.sin(half)))
    return np.eye(3) - 0.5 * K + second * K2


def make_continuous(quaternions):
    """Flip signs along a sampled path so that consecutive quaternions agree.

    ``q`` and ``-q`` are one orientation; a recording may switch between
    them (pybullet, scipy and most trackers return either). Each sample is
    negated where its dot product with the previous (already made
    continuous) sample is negative.

    Parameters
    ----------
    quaternions : array-like of shape (n_samples, 4)

    Returns
    -------
    continuous : ndarray of shape (n_samples, 4)

    Examples
    --------
    >>> make_continuous([[0, 0, 0, 1.0], [0, 0, 0.1, -0.995]])[1].tolist()
    [-0.0, -0.0, -0.1, 0.995]
    """
    Q = np.array(quaternions, dtype=float)
    if Q.ndim != 2 or Q.shape[1] != 4:
        raise ValueError(f"quaternions must have shape (n_samples, 4); got {Q.shape}.")
    # the sign of each sample relative to the one before, accumulated
    flips = np.sum(Q[1:] * Q[:-1], axis=1) < 0
    signs = np.concatenate([[1.0], np.where(np.cumsum(flips) % 2 == 1, -1.0, 1.0)])
    return Q * signs[:, None]


def angular_velocities(quaternions, dt):
    """World-frame angular velocities (rad/s) of a sampled orientation path.

    Central differences on the group, ``log(q_{k+1} * conj(q_{k-1})) /
    (2 dt)`` (second-order accurate), and one-sided ones at the ends. The
    path is made continuous first (:func:`make_continuous`), so sign flips
    between samples do no harm.

    Parameters
    ----------
    quaternions : array-like of shape (n_samples, 4)
        Unit quaternions ``(x, y, z, w)`` sampled every ``dt``.
    dt : float
        Time between samples (s).

    Returns
    -------
    W : ndarray of shape (n_samples, 3)
        ``q(t + dt) ~ exp(W dt) * q(t)``.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 1.0, 101)
    >>> path = quaternion_exp(np.outer(0.8 * t, [0.0, 0.0, 1.0]))  # 0.8 rad/s about z
    >>> bool(np.allclose(angular_velocities(path, 0.01), [0.0, 0.0, 0.8]))
    True
    """
    Q = make_continuous(quaternions)
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive time step; got {dt!r}.")
    if len(Q) < 2:
        raise ValueError("angular_velocities needs at least 2 samples.")
    norms = np.linalg.norm(Q, axis=1)
    if not np.allclose(norms, 1.0, atol=1e-6):
        raise ValueError("quaternions must have unit norm (up to 1e-6); the largest "
                         f"deviation is {np.max(np.abs(norms - 1.0)):.3g}.")
    Q = Q / norms[:, None]
    W = np.empty((len(Q), 3))
    if len(Q) > 2:
        W[1:-1] = quaternion_log(quaternion_multiply(Q[2:], quaternion_conjugate(Q[:-2])))
        W[1:-1] /= 2.0 * dt
    # second-order one-sided ends: 2 log(q1 q0*) - log(q2 q0*) / 2 over dt
    ends = ((0, 1, 2), (-1, -2, -3))
    for sign, (a, b, c) in zip((1.0, -1.0), ends):
        near = quaternion_log(quaternion_multiply(Q[b], quaternion_conjugate(Q[a])))
        if len(Q) > 2:
            far = quaternion_log(quaternion_multiply(Q[c], quaternion_conjugate(Q[a])))
            W[a] = sign * (2.0 * near - 0.5 * far) / dt
        else:
            W[a] = sign * near / dt
    return W


def to_hemisphere(quaternions, reference):
    """Each quaternion or its negative, whichever is nearer ``reference``.

    Examples
    --------
    >>> to_hemisphere([[0.0, 0.0, 0.6, -0.8]], [0.0, 0.0, 0.0, 1.0]).tolist()
    [[-0.0, -0.0, -0.6, 0.8]]
    """
    Q = np.asarray(quaternions, dtype=float)
    signs = np.where(Q @ np.asarray(reference, dtype=float) < 0, -1.0, 1.0)
    return Q * signs[..., None]


def average_orientation(quaternions):
    """The mean orientation (Markley et al., 2007), of scalar part >= 0.

    The unit eigenvector of the largest eigenvalue of ``sum q q^T``: it
    minimises the sum of squared chordal distances to the orientations and
    is the same for ``q`` and ``-q``.

    Parameters
    ----------
    quaternions : array-like of shape (n, 4)

    Returns
    -------
    mean : ndarray of shape (4,)

    Examples
    --------
    >>> import numpy as np
    >>> Q = quaternion_exp([[0.0, 0.0, 0.1], [0.0, 0.0, -0.1]])
    >>> average_orientation(np.vstack([Q[0], -Q[1]])).round(6).tolist()
    [0.0, 0.0, 0.0, 1.0]
    """
    Q = np.asarray(quaternions, dtype=float)
    _, vectors = np.linalg.eigh(Q.T @ Q)
    mean = vectors[:, -1]
    return mean if mean[3] >= 0 else -mean



def quaternion_state_derivative(X, Y, quaternion_columns, angular_columns):
    """States whose quaternions share one hemisphere, and their time derivatives.

    The quaternion columns of ``X`` are brought into the hemisphere of their
    mean orientation, and the angular-velocity columns of ``Y`` become
    ``qdot = [W, 0] * q / 2``; the other columns are kept. The result is a
    state and its derivative of one shape, to which the package's tools for
    positions apply (recovering demonstrations from rows in any order,
    their time steps): each demonstration is a continuous path.

    Parameters
    ----------
    X : ndarray of shape (n, n_state)
    Y : ndarray of shape (n, n_state - 1)
    quaternion_columns, angular_columns : slice
        Where ``q`` (4 columns) sits in ``X`` and ``W`` (3) in ``Y``; the
        other columns of both are in the same order.

    Returns
    -------
    X, Xdot : ndarray of shape (n, n_state)
    """
    X = np.array(X, dtype=float)
    Y = np.asarray(Y, dtype=float)
    Q = X[:, quaternion_columns]
    Q = to_hemisphere(Q, average_orientation(Q))
    W = Y[:, angular_columns]
    Xdot = np.empty_like(X)
    other = np.delete(np.arange(X.shape[1]), np.arange(X.shape[1])[quaternion_columns])
    Xdot[:, other] = np.delete(Y, np.arange(Y.shape[1])[angular_columns], axis=1)
    Xdot[:, quaternion_columns] = 0.5 * quaternion_multiply(
        np.column_stack([W, np.zeros(len(W))]), Q)
    X[:, quaternion_columns] = Q
    return X, Xdot
