"""Integration of an angular-velocity field on the unit quaternions (pure functions).

A Runge-Kutta-Munthe-Kaas method of order 4: each step is one rotation
``q_{k+1} = exp(Omega) * q_k`` of the previous orientation, with ``Omega``
from the classical RK4 stages in the tangent space at ``q_k``, so the path
never leaves the group: every point is a product of unit quaternions (its
norm is 1 to rounding, without renormalisation and without drift).
"""

import numpy as np

from .._core._rollout import speed_limited
from ._quaternion import left_jacobian_inverse, quaternion_exp, quaternion_multiply

__all__ = ["pose_rollout", "rkmk4_rollout"]


def rkmk4_rollout(angular_velocity, Q0, *, dt, n_steps, max_speed=np.inf):
    """Orientation paths of ``qdot = W(q)`` (world frame), all starts at once.

    With ``dexpinv(O, W) = J_l(O)^-1 W`` (the tangent velocity of
    ``exp(O(t)) * q_k`` that turns with ``W``):

    - ``k1 = W(q_k)``,
    - ``k2 = dexpinv(h k1 / 2, W(exp(h k1 / 2) q_k))``,
    - ``k3 = dexpinv(h k2 / 2, W(exp(h k2 / 2) q_k))``,
    - ``k4 = dexpinv(h k3, W(exp(h k3) q_k))``,
    - ``q_{k+1} = exp(h (k1 + 2 k2 + 2 k3 + k4) / 6) q_k``.

    Parameters
    ----------
    angular_velocity : callable
        Maps quaternions of shape (n_starts, 4) to world-frame angular
        velocities of shape (n_starts, 3).
    Q0 : ndarray of shape (n_starts, 4)
        Unit quaternions.
    dt : float
    n_steps : int
    max_speed : float, default=inf
        Limit of ``|W|`` (rad per unit time): the field is rescaled by a
        positive scalar, which keeps its orbits and changes only the timing.

    Returns
    -------
    paths : ndarray of shape (n_starts, n_steps + 1, 4)
    """
    Q = np.array(Q0, dtype=float)
    paths = np.empty((n_steps + 1,) + Q.shape)
    paths[0] = Q

    def field(q):
        return speed_limited(angular_velocity(q), max_speed)

    def moved(omega, q):
        return quaternion_multiply(quaternion_exp(omega), q)

    def dexpinv(omega, W):
        return np.einsum("nij,nj->ni", left_jacobian_inverse(omega), W)

    for k in range(n_steps):
        k1 = field(Q)
        k2 = dexpinv(0.5 * dt * k1, field(moved(0.5 * dt * k1, Q)))
        k3 = dexpinv(0.5 * dt * k2, field(moved(0.5 * dt * k2, Q)))
        k4 = dexpinv(dt * k3, field(moved(dt * k3, Q)))
        Q = moved(dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4), Q)
        paths[k + 1] = Q
    return np.swapaxes(paths, 0, 1)


def pose_rollout(linear_velocity, angular_velocity, P0, Q0, *, dt, n_steps,
                 max_speed=np.inf, max_angular_speed=np.inf):
    """Paths of a pose field ``pdot = v(p)``, ``qdot = W(p, q)``, all starts at once.

    Classical RK4 for the position and the Runge-Kutta-Munthe-Kaas stages of
    :func:`rkmk4_rollout` for the orientation, at the same stage times (the
    orientation's field reads the stage's position).

    Parameters
    ----------
    linear_velocity : callable
        ``v(P)`` for ``P`` of shape (n_starts, 3).
    angular_velocity : callable
        ``W(P, Q)`` for ``Q`` of shape (n_starts, 4).
    P0, Q0 : ndarray of shape (n_starts, 3) and (n_starts, 4)
    dt : float
    n_steps : int
    max_speed, max_angular_speed : float, default=inf
        Limits of ``|v|`` and ``|W|``, each a positive rescaling of its part.

    Returns
    -------
    paths : ndarray of shape (n_starts, n_steps + 1, 7)
    """
    P = np.array(P0, dtype=float)
    Q = np.array(Q0, dtype=float)
    paths = np.empty((n_steps + 1, len(P), 7))
    paths[0] = np.hstack([P, Q])

    def linear(p):
        return speed_limited(linear_velocity(p), max_speed)

    def angular(p, q):
        return speed_limited(angular_velocity(p, q), max_angular_speed)

    def moved(omega, q):
        return quaternion_multiply(quaternion_exp(omega), q)

    def dexpinv(omega, W):
        return np.einsum("nij,nj->ni", left_jacobian_inverse(omega), W)

    for k in range(n_steps):
        v1, w1 = linear(P), angular(P, Q)
        P2 = P + 0.5 * dt * v1
        v2, w2 = linear(P2), dexpinv(0.5 * dt * w1, angular(P2, moved(0.5 * dt * w1, Q)))
        P3 = P + 0.5 * dt * v2
        v3, w3 = linear(P3), dexpinv(0.5 * dt * w2, angular(P3, moved(0.5 * dt * w2, Q)))
        P4 = P + dt * v3
        v4, w4 = linear(P4), dexpinv(dt * w3, angular(P4, moved(dt * w3, Q)))
        P = P + dt / 6.0 * (v1 + 2.0 * v2 + 2.0 * v3 + v4)
        Q = moved(dt / 6.0 * (w1 + 2.0 * w2 + 2.0 * w3 + w4), Q)
        paths[k + 1] = np.hstack([P, Q])
    return np.swapaxes(paths, 0, 1)
